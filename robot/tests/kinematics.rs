//! Kinematics: closed forms against the DH product, the Jacobian against differences, inverse
//! kinematics round trips, and the working-range and singularity checks.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use robot::kinematics::{
    Configuration, Elbow, Geometry, Joints, KinematicsError, Limits, Pose, PoseProblem,
    rotation_from_approach, rotation_from_rpy, wrap_angle,
};
use std::f64::consts::PI;

const G: Geometry = Geometry::PAPER;

fn deg(x: f64) -> f64 {
    x.to_radians()
}

/// Random joints anywhere.
fn any_joints() -> impl Strategy<Value = Joints> {
    prop::array::uniform6(-PI..PI)
}

/// Random joints in the working range, away from the singular and degenerate places (elbow
/// bent at least 10°, theta5 at least 10° from 0 and 180°), with the tool point in front of the
/// base axis.
fn working_joints() -> impl Strategy<Value = Joints> {
    (
        -170.0f64..170.0,
        -50.0f64..140.0,
        10.0f64..160.0,
        any::<bool>(),
        -140.0f64..140.0,
        10.0f64..170.0,
        -170.0f64..170.0,
    )
        .prop_map(|(t1, t2, t3, down, t4, t5, t6)| {
            let t3 = if down { t3 } else { -t3 };
            [deg(t1), deg(t2), deg(t3), deg(t4), deg(t5), deg(t6)]
        })
        .prop_filter("tool point in front of the base axis", |q| {
            G.radial(q) > 50.0
        })
}

fn elbow_of(q: &Joints) -> Elbow {
    if q[2] < 0.0 { Elbow::Up } else { Elbow::Down }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// The closed-form tool point and n, o, a equal the product of the six DH matrices.
    #[test]
    fn closed_form_equals_dh_product(q in any_joints()) {
        let t = G.dh_forward(&q);
        let pose = G.forward(&q);
        let position = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
        prop_assert!((pose.position - position).norm() < 1e-9);
        prop_assert!((G.tool_point(&q) - position).norm() < 1e-9);
        let rotation = t.fixed_view::<3, 3>(0, 0).into_owned();
        prop_assert!((pose.rotation - rotation).abs().max() < 1e-12);
        prop_assert!((G.reach_squared(&q) - position.norm_squared()).abs() < 1e-6);
        prop_assert!((G.radial(&q) - (position.x.powi(2) + position.y.powi(2)).sqrt()).abs() < 1e-9
            || G.radial(&q) < 0.0);
    }

    /// The notes' orientation identities hold: c5 = s1 ax - c1 ay, az = s234 s5,
    /// c6 = c234 oz - s234 (c1 ox + s1 oy).
    #[test]
    fn orientation_identities(q in any_joints()) {
        let m = G.forward(&q).rotation;
        let (o, a) = (m.column(1), m.column(2));
        let (s1, c1) = q[0].sin_cos();
        let (s234, c234) = (q[1] + q[2] + q[3]).sin_cos();
        prop_assert!((q[4].cos() - (s1 * a.x - c1 * a.y)).abs() < 1e-12);
        prop_assert!((a.z - s234 * q[4].sin()).abs() < 1e-12);
        prop_assert!((q[5].cos() - (c234 * o.z - s234 * (c1 * o.x + s1 * o.y))).abs() < 1e-12);
    }

    /// The analytic position Jacobian equals central differences.
    #[test]
    fn jacobian_matches_differences(q in any_joints()) {
        let j = G.jacobian_position(&q);
        let h = 1e-6;
        for k in 0..4 {
            let (mut plus, mut minus) = (q, q);
            plus[k] += h;
            minus[k] -= h;
            let d = (G.tool_point(&plus) - G.tool_point(&minus)) / (2.0 * h);
            let column = j.column(k).into_owned();
            prop_assert!((d - column).norm() < 1e-4, "column {}: {} vs {}", k, d, column);
        }
    }

    /// Position inverse kinematics with theta4 given reproduces the joints and the point.
    #[test]
    fn inverse_position_round_trip(q in working_joints()) {
        let p = G.tool_point(&q);
        let [t1, t2, t3] = G.inverse_position(&p, q[3], elbow_of(&q)).unwrap();
        let mut back = q;
        back[0] = t1;
        back[1] = t2;
        back[2] = t3;
        prop_assert!((G.tool_point(&back) - p).norm() < 1e-7);
        prop_assert!(wrap_angle(t1 - q[0]).abs() < 1e-9);
        prop_assert!(wrap_angle(t2 - q[1]).abs() < 1e-8);
        prop_assert!(wrap_angle(t3 - q[2]).abs() < 1e-8);
    }

    /// Full inverse kinematics reproduces the pose and the joints.
    #[test]
    fn inverse_round_trip(q in working_joints()) {
        let pose = G.forward(&q);
        let config = Configuration { elbow: elbow_of(&q) };
        let back = G.inverse(&pose, config).unwrap();
        let again = G.forward(&back);
        prop_assert!((again.position - pose.position).norm() < 1e-7);
        prop_assert!((again.rotation - pose.rotation).abs().max() < 1e-9);
        for k in 0..6 {
            prop_assert!(wrap_angle(back[k] - q[k]).abs() < 1e-7, "joint {}: {} vs {}", k, back[k], q[k]);
        }
    }

    /// Roll-pitch-yaw and approach/orientation rotations are proper rotations.
    #[test]
    fn rotations_are_orthonormal(r in -PI..PI, p in -PI..PI, y in -PI..PI) {
        let m = rotation_from_rpy(r, p, y);
        prop_assert!((m.transpose() * m - Matrix3::identity()).abs().max() < 1e-12);
        prop_assert!((m.determinant() - 1.0).abs() < 1e-12);
        let n = rotation_from_approach(m.column(2).into_owned(), m.column(1).into_owned()).unwrap();
        prop_assert!((n - m).abs().max() < 1e-12);
    }
}

/// Elbow up puts the elbow above the shoulder-wrist line (theta3 < 0), elbow down below.
#[test]
fn elbow_choice() {
    let pose = Pose {
        position: Vector3::new(600.0, 0.0, 100.0),
        rotation: rotation_from_approach(Vector3::x(), -Vector3::y()).unwrap(),
    };
    for (elbow, sign) in [(Elbow::Up, -1.0), (Elbow::Down, 1.0)] {
        let q = G.inverse(&pose, Configuration { elbow }).unwrap();
        assert_eq!(q[2].signum(), sign, "{elbow}");
        let elbow_point = Vector3::new(G.a1 * q[1].cos(), 0.0, G.a1 * q[1].sin());
        // The wrist point is 40 mm behind the tool point (theta234 = 0 here).
        let wrist = Vector3::new(560.0, 0.0, 100.0);
        let above_line = elbow_point.z > wrist.z / wrist.x * elbow_point.x;
        assert_eq!(above_line, elbow == Elbow::Up);
        assert!(G.check_pose(&q).is_ok(), "{:?}", G.check_pose(&q));
    }
    assert_eq!(Elbow::default(), Elbow::Up);
}

/// A pose well inside the working range passes; each kind of problem is named.
#[test]
fn check_pose_names_each_problem() {
    let good = [
        deg(0.0),
        deg(50.0),
        deg(-100.0),
        deg(50.0),
        deg(90.0),
        deg(90.0),
    ];
    assert_eq!(G.check_pose(&good), Ok(()));
    let with = |k: usize, x: f64| {
        let mut q = good;
        q[k] = x;
        q
    };
    let cases: Vec<(Joints, &str)> = vec![
        (with(1, deg(160.0)), "theta2 = 160.00° is outside its range"),
        (with(3, deg(160.0)), "theta4 = 160.00° is outside its range"),
        (with(4, deg(0.0)), "theta5 = 0.00° is outside its range"),
        (with(5, deg(-10.0)), "theta6 = -10.00° is outside its range"),
        (with(5, deg(180.0)), "theta6 = 180.00° is outside its range"),
        (
            with(3, deg(145.0)),
            "theta2+theta3+theta4 = 95.00° is outside",
        ),
        // Arm raised nearly vertical: the tool point comes close to the base axis.
        (
            [0.0, deg(100.0), deg(-20.0), deg(5.0), deg(90.0), deg(90.0)],
            "from the base axis, less than 200.0 mm",
        ),
        // Nearly stretched.
        (
            [0.0, deg(20.0), deg(-10.0), deg(-10.0), deg(90.0), deg(90.0)],
            "is more than 920.0 mm: too close to full stretch",
        ),
        // Folded far back.
        (
            [
                0.0,
                deg(-40.0),
                deg(160.0),
                deg(-90.0),
                deg(90.0),
                deg(90.0),
            ],
            "is less than 250.0 mm",
        ),
        // Elbow nearly straight, wrist bent back: a2 s3 + a3 s34 small.
        (
            [0.0, deg(60.0), deg(3.0), deg(-90.0), deg(90.0), deg(90.0)],
            "elbow singular",
        ),
        (
            with(4, deg(2.0)),
            "wrist singular: theta5 = 2.00° is within 5.0°",
        ),
        (with(4, deg(177.0)), "wrist singular: theta5 = 177.00°"),
    ];
    for (q, expected) in cases {
        let problem = G.check_pose(&q).expect_err(expected);
        let message = problem.to_string();
        assert!(
            message.contains(expected),
            "{message:?} should say {expected:?}"
        );
    }
    // The variants carry the numbers.
    match G.check_pose(&with(1, deg(160.0))) {
        Err(PoseProblem::JointOutOfRange { joint: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    // theta1 wraps: 370° is 10°.
    assert_eq!(G.check_pose(&with(0, deg(370.0))), Ok(()));
    // Other limits can be passed in.
    let strict = Limits {
        reach_max_mm: 600.0,
        ..Limits::PAPER
    };
    assert!(matches!(
        G.check_pose_with(&good, &strict),
        Err(PoseProblem::TooFar { .. })
    ));
}

/// Inverse kinematics says why it has no solution.
#[test]
fn inverse_errors() {
    let forward = rotation_from_approach(Vector3::x(), -Vector3::y()).unwrap();
    let pose = |x: f64, y: f64, z: f64, rotation: Matrix3<f64>| Pose {
        position: Vector3::new(x, y, z),
        rotation,
    };
    let config = Configuration::default();
    assert!(matches!(
        G.inverse(&pose(2000.0, 0.0, 0.0, forward), config),
        Err(KinematicsError::OutOfReach { .. })
    ));
    assert!(matches!(
        G.inverse(&pose(0.0, 0.0, 500.0, forward), config),
        Err(KinematicsError::OnBaseAxis { .. })
    ));
    // Approach along the pitch axis e_p = (s1, -c1, 0): at theta1 = 0 that is -y.
    let along_pitch = rotation_from_approach(-Vector3::y(), Vector3::z()).unwrap();
    assert!(matches!(
        G.inverse(&pose(600.0, 0.0, 0.0, along_pitch), config),
        Err(KinematicsError::WristSingular { .. })
    ));
    assert!(matches!(
        G.inverse(&pose(600.0, 0.0, 0.0, forward * 1.1), config),
        Err(KinematicsError::NotOrthonormal { .. })
    ));
    let message = G
        .inverse(&pose(2000.0, 0.0, 0.0, forward), config)
        .unwrap_err()
        .to_string();
    assert!(message.contains("out of reach"), "{message}");
    assert!(matches!(
        G.inverse_position(&Vector3::new(1500.0, 0.0, 0.0), 0.0, Elbow::Up),
        Err(KinematicsError::OutOfReach { .. })
    ));
}
