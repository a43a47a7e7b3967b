//! `interp`: the interpolator product's command line.

use clap::{Parser, Subcommand};
use robot::kinematics::Geometry;
use robot::profile::Profile;
use robot::tables::Tables;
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
        Command::Codegen { root } => {
            for profile in [Profile::paper(), Profile::precision()] {
                let tables = match Tables::build(&Geometry::PAPER, &profile) {
                    Ok(t) => t,
                    Err(e) => {
                        eprintln!("error: profile {}: {e}", profile.name);
                        return ExitCode::FAILURE;
                    }
                };
                let text = match interp::codegen::generate(&profile, &tables) {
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
