//! The microword, declared once.
//!
//! [`FIELDS`] is the one table of the microword: every field's name, bit range, default, value set
//! and meaning. [`Microword`] encodes and decodes through it, [`Decoded`] is the typed view the
//! emulator executes, `Display` on [`Decoded`] is the disassembly (`name=VALUE` pairs that the
//! assembler reads back), and [`reference_markdown`] generates `docs/microword.md`.
//! No other crate knows where a field sits.

use crate::am2901::{Destination, Function, Source};
use crate::am2910::Instruction;
use crate::mnemonic::mnemonic_enum;
use core::fmt;

/// Width of the microword in bits.
pub const WORD_BITS: u32 = 96;

/// Number of words the Am2910's 12-bit address reaches.
pub const MICROSTORE_WORDS: usize = 4096;

mnemonic_enum! {
    /// Carry-in (Cn) of the least significant slice.
    pub enum CarryIn {
        /// Cn = 0.
        ZERO,
        /// Cn = 1 (two's-complement subtract, increment).
        ONE,
        /// Cn = the status register's carry (multi-word arithmetic).
        CY,
        /// Cn = the complement of the status register's carry.
        NCY,
    }
}

mnemonic_enum! {
    /// End-of-word shift linkage: what the board feeds into the open end of a shift
    /// (RAMD/RAMQD shift down, RAMU/RAMQU shift up). It has no effect on other destinations.
    pub enum Linkage {
        /// Logical: 0 into RAM and into Q.
        ZERO,
        /// 1 into RAM and into Q.
        ONE,
        /// Arithmetic: down, F(msb) xor OVR (the true sign of the sum) into RAM(msb), 0 into Q(msb);
        /// up, 0 into RAM0 and Q0.
        ARITH,
        /// Rotate RAM and Q each on itself.
        ROT,
        /// The status carry into RAM and 0 into Q.
        CY,
        /// Double length, logical: F:Q one 64-bit word (down: F0 into Q(msb), 0 into RAM(msb);
        /// up: Q(msb) into RAM0, 0 into Q0).
        DZERO,
        /// Double length, arithmetic down (the true sign into RAM(msb), F0 into Q(msb));
        /// up as DZERO.
        DARITH,
        /// Double length rotate of F:Q.
        DROT,
    }
}

mnemonic_enum! {
    /// The condition multiplexer: what drives the Am2910's CC input (through the polarity bit).
    /// Flags come from the status register (the previous flag-loading cycle); the others are live.
    pub enum Condition {
        /// /CCEN high: every conditional instruction passes.
        ALWAYS,
        /// Status Z: the latched F = 0.
        Z,
        /// Status N: the latched sign F(msb).
        N,
        /// Status C: the latched carry out Cn+4.
        C,
        /// Status V: the latched overflow.
        V,
        /// Status N xor V: signed less-than after a subtract.
        LT,
        /// Status Z or (N xor V): signed less-or-equal after a subtract.
        LE,
        /// The iteration timer has elapsed since it was last acknowledged.
        TICK,
        /// The host mailbox FIFO holds a word.
        MBOX,
        /// A joint angle counter is outside its limit registers.
        LIMIT,
        /// |sin theta1| > |cos theta1| (from comparators on the theta1 counter).
        T1XY,
        /// sin theta1 < 0 (theta1 counter in the lower half turn).
        S1NEG,
        /// cos theta1 < 0 (theta1 counter in the left half turn).
        C1NEG,
        /// The host has asked the machine to stop.
        STOP,
    }
}

mnemonic_enum! {
    /// Polarity of the condition: the test passes when the selected condition has this value.
    pub enum Polarity {
        /// Pass when the condition is true.
        TRUE,
        /// Pass when the condition is false.
        FALSE,
    }
}

mnemonic_enum! {
    /// Register/counter load (the Am2910 /RLD pin, active low on the board).
    pub enum CounterLoad {
        /// /RLD high: the instruction decides.
        NO,
        /// /RLD low: load the branch address field into the register/counter.
        LOAD,
    }
}

mnemonic_enum! {
    /// What drives the Am2901 D inputs.
    pub enum DSource {
        /// The immediate field, sign-extended.
        IMM,
        /// The immediate field in the high half (imm << 16).
        IMMH,
        /// The table PROM data register.
        TAB,
        /// The host mailbox FIFO (the word is taken out at the clock edge).
        MBOX,
        /// The selected angle counter (`stj`), zero-extended.
        ANG,
        /// The step output latch (two bits per joint) as last strobed.
        STEPS,
        /// Zero.
        ZERO,
        /// The scratchpad RAM word addressed by `imm` bits 7..0.
        SCR,
    }
}

mnemonic_enum! {
    /// Where the Y bus is written at the clock edge, besides the Am2901's own registers.
    pub enum YDest {
        /// Nowhere.
        NONE,
        /// Constant angle register K\[`tk`\] <- Y.
        KREG,
        /// Angle counter \[`stj`\] <- Y.
        ANG,
        /// Lower limit of joint \[`stj`\] <- Y.
        LIMLO,
        /// Upper limit of joint \[`stj`\] <- Y.
        LIMHI,
        /// Iteration timer period <- Y (restarts the timer).
        TIMER,
        /// Acknowledge the timer tick (Y ignored).
        TACK,
        /// Host output port <- Y (status words, the fault code).
        OUT,
        /// Fault register <- Y; a non-zero fault holds motion (steps are no longer strobed).
        FAULT,
        /// Halt the clock (the host sees the machine stopped).
        HALT,
        /// Scratchpad RAM word \[`imm` bits 7..0\] <- Y.
        SCR,
    }
}

mnemonic_enum! {
    /// Status register load enable.
    pub enum StatusLoad {
        /// Keep the status register.
        HOLD,
        /// Latch C, V, N, Z of this cycle at the clock edge.
        LOAD,
    }
}

mnemonic_enum! {
    /// An angle source of the table index adder.
    pub enum AngleSel {
        /// Zero.
        ZERO,
        /// theta1.
        T1,
        /// theta2.
        T2,
        /// theta3.
        T3,
        /// theta4.
        T4,
        /// theta5.
        T5,
        /// theta6.
        T6,
        /// theta2 + theta3.
        T23,
        /// theta3 + theta4.
        T34,
        /// theta2 + theta3 + theta4.
        T234,
    }
}

mnemonic_enum! {
    /// Sign of the index adder's second operand.
    pub enum Sign {
        /// index = P + Q + ...
        PLUS,
        /// index = P - Q + ...
        MINUS,
    }
}

mnemonic_enum! {
    /// Quarter-turn offset of the table index: a sine table read as a cosine.
    pub enum Quarter {
        /// No offset (sine).
        SIN,
        /// A quarter turn added (cosine).
        COS,
    }
}

mnemonic_enum! {
    /// The joint a step-former, lever or angle operation acts on.
    pub enum Joint {
        /// No joint.
        NONE,
        /// Joint 1.
        J1,
        /// Joint 2.
        J2,
        /// Joint 3.
        J3,
        /// Joint 4.
        J4,
        /// Joint 5.
        J5,
        /// Joint 6.
        J6,
    }
}

mnemonic_enum! {
    /// The step former: how this cycle's ALU result sets the error sign of joint `stj`.
    pub enum StepMode {
        /// No change.
        NONE,
        /// err <- sign(F): 0 when F = 0, -1 when F < 0, +1 when F > 0.
        ERR,
        /// err <- +1 when F > 0, else 0 (the upper edge of a dead band).
        EHI,
        /// err <- -1 when F < 0, else unchanged (the lower edge of a dead band).
        ELO,
    }
}

mnemonic_enum! {
    /// The lever latch of joint `stj`: the sign of d(tested quantity)/d(theta).
    pub enum Lever {
        /// No change.
        NONE,
        /// Lever <- sign of this cycle's F (negative when F < 0).
        FSIGN,
        /// Lever <- negative when the selected condition (after polarity) is true.
        COND,
        /// Lever <- positive.
        POS,
        /// Lever <- negative.
        NEG,
    }
}

mnemonic_enum! {
    /// The step strobe.
    pub enum Strobe {
        /// No strobe.
        NO,
        /// At the edge: step latch <- -lever * err for all six joints, the angle counters count,
        /// every err is cleared. Suppressed while the fault register is non-zero.
        STEP,
    }
}

/// The group a field belongs to: the chip or board block that reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Group {
    /// The Am2901 slices.
    Am2901,
    /// The board logic around the slices (carry-in, shift linkage, status register).
    Datapath,
    /// The Am2910 sequencer and the condition multiplexer.
    Am2910,
    /// The D-bus and Y-bus steering.
    Bus,
    /// The table PROMs and their index adder.
    Table,
    /// The step former, lever latches and step output latch.
    Step,
    /// Unused bits.
    Spare,
}

/// The set of values a field takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Values {
    /// Named values; the code is the index.
    Names(&'static [&'static str]),
    /// An unsigned number that fits the width.
    Unsigned,
    /// A number that fits the width as unsigned or as two's complement.
    Integer,
}

/// One field of the microword.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// Which field.
    pub id: FieldId,
    /// The name used in `.uasm` sources, listings and traces.
    pub name: &'static str,
    /// The block that reads it.
    pub group: Group,
    /// Least significant bit.
    pub lsb: u32,
    /// Width in bits.
    pub width: u32,
    /// The value when a source does not set it.
    pub default: u64,
    /// The values it takes.
    pub values: Values,
    /// The board pin is active low: a PROM image may invert these bits.
    pub active_low: bool,
    /// What it does.
    pub meaning: &'static str,
}

impl Field {
    /// The most significant bit.
    pub const fn msb(&self) -> u32 {
        self.lsb + self.width - 1
    }

    /// The mask of the field's value (not shifted).
    pub const fn value_mask(&self) -> u64 {
        if self.width >= 64 {
            u64::MAX
        } else {
            (1u64 << self.width) - 1
        }
    }

    /// Whether `code` is a legal raw value of this field.
    pub fn accepts(&self, code: u64) -> bool {
        match self.values {
            Values::Names(names) => code < names.len() as u64,
            Values::Unsigned | Values::Integer => code <= self.value_mask(),
        }
    }

    /// The raw value for a named value (case-insensitive), if this field has names.
    pub fn code_of(&self, name: &str) -> Option<u64> {
        match self.values {
            Values::Names(names) => names
                .iter()
                .position(|n| n.eq_ignore_ascii_case(name))
                .map(|i| i as u64),
            _ => None,
        }
    }

    /// The raw value for a number: unsigned in range, or negative in two's-complement range for
    /// [`Values::Integer`] fields.
    pub fn code_of_number(&self, value: i64) -> Option<u64> {
        match self.values {
            Values::Names(_) => None,
            Values::Unsigned => {
                (value >= 0 && value as u64 <= self.value_mask()).then_some(value as u64)
            }
            Values::Integer => {
                let min = -(1i64 << (self.width - 1));
                if value >= 0 && value as u64 <= self.value_mask() {
                    Some(value as u64)
                } else if value < 0 && value >= min {
                    Some(value as u64 & self.value_mask())
                } else {
                    None
                }
            }
        }
    }

    /// The value as a source would write it: the name, or the number.
    pub fn format_value(&self, code: u64) -> String {
        match self.values {
            Values::Names(names) => names
                .get(code as usize)
                .map_or_else(|| format!("{code}"), |n| (*n).to_string()),
            Values::Unsigned | Values::Integer if self.width > 4 => format!("0x{code:X}"),
            _ => format!("{code}"),
        }
    }

    /// The bit range as the documents print it: `5` or `8..6`.
    pub fn bits_text(&self) -> String {
        if self.width == 1 {
            format!("{}", self.lsb)
        } else {
            format!("{}..{}", self.msb(), self.lsb)
        }
    }

    /// The value set as the documents print it: the names, or the numeric range.
    pub fn values_text(&self) -> String {
        match self.values {
            Values::Names(names) => names.join(" "),
            Values::Unsigned => format!("0..{}", self.value_mask()),
            Values::Integer => format!("{}..{}", -(1i64 << (self.width - 1)), self.value_mask()),
        }
    }

    /// A short description of the legal values, for diagnostics.
    pub fn expected(&self) -> String {
        match self.values {
            Values::Names(names) => format!("one of {}", names.join(", ")),
            Values::Unsigned => format!("a number from 0 to {}", self.value_mask()),
            Values::Integer => format!(
                "a number from {} to {}",
                -(1i64 << (self.width - 1)),
                self.value_mask()
            ),
        }
    }
}

/// A type a field decodes to.
pub trait FieldValue: Copy {
    /// The value for a raw code that [`Field::accepts`].
    fn from_raw(raw: u64) -> Self;
    /// The raw code.
    fn to_raw(self) -> u64;
}

macro_rules! enum_field_value {
    ($($t:ty),*) => {$(
        impl FieldValue for $t {
            #[inline]
            fn from_raw(raw: u64) -> Self {
                // Codes past the last name decode to the last value; `Microword::check`
                // reports them.
                let i = (raw as usize).min(<$t>::ALL.len() - 1);
                <$t>::ALL[i]
            }
            #[inline]
            fn to_raw(self) -> u64 {
                self as u64
            }
        }
    )*};
}
enum_field_value!(
    Source,
    Function,
    Destination,
    Instruction,
    CarryIn,
    Linkage,
    Condition,
    Polarity,
    CounterLoad,
    DSource,
    YDest,
    StatusLoad,
    AngleSel,
    Sign,
    Quarter,
    Joint,
    StepMode,
    Lever,
    Strobe
);

macro_rules! num_field_value {
    ($($t:ty),*) => {$(
        impl FieldValue for $t {
            #[inline]
            fn from_raw(raw: u64) -> Self {
                raw as $t
            }
            #[inline]
            fn to_raw(self) -> u64 {
                self as u64
            }
        }
    )*};
}
num_field_value!(u8, u16, u32);

/// Names the value set of a field type for the table.
trait FieldValues {
    const VALUES: Values;
}
macro_rules! names_of {
    ($($t:ty),*) => {$(
        impl FieldValues for $t {
            const VALUES: Values = Values::Names(<$t>::MNEMONICS);
        }
    )*};
}
impl FieldValues for Instruction {
    const VALUES: Values = Values::Names(&Instruction::MNEMONICS);
}
names_of!(
    CarryIn,
    Linkage,
    Condition,
    Polarity,
    CounterLoad,
    DSource,
    YDest,
    StatusLoad,
    AngleSel,
    Sign,
    Quarter,
    Joint,
    StepMode,
    Lever,
    Strobe
);
impl FieldValues for Source {
    const VALUES: Values = Values::Names(&Source::MNEMONICS);
}
impl FieldValues for Function {
    const VALUES: Values = Values::Names(&Function::MNEMONICS);
}
impl FieldValues for Destination {
    const VALUES: Values = Values::Names(&Destination::MNEMONICS);
}
/// Marker for unsigned numeric fields.
struct Unsigned;
/// Marker for numeric fields that also accept negative numbers.
struct Integer;
impl FieldValues for Unsigned {
    const VALUES: Values = Values::Unsigned;
}
impl FieldValues for Integer {
    const VALUES: Values = Values::Integer;
}

macro_rules! microword {
    ($(
        $(#[$doc:meta])*
        $id:ident $name:ident : $ty:ty as $vals:ty = $default:expr,
            bits $msb:literal ..= $lsb:literal, $group:ident, $low:literal, $meaning:literal;
    )*) => {
        /// Names a field of the microword; the discriminant is its row in [`FIELDS`].
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum FieldId { $( $(#[$doc])* $id ),* }

        /// The microword table, in bit order from the least significant bit.
        pub const FIELDS: &[Field] = &[$(
            Field {
                id: FieldId::$id,
                name: stringify!($name),
                group: Group::$group,
                lsb: $lsb,
                width: $msb - $lsb + 1,
                default: ($default) as u64,
                values: <$vals as FieldValues>::VALUES,
                active_low: $low,
                meaning: $meaning,
            }
        ),*];

        /// A microword decoded into typed fields: what the board's blocks see.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub struct Decoded { $( $(#[$doc])* pub $name: $ty ),* }

        impl Decoded {
            /// Every field at its default.
            pub const DEFAULT: Decoded = Decoded { $( $name: $default ),* };

            /// Encodes through the table.
            pub fn encode(&self) -> Microword {
                let mut w = Microword(0);
                $( w.put(FieldId::$id, FieldValue::to_raw(self.$name)); )*
                w
            }

            /// The raw code of one field.
            pub fn raw(&self, id: FieldId) -> u64 {
                match id { $( FieldId::$id => FieldValue::to_raw(self.$name) ),* }
            }
        }

        impl Microword {
            /// Decodes through the table. Codes without a name decode to the field's last value;
            /// [`Microword::check`] reports them.
            #[inline]
            pub fn decode(self) -> Decoded {
                Decoded { $( $name: <$ty as FieldValue>::from_raw(self.get(FieldId::$id)) ),* }
            }
        }
    };
}

// The field table. Bits are numbered from 0 (least significant). The layout groups the fields by
// block that reads them: datapath, sequencer, buses, table unit, step former.
microword! {
    /// Am2901 source pair, I2..I0.
    Src src: Source as Source = Source::ZA, bits 2..=0, Am2901, false,
        "ALU source operands R,S (Am2901 I2..I0)";
    /// Am2901 function, I5..I3.
    Alu alu: Function as Function = Function::OR, bits 5..=3, Am2901, false,
        "ALU function (Am2901 I5..I3)";
    /// Am2901 destination, I8..I6.
    Dst dst: Destination as Destination = Destination::NOP, bits 8..=6, Am2901, false,
        "ALU destination and shift (Am2901 I8..I6)";
    /// Register file A address.
    A a: u8 as Unsigned = 0, bits 12..=9, Am2901, false,
        "RAM A address (read port)";
    /// Register file B address.
    B b: u8 as Unsigned = 0, bits 16..=13, Am2901, false,
        "RAM B address (read and write port)";
    /// Carry-in select.
    Cin cin: CarryIn as CarryIn = CarryIn::ZERO, bits 18..=17, Datapath, false,
        "carry into the least significant slice";
    /// Shift linkage at the word ends.
    Shift shift: Linkage as Linkage = Linkage::ZERO, bits 21..=19, Datapath, false,
        "what the board feeds into the open end of a shift";
    /// Status register load.
    Sl sl: StatusLoad as StatusLoad = StatusLoad::HOLD, bits 22..=22, Datapath, false,
        "latch C, V, N, Z into the status register at the edge";
    /// Am2910 instruction.
    Seq seq: Instruction as Instruction = Instruction::CONT, bits 26..=23, Am2910, false,
        "sequencer instruction (Am2910 I3..I0)";
    /// Condition select.
    Cc cc: Condition as Condition = Condition::ALWAYS, bits 30..=27, Am2910, false,
        "condition multiplexer input to CC (ALWAYS drives /CCEN high)";
    /// Condition polarity.
    Pol pol: Polarity as Polarity = Polarity::TRUE, bits 31..=31, Am2910, false,
        "the test passes when the condition has this value";
    /// Am2910 /RLD.
    Rld rld: CounterLoad as CounterLoad = CounterLoad::NO, bits 32..=32, Am2910, true,
        "load the register/counter from the branch address field (Am2910 /RLD)";
    /// Branch address and counter value.
    Ba ba: u16 as Unsigned = 0, bits 44..=33, Am2910, false,
        "branch address or counter value (Am2910 D under /PL)";
    /// D-bus source.
    Dsrc dsrc: DSource as DSource = DSource::IMM, bits 47..=45, Bus, false,
        "what drives the Am2901 D inputs";
    /// Y-bus destination.
    Ydst ydst: YDest as YDest = YDest::NONE, bits 51..=48, Bus, false,
        "which board register loads from the Y bus at the edge";
    /// Immediate.
    Imm imm: u16 as Integer = 0, bits 67..=52, Bus, false,
        "immediate operand for the D bus (IMM sign-extends, IMMH shifts up 16)";
    /// Table select.
    Tab tab: u8 as Unsigned = 0, bits 71..=68, Table, false,
        "table PROM to read (0: no lookup; 1..15 start a lookup of that table)";
    /// Index adder P operand.
    Tp tp: AngleSel as AngleSel = AngleSel::ZERO, bits 75..=72, Table, false,
        "index adder operand P";
    /// Index adder Q operand.
    Tq tq: AngleSel as AngleSel = AngleSel::ZERO, bits 79..=76, Table, false,
        "index adder operand Q";
    /// Index adder Q sign.
    Ts ts: Sign as Sign = Sign::PLUS, bits 80..=80, Table, false,
        "sign of Q in the index";
    /// Index adder quarter-turn offset.
    Tc tc: Quarter as Quarter = Quarter::SIN, bits 81..=81, Table, false,
        "add a quarter turn to the index (read the sine table as a cosine)";
    /// Constant angle register select.
    Tk tk: u8 as Unsigned = 0, bits 84..=82, Table, false,
        "constant angle register K0..K7 added to the index (K0 reads 0); KREG writes it";
    /// Joint select.
    Stj stj: Joint as Joint = Joint::NONE, bits 87..=85, Step, false,
        "joint for the step former, the lever latch, ANG reads and writes, limits";
    /// Step former mode.
    Stm stm: StepMode as StepMode = StepMode::NONE, bits 89..=88, Step, false,
        "set the joint's error sign from this cycle's F";
    /// Lever latch.
    Lev lev: Lever as Lever = Lever::NONE, bits 92..=90, Step, false,
        "set the joint's lever sign (the sign of d(quantity)/d(theta))";
    /// Step strobe.
    Stb stb: Strobe as Strobe = Strobe::NO, bits 93..=93, Step, false,
        "apply the six step commands and count the angle counters";
    /// Spare bits.
    Spare spare: u8 as Unsigned = 0, bits 95..=94, Spare, false,
        "unused; must be 0";
}

/// A raw microword: the low [`WORD_BITS`] bits of a `u128`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Microword(pub u128);

/// A problem with a raw microword or a field value.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FieldError {
    /// A value that the field does not take.
    #[error("field `{field}` cannot hold {value}: expected {expected}")]
    BadValue {
        /// The field's name.
        field: &'static str,
        /// The value as given.
        value: String,
        /// What it takes.
        expected: String,
    },
    /// Bits set above the word.
    #[error("bits above bit {} are set", WORD_BITS - 1)]
    BeyondWord,
}

impl Microword {
    /// The word with every field at its default.
    pub fn default_word() -> Microword {
        Decoded::DEFAULT.encode()
    }

    /// The raw code of a field.
    #[inline]
    pub fn get(self, id: FieldId) -> u64 {
        let f = &FIELDS[id as usize];
        ((self.0 >> f.lsb) as u64) & f.value_mask()
    }

    /// Writes a raw code, unchecked beyond masking to the field width.
    #[inline]
    fn put(&mut self, id: FieldId, raw: u64) {
        let f = &FIELDS[id as usize];
        let mask = (f.value_mask() as u128) << f.lsb;
        self.0 = (self.0 & !mask) | (((raw & f.value_mask()) as u128) << f.lsb);
    }

    /// The word with one field set; the code must be legal for the field.
    #[inline]
    pub fn with(mut self, id: FieldId, raw: u64) -> Result<Microword, FieldError> {
        let f = &FIELDS[id as usize];
        if !f.accepts(raw) {
            return Err(bad_value(f, raw));
        }
        self.put(id, raw);
        Ok(self)
    }

    /// Checks a word read from an image: nothing above the word, every field code legal.
    pub fn check(self) -> Result<(), FieldError> {
        if self.0 >> WORD_BITS != 0 {
            return Err(FieldError::BeyondWord);
        }
        for f in FIELDS {
            let raw = self.get(f.id);
            if !f.accepts(raw) {
                return Err(FieldError::BadValue {
                    field: f.name,
                    value: raw.to_string(),
                    expected: f.expected(),
                });
            }
        }
        Ok(())
    }

    /// The word's bytes, least significant first ([`WORD_BITS`] / 8 bytes).
    pub fn to_le_bytes(self) -> [u8; (WORD_BITS / 8) as usize] {
        let all = self.0.to_le_bytes();
        let mut out = [0u8; (WORD_BITS / 8) as usize];
        out.copy_from_slice(&all[..(WORD_BITS / 8) as usize]);
        out
    }

    /// The word from its bytes, least significant first.
    pub fn from_le_bytes(bytes: [u8; (WORD_BITS / 8) as usize]) -> Microword {
        let mut all = [0u8; 16];
        all[..(WORD_BITS / 8) as usize].copy_from_slice(&bytes);
        Microword(u128::from_le_bytes(all))
    }
}

/// The field with this name (case-insensitive).
pub fn field_named(name: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.name.eq_ignore_ascii_case(name))
}

/// The table row of a field.
pub fn field(id: FieldId) -> &'static Field {
    &FIELDS[id as usize]
}

impl fmt::Display for Decoded {
    /// The disassembly: every field that differs from its default, as `name=VALUE`, in table
    /// order, separated by single spaces; `nop` alone when every field is at its default.
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for f in FIELDS {
            let raw = self.raw(f.id);
            if raw == f.default {
                continue;
            }
            if !first {
                out.write_str(" ")?;
            }
            first = false;
            write!(out, "{}={}", f.name, f.format_value(raw))?;
        }
        if first {
            out.write_str("nop")?;
        }
        Ok(())
    }
}

/// The generated reference document (`docs/microword.md`).
pub fn reference_markdown() -> String {
    let mut s = String::new();
    s.push_str("# The microword\n\n");
    s.push_str("<!-- Generated from isa/src/microword.rs by `cargo run -p isa --bin isa-doc`. ");
    s.push_str("Do not edit: a test fails when this file is stale. -->\n\n");
    s.push_str(&format!(
        "{WORD_BITS} bits, {} fields. Bits are numbered from 0, the least significant. ",
        FIELDS.len()
    ));
    s.push_str("A field that a source line does not set takes its default.\n\n");
    s.push_str("| bits | field | group | default | values | meaning |\n");
    s.push_str("|---|---|---|---|---|---|\n");
    for f in FIELDS {
        let bits = f.bits_text();
        let values = f.values_text();
        let low = if f.active_low {
            " (pin active low)"
        } else {
            ""
        };
        s.push_str(&format!(
            "| {bits} | `{}` | {:?} | {} | {values} | {}{low} |\n",
            f.name,
            f.group,
            f.format_value(f.default),
            f.meaning
        ));
    }
    s
}

/// The error of a value a field does not accept (kept out of line: [`Microword::with`] is on the
/// assembler's hot path and inlines to a check and a store).
#[cold]
#[inline(never)]
fn bad_value(f: &Field, raw: u64) -> FieldError {
    FieldError::BadValue {
        field: f.name,
        value: raw.to_string(),
        expected: f.expected(),
    }
}
