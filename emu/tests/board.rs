//! The board blocks as the emulator composes them: table latency, the index adder, the timer,
//! the mailbox, the step former and strobe, the scratchpad.

mod common;

use common::{W, addresses, machine, machine_with, traced};
use emu::builder::ImageBuilder;
use emu::{Machine, Options, Recorder, RunLimits, StepEvent, StopReason};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::machine::MachineConfig;
use isa::microword::*;

const HALT: Decoded = Decoded {
    ydst: YDest::HALT,
    ..W
};

/// Loads joint `stj` from `imm`.
fn set_angle(joint: Joint, count: u16) -> Decoded {
    Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::NOP,
        imm: count,
        ydst: YDest::ANG,
        stj: joint,
        ..W
    }
}

/// r[b] <- the D source.
fn read(dsrc: DSource, b: u8) -> Decoded {
    Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b,
        dsrc,
        ..W
    }
}

fn identity_table(n: u32) -> Vec<i32> {
    (0..n as i32).map(|i| 1000 + i).collect()
}

/// A lookup started by word n is on the D bus in word n + latency, not before.
#[test]
fn table_lookup_is_read_exactly_latency_words_later() {
    for latency in [2u32, 3, 4] {
        let mut b = ImageBuilder::new();
        b.word(set_angle(Joint::J1, 5));
        b.word(Decoded {
            tab: 1,
            tp: AngleSel::T1,
            ..W
        }); // word n = 1
        for r in 1..=5 {
            b.word(read(DSource::TAB, r)); // words n+1 .. n+5
        }
        b.word(HALT);
        let config = MachineConfig {
            table_latency: latency,
            counts_per_turn: 16,
            ..MachineConfig::default()
        };
        let mut m = machine_with(&b, config, Options::default());
        m.set_table(1, identity_table(16)).unwrap();
        let stop = m.run_for(100);
        assert_eq!(stop.cycle, 8);
        for r in 1..=5u8 {
            let want = if u32::from(r) >= latency { 1005 } else { 0 };
            assert_eq!(m.register(r) as i32, want, "latency {latency}: word n+{r}");
        }
    }
}

/// `(P + s*Q + K[k] + quarter) mod n` through a table that holds 1000 + its index.
#[test]
fn the_index_adder() {
    let n = 64;
    let cases: &[(AngleSel, AngleSel, Sign, u8, Quarter, u32)] = &[
        (
            AngleSel::T1,
            AngleSel::ZERO,
            Sign::PLUS,
            0,
            Quarter::SIN,
            10,
        ),
        (AngleSel::T1, AngleSel::T2, Sign::PLUS, 0, Quarter::SIN, 30),
        (AngleSel::T1, AngleSel::T2, Sign::MINUS, 0, Quarter::SIN, 54), // 10 - 20 mod 64
        (
            AngleSel::T1,
            AngleSel::ZERO,
            Sign::PLUS,
            1,
            Quarter::COS,
            10 + 5 + 16,
        ),
        (
            AngleSel::T23,
            AngleSel::T4,
            Sign::PLUS,
            0,
            Quarter::SIN,
            20 + 50 + 60 - 64 * 2,
        ),
        (
            AngleSel::T234,
            AngleSel::ZERO,
            Sign::PLUS,
            2,
            Quarter::COS,
            (20 + 50 + 60 + 63 + 16) % 64,
        ),
        (
            AngleSel::T34,
            AngleSel::T6,
            Sign::MINUS,
            0,
            Quarter::SIN,
            (50 + 60 + 64 - 63) % 64,
        ),
    ];
    for &(tp, tq, ts, tk, tc, want) in cases {
        let mut b = ImageBuilder::new();
        b.word(set_angle(Joint::J1, 10));
        b.word(set_angle(Joint::J2, 20));
        b.word(set_angle(Joint::J3, 50));
        b.word(set_angle(Joint::J4, 60));
        b.word(set_angle(Joint::J6, 0xFFFF)); // -1: 63
        b.word(Decoded {
            src: Src::DZ,
            dst: Dst::NOP,
            imm: 5,
            ydst: YDest::KREG,
            tk: 1,
            ..W
        });
        b.word(Decoded {
            src: Src::DZ,
            dst: Dst::NOP,
            imm: 63,
            ydst: YDest::KREG,
            tk: 2,
            ..W
        });
        b.word(Decoded {
            tab: 1,
            tp,
            tq,
            ts,
            tk,
            tc,
            ..W
        });
        b.word(W);
        b.word(read(DSource::TAB, 1));
        b.word(HALT);
        let config = MachineConfig {
            counts_per_turn: n,
            ..MachineConfig::default()
        };
        let mut m = machine_with(&b, config, Options::default());
        m.set_table(1, identity_table(n)).unwrap();
        assert_eq!(m.run_for(100).reason, StopReason::Halted);
        assert_eq!(m.register(1), 1000 + want, "{tp} {ts} {tq} k{tk} {tc}");
        assert_eq!(m.angles()[5], 63);
    }
}

/// A period of P ticks P edges after the load and every P edges after that; TACK clears it.
#[test]
fn the_timer_period() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        imm: 5,
        ydst: YDest::TIMER,
        ..W
    }); // 0: load at edge 0
    b.label("wait");
    let wait = b.here();
    b.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::TICK,
        pol: Polarity::FALSE,
        ba: wait,
        ..W
    }); // 1
    b.word(Decoded {
        ydst: YDest::TACK,
        ..W
    }); // 2
    b.label("wait2");
    let wait2 = b.here();
    b.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::TICK,
        pol: Polarity::FALSE,
        ba: wait2,
        ..W
    }); // 3
    b.word(HALT); // 4
    let mut m = machine(&b);
    let (trace, stop) = traced(&mut m, &mut Recorder::new(), 100);
    assert_eq!(stop.reason, StopReason::Halted);
    // Tick at the edge of cycle 5 (5 edges after the load): the wait word in cycle 6 sees it
    // and leaves. The next tick at edge 10: the second wait leaves in cycle 11.
    assert_eq!(addresses(&trace), [0, 1, 1, 1, 1, 1, 1, 2, 3, 3, 3, 3, 4]);
    insta::assert_snapshot!(trace);
}

/// The fast loop runs between ticks: the same timing untraced, in long stretches.
#[test]
fn the_timer_in_the_fast_loop() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        imm: 1000,
        ydst: YDest::TIMER,
        ..W
    });
    let wait = b.here();
    // Count cycles in r1 while waiting.
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: 1,
        seq: Seq::CJP,
        cc: Condition::TICK,
        pol: Polarity::FALSE,
        ba: wait,
        ..W
    });
    b.word(HALT);
    let mut m = machine(&b);
    let stop = m.run_for(10_000);
    assert_eq!(stop.reason, StopReason::Halted);
    assert_eq!(m.register(1), 1001);
    assert_eq!(stop.cycle, 1003);
}

/// The mailbox: the host feeds it as space frees (depth respected), MBOX reads pop, MBOX is the
/// ready condition.
#[test]
fn the_mailbox_fifo() {
    let mut b = ImageBuilder::new();
    b.label("next");
    b.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::MBOX,
        pol: Polarity::FALSE,
        ba: 3,
        ..W
    }); // 0
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::NOP,
        dsrc: DSource::MBOX,
        ydst: YDest::OUT,
        ..W
    }); // 1
    b.word(Decoded {
        seq: Seq::CJP,
        ba: 0,
        ..W
    }); // 2
    b.label("empty");
    b.word(HALT); // 3
    let config = MachineConfig {
        mailbox_depth: 4,
        ..MachineConfig::default()
    };
    let mut m = machine_with(&b, config, Options::strict());
    let mut host = Recorder::new();
    let words: Vec<u32> = (1..=10).map(|i| i * 0x1111).collect();
    host.queue(words.iter().copied());
    // Before the run, the polling API sees the depth.
    for w in 100..104 {
        assert!(m.push_mailbox(w));
    }
    assert!(!m.push_mailbox(104), "a full FIFO refuses");
    let stop = m.run(&mut host, &mut (), RunLimits::until(1000));
    assert_eq!(stop.reason, StopReason::Halted);
    let got: Vec<u32> = host.outputs.iter().map(|&(_, v)| v).collect();
    let mut want = vec![100, 101, 102, 103];
    want.extend(&words);
    assert_eq!(got, want);
    // Three cycles a word, the last word read at cycle 3 * 13 + 1; then the test that finds
    // the FIFO empty and the halt.
    assert_eq!(host.outputs.last().unwrap().0, 40);
    assert_eq!(stop.cycle, 14 * 3 + 2);
    assert!(host.pending.is_empty());
}

/// The step former: error signs from F, levers, the strobe (-lever * err), the angle counters
/// counting modulo a turn, the fault register holding motion.
#[test]
fn the_step_former_and_strobe() {
    let f = |imm: u16, stj: Joint, stm: StepMode, lev: Lever| Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::NOP,
        imm,
        stj,
        stm,
        lev,
        ..W
    };
    let mut b = ImageBuilder::new();
    b.word(f(5, Joint::J1, StepMode::ERR, Lever::POS)); // err1 = +1, lever +: step -1
    b.word(f(0xFFFF, Joint::J2, StepMode::ERR, Lever::NEG)); // err2 = -1, lever -: step -1
    b.word(f(7, Joint::J3, StepMode::EHI, Lever::FSIGN)); // err3 = +1, lever + (F > 0): step -1
    b.word(f(0xFFFE, Joint::J4, StepMode::ELO, Lever::NEG)); // err4 = -1, lever -: step -1... 
    b.word(f(0, Joint::J5, StepMode::ERR, Lever::NONE)); // err5 = 0
    b.word(f(0xFFFF, Joint::J6, StepMode::ERR, Lever::POS)); // err6 = -1, lever +: step +1
    b.word(Decoded {
        stb: Strobe::STEP,
        ..W
    }); // 6: strobe
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::RAMF,
        b: 1,
        dsrc: DSource::STEPS,
        ..W
    }); // 7: read the latch
    b.word(f(1, Joint::J6, StepMode::ERR, Lever::NONE)); // 8: err6 = +1
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        imm: 9,
        ydst: YDest::FAULT,
        stb: Strobe::STEP,
        ..W
    }); // 9: held
    b.word(HALT);
    let mut m = machine(&b);
    let mut host = Recorder::new();
    let (trace, stop) = traced(&mut m, &mut host, 100);
    assert_eq!(stop.reason, StopReason::Halted);
    assert_eq!(
        host.steps,
        [
            StepEvent {
                cycle: 6,
                steps: [-1, -1, -1, -1, 0, 1]
            },
            StepEvent {
                cycle: 9,
                steps: [0; 6]
            }
        ]
    );
    let n = MachineConfig::default().counts_per_turn;
    assert_eq!(m.angles(), [n - 1, n - 1, n - 1, n - 1, 0, 1]);
    // Two bits a joint from bit 0: step, direction (1 = minus).
    assert_eq!(m.register(1), 0b01_00_11_11_11_11);
    assert_eq!(m.fault_register(), 9);
    insta::assert_snapshot!(trace);
}

/// The scratchpad: written from Y at the edge, read on D (a read of the word being written
/// sees the old value).
#[test]
fn the_scratchpad() {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        imm: 0x0107,
        ydst: YDest::SCR,
        ..W
    }); // s7 = 0x107
    // r1 = s7 + 1 and s7 <- r1's new value in one word: D sees the old 0x107.
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: 1,
        dsrc: DSource::SCR,
        imm: 7,
        ydst: YDest::SCR,
        ..W
    });
    b.word(read(DSource::SCR, 2));
    b.word(HALT);
    let mut m = machine(&b);
    assert_eq!(m.run_for(10).reason, StopReason::Halted);
    assert_eq!(m.register(1), 0x108);
    // Word 2's imm is 0: scratch word 0.
    assert_eq!(m.register(2), 0);
    assert_eq!(m.scratchpad().words[7], 0x108);
}

/// A harness can pause on the host callbacks and poll between slices.
#[test]
fn host_callbacks_pause_the_run() {
    struct PauseOnOutput(Vec<u64>);
    impl emu::Host for PauseOnOutput {
        fn output(&mut self, cycle: u64, _value: u32) -> emu::Flow {
            self.0.push(cycle);
            emu::Flow::Pause
        }
    }
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: 1,
        ydst: YDest::OUT,
        ..W
    });
    b.word(Decoded {
        seq: Seq::CJP,
        ba: 0,
        ..W
    });
    let mut m: Machine = machine(&b);
    let mut host = PauseOnOutput(Vec::new());
    for i in 0..3u64 {
        let stop = m.run(&mut host, &mut (), RunLimits::until(100));
        assert_eq!(stop.reason, StopReason::Paused);
        assert_eq!(stop.cycle, 2 * i + 1);
        assert_eq!(m.out_port(), i as u32 + 1);
    }
    assert_eq!(host.0, [0, 2, 4]);
}
