//! `cargo bench`: the benchmark suite of `parallax bench`, at the reduced sizes of `--quick`
//! into target/bench-quick/, or with `PARALLAX_BENCH_FULL=1` at full size into target/bench/.
//! It prints the bench.md it wrote; the plots are beside it.

use std::path::PathBuf;

fn main() {
    let full = std::env::var_os("PARALLAX_BENCH_FULL").is_some_and(|v| v == "1");
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join(if full { "bench" } else { "bench-quick" });
    let bar = parallax::tools::progress::bar(5, "bench", false);
    let exe = std::path::Path::new(env!("CARGO_BIN_EXE_parallax"));
    match parallax::tools::suite::run(!full, &out, exe, &bar) {
        Ok(()) => {
            bar.finish_and_clear();
            let md = out.join("bench.md");
            print!("{}", std::fs::read_to_string(&md).unwrap_or_default());
            eprintln!("{}", md.display());
        }
        Err(e) => {
            bar.finish_and_clear();
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
