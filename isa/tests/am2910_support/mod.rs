//! A minimal board around the Am2910 for the tests: a microprogram ROM, a pipeline register
//! and a visit counter per address. Each word carries its own pin levels for CC, /CCEN and /RLD.

// Each test file uses a different part of this board.
#![allow(dead_code)]

use isa::am2910::{Events, Inputs, Instruction, Sequencer, Variant};

/// One microword: the sequencer fields and the condition levels it sees.
#[derive(Clone, Copy, Debug)]
pub struct Word {
    pub instruction: Instruction,
    pub d: u16,
    pub cc: bool,
    pub ccen_n: bool,
    pub rld_n: bool,
}

impl Word {
    /// The word with D = 0, CC LOW, /CCEN LOW (the test passes), /RLD HIGH.
    pub const fn new(instruction: Instruction) -> Self {
        Self {
            instruction,
            d: 0,
            cc: false,
            ccen_n: false,
            rld_n: true,
        }
    }
    pub const fn d(self, d: u16) -> Self {
        Self { d, ..self }
    }
    /// CC HIGH with /CCEN LOW: the test fails.
    pub const fn fail(self) -> Self {
        Self { cc: true, ..self }
    }
    pub const fn inputs(self) -> Inputs {
        Inputs::new(self.instruction)
            .with_d(self.d)
            .with_cc(self.cc)
            .with_ccen_n(self.ccen_n)
            .with_rld_n(self.rld_n)
    }
}

/// What a run did.
#[derive(Debug)]
pub struct Run {
    /// The sequencer at the end.
    pub sequencer: Sequencer,
    /// How often the word at each address was in the pipeline register.
    pub visits: Vec<u32>,
    /// The address of every word executed, in order.
    pub trace: Vec<u16>,
    /// The events of every edge that had one, with the address of the word executing.
    pub events: Vec<(u16, Events)>,
    /// Whether the run reached the halt address (rather than the cycle limit).
    pub halted: bool,
}

/// Runs `program` (4096 words, CONT where not given) from power-on with the pipeline holding JZ,
/// CI HIGH, until the word at `halt` reaches the pipeline or `max_cycles` edges have passed.
pub fn run(variant: Variant, program: &[(u16, Word)], halt: u16, max_cycles: usize) -> Run {
    run_from(Sequencer::new(variant), program, halt, max_cycles)
}

/// [`run`] starting from the given sequencer state instead of power-on.
pub fn run_from(
    mut sequencer: Sequencer,
    program: &[(u16, Word)],
    halt: u16,
    max_cycles: usize,
) -> Run {
    let mut rom = vec![Word::new(Instruction::CONT); 4096];
    for &(address, word) in program {
        rom[usize::from(address)] = word;
    }
    let mut pipeline = Word::new(Instruction::JZ);
    let mut address = None::<u16>;
    let mut visits = vec![0; 4096];
    let mut trace = Vec::new();
    let mut events = Vec::new();
    for _ in 0..max_cycles {
        let (outputs, edge_events) = sequencer.step(&pipeline.inputs());
        if edge_events.any() {
            events.push((address.unwrap_or(u16::MAX), edge_events));
        }
        let next = outputs.y;
        pipeline = rom[usize::from(next)];
        address = Some(next);
        if next == halt {
            return Run {
                sequencer,
                visits,
                trace,
                events,
                halted: true,
            };
        }
        visits[usize::from(next)] += 1;
        trace.push(next);
    }
    Run {
        sequencer,
        visits,
        trace,
        events,
        halted: false,
    }
}
