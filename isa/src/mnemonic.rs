//! A small macro for the field enums of the machine: each value has a code and a mnemonic.

/// Declares a field enum whose discriminants are the field codes, in order from 0, with `ALL`,
/// `MNEMONICS`, `code`, `from_code` (None past the last code) and `Display`.
macro_rules! mnemonic_enum {
    (
        $(#[$meta:meta])*
        pub enum $t:ident { $( $(#[$vmeta:meta])* $v:ident ),* $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum $t { $( $(#[$vmeta])* $v ),* }

        impl $t {
            /// Every value, in code order.
            pub const ALL: &'static [$t] = &[$($t::$v),*];
            /// The mnemonics, in code order.
            pub const MNEMONICS: &'static [&'static str] = &[$(stringify!($v)),*];
            /// The field code.
            pub const fn code(self) -> u8 {
                self as u8
            }
            /// The value for a code, or `None` for a code past the last value.
            pub const fn from_code(code: u8) -> Option<Self> {
                if (code as usize) < Self::ALL.len() {
                    Some(Self::ALL[code as usize])
                } else {
                    None
                }
            }
            /// The mnemonic.
            pub const fn mnemonic(self) -> &'static str {
                Self::MNEMONICS[self as usize]
            }
        }

        impl core::fmt::Display for $t {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.mnemonic())
            }
        }
    };
}

pub(crate) use mnemonic_enum;
