//! Marks and the idle fast-forward on a small iteration loop: a wait for the timer tick that
//! starts a table lookup every cycle, a body of varying length that reads the wait's last lookup,
//! sets an error sign and strobes, twenty iterations, a halt.

mod common;

use common::{MarkRecorder, MarkWatcher, W, machine_with};
use emu::builder::ImageBuilder;
use emu::reference::Reference;
use emu::{MarkEvent, MarkKind, Options, Recorder, RunLimits, StopReason};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::machine::MachineConfig;
use isa::microword::{
    AngleSel, CarryIn, Condition, DSource, Decoded, Joint, Polarity, StatusLoad, StepMode, Strobe,
    YDest,
};

const PERIOD: u16 = 40;
const COUNTS: u32 = 64;

/// The program and the address of its wait word.
fn iteration_loop() -> (ImageBuilder, u16) {
    let mut b = ImageBuilder::new();
    // 0: the timer period; the Am2910 register counts the iterations.
    b.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        dsrc: DSource::IMM,
        imm: PERIOD,
        ydst: YDest::TIMER,
        seq: Seq::LDCT,
        ba: 19,
        ..W
    });
    b.label("wait");
    let wait = b.here();
    // 1: idle until the tick, looking up table 1 at theta1 every cycle.
    b.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::TICK,
        pol: Polarity::FALSE,
        ba: wait,
        tab: 1,
        tp: AngleSel::T1,
        ..W
    });
    // 2: acknowledge; r2 += 1 (the iteration number).
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: 2,
        ydst: YDest::TACK,
        ..W
    });
    // 3: r1 += the wait's last lookup; the flags.
    b.word(Decoded {
        src: Src::DA,
        alu: Fun::ADD,
        dst: Dst::RAMF,
        a: 1,
        b: 1,
        dsrc: DSource::TAB,
        sl: StatusLoad::LOAD,
        ..W
    });
    // 4: joint 1's error sign from r1; skip the long path when r1 is negative.
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::OR,
        dst: Dst::NOP,
        b: 1,
        stj: Joint::J1,
        stm: StepMode::ERR,
        seq: Seq::CJP,
        cc: Condition::N,
        ba: 8,
        ..W
    });
    // 5..7: the long path.
    for _ in 0..3 {
        b.word(Decoded {
            src: Src::AB,
            alu: Fun::EXOR,
            dst: Dst::RAMF,
            a: 1,
            b: 3,
            ..W
        });
    }
    // 8: the strobe (in the fast loop, which ends its stretch), then 9: the next iteration or
    // the halt.
    b.word(Decoded {
        stb: Strobe::STEP,
        ..W
    });
    b.word(Decoded {
        seq: Seq::RPCT,
        ba: wait,
        ..W
    });
    b.word(Decoded {
        ydst: YDest::HALT,
        ..W
    });
    (b, wait)
}

fn config() -> MachineConfig {
    MachineConfig {
        counts_per_turn: COUNTS,
        ..MachineConfig::default()
    }
}

fn table() -> Vec<i32> {
    (0..COUNTS as i32)
        .map(|i| (i * 7919) % 2001 - 1000)
        .collect()
}

fn machine(b: &ImageBuilder) -> emu::Machine {
    // The block compiler on from the first entry: the marks are the loop's to record around
    // compiled blocks too.
    let options = Options {
        jit_threshold: 1,
        ..Options::strict()
    };
    let mut m = machine_with(b, config(), options);
    m.set_table(1, table()).expect("table 1");
    m
}

/// The fast path's stamps equal what an observer of every cycle sees, in one run and in slices
/// that stop anywhere (inside the wait, on the marked words).
#[test]
fn marks_equal_an_observer_of_every_cycle() {
    let (b, wait) = iteration_loop();
    let marks = vec![wait, wait + 1, 8];
    let mut full = machine(&b);
    let mut watcher = MarkWatcher {
        marks: marks.clone(),
        ..MarkWatcher::default()
    };
    let stop = full.run(&mut (), &mut watcher, RunLimits::until(10_000));
    assert_eq!(stop.reason, StopReason::Halted);
    assert_eq!(watcher.events, watcher.derived);
    for slices in [&[10_000u64][..], &[1, 1, 2, 39, 40, 41, 3, 5, 80, 200]] {
        let mut fast = machine(&b);
        let mut recorder = MarkRecorder {
            marks: marks.clone(),
            ..MarkRecorder::default()
        };
        let mut target = 0;
        for &s in slices.iter().cycle().take(400) {
            target += s;
            if fast
                .run(&mut (), &mut recorder, RunLimits::until(target))
                .reason
                == StopReason::Halted
            {
                break;
            }
        }
        assert_eq!(fast.arch_state(), full.arch_state());
        assert_eq!(recorder.events, watcher.derived, "slices {slices:?}");
    }
    // The wait: entered once per iteration.
    let enters = watcher
        .derived
        .iter()
        .filter(|e| e.address == wait && e.kind == MarkKind::Enter)
        .count();
    assert_eq!(enters, 20);
    let first_leave = watcher
        .derived
        .iter()
        .find(|e| e.address == wait && e.kind == MarkKind::Leave);
    // Loaded at the edge of cycle 0, the timer ticks at the edge of cycle 40; the wait sees it in
    // cycle 41 and the word after it runs in cycle 42.
    assert_eq!(
        first_leave,
        Some(&MarkEvent {
            address: wait,
            cycle: u64::from(PERIOD) + 2,
            kind: MarkKind::Leave
        })
    );
}

/// Busy cycles per iteration from the marks of the wait word and the word after it, as a harness
/// can count them with the machine in the fast loop, equal the count of an observer of every
/// cycle (cycles from the word after a wait to the next wait, the wait's looping excluded, the
/// halt's cycle included).
#[test]
fn iteration_busy_cycles_from_marks() {
    let (b, wait) = iteration_loop();
    // Per cycle.
    struct PerCycle {
        wait: u16,
        busy: u64,
        started: bool,
        iterations: Vec<u64>,
    }
    impl emu::Observer for PerCycle {
        fn cycle(&mut self, info: &emu::CycleInfo, _m: &emu::Machine) -> emu::Flow {
            if info.address == self.wait {
                return emu::Flow::Continue;
            }
            if info.address == self.wait + 1 {
                if self.started {
                    self.iterations.push(self.busy);
                }
                self.started = true;
                self.busy = 0;
            }
            if self.started {
                self.busy += 1;
                if info.halted {
                    self.iterations.push(self.busy);
                }
            }
            emu::Flow::Continue
        }
    }
    let mut per_cycle = PerCycle {
        wait,
        busy: 0,
        started: false,
        iterations: Vec::new(),
    };
    let mut m = machine(&b);
    m.run(&mut (), &mut per_cycle, RunLimits::until(10_000));

    let mut m = machine(&b);
    let mut recorder = MarkRecorder {
        marks: vec![wait, wait + 1],
        ..MarkRecorder::default()
    };
    let stop = m.run(&mut (), &mut recorder, RunLimits::until(10_000));
    assert_eq!(stop.reason, StopReason::Halted);
    let mut iterations = Vec::new();
    let (mut start, mut waited, mut wait_from) = (None::<u64>, 0, None);
    for e in &recorder.events {
        match (e.address == wait, e.kind) {
            (true, MarkKind::Enter) => wait_from = Some(e.cycle),
            (true, MarkKind::Leave) => waited += e.cycle - wait_from.take().unwrap_or(e.cycle),
            (false, MarkKind::Enter) => {
                if let Some(s) = start {
                    iterations.push(e.cycle - s - waited);
                }
                start = Some(e.cycle);
                waited = 0;
            }
            (false, MarkKind::Leave) => {}
        }
    }
    if let (true, Some(s)) = (m.is_halted(), start) {
        iterations.push(m.cycles() - s - waited);
    }
    assert_eq!(iterations.len(), 20);
    assert_eq!(iterations, per_cycle.iterations);
}

/// The wait fast-forwarded (untraced, in slices of every phase against the period) ends in the
/// state the reference reaches cycle by cycle, with the same strobes at the same cycles.
#[test]
fn the_wait_fast_forwarded_equals_the_reference() {
    let (b, _) = iteration_loop();
    for slices in [
        &[10_000u64][..],
        &[1],
        &[3, 38, 39, 40, 41, 2],
        &[7, 100, 13],
    ] {
        let mut m = machine(&b);
        let mut r = Reference::new(config(), b.image(), Options::strict()).expect("reference");
        r.set_table(1, table()).expect("table 1");
        let mut host = Recorder::new();
        let mut target = 0;
        for &s in slices.iter().cycle() {
            target += s;
            let stop = m.run(&mut host, &mut (), RunLimits::until(target));
            assert_eq!(stop, r.run(target), "slices {slices:?}");
            assert_eq!(
                m.arch_state(),
                r.arch_state(),
                "at {target}, slices {slices:?}"
            );
            if stop.reason == StopReason::Halted {
                break;
            }
        }
        assert_eq!(host.steps, r.strobes);
        assert_eq!(host.steps.len(), 20);
    }
}

/// `Options::jit_share` off: a machine compiles the program's code itself even right after
/// another machine of the same program has compiled it (with sharing on it would pick that
/// code up and compile nothing), and runs the same.
#[test]
fn a_machine_that_does_not_share_compiles_its_own_code() {
    let (b, wait) = iteration_loop();
    // Marks of this test alone: the compiled code's key holds them.
    let marks = vec![wait + 1, 3];
    let run = |share: bool| {
        let options = Options {
            jit_threshold: 1,
            jit_share: share,
            ..Options::strict()
        };
        let mut m = machine_with(&b, config(), options);
        m.set_table(1, table()).expect("table 1");
        let mut recorder = MarkRecorder {
            marks: marks.clone(),
            ..MarkRecorder::default()
        };
        let stop = m.run(&mut (), &mut recorder, RunLimits::until(10_000));
        assert_eq!(stop.reason, StopReason::Halted);
        (m.jit_stats(), m.arch_state(), recorder.events)
    };
    let (first, state, events) = run(true);
    assert!(first.calls > 0, "{first:?}");
    let (own, own_state, own_events) = run(false);
    assert!(own.blocks_compiled > 0, "{own:?}");
    assert!(own.calls > 0, "{own:?}");
    assert_eq!(own_state, state);
    assert_eq!(own_events, events);
}
