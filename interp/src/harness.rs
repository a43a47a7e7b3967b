//! The host harness: runs a motion job on the emulated machine and compares it with the model.
//!
//! 1. [`Microprogram::assemble`] assembles `microcode/<profile>.uasm` with the assembler.
//! 2. [`job_words`] turns a job into the mailbox words the microprogram reads (`microcode/README.md`
//!    gives the protocol): the machine state at the start pose (`robot::track::MachineLoad`), then
//!    per segment its DDA registers as the host sets them up (`robot::dda`), then the settle count.
//! 3. [`run_words`] plugs the profile's table PROMs in, feeds the words as the FIFO frees, runs the
//!    machine at its clock until it halts, and collects the step strobes with their cycle stamps.
//! 4. [`compare`] checks the strobes against the fixed-point golden model, iteration for iteration.

use emu::{Machine, Options, Program, Recorder, RunLimits, StopReason};
use isa::image::{RomImage, SymbolMap};
use isa::machine::MachineConfig;
use robot::dda::{ArcRegisters, Interpolator as Dda, JobDda};
use robot::job::Job;
use robot::track::{Interpolator, MachineLoad, Run};
use std::path::Path;

/// Why a job cannot run on the emulated machine.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// The microprogram did not assemble.
    #[error("microprogram {file}: {rendered}")]
    Assembly {
        /// The top file.
        file: String,
        /// The diagnostics.
        rendered: String,
    },
    /// A label the protocol needs is missing from the symbol map.
    #[error("the microprogram has no label `{0}`")]
    Label(String),
    /// The model refused the job.
    #[error(transparent)]
    Model(#[from] robot::track::TrackError),
    /// The start pose has no solution.
    #[error("job {job}: start pose: {message}")]
    Start {
        /// Job.
        job: String,
        /// Why.
        message: String,
    },
    /// A DDA set-up failed.
    #[error("job {job}: segment {segment}: {message}")]
    Dda {
        /// Job.
        job: String,
        /// Segment.
        segment: usize,
        /// Why.
        message: String,
    },
    /// The machine could not be built.
    #[error("machine: {0}")]
    Machine(String),
}

/// An assembled microprogram.
#[derive(Debug, Clone)]
pub struct Microprogram {
    /// The ROM image.
    pub image: RomImage,
    /// Its symbol map.
    pub symbols: SymbolMap,
}

impl Microprogram {
    /// Assembles `microcode/<profile>.uasm` under the workspace root `root`.
    pub fn assemble(root: &Path, profile: &str) -> Result<Microprogram, HarnessError> {
        let main = root.join("microcode").join(format!("{profile}.uasm"));
        match asm::assemble(&asm::FileSystem, &main, &asm::Options::default()) {
            Ok(a) => Ok(Microprogram {
                image: a.image,
                symbols: a.symbols,
            }),
            Err(e) => Err(HarnessError::Assembly {
                file: main.display().to_string(),
                rendered: e.render(false),
            }),
        }
    }

    /// The address of a label.
    pub fn label(&self, name: &str) -> Result<u32, HarnessError> {
        self.symbols
            .address_of(name)
            .map(|a| a as u32)
            .ok_or_else(|| HarnessError::Label(name.to_string()))
    }
}

/// The mailbox words of a job, in order.
pub fn job_words(
    job: &Job,
    model: &Interpolator,
    program: &Microprogram,
) -> Result<Vec<u32>, HarnessError> {
    let profile = &model.profile;
    let q = job
        .start_joints(&model.geometry)
        .map_err(|e| HarnessError::Start {
            job: job.name.clone(),
            message: e.to_string(),
        })?;
    let dda = JobDda::with_phases(
        job,
        profile.dda_unit_mm(),
        f64::from(profile.iteration_rate_hz),
        profile.dda_phases,
    )
    .map_err(|e| HarnessError::Dda {
        job: job.name.clone(),
        segment: e.segment,
        message: e.source.to_string(),
    })?;
    let start = dda.position();
    let load = MachineLoad::new(
        &model.geometry,
        profile,
        &model.tables,
        &q,
        start,
        &job.orientation,
    );
    let mut w = vec![program.label("job")?];
    w.extend(load.counters.counts);
    w.extend(load.counters.limit_lo.map(|x| x as u32));
    w.extend(load.counters.limit_hi.map(|x| x as u32));
    w.extend(&load.k[1..]);
    w.push(load.cr2m as u32);
    w.push(load.fine[2] as u32); // ZF
    w.push(load.fine[0] as u32); // X2F
    w.push(load.fine[1] as u32); // Y2F
    w.push(load.az2 as u32);
    w.push(profile.cycles_per_iteration());
    let seg_line = program.label("seg_line")?;
    let seg_arc = program.label("seg_arc")?;
    let mut at = start;
    for segment in dda.segments() {
        let f = segment.feed_registers();
        let mut entry = None;
        // Per world axis: the step sign the segment starts with (folded into W and FS).
        let sign: [i8; 3] = match segment.interpolator() {
            Dda::Line(line) => {
                w.push(seg_line);
                w.push(f.frn_max);
                w.push(f.dfrn);
                w.push(f.clocks_left);
                w.extend(line.ivp.map(|v| line.modulus - v));
                w.push(line.modulus);
                w.push(line.rem[0]);
                line.sign
            }
            Dda::Arc(arc) => {
                w.push(seg_arc);
                w.push(f.frn_max);
                w.push(f.dfrn);
                w.push(f.clocks_left);
                w.extend(arc_words(arc));
                entry = Some(program.label(&arc_entry(arc))?);
                let mut sign = [0i8; 3];
                sign[arc.axes[0]] = arc.su;
                sign[arc.axes[1]] = arc.sv;
                sign
            }
        };
        // W = s * X: the reference coordinate times the axis's step sign (DDA units).
        w.extend((0..3).map(|k| (i32::from(sign[k]) * at[k]) as u32));
        w.extend((0..3).map(|k| (i32::from(sign[k]) * load.fine_step[k]) as u32));
        w.extend(entry);
        at = segment.end();
    }
    w.push(program.label("job_end")?);
    w.push(profile.settle_iterations);
    Ok(w)
}

/// The `seg_arc` words after the feed words, up to (not including) W and FS: KU, KV, DM,
/// ACC2, P (`microcode/README.md`). The step directions are folded into the signs of K, W, FS.
fn arc_words(arc: &ArcRegisters) -> [u32; 5] {
    [
        arc.ku as u32,
        arc.kv as u32,
        arc.modulus - arc.minor_magnitude(),
        arc.acc,
        arc.modulus,
    ]
}

/// The label of the arc loop's chain an arc starts in (`arc_loops` in `microcode/interp.uasm`):
/// its plane, major axis and octant kind; `.go` is the first iteration's DDA work.
fn arc_entry(arc: &ArcRegisters) -> String {
    let plane = match arc.axes[0] {
        0 => "xy",
        1 => "yz",
        _ => "zx",
    };
    let major = if arc.u_major { 'u' } else { 'v' };
    let kind = if arc.toward { 't' } else { 'a' };
    format!("a_{plane}_{major}{kind}.go")
}

/// What a job did on the machine.
#[derive(Debug, Clone)]
pub struct MachineRun {
    /// Step strobes: (cycle of the strobe's edge, six steps).
    pub strobes: Vec<(u64, [i8; 6])>,
    /// Cycles until the halt.
    pub cycles: u64,
    /// Why it stopped.
    pub stop: StopReason,
    /// The fault register at the end.
    pub fault: u32,
    /// The output port words: (cycle, value).
    pub outputs: Vec<(u64, u32)>,
    /// Emulation time, seconds.
    pub wall_seconds: f64,
    /// What the emulator's block compiler did (`emu::Machine::jit_stats`).
    pub jit: emu::JitStats,
}

/// Runs the job's words on a machine built for `model`'s profile, in strict mode.
pub fn run_words(
    program: &Microprogram,
    model: &Interpolator,
    words: Vec<u32>,
    max_cycles: u64,
    observer: &mut dyn emu::Observer,
) -> Result<MachineRun, HarnessError> {
    run_words_with(
        program,
        model,
        words,
        max_cycles,
        observer,
        Options::strict(),
    )
}

thread_local! {
    /// The step record of this thread's last run, kept for the next one's (`run_words_with`).
    static STEP_RECORD: core::cell::Cell<Vec<emu::StepEvent>> = const { core::cell::Cell::new(Vec::new()) };
}

/// [`run_words`] with these emulator options (the tests compare the block compiler with the
/// interpreter on the real microprogram).
pub fn run_words_with(
    program: &Microprogram,
    model: &Interpolator,
    words: Vec<u32>,
    max_cycles: u64,
    observer: &mut dyn emu::Observer,
    options: Options,
) -> Result<MachineRun, HarnessError> {
    let config = MachineConfig {
        counts_per_turn: model.profile.counts_per_turn,
        clock_hz: u64::from(model.profile.clock_hz),
        ..MachineConfig::default()
    };
    let prog = Program::new(program.image.clone(), Some(program.symbols.clone()));
    let mut m =
        Machine::new(config, prog, options).map_err(|e| HarnessError::Machine(e.to_string()))?;
    for t in model.tables.iter() {
        m.set_table(t.slot as usize, t.words.clone())
            .map_err(|e| HarnessError::Machine(e.to_string()))?;
    }
    let mut host = Recorder::new();
    host.queue(words);
    // Room for the strobes of a run that ends within a quarter of its cycle limit (the suite
    // allows four periods an iteration), so the record does not grow by copying as it runs; in
    // the record of this thread's last run, whose pages are already in memory (a fresh one
    // takes a page fault every 256 strobes, inside the timed run).
    host.steps = STEP_RECORD.take();
    host.steps.clear();
    let period = u64::from(model.profile.cycles_per_iteration()).max(1);
    let expected = (max_cycles / (4 * period)).min(1 << 21);
    host.steps.reserve(usize::try_from(expected).unwrap_or(0));
    let started = std::time::Instant::now();
    let stop = m.run(&mut host, observer, RunLimits::until(max_cycles));
    observer
        .finish(&m)
        .map_err(|e| HarnessError::Machine(format!("observer: {e}")))?;
    let wall_seconds = started.elapsed().as_secs_f64();
    let strobes = host.steps.iter().map(|e| (e.cycle, e.steps)).collect();
    STEP_RECORD.set(core::mem::take(&mut host.steps));
    Ok(MachineRun {
        strobes,
        cycles: m.cycles(),
        stop: stop.reason,
        fault: m.fault_register(),
        outputs: host.outputs.clone(),
        wall_seconds,
        jit: m.jit_stats(),
    })
}

/// The first iteration where the machine's steps differ from the model's, if any.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// Iteration index.
    pub iteration: usize,
    /// The model's steps (None past its end).
    pub model: Option<[i8; 6]>,
    /// The machine's steps (None past its end).
    pub machine: Option<[i8; 6]>,
}

/// Compares the machine's strobes with the model's records, iteration for iteration. The
/// machine strobes once per iteration; after a fault it stops, and the model's records from the
/// fault on hold no steps.
pub fn compare(model: &Run, machine: &MachineRun) -> Option<Mismatch> {
    let n = model.records.len().max(machine.strobes.len());
    for i in 0..n {
        let a = model.records.get(i).map(|r| r.steps);
        let b = machine.strobes.get(i).map(|s| s.1);
        let same = match (a, b) {
            (Some(x), Some(y)) => x == y,
            (Some(x), None) => x == [0; 6] && model.records[i].fault,
            (None, _) => false,
        };
        if !same {
            return Some(Mismatch {
                iteration: i,
                model: a,
                machine: b,
            });
        }
    }
    None
}

/// The words that wait for the timer tick: `CJP cc=TICK pol=FALSE` to themselves. Every
/// iteration begins when one of them lets go (the settle loop's `siter` among them).
pub fn wait_words(program: &Microprogram) -> Vec<u16> {
    self_waits(program, isa::microword::Condition::TICK)
}

/// The words that wait on themselves for `cc` (`CJP cc=.. pol=FALSE` to their own address).
fn self_waits(program: &Microprogram, cc: isa::microword::Condition) -> Vec<u16> {
    use isa::am2910::Instruction;
    use isa::microword::Polarity;
    (0..isa::microword::MICROSTORE_WORDS as u16)
        .filter(|&a| {
            program.image.get(usize::from(a)).is_some_and(|w| {
                let d = w.decode();
                d.seq == Instruction::CJP && d.cc == cc && d.pol == Polarity::FALSE && d.ba == a
            })
        })
        .collect()
}

/// Counts, for every iteration, the cycles the machine is busy: from the word after a wait for
/// the timer tick ([`wait_words`]) to the next such word, less the cycles spent waiting. The
/// set-up of a segment after the first takes an iteration of its own (after `seg_wait`, no
/// tracking), listed in `segment_changes`; the job load and the first segment's set-up before
/// the first iteration do not count. An iteration longer than the timer period shows as such:
/// the tick is already set when the next wait is reached.
///
/// It watches no cycle: the emulator stamps the entries and exits of the wait words
/// (`emu::Observer::marks`) without leaving its fast path or its native code; a wait lets go
/// into the word after it, so its exit is the next iteration's start.
#[derive(Debug, Clone, Default)]
pub struct IterationMeter {
    wait: Vec<bool>,
    marks: Vec<u16>,
    /// The word before `next_seg` (`seg_wait`): an iteration that leaves it changes segments.
    before_next_seg: u16,
    start: Option<u64>,
    /// The cycle the wait of the current iteration began (its entry into a wait word).
    wait_from: Option<u64>,
    changing: bool,
    /// Busy cycles of each iteration, in order.
    pub iterations: Vec<u64>,
    /// The iterations (indices into `iterations`) that went through `next_seg`: a segment
    /// change, with the next segment's set-up from the mailbox (or the job's end).
    pub segment_changes: Vec<usize>,
}

impl IterationMeter {
    /// A meter for the program's wait words.
    pub fn new(program: &Microprogram) -> Result<IterationMeter, HarnessError> {
        let words = isa::microword::MICROSTORE_WORDS;
        let mut wait = vec![false; words];
        let mut marks = Vec::new();
        for a in wait_words(program) {
            wait[usize::from(a)] = true;
            marks.push(a);
        }
        let next_seg = program.label("next_seg")? as usize;
        let before_next_seg = ((next_seg + words - 1) % words) as u16;
        marks.sort_unstable();
        marks.dedup();
        Ok(IterationMeter {
            wait,
            marks,
            before_next_seg,
            ..IterationMeter::default()
        })
    }

    /// Busy cycles of the iterations that did not change segments.
    pub fn tracking_iterations(&self) -> Vec<u64> {
        let mut change = self.segment_changes.iter().peekable();
        let mut out = Vec::with_capacity(self.iterations.len());
        for (i, &c) in self.iterations.iter().enumerate() {
            if change.peek() == Some(&&i) {
                change.next();
            } else {
                out.push(c);
            }
        }
        out
    }

    /// The most cycles any `window` successive iterations without a segment change take (a
    /// segment change happens at rest: no increment of the path is made across it).
    pub fn worst_window(&self, window: usize) -> u64 {
        let mut worst = 0;
        let mut from = 0;
        let mut ends: Vec<usize> = self.segment_changes.clone();
        ends.push(self.iterations.len());
        for end in ends {
            let run = &self.iterations[from..end];
            if !run.is_empty() {
                let w = window.min(run.len()).max(1);
                worst = run
                    .windows(w)
                    .map(|w| w.iter().sum::<u64>())
                    .fold(worst, u64::max);
            }
            from = end + 1;
        }
        worst
    }

    /// The most busy cycles of a segment change (0 without one).
    pub fn worst_segment_change(&self) -> u64 {
        self.segment_changes
            .iter()
            .map(|&i| self.iterations[i])
            .max()
            .unwrap_or(0)
    }

    fn push(&mut self, cycles: u64) {
        if self.changing {
            self.segment_changes.push(self.iterations.len());
        }
        self.iterations.push(cycles);
    }

    /// A mark event of a wait word (`Observer::mark`).
    #[inline]
    fn wait_event(&mut self, e: &emu::MarkEvent) {
        use emu::MarkKind::{Enter, Leave};
        if !self
            .wait
            .get(usize::from(e.address))
            .copied()
            .unwrap_or(false)
        {
            return;
        }
        match e.kind {
            Enter => self.wait_from = Some(e.cycle),
            // A wait lets go into the word after it: an iteration starts (and the one before it
            // ends) in this cycle. Entries and exits of the wait words alternate, so the
            // iteration was busy until its wait began (or, from a run that began waiting, until
            // now).
            Leave => {
                let busy_until = self.wait_from.take().unwrap_or(e.cycle);
                if let Some(start) = self.start {
                    self.push(busy_until - start);
                }
                // At next_seg (the word after seg_wait) an iteration of its own sets up the
                // next segment (or ends the job).
                self.changing = e.address == self.before_next_seg;
                self.start = Some(e.cycle);
            }
        }
    }
}

impl emu::Observer for IterationMeter {
    fn interest(&self, _cycle: u64) -> emu::Interest {
        emu::Interest::Idle { until: u64::MAX }
    }

    fn cycle(&mut self, _info: &emu::CycleInfo, _machine: &Machine) -> emu::Flow {
        emu::Flow::Continue
    }

    fn marks(&self) -> &[u16] {
        &self.marks
    }

    fn mark(&mut self, e: &emu::MarkEvent) {
        self.wait_event(e);
    }

    fn mark_events(&mut self, events: &[emu::MarkEvent]) {
        for e in events {
            self.wait_event(e);
        }
    }

    fn finish(&mut self, machine: &Machine) -> std::io::Result<()> {
        // The last iteration ends with the halt, whose cycle it counts.
        if machine.is_halted() {
            if let Some(start) = self.start.take() {
                let cycles = machine.cycles() - start;
                self.push(cycles);
            }
        }
        Ok(())
    }
}

/// The static worst case of one iteration from each of `starts`, the largest: cycles from the
/// wait word (its one cycle of leaving the wait counted) until the next wait word, a segment load
/// (`next_seg`) or a fault, over every path through the DDA, the ramp and both tracking bodies
/// (the Am2910 register holds `track_y`, as the job load leaves it). The wait's own loop is not
/// part of the iteration.
fn iteration_bound(program: &Microprogram, starts: &[u16]) -> Result<bound::Bound, String> {
    let s = &program.symbols;
    let mut ends = wait_words(program);
    for end in ["next_seg", "fault_limit", "fault_lost"] {
        ends.push(program.label(end).map_err(|e| e.to_string())? as u16);
    }
    let track_y = program.label("track_y").map_err(|e| e.to_string())? as u16;
    let mut worst: Option<bound::Bound> = None;
    for &from in starts {
        let mut q = bound::Query::new(from, from);
        q.to = ends.clone();
        q.loop_bounds = bound::LoopBound::from_labels(s);
        q.counter = Some(track_y);
        q.exclude.push(bound::Exclusion::Edge { from, to: from });
        let b = bound::analyze(&program.image, s, &q).map_err(|e| e.to_string())?;
        if worst
            .as_ref()
            .is_none_or(|w| b.worst_cycles > w.worst_cycles)
        {
            worst = Some(b);
        }
    }
    worst.ok_or_else(|| "the microprogram has no wait for the timer tick".to_string())
}

/// The wait words of the segment loops (all but the settle loop's `siter`).
fn segment_waits(program: &Microprogram) -> Result<Vec<u16>, String> {
    let siter = program.label("siter").map_err(|e| e.to_string())? as u16;
    Ok(wait_words(program)
        .into_iter()
        .filter(|&a| a != siter)
        .collect())
}

/// The static worst case of one iteration of a segment, over every wait word of the segment
/// loops and every path from it: cycles from the wait word (its one cycle of leaving the wait
/// counted) until the next wait word, a segment load (`next_seg`) or a fault, through the DDA,
/// the ramp and both tracking bodies (the Am2910 register holding `track_y`).
pub fn static_iteration_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    iteration_bound(program, &segment_waits(program)?)
}

/// Whether the wait word at `address` is in one of the arc loop's chains: the nearest global
/// label at or before it is a chain's `a_<plane>_<major><kind>` (`arc_loops`).
fn in_arc_chain(program: &Microprogram, address: u16) -> bool {
    program
        .symbols
        .labels()
        .into_iter()
        .rev()
        .find(|(a, name)| *a <= usize::from(address) && !name.contains('.'))
        .is_some_and(|(_, name)| name.starts_with("a_"))
}

/// The static worst case of one iteration of a line segment: as [`static_iteration_bound`] from
/// the line loop's wait words only (not the arc loop's chains).
pub fn static_line_iteration_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let starts: Vec<u16> = segment_waits(program)?
        .into_iter()
        .filter(|&a| !in_arc_chain(program, a))
        .collect();
    iteration_bound(program, &starts)
}

/// The static worst case of one iteration of an arc segment: as [`static_iteration_bound`] from
/// the arc loop's wait words only.
pub fn static_arc_iteration_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let starts: Vec<u16> = segment_waits(program)?
        .into_iter()
        .filter(|&a| in_arc_chain(program, a))
        .collect();
    iteration_bound(program, &starts)
}

/// The static worst case of a segment's set-up: from `next_seg` (the mailbox holding the whole
/// segment, as the host hands it over: every mailbox wait passes at once) to the first wait
/// word, through the command's dispatch, the set-up and the segment's first DDA work. The
/// set-up iteration (after `seg_wait`) is at most this plus the one cycle of leaving the wait.
pub fn static_setup_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let s = &program.symbols;
    let from = program.label("next_seg").map_err(|e| e.to_string())? as u16;
    let mut q = bound::Query::new(from, from);
    q.to = wait_words(program);
    for end in ["fault_limit", "fault_lost", "done"] {
        q.to.push(program.label(end).map_err(|e| e.to_string())? as u16);
    }
    q.loop_bounds = bound::LoopBound::from_labels(s);
    q.counter = Some(program.label("track_y").map_err(|e| e.to_string())? as u16);
    for poll in self_waits(program, isa::microword::Condition::MBOX) {
        q.exclude.push(bound::Exclusion::Edge {
            from: poll,
            to: poll,
        });
    }
    // The commands next_seg dispatches on, and the arc chains' entries seg_arc dispatches on.
    q.map_targets = ["seg_line", "seg_arc", "job_end"]
        .iter()
        .map(|l| program.label(l).map(|a| a as u16))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let chains: Vec<u16> = s
        .labels()
        .into_iter()
        .filter(|(_, name)| name.starts_with("a_") && name.ends_with(".go"))
        .map(|(a, _)| a as u16)
        .collect();
    // The JMAP list is one for every JMAP: leave out what each JMAP cannot take (next_seg's
    // takes a command, seg_arc's last word a chain entry).
    let commands = q.map_targets.clone();
    let jmap_after = |label: &str| -> Result<u16, String> {
        let at = program.label(label).map_err(|e| e.to_string())? as u16 + 1;
        let is_jmap = program
            .image
            .get(usize::from(at))
            .is_some_and(|w| w.decode().seq == isa::am2910::Instruction::JMAP);
        if is_jmap {
            Ok(at)
        } else {
            Err(format!(
                "the word after {label} is not the JMAP of its mailbox wait"
            ))
        }
    };
    let command_map = jmap_after("next_seg")?;
    let chain_map = jmap_after("seg_arc.v")?;
    for &c in &chains {
        q.exclude.push(bound::Exclusion::Edge {
            from: command_map,
            to: c,
        });
    }
    for &c in &commands {
        q.exclude.push(bound::Exclusion::Edge {
            from: chain_map,
            to: c,
        });
    }
    q.map_targets.extend(chains);
    bound::analyze(&program.image, s, &q).map_err(|e| e.to_string())
}

/// The static worst case of one settle iteration (tracking only), from `siter`.
pub fn static_settle_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let siter = program.label("siter").map_err(|e| e.to_string())? as u16;
    iteration_bound(program, &[siter])
}
