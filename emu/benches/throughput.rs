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

    let dir = std::env::temp_dir().join(format!("emu-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary directory");
    let report = emu::bench::run_report(cycles, trace_cycles, &dir.join("trace.txt"))
        .expect("trace written");
    println!("{report}");
    for (name, m) in [
        (
            "JSON lines",
            emu::bench::run_json_trace(trace_cycles / 4, std::io::sink()),
        ),
        (
            "VCD",
            emu::bench::run_vcd_trace(trace_cycles / 4, std::io::sink()),
        ),
    ] {
        let m = m.expect("no I/O");
        println!(
            "{name}: {} cycles in {:.3} s = {:.1} M cycles/s (to io::sink)",
            m.cycles,
            m.elapsed.as_secs_f64(),
            m.rate() / 1e6
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
