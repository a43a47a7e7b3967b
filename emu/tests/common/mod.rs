//! Helpers for the emulator's tests: build machines from `Decoded` words, run them, trace them.
#![allow(dead_code)]

use emu::builder::ImageBuilder;
use emu::trace::{TextTrace, TraceFilter};
use emu::{Machine, Options, Program, Recorder, RunLimits, Stop};
use isa::machine::MachineConfig;
use isa::microword::Decoded;

/// The all-defaults word: `CONT`, no register written.
pub const W: Decoded = Decoded::DEFAULT;

/// A machine for a builder's program, with its symbols.
pub fn machine_with(b: &ImageBuilder, config: MachineConfig, options: Options) -> Machine {
    let program = Program::new(b.image(), Some(b.symbols()));
    Machine::new(config, program, options).expect("test configuration")
}

/// A default machine (32 bits, Am2910, 60000 counts) for a builder's program.
pub fn machine(b: &ImageBuilder) -> Machine {
    machine_with(b, MachineConfig::default(), Options::default())
}

/// Runs to a stop (at most `max` cycles) with the text trace; returns the trace and the stop.
pub fn traced(m: &mut Machine, host: &mut Recorder, max: u64) -> (String, Stop) {
    let mut trace = TextTrace::new(Vec::new(), TraceFilter::all());
    let stop = m.run(host, &mut trace, RunLimits::until(max));
    let text = String::from_utf8(trace.into_inner()).expect("the trace is text");
    (text, stop)
}

/// The addresses executed, in order, from a text trace.
pub fn addresses(trace: &str) -> Vec<u16> {
    trace
        .lines()
        .map(|l| {
            let field = l.split_whitespace().nth(1).expect("address column");
            u16::from_str_radix(field, 16).expect("hex address")
        })
        .collect()
}

/// An observer that watches no cycle and records the mark events of `marks` (the fast path).
#[derive(Debug, Default)]
pub struct MarkRecorder {
    pub marks: Vec<u16>,
    pub events: Vec<emu::MarkEvent>,
}

impl emu::Observer for MarkRecorder {
    fn interest(&self, _cycle: u64) -> emu::Interest {
        emu::Interest::Idle { until: u64::MAX }
    }
    fn cycle(&mut self, _info: &emu::CycleInfo, _machine: &Machine) -> emu::Flow {
        emu::Flow::Continue
    }
    fn marks(&self) -> &[u16] {
        &self.marks
    }
    fn mark(&mut self, event: &emu::MarkEvent) {
        self.events.push(*event);
    }
}

/// An observer of every cycle that derives the mark events of `marks` from the executed
/// addresses (`derived`), and also records the ones the machine gives it (`events`).
#[derive(Debug, Default)]
pub struct MarkWatcher {
    pub marks: Vec<u16>,
    pub previous: Option<u16>,
    pub derived: Vec<emu::MarkEvent>,
    pub events: Vec<emu::MarkEvent>,
}

impl emu::Observer for MarkWatcher {
    fn cycle(&mut self, info: &emu::CycleInfo, _machine: &Machine) -> emu::Flow {
        let (a, cycle) = (info.address, info.cycle);
        if let Some(p) = self.previous {
            if p != a && self.marks.contains(&p) {
                self.derived.push(emu::MarkEvent {
                    address: p,
                    cycle,
                    kind: emu::MarkKind::Leave,
                });
            }
        }
        if self.marks.contains(&a) && self.previous != Some(a) {
            self.derived.push(emu::MarkEvent {
                address: a,
                cycle,
                kind: emu::MarkKind::Enter,
            });
        }
        self.previous = Some(a);
        // The machine hands a cycle's events over before the cycle's call.
        assert_eq!(
            self.events.len(),
            self.derived.len(),
            "events of cycle {cycle}"
        );
        emu::Flow::Continue
    }
    fn marks(&self) -> &[u16] {
        &self.marks
    }
    fn mark(&mut self, event: &emu::MarkEvent) {
        self.events.push(*event);
    }
}
