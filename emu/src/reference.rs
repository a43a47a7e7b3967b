//! The reference machine: a slow, plain composition of the `isa` models, written to be obviously
//! right rather than fast. It decodes every word every cycle through `Microword::decode`, runs
//! the Am2901 as eight slices with ripple carry ([`SliceWord`]) and computes every input of every
//! block every cycle. The tests run it beside [`crate::Machine`] on random programs and compare
//! the whole state cycle by cycle.

use crate::host::StepEvent;
use crate::machine::{
    ArchState, ConfigError, EventCounts, Fault, Options, SequencerState, Stop, StopReason,
    check_config,
};
use isa::am2901::{AluControl, AluModel, CarryMode, Destination, ShiftInputs, SliceWord};
use isa::am2910::{Enable, Inputs, Sequencer};
use isa::image::RomImage;
use isa::machine::{
    AngleUnit, LiveConditions, MachineConfig, Mailbox, Scratchpad, StatusRegister, StepFormer,
    TABLE_SLOTS, TableUnit, Timer, condition, joint_index, linkage_inputs,
};
use isa::microword::{CounterLoad, DSource, StatusLoad, Strobe, YDest};
use std::collections::VecDeque;

/// The reference machine (see the module docs). Its host is built in: a queue of mailbox words
/// fed as space frees, and records of every output and strobe.
#[derive(Clone, Debug)]
pub struct Reference {
    config: MachineConfig,
    options: Options,
    image: RomImage,
    alu: SliceWord,
    status: StatusRegister,
    seq: Sequencer,
    pc: u16,
    cycle: u64,
    angles: AngleUnit,
    table: TableUnit,
    timer: Timer,
    mailbox: Mailbox,
    steps: StepFormer,
    scratch: Scratchpad,
    fault_register: u32,
    out_port: u32,
    stop_request: bool,
    halted: bool,
    fault: Option<Stop>,
    events: EventCounts,
    feed_due: bool,
    /// Words the built-in host still has to write into the mailbox.
    pub pending: VecDeque<u32>,
    /// Every output port write: (cycle, value).
    pub outputs: Vec<(u64, u32)>,
    /// Every strobe.
    pub strobes: Vec<StepEvent>,
}

impl Reference {
    /// The machine at power-on: pipeline at word 0, uPC 1, every block reset.
    pub fn new(
        config: MachineConfig,
        image: RomImage,
        options: Options,
    ) -> Result<Reference, ConfigError> {
        let (width, variant) = check_config(&config)?;
        Ok(Reference {
            alu: SliceWord::new(width, CarryMode::Ripple),
            status: StatusRegister::default(),
            seq: Sequencer::new(variant).with_upc(1),
            pc: 0,
            cycle: 0,
            angles: AngleUnit::new(config.counts_per_turn),
            table: TableUnit::new(config.table_latency),
            timer: Timer::default(),
            mailbox: Mailbox::new(config.mailbox_depth),
            steps: StepFormer::default(),
            scratch: Scratchpad::default(),
            fault_register: 0,
            out_port: 0,
            stop_request: false,
            halted: false,
            fault: None,
            events: EventCounts::default(),
            feed_due: true,
            pending: VecDeque::new(),
            outputs: Vec::new(),
            strobes: Vec::new(),
            config,
            options,
            image,
        })
    }

    /// Plugs a table PROM into socket `slot` (1..=15).
    pub fn set_table(&mut self, slot: usize, words: Vec<i32>) -> Result<(), ConfigError> {
        if !(1..=TABLE_SLOTS).contains(&slot) {
            return Err(ConfigError::TableSlot(slot));
        }
        if words.len() != self.config.counts_per_turn as usize {
            return Err(ConfigError::TableLength {
                slot,
                len: words.len(),
                expected: self.config.counts_per_turn as usize,
            });
        }
        self.table.tables[slot - 1] = words;
        Ok(())
    }

    /// Queues words for the mailbox (written as space frees).
    pub fn queue_mailbox(&mut self, words: impl IntoIterator<Item = u32>) {
        self.pending.extend(words);
        self.feed_due = true;
    }

    /// Sets the host's stop request.
    pub fn set_stop_request(&mut self, stop: bool) {
        self.stop_request = stop;
    }

    /// Runs until a stop or until `max_cycles` cycles have executed in all.
    pub fn run(&mut self, max_cycles: u64) -> Stop {
        loop {
            if let Some(stop) = self.stopped() {
                return stop;
            }
            if self.cycle >= max_cycles {
                return self.stop(StopReason::CycleLimit);
            }
            if let Some(stop) = self.step() {
                return stop;
            }
        }
    }

    /// Whether the machine can no longer run (halted, faulted, or about to execute an
    /// unprogrammed word, which is a fault).
    pub fn stopped(&mut self) -> Option<Stop> {
        if let Some(stop) = self.fault {
            return Some(stop);
        }
        if self.halted {
            return Some(self.stop(StopReason::Halted));
        }
        if self.image.get(usize::from(self.pc)).is_none() {
            return Some(self.set_fault(Fault::UnprogrammedFetch { address: self.pc }));
        }
        None
    }

    /// One cycle. Returns the stop it caused (a halt or a fault at its edge), if any.
    pub fn step(&mut self) -> Option<Stop> {
        if let Some(stop) = self.stopped() {
            return Some(stop);
        }
        if self.feed_due {
            self.feed();
        }
        let address = self.pc;
        let word = self.image.get(usize::from(address))?.decode();
        let width = self.alu.width();
        let mask = width.mask();
        let mut fault = None;
        let mut empty_read = false;

        // 1. The D bus.
        let d = match word.dsrc {
            DSource::IMM => word.imm as i16 as i32 as u32,
            DSource::IMMH => u32::from(word.imm) << 16,
            DSource::TAB => self.table.data,
            DSource::MBOX => self.mailbox.head().unwrap_or_else(|| {
                empty_read = true;
                0
            }),
            DSource::ANG => joint_index(word.stj).map_or(0, |j| self.angles.counters[j]),
            DSource::STEPS => self.steps.latch_word(),
            DSource::ZERO => 0,
            DSource::SCR => self.scratch.read(word.imm),
        } & mask;

        // 3. The condition (before the ALU clocks: it reads the state before the edge).
        let (t1xy, s1neg, c1neg, limit) = self.angles.conditions();
        let live = LiveConditions {
            tick: self.timer.tick,
            mbox: self.mailbox.ready(),
            limit,
            t1xy,
            s1neg,
            c1neg,
            stop: self.stop_request,
        };
        let cond = condition(word.cc, word.pol, &self.status, &live);

        // 4. The Am2910's inputs.
        let seq_d = match word.seq.enable() {
            Enable::PL => word.ba,
            Enable::MAP => match self.mailbox.head() {
                Some(w) => (w & 0x0FFF) as u16,
                None => {
                    empty_read = true;
                    0
                }
            },
            Enable::VECT => self.config.vector,
        };
        let inputs = Inputs {
            instruction: word.seq,
            cc: match cond {
                None => false,
                Some(pass) => !pass,
            },
            ccen_n: cond.is_none(),
            rld_n: word.rld != CounterLoad::LOAD,
            ci: true,
            d: seq_d,
        };

        // 2 and 5. The Am2901 word and its edge, with the board's shift linkage.
        let ctl = AluControl::new(word.src, word.alu, word.dst, word.a, word.b);
        let cn = self.status.carry_in(word.cin);
        let q = self.alu.q();
        let msb = width.msb();
        let carry = self.status.c;
        let out = self.alu.step(&ctl, d, cn, |out| {
            let down = matches!(word.dst, Destination::RAMQD | Destination::RAMD);
            let up = matches!(word.dst, Destination::RAMQU | Destination::RAMU);
            if !down && !up {
                return ShiftInputs::LOW;
            }
            let (ram_in, q_in) = linkage_inputs(
                word.shift,
                down,
                out.f & 1 == 1,
                (out.f >> msb) & 1 == 1,
                q & 1 == 1,
                (q >> msb) & 1 == 1,
                out.flags.n ^ out.flags.v,
                carry,
            );
            if down {
                ShiftInputs {
                    ram3: ram_in,
                    q3: q_in,
                    ram0: false,
                    q0: false,
                }
            } else {
                ShiftInputs {
                    ram0: ram_in,
                    q0: q_in,
                    ram3: false,
                    q3: false,
                }
            }
        });

        // 6. The status register.
        if word.sl == StatusLoad::LOAD {
            self.status = StatusRegister {
                c: out.flags.c,
                v: out.flags.v,
                n: out.flags.n,
                z: out.flags.z,
            };
        }

        // 7. The Am2910 and the pipeline.
        let seq_y = self.seq.evaluate(&inputs).y;
        let events = self.seq.clock(&inputs);
        self.events.push_on_full += u64::from(events.push_on_full);
        self.events.pop_on_empty += u64::from(events.pop_on_empty);
        self.events.empty_stack_read += u64::from(events.empty_stack_read);
        if self.options.strict {
            if events.push_on_full {
                fault = fault.or(Some(Fault::StackOverflow { address }));
            }
            if events.pop_on_empty {
                fault = fault.or(Some(Fault::StackUnderflow { address }));
            }
            if events.empty_stack_read {
                fault = fault.or(Some(Fault::EmptyStackRead { address }));
            }
        }
        self.pc = seq_y;

        // 8. The table unit, from the counters before the edge.
        let lookup = if word.tab != 0 {
            Some((
                word.tab,
                self.angles
                    .index(word.tp, word.tq, word.ts, word.tk, word.tc),
            ))
        } else {
            None
        };
        if let Err(e) = self.table.clock(lookup) {
            fault = fault.or(Some(Fault::table(e)));
        }

        // 9. The timer.
        let load = if word.ydst == YDest::TIMER {
            Some(out.y)
        } else {
            None
        };
        self.timer.clock(load, word.ydst == YDest::TACK);

        // 10. The mailbox.
        if word.dsrc == DSource::MBOX {
            self.mailbox.pop();
            self.feed_due = true;
        }
        if empty_read {
            self.events.mailbox_empty_read += 1;
            if self.options.strict {
                fault = fault.or(Some(Fault::MailboxEmpty { address }));
            }
        }

        // 11. The Y-bus destinations.
        let y = out.y;
        match word.ydst {
            YDest::KREG => self.angles.load_k(word.tk, y),
            YDest::ANG => self.angles.load_counter(word.stj, y),
            YDest::LIMLO => {
                if let Some(j) = joint_index(word.stj) {
                    self.angles.limit_lo[j] = y as i32;
                }
            }
            YDest::LIMHI => {
                if let Some(j) = joint_index(word.stj) {
                    self.angles.limit_hi[j] = y as i32;
                }
            }
            YDest::OUT => {
                self.out_port = y;
                self.outputs.push((self.cycle, y));
            }
            YDest::FAULT => self.fault_register = y,
            YDest::HALT => self.halted = true,
            YDest::SCR => self.scratch.write(word.imm, y),
            YDest::NONE | YDest::TIMER | YDest::TACK => {}
        }

        // 12. The step former.
        self.steps.clock(
            word.stj,
            word.stm,
            word.lev,
            out.flags.n,
            out.flags.z,
            cond == Some(true),
        );
        if word.stb == Strobe::STEP {
            let steps = self.steps.strobe(self.fault_register != 0);
            for (j, &s) in steps.iter().enumerate() {
                let c = self.angles.counters[j];
                self.angles.counters[j] = self.angles.wrap(i64::from(c) + i64::from(s));
            }
            self.strobes.push(StepEvent {
                cycle: self.cycle,
                steps,
            });
        }

        self.cycle += 1;
        if self.feed_due {
            self.feed();
        }
        if let Some(f) = fault {
            return Some(self.set_fault(f));
        }
        if self.halted {
            return Some(self.stop(StopReason::Halted));
        }
        None
    }

    fn feed(&mut self) {
        while self.mailbox.space() > 0 {
            match self.pending.pop_front() {
                Some(w) => {
                    self.mailbox.push(w);
                }
                None => break,
            }
        }
        self.feed_due = false;
    }

    fn stop(&self, reason: StopReason) -> Stop {
        Stop {
            reason,
            cycle: self.cycle,
            address: self.pc,
        }
    }

    fn set_fault(&mut self, fault: Fault) -> Stop {
        let stop = self.stop(StopReason::Fault { fault });
        self.fault = Some(stop);
        stop
    }

    /// Cycles executed.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    /// The whole architectural state.
    pub fn arch_state(&self) -> ArchState {
        let mut ram = [0; 16];
        for (r, v) in ram.iter_mut().enumerate() {
            *v = self.alu.ram(r as u8);
        }
        ArchState {
            cycle: self.cycle,
            address: self.pc,
            ram,
            q: self.alu.q(),
            status: self.status,
            sequencer: SequencerState::of(&self.seq),
            angles: self.angles.clone(),
            table: self.table.clone(),
            timer: self.timer,
            mailbox: self.mailbox.clone(),
            steps: self.steps,
            scratch: self.scratch.clone(),
            fault_register: self.fault_register,
            out_port: self.out_port,
            halted: self.halted,
            events: self.events,
        }
    }
}
