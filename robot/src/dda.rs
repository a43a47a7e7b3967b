//! Koren's DDA interpolators (*Computer Control of Manufacturing Systems*, 1983): 3-D lines and
//! 2-D circular arcs in integer position units, paced per tracking iteration by a feed-rate
//! accumulator with a trapezoidal ramp.
//!
//! # Units and rounding
//!
//! Positions are `i32` counts of the unit (`unit_mm`, e.g. 0.1 or 0.05 mm). Points given in mm
//! (segment ends, arc centers) are rounded to the nearest unit (`f64::round`: halves away from
//! zero). A segment starts at the position in units where the previous one ended, so rounding
//! never accumulates along a job.
//!
//! # Setup and iteration
//!
//! [`Dda::new`] computes, once per segment, the integer register contents listed below (on the
//! host, in `f64`, each rounded once; a microprogram is given the same integers). After that,
//! [`Dda::iterate`] uses integer adds, subtracts and compares only, in the widths stated, so a
//! microprogram can reproduce it bit for bit. One call is one tracking iteration.
//!
//! ## Feed-rate accumulator and ramp (every iteration)
//!
//! | register      | width | meaning |
//! |---------------|-------|---------|
//! | `fa`          | u32   | feed-rate accumulator; its carry out is a DDA clock |
//! | `frn`         | u32   | feed-rate number: DDA clocks per iteration times 2^32 |
//! | `frn_max`     | u32   | cruise value: `feed / (iteration rate * mm per clock) * 2^32` |
//! | `dfrn`        | u32   | ramp step per iteration: `accel / (rate^2 * mm per clock) * 2^32` (>= 1) |
//! | `frn_floor`   | u32   | lowest `frn` while decelerating: the `frn` of the first DDA clock of the segment |
//! | `ramp_clocks` | u32   | DDA clocks run while accelerating |
//! | `clocks_left` | u32   | DDA clocks to the end (exact, for a line and for an arc) |
//!
//! Each iteration, in this order:
//! 1. if not decelerating and `clocks_left <= ramp_clocks` (a 32-bit compare): decelerate from
//!    now on. The clocks spent accelerating from rest are the clocks needed to stop again, so
//!    deceleration starts from the remaining distance; on a short segment it starts half way.
//! 2. accelerating: `frn += dfrn`, and at `frn >= frn_max` set `frn = frn_max`, cruise;
//!    decelerating: `frn -= dfrn`, not below `frn_floor` (so the last clock comes at the speed of
//!    the first, not after an endless crawl).
//! 3. `fa += frn` (32-bit add). A carry out runs one DDA clock: `clocks_left -= 1`, and while
//!    accelerating `ramp_clocks += 1` (the first clock also loads `frn_floor = frn`).
//!
//! Since `frn < 2^32` there is at most one DDA clock per iteration, and each clock steps each axis
//! at most once, so the reference moves at most one unit per axis per iteration. A DDA clock
//! advances the path by at least one unit on a line and by `R / (ceil(R) + 1)`, at least 0.8
//! units, on an arc of radius R (see below), so the highest feed is at least `0.8 unit * rate`;
//! a higher feed is refused ([`DdaError::FeedTooHigh`] names the highest for the segment).
//!
//! ## Line (per DDA clock)
//!
//! `IVPk = |Xe_k - Xs_k|` (units) and the modulus `M = max IVP` (`M <= 65535`): a DDA whose
//! registers count modulo `M` rather than modulo a power of two, so the dominant axis steps on
//! every clock and the line takes exactly `M` clocks. The remainders `rem_k` (u32) start half
//! loaded, `floor(M / 2)`. Each clock, per axis: with `d_k = M - IVPk` (a constant), if
//! `rem_k >= d_k` (the carry of the 32-bit subtract `rem_k - d_k`) the axis steps by
//! `sign(Xe_k - Xs_k)` and `rem_k -= d_k`, else `rem_k += IVPk`. So `rem_k` stays in `0..M`
//! and after `m` clocks the axis has made `floor((floor(M / 2) + m IVPk) / M)` steps: within half
//! a unit of the ideal line `m / M` of the way along, and exactly `IVPk` at the end.
//! A clock advances the path by `length / M`, one to `sqrt 3` units.

//! ## Arc (per DDA clock)
//!
//! In-plane coordinates relative to the center, `(u, v)` (i32): (x, y) for XY, (y, z) for YZ,
//! (z, x) for ZX; counter-clockwise is from u towards v, seen from the plane's positive normal,
//! so the motion is along `(-v, u)` (clockwise: `(v, -u)`). The interpolator is the midpoint
//! circle rule (Bresenham's, as a DDA clocked like the line's): it keeps the lattice point on
//! the circle `u^2 + v^2 = R^2`, `R^2` the start's, by the error `F = u^2 + v^2 - R^2` (i32, 0 at
//! the start). Each axis has a direction `s` (+1 or -1, the sign of its motion) and the
//! register `K = s * coordinate`, so that a step adds `2K + 1` to F and then 1 to K, for either
//! sign (the line's sign-free `2W + 1`). The *major* axis is the one moving faster: the one with
//! the smaller |coordinate| (on a tie, the one moving towards 0).
//!
//! Each DDA clock first runs the pacing integrator: a move of the point (below) takes it
//! `R / |minor|` units along the circle, so it must come on a fraction `|minor| / P` of the
//! clocks, `P = ceil(R) + 1` the modulus (above every |minor|, so at most one move a clock). As
//! the line's axes: with `d = P - |minor|`, if `acc >= d` then `acc -= d` and the point moves,
//! else `acc += |minor|` (`acc` starts at `floor(P / 2)`). Every DDA clock is then `R / P`
//! units of path, at least 0.8 units, and the speed along the arc is the feed, not the feed
//! scaled by the direction. A move of the point:
//! 1. the major axis steps: `F += 2 K_maj + 1`, `K_maj += 1`;
//! 2. the minor axis steps when that makes |F| smaller: for a step that adds `G = 2 K_min + 1`
//!    (odd, never 0) that is when `G` and `2F + G` have opposite signs, i.e. when
//!    `F + K_min >= 0` and `K_min >= 0` differ (the registers' own sign tests). A step is
//!    `F += 2 K_min + 1`, `K_min += 1`;
//! 3. the octant: the major and minor K have opposite signs, so an octant is either *toward*
//!    (the major axis moving towards 0, `K_maj < 0`) or *away* (`K_maj >= 0`). In a toward octant,
//!    when `K_maj` reaches 0 (the major coordinate is 0, the minor at its extreme) the minor axis
//!    reverses (`s_min`, `K_min` negated) and the octant is away; in an away octant, when
//!    `K_maj + K_min > 0` (|major| > |minor|, past the diagonal) the axes swap roles and the
//!    octant is toward.
//!
//! The major axis steps on every move, so a move advances the point by one to `sqrt 2` units
//! and the lattice stays within about half a unit of the circle (|F| at most about R). The arc
//! runs exactly `clocks_left` DDA clocks, which the host counts at set-up by running the rule:
//! the clock of the move to the point, of those within an eighth of a turn of the end (the swept
//! angle in `(0, 2 pi]`, a full circle when the end equals the start), nearest the end (the
//! first on a tie). The arc ends there, within a unit of its end when the end is on the circle;
//! the next segment starts there ([`Dda::end`]). A radius below [`ARC_MIN_RADIUS`] units is
//! refused.

use crate::job::{Direction, Job, Plane, Segment, SegmentSpec};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// `2^32`: the feed-rate accumulator's capacity (one DDA clock per iteration at this `frn`).
pub const FA_CAPACITY: f64 = 4_294_967_296.0;

/// The least arc radius, units: below it an octant holds too few lattice points for the rule's
/// sign invariants (the minor K never 0), and a DDA clock is at least 0.8 units from it.
pub const ARC_MIN_RADIUS: u32 = 4;

/// How far, in units, an arc's end may be off the plane through its start: an arc before it in
/// another plane ends within a unit of its end ([`Dda::end`]), and the end rounds to the grid.
/// The arc runs in the start's plane.
pub const ARC_PLANE_SLACK: u32 = 2;

/// The largest |coordinate| of an arc relative to its center, units (keeps F and K in range).
pub const ARC_MAX_RADIUS: u32 = 65_000;

/// What one iteration did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DdaOutput {
    /// A DDA clock ran in this iteration.
    pub clock: bool,
    /// Steps on x, y, z: each -1, 0 or +1.
    pub steps: [i8; 3],
    /// The end point has been reached (true from the iteration of the last step on).
    pub done: bool,
}

/// Phase of the ramp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RampPhase {
    /// Accelerating from rest.
    Accelerate,
    /// At `frn_max`.
    Cruise,
    /// Decelerating towards the end.
    Decelerate,
}

/// The feed-rate accumulator and ramp registers (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeedRegisters {
    /// Feed-rate accumulator.
    pub fa: u32,
    /// Current feed-rate number (clocks per iteration times 2^32).
    pub frn: u32,
    /// Cruise feed-rate number.
    pub frn_max: u32,
    /// Ramp step per iteration.
    pub dfrn: u32,
    /// Lowest feed-rate number while decelerating.
    pub frn_floor: u32,
    /// DDA clocks run while accelerating.
    pub ramp_clocks: u32,
    /// DDA clocks left to the end.
    pub clocks_left: u32,
    /// Ramp phase.
    pub phase: RampPhase,
}

/// The line interpolator's registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineRegisters {
    /// Integrands `IVPk = |Xe_k - Xs_k|`, units.
    pub ivp: [u32; 3],
    /// The modulus `M = max IVPk`: the line's clocks.
    pub modulus: u32,
    /// Remainders, `0..M`.
    pub rem: [u32; 3],
    /// Step sign per axis (-1, 0, +1).
    pub sign: [i8; 3],
}

/// The arc interpolator's registers (the midpoint rule of the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArcRegisters {
    /// World axis index of u, v and the normal.
    pub axes: [usize; 3],
    /// u, relative to the center.
    pub u: i32,
    /// v, relative to the center.
    pub v: i32,
    /// Direction of u's motion, -1 or +1.
    pub su: i8,
    /// Direction of v's motion, -1 or +1.
    pub sv: i8,
    /// `su * u`.
    pub ku: i32,
    /// `sv * v`.
    pub kv: i32,
    /// The error `u^2 + v^2 - R^2`.
    pub f: i32,
    /// u is the major axis (else v).
    pub u_major: bool,
    /// A toward octant (the major axis moving towards 0), else away.
    pub toward: bool,
    /// The pacing integrator's modulus `ceil(R) + 1` (above every |minor coordinate|).
    pub modulus: u32,
    /// The pacing integrator's remainder, `0..modulus`.
    pub acc: u32,
    /// Counter-clockwise.
    pub ccw: bool,
}

/// The interpolator of one segment's kind.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Interpolator {
    /// 3-D line.
    Line(LineRegisters),
    /// 2-D arc.
    Arc(ArcRegisters),
}

/// Why a DDA cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DdaError {
    /// The unit or the iteration rate is not a positive number.
    #[error("unit ({unit_mm} mm) and iteration rate ({rate_hz} Hz) must be positive")]
    BadParameters {
        /// Unit, mm.
        unit_mm: f64,
        /// Iterations per second.
        rate_hz: f64,
    },
    /// Feed or acceleration not a positive number.
    #[error("feed ({feed_mm_s} mm/s) and acceleration ({accel_mm_s2} mm/s^2) must be positive")]
    BadFeed {
        /// Feed, mm/s.
        feed_mm_s: f64,
        /// Acceleration, mm/s^2.
        accel_mm_s2: f64,
    },
    /// The segment is shorter than one unit (after rounding to units).
    #[error("segment has zero length in units")]
    ZeroLength,
    /// The segment (or the arc radius) is too long for the 16-bit registers.
    #[error("segment too long for the DDA: {units} units on one axis, at most 65535 (split it)")]
    TooLong {
        /// The offending count, units.
        units: i64,
    },
    /// An arc's radius below [`ARC_MIN_RADIUS`] units.
    #[error("arc radius {radius_units:.2} units is below the least of {ARC_MIN_RADIUS} units")]
    ArcTooSmall {
        /// The start's distance from the center, units.
        radius_units: f64,
    },
    /// A point lies outside the i32 range of units.
    #[error("point outside the range of positions in units")]
    OutOfRange,
    /// The arc's end is off its plane (its normal coordinate differs from the start's by more
    /// than [`ARC_PLANE_SLACK`]).
    #[error("arc end leaves the plane: normal coordinate {end} units, start {start}")]
    ArcNotInPlane {
        /// Start's normal coordinate, units.
        start: i32,
        /// End's normal coordinate, units.
        end: i32,
    },
    /// The feed needs more than one DDA clock per iteration.
    #[error(
        "feed {feed_mm_s} mm/s needs more than one DDA clock per iteration: at most {max_mm_s:.1} mm/s at this unit and iteration rate"
    )]
    FeedTooHigh {
        /// Requested feed, mm/s.
        feed_mm_s: f64,
        /// Highest feed, mm/s.
        max_mm_s: f64,
    },
}

/// A point in mm to units, rounded to the nearest unit.
pub fn to_units(p: &Vector3<f64>, unit_mm: f64) -> Result<[i32; 3], DdaError> {
    let mut out = [0i32; 3];
    for (k, slot) in out.iter_mut().enumerate() {
        let x = (p[k] / unit_mm).round();
        if !x.is_finite() || x.abs() > f64::from(i32::MAX) {
            return Err(DdaError::OutOfRange);
        }
        *slot = x as i32;
    }
    Ok(out)
}

/// A point in units to mm.
pub fn to_mm(p: [i32; 3], unit_mm: f64) -> Vector3<f64> {
    Vector3::new(
        f64::from(p[0]) * unit_mm,
        f64::from(p[1]) * unit_mm,
        f64::from(p[2]) * unit_mm,
    )
}

/// World axis indices (u, v, normal) of a plane.
pub fn plane_axes(plane: Plane) -> [usize; 3] {
    plane.axes()
}

/// Angle swept from `s` to `e` in `direction`, in (0, 2 pi]; `2 pi` when they are equal.
fn sweep(s: (i32, i32), e: (i32, i32), direction: Direction) -> f64 {
    let a_s = f64::from(s.1).atan2(f64::from(s.0));
    let a_e = f64::from(e.1).atan2(f64::from(e.0));
    let d = match direction {
        Direction::Ccw => (a_e - a_s).rem_euclid(2.0 * PI),
        Direction::Cw => (a_s - a_e).rem_euclid(2.0 * PI),
    };
    if s == e || d == 0.0 { 2.0 * PI } else { d }
}

/// A DDA for one segment, clocked once per tracking iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Dda {
    feed: FeedRegisters,
    interpolator: Interpolator,
    position: [i32; 3],
    end: [i32; 3],
    done: bool,
    clocks: u64,
    iterations: u64,
    steps_taken: [u64; 3],
    mm_per_clock: f64,
    iteration_rate_hz: f64,
    unit_mm: f64,
}

impl Dda {
    /// Sets up the DDA for `segment`, starting at `start` (units); `unit_mm` is the size of a
    /// unit, `iteration_rate_hz` the tracking iterations per second.
    pub fn new(
        segment: &SegmentSpec,
        start: [i32; 3],
        unit_mm: f64,
        iteration_rate_hz: f64,
    ) -> Result<Dda, DdaError> {
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if !(positive(unit_mm) && positive(iteration_rate_hz)) {
            return Err(DdaError::BadParameters {
                unit_mm,
                rate_hz: iteration_rate_hz,
            });
        }
        let (feed_mm_s, accel_mm_s2) = (segment.feed_mm_s, segment.accel_mm_s2);
        if !(positive(feed_mm_s) && positive(accel_mm_s2)) {
            return Err(DdaError::BadFeed {
                feed_mm_s,
                accel_mm_s2,
            });
        }
        let (interpolator, end, units_per_clock, total_clocks) = match &segment.kind {
            Segment::Line { end } => {
                let end = to_units(end, unit_mm)?;
                let mut ivp_units = [0u32; 3];
                let mut sign = [0i8; 3];
                let mut length2 = 0.0;
                for k in 0..3 {
                    let d = i64::from(end[k]) - i64::from(start[k]);
                    if d.abs() > 65_535 {
                        return Err(DdaError::TooLong { units: d.abs() });
                    }
                    ivp_units[k] = d.unsigned_abs() as u32;
                    sign[k] = d.signum() as i8;
                    length2 += (d * d) as f64;
                }
                let modulus = ivp_units.iter().copied().max().unwrap_or(0);
                if modulus == 0 {
                    return Err(DdaError::ZeroLength);
                }
                let line = LineRegisters {
                    ivp: ivp_units,
                    modulus,
                    rem: [modulus / 2; 3],
                    sign,
                };
                (
                    Interpolator::Line(line),
                    end,
                    length2.sqrt() / f64::from(modulus),
                    modulus,
                )
            }
            Segment::Arc {
                plane,
                center,
                end,
                direction,
            } => {
                let axes = plane_axes(*plane);
                let [iu, iv, inormal] = axes;
                let end = to_units(end, unit_mm)?;
                let center = to_units(center, unit_mm)?;
                // The arc runs in the plane through its start: a start a unit off the job's plane
                // (the lattice end of an arc before, in another plane) still takes its end.
                if (i64::from(end[inormal]) - i64::from(start[inormal])).abs()
                    > i64::from(ARC_PLANE_SLACK)
                {
                    return Err(DdaError::ArcNotInPlane {
                        start: start[inormal],
                        end: end[inormal],
                    });
                }
                let rel = |p: &[i32; 3]| -> Result<(i32, i32), DdaError> {
                    let u = i64::from(p[iu]) - i64::from(center[iu]);
                    let v = i64::from(p[iv]) - i64::from(center[iv]);
                    let max = i64::from(ARC_MAX_RADIUS);
                    if u.abs() > max || v.abs() > max {
                        return Err(DdaError::TooLong {
                            units: u.abs().max(v.abs()),
                        });
                    }
                    Ok((u as i32, v as i32))
                };
                let s = rel(&start)?;
                let e = rel(&end)?;
                let radius = f64::from(s.0).hypot(f64::from(s.1));
                if radius < f64::from(ARC_MIN_RADIUS) {
                    return Err(DdaError::ArcTooSmall {
                        radius_units: radius,
                    });
                }
                let ccw = *direction == Direction::Ccw;
                let arc = ArcRegisters::new(axes, s, ccw);
                let (clocks, lattice_end, swept) = arc_clocks(arc, e, sweep(s, e, *direction));
                let mut end = start;
                end[iu] = center[iu] + lattice_end.0;
                end[iv] = center[iv] + lattice_end.1;
                (
                    Interpolator::Arc(arc),
                    end,
                    radius * swept / f64::from(clocks),
                    clocks,
                )
            }
        };
        let mm_per_clock = units_per_clock * unit_mm;
        let frn_max_f = feed_mm_s / (iteration_rate_hz * mm_per_clock) * FA_CAPACITY;
        let frn_max_f = frn_max_f.round();
        if frn_max_f > f64::from(u32::MAX) {
            return Err(DdaError::FeedTooHigh {
                feed_mm_s,
                max_mm_s: iteration_rate_hz * mm_per_clock * f64::from(u32::MAX) / FA_CAPACITY,
            });
        }
        let frn_max = (frn_max_f as u32).max(1);
        let dfrn_f = (accel_mm_s2 / (iteration_rate_hz * iteration_rate_hz * mm_per_clock)
            * FA_CAPACITY)
            .round();
        let dfrn = dfrn_f.clamp(1.0, f64::from(u32::MAX)) as u32;
        let feed = FeedRegisters {
            fa: 0,
            frn: 0,
            frn_max,
            dfrn,
            frn_floor: dfrn.min(frn_max),
            ramp_clocks: 0,
            clocks_left: total_clocks,
            phase: RampPhase::Accelerate,
        };
        Ok(Dda {
            feed,
            interpolator,
            position: start,
            end,
            done: false,
            clocks: 0,
            iterations: 0,
            steps_taken: [0; 3],
            mm_per_clock,
            iteration_rate_hz,
            unit_mm,
        })
    }

    /// One tracking iteration: runs the ramp and the feed-rate accumulator and, on its carry, one
    /// DDA clock.
    pub fn iterate(&mut self) -> DdaOutput {
        if self.done {
            return DdaOutput {
                clock: false,
                steps: [0; 3],
                done: true,
            };
        }
        self.iterations += 1;
        let f = &mut self.feed;
        if f.phase != RampPhase::Decelerate && f.clocks_left <= f.ramp_clocks {
            f.phase = RampPhase::Decelerate;
        }
        match f.phase {
            RampPhase::Accelerate => {
                f.frn = f.frn.saturating_add(f.dfrn);
                if f.frn >= f.frn_max {
                    f.frn = f.frn_max;
                    f.phase = RampPhase::Cruise;
                }
            }
            RampPhase::Cruise => {}
            RampPhase::Decelerate => {
                f.frn = f.frn.saturating_sub(f.dfrn).max(f.frn_floor);
            }
        }
        let (fa, carry) = f.fa.overflowing_add(f.frn);
        f.fa = fa;
        if !carry {
            return DdaOutput {
                clock: false,
                steps: [0; 3],
                done: false,
            };
        }
        if self.clocks == 0 {
            f.frn_floor = f.frn;
        }
        f.clocks_left = f.clocks_left.saturating_sub(1);
        if f.phase == RampPhase::Accelerate {
            f.ramp_clocks += 1;
        }
        self.clocks += 1;
        let steps = match &mut self.interpolator {
            Interpolator::Line(line) => {
                let mut steps = [0i8; 3];
                for (k, step) in steps.iter_mut().enumerate() {
                    let d = line.modulus - line.ivp[k];
                    if line.rem[k] >= d {
                        line.rem[k] -= d;
                        *step = line.sign[k];
                    } else {
                        line.rem[k] += line.ivp[k];
                    }
                }
                steps
            }
            Interpolator::Arc(arc) => arc.clock(),
        };
        let finished = f.clocks_left == 0;
        for (k, &step) in steps.iter().enumerate() {
            self.position[k] += i32::from(step);
            self.steps_taken[k] += u64::from(step != 0);
        }
        if finished {
            self.done = true;
            debug_assert_eq!(self.position, self.end);
        }
        DdaOutput {
            clock: true,
            steps,
            done: self.done,
        }
    }

    /// Current reference position, units.
    pub fn position(&self) -> [i32; 3] {
        self.position
    }

    /// End point, units: a line's end rounded to the unit grid; an arc's lattice point nearest
    /// its end (see the module docs), where the next segment starts.
    pub fn end(&self) -> [i32; 3] {
        self.end
    }

    /// The end has been reached.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// DDA clocks run so far.
    pub fn clocks(&self) -> u64 {
        self.clocks
    }

    /// Iterations run so far (calls to [`Dda::iterate`] before the end).
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// Unit steps made so far on x, y, z.
    pub fn steps_taken(&self) -> [u64; 3] {
        self.steps_taken
    }

    /// The feed-rate and ramp registers.
    pub fn feed_registers(&self) -> &FeedRegisters {
        &self.feed
    }

    /// The interpolator's registers.
    pub fn interpolator(&self) -> &Interpolator {
        &self.interpolator
    }

    /// Mean path advance per DDA clock, mm (line: length / M; arc: the swept arc / its clocks).
    pub fn mm_per_clock(&self) -> f64 {
        self.mm_per_clock
    }

    /// The path speed the current `frn` stands for, mm/s.
    pub fn speed_mm_s(&self) -> f64 {
        f64::from(self.feed.frn) / FA_CAPACITY * self.mm_per_clock * self.iteration_rate_hz
    }

    /// The unit, mm.
    pub fn unit_mm(&self) -> f64 {
        self.unit_mm
    }
}

impl ArcRegisters {
    /// The registers at `s` (relative to the center, |s| >= [`ARC_MIN_RADIUS`]), F = 0.
    fn new(axes: [usize; 3], s: (i32, i32), ccw: bool) -> ArcRegisters {
        let (u, v) = s;
        let sign = |x: i32| if x < 0 { -1 } else { 1 };
        // The motion is along (-v, u) counter-clockwise, (v, -u) clockwise; on an axis, the
        // coordinate at its extreme moves towards 0 next.
        let (su, sv) = if ccw {
            (
                if v != 0 { -sign(v) } else { -sign(u) },
                if u != 0 { sign(u) } else { -sign(v) },
            )
        } else {
            (
                if v != 0 { sign(v) } else { -sign(u) },
                if u != 0 { -sign(u) } else { -sign(v) },
            )
        };
        let (ku, kv) = (i32::from(su) * u, i32::from(sv) * v);
        let u_major = u.abs() < v.abs() || (u.abs() == v.abs() && ku < 0);
        let k_major = if u_major { ku } else { kv };
        let modulus = f64::from(u).hypot(f64::from(v)).ceil() as u32 + 1;
        ArcRegisters {
            axes,
            u,
            v,
            su,
            sv,
            ku,
            kv,
            f: 0,
            u_major,
            toward: k_major < 0,
            modulus,
            acc: modulus / 2,
            ccw,
        }
    }

    /// |minor coordinate|: the pacing integrator's integrand.
    pub fn minor_magnitude(&self) -> u32 {
        if self.u_major {
            self.kv.unsigned_abs()
        } else {
            self.ku.unsigned_abs()
        }
    }

    /// World axis of the major axis: the one that steps first (and on every clock).
    pub fn major_axis(&self) -> usize {
        if self.u_major {
            self.axes[0]
        } else {
            self.axes[1]
        }
    }

    /// World axis of the minor axis.
    pub fn minor_axis(&self) -> usize {
        if self.u_major {
            self.axes[1]
        } else {
            self.axes[0]
        }
    }

    /// One step of u (`true`) or v in its direction.
    fn step(&mut self, is_u: bool) {
        let (c, s, k) = if is_u {
            (&mut self.u, self.su, &mut self.ku)
        } else {
            (&mut self.v, self.sv, &mut self.kv)
        };
        *c += i32::from(s);
        self.f = self.f.wrapping_add(k.wrapping_mul(2).wrapping_add(1));
        *k += 1;
    }

    /// One DDA clock; returns the world-axis steps. The pacing integrator runs first: a point
    /// clock moves the point `R / |minor|` units along the circle, so it runs on a fraction
    /// `|minor| / modulus` of the DDA clocks (`acc >= modulus - |minor|`: `acc` less that; else
    /// `acc += |minor|`), and every DDA clock is `R / modulus` units of path.
    fn clock(&mut self) -> [i8; 3] {
        let minor = self.minor_magnitude();
        let d = self.modulus - minor;
        if self.acc < d {
            self.acc += minor;
            return [0; 3];
        }
        self.acc -= d;
        let mut steps = [0i8; 3];
        let major = self.u_major;
        self.step(major);
        steps[self.major_axis()] = if major { self.su } else { self.sv };
        let k_min = if major { self.kv } else { self.ku };
        if (self.f.wrapping_add(k_min) >= 0) != (k_min >= 0) {
            self.step(!major);
            steps[self.minor_axis()] = if major { self.sv } else { self.su };
        }
        let (k_maj, k_min) = if major {
            (self.ku, self.kv)
        } else {
            (self.kv, self.ku)
        };
        if self.toward {
            if k_maj == 0 {
                // The major coordinate is 0: the minor one is at its extreme and reverses.
                if major {
                    self.sv = -self.sv;
                    self.kv = -self.kv;
                } else {
                    self.su = -self.su;
                    self.ku = -self.ku;
                }
                self.toward = false;
            }
        } else if k_maj + k_min > 0 {
            // Past the diagonal: the minor axis is now the faster one.
            self.u_major = !major;
            self.toward = true;
        }
        steps
    }

    /// The relative position (u, v).
    fn point(&self) -> (i32, i32) {
        (self.u, self.v)
    }
}

/// The clocks of an arc (at most one turn and an eighth): the lattice point within an eighth of
/// a turn of `swept` (radians in the arc's direction) nearest `e`, the first on a tie; with that
/// point (relative) and the angle swept to it.
fn arc_clocks(mut arc: ArcRegisters, e: (i32, i32), swept: f64) -> (u32, (i32, i32), f64) {
    let angle = |p: (i32, i32)| f64::from(p.1).atan2(f64::from(p.0));
    let distance2 = |p: (i32, i32)| {
        let (du, dv) = (
            i64::from(p.0) - i64::from(e.0),
            i64::from(p.1) - i64::from(e.1),
        );
        du * du + dv * dv
    };
    let sense = if arc.ccw { 1.0 } else { -1.0 };
    let window = PI / 4.0;
    let mut previous = angle(arc.point());
    let mut turned = 0.0;
    let mut best: Option<(i64, u32, (i32, i32), f64)> = None;
    let mut clocks = 0u32;
    while turned <= swept + window {
        arc.clock();
        clocks += 1;
        let p = arc.point();
        let a = angle(p);
        let mut d = (a - previous) * sense;
        if d < -PI {
            d += 2.0 * PI;
        } else if d > PI {
            d -= 2.0 * PI;
        }
        turned += d;
        previous = a;
        if turned >= swept - window {
            let d2 = distance2(p);
            if best.is_none_or(|b| d2 < b.0) {
                best = Some((d2, clocks, p, turned));
            }
        }
    }
    let (_, clocks, point, turned) = best.expect("the window holds a lattice point");
    (clocks, point, turned)
}

/// A segment of a job whose DDA cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("segment {segment}: {source}")]
pub struct JobDdaError {
    /// Index of the segment (0 for the first; also 0 if the start point is out of range).
    pub segment: usize,
    /// What is wrong.
    pub source: DdaError,
}

impl JobDdaError {
    /// Index of the offending segment.
    pub fn segment(&self) -> usize {
        self.segment
    }
}

/// What one iteration of a [`JobDda`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobDdaOutput {
    /// Index of the segment this iteration belonged to.
    pub segment: usize,
    /// The segment DDA's output; `done` is true only when the whole job is done.
    pub output: DdaOutput,
}

/// The DDAs of all segments of a job, run one after the other (each segment ramps from rest to
/// rest; a segment starts at the previous one's end in units).
#[derive(Debug, Clone, PartialEq)]
pub struct JobDda {
    start: [i32; 3],
    ddas: Vec<Dda>,
    current: usize,
}

impl JobDda {
    /// Sets up every segment's DDA from the job's start point rounded to units.
    pub fn new(job: &Job, unit_mm: f64, iteration_rate_hz: f64) -> Result<JobDda, JobDdaError> {
        JobDda::with_phases(job, unit_mm, iteration_rate_hz, 1)
    }

    /// As [`JobDda::new`], for a [`PhasedDda`] of `phases` iterations per period: each
    /// segment's DDA runs at `iteration_rate_hz / phases`.
    pub fn with_phases(
        job: &Job,
        unit_mm: f64,
        iteration_rate_hz: f64,
        phases: u32,
    ) -> Result<JobDda, JobDdaError> {
        let first =
            to_units(&job.start, unit_mm).map_err(|source| JobDdaError { segment: 0, source })?;
        let mut start = first;
        let mut ddas = Vec::with_capacity(job.segments.len());
        let rate = iteration_rate_hz / f64::from(phases.max(1));
        for (index, segment) in job.segments.iter().enumerate() {
            let dda = Dda::new(segment, start, unit_mm, rate).map_err(|source| JobDdaError {
                segment: index,
                source,
            })?;
            start = dda.end();
            ddas.push(dda);
        }
        Ok(JobDda {
            start: first,
            ddas,
            current: 0,
        })
    }

    /// One tracking iteration.
    pub fn iterate(&mut self) -> JobDdaOutput {
        while self.current < self.ddas.len() && self.ddas[self.current].is_done() {
            self.current += 1;
        }
        let Some(dda) = self.ddas.get_mut(self.current) else {
            return JobDdaOutput {
                segment: self.ddas.len().saturating_sub(1),
                output: DdaOutput {
                    clock: false,
                    steps: [0; 3],
                    done: true,
                },
            };
        };
        let mut output = dda.iterate();
        let segment = self.current;
        output.done = output.done && segment + 1 == self.ddas.len();
        JobDdaOutput { segment, output }
    }

    /// Current reference position, units.
    pub fn position(&self) -> [i32; 3] {
        let index = self.current.min(self.ddas.len().saturating_sub(1));
        self.ddas.get(index).map_or(self.start, |d| d.position())
    }

    /// Index of the segment being run (the last one once the job is done).
    pub fn segment_index(&self) -> usize {
        let mut index = self.current;
        while index + 1 < self.ddas.len() && self.ddas[index].is_done() {
            index += 1;
        }
        index.min(self.ddas.len().saturating_sub(1))
    }

    /// The segment DDAs.
    pub fn segments(&self) -> &[Dda] {
        &self.ddas
    }

    /// The whole job is done.
    pub fn is_done(&self) -> bool {
        self.ddas.iter().all(Dda::is_done)
    }

    /// DDA clocks run so far, all segments.
    pub fn clocks(&self) -> u64 {
        self.ddas.iter().map(Dda::clocks).sum()
    }

    /// Unit steps made so far on x, y, z, all segments.
    pub fn steps_taken(&self) -> [u64; 3] {
        self.ddas.iter().fold([0; 3], |acc, d| {
            let s = d.steps_taken();
            [acc[0] + s[0], acc[1] + s[1], acc[2] + s[2]]
        })
    }
}

/// A [`JobDda`] whose segments run in periods of `phases` iterations (see
/// [`crate::profile::Profile::dda_phases`]): iteration 0 of a period runs the DDA's iteration
/// (ramp, feed-rate accumulator and, on its carry, a clock); the clock's steps then reach the
/// reference one axis per iteration: a line's x in iteration 1, y in 2, z in 3; an arc's major
/// axis in 1, its minor axis in 2 (3 moves nothing: the microprogram's octant work). A segment is
/// done at the end of the period of its last clock. The inner DDA is set up by
/// [`JobDda::with_phases`] (the ramp and feed numbers count periods).
#[derive(Debug, Clone, PartialEq)]
pub struct PhasedDda {
    inner: JobDda,
    phases: u32,
    phase: u32,
    segment: usize,
    /// The world axis each of the phases 1, 2, 3 steps, with its step.
    pending: [(usize, i8); 3],
    clock: bool,
    done: bool,
    finished: bool,
    position: [i32; 3],
}

impl PhasedDda {
    /// Sets up the job's DDA for `phases` iterations per period (1 or 4) at `iteration_rate_hz`.
    pub fn new(
        job: &Job,
        unit_mm: f64,
        iteration_rate_hz: f64,
        phases: u32,
    ) -> Result<PhasedDda, JobDdaError> {
        assert!(matches!(phases, 1 | 4), "dda phases must be 1 or 4");
        let inner = JobDda::with_phases(job, unit_mm, iteration_rate_hz, phases)?;
        let position = inner.position();
        Ok(PhasedDda {
            inner,
            phases,
            phase: 0,
            segment: 0,
            pending: [(0, 0), (1, 0), (2, 0)],
            clock: false,
            done: false,
            finished: false,
            position,
        })
    }

    /// One tracking iteration. `clock` is true in the iterations that move the reference or
    /// start a clock; `steps` are the steps that reach the reference in this iteration.
    pub fn iterate(&mut self) -> JobDdaOutput {
        if self.phases == 1 {
            let out = self.inner.iterate();
            self.position = self.inner.position();
            self.segment = out.segment;
            self.finished = out.output.done;
            return out;
        }
        if self.finished {
            return JobDdaOutput {
                segment: self.segment,
                output: DdaOutput {
                    clock: false,
                    steps: [0; 3],
                    done: true,
                },
            };
        }
        let mut steps = [0i8; 3];
        if self.phase == 0 {
            // The order the clock's steps reach the reference, fixed before the clock (an arc's
            // clock may swap its axes' roles at its end).
            let order = match self
                .inner
                .segments()
                .get(self.inner.segment_index())
                .map(Dda::interpolator)
            {
                Some(Interpolator::Arc(arc)) => {
                    let (major, minor) = (arc.major_axis(), arc.minor_axis());
                    [major, minor, 3 - major - minor]
                }
                _ => [0, 1, 2],
            };
            let out = self.inner.iterate();
            self.segment = out.segment;
            self.clock = out.output.clock;
            self.done = out.output.done;
            self.pending = order.map(|axis| (axis, 0));
            if self.clock {
                // An arc's normal axis never steps, so its phase 3 stays empty.
                for slot in &mut self.pending {
                    slot.1 = out.output.steps[slot.0];
                }
            }
        } else {
            let (axis, step) = self.pending[self.phase as usize - 1];
            steps[axis] = step;
        }
        for (p, s) in self.position.iter_mut().zip(steps) {
            *p += i32::from(s);
        }
        let clock = self.clock && (self.phase == 0 || steps != [0; 3]);
        self.phase = (self.phase + 1) % self.phases;
        let done = self.done && self.phase == 0;
        self.finished = done;
        JobDdaOutput {
            segment: self.segment,
            output: DdaOutput { clock, steps, done },
        }
    }

    /// The reference position, units (what the tracking sees).
    pub fn position(&self) -> [i32; 3] {
        self.position
    }

    /// The inner DDA (its registers count periods).
    pub fn inner(&self) -> &JobDda {
        &self.inner
    }
}
