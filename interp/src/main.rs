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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Suite {
            root,
            profile,
            only,
            json,
        } => {
            let mut jobs = robot::job::default_suite();
            if let Some(o) = &only {
                jobs.retain(|j| j.name.contains(o.as_str()));
            }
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
                match interp::suite::run_suite(Path::new(&root), &model, &jobs) {
                    Ok(report) => {
                        for r in &report.jobs {
                            println!("{}", interp::suite::row(r));
                            if let Some(m) = &r.mismatch {
                                println!("    mismatch: {m}");
                            }
                        }
                        for s in &report.skipped {
                            println!("    not run on the machine: {s}");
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
        Command::Codegen { root } => {
            for profile in [Profile::paper(), Profile::precision()] {
                let model = match Interpolator::new(Geometry::PAPER, &profile) {
                    Ok(m) => m,
                    Err(e) => {
                        eprintln!("error: profile {}: {e}", profile.name);
                        return ExitCode::FAILURE;
                    }
                };
                let text = match interp::codegen::generate(&model) {
                    Ok(t) => t,
                    Err(e) => {
                        eprintln!("error: profile {}: {e}", profile.name);
                        return ExitCode::FAILURE;
                    }
                };
                let path = Path::new(&root).join(interp::codegen::generated_path(&profile));
                if let Some(dir) = path.parent() {
                    let _ = std::fs::create_dir_all(dir);
                }
                if let Err(e) = write_atomic(&path, &text) {
                    eprintln!("error: cannot write {}: {e}", path.display());
                    return ExitCode::FAILURE;
                }
                println!("wrote {}", path.display());
            }
            ExitCode::SUCCESS
        }
    }
}
