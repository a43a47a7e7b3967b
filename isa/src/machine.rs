//! The interpolator machine's board logic: everything around the Am2901 slices and the Am2910.
//!
//! Each block is a plain state machine with a combinational read side and a `clock` (the rising
//! edge). The emulator composes them, one microword per cycle, in the order `docs/machine.md`
//! gives: read every source from the state before the edge, then clock every block.
//!
//! Blocks and the chips they stand for (see `docs/machine.md` for the rationale):
//! * [`StatusRegister`]: four flip-flops of a 74F379 (C, V, N, Z), loaded when `sl=LOAD`.
//! * [`linkage_inputs`]: the end-of-word shift multiplexers (74F153/74F157 class), per microword.
//! * [`condition`]: the condition multiplexer (two 74F151 and an exclusive-OR for the polarity).
//! * [`AngleUnit`]: six 20-bit joint angle up/down counters (Am25LS2569 class), three adders for
//!   theta23, theta34, theta234, eight constant angle registers, the table index adder (74F283
//!   with a modulo-N correction), the theta1 octant comparators and the joint limit comparators.
//! * [`TableUnit`]: the table PROM bank (27512-class EPROMs, 32 bits wide per table) behind an
//!   address register and a data register: a pipelined lookup, one a cycle, with a latency of
//!   [`MachineConfig::table_latency`] cycles.
//! * [`Timer`]: the iteration timer (Am9513-class counter in a single-shot reload mode).
//! * [`Mailbox`]: the host-to-machine FIFO (four Am2813-class 32x8 FIFOs, 32 bits wide).
//! * [`Scratchpad`]: 256 x 32 bits of bipolar RAM (eight 93422-class 256 x 4 RAMs) on the D bus,
//!   addressed by the immediate field, written from the Y bus: the per-segment DDA and ramp
//!   registers that do not fit the Am2901's sixteen.
//! * [`StepFormer`]: the error-sign and lever latches of the six joints, the step output latch and
//!   the strobe (PAL16R8 class).

use crate::microword::{
    AngleSel, CarryIn, Condition, Joint, Lever, Linkage, Polarity, Quarter, Sign, StepMode,
};

/// Parameters of one build of the machine.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MachineConfig {
    /// Datapath width in bits: 4 per Am2901 slice (32 = eight slices).
    pub datapath_bits: u32,
    /// Am2910 stack depth: 5 (Am2910) or 9 (Am2910A).
    pub stack_depth: usize,
    /// Angle counts per turn (the table depth); every angle is a count modulo this.
    pub counts_per_turn: u32,
    /// Cycles from the word that starts a lookup to the first word that reads it on the D bus.
    pub table_latency: u32,
    /// Depth of the host mailbox FIFO, in words.
    pub mailbox_depth: usize,
    /// The microaddress that the Am2910's /VECT enable puts on D (a jumper-set register).
    pub vector: u16,
    /// Clock frequency in Hz (for converting cycles to time).
    pub clock_hz: u64,
}

impl Default for MachineConfig {
    fn default() -> Self {
        MachineConfig {
            datapath_bits: 32,
            stack_depth: 5,
            counts_per_turn: 60_000,
            table_latency: 2,
            mailbox_depth: 32,
            vector: 0,
            clock_hz: 5_000_000,
        }
    }
}

/// Number of table PROM slots (table select codes 1..=15; 0 means no lookup).
pub const TABLE_SLOTS: usize = 15;
/// Number of joints.
pub const JOINTS: usize = 6;
/// Number of constant angle registers (K0 reads as zero).
pub const KREGS: usize = 8;

/// The status register: the flags a condition test sees (those of the last loading cycle).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StatusRegister {
    /// Carry (Cn+4 of the most significant slice).
    pub c: bool,
    /// Overflow.
    pub v: bool,
    /// Sign (F msb).
    pub n: bool,
    /// Zero (F = 0).
    pub z: bool,
}

impl StatusRegister {
    /// The carry-in the `cin` field selects.
    #[inline]
    pub fn carry_in(&self, cin: CarryIn) -> bool {
        match cin {
            CarryIn::ZERO => false,
            CarryIn::ONE => true,
            CarryIn::CY => self.c,
            CarryIn::NCY => !self.c,
        }
    }
}

/// Where the level fed into an open end of a shift comes from ([`linkage_sources`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShiftSource {
    /// Low.
    Zero,
    /// High.
    One,
    /// The true sign of the result (F msb xor OVR).
    Sign,
    /// The status register's carry.
    Carry,
    /// The ALU output's least significant bit (what RAM0 drives).
    FLsb,
    /// The ALU output's most significant bit (what RAM(msb) drives).
    FMsb,
    /// Q's least significant bit.
    QLsb,
    /// Q's most significant bit.
    QMsb,
}

/// The board's shift linkage: where the levels fed into the open ends of a shift come from,
/// `(ram_in, q_in)`. For a down shift (RAMD, RAMQD) these are RAM(msb) and Q(msb); for an up
/// shift (RAMU, RAMQU), RAM0 and Q0. The one description of the linkage: [`linkage_inputs`]
/// and the emulator's block compiler both read it.
pub const fn linkage_sources(linkage: Linkage, down: bool) -> (ShiftSource, ShiftSource) {
    use ShiftSource::{Carry, FLsb, FMsb, One, QLsb, QMsb, Sign, Zero};
    match (linkage, down) {
        (Linkage::ZERO, _) => (Zero, Zero),
        (Linkage::ONE, _) => (One, One),
        (Linkage::ARITH, true) => (Sign, Zero),
        (Linkage::ARITH, false) => (Zero, Zero),
        (Linkage::ROT, true) => (FLsb, QLsb),
        (Linkage::ROT, false) => (FMsb, QMsb),
        (Linkage::CY, _) => (Carry, Zero),
        (Linkage::DZERO, true) => (Zero, FLsb),
        (Linkage::DZERO, false) => (QMsb, Zero),
        (Linkage::DARITH, true) => (Sign, FLsb),
        (Linkage::DARITH, false) => (QMsb, Zero),
        (Linkage::DROT, true) => (QLsb, FLsb),
        (Linkage::DROT, false) => (QMsb, FMsb),
    }
}

/// The levels fed into the open ends of a shift, `(ram_in, q_in)`, from [`linkage_sources`].
///
/// `f_lsb`/`f_msb` are the ALU output's end bits (what RAM0/RAM(msb) drive), `q_lsb`/`q_msb`
/// the Q register's, `sign` the true sign of the result (F msb xor OVR), `carry` the status
/// register's carry.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn linkage_inputs(
    linkage: Linkage,
    down: bool,
    f_lsb: bool,
    f_msb: bool,
    q_lsb: bool,
    q_msb: bool,
    sign: bool,
    carry: bool,
) -> (bool, bool) {
    let level = |source: ShiftSource| match source {
        ShiftSource::Zero => false,
        ShiftSource::One => true,
        ShiftSource::Sign => sign,
        ShiftSource::Carry => carry,
        ShiftSource::FLsb => f_lsb,
        ShiftSource::FMsb => f_msb,
        ShiftSource::QLsb => q_lsb,
        ShiftSource::QMsb => q_msb,
    };
    let (ram, q) = linkage_sources(linkage, down);
    (level(ram), level(q))
}

/// The live (not latched) condition inputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LiveConditions {
    /// The timer's tick flip-flop.
    pub tick: bool,
    /// The mailbox FIFO's output-ready.
    pub mbox: bool,
    /// Any joint outside its limits.
    pub limit: bool,
    /// |sin theta1| > |cos theta1|.
    pub t1xy: bool,
    /// sin theta1 < 0.
    pub s1neg: bool,
    /// cos theta1 < 0.
    pub c1neg: bool,
    /// The host's stop request.
    pub stop: bool,
}

/// The condition multiplexer: `None` for `ALWAYS` (the Am2910's /CCEN is driven high), otherwise
/// whether the test passes (the selected input equals the polarity).
#[inline]
pub fn condition(
    cc: Condition,
    pol: Polarity,
    status: &StatusRegister,
    live: &LiveConditions,
) -> Option<bool> {
    let value = match cc {
        Condition::ALWAYS => return None,
        Condition::Z => status.z,
        Condition::N => status.n,
        Condition::C => status.c,
        Condition::V => status.v,
        Condition::LT => status.n ^ status.v,
        Condition::LE => status.z || (status.n ^ status.v),
        Condition::TICK => live.tick,
        Condition::MBOX => live.mbox,
        Condition::LIMIT => live.limit,
        Condition::T1XY => live.t1xy,
        Condition::S1NEG => live.s1neg,
        Condition::C1NEG => live.c1neg,
        Condition::STOP => live.stop,
    };
    Some(value == (pol == Polarity::TRUE))
}

/// The angle unit: joint angle counters, sums, constant registers, the index adder, comparators.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AngleUnit {
    /// Counts per turn.
    pub n: u32,
    /// Joint angles, counts in `0..n`.
    pub counters: [u32; JOINTS],
    /// Constant angle registers, counts in `0..n`; K0 is always 0.
    pub k: [u32; KREGS],
    /// Lower joint limits, signed counts.
    pub limit_lo: [i32; JOINTS],
    /// Upper joint limits, signed counts.
    pub limit_hi: [i32; JOINTS],
}

impl AngleUnit {
    /// Counters at zero, limits wide open.
    pub fn new(counts_per_turn: u32) -> AngleUnit {
        let half = (counts_per_turn / 2) as i32;
        AngleUnit {
            n: counts_per_turn,
            counters: [0; JOINTS],
            k: [0; KREGS],
            limit_lo: [-half; JOINTS],
            limit_hi: [half; JOINTS],
        }
    }

    /// Reduces any integer to a count in `0..n`.
    #[inline]
    pub fn wrap(&self, value: i64) -> u32 {
        value.rem_euclid(self.n as i64) as u32
    }

    /// A count as a signed angle in `(-n/2, n/2]`.
    #[inline]
    pub fn signed(&self, count: u32) -> i32 {
        if count > self.n / 2 {
            count as i32 - self.n as i32
        } else {
            count as i32
        }
    }

    /// The value of an index adder angle source.
    #[inline]
    pub fn angle(&self, sel: AngleSel) -> u32 {
        let c = &self.counters;
        let n = self.n as u64;
        let sum = |a: u32, b: u32| ((a as u64 + b as u64) % n) as u32;
        match sel {
            AngleSel::ZERO => 0,
            AngleSel::T1 => c[0],
            AngleSel::T2 => c[1],
            AngleSel::T3 => c[2],
            AngleSel::T4 => c[3],
            AngleSel::T5 => c[4],
            AngleSel::T6 => c[5],
            AngleSel::T23 => sum(c[1], c[2]),
            AngleSel::T34 => sum(c[2], c[3]),
            AngleSel::T234 => sum(sum(c[1], c[2]), c[3]),
        }
    }

    /// The table index: `(P + s*Q + K[k] + q*n/4) mod n`.
    #[inline]
    pub fn index(&self, p: AngleSel, q: AngleSel, s: Sign, k: u8, quarter: Quarter) -> u32 {
        let n = self.n as i64;
        let pv = self.angle(p) as i64;
        let qv = self.angle(q) as i64;
        // K0 reads as zero, whatever its register holds.
        let k = (k as usize) & (KREGS - 1);
        let kv = if k == 0 { 0 } else { i64::from(self.k[k]) };
        let off = if quarter == Quarter::COS { n / 4 } else { 0 };
        let qs = if s == Sign::MINUS { -qv } else { qv };
        self.wrap(pv + qs + kv + off)
    }

    /// Loads a constant register (K0 ignores writes).
    pub fn load_k(&mut self, k: u8, value: u32) {
        let k = (k as usize) & (KREGS - 1);
        if k != 0 {
            self.k[k] = self.wrap(value as i32 as i64);
        }
    }

    /// Loads a joint counter from the Y bus (the value read as a signed count).
    pub fn load_counter(&mut self, joint: Joint, value: u32) {
        if let Some(j) = joint_index(joint) {
            self.counters[j] = self.wrap(value as i32 as i64);
        }
    }

    /// The live conditions this unit drives.
    #[inline]
    pub fn conditions(&self) -> (bool, bool, bool, bool) {
        let n = self.n as u64;
        let t1 = self.counters[0] as u64;
        // |sin| > |cos| when theta1 mod half a turn lies strictly between 1/8 and 3/8 turn.
        let m = t1 % (n / 2);
        let t1xy = 8 * m > n && 8 * m < 3 * n;
        let s1neg = 2 * t1 > n;
        let c1neg = 4 * t1 > n && 4 * t1 < 3 * n;
        let limit = (0..JOINTS).any(|j| {
            let a = self.signed(self.counters[j]);
            a < self.limit_lo[j] || a > self.limit_hi[j]
        });
        (t1xy, s1neg, c1neg, limit)
    }
}

/// The joint number (0-based) of a `stj` value.
#[inline]
pub fn joint_index(joint: Joint) -> Option<usize> {
    match joint {
        Joint::NONE => None,
        j => Some(j as usize - 1),
    }
}

/// The table PROM bank behind its address and data registers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableUnit {
    /// Table contents by slot (slot 0 is table 1); an empty vector is an empty socket.
    pub tables: Vec<Vec<i32>>,
    /// The address pipeline: `(table, index)` per stage, oldest last.
    stages: Vec<(u8, u32)>,
    /// The data register the D bus reads.
    pub data: u32,
}

/// A lookup the table unit could not do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TableFault {
    /// The socket of that table is empty.
    #[error("table {table} is not loaded")]
    Empty {
        /// Table number.
        table: u8,
    },
    /// The index is past the table's end.
    #[error("index {index} is past the end of table {table} ({len} words)")]
    PastEnd {
        /// Table number.
        table: u8,
        /// The index.
        index: u32,
        /// The table's length.
        len: usize,
    },
}

impl TableUnit {
    /// A bank with empty sockets and the given latency (at least 2: address and data register).
    pub fn new(latency: u32) -> TableUnit {
        let stages = latency.max(2) as usize - 1;
        TableUnit {
            tables: vec![Vec::new(); TABLE_SLOTS],
            stages: vec![(0, 0); stages],
            data: 0,
        }
    }

    /// Clock edge. `issue` is this cycle's lookup (`tab` and the index), if any; without one the
    /// address register holds. Returns a fault when the PROM read that completes now was bad.
    #[inline]
    pub fn clock(&mut self, issue: Option<(u8, u32)>) -> Result<(), TableFault> {
        let (table, index) = *self.stages.last().unwrap_or(&(0, 0));
        let mut result = Ok(());
        if table != 0 {
            match self.tables.get(table as usize - 1) {
                Some(t) if t.is_empty() => result = Err(TableFault::Empty { table }),
                Some(t) => match t.get(index as usize) {
                    Some(&v) => self.data = v as u32,
                    None => {
                        result = Err(TableFault::PastEnd {
                            table,
                            index,
                            len: t.len(),
                        })
                    }
                },
                None => result = Err(TableFault::Empty { table }),
            }
        }
        let n = self.stages.len();
        for i in (1..n).rev() {
            self.stages[i] = self.stages[i - 1];
        }
        if let Some(new) = issue {
            self.stages[0] = new;
        } else if n > 1 {
            // Only the address register holds; the later stages move on.
            self.stages[0] = self.stages[1];
        }
        result
    }
}

/// The iteration timer: ticks every `period` cycles while the period is non-zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timer {
    /// Reload value.
    pub period: u32,
    /// Cycles to the next tick.
    pub count: u32,
    /// The tick flip-flop (set by the timer, cleared by `TACK`).
    pub tick: bool,
}

impl Timer {
    /// Clock edge: `load` restarts the timer with a new period; `ack` clears the tick (a tick at
    /// the same edge wins).
    #[inline]
    pub fn clock(&mut self, load: Option<u32>, ack: bool) {
        if ack {
            self.tick = false;
        }
        if let Some(p) = load {
            self.period = p;
            self.count = p;
            return;
        }
        if self.period != 0 {
            if self.count <= 1 {
                self.tick = true;
                self.count = self.period;
            } else {
                self.count -= 1;
            }
        }
    }
}

/// The step former: per joint an error sign and a lever sign; the strobe applies them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepFormer {
    /// Error signs (-1, 0, +1).
    pub err: [i8; JOINTS],
    /// Lever signs: true when negative.
    pub lever_neg: [bool; JOINTS],
    /// The step output latch, as last strobed (-1, 0, +1 per joint).
    pub latch: [i8; JOINTS],
}

impl StepFormer {
    /// Clock edge for the error and lever latches of `joint`, from this cycle's F (its sign and
    /// zero flag) and the condition multiplexer's output.
    #[inline]
    pub fn clock(
        &mut self,
        joint: Joint,
        mode: StepMode,
        lever: Lever,
        f_neg: bool,
        f_zero: bool,
        cond: bool,
    ) {
        let Some(j) = joint_index(joint) else { return };
        match mode {
            StepMode::NONE => {}
            StepMode::ERR => {
                self.err[j] = if f_zero {
                    0
                } else if f_neg {
                    -1
                } else {
                    1
                }
            }
            StepMode::EHI => self.err[j] = i8::from(!f_neg && !f_zero),
            StepMode::ELO => {
                if f_neg {
                    self.err[j] = -1;
                }
            }
        }
        match lever {
            Lever::NONE => {}
            Lever::FSIGN => self.lever_neg[j] = f_neg,
            Lever::COND => self.lever_neg[j] = cond,
            Lever::POS => self.lever_neg[j] = false,
            Lever::NEG => self.lever_neg[j] = true,
        }
    }

    /// The strobe: the step latch gets `-lever * err` per joint (all zero while `hold`), the error
    /// signs clear, and the returned steps are what the angle counters count.
    #[inline]
    pub fn strobe(&mut self, hold: bool) -> [i8; JOINTS] {
        // Formed in registers and stored once (an emulator reads the steps right after: a
        // wider load of bytes just stored one by one stalls the host).
        let latch = if hold {
            [0; JOINTS]
        } else {
            lever_times_error(&self.err, &self.lever_neg)
        };
        self.err = [0; JOINTS];
        self.latch = latch;
        latch
    }

    /// The step latch as the D bus reads it: two bits per joint from bit 0 (joint 1): bit 0 a step,
    /// bit 1 its direction (1 = minus).
    pub fn latch_word(&self) -> u32 {
        let mut w = 0;
        for (j, &s) in self.latch.iter().enumerate() {
            let bits = match s {
                0 => 0,
                1 => 0b01,
                _ => 0b11,
            };
            w |= bits << (2 * j);
        }
        w
    }
}

/// Six bytes of the joints (-1, 0 or +1 each, or 0 and 1) as one word: byte `j` is joint `j`'s,
/// bytes 6 and 7 are 0, so all six are worked on at once (an emulator strobes millions of times a
/// second, and the compiler's vectors for six bytes take several times the instructions).
#[inline]
pub fn joint_bytes(bytes: &[i8; JOINTS]) -> u64 {
    let mut word = [0u8; 8];
    for (w, &b) in word.iter_mut().zip(bytes) {
        *w = b as u8;
    }
    u64::from_le_bytes(word)
}

/// `-lever * err` for each joint (an error sign -1, 0 or +1, a lever -1 when `lever_neg`),
/// all six at once in the bytes of one word: an error's byte is 0xFF, 0 or 1, so bit 0 is set
/// unless it is 0, and negating a non-zero one flips bits 1 to 7; a positive lever negates
/// ([`joint_bytes`]).
#[inline]
fn lever_times_error(err: &[i8; JOINTS], lever_neg: &[bool; JOINTS]) -> [i8; JOINTS] {
    debug_assert!(err.iter().all(|e| (-1..=1).contains(e)), "error signs");
    let (e, l) = (joint_bytes(err), joint_bytes(&lever_neg.map(i8::from)));
    const LOW: u64 = 0x0101_0101_0101_0101;
    let flip = e & !l & LOW;
    let steps = (e ^ (flip * 0xFE)).to_le_bytes();
    core::array::from_fn(|j| steps[j] as i8)
}

/// The host mailbox: a FIFO the host fills and the microprogram empties.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Mailbox {
    words: std::collections::VecDeque<u32>,
    /// FIFO depth.
    pub depth: usize,
}

impl Mailbox {
    /// An empty FIFO of the given depth.
    pub fn new(depth: usize) -> Mailbox {
        Mailbox {
            words: Default::default(),
            depth,
        }
    }
    /// Host side: writes a word; false when full.
    pub fn push(&mut self, word: u32) -> bool {
        if self.words.len() >= self.depth {
            return false;
        }
        self.words.push_back(word);
        true
    }
    /// Output ready: a word is at the head.
    #[inline]
    pub fn ready(&self) -> bool {
        !self.words.is_empty()
    }
    /// The head word (what the D bus sees), if any.
    #[inline]
    pub fn head(&self) -> Option<u32> {
        self.words.front().copied()
    }
    /// Machine side: takes the head word out (clock edge of a `dsrc=MBOX` cycle).
    #[inline]
    pub fn pop(&mut self) -> Option<u32> {
        self.words.pop_front()
    }
    /// Free space for the host.
    pub fn space(&self) -> usize {
        self.depth - self.words.len()
    }
}

/// Words of the scratchpad RAM.
pub const SCRATCH_WORDS: usize = 256;

/// The scratchpad RAM: read onto the D bus (`dsrc=SCR`), written from the Y bus (`ydst=SCR`),
/// both at the address in `imm` bits 7..0. A read and a write of the same word in one cycle read
/// the old value (the write happens at the edge).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scratchpad {
    /// The words.
    pub words: [u32; SCRATCH_WORDS],
}

impl Default for Scratchpad {
    fn default() -> Self {
        Scratchpad {
            words: [0; SCRATCH_WORDS],
        }
    }
}

impl Scratchpad {
    /// The address an immediate field selects.
    #[inline]
    pub fn address(imm: u16) -> usize {
        (imm & 0xFF) as usize
    }
    /// The word at the immediate's address.
    #[inline]
    pub fn read(&self, imm: u16) -> u32 {
        self.words[Self::address(imm)]
    }
    /// Writes the word at the immediate's address (clock edge).
    #[inline]
    pub fn write(&mut self, imm: u16, value: u32) {
        self.words[Self::address(imm)] = value;
    }
}
