//! `uemu`: run a microprogram image on the cycle-exact emulator, with traces and cycle reports.

use clap::{Args, Parser, Subcommand, ValueEnum};
use emu::load::{LoadError, load_mailbox_words, load_rom, load_symbols, load_table, parse_word};
use emu::report::Profiler;
use emu::trace::{JsonTrace, TextTrace, TraceFilter, VcdTrace};
use emu::{Machine, Observer, Observers, Options, Program, Recorder, RunLimits, Stop, StopReason};
use isa::machine::MachineConfig;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const EXIT_CODES: &str = "\
Exit codes:
  0  the machine halted normally (fault register zero), or stopped at a breakpoint
  1  a machine fault, the cycle limit (a runaway), or a halt with a non-zero fault register
  2  bad usage, or an input that cannot be read or used";

#[derive(Parser)]
#[command(name = "uemu", version, about = "Cycle-exact emulator of the Am2901/Am2910 interpolator machine", after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a ROM image until it halts, faults, reaches the cycle limit or a breakpoint.
    #[command(after_help = EXIT_CODES)]
    Run(Box<RunArgs>),
    /// Measure emulated cycles per second (tracing off, and with the text trace) and peak memory.
    Bench(BenchArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum TraceFormat {
    /// One line per cycle (the stable text format).
    Text,
    /// JSON lines, the same content.
    Json,
    /// Value change dump for GTKWave.
    Vcd,
}

#[derive(Clone, Copy, ValueEnum)]
enum ReportFormat {
    /// A table and histograms.
    Human,
    /// JSON.
    Json,
}

#[derive(Args)]
struct RunArgs {
    /// The ROM image (raw binary, 12 bytes a word, word 0 first).
    rom: PathBuf,
    /// The symbol map (JSON) for labels and programmed ranges.
    #[arg(long, value_name = "MAP.json")]
    symbols: Option<PathBuf>,
    /// A table PROM image for slot N (1..15): exactly counts-per-turn little-endian i32 words.
    #[arg(long = "table", value_name = "N=FILE")]
    tables: Vec<String>,
    /// Angle counts per turn (the table depth).
    #[arg(long, default_value_t = MachineConfig::default().counts_per_turn)]
    counts_per_turn: u32,
    /// Clock frequency in Hz (5e6 and 5000000 both work), for times.
    #[arg(long, value_name = "F", default_value = "5e6", value_parser = parse_hz)]
    clock_hz: u64,
    /// Stop with exit code 1 when this many cycles ran without a halt.
    #[arg(long, value_name = "N", default_value = "1e9", value_parser = parse_count)]
    max_cycles: u64,
    /// Stop before the word at ADDR (number) or LABEL executes; repeatable.
    #[arg(long = "break", value_name = "ADDR|LABEL")]
    breaks: Vec<String>,
    /// Make Am2910 stack overflow/underflow and empty-mailbox reads faults instead of counting them.
    #[arg(long)]
    strict: bool,
    /// Interpret every block: no native code for hot blocks (the same behaviour, slower).
    #[arg(long)]
    no_jit: bool,
    /// Words for the host mailbox (whitespace separated, # comments), fed as the FIFO frees.
    #[arg(long, value_name = "WORDS.txt")]
    mailbox_file: Option<PathBuf>,
    /// Write a trace to FILE.
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// The trace format.
    #[arg(long, value_enum, default_value = "text")]
    trace_format: TraceFormat,
    /// First cycle traced.
    #[arg(long, value_name = "A", value_parser = parse_count)]
    from_cycle: Option<u64>,
    /// First cycle no longer traced.
    #[arg(long, value_name = "B", value_parser = parse_count)]
    to_cycle: Option<u64>,
    /// Trace only the region of a global label (to the next global label); text and JSON.
    #[arg(long, value_name = "LABEL")]
    trace_label: Option<String>,
    /// Trace only words at addresses START..END (END excluded); text and JSON.
    #[arg(long, value_name = "START..END")]
    trace_addresses: Option<String>,
    /// Write a cycle report (per labelled region) in this format.
    #[arg(long, value_enum)]
    report: Option<ReportFormat>,
    /// Write the report to F instead of standard output.
    #[arg(long, value_name = "F", requires = "report")]
    report_file: Option<PathBuf>,
    /// Am2910 stack depth: 5 (Am2910) or 9 (Am2910A).
    #[arg(long, default_value_t = MachineConfig::default().stack_depth)]
    stack_depth: usize,
    /// Table unit latency in cycles.
    #[arg(long, default_value_t = MachineConfig::default().table_latency)]
    table_latency: u32,
    /// Mailbox FIFO depth in words.
    #[arg(long, default_value_t = MachineConfig::default().mailbox_depth)]
    mailbox_depth: usize,
}

#[derive(Args)]
struct BenchArgs {
    /// Cycles for the untraced run.
    #[arg(long, default_value = "2e9", value_parser = parse_count)]
    cycles: u64,
    /// Cycles for the run with the text trace.
    #[arg(long, default_value = "2e7", value_parser = parse_count)]
    trace_cycles: u64,
    /// Where the text trace goes.
    #[arg(long, default_value = "target/uemu-bench-trace.txt")]
    trace_file: PathBuf,
    /// Interpret every block of the untraced runs (no native code for hot blocks).
    #[arg(long)]
    no_jit: bool,
}

fn parse_count(s: &str) -> Result<u64, String> {
    let clean = s.replace('_', "");
    if let Ok(v) = clean.parse::<u64>() {
        return Ok(v);
    }
    match clean.parse::<f64>() {
        Ok(f) if f >= 0.0 && f.fract() == 0.0 && f <= 1.8e19 => Ok(f as u64),
        _ => Err(format!("`{s}` is not a whole number of cycles")),
    }
}

fn parse_hz(s: &str) -> Result<u64, String> {
    match s.replace('_', "").parse::<f64>() {
        Ok(f) if (1.0..=1e12).contains(&f) => Ok(f.round() as u64),
        _ => Err(format!("`{s}` is not a clock frequency in Hz (1 to 1e12)")),
    }
}

/// An error that ends the run with exit code 2.
struct Usage(String);

impl From<LoadError> for Usage {
    fn from(e: LoadError) -> Self {
        Usage(e.to_string())
    }
}

fn read(path: &Path) -> Result<Vec<u8>, Usage> {
    std::fs::read(path).map_err(|e| Usage(format!("{}: cannot read: {e}", path.display())))
}

/// Whether the machine gives this process more than one CPU (then the text trace's writes go
/// to a thread of their own and overlap the stepping and formatting).
fn second_cpu() -> bool {
    std::thread::available_parallelism().is_ok_and(|n| n.get() > 1)
}

fn create(path: &Path) -> Result<BufWriter<File>, Usage> {
    File::create(path)
        .map(|f| BufWriter::with_capacity(1 << 20, f))
        .map_err(|e| Usage(format!("{}: cannot write: {e}", path.display())))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run(*args),
        Command::Bench(args) => bench(args),
    };
    match result {
        Ok(code) => code,
        Err(Usage(message)) => {
            eprintln!("uemu: error: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(args: RunArgs) -> Result<ExitCode, Usage> {
    let rom_name = args.rom.display().to_string();
    let mut image = load_rom(&read(&args.rom)?, &rom_name)?;
    let symbols = match &args.symbols {
        Some(path) => Some(load_symbols(
            &read(path)?,
            &path.display().to_string(),
            &mut image,
        )?),
        None => None,
    };
    let config = MachineConfig {
        counts_per_turn: args.counts_per_turn,
        clock_hz: args.clock_hz,
        stack_depth: args.stack_depth,
        table_latency: args.table_latency,
        mailbox_depth: args.mailbox_depth,
        ..MachineConfig::default()
    };
    let program = Program::new(image, symbols);
    let mut machine = Machine::new(
        config,
        program,
        Options {
            strict: args.strict,
            jit: !args.no_jit,
            ..Options::default()
        },
    )
    .map_err(|e| Usage(format!("machine configuration: {e}")))?;
    for spec in &args.tables {
        let (slot, file) = spec.split_once('=').ok_or_else(|| {
            Usage(format!(
                "--table {spec}: expected N=FILE, e.g. --table 1=sin.bin"
            ))
        })?;
        let slot: usize = slot.trim().parse().map_err(|_| {
            Usage(format!(
                "--table {spec}: `{slot}` is not a table number (1..15)"
            ))
        })?;
        if !(1..=isa::machine::TABLE_SLOTS).contains(&slot) {
            return Err(LoadError::TableSlot { slot }.into());
        }
        let path = Path::new(file);
        let words = load_table(&read(path)?, file, args.counts_per_turn)?;
        machine
            .set_table(slot, words)
            .map_err(|e| Usage(format!("--table {spec}: {e}")))?;
    }
    let mut breakpoints = Vec::new();
    for b in &args.breaks {
        let address = match parse_word(b) {
            Some(a) if a < 4096 => a as u16,
            Some(a) => {
                return Err(Usage(format!(
                    "--break {b}: address {a:#x} is outside the 4096-word microstore"
                )));
            }
            None => machine.program().address_of(b).ok_or_else(|| {
                Usage(if machine.program().symbols().is_none() {
                    format!(
                        "--break {b}: not an address, and no --symbols map to look the label up in"
                    )
                } else {
                    format!("--break {b}: no such label in the symbol map")
                })
            })?,
        };
        breakpoints.push(address);
    }
    machine.set_breakpoints(&breakpoints);

    let mut host = Recorder::with_cap(1000);
    if let Some(path) = &args.mailbox_file {
        let text = String::from_utf8(read(path)?)
            .map_err(|_| Usage(format!("{}: not a text file", path.display())))?;
        host.queue(load_mailbox_words(&text, &path.display().to_string())?);
    }

    let mut filter = TraceFilter {
        from_cycle: args.from_cycle.unwrap_or(0),
        to_cycle: args.to_cycle.unwrap_or(u64::MAX),
        addresses: None,
    };
    if filter.to_cycle < filter.from_cycle {
        return Err(Usage(format!(
            "--to-cycle {} is before --from-cycle {}",
            filter.to_cycle, filter.from_cycle
        )));
    }
    if let Some(label) = &args.trace_label {
        let region = machine.program().region_of(label).ok_or_else(|| {
            Usage(format!(
                "--trace-label {label}: no such global label (give --symbols)"
            ))
        })?;
        filter.addresses = Some(region);
    }
    if let Some(range) = &args.trace_addresses {
        let parsed = range
            .split_once("..")
            .and_then(|(s, e)| Some((parse_word(s)?, parse_word(e)?)))
            .filter(|&(s, e)| s <= e && e <= 4096);
        let (s, e) = parsed.ok_or_else(|| {
            Usage(format!(
                "--trace-addresses {range}: expected START..END within 0..4096, e.g. 0x10..0x20"
            ))
        })?;
        filter.addresses = Some((s as u16, e as u16));
    }
    let window_given = args.from_cycle.is_some()
        || args.to_cycle.is_some()
        || args.trace_label.is_some()
        || args.trace_addresses.is_some();
    if window_given && args.trace.is_none() {
        return Err(Usage("trace filters need --trace FILE".to_string()));
    }

    let mut trace: Option<Box<dyn Observer>> = match &args.trace {
        None => None,
        Some(path) => {
            let out = create(path)?;
            Some(match args.trace_format {
                // The text trace writes whole buffers of its own: the file itself, no BufWriter;
                // from a writer thread when there is a second CPU to run it on.
                TraceFormat::Text => {
                    let file = out.into_parts().0;
                    if second_cpu() {
                        Box::new(TextTrace::in_background(file, filter))
                    } else {
                        Box::new(TextTrace::new(file, filter))
                    }
                }
                TraceFormat::Json => Box::new(JsonTrace::new(out, filter)),
                TraceFormat::Vcd => Box::new(VcdTrace::new(
                    out,
                    filter,
                    machine.config().clock_hz,
                    machine.config().datapath_bits,
                )),
            })
        }
    };
    let mut profiler = args.report.map(|_| Profiler::new(&machine));
    let mut observers = Observers::new();
    // A trace alone is the run's observer itself (no list to go through every cycle).
    let sole: &mut dyn Observer = match (trace.as_mut(), profiler.as_mut()) {
        (Some(t), None) => t.as_mut(),
        (t, p) => {
            if let Some(t) = t {
                observers.push(t.as_mut());
            }
            if let Some(p) = p {
                observers.push(p);
            }
            &mut observers
        }
    };
    let stop = machine.run(&mut host, sole, RunLimits::until(args.max_cycles));
    if let Err(e) = sole.finish(&machine) {
        let path = args.trace.as_deref().unwrap_or(Path::new("trace"));
        return Err(Usage(format!(
            "{}: cannot write the trace: {e}",
            path.display()
        )));
    }
    drop(observers);

    summarize(&machine, &stop, &host);
    if let (Some(format), Some(p)) = (args.report, &profiler) {
        let report = p.report(Some(&stop));
        let text = match format {
            ReportFormat::Human => report.to_human(),
            ReportFormat::Json => report.to_json() + "\n",
        };
        match &args.report_file {
            Some(path) => std::fs::write(path, text)
                .map_err(|e| Usage(format!("{}: cannot write the report: {e}", path.display())))?,
            None => print!("{text}"),
        }
    }
    let ok = match stop.reason {
        StopReason::Halted => machine.fault_register() == 0,
        StopReason::Breakpoint => true,
        StopReason::CycleLimit | StopReason::Paused | StopReason::Fault { .. } => false,
    };
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The end-of-run summary, on standard error (standard output carries the report).
fn summarize(m: &Machine, stop: &Stop, host: &Recorder) {
    let p = m.program();
    let mut e = std::io::stderr().lock();
    let hz = m.config().clock_hz;
    let _ = writeln!(
        e,
        "uemu: {stop}; {:.3} us at {hz} Hz; pipeline at {:#05x} {}",
        m.seconds() * 1e6,
        stop.address,
        p.place(stop.address)
    );
    if m.fault_register() != 0 {
        let _ = writeln!(
            e,
            "uemu: fault register {:#010x} (motion held)",
            m.fault_register()
        );
    }
    let _ = write!(e, "uemu: out port: {} writes", host.output_count);
    if host.output_count > 0 {
        let _ = write!(e, ", last {:#010x}", m.out_port());
    }
    let _ = writeln!(e);
    for (cycle, value) in host.outputs.iter().take(16) {
        let _ = writeln!(e, "uemu:   cycle {cycle}: out {value:#010x}");
    }
    if host.outputs.len() > 16 {
        let _ = writeln!(e, "uemu:   ... {} more", host.output_count - 16);
    }
    let _ = writeln!(
        e,
        "uemu: {} strobes; net steps {:?}; angles {:?}",
        host.strobe_count,
        host.net_steps(),
        m.angles()
    );
    let ev = m.events();
    if ev != emu::EventCounts::default() {
        let _ = writeln!(
            e,
            "uemu: events: {} pushes on a full stack, {} pops from the empty stack, {} reads of the empty stack, {} reads of the empty mailbox",
            ev.push_on_full, ev.pop_on_empty, ev.empty_stack_read, ev.mailbox_empty_read
        );
    }
}

fn bench(args: BenchArgs) -> Result<ExitCode, Usage> {
    println!(
        "uemu bench: workload = emu::bench::workload (7-word inner loop: ALU, table lookup, branches)"
    );
    if let Some(parent) = args
        .trace_file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
    {
        let _ = std::fs::create_dir_all(parent);
    }
    let options = Options {
        jit: !args.no_jit,
        ..Options::default()
    };
    let report =
        emu::bench::run_report_with(args.cycles, args.trace_cycles, &args.trace_file, options)
            .map_err(|e| Usage(format!("{}: {e}", args.trace_file.display())))?;
    println!("{report}");
    let _ = emu::bench::remove_regular_file(&args.trace_file);
    Ok(ExitCode::SUCCESS)
}
