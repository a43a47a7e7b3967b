//! `cargo bench -p interp --bench emulation`: how fast the emulator runs the interpolator, per
//! profile, on one long job of the default suite run again and again in one process (as the
//! suite's machines share their compiled code): the first run without an observer and the
//! first with the iteration meter (each interprets until its blocks are hot, and compiles: the
//! marks are part of the code), then the steady rate of the later runs, with and without it.
//!
//! `EMU_JOB` picks another job of the default suite; `EMU_RUNS` the runs per profile.
//! `EMU_JOB=suite` runs the main job's jobs instead (the default suite and its 20 random ones),
//! one after another on one thread, each on a new machine with the iteration meter as the
//! suite runs them, for `EMU_RUNS` rounds: the first round compiles as the suite does, the later
//! ones find every function compiled. Each round's rate is its cycles over the sum of its runs'
//! host time, the suite's figure. `EMU_VERBOSE=1` also prints each run: profile, job, its
//! cycles (millions), its host time (ms) and its rate (M cycles/s). `EMU_PROFILE=paper` (or
//! `precision`) runs that profile alone (for a profiler's count of one).

use interp::harness::{IterationMeter, Microprogram, job_words, run_words_with};
use robot::kinematics::Geometry;
use robot::profile::Profile;
use robot::track::Interpolator;
use std::path::Path;

fn main() {
    // `cargo test --benches` runs this with `--bench` absent: keep that quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    let job_name = std::env::var("EMU_JOB").unwrap_or_else(|_| {
        if quick {
            "edge-x-100".to_string()
        } else {
            "arc-xy-ccw-10".to_string()
        }
    });
    let runs: usize = std::env::var("EMU_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 2 } else { 8 })
        .max(2);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    if job_name == "suite" {
        suite_rounds(&root, runs);
        return;
    }
    let Some(job) = robot::job::default_suite()
        .into_iter()
        .find(|j| j.name == job_name)
    else {
        eprintln!("no job `{job_name}` in the default suite");
        std::process::exit(2);
    };
    for profile in profiles() {
        let p = Profile::builtin(profile).expect("a built-in profile");
        let model = Interpolator::new(Geometry::PAPER, &p).expect("the profile's model");
        let program = Microprogram::assemble(&root, profile).expect("the microprogram");
        let mut steady = (Vec::new(), Vec::new());
        for run in 0..runs {
            let words = job_words(&job, &model, &program).expect("the job's words");
            // Odd runs with the iteration meter (as the suite), even ones without an observer.
            let metered = run % 2 == 1;
            let mut meter = IterationMeter::new(&program).expect("the meter");
            let options = emu::Options::strict();
            let limit = u64::MAX / 2;
            let r = if metered {
                run_words_with(&program, &model, words, limit, &mut meter, options)
            } else {
                run_words_with(&program, &model, words, limit, &mut (), options)
            }
            .expect("the run");
            let rate = r.cycles as f64 / r.wall_seconds / 1e6;
            // The marks are part of the compiled code's key: the first run of each kind
            // compiles its program.
            if run < 2 {
                let kind = if metered {
                    "iteration meter"
                } else {
                    "no observer"
                };
                println!(
                    "{profile} {job_name}: first run ({kind}) {rate:.1} M cycles/s ({} cycles, {:.0}% native, {:.3} s of {:.3} s compiling)",
                    r.cycles,
                    r.jit.cycles as f64 * 100.0 / r.cycles.max(1) as f64,
                    r.jit.compile_time.as_secs_f64(),
                    r.wall_seconds
                );
            } else if metered {
                steady.1.push(rate);
            } else {
                steady.0.push(rate);
            }
        }
        let show = |v: &[f64]| {
            v.iter()
                .map(|r| format!("{r:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "{profile} {job_name}: later runs, no observer {} M cycles/s; iteration meter {} M cycles/s (the 5 MHz machine: 5.0)",
            show(&steady.0),
            show(&steady.1)
        );
    }
}

/// The profiles to run: both, or the one `EMU_PROFILE` names.
fn profiles() -> Vec<&'static str> {
    let all = ["paper", "precision"];
    match std::env::var("EMU_PROFILE") {
        Ok(p) => match all.into_iter().find(|&a| a == p) {
            Some(a) => vec![a],
            None => {
                eprintln!("no profile `{p}` (paper or precision)");
                std::process::exit(2);
            }
        },
        Err(_) => all.to_vec(),
    }
}

/// `EMU_JOB=suite`: the main job's jobs in rounds on one thread (see the module's doc), each
/// run as the main job runs it (`suite::run_one`).
fn suite_rounds(root: &Path, rounds: usize) {
    use interp::suite::{RANDOM_JOBS, RANDOM_SEED, main_jobs, run_one};
    let jobs = main_jobs(RANDOM_JOBS, RANDOM_SEED);
    for profile in profiles() {
        let p = Profile::builtin(profile).expect("a built-in profile");
        let model = Interpolator::new(Geometry::PAPER, &p).expect("the profile's model");
        let program = Microprogram::assemble(root, profile).expect("the microprogram");
        let mut shown = Vec::new();
        for _ in 0..rounds {
            let (mut cycles, mut seconds, mut compiling) = (0u64, 0.0, 0.0);
            for job in &jobs {
                let r = run_one(&program, &model, job, emu::Options::strict()).expect("the run");
                let host_seconds = r.cycles as f64 / r.emulated_hz;
                cycles += r.cycles;
                seconds += host_seconds;
                compiling += r.compile_seconds;
                if std::env::var_os("EMU_VERBOSE").is_some() {
                    eprintln!(
                        "{} {} {:.2} M cycles, {:.2} ms, {:.1} M cycles/s",
                        profile,
                        job.name,
                        r.cycles as f64 / 1e6,
                        host_seconds * 1e3,
                        r.emulated_hz / 1e6
                    );
                }
            }
            shown.push(format!(
                "{:.1} ({:.3} of {:.3} s compiling)",
                cycles as f64 / seconds / 1e6,
                compiling,
                seconds
            ));
        }
        println!(
            "{profile} suite, {} jobs on one thread, rounds: {} M cycles/s (the 5 MHz machine: 5.0)",
            jobs.len(),
            shown.join(", ")
        );
    }
}
