//! The fast machine (fast loop and full step) equals the plain reference model, cycle for cycle,
//! on random programs: random valid words, random images, random machine configurations, tables,
//! mailbox words and stop requests, run in random slices.

use emu::reference::Reference;
use emu::trace::{TextTrace, TraceFilter};
use emu::{JitStats, Machine, Options, Program, Recorder, RunLimits, StopReason};
use isa::am2901::{Destination, Function, Source};
use isa::am2910::Instruction;
use isa::image::RomImage;
use isa::machine::MachineConfig;
use isa::microword::*;
use proptest::prelude::*;

/// One random word from 27 random numbers; branch targets stay inside the image most of the time.
fn word(r: &[u32; 27], len: u16) -> Decoded {
    fn pick<T: Copy>(all: &[T], r: u32) -> T {
        all[r as usize % all.len()]
    }
    let target = if r[12] % 16 == 0 {
        (r[12] >> 4) as u16 & 0x0FFF
    } else {
        (r[12] >> 4) as u16 % len
    };
    let mut w = Decoded {
        src: pick(&Source::ALL, r[0]),
        alu: pick(&Function::ALL, r[1]),
        dst: pick(&Destination::ALL, r[2]),
        a: (r[3] % 16) as u8,
        b: (r[4] % 16) as u8,
        cin: pick(CarryIn::ALL, r[5]),
        shift: pick(Linkage::ALL, r[6]),
        sl: pick(StatusLoad::ALL, r[7]),
        seq: pick(&Instruction::ALL, r[8]),
        cc: pick(Condition::ALL, r[9]),
        pol: pick(Polarity::ALL, r[10]),
        rld: if r[11] % 8 == 0 {
            CounterLoad::LOAD
        } else {
            CounterLoad::NO
        },
        ba: target,
        dsrc: pick(DSource::ALL, r[13]),
        // Mostly no Y-bus destination; HALT rarely.
        ydst: match pick(YDest::ALL, r[14] >> 2) {
            _ if r[14] % 4 != 0 => YDest::NONE,
            YDest::HALT => YDest::SCR,
            y => y,
        },
        imm: if r[15] % 2 == 0 {
            (r[15] >> 1) as u16 % 8
        } else {
            (r[15] >> 1) as u16
        },
        // Mostly no lookup; tables 1..3 are loaded, the others are empty sockets (a fault).
        tab: match r[16] % 16 {
            0..=9 => 0,
            10..=14 => (1 + r[16] / 16 % 3) as u8,
            _ => (r[16] / 16 % 16) as u8,
        },
        tp: pick(AngleSel::ALL, r[17]),
        tq: pick(AngleSel::ALL, r[18]),
        ts: pick(Sign::ALL, r[19]),
        tc: pick(Quarter::ALL, r[20]),
        tk: (r[21] % 8) as u8,
        stj: pick(Joint::ALL, r[22]),
        stm: pick(StepMode::ALL, r[23]),
        lev: pick(Lever::ALL, r[24]),
        stb: if r[25] % 6 == 0 {
            Strobe::STEP
        } else {
            Strobe::NO
        },
        spare: 0,
    };
    // HALT now and then, so halts meet faults and the other stops.
    if r[26] % 97 == 0 {
        w.ydst = YDest::HALT;
    }
    w
}

#[derive(Debug, Clone)]
struct Case {
    words: Vec<[u32; 27]>,
    holes: Vec<u16>,
    counts: u32,
    latency: u32,
    stack: usize,
    depth: usize,
    bits: u32,
    strict: bool,
    stop: bool,
    vector: u16,
    mailbox: Vec<u32>,
    tables: Vec<Vec<i32>>,
    slices: Vec<u64>,
    traced: bool,
    /// The block compiler on (it compiles only the 32-bit board at latency 2), and its
    /// threshold: low, so the short random runs enter compiled blocks.
    jit: bool,
    jit_threshold: u32,
}

/// The machine's options for a case.
fn options(case: &Case) -> Options {
    Options {
        strict: case.strict,
        jit: case.jit,
        jit_threshold: case.jit_threshold,
        ..Options::default()
    }
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::collection::vec(prop::array::uniform27(any::<u32>()), 1..48),
        prop::collection::vec(any::<u16>(), 0..3),
        prop::sample::select(vec![16u32, 60, 4096]),
        2u32..5,
        prop::sample::select(vec![5usize, 9]),
        prop::sample::select(vec![0usize, 1, 4, 32]),
        prop::sample::select(vec![32u32, 32, 16, 8]),
        (any::<bool>(), any::<bool>()),
        any::<u16>(),
        prop::collection::vec(any::<u32>(), 0..12),
        (
            any::<u64>(),
            prop::collection::vec(
                prop::sample::select(vec![1u64, 1, 2, 3, 7, 40, 300, 2000]),
                1..12,
            ),
            any::<bool>(),
        ),
    )
        .prop_map(
            |(
                words,
                holes,
                counts,
                latency,
                stack,
                depth,
                bits,
                (strict, stop),
                vector,
                mailbox,
                (seed, slices, traced),
            )| {
                let mut x = seed | 1;
                let mut next = move || {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as i32
                };
                let tables = (0..3)
                    .map(|_| (0..counts).map(|_| next()).collect())
                    .collect();
                let vector = vector % words.len() as u16;
                // Three cases in four with the JIT, compiling after 1 to 4 entries.
                let jit = (seed >> 40) & 3 != 0;
                let jit_threshold = 1 + ((seed >> 42) & 3) as u32;
                Case {
                    words,
                    holes,
                    counts,
                    latency,
                    stack,
                    depth,
                    bits,
                    strict,
                    stop,
                    vector,
                    mailbox,
                    tables,
                    slices,
                    traced,
                    jit,
                    jit_threshold,
                }
            },
        )
}

fn build(case: &Case) -> (MachineConfig, RomImage) {
    let len = case.words.len() as u16;
    let mut image = RomImage::new();
    for (a, r) in case.words.iter().enumerate() {
        image.set(a, word(r, len).encode());
    }
    // A few unprogrammed holes: fetching one is a fault.
    let keep: Vec<(usize, usize)> = {
        let holes: Vec<usize> = case
            .holes
            .iter()
            .map(|h| usize::from(*h % len))
            .filter(|&h| h != 0)
            .collect();
        (0..usize::from(len))
            .filter(|a| !holes.contains(a))
            .map(|a| (a, a + 1))
            .collect()
    };
    image.restrict_to(&keep);
    let config = MachineConfig {
        datapath_bits: case.bits,
        stack_depth: case.stack,
        counts_per_turn: case.counts,
        table_latency: case.latency,
        mailbox_depth: case.depth,
        vector: case.vector,
        clock_hz: 5_000_000,
    };
    (config, image)
}

/// The machine and the reference of `case`'s random program, with its tables, mailbox words
/// (the machine's through a recording host) and stop request.
fn machine_and_reference(case: &Case) -> (Machine, Reference, Recorder) {
    let (config, image) = build(case);
    let options = options(case);
    let mut m = Machine::new(config.clone(), Program::new(image.clone(), None), options).unwrap();
    let mut r = Reference::new(config, image, options).unwrap();
    for (slot, t) in case.tables.iter().enumerate() {
        m.set_table(slot + 1, t.clone()).unwrap();
        r.set_table(slot + 1, t.clone()).unwrap();
    }
    let mut host = Recorder::new();
    host.queue(case.mailbox.iter().copied());
    r.queue_mailbox(case.mailbox.iter().copied());
    m.set_stop_request(case.stop);
    r.set_stop_request(case.stop);
    (m, r, host)
}

fn check(case: &Case) -> Result<(), TestCaseError> {
    let (mut m, mut r, mut host) = machine_and_reference(case);
    let mut trace = TextTrace::new(std::io::sink(), TraceFilter::all());
    let mut target = 0;
    for &slice in &case.slices {
        target += slice;
        let stop_m = if case.traced {
            m.run(&mut host, &mut trace, RunLimits::until(target))
        } else {
            m.run(&mut host, &mut (), RunLimits::until(target))
        };
        let stop_r = r.run(target);
        prop_assert_eq!(stop_m, stop_r);
        prop_assert_eq!(m.arch_state(), r.arch_state());
        prop_assert_eq!(&host.outputs, &r.outputs);
        prop_assert_eq!(&host.steps, &r.strobes);
        if stop_m.reason != StopReason::CycleLimit {
            break;
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Random programs in random slices: the same stops, states, outputs and strobes.
    #[test]
    fn fast_and_full_paths_equal_the_reference(case in case()) {
        check(&case)?;
    }
}

/// The same on one long program without faults, slice by slice and in one go: long fast
/// stretches (the timer budget, the table pipeline settling) must not drift.
#[test]
fn long_runs_do_not_drift() {
    let b = emu::bench::workload();
    let config = MachineConfig {
        counts_per_turn: emu::bench::BENCH_COUNTS,
        ..MachineConfig::default()
    };
    let table = emu::bench::workload_table();
    let run = |slices: &[u64]| {
        let mut m = Machine::new(
            config.clone(),
            Program::new(b.image(), None),
            Options::default(),
        )
        .unwrap();
        m.set_table(1, table.clone()).unwrap();
        let mut t = 0;
        for s in slices {
            t += s;
            m.run(&mut (), &mut (), RunLimits::until(t));
        }
        m.arch_state()
    };
    let mut r = Reference::new(config.clone(), b.image(), Options::default()).unwrap();
    r.set_table(1, table.clone()).unwrap();
    r.run(30_000);
    assert_eq!(run(&[30_000]), r.arch_state());
    assert_eq!(run(&[1, 2, 3, 5000, 7, 24_987]), r.arch_state());
}

/// A random word biased towards straight-line code (CONT, LDCT, unconditional CJP) and the
/// status register's writers and readers, so the fast loop's blocks are long and their dropped
/// status loads are exercised; few words leave the fast loop.
fn block_word(r: &[u32; 27], len: u16) -> Decoded {
    let mut w = word(r, len);
    match r[8] % 10 {
        0..=4 => w.seq = Instruction::CONT,
        5 => w.seq = Instruction::LDCT,
        6 => {
            w.seq = Instruction::CJP;
            w.cc = Condition::ALWAYS;
        }
        _ => {}
    }
    if r[14] % 8 != 0 {
        w.ydst = YDest::NONE;
    }
    if r[25] % 4 != 0 {
        w.stb = Strobe::NO;
    }
    if r[13] % 16 == 0 {
        w.dsrc = DSource::MBOX;
    } else if w.dsrc == DSource::MBOX {
        w.dsrc = DSource::IMM;
    }
    // Half the words load the status register; a few read its carry.
    w.sl = if r[7] % 2 == 0 {
        StatusLoad::LOAD
    } else {
        StatusLoad::HOLD
    };
    w
}

/// Runs `case` with [`block_word`]s and breakpoints at `breaks` on the machine and the
/// reference, slice by slice; at a breakpoint the reference runs to the same cycle.
fn check_blocks(case: &Case, breaks: &[u16], words: WordFn) -> Result<JitStats, TestCaseError> {
    let len = case.words.len() as u16;
    let mut image = RomImage::new();
    for (a, r) in case.words.iter().enumerate() {
        image.set(a, words(r, a as u16, len).encode());
    }
    let (config, _) = build(case);
    let options = options(case);
    let mut m = Machine::new(config.clone(), Program::new(image.clone(), None), options).unwrap();
    let mut r = Reference::new(config, image, options).unwrap();
    // Table 2 stays an empty socket: a block stops before a lookup in it.
    for (slot, t) in case.tables.iter().enumerate().filter(|(s, _)| *s != 1) {
        m.set_table(slot + 1, t.clone()).unwrap();
        r.set_table(slot + 1, t.clone()).unwrap();
    }
    let breaks: Vec<u16> = breaks.iter().map(|b| b % len).collect();
    m.set_breakpoints(&breaks);
    let mut host = Recorder::new();
    host.queue(case.mailbox.iter().copied());
    r.queue_mailbox(case.mailbox.iter().copied());
    m.set_stop_request(case.stop);
    r.set_stop_request(case.stop);
    let mut trace = TextTrace::new(std::io::sink(), TraceFilter::all());
    let mut target = 0;
    for (i, &slice) in case.slices.iter().enumerate() {
        target += slice * 7;
        // Every other slice traced, when the case is traced: the full step between fast runs.
        let stop_m = if case.traced && i % 2 == 1 {
            m.run(&mut host, &mut trace, RunLimits::until(target))
        } else {
            m.run(&mut host, &mut (), RunLimits::until(target))
        };
        let stop_r = r.run(stop_m.cycle);
        if stop_m.reason == StopReason::Breakpoint {
            prop_assert_eq!(stop_r.reason, StopReason::CycleLimit);
            prop_assert_eq!(stop_m.cycle, stop_r.cycle);
            prop_assert_eq!(stop_m.address, stop_r.address);
        } else {
            prop_assert_eq!(stop_m, stop_r);
        }
        prop_assert_eq!(m.arch_state(), r.arch_state());
        prop_assert_eq!(&host.outputs, &r.outputs);
        prop_assert_eq!(&host.steps, &r.strobes);
        if !matches!(
            stop_m.reason,
            StopReason::CycleLimit | StopReason::Breakpoint
        ) {
            break;
        }
    }
    Ok(m.jit_stats())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Straight-line programs (long blocks, dropped status loads, lookups streaming into an
    /// empty socket, breakpoints inside blocks) equal the reference, stop for stop.
    #[test]
    fn blocks_equal_the_reference(
        case in case(),
        breaks in prop::collection::vec(any::<u16>(), 0..3),
    ) {
        check_blocks(&case, &breaks, |r, _, len| block_word(r, len))?;
    }

    /// Programs rich in conditional branches (CJP and RPCT on status conditions and live
    /// inputs, both polarities, targets before and after the word) between straight-line
    /// words: the blocks run through their guards and leave at them in both directions, with
    /// breakpoints inside and at the guards' targets; the same stops and states.
    #[test]
    fn guards_equal_the_reference(
        case in case(),
        breaks in prop::collection::vec(any::<u16>(), 0..3),
    ) {
        check_blocks(&case, &breaks, guard_word)?;
    }
}

/// The block compiler is exercised, not bypassed: on the 32-bit board at latency 2 with a
/// threshold of one entry, random programs rich in guards (and straight-line ones) equal the
/// reference stop for stop, and most of them run compiled blocks (the machine counts the
/// blocks compiled and the calls; a JIT that never ran would fail here).
#[test]
fn compiled_blocks_run_and_equal_the_reference() {
    use proptest::test_runner::{Config, TestRunner};
    let cases = 200u32;
    let mut runner = TestRunner::new(Config {
        cases,
        ..Config::default()
    });
    let ran = std::cell::Cell::new((0u32, JitStats::default()));
    let strategy = (
        case().prop_map(|mut c| {
            c.bits = 32;
            c.latency = 2;
            c.jit = true;
            c.jit_threshold = 1;
            c
        }),
        prop::collection::vec(any::<u16>(), 0..2),
        any::<bool>(),
    );
    runner
        .run(&strategy, |(case, breaks, straight)| {
            let stats = if straight {
                check_blocks(&case, &breaks, |r, _, len| block_word(r, len))?
            } else {
                check_blocks(&case, &breaks, guard_word)?
            };
            let (mut with_calls, mut total) = ran.get();
            with_calls += u32::from(stats.calls > 0);
            total.blocks_compiled += stats.blocks_compiled;
            total.calls += stats.calls;
            ran.set((with_calls, total));
            Ok(())
        })
        .unwrap();
    let (with_calls, total) = ran.get();
    assert!(
        with_calls >= cases / 2,
        "only {with_calls} of {cases} cases ran compiled code ({total:?})"
    );
    assert!(total.calls > total.blocks_compiled, "{total:?}");
}

/// A word generator: random numbers, the word's address, the image length.
type WordFn = fn(&[u32; 27], u16, u16) -> Decoded;

/// A random word biased towards the conditional branches that a block follows past (guards):
/// CJP (a random condition: status flags or a live input, either polarity) and RPCT, with
/// targets anywhere in the image, among straight-line words of which half load the status
/// register and a few strobe or acknowledge the timer.
fn guard_word(r: &[u32; 27], _address: u16, len: u16) -> Decoded {
    let mut w = block_word(r, len);
    match r[8] % 10 {
        0..=3 => w.seq = Instruction::CONT,
        4..=6 => w.seq = Instruction::CJP,
        7 => w.seq = Instruction::RPCT,
        8 => w.seq = Instruction::LDCT,
        _ => {}
    }
    // Conditional branches mostly with a real condition.
    if w.cc == Condition::ALWAYS && r[9] % 4 != 0 {
        w.cc = Condition::ALL[(r[9] / 4) as usize % Condition::ALL.len()];
    }
    w
}

#[path = "common/mod.rs"]
mod common;

/// A random word, or (one in three) a word that loops on itself: mostly the wait for the timer
/// tick (`CJP cc=TICK pol=FALSE ba=$`, with or without a lookup, a status load, an ALU write),
/// else other self-loops that must not be fast-forwarded (RPCT counts the register down, CJS
/// pushes, a status condition, an ALU write or a step-former latch changes state).
fn idle_word(r: &[u32; 27], address: u16, len: u16) -> Decoded {
    let mut w = word(r, len);
    if address == 0 {
        // The timer: a short period, so ticks fall inside the slices.
        w.src = Source::DZ;
        w.alu = Function::OR;
        w.dsrc = DSource::IMM;
        w.imm = (r[26] % 40) as u16;
        w.ydst = YDest::TIMER;
        w.seq = Instruction::CONT;
        return w;
    }
    if address == 1 {
        // The Am2910 register: RPCT loops count it down from here.
        w.seq = Instruction::LDCT;
        w.ba = (r[12] % 200) as u16;
        return w;
    }
    if r[26] % 3 != 0 {
        return w;
    }
    w.ba = address;
    w.seq = match r[8] % 8 {
        0..=3 => Instruction::CJP,
        4 | 5 => Instruction::RPCT,
        6 => Instruction::CJS,
        _ => Instruction::CJPP,
    };
    w.cc = match r[9] % 8 {
        0..=3 => Condition::TICK,
        4 => Condition::MBOX,
        5 => Condition::STOP,
        6 => Condition::ALWAYS,
        _ => Condition::Z,
    };
    if r[2] % 4 != 0 {
        w.dst = Destination::NOP;
    }
    if r[14] % 8 != 0 {
        w.ydst = YDest::NONE;
    }
    if r[25] % 4 != 0 {
        w.stb = Strobe::NO;
    }
    if r[23] % 4 != 0 {
        w.stm = StepMode::NONE;
        w.lev = Lever::NONE;
    }
    if w.dsrc == DSource::MBOX && r[13] % 4 != 0 {
        w.dsrc = DSource::TAB;
    }
    w
}

/// Runs `case` with [`idle_word`]s untraced (fast loop, fast-forward, marks recorded in the fast
/// path) against the reference, and traced (every cycle through the full step, the marks derived
/// from the executed addresses by an observer): the same stops, states, outputs and strobes, and
/// the same mark events.
fn check_idle(case: &Case, marks: &[u16], words: WordFn) -> Result<(), TestCaseError> {
    let len = case.words.len() as u16;
    let mut image = RomImage::new();
    for (a, r) in case.words.iter().enumerate() {
        image.set(a, words(r, a as u16, len).encode());
    }
    let (config, _) = build(case);
    let options = options(case);
    let new = || Machine::new(config.clone(), Program::new(image.clone(), None), options).unwrap();
    let (mut fast, mut full) = (new(), new());
    let mut r = Reference::new(config.clone(), image.clone(), options).unwrap();
    for (slot, t) in case.tables.iter().enumerate().filter(|(s, _)| *s != 1) {
        fast.set_table(slot + 1, t.clone()).unwrap();
        full.set_table(slot + 1, t.clone()).unwrap();
        r.set_table(slot + 1, t.clone()).unwrap();
    }
    let marks: Vec<u16> = marks.iter().map(|m| m % len).collect();
    let mut recorder = common::MarkRecorder {
        marks: marks.clone(),
        ..Default::default()
    };
    let mut watcher = common::MarkWatcher {
        marks,
        ..Default::default()
    };
    let (mut host_fast, mut host_full) = (Recorder::new(), Recorder::new());
    host_fast.queue(case.mailbox.iter().copied());
    host_full.queue(case.mailbox.iter().copied());
    r.queue_mailbox(case.mailbox.iter().copied());
    fast.set_stop_request(case.stop);
    full.set_stop_request(case.stop);
    r.set_stop_request(case.stop);
    let mut target = 0;
    for &slice in &case.slices {
        target += slice * 5;
        let stop_fast = fast.run(&mut host_fast, &mut recorder, RunLimits::until(target));
        let stop_full = full.run(&mut host_full, &mut watcher, RunLimits::until(target));
        let stop_r = r.run(target);
        prop_assert_eq!(stop_fast, stop_r);
        prop_assert_eq!(stop_full, stop_r);
        prop_assert_eq!(fast.arch_state(), r.arch_state());
        prop_assert_eq!(full.arch_state(), r.arch_state());
        prop_assert_eq!(&host_fast.outputs, &r.outputs);
        prop_assert_eq!(&host_fast.steps, &r.strobes);
        prop_assert_eq!(&host_full.steps, &r.strobes);
        prop_assert_eq!(&recorder.events, &watcher.derived);
        prop_assert_eq!(&watcher.events, &watcher.derived);
        if stop_fast.reason != StopReason::CycleLimit {
            break;
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Programs with waits for the timer tick and other self-loops, with marks: the fast loop's
    /// fast-forward and mark stamps equal the reference and an observer of every cycle.
    #[test]
    fn idle_fast_forward_and_marks_equal_the_reference(
        case in case(),
        marks in prop::collection::vec(any::<u16>(), 0..6),
    ) {
        check_idle(&case, &marks, idle_word)?;
    }

    /// Programs rich in conditional branches with marks (a marked word ends a block before a
    /// guard's successor, a guard's target may be marked), the timer ticking: the fast loop
    /// equals the reference and an observer of every cycle, mark events included.
    #[test]
    fn guards_with_marks_equal_the_reference(
        case in case(),
        marks in prop::collection::vec(any::<u16>(), 0..6),
    ) {
        check_idle(&case, &marks, guard_word)?;
    }
}

/// A random word of an iteration loop: a short timer period at word 0, then mostly waits for
/// the tick, timer acknowledges (`ydst=TACK`, some at the tick's own edge), step former writes,
/// step strobes (`stb=STEP`, which move the angle counters under the table lookups and the
/// angle conditions), scratchpad writes and reads, lookups and branches on the live inputs, so
/// that the fast loop runs them between ticks and across them.
fn iteration_word(r: &[u32; 27], address: u16, len: u16) -> Decoded {
    let mut w = idle_word(r, address, len);
    if address < 2 {
        return w;
    }
    if w.dsrc == DSource::MBOX {
        w.dsrc = DSource::SCR;
    }
    w.ydst = match r[14] % 8 {
        0..=2 => YDest::TACK,
        3 => YDest::SCR,
        4 if r[14] % 64 == 4 => YDest::OUT,
        _ => YDest::NONE,
    };
    w.stb = if r[25] % 3 == 0 {
        Strobe::STEP
    } else {
        Strobe::NO
    };
    if w.seq == Instruction::JMAP {
        w.seq = Instruction::CONT;
    }
    if r[9] % 4 == 0 {
        w.cc = match r[9] / 4 % 5 {
            0 => Condition::TICK,
            1 => Condition::T1XY,
            2 => Condition::LIMIT,
            3 => Condition::S1NEG,
            _ => Condition::C1NEG,
        };
    }
    w
}

/// A [`Recorder`] that pauses the run at every `every`-th strobe.
struct PausingHost {
    recorder: Recorder,
    every: u64,
}

impl emu::Host for PausingHost {
    fn mailbox_space(&mut self, port: &mut emu::HostPort<'_>) -> emu::Flow {
        self.recorder.mailbox_space(port)
    }
    fn output(&mut self, cycle: u64, value: u32) -> emu::Flow {
        self.recorder.output(cycle, value)
    }
    fn step(&mut self, event: &emu::StepEvent) -> emu::Flow {
        self.recorder.step(event);
        if self.recorder.strobe_count % self.every == 0 {
            emu::Flow::Pause
        } else {
            emu::Flow::Continue
        }
    }
}

/// The sockets an iteration case loads, numbered 1..: tables 1 and 3, table 2 an empty socket.
fn loaded_tables(case: &Case) -> impl Iterator<Item = (usize, &Vec<i32>)> {
    case.tables
        .iter()
        .enumerate()
        .filter(|(s, _)| *s != 1)
        .map(|(s, t)| (s + 1, t))
}

/// Two machines of `case` with [`iteration_word`]s and its tables (one to run untraced, one
/// through the full step), with the config and image they were built from.
fn iteration_machines(case: &Case) -> (Machine, Machine, MachineConfig, RomImage) {
    let len = case.words.len() as u16;
    let mut image = RomImage::new();
    for (a, r) in case.words.iter().enumerate() {
        image.set(a, iteration_word(r, a as u16, len).encode());
    }
    let (config, _) = build(case);
    let new = || {
        let mut m = Machine::new(
            config.clone(),
            Program::new(image.clone(), None),
            options(case),
        )
        .unwrap();
        for (slot, t) in loaded_tables(case) {
            m.set_table(slot, t.clone()).unwrap();
        }
        m
    };
    (new(), new(), config, image)
}

/// Runs `case` with [`iteration_word`]s untraced (the fast loop runs the acknowledges, the
/// strobes and the ticks) and traced (every cycle through the full step) against the reference,
/// with hosts that pause at every `every`-th strobe: the same stops (a pause right after the
/// strobe's edge), states, outputs and strobes with their cycle stamps.
fn check_iterations(case: &Case, every: u64) -> Result<(), TestCaseError> {
    let (mut fast, mut full, config, image) = iteration_machines(case);
    let mut r = Reference::new(config, image, options(case)).unwrap();
    for (slot, t) in loaded_tables(case) {
        r.set_table(slot, t.clone()).unwrap();
    }
    let host = || PausingHost {
        recorder: Recorder::new(),
        every,
    };
    let (mut host_fast, mut host_full) = (host(), host());
    host_fast.recorder.queue(case.mailbox.iter().copied());
    host_full.recorder.queue(case.mailbox.iter().copied());
    r.queue_mailbox(case.mailbox.iter().copied());
    let mut trace = TextTrace::new(std::io::sink(), TraceFilter::all());
    let mut target = 0;
    for &slice in case.slices.iter().cycle().take(40) {
        target = target.max(fast.cycles()) + slice * 5;
        let stop_fast = fast.run(&mut host_fast, &mut (), RunLimits::until(target));
        let stop_full = full.run(&mut host_full, &mut trace, RunLimits::until(target));
        prop_assert_eq!(stop_fast, stop_full);
        let stop_r = r.run(stop_fast.cycle);
        if stop_fast.reason == StopReason::Paused {
            // The reference reports a fault at the fetch of an unprogrammed next word at once,
            // the machine when it runs on.
            let fetch_fault = matches!(
                stop_r.reason,
                StopReason::Fault {
                    fault: emu::Fault::UnprogrammedFetch { .. }
                }
            );
            prop_assert!(stop_r.reason == StopReason::CycleLimit || fetch_fault);
            prop_assert_eq!(stop_r.cycle, stop_fast.cycle);
            prop_assert_eq!(stop_r.address, stop_fast.address);
            let last = host_fast.recorder.steps.last().map(|s| s.cycle + 1);
            prop_assert_eq!(last, Some(stop_fast.cycle));
        } else {
            prop_assert_eq!(stop_fast, stop_r);
        }
        prop_assert_eq!(fast.arch_state(), r.arch_state());
        prop_assert_eq!(full.arch_state(), r.arch_state());
        prop_assert_eq!(&host_fast.recorder.outputs, &r.outputs);
        prop_assert_eq!(&host_fast.recorder.steps, &r.strobes);
        prop_assert_eq!(&host_full.recorder.steps, &r.strobes);
        if !matches!(
            stop_fast.reason,
            StopReason::CycleLimit | StopReason::Paused
        ) {
            break;
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Iteration loops with timer acknowledges, strobes and ticks inside fast stretches, and a
    /// host that pauses at strobes: the fast loop equals the full step and the reference.
    #[test]
    fn acknowledges_strobes_and_ticks_equal_the_reference(
        case in case(),
        every in prop::sample::select(vec![1u64, 2, 5, u64::MAX]),
    ) {
        check_iterations(&case, every)?;
    }
}

/// One host or observer callback, in the order a run makes them.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Callback {
    Mark(emu::MarkEvent),
    Step(emu::StepEvent),
    Output(u64, u32),
    Space(u64),
}

type Log = std::rc::Rc<std::cell::RefCell<Vec<Callback>>>;

/// A host that logs its callbacks into a log it shares with a [`LoggingObserver`] (so the log
/// has the order of both), feeds the mailbox and pauses at every `every`-th strobe; with
/// `batch` it takes its steps in batches (and never pauses).
struct LoggingHost {
    log: Log,
    pending: std::collections::VecDeque<u32>,
    strobes: u64,
    every: u64,
    batch: bool,
}

impl emu::Host for LoggingHost {
    fn mailbox_space(&mut self, port: &mut emu::HostPort<'_>) -> emu::Flow {
        self.log.borrow_mut().push(Callback::Space(port.cycle()));
        while port.space() > 0 {
            match self.pending.pop_front() {
                Some(w) => {
                    port.push(w);
                }
                None => break,
            }
        }
        emu::Flow::Continue
    }
    fn output(&mut self, cycle: u64, value: u32) -> emu::Flow {
        self.log.borrow_mut().push(Callback::Output(cycle, value));
        emu::Flow::Continue
    }
    fn step(&mut self, event: &emu::StepEvent) -> emu::Flow {
        self.log.borrow_mut().push(Callback::Step(*event));
        self.strobes += 1;
        if self.strobes % self.every == 0 {
            emu::Flow::Pause
        } else {
            emu::Flow::Continue
        }
    }
    fn steps_in_batches(&self) -> bool {
        self.batch
    }
}

/// An observer that logs the mark events of `marks` into the shared log; `active` watches every
/// cycle (so every cycle runs through the full step), else none (the fast loop).
struct LoggingObserver {
    log: Log,
    marks: Vec<u16>,
    active: bool,
}

impl emu::Observer for LoggingObserver {
    fn interest(&self, _cycle: u64) -> emu::Interest {
        if self.active {
            emu::Interest::Active { until: u64::MAX }
        } else {
            emu::Interest::Idle { until: u64::MAX }
        }
    }
    fn cycle(&mut self, _info: &emu::CycleInfo, _machine: &Machine) -> emu::Flow {
        emu::Flow::Continue
    }
    fn marks(&self) -> &[u16] {
        &self.marks
    }
    fn mark(&mut self, event: &emu::MarkEvent) {
        self.log.borrow_mut().push(Callback::Mark(*event));
    }
}

/// Runs `case` with [`iteration_word`]s and marks, untraced (the fast loop hands its strobes to
/// the host inside the stretch) and with an observer of every cycle (the full step), with hosts
/// that pause at every `every`-th strobe: the same stops and states, and the same callbacks to
/// the host and the observer in the same order with the same cycle stamps. A host that takes
/// its steps in batches (`batch`, which never pauses) gets them later but in the same order
/// among the mark events.
fn check_callback_order(
    case: &Case,
    marks: &[u16],
    every: u64,
    batch: bool,
) -> Result<(), TestCaseError> {
    let every = if batch { u64::MAX } else { every };
    let len = case.words.len() as u16;
    let (mut fast, mut full, _, _) = iteration_machines(case);
    let marks: Vec<u16> = marks.iter().map(|m| m % len).collect();
    let (log_fast, log_full) = (Log::default(), Log::default());
    let host = |log: &Log| LoggingHost {
        log: log.clone(),
        pending: case.mailbox.iter().copied().collect(),
        strobes: 0,
        every,
        batch,
    };
    let observer = |log: &Log, active| LoggingObserver {
        log: log.clone(),
        marks: marks.clone(),
        active,
    };
    let (mut host_fast, mut host_full) = (host(&log_fast), host(&log_full));
    let (mut obs_fast, mut obs_full) = (observer(&log_fast, false), observer(&log_full, true));
    let mut target = 0;
    for &slice in case.slices.iter().cycle().take(40) {
        target = target.max(fast.cycles()) + slice * 5;
        let stop_fast = fast.run(&mut host_fast, &mut obs_fast, RunLimits::until(target));
        let stop_full = full.run(&mut host_full, &mut obs_full, RunLimits::until(target));
        prop_assert_eq!(stop_fast, stop_full);
        prop_assert_eq!(fast.arch_state(), full.arch_state());
        prop_assert_eq!(&*log_fast.borrow(), &*log_full.borrow());
        if !matches!(
            stop_fast.reason,
            StopReason::CycleLimit | StopReason::Paused
        ) {
            break;
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Strobes handed to the host inside the fast loop: the host and the observer get the same
    /// callbacks in the same order as from the full step, pauses included.
    #[test]
    fn strobes_in_the_fast_loop_keep_the_callback_order(
        case in case(),
        marks in prop::collection::vec(any::<u16>(), 0..6),
        every in prop::sample::select(vec![1u64, 3, u64::MAX]),
        batch in any::<bool>(),
    ) {
        check_callback_order(&case, &marks, every, batch)?;
    }
}

/// An observer of every cycle that asks for a pause after every `every`-th cycle it sees, and
/// logs the cycle numbers it saw.
struct PausingObserver {
    every: u64,
    seen: Vec<u64>,
}

impl emu::Observer for PausingObserver {
    fn cycle(&mut self, info: &emu::CycleInfo, _machine: &Machine) -> emu::Flow {
        self.seen.push(info.cycle);
        if self.seen.len() as u64 % self.every == 0 {
            emu::Flow::Pause
        } else {
            emu::Flow::Continue
        }
    }
}

/// Runs `case` watched by a [`PausingObserver`] (every cycle through the full step, most of
/// them in the run's lean loop of watched cycles), resuming after each pause, against the
/// reference run to the same cycles: each pause comes right after the cycle that asked for it,
/// the states agree there, and the observer sees every cycle once, in order.
fn check_observer_pauses(case: &Case, every: u64) -> Result<(), TestCaseError> {
    let (mut m, mut r, mut host) = machine_and_reference(case);
    let mut observer = PausingObserver {
        every,
        seen: Vec::new(),
    };
    let limit = case.slices.iter().sum::<u64>();
    let mut pauses = 0u64;
    for _ in 0..10_000 {
        let before = observer.seen.len() as u64;
        let stop = m.run(&mut host, &mut observer, RunLimits::until(limit));
        let stop_r = r.run(stop.cycle);
        prop_assert_eq!(m.arch_state(), r.arch_state());
        if stop.reason == StopReason::Paused {
            // The observer's own pause (the host never asks for one).
            prop_assert_eq!(observer.seen.len() as u64 % every, 0);
            prop_assert!(observer.seen.len() as u64 > before);
            prop_assert_eq!(stop.cycle, observer.seen.last().copied().unwrap_or(0) + 1);
            pauses += 1;
        } else {
            prop_assert_eq!(stop, stop_r);
            break;
        }
    }
    let expected: Vec<u64> = (0..observer.seen.len() as u64).collect();
    prop_assert_eq!(&observer.seen, &expected);
    // Every `every`-th cycle paused the run, but a last one that also halted or faulted.
    let asked = observer.seen.len() as u64 / every;
    prop_assert!(
        pauses == asked || pauses + 1 == asked,
        "{} pauses of {}",
        pauses,
        asked
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Pauses asked by an observer of every cycle: the run stops after that cycle and goes on
    /// from there exactly as an unwatched machine (the reference) does.
    #[test]
    fn observer_pauses_stop_after_their_cycle_and_resume_exactly(
        case in case(),
        every in prop::sample::select(vec![1u64, 2, 7, 50]),
    ) {
        check_observer_pauses(&case, every)?;
    }
}
