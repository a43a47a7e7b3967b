//! The Am2901 4-bit bipolar microprocessor slice ([DS01]).

/// ALU source operand pair, I2..I0 ([DS01] Fig. 3). The discriminant is the octal code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Source {
    /// R = A, S = Q
    AQ = 0,
    /// R = A, S = B
    AB = 1,
    /// R = 0, S = Q
    ZQ = 2,
    /// R = 0, S = B
    ZB = 3,
    /// R = 0, S = A
    ZA = 4,
    /// R = D, S = A
    DA = 5,
    /// R = D, S = Q
    DQ = 6,
    /// R = D, S = 0
    DZ = 7,
}

/// ALU function, I5..I3 ([DS01] Fig. 4). The discriminant is the octal code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Function {
    /// F = R + S + Cn
    ADD = 0,
    /// F = S - R - 1 + Cn
    SUBR = 1,
    /// F = R - S - 1 + Cn
    SUBS = 2,
    /// F = R | S
    OR = 3,
    /// F = R & S
    AND = 4,
    /// F = !R & S
    NOTRS = 5,
    /// F = R ^ S
    EXOR = 6,
    /// F = !(R ^ S)
    EXNOR = 7,
}

/// ALU destination control, I8..I6 ([DS01] Fig. 5). The discriminant is the octal code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Destination {
    /// Q <- F, Y = F
    QREG = 0,
    /// nothing written, Y = F
    NOP = 1,
    /// RAM\[B\] <- F, Y = RAM\[A\]
    RAMA = 2,
    /// RAM\[B\] <- F, Y = F
    RAMF = 3,
    /// RAM\[B\] <- F/2, Q <- Q/2, Y = F
    RAMQD = 4,
    /// RAM\[B\] <- F/2, Y = F
    RAMD = 5,
    /// RAM\[B\] <- 2F, Q <- 2Q, Y = F
    RAMQU = 6,
    /// RAM\[B\] <- 2F, Y = F
    RAMU = 7,
}

macro_rules! octal_enum {
    ($t:ident, [$($v:ident),* $(,)?]) => {
        impl $t {
            /// Every value, in code order.
            pub const ALL: [$t; 8] = [$($t::$v),*];
            /// The data sheet mnemonics, in code order.
            pub const MNEMONICS: [&'static str; 8] = [$(stringify!($v)),*];
            /// The 3-bit code.
            pub const fn code(self) -> u8 {
                self as u8
            }
            /// The value for a 3-bit code (only the low three bits are used).
            pub const fn from_code(code: u8) -> Self {
                Self::ALL[(code & 7) as usize]
            }
            /// The data sheet mnemonic.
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
octal_enum!(Source, [AQ, AB, ZQ, ZB, ZA, DA, DQ, DZ]);
octal_enum!(Function, [ADD, SUBR, SUBS, OR, AND, NOTRS, EXOR, EXNOR]);
octal_enum!(
    Destination,
    [QREG, NOP, RAMA, RAMF, RAMQD, RAMD, RAMQU, RAMU]
);
