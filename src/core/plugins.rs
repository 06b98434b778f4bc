//! The registry macro behind `integrators/mod.rs` and `samplers/mod.rs`.

/// Declares plugin modules and a registry of `(NAME, create)` pairs, one line per plugin.
/// Each plugin file defines `pub const NAME: &str` and `pub fn create(...)`.
#[macro_export]
macro_rules! plugins {
    ($registry:ident : $ctor:ty; $($name:ident),* $(,)?) => {
        $(pub mod $name;)*
        /// Every registered plugin: its type name and its constructor.
        pub const $registry: &[(&str, $ctor)] = &[$(($name::NAME, $name::create as $ctor)),*];
    };
}

/// Looks up `name` in a registry; the error lists the registered names.
pub fn lookup<C: Copy>(
    registry: &[(&str, C)],
    name: &str,
    path: &str,
) -> crate::core::error::Result<C> {
    registry
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, c)| *c)
        .ok_or_else(|| {
            let names: Vec<&str> = registry.iter().map(|(n, _)| *n).collect();
            crate::core::params::unknown_type(path, name, &names)
        })
}
