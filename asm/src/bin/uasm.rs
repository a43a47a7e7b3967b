//! `uasm`: the command line of the microassembler. The only part of the crate that prints or
//! touches the disk.

use asm::output::{self, ihex, prom, readmem};
use asm::{Assembly, FileSystem, Options};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::ffi::OsString;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const AFTER_HELP: &str = "\
Examples:
  uasm assemble microcode/main.uasm -o build/main.bin --listing build/main.lst --symbols build/main.json
  uasm assemble microcode/main.uasm -o build/main --format all --invert-active-low
  uasm disassemble build/main.bin --symbols build/main.json -o main.dis.uasm
  uasm fields

A source holds one microinstruction per line, as field=VALUE items (see `uasm fields`):
  loop:  src=AB alu=ADD dst=RAMF a=1 b=2 sl=LOAD
         seq=CJP cc=Z pol=FALSE ba=loop

Exit status:
  0  success (warnings may have been printed)
  1  errors in the input: diagnostics on stderr, no output file written
  2  bad usage: an unknown option or a bad option value
  3  an output file could not be written: none is left half-written

Docs: docs/uasm.md";

/// The microassembler of the Am2901/Am2910 interpolator.
#[derive(Parser, Debug)]
#[command(name = "uasm", version, about, after_help = AFTER_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Colour diagnostics: auto (when stderr is a terminal and NO_COLOR is unset), always, never.
    #[arg(long, value_enum, default_value_t = Color::Auto, global = true)]
    color: Color,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Assemble a source file into a microprogram image.
    #[command(after_help = AFTER_HELP)]
    Assemble(AssembleArgs),
    /// Turn an image back into source that assembles to the same image.
    Disassemble(DisassembleArgs),
    /// Print the microword table: bits, name, default, values, meaning.
    Fields,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Format {
    /// Raw binary: 12 bytes a word, least significant first (isa::image).
    Bin,
    /// Intel HEX, one record a word, address = word address, bytes most significant first.
    Hex,
    /// Intel HEX, byte address = word * 12 + byte, bytes as in the raw binary.
    HexBytes,
    /// Verilog $readmemh: 24 hex digits a line, @addr before each range.
    Readmemh,
    /// Verilog $readmemb: 96 binary digits a line, @addr before each range.
    Readmemb,
    /// One image per PROM (OUT is a name stem) and a manifest OUT.proms.txt.
    Proms,
    /// Every format above, each to OUT.EXT (OUT is a name stem).
    All,
}

#[derive(Args, Debug)]
struct AssembleArgs {
    /// The main source file.
    file: PathBuf,
    /// Output file (a name stem for --format proms and all). Without it, the source is only
    /// checked (and --listing/--symbols written).
    #[arg(short, long, value_name = "OUT")]
    output: Option<PathBuf>,
    /// Output format.
    #[arg(short, long, value_enum, default_value_t = Format::Bin)]
    format: Format,
    /// Also write a listing.
    #[arg(long, value_name = "FILE")]
    listing: Option<PathBuf>,
    /// Also write the symbol map (JSON).
    #[arg(long, value_name = "FILE")]
    symbols: Option<PathBuf>,
    /// Also write each `.table` section to STEM.tableNN.bin (with --format all: OUT.tableNN.bin).
    #[arg(long, value_name = "STEM")]
    tables: Option<PathBuf>,
    /// PROM data width in bits.
    #[arg(long, value_name = "8|4", default_value = "8", value_parser = parse_width)]
    prom_width: prom::ChipWidth,
    /// Which word slice each chip holds: lsb-first, msb-first, or a comma list of slice
    /// numbers for chips 0, 1, ...
    #[arg(long, value_name = "ORDER", default_value = "lsb-first", value_parser = parse_order)]
    prom_order: prom::ChipOrder,
    /// Words per PROM (a bank); longer programs are split over banks.
    #[arg(long, value_name = "WORDS", default_value_t = isa::microword::MICROSTORE_WORDS)]
    prom_depth: usize,
    /// Unprogrammed PROM addresses: `word` (the all-defaults word) or a raw chip value such
    /// as 0xFF.
    #[arg(long, value_name = "FILL", default_value = "word", value_parser = parse_fill)]
    prom_fill: prom::PromFill,
    /// PROM image file format.
    #[arg(long, value_enum, value_name = "FORMAT", default_value_t = PromFileFormat::Bin)]
    prom_file_format: PromFileFormat,
    /// Invert the bits of active-low fields in the PROM images.
    #[arg(long)]
    invert_active_low: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PromFileFormat {
    /// One byte per address.
    Bin,
    /// Intel HEX.
    Hex,
}

#[derive(Args, Debug)]
struct DisassembleArgs {
    /// A raw binary image.
    image: PathBuf,
    /// Its symbol map (labels, constants, programmed ranges).
    #[arg(long, value_name = "FILE")]
    symbols: Option<PathBuf>,
    /// Write the source here instead of to standard output.
    #[arg(short, long, value_name = "OUT")]
    output: Option<PathBuf>,
}

fn parse_width(s: &str) -> Result<prom::ChipWidth, String> {
    match s {
        "8" => Ok(prom::ChipWidth::Byte),
        "4" => Ok(prom::ChipWidth::Nibble),
        _ => Err("expected 8 or 4".into()),
    }
}

fn parse_order(s: &str) -> Result<prom::ChipOrder, String> {
    match s {
        "lsb-first" => Ok(prom::ChipOrder::LsbFirst),
        "msb-first" => Ok(prom::ChipOrder::MsbFirst),
        list => list
            .split(',')
            .map(|n| {
                n.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("`{n}` is not a slice number"))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(prom::ChipOrder::Custom)
            .map_err(|e| format!("{e}; expected lsb-first, msb-first or a list like 11,10,...,0")),
    }
}

fn parse_fill(s: &str) -> Result<prom::PromFill, String> {
    if s == "word" {
        return Ok(prom::PromFill::Word);
    }
    let v = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(h) => u8::from_str_radix(h, 16),
        None => s.parse::<u8>(),
    };
    v.map(prom::PromFill::Raw)
        .map_err(|_| "expected `word` or a byte value such as 0xFF".into())
}

/// Exit status: errors in the input.
const EXIT_INPUT: u8 = 1;
/// Exit status: bad usage (clap exits with 2 by itself).
const EXIT_USAGE: u8 = 2;
/// Exit status: an output could not be written.
const EXIT_OUTPUT: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none(),
    };
    match cli.command {
        Command::Assemble(args) => assemble(&args, color),
        Command::Disassemble(args) => disassemble(&args),
        Command::Fields => {
            print!("{}", output::field_table());
            ExitCode::SUCCESS
        }
    }
}

/// `OUT` with `.suffix` appended (not replacing an extension).
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(suffix);
    PathBuf::from(s)
}

fn assemble(args: &AssembleArgs, color: bool) -> ExitCode {
    let prom_options = prom::PromOptions {
        width: args.prom_width,
        order: args.prom_order.clone(),
        invert_active_low: args.invert_active_low,
        fill: args.prom_fill,
        depth: args.prom_depth,
        format: match args.prom_file_format {
            PromFileFormat::Bin => prom::PromFileFormat::Binary,
            PromFileFormat::Hex => prom::PromFileFormat::IntelHex,
        },
        name_stem: String::new(),
    };
    if matches!(args.format, Format::Proms | Format::All) {
        if let Err(e) = prom::split(&isa::image::RomImage::new(), &prom_options) {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_USAGE);
        }
    }
    let asm = match asm::assemble(&FileSystem, &args.file, &Options::default()) {
        Ok(a) => a,
        Err(e) => {
            eprint!("{}", e.render(color));
            let w = e.diagnostics.warning_count();
            let warn = if w > 0 {
                format!(", {w} warning{}", if w == 1 { "" } else { "s" })
            } else {
                String::new()
            };
            eprintln!(
                "error: could not assemble `{}`: {e}{warn}; no output written",
                args.file.display()
            );
            return ExitCode::from(EXIT_INPUT);
        }
    };
    if !asm.warnings.is_empty() {
        eprint!("{}", asm.warnings.render(&asm.sources, color));
    }
    let outputs = match plan_outputs(args, &asm, &prom_options) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    match write_atomically(&outputs) {
        Ok(()) => ExitCode::SUCCESS,
        Err((path, e)) => {
            eprintln!(
                "error: cannot write `{}`: {e}; no output written",
                path.display()
            );
            ExitCode::from(EXIT_OUTPUT)
        }
    }
}

/// Every output file of the run, with its contents.
fn plan_outputs(
    args: &AssembleArgs,
    asm: &Assembly,
    prom_options: &prom::PromOptions,
) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    let image = &asm.image;
    let mut out: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let proms = |stem: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>| -> Result<(), String> {
        let name_stem = stem
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let options = prom::PromOptions {
            name_stem,
            ..prom_options.clone()
        };
        let set = prom::split(image, &options).map_err(|e| e.to_string())?;
        for f in set.files {
            out.push((stem.with_file_name(&f.name), f.contents));
        }
        out.push((with_suffix(stem, "proms.txt"), set.manifest.into_bytes()));
        Ok(())
    };
    if let Some(o) = &args.output {
        match args.format {
            Format::Bin => out.push((o.clone(), output::binary(image))),
            Format::Hex => out.push((o.clone(), ihex::words(image).into_bytes())),
            Format::HexBytes => out.push((
                o.clone(),
                ihex::bytes(image, &ihex::HexOptions::default()).into_bytes(),
            )),
            Format::Readmemh => out.push((o.clone(), readmem::hex(image).into_bytes())),
            Format::Readmemb => out.push((o.clone(), readmem::bin(image).into_bytes())),
            Format::Proms => proms(o, &mut out)?,
            Format::All => {
                out.push((with_suffix(o, "bin"), output::binary(image)));
                out.push((with_suffix(o, "hex"), ihex::words(image).into_bytes()));
                out.push((
                    with_suffix(o, "bytes.hex"),
                    ihex::bytes(image, &ihex::HexOptions::default()).into_bytes(),
                ));
                out.push((with_suffix(o, "memh"), readmem::hex(image).into_bytes()));
                out.push((with_suffix(o, "memb"), readmem::bin(image).into_bytes()));
                proms(o, &mut out)?;
                for t in &asm.tables {
                    out.push((
                        with_suffix(o, &format!("table{:02}.bin", t.number)),
                        output::table_binary(t),
                    ));
                }
            }
        }
    }
    if let Some(stem) = &args.tables {
        for t in &asm.tables {
            out.push((
                with_suffix(stem, &format!("table{:02}.bin", t.number)),
                output::table_binary(t),
            ));
        }
    }
    if let Some(l) = &args.listing {
        out.push((l.clone(), output::listing::listing(asm).into_bytes()));
    }
    if let Some(s) = &args.symbols {
        out.push((
            s.clone(),
            output::symbol_map_json(&asm.symbols).into_bytes(),
        ));
    }
    let mut seen = std::collections::HashSet::new();
    for (p, _) in &out {
        if !seen.insert(p.clone()) {
            return Err(format!(
                "`{}` would be written twice; give the outputs different names",
                p.display()
            ));
        }
    }
    Ok(out)
}

/// A temporary name beside `path`, in the same directory (so the rename stays on one file
/// system).
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.uasm-tmp-{}", std::process::id()))
}

/// Writes every file to a temporary beside it, then renames them all; on any failure removes
/// the temporaries, so no output is written or left half-written.
fn write_atomically(outputs: &[(PathBuf, Vec<u8>)]) -> Result<(), (PathBuf, std::io::Error)> {
    let mut temps: Vec<PathBuf> = Vec::with_capacity(outputs.len());
    let cleanup = |temps: &[PathBuf]| {
        for t in temps {
            let _ = std::fs::remove_file(t);
        }
    };
    for (path, data) in outputs {
        let tmp = temp_path(path);
        let written = std::fs::File::create(&tmp).and_then(|mut f| {
            f.write_all(data)?;
            f.sync_all()
        });
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            cleanup(&temps);
            return Err((path.clone(), e));
        }
        temps.push(tmp);
    }
    for (i, (path, _)) in outputs.iter().enumerate() {
        if let Err(e) = std::fs::rename(&temps[i], path) {
            cleanup(&temps[i..]);
            return Err((path.clone(), e));
        }
    }
    Ok(())
}

fn disassemble(args: &DisassembleArgs) -> ExitCode {
    let bytes = match std::fs::read(&args.image) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: cannot read `{}`: {e}", args.image.display());
            return ExitCode::from(EXIT_INPUT);
        }
    };
    let mut image = match isa::image::RomImage::from_binary(&bytes) {
        Ok(i) => i,
        Err(e) => {
            eprintln!(
                "error: `{}` is not a microprogram image: {e}",
                args.image.display()
            );
            return ExitCode::from(EXIT_INPUT);
        }
    };
    let map = match &args.symbols {
        None => None,
        Some(p) => {
            let parsed = std::fs::read_to_string(p)
                .map_err(|e| e.to_string())
                .and_then(|t| {
                    serde_json::from_str::<isa::image::SymbolMap>(&t).map_err(|e| e.to_string())
                });
            match parsed {
                Ok(m) => Some(m),
                Err(e) => {
                    eprintln!("error: cannot read the symbol map `{}`: {e}", p.display());
                    return ExitCode::from(EXIT_INPUT);
                }
            }
        }
    };
    if let Some(m) = &map {
        image.restrict_to(&m.programmed);
    }
    let text = match asm::disasm::disassemble(&image, map.as_ref()) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INPUT);
        }
    };
    match &args.output {
        None => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Some(o) => match write_atomically(&[(o.clone(), text.into_bytes())]) {
            Ok(()) => ExitCode::SUCCESS,
            Err((path, e)) => {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                ExitCode::from(EXIT_OUTPUT)
            }
        },
    }
}
