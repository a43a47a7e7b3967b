//! The default suite: the fixed-point paper profile's hard requirement, float against fixed, and
//! the jobs that must be refused or reported lost.

use nalgebra::Vector3;
use robot::job::{Job, RefusalReason, Segment, SegmentSpec, default_suite, tool_forward};
use robot::kinematics::{Elbow, Geometry, Limits, PoseProblem};
use robot::measure::{JobReport, LostCriteria, measure};
use robot::profile::Profile;
use robot::track::{Form, Interpolator};

/// The suite's jobs at 50 cm/s (the 100 % jobs).
fn fast_jobs() -> Vec<Job> {
    default_suite()
        .into_iter()
        .filter(|j| j.segments.iter().all(|s| s.feed_mm_s >= 500.0))
        .collect()
}

fn reports(profile: &Profile, form: Form, jobs: &[Job]) -> Vec<JobReport> {
    let interp = Interpolator::new(Geometry::PAPER, profile).unwrap();
    jobs.iter()
        .map(|job| {
            job.check_job(
                &Geometry::PAPER,
                &Limits::PAPER,
                profile.max_joint_rate_rad_s(),
            )
            .unwrap();
            let run = interp.run(job, form).unwrap();
            measure(&run, job, &Geometry::PAPER, &LostCriteria::default()).report
        })
        .collect()
}

#[test]
fn fixed_paper_tracks_the_suite_at_50_cm_s_within_0_2_mm_and_float_agrees() {
    let jobs = fast_jobs();
    assert!(jobs.len() >= 10, "{}", jobs.len());
    let profile = Profile::paper();
    let fixed = reports(&profile, Form::Fixed, &jobs);
    let float = reports(&profile, Form::Float, &jobs);
    for (x, f) in fixed.iter().zip(&float) {
        assert!(x.feed_mm_s == 500.0);
        assert!(
            x.lost.is_none() && x.fault_iteration.is_none(),
            "{}: {:?}",
            x.job,
            x.lost
        );
        assert!(
            x.path_error_max_mm <= 0.2,
            "{}: {} mm",
            x.job,
            x.path_error_max_mm
        );
        assert!(
            x.final_path_error_mm <= 0.1,
            "{}: ends {} mm off",
            x.job,
            x.final_path_error_mm
        );
        assert!(
            (x.path_error_max_mm - f.path_error_max_mm).abs() <= 0.03,
            "{}: fixed {} float {}",
            x.job,
            x.path_error_max_mm,
            f.path_error_max_mm
        );
        assert!(
            (x.path_error_rms_mm - f.path_error_rms_mm).abs() <= 0.01,
            "{}",
            x.job
        );
        assert!(
            x.orientation_error_max_deg < 0.1,
            "{}: {}°",
            x.job,
            x.orientation_error_max_deg
        );
    }
}

fn near_base_line(feed_mm_s: f64) -> Job {
    // Across the base axis at 120 mm from it: theta1 sweeps most of half a turn.
    Job {
        name: "near-base".into(),
        start: Vector3::new(120.0, -400.0, 300.0),
        orientation: tool_forward(),
        elbow: Elbow::Up,
        segments: vec![SegmentSpec {
            kind: Segment::Line {
                end: Vector3::new(120.0, 400.0, 300.0),
            },
            feed_mm_s,
            accel_mm_s2: 5_000.0,
        }],
    }
}

#[test]
fn a_path_near_the_base_axis_is_refused_with_its_reason() {
    let job = near_base_line(500.0);
    let rate = Profile::paper().max_joint_rate_rad_s();
    let refusal = job
        .check_job(&Geometry::PAPER, &Limits::PAPER, rate)
        .unwrap_err();
    let message = refusal.to_string();
    assert!(
        matches!(
            refusal.reason,
            RefusalReason::Pose(PoseProblem::NearBaseAxis { .. })
        ),
        "{message}"
    );
    assert!(
        message.contains("near-base") && message.contains("base axis"),
        "{message}"
    );
}

#[test]
fn a_feed_beyond_the_joint_rates_is_refused_and_when_run_anyway_lost() {
    // Half the paper's iteration rate (and a half-unit DDA so that the DDA can still clock the
    // feed): theta1 can turn at most 2.6 rad/s, and 800 mm/s at 250 mm from the base axis needs
    // 3.2 rad/s.
    let mut profile = Profile::paper();
    profile.name = "slow".into();
    profile.iteration_rate_hz = 25_000;
    profile.dda_fraction_bits = 1;
    let mut job = near_base_line(800.0);
    job.name = "too-fast".into();
    job.start = Vector3::new(250.0, -300.0, 100.0);
    job.segments[0].kind = Segment::Line {
        end: Vector3::new(250.0, 300.0, 100.0),
    };
    let rate = profile.max_joint_rate_rad_s();
    let refusal = job
        .check_job(&Geometry::PAPER, &Limits::PAPER, rate)
        .unwrap_err();
    assert!(
        matches!(
            refusal.reason,
            RefusalReason::JointRateTooHigh { joint: 0, .. }
        ),
        "{refusal}"
    );
    let message = refusal.to_string();
    assert!(
        message.contains("too-fast") && message.contains("lower the feed"),
        "{message}"
    );
    // Bypass the refusal: the run must report the loss, during the path.
    let interp = Interpolator::new(Geometry::PAPER, &profile).unwrap();
    let run = interp.run(&job, Form::Fixed).unwrap();
    let report = measure(&run, &job, &Geometry::PAPER, &LostCriteria::default()).report;
    let lost = report.lost.expect("tracking must be lost");
    assert!(lost.iteration < report.path_iterations, "{lost:?}");
    assert!(
        report.joint_rate_max[0] > 0.95,
        "theta1 ran at {} of its limit",
        report.joint_rate_max[0]
    );
}

/// A scratch directory of this test process.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("robot-suite-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn robot_report(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_robot"))
        .arg("report")
        .args(args)
        .output()
        .expect("run robot")
}

#[test]
fn the_cli_writes_its_files_only_when_every_job_ran() {
    let dir = scratch("cli");
    let short = Job {
        name: "short".into(),
        start: Vector3::new(600.0, -20.0, 100.0),
        orientation: tool_forward(),
        elbow: Elbow::Up,
        segments: vec![SegmentSpec {
            kind: Segment::Line {
                end: Vector3::new(610.0, 0.0, 105.0),
            },
            feed_mm_s: 500.0,
            accel_mm_s2: 5_000.0,
        }],
    };
    let good = dir.join("short.toml");
    std::fs::write(&good, short.to_toml()).unwrap();
    let bad = dir.join("near-base.toml");
    std::fs::write(&bad, near_base_line(500.0).to_toml()).unwrap();
    let json = dir.join("out/report.json");
    let csv = dir.join("csv");
    let (good, bad) = (good.to_str().unwrap(), bad.to_str().unwrap());
    let (json_s, csv_s) = (json.to_str().unwrap(), csv.to_str().unwrap());

    // A refused job: its refusal is printed, the exit status is 1, nothing is written.
    let out = robot_report(&[
        "--profile",
        "paper",
        "--form",
        "fixed",
        "--job",
        good,
        bad,
        "--json",
        json_s,
        "--csv",
        csv_s,
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("near-base") && stdout.contains("refused"),
        "{stdout}"
    );
    assert!(!json.exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .chain(std::fs::read_dir(&csv).into_iter().flatten().flatten())
        .map(|e| e.file_name())
        .collect();
    assert!(
        leftovers
            .iter()
            .all(|n| !n.to_string_lossy().contains(".tmp")),
        "{leftovers:?}"
    );
    assert!(
        !csv.exists() && !dir.join("out").exists(),
        "a failed run created directories"
    );

    // Only the good job: exit 0, the JSON report and one CSV per run.
    let out = robot_report(&[
        "--profile",
        "paper",
        "--form",
        "fixed",
        "--job",
        good,
        "--json",
        json_s,
        "--csv",
        csv_s,
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["reports"][0]["job"], "short");
    assert!(report["reports"][0]["path_error_max_mm"].as_f64().unwrap() < 0.2);
    let files: Vec<_> = std::fs::read_dir(&csv)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
