//! Path and orientation error measures, lost-tracking detection and the report formats.

use nalgebra::{Matrix3, Rotation3, Vector3};
use robot::job::{Direction, Job, Plane, Segment, SegmentSpec, tool_forward};
use robot::kinematics::{Elbow, Geometry};
use robot::measure::{
    LostCriteria, distance_to_segment, measure, path_error_svg, rotation_angle, samples_csv,
};
use robot::profile::Profile;
use robot::track::{Form, run_job};

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

#[test]
fn distance_to_a_line_segment() {
    let line = Segment::Line {
        end: v(10.0, 0.0, 0.0),
    };
    let from = v(0.0, 0.0, 0.0);
    assert!((distance_to_segment(&v(5.0, 3.0, 4.0), &from, &line) - 5.0).abs() < 1e-12);
    // Beyond the ends: the distance to the nearer end.
    assert!((distance_to_segment(&v(13.0, 4.0, 0.0), &from, &line) - 5.0).abs() < 1e-12);
    assert!((distance_to_segment(&v(-3.0, 0.0, 4.0), &from, &line) - 5.0).abs() < 1e-12);
}

#[test]
fn distance_to_an_arc() {
    // Quarter circle of radius 10 in XY from (10, 0) counter-clockwise to (0, 10), at z = 5.
    let from = v(10.0, 0.0, 5.0);
    let ccw = Segment::Arc {
        plane: Plane::XY,
        center: v(0.0, 0.0, 5.0),
        end: v(0.0, 10.0, 5.0),
        direction: Direction::Ccw,
    };
    let p45 = v(12.0 * 0.5f64.sqrt(), 12.0 * 0.5f64.sqrt(), 5.0);
    assert!((distance_to_segment(&p45, &from, &ccw) - 2.0).abs() < 1e-9);
    // Off the plane: radial and normal offsets combine.
    let off = v(13.0 * 0.5f64.sqrt(), 13.0 * 0.5f64.sqrt(), 9.0);
    assert!((distance_to_segment(&off, &from, &ccw) - 5.0).abs() < 1e-9);
    // At 225° the arc is not there: the nearest end counts.
    let opposite = v(-10.0 * 0.5f64.sqrt(), -10.0 * 0.5f64.sqrt(), 5.0);
    let to_end = (opposite - v(0.0, 10.0, 5.0))
        .norm()
        .min((opposite - from).norm());
    assert!((distance_to_segment(&opposite, &from, &ccw) - to_end).abs() < 1e-9);
    // The clockwise arc to the same end covers 270°, including 225°.
    let cw = Segment::Arc {
        plane: Plane::XY,
        center: v(0.0, 0.0, 5.0),
        end: v(0.0, 10.0, 5.0),
        direction: Direction::Cw,
    };
    assert!(distance_to_segment(&opposite, &from, &cw) < 1e-9);
    // A full circle (end = start) covers every angle; in the ZX plane too.
    let circle = Segment::Arc {
        plane: Plane::ZX,
        center: v(0.0, 0.0, 0.0),
        end: v(3.0, 0.0, 0.0),
        direction: Direction::Cw,
    };
    assert!(
        (distance_to_segment(&v(0.0, 1.0, -4.0), &v(3.0, 0.0, 0.0), &circle)
            - std::f64::consts::SQRT_2)
            .abs()
            < 1e-9
    );
}

#[test]
fn rotation_angle_between_frames() {
    let a = tool_forward();
    let turned: Matrix3<f64> = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.1).into_inner() * a;
    assert!((rotation_angle(&turned, &a) - 0.1).abs() < 1e-9);
    assert!(rotation_angle(&a, &a) < 1e-7);
}

fn short_line(feed: f64) -> Job {
    Job {
        name: "short".into(),
        start: v(600.0, -20.0, 100.0),
        orientation: tool_forward(),
        elbow: Elbow::Up,
        segments: vec![SegmentSpec {
            kind: Segment::Line {
                end: v(620.0, 10.0, 110.0),
            },
            feed_mm_s: feed,
            accel_mm_s2: 5_000.0,
        }],
    }
}

#[test]
fn a_short_line_is_measured_and_written() {
    let job = short_line(500.0);
    let run = run_job(&job, &Profile::paper(), Form::Fixed).unwrap();
    let m = measure(&run, &job, &Geometry::PAPER, &LostCriteria::default());
    let r = &m.report;
    assert_eq!(m.samples.len() as u64, r.iterations);
    assert!(r.path_error_max_mm < 0.2, "{r:?}");
    assert!(r.path_error_rms_mm <= r.path_error_max_mm);
    assert!(r.reference_distance_max_mm < 0.3);
    assert!(r.orientation_error_max_deg < 0.05);
    assert!(r.final_path_error_mm < 0.1);
    assert!(r.lost.is_none() && r.fault_iteration.is_none());
    assert!(
        r.joint_rate_max.iter().all(|&x| x > 0.0 && x < 1.0),
        "{:?}",
        r.joint_rate_max
    );
    // The path length of the reference at the end is the line's length.
    let length = m.samples.last().unwrap().path_mm;
    assert!(
        (length - 20f64.hypot(30.0).hypot(10.0)).abs() < 2.0,
        "{length}"
    );
    let csv = samples_csv(&m.samples);
    assert_eq!(csv.lines().count(), m.samples.len() + 1);
    assert!(csv.starts_with("iteration,segment,q1_deg"));
    let svg = path_error_svg("short", &m.samples).unwrap();
    assert!(svg.contains("<svg") && svg.contains("path error"));
    let json = serde_json::to_string(r).unwrap();
    assert!(json.contains("\"path_error_max_mm\""));
}

#[test]
fn strict_criteria_call_a_normal_run_lost() {
    // 0.01 mm is far below the error floor: the criterion must fire, during the path.
    let job = short_line(500.0);
    let run = run_job(&job, &Profile::paper(), Form::Float).unwrap();
    let strict = LostCriteria {
        path_error_mm: 0.01,
        reference_distance_mm: 10.0,
        window: 200,
    };
    let m = measure(&run, &job, &Geometry::PAPER, &strict);
    let lost = m.report.lost.expect("lost");
    assert!(lost.reason.contains("path error"), "{}", lost.reason);
    assert!(lost.iteration < m.report.path_iterations);
}
