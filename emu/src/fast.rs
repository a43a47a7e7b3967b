//! The hot loop: runs the words that touch only the Am2901, the status register, the Am2910,
//! the table pipeline and the step former's latches, with tracing off.
//!
//! It computes only what is observable: flags only where the status register, the step former
//! or the shift linkage reads them, the shift linkage only for shift destinations, the condition
//! from a truth table that `isa::machine::condition` filled at load, the Am2910 from the Table I
//! actions that `Instruction::action` gave at load, with the sequencer's registers held in locals
//! for the stretch. It runs whole blocks (`block`) where it can (leaving one early at a guard
//! whose case goes off the block's path), a word at a time where it cannot, and clocks the
//! table pipeline through its own ring (`pipe`; a single-stage pipeline, the default latency
//! of 2, in a local), written back into the table unit when the stretch
//! ends. Table indexes come from the index adder's angle sums, formed once per stretch and again
//! after each strobe that steps a joint, and one reduction modulo the turn (`table_index`). It
//! must agree exactly with the full step and the reference model: the tests run all three on
//! random programs (and on straight-line programs that make long blocks) and compare the state
//! cycle by cycle.
//!
//! Invariants the caller keeps for a stretch of fast cycles: no word in it is `SLOW` (so the
//! mailbox, the limits, the K registers and the stop request do not change). The loop itself
//! keeps the rest: the timer's tick edges end segments of the stretch (the `TICK` input sets
//! there), `ydst=TACK` clears it, and a step strobe (`stb=STEP`) ends its block: the angle
//! counters count, the angle sums and the angle conditions follow them, and the host's
//! `Host::step` gets the event right after the edge (the mark events recorded up to that edge
//! go to the observer first, as the run hands them over around a full step). A pause asked
//! there ends the stretch after that edge; otherwise the stretch goes on. Scratchpad reads and
//! writes (`dsrc=SCR`, `ydst=SCR`) run here.
//!
//! Two things ride on the block dispatch: the mark stamps (`mark`: a marked word is a block of
//! its own, the test is one comparison), and the idle fast-forward (`block::idles`): once an idle
//! word has looped on itself `latency + 1` times in a row the state is its fixed point, and the
//! loop moves the cycle count to the end of the budget (the timer is counted down from it).
//!
//! A compiled function (`jit`) does all of this itself, through the stretch: it clocks the
//! tick edges, fast-forwards the idle words, records the mark events into `MarkState::events`
//! and, for a host that takes its steps in batches, clocks the strobes through `Core::strobe`
//! (the events kept in `Machine::batched`, handed to the host after the call, each after the
//! mark events before it: `deliver_batched`).

use crate::block::{self, Exit, extra};
use crate::exec::{
    COND_ALWAYS, COND_STATUS, Op, REG_DEC, REG_LOAD, SR_N, SR_Z, ST_CLEAR, ST_POP, ST_PUSH,
    STEP_KEEP, Y_D, Y_F, Y_PC, Y_R, pack_status, touch, unpack_status,
};
use crate::host::{Flow, Host, StepEvent};
use crate::machine::{Fault, Machine, NO_BLOCK, NOT_A_BLOCK};
use crate::mark;
use crate::observe::Observer;
use crate::pipe::{self, Pipe, Stage};
#[cfg(debug_assertions)]
use crate::step::count_steps;
use isa::am2901::FastAlu;
use isa::am2910::{ADDRESS_MASK, EMPTY_TOS, Events, MAX_STACK_DEPTH, Sequencer};
use isa::machine::{
    AngleUnit, JOINTS, KREGS, Scratchpad, StatusRegister, StepFormer, condition, joint_index,
};
use isa::microword::{Condition, DSource, MICROSTORE_WORDS, Polarity, Strobe, YDest};

/// Why the fast loop returned.
pub(crate) enum FastExit {
    /// The budget ran out, or the next word is not a fast word.
    Done,
    /// A machine fault at the last edge.
    Fault(Fault),
    /// The host asked for a pause at a strobe (the run stops after that edge).
    Paused,
}

/// What a compiled block's call gives and takes besides the machine's registers.
struct Call<'a> {
    /// The cycle of the call's first word.
    start: u64,
    /// `jit::State::entry`.
    entry: u16,
    /// `jit::State::tick`.
    tick: u64,
    /// `jit::State::period`.
    period: u64,
    /// `jit::State::inside`.
    inside: u16,
    /// `jit::State::batch`.
    batch: bool,
    /// The mark events recorded so far.
    events: &'a mut Vec<crate::mark::MarkEvent>,
    /// The strobes the code clocked, each with the number of mark events recorded before it.
    batched: &'a mut Vec<(usize, StepEvent)>,
}

/// The strobes a call of compiled code keeps before it hands them over (it returns to the fast
/// loop after the strobe that reached it): memory stays flat on long runs.
const BATCH: usize = 256;

/// The compiled code's callbacks for one call: the fast loop's core and the batched strobes.
struct Hooks<'a, 'm> {
    core: &'a mut Core<'m>,
    batched: &'a mut Vec<(usize, StepEvent)>,
    start: u64,
    /// The program reads the step latch (`jit::Compiled::reads_steps`).
    reads_steps: bool,
}

impl crate::jit::Callbacks for Hooks<'_, '_> {
    /// The strobe's edge (`Core::step`), its event kept after the call's first `marks` mark
    /// events. The sums it refreshes are the call's (`Core::run_compiled` takes them back after
    /// the call). Inlined into the code's callback (`jit::strobe_hook`): one call a strobe.
    #[inline(always)]
    fn strobe(
        &mut self,
        cycle: u64,
        latch_word: &mut u32,
        sums: &mut [u32; 16],
        marks: usize,
    ) -> u32 {
        let event = StepEvent {
            cycle: self.start + cycle,
            steps: self.core.step(sums),
        };
        if self.reads_steps {
            *latch_word = self.core.steps.latch_word();
        }
        self.batched.push((marks, event));
        let full = self.batched.len() >= BATCH;
        u32::from(self.core.live & ANGLE_BITS) | u32::from(full) << crate::jit::FULL_SHIFT
    }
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
    /// The table sockets (`TableUnit::tables`), for the faults of failed reads.
    tables: &'m [Vec<i32>],
    /// The same by table number: `sockets[tab]` is table `tab`'s words (empty for an empty
    /// socket and for 0), so a read is one slice access.
    sockets: [&'m [i32]; 16],
    /// The same as pointers for the compiled blocks (`jit::State::sockets`; null when empty).
    socket_ptrs: [*const i32; 16],
    /// `TableUnit::data` for the stretch.
    data: u32,
    /// The index adder's angle sources by `AngleSel` code, unreduced (each below `3n`): 0, the
    /// six counters, theta2 + theta3, theta3 + theta4, theta2 + theta3 + theta4. Refreshed when
    /// a strobe moves the counters.
    sums: [u32; 16],
    /// Counts per turn, and the constants of `table_index`'s reduction modulo it.
    modulus: Modulus,
    /// `Machine::table_busy` for the stretch.
    table_busy: u32,
    /// `Machine::table_clean_from` for the stretch.
    table_clean_from: u64,
    angles: &'m mut AngleUnit,
    steps: &'m mut StepFormer,
    /// The fault register holds motion (a strobe steps no joint); it changes only in full steps.
    hold: bool,
    scratch: &'m mut Scratchpad,
    pipe: &'m mut Pipe,
    /// The pipeline has one stage (`Pipe::is_single`): `sole` is it, and `pipe` waits.
    single: bool,
    sole: Stage,
    /// A strobe has moved the counters in this stretch.
    moved: bool,
    mask: u32,
    latency: u32,
    /// `latency - 1`: the clocks a lookup keeps the pipeline busy.
    busy_after_lookup: u32,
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
        self.pass_with(op, self.sr)
    }

    /// The same with the status register `sr`.
    #[inline(always)]
    fn pass_with(&self, op: &Op, sr: u8) -> bool {
        match op.cond_mode {
            COND_ALWAYS => true,
            COND_STATUS => (op.cond_table >> sr) & 1 != 0,
            _ => ((self.live >> op.cc as u16) & 1 != 0) == op.live_pass,
        }
    }

    /// Everything of one word but the Am2910's next address: the D bus, the Am2901, the status
    /// register, the scratchpad, the table unit, the step former and, for a word of a block,
    /// the Am2910 register's static action ([`extra`]). Returns a table fault at this edge, if
    /// any.
    ///
    /// The common word of a computation reads the data register or a constant, loads the
    /// status or not and starts a lookup or not: those are tested one by one, and everything
    /// else a word can do (a scratchpad write, the step former, `ydst=TACK`, a register action)
    /// behind one test.
    #[inline(always)]
    fn datapath(&mut self, op: &Op, cycle: u64) -> Option<Fault> {
        let mask = self.mask;
        let sr_before = self.sr;
        let d = if op.touches & touch::D_BLOCK == 0 {
            op.d_const
        } else if op.dsrc == DSource::TAB {
            self.data & mask
        } else {
            self.d_block(op)
        };
        let result = (op.kernel)(self.alu, op, d, self.sr);
        let flags = (result >> 32) as u8;
        if op.touches & touch::STATUS != 0 {
            self.sr = flags;
        }
        let mut fault = None;
        if op.touches & touch::TABLE != 0 {
            let index = table_index(&self.sums, &self.angles.k, &self.modulus, op);
            debug_assert_eq!(
                index,
                self.angles.index(op.tp, op.tq, op.ts, op.tk, op.tc),
                "the index adder"
            );
            let stage = match self.sockets[usize::from(op.tab & 15)].get(index as usize) {
                Some(&word) => Stage::read(op.tab, index, word as u32),
                // An empty socket: the stage that faults when it reaches the data register.
                None => self.bad_stage(op.tab, index, cycle),
            };
            let bad = self.clock_table(Some(stage));
            self.table_busy = self.busy_after_lookup;
            if let Some(b) = bad {
                fault = Some(table_fault(self.tables, b));
            }
        } else if self.table_busy != 0 {
            self.table_busy -= 1;
            if let Some(b) = self.clock_table(None) {
                fault = Some(table_fault(self.tables, b));
            }
        }
        if op.touches & RARE_MASK != 0 {
            self.rare(op, result as u32, flags, sr_before);
        }
        fault
    }

    /// The table unit's edge (`Pipe::clock`), with a single stage in `sole`.
    #[inline(always)]
    fn clock_table(&mut self, issue: Option<Stage>) -> Option<Stage> {
        if self.single {
            let oldest = self.sole;
            if let Some(stage) = issue {
                self.sole = stage;
            }
            oldest.load(&mut self.data)
        } else {
            self.pipe.clock(&mut self.data, issue)
        }
    }

    /// D from the angle counters, the step latch or the scratchpad.
    #[inline(never)]
    fn d_block(&self, op: &Op) -> u32 {
        let d = match op.dsrc {
            DSource::TAB => self.data,
            DSource::ANG => joint_index(op.stj).map_or(0, |j| self.angles.counters[j]),
            DSource::STEPS => self.steps.latch_word(),
            DSource::SCR => self.scratch.read(op.imm),
            _ => op.d_const,
        };
        d & self.mask
    }

    /// A lookup of an empty socket: the stage faults when it reaches the data register, and no
    /// block is entered whole until it has left the pipeline.
    #[cold]
    #[inline(never)]
    fn bad_stage(&mut self, tab: u8, index: u32, cycle: u64) -> Stage {
        self.table_clean_from = cycle + u64::from(self.latency);
        Stage::lookup(self.tables, tab, index)
    }

    /// The scratchpad write, the step former's latches (from the condition on `sr`, the
    /// status register before the edge), the timer acknowledge and the register action of a
    /// word, from its Y and flags.
    #[inline(never)]
    fn rare(&mut self, op: &Op, y: u32, flags: u8, sr: u8) {
        if op.touches & touch::SCRATCH_WRITE != 0 {
            self.scratch.write(op.imm, y);
        }
        if op.touches & touch::STEP_FORMER != 0 {
            let cond = op.cond_mode != COND_ALWAYS && self.pass_with(op, sr);
            #[cfg(debug_assertions)]
            let mut expected = *self.steps;
            #[cfg(debug_assertions)]
            expected.clock(
                op.stj,
                op.stm,
                op.lev,
                flags & SR_N != 0,
                flags & SR_Z != 0,
                cond,
            );
            // `StepFormer::clock` from the word's tables (`exec::step_tables`).
            let j = usize::from(op.step_joint);
            let n = usize::from(flags & SR_N != 0);
            let err = op.step_err[n | usize::from(flags & SR_Z != 0) << 1];
            if err != STEP_KEEP {
                self.steps.err[j] = err;
            }
            let lever = op.step_lever[n | usize::from(cond) << 1];
            if lever != STEP_KEEP {
                self.steps.lever_neg[j] = lever != 0;
            }
            #[cfg(debug_assertions)]
            debug_assert_eq!(*self.steps, expected, "the step former");
        }
        if op.touches & touch::BOARD != 0 && op.ydst == YDest::TACK {
            // The tick flip-flop clears (a tick at this edge wins: it is set after the word).
            self.live &= !TICK_BIT;
        }
        self.sequence_static(op);
    }

    /// The step strobe of the word executing in `cycle`, after its step former latches have
    /// clocked: the step latch loads, the angle counters count. When a joint stepped, the
    /// index adder's sums and the angle conditions follow the counters (the strobe ends its
    /// block, so the next word is the first to see them).
    #[inline(never)]
    fn strobe(&mut self, cycle: u64) -> StepEvent {
        let mut sums = self.sums;
        let steps = self.step(&mut sums);
        self.sums = sums;
        StepEvent { cycle, steps }
    }

    /// The strobe's edge: the steps, the counters they move, and the index adder's `sums` and
    /// the angle comparators after them.
    #[inline(always)]
    fn step(&mut self, sums: &mut [u32; 16]) -> [i8; JOINTS] {
        let steps = self.steps.strobe(self.hold);
        let packed = isa::machine::joint_bytes(&steps);
        if packed != 0 {
            let bits = step_angles(self.angles, packed, sums);
            self.moved = true;
            self.live = (self.live & !ANGLE_BITS) | bits;
        }
        steps
    }

    /// Runs a compiled block (`jit`) on this state: the machine's registers go in through
    /// `jit::State` and the scalars come back, `call` gives and takes the rest (the timer, the
    /// marks, the strobes the code clocked through its callbacks). Returns the outcome
    /// (`jit::left`, ...) and the cycles it ran, at most `budget`.
    #[inline]
    fn run_compiled(
        &mut self,
        block: &crate::jit::Compiled,
        functions: *const usize,
        budget: u64,
        call: &mut Call<'_>,
    ) -> (u64, u64) {
        let Some((ram, q)) = self.alu.words_mut_32() else {
            unreachable!("the JIT runs 32-bit words only")
        };
        let mut state = crate::jit::State {
            ram: *ram,
            q: *q,
            sums: self.sums,
            k: self.angles.k,
            counters: self.angles.counters.as_ptr(),
            scratch: self.scratch.words.as_mut_ptr(),
            err: self.steps.err.as_mut_ptr(),
            lever: self.steps.lever_neg.as_mut_ptr(),
            sockets: self.socket_ptrs,
            sole: self.sole.bits(),
            latch_word: if block.reads_steps {
                self.steps.latch_word()
            } else {
                0
            },
            sr: u32::from(self.sr),
            data: self.data,
            busy: self.table_busy,
            live: u32::from(self.live),
            reg: u32::from(self.reg),
            sp: u32::from(self.sp),
            depth: u32::from(self.depth),
            idle: 0,
            stack: self.stack.as_mut_ptr(),
            budget,
            done: 0,
            tick: call.tick,
            entry: u32::from(call.entry),
            period: call.period,
            inside: u32::from(call.inside),
            batch: u32::from(call.batch),
            functions,
            hooks: core::ptr::null_mut(),
            strobe: 0,
            marks: core::ptr::null_mut(),
            marks_len: 0,
            marks_cap: 0,
            start: call.start,
        };
        let outcome = {
            let mut hooks = Hooks {
                core: self,
                batched: call.batched,
                start: call.start,
                reads_steps: block.reads_steps,
            };
            block.call(&mut state, &mut hooks, call.events)
        };
        // Nothing ran only when the entry is not a block of the function, or when the budget
        // does not hold the path from it to the next check (the code left at the entry).
        debug_assert!(
            state.done <= budget
                && (state.done >= 1
                    || crate::jit::not_entered(outcome)
                    || (crate::jit::left(outcome) && crate::jit::address(outcome) == call.entry)),
            "the compiled block's budget"
        );
        if let Some((ram, q)) = self.alu.words_mut_32() {
            *ram = state.ram;
            *q = state.q;
        }
        self.sums = state.sums;
        self.sr = state.sr as u8;
        self.data = state.data;
        self.table_busy = state.busy;
        self.live = state.live as u16;
        self.reg = state.reg as u16;
        self.sp = state.sp as u8;
        self.sole = Stage::from_bits(state.sole);
        call.tick = state.tick;
        call.inside = state.inside as u16;
        (outcome, state.done)
    }

    /// A word of a block: only its kernel and status load when it has nothing else to do and
    /// the table pipeline is settled, else the whole datapath.
    #[inline(always)]
    fn block_word(&mut self, op: &Op, cycle: u64) -> Option<Fault> {
        if op.touches & extra::PLAIN_MASK == 0 && self.table_busy == 0 {
            let result = (op.kernel)(self.alu, op, op.d_const, self.sr);
            if op.touches & touch::STATUS != 0 {
                self.sr = (result >> 32) as u8;
            }
            None
        } else {
            self.datapath(op, cycle)
        }
    }

    /// A guard's [`Exit::Choice`] case for the state before its edge.
    #[inline(always)]
    fn guard_case(&self, op: &Op) -> u32 {
        let Exit::Choice(cases) = op.exit else {
            unreachable!("a guard has a choice")
        };
        cases[usize::from(self.pass(op)) * 2 + usize::from(self.reg == 0)]
    }

    /// The Am2910 for a word whose next address the block compiler found static: only its
    /// register action is left.
    #[inline(always)]
    fn sequence_static(&mut self, op: &Op) {
        if op.touches & (extra::REG_LOAD | extra::REG_DEC) != 0 {
            self.reg = if op.touches & extra::REG_LOAD != 0 {
                op.seq_d
            } else {
                self.reg.wrapping_sub(1) & ADDRESS_MASK
            };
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

/// Reduction modulo the counts per turn without a division: a mask for a power of two, else
/// Lemire's remainder by multiplication (`M = ceil(2^64 / n)`, `v mod n = ((M v mod 2^64) n) >>
/// 64`), which is exact for every 32-bit `v` and every `n` above 1.
#[derive(Clone, Copy, Debug)]
struct Modulus {
    n: u32,
    /// `n - 1` when `n` is a power of two, else 0.
    mask: u32,
    /// `ceil(2^64 / n)`.
    magic: u64,
}

impl Modulus {
    fn new(n: u32) -> Modulus {
        debug_assert!(n >= 4);
        Modulus {
            n,
            mask: if n.is_power_of_two() { n - 1 } else { 0 },
            magic: (u64::MAX / u64::from(n)).wrapping_add(1),
        }
    }

    /// `v mod n`.
    #[inline(always)]
    fn reduce(&self, v: u32) -> u32 {
        if self.mask != 0 {
            v & self.mask
        } else {
            let low = self.magic.wrapping_mul(u64::from(v));
            ((u128::from(low) * u128::from(self.n)) >> 64) as u32
        }
    }
}

/// `Core::sums` for these counters (each in `0..n`: every writer wraps them).
fn angle_sums(c: &[u32; JOINTS]) -> [u32; 16] {
    let mut sums = [0; 16];
    set_angle_sums(&mut sums, c);
    sums
}

/// The counters' entries of `sums` (the others are always 0: ZERO and the codes past T234).
#[inline(always)]
fn set_angle_sums(sums: &mut [u32; 16], c: &[u32; JOINTS]) {
    use isa::microword::AngleSel;
    sums[AngleSel::T1 as usize..=AngleSel::T6 as usize].copy_from_slice(c);
    sums[AngleSel::T23 as usize] = c[1] + c[2];
    sums[AngleSel::T34 as usize] = c[2] + c[3];
    sums[AngleSel::T234 as usize] = c[1] + c[2] + c[3];
}

/// `AngleUnit::index` without its divisions or a jump on the angle sources: `P + s Q + K +
/// quarter` from the unreduced sums, with `-Q` as `3n - Q` (the same modulo `n`, and not
/// negative: `Op::index_offset` holds the `3n` and the quarter turn), is below `8n` (2^23 at
/// most), and one reduction takes it modulo `n`. A strobe that steps a joint moves the counters
/// under every lookup, so this runs for every lookup.
#[inline(always)]
fn table_index(sums: &[u32; 16], k: &[u32; KREGS], m: &Modulus, op: &Op) -> u32 {
    let p = sums[op.tp as usize & 15];
    let q = (sums[op.tq as usize & 15] ^ op.index_negate).wrapping_sub(op.index_negate);
    let k = k[usize::from(op.tk) & (KREGS - 1)];
    m.reduce(
        p.wrapping_add(q)
            .wrapping_add(k)
            .wrapping_add(op.index_offset),
    )
}

/// The live bits of the angle unit's comparators.
pub(crate) const ANGLE_BITS: u16 = 1 << Condition::T1XY as u16
    | 1 << Condition::S1NEG as u16
    | 1 << Condition::C1NEG as u16
    | 1 << Condition::LIMIT as u16;

/// The strobe's `steps` (`isa::machine::joint_bytes`) counted into the angle counters
/// (`step::count_steps`), `sums` refreshed from them (`set_angle_sums`), and the comparators
/// after them as live bits (`AngleUnit::conditions`, see [`theta1_bits`]). A strobe that steps a
/// joint comes every iteration: the six joints go through the host's vectors (`lanes::step`).
/// Debug builds check the result against `count_steps` and `AngleUnit::conditions`.
#[inline(always)]
fn step_angles(angles: &mut AngleUnit, steps: u64, sums: &mut [u32; 16]) -> u16 {
    #[cfg(debug_assertions)]
    let before = angles.clone();
    let limit = crate::lanes::step(angles, steps);
    let counters = angles.counters;
    set_angle_sums(sums, &counters);
    let bits = theta1_bits(angles.n, counters[0]) | u16::from(limit) << Condition::LIMIT as u16;
    #[cfg(debug_assertions)]
    {
        let mut expected = before;
        let steps = steps.to_le_bytes();
        count_steps(&mut expected, &core::array::from_fn(|j| steps[j] as i8));
        assert_eq!(angles.counters, expected.counters, "the counters' steps");
        let (t1xy, s1neg, c1neg, limit) = angles.conditions();
        assert_eq!(
            bits,
            u16::from(t1xy) << Condition::T1XY as u16
                | u16::from(s1neg) << Condition::S1NEG as u16
                | u16::from(c1neg) << Condition::C1NEG as u16
                | u16::from(limit) << Condition::LIMIT as u16,
            "the angle comparators"
        );
    }
    bits
}

/// Theta1's comparators (`AngleUnit::conditions` without its division: theta1 modulo half a
/// turn by at most two subtractions, the count being below the turn) as live bits.
#[inline(always)]
fn theta1_bits(n: u32, t1: u32) -> u16 {
    let half = n / 2;
    // Two subtractions at most, without a jump (a count is below `n`, so at most `2 half`).
    let mut m = t1;
    if half != 0 {
        m -= if m >= half { half } else { 0 };
        m -= if m >= half { half } else { 0 };
    }
    let (n64, m, t1) = (u64::from(n), u64::from(m), u64::from(t1));
    let t1xy = (8 * m > n64) & (8 * m < 3 * n64);
    let s1neg = 2 * t1 > n64;
    let c1neg = (4 * t1 > n64) & (4 * t1 < 3 * n64);
    u16::from(t1xy) << Condition::T1XY as u16
        | u16::from(s1neg) << Condition::S1NEG as u16
        | u16::from(c1neg) << Condition::C1NEG as u16
}

/// The flags of what `Core::rare` does.
const RARE_MASK: u16 =
    touch::SCRATCH_WRITE | touch::STEP_FORMER | touch::BOARD | extra::REG_LOAD | extra::REG_DEC;

/// The `TICK` condition's bit in the live bits.
pub(crate) const TICK_BIT: u16 = 1 << Condition::TICK as u16;

/// Whether a word strobes the step outputs.
#[inline(always)]
fn strobes(op: &Op) -> bool {
    op.touches & touch::BOARD != 0 && op.stb == Strobe::STEP
}

/// The fault of a lookup whose read fails.
#[cold]
fn table_fault(tables: &[Vec<i32>], stage: Stage) -> Fault {
    match pipe::read(tables, stage.tab(), stage.index()) {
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
    /// Runs at most `budget` fast cycles; stops before a word the fast loop cannot run, at a
    /// fault, and after a strobe at which the host pauses. The timer ticks inside: a stretch
    /// runs in segments that end at its tick edges, where the `TICK` input sets.
    ///
    /// A strobe calls the host right after its edge, as the full step's run does: the mark
    /// events recorded so far go to `observer` first (the run hands them over before the
    /// strobe there too), then `host.step` gets the event; a pause stops the stretch after that
    /// edge, and a fault at the same edge still comes after the event.
    pub(crate) fn run_fast<H: Host + ?Sized, O: Observer + ?Sized>(
        &mut self,
        budget: u64,
        host: &mut H,
        observer: &mut O,
    ) -> FastExit {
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

        let batching = host.steps_in_batches();
        let mut batched = core::mem::take(&mut self.batched);
        let mut stack = [0u16; MAX_STACK_DEPTH];
        stack[..usize::from(self.seq.stack_pointer())].copy_from_slice(self.seq.stack());
        let mut block_ops = core::mem::take(&mut self.block_ops);
        let mut block_of = core::mem::take(&mut self.block_of);
        let mut jit = self.jit.take();
        let Machine {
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
        // The loop clocks the ring, not the table unit: `sync` brings that up to date at the end.
        pipe.touch();
        let tables = &table.tables;
        let mut sockets: [&[i32]; 16] = [&[]; 16];
        for (socket, words) in sockets[1..].iter_mut().zip(tables) {
            *socket = words;
        }
        let mut socket_ptrs = [core::ptr::null(); 16];
        for (p, words) in socket_ptrs.iter_mut().zip(sockets) {
            if !words.is_empty() {
                *p = words.as_ptr();
            }
        }
        let mut loaded = [false; 16];
        for (l, words) in loaded.iter_mut().zip(sockets) {
            *l = !words.is_empty();
        }
        let program = crate::jit::Program::new(ops, loaded);
        let mut core = Core {
            alu,
            tables,
            sockets,
            socket_ptrs,
            data: table.data,
            sums: angle_sums(&angles.counters),
            modulus: Modulus::new(angles.n),
            table_busy: *table_busy,
            table_clean_from: *table_clean_from,
            angles,
            steps,
            hold: *fault_register != 0,
            scratch,
            single: pipe.is_single(),
            sole: pipe.sole(),
            pipe,
            moved: false,
            mask: self.mask,
            latency: self.config.table_latency,
            busy_after_lookup: self.config.table_latency - 1,
            live: self.live_bits,
            upc: self.seq.upc(),
            reg: self.seq.register(),
            sp: self.seq.stack_pointer(),
            depth: variant.stack_depth(),
            stack,
            sr: pack_status(&self.status),
        };
        loop {
            'dispatch: while cycle < end {
                let a = usize::from(pc) & (MICROSTORE_WORDS - 1);
                let mut entry = block_of[a];
                if entry == NO_BLOCK {
                    let tables = core.tables;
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
                    let (interpreted_last, body) =
                        words.split_last().unwrap_or_else(|| unreachable!());
                    let marked = words[0].touches & touch::MARK != 0;
                    if mark::crosses(inside, pc, marked) {
                        mark::cross(&mut marks.events, &mut inside, pc, marked, cycle);
                    }
                    // Compiled code takes the table pipeline busy for one clock at most (a
                    // socket just plugged in keeps it busy for the latency).
                    let compiled = match jit.as_deref_mut() {
                        Some(j) => j.lookup(a, words, &program),
                        None => None,
                    }
                    .filter(|_| core.table_busy <= 1);
                    // The block's last word, or the last word a compiled block ran when it
                    // leaves the Am2910 to the loop (a stack action, or Y from the register or
                    // the stack), with its address.
                    let mut ended = None;
                    let mut batch_paused = false;
                    if let Some(block) = compiled {
                        // The code runs to the end of the stretch: it clocks the timer's ticks,
                        // records the mark events and, for a host that takes them in batches,
                        // the strobes, all of which it hands over here, in order.
                        let mut call = Call {
                            start: cycle,
                            entry: pc,
                            tick: if period == 0 {
                                i64::MAX as u64
                            } else {
                                tick_cycle - cycle
                            },
                            period: u64::from(period),
                            inside,
                            batch: batching,
                            events: &mut marks.events,
                            batched: &mut batched,
                        };
                        let functions = jit
                            .as_deref()
                            .map_or(core::ptr::null(), crate::jit::Jit::entries);
                        let (outcome, done) =
                            core.run_compiled(&block, functions, limit - cycle, &mut call);
                        if crate::jit::not_entered(outcome) {
                            // Not a block of the function (nothing ran): it stays interpreted.
                            if let Some(j) = jit.as_deref_mut() {
                                j.forget(a);
                            }
                            continue 'dispatch;
                        }
                        // The budget holds the block but not the function's longest path from
                        // it to its next check (`jit::Emitter::checks`; the run's last cycles):
                        // nothing ran, and the block runs here.
                        let compiled_ran = done != 0;
                        if compiled_ran {
                            if period != 0 {
                                tick_cycle = cycle + call.tick;
                                end = limit.min(tick_cycle.saturating_add(1));
                            }
                            inside = call.inside;
                            idle_loops = 0;
                            if let Some(j) = jit.as_deref_mut() {
                                j.cycles += done;
                            }
                            // A batching host should not pause; when it does, the stretch ends
                            // after the call's last edge.
                            batch_paused = !batched.is_empty()
                                && deliver_batched(&mut marks.events, &mut batched, observer, host)
                                    == Flow::Pause;
                            if crate::jit::left(outcome) {
                                // The code ran up to a word whose next address it knows, and that
                                // word's Am2910 action; a strobe there is the loop's to clock and
                                // hand over.
                                if crate::jit::strobed(outcome) {
                                    strobe = Some(core.strobe(cycle + done - 1));
                                }
                                cycle += done;
                                pc = crate::jit::address(outcome);
                                core.upc = (pc + 1) & ADDRESS_MASK;
                                if let Some(event) = strobe.take() {
                                    if deliver(&mut marks.events, observer, host, &event)
                                        == Flow::Pause
                                    {
                                        batch_paused = true;
                                    }
                                }
                                if batch_paused {
                                    exit = FastExit::Paused;
                                    stopped = true;
                                    break;
                                }
                                continue 'dispatch;
                            }
                            cycle += done - 1;
                            ended = Some((crate::jit::address(outcome), crate::jit::pass(outcome)));
                        }
                    }
                    let (last, address, pass, fault) = if let Some((address, pass)) = ended {
                        // No table fault inside a block (see `block`).
                        (&ops[usize::from(address)], address, pass, None)
                    } else {
                        let last = interpreted_last;
                        for op in body {
                            if op.touches & extra::PLAIN_MASK == 0 && core.table_busy == 0 {
                                let result = (op.kernel)(core.alu, op, op.d_const, core.sr);
                                if op.touches & touch::STATUS != 0 {
                                    core.sr = (result >> 32) as u8;
                                }
                            } else if op.touches & extra::GUARD == 0 {
                                // No table fault inside a block (see `block`).
                                let _ = core.datapath(op, cycle);
                            } else {
                                // A guard: its case from the status before its edge and the
                                // register, its register action after its datapath; a case that
                                // does not go on to the block's next word leaves the block here.
                                let case = core.guard_case(op);
                                let _ = core.datapath(op, cycle);
                                cycle += 1;
                                match (case >> 16) & 3 {
                                    REG_LOAD_U32 => core.reg = op.seq_d,
                                    REG_DEC_U32 => {
                                        core.reg = core.reg.wrapping_sub(1) & ADDRESS_MASK
                                    }
                                    _ => {}
                                }
                                if case & block::FOLLOW == 0 {
                                    pc = case as u16;
                                    core.upc = (pc + 1) & ADDRESS_MASK;
                                    continue 'dispatch;
                                }
                                continue;
                            }
                            cycle += 1;
                        }
                        let pass = core.pass(last);
                        let fault = core.block_word(last, cycle);
                        (last, last.address, pass, fault)
                    };
                    if strobes(last) {
                        strobe = Some(core.strobe(cycle));
                    }
                    cycle += 1;
                    match last.exit {
                        Exit::Static(next) => {
                            // The register action ran with the word (`datapath`).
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
                    if let Some(event) = strobe.take() {
                        idle_loops = 0;
                        if deliver(&mut marks.events, observer, host, &event) == Flow::Pause {
                            batch_paused = true;
                        }
                    }
                    if batch_paused {
                        exit = FastExit::Paused;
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
                    let fault = core.datapath(op, cycle);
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
                    if !matches!(exit, FastExit::Done) {
                        stopped = true;
                        break;
                    }
                    if let Some(event) = strobe.take() {
                        if deliver(&mut marks.events, observer, host, &event) == Flow::Pause {
                            exit = FastExit::Paused;
                            stopped = true;
                            break;
                        }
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
        // A strobe at the edge of a fault: the host sees it before the fault, as from the full
        // step (the fault wins over a pause).
        if let Some(event) = strobe.take() {
            let _ = deliver(&mut marks.events, observer, host, &event);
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
            data,
            moved,
            single,
            sole,
            ..
        } = core;
        if single {
            self.pipe.set_sole(sole);
        }
        *table_busy = busy;
        *table_clean_from = clean_from;
        self.table.data = data;
        self.block_ops = block_ops;
        self.batched = batched;
        self.block_of = block_of;
        self.jit.put(jit);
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
        if moved {
            // Strobes moved the counters: `live` has stale angle conditions (`live_bits` has
            // followed them).
            self.live_dirty = true;
        }
        exit
    }
}

/// Hands a strobe to the host after the mark events recorded up to its edge, as the run does
/// after a full step. Returns the host's answer.
#[inline(never)]
fn deliver<H: Host + ?Sized, O: Observer + ?Sized>(
    events: &mut Vec<crate::mark::MarkEvent>,
    observer: &mut O,
    host: &mut H,
    event: &StepEvent,
) -> Flow {
    if !events.is_empty() {
        observer.mark_events(events);
        events.clear();
    }
    host.step(event)
}

/// Hands the strobes a compiled call batched to the host, each after the mark events recorded
/// before it, as [`deliver`] does for one; the later mark events stay. Returns `Pause` when the
/// host asked for one at any of them.
#[inline(never)]
fn deliver_batched<H: Host + ?Sized, O: Observer + ?Sized>(
    events: &mut Vec<crate::mark::MarkEvent>,
    batched: &mut Vec<(usize, StepEvent)>,
    observer: &mut O,
    host: &mut H,
) -> Flow {
    let mut taken = 0;
    let mut flow = Flow::Continue;
    for (before, event) in batched.drain(..) {
        if before > taken {
            observer.mark_events(&events[taken..before]);
            taken = before;
        }
        if host.step(&event) == Flow::Pause {
            flow = Flow::Pause;
        }
    }
    events.drain(..taken);
    flow
}

/// Counts the Am2910's data sheet events.
#[cold]
fn count_events(counts: &mut crate::machine::EventCounts, ev: Events) {
    counts.push_on_full += u64::from(ev.push_on_full);
    counts.pop_on_empty += u64::from(ev.pop_on_empty);
    counts.empty_stack_read += u64::from(ev.empty_stack_read);
}
