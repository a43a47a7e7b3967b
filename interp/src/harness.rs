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
    /// The microprogram does not do this kind of segment yet.
    #[error("job {job}: segment {segment}: arcs are not in the microprogram yet")]
    Arc {
        /// Job.
        job: String,
        /// Segment.
        segment: usize,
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
    let dda =
        JobDda::new(job, profile.dda_unit_mm(), profile.iteration_rate_hz as f64).map_err(|e| {
            HarnessError::Dda {
                job: job.name.clone(),
                segment: e.segment,
                message: e.source.to_string(),
            }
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
    for (index, segment) in dda.segments().iter().enumerate() {
        let f = segment.feed_registers();
        // Per world axis: the step sign the segment starts with (folded into W and FS).
        let sign: [i8; 3] = match segment.interpolator() {
            Dda::Line(line) => {
                w.push(seg_line);
                w.push(f.frn_max);
                w.push(f.dfrn);
                w.push(f.clocks_left);
                w.extend(line.ivp.map(|v| u32::from(v) << 16));
                line.sign
            }
            Dda::Arc(arc) => {
                w.push(seg_arc);
                w.push(f.frn_max);
                w.push(f.dfrn);
                w.push(f.clocks_left);
                w.extend(arc_words(arc).map_err(|message| HarnessError::Dda {
                    job: job.name.clone(),
                    segment: index,
                    message,
                })?);
                let mut sign = [0i8; 3];
                sign[arc.axes[0]] = arc.su;
                sign[arc.axes[1]] = arc.sv;
                sign
            }
        };
        // W = s * X: the reference coordinate times the axis's step sign (DDA units).
        w.extend((0..3).map(|k| (i32::from(sign[k]) * at[k]) as u32));
        w.extend((0..3).map(|k| (i32::from(sign[k]) * load.fine_step[k]) as u32));
        at = segment.end();
    }
    w.push(program.label("job_end")?);
    w.push(profile.settle_iterations);
    Ok(w)
}

/// The `seg_arc` words after the feed words, up to (not including) W and FS: PLANE, REMU, REMV,
/// IU, IV, DU, DV, EU, EV, CROSS, FIN, PAR (`microcode/README.md`). The step directions are
/// folded into the signs of DU/DV (what a step adds to the partner's integrand), EU/EV and W, FS.
fn arc_words(arc: &ArcRegisters) -> Result<[u32; 12], String> {
    let k = arc.shift + 16;
    let integrand = |c: i32| -> Result<u32, String> {
        let m = c.unsigned_abs() << arc.shift;
        if m > 0xFFFF {
            return Err(format!(
                "arc coordinate {c} too large for the 16-bit integrand (shift {})",
                arc.shift
            ));
        }
        Ok(m << 16)
    };
    let one = 1u32 << k;
    // +ONE while a step grows |c| (or c = 0), -ONE while it shrinks it.
    let grow = |c: i32, s: i8| {
        if c == 0 || s == 0 || c.signum() as i8 == s {
            one
        } else {
            one.wrapping_neg()
        }
    };
    let plane: i32 = match arc.axes[0] {
        0 => -1, // XY
        1 => 0,  // YZ
        _ => 1,  // ZX
    };
    let left = |s: i8, c: i32, end: i32| (i64::from(s) * (i64::from(end) - i64::from(c))) as u32;
    Ok([
        plane as u32,
        u32::from(arc.rem_u) << 16,
        u32::from(arc.rem_v) << 16,
        integrand(arc.v)?,
        integrand(arc.u)?,
        grow(arc.u, arc.su),
        grow(arc.v, arc.sv),
        left(arc.su, arc.u, arc.u_end),
        left(arc.sv, arc.v, arc.v_end),
        arc.crossings_left,
        u32::from(arc.final_quadrant),
        if arc.odd { u32::MAX } else { 1 },
    ])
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
}

/// Runs the job's words on a machine built for `model`'s profile.
pub fn run_words(
    program: &Microprogram,
    model: &Interpolator,
    words: Vec<u32>,
    max_cycles: u64,
    observer: &mut dyn emu::Observer,
) -> Result<MachineRun, HarnessError> {
    let config = MachineConfig {
        counts_per_turn: model.profile.counts_per_turn,
        clock_hz: u64::from(model.profile.clock_hz),
        ..MachineConfig::default()
    };
    let prog = Program::new(program.image.clone(), Some(program.symbols.clone()));
    let mut m = Machine::new(config, prog, Options { strict: true })
        .map_err(|e| HarnessError::Machine(e.to_string()))?;
    for t in model.tables.iter() {
        m.set_table(t.slot as usize, t.words.clone())
            .map_err(|e| HarnessError::Machine(e.to_string()))?;
    }
    let mut host = Recorder::new();
    host.queue(words);
    let started = std::time::Instant::now();
    let stop = m.run(&mut host, observer, RunLimits::until(max_cycles));
    observer
        .finish(&m)
        .map_err(|e| HarnessError::Machine(format!("observer: {e}")))?;
    let wall_seconds = started.elapsed().as_secs_f64();
    Ok(MachineRun {
        strobes: host.steps.iter().map(|e| (e.cycle, e.steps)).collect(),
        cycles: m.cycles(),
        stop: stop.reason,
        fault: m.fault_register(),
        outputs: host.outputs.clone(),
        wall_seconds,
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

/// Counts, for every iteration, the cycles the machine is busy: from the word after the wait for
/// the timer tick (`iter` or `siter`) to the next such word, less the cycles spent waiting. A
/// segment load at a segment's end counts to the iteration that ended it; the job load before the
/// first iteration does not count. An iteration longer than the timer period shows as such: the
/// tick is already set when the next wait is reached.
#[derive(Debug, Clone, Default)]
pub struct IterationMeter {
    wait_words: [u16; 2],
    busy: u64,
    started: bool,
    /// Busy cycles of each iteration, in order.
    pub iterations: Vec<u64>,
}

impl IterationMeter {
    /// A meter for a program whose wait words are at the labels `iter` and `siter`.
    pub fn new(program: &Microprogram) -> Result<IterationMeter, HarnessError> {
        let wait_words = [
            program.label("iter")? as u16,
            program.label("siter")? as u16,
        ];
        Ok(IterationMeter {
            wait_words,
            ..IterationMeter::default()
        })
    }
}

impl emu::Observer for IterationMeter {
    fn cycle(&mut self, info: &emu::CycleInfo, _machine: &Machine) -> emu::Flow {
        let a = info.address;
        if self.wait_words.contains(&a) {
            return emu::Flow::Continue;
        }
        if self.wait_words.iter().any(|&w| a == w + 1) {
            if self.started {
                self.iterations.push(self.busy);
            }
            self.started = true;
            self.busy = 0;
        }
        if self.started {
            self.busy += 1;
            if info.halted {
                self.iterations.push(self.busy);
                self.started = false;
            }
        }
        emu::Flow::Continue
    }
}

/// The static worst case of one iteration, from the control-flow graph: cycles from the tick
/// wait word (`iter`, its one cycle of leaving the wait counted) until the next wait word
/// (`iter`, `siter`), a segment load (`next_seg`) or a fault, over every path through the DDA,
/// the ramp and both tracking bodies. The wait's own loop is not part of the iteration.
pub fn static_iteration_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let s = &program.symbols;
    let mut q = bound::Query::between(s, "iter", "iter").map_err(|e| e.to_string())?;
    for end in ["siter", "next_seg", "fault_limit"] {
        q.to.push(program.label(end).map_err(|e| e.to_string())? as u16);
    }
    let q = q
        .exclude_edge(s, "iter", "iter")
        .map_err(|e| e.to_string())?;
    bound::analyze(&program.image, s, &q).map_err(|e| e.to_string())
}

/// The static worst case of one iteration of a line segment: as [`static_iteration_bound`] with
/// the arc DDA (`arc_clock`) excluded.
pub fn static_line_iteration_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let s = &program.symbols;
    let mut q = bound::Query::between(s, "iter", "iter").map_err(|e| e.to_string())?;
    for end in ["siter", "next_seg", "fault_limit"] {
        q.to.push(program.label(end).map_err(|e| e.to_string())? as u16);
    }
    let q = q
        .exclude_edge(s, "iter", "iter")
        .and_then(|q| q.exclude_word(s, "arc_clock"))
        .map_err(|e| e.to_string())?;
    bound::analyze(&program.image, s, &q).map_err(|e| e.to_string())
}

/// The static worst case of one settle iteration (tracking only), from `siter`.
pub fn static_settle_bound(program: &Microprogram) -> Result<bound::Bound, String> {
    let s = &program.symbols;
    let mut q = bound::Query::between(s, "siter", "siter").map_err(|e| e.to_string())?;
    for end in ["iter", "next_seg", "done", "fault_limit"] {
        q.to.push(program.label(end).map_err(|e| e.to_string())? as u16);
    }
    let q = q
        .exclude_edge(s, "siter", "siter")
        .map_err(|e| e.to_string())?;
    bound::analyze(&program.image, s, &q).map_err(|e| e.to_string())
}
