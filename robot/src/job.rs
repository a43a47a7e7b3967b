//! Motion jobs: lines and arcs with feed and ramp, a held tool orientation, the TOML job file
//! format (described in `docs/jobs.md`), the default test suite, and the checks that refuse a
//! job before it runs.
//!
//! A job starts at [`Job::start`] with the tool orientation [`Job::orientation`]; the start
//! joints come from full inverse kinematics with the job's elbow choice (default
//! [`Elbow::Up`]). Every segment starts where the previous one ends, and ramps from rest to its
//! feed and back to rest.
//!
//! # Default suite
//!
//! [`default_suite`] follows the spirit of ISO 9283: a test cube of side 200 mm, x from 500 to
//! 700 mm, y from -100 to 100 mm, z from 0 to 200 mm (center (600, 0, 100)), in front of the
//! shoulder. There the tool point stays at least 500 mm from the base axis (tracking is lost
//! below about 200 mm) and at most 735 mm from the shoulder (it is lost above about 920 mm), the
//! elbow is bent by 77° to 118° (far from full stretch), and theta1 stays within
//! ±12°. The jobs (see [`default_suite`]) are edges along x, y and z, a face diagonal and a space
//! diagonal, full circles of radius 45 mm in the XY, YZ and ZX planes through the center in both
//! directions, and 270° arcs of radius 60 mm, at 100 %, 50 % and 10 % of 500 mm/s, each path
//! 200 to 350 mm long.

use crate::kinematics::{
    Configuration, Elbow, Geometry, Joints, KinematicsError, Limits, Pose, PoseProblem,
    rotation_from_approach, rotation_from_rpy, wrap_angle,
};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::f64::consts::PI;
use std::fmt;
use std::ops::Range;
use toml::Spanned;

/// The plane of an arc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
pub enum Plane {
    /// In-plane axes (x, y), normal +z.
    #[serde(rename = "xy")]
    XY,
    /// In-plane axes (y, z), normal +x.
    #[serde(rename = "yz")]
    YZ,
    /// In-plane axes (z, x), normal +y.
    #[serde(rename = "zx")]
    ZX,
}

/// Sense of an arc, seen from the positive normal of its plane (+z for XY, +x for YZ, +y for ZX).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
pub enum Direction {
    /// Clockwise seen from the positive normal.
    #[serde(rename = "cw")]
    Cw,
    /// Counter-clockwise seen from the positive normal (from the first in-plane axis towards the
    /// second: x to y, y to z, z to x).
    #[serde(rename = "ccw")]
    Ccw,
}

/// The geometry of one path segment; it starts where the previous one ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    /// A 3-D straight line.
    Line {
        /// End point, mm.
        end: Vector3<f64>,
    },
    /// A circular arc in a coordinate plane; `end == start` is a full circle.
    Arc {
        /// Plane of the arc.
        plane: Plane,
        /// Center, mm.
        center: Vector3<f64>,
        /// End point, mm.
        end: Vector3<f64>,
        /// Sense.
        direction: Direction,
    },
}

/// A segment with its feed and ramp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentSpec {
    /// The path.
    pub kind: Segment,
    /// Feed (path speed in the cruise phase), mm/s.
    pub feed_mm_s: f64,
    /// Acceleration at the start and deceleration at the end, mm/s^2.
    pub accel_mm_s2: f64,
}

/// A motion job.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Name (for reports).
    pub name: String,
    /// Start point of the tool, mm.
    pub start: Vector3<f64>,
    /// Tool orientation, columns n, o, a, held constant along the job.
    pub orientation: Matrix3<f64>,
    /// Elbow solution used to find the start joints (and along the path, for the checks).
    pub elbow: Elbow,
    /// The path, in order.
    pub segments: Vec<SegmentSpec>,
}

impl Plane {
    /// World axis indices (u, v, normal): (x, y, z) for XY, (y, z, x) for YZ, (z, x, y) for ZX.
    pub fn axes(self) -> [usize; 3] {
        match self {
            Plane::XY => [0, 1, 2],
            Plane::YZ => [1, 2, 0],
            Plane::ZX => [2, 0, 1],
        }
    }

    /// The name used in job files: "xy", "yz", "zx".
    pub fn name(self) -> &'static str {
        match self {
            Plane::XY => "xy",
            Plane::YZ => "yz",
            Plane::ZX => "zx",
        }
    }
}

impl Direction {
    /// The name used in job files: "cw", "ccw".
    pub fn name(self) -> &'static str {
        match self {
            Direction::Cw => "cw",
            Direction::Ccw => "ccw",
        }
    }
}

/// In-plane offsets of `p` from `center`.
fn in_plane(plane: Plane, center: &Vector3<f64>, p: &Vector3<f64>) -> (f64, f64) {
    let [iu, iv, _] = plane.axes();
    (p[iu] - center[iu], p[iv] - center[iv])
}

impl Segment {
    /// End point, mm.
    pub fn end(&self) -> Vector3<f64> {
        match self {
            Segment::Line { end } | Segment::Arc { end, .. } => *end,
        }
    }

    /// "line" or "arc".
    pub fn kind_name(&self) -> &'static str {
        match self {
            Segment::Line { .. } => "line",
            Segment::Arc { .. } => "arc",
        }
    }

    /// Radius of an arc started at `start` (distance of the start from the center in the
    /// plane), mm; 0 for a line.
    pub fn radius_mm(&self, start: &Vector3<f64>) -> f64 {
        match self {
            Segment::Line { .. } => 0.0,
            Segment::Arc { plane, center, .. } => {
                let (u, v) = in_plane(*plane, center, start);
                u.hypot(v)
            }
        }
    }

    /// Angle an arc started at `start` sweeps, in (0, 2 pi] (2 pi when the end is at the
    /// start); 0 for a line.
    pub fn sweep_rad(&self, start: &Vector3<f64>) -> f64 {
        match self {
            Segment::Line { .. } => 0.0,
            Segment::Arc {
                plane,
                center,
                end,
                direction,
            } => {
                let (su, sv) = in_plane(*plane, center, start);
                let (eu, ev) = in_plane(*plane, center, end);
                let (a0, a1) = (sv.atan2(su), ev.atan2(eu));
                let d = match direction {
                    Direction::Ccw => (a1 - a0).rem_euclid(2.0 * PI),
                    Direction::Cw => (a0 - a1).rem_euclid(2.0 * PI),
                };
                // Ends within a micrometre of the start close the circle.
                let r = su.hypot(sv).max(1e-9);
                if d * r < 1e-3 || (2.0 * PI - d) * r < 1e-3 {
                    2.0 * PI
                } else {
                    d
                }
            }
        }
    }

    /// Path length from `start`, mm.
    pub fn length_mm(&self, start: &Vector3<f64>) -> f64 {
        match self {
            Segment::Line { end } => (end - start).norm(),
            Segment::Arc { .. } => self.radius_mm(start) * self.sweep_rad(start),
        }
    }

    /// The point `s` mm along the segment from `start` (clamped to the segment). Arcs run on the
    /// circle through the start; the normal coordinate moves linearly to the end's (0 for a
    /// valid arc).
    pub fn point_at(&self, start: &Vector3<f64>, s: f64) -> Vector3<f64> {
        let length = self.length_mm(start);
        let t = if length > 0.0 {
            (s / length).clamp(0.0, 1.0)
        } else {
            1.0
        };
        match self {
            Segment::Line { end } => start + (end - start) * t,
            Segment::Arc {
                plane,
                center,
                end,
                direction,
            } => {
                let [iu, iv, inormal] = plane.axes();
                let (su, sv) = in_plane(*plane, center, start);
                let r = su.hypot(sv);
                let sign = match direction {
                    Direction::Ccw => 1.0,
                    Direction::Cw => -1.0,
                };
                let angle = sv.atan2(su) + sign * self.sweep_rad(start) * t;
                let mut p = *start;
                p[iu] = center[iu] + r * angle.cos();
                p[iv] = center[iv] + r * angle.sin();
                p[inormal] = start[inormal] + (end[inormal] - start[inormal]) * t;
                p
            }
        }
    }
}

impl SegmentSpec {
    /// End point, mm.
    pub fn end(&self) -> Vector3<f64> {
        self.kind.end()
    }
}

/// The least length of a segment (and radius of an arc), mm.
pub const MIN_SEGMENT_MM: f64 = 0.5;

/// How far an arc's end may be off its circle or plane, mm (half the coarsest unit, 0.1 mm).
pub const ARC_TOLERANCE_MM: f64 = 0.05;

/// Joint rates must stay below this fraction of the limit (the tracker needs headroom to catch
/// up after a correction).
pub const JOINT_RATE_MARGIN: f64 = 0.8;

/// Spacing of the points at which a path is checked, mm (shorter segments get at least 32).
pub const CHECK_STEP_MM: f64 = 1.0;

/// Where a refusal was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Location {
    /// The job as a whole (e.g. no segments).
    Job,
    /// The start pose.
    Start,
    /// A segment: its index, the distance along it (mm) and the point (mm).
    Segment {
        /// Segment index, 0 for the first.
        index: usize,
        /// Distance from the segment's start, mm.
        along_mm: f64,
        /// The point, mm.
        point: Vector3<f64>,
    },
}

/// Why a job is refused.
#[derive(Debug, Clone, PartialEq)]
pub enum RefusalReason {
    /// The job has no segments.
    NoSegments,
    /// No inverse-kinematics solution (at the start or on the way).
    Unreachable(KinematicsError),
    /// A pose on the way is out of range or singular.
    Pose(PoseProblem),
    /// A segment shorter than [`MIN_SEGMENT_MM`] (or an arc of smaller radius).
    ZeroLength {
        /// Length (or radius), mm.
        length_mm: f64,
    },
    /// An arc whose end is not on the circle through its start.
    ArcNotOnCircle {
        /// Start's distance from the center, mm.
        start_radius_mm: f64,
        /// End's distance from the center, mm.
        end_radius_mm: f64,
    },
    /// An arc whose start, center and end are not in one plane of its kind.
    ArcOffPlane {
        /// The arc's plane.
        plane: Plane,
        /// Normal coordinates of start, center, end, mm.
        normal_mm: [f64; 3],
    },
    /// Feed or acceleration not a positive number.
    BadFeed {
        /// Feed, mm/s.
        feed_mm_s: f64,
        /// Acceleration, mm/s^2.
        accel_mm_s2: f64,
    },
    /// The path takes theta1 through +-180 degrees, the end of its range (behind the base, where
    /// Y changes sign with X < 0): the joint would have to turn the whole way round.
    Theta1WrapsAround,
    /// At the segment's feed a joint would need more than the allowed rate.
    JointRateTooHigh {
        /// Joint index, 0 for theta1.
        joint: usize,
        /// Rate needed, rad/s.
        rate_rad_s: f64,
        /// Allowed rate (limit times [`JOINT_RATE_MARGIN`]), rad/s.
        allowed_rad_s: f64,
        /// The highest feed this segment could run at, mm/s.
        max_feed_mm_s: f64,
    },
}

/// A job the checks refuse, and where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// Name of the job.
    pub job: String,
    /// Where.
    pub location: Location,
    /// Why.
    pub reason: RefusalReason,
}

impl std::error::Error for Refusal {}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "job `{}` refused", self.job)?;
        match &self.location {
            Location::Job => {}
            Location::Start => write!(f, " at its start")?,
            Location::Segment {
                index,
                along_mm,
                point,
            } => write!(
                f,
                " in segment {index}, {along_mm:.1} mm along it at ({:.1}, {:.1}, {:.1}) mm",
                point.x, point.y, point.z
            )?,
        }
        write!(f, ": ")?;
        match &self.reason {
            RefusalReason::NoSegments => write!(f, "the job has no segments"),
            RefusalReason::Unreachable(e) => write!(f, "out of reach: {e}"),
            RefusalReason::Pose(p) => write!(f, "pose out of the working range: {p}"),
            RefusalReason::ZeroLength { length_mm } => write!(
                f,
                "zero-length segment ({length_mm:.3} mm, at least {MIN_SEGMENT_MM} mm; an arc needs a radius of at least {MIN_SEGMENT_MM} mm)"
            ),
            RefusalReason::ArcNotOnCircle {
                start_radius_mm,
                end_radius_mm,
            } => write!(
                f,
                "arc start and end are not on the same circle: the start is {start_radius_mm:.3} mm from the center, the end {end_radius_mm:.3} mm (at most {ARC_TOLERANCE_MM} mm apart)"
            ),
            RefusalReason::ArcOffPlane { plane, normal_mm } => {
                let axis = ["x", "y", "z"][plane.axes()[2]];
                write!(
                    f,
                    "arc in the {} plane needs start, center and end at the same {axis}: they are at {axis} = {:.3}, {:.3}, {:.3} mm",
                    plane.name(),
                    normal_mm[0],
                    normal_mm[1],
                    normal_mm[2]
                )
            }
            RefusalReason::BadFeed {
                feed_mm_s,
                accel_mm_s2,
            } => write!(
                f,
                "feed ({feed_mm_s} mm/s) and acceleration ({accel_mm_s2} mm/s^2) must be positive"
            ),
            RefusalReason::Theta1WrapsAround => write!(
                f,
                "the path passes behind the base through theta1 = +-180 degrees, the end of its range; split the move the other way round the base"
            ),
            RefusalReason::JointRateTooHigh {
                joint,
                rate_rad_s,
                allowed_rad_s,
                max_feed_mm_s,
            } => write!(
                f,
                "the joints cannot follow the feed: theta{} would turn at {rate_rad_s:.3} rad/s, more than {allowed_rad_s:.3} rad/s ({:.0} % of the limit); lower the feed to at most {max_feed_mm_s:.1} mm/s",
                joint + 1,
                JOINT_RATE_MARGIN * 100.0
            ),
        }
    }
}

impl Job {
    /// The inverse-kinematics configuration of the job.
    pub fn configuration(&self) -> Configuration {
        Configuration { elbow: self.elbow }
    }

    /// The pose at the start.
    pub fn start_pose(&self) -> Pose {
        Pose {
            position: self.start,
            rotation: self.orientation,
        }
    }

    /// The start joints, by full inverse kinematics.
    pub fn start_joints(&self, geometry: &Geometry) -> Result<Joints, KinematicsError> {
        geometry.inverse(&self.start_pose(), self.configuration())
    }

    /// The start point of every segment, mm.
    pub fn segment_starts(&self) -> Vec<Vector3<f64>> {
        let mut from = self.start;
        self.segments
            .iter()
            .map(|s| {
                let start = from;
                from = s.end();
                start
            })
            .collect()
    }

    /// Total path length, mm.
    pub fn length_mm(&self) -> f64 {
        self.segment_starts()
            .iter()
            .zip(&self.segments)
            .map(|(start, s)| s.kind.length_mm(start))
            .sum()
    }

    /// Checks the job before it runs and returns the first refusal in path order (see
    /// [`Job::refusals`]).
    pub fn check_job(
        &self,
        geometry: &Geometry,
        limits: &Limits,
        max_joint_rate_rad_s: f64,
    ) -> Result<(), Refusal> {
        match self
            .refusals(geometry, limits, max_joint_rate_rad_s)
            .into_iter()
            .next()
        {
            Some(r) => Err(r),
            None => Ok(()),
        }
    }

    /// Every refusal, in path order, at most one per segment and kind of problem: the start pose
    /// must be reachable and in range; each segment must be long enough, an arc's start, center
    /// and end in its plane and its end on its circle, feed and acceleration positive; every
    /// point on the way (sampled every [`CHECK_STEP_MM`]) must be reachable with the job's
    /// orientation and elbow and pass [`Geometry::check_pose_with`]; and at the segment's feed
    /// no joint may turn faster than `max_joint_rate_rad_s * JOINT_RATE_MARGIN` (rates from
    /// inverse-kinematics differences between samples).
    pub fn refusals(
        &self,
        geometry: &Geometry,
        limits: &Limits,
        max_joint_rate_rad_s: f64,
    ) -> Vec<Refusal> {
        let mut out = Vec::new();
        let refuse = |location, reason| Refusal {
            job: self.name.clone(),
            location,
            reason,
        };
        if self.segments.is_empty() {
            out.push(refuse(Location::Job, RefusalReason::NoSegments));
        }
        let config = self.configuration();
        let solve = |p: &Vector3<f64>| {
            geometry.inverse(
                &Pose {
                    position: *p,
                    rotation: self.orientation,
                },
                config,
            )
        };
        match solve(&self.start) {
            Err(e) => out.push(refuse(Location::Start, RefusalReason::Unreachable(e))),
            Ok(q) => {
                if let Err(p) = geometry.check_pose_with(&q, limits) {
                    out.push(refuse(Location::Start, RefusalReason::Pose(p)));
                }
            }
        }
        let allowed = max_joint_rate_rad_s * JOINT_RATE_MARGIN;
        for (index, (start, spec)) in self.segment_starts().iter().zip(&self.segments).enumerate() {
            let at = |along_mm: f64, point: Vector3<f64>| Location::Segment {
                index,
                along_mm,
                point,
            };
            let kind = &spec.kind;
            let mut geometry_ok = true;
            if let Segment::Arc {
                plane, center, end, ..
            } = kind
            {
                let inormal = plane.axes()[2];
                let normal_mm = [start[inormal], center[inormal], end[inormal]];
                if (normal_mm[1] - normal_mm[0]).abs() > ARC_TOLERANCE_MM
                    || (normal_mm[2] - normal_mm[0]).abs() > ARC_TOLERANCE_MM
                {
                    out.push(refuse(
                        at(0.0, *start),
                        RefusalReason::ArcOffPlane {
                            plane: *plane,
                            normal_mm,
                        },
                    ));
                    geometry_ok = false;
                }
                let start_radius_mm = kind.radius_mm(start);
                let (eu, ev) = in_plane(*plane, center, end);
                let end_radius_mm = eu.hypot(ev);
                if start_radius_mm < MIN_SEGMENT_MM {
                    out.push(refuse(
                        at(0.0, *start),
                        RefusalReason::ZeroLength {
                            length_mm: start_radius_mm,
                        },
                    ));
                    geometry_ok = false;
                } else if (start_radius_mm - end_radius_mm).abs() > ARC_TOLERANCE_MM {
                    out.push(refuse(
                        at(0.0, *start),
                        RefusalReason::ArcNotOnCircle {
                            start_radius_mm,
                            end_radius_mm,
                        },
                    ));
                    geometry_ok = false;
                }
            } else {
                let length_mm = kind.length_mm(start);
                if length_mm < MIN_SEGMENT_MM {
                    out.push(refuse(
                        at(0.0, *start),
                        RefusalReason::ZeroLength { length_mm },
                    ));
                    geometry_ok = false;
                }
            }
            let feed_ok = spec.feed_mm_s > 0.0
                && spec.feed_mm_s.is_finite()
                && spec.accel_mm_s2 > 0.0
                && spec.accel_mm_s2.is_finite();
            if !feed_ok {
                out.push(refuse(
                    at(0.0, *start),
                    RefusalReason::BadFeed {
                        feed_mm_s: spec.feed_mm_s,
                        accel_mm_s2: spec.accel_mm_s2,
                    },
                ));
            }
            if !geometry_ok {
                continue;
            }
            // Walk the path: poses first, then joint rates between successive samples.
            let length = kind.length_mm(start);
            let samples = ((length / CHECK_STEP_MM).ceil() as usize).max(32);
            let ds = length / samples as f64;
            let mut previous: Option<Joints> = None;
            let mut reach_reported = false;
            let mut pose_reported = false;
            let mut wrap_reported = false;
            let mut worst_rate: Option<(f64, usize, f64, Vector3<f64>)> = None;
            for i in 0..=samples {
                let along = ds * i as f64;
                let p = kind.point_at(start, along);
                let q = match solve(&p) {
                    Ok(q) => q,
                    Err(e) => {
                        if !reach_reported {
                            out.push(refuse(at(along, p), RefusalReason::Unreachable(e)));
                            reach_reported = true;
                        }
                        previous = None;
                        continue;
                    }
                };
                if let (false, Err(problem)) = (pose_reported, geometry.check_pose_with(&q, limits))
                {
                    out.push(refuse(at(along, p), RefusalReason::Pose(problem)));
                    pose_reported = true;
                }
                // theta1 is -180..180 degrees: a jump of more than half a turn between
                // neighbouring samples is the path crossing the range's end, not a fast turn.
                if let (Some(q0), false) = (previous, wrap_reported) {
                    if (q[0] - q0[0]).abs() > std::f64::consts::PI {
                        out.push(refuse(at(along, p), RefusalReason::Theta1WrapsAround));
                        wrap_reported = true;
                    }
                }
                if let (Some(q0), true) = (previous, feed_ok && ds > 0.0) {
                    let dt = ds / spec.feed_mm_s;
                    for joint in 0..6 {
                        let rate = wrap_angle(q[joint] - q0[joint]).abs() / dt;
                        if rate > allowed && worst_rate.is_none_or(|w| rate > w.0) {
                            let first = worst_rate.map_or((along, p), |w| (w.2, w.3));
                            worst_rate = Some((rate, joint, first.0, first.1));
                        }
                    }
                }
                previous = Some(q);
            }
            if let Some((rate, joint, along, point)) = worst_rate {
                out.push(refuse(
                    at(along, point),
                    RefusalReason::JointRateTooHigh {
                        joint,
                        rate_rad_s: rate,
                        allowed_rad_s: allowed,
                        max_feed_mm_s: spec.feed_mm_s * allowed / rate,
                    },
                ));
            }
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Job files

/// One problem in a job file, with its place.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// File name as given to [`Job::from_toml`].
    pub file: String,
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1 (characters).
    pub column: usize,
    /// What is wrong.
    pub message: String,
    /// What would be right, if there is something to say.
    pub help: Option<String>,
    /// The source line.
    pub source_line: String,
    /// Width of the marked span on that line, characters (at least 1).
    pub width: usize,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}:{}:{}: error: {}",
            self.file, self.line, self.column, self.message
        )?;
        let gutter = self.line.to_string();
        let pad = " ".repeat(gutter.len());
        writeln!(f, "{pad} |")?;
        writeln!(f, "{gutter} | {}", self.source_line)?;
        write!(
            f,
            "{pad} | {}{}",
            " ".repeat(self.column.saturating_sub(1)),
            "^".repeat(self.width.max(1))
        )?;
        if let Some(help) = &self.help {
            write!(f, "\n{pad} = help: {help}")?;
        }
        Ok(())
    }
}

/// Everything wrong with a job file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JobFileError {
    /// The problems, in file order.
    pub diagnostics: Vec<Diagnostic>,
}

impl std::error::Error for JobFileError {}

impl fmt::Display for JobFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

/// Collects diagnostics against one source text.
struct Report<'a> {
    file: &'a str,
    source: &'a str,
    diagnostics: Vec<Diagnostic>,
}

impl Report<'_> {
    fn error(&mut self, span: Range<usize>, message: impl Into<String>, help: Option<&str>) {
        let start = span.start.min(self.source.len());
        let start = (0..=start)
            .rev()
            .find(|&i| self.source.is_char_boundary(i))
            .unwrap_or(0);
        let line_start = self.source[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = self.source[start..]
            .find('\n')
            .map_or(self.source.len(), |i| start + i);
        let line = self.source[..start].matches('\n').count() + 1;
        let column = self.source[line_start..start].chars().count() + 1;
        let end = span.end.clamp(start, line_end);
        let end = (end..=line_end)
            .find(|&i| self.source.is_char_boundary(i))
            .unwrap_or(line_end);
        let width = self.source[start..end].chars().count().max(1);
        self.diagnostics.push(Diagnostic {
            file: self.file.to_string(),
            line,
            column,
            message: message.into(),
            help: help.map(str::to_string),
            source_line: self.source[line_start..line_end]
                .trim_end_matches('\r')
                .to_string(),
            width,
        });
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJob {
    name: Spanned<String>,
    start: Spanned<[f64; 3]>,
    #[serde(default)]
    elbow: Option<Spanned<RawElbow>>,
    tool: Spanned<RawTool>,
    #[serde(default)]
    defaults: Option<RawDefaults>,
    #[serde(default, rename = "segment")]
    segments: Vec<Spanned<RawSegment>>,
}

#[derive(Deserialize, Clone, Copy)]
enum RawElbow {
    #[serde(rename = "up")]
    Up,
    #[serde(rename = "down")]
    Down,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTool {
    #[serde(default)]
    approach: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    orientation: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    rpy_deg: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDefaults {
    #[serde(default)]
    feed_mm_s: Option<Spanned<f64>>,
    #[serde(default)]
    accel_mm_s2: Option<Spanned<f64>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
enum RawKind {
    #[serde(rename = "line")]
    Line,
    #[serde(rename = "arc")]
    Arc,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSegment {
    kind: Spanned<RawKind>,
    #[serde(default)]
    end: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    plane: Option<Spanned<Plane>>,
    #[serde(default)]
    center: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    direction: Option<Spanned<Direction>>,
    #[serde(default)]
    feed_mm_s: Option<Spanned<f64>>,
    #[serde(default)]
    accel_mm_s2: Option<Spanned<f64>>,
}

/// Help for a toml/serde message, where one can be guessed.
fn help_for(message: &str) -> Option<&'static str> {
    if message.contains("missing field `kind`") {
        Some("each [[segment]] needs kind = \"line\" or kind = \"arc\"")
    } else if message.contains("missing field `tool`") {
        Some(
            "add a [tool] table with approach = [ax, ay, az] and orientation = [ox, oy, oz], or rpy_deg = [roll, pitch, yaw]",
        )
    } else if message.contains("missing field `start`") {
        Some("add start = [x, y, z] (mm)")
    } else if message.contains("missing field `name`") {
        Some("add name = \"...\"")
    } else if message.contains("invalid length") || message.contains("expected an array") {
        Some("a point or vector is an array of three numbers, e.g. [600.0, 0.0, 100.0]")
    } else if message.contains("unknown variant") {
        Some("use one of the values the message lists, in lower case and in quotes")
    } else if message.contains("unknown field") {
        Some("see docs/jobs.md for the keys of each table")
    } else {
        None
    }
}

fn vector(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Job {
    /// Parses a job file (the TOML format of `docs/jobs.md`). `file` names the source in
    /// diagnostics. All problems found are reported, each with line and column; a TOML syntax
    /// error stops the parse at the first.
    pub fn from_toml(source: &str, file: &str) -> Result<Job, JobFileError> {
        let mut report = Report {
            file,
            source,
            diagnostics: Vec::new(),
        };
        let raw: RawJob = match toml::from_str(source) {
            Ok(raw) => raw,
            Err(e) => {
                let message = e.message().trim().to_string();
                let help = help_for(&message);
                report.error(e.span().unwrap_or(0..0), message, help);
                return Err(JobFileError {
                    diagnostics: report.diagnostics,
                });
            }
        };
        let job = lower(raw, &mut report);
        match job {
            Some(job) if report.diagnostics.is_empty() => Ok(job),
            _ => Err(JobFileError {
                diagnostics: report.diagnostics,
            }),
        }
    }
}

/// Checks that every number of a spanned array is finite.
fn finite3(v: &Spanned<[f64; 3]>, what: &str, report: &mut Report) -> bool {
    let ok = v.get_ref().iter().all(|x| x.is_finite());
    if !ok {
        report.error(
            v.span(),
            format!("{what} must be finite numbers"),
            Some("give three ordinary numbers (no inf or nan)"),
        );
    }
    ok
}

/// Turns the raw file into a job, collecting every problem.
fn lower(raw: RawJob, report: &mut Report) -> Option<Job> {
    let mut ok = true;
    if raw.name.get_ref().trim().is_empty() {
        report.error(
            raw.name.span(),
            "the job name is empty",
            Some("give the job a name, e.g. name = \"edge-x-100\""),
        );
        ok = false;
    }
    ok &= finite3(&raw.start, "start", report);
    let orientation = lower_tool(&raw.tool, report);
    ok &= orientation.is_some();
    let defaults = raw.defaults.as_ref();
    let default_feed = defaults.and_then(|d| d.feed_mm_s.as_ref());
    let default_accel = defaults.and_then(|d| d.accel_mm_s2.as_ref());
    for value in [default_feed, default_accel].into_iter().flatten() {
        if !(*value.get_ref() > 0.0 && value.get_ref().is_finite()) {
            report.error(
                value.span(),
                format!("must be a positive number, not {}", value.get_ref()),
                Some("feed_mm_s is the path speed in mm/s, accel_mm_s2 the ramp in mm/s^2"),
            );
            ok = false;
        }
    }
    if raw.segments.is_empty() {
        report.error(
            0..0,
            "the job has no segments",
            Some("add at least one [[segment]] table with kind, end, feed_mm_s and accel_mm_s2"),
        );
        ok = false;
    }
    let mut segments = Vec::with_capacity(raw.segments.len());
    for (index, segment) in raw.segments.iter().enumerate() {
        match lower_segment(index, segment, default_feed, default_accel, report) {
            Some(s) => segments.push(s),
            None => ok = false,
        }
    }
    if !ok {
        return None;
    }
    Some(Job {
        name: raw.name.get_ref().clone(),
        start: vector(raw.start.get_ref()),
        orientation: orientation?,
        elbow: match raw.elbow.map(|e| *e.get_ref()) {
            None | Some(RawElbow::Up) => Elbow::Up,
            Some(RawElbow::Down) => Elbow::Down,
        },
        segments,
    })
}

/// The tool orientation: approach + orientation vectors, or roll-pitch-yaw.
fn lower_tool(tool: &Spanned<RawTool>, report: &mut Report) -> Option<Matrix3<f64>> {
    let t = tool.get_ref();
    match (&t.approach, &t.orientation, &t.rpy_deg) {
        (Some(a), Some(o), None) => {
            if !(finite3(a, "approach", report) & finite3(o, "orientation", report)) {
                return None;
            }
            let (av, ov) = (vector(a.get_ref()), vector(o.get_ref()));
            if av.norm() < 1e-9 {
                report.error(
                    a.span(),
                    "the approach vector is zero",
                    Some("give the direction the tool points in, e.g. [1.0, 0.0, 0.0]"),
                );
                return None;
            }
            if ov.norm() < 1e-9 {
                report.error(
                    o.span(),
                    "the orientation vector is zero",
                    Some("give a direction perpendicular to the approach vector"),
                );
                return None;
            }
            let cos = av.dot(&ov) / (av.norm() * ov.norm());
            if cos.abs() > 1e-3 {
                report.error(
                    o.span(),
                    format!(
                        "the orientation vector is not perpendicular to the approach vector (they are {:.2}° apart)",
                        cos.clamp(-1.0, 1.0).acos().to_degrees()
                    ),
                    Some("o must be perpendicular to a (a . o = 0); the lengths do not matter"),
                );
                return None;
            }
            rotation_from_approach(av, ov)
        }
        (None, None, Some(rpy)) => {
            if !finite3(rpy, "rpy_deg", report) {
                return None;
            }
            let [roll, pitch, yaw] = rpy.get_ref().map(f64::to_radians);
            Some(rotation_from_rpy(roll, pitch, yaw))
        }
        (None, None, None) => {
            report.error(
                tool.span(),
                "the [tool] table gives no orientation",
                Some(
                    "give approach = [..] and orientation = [..], or rpy_deg = [roll, pitch, yaw]",
                ),
            );
            None
        }
        (Some(a), None, None) => {
            report.error(
                a.span(),
                "the approach vector needs an orientation vector beside it",
                Some("add orientation = [ox, oy, oz], perpendicular to the approach vector"),
            );
            None
        }
        (None, Some(o), None) => {
            report.error(
                o.span(),
                "the orientation vector needs an approach vector beside it",
                Some("add approach = [ax, ay, az]"),
            );
            None
        }
        (_, _, Some(rpy)) => {
            report.error(
                rpy.span(),
                "give either rpy_deg or approach and orientation, not both",
                Some("remove rpy_deg or the approach and orientation vectors"),
            );
            None
        }
    }
}

/// One segment table.
fn lower_segment(
    index: usize,
    segment: &Spanned<RawSegment>,
    default_feed: Option<&Spanned<f64>>,
    default_accel: Option<&Spanned<f64>>,
    report: &mut Report,
) -> Option<SegmentSpec> {
    let s = segment.get_ref();
    let table = segment.span();
    let kind = *s.kind.get_ref();
    let mut ok = true;
    let kind_name = if kind == RawKind::Line { "line" } else { "arc" };
    let mut require =
        |value: Option<&Spanned<[f64; 3]>>, key: &str, report: &mut Report| match value {
            Some(v) => {
                if !finite3(v, key, report) {
                    ok = false;
                }
                Some(vector(v.get_ref()))
            }
            None => {
                report.error(
                    s.kind.span(),
                    format!("segment {index} ({kind_name}) has no `{key}`"),
                    Some(&format!("add {key} = [x, y, z] (mm) to this [[segment]]")),
                );
                ok = false;
                None
            }
        };
    let end = require(s.end.as_ref(), "end", report);
    let center = if kind == RawKind::Arc {
        require(s.center.as_ref(), "center", report)
    } else {
        None
    };
    if kind == RawKind::Line {
        let extras: [(Option<Range<usize>>, &str); 3] = [
            (s.plane.as_ref().map(Spanned::span), "plane"),
            (s.center.as_ref().map(Spanned::span), "center"),
            (s.direction.as_ref().map(Spanned::span), "direction"),
        ];
        for (span, key) in extras {
            if let Some(span) = span {
                report.error(
                    span,
                    format!("`{key}` is for arcs, but segment {index} is a line"),
                    Some("remove it, or make the segment kind = \"arc\""),
                );
                ok = false;
            }
        }
    }
    let plane = s.plane.as_ref().map(|p| *p.get_ref());
    let direction = s.direction.as_ref().map(|d| *d.get_ref());
    if kind == RawKind::Arc {
        if plane.is_none() {
            report.error(
                s.kind.span(),
                format!("segment {index} (arc) has no `plane`"),
                Some("add plane = \"xy\", \"yz\" or \"zx\""),
            );
            ok = false;
        }
        if direction.is_none() {
            report.error(
                s.kind.span(),
                format!("segment {index} (arc) has no `direction`"),
                Some(
                    "add direction = \"ccw\" or \"cw\" (seen from the positive normal of the plane)",
                ),
            );
            ok = false;
        }
    }
    let mut number = |own: Option<&Spanned<f64>>,
                      default: Option<&Spanned<f64>>,
                      key: &str,
                      report: &mut Report| {
        match own {
            Some(v) => {
                let x = *v.get_ref();
                if !(x > 0.0 && x.is_finite()) {
                    report.error(
                        v.span(),
                        format!("{key} must be a positive number, not {x}"),
                        Some("feed_mm_s is the path speed in mm/s, accel_mm_s2 the ramp in mm/s^2"),
                    );
                    ok = false;
                }
                x
            }
            None => match default {
                Some(d) => *d.get_ref(),
                None => {
                    report.error(
                        table.start..table.start + 1,
                        format!("segment {index} has no `{key}` and there is no default"),
                        Some(&format!(
                            "add {key} = ... to this [[segment]], or to a [defaults] table"
                        )),
                    );
                    ok = false;
                    0.0
                }
            },
        }
    };
    let feed_mm_s = number(s.feed_mm_s.as_ref(), default_feed, "feed_mm_s", report);
    let accel_mm_s2 = number(s.accel_mm_s2.as_ref(), default_accel, "accel_mm_s2", report);
    if !ok {
        return None;
    }
    let kind = match kind {
        RawKind::Line => Segment::Line { end: end? },
        RawKind::Arc => Segment::Arc {
            plane: plane?,
            center: center?,
            end: end?,
            direction: direction?,
        },
    };
    Some(SegmentSpec {
        kind,
        feed_mm_s,
        accel_mm_s2,
    })
}

/// A number as TOML writes it back exactly (always with a decimal point or exponent).
fn number(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn array(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", number(v.x), number(v.y), number(v.z))
}

impl Job {
    /// The job in the file format of `docs/jobs.md` (orientation as approach and orientation
    /// vectors); [`Job::from_toml`] reads it back to the same job.
    pub fn to_toml(&self) -> String {
        let mut out = String::new();
        let name = toml::Value::String(self.name.clone()).to_string();
        out.push_str(&format!("name = {name}\n"));
        out.push_str(&format!("start = {}\n", array(&self.start)));
        out.push_str(&format!("elbow = \"{}\"\n\n[tool]\n", self.elbow));
        let a = self.orientation.column(2).into_owned();
        let o = self.orientation.column(1).into_owned();
        out.push_str(&format!("approach = {}\n", array(&a)));
        out.push_str(&format!("orientation = {}\n", array(&o)));
        for s in &self.segments {
            out.push_str("\n[[segment]]\n");
            match &s.kind {
                Segment::Line { end } => {
                    out.push_str(&format!("kind = \"line\"\nend = {}\n", array(end)));
                }
                Segment::Arc {
                    plane,
                    center,
                    end,
                    direction,
                } => {
                    out.push_str(&format!(
                        "kind = \"arc\"\nplane = \"{}\"\ncenter = {}\nend = {}\ndirection = \"{}\"\n",
                        plane.name(),
                        array(center),
                        array(end),
                        direction.name()
                    ));
                }
            }
            out.push_str(&format!(
                "feed_mm_s = {}\naccel_mm_s2 = {}\n",
                number(s.feed_mm_s),
                number(s.accel_mm_s2)
            ));
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Default suite

/// Center of the test cube, mm.
pub const CUBE_CENTER: [f64; 3] = [600.0, 0.0, 100.0];

/// Side of the test cube, mm.
pub const CUBE_SIDE_MM: f64 = 200.0;

/// The feed the suite's percentages refer to, mm/s.
pub const SUITE_FEED_MM_S: f64 = 500.0;

/// The suite's ramp, mm/s^2 (about 0.5 g: 25 mm to reach 500 mm/s).
pub const SUITE_ACCEL_MM_S2: f64 = 5_000.0;

/// The suite's tool orientation: pointing forward along +x (a = +x), o = -y, n = +z. Then
/// theta2 + theta3 + theta4 = 0, theta6 = 90° and theta5 = 90° - theta1, mid-range all along.
pub fn tool_forward() -> Matrix3<f64> {
    rotation_from_approach(Vector3::x(), -Vector3::y()).expect("perpendicular")
}

/// The suite's tilted tool: forward and 30° down (a = (cos 30°, 0, -sin 30°)), o = -y; all
/// wrist joints move along a path.
pub fn tool_tilted() -> Matrix3<f64> {
    let t = 30f64.to_radians();
    rotation_from_approach(Vector3::new(t.cos(), 0.0, -t.sin()), -Vector3::y())
        .expect("perpendicular")
}

/// The built-in test suite (25 jobs, see the module docs): for each of 100 %, 50 % and 10 % of
/// [`SUITE_FEED_MM_S`], the lines `edge-x` (radial, (500, -100, 0) to (700, -100, 0)), `edge-y`
/// (lateral, crossing y = 0, on the top far edge), `edge-z` (vertical, near face) and
/// `diagonal-space` (corner to opposite corner, 346 mm, tilted tool); `diagonal-face` (across
/// the top face) at 100 %; at 100 % full circles of radius 45 mm about the cube center in the
/// XY, YZ and ZX planes in both directions; at 50 % and 10 % 270° arcs of radius 60 mm from 45°
/// in the three planes, clockwise at one feed and counter-clockwise at the other. Every
/// segment ramps at [`SUITE_ACCEL_MM_S2`]; every job is a single segment.
pub fn default_suite() -> Vec<Job> {
    let c = vector(&CUBE_CENTER);
    let h = CUBE_SIDE_MM / 2.0;
    let corner = |sx: f64, sy: f64, sz: f64| c + Vector3::new(sx * h, sy * h, sz * h);
    let job = |name: String, start: Vector3<f64>, orientation, kind, percent: f64| Job {
        name,
        start,
        orientation,
        elbow: Elbow::Up,
        segments: vec![SegmentSpec {
            kind,
            feed_mm_s: SUITE_FEED_MM_S * percent / 100.0,
            accel_mm_s2: SUITE_ACCEL_MM_S2,
        }],
    };
    let line = |end| Segment::Line { end };
    let lines = [
        (
            "edge-x",
            corner(-1.0, -1.0, -1.0),
            corner(1.0, -1.0, -1.0),
            tool_forward(),
        ),
        (
            "edge-y",
            corner(1.0, -1.0, 1.0),
            corner(1.0, 1.0, 1.0),
            tool_forward(),
        ),
        (
            "edge-z",
            corner(-1.0, 1.0, -1.0),
            corner(-1.0, 1.0, 1.0),
            tool_forward(),
        ),
        (
            "diagonal-space",
            corner(-1.0, -1.0, -1.0),
            corner(1.0, 1.0, 1.0),
            tool_tilted(),
        ),
    ];
    let mut suite = Vec::new();
    for percent in [100.0, 50.0, 10.0] {
        for (name, from, to, tool) in &lines {
            suite.push(job(
                format!("{name}-{percent}"),
                *from,
                *tool,
                line(*to),
                percent,
            ));
        }
        if percent == 100.0 {
            suite.push(job(
                "diagonal-face-100".into(),
                corner(-1.0, 1.0, 1.0),
                tool_forward(),
                line(corner(1.0, -1.0, 1.0)),
                percent,
            ));
        }
    }
    let planes = [Plane::XY, Plane::YZ, Plane::ZX];
    for plane in planes {
        let [iu, _, _] = plane.axes();
        for direction in [Direction::Ccw, Direction::Cw] {
            let mut start = c;
            start[iu] += 45.0;
            suite.push(job(
                format!("circle-{}-{}-100", plane.name(), direction.name()),
                start,
                tool_forward(),
                Segment::Arc {
                    plane,
                    center: c,
                    end: start,
                    direction,
                },
                100.0,
            ));
        }
    }
    for (percent, first) in [(50.0, Direction::Cw), (10.0, Direction::Ccw)] {
        for (k, plane) in planes.into_iter().enumerate() {
            let direction = if k % 2 == 0 {
                first
            } else if first == Direction::Cw {
                Direction::Ccw
            } else {
                Direction::Cw
            };
            let [iu, iv, _] = plane.axes();
            let at = |angle_deg: f64| {
                let a = angle_deg.to_radians();
                let mut p = c;
                p[iu] += 60.0 * a.cos();
                p[iv] += 60.0 * a.sin();
                p
            };
            let sweep = match direction {
                Direction::Ccw => 270.0,
                Direction::Cw => -270.0,
            };
            suite.push(job(
                format!("arc-{}-{}-{percent}", plane.name(), direction.name()),
                at(45.0),
                tool_forward(),
                Segment::Arc {
                    plane,
                    center: c,
                    end: at(45.0 + sweep),
                    direction,
                },
                percent,
            ));
        }
    }
    suite
}

/// A Markdown table of `jobs` (name, path, start, end, length, feed, ramp, approach vector), one
/// row per segment: the
/// suite's table in `docs/jobs.md` is this text for [`default_suite`] (a test keeps it fresh).
pub fn suite_markdown(jobs: &[Job]) -> String {
    let mm = |p: &Vector3<f64>| format!("({:.1}, {:.1}, {:.1})", p.x, p.y, p.z);
    let mut out = String::from(
        "| job | path | start (mm) | end (mm) | length (mm) | feed (mm/s) | accel (mm/s^2) | tool a |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for job in jobs {
        for (start, s) in job.segment_starts().iter().zip(&job.segments) {
            let path = match &s.kind {
                Segment::Line { .. } => "line".to_string(),
                Segment::Arc {
                    plane,
                    center,
                    direction,
                    ..
                } => format!(
                    "arc {} {} about {}, r {:.1}, {:.0}°",
                    plane.name(),
                    direction.name(),
                    mm(center),
                    s.kind.radius_mm(start),
                    s.kind.sweep_rad(start).to_degrees()
                ),
            };
            out.push_str(&format!(
                "| `{}` | {} | {} | {} | {:.1} | {} | {} | ({:.2}, {:.2}, {:.2}) |\n",
                job.name,
                path,
                mm(start),
                mm(&s.end()),
                s.kind.length_mm(start),
                s.feed_mm_s,
                s.accel_mm_s2,
                job.orientation[(0, 2)],
                job.orientation[(1, 2)],
                job.orientation[(2, 2)]
            ));
        }
    }
    out
}
