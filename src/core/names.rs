//! Enums spelled as words in files and on the command line, each spelled in one place.

/// Gives a fieldless enum its names: `NAMES`, `name()` and `from_name()`, and a parser whose
/// error lists the valid names.
#[macro_export]
macro_rules! names {
    ($ty:ty { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every name, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name files and the command line use for this value.
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $name),+
                }
            }

            /// The value called `name`, if any.
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $($name => Some(Self::$variant),)+
                    _ => None,
                }
            }

            /// The value called `name`, or a message that lists the valid names.
            pub fn parse(name: &str) -> std::result::Result<Self, String> {
                Self::from_name(name).ok_or_else(|| {
                    format!("unknown \"{name}\"; valid: {}", Self::NAMES.join(", "))
                })
            }
        }
    };
}
