//! The Am2901 4-bit bipolar microprocessor slice (\[DS01\]), the Am2902 carry-lookahead generator,
//! and a word of 1 to 8 slices (4 to 32 bits), in models that agree bit for bit:
//!
//! * [`alu`] is the slice's ALU alone: R, S, Cn and the function give F, Cn+4, OVR, /P, /G, F3
//!   and F=0 exactly as Fig. 9 of the data sheet prints them, the logic functions included.
//! * [`Am2901`] is one chip: the 16x4 RAM, Q, the operand selection, Y and the three-state shift
//!   pins RAM0, RAM3, Q0, Q3.
//! * [`am2902`] is the lookahead generator: Cn+x, Cn+y, Cn+z and the group /P, /G.
//! * [`SliceWord`] is N chips wired as on a board: RAM3(k)-RAM0(k+1) and Q3(k)-Q0(k+1), carry by
//!   ripple or through Am2902s ([`CarryMode`]). It is the reference for the word.
//! * [`FastAlu`] computes the same word with whole-word integer arithmetic, for the emulator.
//!
//! [`SliceWord`] and [`FastAlu`] share [`AluControl`], [`AluOutputs`] and [`ShiftInputs`] and
//! both implement [`AluModel`], so the emulator can run either.
//!
//! # The cycle
//!
//! A cycle has two halves, the way the chip is used on a board:
//!
//! 1. `evaluate` is combinational: it reads RAM\[A\], RAM\[B\], Q and D as they are before the
//!    edge and gives Y, F, the flags and the state of each word-end shift pin ([`ShiftPins`]):
//!    driven by the ALU with a level, or high impedance (an input).
//! 2. The board's shift linkage looks at those pins and decides what to drive into the ones
//!    that are inputs ([`ShiftInputs`]).
//! 3. `clock` is the CP edge: RAM\[B\] and Q load what the destination selects, taking the
//!    shift inputs for the pins that are inputs. Levels given for pins the ALU drives are ignored.
//!
//! [`AluModel::step`] does all three with the linkage as a closure.
//!
//! # Readings of the points the data sheet leaves open
//!
//! * **Register timing.** The data sheet writes RAM\[B\] while CP is LOW, behind the A/B latches,
//!   and loads Q at the rising edge. At cycle level this is one edge: everything is read from the
//!   state before it. So with A = B under RAMA, Y shows the old word.
//! * **The logic functions' flags** follow Fig. 9 as cross-checked in the reference (OR: /P LOW,
//!   /G = P3P2P1P0, Cn+4 = OVR = not(P3P2P1P0) + Cn; AND and NOTRS: /P LOW, /G = not(G3+G2+G1+G0),
//!   Cn+4 = OVR = G3+G2+G1+G0+Cn; EXOR and EXNOR: the long equations). For every function
//!   Cn+4 = G + P·Cn, so ripple and lookahead words agree. [`FastAlu`] uses closed word-level
//!   forms of the same equations; they are derived at [`FastAlu::evaluate`].
//! * **F=0** is an open-collector output, HIGH when F is zero. Here it is `true` when F is zero,
//!   and the word's Z is the AND over the slices (the wired-AND of the bus).
//! * **Shift pins.** "Z" and "in" in Fig. 5 are both the driver off; the pin is then an LS-TTL
//!   input. [`ShiftPin::HighZ`] stands for both; the destination decides whether the level is
//!   used. Q0 drives in RAMD and Q3 in RAMU although Q holds. Between two slices one side at
//!   most drives; a net nobody drives reads HIGH (an open TTL input), but no destination uses
//!   such a net.
//! * **Two-level lookahead.** Above four slices, one Am2902 serves slices 0..3, a second-level
//!   Am2902 takes that group's /P, /G and gives the carry into slice 4, and a third Am2902 serves
//!   slices 4..7. Unused Am2902 inputs are tied HIGH. Only the carries matter, and they are the
//!   same for any correct lookahead arrangement.
//! * **Power-on** state is undefined on the chip; the models start with RAM and Q at 0.
//! * **/OE** is not modelled: Y is always driven.
//! * **Out-of-range inputs** never panic: register numbers use their low four bits, D and every
//!   stored value are masked to the width, a 4-bit slice uses the low four bits of its inputs.

use thiserror::Error;

/// ALU source operand pair, I2..I0 (\[DS01\] Fig. 3). The discriminant is the octal code.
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

/// ALU function, I5..I3 (\[DS01\] Fig. 4). The discriminant is the octal code.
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

/// ALU destination control, I8..I6 (\[DS01\] Fig. 5). The discriminant is the octal code.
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

/// The number of words in the slice's two-port RAM.
pub const REGISTERS: usize = 16;

/// The most slices a word may have (32 bits).
pub const MAX_SLICES: usize = 8;

impl Source {
    /// The (R, S) pair this source selects from the A-port word, the B-port word, Q and D.
    #[inline]
    pub const fn select(self, a: u32, b: u32, q: u32, d: u32) -> (u32, u32) {
        match self {
            Self::AQ => (a, q),
            Self::AB => (a, b),
            Self::ZQ => (0, q),
            Self::ZB => (0, b),
            Self::ZA => (0, a),
            Self::DA => (d, a),
            Self::DQ => (d, q),
            Self::DZ => (d, 0),
        }
    }
}

/// What a destination loads into a register (RAM\[B\] or Q) at the clock edge (\[DS01\] Fig. 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Load {
    /// The register keeps its value.
    Hold = 0,
    /// The register loads F.
    F = 1,
    /// The register loads its source shifted one place toward bit 0 (RAM: F, Q: Q); the MSB
    /// comes in on the RAM3 or Q3 pin (of the MSB slice).
    ShiftDown = 2,
    /// The register loads its source shifted one place toward the MSB (RAM: F, Q: Q); bit 0
    /// comes in on the RAM0 or Q0 pin (of slice 0).
    ShiftUp = 3,
}

impl Destination {
    /// What RAM\[B\] loads at the edge.
    #[inline]
    pub const fn ram_load(self) -> Load {
        match self {
            Self::QREG | Self::NOP => Load::Hold,
            Self::RAMA | Self::RAMF => Load::F,
            Self::RAMQD | Self::RAMD => Load::ShiftDown,
            Self::RAMQU | Self::RAMU => Load::ShiftUp,
        }
    }

    /// What Q loads at the edge.
    #[inline]
    pub const fn q_load(self) -> Load {
        match self {
            Self::QREG => Load::F,
            Self::RAMQD => Load::ShiftDown,
            Self::RAMQU => Load::ShiftUp,
            _ => Load::Hold,
        }
    }

    /// Whether Y shows RAM\[A\] (RAMA) rather than F.
    #[inline]
    pub const fn y_is_ram_a(self) -> bool {
        matches!(self, Self::RAMA)
    }

    /// Whether RAM0 and Q0 drive (the down shifts RAMQD and RAMD; Q0 drives in RAMD too).
    #[inline]
    pub const fn drives_lsb_pins(self) -> bool {
        matches!(self, Self::RAMQD | Self::RAMD)
    }

    /// Whether RAM3 and Q3 drive (the up shifts RAMQU and RAMU; Q3 drives in RAMU too).
    #[inline]
    pub const fn drives_msb_pins(self) -> bool {
        matches!(self, Self::RAMQU | Self::RAMU)
    }
}

/// The control inputs of one cycle: I8..I0 as the three fields, and the A and B addresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AluControl {
    /// I2..I0: the ALU sources.
    pub src: Source,
    /// I5..I3: the ALU function.
    pub func: Function,
    /// I8..I6: the destination.
    pub dst: Destination,
    /// The A address (read only). Only the low four bits are used.
    pub a: u8,
    /// The B address (read, and written at the edge). Only the low four bits are used.
    pub b: u8,
}

impl AluControl {
    /// A control word from its parts.
    #[inline]
    pub const fn new(src: Source, func: Function, dst: Destination, a: u8, b: u8) -> Self {
        Self {
            src,
            func,
            dst,
            a,
            b,
        }
    }

    /// The A address as a RAM index (its low four bits).
    #[inline]
    pub const fn a_index(&self) -> usize {
        (self.a & 15) as usize
    }

    /// The B address as a RAM index (its low four bits).
    #[inline]
    pub const fn b_index(&self) -> usize {
        (self.b & 15) as usize
    }
}

/// The state of one three-state shift pin (RAM0, RAM3, Q0 or Q3) during a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum ShiftPin {
    /// The driver is off and the pin is an input ("Z" or "in" in Fig. 5).
    #[default]
    HighZ,
    /// The ALU drives the pin with this level (`true` = HIGH).
    Drive(bool),
}

impl ShiftPin {
    /// `Drive(level)` when `drive`, else `HighZ`.
    #[inline]
    pub const fn driven_if(drive: bool, level: bool) -> Self {
        if drive {
            Self::Drive(level)
        } else {
            Self::HighZ
        }
    }

    /// The level the ALU drives, or `None` when the pin is an input.
    #[inline]
    pub const fn level(self) -> Option<bool> {
        match self {
            Self::Drive(level) => Some(level),
            Self::HighZ => None,
        }
    }

    /// Whether the driver is off, so the pin is an input.
    #[inline]
    pub const fn is_input(self) -> bool {
        matches!(self, Self::HighZ)
    }
}

/// The four shift pins of a slice, or the word-end pins of a word: RAM0 and Q0 of slice 0,
/// RAM3 and Q3 of the MSB slice (the board's RAMmsb and Qmsb).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ShiftPins {
    /// RAM0: the RAM shifter's LSB end. Drives F0 in RAMQD and RAMD.
    pub ram0: ShiftPin,
    /// RAM3 (RAMmsb of a word): the RAM shifter's MSB end. Drives the MSB of F in RAMQU and RAMU.
    pub ram3: ShiftPin,
    /// Q0: the Q shifter's LSB end. Drives Q0 in RAMQD and RAMD.
    pub q0: ShiftPin,
    /// Q3 (Qmsb of a word): the Q shifter's MSB end. Drives the MSB of Q in RAMQU and RAMU.
    pub q3: ShiftPin,
}

impl ShiftPins {
    /// The pins for a destination, given the LSB and MSB of F and of Q.
    #[inline]
    pub const fn for_destination(
        dst: Destination,
        f_lsb: bool,
        f_msb: bool,
        q_lsb: bool,
        q_msb: bool,
    ) -> Self {
        let down = dst.drives_lsb_pins();
        let up = dst.drives_msb_pins();
        Self {
            ram0: ShiftPin::driven_if(down, f_lsb),
            ram3: ShiftPin::driven_if(up, f_msb),
            q0: ShiftPin::driven_if(down, q_lsb),
            q3: ShiftPin::driven_if(up, q_msb),
        }
    }
}

/// The levels the board drives into the shift pins at the edge (`true` = HIGH).
///
/// A level only matters while its pin is an input and the destination shifts in from it
/// (RAM3 and Q3 in the down shifts, RAM0 and Q0 in the up shifts); otherwise it is ignored.
/// For a word these are the word-end pins. The default is all LOW (a logical shift).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ShiftInputs {
    /// Into RAM0: the new bit 0 of RAM\[B\] in RAMQU and RAMU.
    pub ram0: bool,
    /// Into RAM3 (RAMmsb): the new MSB of RAM\[B\] in RAMQD and RAMD.
    pub ram3: bool,
    /// Into Q0: the new bit 0 of Q in RAMQU.
    pub q0: bool,
    /// Into Q3 (Qmsb): the new MSB of Q in RAMQD.
    pub q3: bool,
}

impl ShiftInputs {
    /// Every pin LOW: zeros shift in.
    pub const LOW: Self = Self::all(false);

    /// Every pin at `level`.
    #[inline]
    pub const fn all(level: bool) -> Self {
        Self {
            ram0: level,
            ram3: level,
            q0: level,
            q3: level,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The slice ALU
// ---------------------------------------------------------------------------------------------

/// The ALU outputs of one slice: F and the flag pins (\[DS01\] Fig. 9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct AluResult {
    /// F3..F0.
    pub f: u8,
    /// Cn+4, the carry out (active HIGH; after a subtraction HIGH means no borrow).
    pub cn4: bool,
    /// OVR.
    pub ovr: bool,
    /// /P, the active-LOW carry propagate output for the Am2902.
    pub p_bar: bool,
    /// /G, the active-LOW carry generate output for the Am2902.
    pub g_bar: bool,
    /// F3, the MSB of F.
    pub f3: bool,
    /// F=0: `true` when F3..F0 are all zero (the open-collector output released).
    pub f_zero: bool,
}

/// The slice's ALU: F and the flags for `func` on R, S (low four bits used) and carry in Cn.
///
/// The operands are first complemented as the function implies (R for SUBR, NOTRS and EXOR,
/// S for SUBS); then Pi = Ri + Si and Gi = Ri·Si, and the flags follow Fig. 9 row by row.
/// The carry chains are computed here with nibble additions, which the tests check against the
/// printed sum-of-products equations.
pub const fn alu(func: Function, r: u8, s: u8, cn: bool) -> AluResult {
    let (r, s) = (r & 15, s & 15);
    let (r, s) = match func {
        Function::SUBR | Function::NOTRS | Function::EXOR => (!r & 15, s),
        Function::SUBS => (r, !s & 15),
        _ => (r, s),
    };
    let p = r | s;
    let g = r & s;
    let all_p = p == 15; // P3P2P1P0
    let any_g = g != 0; // G3+G2+G1+G0
    let c = cn as u8;
    let (f, cn4, ovr, p_bar, g_bar) = match func {
        Function::ADD | Function::SUBR | Function::SUBS => {
            let sum = r + s + c;
            let c4 = sum >> 4 != 0;
            let c3 = (r ^ s ^ sum) & 8 != 0; // the carry into bit 3
            // G3+P3G2+P3P2G1+P3P2P1G0 is the carry out of R+S with no carry in.
            let generate = r + s > 15;
            (sum & 15, c4, c3 != c4, !all_p, !generate)
        }
        Function::OR => {
            let carry = !all_p || cn;
            (p, carry, carry, false, all_p)
        }
        Function::AND | Function::NOTRS => {
            let carry = any_g || cn;
            (g, carry, carry, false, !any_g)
        }
        Function::EXOR | Function::EXNOR => {
            // With R complemented for EXOR, both are F = not(R xor S).
            let f = !(r ^ s) & 15;
            // G3+P3G2+P3P2G1: the carry out of bits 3..1 with no carry into bit 1.
            let upper = (r & 14) + (s & 14) > 15;
            // G3+P3G2+P3P2G1+P3P2P1P0: the carry out of R+S+1.
            let generate_with_one = r + s + 1 > 15;
            let carry = !(upper || (all_p && (g & 1 != 0 || !cn)));
            // OVR's two brackets are the carries into and out of bit 3 of not R + not S + Cn.
            let (nr, ns) = (!r & 15, !s & 15);
            let sum = nr + ns + c;
            let ovr = ((nr ^ ns ^ sum) & 8 != 0) != (sum >> 4 != 0);
            (f, carry, ovr, any_g, generate_with_one)
        }
    };
    AluResult {
        f,
        cn4,
        ovr,
        p_bar,
        g_bar,
        f3: f & 8 != 0,
        f_zero: f == 0,
    }
}

// ---------------------------------------------------------------------------------------------
// The Am2902
// ---------------------------------------------------------------------------------------------

/// The outputs of an Am2902 carry-lookahead generator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Am2902Outputs {
    /// Cn+x = G0 + P0·Cn, the carry into the second slice.
    pub cn_x: bool,
    /// Cn+y = G1 + P1G0 + P1P0·Cn, the carry into the third slice.
    pub cn_y: bool,
    /// Cn+z = G2 + P2G1 + P2P1G0 + P2P1P0·Cn, the carry into the fourth slice.
    pub cn_z: bool,
    /// The group /P = not(P3P2P1P0), active LOW.
    pub p_bar: bool,
    /// The group /G = not(G3 + P3G2 + P3P2G1 + P3P2P1G0), active LOW.
    pub g_bar: bool,
}

/// The Am2902 (a 74S182): the carries into slices 1..3 of a group of four and the group's
/// propagate and generate, from carry in `cn` and the slices' active-LOW /P0../P3 and /G0../G3.
pub const fn am2902(cn: bool, p_bar: [bool; 4], g_bar: [bool; 4]) -> Am2902Outputs {
    let [p0, p1, p2, p3] = [!p_bar[0], !p_bar[1], !p_bar[2], !p_bar[3]];
    let [g0, g1, g2, g3] = [!g_bar[0], !g_bar[1], !g_bar[2], !g_bar[3]];
    Am2902Outputs {
        cn_x: g0 || (p0 && cn),
        cn_y: g1 || (p1 && g0) || (p1 && p0 && cn),
        cn_z: g2 || (p2 && g1) || (p2 && p1 && g0) || (p2 && p1 && p0 && cn),
        p_bar: !(p3 && p2 && p1 && p0),
        g_bar: !(g3 || (p3 && g2) || (p3 && p2 && g1) || (p3 && p2 && p1 && g0)),
    }
}

// ---------------------------------------------------------------------------------------------
// One slice
// ---------------------------------------------------------------------------------------------

/// The outputs of one slice in one cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct SliceOutputs {
    /// Y3..Y0: RAM\[A\] under RAMA, else F.
    pub y: u8,
    /// F and the flag pins.
    pub alu: AluResult,
    /// RAM0, RAM3, Q0, Q3: driven or inputs.
    pub shift: ShiftPins,
}

/// One Am2901: the 16x4 two-port RAM and the Q register, with the combinational datapath
/// around them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Am2901 {
    ram: [u8; REGISTERS],
    q: u8,
}

impl Am2901 {
    /// A slice with RAM and Q at 0 (the chip's power-on state is undefined).
    pub const fn new() -> Self {
        Self {
            ram: [0; REGISTERS],
            q: 0,
        }
    }

    /// RAM word `reg` (its low four bits select it).
    #[inline]
    pub const fn ram(&self, reg: u8) -> u8 {
        self.ram[(reg & 15) as usize]
    }

    /// Sets RAM word `reg` (low four bits) to the low four bits of `value`.
    #[inline]
    pub const fn set_ram(&mut self, reg: u8, value: u8) {
        self.ram[(reg & 15) as usize] = value & 15;
    }

    /// All sixteen RAM words.
    #[inline]
    pub const fn registers(&self) -> &[u8; REGISTERS] {
        &self.ram
    }

    /// The Q register.
    #[inline]
    pub const fn q(&self) -> u8 {
        self.q
    }

    /// Sets Q to the low four bits of `value`.
    #[inline]
    pub const fn set_q(&mut self, value: u8) {
        self.q = value & 15;
    }

    /// The ALU operands (R, S) for this control word and D (low four bits).
    #[inline]
    pub const fn operands(&self, ctl: &AluControl, d: u8) -> (u8, u8) {
        let (r, s) = ctl.src.select(
            self.ram[ctl.a_index()] as u32,
            self.ram[ctl.b_index()] as u32,
            self.q as u32,
            (d & 15) as u32,
        );
        (r as u8, s as u8)
    }

    /// The shift pins for destination `dst` when the ALU output is `f` (low four bits used).
    #[inline]
    pub const fn shift_pins(&self, dst: Destination, f: u8) -> ShiftPins {
        ShiftPins::for_destination(
            dst,
            f & 1 != 0,
            f & 8 != 0,
            self.q & 1 != 0,
            self.q & 8 != 0,
        )
    }

    /// The combinational outputs for the state before the edge, D (low four bits) and Cn.
    pub const fn evaluate(&self, ctl: &AluControl, d: u8, cn: bool) -> SliceOutputs {
        let (r, s) = self.operands(ctl, d);
        let alu = alu(ctl.func, r, s, cn);
        let y = if ctl.dst.y_is_ram_a() {
            self.ram[ctl.a_index()]
        } else {
            alu.f
        };
        SliceOutputs {
            y,
            alu,
            shift: self.shift_pins(ctl.dst, alu.f),
        }
    }

    /// The clock edge: RAM\[B\] and Q load what `ctl.dst` selects, from `out.alu.f` (the
    /// [`evaluate`](Self::evaluate) result of this cycle) and the levels on the shift pins.
    pub const fn clock(&mut self, ctl: &AluControl, out: &SliceOutputs, shift_in: ShiftInputs) {
        self.load(ctl, out.alu.f, shift_in);
    }

    /// The edge with F given directly; `pins` are the levels seen on the pins that are inputs.
    const fn load(&mut self, ctl: &AluControl, f: u8, pins: ShiftInputs) {
        let f = f & 15;
        let b = ctl.b_index();
        self.ram[b] = match ctl.dst.ram_load() {
            Load::Hold => self.ram[b],
            Load::F => f,
            Load::ShiftDown => ((pins.ram3 as u8) << 3) | (f >> 1),
            Load::ShiftUp => ((f << 1) & 15) | pins.ram0 as u8,
        };
        self.q = match ctl.dst.q_load() {
            Load::Hold => self.q,
            Load::F => f,
            Load::ShiftDown => ((pins.q3 as u8) << 3) | (self.q >> 1),
            Load::ShiftUp => ((self.q << 1) & 15) | pins.q0 as u8,
        };
    }
}

// ---------------------------------------------------------------------------------------------
// Words
// ---------------------------------------------------------------------------------------------

/// A word width that is not 1 to 8 slices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Error)]
pub enum WidthError {
    /// The width in bits is not a multiple of 4 from 4 to 32.
    #[error("an Am2901 word is 4 to 32 bits in steps of 4, not {0} bits")]
    Bits(u32),
    /// The slice count is not 1 to 8.
    #[error("an Am2901 word is 1 to 8 slices, not {0}")]
    Slices(usize),
}

/// The width of an Am2901 word: 1 to 8 slices, 4 to 32 bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Width {
    slices: u8,
}

impl Width {
    /// Every width, 4 to 32 bits.
    pub const ALL: [Width; MAX_SLICES] = {
        let mut all = [Width { slices: 1 }; MAX_SLICES];
        let mut k = 0;
        while k < MAX_SLICES {
            all[k] = Width {
                slices: k as u8 + 1,
            };
            k += 1;
        }
        all
    };

    /// The width of `bits` bits, a multiple of 4 from 4 to 32.
    pub const fn new(bits: u32) -> Result<Self, WidthError> {
        if bits >= 4 && bits <= 32 && bits % 4 == 0 {
            Ok(Self {
                slices: (bits / 4) as u8,
            })
        } else {
            Err(WidthError::Bits(bits))
        }
    }

    /// The width of `slices` slices, 1 to 8.
    pub const fn from_slices(slices: usize) -> Result<Self, WidthError> {
        if slices >= 1 && slices <= MAX_SLICES {
            Ok(Self {
                slices: slices as u8,
            })
        } else {
            Err(WidthError::Slices(slices))
        }
    }

    /// The number of bits, 4 to 32.
    #[inline]
    pub const fn bits(self) -> u32 {
        self.slices as u32 * 4
    }

    /// The number of slices, 1 to 8.
    #[inline]
    pub const fn slices(self) -> usize {
        self.slices as usize
    }

    /// The word's bits set: 0xF for 4 bits, 0xFFFF_FFFF for 32.
    #[inline]
    pub const fn mask(self) -> u32 {
        u32::MAX >> (32 - self.bits())
    }

    /// The index of the MSB: 3 for 4 bits, 31 for 32.
    #[inline]
    pub const fn msb(self) -> u32 {
        self.bits() - 1
    }
}

impl core::fmt::Display for Width {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} bits", self.bits())
    }
}

/// The word's status flags, as the board's status register latches them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct AluFlags {
    /// C: Cn+4 of the MSB slice.
    pub c: bool,
    /// V: OVR of the MSB slice.
    pub v: bool,
    /// N: F3 of the MSB slice, the MSB of F (not of Y).
    pub n: bool,
    /// Z: F=0 of all slices wire-ANDed; F is zero (also under RAMA, whatever Y shows).
    pub z: bool,
}

/// The outputs of a word in one cycle, the same for [`SliceWord`] and [`FastAlu`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct AluOutputs {
    /// Y: RAM\[A\] under RAMA, else F (the low `width` bits).
    pub y: u32,
    /// F, the ALU output (the low `width` bits).
    pub f: u32,
    /// C, V, N, Z.
    pub flags: AluFlags,
    /// The word-end shift pins: RAM0 and Q0 of slice 0, RAM3 and Q3 of the MSB slice.
    pub shift: ShiftPins,
}

/// An Am2901 word the emulator can run: [`SliceWord`] (the reference) or [`FastAlu`] (fast).
///
/// A cycle is [`evaluate`](Self::evaluate), then the board's shift linkage, then
/// [`clock`](Self::clock); [`step`](Self::step) does all three.
pub trait AluModel {
    /// The word width.
    fn width(&self) -> Width;
    /// The combinational outputs for the state before the edge, D (masked to the width) and the
    /// carry into slice 0.
    fn evaluate(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs;
    /// The clock edge: RAM\[B\] and Q load what `ctl.dst` selects, from `out.f` (this cycle's
    /// [`evaluate`](Self::evaluate) result) and the levels on the word-end pins that are inputs.
    fn clock(&mut self, ctl: &AluControl, out: &AluOutputs, shift_in: ShiftInputs);
    /// RAM word `reg` (its low four bits select it).
    fn ram(&self, reg: u8) -> u32;
    /// Sets RAM word `reg` (low four bits) to `value` masked to the width.
    fn set_ram(&mut self, reg: u8, value: u32);
    /// The Q register.
    fn q(&self) -> u32;
    /// Sets Q to `value` masked to the width.
    fn set_q(&mut self, value: u32);

    /// One whole cycle: evaluate, ask `linkage` for the shift inputs given the outputs (the
    /// board's shift multiplexers), clock. Returns the outputs before the edge.
    #[inline]
    fn step(
        &mut self,
        ctl: &AluControl,
        d: u32,
        cn: bool,
        linkage: impl FnOnce(&AluOutputs) -> ShiftInputs,
    ) -> AluOutputs
    where
        Self: Sized,
    {
        let out = self.evaluate(ctl, d, cn);
        let shift_in = linkage(&out);
        self.clock(ctl, &out, shift_in);
        out
    }
}

/// How the carry reaches slices 1..N-1 of a [`SliceWord`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum CarryMode {
    /// Cn(k+1) = Cn+4(k).
    #[default]
    Ripple,
    /// Am2902 lookahead from the slices' /P, /G: one Am2902 up to four slices, two levels
    /// (three Am2902s) above.
    Lookahead,
}

/// The outputs of a [`SliceWord`] with every slice's own outputs, for tracing and tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct SliceWordOutputs {
    /// The word's outputs.
    pub word: AluOutputs,
    /// Each slice's outputs, slice 0 first; entries from [`Width::slices`] on are left at
    /// their defaults.
    pub slices: [SliceOutputs; MAX_SLICES],
    /// The carry into each slice (the carry into slice 0 is Cn); entries from
    /// [`Width::slices`] on are `false`.
    pub carry_in: [bool; MAX_SLICES],
}

/// N Am2901s wired as on a board: slice k holds bits 4k+3..4k, shared I, A, B and CP,
/// RAM3(k)-RAM0(k+1) and Q3(k)-Q0(k+1), the carry by ripple or Am2902 lookahead.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SliceWord {
    slices: [Am2901; MAX_SLICES],
    width: Width,
    carry: CarryMode,
}

/// The level on a net between two shift pins: the driven level, or HIGH (an open TTL input)
/// when neither drives. Both never drive: the slices share I8..I6.
#[inline]
const fn net_level(lower: ShiftPin, upper: ShiftPin) -> bool {
    match (lower, upper) {
        (ShiftPin::Drive(level), _) | (ShiftPin::HighZ, ShiftPin::Drive(level)) => level,
        (ShiftPin::HighZ, ShiftPin::HighZ) => true,
    }
}

/// The carry into each of eight slices through Am2902s: one for slices 0..3, a second level
/// for the carry into slice 4, one for slices 4..7.
fn lookahead_carries(
    cn: bool,
    p_bar: &[bool; MAX_SLICES],
    g_bar: &[bool; MAX_SLICES],
) -> [bool; MAX_SLICES] {
    let low = am2902(
        cn,
        [p_bar[0], p_bar[1], p_bar[2], p_bar[3]],
        [g_bar[0], g_bar[1], g_bar[2], g_bar[3]],
    );
    let second_level = am2902(
        cn,
        [low.p_bar, true, true, true],
        [low.g_bar, true, true, true],
    );
    let c4 = second_level.cn_x;
    let high = am2902(
        c4,
        [p_bar[4], p_bar[5], p_bar[6], p_bar[7]],
        [g_bar[4], g_bar[5], g_bar[6], g_bar[7]],
    );
    [
        cn, low.cn_x, low.cn_y, low.cn_z, c4, high.cn_x, high.cn_y, high.cn_z,
    ]
}

impl SliceWord {
    /// A word of `width`, carry by `carry`, every slice at RAM = Q = 0.
    pub const fn new(width: Width, carry: CarryMode) -> Self {
        Self {
            slices: [Am2901::new(); MAX_SLICES],
            width,
            carry,
        }
    }

    /// The word width.
    #[inline]
    pub const fn width(&self) -> Width {
        self.width
    }

    /// The carry arrangement.
    #[inline]
    pub const fn carry(&self) -> CarryMode {
        self.carry
    }

    /// The slices in use, slice 0 (bits 3..0) first.
    #[inline]
    pub fn slices(&self) -> &[Am2901] {
        &self.slices[..self.width.slices()]
    }

    /// RAM word `reg` (its low four bits select it), gathered from the slices.
    pub fn ram(&self, reg: u8) -> u32 {
        self.gather(|slice| slice.ram(reg))
    }

    /// Sets RAM word `reg` (low four bits) to `value` masked to the width.
    pub fn set_ram(&mut self, reg: u8, value: u32) {
        for (k, slice) in self.slices.iter_mut().take(self.width.slices()).enumerate() {
            slice.set_ram(reg, (value >> (4 * k)) as u8);
        }
    }

    /// The Q register, gathered from the slices.
    pub fn q(&self) -> u32 {
        self.gather(Am2901::q)
    }

    /// Sets Q to `value` masked to the width.
    pub fn set_q(&mut self, value: u32) {
        for (k, slice) in self.slices.iter_mut().take(self.width.slices()).enumerate() {
            slice.set_q((value >> (4 * k)) as u8);
        }
    }

    fn gather(&self, nibble: impl Fn(&Am2901) -> u8) -> u32 {
        self.slices()
            .iter()
            .enumerate()
            .fold(0, |word, (k, slice)| {
                word | u32::from(nibble(slice)) << (4 * k)
            })
    }

    /// The combinational outputs of the word.
    pub fn evaluate(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
        self.evaluate_slices(ctl, d, cn).word
    }

    /// The combinational outputs of the word and of each slice.
    pub fn evaluate_slices(&self, ctl: &AluControl, d: u32, cn: bool) -> SliceWordOutputs {
        let n = self.width.slices();
        let used = &self.slices[..n];
        let d_nibble = |k: usize| (d >> (4 * k)) as u8 & 15;
        let mut slices = [SliceOutputs::default(); MAX_SLICES];
        let mut carry_in = [false; MAX_SLICES];
        match self.carry {
            CarryMode::Ripple => {
                let mut carry = cn;
                for (k, slice) in used.iter().enumerate() {
                    carry_in[k] = carry;
                    slices[k] = slice.evaluate(ctl, d_nibble(k), carry);
                    carry = slices[k].alu.cn4;
                }
            }
            CarryMode::Lookahead => {
                // /P and /G do not depend on Cn, so the slices settle once the Am2902s have.
                let mut p_bar = [true; MAX_SLICES];
                let mut g_bar = [true; MAX_SLICES];
                for (k, slice) in used.iter().enumerate() {
                    let alu = slice.evaluate(ctl, d_nibble(k), false).alu;
                    p_bar[k] = alu.p_bar;
                    g_bar[k] = alu.g_bar;
                }
                carry_in[..n].copy_from_slice(&lookahead_carries(cn, &p_bar, &g_bar)[..n]);
                for (k, slice) in used.iter().enumerate() {
                    slices[k] = slice.evaluate(ctl, d_nibble(k), carry_in[k]);
                }
            }
        }
        let (lsb, msb) = (&slices[0], &slices[n - 1]);
        let mut y = 0;
        let mut f = 0;
        let mut z = true;
        for (k, slice) in slices[..n].iter().enumerate() {
            y |= u32::from(slice.y) << (4 * k);
            f |= u32::from(slice.alu.f) << (4 * k);
            z &= slice.alu.f_zero;
        }
        let word = AluOutputs {
            y,
            f,
            flags: AluFlags {
                c: msb.alu.cn4,
                v: msb.alu.ovr,
                n: msb.alu.f3,
                z,
            },
            shift: ShiftPins {
                ram0: lsb.shift.ram0,
                ram3: msb.shift.ram3,
                q0: lsb.shift.q0,
                q3: msb.shift.q3,
            },
        };
        SliceWordOutputs {
            word,
            slices,
            carry_in,
        }
    }

    /// The clock edge of every slice. Each slice sees on its shift pins what its neighbour
    /// drives, and at the word ends what `shift_in` gives.
    pub fn clock(&mut self, ctl: &AluControl, out: &AluOutputs, shift_in: ShiftInputs) {
        let n = self.width.slices();
        let f_nibble = |k: usize| (out.f >> (4 * k)) as u8 & 15;
        // Every pin from the state before the edge, before any slice loads.
        let mut pins = [ShiftPins::default(); MAX_SLICES];
        for (k, slice) in self.slices[..n].iter().enumerate() {
            pins[k] = slice.shift_pins(ctl.dst, f_nibble(k));
        }
        for k in 0..n {
            let levels = ShiftInputs {
                ram0: if k == 0 {
                    shift_in.ram0
                } else {
                    net_level(pins[k - 1].ram3, pins[k].ram0)
                },
                ram3: if k == n - 1 {
                    shift_in.ram3
                } else {
                    net_level(pins[k].ram3, pins[k + 1].ram0)
                },
                q0: if k == 0 {
                    shift_in.q0
                } else {
                    net_level(pins[k - 1].q3, pins[k].q0)
                },
                q3: if k == n - 1 {
                    shift_in.q3
                } else {
                    net_level(pins[k].q3, pins[k + 1].q0)
                },
            };
            self.slices[k].load(ctl, f_nibble(k), levels);
        }
    }
}

impl AluModel for SliceWord {
    fn width(&self) -> Width {
        self.width
    }
    fn evaluate(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
        SliceWord::evaluate(self, ctl, d, cn)
    }
    fn clock(&mut self, ctl: &AluControl, out: &AluOutputs, shift_in: ShiftInputs) {
        SliceWord::clock(self, ctl, out, shift_in);
    }
    fn ram(&self, reg: u8) -> u32 {
        SliceWord::ram(self, reg)
    }
    fn set_ram(&mut self, reg: u8, value: u32) {
        SliceWord::set_ram(self, reg, value);
    }
    fn q(&self) -> u32 {
        SliceWord::q(self)
    }
    fn set_q(&mut self, value: u32) {
        SliceWord::set_q(self, value);
    }
}

// ---------------------------------------------------------------------------------------------
// The fast word
// ---------------------------------------------------------------------------------------------

/// Per source, masks (0 or all ones) that pick R from the A word or D, and S from the A word,
/// the B word or Q (zero is no mask set): `[R from A, R from D, S from A, S from B, S from Q]`.
/// Masks rather than an index into an array of operands keep the words in registers, and no
/// source takes R from B or Q or S from D, which saves three masks.
const SOURCE_MASKS: [[u32; 5]; 8] = {
    const fn mask(on: bool) -> u32 {
        (on as u32).wrapping_neg()
    }
    let mut table = [[0; 5]; 8];
    let mut code = 0;
    while code < 8 {
        // Source::select on one-hot "words" tells where R and S come from.
        let (r, s) = Source::from_code(code as u8).select(1, 2, 4, 8);
        assert!(r & 0b0110 == 0 && s & 0b1000 == 0);
        table[code] = [
            mask(r & 1 != 0),
            mask(r & 8 != 0),
            mask(s & 1 != 0),
            mask(s & 2 != 0),
            mask(s & 4 != 0),
        ];
        code += 1;
    }
    table
};

/// How the fast path computes one function, as masks (0 or all ones) and flags: the one
/// description of the eight functions outside the bit-serial slice, which `FastAlu` and the
/// emulator's block compiler (`emu`'s `jit`) both compute from.
///
/// F = (sum & `take_sum`) | (((R ^ S) & `take_xor`) | (R & S & `take_and`)) ^ `flip`: the sum,
/// R | S (xor and and), R & S, or not(R ^ S) (xor, flipped).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FunctionRow {
    /// XORed into R before anything else: the complement the function implies.
    pub r_invert: u32,
    /// XORed into S before anything else.
    pub s_invert: u32,
    /// Selects the adder's sum into F.
    pub take_sum: u32,
    /// Selects R ^ S into F's logic part.
    pub take_xor: u32,
    /// Selects R & S into F's logic part.
    pub take_and: u32,
    /// XORed into the logic part.
    pub flip: u32,
    /// EXOR, EXNOR: the carry in and out of the adder are inverted (see `FastAlu::evaluate`).
    pub invert_carry: bool,
    /// OR, AND, NOTRS: C = V = (F differs from `logic_f_full`) or Cn.
    pub logic: bool,
    /// For the logic rule, F is compared to all ones (OR) or to zero (AND, NOTRS).
    pub logic_f_full: u32,
}

/// The [`FunctionRow`] of a function (of a 32-bit word; narrower words mask the result).
pub const fn function_row(func: Function) -> FunctionRow {
    const ONES: u32 = u32::MAX;
    let none = FunctionRow {
        r_invert: 0,
        s_invert: 0,
        take_sum: 0,
        take_xor: 0,
        take_and: 0,
        flip: 0,
        invert_carry: false,
        logic: false,
        logic_f_full: 0,
    };
    match func {
        Function::ADD => FunctionRow {
            take_sum: ONES,
            ..none
        },
        Function::SUBR => FunctionRow {
            r_invert: ONES,
            take_sum: ONES,
            ..none
        },
        Function::SUBS => FunctionRow {
            s_invert: ONES,
            take_sum: ONES,
            ..none
        },
        Function::OR => FunctionRow {
            take_xor: ONES,
            take_and: ONES,
            logic: true,
            logic_f_full: ONES,
            ..none
        },
        Function::AND => FunctionRow {
            take_and: ONES,
            logic: true,
            ..none
        },
        Function::NOTRS => FunctionRow {
            r_invert: ONES,
            take_and: ONES,
            logic: true,
            ..none
        },
        Function::EXOR => FunctionRow {
            r_invert: ONES,
            take_xor: ONES,
            flip: ONES,
            invert_carry: true,
            ..none
        },
        Function::EXNOR => FunctionRow {
            take_xor: ONES,
            flip: ONES,
            invert_carry: true,
            ..none
        },
    }
}

const FUNCTION_ROWS: [FunctionRow; 8] = {
    let mut rows = [function_row(Function::ADD); 8];
    let mut code = 0;
    while code < 8 {
        rows[code] = function_row(Function::from_code(code as u8));
        code += 1;
    }
    rows
};

/// An Am2901 word computed with whole-word integer arithmetic: the same Y, F, flags, shift
/// pins and register updates as a [`SliceWord`] of the same width, without a loop over slices.
///
/// Every method is total: no input panics or allocates. RAM words and Q always hold values
/// masked to the width.
///
/// ```
/// use isa::am2901::{AluControl, AluModel, Destination, FastAlu, Function, ShiftInputs, Source, Width};
///
/// let mut alu = FastAlu::new(Width::new(16).unwrap());
/// alu.set_ram(1, 0x8001);
/// // RAM[1] <- (RAM[1] + 0) / 2, arithmetic shift: the sign goes in at RAM15.
/// let ctl = AluControl::new(Source::ZB, Function::ADD, Destination::RAMD, 0, 1);
/// let out = alu.step(&ctl, 0, false, |out| ShiftInputs { ram3: out.flags.n ^ out.flags.v, ..ShiftInputs::LOW });
/// assert_eq!(out.y, 0x8001);
/// assert_eq!(out.shift.ram0.level(), Some(true)); // F0 leaves at RAM0
/// assert_eq!(alu.ram(1), 0xC000);
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FastAlu {
    ram: [u32; REGISTERS],
    q: u32,
    width: Width,
    mask: u32,
    bits: u32,
    msb: u32,
}

impl FastAlu {
    /// A word of `width` with RAM and Q at 0.
    pub const fn new(width: Width) -> Self {
        Self {
            ram: [0; REGISTERS],
            q: 0,
            width,
            mask: width.mask(),
            bits: width.bits(),
            msb: width.msb(),
        }
    }

    /// The word width.
    #[inline]
    pub const fn width(&self) -> Width {
        self.width
    }

    /// RAM word `reg` (its low four bits select it).
    #[inline]
    pub const fn ram(&self, reg: u8) -> u32 {
        self.ram[(reg & 15) as usize]
    }

    /// Sets RAM word `reg` (low four bits) to `value` masked to the width.
    #[inline]
    pub const fn set_ram(&mut self, reg: u8, value: u32) {
        self.ram[(reg & 15) as usize] = value & self.mask;
    }

    /// All sixteen RAM words.
    #[inline]
    pub const fn registers(&self) -> &[u32; REGISTERS] {
        &self.ram
    }

    /// The Q register.
    #[inline]
    pub const fn q(&self) -> u32 {
        self.q
    }

    /// Sets Q to `value` masked to the width.
    #[inline]
    pub const fn set_q(&mut self, value: u32) {
        self.q = value & self.mask;
    }

    /// RAM and Q of a 32-bit word, for a caller that computes on them in place (the emulator's
    /// compiled blocks): every `u32` is in range at that width, so any value it stores keeps the
    /// invariant. `None` for narrower words.
    #[inline]
    pub fn words_mut_32(&mut self) -> Option<(&mut [u32; REGISTERS], &mut u32)> {
        if self.bits == 32 {
            Some((&mut self.ram, &mut self.q))
        } else {
            None
        }
    }

    /// The combinational outputs for the state before the edge, D (masked to the width) and the
    /// carry into slice 0.
    ///
    /// F is R+S+Cn (with R or S complemented), R|S, R&S or not(R^S), with R complemented for
    /// NOTRS and EXOR. The flags are Fig. 9's, carried across slices, in closed form:
    ///
    /// * ADD, SUBR, SUBS: with W = R + S + Cn, C is the carry out of the MSB and V is C xor the
    ///   carry into the MSB (C3 xor C4 of the MSB slice).
    /// * OR: every slice has P = 1 and G = not(P3P2P1P0), so C = (F != all ones) + Cn; V = C.
    /// * AND, NOTRS: P = 1 and G = G3+G2+G1+G0, so C = (F != 0) + Cn; V = C.
    /// * EXOR, EXNOR: a slice propagates its carry in exactly when R = not S in it (F nibble 0)
    ///   and otherwise puts out not(carry of the nibble sum R+S). A nibble that is not R = not S
    ///   sums to anything but 15, so its carry out in a word sum does not depend on its carry
    ///   in. Both together give C = not(carry out of W), W = R + S + not Cn. OVR's brackets are
    ///   the carries into and out of bit 3 of not R + not S + Cn(msb slice); complementing all
    ///   inputs of an adder complements all its carries, so V is again the overflow of W.
    #[inline]
    pub fn evaluate(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
        self.evaluate_in(ctl, d, cn, self.mask, self.bits, self.msb)
    }

    /// [`evaluate`](Self::evaluate) with the width a constant, `BITS` (4 to 32 in steps of 4,
    /// checked at compile time), so the compiler folds the width's mask, carry-out bit and MSB
    /// into the code: for a caller that knows its width when it is built (the emulator's
    /// kernels for the 32-bit board). For a word of `BITS` bits the result is
    /// [`evaluate`](Self::evaluate)'s. The width is not checked at run time (that would cost
    /// what the constant saves): on a word of another width this computes a `BITS`-bit word on
    /// the same registers, which is still total, and [`clock_bits`](Self::clock_bits) keeps
    /// the registers masked to the word's own width.
    #[inline]
    pub fn evaluate_bits<const BITS: u32>(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
        const { assert!(BITS >= 4 && BITS <= 32 && BITS % 4 == 0) };
        self.evaluate_in(ctl, d, cn, u32::MAX >> (32 - BITS), BITS, BITS - 1)
    }

    /// `evaluate` for a width given as its mask, bit count and MSB index.
    #[inline(always)]
    fn evaluate_in(
        &self,
        ctl: &AluControl,
        d: u32,
        cn: bool,
        mask: u32,
        bits: u32,
        msb: u32,
    ) -> AluOutputs {
        let a = self.ram[ctl.a_index()];
        let b = self.ram[ctl.b_index()];
        let [r_a, r_d, s_a, s_b, s_q] = SOURCE_MASKS[ctl.src as usize & 7];
        let row = &FUNCTION_ROWS[ctl.func as usize & 7];
        let r = (((a & r_a) | (d & r_d)) ^ row.r_invert) & mask;
        let s = (((a & s_a) | (b & s_b) | (self.q & s_q)) ^ row.s_invert) & mask;

        let carry_in = cn ^ row.invert_carry;
        let sum = u64::from(r) + u64::from(s) + u64::from(carry_in);
        let carry_out = (sum >> bits) & 1 != 0;
        let carry_into_msb = ((r ^ s ^ sum as u32) >> msb) & 1 != 0;

        let f = ((sum as u32 & row.take_sum)
            | ((((r ^ s) & row.take_xor) | (r & s & row.take_and)) ^ row.flip))
            & mask;

        let logic_carry = f != (row.logic_f_full & mask) || cn;
        let adder_carry = carry_out ^ row.invert_carry;
        let adder_overflow = carry_out ^ carry_into_msb;
        let c = (row.logic & logic_carry) | (!row.logic & adder_carry);
        let v = (row.logic & logic_carry) | (!row.logic & adder_overflow);

        let y_from_a = if ctl.dst.y_is_ram_a() { mask } else { 0 };
        let y = (a & y_from_a) | (f & !y_from_a);
        let f_msb = (f >> msb) & 1 != 0;
        AluOutputs {
            y,
            f,
            flags: AluFlags {
                c,
                v,
                n: f_msb,
                z: f == 0,
            },
            shift: ShiftPins::for_destination(
                ctl.dst,
                f & 1 != 0,
                f_msb,
                self.q & 1 != 0,
                (self.q >> msb) & 1 != 0,
            ),
        }
    }

    /// The clock edge: RAM\[B\] and Q load what `ctl.dst` selects, from `out.f` (masked to the
    /// width; this cycle's [`evaluate`](Self::evaluate) result) and the word-end shift inputs.
    #[inline]
    pub fn clock(&mut self, ctl: &AluControl, out: &AluOutputs, shift_in: ShiftInputs) {
        self.clock_in(ctl, out, shift_in, self.mask, self.bits);
    }

    /// [`clock`](Self::clock) with the width a constant, as
    /// [`evaluate_bits`](Self::evaluate_bits): for a word of `BITS` bits the same edge. What it
    /// writes is also masked to the word's own width, so RAM and Q stay in range whatever
    /// `BITS` is (one mask of the word's, not three, and no variable shift).
    #[inline]
    pub fn clock_bits<const BITS: u32>(
        &mut self,
        ctl: &AluControl,
        out: &AluOutputs,
        shift_in: ShiftInputs,
    ) {
        const { assert!(BITS >= 4 && BITS <= 32 && BITS % 4 == 0) };
        let own = self.mask;
        self.clock_in(ctl, out, shift_in, u32::MAX >> (32 - BITS), BITS);
        let b = ctl.b_index();
        self.ram[b] &= own;
        self.q &= own;
    }

    /// `clock` for a width given as its mask and bit count.
    #[inline(always)]
    fn clock_in(
        &mut self,
        ctl: &AluControl,
        out: &AluOutputs,
        shift_in: ShiftInputs,
        mask: u32,
        bits: u32,
    ) {
        let f = out.f & mask;
        let b = ctl.b_index();
        let row = &LOAD_ROWS[ctl.dst as usize & 7];
        let extend = |word: u32, msb_in: bool, lsb_in: bool| {
            (u64::from(msb_in) << (bits + 1)) | (u64::from(word) << 1) | u64::from(lsb_in)
        };
        let ram = (extend(f, shift_in.ram3, shift_in.ram0) >> row.ram_shift) as u32 & mask;
        self.ram[b] = (ram & row.ram_write) | (self.ram[b] & !row.ram_write);
        let q = (extend(self.q, shift_in.q3, shift_in.q0) >> row.q_shift) as u32 & mask;
        self.q = (f & row.q_from_f) | (q & !row.q_from_f);
    }
}

/// How the fast path loads a register at the edge, per destination.
///
/// The source word (F for RAM\[B\], Q or F for Q) is extended by one bit at each end,
/// {MSB shift input, word, LSB shift input}, and shifted right by `shift` and masked: 1 gives
/// the word itself, 2 the word shifted down with the MSB input on top, 0 the word shifted up
/// with the LSB input at bit 0. One variable shift instead of a choice among three words; the
/// destination changes from one microword to the next and a jump on it would be mispredicted.
#[derive(Clone, Copy)]
struct LoadRow {
    /// RAM\[B\]: the shift of {RAM3in, F, RAM0in}, and whether RAM\[B\] is written at all.
    ram_shift: u32,
    ram_write: u32,
    /// Q: the shift of {Q3in, Q, Q0in} (1 holds Q), or F itself (QREG).
    q_shift: u32,
    q_from_f: u32,
}

const fn load_shift(load: Load) -> u32 {
    match load {
        Load::ShiftUp => 0,
        Load::Hold | Load::F => 1,
        Load::ShiftDown => 2,
    }
}

const LOAD_ROWS: [LoadRow; 8] = {
    let mut table = [LoadRow {
        ram_shift: 1,
        ram_write: 0,
        q_shift: 1,
        q_from_f: 0,
    }; 8];
    let mut code = 0;
    while code < 8 {
        let dst = Destination::from_code(code as u8);
        let ram = dst.ram_load();
        let q = dst.q_load();
        table[code] = LoadRow {
            ram_shift: load_shift(ram),
            ram_write: ((ram as u32 != Load::Hold as u32) as u32).wrapping_neg(),
            q_shift: load_shift(q),
            q_from_f: ((q as u32 == Load::F as u32) as u32).wrapping_neg(),
        };
        code += 1;
    }
    table
};

impl AluModel for FastAlu {
    #[inline]
    fn width(&self) -> Width {
        self.width
    }
    #[inline]
    fn evaluate(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
        FastAlu::evaluate(self, ctl, d, cn)
    }
    #[inline]
    fn clock(&mut self, ctl: &AluControl, out: &AluOutputs, shift_in: ShiftInputs) {
        FastAlu::clock(self, ctl, out, shift_in);
    }
    #[inline]
    fn ram(&self, reg: u8) -> u32 {
        FastAlu::ram(self, reg)
    }
    #[inline]
    fn set_ram(&mut self, reg: u8, value: u32) {
        FastAlu::set_ram(self, reg, value);
    }
    #[inline]
    fn q(&self) -> u32 {
        FastAlu::q(self)
    }
    #[inline]
    fn set_q(&mut self, value: u32) {
        FastAlu::set_q(self, value);
    }
}
