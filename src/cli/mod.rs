//! The `parallax` command line: one file per command (its options and what it runs), and the
//! pieces they share. The library does the work; these files read options, check them, run
//! the library's stages and print what they made.

pub mod bench;
pub mod common;
pub mod compare;
pub mod display;
pub mod import;
pub mod optimize;
pub mod optimizer_args;
pub mod render;
pub mod reproduce;
pub mod run_dir;
pub mod simulate;
pub mod skips;
pub mod sweep;
pub mod viewer;
