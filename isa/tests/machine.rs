//! The board blocks of the interpolator machine: angle unit, table pipeline, timer, step former,
//! condition multiplexer and shift linkage.

use isa::machine::{
    AngleUnit, LiveConditions, Mailbox, StatusRegister, StepFormer, TableUnit, Timer, condition,
    linkage_inputs,
};
use isa::microword::{
    AngleSel, CarryIn, Condition, Joint, Lever, Linkage, Polarity, Quarter, Sign, StepMode,
};

#[test]
fn index_adder_wraps_modulo_counts_per_turn() {
    let mut u = AngleUnit::new(60_000);
    u.counters = [59_990, 100, 200, 300, 0, 0];
    u.load_k(3, (-50i32) as u32);
    assert_eq!(u.k[3], 59_950);
    // P + Q: 59_990 + 100 wraps to 90.
    assert_eq!(
        u.index(AngleSel::T1, AngleSel::T2, Sign::PLUS, 0, Quarter::SIN),
        90
    );
    // P - Q: 100 - 59_990 = -59_890 -> 110.
    assert_eq!(
        u.index(AngleSel::T2, AngleSel::T1, Sign::MINUS, 0, Quarter::SIN),
        110
    );
    // Sums of counters and the quarter turn.
    assert_eq!(u.angle(AngleSel::T23), 300);
    assert_eq!(u.angle(AngleSel::T34), 500);
    assert_eq!(u.angle(AngleSel::T234), 600);
    assert_eq!(
        u.index(AngleSel::T234, AngleSel::ZERO, Sign::PLUS, 3, Quarter::COS),
        (600 + 59_950 + 15_000) % 60_000
    );
    // K0 reads zero whatever is written.
    u.load_k(0, 1234);
    assert_eq!(u.k[0], 0);
}

#[test]
fn octant_and_sign_comparators() {
    let n = 60_000u32;
    let mut u = AngleUnit::new(n);
    let deg = |d: f64| ((d / 360.0 * n as f64).round() as i64).rem_euclid(n as i64) as u32;
    for d in [
        -179.0, -135.5, -100.0, -45.5, -30.0, 0.0, 10.0, 44.0, 46.0, 90.0, 134.0, 136.0, 179.0f64,
    ] {
        u.counters[0] = deg(d);
        let (t1xy, s1neg, c1neg, _) = u.conditions();
        let r = d.to_radians();
        assert_eq!(t1xy, r.sin().abs() > r.cos().abs(), "T1XY at {d}");
        assert_eq!(s1neg, r.sin() < -1e-12, "S1NEG at {d}");
        assert_eq!(c1neg, r.cos() < -1e-12, "C1NEG at {d}");
    }
}

#[test]
fn limits_compare_signed_counts() {
    let mut u = AngleUnit::new(60_000);
    u.limit_lo[4] = 0;
    u.limit_hi[4] = 30_000;
    u.counters[4] = 100;
    assert!(!u.conditions().3);
    u.counters[4] = 59_999; // -1 count
    assert!(u.conditions().3);
}

#[test]
fn table_lookup_is_read_two_cycles_later_and_streams() {
    let mut t = TableUnit::new(2);
    t.tables[0] = (0..100).map(|i| i * 10).collect();
    // cycle 0 issues index 5, cycle 1 issues 7, cycle 2 issues nothing.
    t.clock(Some((1, 5))).unwrap();
    t.clock(Some((1, 7))).unwrap();
    assert_eq!(t.data, 50, "word 2 reads the lookup of word 0");
    t.clock(None).unwrap();
    assert_eq!(t.data, 70, "word 3 reads the lookup of word 1");
    t.clock(None).unwrap();
    assert_eq!(t.data, 70, "the address register holds");
}

#[test]
fn table_latency_three() {
    let mut t = TableUnit::new(3);
    t.tables[1] = (0..10).collect();
    t.clock(Some((2, 4))).unwrap();
    t.clock(None).unwrap();
    assert_ne!(t.data, 4);
    t.clock(None).unwrap();
    assert_eq!(t.data, 4);
}

#[test]
fn empty_table_socket_faults() {
    let mut t = TableUnit::new(2);
    t.clock(Some((9, 0))).unwrap();
    assert!(t.clock(None).is_err());
}

#[test]
fn timer_ticks_every_period_and_ack_clears() {
    let mut t = Timer::default();
    t.clock(Some(3), false);
    let mut ticks = vec![];
    for cycle in 0..9 {
        let ack = t.tick;
        t.clock(None, ack);
        ticks.push((cycle, t.tick));
    }
    let at: Vec<_> = ticks.iter().filter(|(_, k)| *k).map(|(c, _)| *c).collect();
    assert_eq!(at, vec![2, 5, 8]);
}

#[test]
fn step_former_dead_band_and_strobe() {
    let mut s = StepFormer::default();
    // Joint 3: E - D > 0 sets +1; joint 2: E + D < 0 sets -1; joint 1: inside the band: 0.
    s.clock(Joint::J3, StepMode::EHI, Lever::NEG, false, false, false);
    s.clock(Joint::J2, StepMode::EHI, Lever::POS, true, false, false);
    s.clock(Joint::J2, StepMode::ELO, Lever::NONE, true, false, false);
    s.clock(Joint::J1, StepMode::EHI, Lever::COND, true, false, true);
    s.clock(Joint::J1, StepMode::ELO, Lever::NONE, false, false, false);
    s.clock(Joint::J6, StepMode::ERR, Lever::FSIGN, true, false, false);
    let steps = s.strobe(false);
    assert_eq!(steps, [0, 1, 1, 0, 0, -1]);
    assert_eq!(s.latch_word(), 0b11_00_00_01_01_00);
    assert_eq!(s.err, [0; 6], "the strobe clears the error signs");
    s.clock(Joint::J6, StepMode::ERR, Lever::NONE, true, false, false);
    assert_eq!(s.strobe(true), [0; 6], "a fault holds motion");
}

#[test]
fn condition_polarity_and_always() {
    let st = StatusRegister {
        c: true,
        v: false,
        n: true,
        z: false,
    };
    let live = LiveConditions {
        tick: true,
        ..Default::default()
    };
    assert_eq!(
        condition(Condition::ALWAYS, Polarity::FALSE, &st, &live),
        None
    );
    assert_eq!(
        condition(Condition::N, Polarity::TRUE, &st, &live),
        Some(true)
    );
    assert_eq!(
        condition(Condition::N, Polarity::FALSE, &st, &live),
        Some(false)
    );
    assert_eq!(
        condition(Condition::LT, Polarity::TRUE, &st, &live),
        Some(true)
    );
    assert_eq!(
        condition(Condition::TICK, Polarity::TRUE, &st, &live),
        Some(true)
    );
    assert_eq!(
        condition(Condition::MBOX, Polarity::TRUE, &st, &live),
        Some(false)
    );
    assert!(st.carry_in(CarryIn::CY) && !st.carry_in(CarryIn::NCY) && st.carry_in(CarryIn::ONE));
}

#[test]
fn shift_linkage_feeds_the_open_ends() {
    // (linkage, down, f_lsb, f_msb, q_lsb, q_msb, sign, carry) -> (ram_in, q_in)
    assert_eq!(
        linkage_inputs(Linkage::ZERO, true, true, true, true, true, true, true),
        (false, false)
    );
    assert_eq!(
        linkage_inputs(
            Linkage::ARITH,
            true,
            false,
            false,
            false,
            false,
            true,
            false
        ),
        (true, false)
    );
    assert_eq!(
        linkage_inputs(Linkage::ROT, true, true, false, false, false, false, false),
        (true, false)
    );
    assert_eq!(
        linkage_inputs(Linkage::ROT, false, false, true, false, true, false, false),
        (true, true)
    );
    assert_eq!(
        linkage_inputs(
            Linkage::DZERO,
            true,
            true,
            false,
            false,
            false,
            false,
            false
        ),
        (false, true)
    );
    assert_eq!(
        linkage_inputs(
            Linkage::DZERO,
            false,
            false,
            false,
            false,
            true,
            false,
            false
        ),
        (true, false)
    );
    assert_eq!(
        linkage_inputs(Linkage::DROT, true, true, false, true, false, false, false),
        (true, true)
    );
    assert_eq!(
        linkage_inputs(Linkage::CY, false, false, false, false, false, false, true),
        (true, false)
    );
}

#[test]
fn mailbox_is_a_bounded_fifo() {
    let mut m = Mailbox::new(2);
    assert!(m.push(1) && m.push(2) && !m.push(3));
    assert_eq!(m.head(), Some(1));
    assert_eq!(m.pop(), Some(1));
    assert_eq!(m.space(), 1);
}

/// The strobe gives `-lever * err` per joint for every error sign and lever of all six joints
/// (its word-at-once form against the formula), clears the errors, loads the latch, and steps
/// nothing while the fault register holds motion.
#[test]
fn strobe_is_minus_lever_times_error_for_every_latch() {
    use isa::machine::{JOINTS, StepFormer};
    for code in 0..(3u32.pow(JOINTS as u32) << JOINTS) {
        let mut f = StepFormer::default();
        let mut rest = code;
        for j in 0..JOINTS {
            f.err[j] = (rest % 3) as i8 - 1;
            rest /= 3;
        }
        for j in 0..JOINTS {
            f.lever_neg[j] = rest >> j & 1 != 0;
        }
        let expected: [i8; JOINTS] = core::array::from_fn(|j| {
            let lever = if f.lever_neg[j] { -1 } else { 1 };
            -lever * f.err[j]
        });
        let mut held = f;
        assert_eq!(f.strobe(false), expected, "{code}");
        assert_eq!((f.latch, f.err), (expected, [0; JOINTS]));
        assert_eq!(held.strobe(true), [0; JOINTS]);
        assert_eq!((held.latch, held.err), ([0; JOINTS], [0; JOINTS]));
    }
}
