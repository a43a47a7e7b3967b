//! The Am2910 microprogram controller ([DS10] Table I).

/// The sixteen Am2910 instructions, I3..I0. The discriminant is the code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Instruction {
    /// Jump zero (reset): Y = 0, clear the stack.
    JZ = 0,
    /// Conditional jump to subroutine at D.
    CJS = 1,
    /// Jump to the map address (D via /MAP).
    JMAP = 2,
    /// Conditional jump to D (pipeline).
    CJP = 3,
    /// Push uPC; conditionally load the counter.
    PUSH = 4,
    /// Conditional jump to subroutine at R (fail) or D (pass).
    JSRP = 5,
    /// Conditional jump to the vector (D via /VECT).
    CJV = 6,
    /// Conditional jump to R (fail) or D (pass).
    JRP = 7,
    /// Repeat loop from the stack while the counter is not zero.
    RFCT = 8,
    /// Repeat from D while the counter is not zero.
    RPCT = 9,
    /// Conditional return.
    CRTN = 10,
    /// Conditional jump to D and pop.
    CJPP = 11,
    /// Load the counter and continue.
    LDCT = 12,
    /// Test end of loop.
    LOOP = 13,
    /// Continue.
    CONT = 14,
    /// Three-way branch.
    TWB = 15,
}

impl Instruction {
    /// Every instruction, in code order.
    pub const ALL: [Instruction; 16] = [
        Self::JZ,
        Self::CJS,
        Self::JMAP,
        Self::CJP,
        Self::PUSH,
        Self::JSRP,
        Self::CJV,
        Self::JRP,
        Self::RFCT,
        Self::RPCT,
        Self::CRTN,
        Self::CJPP,
        Self::LDCT,
        Self::LOOP,
        Self::CONT,
        Self::TWB,
    ];
    /// The data sheet mnemonics, in code order.
    pub const MNEMONICS: [&'static str; 16] = [
        "JZ", "CJS", "JMAP", "CJP", "PUSH", "JSRP", "CJV", "JRP", "RFCT", "RPCT", "CRTN", "CJPP",
        "LDCT", "LOOP", "CONT", "TWB",
    ];
    /// The 4-bit code.
    pub const fn code(self) -> u8 {
        self as u8
    }
    /// The instruction for a 4-bit code (only the low four bits are used).
    pub const fn from_code(code: u8) -> Self {
        Self::ALL[(code & 15) as usize]
    }
    /// The data sheet mnemonic.
    pub const fn mnemonic(self) -> &'static str {
        Self::MNEMONICS[self as usize]
    }
}

impl core::fmt::Display for Instruction {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.mnemonic())
    }
}
