//! Writes the generated reference documents: `docs/microword.md` from the microword table.
//!
//! Usage: `cargo run -p isa --bin isa-doc [DOCS_DIR]` (default `docs`).

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs".into()));
    let path = dir.join("microword.md");
    let tmp = dir.join(".microword.md.tmp");
    let text = isa::microword::reference_markdown();
    let result = std::fs::write(&tmp, text).and_then(|()| std::fs::rename(&tmp, &path));
    match result {
        Ok(()) => {
            println!("wrote {}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: cannot write {}: {e}", path.display());
            let _ = std::fs::remove_file(&tmp);
            ExitCode::FAILURE
        }
    }
}
