//! The one plugin registry: every pluggable kind (integrators, samplers, cameras, materials,
//! lights, shapes, solvers) is a [`Registry`] from type names to constructors of one shape.

use crate::core::error::{Error, Result};

/// The plugins of one kind: each entry maps a type name to its constructor, and each alias
/// maps a second spelling to a registered name. Reports always show the registered name.
pub struct Registry<C: 'static> {
    /// What the plugins are, for error messages: `"sampler"`, `"solver"`.
    pub kind: &'static str,
    /// `(name, constructor)`, in the order the docs list them.
    pub entries: &'static [(&'static str, C)],
    /// `(alias, registered name)`.
    pub aliases: &'static [(&'static str, &'static str)],
}

impl<C: Copy> Registry<C> {
    /// The entry `name` stands for: its own, or its alias's target's.
    fn entry(&self, name: &str) -> Option<(&'static str, C)> {
        let alias = self.aliases.iter().find(|(alias, _)| *alias == name);
        let name = alias.map_or(name, |(_, target)| *target);
        self.entries.iter().find(|(n, _)| *n == name).copied()
    }

    /// The registered name `name` stands for (itself, or its alias's target), if any.
    pub fn canonical(&self, name: &str) -> Option<&'static str> {
        self.entry(name).map(|(n, _)| n)
    }

    /// The registered name and constructor for `name`; an unknown name is an error at `at`
    /// (a JSON path or a command-line flag) listing the valid names.
    pub fn get(&self, name: &str, at: &str) -> Result<(&'static str, C)> {
        self.entry(name).ok_or_else(|| {
            let valid = self.names().join(", ");
            let kind = self.kind;
            Error::at(at, format!("unknown {kind} \"{name}\"; valid: {valid}"))
        })
    }

    /// Every name `get` accepts: the registered names, then the aliases.
    pub fn names(&self) -> Vec<&'static str> {
        let names = self.entries.iter().map(|(n, _)| *n);
        names.chain(self.aliases.iter().map(|(a, _)| *a)).collect()
    }

    /// Whether `name` is a registered name or an alias.
    pub fn contains(&self, name: &str) -> bool {
        self.canonical(name).is_some()
    }
}

/// Declares plugin modules and their [`Registry`], one line per plugin, then any aliases.
/// Each plugin file defines `pub const NAME: &str` and `pub fn create(...)`.
#[macro_export]
macro_rules! plugins {
    ($registry:ident : $ctor:ty, $kind:literal; $($name:ident),* $(,)? $(; aliases: $($alias:literal => $target:ident),* $(,)?)?) => {
        $(pub mod $name;)*
        /// Every registered plugin: its type name and its constructor, and the aliases.
        pub const $registry: $crate::core::plugins::Registry<$ctor> = $crate::core::plugins::Registry {
            kind: $kind,
            entries: &[$(($name::NAME, $name::create as $ctor)),*],
            aliases: &[$($(($alias, $target::NAME)),*)?],
        };
    };
}
