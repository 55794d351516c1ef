//! The builder methods of the workspace's options structs (see the crate documentation,
//! "Options").

/// Writes, for each `with_field => field: Type`, a `const fn with_field(self, field) -> Self`
/// that returns the options with that field set (a plain `fn` after `non_const`). Each method's documentation points to the
/// field's own, where the meaning, unit and default are written once.
#[doc(hidden)]
#[macro_export]
macro_rules! setters {
    // Options with a field that owns heap data: a `const fn` cannot drop the old value.
    (non_const $ty:ty { $($set:ident => $field:ident : $fty:ty),* $(,)? }) => {
        impl $ty {
            $(
                #[doc = concat!(
                    "These options with [`", stringify!($field), "`](Self::",
                    stringify!($field), ") set."
                )]
                #[must_use]
                pub fn $set(mut self, $field: $fty) -> Self {
                    self.$field = $field;
                    self
                }
            )*
        }
    };
    ($ty:ty { $($set:ident => $field:ident : $fty:ty),* $(,)? }) => {
        impl $ty {
            $(
                #[doc = concat!(
                    "These options with [`", stringify!($field), "`](Self::",
                    stringify!($field), ") set."
                )]
                #[must_use]
                pub const fn $set(mut self, $field: $fty) -> Self {
                    self.$field = $field;
                    self
                }
            )*
        }
    };
}
