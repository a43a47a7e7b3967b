//! The tracking algorithm: every iteration each joint steps -1, 0 or +1 count, from sign tests
//! against the reference point of the DDA, with no inverse Jacobian.
//!
//! The six decisions (derivations in `docs/algorithm.md`), each `step = -lever * sign(E)`:
//!
//! | joint | E | lever = sign of dE/dtheta |
//! |---|---|---|
//! | theta3 | `HCR = CR^2 - GR^2` (reference minus arm, new - old convention) | `sign(ARM)`, `ARM = a2 s3 + a3 s34` |
//! | theta2 | `Z - Zref` | `sign(ZAM)`, `ZAM = r` (> 0 in range) |
//! | theta1 | `2X - 2Xref` when `\|s1\| > \|c1\|`, else `2Y - 2Yref` | `-sign(s1)`, resp. `sign(c1)` |
//! | theta4 | `2 S234 S5 - 2 az` | `+1` (`C234 S5 > 0` in range) |
//! | theta5 | `2 C5 - 2 SMC`, `SMC = S1 ax - C1 ay` | `-1` (`-S5 < 0`) |
//! | theta6 | `4 C6 - 4 CSC`, `CSC = C234 oz - S234 (C1 ox + S1 oy)` | `-1` (`-S6 < 0`) |
//!
//! All six use the same snapshot of the joint counters; the steps are applied together at the
//! strobe. Two forms share this interface ([`Tracker`]): [`FixedTracker`], the bit-exact golden
//! model of the microprogram (tables, index adder, wrap-around, step former), and
//! [`FloatTracker`], the same rules in f64. [`run_job`] runs a whole job through the DDA.

mod fixed;
mod float;
pub mod program;

pub use fixed::{FixedTracker, fixed_error_sign, switch_weights};
pub use float::{FloatTracker, elevation_weights, float_error_sign};

use crate::dda::{DdaError, PhasedDda};
use crate::job::Job;
use crate::kinematics::{Geometry, KinematicsError, Limits};
use crate::profile::{BandWord, Profile, ProfileError, Theta1Choice};
use crate::tables::{TableError, TableId, Tables};
use nalgebra::{Matrix3, Vector3};
use program::{CycleEstimate, IterationProgram, kreg};
use serde::Serialize;
use std::f64::consts::PI;

/// Which tracker runs a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Form {
    /// [`FloatTracker`].
    Float,
    /// [`FixedTracker`].
    Fixed,
}

impl Form {
    /// Both forms.
    pub const ALL: [Form; 2] = [Form::Float, Form::Fixed];

    /// Name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Form::Float => "float",
            Form::Fixed => "fixed",
        }
    }
}

/// The dead-band word of each joint's decision, theta1 first (as in [`IterationProgram`]).
pub const BAND_WORDS: [BandWord; 6] = [
    BandWord::Lateral,
    BandWord::Z,
    BandWord::Reach,
    BandWord::Orientation2,
    BandWord::Orientation2,
    BandWord::Orientation4,
];

/// The coordinate theta1 matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Axis {
    /// X (lever `-Y`).
    X,
    /// Y (lever `X`).
    Y,
}

/// The theta1 octant comparators of the angle unit, exact on the count `t1` in `0..n`:
/// (`|sin| > |cos|`, `sin < 0`, `cos < 0`).
#[inline]
pub fn comparators(t1: u32, n: u32) -> (bool, bool, bool) {
    let (t1, n) = (t1 as u64, n as u64);
    let m = t1 % (n / 2);
    let t1xy = 8 * m > n && 8 * m < 3 * n;
    let s1neg = 2 * t1 > n;
    let c1neg = 4 * t1 > n && 4 * t1 < 3 * n;
    (t1xy, s1neg, c1neg)
}

/// The six joint counters with their limit comparators.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AngleCounters {
    /// Counts per turn.
    pub n: u32,
    /// Counts in `0..n`.
    pub counts: [u32; 6],
    /// Lowest allowed signed count per joint.
    pub limit_lo: [i32; 6],
    /// Highest allowed signed count per joint.
    pub limit_hi: [i32; 6],
}

impl AngleCounters {
    /// Counters at the angles `q` (rad, rounded to the nearest count), limits from `limits`
    /// (open ranges, theta1, theta5 and theta6, exclude their end counts).
    pub fn new(q: &[f64; 6], n: u32, limits: &Limits) -> AngleCounters {
        let per_rad = n as f64 / (2.0 * PI);
        let counts = q.map(|a| ((a * per_rad).round() as i64).rem_euclid(n as i64) as u32);
        let mut limit_lo = [0; 6];
        let mut limit_hi = [0; 6];
        let half = (n / 2) as i32;
        for j in 0..6 {
            let open = matches!(j, 0 | 4 | 5);
            let lo = limits.joint_min[j] * per_rad;
            let hi = limits.joint_max[j] * per_rad;
            let mut l = lo.ceil();
            let mut h = hi.floor();
            if open && l == lo {
                l += 1.0;
            }
            if open && h == hi {
                h -= 1.0;
            }
            limit_lo[j] = (l as i32).max(-half + 1);
            limit_hi[j] = (h as i32).min(half);
        }
        AngleCounters {
            n,
            counts,
            limit_lo,
            limit_hi,
        }
    }

    /// A count as a signed angle in `(-n/2, n/2]`.
    #[inline]
    pub fn signed(&self, count: u32) -> i32 {
        if count > self.n / 2 {
            count as i32 - self.n as i32
        } else {
            count as i32
        }
    }

    /// All counts, signed.
    pub fn signed_counts(&self) -> [i32; 6] {
        self.counts.map(|c| self.signed(c))
    }

    /// Any joint outside its limits (the LIMIT condition).
    pub fn limit(&self) -> bool {
        (0..6).any(|j| {
            let a = self.signed(self.counts[j]);
            a < self.limit_lo[j] || a > self.limit_hi[j]
        })
    }

    /// The strobe: every counter counts its step, modulo n.
    pub fn apply(&mut self, steps: &[i8; 6]) {
        for (c, &s) in self.counts.iter_mut().zip(steps) {
            *c = match s {
                1 => {
                    if *c + 1 == self.n {
                        0
                    } else {
                        *c + 1
                    }
                }
                -1 => {
                    if *c == 0 {
                        self.n - 1
                    } else {
                        *c - 1
                    }
                }
                _ => *c,
            };
        }
    }
}

/// What the tracker gets each iteration from the DDA.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReferenceInput {
    /// The segment the DDA is on.
    pub segment: usize,
    /// The reference point after this iteration's DDA clock, DDA units.
    pub position: [i32; 3],
    /// A DDA clock ran this iteration.
    pub clock: bool,
    /// The DDA's steps this iteration (-1, 0, +1 per axis).
    pub steps: [i8; 3],
    /// `Some(axis)` when theta1 matches one axis for the whole segment (the paper's per-segment
    /// rule); `None` to choose per iteration from the comparators.
    pub theta1_axis: Option<Axis>,
}

/// The decision inputs E of one iteration, in the LSB of the fixed-point words.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Inputs {
    /// Exact words of the fixed-point tracker.
    Fixed([i32; 6]),
    /// The float tracker's values on the same scales.
    Float([f64; 6]),
}

impl Inputs {
    /// The values as f64 (exact for the fixed words).
    pub fn values(&self) -> [f64; 6] {
        match self {
            Inputs::Fixed(v) => v.map(f64::from),
            Inputs::Float(v) => *v,
        }
    }
}

/// One iteration, as the microprogram's trace must reproduce it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Record {
    /// Iteration index from the job start.
    pub iteration: u64,
    /// The segment the DDA is on.
    pub segment: usize,
    /// The reference point after this iteration's DDA clock, DDA units.
    pub reference: [i32; 3],
    /// A DDA clock ran this iteration.
    pub dda_clock: bool,
    /// The DDA's step per axis this iteration.
    pub reference_steps: [i8; 3],
    /// The joint counts the decisions read (before the strobe), signed.
    pub counts: [i32; 6],
    /// The decision inputs E, per joint.
    pub e: Inputs,
    /// The levers, per joint (+1 or -1).
    pub levers: [i8; 6],
    /// The step commands, per joint.
    pub steps: [i8; 6],
    /// The coordinate theta1 matched.
    pub theta1_axis: Axis,
    /// A joint was outside its limits (motion held from then on).
    pub fault: bool,
}

impl Record {
    /// The joint counts after the strobe.
    pub fn counts_after(&self) -> [i32; 6] {
        let mut c = self.counts;
        for (c, &s) in c.iter_mut().zip(&self.steps) {
            *c += s as i32;
        }
        c
    }
}

/// One tracking iteration, in either form.
pub trait Tracker {
    /// Runs one iteration on the reference `input`: the decisions on the current counters, then
    /// the strobe. Returns the iteration's record.
    fn iterate(&mut self, input: &ReferenceInput) -> Record;
    /// The joint counters, signed.
    fn counts(&self) -> [i32; 6];
}

/// The held tool orientation as the four angles the K registers are made of, rad:
/// `a = (cos psi cos alpha, cos psi sin alpha, sin psi)`,
/// `o = (cos chi cos beta, cos chi sin beta, sin chi)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrientationAngles {
    /// Azimuth of the approach vector.
    pub alpha: f64,
    /// Elevation of the approach vector.
    pub psi: f64,
    /// Azimuth of the orientation vector.
    pub beta: f64,
    /// Elevation of the orientation vector.
    pub chi: f64,
}

impl OrientationAngles {
    /// The angles of the rotation's columns o and a.
    pub fn of(rotation: &Matrix3<f64>) -> OrientationAngles {
        let o: Vector3<f64> = rotation.column(1).into_owned();
        let a: Vector3<f64> = rotation.column(2).into_owned();
        OrientationAngles {
            alpha: a.y.atan2(a.x),
            psi: a.z.clamp(-1.0, 1.0).asin(),
            beta: o.y.atan2(o.x),
            chi: o.z.clamp(-1.0, 1.0).asin(),
        }
    }
}

/// The machine state the host loads at job start (every word the microprogram starts from).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MachineLoad {
    /// Joint counters (the start pose rounded to counts) and limits.
    pub counters: AngleCounters,
    /// K0..K7, counts.
    pub k: [u32; 8],
    /// `CR^2 - (a1^2 + a2^2 + a3^2)` of the start reference, R^2 units, modulo 2^32.
    pub cr2m: i32,
    /// Twice the start reference, DDA units (XR2, YR2, ZR2).
    pub reference2: [i32; 3],
    /// X2F, Y2F, ZF: twice X and Y, and Z, of the start reference, fine units.
    pub fine: [i32; 3],
    /// What one DDA step adds to X2F, Y2F, ZF.
    pub fine_step: [i32; 3],
    /// `2 az = U2[psi]`.
    pub az2: i32,
    /// Dead band per joint, in the word of its decision.
    pub bands: [i32; 6],
}

impl MachineLoad {
    /// The load for a job starting at joints `q` (rad) and reference `start` (DDA units),
    /// holding `rotation`. Host arithmetic (f64) is allowed here; the iteration uses none.
    pub fn new(
        geometry: &Geometry,
        profile: &Profile,
        tables: &Tables,
        q: &[f64; 6],
        start: [i32; 3],
        rotation: &Matrix3<f64>,
    ) -> MachineLoad {
        let n = profile.counts_per_turn;
        let counters = AngleCounters::new(q, n, &Limits::PAPER);
        let count = |x: f64| ((x / profile.dtheta_rad()).round() as i64).rem_euclid(n as i64);
        let ang = OrientationAngles::of(rotation);
        let (alpha, psi, beta, chi) = (
            count(ang.alpha),
            count(ang.psi),
            count(ang.beta),
            count(ang.chi),
        );
        let wrap = |x: i64| x.rem_euclid(n as i64) as u32;
        let mut k = [0u32; 8];
        k[kreg::PSI_MINUS_ALPHA as usize] = wrap(psi - alpha);
        k[kreg::MINUS_ALPHA_MINUS_PSI as usize] = wrap(-alpha - psi);
        k[kreg::CHI_MINUS_BETA as usize] = wrap(chi - beta);
        k[kreg::MINUS_BETA_MINUS_CHI as usize] = wrap(-beta - chi);
        k[kreg::CHI as usize] = wrap(chi);
        let (a1, a2, a3) = (geometry.a1, geometry.a2, geometry.a3);
        let c0 = ((a1 * a1 + a2 * a2 + a3 * a3) / profile.r2_lsb_mm2()).round() as i64;
        let cr2: i64 = start.iter().map(|&x| (x as i64) * (x as i64)).sum();
        let shift = profile.position_fraction_bits - profile.dda_fraction_bits;
        let bands = BAND_WORDS.map(|w| profile.dead_band.lsb(w, profile));
        MachineLoad {
            counters,
            k,
            cr2m: (cr2 - c0) as i32,
            reference2: start.map(|x| 2 * x),
            fine: [
                start[0] << (shift + 1),
                start[1] << (shift + 1),
                start[2] << shift,
            ],
            fine_step: [1 << (shift + 1), 1 << (shift + 1), 1 << shift],
            az2: tables.lookup(TableId::U2, psi as u32),
            bands,
        }
    }
}

/// Why a job cannot be run at all (a refusal by the job checks is reported elsewhere).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// The profile is not usable.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// The tables cannot be built.
    #[error(transparent)]
    Tables(#[from] TableError),
    /// The start pose has no inverse kinematics solution.
    #[error("job {job}: start pose: {source}")]
    Start {
        /// Job name.
        job: String,
        /// The kinematics error.
        source: KinematicsError,
    },
    /// The profile asks for a rule only the float model has (`Profile::float_only`).
    #[error(
        "profile {0}: the azimuth and elevation rules (they need a multiplier) exist in the float model only"
    )]
    FloatOnly(String),
    /// The DDA refused a segment.
    #[error("job {job}: segment {segment}: {message}")]
    Dda {
        /// Job name.
        job: String,
        /// Segment index.
        segment: usize,
        /// The DDA's message.
        message: String,
    },
}

/// A whole job run: the records of every iteration.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// Job name.
    pub job: String,
    /// The profile it ran with.
    pub profile: Profile,
    /// The tracker form.
    pub form: Form,
    /// The start joint counts (the start pose rounded), signed.
    pub start_counts: [i32; 6],
    /// Iterations until the DDA finished the last segment (the settle period follows).
    pub path_iterations: u64,
    /// The cycle estimate of one iteration.
    pub cycles: CycleEstimate,
    /// One record per iteration.
    pub records: Vec<Record>,
}

/// A geometry, a profile and the tables built from them: what runs jobs.
#[derive(Debug, Clone)]
pub struct Interpolator {
    /// The arm.
    pub geometry: Geometry,
    /// The profile.
    pub profile: Profile,
    /// The table images.
    pub tables: Tables,
    /// The iteration program for those tables.
    pub program: IterationProgram,
}

impl Interpolator {
    /// Validates the profile and builds the tables.
    pub fn new(geometry: Geometry, profile: &Profile) -> Result<Interpolator, TrackError> {
        profile.validate()?;
        let tables = Tables::build(&geometry, profile)?;
        let program = IterationProgram::with_switch(
            &tables,
            profile.theta2_lever,
            profile.theta2_band,
            profile.elevation_switch,
        );
        Ok(Interpolator {
            geometry,
            profile: profile.clone(),
            tables,
            program,
        })
    }

    /// The same arm and tables with another theta1 choice (the tables do not depend on it).
    pub fn with_theta1(&self, choice: Theta1Choice) -> Interpolator {
        let mut i = self.clone();
        i.profile.theta1_choice = choice;
        i
    }

    /// Runs `job` in `form` from its start pose (inverse kinematics, rounded to counts) through
    /// every segment, then `settle_iterations` more. Does not check the job (see
    /// [`crate::job`]): a job the checks refuse runs as far as it goes.
    pub fn run(&self, job: &Job, form: Form) -> Result<Run, TrackError> {
        let q = job
            .start_joints(&self.geometry)
            .map_err(|source| TrackError::Start {
                job: job.name.clone(),
                source,
            })?;
        let unit = self.profile.dda_unit_mm();
        let rate = f64::from(self.profile.iteration_rate_hz);
        let dda_error = |segment: usize, e: DdaError| TrackError::Dda {
            job: job.name.clone(),
            segment,
            message: e.to_string(),
        };
        let mut dda = PhasedDda::new(job, unit, rate, self.profile.dda_phases)
            .map_err(|e| dda_error(e.segment, e.source))?;
        let start = dda.position();
        let load = MachineLoad::new(
            &self.geometry,
            &self.profile,
            &self.tables,
            &q,
            start,
            &job.orientation,
        );
        let rotation = job.orientation;
        if form == Form::Fixed && self.profile.float_only() {
            return Err(TrackError::FloatOnly(self.profile.name.clone()));
        }
        let mut tracker: Box<dyn Tracker + '_> = match form {
            Form::Fixed => Box::new(
                FixedTracker::new(&self.tables, &self.program, &load)
                    .with_lost_limits(self.profile.lost_limits()),
            ),
            Form::Float => Box::new(FloatTracker::new(
                self.geometry,
                &self.profile,
                load.counters.clone(),
                rotation.column(2).into_owned(),
                rotation.column(1).into_owned(),
            )),
        };
        let axes = segment_axes(job);
        let theta1_axis = |segment: usize| match self.profile.theta1_choice {
            Theta1Choice::PerIteration => None,
            Theta1Choice::PerSegment => axes.get(segment).copied(),
        };
        let mut records = Vec::new();
        loop {
            let out = dda.iterate();
            let input = ReferenceInput {
                segment: out.segment,
                position: dda.position(),
                clock: out.output.clock,
                steps: out.output.steps,
                theta1_axis: theta1_axis(out.segment),
            };
            records.push(tracker.iterate(&input));
            if out.output.done {
                break;
            }
        }
        let position = dda.position();
        let path_iterations = records.len() as u64;
        let last = job.segments.len().saturating_sub(1);
        for _ in 0..self.profile.settle_iterations {
            let input = ReferenceInput {
                segment: last,
                position,
                clock: false,
                steps: [0; 3],
                theta1_axis: theta1_axis(last),
            };
            records.push(tracker.iterate(&input));
        }
        Ok(Run {
            job: job.name.clone(),
            profile: self.profile.clone(),
            form,
            start_counts: load.counters.signed_counts(),
            path_iterations,
            cycles: self.program.cycles(&self.profile),
            records,
        })
    }
}

/// The paper's once-per-segment theta1 choice: X when `IVPX >= IVPY` (for an arc, of its chord;
/// a full circle takes X).
pub fn segment_axes(job: &Job) -> Vec<Axis> {
    let mut from = job.start;
    job.segments
        .iter()
        .map(|s| {
            let end = s.end();
            let (ivpx, ivpy) = ((end.x - from.x).abs(), (end.y - from.y).abs());
            from = end;
            if ivpx >= ivpy { Axis::X } else { Axis::Y }
        })
        .collect()
}

/// Runs `job` on the paper's arm with `profile` in `form` (builds the tables; to run many jobs,
/// build an [`Interpolator`] once).
pub fn run_job(job: &Job, profile: &Profile, form: Form) -> Result<Run, TrackError> {
    Interpolator::new(Geometry::PAPER, profile)?.run(job, form)
}
