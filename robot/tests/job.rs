//! Jobs: the file format (ok and error files under `tests/data/jobs/`), the parser's robustness,
//! the default suite, and each refusal of the checks.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use robot::dda::JobDda;
use robot::job::{
    CUBE_CENTER, CUBE_SIDE_MM, Direction, Job, Location, Plane, RefusalReason, Segment,
    SegmentSpec, default_suite, tool_forward,
};
use robot::kinematics::{Elbow, Geometry, Limits, PoseProblem};
use std::path::{Path, PathBuf};

const G: Geometry = Geometry::PAPER;

/// The paper's joint rate limit at its settings: 0.006° per iteration, 25,000 iterations/s.
fn paper_rate() -> f64 {
    0.006f64.to_radians() * 25_000.0
}

fn data(dir: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/jobs")
        .join(dir)
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no files in {}", dir.display());
    files
}

/// The example file parses to the job it describes.
#[test]
fn example_file_parses() {
    let path = data("example.toml");
    let source = std::fs::read_to_string(&path).unwrap();
    let job = Job::from_toml(&source, "example.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(job.name, "example");
    assert_eq!(job.start, Vector3::new(500.0, -100.0, 0.0));
    assert_eq!(job.elbow, Elbow::Up);
    assert!((job.orientation - tool_forward()).abs().max() < 1e-15);
    assert_eq!(job.segments.len(), 3);
    assert_eq!(job.segments[0].feed_mm_s, 500.0);
    assert_eq!(job.segments[1].feed_mm_s, 250.0, "default feed");
    assert_eq!(job.segments[2].accel_mm_s2, 1000.0);
    assert_eq!(
        job.segments[1].kind,
        Segment::Arc {
            plane: Plane::XY,
            center: Vector3::new(700.0, 0.0, 0.0),
            end: Vector3::new(700.0, 100.0, 0.0),
            direction: Direction::Ccw,
        }
    );
    // The example is a job the checks accept and the DDA runs.
    job.check_job(&G, &Limits::PAPER, paper_rate())
        .unwrap_or_else(|r| panic!("{r}"));
    JobDda::new(&job, 0.1, 25_000.0).unwrap();
}

/// Every file in ok/ parses and passes the checks.
#[test]
fn ok_files_parse() {
    for path in toml_files(&data("ok")) {
        let source = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        let job = Job::from_toml(&source, &name).unwrap_or_else(|e| panic!("{e}"));
        job.check_job(&G, &Limits::PAPER, paper_rate())
            .unwrap_or_else(|r| panic!("{name}: {r}"));
    }
    let source = std::fs::read_to_string(data("ok").join("rpy.toml")).unwrap();
    let job = Job::from_toml(&source, "rpy.toml").unwrap();
    let t = 30f64.to_radians();
    let a = Vector3::new(t.cos(), 0.0, -t.sin());
    assert!((job.orientation.column(2) - a).norm() < 1e-12);
    assert!((job.orientation.column(1) + Vector3::y()).norm() < 1e-12);
    assert_eq!(job.elbow, Elbow::Down);
}

/// Every file in err/ fails, with exactly the diagnostics its `# expect: LINE:COL: text`
/// comments name (in order), each printed as `file:line:col: error: ...` with the source line.
#[test]
fn err_files_report_where_and_what() {
    for path in toml_files(&data("err")) {
        let source = std::fs::read_to_string(&path).unwrap();
        let name = format!("err/{}", path.file_name().unwrap().to_string_lossy());
        let expected: Vec<(usize, usize, String)> = source
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .map(|e| {
                let mut parts = e.splitn(3, ':');
                let line = parts.next().unwrap().trim().parse().unwrap();
                let column = parts.next().unwrap().trim().parse().unwrap();
                (line, column, parts.next().unwrap_or("").trim().to_string())
            })
            .collect();
        assert!(!expected.is_empty(), "{name} has no # expect: line");
        let error = Job::from_toml(&source, &name).expect_err(&name);
        let printed = error.to_string();
        assert_eq!(
            error.diagnostics.len(),
            expected.len(),
            "{name}: got\n{printed}"
        );
        for (d, (line, column, text)) in error.diagnostics.iter().zip(&expected) {
            assert_eq!(
                (d.line, d.column),
                (*line, *column),
                "{name}: {}",
                d.message
            );
            assert!(
                d.message.contains(text.as_str()),
                "{name}: {:?} should contain {text:?}",
                d.message
            );
            assert_eq!(d.source_line, source.lines().nth(line - 1).unwrap());
            assert!(
                printed.contains(&format!("{name}:{line}:{column}: error: ")),
                "{printed}"
            );
        }
        // Errors that can be put right say how.
        if !name.ends_with("syntax.toml") {
            assert!(
                error.diagnostics.iter().all(|d| d.help.is_some()),
                "{name}: a diagnostic without help:\n{printed}"
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// No input text panics the parser.
    #[test]
    fn parser_never_panics_on_any_text(text in "\\PC{0,300}") {
        let _ = Job::from_toml(&text, "fuzz.toml");
    }

    /// Nor does any edit of a valid file: a cut, a replaced byte range, or both.
    #[test]
    fn parser_never_panics_on_edited_files(
        cut in 0usize..2000,
        at in 0usize..2000,
        insert in "[\\[\\]{}=\"',.0-9a-z \n#-]{0,12}",
    ) {
        let source = std::fs::read_to_string(data("example.toml")).unwrap();
        let mut text: String = source.chars().take(cut.max(at)).collect();
        let at = at.min(text.chars().count());
        let byte = text.char_indices().nth(at).map_or(text.len(), |(i, _)| i);
        text.insert_str(byte, &insert);
        let _ = Job::from_toml(&text, "edited.toml");
        for job in default_suite().iter().take(3) {
            let s = job.to_toml();
            let n = cut.min(s.len());
            if s.is_char_boundary(n) {
                let _ = Job::from_toml(&s[..n], "cut.toml");
            }
        }
    }
}

/// Writing a job and reading it back gives the same job.
#[test]
fn to_toml_round_trip() {
    for job in default_suite() {
        let text = job.to_toml();
        let back = Job::from_toml(&text, &job.name).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back.name, job.name);
        assert_eq!(back.start, job.start);
        assert_eq!(back.segments, job.segments);
        assert_eq!(back.elbow, job.elbow);
        assert!((back.orientation - job.orientation).abs().max() < 1e-12);
    }
}

/// The suite: 15 to 25 jobs, unique names, paths 200-350 mm inside the cube, every plane and
/// direction, every feed level, all accepted by the checks at the paper's settings, and all
/// runnable by the DDA at 0.1 mm and at 0.05 mm.
#[test]
fn default_suite_layout() {
    let suite = default_suite();
    assert!((15..=25).contains(&suite.len()), "{} jobs", suite.len());
    let mut names: Vec<&str> = suite.iter().map(|j| j.name.as_str()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), suite.len());
    let center = Vector3::from(CUBE_CENTER);
    let half = CUBE_SIDE_MM / 2.0 + 1e-9;
    let mut planes = std::collections::BTreeSet::new();
    let mut feeds = std::collections::BTreeSet::new();
    let mut diagonals_3d = 0;
    for job in &suite {
        let length = job.length_mm();
        assert!(
            (200.0..=350.0).contains(&length),
            "{}: {length} mm",
            job.name
        );
        for (start, s) in job.segment_starts().iter().zip(&job.segments) {
            feeds.insert((s.feed_mm_s * 10.0) as i64);
            for i in 0..=100 {
                let p = s.kind.point_at(start, length * i as f64 / 100.0);
                assert!(
                    (p - center).abs().max() <= half,
                    "{}: {p} outside the cube",
                    job.name
                );
            }
            match s.kind {
                Segment::Arc {
                    plane, direction, ..
                } => {
                    planes.insert(format!("{plane:?}-{direction:?}-{}", s.feed_mm_s));
                }
                Segment::Line { end } => {
                    let d = end - start;
                    if d.iter().all(|x| x.abs() > 1.0) {
                        diagonals_3d += 1;
                    }
                }
            }
        }
        job.check_job(&G, &Limits::PAPER, paper_rate())
            .unwrap_or_else(|r| panic!("{r}"));
        JobDda::new(job, 0.1, 25_000.0).unwrap();
        JobDda::new(job, 0.05, 100_000.0).unwrap();
    }
    assert_eq!(feeds.into_iter().collect::<Vec<_>>(), vec![500, 2500, 5000]);
    for plane in ["XY", "YZ", "ZX"] {
        for direction in ["Cw", "Ccw"] {
            assert!(
                planes.contains(&format!("{plane}-{direction}-500")),
                "no {plane} {direction} circle at full feed"
            );
        }
    }
    assert_eq!(planes.len(), 12);
    assert_eq!(diagonals_3d, 3);
}

/// A one-segment job with the suite's tool.
fn job_with(start: Vector3<f64>, kind: Segment, feed_mm_s: f64) -> Job {
    Job {
        name: "probe".into(),
        start,
        orientation: tool_forward(),
        elbow: Elbow::Up,
        segments: vec![SegmentSpec {
            kind,
            feed_mm_s,
            accel_mm_s2: 5_000.0,
        }],
    }
}

fn line(x: f64, y: f64, z: f64) -> Segment {
    Segment::Line {
        end: Vector3::new(x, y, z),
    }
}

fn refusal_text(job: &Job, rate: f64) -> String {
    job.check_job(&G, &Limits::PAPER, rate)
        .expect_err("a refusal")
        .to_string()
}

/// Each refusal says where and why.
#[test]
fn refusals_say_where_and_why() {
    let p = Vector3::new(600.0, 0.0, 100.0);
    let rate = paper_rate();

    let mut empty = job_with(p, line(650.0, 0.0, 100.0), 100.0);
    empty.segments.clear();
    assert_eq!(
        refusal_text(&empty, rate),
        "job `probe` refused: the job has no segments"
    );

    let far = job_with(
        Vector3::new(2000.0, 0.0, 0.0),
        line(1900.0, 0.0, 0.0),
        100.0,
    );
    let text = refusal_text(&far, rate);
    assert!(
        text.starts_with("job `probe` refused at its start: out of reach"),
        "{text}"
    );

    // Towards the base axis: refused where r drops below 200 mm, 400 mm along the line.
    let inward = job_with(
        Vector3::new(600.0, 0.0, 300.0),
        line(150.5, 0.0, 300.0),
        100.0,
    );
    let r = inward.check_job(&G, &Limits::PAPER, rate).unwrap_err();
    match (&r.location, &r.reason) {
        (
            Location::Segment {
                index: 0,
                along_mm,
                point,
            },
            RefusalReason::Pose(PoseProblem::NearBaseAxis { .. }),
        ) => {
            assert!((400.0..402.0).contains(along_mm), "{along_mm}");
            assert!((point.x - (600.0 - along_mm)).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    let text = r.to_string();
    assert!(
        text.contains("in segment 0, 400.")
            && text.contains("mm along it at (199.")
            && text.contains("less than 200.0 mm: tracking is lost near the base axis"),
        "{text}"
    );

    // Outwards: first too close to full stretch, then out of reach altogether.
    let outward = job_with(p, line(1100.0, 0.0, 100.0), 100.0);
    let all = outward.refusals(&G, &Limits::PAPER, rate);
    assert!(
        matches!(
            all[0].reason,
            RefusalReason::Pose(PoseProblem::TooFar { .. })
        ),
        "{all:?}"
    );
    assert!(
        all.iter()
            .any(|r| matches!(r.reason, RefusalReason::Unreachable(_))),
        "{all:?}"
    );
    assert!(all[0].to_string().contains("too close to full stretch"));

    // Through a wrist singularity: tool along -y, path across theta1 = 0 where theta5 = |theta1|.
    let mut wrist = job_with(
        Vector3::new(600.0, -300.0, 100.0),
        line(600.0, 300.0, 100.0),
        50.0,
    );
    wrist.orientation =
        robot::kinematics::rotation_from_approach(-Vector3::y(), -Vector3::x()).unwrap();
    let text = refusal_text(&wrist, 100.0);
    assert!(text.contains("wrist singular: theta5 = "), "{text}");
    assert!(text.contains("in segment 0, "), "{text}");

    let zero = job_with(p, line(600.0, 0.0, 100.2), 100.0);
    let text = refusal_text(&zero, rate);
    assert!(
        text.contains(
            "in segment 0, 0.0 mm along it at (600.0, 0.0, 100.0) mm: zero-length segment (0.200 mm"
        ),
        "{text}"
    );

    let off_circle = job_with(
        Vector3::new(645.0, 0.0, 100.0),
        Segment::Arc {
            plane: Plane::XY,
            center: p,
            end: Vector3::new(600.0, 50.0, 100.0),
            direction: Direction::Ccw,
        },
        100.0,
    );
    let text = refusal_text(&off_circle, rate);
    assert!(
        text.contains("arc start and end are not on the same circle: the start is 45.000 mm from the center, the end 50.000 mm"),
        "{text}"
    );

    let off_plane = job_with(
        Vector3::new(645.0, 0.0, 100.0),
        Segment::Arc {
            plane: Plane::ZX,
            center: p,
            end: Vector3::new(600.0, 10.0, 145.0),
            direction: Direction::Cw,
        },
        100.0,
    );
    let text = refusal_text(&off_plane, rate);
    assert!(
        text.contains("arc in the zx plane needs start, center and end at the same y: they are at y = 0.000, 0.000, 10.000 mm"),
        "{text}"
    );

    let stopped = job_with(p, line(650.0, 0.0, 100.0), 0.0);
    let text = refusal_text(&stopped, rate);
    assert!(
        text.contains("feed (0 mm/s) and acceleration (5000 mm/s^2) must be positive"),
        "{text}"
    );

    // Too fast for the joints: refused with the feed that would do.
    let lateral = job_with(
        Vector3::new(600.0, -100.0, 100.0),
        line(600.0, 100.0, 100.0),
        500.0,
    );
    let slow_joints = 0.5;
    let r = lateral
        .check_job(&G, &Limits::PAPER, slow_joints)
        .unwrap_err();
    let RefusalReason::JointRateTooHigh {
        joint,
        rate_rad_s,
        allowed_rad_s,
        max_feed_mm_s,
    } = r.reason
    else {
        panic!("{r}");
    };
    assert!(rate_rad_s > allowed_rad_s);
    assert!((allowed_rad_s - 0.4).abs() < 1e-12);
    assert!(
        joint == 0 || joint == 4,
        "theta1 or theta5 turns fastest: {joint}"
    );
    let text = r.to_string();
    assert!(
        text.contains("the joints cannot follow the feed: theta")
            && text.contains("(80 % of the limit); lower the feed to at most"),
        "{text}"
    );
    let mut slower = lateral.clone();
    slower.segments[0].feed_mm_s = max_feed_mm_s * 0.99;
    assert_eq!(slower.check_job(&G, &Limits::PAPER, slow_joints), Ok(()));
    slower.segments[0].feed_mm_s = max_feed_mm_s * 1.02;
    assert!(slower.check_job(&G, &Limits::PAPER, slow_joints).is_err());
}

/// Segment geometry: lengths, sweeps and points along lines and arcs.
#[test]
fn segment_geometry() {
    let c = Vector3::new(600.0, 0.0, 100.0);
    let start = Vector3::new(645.0, 0.0, 100.0);
    let full = Segment::Arc {
        plane: Plane::XY,
        center: c,
        end: start,
        direction: Direction::Ccw,
    };
    assert!((full.length_mm(&start) - 2.0 * std::f64::consts::PI * 45.0).abs() < 1e-9);
    let quarter = full.length_mm(&start) / 4.0;
    assert!((full.point_at(&start, quarter) - Vector3::new(600.0, 45.0, 100.0)).norm() < 1e-9);
    let cw = Segment::Arc {
        plane: Plane::ZX,
        center: c,
        end: Vector3::new(600.0, 0.0, 145.0),
        direction: Direction::Cw,
    };
    // In ZX, u = z and v = x: from +x (v) clockwise seen from +y is towards +z (u) in a quarter.
    assert!((cw.sweep_rad(&start) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let l = line(700.0, 0.0, 100.0);
    assert_eq!(l.length_mm(&c), 100.0);
    assert_eq!(l.point_at(&c, 25.0), Vector3::new(625.0, 0.0, 100.0));
    assert_eq!(l.point_at(&c, 1e9), Vector3::new(700.0, 0.0, 100.0));
    let _ = Matrix3::<f64>::identity();
}

/// The suite table in docs/jobs.md is the one `suite_markdown` prints for the default suite.
#[test]
fn docs_suite_table_is_fresh() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/jobs.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let begin = "<!-- suite-begin -->\n";
    let end = "<!-- suite-end -->";
    let from = doc.find(begin).expect("suite-begin marker") + begin.len();
    let to = doc[from..].find(end).expect("suite-end marker") + from;
    let expected = robot::job::suite_markdown(&default_suite());
    assert!(
        doc[from..to] == expected,
        "docs/jobs.md's suite table is stale; it should read:\n{expected}"
    );
}

/// A path behind the base that crosses Y = 0 takes theta1 through +-180 degrees, the end of its
/// range: refused, though every pose on the way is in range on its own.
#[test]
fn a_path_through_theta1_180_degrees_is_refused() {
    let turn = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let mut job = job_with(
        Vector3::new(-600.0, 100.0, 100.0),
        line(-600.0, -90.37, 100.0),
        100.0,
    );
    job.orientation = turn.matrix() * tool_forward();
    let text = refusal_text(&job, paper_rate());
    assert!(text.contains("theta1 = +-180 degrees"), "{text}");
    // The same line short of Y = 0 stays on one side of the range's end and runs.
    job.segments[0].kind = line(-600.0, 20.0, 100.0);
    job.check_job(&G, &Limits::PAPER, paper_rate()).unwrap();
}
