//! The full one-cycle step: every block of the board composed in the order of the crate docs,
//! filling a [`CycleInfo`] for observers. The fast loop (`fast`) must agree with it exactly; it
//! runs every word the fast loop leaves alone and every traced cycle.

use crate::exec::{COND_ALWAYS, COND_STATUS, pack_status, touch, unpack_status};
use crate::host::StepEvent;
use crate::machine::{Fault, Machine};
use crate::observe::CycleInfo;
use crate::pipe::Stage;
use isa::am2901::{AluFlags, Destination, ShiftInputs};
use isa::am2910::{Enable, Events, Inputs, StackOp, YSource};
use isa::machine::{AngleUnit, StatusRegister, condition, joint_index, linkage_inputs};
use isa::microword::{DSource, Strobe, YDest};

/// The Am2910 inputs for a word: /CCEN and CC from the condition (`None` = ALWAYS), D from the
/// source its enable selects.
#[inline]
pub(crate) fn sequencer_inputs(
    instruction: isa::am2910::Instruction,
    cond: Option<bool>,
    rld_n: bool,
    d: u16,
) -> Inputs {
    Inputs {
        instruction,
        cc: cond.is_some_and(|pass| !pass),
        ccen_n: cond.is_none(),
        rld_n,
        ci: true,
        d,
    }
}

/// The word-end shift inputs for a shift destination, from the board's linkage.
#[inline]
pub(crate) fn shift_inputs(
    dst: Destination,
    linkage: isa::microword::Linkage,
    f: u32,
    q: u32,
    msb: u32,
    sign: bool,
    carry: bool,
) -> ShiftInputs {
    let down = matches!(dst, Destination::RAMQD | Destination::RAMD);
    let (ram_in, q_in) = linkage_inputs(
        linkage,
        down,
        f & 1 != 0,
        (f >> msb) & 1 != 0,
        q & 1 != 0,
        (q >> msb) & 1 != 0,
        sign,
        carry,
    );
    if down {
        ShiftInputs {
            ram3: ram_in,
            q3: q_in,
            ..ShiftInputs::LOW
        }
    } else {
        ShiftInputs {
            ram0: ram_in,
            q0: q_in,
            ..ShiftInputs::LOW
        }
    }
}

/// Words whose cycle is more than the Am2901, the status register, the Am2910, the table unit
/// and the timer's count: everything else the full step does (mailbox, Y-bus destinations, the
/// step former, the strobe, the tick's acknowledge). A plain word's D is its constant or the
/// table's data register (the other blocks' D is for [`touch::D_BLOCK`] words not from TAB).
const NOT_PLAIN: u16 = touch::SLOW | touch::BOARD | touch::STEP_FORMER | touch::SCRATCH_WRITE;

/// What the rare blocks (steps 10 to 12, [`Machine::rare_blocks`]) did in a cycle.
#[derive(Default)]
struct Rare {
    /// The mailbox word taken out.
    popped: Option<u32>,
    /// The output port write.
    output: Option<u32>,
    /// The word halted the machine.
    halted: bool,
    /// A scratchpad write: (address, old value, new value).
    scratch: Option<(u8, u32, u32)>,
    /// The step strobe.
    strobe: Option<StepEvent>,
}

impl Machine {
    /// One cycle through the full model. Returns a machine fault raised at this edge (the edge
    /// has been applied in full either way). The caller checks the fetch of the next word.
    #[inline]
    pub(crate) fn step_full(&mut self, info: &mut CycleInfo) -> Option<Fault> {
        let op = &self.ops[usize::from(self.pc)];
        if op.touches & NOT_PLAIN == 0
            && (op.touches & touch::D_BLOCK == 0 || op.dsrc == DSource::TAB)
        {
            self.step_word::<true>(info)
        } else {
            self.step_word::<false>(info)
        }
    }

    /// [`Machine::step_full`] for one kind of word: with `PLAIN`, a word that touches none of
    /// [`NOT_PLAIN`] and takes D from itself or the table, whose cycle leaves the blocks of steps
    /// 10 to 12 alone (one source, two instances: the common word's leaves the rare blocks out).
    fn step_word<const PLAIN: bool>(&mut self, info: &mut CycleInfo) -> Option<Fault> {
        let address = self.pc;
        // Read in place (a copy of the whole `Op` costs more than the loads of the fields used).
        let op = &self.ops[usize::from(address)];
        let mask = self.mask;
        let mut fault = None;
        let mut mailbox_empty_read = false;

        // 1. The D bus: the word's constant unless a block drives it (MBOX words are SLOW).
        let d = if op.touches & (touch::D_BLOCK | touch::SLOW) == 0 {
            op.d_const
        } else if PLAIN {
            // A plain word's block is the table.
            self.table.data & mask
        } else {
            match op.dsrc {
                DSource::IMM | DSource::IMMH | DSource::ZERO => op.d_const,
                DSource::TAB => self.table.data & mask,
                DSource::MBOX => match self.mailbox.head() {
                    Some(w) => w & mask,
                    None => {
                        mailbox_empty_read = true;
                        0
                    }
                },
                DSource::ANG => joint_index(op.stj).map_or(0, |j| self.angles.counters[j]) & mask,
                DSource::STEPS => self.steps.latch_word() & mask,
                DSource::SCR => self.scratch.read(op.imm) & mask,
            }
        };

        // 3. The condition, from the status register and the live inputs before the edge (a
        // status test from the word's truth table of `condition`).
        let cond = match op.cond_mode {
            COND_ALWAYS => None,
            COND_STATUS => Some((op.cond_table >> pack_status(&self.status)) & 1 != 0),
            _ => condition(op.cc, op.pol, &self.status, &self.live_conditions()),
        };

        // 4. The Am2910's D and its inputs.
        let seq_d = match op.seq.enable() {
            Enable::PL => op.ba,
            Enable::MAP => match self.mailbox.head() {
                Some(w) => (w & 0x0FFF) as u16,
                None => {
                    mailbox_empty_read = true;
                    0
                }
            },
            Enable::VECT => self.config.vector,
        };
        let inputs = sequencer_inputs(op.seq, cond, op.rld_n, seq_d);

        // 2 and 5. The Am2901 word (Cn = `StatusRegister::carry_in(cin)`), the shift linkage and
        // the edge of RAM[B] and Q: `FastAlu` with this word's control (see `kernel`).
        let result = (op.kernel_flags)(&mut self.alu, op, d, pack_status(&self.status));
        let y = result as u32;
        let flags = unpack_status((result >> 32) as u8);
        let flags = AluFlags {
            c: flags.c,
            v: flags.v,
            n: flags.n,
            z: flags.z,
        };

        // 6. The status register.
        if op.touches & touch::STATUS != 0 {
            self.status = StatusRegister {
                c: flags.c,
                v: flags.v,
                n: flags.n,
                z: flags.z,
            };
        }

        // 7. The Am2910 and the pipeline register.
        // The word's Table I lines (with /RLD) say when the edge only advances uPC.
        let line = usize::from(cond.unwrap_or(true)) * 2 + usize::from(self.seq.register() == 0);
        let (next, next_source, stack, events) = if op.actions[line] == 0 {
            (
                self.seq.advance(inputs.ci),
                YSource::PC,
                StackOp::Hold,
                Events::NONE,
            )
        } else {
            let (action, seq_out, events) = self.seq.step_action(&inputs);
            (seq_out.y, action.y, action.stack, events)
        };
        self.pc = next;

        // 8. The table unit, indexed by the counters before the edge.
        let lookup =
            (op.tab != 0).then(|| (op.tab, self.angles.index(op.tp, op.tq, op.ts, op.tk, op.tc)));
        let issue = lookup.map(|(tab, index)| Stage::lookup(&self.table.tables, tab, index));
        if issue.is_some_and(|s| s.bad()) {
            self.table_clean_from = self.cycle + u64::from(self.config.table_latency);
        }
        // A settled pipeline's clock changes nothing (the fast loop relies on the same).
        if lookup.is_some() || self.table_busy != 0 {
            if let Err(e) = self.table.clock(lookup) {
                fault = fault.or(Some(Fault::table(e)));
            }
            self.pipe.follow(issue);
        }
        if lookup.is_some() {
            self.table_busy = self.config.table_latency - 1;
        } else {
            self.table_busy = self.table_busy.saturating_sub(1);
        }

        // 9. The timer.
        let tick_before = self.timer.tick;
        if PLAIN {
            self.timer.clock(None, false);
        } else {
            let load = (op.ydst == YDest::TIMER).then_some(y);
            self.timer.clock(load, op.ydst == YDest::TACK);
        }
        // 10 to 12 (the rare blocks).
        let Rare {
            popped,
            output,
            halted,
            scratch,
            strobe,
        } = if PLAIN {
            Rare::default()
        } else {
            self.rare_blocks(y, flags, cond, address, mailbox_empty_read, &mut fault)
        };

        let op = &self.ops[usize::from(address)];
        let peripheral =
            !PLAIN && op.touches & (touch::SLOW | touch::STEP_FORMER | touch::BOARD) != 0;
        let slow = !PLAIN && op.touches & touch::SLOW != 0;
        // The sequencer's fault comes first (counted after the word's last use of `op`).
        if events.any() {
            fault = self.sequencer_events(events, address).or(fault);
        }
        *info = CycleInfo {
            cycle: self.cycle,
            address,
            d,
            y,
            flags,
            condition: cond,
            next,
            next_source: Some(next_source),
            stack: Some(stack),
            sequencer_events: events,
            lookup,
            popped,
            mailbox_empty_read,
            output,
            strobe,
            halted,
            scratch,
            peripheral,
        };
        self.cycle += 1;
        // The live inputs change only through slow words (mailbox, angles, limits, timer) and
        // the timer's own tick.
        if slow || self.timer.tick != tick_before || (!PLAIN && strobe.is_some()) {
            self.live_dirty = true;
        }
        fault
    }

    /// Steps 10 to 12 of the full step: the mailbox, the Y-bus destinations, the step former
    /// and the strobe; a fault of the mailbox goes into `fault`.
    #[inline]
    fn rare_blocks(
        &mut self,
        y: u32,
        flags: AluFlags,
        cond: Option<bool>,
        address: u16,
        mailbox_empty_read: bool,
        fault: &mut Option<Fault>,
    ) -> Rare {
        let op = &self.ops[usize::from(address)];
        // 10. The mailbox.
        let popped = if op.dsrc == DSource::MBOX {
            self.mailbox.pop()
        } else {
            None
        };
        if mailbox_empty_read {
            self.events.mailbox_empty_read += 1;
            if self.options.strict {
                *fault = fault.or(Some(Fault::MailboxEmpty { address }));
            }
        }

        // 11. The Y-bus destinations.
        let mut output = None;
        let mut halted = false;
        let mut scratch = None;
        match op.ydst {
            YDest::NONE | YDest::TIMER | YDest::TACK => {}
            YDest::KREG => self.angles.load_k(op.tk, y),
            YDest::ANG => self.angles.load_counter(op.stj, y),
            YDest::LIMLO => {
                if let Some(j) = joint_index(op.stj) {
                    self.angles.limit_lo[j] = y as i32;
                }
            }
            YDest::LIMHI => {
                if let Some(j) = joint_index(op.stj) {
                    self.angles.limit_hi[j] = y as i32;
                }
            }
            YDest::OUT => {
                self.out_port = y;
                output = Some(y);
            }
            YDest::FAULT => self.fault_register = y,
            YDest::HALT => {
                halted = true;
                self.halted = true;
            }
            YDest::SCR => {
                let old = self.scratch.read(op.imm);
                self.scratch.write(op.imm, y);
                scratch = Some((op.imm as u8, old, y));
            }
        }

        // 12. The step former and the strobe.
        self.steps.clock(
            op.stj,
            op.stm,
            op.lev,
            flags.n,
            flags.z,
            cond.unwrap_or(false),
        );
        let strobe = (op.stb == Strobe::STEP).then(|| {
            let steps = self.steps.strobe(self.fault_register != 0);
            count_steps(&mut self.angles, &steps);
            StepEvent {
                cycle: self.cycle,
                steps,
            }
        });

        Rare {
            popped,
            output,
            halted,
            scratch,
            strobe,
        }
    }

    /// Counts the Am2910's events; in strict mode the first is a fault.
    #[cold]
    pub(crate) fn sequencer_events(
        &mut self,
        events: isa::am2910::Events,
        address: u16,
    ) -> Option<Fault> {
        self.events.push_on_full += u64::from(events.push_on_full);
        self.events.pop_on_empty += u64::from(events.pop_on_empty);
        self.events.empty_stack_read += u64::from(events.empty_stack_read);
        if !self.options.strict {
            return None;
        }
        if events.push_on_full {
            Some(Fault::StackOverflow { address })
        } else if events.pop_on_empty {
            Some(Fault::StackUnderflow { address })
        } else {
            Some(Fault::EmptyStackRead { address })
        }
    }
}

/// The angle counters count the strobed steps, modulo a turn; returns the new counts (formed
/// in registers and stored once, so a reader right after does not stall on narrow stores).
#[inline]
pub(crate) fn count_steps(
    angles: &mut AngleUnit,
    steps: &[i8; isa::machine::JOINTS],
) -> [u32; isa::machine::JOINTS] {
    let n = angles.n;
    let mut counters = angles.counters;
    // The steps as the bytes of one word, each joint's taken out by a shift: scalar code, which
    // is shorter here than the vector code the compiler makes of six bytes and six words.
    let packed = isa::machine::joint_bytes(steps);
    for (j, c) in counters.iter_mut().enumerate() {
        let s = i32::from((packed >> (8 * j)) as u8 as i8);
        // A count stays below `n`: one step up or down passes `n - 1` or 0 only by wrapping,
        // and the sum is then `n` or `u32::MAX`, not below `n` (no branch on the step).
        let v = c.wrapping_add(s as u32);
        let wrapped = if s > 0 { 0 } else { n.wrapping_sub(1) };
        *c = if v >= n { wrapped } else { v };
    }
    angles.counters = counters;
    counters
}
