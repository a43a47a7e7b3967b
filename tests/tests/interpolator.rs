//! End to end: the microprogram on the emulated machine against the golden model: step for step, within
//! budget, bounded statically, faults, and the generated code kept fresh.

use interp::harness::{
    IterationMeter, Microprogram, compare, job_words, run_words, run_words_with,
    static_arc_iteration_bound, static_iteration_bound, static_line_iteration_bound,
    static_settle_bound, static_setup_bound,
};
use robot::job::{Job, default_suite};
use robot::kinematics::Geometry;
use robot::profile::Profile;
use robot::track::{Form, Interpolator};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn model(profile: &Profile) -> Interpolator {
    Interpolator::new(Geometry::PAPER, profile).expect("profile")
}

fn job(name: &str) -> Job {
    default_suite()
        .into_iter()
        .find(|j| j.name == name)
        .expect("suite job")
}

#[test]
fn generated_tracking_code_is_fresh() {
    for p in [Profile::paper(), Profile::precision()] {
        for (relative, text) in interp::codegen::generate(&model(&p)).expect("codegen") {
            let path = root().join(relative);
            let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                on_disk == text,
                "{} is stale: run `cargo run -p interp -- codegen` and commit it",
                path.display()
            );
        }
    }
}

/// A job's run: the model's, the machine's, the iteration meter and the program.
type JobRun = (
    robot::track::Run,
    interp::harness::MachineRun,
    IterationMeter,
    Microprogram,
);

/// Runs a suite job on the machine with the iteration meter.
fn run(p: &Profile, name: &str) -> JobRun {
    run_job(p, &job(name))
}

/// Runs a job on the machine with the iteration meter.
fn run_job(p: &Profile, j: &Job) -> JobRun {
    let m = model(p);
    let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
    let words = job_words(j, &m, &program).expect("words");
    let model_run = m.run(j, Form::Fixed).expect("model");
    let mut meter = IterationMeter::new(&program).expect("meter");
    let limit =
        (model_run.records.len() as u64 + 100) * 4 * u64::from(p.cycles_per_iteration()) + 100_000;
    let machine = run_words(&program, &m, words, limit, &mut meter).expect("machine");
    (model_run, machine, meter, program)
}

#[test]
fn microprogram_matches_the_golden_model_step_for_step() {
    for p in [Profile::paper(), Profile::precision()] {
        for name in [
            "edge-x-100",
            "edge-y-100",
            "diagonal-space-100",
            "circle-xy-ccw-100",
            "circle-yz-cw-100",
            "circle-zx-ccw-100",
            "arc-xy-cw-50",
        ] {
            let (model_run, machine, _, _) = run(&p, name);
            assert_eq!(machine.stop, emu::StopReason::Halted, "{name} {}", p.name);
            assert_eq!(machine.fault, 0, "{name} {}", p.name);
            assert_eq!(machine.outputs.last().map(|o| o.1), Some(1), "done code");
            assert_eq!(
                machine.strobes.len(),
                model_run.records.len(),
                "{name} {}",
                p.name
            );
            assert_eq!(compare(&model_run, &machine), None, "{name} {}", p.name);
            // The steps actually move the arm: not a stream of zeros.
            let moved = machine.strobes.iter().filter(|s| s.1 != [0; 6]).count();
            assert!(moved > 1000, "{name}: only {moved} iterations stepped");
        }
    }
}

#[test]
fn paper_profile_fits_its_budget_and_the_static_bound_covers_it() {
    let p = Profile::paper();
    let period = u64::from(p.cycles_per_iteration());
    let mut worst_line = 0;
    let mut worst_all = 0;
    for name in ["diagonal-space-100", "circle-xy-ccw-100", "arc-zx-cw-50"] {
        let (model_run, machine, meter, _) = run(&p, name);
        assert_eq!(compare(&model_run, &machine), None, "{name}");
        let worst = *meter.iterations.iter().max().expect("iterations");
        assert!(
            worst <= period,
            "{name}: an iteration took {worst} of {period} cycles"
        );
        // One 0.1 mm increment at 500 mm/s is 10 iterations: 1,000 cycles at 5 MHz.
        let per_increment = worst_increment(&meter.iterations);
        assert!(
            per_increment <= 1000,
            "{name}: {per_increment} cycles for one increment"
        );
        if name.starts_with("diagonal") {
            worst_line = worst;
        }
        worst_all = worst_all.max(worst);
    }
    let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
    let bound = static_iteration_bound(&program)
        .expect("bound")
        .worst_cycles;
    let line = static_line_iteration_bound(&program)
        .expect("bound")
        .worst_cycles;
    let arc = static_arc_iteration_bound(&program)
        .expect("bound")
        .worst_cycles;
    let settle = static_settle_bound(&program).expect("bound").worst_cycles;
    // The static bounds count the wait word's last cycle, the meter does not: never below.
    assert!(
        bound > worst_all,
        "static bound {bound} below the measured {worst_all}"
    );
    assert!(
        line > worst_line,
        "line bound {line} below the measured {worst_line}"
    );
    assert_eq!(bound, line.max(arc));
    assert!(settle < bound);
    // Every path of every iteration, lines and arcs, within the period.
    assert!(
        bound <= period,
        "iteration bound {bound} over the {period}-cycle iteration"
    );
    assert!(bound * 10 <= 1000);
}

/// A job of several segments (the example job file: lines and arcs in two planes): every
/// tracking iteration within the period; each segment change (the next segment's set-up in a
/// period of its own, at rest) within the set-up's static bound, itself within the period; step
/// for step with the model.
#[test]
fn segment_changes_are_measured_apart_and_bounded() {
    let text = std::fs::read_to_string(root().join("robot/tests/data/jobs/example.toml"))
        .expect("example job");
    let j = Job::from_toml(&text, "example.toml").expect("parses");
    for p in [Profile::paper(), Profile::precision()] {
        let (model_run, machine, meter, program) = run_job(&p, &j);
        assert_eq!(compare(&model_run, &machine), None, "{}", p.name);
        assert_eq!(meter.segment_changes.len(), j.segments.len(), "{}", p.name);
        let period = u64::from(p.cycles_per_iteration());
        let tracking = meter.tracking_iterations().into_iter().max().unwrap();
        assert!(tracking < period, "{}: {tracking} of {period}", p.name);
        // The set-up bound counts from next_seg; the iteration from leaving seg_wait.
        let bound = static_setup_bound(&program).unwrap().worst_cycles + 1;
        let change = meter.worst_segment_change();
        assert!(change < bound, "{}: {change}, bound {bound}", p.name);
        assert!(
            bound <= period,
            "{}: set-up bound {bound} of {period}",
            p.name
        );
    }
}

/// The most cycles any 10 successive iterations take: one output-unit increment at 500 mm/s.
fn worst_increment(iterations: &[u64]) -> u64 {
    iterations
        .windows(10)
        .map(|w| w.iter().sum::<u64>())
        .max()
        .unwrap()
}

#[test]
fn precision_fits_fifty_cycles_measured_and_on_every_path() {
    // The phased loops (microcode/loop4.uasm), lines and arcs: 100,000 iterations/s at 5 MHz
    // leave 50 cycles.
    let p = Profile::precision();
    let period = u64::from(p.cycles_per_iteration());
    assert_eq!(period, 50);
    let mut worst_line = 0;
    let mut worst_arc = 0;
    for name in [
        "diagonal-space-100",
        "edge-z-100",
        "circle-yz-cw-100",
        "arc-xy-cw-50",
    ] {
        let (model_run, machine, meter, _) = run(&p, name);
        assert_eq!(compare(&model_run, &machine), None, "{name}");
        let worst = *meter.iterations.iter().max().expect("iterations");
        assert!(
            worst < period,
            "{name}: an iteration took {worst} of {period} cycles"
        );
        // One 0.05 mm increment at 500 mm/s is 10 iterations: 500 cycles at 5 MHz.
        let per_increment = worst_increment(&meter.iterations);
        assert!(
            per_increment <= 500,
            "{name}: {per_increment} cycles for one increment"
        );
        if name.contains("arc") || name.contains("circle") {
            worst_arc = worst_arc.max(worst);
        } else {
            worst_line = worst_line.max(worst);
        }
    }
    let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
    let bounds = [
        ("line", static_line_iteration_bound(&program), worst_line),
        ("arc", static_arc_iteration_bound(&program), worst_arc),
    ];
    for (what, bound, measured) in bounds {
        let bound = bound.expect("bound").worst_cycles;
        assert!(
            bound > measured,
            "{what} bound {bound} below the measured {measured}"
        );
        assert!(
            bound <= period,
            "{what} bound {bound} over the {period}-cycle iteration"
        );
    }
    let all = static_iteration_bound(&program)
        .expect("bound")
        .worst_cycles;
    assert!(all <= period, "iteration bound {all} over {period} cycles");
}

#[test]
fn paper_profile_stays_within_0_2_mm_on_the_machine() {
    let p = Profile::paper();
    for name in ["edge-x-100", "edge-z-100", "diagonal-face-100"] {
        let (model_run, machine, _, _) = run(&p, name);
        assert_eq!(compare(&model_run, &machine), None, "{name}");
        // Equal step streams: the machine's joint trajectory is the model's, so its path error is.
        let m = robot::measure::measure(
            &model_run,
            &job(name),
            &Geometry::PAPER,
            &Default::default(),
        );
        assert!(
            m.report.path_error_max_mm < 0.2,
            "{name}: {} mm",
            m.report.path_error_max_mm
        );
        assert!(m.report.lost.is_none(), "{name} lost tracking");
    }
}

#[test]
fn a_joint_past_its_limit_raises_the_fault_and_holds_motion() {
    let p = Profile::paper();
    let m = model(&p);
    let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
    let j = job("edge-x-100");
    let mut words = job_words(&j, &m, &program).expect("words");
    // Words 1..=6 are the counts, 7..=12 the lower limits, 13..=18 the upper limits: put
    // theta3's upper limit just below where it starts.
    let theta3 = words[3] as i32;
    let n = p.counts_per_turn as i32;
    let signed = if theta3 > n / 2 { theta3 - n } else { theta3 };
    words[13 + 2] = (signed - 1) as u32;
    let machine = run_words(&program, &m, words, 10_000_000, &mut ()).expect("machine");
    assert_eq!(machine.stop, emu::StopReason::Halted);
    assert_eq!(machine.fault, 0x101, "the limit fault code");
    assert!(
        machine.strobes.is_empty(),
        "no step may be strobed after a limit fault"
    );
    assert_eq!(machine.outputs.last().map(|o| o.1), Some(0x101));
}

#[test]
fn first_increment_trace_and_suite_cycle_report() {
    let p = Profile::paper();
    let (_, machine, meter, program) = run(&p, "edge-x-100");
    // The trace of iterations 1..=10 (one 0.1 mm increment at 500 mm/s).
    let from = machine.strobes[0].0 + 1;
    let to = machine.strobes[10].0 + 1;
    let m = model(&p);
    let words = job_words(&job("edge-x-100"), &m, &program).expect("words");
    let filter = emu::trace::TraceFilter {
        from_cycle: from,
        to_cycle: to,
        ..Default::default()
    };
    let mut out = Vec::new();
    {
        let mut trace = emu::trace::TextTrace::new(&mut out, filter);
        run_words(&program, &m, words, to + 10, &mut trace).expect("traced run");
    }
    let text = String::from_utf8(out).expect("utf-8");
    let lines = text.lines().count() as u64;
    assert_eq!(
        lines,
        to - from,
        "one trace line per cycle of the ten iterations"
    );
    insta::assert_snapshot!("first_increment_edge_x_100_paper", text);
    // The cycle report: busy cycles of the first iterations and the static bounds.
    let report = format!(
        "static iteration bound: {}\nstatic settle bound: {}\nfirst 20 iterations: {:?}\nworst: {}\niterations: {}\n",
        static_iteration_bound(&program).unwrap().worst_cycles,
        static_settle_bound(&program).unwrap().worst_cycles,
        &meter.iterations[..20],
        meter.iterations.iter().max().unwrap(),
        meter.iterations.len(),
    );
    insta::assert_snapshot!("cycle_report_edge_x_100_paper", report);
}

#[test]
fn lost_tracking_raises_the_fault_within_a_bounded_number_of_iterations() {
    // The paper's microprogram and tables at half the iteration rate (period 200 cycles), on a
    // 500 mm/s line passing 150 mm from the base axis: theta1 would need 500/150 = 3.3 rad/s,
    // and 25,000 steps of 0.006 deg a second give 2.6 rad/s. (The job checks refuse this job;
    // it is run anyway to see the machine lose tracking.)
    let mut p = Profile::paper();
    p.iteration_rate_hz = 25_000;
    let m = model(&p);
    let program = Microprogram::assemble(&root(), "paper").expect("assembles");
    let mut j = job("edge-y-100");
    j.name = "near-base-500".to_string();
    j.start = nalgebra::Vector3::new(150.0, -100.0, 300.0);
    j.segments[0].kind = robot::job::Segment::Line {
        end: nalgebra::Vector3::new(150.0, 100.0, 300.0),
    };
    let model_run = m.run(&j, Form::Fixed).expect("model");
    let fault_at = model_run
        .records
        .iter()
        .position(|r| r.fault)
        .expect("the model loses tracking and faults");
    let words = job_words(&j, &m, &program).expect("words");
    let limit = (model_run.records.len() as u64 + 100) * 4 * u64::from(p.cycles_per_iteration());
    let machine = run_words(&program, &m, words, limit, &mut ()).expect("machine");
    assert_eq!(machine.stop, emu::StopReason::Halted);
    assert_eq!(machine.fault, 0x102, "the lost-tracking fault code");
    assert_eq!(machine.outputs.last().map(|o| o.1), Some(0x102));
    assert_eq!(
        machine.strobes.len(),
        fault_at + 1,
        "the machine stops stepping after the iteration where the model faults (the checks run \
         after the strobe)"
    );
    assert_eq!(compare(&model_run, &machine), None);
    // Bounded: the fault comes at most 2,000 iterations (0.2 s) after the measured path error
    // first passes 1 mm, and the harness reports the job as faulted.
    let report =
        robot::measure::measure(&model_run, &j, &Geometry::PAPER, &Default::default()).report;
    let lost = report.lost.expect("lost tracking is measured");
    assert!(
        fault_at > 1000,
        "the arm tracks for a while first: fault at {fault_at}"
    );
    assert!(
        fault_at as u64 <= lost.iteration + 2_000,
        "fault at {fault_at}, tracking lost at {}",
        lost.iteration
    );
    let result =
        interp::suite::run_one(&program, &m, &j, emu::Options::strict()).expect("suite run");
    assert_eq!(result.fault, 0x102);
    assert!(!result.completed);
}

#[test]
fn microprogram_matches_the_golden_model_on_random_reachable_jobs() {
    // The fixed-seed random set of the design-space report (robot::random): a line and an arc,
    // the shortest of their kind, on each profile's microprogram.
    let set = interp::design::random_set(20, 1985, 500.0);
    assert!(set.len() >= 20, "the random set has {} jobs", set.len());
    let shortest = |arc: bool| {
        set.iter()
            .filter(|j| matches!(j.segments[0].kind, robot::job::Segment::Arc { .. }) == arc)
            .min_by(|a, b| a.length_mm().total_cmp(&b.length_mm()))
            .expect("a job of the kind")
            .clone()
    };
    for p in [Profile::paper(), Profile::precision()] {
        let m = model(&p);
        let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
        for j in [shortest(false), shortest(true)] {
            let model_run = m.run(&j, Form::Fixed).expect("model");
            let words = job_words(&j, &m, &program).expect("words");
            let limit = (model_run.records.len() as u64 + 100) * 4 * 100 + 100_000;
            let machine = run_words(&program, &m, words, limit, &mut ()).expect("machine");
            assert_eq!(
                machine.stop,
                emu::StopReason::Halted,
                "{} {}",
                p.name,
                j.name
            );
            assert_eq!(compare(&model_run, &machine), None, "{} {}", p.name, j.name);
        }
    }
}

#[test]
fn compiled_code_runs_the_real_microprogram_as_the_interpreter_does() {
    // The block compiler (emu's JIT) on from the first entry of every block, against the
    // interpreter alone, on lines, arcs and random jobs of both profiles, with the iteration
    // meter's marks: the same strobes at the same cycles, outputs, stop, fault and iteration
    // cycles, and nearly all the cycles ran in native code (idle waits included), in a few
    // calls, so this cannot pass with the JIT bypassed.
    let set = interp::design::random_set(20, 1985, 500.0);
    let random: Vec<Job> = set.into_iter().take(2).collect();
    for p in [Profile::paper(), Profile::precision()] {
        let m = model(&p);
        let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
        let jobs = [job("diagonal-space-100"), job("arc-xy-cw-50")]
            .into_iter()
            .chain(random.iter().cloned());
        for j in jobs {
            let model_run = m.run(&j, Form::Fixed).expect("model");
            let limit = (model_run.records.len() as u64 + 100) * 4 * 100 + 100_000;
            let go = |options: emu::Options| {
                let words = job_words(&j, &m, &program).expect("words");
                let mut meter = IterationMeter::new(&program).expect("meter");
                let run = run_words_with(&program, &m, words, limit, &mut meter, options)
                    .expect("machine");
                (run, meter.iterations)
            };
            // Not sharing its code with the other tests' machines of the same program on
            // other threads: while one of them compiles, this one interprets the blocks it
            // wants compiled (it never waits) and leaves its native code at each of them
            // every iteration, and it takes up whatever functions they compiled, so the calls
            // counted below would depend on what they do and when (one CI run counted 6081
            // calls for 121 781 iterations of arc-xy-cw-50).
            let (native, native_iterations) = go(emu::Options {
                jit: true,
                jit_threshold: 1,
                jit_share: false,
                ..emu::Options::strict()
            });
            let (interpreted, interpreted_iterations) = go(emu::Options {
                jit: false,
                ..emu::Options::strict()
            });
            let what = format!("{} {}", p.name, j.name);
            assert_eq!(native.stop, emu::StopReason::Halted, "{what}");
            assert_eq!(native.stop, interpreted.stop, "{what}");
            assert_eq!(native.cycles, interpreted.cycles, "{what}");
            assert_eq!(native.fault, interpreted.fault, "{what}");
            assert_eq!(native.outputs, interpreted.outputs, "{what}");
            assert!(
                native.strobes == interpreted.strobes,
                "{what}: strobes differ"
            );
            assert_eq!(native_iterations, interpreted_iterations, "{what}");
            assert_eq!(compare(&model_run, &native), None, "{what}");
            assert_eq!(interpreted.jit.cycles, 0, "{what}");
            let share = native.jit.cycles as f64 / native.cycles as f64;
            assert!(
                share > 0.9,
                "{what}: {:.0}% of the cycles ran native",
                share * 100.0
            );
            // The compiled code runs on through the iterations' strobes, returns and waits:
            // the loop calls it again only when its buffers fill (every 256 strobes) or at a
            // segment change.
            let iterations = native_iterations.len() as u64;
            assert!(
                native.jit.calls * 32 < iterations,
                "{what}: {} calls into native code for {iterations} iterations",
                native.jit.calls
            );
        }
    }
}

#[test]
fn the_design_space_builds_each_combination_into_the_real_microprogram() {
    // The chosen combinations built in a scratch directory bound exactly as the committed
    // programs do: the report's cycles are the product's.
    let scratch = std::env::temp_dir().join(format!("design-test-{}", std::process::id()));
    for (name, p) in interp::design::combinations()
        .into_iter()
        .filter(|(n, _)| n.contains("chosen"))
    {
        let built = interp::design::build(&root(), &scratch, &model(&p)).expect("builds");
        let committed = Microprogram::assemble(&root(), &p.name).expect("assembles");
        assert_eq!(
            static_line_iteration_bound(&built).unwrap().worst_cycles,
            static_line_iteration_bound(&committed)
                .unwrap()
                .worst_cycles,
            "{name}"
        );
        assert_eq!(
            static_iteration_bound(&built).unwrap().worst_cycles,
            static_iteration_bound(&committed).unwrap().worst_cycles,
            "{name}"
        );
    }
    let _ = std::fs::remove_dir_all(&scratch);
}

/// The worst path error of the fixed-point model `m` over the `jobs` that the checks accept at
/// `rate` (two threads), and the job that has it.
fn worst_fixed(m: &Interpolator, jobs: Vec<Job>, rate: f64) -> (f64, String) {
    let worst = |a: (f64, String), b: (f64, String)| if b.0 > a.0 { b } else { a };
    std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2).max(1))
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .filter(|j| {
                            j.check_job(&Geometry::PAPER, &robot::kinematics::Limits::PAPER, rate)
                                .is_ok()
                        })
                        .filter_map(|j| {
                            let run = m.run(j, Form::Fixed).ok()?;
                            let r = robot::measure::measure(
                                &run,
                                j,
                                &Geometry::PAPER,
                                &Default::default(),
                            )
                            .report;
                            Some((r.path_error_max_mm, j.name.clone()))
                        })
                        .fold((0.0f64, String::new()), worst)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap())
            .fold((0.0f64, String::new()), worst)
    })
}

/// Checks issue #7's bound for the paper's settings, 0.15 mm at 50 and 100 cm/s, on the
/// fixed-seed random set of `count` jobs and on the default suite, in fixed point.
fn meets_the_paper_goal(p: &Profile, count: usize) {
    let m = model(p);
    let set = interp::design::random_set(count, 1985, 500.0);
    assert_eq!(set.len(), count);
    let rate = p.max_joint_rate_rad_s();
    for feed in [500.0, 1000.0] {
        let (e, name) = worst_fixed(&m, interp::design::at_feed(&set, feed), rate);
        assert!(e <= 0.15, "{feed} mm/s: {name} errs {e:.4} mm");
    }
    let (e, name) = worst_fixed(&m, default_suite(), rate);
    assert!(e <= 0.15, "suite: {name} errs {e:.4} mm");
}

#[test]
fn the_paper_profile_meets_its_goal_on_the_design_reports_random_set() {
    // Issue #7's goal for the paper profile: at most 0.15 mm on the default suite and on the
    // design report's fixed-seed random set (40 reachable jobs, the main job's 20 among them),
    // at 50 and 100 cm/s, in fixed point (the microprogram's step stream equals the model's:
    // the main job and the tests above check that). At 100 cm/s only the jobs the checks and
    // the DDA accept run. The set holds the job the Z test misses (0.2066 mm at 50 cm/s); the
    // paper profile's switched elevation test meets the goal on all of it.
    let paper = Profile::paper();
    assert!(paper.elevation_switch);
    meets_the_paper_goal(&paper, 40);
    // With a constant theta2 band the switched test is a study of the models only: the code
    // generator refuses it with a clear error.
    let mut constant = paper.clone();
    constant.theta2_band = robot::profile::Theta2Band::Constant;
    assert!(matches!(
        interp::codegen::generate(&model(&constant)),
        Err(interp::codegen::CodegenError::ModelOnly { .. })
    ));
}

/// Counts how often execution enters each marked address (the fast loop stamps marks without
/// leaving its fast path, so the run stays fast).
struct Entries {
    marks: Vec<u16>,
    counts: std::collections::BTreeMap<u16, u64>,
}

impl emu::Observer for Entries {
    fn interest(&self, _cycle: u64) -> emu::Interest {
        emu::Interest::Idle { until: u64::MAX }
    }

    fn cycle(&mut self, _info: &emu::CycleInfo, _machine: &emu::Machine) -> emu::Flow {
        emu::Flow::Continue
    }

    fn marks(&self) -> &[u16] {
        &self.marks
    }

    fn mark(&mut self, event: &emu::MarkEvent) {
        if event.kind == emu::MarkKind::Enter {
            *self.counts.entry(event.address).or_default() += 1;
        }
    }
}

/// The first word of each path's own words in the switched elevation test's tail
/// (`interp::codegen::switch_tail`): per body, sign of Z and comparator sign, the Z error alone
/// (`_wr`), the radial error alone (`_wz`) and both (the block's third word).
fn tail_leaves(program: &Microprogram) -> Vec<(String, u16)> {
    let at = |l: &str| program.label(l).expect("tail label") as u16;
    let mut out = Vec::new();
    for body in ["track_x", "track_y"] {
        for z in ["zp", "zn"] {
            for f in ["", "f"] {
                let block = format!("{body}_{z}{f}");
                let start = if f.is_empty() {
                    at(&block) + 1
                } else {
                    at(&block)
                };
                out.push((format!("{block} both"), start + 2));
                out.push((format!("{block}_wr"), at(&format!("{block}_wr"))));
                out.push((format!("{block}_wz"), at(&format!("{block}_wz"))));
            }
        }
    }
    out
}

#[test]
fn the_switched_elevation_tail_takes_every_path_as_the_model_does() {
    // The paper profile's switched elevation test branches into 24 paths (two bodies, the signs
    // of Z and of the comparator, three regions). These random reachable jobs (seed and name in
    // `interp::design::random_set(40, seed, ..)`, picked from 39 seeds' 1,560 jobs, on all of
    // which the machine equals the model) take every one; the machine must equal the golden
    // model step for step on each, and every path must be taken.
    const JOBS: [(u64, &str); 18] = [
        (3, "rnd-s3-low-5"),
        (4, "rnd-s4-low-0"),
        (7, "rnd-s7-middle-1"),
        (8, "rnd-s8-high-3"),
        (8, "rnd-s8-low-5"),
        (10, "rnd-s10-high-5"),
        (11, "rnd-s11-xcross-5"),
        (13, "rnd-s13-base-1"),
        (13, "rnd-s13-low-1"),
        (17, "rnd-s17-low-3"),
        (17, "rnd-s17-low-4"),
        (17, "rnd-s17-middle-0"),
        (18, "rnd-s18-base-2"),
        (19, "rnd-s19-base-1"),
        (25, "rnd-s25-base-1"),
        (25, "rnd-s25-high-3"),
        (32, "rnd-s32-base-3"),
        (36, "rnd-s36-low-1"),
    ];
    let p = Profile::paper();
    let m = model(&p);
    let program = Microprogram::assemble(&root(), &p.name).expect("assembles");
    let leaves = tail_leaves(&program);
    let mut marks: Vec<u16> = leaves.iter().map(|l| l.1).collect();
    marks.sort_unstable();
    let mut entries = Entries {
        marks,
        counts: Default::default(),
    };
    let mut sets = std::collections::BTreeMap::new();
    for (seed, name) in JOBS {
        let set = sets
            .entry(seed)
            .or_insert_with(|| interp::design::random_set(40, seed, 500.0));
        let j = set
            .iter()
            .find(|j| j.name == name)
            .unwrap_or_else(|| panic!("random set {seed} has no {name}"));
        let model_run = m.run(j, Form::Fixed).expect("model");
        let words = job_words(j, &m, &program).expect("words");
        let limit = (model_run.records.len() as u64 + 100) * 4 * 100 + 100_000;
        let machine = run_words(&program, &m, words, limit, &mut entries).expect("machine");
        assert_eq!(machine.stop, emu::StopReason::Halted, "{name}");
        assert_eq!(compare(&model_run, &machine), None, "{name}");
    }
    let missed: Vec<&str> = leaves
        .iter()
        .filter(|l| !entries.counts.contains_key(&l.1))
        .map(|l| l.0.as_str())
        .collect();
    assert!(missed.is_empty(), "tail paths never taken: {missed:?}");
}
