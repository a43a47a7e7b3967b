//! The tracking decisions: the step former, the product-to-sum rewriting (fixed E against float E),
//! and the direction of every joint's step for small displacements of the arm or the reference.

use nalgebra::{Matrix3, Vector3};
use robot::kinematics::{Geometry, Joints};
use robot::profile::{Profile, Theta2Lever};
use robot::tables::Tables;
use robot::track::program::IterationProgram;
use robot::track::{
    AngleCounters, FixedTracker, FloatTracker, MachineLoad, Record, ReferenceInput, Tracker,
    comparators, fixed_error_sign, float_error_sign,
};

/// Poses inside the working range: theta1 in several octants (X and Y matching), elbow up and
/// down.
const POSES_DEG: [[f64; 6]; 6] = [
    [20.0, 30.0, -70.0, 10.0, 80.0, 70.0],
    [60.0, 45.0, -100.0, 20.0, 100.0, 120.0],
    [-120.0, 10.0, -40.0, -10.0, 60.0, 45.0],
    [170.0, 40.0, 60.0, -40.0, 120.0, 100.0],
    [-60.0, 20.0, 60.0, -30.0, 30.0, 150.0],
    [-160.0, -20.0, 50.0, 20.0, 140.0, 20.0],
];

fn rad(q: &[f64; 6]) -> Joints {
    q.map(f64::to_radians)
}

/// One machine set up for one profile.
struct Bench {
    geometry: Geometry,
    profile: Profile,
    tables: Tables,
    program: IterationProgram,
}

impl Bench {
    fn new(profile: Profile) -> Bench {
        let geometry = Geometry::PAPER;
        let tables = Tables::build(&geometry, &profile).unwrap();
        let program = IterationProgram::with_switch(
            &tables,
            profile.theta2_lever,
            profile.theta2_band,
            profile.elevation_switch,
        );
        Bench {
            geometry,
            profile,
            tables,
            program,
        }
    }

    /// The reference in DDA units nearest to `p` (mm).
    fn units(&self, p: &Vector3<f64>) -> [i32; 3] {
        let u = self.profile.dda_unit_mm();
        [p.x, p.y, p.z].map(|v| (v / u).round() as i32)
    }

    /// One iteration of both forms with the arm at `q`, the reference at `reference` (DDA units)
    /// and the orientation target `rotation`.
    fn iterate(&self, q: &Joints, reference: [i32; 3], rotation: &Matrix3<f64>) -> [Record; 2] {
        let load = MachineLoad::new(
            &self.geometry,
            &self.profile,
            &self.tables,
            q,
            reference,
            rotation,
        );
        let input = ReferenceInput {
            segment: 0,
            position: reference,
            clock: false,
            steps: [0; 3],
            theta1_axis: None,
        };
        let mut fixed = FixedTracker::new(&self.tables, &self.program, &load);
        let counters = AngleCounters::new(
            q,
            self.profile.counts_per_turn,
            &robot::kinematics::Limits::PAPER,
        );
        let mut float = FloatTracker::new(
            self.geometry,
            &self.profile,
            counters,
            rotation.column(2).into_owned(),
            rotation.column(1).into_owned(),
        );
        [fixed.iterate(&input), float.iterate(&input)]
    }
}

/// Paper, precision, and precision with a quarter-unit DDA (R12 read twice) and the ZAM lever.
fn benches() -> Vec<Bench> {
    let mut quarter = Profile::precision();
    quarter.name = "precision-quarter".into();
    quarter.dda_fraction_bits = 2;
    quarter.theta2_lever = Theta2Lever::Zam;
    vec![
        Bench::new(Profile::paper()),
        Bench::new(Profile::precision()),
        Bench::new(quarter),
    ]
}

#[test]
fn the_test_poses_are_in_the_working_range() {
    for pose in POSES_DEG {
        Geometry::PAPER.check_pose(&rad(&pose)).unwrap();
    }
}

#[test]
fn step_former_signs_and_dead_band() {
    assert_eq!(fixed_error_sign(1, 0), 1);
    assert_eq!(fixed_error_sign(-1, 0), -1);
    assert_eq!(fixed_error_sign(0, 0), 0);
    assert_eq!(fixed_error_sign(10, 10), 0);
    assert_eq!(fixed_error_sign(11, 10), 1);
    assert_eq!(fixed_error_sign(-10, 10), 0);
    assert_eq!(fixed_error_sign(-11, 10), -1);
    // E - D and E + D wrap like the datapath: E must stay D inside 31 bits (HCR and the position
    // errors are many orders smaller), or the band test reads the wrapped sign.
    // On a wrapped E both tests can pass: the ELO word comes second and its -1 stands.
    assert_eq!(fixed_error_sign(i32::MAX - 5, 10), -1);
    assert_eq!(fixed_error_sign(i32::MIN + 5, 10), -1);
    assert_eq!(fixed_error_sign(i32::MIN + 5, 0), -1);
    assert_eq!(float_error_sign(0.4, 0.5), 0);
    assert_eq!(float_error_sign(-0.6, 0.5), -1);
    assert_eq!(float_error_sign(1e-9, 0.0), 1);
}

#[test]
fn octant_comparators_are_exact_on_counts() {
    let n = 60_000;
    // 45° = 7500 counts: |sin| = |cos|, not strictly greater.
    assert_eq!(comparators(7_500, n), (false, false, false));
    assert_eq!(comparators(7_501, n), (true, false, false));
    assert_eq!(comparators(22_499, n), (true, false, true));
    assert_eq!(comparators(22_500, n), (false, false, true));
    assert_eq!(comparators(30_001, n), (false, true, true));
    assert_eq!(comparators(45_000, n), (true, true, false));
    assert_eq!(comparators(52_499, n), (true, true, false));
    assert_eq!(comparators(59_999, n), (false, true, false));
}

/// A rotation whose o and a are built from angles that are whole counts, so the K registers hold
/// them exactly; n = o x a (o and a need not be perpendicular for the identities).
fn counted_rotation(profile: &Profile, alpha: i64, psi: i64, beta: i64, chi: i64) -> Matrix3<f64> {
    let d = profile.dtheta_rad();
    let unit = |az: i64, el: i64| {
        let (az, el) = (az as f64 * d, el as f64 * d);
        Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    };
    let a = unit(alpha, psi);
    let o = unit(beta, chi);
    Matrix3::from_columns(&[o.cross(&a), o, a])
}

#[test]
fn product_to_sum_words_match_the_closed_forms() {
    for bench in benches() {
        let n = bench.profile.counts_per_turn as i64;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = |m: i64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % m as u64) as i64
        };
        for pose in POSES_DEG {
            let q = rad(&pose);
            // A reference a little away from the arm, and an unrelated target orientation.
            let p = bench.geometry.tool_point(&q) + Vector3::new(0.3, -0.2, 0.25);
            let reference = bench.units(&p);
            let rotation = counted_rotation(
                &bench.profile,
                next(n) - n / 2,
                next(n / 4) - n / 8,
                next(n) - n / 2,
                next(n / 4) - n / 8,
            );
            let [fixed, float] = bench.iterate(&q, reference, &rotation);
            let (e_fixed, e_float) = (fixed.e.values(), float.e.values());
            for j in 0..6 {
                // At most about half an LSB per table term (seven terms for theta6), and the
                // rounded constant of GR^2.
                let tolerance = 4.0;
                assert!(
                    (e_fixed[j] - e_float[j]).abs() <= tolerance,
                    "{} pose {pose:?} theta{}: fixed {} float {}",
                    bench.profile.name,
                    j + 1,
                    e_fixed[j],
                    e_float[j]
                );
            }
            assert_eq!(
                fixed.levers, float.levers,
                "{} pose {pose:?}",
                bench.profile.name
            );
            assert_eq!(fixed.theta1_axis, float.theta1_axis);
        }
    }
}

#[test]
fn a_displaced_joint_steps_back() {
    for bench in benches() {
        let offset = (0.1f64.to_radians() / bench.profile.dtheta_rad()).round();
        for pose in POSES_DEG {
            let q = rad(&pose);
            let target = bench.geometry.forward(&q);
            let reference = bench.units(&target.position);
            for j in 0..6 {
                for sign in [1.0, -1.0] {
                    let mut displaced = q;
                    displaced[j] += sign * offset * bench.profile.dtheta_rad();
                    for record in bench.iterate(&displaced, reference, &target.rotation) {
                        assert_eq!(
                            record.steps[j] as f64,
                            -sign,
                            "{} {:?} pose {pose:?}: theta{} displaced by {sign} * {offset} counts: steps {:?}, E {:?}",
                            bench.profile.name,
                            record.e,
                            j + 1,
                            record.steps,
                            record.e.values()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn a_displaced_reference_pulls_the_right_joint_the_right_way() {
    for bench in benches() {
        let g = bench.geometry;
        for pose in POSES_DEG {
            let q = rad(&pose);
            let target = bench.geometry.forward(&q);
            let p = target.position;
            let (s1, c1) = q[0].sin_cos();
            // Directions: up (theta2; with the switched elevation test, the way a theta2 step
            // moves the point, (-Z c1, -Z s1, r) / |(Z, r)|), out from the shoulder (theta3),
            // around the base (theta1).
            let up = if bench.profile.elevation_switch {
                let r = g.radial(&q);
                Vector3::new(-p.z * c1, -p.z * s1, r) / r.hypot(p.z)
            } else {
                Vector3::z()
            };
            let out = p.normalize();
            let around = Vector3::new(-s1, c1, 0.0);
            let jac = g.jacobian_position(&q);
            // The change of the reach R per radian of theta3: -a1 ARM / R.
            let reach_rate = -g.a1 * g.arm_lever(&q) / p.norm();
            for delta in [0.5, -0.5] {
                for (joint, direction, rate) in [
                    (1usize, up, jac.column(1).dot(&up)),
                    (2, out, reach_rate),
                    (0, around, jac.column(0).dot(&around)),
                ] {
                    let reference = bench.units(&(p + direction * delta));
                    for record in bench.iterate(&q, reference, &target.rotation) {
                        let moved = record.steps[joint] as f64 * rate * delta.signum();
                        assert!(
                            moved > 0.0,
                            "{} pose {pose:?}: reference moved {delta} mm along {direction:?}: theta{} stepped {} (rate {rate:.1} mm/rad), E {:?}",
                            bench.profile.name,
                            joint + 1,
                            record.steps[joint],
                            record.e.values()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn at_rest_on_the_reference_with_a_dead_band_every_joint_holds() {
    // With the arm on a reference point and bands wider than the rounding of the start pose, no
    // joint moves.
    let mut profile = Profile::paper();
    profile.theta2_band = robot::profile::Theta2Band::Constant;
    profile.dead_band.position_mm = 0.1;
    profile.dead_band.reach_mm2 = 200.0;
    profile.dead_band.orientation = 1e-3;
    let bench = Bench::new(profile);
    for pose in POSES_DEG {
        let q = rad(&pose);
        let target = bench.geometry.forward(&q);
        let reference = bench.units(&target.position);
        for record in bench.iterate(&q, reference, &target.rotation) {
            assert_eq!(
                record.steps,
                [0; 6],
                "pose {pose:?}: E {:?}",
                record.e.values()
            );
        }
    }
}

#[test]
fn a_joint_leaving_its_range_holds_all_motion() {
    // theta5 20 counts below its target, with its upper limit comparator set at its count: the
    // first step takes it out of range, the next iteration faults and motion stays held.
    let bench = Bench::new(Profile::paper());
    let mut q = rad(&POSES_DEG[0]);
    let target = bench.geometry.forward(&q);
    let reference = bench.units(&target.position);
    q[4] -= 20.0 * bench.profile.dtheta_rad();
    let mut load = MachineLoad::new(
        &bench.geometry,
        &bench.profile,
        &bench.tables,
        &q,
        reference,
        &target.rotation,
    );
    load.counters.limit_hi[4] = load.counters.signed_counts()[4];
    let mut tracker = FixedTracker::new(&bench.tables, &bench.program, &load);
    let input = ReferenceInput {
        segment: 0,
        position: reference,
        clock: false,
        steps: [0; 3],
        theta1_axis: None,
    };
    let first = tracker.iterate(&input);
    assert!(!first.fault);
    assert_eq!(first.steps[4], 1, "{first:?}");
    for _ in 0..3 {
        let r = tracker.iterate(&input);
        assert!(r.fault, "theta5 above its limit must fault: {r:?}");
        assert_eq!(r.steps, [0; 6]);
    }
    assert_eq!(tracker.counts(), first.counts_after());
}

#[test]
fn the_iteration_fits_the_cycle_budget() {
    for profile in [Profile::paper(), Profile::precision()] {
        let bench = Bench::new(profile);
        let c = bench.program.cycles(&bench.profile);
        assert!(c.worst <= c.available, "{}: {c:?}", bench.profile.name);
        assert!(
            c.worst <= 50 || bench.profile.name == "paper",
            "{}: {c:?}",
            bench.profile.name
        );
    }
    // The paper's program with the ZAM lever: 29 table terms (position 17, orientation 12),
    // and 9 more for the switched elevation test (Z dtheta / 2 and the other lateral sum), whose
    // tail takes 6 cycles where the Z test's band took 2.
    let bench = Bench::new(Profile::paper());
    let c = bench.program.cycles(&bench.profile);
    assert_eq!((c.lookups, c.switch_tail), (38, 6));
    let mut z = Profile::paper();
    z.elevation_switch = false;
    let z = Bench::new(z);
    let cz = z.program.cycles(&z.profile);
    assert_eq!(
        (cz.lookups, cz.switch_tail, cz.dead_band),
        (29, 0, c.dead_band + 2)
    );
    // The host's band words are the program's.
    for match_x in [true, false] {
        for d in bench.program.decisions(match_x) {
            assert_eq!(
                robot::track::BAND_WORDS[d.joint],
                d.band,
                "theta{}",
                d.joint + 1
            );
        }
    }
}

#[test]
fn the_algorithm_document_shows_the_current_programs() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/algorithm.md");
    let doc = std::fs::read_to_string(path).expect("docs/algorithm.md");
    for profile in [Profile::paper(), Profile::precision()] {
        let bench = Bench::new(profile);
        let expected = robot::track::program::document_section(&bench.profile, &bench.program);
        let found = robot::track::program::generated_section(&doc, &bench.profile.name)
            .unwrap_or_else(|| {
                panic!(
                    "docs/algorithm.md has no generated section for {}",
                    bench.profile.name
                )
            });
        assert_eq!(
            found.trim(),
            expected.trim(),
            "docs/algorithm.md is stale for {}: run `cargo run -p robot --bin robot -- program --update-doc docs/algorithm.md`",
            bench.profile.name
        );
    }
}

#[test]
fn the_azimuth_elevation_and_elevation_studies_run_in_float_only() {
    let job = robot::job::default_suite()
        .into_iter()
        .find(|j| j.name == "diagonal-space-100")
        .unwrap();
    let plain = Profile::paper();
    let base = robot::track::Interpolator::new(Geometry::PAPER, &plain)
        .unwrap()
        .run(&job, robot::track::Form::Float)
        .unwrap();
    for study in 0..2 {
        let mut profile = Profile::paper();
        if study == 0 {
            profile.azimuth_elevation = true;
        } else {
            profile.elevation = true;
        }
        let interp = robot::track::Interpolator::new(Geometry::PAPER, &profile).unwrap();
        assert!(matches!(
            interp.run(&job, robot::track::Form::Fixed),
            Err(robot::track::TrackError::FloatOnly(_))
        ));
        let run = interp.run(&job, robot::track::Form::Float).unwrap();
        let m = robot::measure::measure(&run, &job, &Geometry::PAPER, &Default::default());
        assert!(
            m.report.path_error_max_mm < 0.2,
            "{}",
            m.report.path_error_max_mm
        );
        // The study's rules decide differently from the X/Y and Z tests.
        let steps = |r: &robot::track::Run| r.records.iter().map(|x| x.steps).collect::<Vec<_>>();
        assert!(steps(&run) != steps(&base), "study {study} changed nothing");
    }
}

#[test]
fn the_switched_elevation_test_follows_the_arm_near_vertical_without_a_product() {
    // rnd-s1985-high-5 (the arm nearly vertical, the tool point high above the shoulder) is the
    // random set's worst job for the Z test: a theta2 step moves the point mostly radially,
    // which the Z test barely sees. The switched test takes the radial error there.
    let rate = Profile::paper()
        .max_joint_rate_rad_s()
        .min(Profile::precision().max_joint_rate_rad_s());
    let jobs = robot::random::random_jobs(
        &robot::random::RandomSpec::new(40, 1985, rate),
        &Geometry::PAPER,
    );
    let job = jobs
        .iter()
        .find(|j| j.name == "rnd-s1985-high-5")
        .expect("the fixed-seed set has the job");
    let worst = |profile: &Profile, form| {
        let run = robot::track::Interpolator::new(Geometry::PAPER, profile)
            .unwrap()
            .run(job, form)
            .unwrap();
        robot::measure::measure(&run, job, &Geometry::PAPER, &Default::default())
            .report
            .path_error_max_mm
    };
    // The paper profile takes the switched test (no product: in both models and the
    // microprogram); with a constant theta2 band it is a study of the models only.
    let switched = Profile::paper();
    assert!(switched.elevation_switch && !switched.model_only());
    let mut z = switched.clone();
    z.elevation_switch = false;
    let mut constant = switched.clone();
    constant.theta2_band = robot::profile::Theta2Band::Constant;
    assert!(!constant.float_only() && constant.model_only());
    use robot::track::Form::{Fixed, Float};
    for form in [Float, Fixed] {
        let (z_test, switch) = (worst(&z, form), worst(&switched, form));
        assert!(z_test > 0.18, "the Z test, {form:?}: {z_test} mm");
        assert!(switch < 0.15, "the switched test, {form:?}: {switch} mm");
    }
}

#[test]
fn the_fixed_point_switched_elevation_weights_are_the_float_ones() {
    use robot::track::{elevation_weights, switch_weights};
    let b = |w: (bool, bool)| (f64::from(u8::from(w.0)), f64::from(u8::from(w.1)));
    for z in [
        -900, -801, -800, -401, -400, -201, -200, 0, 199, 200, 201, 800, 801, 5000,
    ] {
        // r >= 0: the working range keeps r >= 200 mm (the microprogram's compares take r's
        // sign as positive).
        for r in [0, 1, 400, 401] {
            let (zf, rf) = (f64::from(z), f64::from(r));
            assert_eq!(
                b(switch_weights(z, r)),
                elevation_weights(zf, rf),
                "z {z}, r {r}"
            );
        }
    }
    // The machine's words wrap: 2 Zs is the Zs word shifted up.
    assert_eq!(switch_weights(i32::MIN, i32::MAX), (false, true));
}

#[test]
fn the_switched_elevation_weights_cut_at_half_and_twice_the_radius() {
    use robot::track::elevation_weights;
    assert_eq!(elevation_weights(100.0, 400.0), (0.0, 1.0));
    assert_eq!(elevation_weights(-200.0, 400.0), (0.0, 1.0));
    assert_eq!(elevation_weights(201.0, 400.0), (1.0, 1.0));
    assert_eq!(elevation_weights(-800.0, 400.0), (1.0, 1.0));
    assert_eq!(elevation_weights(801.0, 400.0), (1.0, 0.0));
    assert_eq!(elevation_weights(-801.0, 400.0), (1.0, 0.0));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 500,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x2901_2910),
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// The machine's two compares give the float model's weights wherever r >= 0 and nothing
    /// wraps.
    #[test]
    fn the_switched_weights_are_the_float_ones_for_any_z_and_r(
        z in -(1i32 << 29)..(1i32 << 29),
        r in 0i32..(1i32 << 29),
    ) {
        use robot::track::{elevation_weights, switch_weights};
        let (wz, wr) = switch_weights(z, r);
        proptest::prop_assert_eq!(
            (f64::from(u8::from(wz)), f64::from(u8::from(wr))),
            elevation_weights(f64::from(z), f64::from(r))
        );
    }

    /// The radial error the switched test reads is the lateral E halved (arithmetic shift)
    /// wherever the sum does not wrap: any counters, start registers in range.
    #[test]
    fn the_halved_lateral_error_is_half_the_lateral_error(
        c in proptest::array::uniform6(0u32..131_072),
        x in -(1i32 << 26)..(1i32 << 26),
        y in -(1i32 << 26)..(1i32 << 26),
    ) {
        use robot::track::program::Register;
        static BENCH: std::sync::OnceLock<Bench> = std::sync::OnceLock::new();
        let bench = BENCH.get_or_init(|| Bench::new(Profile::precision()));
        let registers = |r: Register| match r {
            Register::X2f => x,
            Register::Y2f => y,
            _ => 0,
        };
        let k = [0u32; 8];
        for d in [&bench.program.theta1_x, &bench.program.theta1_y] {
            proptest::prop_assert_eq!(
                d.evaluate_halved(&bench.tables, &c, &k, &registers),
                d.evaluate(&bench.tables, &c, &k, &registers) >> 1
            );
        }
    }
}
