//! The throughput benchmark shared by `cargo bench -p emu` and `uemu bench`: a long-running
//! microprogram of ALU work, table lookups and branches, run with tracing off and with the text
//! trace, timed on one core.

use crate::builder::ImageBuilder;
use crate::machine::{Machine, Options};
use crate::observe::Observer;
use crate::program::Program;
use crate::run::RunLimits;
use crate::trace::{JsonTrace, TextTrace, TraceFilter, VcdTrace};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::machine::MachineConfig;
use isa::microword::{
    AngleSel, CarryIn, Condition, CounterLoad, DSource, Decoded, Linkage, Quarter, StatusLoad,
};
use std::io::Write;
use std::time::{Duration, Instant};

/// Counts per turn of the benchmark machine (small tables keep the setup quick).
pub const BENCH_COUNTS: u32 = 4096;

/// The benchmark microprogram: an outer loop that loads the Am2910 counter and an inner loop of
/// seven words (adds, a subtract, an exclusive-or, an arithmetic shift, a table lookup read two
/// words later, a conditional branch on the status register and an `RPCT`), forever.
pub fn workload() -> ImageBuilder {
    let d = Decoded::DEFAULT;
    let mut b = ImageBuilder::new();
    b.label("start");
    // r2 <- 1; counter <- 1000.
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 2,
        imm: 1,
        seq: Seq::LDCT,
        ba: 1000,
        ..d
    });
    b.label("inner");
    let inner = b.here();
    // r1 <- r1 + r2, flags.
    b.word(Decoded {
        src: Src::AB,
        alu: Fun::ADD,
        dst: Dst::RAMF,
        a: 2,
        b: 1,
        sl: StatusLoad::LOAD,
        ..d
    });
    // r3 <- r3 xor r1; look up table 1 at theta1 + theta2 + a quarter turn.
    b.word(Decoded {
        src: Src::AB,
        alu: Fun::EXOR,
        dst: Dst::RAMF,
        a: 1,
        b: 3,
        tab: 1,
        tp: AngleSel::T1,
        tq: AngleSel::T2,
        tc: Quarter::COS,
        ..d
    });
    // r4 <- r4 - r3, flags.
    b.word(Decoded {
        src: Src::AB,
        alu: Fun::SUBR,
        dst: Dst::RAMF,
        a: 3,
        b: 4,
        cin: CarryIn::ONE,
        sl: StatusLoad::LOAD,
        ..d
    });
    // r5 <- r5 + table; skip the shift when r4 went negative.
    let skip = inner + 5;
    b.word(Decoded {
        src: Src::DA,
        alu: Fun::ADD,
        dst: Dst::RAMF,
        a: 5,
        b: 5,
        dsrc: DSource::TAB,
        seq: Seq::CJP,
        cc: Condition::N,
        ba: skip,
        ..d
    });
    // r6 <- (r6 + r1) / 2, arithmetic.
    b.word(Decoded {
        src: Src::AB,
        alu: Fun::ADD,
        dst: Dst::RAMD,
        a: 1,
        b: 6,
        shift: Linkage::ARITH,
        ..d
    });
    // q <- r4; repeat the inner loop while the counter is not zero.
    b.word(Decoded {
        src: Src::ZA,
        alu: Fun::OR,
        dst: Dst::QREG,
        a: 4,
        seq: Seq::RPCT,
        ba: inner,
        ..d
    });
    b.word(Decoded {
        seq: Seq::CJP,
        ba: 0,
        rld: CounterLoad::NO,
        ..d
    });
    b
}

/// The benchmark table: a sine in fixed point.
pub fn workload_table() -> Vec<i32> {
    (0..BENCH_COUNTS)
        .map(|i| {
            let x = f64::from(i) / f64::from(BENCH_COUNTS) * std::f64::consts::TAU;
            (x.sin() * f64::from(1 << 30)) as i32
        })
        .collect()
}

/// The benchmark machine at power-on.
pub fn workload_machine() -> Machine {
    workload_machine_with(Options::default())
}

/// The benchmark machine at power-on with these options (`uemu bench --no-jit`).
pub fn workload_machine_with(options: Options) -> Machine {
    let b = workload();
    let config = MachineConfig {
        counts_per_turn: BENCH_COUNTS,
        ..MachineConfig::default()
    };
    let program = Program::new(b.image(), Some(b.symbols()));
    // The configuration and the table are fixed and valid.
    let mut m = Machine::new(config, program, options).expect("benchmark configuration");
    m.set_table(1, workload_table()).expect("benchmark table");
    m
}

/// One measurement.
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    /// Cycles emulated.
    pub cycles: u64,
    /// Wall time.
    pub elapsed: Duration,
}

impl Measurement {
    /// Emulated cycles per second.
    pub fn rate(&self) -> f64 {
        self.cycles as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// Runs the workload for `cycles` cycles with tracing off.
pub fn run_untraced(cycles: u64) -> Measurement {
    run_untraced_with(cycles, Options::default())
}

/// The same with these options.
pub fn run_untraced_with(cycles: u64, options: Options) -> Measurement {
    let mut m = workload_machine_with(options);
    let t = Instant::now();
    m.run(&mut (), &mut (), RunLimits::until(cycles));
    Measurement {
        cycles: m.cycles(),
        elapsed: t.elapsed(),
    }
}

/// Runs the workload for `cycles` cycles writing the text trace to `out` from the running
/// thread ([`TextTrace::new`]).
pub fn run_text_trace<W: Write>(cycles: u64, out: W) -> std::io::Result<Measurement> {
    time_trace(cycles, TextTrace::new(out, TraceFilter::all()))
}

/// Runs the workload for `cycles` cycles writing the text trace to `out` from a writer thread
/// ([`TextTrace::in_background`], as `uemu run --trace` does).
pub fn run_text_trace_background<W: Write + Send + 'static>(
    cycles: u64,
    out: W,
) -> std::io::Result<Measurement> {
    time_trace(cycles, TextTrace::in_background(out, TraceFilter::all()))
}

/// Runs the workload for `cycles` cycles writing the JSON lines trace to `out`.
pub fn run_json_trace<W: Write>(cycles: u64, out: W) -> std::io::Result<Measurement> {
    time_trace(cycles, JsonTrace::new(out, TraceFilter::all()))
}

/// Runs the workload for `cycles` cycles writing the VCD to `out`.
pub fn run_vcd_trace<W: Write>(cycles: u64, out: W) -> std::io::Result<Measurement> {
    let clock = MachineConfig::default().clock_hz;
    time_trace(cycles, VcdTrace::new(out, TraceFilter::all(), clock, 32))
}

/// Times a run of `cycles` cycles with `trace` and its `finish` (everything written).
fn time_trace(cycles: u64, mut trace: impl Observer) -> std::io::Result<Measurement> {
    let mut m = workload_machine();
    let t = Instant::now();
    m.run(&mut (), &mut trace, RunLimits::until(cycles));
    trace.finish(&m)?;
    Ok(Measurement {
        cycles: m.cycles(),
        elapsed: t.elapsed(),
    })
}

/// Removes `path` when it is a regular file (never a device such as `/dev/null`).
pub fn remove_regular_file(path: &std::path::Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_file() => std::fs::remove_file(path),
        _ => Ok(()),
    }
}

/// Writes `bytes` zero bytes to a new file at `path` in chunks of 256 KiB (the text trace's),
/// timed from the creation to the close; `cycles` of the result counts bytes.
pub fn write_zeros(path: &std::path::Path, bytes: u64) -> std::io::Result<Measurement> {
    let chunk = vec![0u8; 1 << 18];
    let t = Instant::now();
    let mut file = std::fs::File::create(path)?;
    let mut left = bytes;
    while left > 0 {
        let n = left.min(chunk.len() as u64) as usize;
        file.write_all(&chunk[..n])?;
        left -= n as u64;
    }
    drop(file);
    Ok(Measurement {
        cycles: bytes,
        elapsed: t.elapsed(),
    })
}

/// The process's peak resident set (VmHWM) in KiB, where `/proc` has it.
pub fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The figures of one benchmark run, as both `cargo bench -p emu` and `uemu bench` print them.
#[derive(Clone, Debug)]
pub struct Report {
    /// Untraced, a hundredth of the cycles (for the memory comparison).
    pub short: Measurement,
    /// Untraced, the full run.
    pub long: Measurement,
    /// Text trace written to the trace file by the running thread (as `uemu run --trace`).
    pub traced: Measurement,
    /// Text trace written to the trace file by a writer thread of its own
    /// ([`TextTrace::in_background`]).
    pub traced_background: Measurement,
    /// Size of the trace file, bytes.
    pub trace_bytes: u64,
    /// The same number of bytes (zeros) written to the same path in the trace's chunks: the
    /// file system's own rate, which bounds the trace's (`Measurement::cycles` holds bytes).
    pub disk: Measurement,
    /// Text trace formatted by the running thread and written to `io::sink`: stepping and
    /// formatting alone.
    pub sink: Measurement,
    /// Where the trace went.
    pub trace_path: std::path::PathBuf,
    /// Peak resident set (KiB) at the start, after the short run, after the long run, after the
    /// trace.
    pub rss_kib: [Option<u64>; 4],
}

/// Runs the benchmark: `cycles` untraced (and a hundredth of that first), then `trace_cycles`
/// writing the text trace to `trace_path` from the running thread (as `uemu run --trace` does),
/// again from a writer thread, then as many zero bytes to the same path (the file system's own
/// rate; the file is removed after each run), and the text trace to `io::sink`.
pub fn run_report(
    cycles: u64,
    trace_cycles: u64,
    trace_path: &std::path::Path,
) -> std::io::Result<Report> {
    run_report_with(cycles, trace_cycles, trace_path, Options::default())
}

/// [`run_report`] with these options for the untraced runs (`uemu bench --no-jit`).
pub fn run_report_with(
    cycles: u64,
    trace_cycles: u64,
    trace_path: &std::path::Path,
    options: Options,
) -> std::io::Result<Report> {
    let start = peak_rss_kib();
    let short = run_untraced_with(cycles / 100, options);
    let after_short = peak_rss_kib();
    let long = run_untraced_with(cycles, options);
    let after_long = peak_rss_kib();
    let traced = run_text_trace(trace_cycles, std::fs::File::create(trace_path)?)?;
    let trace_bytes = std::fs::metadata(trace_path).map(|m| m.len()).unwrap_or(0);
    // Each file goes before the next run writes as much again.
    remove_regular_file(trace_path)?;
    let file = std::fs::File::create(trace_path)?;
    let traced_background = run_text_trace_background(trace_cycles, file)?;
    remove_regular_file(trace_path)?;
    let disk = write_zeros(trace_path, trace_bytes)?;
    remove_regular_file(trace_path)?;
    let sink = run_text_trace(trace_cycles, std::io::sink())?;
    Ok(Report {
        short,
        long,
        traced,
        traced_background,
        trace_bytes,
        disk,
        sink,
        trace_path: trace_path.to_path_buf(),
        rss_kib: [start, after_short, after_long, peak_rss_kib()],
    })
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kib = |v: Option<u64>| v.map_or("n/a".to_string(), |k| format!("{k} KiB"));
        writeln!(
            f,
            "tracing off: {} cycles in {:.3} s = {:.1} M cycles/s",
            self.long.cycles,
            self.long.elapsed.as_secs_f64(),
            self.long.rate() / 1e6
        )?;
        writeln!(
            f,
            "             ({} cycles: {:.1} M cycles/s)",
            self.short.cycles,
            self.short.rate() / 1e6
        )?;
        writeln!(
            f,
            "text trace:  {} cycles in {:.3} s = {:.1} M cycles/s ({} MB, {:.1} bytes a line, to {})",
            self.traced.cycles,
            self.traced.elapsed.as_secs_f64(),
            self.traced.rate() / 1e6,
            self.trace_bytes / 1_000_000,
            self.trace_bytes as f64 / self.traced.cycles.max(1) as f64,
            self.trace_path.display()
        )?;
        writeln!(
            f,
            "             {} cycles in {:.3} s = {:.1} M cycles/s (the same, from a writer thread)",
            self.traced_background.cycles,
            self.traced_background.elapsed.as_secs_f64(),
            self.traced_background.rate() / 1e6
        )?;
        let line = self.trace_bytes as f64 / self.traced.cycles.max(1) as f64;
        writeln!(
            f,
            "disk:        {} MB of zeros in {:.3} s = {:.0} MB/s (= {:.1} M lines/s of {:.1} bytes)",
            self.disk.cycles / 1_000_000,
            self.disk.elapsed.as_secs_f64(),
            self.disk.rate() / 1e6,
            self.disk.rate() / line.max(1.0) / 1e6,
            line
        )?;
        writeln!(
            f,
            "text trace:  {} cycles in {:.3} s = {:.1} M cycles/s (formatted, written to io::sink)",
            self.sink.cycles,
            self.sink.elapsed.as_secs_f64(),
            self.sink.rate() / 1e6
        )?;
        let [start, short, long, trace] = self.rss_kib;
        write!(
            f,
            "peak memory (VmHWM): start {}, after {} cycles {}, after {} cycles {}, after the trace {}",
            kib(start),
            self.short.cycles,
            kib(short),
            self.long.cycles,
            kib(long),
            kib(trace)
        )
    }
}
