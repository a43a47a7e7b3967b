//! `cargo bench -p emu`: emulated microcycles per second with tracing off and with the text
//! trace, and the peak memory, on the benchmark workload (`emu::bench::workload`).
//!
//! `EMU_BENCH_CYCLES` and `EMU_BENCH_TRACE_CYCLES` override the run lengths.

fn count(var: &str, default: u64) -> u64 {
    std::env::var(var)
        .ok()
        .and_then(|v| v.replace('_', "").parse().ok())
        .unwrap_or(default)
}

fn main() {
    // `cargo test --benches` runs this with `--bench` absent: keep that quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    let cycles = count(
        "EMU_BENCH_CYCLES",
        if quick { 1_000_000 } else { 2_000_000_000 },
    );
    let trace_cycles = count(
        "EMU_BENCH_TRACE_CYCLES",
        if quick { 100_000 } else { 20_000_000 },
    );

    let before = emu::bench::peak_rss_kib();
    let short = emu::bench::run_untraced(cycles / 100);
    let after_short = emu::bench::peak_rss_kib();
    let long = emu::bench::run_untraced(cycles);
    let after_long = emu::bench::peak_rss_kib();
    println!(
        "tracing off: {} cycles in {:.3} s = {:.1} M cycles/s",
        long.cycles,
        long.elapsed.as_secs_f64(),
        long.rate() / 1e6
    );

    let dir = std::env::temp_dir().join(format!("emu-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary directory");
    let path = dir.join("trace.txt");
    let file = std::fs::File::create(&path).expect("trace file");
    let out = std::io::BufWriter::with_capacity(1 << 20, file);
    let traced = emu::bench::run_text_trace(trace_cycles, out).expect("trace written");
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let after_trace = emu::bench::peak_rss_kib();
    println!(
        "text trace:  {} cycles in {:.3} s = {:.1} M cycles/s ({} MB written)",
        traced.cycles,
        traced.elapsed.as_secs_f64(),
        traced.rate() / 1e6,
        size / 1_000_000
    );
    let sink = emu::bench::run_text_trace(trace_cycles, std::io::sink()).expect("no I/O");
    println!(
        "text trace:  {} cycles in {:.3} s = {:.1} M cycles/s (formatted, written to io::sink)",
        sink.cycles,
        sink.elapsed.as_secs_f64(),
        sink.rate() / 1e6
    );
    let kib = |v: Option<u64>| v.map_or("n/a".to_string(), |k| format!("{k} KiB"));
    println!(
        "peak memory (VmHWM): start {}, after {} cycles {}, after {} cycles {}, after the trace {}",
        kib(before),
        short.cycles,
        kib(after_short),
        long.cycles,
        kib(after_long),
        kib(after_trace)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
