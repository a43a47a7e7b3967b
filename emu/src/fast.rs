//! The hot loop: runs the words that touch only the Am2901, the status register, the Am2910,
//! the table pipeline and the step former's latches, with tracing off.
//!
//! It computes only what is observable: flags only where the status register, the step former
//! or the shift linkage reads them, the shift linkage only for shift destinations, the condition
//! from a truth table that `isa::machine::condition` filled at load, the Am2910 from the Table I
//! actions that `Instruction::action` gave at load, with the sequencer's registers held in locals
//! for the stretch. It must agree exactly with the full step and the reference model: the tests
//! run all three on random programs and compare the state cycle by cycle.
//!
//! Invariants the caller keeps for a stretch of fast cycles: the timer does not tick (the budget
//! ends before it), no word in it is `SLOW` (so the mailbox, the angle counters, the limits, the
//! stop request and the tick flip-flop do not change, and the live conditions stay valid).
//! Scratchpad reads and writes (`dsrc=SCR`, `ydst=SCR`) run here.

use crate::exec::{
    COND_ALWAYS, COND_STATUS, REG_DEC, REG_LOAD, SR_N, SR_Z, ST_CLEAR, ST_POP, ST_PUSH, Y_D, Y_F,
    Y_PC, Y_R, pack_status, touch, unpack_status,
};
use crate::machine::{Fault, Machine};
use isa::am2910::{ADDRESS_MASK, EMPTY_TOS, Events, MAX_STACK_DEPTH, Sequencer};
use isa::machine::{StatusRegister, condition, joint_index};
use isa::microword::{Condition, DSource, Polarity};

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

impl Machine {
    /// Runs at most `budget` fast cycles; stops before a word the fast loop cannot run.
    pub(crate) fn run_fast(&mut self, budget: u64) -> FastExit {
        if self.live_dirty {
            self.live = self.live_conditions();
            self.live_bits = live_bits(&self.live);
            self.live_dirty = false;
        }
        let live = self.live_bits;
        let mask = self.mask;
        let latency_rest = self.config.table_latency - 1;
        let depth = self.seq.variant().stack_depth();
        let variant = self.seq.variant();

        // The Am2910's registers and the status register, held in locals for the stretch.
        let mut upc = self.seq.upc();
        let mut reg = self.seq.register();
        let mut sp = self.seq.stack_pointer();
        let mut stack = [0u16; MAX_STACK_DEPTH];
        stack[..usize::from(sp)].copy_from_slice(self.seq.stack());
        let mut sr = pack_status(&self.status);

        let start = self.cycle;
        let end = start.saturating_add(budget);
        let mut pc = self.pc;
        let mut cycle = start;
        let mut exit = FastExit::Done;
        let generation = self.angle_generation;
        let Machine {
            index_cache,
            ops,
            alu,
            table,
            table_busy,
            angles,
            steps,
            scratch,
            events: counts,
            options,
            ..
        } = self;
        while cycle < end {
            let address = pc;
            let op = &ops[usize::from(pc) & 0x0FFF];
            if op.touches & touch::NOT_FAST != 0 {
                break;
            }
            let d = if op.touches & touch::D_BLOCK == 0 {
                op.d_const
            } else {
                match op.dsrc {
                    DSource::TAB => table.data & mask,
                    DSource::ANG => joint_index(op.stj).map_or(0, |j| angles.counters[j]) & mask,
                    DSource::STEPS => steps.latch_word() & mask,
                    DSource::SCR => scratch.read(op.imm) & mask,
                    _ => op.d_const,
                }
            };
            let result = (op.kernel)(alu, op, d, sr);
            let y_bus = result as u32;
            let flags = (result >> 32) as u8;
            let pass = match op.cond_mode {
                COND_ALWAYS => true,
                COND_STATUS => (op.cond_table >> sr) & 1 != 0,
                _ => ((live >> op.cc as u16) & 1 != 0) == op.live_pass,
            };
            if op.touches & touch::SCRATCH_WRITE != 0 {
                scratch.write(op.imm, y_bus);
            }
            if op.touches & touch::STATUS != 0 {
                sr = flags;
            }

            // The Am2910: Table I's action for this test result and register, then its edge.
            let action = op.actions[usize::from(pass) * 2 + usize::from(reg == 0)];
            let mut ev = Events::NONE;
            let y = if action == 0 {
                // Y = uPC, stack and register hold (CONT, a failed CJP, ...).
                upc
            } else {
                let y = match action & 7 {
                    Y_PC => upc,
                    Y_D => op.seq_d,
                    Y_R => reg,
                    Y_F => {
                        if sp == 0 {
                            ev.empty_stack_read = true;
                            EMPTY_TOS
                        } else {
                            stack[usize::from(sp) - 1]
                        }
                    }
                    _ => 0,
                };
                match (action >> 3) & 3 {
                    ST_PUSH => {
                        if sp < depth {
                            sp += 1;
                        } else {
                            ev.push_on_full = true;
                        }
                        stack[usize::from(sp) - 1] = upc;
                    }
                    ST_POP => {
                        if sp == 0 {
                            ev.pop_on_empty = true;
                        } else {
                            sp -= 1;
                        }
                    }
                    ST_CLEAR => sp = 0,
                    _ => {}
                }
                match action >> 5 {
                    REG_LOAD => reg = op.seq_d,
                    REG_DEC => reg = reg.wrapping_sub(1) & ADDRESS_MASK,
                    _ => {}
                }
                y
            };
            upc = (y + 1) & ADDRESS_MASK;

            if op.touches & touch::TABLE != 0 {
                let slot = &mut index_cache[usize::from(address) & 0x0FFF];
                let index = if slot.0 == generation {
                    slot.1
                } else {
                    let index = angles.index(op.tp, op.tq, op.ts, op.tk, op.tc);
                    *slot = (generation, index);
                    index
                };
                let result = table.clock(Some((op.tab, index)));
                *table_busy = latency_rest;
                if let Err(e) = result {
                    exit = FastExit::Fault(Fault::table(e));
                }
            } else if *table_busy != 0 {
                *table_busy -= 1;
                if let Err(e) = table.clock(None) {
                    exit = FastExit::Fault(Fault::table(e));
                }
            }
            if op.touches & touch::STEP_FORMER != 0 {
                steps.clock(
                    op.stj,
                    op.stm,
                    op.lev,
                    flags & SR_N != 0,
                    flags & SR_Z != 0,
                    pass && op.cond_mode != COND_ALWAYS,
                );
            }
            cycle += 1;
            pc = y;
            if ev.any() {
                counts.push_on_full += u64::from(ev.push_on_full);
                counts.pop_on_empty += u64::from(ev.pop_on_empty);
                counts.empty_stack_read += u64::from(ev.empty_stack_read);
                if options.strict {
                    exit = FastExit::Fault(if ev.push_on_full {
                        Fault::StackOverflow { address }
                    } else if ev.pop_on_empty {
                        Fault::StackUnderflow { address }
                    } else {
                        Fault::EmptyStackRead { address }
                    });
                }
            }
            if !matches!(exit, FastExit::Done) {
                break;
            }
        }
        let ran = cycle - start;
        self.pc = pc;
        self.cycle = cycle;
        self.status = unpack_status(sr);
        self.seq = Sequencer::new(variant)
            .with_register(reg)
            .with_stack(&stack[..usize::from(sp)])
            .with_upc(upc);
        // The timer counted down through the stretch without reaching its tick.
        if self.timer.period != 0 {
            self.timer.count -= ran as u32;
        }
        exit
    }
}
