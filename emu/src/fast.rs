//! The hot loop: runs the words that touch only the Am2901, the status register, the Am2910,
//! the table pipeline and the step former's latches, with tracing off.
//!
//! It computes only what is observable: flags only where the status register, the step former
//! or the shift linkage reads them, the shift linkage only for shift destinations, the condition
//! from a truth table that `isa::machine::condition` filled at load, the Am2910 from the Table I
//! actions that `Instruction::action` gave at load, with the sequencer's registers held in locals
//! for the stretch. It runs whole blocks (`block`) where it can, a word at a time where it
//! cannot, and clocks the table pipeline through its own ring (`pipe`), written back into the
//! table unit when the stretch ends. It must agree exactly with the full step and the reference
//! model: the tests run all three on random programs (and on straight-line programs that make
//! long blocks) and compare the state cycle by cycle.
//!
//! Invariants the caller keeps for a stretch of fast cycles: no word in it is `SLOW` (so the
//! mailbox, the limits, the K registers and the stop request do not change). The loop itself
//! keeps the rest: the timer's tick edges end segments of the stretch (the `TICK` input sets
//! there), `ydst=TACK` clears it, and a step strobe (`stb=STEP`, which moves the angle counters)
//! ends the stretch after its edge and leaves its event for the run to hand to the host, so the
//! angle conditions and the cached lookups are never used stale. Scratchpad reads and writes
//! (`dsrc=SCR`, `ydst=SCR`) run here.
//!
//! Two things ride on the block dispatch: the mark stamps (`mark`: a marked word is a block of
//! its own, the test is one comparison), and the idle fast-forward (`block::idles`): once an idle
//! word has looped on itself `latency + 1` times in a row the state is its fixed point, and the
//! loop moves the cycle count to the end of the budget (the timer is counted down from it).

use crate::block::{self, Exit, extra};
use crate::exec::{
    COND_ALWAYS, COND_STATUS, Op, REG_DEC, REG_LOAD, SR_N, SR_Z, ST_CLEAR, ST_POP, ST_PUSH, Y_D,
    Y_F, Y_PC, Y_R, pack_status, touch, unpack_status,
};
use crate::host::StepEvent;
use crate::machine::{Fault, Machine, NO_BLOCK, NOT_A_BLOCK};
use crate::mark;
use crate::pipe::{self, Pipe, Stage};
use crate::step::count_steps;
use isa::am2901::FastAlu;
use isa::am2910::{ADDRESS_MASK, EMPTY_TOS, Events, MAX_STACK_DEPTH, Sequencer};
use isa::machine::{
    AngleUnit, Scratchpad, StatusRegister, StepFormer, TableUnit, condition, joint_index,
};
use isa::microword::{Condition, DSource, MICROSTORE_WORDS, Polarity, Strobe, YDest};

/// Why the fast loop returned.
pub(crate) enum FastExit {
    /// The budget ran out, or the next word is not a fast word.
    Done,
    /// A machine fault at the last edge.
    Fault(Fault),
}

/// The live condition inputs as a bit per condition code.
fn live_bits(live: &isa::machine::LiveConditions) -> u16 {
    let mut bits = 0;
    for &cc in Condition::ALL {
        if condition(cc, Polarity::TRUE, &StatusRegister::default(), live) == Some(true) {
            bits |= 1 << cc as u16;
        }
    }
    bits
}

/// The state one fast word reads and writes: the blocks of the machine it may touch and the
/// Am2910 and status registers held in locals for the stretch.
struct Core<'m> {
    alu: &'m mut FastAlu,
    table: &'m mut TableUnit,
    /// `Machine::table_busy` for the stretch.
    table_busy: u32,
    /// `Machine::table_clean_from` for the stretch.
    table_clean_from: u64,
    angles: &'m mut AngleUnit,
    steps: &'m mut StepFormer,
    /// The fault register holds motion (a strobe steps no joint); it changes only in full steps.
    hold: bool,
    scratch: &'m mut Scratchpad,
    index_cache: &'m mut [(u32, Stage)],
    pipe: &'m mut Pipe,
    generation: u32,
    mask: u32,
    latency: u32,
    live: u16,
    upc: u16,
    reg: u16,
    sp: u8,
    depth: u8,
    stack: [u16; MAX_STACK_DEPTH],
    sr: u8,
}

impl Core<'_> {
    /// The condition's result for a word, from the status register before the edge and the
    /// live inputs.
    #[inline(always)]
    fn pass(&self, op: &Op) -> bool {
        match op.cond_mode {
            COND_ALWAYS => true,
            COND_STATUS => (op.cond_table >> self.sr) & 1 != 0,
            _ => ((self.live >> op.cc as u16) & 1 != 0) == op.live_pass,
        }
    }

    /// Everything of one word but the Am2910: the D bus, the Am2901, the status register, the
    /// scratchpad, the table unit and the step former (with `pass`, the condition's result,
    /// which the caller takes before the edge; only the step former reads it). Returns a table
    /// fault at this edge, if any.
    #[inline(always)]
    fn datapath(&mut self, op: &Op, address: u16, cycle: u64, pass: bool) -> Option<Fault> {
        let mask = self.mask;
        let d = if op.touches & touch::D_BLOCK == 0 {
            op.d_const
        } else {
            match op.dsrc {
                DSource::TAB => self.table.data & mask,
                DSource::ANG => joint_index(op.stj).map_or(0, |j| self.angles.counters[j]) & mask,
                DSource::STEPS => self.steps.latch_word() & mask,
                DSource::SCR => self.scratch.read(op.imm) & mask,
                _ => op.d_const,
            }
        };
        let result = (op.kernel)(self.alu, op, d, self.sr);
        let y_bus = result as u32;
        let flags = (result >> 32) as u8;
        if op.touches & touch::SCRATCH_WRITE != 0 {
            self.scratch.write(op.imm, y_bus);
        }
        if op.touches & touch::STATUS != 0 {
            self.sr = flags;
        }
        let mut fault = None;
        if op.touches & touch::TABLE != 0 {
            let slot = &mut self.index_cache[usize::from(address) & (MICROSTORE_WORDS - 1)];
            let stage = if slot.0 == self.generation {
                slot.1
            } else {
                let index = table_index(self.angles, op);
                let stage = Stage::lookup(&self.table.tables, op.tab, index);
                *slot = (self.generation, stage);
                stage
            };
            if stage.bad() {
                self.table_clean_from = cycle + u64::from(self.latency);
            }
            let bad = self.pipe.clock(&mut self.table.data, Some(stage));
            self.table_busy = self.latency - 1;
            if let Some(b) = bad {
                fault = Some(table_fault(self.table, b));
            }
        } else if self.table_busy != 0 {
            self.table_busy -= 1;
            if let Some(b) = self.pipe.clock(&mut self.table.data, None) {
                fault = Some(table_fault(self.table, b));
            }
        }
        if op.touches & touch::STEP_FORMER != 0 {
            self.steps.clock(
                op.stj,
                op.stm,
                op.lev,
                flags & SR_N != 0,
                flags & SR_Z != 0,
                pass && op.cond_mode != COND_ALWAYS,
            );
        }
        if op.touches & touch::BOARD != 0 && op.ydst == YDest::TACK {
            // The tick flip-flop clears (a tick at this edge wins: it is set after the word).
            self.live &= !TICK_BIT;
        }
        fault
    }

    /// The step strobe of the word executing in `cycle`, after its step former latches have
    /// clocked: the step latch loads, the angle counters count (the caller ends the stretch, so
    /// no cached index or live input is used after it).
    #[cold]
    #[inline(never)]
    fn strobe(&mut self, cycle: u64) -> StepEvent {
        let steps = self.steps.strobe(self.hold);
        count_steps(self.angles, &steps);
        StepEvent { cycle, steps }
    }

    /// A word of a block: only its kernel and status load when it has nothing else to do and
    /// the table pipeline is settled, else the whole datapath.
    #[inline(always)]
    fn block_word(&mut self, op: &Op, cycle: u64, pass: bool) -> Option<Fault> {
        if op.touches & extra::PLAIN_MASK == 0 && self.table_busy == 0 {
            let result = (op.kernel)(self.alu, op, op.d_const, self.sr);
            if op.touches & touch::STATUS != 0 {
                self.sr = (result >> 32) as u8;
            }
            None
        } else {
            self.datapath(op, op.address, cycle, pass)
        }
    }

    /// The Am2910 for a word whose next address the block compiler found static: only its
    /// register action is left.
    #[inline(always)]
    fn sequence_static(&mut self, op: &Op) {
        if op.touches & extra::REG_LOAD != 0 {
            self.reg = op.seq_d;
        } else if op.touches & extra::REG_DEC != 0 {
            self.reg = self.reg.wrapping_sub(1) & ADDRESS_MASK;
        }
    }

    /// The Am2910: Table I's action for this test result and register, then its edge. Returns
    /// Y (the next address) and the data sheet's events.
    #[inline(always)]
    fn sequence(&mut self, op: &Op, pass: bool) -> (u16, Events) {
        let action = op.actions[usize::from(pass) * 2 + usize::from(self.reg == 0)];
        let mut ev = Events::NONE;
        let y = if action == 0 {
            // Y = uPC, stack and register hold (CONT, a failed CJP, ...).
            self.upc
        } else {
            let sp = &mut self.sp;
            let stack = &mut self.stack;
            let y = match action & 7 {
                Y_PC => self.upc,
                Y_D => op.seq_d,
                Y_R => self.reg,
                Y_F => {
                    if *sp == 0 {
                        ev.empty_stack_read = true;
                        EMPTY_TOS
                    } else {
                        stack[usize::from(*sp) - 1]
                    }
                }
                _ => 0,
            };
            match (action >> 3) & 3 {
                ST_PUSH => {
                    if *sp < self.depth {
                        *sp += 1;
                    } else {
                        ev.push_on_full = true;
                    }
                    stack[usize::from(*sp) - 1] = self.upc;
                }
                ST_POP => {
                    if *sp == 0 {
                        ev.pop_on_empty = true;
                    } else {
                        *sp -= 1;
                    }
                }
                ST_CLEAR => *sp = 0,
                _ => {}
            }
            match action >> 5 {
                REG_LOAD => self.reg = op.seq_d,
                REG_DEC => self.reg = self.reg.wrapping_sub(1) & ADDRESS_MASK,
                _ => {}
            }
            y
        };
        self.upc = (y + 1) & ADDRESS_MASK;
        (y, ev)
    }
}

/// `AngleUnit::index` without its divisions: the counters and K registers are counts in
/// `0..n` (every writer wraps them), so each sum of two is below `2n` and one subtraction
/// reduces it. A strobe moves the counters every iteration, so the lookups after it miss the
/// index cache and take this path.
#[inline]
fn table_index(angles: &AngleUnit, op: &Op) -> u32 {
    use isa::microword::{AngleSel, Quarter, Sign};
    let n = angles.n;
    let reduce = |v: u32| if v >= n { v - n } else { v };
    let c = &angles.counters;
    let angle = |sel: AngleSel| match sel {
        AngleSel::ZERO => 0,
        AngleSel::T1 => c[0],
        AngleSel::T2 => c[1],
        AngleSel::T3 => c[2],
        AngleSel::T4 => c[3],
        AngleSel::T5 => c[4],
        AngleSel::T6 => c[5],
        AngleSel::T23 => reduce(c[1] + c[2]),
        AngleSel::T34 => reduce(c[2] + c[3]),
        AngleSel::T234 => reduce(reduce(c[1] + c[2]) + c[3]),
    };
    debug_assert!(c.iter().chain(&angles.k).all(|&v| v < n));
    let q = angle(op.tq);
    let q = if op.ts == Sign::MINUS {
        reduce(n - q)
    } else {
        q
    };
    let k = angles.k[usize::from(op.tk) & (angles.k.len() - 1)];
    let off = if op.tc == Quarter::COS { n / 4 } else { 0 };
    reduce(reduce(reduce(angle(op.tp) + q) + k) + off)
}

/// The `TICK` condition's bit in the live bits.
const TICK_BIT: u16 = 1 << Condition::TICK as u16;

/// Whether a word strobes the step outputs.
#[inline(always)]
fn strobes(op: &Op) -> bool {
    op.touches & touch::BOARD != 0 && op.stb == Strobe::STEP
}

/// The fault of a lookup whose read fails.
#[cold]
fn table_fault(table: &TableUnit, stage: Stage) -> Fault {
    match pipe::read(&table.tables, stage.tab(), stage.index()) {
        Err(e) => Fault::table(e),
        // A stage is bad only where the read fails.
        Ok(_) => unreachable!("a bad stage reads"),
    }
}

/// `Machine::block_of` entries: the block's first word in `block_ops` above these bits, its
/// length in them.
const BLOCK_LEN_BITS: u32 = 6;
const BLOCK_LEN_MASK: u32 = (1 << BLOCK_LEN_BITS) - 1;
const _: () = assert!(block::MAX_BLOCK < 1 << BLOCK_LEN_BITS);
/// `Exit::Choice`'s register actions, in bits 31..16 of a case.
const REG_LOAD_U32: u32 = REG_LOAD as u32;
const REG_DEC_U32: u32 = REG_DEC as u32;

/// The fault for the Am2910's events in strict mode (the first of them).
#[cold]
fn sequencer_fault(ev: Events, address: u16) -> Fault {
    if ev.push_on_full {
        Fault::StackOverflow { address }
    } else if ev.pop_on_empty {
        Fault::StackUnderflow { address }
    } else {
        Fault::EmptyStackRead { address }
    }
}

impl Machine {
    /// Runs at most `budget` fast cycles; stops before a word the fast loop cannot run, and
    /// after a strobe (left in `fast_strobe` for the run to hand to the host). The timer ticks
    /// inside: a stretch runs in segments that end at its tick edges, where the `TICK` input
    /// sets.
    pub(crate) fn run_fast(&mut self, budget: u64) -> FastExit {
        if self.live_dirty {
            self.live = self.live_conditions();
            self.live_bits = live_bits(&self.live);
            self.live_dirty = false;
        }
        let variant = self.seq.variant();
        let start = self.cycle;
        let limit = start.saturating_add(budget);
        let period = self.timer.period;
        // The cycle at whose edge the timer ticks next (never without a period).
        let mut tick_cycle = if period == 0 {
            u64::MAX
        } else {
            start + u64::from(self.timer.count.max(1)) - 1
        };
        let mut end = limit.min(tick_cycle.saturating_add(1));
        let mut strobe = None;
        let mut stopped = false;
        let mut pc = self.pc;
        let mut cycle = start;
        let mut exit = FastExit::Done;

        let mut stack = [0u16; MAX_STACK_DEPTH];
        stack[..usize::from(self.seq.stack_pointer())].copy_from_slice(self.seq.stack());
        let mut block_ops = core::mem::take(&mut self.block_ops);
        let mut block_of = core::mem::take(&mut self.block_of);
        let Machine {
            index_cache,
            pipe,
            ops,
            alu,
            table,
            table_busy,
            table_clean_from,
            angles,
            steps,
            scratch,
            fault_register,
            events: counts,
            options,
            marks,
            ..
        } = self;
        // Consecutive executions of an idle word that looped on itself (see `block::idles`).
        let mut idle_loops = 0u32;
        let mut inside = marks.inside;
        let mut core = Core {
            alu,
            table,
            table_busy: *table_busy,
            table_clean_from: *table_clean_from,
            angles,
            steps,
            hold: *fault_register != 0,
            scratch,
            index_cache,
            pipe,
            generation: self.angle_generation,
            mask: self.mask,
            latency: self.config.table_latency,
            live: self.live_bits,
            upc: self.seq.upc(),
            reg: self.seq.register(),
            sp: self.seq.stack_pointer(),
            depth: variant.stack_depth(),
            stack,
            sr: pack_status(&self.status),
        };
        loop {
            while cycle < end {
                let a = usize::from(pc) & (MICROSTORE_WORDS - 1);
                let mut entry = block_of[a];
                if entry == NO_BLOCK {
                    let tables = &core.table.tables;
                    entry = match block::compile(ops, pc, |tab| {
                        tables
                            .get(usize::from(tab).wrapping_sub(1))
                            .is_some_and(|t| !t.is_empty())
                    }) {
                        Some(block) => {
                            let start = block_ops.len() as u32;
                            block_ops.extend_from_slice(&block);
                            start << BLOCK_LEN_BITS | block.len() as u32
                        }
                        None => NOT_A_BLOCK,
                    };
                    block_of[a] = entry;
                }
                let whole = entry != NOT_A_BLOCK
                    && u64::from(entry & BLOCK_LEN_MASK) <= end - cycle
                    && cycle >= core.table_clean_from;
                if whole {
                    let first = (entry >> BLOCK_LEN_BITS) as usize;
                    let words = &block_ops[first..first + (entry & BLOCK_LEN_MASK) as usize];
                    let (last, body) = words.split_last().unwrap_or_else(|| unreachable!());
                    let marked = words[0].touches & touch::MARK != 0;
                    if mark::crosses(inside, pc, marked) {
                        mark::cross(&mut marks.events, &mut inside, pc, marked, cycle);
                    }
                    for op in body {
                        if op.touches & extra::PLAIN_MASK == 0 && core.table_busy == 0 {
                            let result = (op.kernel)(core.alu, op, op.d_const, core.sr);
                            if op.touches & touch::STATUS != 0 {
                                core.sr = (result >> 32) as u8;
                            }
                        } else {
                            let pass = op.touches & touch::STEP_FORMER != 0 && core.pass(op);
                            // No table fault inside a block (see `block`).
                            let _ = core.datapath(op, op.address, cycle, pass);
                            core.sequence_static(op);
                        }
                        cycle += 1;
                    }
                    let address = last.address;
                    let pass = core.pass(last);
                    let fault = core.block_word(last, cycle, pass);
                    if strobes(last) {
                        strobe = Some(core.strobe(cycle));
                    }
                    cycle += 1;
                    match last.exit {
                        Exit::Static(next) => {
                            core.sequence_static(last);
                            core.upc = (next + 1) & ADDRESS_MASK;
                            pc = next;
                        }
                        Exit::Choice(cases) => {
                            // Branches, not an index: the host predicts them and runs ahead into
                            // the next block instead of waiting for the condition.
                            let case = match (pass, core.reg == 0) {
                                (false, false) => cases[0],
                                (false, true) => cases[1],
                                (true, false) => cases[2],
                                (true, true) => cases[3],
                            };
                            match case >> 16 {
                                REG_LOAD_U32 => core.reg = last.seq_d,
                                REG_DEC_U32 => core.reg = core.reg.wrapping_sub(1) & ADDRESS_MASK,
                                _ => {}
                            }
                            pc = case as u16;
                            core.upc = (pc + 1) & ADDRESS_MASK;
                        }
                        Exit::Sequencer => {
                            // uPC holds the last word's address + 1 (CI is tied high).
                            core.upc = (address + 1) & ADDRESS_MASK;
                            let (y, ev) = core.sequence(last, pass);
                            pc = y;
                            if ev.any() {
                                count_events(counts, ev);
                                if options.strict {
                                    exit = FastExit::Fault(sequencer_fault(ev, address));
                                    stopped = true;
                                    break;
                                }
                            }
                        }
                    }
                    if let Some(f) = fault {
                        exit = FastExit::Fault(f);
                        stopped = true;
                        break;
                    }
                    if strobe.is_some() {
                        stopped = true;
                        break;
                    }
                    if last.touches & extra::IDLE != 0 {
                        if pc == address {
                            idle_loops += 1;
                            // A fixed point now: the cycles left of the budget change nothing but
                            // the cycle count (and the timer, counted down from it below).
                            if idle_loops > core.latency {
                                cycle = end;
                            }
                        } else {
                            idle_loops = 0;
                        }
                    }
                } else {
                    let op = &ops[a];
                    if op.touches & touch::NOT_FAST != 0 {
                        stopped = true;
                        break;
                    }
                    idle_loops = 0;
                    let marked = op.touches & touch::MARK != 0;
                    if mark::crosses(inside, pc, marked) {
                        mark::cross(&mut marks.events, &mut inside, pc, marked, cycle);
                    }
                    let pass = core.pass(op);
                    let fault = core.datapath(op, pc, cycle, pass);
                    if strobes(op) {
                        strobe = Some(core.strobe(cycle));
                    }
                    let (y, ev) = core.sequence(op, pass);
                    cycle += 1;
                    let address = pc;
                    pc = y;
                    if let Some(f) = fault {
                        exit = FastExit::Fault(f);
                    }
                    if ev.any() {
                        count_events(counts, ev);
                        // The Am2910's fault at the same edge comes first, as in the full step.
                        if options.strict {
                            exit = FastExit::Fault(sequencer_fault(ev, address));
                        }
                    }
                    if !matches!(exit, FastExit::Done) || strobe.is_some() {
                        stopped = true;
                        break;
                    }
                }
            }
            // The tick edge ends a segment: the TICK input sets after the word there (and after
            // its TACK, which the tick wins over), and the timer reloads.
            if cycle > tick_cycle {
                core.live |= TICK_BIT;
                tick_cycle += u64::from(period);
                end = limit.min(tick_cycle.saturating_add(1));
                // The live inputs changed: an idle word's fixed point may be another one.
                idle_loops = 0;
            }
            if stopped || cycle >= limit {
                break;
            }
        }
        marks.inside = inside;
        let Core {
            upc,
            reg,
            sp,
            stack,
            sr,
            live,
            table_busy: busy,
            table_clean_from: clean_from,
            ..
        } = core;
        *table_busy = busy;
        *table_clean_from = clean_from;
        self.block_ops = block_ops;
        self.block_of = block_of;
        self.pipe.sync(&mut self.table);
        self.pc = pc;
        self.cycle = cycle;
        self.status = unpack_status(sr);
        self.seq = Sequencer::new(variant)
            .with_register(reg)
            .with_stack(&stack[..usize::from(sp)])
            .with_upc(upc);
        // The timer counted down through the stretch (and reloaded at its ticks).
        if period != 0 {
            self.timer.count = (tick_cycle + 1 - cycle) as u32;
        }
        let tick = live & TICK_BIT != 0;
        self.timer.tick = tick;
        self.live.tick = tick;
        self.live_bits = live;
        if strobe.is_some() {
            // The counters moved: the cached lookups and the angle conditions are stale.
            self.angles_changed();
            self.live_dirty = true;
        }
        self.fast_strobe = strobe;
        exit
    }
}

/// Counts the Am2910's data sheet events.
#[cold]
fn count_events(counts: &mut crate::machine::EventCounts, ev: Events) {
    counts.push_on_full += u64::from(ev.push_on_full);
    counts.pop_on_empty += u64::from(ev.pop_on_empty);
    counts.empty_stack_read += u64::from(ev.empty_stack_read);
}
