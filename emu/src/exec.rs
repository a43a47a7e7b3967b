//! The executable form of a microword: decoded once at load into resolved enums, a precomputed
//! D constant and flags of what the word touches, so the hot loop does no decoding and skips
//! every block the word leaves alone.

use isa::am2901::{AluControl, Destination};
use isa::am2910::{Instruction, RegisterOp, StackOp, YSource};
use isa::machine::{LiveConditions, StatusRegister, condition};
use isa::microword::{
    AngleSel, Condition, DSource, Decoded, Joint, Lever, Linkage, Polarity, Quarter, Sign,
    StatusLoad, StepMode, Strobe, YDest,
};

/// Flag bits of an [`Op`].
pub(crate) mod touch {
    /// The fast loop leaves this word to the full step (host-visible effects other than the
    /// strobe, Y-bus destinations other than SCR and TACK, the mailbox, JMAP).
    pub const SLOW: u16 = 1 << 0;
    /// Nothing is programmed here: fetching it is a fault.
    pub const UNPROGRAMMED: u16 = 1 << 1;
    /// A breakpoint is set here.
    pub const BREAK: u16 = 1 << 2;
    /// `sl=LOAD`: the status register loads this cycle's flags.
    pub const STATUS: u16 = 1 << 3;
    /// A shift destination: the linkage feeds the open ends.
    pub const SHIFT: u16 = 1 << 4;
    /// The step former's error or lever latch of a joint changes.
    pub const STEP_FORMER: u16 = 1 << 5;
    /// A table lookup starts (`tab != 0`).
    pub const TABLE: u16 = 1 << 6;
    /// The condition reads a live input (timer, mailbox, angle unit, stop request).
    pub const LIVE_CONDITION: u16 = 1 << 7;
    /// The shift linkage needs the ALU flags (the true sign for ARITH and DARITH).
    pub const SHIFT_SIGN: u16 = 1 << 8;
    /// `ydst=SCR`: the scratchpad word at `imm` loads Y.
    pub const SCRATCH_WRITE: u16 = 1 << 9;
    /// D comes from a block (TAB, ANG, STEPS, SCR), not from the word.
    pub const D_BLOCK: u16 = 1 << 10;
    /// An observer marks this address (`mark`): the word starts a block of its own.
    pub const MARK: u16 = 1 << 11;
    /// `ydst=TACK` (the timer's tick flip-flop clears) or `stb=STEP` (the step strobe: the
    /// angle counters count, the host is called): board effects the fast loop runs itself.
    pub const BOARD: u16 = 1 << 12;
    /// Words the fast loop cannot run; checked with one test.
    pub const NOT_FAST: u16 = SLOW | UNPROGRAMMED | BREAK;
}

/// One microword, ready to execute.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Op {
    /// What the word touches ([`touch`] bits).
    pub touches: u16,
    /// The Am2901 cycle for this control word, specialized (see `kernel`).
    pub kernel: crate::kernel::Kernel,
    /// The same with the flags always computed (the full step reports them).
    pub kernel_flags: crate::kernel::Kernel,
    /// A 32-bit datapath: the kernels have the width folded in.
    pub wide: bool,
    /// The Am2901 control: source, function, destination, A, B.
    pub ctl: AluControl,
    /// The D value for IMM, IMMH and ZERO, already masked to the datapath.
    pub d_const: u32,
    pub dsrc: DSource,
    /// The immediate field (the scratchpad address for SCR).
    pub imm: u16,
    pub shift: Linkage,
    pub seq: Instruction,
    pub cc: Condition,
    pub pol: Polarity,
    /// /RLD level: false (LOW) loads the counter.
    pub rld_n: bool,
    pub ba: u16,
    /// The Am2910's D for the fast loop: `ba` under /PL, the vector under /VECT (JMAP is slow).
    pub seq_d: u16,
    pub ydst: YDest,
    pub tab: u8,
    pub tp: AngleSel,
    pub tq: AngleSel,
    pub ts: Sign,
    pub tc: Quarter,
    pub tk: u8,
    /// The index adder's constant part for this word's lookup (see `fast::table_index`): a
    /// quarter turn for `tc=COS`, plus three turns when Q is subtracted (`ts=MINUS`), which
    /// keeps the sum from going negative.
    pub index_offset: u32,
    /// All ones when Q is subtracted (`ts=MINUS`), else 0: `(q ^ m) - m` is then `-q`.
    pub index_negate: u32,
    pub stj: Joint,
    pub stm: StepMode,
    pub lev: Lever,
    pub stb: Strobe,
    /// The step former's joint (0-based) for the fast loop, when the word clocks its latches.
    pub step_joint: u8,
    /// The error latch's next value by `n | z << 1` (this cycle's F sign and zero), or
    /// [`STEP_KEEP`] where it holds: `StepFormer::clock`'s `stm` in a table.
    pub step_err: [i8; 4],
    /// The lever latch's next value (1 negative, 0 positive) by `n | cond << 1` (F's sign and
    /// the condition multiplexer's output), or [`STEP_KEEP`] where it holds: its `lev`.
    pub step_lever: [i8; 4],
    /// How the fast loop evaluates the condition: [`COND_ALWAYS`], [`COND_STATUS`] or
    /// [`COND_LIVE`].
    pub cond_mode: u8,
    /// For status conditions: bit `sr` (C=1, V=2, N=4, Z=8) is whether the test passes, as
    /// `isa::machine::condition` computes it.
    pub cond_table: u16,
    /// For live conditions: the test passes when the live input equals this.
    pub live_pass: bool,
    /// Bit `c` (the status carry) is the carry-in `StatusRegister::carry_in` gives.
    pub cn_table: u8,
    /// Table I for this word, from `Instruction::action`, indexed by `pass * 2 + register_zero`,
    /// with /RLD applied: packed [`pack_action`].
    pub actions: [u8; 4],
    /// The word's address, where a block needs it (0 elsewhere).
    pub address: u16,
    /// How the fast loop goes on after this word when it ends a block (see `block`).
    pub exit: crate::block::Exit,
}

/// `Op::step_err`, `Op::step_lever`: the latch holds.
pub(crate) const STEP_KEEP: i8 = 2;

/// `Op::step_err` and `Op::step_lever` for a word's `stm` and `lev`, as `StepFormer::clock`
/// sets the latches.
fn step_tables(stm: StepMode, lev: Lever) -> ([i8; 4], [i8; 4]) {
    let mut err = [STEP_KEEP; 4];
    let mut lever = [STEP_KEEP; 4];
    for i in 0..4 {
        let (n, z) = (i & 1 != 0, i & 2 != 0);
        err[i] = match stm {
            StepMode::NONE => STEP_KEEP,
            StepMode::ERR if z => 0,
            StepMode::ERR if n => -1,
            StepMode::ERR => 1,
            StepMode::EHI => i8::from(!n && !z),
            StepMode::ELO if n => -1,
            StepMode::ELO => STEP_KEEP,
        };
        // For the lever, bit 1 is the condition.
        let cond = z;
        lever[i] = match lev {
            Lever::NONE => STEP_KEEP,
            Lever::FSIGN => i8::from(n),
            Lever::COND => i8::from(cond),
            Lever::POS => 0,
            Lever::NEG => 1,
        };
    }
    (err, lever)
}

/// The condition is ALWAYS (/CCEN high).
pub(crate) const COND_ALWAYS: u8 = 0;
/// The condition reads the status register only.
pub(crate) const COND_STATUS: u8 = 1;
/// The condition reads a live input.
pub(crate) const COND_LIVE: u8 = 2;

/// Status register bits of the fast loop's packed form.
pub(crate) const SR_C: u8 = 1;
pub(crate) const SR_V: u8 = 2;
pub(crate) const SR_N: u8 = 4;
pub(crate) const SR_Z: u8 = 8;

/// The status register packed into four bits.
#[inline]
pub(crate) fn pack_status(s: &StatusRegister) -> u8 {
    (u8::from(s.c) * SR_C)
        | (u8::from(s.v) * SR_V)
        | (u8::from(s.n) * SR_N)
        | (u8::from(s.z) * SR_Z)
}

/// The status register from its packed form.
#[inline]
pub(crate) fn unpack_status(sr: u8) -> StatusRegister {
    StatusRegister {
        c: sr & SR_C != 0,
        v: sr & SR_V != 0,
        n: sr & SR_N != 0,
        z: sr & SR_Z != 0,
    }
}

/// Y sources, stack and register actions of the packed form.
pub(crate) const Y_PC: u8 = 0;
pub(crate) const Y_D: u8 = 1;
pub(crate) const Y_R: u8 = 2;
pub(crate) const Y_F: u8 = 3;
pub(crate) const Y_ZERO: u8 = 4;
pub(crate) const ST_HOLD: u8 = 0;
pub(crate) const ST_PUSH: u8 = 1;
pub(crate) const ST_POP: u8 = 2;
pub(crate) const ST_CLEAR: u8 = 3;
pub(crate) const REG_HOLD: u8 = 0;
pub(crate) const REG_LOAD: u8 = 1;
pub(crate) const REG_DEC: u8 = 2;

/// Packs a Table I action: Y source in bits 2..0, stack action in 4..3, register in 6..5.
pub(crate) fn pack_action(y: YSource, stack: StackOp, register: RegisterOp) -> u8 {
    let y = match y {
        YSource::PC => Y_PC,
        YSource::D => Y_D,
        YSource::R => Y_R,
        YSource::F => Y_F,
        YSource::Zero => Y_ZERO,
    };
    let st = match stack {
        StackOp::Hold => ST_HOLD,
        StackOp::Push => ST_PUSH,
        StackOp::Pop => ST_POP,
        StackOp::Clear => ST_CLEAR,
    };
    let reg = match register {
        RegisterOp::Hold => REG_HOLD,
        RegisterOp::Load => REG_LOAD,
        RegisterOp::Decrement => REG_DEC,
    };
    y | (st << 3) | (reg << 5)
}

impl Op {
    /// The form of an unprogrammed address: every block idle, fetching it is a fault.
    pub fn unprogrammed() -> Op {
        let mut op = Op::compile(&Decoded::DEFAULT, u32::MAX, 0, 4);
        op.touches = touch::UNPROGRAMMED;
        op
    }

    /// Pre-decodes one word for a datapath of `mask`, a board with this vector and `turn` counts
    /// per turn.
    pub fn compile(d: &Decoded, mask: u32, vector: u16, turn: u32) -> Op {
        use touch::*;
        let d_const = match d.dsrc {
            DSource::IMM => d.imm as i16 as i32 as u32,
            DSource::IMMH => u32::from(d.imm) << 16,
            _ => 0,
        } & mask;
        let mut touches = 0;
        let slow = d.dsrc == DSource::MBOX
            || !matches!(d.ydst, YDest::NONE | YDest::SCR | YDest::TACK)
            || d.seq == Instruction::JMAP;
        if slow {
            touches |= SLOW;
        }
        if d.ydst == YDest::TACK || d.stb == Strobe::STEP {
            touches |= BOARD;
        }
        if d.ydst == YDest::SCR {
            touches |= SCRATCH_WRITE;
        }
        if matches!(
            d.dsrc,
            DSource::TAB | DSource::ANG | DSource::STEPS | DSource::SCR
        ) {
            touches |= D_BLOCK;
        }
        if d.sl == StatusLoad::LOAD {
            touches |= STATUS;
        }
        let shifts = matches!(
            d.dst,
            Destination::RAMQD | Destination::RAMD | Destination::RAMQU | Destination::RAMU
        );
        if shifts {
            touches |= SHIFT;
            if matches!(d.shift, Linkage::ARITH | Linkage::DARITH) {
                touches |= SHIFT_SIGN;
            }
        }
        if d.stj != Joint::NONE && (d.stm != StepMode::NONE || d.lev != Lever::NONE) {
            touches |= STEP_FORMER;
        }
        if d.tab != 0 {
            touches |= TABLE;
        }
        if matches!(
            d.cc,
            Condition::TICK
                | Condition::MBOX
                | Condition::LIMIT
                | Condition::T1XY
                | Condition::S1NEG
                | Condition::C1NEG
                | Condition::STOP
        ) {
            touches |= LIVE_CONDITION;
        }
        let cond_mode = if d.cc == Condition::ALWAYS {
            COND_ALWAYS
        } else if touches & LIVE_CONDITION != 0 {
            COND_LIVE
        } else {
            COND_STATUS
        };
        let mut cond_table = 0u16;
        for sr in 0..16u8 {
            let pass = condition(d.cc, d.pol, &unpack_status(sr), &LiveConditions::default());
            if pass == Some(true) {
                cond_table |= 1 << sr;
            }
        }
        let mut cn_table = 0u8;
        for c in [false, true] {
            let status = StatusRegister {
                c,
                ..StatusRegister::default()
            };
            if status.carry_in(d.cin) {
                cn_table |= 1 << u8::from(c);
            }
        }
        let mut actions = [0u8; 4];
        for (i, slot) in actions.iter_mut().enumerate() {
            let mut action = d.seq.action(i & 2 != 0, i & 1 != 0);
            if d.rld == isa::microword::CounterLoad::LOAD {
                action.register = RegisterOp::Load;
            }
            *slot = pack_action(action.y, action.stack, action.register);
        }
        let flags_needed = touches & (STATUS | STEP_FORMER | SHIFT_SIGN) != 0;
        let (step_err, step_lever) = step_tables(d.stm, d.lev);
        let ctl = AluControl::new(d.src, d.alu, d.dst, d.a, d.b);
        let wide = mask == u32::MAX;
        Op {
            kernel: crate::kernel::kernel_for(&ctl, flags_needed, wide),
            kernel_flags: crate::kernel::kernel_for(&ctl, true, wide),
            wide,
            cond_mode,
            cond_table,
            live_pass: d.pol == Polarity::TRUE,
            cn_table,
            actions,
            touches,
            ctl,
            d_const,
            dsrc: d.dsrc,
            imm: d.imm,
            shift: d.shift,
            seq: d.seq,
            cc: d.cc,
            pol: d.pol,
            rld_n: d.rld != isa::microword::CounterLoad::LOAD,
            ba: d.ba,
            seq_d: match d.seq.enable() {
                isa::am2910::Enable::VECT => vector,
                _ => d.ba,
            } & isa::am2910::ADDRESS_MASK,
            ydst: d.ydst,
            tab: d.tab,
            tp: d.tp,
            tq: d.tq,
            ts: d.ts,
            tc: d.tc,
            tk: d.tk,
            index_offset: if d.tc == Quarter::COS { turn / 4 } else { 0 }
                + if d.ts == Sign::MINUS { 3 * turn } else { 0 },
            index_negate: if d.ts == Sign::MINUS { u32::MAX } else { 0 },
            stj: d.stj,
            stm: d.stm,
            lev: d.lev,
            stb: d.stb,
            step_joint: isa::machine::joint_index(d.stj).map_or(0, |j| j as u8),
            step_err,
            step_lever,
            address: 0,
            exit: crate::block::Exit::Sequencer,
        }
    }
}
