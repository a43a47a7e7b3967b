//! The table PROM images: values, symmetries, the quarter-turn cosine, the index adder, scales.

use robot::kinematics::Geometry;
use robot::profile::Profile;
use robot::tables::{TableError, TableId, Tables, sine_word};
use robot::track::program::{AngleSource, Term};
use std::f64::consts::PI;

fn both() -> [(Profile, Tables); 2] {
    [Profile::paper(), Profile::precision()].map(|p| {
        let t = Tables::build(&Geometry::PAPER, &p).unwrap();
        (p, t)
    })
}

#[test]
fn every_word_is_the_rounded_sine_within_half_an_lsb() {
    for (profile, tables) in both() {
        let n = profile.counts_per_turn;
        for table in tables.iter() {
            assert_eq!(table.words.len(), n as usize, "{}", table.name);
            let mut worst = 0.0f64;
            for (i, &w) in table.words.iter().enumerate() {
                let exact = table.scale * (2.0 * PI * i as f64 / n as f64).sin();
                worst = worst.max((w as f64 - exact).abs());
            }
            // Half an LSB, plus the last bits of f64 sin at amplitudes up to 2^31.
            let tolerance = 0.5 + table.scale * 1e-15;
            assert!(
                worst <= tolerance,
                "{} {}: off by {worst}",
                profile.name,
                table.name
            );
        }
    }
}

#[test]
fn quarter_turn_reads_the_cosine_and_the_images_are_symmetric() {
    for (profile, tables) in both() {
        let n = profile.counts_per_turn;
        for table in tables.iter() {
            let t = |i: u32| tables.lookup(table.id, i % n);
            for i in (0..n).step_by(7) {
                let cos = table.scale * (2.0 * PI * i as f64 / n as f64).cos();
                assert!((t(i + n / 4) as f64 - cos).abs() <= 0.5 + table.scale * 1e-15);
                assert_eq!(
                    t(n / 4 + i),
                    t(n / 4 + n - i),
                    "cosine even, {} {i}",
                    table.name
                );
                assert_eq!(t(n - i), -t(i), "sine odd, {} {i}", table.name);
                assert_eq!(t(n / 2 + n - i), t(i), "sin(pi - x), {} {i}", table.name);
            }
            assert_eq!(t(0), 0);
            assert_eq!(t(n / 4) as f64, table.scale.round());
        }
    }
}

#[test]
fn slots_names_and_scales() {
    let (profile, tables) = &both()[0];
    let slots: Vec<u8> = tables.iter().map(|t| t.slot).collect();
    assert_eq!(slots, (1..=12).collect::<Vec<u8>>());
    let fine = 1.0 / profile.fine_unit_mm();
    assert_eq!(tables.table(TableId::A1).scale, 500.0 * fine);
    assert_eq!(tables.table(TableId::A3).name, "A3");
    // Half a theta2 step's tool-point move, a1's part: 500 mm * dtheta / 2, fine units.
    assert_eq!(
        tables.table(TableId::H1).scale,
        500.0 * profile.dtheta_rad() / 2.0 * fine
    );
    assert_eq!(
        tables.table(TableId::U2).scale,
        2.0 * profile.orientation_scale()
    );
    // Paper: 2 a1 a2 = 4e5 mm^2 in (0.025 mm)^2 = 6.4e8 fits one word.
    assert_eq!(tables.r12_repeat, 1);
    assert_eq!(tables.table(TableId::R12).scale, 4e5 / profile.r2_lsb_mm2());
    // Precision with a quarter-unit DDA: in (0.0125 mm)^2 it is 2.56e9, so the table holds half
    // and is read twice.
    let mut quarter = Profile::precision();
    quarter.dda_fraction_bits = 2;
    let tables = Tables::build(&Geometry::PAPER, &quarter).unwrap();
    assert_eq!(tables.r12_repeat, 2);
    assert_eq!(tables.table(TableId::R12).scale, 2e5 / quarter.r2_lsb_mm2());
}

#[test]
fn a_scale_that_does_not_fit_a_word_is_refused() {
    let mut p = Profile::paper();
    p.dda_fraction_bits = 4;
    p.position_fraction_bits = 6;
    match Tables::build(&Geometry::PAPER, &p) {
        Err(TableError::TooLarge { table, .. }) => assert_eq!(table, TableId::R12),
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

#[test]
fn sine_word_rounds_half_away_from_zero() {
    // sin(30°) = 0.5 exactly: 3 * 0.5 = 1.5 rounds to 2, -1.5 to -2.
    assert_eq!(sine_word(3.0, 1, 12), 2);
    assert_eq!(sine_word(3.0, 11, 12), -2);
    assert_eq!(sine_word(3.0, 5, 12), 2);
}

#[test]
fn index_adder_wraps_modulo_n() {
    let n = 60_000;
    let mut c = [0u32; 6];
    c[0] = n - 1; // theta1 = -1 count
    c[1] = 2;
    c[2] = n - 5; // theta3 = -5
    c[3] = 7;
    let mut k = [0u32; 8];
    k[3] = n - 10;
    let term = |p, minus_q, q, kreg, cos| Term {
        table: TableId::U,
        p,
        minus_q,
        q,
        k: kreg,
        cos,
        subtract: false,
    };
    // (n - 1) + 2 = 1.
    assert_eq!(
        term(AngleSource::T1, false, AngleSource::T2, 0, false).index(&c, &k, n),
        1
    );
    // 2 - (n - 1) = 3.
    assert_eq!(
        term(AngleSource::T2, true, AngleSource::T1, 0, false).index(&c, &k, n),
        3
    );
    // theta23 = 2 + (n - 5) = n - 3; theta234 = n - 3 + 7 = 4.
    assert_eq!(
        term(AngleSource::T23, false, AngleSource::Zero, 0, false).index(&c, &k, n),
        n - 3
    );
    assert_eq!(
        term(AngleSource::T234, false, AngleSource::Zero, 0, false).index(&c, &k, n),
        4
    );
    assert_eq!(
        term(AngleSource::T34, false, AngleSource::Zero, 0, false).index(&c, &k, n),
        2
    );
    // 0 - 4 + (n - 10) + n/4 = n/4 - 14.
    assert_eq!(
        term(AngleSource::Zero, true, AngleSource::T234, 3, true).index(&c, &k, n),
        n / 4 - 14
    );
    // (n - 1) + (n - 1) + (n - 10) + n/4 wraps once more.
    assert_eq!(
        term(AngleSource::T1, false, AngleSource::T1, 3, true).index(&c, &k, n),
        n / 4 - 12
    );
}

#[test]
fn the_paper_images_are_stable() {
    // FNV-1a over every word of the tables: the PROM images must not change silently. The
    // half-step tables (H1..H3, slots 10..12) came later and have their own hash.
    let (_, tables) = &both()[0];
    let fnv = |ids: &[TableId]| {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for &id in ids {
            for w in &tables.table(id).words {
                for b in w.to_le_bytes() {
                    hash ^= b as u64;
                    hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
                }
            }
        }
        hash
    };
    let first = fnv(&TableId::ALL[..9]);
    assert_eq!(first, GOLDEN_PAPER_HASH, "{first:#x}");
    let half_step = fnv(&[TableId::H1, TableId::H2, TableId::H3]);
    assert_eq!(half_step, GOLDEN_PAPER_HALF_STEP_HASH, "{half_step:#x}");
}

const GOLDEN_PAPER_HASH: u64 = 0xc929_cfd3_4010_2498;
const GOLDEN_PAPER_HALF_STEP_HASH: u64 = 0x7865_4d6d_9675_0b00;
