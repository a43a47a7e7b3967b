//! The main job: every job of a suite on the emulated machine, per profile, against the model.

use crate::harness::{
    HarnessError, IterationMeter, Microprogram, Mismatch, compare, job_words, run_words_with,
    static_arc_iteration_bound, static_iteration_bound, static_line_iteration_bound,
    static_settle_bound, static_setup_bound,
};
use robot::job::Job;
use robot::measure::{LostCriteria, measure};
use robot::track::{Form, Interpolator};
use serde::Serialize;
use std::path::Path;

/// What one job did on the machine, beside the model.
#[derive(Debug, Clone, Serialize)]
pub struct JobResult {
    /// Job name.
    pub job: String,
    /// Profile name.
    pub profile: String,
    /// Iterations run (strobes).
    pub iterations: usize,
    /// Worst busy cycles of one iteration on the machine, segment changes apart.
    pub worst_iteration_cycles: u64,
    /// Worst busy cycles of a segment change: the iteration of its own (no tracking) that sets
    /// up the next segment from the mailbox and runs its first DDA work, or ends the job.
    pub worst_segment_change_cycles: u64,
    /// Segment changes (one per segment: the last one is the job's end).
    pub segment_changes: usize,
    /// The iteration period the timer sets (cycles available per iteration).
    pub period_cycles: u32,
    /// Iterations per output-unit increment at the job's highest feed.
    pub iterations_per_increment: f64,
    /// Worst busy cycles of one output-unit increment at 500 mm/s: the most busy cycles of any
    /// run of that many consecutive iterations within a segment (10 for both profiles; a
    /// segment change is at rest). The budget is 1,000 (paper) or 500 (precision) at 5 MHz.
    pub worst_increment_cycles: u64,
    /// Worst path error, mm (of the machine's joint trajectory: the model's when the streams
    /// match).
    pub worst_path_error_mm: f64,
    /// RMS path error, mm.
    pub rms_path_error_mm: f64,
    /// Worst orientation error, degrees.
    pub worst_orientation_deg: f64,
    /// Tracking lost (model's criterion).
    pub lost: bool,
    /// The first iteration where machine and model disagree.
    pub mismatch: Option<String>,
    /// Emulated cycles.
    pub cycles: u64,
    /// Emulated cycles per second of host time.
    pub emulated_hz: f64,
    /// Of `cycles`, those the emulator ran as native code (its block compiler).
    pub native_cycles: u64,
    /// Of the host time, seconds the emulator spent compiling native code in this job's
    /// machine (a block compiles once per program; the job that makes it hot pays).
    pub compile_seconds: f64,
    /// The machine stopped by a halt with the done code (not a fault or a limit).
    pub completed: bool,
    /// The fault register at the end.
    pub fault: u32,
}

/// The main job's random jobs: how many, and their seed (`interp suite --random`, `--seed`).
pub const RANDOM_JOBS: usize = 20;
/// See [`RANDOM_JOBS`].
pub const RANDOM_SEED: u64 = 1985;

/// The main job's jobs: the default suite, then `random` fixed-seed random reachable jobs at
/// 500 mm/s (`robot::random`).
pub fn main_jobs(random: usize, seed: u64) -> Vec<Job> {
    let mut jobs = robot::job::default_suite();
    jobs.extend(crate::design::random_set(random, seed, 500.0));
    jobs
}

/// Runs one job on the machine (with these emulator options; the main job's are
/// `emu::Options::strict()`) and the model.
pub fn run_one(
    program: &Microprogram,
    model: &Interpolator,
    job: &Job,
    options: emu::Options,
) -> Result<JobResult, HarnessError> {
    let words = job_words(job, model, program)?;
    let run = model.run(job, Form::Fixed)?;
    let mut meter = IterationMeter::new(program)?;
    // An iteration a strobe (and the set-up's few): the record does not grow by copying.
    meter.iterations.reserve(run.records.len() + 64);
    let period = model.profile.cycles_per_iteration();
    // An iteration that overruns its period still runs (the tick waits): allow 4 periods each.
    let max_cycles = (run.records.len() as u64 + 100) * 4 * u64::from(period) + 100_000;
    let machine = run_words_with(program, model, words, max_cycles, &mut meter, options)?;
    let mismatch = compare(&run, &machine).map(|m: Mismatch| {
        format!(
            "iteration {}: model {:?}, machine {:?}",
            m.iteration, m.model, m.machine
        )
    });
    let m = measure(&run, job, &model.geometry, &LostCriteria::default());
    // An output-unit increment at the suite's top feed (500 mm/s) spans this many iterations;
    // the budget is that any run of them fits their wall time.
    let window = (model.profile.unit_mm / 500.0 * f64::from(model.profile.iteration_rate_hz))
        .round()
        .max(1.0) as usize;
    let worst_increment = meter.worst_window(window);
    let feed = job.segments.iter().map(|s| s.feed_mm_s).fold(0.0, f64::max);
    let iterations_per_increment =
        model.profile.unit_mm / feed * f64::from(model.profile.iteration_rate_hz);
    Ok(JobResult {
        job: job.name.clone(),
        profile: model.profile.name.clone(),
        iterations: machine.strobes.len(),
        worst_iteration_cycles: meter.tracking_iterations().into_iter().max().unwrap_or(0),
        worst_segment_change_cycles: meter.worst_segment_change(),
        segment_changes: meter.segment_changes.len(),
        period_cycles: period,
        iterations_per_increment,
        worst_increment_cycles: worst_increment,
        worst_path_error_mm: m.report.path_error_max_mm,
        rms_path_error_mm: m.report.path_error_rms_mm,
        worst_orientation_deg: m.report.orientation_error_max_deg,
        lost: m.report.lost.is_some(),
        mismatch,
        cycles: machine.cycles,
        emulated_hz: machine.cycles as f64 / machine.wall_seconds.max(1e-9),
        native_cycles: machine.jit.cycles,
        compile_seconds: machine.jit.compile_time.as_secs_f64(),
        completed: machine.stop == emu::StopReason::Halted && machine.fault == 0,
        fault: machine.fault,
    })
}

/// One profile's results.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileReport {
    /// Profile name.
    pub profile: String,
    /// Cycles available per iteration (the timer period).
    pub period_cycles: u32,
    /// Static worst case of one iteration (DDA, ramp, tracking), cycles.
    pub static_iteration_cycles: u64,
    /// Static worst case of one iteration of a line segment, cycles.
    pub static_line_iteration_cycles: u64,
    /// Static worst case of one arc iteration (the arc chains' wait words), cycles.
    pub static_arc_iteration_cycles: u64,
    /// Static worst case of one settle iteration (tracking only), cycles.
    pub static_settle_cycles: u64,
    /// Static worst case of a segment's set-up from `next_seg` to the first wait (the
    /// mailbox holding the segment), cycles: a segment change's iteration is at most this plus
    /// the cycle of leaving the wait.
    pub static_setup_cycles: u64,
    /// The budget of one output-unit increment at 500 mm/s, cycles (iterations x period).
    pub increment_budget_cycles: u64,
    /// Iterations in that increment.
    pub iterations_per_increment: u64,
    /// The jobs.
    pub jobs: Vec<JobResult>,
    /// Threads the jobs ran on ([`run_jobs`]).
    pub threads: usize,
    /// Wall time of running all the jobs on those threads, seconds (the main job's
    /// throughput; each job's own rate is [`JobResult::emulated_hz`]).
    pub wall_seconds: f64,
}

/// Runs the jobs for one profile on `threads` threads (at least one, at most one a job;
/// [`job_threads`] is one a core), on machines with these emulator options.
pub fn run_suite(
    root: &Path,
    model: &Interpolator,
    jobs: &[Job],
    threads: usize,
    options: emu::Options,
) -> Result<ProfileReport, HarnessError> {
    let program = Microprogram::assemble(root, &model.profile.name)?;
    let bound = |r: Result<bound::Bound, String>| {
        r.map(|b| b.worst_cycles)
            .map_err(|e| HarnessError::Machine(format!("static bound: {e}")))
    };
    let static_iteration_cycles = bound(static_iteration_bound(&program))?;
    let static_settle_cycles = bound(static_settle_bound(&program))?;
    let static_setup_cycles = bound(static_setup_bound(&program))?;
    let static_line_iteration_cycles = bound(static_line_iteration_bound(&program))?;
    let static_arc_iteration_cycles = bound(static_arc_iteration_bound(&program))?;
    let threads = threads.clamp(1, jobs.len().max(1));
    let started = std::time::Instant::now();
    let results = run_jobs(&program, model, jobs, threads, options)?;
    let wall_seconds = started.elapsed().as_secs_f64();
    let p = &model.profile;
    let iterations_per_increment = (p.unit_mm / 500.0 * f64::from(p.iteration_rate_hz))
        .round()
        .max(1.0) as u64;
    Ok(ProfileReport {
        profile: p.name.clone(),
        period_cycles: p.cycles_per_iteration(),
        static_iteration_cycles,
        static_line_iteration_cycles,
        static_arc_iteration_cycles,
        static_settle_cycles,
        static_setup_cycles,
        increment_budget_cycles: iterations_per_increment * u64::from(p.cycles_per_iteration()),
        iterations_per_increment,
        jobs: results,
        threads,
        wall_seconds,
    })
}

/// Runs the jobs on `threads` threads, at least one ([`job_threads`]: one a core; each job on its
/// own emulated machine, the jobs share nothing but the program and the model), and returns the
/// results in the jobs' order, or the first job's error in that order.
pub fn run_jobs(
    program: &Microprogram,
    model: &Interpolator,
    jobs: &[Job],
    threads: usize,
    options: emu::Options,
) -> Result<Vec<JobResult>, HarnessError> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut slots: Vec<Option<Result<JobResult, HarnessError>>> = Vec::new();
    slots.resize_with(jobs.len(), || None);
    let done = std::sync::Mutex::new(slots);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let result = run_one(program, model, job, options);
                    done.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(result);
                }
            });
        }
    });
    done.into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}

/// The main job's threads: one a core ([`run_suite`] runs no more than there are jobs).
pub fn job_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The summary lines of a profile.
pub fn summary(r: &ProfileReport) -> String {
    let most = |f: fn(&JobResult) -> u64| r.jobs.iter().map(f).max().unwrap_or(0);
    let worst = most(|j| j.worst_iteration_cycles);
    let worst_inc = most(|j| j.worst_increment_cycles);
    let worst_err = r
        .jobs
        .iter()
        .map(|j| j.worst_path_error_mm)
        .fold(0.0, f64::max);
    let changes: usize = r.jobs.iter().map(|j| j.segment_changes).sum();
    let worst_change = most(|j| j.worst_segment_change_cycles);
    let matched = r
        .jobs
        .iter()
        .filter(|j| j.mismatch.is_none() && j.completed)
        .count();
    let cycles: u64 = r.jobs.iter().map(|j| j.cycles).sum();
    let secs: f64 = r.jobs.iter().map(|j| j.cycles as f64 / j.emulated_hz).sum();
    let native: u64 = r.jobs.iter().map(|j| j.native_cycles).sum();
    let compiling: f64 = r.jobs.iter().map(|j| j.compile_seconds).sum();
    format!(
        "profile {}: iteration {} cycles measured, {} static bound (lines {}, arcs {}, settle {}), {} available; \
         increment at 500 mm/s ({} iterations) {} cycles measured, {} static, {} budget; \
         segment changes (a period of their own, at rest) {} cycles measured over {} changes, {} static; \
         worst path error {:.3} mm; {}/{} jobs match the model step for step; \
         emulated {:.1} M cycles/s with the iteration meter on ({:.1}x the 5 MHz machine, \
         {:.0}% of the cycles as native code; {:.2} of its {:.2} s compiling); \
         the jobs with the golden model and the measurement {:.2} s on {} thread{}",
        r.profile,
        worst,
        r.static_iteration_cycles,
        r.static_line_iteration_cycles,
        r.static_arc_iteration_cycles,
        r.static_settle_cycles,
        r.period_cycles,
        r.iterations_per_increment,
        worst_inc,
        r.static_iteration_cycles * r.iterations_per_increment,
        r.increment_budget_cycles,
        worst_change,
        changes,
        r.static_setup_cycles + 1,
        worst_err,
        matched,
        r.jobs.len(),
        cycles as f64 / secs.max(1e-9) / 1e6,
        cycles as f64 / secs.max(1e-9) / 5e6,
        native as f64 * 100.0 / cycles.max(1) as f64,
        compiling,
        secs,
        r.wall_seconds,
        r.threads,
        if r.threads == 1 { "" } else { "s" },
    )
}

/// The report table header.
pub fn header() -> String {
    format!(
        "{:<28} {:>9} {:>7} {:>6} {:>8} {:>9} {:>8} {:>8} {:>8} {:>6} {:>9} {:>7}",
        "job",
        "profile",
        "cyc/it",
        "period",
        "it/incr",
        "cyc/incr",
        "max mm",
        "rms mm",
        "ori deg",
        "lost",
        "Mcyc/s",
        "match"
    )
}

/// One report row.
pub fn row(r: &JobResult) -> String {
    format!(
        "{:<28} {:>9} {:>7} {:>6} {:>8.1} {:>9} {:>8.3} {:>8.3} {:>8.3} {:>6} {:>9.1} {:>7}",
        r.job,
        r.profile,
        r.worst_iteration_cycles,
        r.period_cycles,
        r.iterations_per_increment,
        r.worst_increment_cycles,
        r.worst_path_error_mm,
        r.rms_path_error_mm,
        r.worst_orientation_deg,
        if r.lost { "LOST" } else { "no" },
        r.emulated_hz / 1e6,
        if r.mismatch.is_none() && r.completed {
            "yes"
        } else {
            "NO"
        }
    )
}
