//! Writes the project's own meshes under scenes/assets/ (run from the repository root):
//! `cargo run --release --example make_assets`.

use parallax::import::gltf_writer::write_glb;
use parallax::scene::procedural::torus_knot;
use std::path::Path;

fn main() {
    let out = Path::new("scenes/assets/knot.glb");
    let knot = torus_knot(2.0, 3.0, 0.45, 400, 40);
    println!("{}: {} triangles", out.display(), knot.triangles.len());
    write_glb(out, &[knot]).expect("write knot.glb");
}
