//! The design-space report (issue #7): for each combination of the interpolator's options, the
//! path accuracy of the golden model (bit-exact to the microprogram) on a fixed-seed random set of
//! reachable jobs (`robot::random`) and on the default suite, beside the static worst-case cycles
//! of one iteration of the microprogram generated and assembled for that combination, and so the
//! highest iteration rate at the clock.
//!
//! A combination is a [`Profile`] (the built-in paper or precision profile with fields changed).
//! Its microprogram is built in a scratch directory from the committed `microcode/` sources: the
//! tracking body and checks are generated for it (`crate::codegen`), the line loop is `loop1` or
//! `loop4` by its `dda_phases`, and `bound` bounds it. Nothing is hard-coded: every figure comes
//! from a run.

use crate::harness::{Microprogram, static_iteration_bound, static_line_iteration_bound};
use robot::job::{Job, default_suite};
use robot::kinematics::Geometry;
use robot::measure::{LostCriteria, measure};
use robot::profile::{Profile, Theta1Choice, Theta2Band, Theta2Lever};
use robot::random::{RandomSpec, random_jobs};
use robot::track::{Form, Interpolator};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One combination's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The combination's name.
    pub name: String,
    /// What it changes from its base profile.
    pub options: String,
    /// The feed the random set ran at, mm/s.
    pub feed_mm_s: f64,
    /// Random jobs run (the others are refused at this feed by the DDA or fault).
    pub random_jobs: usize,
    /// Random jobs refused or failed.
    pub random_refused: usize,
    /// Worst path error over the random set, mm.
    pub random_worst_mm: f64,
    /// Median of the per-job worst path errors over the random set, mm.
    pub random_median_mm: f64,
    /// Worst path error over the default suite (at its own feeds), mm.
    pub suite_worst_mm: f64,
    /// Median of the per-job worst path errors over the default suite, mm.
    pub suite_median_mm: f64,
    /// Worst orientation error over both sets, degrees.
    pub orientation_worst_deg: f64,
    /// Jobs that lost tracking.
    pub lost: usize,
    /// The model form the accuracy comes from: `fixed` (the bit-exact golden model: the
    /// microprogram's step stream where the combination has one) or `float` (a study the
    /// machine cannot run as it is).
    pub form: String,
    /// Static worst-case cycles of one iteration of a line segment (none for a study without
    /// a microprogram).
    pub static_line_cycles: Option<u64>,
    /// Static worst-case cycles of one iteration, every path (arcs included).
    pub static_all_cycles: Option<u64>,
    /// The highest iteration rate at the clock, from the bound of every path, Hz (NaN for a
    /// study without a microprogram).
    pub max_rate_hz: f64,
    /// Iterations per output unit at that rate and 500 mm/s.
    pub iterations_per_unit_50: f64,
    /// Iterations per output unit at that rate and 1000 mm/s.
    pub iterations_per_unit_100: f64,
    /// The profile's own cycles per iteration.
    pub period_cycles: u32,
}

/// The combinations worth keeping, per base profile.
pub fn combinations() -> Vec<(String, Profile)> {
    let mut out = Vec::new();
    let paper = Profile::paper();
    let precision = Profile::precision();
    let with = |base: &Profile, what: &str, f: &dyn Fn(&mut Profile)| {
        let mut p = base.clone();
        f(&mut p);
        (what.to_string(), p)
    };
    out.push(with(&paper, "paper (chosen)", &|_| {}));
    out.push(with(&paper, "paper, no dead band", &|p| {
        p.dead_band.position_mm = 0.0
    }));
    out.push(with(&paper, "paper, unit DDA (no fraction bits)", &|p| {
        p.dda_fraction_bits = 0
    }));
    out.push(with(
        &paper,
        "paper, the Z test for theta2 (no switched elevation test)",
        &|p| p.elevation_switch = false,
    ));
    out.push(with(
        &paper,
        "paper, Z test, constant theta2 lever and band",
        &|p| {
            p.elevation_switch = false;
            p.theta2_lever = Theta2Lever::Constant;
            p.theta2_band = Theta2Band::Constant;
        },
    ));
    out.push(with(
        &paper,
        "paper, theta1 per segment (the paper's rule)",
        &|p| p.theta1_choice = Theta1Choice::PerSegment,
    ));
    out.push(with(
        &paper,
        "paper, Z test, constant theta2 band (0.04 mm)",
        &|p| {
            p.elevation_switch = false;
            p.theta2_band = Theta2Band::Constant;
        },
    ));
    out.push(with(
        &paper,
        "paper, Z test + azimuth/elevation rules (float study: needs a multiplier)",
        &|p| {
            p.elevation_switch = false;
            p.azimuth_elevation = true;
        },
    ));
    out.push(with(
        &paper,
        "paper, Z test + elevation rule for theta2 only (float study: needs a multiplier)",
        &|p| {
            p.elevation_switch = false;
            p.elevation = true;
        },
    ));
    out.push(with(&precision, "precision (chosen)", &|_| {}));
    out.push(with(&precision, "precision, no dead band", &|p| {
        p.dead_band.position_mm = 0.0
    }));
    out.push(with(
        &precision,
        "precision, unit DDA (no fraction bits)",
        &|p| p.dda_fraction_bits = 0,
    ));
    out.push(with(
        &precision,
        "precision, constant theta2 lever and band",
        &|p| {
            p.theta2_lever = Theta2Lever::Constant;
            p.theta2_band = Theta2Band::Constant;
        },
    ));
    out.push(with(
        &precision,
        "precision, ZAM theta2 lever, constant band",
        &|p| p.theta2_band = Theta2Band::Constant,
    ));
    out.push(with(
        &precision,
        "precision, whole-clock DDA (1 phase)",
        &|p| p.dda_phases = 1,
    ));
    out.push(with(
        &precision,
        "precision + azimuth/elevation rules (float study: needs a multiplier)",
        &|p| p.azimuth_elevation = true,
    ));
    out.push(with(
        &precision,
        "precision + elevation rule for theta2 only (float study: needs a multiplier)",
        &|p| p.elevation = true,
    ));
    out.push(with(
        &precision,
        "precision + switched elevation test for theta2 (over the 50-cycle budget)",
        &|p| p.elevation_switch = true,
    ));
    out.push(with(
        &precision,
        "precision + switched elevation test + half the joint step (2^18 counts per turn: PROMs and index adders twice as deep; over the 50-cycle budget)",
        &|p| {
            p.elevation_switch = true;
            p.counts_per_turn = 1 << 18;
        },
    ));
    out
}

/// Builds the combination's microprogram in `scratch` from the sources under `root/microcode`
/// and returns it.
pub fn build(root: &Path, scratch: &Path, model: &Interpolator) -> Result<Microprogram, String> {
    let src = root.join("microcode");
    let dst = scratch.join("microcode");
    std::fs::create_dir_all(dst.join("generated")).map_err(|e| e.to_string())?;
    for f in ["interp.uasm", "regs.uasm", "loop1.uasm", "loop4.uasm"] {
        std::fs::copy(src.join(f), dst.join(f)).map_err(|e| format!("{f}: {e}"))?;
    }
    let mut profile = model.profile.clone();
    profile.name = "design".into();
    let mut m = model.clone();
    m.profile = profile.clone();
    for (relative, text) in crate::codegen::generate(&m).map_err(|e| e.to_string())? {
        std::fs::write(scratch.join(relative), text).map_err(|e| e.to_string())?;
    }
    let line_loop = if profile.dda_phases == 4 {
        "loop4"
    } else {
        "loop1"
    };
    let top = format!(
        "; a design-space combination\n.include \"generated/checks_design.uasm\"\n\
         .include \"interp.uasm\"\n.include \"{line_loop}.uasm\"\n.equ line_loop, {line_loop}\n\
         .include \"generated/track_design.uasm\"\n"
    );
    std::fs::write(dst.join("design.uasm"), top).map_err(|e| e.to_string())?;
    Microprogram::assemble(scratch, "design").map_err(|e| e.to_string())
}

/// Runs the jobs in the fixed-point model: (per-job worst path errors, worst orientation error,
/// jobs refused or failed, jobs lost).
fn accuracy(model: &Interpolator, jobs: &[Job], form: Form) -> (Vec<f64>, f64, usize, usize) {
    let geometry = Geometry::PAPER;
    let rate = model.profile.max_joint_rate_rad_s();
    let results: Vec<Option<(f64, f64, bool)>> = std::thread::scope(|s| {
        let chunks: Vec<&[Job]> = jobs.chunks(jobs.len().div_ceil(2).max(1)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|job| {
                            job.check_job(&geometry, &robot::kinematics::Limits::PAPER, rate)
                                .ok()?;
                            let run = model.run(job, form).ok()?;
                            let m = measure(&run, job, &geometry, &LostCriteria::default());
                            Some((
                                m.report.path_error_max_mm,
                                m.report.orientation_error_max_deg,
                                m.report.lost.is_some(),
                            ))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker"))
            .collect()
    });
    let mut worst = Vec::new();
    let mut orient: f64 = 0.0;
    let mut refused = 0;
    let mut lost = 0;
    for r in results {
        match r {
            Some((e, o, l)) => {
                worst.push(e);
                orient = orient.max(o);
                lost += usize::from(l);
            }
            None => refused += 1,
        }
    }
    (worst, orient, refused, lost)
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// The jobs with every segment's feed set to `feed_mm_s`.
pub fn at_feed(jobs: &[Job], feed_mm_s: f64) -> Vec<Job> {
    jobs.iter()
        .map(|j| {
            let mut j = j.clone();
            for s in &mut j.segments {
                s.feed_mm_s = feed_mm_s;
            }
            j
        })
        .collect()
}

/// The random set the report (and the tests) use: `count` jobs of `seed` at `feed_mm_s`, checked
/// at the slower of the two built-in profiles' joint rates.
pub fn random_set(count: usize, seed: u64, feed_mm_s: f64) -> Vec<Job> {
    let rate = Profile::paper()
        .max_joint_rate_rad_s()
        .min(Profile::precision().max_joint_rate_rad_s());
    let mut spec = RandomSpec::new(count, seed, rate);
    spec.feed_mm_s = feed_mm_s;
    random_jobs(&spec, &Geometry::PAPER)
}

/// Evaluates every combination at each of `feeds` (mm/s; the random set is drawn at 500 mm/s
/// and scaled). `scratch` is a directory for the generated microprograms.
pub fn evaluate(
    root: &Path,
    scratch: &Path,
    count: usize,
    seed: u64,
    feeds: &[f64],
) -> Result<Vec<Row>, String> {
    let suite = default_suite();
    let base = random_set(count, seed, 500.0);
    let mut rows = Vec::new();
    for (name, profile) in combinations() {
        let model = Interpolator::new(Geometry::PAPER, &profile).map_err(|e| e.to_string())?;
        // A model study has no microprogram: the multiplier's studies (float only) and the
        // switched elevation test with a constant theta2 band (fixed point).
        let (form, line, all) = if profile.float_only() {
            (Form::Float, None, None)
        } else if profile.model_only() {
            (Form::Fixed, None, None)
        } else {
            let program = build(root, scratch, &model)?;
            (
                Form::Fixed,
                Some(static_line_iteration_bound(&program)?.worst_cycles),
                Some(static_iteration_bound(&program)?.worst_cycles),
            )
        };
        let (suite_err, suite_orient, _, suite_lost) = accuracy(&model, &suite, form);
        for &feed in feeds {
            let jobs = at_feed(&base, feed);
            let (err, orient, refused, lost) = accuracy(&model, &jobs, form);
            let max_rate = all.map_or(f64::NAN, |a| f64::from(profile.clock_hz) / a as f64);
            rows.push(Row {
                name: name.clone(),
                options: options_text(&profile),
                feed_mm_s: feed,
                random_jobs: err.len(),
                random_refused: refused,
                random_worst_mm: err.iter().copied().fold(0.0, f64::max),
                random_median_mm: median(&err),
                suite_worst_mm: suite_err.iter().copied().fold(0.0, f64::max),
                suite_median_mm: median(&suite_err),
                orientation_worst_deg: orient.max(suite_orient),
                lost: lost + suite_lost,
                form: if form == Form::Fixed {
                    "fixed"
                } else {
                    "float"
                }
                .to_string(),
                static_line_cycles: line,
                static_all_cycles: all,
                max_rate_hz: max_rate,
                iterations_per_unit_50: max_rate * profile.unit_mm / 500.0,
                iterations_per_unit_100: max_rate * profile.unit_mm / 1000.0,
                period_cycles: profile.cycles_per_iteration(),
            });
        }
    }
    Ok(rows)
}

fn options_text(p: &Profile) -> String {
    format!(
        "unit {} mm, dtheta {:.5} deg, DDA 1/{} unit, {} phase(s), band {} mm, theta1 {}, theta2 {}, {:?} lever, {:?} band",
        p.unit_mm,
        p.dtheta_rad().to_degrees(),
        1u32 << p.dda_fraction_bits,
        p.dda_phases,
        p.dead_band.position_mm,
        p.theta1_choice.name(),
        if p.elevation_switch {
            "switched elevation test"
        } else {
            "Z test"
        },
        p.theta2_lever,
        p.theta2_band
    )
}

/// The report as a Markdown table.
pub fn table(rows: &[Row]) -> String {
    let mut out = String::new();
    writeln!(
        out,
        "| combination | model | feed mm/s | random jobs (refused) | random worst / median mm | suite worst / median mm | orient deg | lost | static cycles lines / all (period) | max rate at 5 MHz | it/unit at 50 / 100 cm/s |"
    )
    .unwrap();
    writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|").unwrap();
    for r in rows {
        let cycles = match (r.static_line_cycles, r.static_all_cycles) {
            (Some(l), Some(a)) => format!("{l} / {a} ({})", r.period_cycles),
            _ => "no microprogram".to_string(),
        };
        let rate = if r.max_rate_hz.is_finite() {
            format!(
                "{:.0} Hz | {:.1} / {:.1}",
                r.max_rate_hz, r.iterations_per_unit_50, r.iterations_per_unit_100
            )
        } else {
            "- | -".to_string()
        };
        let random = if r.random_jobs == 0 {
            "- / -".to_string()
        } else {
            format!("{:.4} / {:.4}", r.random_worst_mm, r.random_median_mm)
        };
        writeln!(
            out,
            "| {} | {} | {:.0} | {} ({}) | {random} | {:.4} / {:.4} | {:.4} | {} | {} | {rate} |",
            r.name,
            r.form,
            r.feed_mm_s,
            r.random_jobs,
            r.random_refused,
            r.suite_worst_mm,
            r.suite_median_mm,
            r.orientation_worst_deg,
            r.lost,
            cycles,
        )
        .unwrap();
    }
    let mut named = std::collections::BTreeSet::new();
    for r in rows.iter().filter(|r| r.name.contains("chosen")) {
        if named.insert(r.name.clone()) {
            writeln!(out).unwrap();
            writeln!(out, "{}: {}", r.name, r.options).unwrap();
        }
    }
    writeln!(out).unwrap();
    out.push_str(&goals(rows));
    out
}

/// A profile's goal (issue 7): the worst path error on every path of the random set and the
/// suite at each of the feeds, mm, and the cycles of an iteration, every path.
struct Goal {
    profile: &'static str,
    worst_mm: f64,
    feeds: &'static [f64],
    cycles: u64,
}

const GOALS: [Goal; 2] = [
    Goal {
        profile: "paper",
        worst_mm: 0.15,
        feeds: &[500.0, 1000.0],
        cycles: 100,
    },
    Goal {
        profile: "precision",
        worst_mm: 0.07,
        feeds: &[500.0],
        cycles: 50,
    },
];

/// The goals, met or missed by how much, for each chosen combination, with the rows that do
/// better (what they would take).
pub fn goals(rows: &[Row]) -> String {
    let mut out = String::from("Goals:\n");
    for goal in &GOALS {
        let chosen = format!("{} (chosen)", goal.profile);
        for &feed in goal.feeds {
            let Some(r) = rows
                .iter()
                .find(|r| r.name == chosen && r.feed_mm_s == feed)
            else {
                continue;
            };
            let worst = r.random_worst_mm.max(r.suite_worst_mm);
            let verdict = if worst <= goal.worst_mm {
                "met".to_string()
            } else {
                format!("missed by {:.4} mm", worst - goal.worst_mm)
            };
            let refused = if r.random_refused > 0 {
                format!(
                    " ({} of {} random jobs refused at this feed)",
                    r.random_refused,
                    r.random_jobs + r.random_refused
                )
            } else {
                String::new()
            };
            writeln!(
                out,
                "- {chosen} at {feed:.0} mm/s: worst {worst:.4} mm on the random set and the suite{refused}, goal {:.2} mm: {verdict}.",
                goal.worst_mm
            )
            .unwrap();
            if worst > goal.worst_mm {
                for better in rows.iter().filter(|b| {
                    b.name.starts_with(goal.profile)
                        && b.name != chosen
                        && b.feed_mm_s == feed
                        && b.random_jobs > 0
                        && b.random_worst_mm.max(b.suite_worst_mm) < worst
                }) {
                    let cycles = better
                        .static_all_cycles
                        .map_or("no microprogram".to_string(), |c| format!("{c} cycles"));
                    writeln!(
                        out,
                        "  - {}: {:.4} mm ({cycles})",
                        better.name,
                        better.random_worst_mm.max(better.suite_worst_mm)
                    )
                    .unwrap();
                }
            }
        }
        if let Some(r) = rows.iter().find(|r| r.name == chosen) {
            if let Some(c) = r.static_all_cycles {
                let verdict = if c <= goal.cycles { "met" } else { "missed" };
                writeln!(
                    out,
                    "- {chosen}: {c} static cycles per iteration on every path, goal {}: {verdict}.",
                    goal.cycles
                )
                .unwrap();
            }
        }
    }
    out
}

/// Accuracy against microcycles as an SVG chart: one point per combination and feed that ran
/// random jobs (the worst path error on the random set against the static cycles of an
/// iteration, every path).
pub fn chart(rows: &[Row]) -> Result<String, String> {
    let points: Vec<(String, f64, f64)> = rows
        .iter()
        .filter(|r| r.random_jobs > 0)
        .filter_map(|r| {
            Some((
                format!("{} @{:.0}", r.name, r.feed_mm_s),
                r.static_all_cycles? as f64,
                r.random_worst_mm,
            ))
        })
        .collect();
    robot::measure::scatter_svg(
        "design space: worst path error on the random set vs static cycles per iteration",
        "static worst-case cycles of an iteration",
        "worst path error, mm",
        &points,
    )
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(name: &str, feed: f64, random: f64, suite: f64, cycles: Option<u64>) -> Row {
        Row {
            name: name.into(),
            options: String::new(),
            feed_mm_s: feed,
            random_jobs: 20,
            random_refused: 0,
            random_worst_mm: random,
            random_median_mm: random / 2.0,
            suite_worst_mm: suite,
            suite_median_mm: suite / 2.0,
            orientation_worst_deg: 0.01,
            lost: 0,
            form: "fixed".into(),
            static_line_cycles: cycles,
            static_all_cycles: cycles,
            max_rate_hz: f64::NAN,
            iterations_per_unit_50: 0.0,
            iterations_per_unit_100: 0.0,
            period_cycles: 100,
        }
    }

    #[test]
    fn goals_say_met_or_by_how_much_and_what_does_better() {
        let rows = [
            row("paper (chosen)", 500.0, 0.20, 0.10, Some(83)),
            row("paper (chosen)", 1000.0, 0.12, 0.10, Some(83)),
            row("paper, other", 500.0, 0.14, 0.09, None),
            row("paper, worse", 500.0, 0.30, 0.09, Some(80)),
            row("precision (chosen)", 500.0, 0.06, 0.05, Some(51)),
        ];
        let text = goals(&rows);
        assert!(
            text.contains("paper (chosen) at 500 mm/s: worst 0.2000 mm"),
            "{text}"
        );
        assert!(text.contains("missed by 0.0500 mm"), "{text}");
        assert!(
            text.contains("  - paper, other: 0.1400 mm (no microprogram)"),
            "{text}"
        );
        assert!(!text.contains("paper, worse"), "{text}");
        assert!(
            text.contains("paper (chosen) at 1000 mm/s: worst 0.1200 mm"),
            "{text}"
        );
        assert!(text.contains("goal 0.15 mm: met."), "{text}");
        assert!(text.contains("83 static cycles per iteration on every path, goal 100: met."));
        assert!(
            text.contains("precision (chosen) at 500 mm/s: worst 0.0600 mm"),
            "{text}"
        );
        assert!(text.contains("51 static cycles per iteration on every path, goal 50: missed."));
    }
}
