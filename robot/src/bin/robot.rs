//! `robot`: runs motion jobs through the interpolator's golden model and reports how well the arm
//! followed the path.
//!
//! ```text
//! robot report [--profile paper|precision|all|FILE.toml] [--form float|fixed|both]
//!              [--theta1 per-iteration|per-segment|both] [--job FILE.toml ...]
//!              [--random N [--seed S] [--random-only]] [--feed-scale X ...]
//!              [--json FILE] [--csv DIR] [--svg DIR]
//! robot program [--profile ...] [--update-doc docs/algorithm.md]
//! ```
//!
//! Without `--job` it runs the built-in default suite and 20 fixed-seed random reachable jobs
//! (`--random N` / `--seed S` change them: lines and arcs from `robot::random`, with a table per
//! region after the summary); with `--job`, only the given jobs (and `--random N` if asked). Every job is checked first at every
//! profile and feed: a refused job prints its refusal, the others still run, and the exit status
//! is 1. Files are written only when every job ran, each to a temporary file in its target
//! directory that is renamed into place at the end.

use clap::{Parser, Subcommand, ValueEnum};
use robot::dda::JobDda;
use robot::job::{Job, default_suite};
use robot::kinematics::{Geometry, Limits};
use robot::measure::{
    JobReport, LostCriteria, Measurement, measure, path_error_svg, report_header, report_row,
    samples_csv,
};
use robot::profile::{Profile, Theta1Choice};
use robot::random::{RandomSpec, Region, random_jobs};
use robot::track::program::{CycleEstimate, document_section, fences, replace_generated};
use robot::track::{Form, Interpolator};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

#[derive(Parser)]
#[command(
    name = "robot",
    about = "Runs motion jobs through the interpolator's golden model"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the default suite (or the given jobs) and reports path and orientation errors.
    Report(ReportArgs),
    /// Prints the fixed-point iteration's operation list and cycle estimate (Markdown), or
    /// rewrites the generated sections of a document.
    Program(ProgramArgs),
}

#[derive(clap::Args)]
struct ProgramArgs {
    /// Profile: paper, precision, all, or a TOML file.
    #[arg(long, default_value = "all")]
    profile: String,
    /// Rewrite the generated sections of this Markdown file (docs/algorithm.md) instead of
    /// printing.
    #[arg(long, value_name = "FILE")]
    update_doc: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FormArg {
    Float,
    Fixed,
    Both,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Theta1Arg {
    PerIteration,
    PerSegment,
    Both,
}

#[derive(clap::Args)]
struct ReportArgs {
    /// Profile: paper, precision, all, or a TOML file overriding a built-in profile.
    #[arg(long, default_value = "all")]
    profile: String,
    /// Tracker form.
    #[arg(long, value_enum, default_value = "both")]
    form: FormArg,
    /// theta1 choice (default: the profile's own).
    #[arg(long, value_enum)]
    theta1: Option<Theta1Arg>,
    /// Job files (TOML, docs/jobs.md) to run instead of the default suite.
    #[arg(long = "job", value_name = "FILE.toml", num_args = 1..)]
    jobs: Vec<PathBuf>,
    /// Add N random reachable jobs (3-D lines and 2-D arcs across the working range, region by
    /// region) at 500 mm/s (see `robot::random`); fewer if some region finds no job. The
    /// default: 20 (of seed 1985, the fixed-seed set the main job `interp suite` adds too)
    /// without `--job`, none with it.
    #[arg(long, value_name = "N")]
    random: Option<usize>,
    /// Seed of the random jobs.
    #[arg(long, default_value = "1985")]
    seed: u64,
    /// Run only the random jobs, not the default suite.
    #[arg(long)]
    random_only: bool,
    /// Factors applied to every segment's feed (one report per factor).
    #[arg(long = "feed-scale", value_name = "X", num_args = 1.., default_value = "1")]
    feed_scale: Vec<f64>,
    /// Write every report and the summary as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write the joint trajectory and tool points of every run as CSV into DIR.
    #[arg(long, value_name = "DIR")]
    csv: Option<PathBuf>,
    /// Write the path error along the path of every run as SVG into DIR.
    #[arg(long, value_name = "DIR")]
    svg: Option<PathBuf>,
}

/// One run to do.
struct Task {
    interpolator: usize,
    scale: f64,
    job: usize,
    form: Form,
}

/// The worst figures of a group of runs.
#[derive(Debug, Clone, Serialize)]
struct Summary {
    profile: String,
    feed_mm_s: f64,
    theta1: Theta1Choice,
    form: Form,
    jobs: usize,
    path_error_max_mm: f64,
    path_error_max_tracked_mm: f64,
    path_error_rms_max_mm: f64,
    orientation_error_max_deg: f64,
    lost: usize,
}

#[derive(Serialize)]
struct JsonOut<'a> {
    cycles: BTreeMap<String, CycleEstimate>,
    reports: &'a [JobReport],
    summary: &'a [Summary],
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Report(args) => match report(&args) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::from(1),
            Err(message) => {
                eprintln!("error: {message}");
                ExitCode::from(1)
            }
        },
        Command::Program(args) => match program(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                eprintln!("error: {message}");
                ExitCode::from(1)
            }
        },
    }
}

fn program(args: &ProgramArgs) -> Result<(), String> {
    let profiles = profiles(&args.profile)?;
    let mut sections = Vec::new();
    for p in &profiles {
        let interp = Interpolator::new(Geometry::PAPER, p).map_err(|e| e.to_string())?;
        sections.push((p.name.clone(), document_section(p, &interp.program)));
    }
    let Some(path) = &args.update_doc else {
        for (name, text) in &sections {
            println!("## {name}\n\n{text}");
        }
        return Ok(());
    };
    let mut doc = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    for (name, text) in &sections {
        doc = replace_generated(&doc, name, text).ok_or_else(|| {
            format!(
                "{}: no generated section for {name} (fences: {:?})",
                path.display(),
                fences(name)
            )
        })?;
    }
    let (dir, name) = split(path);
    let mut staged = Staged::default();
    staged.stage(&dir, &name, doc.as_bytes());
    staged.commit()
}

fn profiles(arg: &str) -> Result<Vec<Profile>, String> {
    match arg {
        "all" => Ok(vec![Profile::paper(), Profile::precision()]),
        name => match Profile::builtin(name) {
            Some(p) => Ok(vec![p]),
            None => {
                let text = std::fs::read_to_string(name).map_err(|e| format!("{name}: {e}"))?;
                Profile::from_toml_str(&text)
                    .map(|p| vec![p])
                    .map_err(|e| format!("{name}: {e}"))
            }
        },
    }
}

fn jobs(paths: &[PathBuf]) -> Result<Vec<Job>, String> {
    if paths.is_empty() {
        return Ok(default_suite());
    }
    let mut jobs = Vec::new();
    let mut errors = Vec::new();
    for path in paths {
        let name = path.display().to_string();
        match std::fs::read_to_string(path) {
            Ok(text) => match Job::from_toml(&text, &name) {
                Ok(job) => jobs.push(job),
                Err(e) => errors.push(e.to_string()),
            },
            Err(e) => errors.push(format!("{name}: {e}")),
        }
    }
    if errors.is_empty() {
        Ok(jobs)
    } else {
        Err(errors.join("\n"))
    }
}

fn scaled(job: &Job, scale: f64) -> Job {
    let mut j = job.clone();
    for s in &mut j.segments {
        s.feed_mm_s *= scale;
    }
    j
}

/// Runs everything; `Ok(false)` when a job was refused or could not run.
fn report(args: &ReportArgs) -> Result<bool, String> {
    let geometry = Geometry::PAPER;
    let profiles = profiles(&args.profile)?;
    let mut jobs = if args.random_only {
        Vec::new()
    } else {
        jobs(&args.jobs)?
    };
    let count = args
        .random
        .unwrap_or(if args.jobs.is_empty() { 20 } else { 0 });
    if count > 0 {
        // Checked at 500 mm/s against the slowest profile, so that every profile runs the same
        // jobs; at a higher --feed-scale the checks below may refuse some.
        let rate = profiles
            .iter()
            .map(Profile::max_joint_rate_rad_s)
            .fold(f64::INFINITY, f64::min);
        let spec = RandomSpec::new(count, args.seed, rate);
        let random = random_jobs(&spec, &geometry);
        if random.len() < count {
            println!(
                "random jobs: {} of {} found (some region found no job within {} draws)",
                random.len(),
                count,
                spec.attempts_per_job
            );
        }
        jobs.extend(random);
    }
    let forms = match args.form {
        FormArg::Float => vec![Form::Float],
        FormArg::Fixed => vec![Form::Fixed],
        FormArg::Both => Form::ALL.to_vec(),
    };
    let mut interpolators = Vec::new();
    let mut cycles = BTreeMap::new();
    for p in &profiles {
        let base = Interpolator::new(geometry, p).map_err(|e| e.to_string())?;
        cycles.insert(p.name.clone(), base.program.cycles(p));
        let choices = match args.theta1 {
            None => vec![p.theta1_choice],
            Some(Theta1Arg::PerIteration) => vec![Theta1Choice::PerIteration],
            Some(Theta1Arg::PerSegment) => vec![Theta1Choice::PerSegment],
            Some(Theta1Arg::Both) => Theta1Choice::ALL.to_vec(),
        };
        for c in choices {
            interpolators.push(base.with_theta1(c));
        }
    }
    for (name, c) in &cycles {
        println!(
            "cycles per iteration, {name}: {} table terms + {} fill + {} dead band + {} per DDA axis step + DDA (estimate, up to {}) = {} to {} of {} available",
            c.lookups,
            c.pipeline_fill,
            c.dead_band,
            c.per_axis_step,
            c.dda,
            c.best,
            c.worst,
            c.available
        );
    }

    // Check every job at every profile and feed; refused ones do not run.
    let mut ok = true;
    let mut tasks = Vec::new();
    let mut printed = std::collections::BTreeSet::new();
    let mut scaled_jobs: Vec<Vec<Job>> = Vec::new();
    for &scale in &args.feed_scale {
        scaled_jobs.push(jobs.iter().map(|j| scaled(j, scale)).collect());
    }
    for (si, &scale) in args.feed_scale.iter().enumerate() {
        for (ii, interp) in interpolators.iter().enumerate() {
            for (ji, job) in scaled_jobs[si].iter().enumerate() {
                let rate = interp.profile.max_joint_rate_rad_s();
                if let Err(refusal) = job.check_job(&geometry, &Limits::PAPER, rate) {
                    if printed.insert((si, ji, interp.profile.name.clone())) {
                        println!(
                            "refused, profile {}, feed x{scale}: {refusal}",
                            interp.profile.name
                        );
                    }
                    ok = false;
                    continue;
                }
                let unit = interp.profile.dda_unit_mm();
                if let Err(e) = JobDda::with_phases(
                    job,
                    unit,
                    f64::from(interp.profile.iteration_rate_hz),
                    interp.profile.dda_phases,
                ) {
                    if printed.insert((si, ji, interp.profile.name.clone())) {
                        println!(
                            "refused, profile {}, feed x{scale}: job `{}` segment {}: the DDA cannot run it: {}",
                            interp.profile.name, job.name, e.segment, e.source
                        );
                    }
                    ok = false;
                    continue;
                }
                for &form in &forms {
                    tasks.push(Task {
                        interpolator: ii,
                        scale,
                        job: ji,
                        form,
                    });
                }
            }
        }
    }

    let want_samples = args.csv.is_some() || args.svg.is_some();
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(tasks.len().max(1));
    let (tx, rx) = mpsc::channel::<(usize, Result<Measurement, String>)>();
    let mut results: Vec<Option<Result<Measurement, String>>> =
        (0..tasks.len()).map(|_| None).collect();
    let mut staged = Staged::default();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let tx = tx.clone();
            let (next, tasks, interpolators, scaled_jobs) =
                (&next, &tasks, &interpolators, &scaled_jobs);
            let feed_scale = &args.feed_scale;
            scope.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(t) = tasks.get(i) else { break };
                    let si = feed_scale.iter().position(|&s| s == t.scale).unwrap_or(0);
                    let job = &scaled_jobs[si][t.job];
                    let interp = &interpolators[t.interpolator];
                    let result = interp
                        .run(job, t.form)
                        .map(|run| measure(&run, job, &interp.geometry, &LostCriteria::default()))
                        .map_err(|e| e.to_string());
                    if tx.send((i, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, mut result) in rx {
            if let Ok(m) = &mut result {
                let t = &tasks[i];
                let stem = format!(
                    "{}.{}.{}.{}.x{}",
                    m.report.job,
                    m.report.profile,
                    t.form.name(),
                    m.report.theta1.name(),
                    t.scale
                );
                if want_samples {
                    if let Some(dir) = &args.csv {
                        staged.stage(
                            dir,
                            &format!("{stem}.csv"),
                            samples_csv(&m.samples).as_bytes(),
                        );
                    }
                    if let Some(dir) = &args.svg {
                        match path_error_svg(&stem, &m.samples) {
                            Ok(svg) => staged.stage(dir, &format!("{stem}.svg"), svg.as_bytes()),
                            Err(e) => staged.error(e.to_string()),
                        }
                    }
                }
                m.samples = Vec::new();
            }
            results[i] = Some(result);
        }
    });

    println!("{}", report_header());
    let mut reports = Vec::new();
    for (t, r) in tasks.iter().zip(results) {
        match r {
            Some(Ok(m)) => {
                println!("{}", report_row(&m.report));
                reports.push(m.report);
            }
            Some(Err(e)) => {
                println!("{}: {e}", scaled_jobs[0][t.job].name);
                ok = false;
            }
            None => ok = false,
        }
    }
    let summary = summarize(&reports);
    println!();
    println!(
        "{:<12} {:>6} {:<14} {:<6} {:>5} {:>9} {:>12} {:>9} {:>9} {:>5}",
        "profile",
        "feed",
        "theta1",
        "form",
        "jobs",
        "max mm",
        "tracked max",
        "rms mm",
        "orient °",
        "lost"
    );
    for s in &summary {
        println!(
            "{:<12} {:>6.0} {:<14} {:<6} {:>5} {:>9.4} {:>12.4} {:>9.4} {:>9.4} {:>5}",
            s.profile,
            s.feed_mm_s,
            s.theta1.name(),
            s.form.name(),
            s.jobs,
            s.path_error_max_mm,
            s.path_error_max_tracked_mm,
            s.path_error_rms_max_mm,
            s.orientation_error_max_deg,
            s.lost
        );
    }
    print_regions(&reports);
    if let Some(path) = &args.json {
        let out = JsonOut {
            cycles,
            reports: &reports,
            summary: &summary,
        };
        match serde_json::to_string_pretty(&out) {
            Ok(text) => {
                let (dir, name) = split(path);
                staged.stage(&dir, &name, text.as_bytes());
            }
            Err(e) => staged.error(e.to_string()),
        }
    }
    if !ok {
        staged.discard();
        println!("\nnot every job ran: no files written");
        return Ok(false);
    }
    staged.commit()?;
    Ok(true)
}

/// Prints, for the random jobs among `reports`, the worst and median path error per profile,
/// feed, theta1 choice, form and region (`robot::random::Region`), with the worst job.
fn print_regions(reports: &[JobReport]) {
    type Key<'a> = (&'a str, i64, &'a str, &'a str, usize);
    let mut groups: BTreeMap<Key, Vec<&JobReport>> = BTreeMap::new();
    for r in reports {
        let Some(region) = Region::of_job_name(&r.job) else {
            continue;
        };
        let k = Region::ALL.iter().position(|&x| x == region).unwrap_or(0);
        let key = (
            r.profile.as_str(),
            -(r.feed_mm_s * 1000.0).round() as i64,
            r.theta1.name(),
            r.form.name(),
            k,
        );
        groups.entry(key).or_default().push(r);
    }
    if groups.is_empty() {
        return;
    }
    println!();
    println!(
        "{:<12} {:>6} {:<14} {:<6} {:<8} {:>5} {:>9} {:>9} {:>5}  worst job",
        "profile", "feed", "theta1", "form", "region", "jobs", "max mm", "median mm", "lost"
    );
    for ((profile, feed, theta1, form, k), mut group) in groups {
        group.sort_by(|a, b| a.path_error_max_mm.total_cmp(&b.path_error_max_mm));
        let n = group.len();
        let median = if n % 2 == 1 {
            group[n / 2].path_error_max_mm
        } else {
            (group[n / 2 - 1].path_error_max_mm + group[n / 2].path_error_max_mm) / 2.0
        };
        let worst = group[n - 1];
        println!(
            "{:<12} {:>6.0} {:<14} {:<6} {:<8} {:>5} {:>9.4} {:>9.4} {:>5}  {}",
            profile,
            -feed as f64 / 1000.0,
            theta1,
            form,
            Region::ALL[k].name(),
            n,
            worst.path_error_max_mm,
            median,
            group.iter().filter(|r| r.is_lost()).count(),
            worst.job
        );
    }
}

/// Groups the reports by profile, feed, theta1 choice and form; the worst of each group.
fn summarize(reports: &[JobReport]) -> Vec<Summary> {
    let mut groups: BTreeMap<(String, i64, &str, &str), Summary> = BTreeMap::new();
    for r in reports {
        let key = (
            r.profile.clone(),
            (r.feed_mm_s * 1000.0).round() as i64,
            r.theta1.name(),
            r.form.name(),
        );
        let s = groups.entry(key).or_insert_with(|| Summary {
            profile: r.profile.clone(),
            feed_mm_s: r.feed_mm_s,
            theta1: r.theta1,
            form: r.form,
            jobs: 0,
            path_error_max_mm: 0.0,
            path_error_max_tracked_mm: 0.0,
            path_error_rms_max_mm: 0.0,
            orientation_error_max_deg: 0.0,
            lost: 0,
        });
        s.jobs += 1;
        s.path_error_max_mm = s.path_error_max_mm.max(r.path_error_max_mm);
        if !r.is_lost() {
            s.path_error_max_tracked_mm = s.path_error_max_tracked_mm.max(r.path_error_max_mm);
        }
        s.path_error_rms_max_mm = s.path_error_rms_max_mm.max(r.path_error_rms_mm);
        s.orientation_error_max_deg = s.orientation_error_max_deg.max(r.orientation_error_max_deg);
        s.lost += usize::from(r.is_lost());
    }
    let mut v: Vec<Summary> = groups.into_values().collect();
    v.sort_by(|a, b| {
        (
            a.profile.as_str(),
            -a.feed_mm_s,
            a.theta1.name(),
            a.form.name(),
        )
            .partial_cmp(&(
                b.profile.as_str(),
                -b.feed_mm_s,
                b.theta1.name(),
                b.form.name(),
            ))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    v
}

fn split(path: &Path) -> (PathBuf, String) {
    let dir = path.parent().map_or_else(
        || PathBuf::from("."),
        |p| {
            if p.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                p.to_path_buf()
            }
        },
    );
    let name = path
        .file_name()
        .map_or_else(|| "out.json".into(), |n| n.to_string_lossy().into_owned());
    (dir, name)
}

/// Output files written to temporary names beside their targets, renamed together at the end.
#[derive(Default)]
struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
    /// Directories created for the temporary files (removed again on discard).
    created: Vec<PathBuf>,
    errors: Vec<String>,
}

impl Staged {
    fn stage(&mut self, dir: &Path, name: &str, contents: &[u8]) {
        if !dir.exists() {
            let mut missing = Vec::new();
            let mut d = Some(dir);
            while let Some(p) = d.filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
                missing.push(p.to_path_buf());
                d = p.parent();
            }
            if let Err(e) = std::fs::create_dir_all(dir) {
                self.errors.push(format!("{}: {e}", dir.display()));
                return;
            }
            self.created.extend(missing);
        }
        let target = dir.join(name);
        let temp = dir.join(format!(".{name}.tmp{}", std::process::id()));
        match std::fs::write(&temp, contents) {
            Ok(()) => self.files.push((temp, target)),
            Err(e) => self.errors.push(format!("{}: {e}", temp.display())),
        }
    }

    fn error(&mut self, message: String) {
        self.errors.push(message);
    }

    fn discard(&mut self) {
        for (temp, _) in self.files.drain(..) {
            let _ = std::fs::remove_file(temp);
        }
        // Innermost first; only empty directories go.
        for dir in self.created.drain(..) {
            let _ = std::fs::remove_dir(dir);
        }
    }

    fn commit(mut self) -> Result<(), String> {
        if !self.errors.is_empty() {
            self.discard();
            return Err(self.errors.join("\n"));
        }
        for (temp, target) in &self.files {
            std::fs::rename(temp, target).map_err(|e| format!("{}: {e}", target.display()))?;
        }
        self.files.clear();
        Ok(())
    }
}
