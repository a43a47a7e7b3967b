//! Throughput and peak memory of the assembler: `cargo bench -p asm`.
//!
//! Generates a 100,000-word program (every word sets every field of the table; a global label
//! every 16 words, local labels, conditional jumps to labels before and after, constants and
//! register aliases), writes it to a temporary file, and assembles it from the file system
//! with the microstore limit raised (the machine's microstore holds 4,096 words, so a program
//! this size exists only for measuring). Prints words per second (best and median of 5 runs)
//! and the process's peak resident memory during assembly (VmHWM from /proc/self/status, reset
//! through /proc/self/clear_refs after the program is generated). Then times the writers on a
//! full 4,096-word image.

use asm::output::{self, ihex, listing, prom, readmem};
use asm::{FileSystem, Options};
use isa::microword::{FIELDS, MICROSTORE_WORDS, Values};
use std::fmt::Write;
use std::time::{Duration, Instant};

const DEFAULT_WORDS: usize = 100_000;

/// A small deterministic generator (xorshift64*), so every run assembles the same text.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// The program text: `words` words, each setting every field.
fn program(words: usize, seed: u64) -> String {
    let mut rng = Rng(seed | 1);
    let mut s = String::with_capacity(words * 300);
    let _ = writeln!(s, "; generated: {words} words, every field set");
    let _ = writeln!(s, ".equ STEP, 3");
    let _ = writeln!(s, ".reg ACC, 2");
    // A 12-bit `ba` reaches the first 4,096 words, so jump targets are labels there.
    let labels = words.div_ceil(16).min((MICROSTORE_WORDS - 16) / 16) as u64;
    for i in 0..words {
        if i % 16 == 0 {
            let _ = writeln!(s, "g{}:", i / 16);
        } else if i % 16 == 8 {
            let _ = writeln!(s, ".mid:");
        }
        s.push_str("    ");
        for f in FIELDS {
            match f.values {
                Values::Names(names) => {
                    let _ = write!(
                        s,
                        "{}={} ",
                        f.name,
                        names[rng.below(names.len() as u64) as usize]
                    );
                }
                _ if f.name == "ba" => {
                    let target = rng.below(labels);
                    // `.mid` is the current scope's local label: within reach in the first 4,096 words.
                    let choice = loop {
                        let c = rng.below(4);
                        if c != 1 || i < MICROSTORE_WORDS - 16 {
                            break c;
                        }
                    };
                    match choice {
                        0 => {
                            let _ = write!(s, "ba=g{target} ");
                        }
                        1 => s.push_str("ba=.mid "),
                        2 => {
                            let _ = write!(s, "ba=g{target}.mid ");
                        }
                        _ => {
                            let _ = write!(s, "ba=g{target}+STEP ");
                        }
                    }
                }
                _ if f.name == "a" || f.name == "b" => {
                    if rng.below(2) == 0 {
                        let _ = write!(s, "{}=ACC ", f.name);
                    } else {
                        let _ = write!(s, "{}={} ", f.name, rng.below(f.value_mask() + 1));
                    }
                }
                _ => {
                    let v = rng.below(f.value_mask().min(u64::MAX - 1) + 1);
                    if f.width > 4 {
                        let _ = write!(s, "{}=0x{v:X} ", f.name);
                    } else {
                        let _ = write!(s, "{}={v} ", f.name);
                    }
                }
            }
        }
        s.pop();
        s.push('\n');
    }
    s
}

/// CPU time of this thread so far (the first field of /proc/thread-self/schedstat, in ns): on
/// a shared machine it measures the assembler, where wall time also counts waiting for a core.
fn cpu_time() -> Option<Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace()
        .next()?
        .parse()
        .ok()
        .map(Duration::from_nanos)
}

fn status_kib(key: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn main() {
    // UASM_BENCH_WORDS overrides the size (for profiling runs).
    let words: usize = std::env::var("UASM_BENCH_WORDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_WORDS);
    let dir = std::env::temp_dir().join(format!("uasm-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary directory");
    let path = dir.join("bench.uasm");
    {
        let text = program(words, 0x5eed);
        println!(
            "program: {words} words, {} fields set in each, {:.1} MB of source",
            FIELDS.len(),
            text.len() as f64 / 1e6
        );
        std::fs::write(&path, &text).expect("write the program");
    }
    let options = Options {
        microstore_words: words.next_power_of_two(),
        ..Options::default()
    };
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let rss_before = status_kib("VmRSS:").unwrap_or(0);

    let mut times: Vec<Duration> = Vec::new();
    let mut cpu_times: Vec<Duration> = Vec::new();
    let runs: usize = std::env::var("UASM_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let c = cpu_time();
        let asm = asm::assemble(&FileSystem, &path, &options)
            .unwrap_or_else(|e| panic!("{}", e.render(false)));
        let elapsed = t.elapsed();
        if let (Some(c0), Some(c1)) = (c, cpu_time()) {
            cpu_times.push(c1 - c0);
        }
        assert_eq!(
            asm.words.len(),
            MICROSTORE_WORDS.min(words),
            "the image keeps the words the machine holds"
        );
        times.push(elapsed);
    }
    times.sort();
    let best = times[0];
    let median = times[times.len() / 2];
    let peak = status_kib("VmHWM:").unwrap_or(0);
    cpu_times.sort();
    println!(
        "assemble, wall time: best {:.1} ms = {:.2} M words/s, median {:.1} ms = {:.2} M words/s",
        best.as_secs_f64() * 1e3,
        words as f64 / best.as_secs_f64() / 1e6,
        median.as_secs_f64() * 1e3,
        words as f64 / median.as_secs_f64() / 1e6,
    );
    if let Some(c) = cpu_times.first() {
        println!(
            "assemble, CPU time: best {:.1} ms = {:.2} M words/s",
            c.as_secs_f64() * 1e3,
            words as f64 / c.as_secs_f64() / 1e6
        );
    }
    if reset {
        println!(
            "peak memory during assembly: {:.1} MB (VmHWM; {:.1} MB resident before)",
            peak as f64 / 1024.0,
            rss_before as f64 / 1024.0
        );
    } else {
        println!(
            "peak memory of the whole process: {:.1} MB (VmHWM; /proc/self/clear_refs unavailable)",
            peak as f64 / 1024.0
        );
    }

    // The writers, on a full microstore.
    std::fs::write(&path, program(MICROSTORE_WORDS, 7)).expect("write the program");
    let asm = asm::assemble(&FileSystem, &path, &Options::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)));
    let t = Instant::now();
    let mut bytes = 0usize;
    bytes += output::binary(&asm.image).len();
    bytes += ihex::words(&asm.image).len();
    bytes += ihex::bytes(&asm.image, &ihex::HexOptions::default()).len();
    bytes += readmem::hex(&asm.image).len();
    bytes += readmem::bin(&asm.image).len();
    bytes += prom::split(&asm.image, &prom::PromOptions::default())
        .map(|p| p.files.iter().map(|f| f.contents.len()).sum::<usize>())
        .unwrap_or(0);
    bytes += listing::listing(&asm).len();
    bytes += output::symbol_map_json(&asm.symbols).len();
    println!(
        "writers: every format of a {MICROSTORE_WORDS}-word image in {:.1} ms ({:.1} MB)",
        t.elapsed().as_secs_f64() * 1e3,
        bytes as f64 / 1e6
    );
    let _ = std::fs::remove_dir_all(&dir);
}
