//! Cycle reports: where the cycles go, per routine (global label), as a human table and as JSON.
//!
//! # Regions
//!
//! Each global label `L` of the symbol map names a region: the addresses from `L` up to the
//! next global label (the last region ends at the end of the image). Two views are reported:
//!
//! * **Cycles by address**: every cycle is charged to the region holding the address of the word
//!   it executed. This is a flat profile; the shares add up to the run.
//! * **Visits**: the cycles from entering a routine to leaving it, with count, min, mean, max,
//!   the time at the configured clock and a histogram of visit lengths. The rule:
//!   1. A visit of `L` opens in a cycle that executes the word at `L`'s address, however control
//!      got there (jump, branch, fall-through, JMAP, a call, or a loop back to the label:
//!      each pass through the entry is a visit).
//!   2. It closes when another visit opens that way (not through a call, see 3), that is when
//!      control reaches another global label's address (the visit ends with the cycle before),
//!      or at a return: a `CRTN` that passes (the return cycle is the visit's last).
//!   3. A subroutine call (an Am2910 push that also jumps: `CJS` passing, `JSRP`) suspends the
//!      open visit; the callee's visit opens at its label. When that call's stack entry is
//!      popped (the callee's return, or a `CJPP`, `LOOP`, `RFCT` or `TWB` that abandons it), the
//!      callee's visit closes and the caller's resumes. A caller's visit therefore includes its
//!      callees: visit lengths are inclusive. `JZ` closes everything.
//!   4. A visit still open when the run ends is counted as unfinished, not in the statistics.
//!
//! Loop entries pushed by `PUSH` are followed so that the stack stays in step, and ignored.

use crate::host::Flow;
use crate::machine::{Machine, Stop};
use crate::observe::{CycleInfo, Interest, Observer};
use isa::am2910::{StackOp, YSource};
use isa::microword::MICROSTORE_WORDS;
use serde::Serialize;
use std::fmt::Write as _;

/// Histogram buckets: visit lengths in `[2^k, 2^(k+1))`.
const BUCKETS: usize = 48;

#[derive(Clone, Copy, Debug)]
struct Visit {
    region: usize,
    start: u64,
}

#[derive(Clone, Copy, Debug)]
enum Frame {
    /// A `PUSH` (loop) entry.
    Loop,
    /// A subroutine call: the caller's suspended visit, if one was open.
    Call(Option<Visit>),
}

#[derive(Clone, Debug, Default)]
struct Tally {
    by_address: u64,
    visits: u64,
    total: u64,
    min: u64,
    max: u64,
    histogram: Vec<u64>,
}

/// The profiler: an observer of every cycle that builds a [`Report`].
pub struct Profiler {
    names: Vec<(String, u16, u16)>,
    entry: Vec<Option<usize>>,
    region: Vec<Option<usize>>,
    tally: Vec<Tally>,
    current: Option<Visit>,
    frames: Vec<Frame>,
    depth: usize,
    cycles: u64,
    unlabelled: u64,
    clock_hz: u64,
}

impl Profiler {
    /// A profiler for the machine's program (its global labels) and clock.
    pub fn new(machine: &Machine) -> Profiler {
        let program = machine.program();
        let labels = program.global_labels();
        let mut entry = vec![None; MICROSTORE_WORDS];
        let mut region = vec![None; MICROSTORE_WORDS];
        let mut names = Vec::new();
        for (i, (address, name)) in labels.iter().enumerate() {
            let end = program.region_end(i);
            names.push((name.clone(), *address, end));
            // Two labels at one address: the first names the entry.
            entry[usize::from(*address)].get_or_insert(i);
            for slot in &mut region[usize::from(*address)..usize::from(end).min(MICROSTORE_WORDS)] {
                *slot = Some(i);
            }
        }
        let tally = vec![
            Tally {
                histogram: vec![0; BUCKETS],
                min: u64::MAX,
                ..Tally::default()
            };
            names.len()
        ];
        Profiler {
            names,
            entry,
            region,
            tally,
            current: None,
            frames: Vec::new(),
            depth: machine.config().stack_depth,
            cycles: 0,
            unlabelled: 0,
            clock_hz: machine.config().clock_hz,
        }
    }

    fn close(&mut self, visit: Visit, end: u64) {
        let length = end - visit.start;
        let t = &mut self.tally[visit.region];
        t.visits += 1;
        t.total += length;
        t.min = t.min.min(length);
        t.max = t.max.max(length);
        let bucket = (63 - length.max(1).leading_zeros()) as usize;
        t.histogram[bucket.min(BUCKETS - 1)] += 1;
    }

    /// The report so far; `stop` is how the run ended, if it did.
    pub fn report(&self, stop: Option<&Stop>) -> Report {
        let hz = self.clock_hz as f64;
        let us = |c: f64| c / hz * 1e6;
        let mut unfinished = vec![0u64; self.names.len()];
        for v in self
            .current
            .iter()
            .chain(self.frames.iter().filter_map(|f| match f {
                Frame::Call(Some(v)) => Some(v),
                _ => None,
            }))
        {
            unfinished[v.region] += 1;
        }
        let regions = self
            .names
            .iter()
            .zip(&self.tally)
            .zip(unfinished)
            .map(|(((label, start, end), t), unfinished)| {
                let mean = if t.visits == 0 {
                    0.0
                } else {
                    t.total as f64 / t.visits as f64
                };
                let min = if t.visits == 0 { 0 } else { t.min };
                RegionReport {
                    label: label.clone(),
                    start: *start,
                    end: *end,
                    cycles: t.by_address,
                    share: if self.cycles == 0 {
                        0.0
                    } else {
                        t.by_address as f64 / self.cycles as f64
                    },
                    visits: t.visits,
                    unfinished,
                    min,
                    mean,
                    max: t.max,
                    min_us: us(min as f64),
                    mean_us: us(mean),
                    max_us: us(t.max as f64),
                    histogram: t
                        .histogram
                        .iter()
                        .enumerate()
                        .filter(|(_, n)| **n > 0)
                        .map(|(k, n)| Bucket {
                            from: 1 << k,
                            to: (1u64 << (k + 1)) - 1,
                            count: *n,
                        })
                        .collect(),
                }
            })
            .collect();
        Report {
            clock_hz: self.clock_hz,
            cycles: self.cycles,
            microseconds: us(self.cycles as f64),
            stop: stop.map(|s| s.to_string()),
            unlabelled_cycles: self.unlabelled,
            regions,
        }
    }
}

impl Observer for Profiler {
    fn interest(&self, _cycle: u64) -> Interest {
        Interest::Active { until: u64::MAX }
    }

    fn cycle(&mut self, info: &CycleInfo, _machine: &Machine) -> Flow {
        let address = usize::from(info.address);
        self.cycles += 1;
        match self.region[address] {
            Some(r) => self.tally[r].by_address += 1,
            None => self.unlabelled += 1,
        }
        if let Some(r) = self.entry[address] {
            if let Some(v) = self.current.take() {
                self.close(v, info.cycle);
            }
            self.current = Some(Visit {
                region: r,
                start: info.cycle,
            });
        }
        match info.stack {
            Some(StackOp::Push) => {
                let call = info.next_source.is_some_and(|s| s != YSource::PC);
                let frame = if call {
                    Frame::Call(self.current.take())
                } else {
                    Frame::Loop
                };
                if self.frames.len() >= self.depth {
                    // The Am2910 overwrites its top entry; so does the shadow.
                    self.frames.pop();
                }
                self.frames.push(frame);
            }
            Some(StackOp::Pop) => {
                let frame = self.frames.pop();
                let is_return = info.next_source == Some(YSource::F);
                match frame {
                    Some(Frame::Call(caller)) => {
                        if let Some(v) = self.current.take() {
                            self.close(v, info.cycle + 1);
                        }
                        self.current = caller;
                    }
                    Some(Frame::Loop) | None if is_return => {
                        if let Some(v) = self.current.take() {
                            self.close(v, info.cycle + 1);
                        }
                    }
                    _ => {}
                }
            }
            Some(StackOp::Clear) => {
                if let Some(v) = self.current.take() {
                    self.close(v, info.cycle + 1);
                }
                self.frames.clear();
            }
            Some(StackOp::Hold) | None => {}
        }
        Flow::Continue
    }
}

/// One bucket of a visit-length histogram.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bucket {
    /// Shortest length in the bucket, cycles.
    pub from: u64,
    /// Longest length in the bucket, cycles.
    pub to: u64,
    /// Visits.
    pub count: u64,
}

/// One region's figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegionReport {
    /// The global label.
    pub label: String,
    /// First address.
    pub start: u16,
    /// One past the last address.
    pub end: u16,
    /// Cycles spent at its addresses.
    pub cycles: u64,
    /// That as a fraction of the run.
    pub share: f64,
    /// Finished visits.
    pub visits: u64,
    /// Visits still open at the end.
    pub unfinished: u64,
    /// Shortest visit, cycles.
    pub min: u64,
    /// Mean visit, cycles.
    pub mean: f64,
    /// Longest visit, cycles.
    pub max: u64,
    /// Shortest visit, microseconds at the clock.
    pub min_us: f64,
    /// Mean visit, microseconds.
    pub mean_us: f64,
    /// Longest visit, microseconds.
    pub max_us: f64,
    /// Visit lengths, power-of-two buckets (empty buckets left out).
    pub histogram: Vec<Bucket>,
}

/// The cycle report of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The clock the times are computed at.
    pub clock_hz: u64,
    /// Cycles observed.
    pub cycles: u64,
    /// Their time at the clock.
    pub microseconds: f64,
    /// How the run ended.
    pub stop: Option<String>,
    /// Cycles at addresses below the first label.
    pub unlabelled_cycles: u64,
    /// Per global label, in address order.
    pub regions: Vec<RegionReport>,
}

impl Report {
    /// The report as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// The report as a human table, with a histogram per visited region.
    pub fn to_human(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} cycles, {:.3} us at {} Hz{}",
            self.cycles,
            self.microseconds,
            self.clock_hz,
            self.stop
                .as_ref()
                .map(|t| format!(" ({t})"))
                .unwrap_or_default()
        );
        if self.regions.is_empty() {
            let _ = writeln!(s, "no labels: load a symbol map for a report by routine");
            return s;
        }
        let width = self
            .regions
            .iter()
            .map(|r| r.label.len())
            .max()
            .unwrap_or(6)
            .max(6);
        let _ = writeln!(
            s,
            "\n{:<width$}  {:>9}  {:>12} {:>6}  {:>8} {:>4}  {:>9} {:>11} {:>9}  {:>10}",
            "region",
            "addresses",
            "cycles",
            "share",
            "visits",
            "open",
            "min",
            "mean",
            "max",
            "mean us"
        );
        for r in &self.regions {
            let _ = writeln!(
                s,
                "{:<width$}  {:03x}..{:03x}  {:>12} {:>5.1}%  {:>8} {:>4}  {:>9} {:>11.2} {:>9}  {:>10.3}",
                r.label,
                r.start,
                r.end,
                r.cycles,
                r.share * 100.0,
                r.visits,
                r.unfinished,
                r.min,
                r.mean,
                r.max,
                r.mean_us
            );
        }
        if self.unlabelled_cycles > 0 {
            let _ = writeln!(
                s,
                "{:<width$}  {:>9}  {:>12}",
                "(no label)", "", self.unlabelled_cycles
            );
        }
        let _ = writeln!(s, "\nvisit lengths (cycles)");
        for r in self.regions.iter().filter(|r| r.visits > 0) {
            let _ = writeln!(s, "{}", r.label);
            let most = r.histogram.iter().map(|b| b.count).max().unwrap_or(1);
            for b in &r.histogram {
                let bar = (b.count * 40).div_ceil(most) as usize;
                let _ = writeln!(
                    s,
                    "  {:>10} ..{:>10}  {:>8}  {}",
                    b.from,
                    b.to,
                    b.count,
                    "#".repeat(bar)
                );
            }
        }
        s
    }
}
