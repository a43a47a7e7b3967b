//! Random reachable motion jobs across the whole working range (issue #7): the notes' advice is
//! to test on random reachable paths, not only tidy ones, and the default suite's test cube
//! covers only a small part of the range.
//!
//! [`random_jobs`] makes [`RandomSpec::count`] one-segment jobs, deterministic for a
//! [`RandomSpec::seed`]: 3-D straight lines and 2-D circular arcs (in all three planes, both
//! directions, partial arcs from 20° to 340° and full circles), taken in turn from the
//! [`Region`]s, which together cover the working range of [`Limits::PAPER`]:
//!
//! | region | the path | the checks allow |
//! |---|---|---|
//! | `base` | comes within [`BASE_R_MM`] of the base axis (theta1 turns fast) | r >= 200 mm |
//! | `reach` | goes beyond [`REACH_MM`] from the shoulder (near full stretch) | R <= 920 mm |
//! | `high` | stays above z = [`HIGH_Z_MM`] (the shoulder is at z = 0) | |
//! | `low` | stays below z = [`LOW_Z_MM`] | |
//! | `xcross` | X takes both signs, by [`CROSS_MARGIN_MM`] (theta1 crosses ±90°: behind the base) | |
//! | `ycross` | Y takes both signs in front of the base (theta1 crosses 0) | |
//! | `middle` | none of the above | |
//!
//! Regions may overlap (a `base` path may also be `high`); a job is named after the region it
//! was drawn for, with its index in that region: `rnd-s7-base-3` is the fourth `base` job of
//! seed 7. Slot `i` of the round-robin draws from its own stream of the seed, so the first `n`
//! jobs of a larger `count` are the same jobs whenever the same slots succeed.
//!
//! # Tool, elbow, grid
//!
//! Every job holds one of the suite's tool orientations ([`tool_forward`] or [`tool_tilted`],
//! at random), elbow up. With a held orientation theta1 can only move about 85° either side of
//! the tool's heading (theta5 = 90° - theta1 for the forward tool; the tilted tool reaches
//! theta2 + theta3 + theta4 = -90° at ±90°), so the orientation is turned about the base axis
//! towards the path: not at all for paths drawn within 45° of +X (the suite's own orientations),
//! else by the multiple of 30° nearest the path's azimuth (±90° exactly for `xcross`). Paths on
//! which theta1 would pass ±180° (Y changing sign behind the base) are not drawn: theta1's
//! range ends there. Half the jobs (at random) have every point of their description (start,
//! end, arc center) on the output-unit grid ([`GRID_MM`]); an on-grid arc's end is the grid
//! point nearest its circle. The others are off the grid.
//!
//! # Acceptance and bounds
//!
//! A drawn job is kept only if it lies in its region and [`Job::check_job`] accepts it with
//! [`Limits::PAPER`] at the spec's feed and joint rate. A slot makes at most
//! [`RandomSpec::attempts_per_job`] draws; a slot that finds no job is left out, so
//! [`random_jobs`] may return fewer than `count` jobs (never loops forever). The checks do not
//! know about the DDA: at a high feed some jobs may still be refused by `dda::JobDda::new`.

use crate::job::{
    Direction, Job, Plane, SUITE_ACCEL_MM_S2, SUITE_FEED_MM_S, Segment, SegmentSpec, tool_forward,
    tool_tilted,
};
use crate::kinematics::{Elbow, Geometry, Limits};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::f64::consts::PI;

/// Output-unit grid of on-grid jobs, mm (the paper's 0.1 mm unit; also on the 0.05 mm grid).
pub const GRID_MM: f64 = 0.1;

/// A `base` path comes nearer than this to the base axis, mm.
pub const BASE_R_MM: f64 = 300.0;

/// A `reach` path goes farther than this from the shoulder, mm.
pub const REACH_MM: f64 = 870.0;

/// A `high` path stays above this z, mm.
pub const HIGH_Z_MM: f64 = 350.0;

/// A `low` path stays below this z, mm.
pub const LOW_Z_MM: f64 = -250.0;

/// An `xcross` (`ycross`) path has X (Y) below `-CROSS_MARGIN_MM` and above `+CROSS_MARGIN_MM`.
pub const CROSS_MARGIN_MM: f64 = 10.0;

/// Default bound on the draws per job.
pub const ATTEMPTS_PER_JOB: usize = 1_000;

/// Where in the working range a random job lives (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Region {
    /// Near the base axis.
    Base,
    /// Near full reach.
    Reach,
    /// High above the shoulder.
    High,
    /// Low below the shoulder.
    Low,
    /// X crosses zero.
    CrossX,
    /// Y crosses zero.
    CrossY,
    /// Everything else.
    Middle,
}

impl Region {
    /// Every region, in round-robin order.
    pub const ALL: [Region; 7] = [
        Region::Base,
        Region::Reach,
        Region::High,
        Region::Low,
        Region::CrossX,
        Region::CrossY,
        Region::Middle,
    ];

    /// The name used in job names: "base", "reach", "high", "low", "xcross", "ycross",
    /// "middle".
    pub fn name(self) -> &'static str {
        match self {
            Region::Base => "base",
            Region::Reach => "reach",
            Region::High => "high",
            Region::Low => "low",
            Region::CrossX => "xcross",
            Region::CrossY => "ycross",
            Region::Middle => "middle",
        }
    }

    /// The region a random job's name (`rnd-s<seed>-<region>-<index>`) gives.
    pub fn of_job_name(name: &str) -> Option<Region> {
        let mut parts = name.rsplitn(3, '-');
        let _index = parts.next()?;
        let region = parts.next()?;
        parts.next()?.starts_with("rnd-s").then_some(())?;
        Region::ALL.into_iter().find(|r| r.name() == region)
    }

    /// Whether the path through `points` lies in this region.
    fn contains(self, points: &[Vector3<f64>]) -> bool {
        let bounds = Bounds::of(points);
        match self {
            Region::Base => bounds.r_min < BASE_R_MM,
            Region::Reach => bounds.reach_max > REACH_MM,
            Region::High => bounds.z_min > HIGH_Z_MM,
            Region::Low => bounds.z_max < LOW_Z_MM,
            Region::CrossX => bounds.crosses(0),
            Region::CrossY => bounds.crosses(1),
            Region::Middle => Region::ALL[..6].iter().all(|other| !other.contains(points)),
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomSpec {
    /// Jobs wanted (fewer may come back, see the module docs).
    pub count: usize,
    /// Seed; the same spec gives the same jobs.
    pub seed: u64,
    /// Feed of every segment, mm/s; the checks run at this feed.
    pub feed_mm_s: f64,
    /// Acceleration of every segment, mm/s^2.
    pub accel_mm_s2: f64,
    /// Joint rate limit the checks use, rad/s (a profile's `max_joint_rate_rad_s()`).
    pub max_joint_rate_rad_s: f64,
    /// Draws per job before its slot is given up.
    pub attempts_per_job: usize,
}

impl RandomSpec {
    /// `count` jobs of `seed` at the suite's feed and ramp ([`SUITE_FEED_MM_S`],
    /// [`SUITE_ACCEL_MM_S2`]), checked against `max_joint_rate_rad_s`, with
    /// [`ATTEMPTS_PER_JOB`] draws per job.
    pub fn new(count: usize, seed: u64, max_joint_rate_rad_s: f64) -> RandomSpec {
        RandomSpec {
            count,
            seed,
            feed_mm_s: SUITE_FEED_MM_S,
            accel_mm_s2: SUITE_ACCEL_MM_S2,
            max_joint_rate_rad_s,
            attempts_per_job: ATTEMPTS_PER_JOB,
        }
    }
}

/// Up to `spec.count` random reachable one-segment jobs, region by region in turn (slot `i` draws
/// for `Region::ALL[i % 7]`), lines and arcs alternating within a region; every job lies in its
/// region and passes [`Job::check_job`] on `geometry` with [`Limits::PAPER`]. A slot gives up
/// after `spec.attempts_per_job` draws, so fewer jobs may come back.
pub fn random_jobs(spec: &RandomSpec, geometry: &Geometry) -> Vec<Job> {
    let mut jobs = Vec::with_capacity(spec.count);
    let mut per_region = [0usize; Region::ALL.len()];
    for slot in 0..spec.count {
        let k = slot % Region::ALL.len();
        let region = Region::ALL[k];
        let arc = (slot / Region::ALL.len()) % 2 == 1;
        let mut rng = SplitMix64::new(spec.seed, slot as u64);
        let name = format!("rnd-s{}-{}-{}", spec.seed, region.name(), per_region[k]);
        let found = (0..spec.attempts_per_job).find_map(|_| {
            let job = draw(&mut rng, region, arc, &name, spec);
            let points = path_points(&job);
            let keep = region.contains(&points)
                && !crosses_theta1_limit(&points)
                && job
                    .check_job(geometry, &Limits::PAPER, spec.max_joint_rate_rad_s)
                    .is_ok();
            keep.then_some(job)
        });
        if let Some(job) = found {
            per_region[k] += 1;
            jobs.push(job);
        }
    }
    jobs
}

/// splitmix64 (Steele, Lea and Flood 2014): a small, good 64-bit generator; one stream per
/// (seed, slot).
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64, slot: u64) -> SplitMix64 {
        let mut base = SplitMix64(seed);
        let mixed = base.next_u64() ^ slot.wrapping_mul(0xd605_bbb5_8c8a_bbed);
        SplitMix64(mixed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// True with probability `p`.
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[(self.next_u64() % items.len() as u64) as usize]
    }

    /// Uniform on the unit sphere.
    fn direction(&mut self) -> Vector3<f64> {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, 2.0 * PI);
        let s = (1.0 - z * z).sqrt();
        Vector3::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// The point at distance `r` from the base axis, azimuth `phi`, height `z`.
fn cylindrical(r: f64, phi: f64, z: f64) -> Vector3<f64> {
    Vector3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A path azimuth: within 45° of +X half the time, else 45° to 165° either side.
fn azimuth(rng: &mut SplitMix64) -> f64 {
    let deg = if rng.chance(0.5) {
        rng.range(-45.0, 45.0)
    } else {
        rng.pick(&[-1.0, 1.0]) * rng.range(45.0, 165.0)
    };
    deg.to_radians()
}

/// The turn of the tool about the base axis for a path at azimuth `phi`: 0 within 45° of +X,
/// else the nearest multiple of 30°.
fn heading(phi: f64) -> f64 {
    let step = 30f64.to_radians();
    if phi.abs() <= 45f64.to_radians() {
        0.0
    } else {
        (phi / step).round() * step
    }
}

/// Where a drawn path is anchored: a point that must be on it, how far along the path it sits
/// (0 = the start), and the tool's turn about the base axis.
struct Anchor {
    point: Vector3<f64>,
    fraction: f64,
    heading: f64,
}

fn anchor(rng: &mut SplitMix64, region: Region) -> Anchor {
    let free = |point: Vector3<f64>, phi: f64| Anchor {
        point,
        fraction: 0.0,
        heading: heading(phi),
    };
    match region {
        Region::Base => {
            let phi = azimuth(rng);
            free(
                cylindrical(rng.range(200.0, BASE_R_MM), phi, rng.range(-350.0, 550.0)),
                phi,
            )
        }
        Region::Reach => {
            let phi = azimuth(rng);
            let reach = rng.range(REACH_MM, 915.0);
            let elevation = rng.range(-50.0f64, 60.0).to_radians();
            free(
                cylindrical(reach * elevation.cos(), phi, reach * elevation.sin()),
                phi,
            )
        }
        Region::High => {
            let phi = azimuth(rng);
            free(
                cylindrical(rng.range(200.0, 700.0), phi, rng.range(HIGH_Z_MM, 750.0)),
                phi,
            )
        }
        Region::Low => {
            let phi = azimuth(rng);
            free(
                cylindrical(rng.range(200.0, 700.0), phi, rng.range(-700.0, LOW_Z_MM)),
                phi,
            )
        }
        Region::CrossX | Region::CrossY => {
            let phi = if region == Region::CrossX {
                rng.pick(&[-PI / 2.0, PI / 2.0])
            } else {
                0.0
            };
            let point = cylindrical(rng.range(250.0, 800.0), phi, rng.range(-400.0, 500.0));
            Anchor {
                // Exactly on the axis: the crossing itself.
                point: if region == Region::CrossX {
                    Vector3::new(0.0, point.y, point.z)
                } else {
                    Vector3::new(point.x, 0.0, point.z)
                },
                fraction: rng.range(0.2, 0.8),
                heading: phi,
            }
        }
        Region::Middle => {
            let phi = azimuth(rng);
            free(
                cylindrical(
                    rng.range(BASE_R_MM, 800.0),
                    phi,
                    rng.range(LOW_Z_MM, HIGH_Z_MM),
                ),
                phi,
            )
        }
    }
}

/// One draw: a line or an arc through the region's anchor.
fn draw(rng: &mut SplitMix64, region: Region, arc: bool, name: &str, spec: &RandomSpec) -> Job {
    let anchor = anchor(rng, region);
    let tool = if rng.chance(0.5) {
        tool_forward()
    } else {
        tool_tilted()
    };
    let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), anchor.heading);
    let orientation: Matrix3<f64> = turn.matrix() * tool;
    let on_grid = rng.chance(0.5);
    let near_base = region == Region::Base;
    let (start, kind) = if arc {
        let planes: &[Plane] = match region {
            Region::CrossX => &[Plane::XY, Plane::ZX],
            Region::CrossY => &[Plane::XY, Plane::YZ],
            _ => &[Plane::XY, Plane::YZ, Plane::ZX],
        };
        let plane = rng.pick(planes);
        let direction = rng.pick(&[Direction::Ccw, Direction::Cw]);
        let radius = rng.range(10.0, if near_base { 80.0 } else { 150.0 });
        let sweep = if rng.chance(1.0 / 6.0) {
            2.0 * PI
        } else {
            rng.range(20.0f64, 340.0).to_radians()
        };
        let shape = ArcShape {
            plane,
            direction,
            radius,
            angle: rng.range(0.0, 2.0 * PI),
            sweep,
        };
        arc_through(&anchor, &shape)
    } else {
        let length = rng.range(30.0, if near_base { 250.0 } else { 400.0 });
        let d = rng.direction() * length;
        let start = anchor.point - d * anchor.fraction;
        (start, Segment::Line { end: start + d })
    };
    let (start, kind) = if on_grid {
        snap_segment(&start, &kind)
    } else {
        (start, kind)
    };
    Job {
        name: name.to_string(),
        start,
        orientation,
        elbow: Elbow::Up,
        segments: vec![SegmentSpec {
            kind,
            feed_mm_s: spec.feed_mm_s,
            accel_mm_s2: spec.accel_mm_s2,
        }],
    }
}

/// An arc's shape, apart from where it is.
struct ArcShape {
    plane: Plane,
    direction: Direction,
    radius: f64,
    /// Angle of the anchor seen from the center, in the plane (from u towards v), rad.
    angle: f64,
    /// Angle swept, rad; 2 pi is a full circle.
    sweep: f64,
}

/// The arc of `shape` that passes the anchor `anchor.fraction` of the way along its sweep.
fn arc_through(anchor: &Anchor, shape: &ArcShape) -> (Vector3<f64>, Segment) {
    let [iu, iv, _] = shape.plane.axes();
    let mut center = anchor.point;
    center[iu] -= shape.radius * shape.angle.cos();
    center[iv] -= shape.radius * shape.angle.sin();
    let sign = match shape.direction {
        Direction::Ccw => 1.0,
        Direction::Cw => -1.0,
    };
    let on_circle = |a: f64| {
        let mut p = center;
        p[iu] += shape.radius * a.cos();
        p[iv] += shape.radius * a.sin();
        p
    };
    let a0 = shape.angle - sign * shape.sweep * anchor.fraction;
    let start = on_circle(a0);
    // A full circle ends exactly where it starts.
    let end = if shape.sweep >= 2.0 * PI {
        start
    } else {
        on_circle(a0 + sign * shape.sweep)
    };
    (
        start,
        Segment::Arc {
            plane: shape.plane,
            center,
            end,
            direction: shape.direction,
        },
    )
}

/// A segment moved onto the grid: a line's ends rounded; an arc's start and center rounded (they
/// keep one normal coordinate) and its end the grid point next to the rounded end that lies
/// nearest the circle (the start, for a full circle).
fn snap_segment(start: &Vector3<f64>, kind: &Segment) -> (Vector3<f64>, Segment) {
    let Segment::Arc {
        plane,
        center,
        end,
        direction,
    } = *kind
    else {
        return (
            snap(start),
            Segment::Line {
                end: snap(&kind.end()),
            },
        );
    };
    let [iu, iv, inormal] = plane.axes();
    let full = end == *start;
    let start = snap(start);
    let mut center = snap(&center);
    center[inormal] = start[inormal];
    let end = if full {
        start
    } else {
        let r = (start[iu] - center[iu]).hypot(start[iv] - center[iv]);
        let rounded = snap(&end);
        let mut best = (f64::INFINITY, rounded);
        for du in [-1.0, 0.0, 1.0] {
            for dv in [-1.0, 0.0, 1.0] {
                let mut p = rounded;
                p[iu] = grid(p[iu] + du * GRID_MM);
                p[iv] = grid(p[iv] + dv * GRID_MM);
                p[inormal] = start[inormal];
                let miss = ((p[iu] - center[iu]).hypot(p[iv] - center[iv]) - r).abs();
                if miss < best.0 {
                    best = (miss, p);
                }
            }
        }
        best.1
    };
    (
        start,
        Segment::Arc {
            plane,
            center,
            end,
            direction,
        },
    )
}

/// `x` rounded to the grid.
fn grid(x: f64) -> f64 {
    (x / GRID_MM).round() / (1.0 / GRID_MM)
}

fn snap(p: &Vector3<f64>) -> Vector3<f64> {
    p.map(grid)
}

/// Points along a job's path, every segment split into 256 steps.
fn path_points(job: &Job) -> Vec<Vector3<f64>> {
    const STEPS: usize = 256;
    let mut points = vec![job.start];
    for (start, s) in job.segment_starts().iter().zip(&job.segments) {
        let length = s.kind.length_mm(start);
        points
            .extend((1..=STEPS).map(|i| s.kind.point_at(start, length * i as f64 / STEPS as f64)));
    }
    points
}

/// Whether theta1 would pass ±180° along `points`: Y changes sign where X < 0.
fn crosses_theta1_limit(points: &[Vector3<f64>]) -> bool {
    points
        .windows(2)
        .any(|w| (w[0].x < 0.0 || w[1].x < 0.0) && (w[0].y.signum() != w[1].y.signum()))
}

/// The extent of a path.
struct Bounds {
    r_min: f64,
    reach_max: f64,
    z_min: f64,
    z_max: f64,
    min: [f64; 2],
    max: [f64; 2],
}

impl Bounds {
    fn of(points: &[Vector3<f64>]) -> Bounds {
        let mut b = Bounds {
            r_min: f64::INFINITY,
            reach_max: 0.0,
            z_min: f64::INFINITY,
            z_max: f64::NEG_INFINITY,
            min: [f64::INFINITY; 2],
            max: [f64::NEG_INFINITY; 2],
        };
        for p in points {
            b.r_min = b.r_min.min(p.x.hypot(p.y));
            b.reach_max = b.reach_max.max(p.norm());
            b.z_min = b.z_min.min(p.z);
            b.z_max = b.z_max.max(p.z);
            for k in 0..2 {
                b.min[k] = b.min[k].min(p[k]);
                b.max[k] = b.max[k].max(p[k]);
            }
        }
        b
    }

    /// Whether coordinate `k` (0 = X, 1 = Y) takes both signs by [`CROSS_MARGIN_MM`].
    fn crosses(&self, k: usize) -> bool {
        self.min[k] < -CROSS_MARGIN_MM && self.max[k] > CROSS_MARGIN_MM
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::Profile;

    fn spec(count: usize, seed: u64) -> RandomSpec {
        RandomSpec::new(count, seed, Profile::paper().max_joint_rate_rad_s())
    }

    fn set() -> Vec<Job> {
        random_jobs(&spec(35, 7), &Geometry::PAPER)
    }

    fn on_grid(x: f64) -> bool {
        let n = x / GRID_MM;
        (n - n.round()).abs() < 1e-6
    }

    fn described_points(job: &Job) -> Vec<Vector3<f64>> {
        let mut v = vec![job.start];
        for s in &job.segments {
            v.push(s.end());
            if let Segment::Arc { center, .. } = s.kind {
                v.push(center);
            }
        }
        v
    }

    #[test]
    fn the_same_seed_gives_the_same_jobs_and_another_seed_others() {
        let a = random_jobs(&spec(14, 3), &Geometry::PAPER);
        let b = random_jobs(&spec(14, 3), &Geometry::PAPER);
        let c = random_jobs(&spec(14, 4), &Geometry::PAPER);
        assert_eq!(a, b);
        assert_eq!(a.len(), 14);
        assert!(a.iter().zip(&c).all(|(x, y)| x.start != y.start));
        // A larger count extends the same jobs.
        let more = random_jobs(&spec(21, 3), &Geometry::PAPER);
        assert_eq!(&more[..14], &a[..]);
    }

    #[test]
    fn every_job_passes_the_checks_and_lies_in_its_region() {
        let spec = spec(35, 7);
        let jobs = random_jobs(&spec, &Geometry::PAPER);
        assert_eq!(jobs.len(), 35);
        for job in &jobs {
            job.check_job(&Geometry::PAPER, &Limits::PAPER, spec.max_joint_rate_rad_s)
                .unwrap_or_else(|r| panic!("{r}"));
            let region = Region::of_job_name(&job.name).expect(&job.name);
            assert!(region.contains(&path_points(job)), "{}", job.name);
            assert_eq!(job.elbow, Elbow::Up);
            assert_eq!(job.segments.len(), 1);
            assert_eq!(job.segments[0].feed_mm_s, SUITE_FEED_MM_S);
            assert_eq!(job.segments[0].accel_mm_s2, SUITE_ACCEL_MM_S2);
        }
        let mut names: Vec<_> = jobs.iter().map(|j| j.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), jobs.len());
    }

    #[test]
    fn every_region_has_lines_and_arcs_of_every_plane_direction_and_size() {
        let jobs = set();
        for region in Region::ALL {
            let kinds: Vec<_> = jobs
                .iter()
                .filter(|j| Region::of_job_name(&j.name) == Some(region))
                .map(|j| j.segments[0].kind.kind_name())
                .collect();
            assert!(kinds.contains(&"line"), "{region:?}: {kinds:?}");
            assert!(kinds.contains(&"arc"), "{region:?}: {kinds:?}");
        }
        let arcs: Vec<(Plane, Direction, f64)> = jobs
            .iter()
            .filter_map(|j| match j.segments[0].kind {
                Segment::Arc {
                    plane, direction, ..
                } => Some((plane, direction, j.segments[0].kind.sweep_rad(&j.start))),
                Segment::Line { .. } => None,
            })
            .collect();
        for plane in [Plane::XY, Plane::YZ, Plane::ZX] {
            assert!(arcs.iter().any(|a| a.0 == plane), "{plane:?}");
        }
        for direction in [Direction::Ccw, Direction::Cw] {
            assert!(arcs.iter().any(|a| a.1 == direction), "{direction:?}");
        }
        assert!(arcs.iter().any(|a| a.2 < PI), "a partial arc under 180°");
        assert!(arcs.iter().any(|a| a.2 > PI), "an arc over 180°");
    }

    #[test]
    fn x_and_y_cross_zero_and_some_paths_go_behind_the_base() {
        let jobs = set();
        let bounds: Vec<Bounds> = jobs.iter().map(|j| Bounds::of(&path_points(j))).collect();
        assert!(bounds.iter().any(|b| b.crosses(0)));
        assert!(bounds.iter().any(|b| b.crosses(1)));
        assert!(bounds.iter().any(|b| b.min[0] < -50.0), "behind the base");
        // Near the base, near full reach, high and low as the regions promise.
        assert!(bounds.iter().any(|b| b.r_min < 220.0));
        assert!(bounds.iter().any(|b| b.reach_max > 900.0));
        assert!(bounds.iter().any(|b| b.z_min > 500.0));
        assert!(bounds.iter().any(|b| b.z_max < -400.0));
    }

    #[test]
    fn arcs_stay_reachable_and_in_range_along_their_whole_sweep() {
        let geometry = Geometry::PAPER;
        let mut arcs = 0;
        for job in set() {
            let s = &job.segments[0].kind;
            if !matches!(s, Segment::Arc { .. }) {
                continue;
            }
            arcs += 1;
            // Ten times finer than the job checks' 1 mm.
            let length = s.length_mm(&job.start);
            let n = (length * 10.0).ceil() as usize;
            for i in 0..=n {
                let p = s.point_at(&job.start, length * i as f64 / n as f64);
                let pose = crate::kinematics::Pose {
                    position: p,
                    rotation: job.orientation,
                };
                let q = geometry
                    .inverse(&pose, job.configuration())
                    .unwrap_or_else(|e| panic!("{}: {e} at {p:?}", job.name));
                geometry
                    .check_pose_with(&q, &Limits::PAPER)
                    .unwrap_or_else(|e| panic!("{}: {e} at {p:?}", job.name));
            }
        }
        assert!(arcs >= 14, "{arcs} arcs");
    }

    #[test]
    fn endpoints_are_on_the_grid_in_some_jobs_and_off_it_in_others() {
        let jobs = set();
        let on = jobs
            .iter()
            .filter(|j| {
                described_points(j)
                    .iter()
                    .all(|p| p.iter().all(|&x| on_grid(x)))
            })
            .count();
        let off = jobs
            .iter()
            .filter(|j| {
                described_points(j)
                    .iter()
                    .all(|p| p.iter().all(|&x| !on_grid(x)))
            })
            .count();
        assert!(on >= 5 && off >= 5, "{on} on the grid, {off} off it");
    }

    #[test]
    fn the_orientation_is_the_suites_turned_about_the_base_axis() {
        for job in set() {
            let turned = |tool: Matrix3<f64>| {
                (0..12).any(|k| {
                    let turn = Rotation3::from_axis_angle(
                        &Vector3::z_axis(),
                        (k as f64 * 30.0).to_radians(),
                    );
                    (turn.matrix() * tool - job.orientation).abs().max() < 1e-12
                })
            };
            assert!(
                turned(tool_forward()) || turned(tool_tilted()),
                "{}",
                job.name
            );
        }
    }

    #[test]
    fn an_impossible_spec_gives_fewer_jobs_and_stops() {
        let mut impossible = spec(3, 1);
        impossible.max_joint_rate_rad_s = 1e-6;
        impossible.attempts_per_job = 20;
        assert!(random_jobs(&impossible, &Geometry::PAPER).is_empty());
    }

    #[test]
    fn region_names_round_trip() {
        for r in Region::ALL {
            assert_eq!(
                Region::of_job_name(&format!("rnd-s12-{}-40", r.name())),
                Some(r)
            );
        }
        assert_eq!(Region::of_job_name("edge-x-100"), None);
        assert_eq!(Region::of_job_name("rnd-s1-nowhere-0"), None);
    }
}
