//! The main job's command line: job files in, the report and the model's files out.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("interp-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_job_file_runs_on_the_machine_and_writes_the_models_files() {
    let dir = scratch("ok");
    let job = dir.join("short.toml");
    std::fs::write(
        &job,
        "name = \"short\"\nstart = [600, 0, 100]\n[tool]\nrpy_deg = [180.0, -60.0, 0.0]\n\
         [[segment]]\nkind = \"line\"\nend = [603, 1, 101]\nfeed_mm_s = 200\naccel_mm_s2 = 5000\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_interp"))
        .current_dir(root())
        .args(["suite", "--profile", "precision", "--job"])
        .arg(&job)
        .arg("--csv")
        .arg(dir.join("csv"))
        .arg("--svg")
        .arg(dir.join("svg"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("short") && stdout.contains("yes"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(dir.join("csv/short.precision.csv")).unwrap();
    assert!(csv.starts_with("iteration,"), "{csv}");
    assert!(csv.lines().count() > 100);
    let svg = std::fs::read_to_string(dir.join("svg/short.precision.svg")).unwrap();
    assert!(svg.contains("<svg"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_job_file_is_reported_with_its_place_and_nothing_is_written() {
    let dir = scratch("bad");
    let job = dir.join("bad.toml");
    std::fs::write(&job, "name = \"bad\"\nstart = [600, 0]\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_interp"))
        .current_dir(root())
        .args(["suite", "--job"])
        .arg(&job)
        .arg("--csv")
        .arg(dir.join("csv"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.toml:2:"), "{stderr}");
    assert!(!dir.join("csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_jit_interprets_every_word_with_the_same_result() {
    // With the block compiler compiling every block at its first entry, most of the run is
    // native code; with --no-jit none is; the machine matches the model both ways.
    let run = |extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_interp"))
            .current_dir(root())
            .args([
                "suite",
                "--profile",
                "precision",
                "--only",
                "edge-x-100",
                "--random",
                "0",
            ])
            .args(extra)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("1/1 jobs match"), "{stdout}");
        stdout
    };
    let native = |stdout: &str| -> u32 {
        let before = stdout
            .split("% of the cycles as native code")
            .next()
            .unwrap();
        before
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap_or_else(|_| panic!("no native share in {stdout}"))
    };
    assert_eq!(native(&run(&["--no-jit"])), 0);
    assert!(native(&run(&["--jit-threshold", "1"])) > 50);
}

#[test]
fn threads_sets_the_suites_threads_and_zero_is_refused() {
    let run = |threads: &str| {
        Command::new(env!("CARGO_BIN_EXE_interp"))
            .current_dir(root())
            .args(["suite", "--profile", "precision", "--random", "2"])
            .args(["--only", "rnd", "--threads", threads])
            .output()
            .unwrap()
    };
    // Two random jobs: one thread when asked for one, two (one a job) when asked for more.
    for (asked, ran) in [("1", "on 1 thread"), ("8", "on 2 threads")] {
        let out = run(asked);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("2/2 jobs match"), "{stdout}");
        assert!(
            stdout.trim_end().ends_with(ran),
            "--threads {asked}: {stdout}"
        );
    }
    let out = run("0");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("'--threads <N>'") && stderr.contains("1..=1024"),
        "{stderr}"
    );
    assert!(out.stdout.is_empty());
}
