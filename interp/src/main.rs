//! `interp`: the interpolator product's command line.

use clap::{Parser, Subcommand};
use robot::kinematics::Geometry;
use robot::profile::Profile;
use robot::track::Interpolator;
use std::path::Path;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "interp",
    about = "The robot interpolator on the emulated bit-slice machine"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The design-space report: each option combination's path accuracy (golden model, random
    /// set and default suite) beside its microprogram's static cycles per iteration.
    Design {
        /// Workspace root (where microcode/ is).
        #[arg(long, default_value = ".")]
        root: String,
        /// Random reachable jobs in the set (robot::random).
        #[arg(long, default_value = "20")]
        random: usize,
        /// Seed of the random set.
        #[arg(long, default_value = "1985")]
        seed: u64,
        /// Feeds of the random set, mm/s.
        #[arg(long, value_delimiter = ',', default_value = "500,1000")]
        feeds: Vec<f64>,
        /// Write design.md (the table), design.json and design.svg (the chart) into DIR.
        #[arg(short = 'o', long, value_name = "DIR")]
        out: Option<String>,
    },
    /// Run the default suite (or job files) on the emulated machine for each profile and report.
    Suite {
        /// Workspace root (where microcode/ is).
        #[arg(long, default_value = ".")]
        root: String,
        /// Profiles to run.
        #[arg(long, value_delimiter = ',', default_value = "paper,precision")]
        profile: Vec<String>,
        /// Only jobs whose name contains this.
        #[arg(long)]
        only: Option<String>,
        /// Also write the report as JSON to this file.
        #[arg(long)]
        json: Option<String>,
        /// Fixed-seed random reachable jobs (robot::random) added to the default suite.
        #[arg(long, default_value_t = interp::suite::RANDOM_JOBS)]
        random: usize,
        /// Seed of the random jobs.
        #[arg(long, default_value_t = interp::suite::RANDOM_SEED)]
        seed: u64,
        /// Job files (TOML, docs/jobs.md) to run instead of the default suite and random jobs.
        #[arg(long = "job", value_name = "FILE.toml")]
        jobs: Vec<String>,
        /// Write each run's joint trajectory and tool points (the model's, which the machine's
        /// step stream equals) as CSV into DIR.
        #[arg(long, value_name = "DIR")]
        csv: Option<String>,
        /// Write each run's path error along the path as SVG into DIR.
        #[arg(long, value_name = "DIR")]
        svg: Option<String>,
        /// Interpret every word (the emulator's block compiler off; the same cycles, slower).
        #[arg(long)]
        no_jit: bool,
        /// Whole entries of a block before the emulator compiles it to native code.
        #[arg(long, value_name = "N", default_value_t = emu::DEFAULT_JIT_THRESHOLD)]
        jit_threshold: u32,
        /// Threads the jobs run on (default: one a core; never more than there are jobs). One
        /// thread gives the emulator's rate without the suite's other jobs beside it (where the
        /// host's cores are shared, they slow it).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
        threads: Option<u32>,
    },
    /// Write the table PROM images of a profile: one file per slot, `<slot>.bin`, each
    /// counts-per-turn little-endian i32 words (what `uemu run --table N=FILE` loads).
    Tables {
        /// Profile.
        #[arg(long, default_value = "paper")]
        profile: String,
        /// Output directory.
        #[arg(short, long)]
        output: String,
    },
    /// Write the mailbox words of a suite job (or a job file) for `uemu run --mailbox-file`.
    Words {
        /// Profile.
        #[arg(long, default_value = "paper")]
        profile: String,
        /// A default-suite job name, or a job file (.toml).
        #[arg(long)]
        job: String,
        /// Workspace root (where microcode/ is: the entry points come from its symbols).
        #[arg(long, default_value = ".")]
        root: String,
        /// Output file.
        #[arg(short, long)]
        output: String,
    },
    /// Regenerate the tracking iteration's microcode (microcode/generated/) from the golden model.
    Codegen {
        /// Workspace root.
        #[arg(long, default_value = ".")]
        root: String,
    },
}

fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// The model's CSV and SVG outputs of every job a profile ran on the machine (its step stream
/// equals the machine's, so the trajectory is the machine's): `<job>.<profile>.csv` / `.svg`.
fn write_model_outputs(
    reports: &[interp::suite::ProfileReport],
    jobs: &[robot::job::Job],
    csv: Option<&str>,
    svg: Option<&str>,
) -> Result<(), String> {
    for dir in [csv, svg].into_iter().flatten() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {dir}: {e}"))?;
    }
    for report in reports {
        let Some(profile) = Profile::builtin(&report.profile) else {
            continue;
        };
        let model = Interpolator::new(Geometry::PAPER, &profile).map_err(|e| e.to_string())?;
        for result in &report.jobs {
            let Some(job) = jobs.iter().find(|j| j.name == result.job) else {
                continue;
            };
            let run = model
                .run(job, robot::track::Form::Fixed)
                .map_err(|e| e.to_string())?;
            let m = robot::measure::measure(&run, job, &Geometry::PAPER, &Default::default());
            let stem = format!("{}.{}", job.name, profile.name);
            if let Some(dir) = csv {
                let path = Path::new(dir).join(format!("{stem}.csv"));
                write_atomic(&path, &robot::measure::samples_csv(&m.samples))
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
            if let Some(dir) = svg {
                let title = format!("{} ({}): path error", job.name, profile.name);
                let text = robot::measure::path_error_svg(&title, &m.samples)
                    .map_err(|e| e.to_string())?;
                let path = Path::new(dir).join(format!("{stem}.svg"));
                write_atomic(&path, &text)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
        }
    }
    Ok(())
}

fn load_model(profile: &str) -> Result<Interpolator, ExitCode> {
    let Some(p) = Profile::builtin(profile) else {
        eprintln!("error: unknown profile `{profile}` (paper, precision)");
        return Err(ExitCode::from(2));
    };
    Interpolator::new(Geometry::PAPER, &p).map_err(|e| {
        eprintln!("error: profile {profile}: {e}");
        ExitCode::FAILURE
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Tables { profile, output } => {
            let model = match load_model(&profile) {
                Ok(m) => m,
                Err(code) => return code,
            };
            let dir = Path::new(&output);
            if let Err(e) = std::fs::create_dir_all(dir) {
                eprintln!("error: cannot create {output}: {e}");
                return ExitCode::FAILURE;
            }
            for t in model.tables.iter() {
                let bytes: Vec<u8> = t.words.iter().flat_map(|w| w.to_le_bytes()).collect();
                let path = dir.join(format!("{}.bin", t.slot));
                if let Err(e) = write_atomic_bytes(&path, &bytes) {
                    eprintln!("error: cannot write {}: {e}", path.display());
                    return ExitCode::FAILURE;
                }
                println!(
                    "{}: table {} ({}), {} words",
                    path.display(),
                    t.slot,
                    t.name,
                    t.words.len()
                );
            }
            ExitCode::SUCCESS
        }
        Command::Words {
            profile,
            job,
            root,
            output,
        } => {
            let model = match load_model(&profile) {
                Ok(m) => m,
                Err(code) => return code,
            };
            let job = if job.ends_with(".toml") {
                let text = match std::fs::read_to_string(&job) {
                    Ok(t) => t,
                    Err(e) => {
                        eprintln!("error: cannot read {job}: {e}");
                        return ExitCode::from(2);
                    }
                };
                match robot::job::Job::from_toml(&text, &job) {
                    Ok(j) => j,
                    Err(e) => {
                        eprintln!("{e}");
                        return ExitCode::FAILURE;
                    }
                }
            } else {
                match robot::job::default_suite()
                    .into_iter()
                    .find(|j| j.name == job)
                {
                    Some(j) => j,
                    None => {
                        eprintln!("error: no suite job `{job}`");
                        return ExitCode::from(2);
                    }
                }
            };
            let result =
                interp::harness::Microprogram::assemble(Path::new(&root), &model.profile.name)
                    .and_then(|p| interp::harness::job_words(&job, &model, &p));
            match result {
                Ok(words) => {
                    let mut text = format!(
                        "# mailbox words of job {} for profile {}\n",
                        job.name, model.profile.name
                    );
                    for w in words {
                        text.push_str(&format!("0x{w:08X}\n"));
                    }
                    if let Err(e) = write_atomic(Path::new(&output), &text) {
                        eprintln!("error: cannot write {output}: {e}");
                        return ExitCode::FAILURE;
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Suite {
            root,
            profile,
            only,
            json,
            random,
            seed,
            jobs: files,
            csv,
            svg,
            no_jit,
            jit_threshold,
            threads,
        } => {
            let options = emu::Options {
                jit: !no_jit,
                jit_threshold,
                ..emu::Options::strict()
            };
            let mut jobs = Vec::new();
            for file in &files {
                let text = match std::fs::read_to_string(file) {
                    Ok(t) => t,
                    Err(e) => {
                        eprintln!("error: cannot read {file}: {e}");
                        return ExitCode::from(2);
                    }
                };
                match robot::job::Job::from_toml(&text, file) {
                    Ok(j) => jobs.push(j),
                    Err(e) => {
                        eprintln!("{e}");
                        return ExitCode::FAILURE;
                    }
                }
            }
            if files.is_empty() {
                jobs = interp::suite::main_jobs(random, seed);
            }
            if let Some(o) = &only {
                jobs.retain(|j| j.name.contains(o.as_str()));
            }
            let threads = threads.map_or_else(interp::suite::job_threads, |n| n as usize);
            println!("{}", interp::suite::header());
            let mut reports = Vec::new();
            for name in profile {
                let Some(p) = Profile::builtin(&name) else {
                    eprintln!("error: unknown profile `{name}` (paper, precision)");
                    return ExitCode::from(2);
                };
                let model = match Interpolator::new(Geometry::PAPER, &p) {
                    Ok(m) => m,
                    Err(e) => {
                        eprintln!("error: profile {name}: {e}");
                        return ExitCode::FAILURE;
                    }
                };
                match interp::suite::run_suite(Path::new(&root), &model, &jobs, threads, options) {
                    Ok(report) => {
                        for r in &report.jobs {
                            println!("{}", interp::suite::row(r));
                            if let Some(m) = &r.mismatch {
                                println!("    mismatch: {m}");
                            }
                        }
                        println!("{}", interp::suite::summary(&report));
                        reports.push(report);
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            }
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&reports).unwrap_or_default();
                if let Err(e) = write_atomic(Path::new(&path), &text) {
                    eprintln!("error: cannot write {path}: {e}");
                    return ExitCode::FAILURE;
                }
            }
            if csv.is_some() || svg.is_some() {
                if let Err(e) = write_model_outputs(&reports, &jobs, csv.as_deref(), svg.as_deref())
                {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
            let bad = reports
                .iter()
                .flat_map(|r| &r.jobs)
                .any(|j| j.mismatch.is_some() || !j.completed);
            if bad {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            }
        }
        Command::Design {
            root,
            random,
            seed,
            feeds,
            out,
        } => {
            let scratch =
                std::env::temp_dir().join(format!("interp-design-{}", std::process::id()));
            let rows = interp::design::evaluate(Path::new(&root), &scratch, random, seed, &feeds);
            let _ = std::fs::remove_dir_all(&scratch);
            let rows = match rows {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let table = interp::design::table(&rows);
            print!("{table}");
            if let Some(dir) = out {
                let dir = Path::new(&dir);
                let svg = match interp::design::chart(&rows) {
                    Ok(s) => s,
                    Err(e) => {
                        eprintln!("error: chart: {e}");
                        return ExitCode::FAILURE;
                    }
                };
                let json = serde_json::to_string_pretty(&rows).expect("rows serialize");
                if let Err(e) = std::fs::create_dir_all(dir) {
                    eprintln!("error: cannot create {}: {e}", dir.display());
                    return ExitCode::FAILURE;
                }
                for (name, text) in [
                    ("design.md", &table),
                    ("design.json", &json),
                    ("design.svg", &svg),
                ] {
                    if let Err(e) = write_atomic(&dir.join(name), text) {
                        eprintln!("error: cannot write {}: {e}", dir.join(name).display());
                        return ExitCode::FAILURE;
                    }
                }
                println!(
                    "wrote design.md, design.json, design.svg into {}",
                    dir.display()
                );
            }
            ExitCode::SUCCESS
        }
        Command::Codegen { root } => {
            for profile in [Profile::paper(), Profile::precision()] {
                let model = match Interpolator::new(Geometry::PAPER, &profile) {
                    Ok(m) => m,
                    Err(e) => {
                        eprintln!("error: profile {}: {e}", profile.name);
                        return ExitCode::FAILURE;
                    }
                };
                let files = match interp::codegen::generate(&model) {
                    Ok(t) => t,
                    Err(e) => {
                        eprintln!("error: profile {}: {e}", profile.name);
                        return ExitCode::FAILURE;
                    }
                };
                for (relative, text) in files {
                    let path = Path::new(&root).join(relative);
                    if let Some(dir) = path.parent() {
                        let _ = std::fs::create_dir_all(dir);
                    }
                    if let Err(e) = write_atomic(&path, &text) {
                        eprintln!("error: cannot write {}: {e}", path.display());
                        return ExitCode::FAILURE;
                    }
                    println!("wrote {}", path.display());
                }
            }
            ExitCode::SUCCESS
        }
    }
}
