//! `ubound`: the static cycle bound of a region of a microprogram.
//!
//! Exit codes: 0 a bound, 1 no bound (an unbounded loop, no path to the end, or another property
//! of the program), 2 bad usage or unreadable input.

use bound::{EndCycle, Error, Exclusion, LoopBound, Query, Returns, analyze, resolve};
use clap::Parser;
use isa::image::{RomImage, SymbolMap};
use std::process::ExitCode;

/// Static worst-case and best-case cycles of a region of a microprogram.
#[derive(Parser, Debug)]
#[command(name = "ubound", version)]
struct Args {
    /// The raw binary ROM image.
    image: std::path::PathBuf,
    /// The symbol map (JSON) the assembler wrote with the image.
    #[arg(long)]
    symbols: std::path::PathBuf,
    /// Where the region starts: a label, `label+N`, or an address.
    #[arg(long)]
    from: String,
    /// Where the region ends (repeatable: the first one reached ends it).
    #[arg(long, required_unless_present = "return_ends")]
    to: Vec<String>,
    /// Count the end word's cycle too (by default the count stops before it).
    #[arg(long)]
    include_end: bool,
    /// A return to the region's caller ends the region (the bound of a subroutine).
    #[arg(long)]
    return_ends: bool,
    /// Leave out a word (`LABEL`) or a transfer (`FROM->TO`); paths through it are not counted.
    #[arg(long, num_args = 1.., value_name = "LABEL|FROM->TO")]
    exclude: Vec<String>,
    /// The possible targets of JMAP (the mapping source is not in the program).
    #[arg(long, value_delimiter = ',', value_name = "LABEL,...")]
    map_targets: Vec<String>,
    /// The possible targets of a passing CJV (the vector jumpers).
    #[arg(long, value_delimiter = ',', value_name = "LABEL,...")]
    vector_targets: Vec<String>,
    /// The word at LABEL goes back at most K times per loop entry (labels ending in `_maxK` say
    /// the same).
    #[arg(long, value_name = "LABEL=K")]
    loop_bound: Vec<String>,
    /// The register/counter's value at the start (unknown by default).
    #[arg(long, value_parser = parse_number)]
    counter: Option<u16>,
    /// The Am2910 stack depth (5; 9 for the Am2910A).
    #[arg(long, default_value_t = 5)]
    stack_depth: usize,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

fn parse_number(text: &str) -> Result<u16, String> {
    let value = match text.strip_prefix("0x") {
        Some(hex) => u16::from_str_radix(hex, 16),
        None => text.parse(),
    };
    value.map_err(|e| e.to_string())
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    kind: &'static str,
    message: String,
}

impl Failure {
    fn usage(message: String) -> Failure {
        Failure {
            code: 2,
            kind: "usage",
            message,
        }
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Failure {
        Failure {
            code: if e.is_usage() { 2 } else { 1 },
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

fn query(args: &Args, symbols: &SymbolMap) -> Result<Query, Failure> {
    let place = |p: &str| resolve(symbols, p).map_err(Failure::from);
    let mut query = Query::new(place(&args.from)?, 0);
    query.to = args.to.iter().map(|p| place(p)).collect::<Result<_, _>>()?;
    query.end_cycle = if args.include_end {
        EndCycle::Included
    } else {
        EndCycle::Excluded
    };
    query.returns = if args.return_ends {
        Returns::End
    } else {
        Returns::Error
    };
    for x in &args.exclude {
        query.exclude.push(match x.split_once("->") {
            Some((from, to)) => Exclusion::Edge {
                from: place(from)?,
                to: place(to)?,
            },
            None => Exclusion::Word(place(x)?),
        });
    }
    query.map_targets = args
        .map_targets
        .iter()
        .map(|p| place(p))
        .collect::<Result<_, _>>()?;
    query.vector_targets = args
        .vector_targets
        .iter()
        .map(|p| place(p))
        .collect::<Result<_, _>>()?;
    query.loop_bounds = LoopBound::from_labels(symbols);
    for b in &args.loop_bound {
        let (at, k) = b
            .rsplit_once('=')
            .ok_or_else(|| Failure::usage(format!("--loop-bound `{b}`: expected LABEL=K")))?;
        let max_taken = k
            .trim()
            .parse()
            .map_err(|_| Failure::usage(format!("--loop-bound `{b}`: `{k}` is not a count")))?;
        let branch = place(at)?;
        query.loop_bounds.retain(|l| l.branch != branch);
        query.loop_bounds.push(LoopBound { branch, max_taken });
    }
    query.counter = args.counter;
    query.stack_depth = args.stack_depth;
    Ok(query)
}

fn run(args: &Args) -> Result<String, Failure> {
    let read = |p: &std::path::Path| {
        std::fs::read(p).map_err(|e| Failure::usage(format!("cannot read {}: {e}", p.display())))
    };
    let symbols: SymbolMap = serde_json::from_slice(&read(&args.symbols)?).map_err(|e| {
        Failure::usage(format!("{}: not a symbol map: {e}", args.symbols.display()))
    })?;
    let mut image = RomImage::from_binary(&read(&args.image)?)
        .map_err(|e| Failure::usage(format!("{}: {e}", args.image.display())))?;
    // The binary format programs every word; the map says which ones the source did.
    if !symbols.programmed.is_empty() {
        image.restrict_to(&symbols.programmed);
    }
    let query = query(args, &symbols)?;
    let bound = analyze(&image, &symbols, &query)?;
    Ok(if args.json {
        bound.to_json()
    } else {
        bound.to_string()
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(out) => {
            println!("{}", out.trim_end());
            ExitCode::SUCCESS
        }
        Err(f) => {
            if args.json {
                let json = serde_json::json!({ "error": { "kind": f.kind, "message": f.message } });
                println!("{json:#}");
            } else {
                eprintln!("ubound: {}", f.message);
            }
            ExitCode::from(f.code)
        }
    }
}
