//! The paper's 6-axis elbow robot: forward and inverse kinematics, working range, singularities.
//!
//! # Frame
//!
//! Standard Denavit-Hartenberg parameters, all `d = 0`, origin at the shoulder (where the axis of
//! joint 2 meets the base axis), Z up along the base axis:
//!
//! | joint | a    | alpha |
//! |-------|------|-------|
//! | 1     | 0    | +90°  |
//! | 2     | a1   | 0     |
//! | 3     | a2   | 0     |
//! | 4     | a3   | -90°  |
//! | 5     | 0    | +90°  |
//! | 6     | 0    | 0     |
//!
//! Joints 2, 3 and 4 are parallel pitch axes, normal to the vertical arm plane at azimuth
//! theta1. Angles are measured in that plane from the horizontal (theta2) and from the previous
//! link (theta3, theta4), positive upwards. The origin of frame 4 is the *tool point*; the axes of
//! joints 5 and 6 pass through it, so it depends on theta1..theta4 only:
//!
//! * `r = a1 c2 + a2 c23 + a3 c234` (distance from the base axis), `Z = a1 s2 + a2 s23 + a3 s234`,
//!   `X = r c1`, `Y = r s1`;
//! * `R^2 = a1^2 + a2^2 + a3^2 + 2 a1 a2 c3 + 2 a1 a3 c34 + 2 a2 a3 c4` (shoulder to tool point).
//!
//! The orientation (columns n, o, a of frame 6) uses three unit vectors of the arm:
//! `e_p = (s1, -c1, 0)` (the pitch axis), `e_l = (c1 c234, s1 c234, s234)` (along the last
//! link) and `e_n = e_p x e_l`. Then `a = c5 e_p + s5 e_l`, `o = c6 e_n - s6 (c5 e_l - s5 e_p)`,
//! `n = o x a`, hence `c5 = s1 ax - c1 ay`, `az = s234 s5` and
//! `c6 = c234 oz - s234 (c1 ox + s1 oy)`.
//!
//! # Inverse kinematics
//!
//! *Position with theta4 fixed* ([`Geometry::inverse_position`]): theta1 = atan2(Y, X) (the arm
//! plane contains the tool point, on the positive side: `r > 0`). Links a2 and a3 with theta4
//! fixed form one rigid link of length `L = |a2 + a3 e^(i theta4)|` at the angle
//! `phi = atan2(a3 s4, a2 + a3 c4)` from link 2; the planar two-link problem (a1, L) to the point
//! (r, Z) gives `psi = theta3 + phi = ±acos((R^2 - a1^2 - L^2) / (2 a1 L))` and
//! `theta2 = atan2(Z, r) - atan2(L sin psi, a1 + L cos psi)`.
//!
//! *Full pose* ([`Geometry::inverse`]): theta1 again from the position. The approach vector gives
//! `c5 = a . e_p`; its part in the arm plane, `a - c5 e_p = s5 e_l`, has length `s5` (>= 0 in the
//! paper's working range 0 < theta5 < 180°) and direction `e_l`, which gives
//! `theta234 = atan2(e_l . z, e_l . (c1, s1, 0))`. With `x5 = c5 e_l - s5 e_p`,
//! `n = c6 x5 + s6 e_n`, so `theta6 = atan2(n . e_n, o . e_n)`. The wrist point
//! `W = P - a3 e_l` then gives theta2, theta3 by the planar two-link problem (a1, a2) to
//! (r - a3 c234, Z - a3 s234), and `theta4 = theta234 - theta2 - theta3`. When `s5` is near 0
//! (approach along the pitch axis) theta234 and theta6 are not separable: that is the wrist
//! singularity, refused.
//!
//! # Elbow
//!
//! [`Elbow::Up`] puts the elbow above the line from the shoulder to the wrist point (theta3 < 0),
//! [`Elbow::Down`] below it (theta3 > 0). In [`Geometry::inverse_position`] the side is taken
//! relative to the line from the shoulder to the tool point (the sign of `psi`), which differs
//! from the sign of theta3 only within `|phi| <= 3°` of full stretch, a region the singularity
//! check refuses anyway.
//!
//! # Working range
//!
//! [`Limits::PAPER`] holds the paper's range (-180° < theta1 < 180°, -90° < theta234 < 90°,
//! 0 < theta5, theta6 < 180°) and sane limits chosen here for the other joints:
//! theta2 in [-60°, 150°] (the upper arm does not dive into the base), theta3 in [-165°, 165°]
//! (the forearm does not fold onto the upper arm), theta4 in [-150°, 150°]. The workspace is
//! limited to `R <= 920 mm` (beyond it the arm is too close to full stretch to be tracked),
//! `R >= 250 mm` and `r >= 200 mm` (near the base axis theta1 must turn too fast). The
//! singularity margins: `|a2 s3 + a3 s34| >= 40 mm` (the reach gradient of theta3, zero at full
//! stretch or fully folded), theta5 at least 5° away from 0 and 180°.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3};
use std::f64::consts::PI;
use std::fmt;

/// Six joint angles, radians, theta1 first.
pub type Joints = [f64; 6];

/// Link lengths of the arm, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Shoulder to elbow.
    pub a1: f64,
    /// Elbow to wrist pitch axis.
    pub a2: f64,
    /// Wrist pitch axis to tool point.
    pub a3: f64,
}

/// Position and orientation of the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Tool point, mm, in the shoulder frame.
    pub position: Vector3<f64>,
    /// Columns n (normal), o (orientation), a (approach).
    pub rotation: Matrix3<f64>,
}

/// Which of the two arm solutions to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Elbow {
    /// Elbow above the shoulder-wrist line, theta3 < 0 (the default: the usual industrial posture).
    #[default]
    Up,
    /// Elbow below the shoulder-wrist line, theta3 > 0.
    Down,
}

/// Choice among the inverse-kinematics solutions. The wrist always takes the paper's branch
/// 0 < theta5 < 180°, and the arm the side `r > 0` (tool point in front of the base axis).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Configuration {
    /// Elbow up or down.
    pub elbow: Elbow,
}

/// Why an inverse-kinematics problem has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// The point is farther from (or nearer to) the shoulder than the arm can reach.
    #[error(
        "point out of reach: {reach_mm:.1} mm from the shoulder, the arm reaches {min_mm:.1} to {max_mm:.1} mm"
    )]
    OutOfReach {
        /// Distance from the shoulder to the point (tool point or wrist point), mm.
        reach_mm: f64,
        /// Shortest distance the arm can make, mm.
        min_mm: f64,
        /// Longest distance the arm can make, mm.
        max_mm: f64,
    },
    /// The point lies on the base axis, theta1 is undefined.
    #[error("point on the base axis (r = {r_mm:.3} mm): theta1 is undefined")]
    OnBaseAxis {
        /// Distance from the base axis, mm.
        r_mm: f64,
    },
    /// The approach vector lies along the pitch axis: theta234 and theta6 cannot be separated.
    #[error(
        "wrist singular: the approach vector is along the pitch axis (|sin theta5| = {s5:.2e})"
    )]
    WristSingular {
        /// |sin theta5|.
        s5: f64,
    },
    /// The rotation is not orthonormal.
    #[error(
        "rotation is not orthonormal (|R^T R - I| = {error:.2e}): give unit, perpendicular n, o, a"
    )]
    NotOrthonormal {
        /// Largest element of `R^T R - I`.
        error: f64,
    },
}

/// Joint limits, workspace limits and singularity margins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest angle per joint, rad.
    pub joint_min: Joints,
    /// Highest angle per joint, rad.
    pub joint_max: Joints,
    /// Lowest theta2 + theta3 + theta4, rad.
    pub theta234_min: f64,
    /// Highest theta2 + theta3 + theta4, rad.
    pub theta234_max: f64,
    /// Least distance of the tool point from the base axis, mm.
    pub r_min_mm: f64,
    /// Least distance of the tool point from the shoulder, mm.
    pub reach_min_mm: f64,
    /// Largest distance of the tool point from the shoulder, mm.
    pub reach_max_mm: f64,
    /// Least `|a2 s3 + a3 s34|`, mm: the lever of theta3 on the reach (full stretch / folded).
    pub arm_lever_min_mm: f64,
    /// Least distance of theta5 from 0 and from 180°, rad (wrist singularity).
    pub wrist_margin_rad: f64,
}

/// What is wrong with a pose, from [`Geometry::check_pose`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseProblem {
    /// A joint is outside its range.
    #[error(
        "theta{joint} = {value_deg:.2}° is outside its range [{min_deg:.1}°, {max_deg:.1}°]",
        joint = joint + 1
    )]
    JointOutOfRange {
        /// Joint index, 0 for theta1.
        joint: usize,
        /// Angle, degrees.
        value_deg: f64,
        /// Lowest allowed, degrees.
        min_deg: f64,
        /// Highest allowed, degrees.
        max_deg: f64,
    },
    /// theta2 + theta3 + theta4 is outside the paper's range.
    #[error("theta2+theta3+theta4 = {value_deg:.2}° is outside [{min_deg:.1}°, {max_deg:.1}°]")]
    WristPitchOutOfRange {
        /// theta234, degrees.
        value_deg: f64,
        /// Lowest allowed, degrees.
        min_deg: f64,
        /// Highest allowed, degrees.
        max_deg: f64,
    },
    /// The tool point is too close to the base axis: theta1 would have to turn too fast.
    #[error(
        "tool point {r_mm:.1} mm from the base axis, less than {min_mm:.1} mm: tracking is lost near the base axis"
    )]
    NearBaseAxis {
        /// Distance from the base axis, mm.
        r_mm: f64,
        /// Least allowed, mm.
        min_mm: f64,
    },
    /// The tool point is too far from the shoulder.
    #[error("reach R = {reach_mm:.1} mm is more than {max_mm:.1} mm: too close to full stretch")]
    TooFar {
        /// Shoulder to tool point, mm.
        reach_mm: f64,
        /// Largest allowed, mm.
        max_mm: f64,
    },
    /// The tool point is too close to the shoulder.
    #[error("reach R = {reach_mm:.1} mm is less than {min_mm:.1} mm: the arm is folded too far")]
    TooNear {
        /// Shoulder to tool point, mm.
        reach_mm: f64,
        /// Least allowed, mm.
        min_mm: f64,
    },
    /// The elbow is (nearly) straight or folded: theta3 barely changes the reach.
    #[error(
        "elbow singular: a2 s3 + a3 s34 = {lever_mm:.1} mm, |.| below {min_mm:.1} mm (arm stretched or folded)"
    )]
    ElbowSingular {
        /// `a2 s3 + a3 s34`, mm.
        lever_mm: f64,
        /// Least allowed magnitude, mm.
        min_mm: f64,
    },
    /// theta5 is near 0 or 180°: the wrist is singular.
    #[error("wrist singular: theta5 = {theta5_deg:.2}° is within {margin_deg:.1}° of 0° or 180°")]
    WristSingular {
        /// theta5, degrees.
        theta5_deg: f64,
        /// Margin, degrees.
        margin_deg: f64,
    },
}

/// Sine and cosine of the angles the closed forms need.
struct Trig {
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    s23: f64,
    c23: f64,
    s234: f64,
    c234: f64,
    s5: f64,
    c5: f64,
    s6: f64,
    c6: f64,
}

impl Trig {
    fn new(q: &Joints) -> Self {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let (s234, c234) = (q[1] + q[2] + q[3]).sin_cos();
        let (s5, c5) = q[4].sin_cos();
        let (s6, c6) = q[5].sin_cos();
        Trig {
            s1,
            c1,
            s2,
            c2,
            s23,
            c23,
            s234,
            c234,
            s5,
            c5,
            s6,
            c6,
        }
    }
}

/// Degrees to radians.
const fn deg(x: f64) -> f64 {
    x * (PI / 180.0)
}

impl Limits {
    /// The paper's working range with the limits chosen in the module docs.
    pub const PAPER: Limits = Limits {
        joint_min: [
            deg(-180.0),
            deg(-60.0),
            deg(-165.0),
            deg(-150.0),
            deg(0.0),
            deg(0.0),
        ],
        joint_max: [
            deg(180.0),
            deg(150.0),
            deg(165.0),
            deg(150.0),
            deg(180.0),
            deg(180.0),
        ],
        theta234_min: deg(-90.0),
        theta234_max: deg(90.0),
        r_min_mm: 200.0,
        reach_min_mm: 250.0,
        reach_max_mm: 920.0,
        arm_lever_min_mm: 40.0,
        wrist_margin_rad: deg(5.0),
    };
}

impl Default for Limits {
    fn default() -> Self {
        Limits::PAPER
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(x: f64) -> f64 {
    let y = x.rem_euclid(2.0 * PI);
    if y > PI { y - 2.0 * PI } else { y }
}

/// One standard DH matrix `Rz(theta) Tx(a) Rx(alpha)` (d = 0).
fn dh_matrix(theta: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (s, c) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        c,
        -s * ca,
        s * sa,
        a * c,
        s,
        c * ca,
        -c * sa,
        a * s,
        0.0,
        sa,
        ca,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Solves the planar two-link problem: links `l1`, `l2` from the origin to `(x, y)`; returns
/// (angle of link 1, angle of link 2 relative to link 1). `positive` picks the relative angle's
/// sign.
fn two_link(
    l1: f64,
    l2: f64,
    x: f64,
    y: f64,
    positive: bool,
) -> Result<(f64, f64), KinematicsError> {
    let d2 = x * x + y * y;
    let d = d2.sqrt();
    let cos_rel = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(-1.0..=1.0).contains(&cos_rel) || !cos_rel.is_finite() {
        return Err(KinematicsError::OutOfReach {
            reach_mm: d,
            min_mm: (l1 - l2).abs(),
            max_mm: l1 + l2,
        });
    }
    let rel = if positive {
        cos_rel.acos()
    } else {
        -cos_rel.acos()
    };
    let first = y.atan2(x) - (l2 * rel.sin()).atan2(l1 + l2 * rel.cos());
    Ok((first, rel))
}

impl Geometry {
    /// The paper's arm: a1 = 500, a2 = 400, a3 = 40 mm.
    pub const PAPER: Geometry = Geometry {
        a1: 500.0,
        a2: 400.0,
        a3: 40.0,
    };

    /// Distance of the tool point from the base axis, `r = a1 c2 + a2 c23 + a3 c234` (signed).
    pub fn radial(&self, q: &Joints) -> f64 {
        let t = Trig::new(q);
        self.a1 * t.c2 + self.a2 * t.c23 + self.a3 * t.c234
    }

    /// Tool point (closed form), mm.
    pub fn tool_point(&self, q: &Joints) -> Vector3<f64> {
        let t = Trig::new(q);
        let r = self.a1 * t.c2 + self.a2 * t.c23 + self.a3 * t.c234;
        let z = self.a1 * t.s2 + self.a2 * t.s23 + self.a3 * t.s234;
        Vector3::new(r * t.c1, r * t.s1, z)
    }

    /// Tool pose (closed form of the module docs).
    pub fn forward(&self, q: &Joints) -> Pose {
        let t = Trig::new(q);
        let e_p = Vector3::new(t.s1, -t.c1, 0.0);
        let e_l = Vector3::new(t.c1 * t.c234, t.s1 * t.c234, t.s234);
        let e_n = e_p.cross(&e_l);
        let a = e_p * t.c5 + e_l * t.s5;
        let o = e_n * t.c6 - (e_l * t.c5 - e_p * t.s5) * t.s6;
        let n = o.cross(&a);
        Pose {
            position: self.tool_point(q),
            rotation: Matrix3::from_columns(&[n, o, a]),
        }
    }

    /// The product of the six standard DH matrices (the reference the closed forms are tested
    /// against).
    pub fn dh_forward(&self, q: &Joints) -> Matrix4<f64> {
        let table = [
            (0.0, deg(90.0)),
            (self.a1, 0.0),
            (self.a2, 0.0),
            (self.a3, deg(-90.0)),
            (0.0, deg(90.0)),
            (0.0, 0.0),
        ];
        table
            .iter()
            .zip(q.iter())
            .fold(Matrix4::identity(), |m, (&(a, alpha), &theta)| {
                m * dh_matrix(theta, a, alpha)
            })
    }

    /// Squared reach, shoulder to tool point: `a1^2 + a2^2 + a3^2 + 2 a1 a2 c3 + 2 a1 a3 c34 +
    /// 2 a2 a3 c4`, mm^2.
    pub fn reach_squared(&self, q: &Joints) -> f64 {
        let (a1, a2, a3) = (self.a1, self.a2, self.a3);
        a1 * a1
            + a2 * a2
            + a3 * a3
            + 2.0 * a1 * a2 * q[2].cos()
            + 2.0 * a1 * a3 * (q[2] + q[3]).cos()
            + 2.0 * a2 * a3 * q[3].cos()
    }

    /// The lever of theta3 on the reach, `ARM = a2 s3 + a3 s34` (mm):
    /// `d(R^2)/d theta3 = -2 a1 ARM`.
    pub fn arm_lever(&self, q: &Joints) -> f64 {
        self.a2 * q[2].sin() + self.a3 * (q[2] + q[3]).sin()
    }

    /// Analytic Jacobian of the tool point with respect to theta1..theta4 (mm/rad); column j is
    /// `d P / d theta(j+1)`.
    pub fn jacobian_position(&self, q: &Joints) -> Matrix3x4<f64> {
        let t = Trig::new(q);
        let (a1, a2, a3) = (self.a1, self.a2, self.a3);
        let r = a1 * t.c2 + a2 * t.c23 + a3 * t.c234;
        let z = a1 * t.s2 + a2 * t.s23 + a3 * t.s234;
        // d r / d theta_j and d Z / d theta_j for j = 2, 3, 4.
        let dr = [-z, -(a2 * t.s23 + a3 * t.s234), -a3 * t.s234];
        let dz = [r, a2 * t.c23 + a3 * t.c234, a3 * t.c234];
        let mut j = Matrix3x4::zeros();
        j[(0, 0)] = -r * t.s1;
        j[(1, 0)] = r * t.c1;
        for k in 0..3 {
            j[(0, k + 1)] = dr[k] * t.c1;
            j[(1, k + 1)] = dr[k] * t.s1;
            j[(2, k + 1)] = dz[k];
        }
        j
    }

    /// Position inverse kinematics with theta4 given: returns [theta1, theta2, theta3].
    pub fn inverse_position(
        &self,
        p: &Vector3<f64>,
        theta4: f64,
        elbow: Elbow,
    ) -> Result<[f64; 3], KinematicsError> {
        let r = p.x.hypot(p.y);
        if r < 1e-9 {
            return Err(KinematicsError::OnBaseAxis { r_mm: r });
        }
        let theta1 = p.y.atan2(p.x);
        let (s4, c4) = theta4.sin_cos();
        let (lx, ly) = (self.a2 + self.a3 * c4, self.a3 * s4);
        let link = lx.hypot(ly);
        let phi = ly.atan2(lx);
        let (theta2, psi) = two_link(self.a1, link, r, p.z, elbow == Elbow::Down)?;
        Ok([theta1, theta2, wrap_angle(psi - phi)])
    }

    /// Full inverse kinematics: the joints that put the tool at `pose` (see the module docs for
    /// the derivation). theta1, theta4 and theta6 are wrapped to (-pi, pi].
    pub fn inverse(&self, pose: &Pose, config: Configuration) -> Result<Joints, KinematicsError> {
        let m = &pose.rotation;
        let ortho = (m.transpose() * m - Matrix3::identity()).abs().max();
        if ortho.is_nan() || ortho >= 1e-6 {
            return Err(KinematicsError::NotOrthonormal { error: ortho });
        }
        let p = &pose.position;
        let r = p.x.hypot(p.y);
        if r < 1e-9 {
            return Err(KinematicsError::OnBaseAxis { r_mm: r });
        }
        let theta1 = p.y.atan2(p.x);
        let (s1, c1) = theta1.sin_cos();
        let n = m.column(0).into_owned();
        let o = m.column(1).into_owned();
        let a = m.column(2).into_owned();
        let e_p = Vector3::new(s1, -c1, 0.0);
        let c5 = a.dot(&e_p);
        let in_plane = a - e_p * c5;
        let s5 = in_plane.norm();
        if s5 < 1e-9 {
            return Err(KinematicsError::WristSingular { s5 });
        }
        let e_l = in_plane / s5;
        let theta5 = s5.atan2(c5);
        let theta234 = e_l.z.atan2(e_l.x * c1 + e_l.y * s1);
        let e_n = e_p.cross(&e_l);
        let theta6 = n.dot(&e_n).atan2(o.dot(&e_n));
        let (s234, c234) = theta234.sin_cos();
        let wr = r - self.a3 * c234;
        let wz = p.z - self.a3 * s234;
        let (theta2, theta3) = two_link(self.a1, self.a2, wr, wz, config.elbow == Elbow::Down)?;
        let theta4 = wrap_angle(theta234 - theta2 - theta3);
        Ok([theta1, theta2, theta3, theta4, theta5, theta6])
    }

    /// Checks `q` against [`Limits::PAPER`].
    pub fn check_pose(&self, q: &Joints) -> Result<(), PoseProblem> {
        self.check_pose_with(q, &Limits::PAPER)
    }

    /// Checks `q` against the joint ranges, the workspace and the singularity margins of
    /// `limits`; reports the first problem found (joints, then workspace, then singularities).
    pub fn check_pose_with(&self, q: &Joints, limits: &Limits) -> Result<(), PoseProblem> {
        for (joint, &value) in q.iter().enumerate() {
            let (min, max) = (limits.joint_min[joint], limits.joint_max[joint]);
            let inside = if joint == 0 {
                // theta1 is periodic: compare its wrapped value.
                let w = wrap_angle(value);
                w > min && w < max
            } else {
                value >= min && value <= max
            };
            // theta5 and theta6 have open ranges in the paper.
            let open_ok = !(joint >= 4 && (value <= min || value >= max));
            if !inside || !open_ok {
                return Err(PoseProblem::JointOutOfRange {
                    joint,
                    value_deg: value.to_degrees(),
                    min_deg: min.to_degrees(),
                    max_deg: max.to_degrees(),
                });
            }
        }
        let theta234 = q[1] + q[2] + q[3];
        if theta234 <= limits.theta234_min || theta234 >= limits.theta234_max {
            return Err(PoseProblem::WristPitchOutOfRange {
                value_deg: theta234.to_degrees(),
                min_deg: limits.theta234_min.to_degrees(),
                max_deg: limits.theta234_max.to_degrees(),
            });
        }
        let r = self.radial(q);
        if r < limits.r_min_mm {
            return Err(PoseProblem::NearBaseAxis {
                r_mm: r,
                min_mm: limits.r_min_mm,
            });
        }
        let reach = self.reach_squared(q).max(0.0).sqrt();
        if reach > limits.reach_max_mm {
            return Err(PoseProblem::TooFar {
                reach_mm: reach,
                max_mm: limits.reach_max_mm,
            });
        }
        if reach < limits.reach_min_mm {
            return Err(PoseProblem::TooNear {
                reach_mm: reach,
                min_mm: limits.reach_min_mm,
            });
        }
        let lever = self.arm_lever(q);
        if lever.abs() < limits.arm_lever_min_mm {
            return Err(PoseProblem::ElbowSingular {
                lever_mm: lever,
                min_mm: limits.arm_lever_min_mm,
            });
        }
        let margin = limits.wrist_margin_rad;
        if q[4] < margin || q[4] > PI - margin {
            return Err(PoseProblem::WristSingular {
                theta5_deg: q[4].to_degrees(),
                margin_deg: margin.to_degrees(),
            });
        }
        Ok(())
    }
}

impl Pose {
    /// A pose from a position and the approach and orientation vectors; `o` is made exactly
    /// perpendicular to `a` (Gram-Schmidt), both are normalized and `n = o x a`. Returns `None`
    /// if `a` is zero or `o` is parallel to it.
    pub fn from_approach(position: Vector3<f64>, a: Vector3<f64>, o: Vector3<f64>) -> Option<Pose> {
        let rotation = rotation_from_approach(a, o)?;
        Some(Pose { position, rotation })
    }
}

/// The rotation with approach `a` and orientation `o` (see [`Pose::from_approach`]).
pub fn rotation_from_approach(a: Vector3<f64>, o: Vector3<f64>) -> Option<Matrix3<f64>> {
    let a = a.try_normalize(1e-12)?;
    let o = (o - a * o.dot(&a)).try_normalize(1e-9)?;
    let n = o.cross(&a);
    Some(Matrix3::from_columns(&[n, o, a]))
}

/// Roll-pitch-yaw (radians) to a rotation: `Rz(yaw) Ry(pitch) Rx(roll)`, so that zero angles give
/// n = x, o = y, a = z (tool pointing up).
pub fn rotation_from_rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
    let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), pitch);
    let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
    (rz * ry * rx).into_inner()
}

impl fmt::Display for Elbow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Elbow::Up => "up",
            Elbow::Down => "down",
        })
    }
}
