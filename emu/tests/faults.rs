//! Faults and stops: stack overflow and underflow (counted, or faults in strict mode), fetch of
//! an unprogrammed word, the cycle limit, empty table sockets, the empty mailbox, breakpoints.

mod common;

use common::{W, machine_with};
use emu::builder::ImageBuilder;
use emu::{Fault, Options, Recorder, RunLimits, StopReason};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::machine::MachineConfig;
use isa::microword::{AngleSel, DSource, Decoded, YDest};

const HALT: Decoded = Decoded {
    ydst: YDest::HALT,
    ..W
};

/// Six nested calls on a five-deep stack.
fn deep_calls() -> ImageBuilder {
    let mut b = ImageBuilder::new();
    for a in 0..6u16 {
        b.word(Decoded {
            seq: Seq::CJS,
            ba: a + 1,
            ..W
        });
    }
    b.word(HALT);
    b
}

#[test]
fn stack_overflow_counts_by_default_and_faults_in_strict_mode() {
    let b = deep_calls();
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    let stop = m.run_for(100);
    assert_eq!(stop.reason, StopReason::Halted);
    assert_eq!(m.events().push_on_full, 1);
    assert_eq!(m.sequencer().stack(), &[1, 2, 3, 4, 6]);

    let mut m = machine_with(&b, MachineConfig::default(), Options::strict());
    let stop = m.run_for(100);
    assert_eq!(
        stop.reason,
        StopReason::Fault {
            fault: Fault::StackOverflow { address: 5 }
        }
    );
    assert_eq!(stop.cycle, 6);
    // The fault is sticky.
    assert_eq!(m.run_for(100), stop);

    // The Am2910A's nine words hold them.
    let config = MachineConfig {
        stack_depth: 9,
        ..MachineConfig::default()
    };
    let mut m = machine_with(&b, config, Options::strict());
    assert_eq!(m.run_for(100).reason, StopReason::Halted);
}

#[test]
fn pop_from_the_empty_stack() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        seq: Seq::CJP,
        cc: isa::microword::Condition::Z,
        ba: 2,
        ..W
    }); // 0
    // 1: sets Z and returns through the empty stack: to F, which reads 0.
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        sl: isa::microword::StatusLoad::LOAD,
        seq: Seq::CRTN,
        ..W
    });
    b.word(HALT); // 2
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    let stop = m.run_for(10);
    assert_eq!((stop.reason, stop.cycle), (StopReason::Halted, 4));
    assert_eq!(
        (m.events().pop_on_empty, m.events().empty_stack_read),
        (1, 1)
    );
    let mut m = machine_with(&b, MachineConfig::default(), Options::strict());
    let stop = m.run_for(10);
    assert_eq!(
        stop.reason,
        StopReason::Fault {
            fault: Fault::StackUnderflow { address: 1 }
        }
    );
}

#[test]
fn fetch_from_an_unprogrammed_address() {
    let mut b = ImageBuilder::new();
    b.word(W);
    b.word(Decoded {
        seq: Seq::CJP,
        ba: 0x123,
        ..W
    });
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    let stop = m.run_for(10);
    assert_eq!(
        stop.reason,
        StopReason::Fault {
            fault: Fault::UnprogrammedFetch { address: 0x123 }
        }
    );
    assert_eq!(stop.cycle, 2, "the edge of cycle 1 fetched it");
    assert_eq!(
        stop.to_string(),
        "fault after 2 cycles: fetch from unprogrammed address 0x123"
    );

    // A HALT word's own fetch of the next word is not checked: that word never executes.
    let mut b = ImageBuilder::new();
    b.word(HALT);
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    assert_eq!(m.run_for(10).reason, StopReason::Halted);
}

#[test]
fn the_cycle_limit_stops_a_runaway() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        seq: Seq::CJP,
        ba: 0,
        ..W
    });
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    let stop = m.run(&mut (), &mut (), RunLimits::until(1_000_000));
    assert_eq!(stop.reason, StopReason::CycleLimit);
    assert_eq!(stop.cycle, 1_000_000);
    // Going on from there is allowed.
    assert_eq!(m.run_for(5).cycle, 1_000_005);
}

#[test]
fn an_empty_table_socket() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        tab: 4,
        tp: AngleSel::T1,
        ..W
    });
    b.word(W);
    b.word(W);
    b.word(HALT);
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    let stop = m.run_for(10);
    // The PROM read completes at the next edge.
    assert_eq!(stop.cycle, 2);
    assert_eq!(
        stop.reason,
        StopReason::Fault {
            fault: Fault::table(isa::machine::TableFault::Empty { table: 4 })
        }
    );
    assert_eq!(
        stop.to_string(),
        "fault after 2 cycles: table lookup failed: table 4 is not loaded"
    );
}

#[test]
fn reading_the_empty_mailbox() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 1,
        dsrc: DSource::MBOX,
        imm: 5,
        ..W
    });
    b.word(HALT);
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    assert_eq!(m.run_for(10).reason, StopReason::Halted);
    assert_eq!(m.register(1), 0, "an empty FIFO reads 0");
    assert_eq!(m.events().mailbox_empty_read, 1);
    let mut m = machine_with(&b, MachineConfig::default(), Options::strict());
    assert_eq!(
        m.run_for(10).reason,
        StopReason::Fault {
            fault: Fault::MailboxEmpty { address: 0 }
        }
    );
}

#[test]
fn breakpoints_stop_before_the_word_and_a_run_leaves_them() {
    let mut b = ImageBuilder::new();
    b.word(W);
    b.label("body");
    b.word(W);
    b.word(Decoded {
        seq: Seq::CJP,
        ba: 1,
        ..W
    });
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    m.set_breakpoints(&[m.program().address_of("body").unwrap()]);
    let mut host = Recorder::new();
    let first = m.run(&mut host, &mut (), RunLimits::until(100));
    assert_eq!(
        (first.reason, first.cycle, first.address),
        (StopReason::Breakpoint, 1, 1)
    );
    let second = m.run(&mut host, &mut (), RunLimits::until(100));
    assert_eq!(
        (second.reason, second.cycle, second.address),
        (StopReason::Breakpoint, 3, 1)
    );
}

#[test]
fn bad_configurations_are_errors() {
    let b = deep_calls();
    for config in [
        MachineConfig {
            stack_depth: 4,
            ..MachineConfig::default()
        },
        MachineConfig {
            datapath_bits: 30,
            ..MachineConfig::default()
        },
        MachineConfig {
            counts_per_turn: 2,
            ..MachineConfig::default()
        },
        MachineConfig {
            table_latency: 1,
            ..MachineConfig::default()
        },
        MachineConfig {
            vector: 0x1000,
            ..MachineConfig::default()
        },
        MachineConfig {
            clock_hz: 0,
            ..MachineConfig::default()
        },
    ] {
        let program = emu::Program::new(b.image(), None);
        assert!(emu::Machine::new(config, program, Options::default()).is_err());
    }
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    assert!(m.set_table(0, vec![0; 60_000]).is_err());
    assert!(m.set_table(16, vec![0; 60_000]).is_err());
    let e = m.set_table(1, vec![0; 59_999]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "table 1 has 59999 words; the machine has 60000 counts per turn"
    );
}
