//! How well a run followed its job: path error, distance to the reference, orientation error,
//! joint rates and lost tracking; reports as a table and as JSON, the trajectory as CSV and the
//! path error along the path as an SVG plot.
//!
//! Every iteration is measured on the joint counts after its strobe (the pose the arm holds until
//! the next iteration), through the forward kinematics:
//! * **path error**: distance from the tool point to the ideal path: the segment the DDA is on or
//!   either of its neighbours, whichever is nearest (a line segment, or an arc: its circle in the
//!   swept angle, else the nearer end);
//! * **reference distance**: distance from the tool point to the DDA's current reference point;
//! * **orientation error**: the angle of the rotation from the actual tool frame to the target;
//! * **joint rate**: per joint, the largest net motion (steps up minus steps down) in any window
//!   of [`LostCriteria::window`] iterations, as a fraction of the window (1.0 = one step every
//!   iteration one way, the limit `dtheta * iteration rate`).
//!
//! Tracking is **lost** at the first iteration where the path error exceeds
//! [`LostCriteria::path_error_mm`], where the tool point is farther than
//! [`LostCriteria::reference_distance_mm`] from the reference point, or where a joint has stepped
//! the same way every iteration for a whole window (it runs at its limit) while the path error
//! grew over that window.

use crate::job::{Direction, Job, Segment};
use crate::kinematics::Geometry;
use crate::profile::Theta1Choice;
use crate::track::{Form, Run};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt::Write as _;

/// When tracking counts as lost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LostCriteria {
    /// Path error beyond which tracking is lost, mm.
    pub path_error_mm: f64,
    /// Distance to the reference point beyond which tracking is lost, mm (the arm may follow
    /// the path far from the reference, e.g. on the mirror point of a circle).
    pub reference_distance_mm: f64,
    /// Window of the joint-rate and saturation tests, iterations.
    pub window: usize,
}

impl Default for LostCriteria {
    fn default() -> Self {
        LostCriteria {
            path_error_mm: 1.0,
            reference_distance_mm: 1.0,
            window: 200,
        }
    }
}

/// Why and where tracking was lost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lost {
    /// First iteration of the loss.
    pub iteration: u64,
    /// What happened.
    pub reason: String,
}

/// The measured quality of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobReport {
    /// Job name.
    pub job: String,
    /// Profile name.
    pub profile: String,
    /// Tracker form.
    pub form: Form,
    /// The theta1 choice.
    pub theta1: Theta1Choice,
    /// Highest segment feed of the job, mm/s.
    pub feed_mm_s: f64,
    /// Iterations run (path and settle).
    pub iterations: u64,
    /// Iterations until the reference reached the end.
    pub path_iterations: u64,
    /// Worst path error, mm.
    pub path_error_max_mm: f64,
    /// Iteration of the worst path error.
    pub path_error_max_iteration: u64,
    /// RMS path error over all iterations, mm.
    pub path_error_rms_mm: f64,
    /// Worst distance from the tool point to the reference point, mm.
    pub reference_distance_max_mm: f64,
    /// Worst orientation error, degrees.
    pub orientation_error_max_deg: f64,
    /// Path error after the settle period, mm.
    pub final_path_error_mm: f64,
    /// Highest windowed joint rate per joint, as a fraction of the limit.
    pub joint_rate_max: [f64; 6],
    /// Tracking lost, if it was.
    pub lost: Option<Lost>,
    /// First iteration with a joint outside its limits, if any.
    pub fault_iteration: Option<u64>,
    /// Estimated cycles per iteration (worst case) and available.
    pub cycles_estimate: u32,
    /// Cycles available per iteration.
    pub cycles_available: u32,
}

/// One measured iteration (for CSV and plots).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Iteration.
    pub iteration: u64,
    /// Segment.
    pub segment: usize,
    /// Joint angles after the strobe, degrees.
    pub joints_deg: [f64; 6],
    /// Tool point, mm.
    pub tool_mm: [f64; 3],
    /// Reference point, mm.
    pub reference_mm: [f64; 3],
    /// Where the reference point is along the path (its nearest point on its segment), mm.
    pub path_mm: f64,
    /// Path error, mm.
    pub path_error_mm: f64,
    /// Distance from the tool point to the reference point, mm.
    pub reference_distance_mm: f64,
    /// Orientation error, degrees.
    pub orientation_error_deg: f64,
}

/// A report with its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The summary.
    pub report: JobReport,
    /// One sample per iteration.
    pub samples: Vec<Sample>,
}

/// Distance from `p` to the segment `kind` that starts at `from`, mm.
pub fn distance_to_segment(p: &Vector3<f64>, from: &Vector3<f64>, kind: &Segment) -> f64 {
    nearest_on_segment(p, from, kind).0
}

/// Distance from `p` to the segment `kind` that starts at `from`, and how far along the segment
/// the nearest point lies, mm.
pub fn nearest_on_segment(p: &Vector3<f64>, from: &Vector3<f64>, kind: &Segment) -> (f64, f64) {
    match *kind {
        Segment::Line { end } => {
            let d = end - from;
            let len2 = d.norm_squared();
            let t = if len2 > 0.0 {
                ((p - from).dot(&d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            ((p - (from + d * t)).norm(), t * len2.sqrt())
        }
        Segment::Arc {
            plane,
            center,
            end,
            direction,
        } => {
            let [iu, iv, inormal] = plane.axes();
            let rel = |q: &Vector3<f64>| (q[iu] - center[iu], q[iv] - center[iv]);
            let (su, sv) = rel(from);
            let (eu, ev) = rel(&end);
            let (pu, pv) = rel(p);
            let radius = su.hypot(sv);
            let angle_s = sv.atan2(su);
            let angle_e = ev.atan2(eu);
            let angle_p = pv.atan2(pu);
            let ccw = direction == Direction::Ccw;
            let swept = {
                let d = if ccw {
                    angle_e - angle_s
                } else {
                    angle_s - angle_e
                }
                .rem_euclid(2.0 * PI);
                if d < 1e-12 { 2.0 * PI } else { d }
            };
            let at = if ccw {
                angle_p - angle_s
            } else {
                angle_s - angle_p
            }
            .rem_euclid(2.0 * PI);
            let normal = p[inormal] - from[inormal];
            if at <= swept {
                let radial = pu.hypot(pv) - radius;
                (radial.hypot(normal), at * radius)
            } else {
                let (to_start, to_end) = ((p - from).norm(), (p - end).norm());
                if to_start <= to_end {
                    (to_start, 0.0)
                } else {
                    (to_end, swept * radius)
                }
            }
        }
    }
}

/// The angle of the rotation between two frames, rad.
pub fn rotation_angle(actual: &Matrix3<f64>, target: &Matrix3<f64>) -> f64 {
    let c = ((actual.transpose() * target).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos()
}

/// Measures `run` of `job` on `geometry`.
pub fn measure(run: &Run, job: &Job, geometry: &Geometry, criteria: &LostCriteria) -> Measurement {
    let starts = job.segment_starts();
    let dtheta = run.profile.dtheta_rad();
    let unit = run.profile.dda_unit_mm();
    let last = job.segments.len().saturating_sub(1);
    let mut samples = Vec::with_capacity(run.records.len());
    let lengths: Vec<f64> = starts
        .iter()
        .zip(&job.segments)
        .map(|(from, s)| s.kind.length_mm(from))
        .collect();
    let offsets: Vec<f64> = lengths
        .iter()
        .scan(0.0, |sum, l| {
            let at = *sum;
            *sum += l;
            Some(at)
        })
        .collect();
    let mut sum2 = 0.0;
    let mut worst = (0.0f64, 0u64);
    let mut reference_max = 0.0f64;
    let mut orientation_max = 0.0f64;
    let mut fault_iteration = None;
    for r in &run.records {
        let q = r.counts_after().map(|c| c as f64 * dtheta);
        let pose = geometry.forward(&q);
        let p = pose.position;
        let reference = Vector3::from(r.reference.map(|v| v as f64 * unit));
        let s = r.segment.min(last);
        let path_mm =
            offsets[s] + nearest_on_segment(&reference, &starts[s], &job.segments[s].kind).1;
        let path_error = (s.saturating_sub(1)..=(s + 1).min(last))
            .map(|i| distance_to_segment(&p, &starts[i], &job.segments[i].kind))
            .fold(f64::INFINITY, f64::min);
        let orientation = rotation_angle(&pose.rotation, &job.orientation).to_degrees();
        sum2 += path_error * path_error;
        if path_error > worst.0 {
            worst = (path_error, r.iteration);
        }
        let reference_distance = (p - reference).norm();
        reference_max = reference_max.max(reference_distance);
        orientation_max = orientation_max.max(orientation);
        if r.fault && fault_iteration.is_none() {
            fault_iteration = Some(r.iteration);
        }
        samples.push(Sample {
            iteration: r.iteration,
            segment: r.segment,
            joints_deg: q.map(f64::to_degrees),
            tool_mm: [p.x, p.y, p.z],
            reference_mm: [reference.x, reference.y, reference.z],
            path_mm,
            path_error_mm: path_error,
            reference_distance_mm: reference_distance,
            orientation_error_deg: orientation,
        });
    }
    let (joint_rate_max, lost) = joint_rates_and_loss(run, &samples, criteria);
    let n = samples.len().max(1) as f64;
    let report = JobReport {
        job: run.job.clone(),
        profile: run.profile.name.clone(),
        form: run.form,
        theta1: run.profile.theta1_choice,
        feed_mm_s: job.segments.iter().map(|s| s.feed_mm_s).fold(0.0, f64::max),
        iterations: run.records.len() as u64,
        path_iterations: run.path_iterations,
        path_error_max_mm: worst.0,
        path_error_max_iteration: worst.1,
        path_error_rms_mm: (sum2 / n).sqrt(),
        reference_distance_max_mm: reference_max,
        orientation_error_max_deg: orientation_max,
        final_path_error_mm: samples.last().map_or(0.0, |s| s.path_error_mm),
        joint_rate_max,
        lost,
        fault_iteration,
        cycles_estimate: run.cycles.worst,
        cycles_available: run.cycles.available,
    };
    Measurement { report, samples }
}

/// Windowed joint rates and the lost-tracking test.
fn joint_rates_and_loss(
    run: &Run,
    samples: &[Sample],
    criteria: &LostCriteria,
) -> ([f64; 6], Option<Lost>) {
    let w = criteria.window.max(1);
    let mut net = [0i64; 6];
    let mut same_way = [0usize; 6];
    let mut last_step = [0i8; 6];
    let mut rate_max = [0f64; 6];
    let mut lost = None;
    for (i, r) in run.records.iter().enumerate() {
        for j in 0..6 {
            let s = r.steps[j];
            net[j] += s as i64;
            if i >= w {
                net[j] -= run.records[i - w].steps[j] as i64;
            }
            rate_max[j] = rate_max[j].max(net[j].unsigned_abs() as f64 / w as f64);
            same_way[j] = if s != 0 && s == last_step[j] {
                same_way[j] + 1
            } else {
                usize::from(s != 0)
            };
            last_step[j] = s;
        }
        if lost.is_some() {
            continue;
        }
        let e = samples[i].path_error_mm;
        let d = samples[i].reference_distance_mm;
        if e > criteria.path_error_mm {
            lost = Some(Lost {
                iteration: r.iteration,
                reason: format!("path error {e:.3} mm exceeds {} mm", criteria.path_error_mm),
            });
        } else if d > criteria.reference_distance_mm {
            lost = Some(Lost {
                iteration: r.iteration,
                reason: format!(
                    "the tool point is {d:.3} mm from the reference point, more than {} mm",
                    criteria.reference_distance_mm
                ),
            });
        } else if let Some(j) = (0..6).find(|&j| same_way[j] >= w) {
            let before = samples[i + 1 - w].path_error_mm;
            if e > before + 0.05 {
                lost = Some(Lost {
                    iteration: r.iteration,
                    reason: format!(
                        "theta{} stepped one way every iteration for {w} iterations while the path error grew from {before:.3} to {e:.3} mm",
                        j + 1
                    ),
                });
            }
        }
    }
    (rate_max, lost)
}

impl JobReport {
    /// Whether tracking was lost.
    pub fn is_lost(&self) -> bool {
        self.lost.is_some()
    }
}

/// The header of [`report_row`].
pub fn report_header() -> String {
    format!(
        "{:<28} {:<10} {:<6} {:<14} {:>7} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9} {:>6}",
        "job",
        "profile",
        "form",
        "theta1",
        "feed",
        "max mm",
        "rms mm",
        "ref mm",
        "orient °",
        "rate",
        "iters",
        "lost"
    )
}

/// One line of the human table.
pub fn report_row(r: &JobReport) -> String {
    let rate = r.joint_rate_max.iter().copied().fold(0.0, f64::max);
    format!(
        "{:<28} {:<10} {:<6} {:<14} {:>7.0} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>8.2} {:>9} {:>6}",
        r.job,
        r.profile,
        r.form.name(),
        r.theta1.name(),
        r.feed_mm_s,
        r.path_error_max_mm,
        r.path_error_rms_mm,
        r.reference_distance_max_mm,
        r.orientation_error_max_deg,
        rate,
        r.iterations,
        match &r.lost {
            Some(l) => format!("@{}", l.iteration),
            None => "no".into(),
        }
    )
}

/// The trajectory as CSV: iteration, segment, six joint angles (degrees), tool point,
/// reference point, path length, path error, distance to the reference and orientation error.
pub fn samples_csv(samples: &[Sample]) -> String {
    let mut s = String::from(
        "iteration,segment,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm,ref_x_mm,ref_y_mm,ref_z_mm,path_mm,path_error_mm,reference_distance_mm,orientation_error_deg\n",
    );
    for p in samples {
        let _ = write!(s, "{},{}", p.iteration, p.segment);
        for v in p.joints_deg {
            let _ = write!(s, ",{v:.6}");
        }
        for v in p.tool_mm.iter().chain(&p.reference_mm) {
            let _ = write!(s, ",{v:.5}");
        }
        let _ = writeln!(
            s,
            ",{:.4},{:.6},{:.6},{:.6}",
            p.path_mm, p.path_error_mm, p.reference_distance_mm, p.orientation_error_deg
        );
    }
    s
}

/// Error of an SVG plot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(String);

/// The path error along the path (the reference's place along the path on x) as an SVG document.
pub fn path_error_svg(title: &str, samples: &[Sample]) -> Result<String, PlotError> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 360)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| PlotError(e.to_string()))?;
        let x_max = samples
            .iter()
            .map(|s| s.path_mm)
            .fold(0.0, f64::max)
            .max(1e-3);
        let y_max = samples
            .iter()
            .map(|s| s.path_error_mm)
            .fold(0.0, f64::max)
            .max(1e-3)
            * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(|e| PlotError(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("path, mm")
            .y_desc("path error, mm")
            .draw()
            .map_err(|e| PlotError(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(
                samples.iter().map(|s| (s.path_mm, s.path_error_mm)),
                &BLUE,
            ))
            .map_err(|e| PlotError(e.to_string()))?;
        root.present().map_err(|e| PlotError(e.to_string()))?;
    }
    Ok(svg)
}

/// A labelled scatter chart as an SVG document: one point `(label, x, y)` each, numbered, with
/// the numbers' labels listed beside the chart (points that share a place stay readable).
pub fn scatter_svg(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    points: &[(String, f64, f64)],
) -> Result<String, PlotError> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1300, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| PlotError(e.to_string()))?;
        let (plot, legend) = root.split_horizontally(760);
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let x_max = points.iter().map(|p| finite(p.1)).fold(1.0, f64::max) * 1.15;
        let y_max = points.iter().map(|p| finite(p.2)).fold(1e-3, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, ("sans-serif", 16))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(|e| PlotError(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .draw()
            .map_err(|e| PlotError(e.to_string()))?;
        chart
            .draw_series(points.iter().enumerate().map(|(i, (_, x, y))| {
                EmptyElement::at((finite(*x), finite(*y)))
                    + Circle::new((0, 0), 4, BLUE.filled())
                    + Text::new(
                        format!("{}", i + 1),
                        (6, -6 - 11 * (i as i32 % 3)),
                        ("sans-serif", 11),
                    )
            }))
            .map_err(|e| PlotError(e.to_string()))?;
        for (i, (label, _, _)) in points.iter().enumerate() {
            legend
                .draw(&Text::new(
                    format!("{}: {label}", i + 1),
                    (4, 40 + 18 * i as i32),
                    ("sans-serif", 12),
                ))
                .map_err(|e| PlotError(e.to_string()))?;
        }
        root.present().map_err(|e| PlotError(e.to_string()))?;
    }
    Ok(svg)
}
