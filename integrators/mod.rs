//! Integrator plugins, one file each. To add one: write `integrators/NAME.rs` with `NAME` and
//! `create`, then add its name to the list below.

crate::plugins! {
    INTEGRATORS: crate::render::integrator::IntegratorConstructor, "integrator";
    whitted,
    path,
    normals,
}
