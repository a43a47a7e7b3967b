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
//! | `clocks_left` | u32   | DDA clocks to the end (exact for a line, a rounded estimate for an arc) |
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
//! advances the path by at least one unit on a line and between half a unit and one unit on an
//! arc (see below), so the highest feed is at least `unit * rate` on a line and between
//! `unit * rate / 2` and `unit * rate` on an arc; a higher feed is refused
//! ([`DdaError::FeedTooHigh`] names the highest for the segment).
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
//! so `du = -v dphi`, `dv = +u dphi` (clockwise: `du = +v`, `dv = -u`). The u integrator
//! integrates `|v|`, the v integrator `|u|` (cross-coupled: each step changes the other
//! integrator's integrand at once). With `n` the bit length of `R + 2` (R = start radius,
//! rounded; `n <= 16`) the integrands are `|v| << (16 - n)` (u16), so each clock turns the
//! ideal point by `2^-n` rad. The remainders `rem_u`, `rem_v` (u16) start half loaded less one
//! (`0x7FFF`). The step directions `su`, `sv` (-1, 0, +1) are registers. Each clock:
//! 1. the two axes are updated one after the other, u first on odd clocks and v first on even
//!    clocks. An axis with direction 0 (arrived) is skipped. Otherwise `rem += integrand`
//!    (16-bit add, using the partner's coordinate as it is *now*, i.e. already stepped if the
//!    partner went first: the sequential update); a carry is one step in the axis's direction.
//!    Alternating the order cancels the first-order bias of a fixed order (an ellipse of
//!    eccentricity `2^-n`), which keeps the lattice within one unit of the circle.
//! 2. quadrant handling, after a step: when the stepped coordinate leaves zero with a new sign,
//!    the circle has crossed an axis and the *other* axis reverses: its direction register is
//!    negated and its remainder reflected, `rem = 2^16 - rem` (a two's-complement negate; 0,
//!    possible only with `n = 16`, becomes 0xFFFF), so its integrated position carries on across
//!    the turning point. `crossings_left` (u32), the number
//!    of axis crossings before the end point's quadrant (0..4, from the quadrants of start and
//!    end, 4 for a full circle), counts down.
//! 3. in the end point's quadrant (`crossings_left == 0`), each axis is directed towards its end
//!    coordinate and stops (direction 0) when it gets there; when one axis has arrived, the other
//!    steps on every clock (its integrand may be zero, e.g. at an end on an axis; likewise an
//!    axis whose integrand is zero). The arc is done when both have arrived: it ends exactly at
//!    the end point, whatever the end (an end off the circle, which the job checks refuse, still
//!    ends there).
//!
//! A full circle is an arc whose end equals its start. The ramp's `clocks_left` for an arc is
//! the swept angle times `2^n`, rounded: close to the clocks actually run (it only decides when
//! to start decelerating).

use crate::job::{Direction, Job, Plane, Segment, SegmentSpec};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// `2^32`: the feed-rate accumulator's capacity (one DDA clock per iteration at this `frn`).
pub const FA_CAPACITY: f64 = 4_294_967_296.0;

/// Width of the DDA integrand and remainder registers, bits.
pub const REMAINDER_BITS: u32 = 16;

/// Half load of a remainder register.
const REMAINDER_HALF: u16 = 0x8000;

/// Start of an arc remainder: half load less one, so that (with integrands that are multiples of
/// 2, i.e. `n < 16`) a remainder never wraps to exactly 0 and a reflection is never a tie.
const ARC_REMAINDER_START: u16 = REMAINDER_HALF - 1;

/// Reflects a remainder when its axis reverses: `2^16 - rem`, so the integrated position carries
/// on; 0 (possible only with `n = 16`) becomes 0xFFFF.
fn reflect(rem: u16) -> u16 {
    if rem == 0 { 0xFFFF } else { rem.wrapping_neg() }
}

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

/// The arc interpolator's registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArcRegisters {
    /// World axis index of u, v and the normal.
    pub axes: [usize; 3],
    /// u, relative to the center.
    pub u: i32,
    /// v, relative to the center.
    pub v: i32,
    /// End u, relative to the center.
    pub u_end: i32,
    /// End v, relative to the center.
    pub v_end: i32,
    /// Normalization shift `16 - n`.
    pub shift: u32,
    /// Remainder of the u integrator (integrand |v|).
    pub rem_u: u16,
    /// Remainder of the v integrator (integrand |u|).
    pub rem_v: u16,
    /// Step direction of u (-1 or +1; 0 once u is at its end in the final quadrant).
    pub su: i8,
    /// Step direction of v.
    pub sv: i8,
    /// Axis crossings left before the final quadrant.
    pub crossings_left: u32,
    /// In the final quadrant: each axis stops at its end coordinate.
    pub final_quadrant: bool,
    /// Clock parity: odd clocks update u first, even clocks v first.
    pub odd: bool,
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
    /// A point lies outside the i32 range of units.
    #[error("point outside the range of positions in units")]
    OutOfRange,
    /// The arc's end is off its plane (its normal coordinate differs from the start's).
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

/// Bit length of `x` (`x >= 1`): the `n` with `2^(n-1) <= x < 2^n`.
fn bit_length(x: u32) -> u32 {
    32 - x.leading_zeros()
}

/// World axis indices (u, v, normal) of a plane.
pub fn plane_axes(plane: Plane) -> [usize; 3] {
    plane.axes()
}

/// The quadrant (0..4 for Q1..Q4) a counter-clockwise motion leaves `(u, v)` through.
fn ccw_departure(u: i32, v: i32) -> usize {
    match (u, v) {
        _ if u > 0 && v >= 0 => 0,
        _ if u <= 0 && v > 0 => 1,
        _ if u < 0 && v <= 0 => 2,
        _ => 3,
    }
}

/// The quadrant a counter-clockwise motion arrives at `(u, v)` through.
fn ccw_arrival(u: i32, v: i32) -> usize {
    match (u, v) {
        _ if u >= 0 && v > 0 => 0,
        _ if u < 0 && v >= 0 => 1,
        _ if u <= 0 && v < 0 => 2,
        _ => 3,
    }
}

/// Signs of (u, v) inside quadrant `q` (0..4 for Q1..Q4).
fn quadrant_signs(q: usize) -> (i8, i8) {
    match q {
        0 => (1, 1),
        1 => (-1, 1),
        2 => (-1, -1),
        _ => (1, -1),
    }
}

/// The quadrant a motion in `direction` arrives at `(u, v)` through.
fn arrival(u: i32, v: i32, ccw: bool) -> usize {
    // Moving clockwise, a point is arrived at through the quadrant a counter-clockwise motion
    // would leave it through.
    if ccw {
        ccw_arrival(u, v)
    } else {
        ccw_departure(u, v)
    }
}

/// Axis crossings of an arc from `s` to `e` (relative coordinates) before its final quadrant:
/// 0 to 4 (4 for a full circle, or an arc that comes back into its start quadrant).
fn arc_crossings(s: (i32, i32), e: (i32, i32), ccw: bool) -> u32 {
    let (qs, qe) = (arrival(s.0, s.1, ccw), arrival(e.0, e.1, ccw));
    let cross = i64::from(s.0) * i64::from(e.1) - i64::from(s.1) * i64::from(e.0);
    let (crossings, ahead) = if ccw {
        ((qe + 4 - qs) % 4, cross > 0)
    } else {
        ((qs + 4 - qe) % 4, cross < 0)
    };
    if crossings == 0 && !ahead {
        4
    } else {
        crossings as u32
    }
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
                if end[inormal] != start[inormal] {
                    return Err(DdaError::ArcNotInPlane {
                        start: start[inormal],
                        end: end[inormal],
                    });
                }
                let rel = |p: &[i32; 3]| -> Result<(i32, i32), DdaError> {
                    let u = i64::from(p[iu]) - i64::from(center[iu]);
                    let v = i64::from(p[iv]) - i64::from(center[iv]);
                    if u.abs() > 65_000 || v.abs() > 65_000 {
                        return Err(DdaError::TooLong {
                            units: u.abs().max(v.abs()),
                        });
                    }
                    Ok((u as i32, v as i32))
                };
                let s = rel(&start)?;
                let e = rel(&end)?;
                let radius = f64::from(s.0).hypot(f64::from(s.1));
                let r_int = radius.round() as i32;
                if r_int == 0 {
                    return Err(DdaError::ZeroLength);
                }
                let n = bit_length(r_int as u32 + 2);
                if n > REMAINDER_BITS {
                    return Err(DdaError::TooLong {
                        units: i64::from(r_int),
                    });
                }
                let shift = REMAINDER_BITS - n;
                let ccw = *direction == Direction::Ccw;
                let swept = sweep(s, e, *direction);
                let clocks_f = swept * f64::from(1u32 << n);
                let (sign_u, sign_v) = quadrant_signs(arrival(s.0, s.1, ccw));
                let (su, sv) = if ccw {
                    (-sign_v, sign_u)
                } else {
                    (sign_v, -sign_u)
                };
                let mut arc = ArcRegisters {
                    axes,
                    u: s.0,
                    v: s.1,
                    u_end: e.0,
                    v_end: e.1,
                    shift,
                    rem_u: ARC_REMAINDER_START,
                    rem_v: ARC_REMAINDER_START,
                    su,
                    sv,
                    crossings_left: arc_crossings(s, e, ccw),
                    final_quadrant: false,
                    odd: false,
                    ccw,
                };
                if arc.crossings_left == 0 {
                    arc.enter_final_quadrant();
                }
                (
                    Interpolator::Arc(arc),
                    end,
                    radius / f64::from(1u32 << n),
                    clocks_f.round().max(1.0) as u32,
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
        let (steps, finished) = match &mut self.interpolator {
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
                (steps, f.clocks_left == 0)
            }
            Interpolator::Arc(arc) => arc.clock(),
        };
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

    /// End point, units (the segment's end rounded to the unit grid).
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

    /// Nominal path advance per DDA clock, mm (line: length / 2^n; arc: radius / 2^n).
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
    /// From now on each axis moves towards its end coordinate and stops there. A reversed
    /// direction reflects its remainder (two's complement), so the integrated position carries on.
    fn enter_final_quadrant(&mut self) {
        self.final_quadrant = true;
        let su = (i64::from(self.u_end) - i64::from(self.u)).signum() as i8;
        if su != 0 && su != self.su {
            self.rem_u = reflect(self.rem_u);
        }
        self.su = su;
        let sv = (i64::from(self.v_end) - i64::from(self.v)).signum() as i8;
        if sv != 0 && sv != self.sv {
            self.rem_v = reflect(self.rem_v);
        }
        self.sv = sv;
    }

    /// After a step of one axis (`moved_u`): in the final quadrant, stop it at its end; before,
    /// when it has crossed zero, reverse the other axis's direction (and reflect its remainder).
    fn after_step(&mut self, moved_u: bool) {
        let (coordinate, end) = if moved_u {
            (self.u, self.u_end)
        } else {
            (self.v, self.v_end)
        };
        if self.final_quadrant {
            if coordinate == end {
                if moved_u {
                    self.su = 0;
                } else {
                    self.sv = 0;
                }
            }
            return;
        }
        if coordinate == 0 {
            return;
        }
        // Counter-clockwise: du = -v, dv = +u; clockwise: du = +v, dv = -u.
        let sign = coordinate.signum() as i8;
        let want = match (moved_u, self.ccw) {
            (true, true) | (false, false) => sign,
            (true, false) | (false, true) => -sign,
        };
        let (other_dir, other_rem) = if moved_u {
            (&mut self.sv, &mut self.rem_v)
        } else {
            (&mut self.su, &mut self.rem_u)
        };
        if want != *other_dir {
            *other_dir = want;
            *other_rem = reflect(*other_rem);
            self.crossings_left -= 1;
            if self.crossings_left == 0 {
                self.enter_final_quadrant();
            }
        }
    }

    /// One DDA clock; returns the world-axis steps and whether the arc is done.
    fn clock(&mut self) -> ([i8; 3], bool) {
        let mut steps = [0i8; 3];
        self.odd = !self.odd;
        let order = if self.odd {
            [true, false]
        } else {
            [false, true]
        };
        for is_u in order {
            let (dir, other_dir, other_coordinate) = if is_u {
                (self.su, self.sv, self.v)
            } else {
                (self.sv, self.su, self.u)
            };
            if dir == 0 {
                continue;
            }
            // In the final quadrant an axis whose partner has arrived (or whose integrand is zero,
            // which only a degenerate arc reaches) steps on every clock.
            let step = (self.final_quadrant && (other_dir == 0 || other_coordinate == 0)) || {
                let integrand = (other_coordinate.unsigned_abs() << self.shift).min(0xFFFF) as u16;
                let rem = if is_u {
                    &mut self.rem_u
                } else {
                    &mut self.rem_v
                };
                let (sum, carry) = rem.overflowing_add(integrand);
                *rem = sum;
                carry
            };
            if step {
                if is_u {
                    self.u += i32::from(dir);
                    steps[self.axes[0]] = dir;
                } else {
                    self.v += i32::from(dir);
                    steps[self.axes[1]] = dir;
                }
                self.after_step(is_u);
            }
        }
        (steps, self.final_quadrant && self.su == 0 && self.sv == 0)
    }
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

    /// As [`JobDda::new`], for a [`PhasedDda`] of `phases` iterations per period: a line
    /// segment's DDA runs at `iteration_rate_hz / phases`, an arc's at `iteration_rate_hz`.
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
        for (index, segment) in job.segments.iter().enumerate() {
            let rate = match segment.kind {
                Segment::Line { .. } => iteration_rate_hz / f64::from(phases.max(1)),
                Segment::Arc { .. } => iteration_rate_hz,
            };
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

/// A [`JobDda`] whose line segments run in periods of `phases` iterations (see
/// [`crate::profile::Profile::dda_phases`]): iteration 0 of a period runs the line DDA's
/// iteration (ramp, feed-rate accumulator and, on its carry, a clock); the clock's steps then
/// reach the reference one axis per iteration, x in iteration 1, y in 2, z in 3, and a line is
/// done at the end of the period of its last clock. Arc segments run one DDA iteration per
/// iteration, as with `phases = 1`. The inner DDA is set up by [`JobDda::with_phases`] (a line's
/// ramp and feed numbers count periods).
#[derive(Debug, Clone, PartialEq)]
pub struct PhasedDda {
    inner: JobDda,
    phases: u32,
    phase: u32,
    segment: usize,
    pending: [i8; 3],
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
            pending: [0; 3],
            clock: false,
            done: false,
            finished: false,
            position,
        })
    }

    /// One tracking iteration. `clock` is true in the iterations that move the reference or
    /// start a clock; `steps` are the steps that reach the reference in this iteration.
    pub fn iterate(&mut self) -> JobDdaOutput {
        let arc_next = || {
            let next = self.inner.segments().get(self.inner.segment_index());
            next.is_some_and(|d| matches!(d.interpolator(), Interpolator::Arc(_)))
        };
        if self.phases == 1 || (self.phase == 0 && !self.finished && arc_next()) {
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
            let out = self.inner.iterate();
            self.segment = out.segment;
            self.clock = out.output.clock;
            self.pending = [0; 3];
            self.done = out.output.done;
            // A line (an arc took the whole-clock branch above): its steps wait for phases 1..3.
            if self.clock {
                self.pending = out.output.steps;
            }
        } else {
            let axis = self.phase as usize - 1;
            steps[axis] = self.pending[axis];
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
