//! The full one-cycle step: every block of the board composed in the order of the crate docs,
//! filling a [`CycleInfo`] for observers. The fast loop (`fast`) must agree with it exactly; it
//! runs every word the fast loop leaves alone and every traced cycle.

use crate::exec::{pack_status, touch, unpack_status};
use crate::host::StepEvent;
use crate::machine::{Fault, Machine};
use crate::observe::CycleInfo;
use crate::pipe::Stage;
use isa::am2901::{AluFlags, Destination, ShiftInputs};
use isa::am2910::{Enable, Inputs};
use isa::machine::{
    AngleUnit, LiveConditions, StatusRegister, condition, joint_index, linkage_inputs,
};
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

impl Machine {
    /// One cycle through the full model. Returns a machine fault raised at this edge (the edge
    /// has been applied in full either way). The caller checks the fetch of the next word.
    pub(crate) fn step_full(&mut self, info: &mut CycleInfo) -> Option<Fault> {
        let address = self.pc;
        // Read in place (a copy of the whole `Op` costs more than the loads of the fields used).
        let op = &self.ops[usize::from(address)];
        let mask = self.mask;
        let mut fault = None;
        let mut mailbox_empty_read = false;

        // 1. The D bus.
        let d = match op.dsrc {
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
        };

        // 3. The condition, from the status register and the live inputs before the edge.
        let live = if op.touches & touch::LIVE_CONDITION != 0 {
            self.live_conditions()
        } else {
            LiveConditions::default()
        };
        let cond = condition(op.cc, op.pol, &self.status, &live);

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
        let action = self.seq.action(&inputs);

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
        let (seq_out, events) = self.seq.step(&inputs);
        self.pc = seq_out.y;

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
        let load = (op.ydst == YDest::TIMER).then_some(y);
        self.timer.clock(load, op.ydst == YDest::TACK);

        // 10. The mailbox.
        let popped = if op.dsrc == DSource::MBOX {
            self.mailbox.pop()
        } else {
            None
        };
        if mailbox_empty_read {
            self.events.mailbox_empty_read += 1;
            if self.options.strict {
                fault = fault.or(Some(Fault::MailboxEmpty { address }));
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

        let peripheral = op.touches & (touch::SLOW | touch::STEP_FORMER | touch::BOARD) != 0;
        let slow = op.touches & touch::SLOW != 0;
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
            next: seq_out.y,
            next_source: Some(action.y),
            stack: Some(action.stack),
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
        if slow || self.timer.tick != tick_before || strobe.is_some() {
            self.live_dirty = true;
        }
        fault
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

/// The angle counters count the strobed steps, modulo a turn.
#[inline]
pub(crate) fn count_steps(angles: &mut AngleUnit, steps: &[i8; isa::machine::JOINTS]) {
    let n = angles.n;
    for (c, &s) in angles.counters.iter_mut().zip(steps) {
        *c = match s {
            1 => {
                if *c + 1 >= n {
                    0
                } else {
                    *c + 1
                }
            }
            -1 => {
                if *c == 0 {
                    n - 1
                } else {
                    *c - 1
                }
            }
            _ => *c,
        };
    }
}
