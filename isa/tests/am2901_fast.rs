//! The fast word against the slice model: exhaustively at 4 bits, on random vectors and random
//! programs at 8 to 32 bits.

mod am2901_common;

use am2901_common::{Rng, all_controls, shift_inputs_from_bits};
use isa::am2901::{
    AluControl, AluFlags, AluModel, AluOutputs, Am2901, CarryMode, Destination, FastAlu, Function,
    ShiftInputs, SliceOutputs, SliceWord, Source, Width,
};

/// A single slice's outputs in the word's terms (a 4-bit word is one slice).
fn as_word(out: &SliceOutputs) -> AluOutputs {
    AluOutputs {
        y: u32::from(out.y),
        f: u32::from(out.alu.f),
        flags: AluFlags {
            c: out.alu.cn4,
            v: out.alu.ovr,
            n: out.alu.f3,
            z: out.alu.f_zero,
        },
        shift: out.shift,
    }
}

/// `FastAlu::evaluate_bits` with `BITS` the word's own width: the constant-width form.
fn evaluate_const(fast: &FastAlu, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
    match fast.width().bits() {
        4 => fast.evaluate_bits::<4>(ctl, d, cn),
        8 => fast.evaluate_bits::<8>(ctl, d, cn),
        12 => fast.evaluate_bits::<12>(ctl, d, cn),
        16 => fast.evaluate_bits::<16>(ctl, d, cn),
        20 => fast.evaluate_bits::<20>(ctl, d, cn),
        24 => fast.evaluate_bits::<24>(ctl, d, cn),
        28 => fast.evaluate_bits::<28>(ctl, d, cn),
        _ => fast.evaluate_bits::<32>(ctl, d, cn),
    }
}

/// `FastAlu::clock_bits` with `BITS` the word's own width.
fn clock_const(fast: &mut FastAlu, ctl: &AluControl, out: &AluOutputs, shift_in: ShiftInputs) {
    match fast.width().bits() {
        4 => fast.clock_bits::<4>(ctl, out, shift_in),
        8 => fast.clock_bits::<8>(ctl, out, shift_in),
        12 => fast.clock_bits::<12>(ctl, out, shift_in),
        16 => fast.clock_bits::<16>(ctl, out, shift_in),
        20 => fast.clock_bits::<20>(ctl, out, shift_in),
        24 => fast.clock_bits::<24>(ctl, out, shift_in),
        28 => fast.clock_bits::<28>(ctl, out, shift_in),
        _ => fast.clock_bits::<32>(ctl, out, shift_in),
    }
}

fn same_registers(slice: &Am2901, fast: &FastAlu) -> bool {
    slice.q() as u32 == fast.q()
        && slice
            .registers()
            .iter()
            .zip(fast.registers())
            .all(|(&s, &f)| u32::from(s) == f)
}

/// One source at 4 bits, exhaustively over what it can see: every A-port word (R or S, and Y
/// under RAMA), every Q (S, the Q shifts and the Q0/Q3 pins) and every word of the third input
/// it reads (B for AQ, AB, ZQ, ZB, ZA, which also is the word RAMQD..RAMU and NOP leave in
/// place; D for DA, DQ, DZ), every function, destination and Cn. The input the source does not
/// read still changes from vector to vector, so a model that reads it would show. Each vector
/// is evaluated on both models and compared, then clocked with one of the sixteen shift-input
/// patterns and every register compared. With `a == b` the A and B words are one word.
fn exhaustive_for_source(src: Source, a: u8, b: u8) -> u64 {
    let reads_d = matches!(src, Source::DA | Source::DQ | Source::DZ);
    let mut vectors = 0;
    for bits in 0..1u32 << 12 {
        let (a_word, q, third) = (
            (bits & 15) as u8,
            (bits >> 4 & 15) as u8,
            (bits >> 8 & 15) as u8,
        );
        // The unread input: a scramble of the loop index.
        let unread = (bits.wrapping_mul(0x9E37_79B9) >> 28) as u8;
        let (b_word, d) = match (reads_d, a == b) {
            (_, true) => (a_word, third),
            (false, false) => (third, unread),
            (true, false) => (unread, third),
        };
        let mut slice = Am2901::new();
        slice.set_ram(b, b_word);
        slice.set_ram(a, a_word);
        slice.set_q(q);
        let mut fast = FastAlu::new(Width::new(4).unwrap());
        fast.set_ram(b, b_word.into());
        fast.set_ram(a, a_word.into());
        fast.set_q(q.into());
        for func in Function::ALL {
            for dst in Destination::ALL {
                let ctl = AluControl::new(src, func, dst, a, b);
                for cn in [false, true] {
                    let by_slice = slice.evaluate(&ctl, d, cn);
                    let by_fast = fast.evaluate(&ctl, d.into(), cn);
                    assert_eq!(evaluate_const(&fast, &ctl, d.into(), cn), by_fast);
                    if as_word(&by_slice) != by_fast {
                        panic!(
                            "{ctl:?} A={a_word:X} B={b_word:X} Q={q:X} D={d:X} Cn={cn}: slice {by_slice:?}, fast {by_fast:?}"
                        );
                    }
                    let pattern =
                        bits + func.code() as u32 * 3 + dst.code() as u32 * 5 + cn as u32 * 7;
                    let shift_in = shift_inputs_from_bits(pattern);
                    let (mut slice_after, mut fast_after) = (slice, fast.clone());
                    let mut const_after = fast.clone();
                    slice_after.clock(&ctl, &by_slice, shift_in);
                    fast_after.clock(&ctl, &by_fast, shift_in);
                    clock_const(&mut const_after, &ctl, &by_fast, shift_in);
                    assert_eq!(const_after, fast_after);
                    if !same_registers(&slice_after, &fast_after) {
                        panic!(
                            "clock {ctl:?} A={a_word:X} B={b_word:X} Q={q:X} D={d:X} Cn={cn} {shift_in:?}: slice {slice_after:?}, fast {fast_after:?}"
                        );
                    }
                    vectors += 1;
                }
            }
        }
    }
    vectors
}

fn exhaustive_on_two_threads(a: u8, b: u8) -> u64 {
    std::thread::scope(|scope| {
        let low = scope.spawn(|| {
            Source::ALL[..4]
                .iter()
                .map(|&src| exhaustive_for_source(src, a, b))
                .sum::<u64>()
        });
        let high: u64 = Source::ALL[4..]
            .iter()
            .map(|&src| exhaustive_for_source(src, a, b))
            .sum();
        low.join().unwrap() + high
    })
}

#[test]
fn four_bits_exhaustive_distinct_a_and_b() {
    // 2^12 operand sets x 8 sources x 8 functions x 8 destinations x 2 carries.
    assert_eq!(exhaustive_on_two_threads(3, 12), (1 << 12) * 8 * 8 * 8 * 2);
}

#[test]
fn four_bits_exhaustive_a_equals_b() {
    assert_eq!(exhaustive_on_two_threads(5, 5), (1 << 12) * 8 * 8 * 8 * 2);
}

#[test]
fn four_bits_clock_exhaustive() {
    // Everything the edge reads: destination, F, Q, the old RAM[B], and all sixteen levels on
    // the shift pins. F is put on the ALU as D through DZ and OR.
    let mut vectors = 0;
    for dst in Destination::ALL {
        for f in 0..16u8 {
            for q in 0..16u8 {
                for old_b in 0..16u8 {
                    for pins in 0..16u32 {
                        let ctl = AluControl::new(Source::DZ, Function::OR, dst, 9, 6);
                        let shift_in = shift_inputs_from_bits(pins);
                        let mut slice = Am2901::new();
                        slice.set_ram(6, old_b);
                        slice.set_ram(9, !old_b);
                        slice.set_q(q);
                        let mut fast = FastAlu::new(Width::new(4).unwrap());
                        fast.set_ram(6, old_b.into());
                        fast.set_ram(9, (!old_b).into());
                        fast.set_q(q.into());
                        let by_slice = slice.evaluate(&ctl, f, false);
                        let by_fast = fast.evaluate(&ctl, f.into(), false);
                        assert_eq!(as_word(&by_slice), by_fast);
                        let mut constant = fast.clone();
                        slice.clock(&ctl, &by_slice, shift_in);
                        fast.clock(&ctl, &by_fast, shift_in);
                        clock_const(&mut constant, &ctl, &by_fast, shift_in);
                        assert_eq!(constant, fast);
                        assert!(
                            same_registers(&slice, &fast),
                            "{dst} F={f:X} Q={q:X} B={old_b:X} {shift_in:?}: {slice:?} {fast:?}"
                        );
                        vectors += 1;
                    }
                }
            }
        }
    }
    assert_eq!(vectors, 8 * 16 * 16 * 16 * 16);
}

/// Random vectors per (source, function, destination) and width.
const VECTORS_PER_CONTROL: usize = 48;

#[test]
fn wide_words_match_the_slice_model_on_random_vectors() {
    let mut rng = Rng::new(0x2901_0003);
    let mut vectors = 0;
    for width in Width::ALL.into_iter().skip(1) {
        let mask = width.mask();
        let mut slices = SliceWord::new(width, CarryMode::Ripple);
        let mut fast = FastAlu::new(width);
        for (src, func, dst) in all_controls() {
            for _ in 0..VECTORS_PER_CONTROL {
                let base = rng.next_u32();
                for reg in 0..16u8 {
                    let value = rng.word_near(base, mask);
                    slices.set_ram(reg, value);
                    fast.set_ram(reg, value);
                }
                let q = rng.word_near(base, mask);
                slices.set_q(q);
                fast.set_q(q);
                let ctl = AluControl::new(src, func, dst, rng.below(16) as u8, rng.below(16) as u8);
                let d = rng.word_near(base, mask) | (rng.next_u32() & !mask);
                let cn = rng.bool();
                let shift_in = rng.shift_inputs();
                let by_slices = slices.evaluate(&ctl, d, cn);
                let by_fast = fast.evaluate(&ctl, d, cn);
                let at = || format!("{width} {ctl:?} D={d:X} Cn={cn}");
                assert_eq!(by_fast, by_slices, "{}", at());
                assert_eq!(evaluate_const(&fast, &ctl, d, cn), by_fast, "{}", at());
                let mut constant = fast.clone();
                slices.clock(&ctl, &by_slices, shift_in);
                fast.clock(&ctl, &by_fast, shift_in);
                clock_const(&mut constant, &ctl, &by_fast, shift_in);
                assert_eq!(constant, fast, "{}", at());
                for reg in 0..16u8 {
                    assert_eq!(
                        fast.ram(reg),
                        slices.ram(reg),
                        "RAM[{reg}] after {} {shift_in:?}",
                        at()
                    );
                }
                assert_eq!(fast.q(), slices.q(), "Q after {} {shift_in:?}", at());
                vectors += 1;
            }
        }
    }
    assert_eq!(vectors, 7 * 512 * VECTORS_PER_CONTROL);
}

/// Board shift linkage that depends on the outputs, as real boards do: rotate, arithmetic
/// shift (F3 xor OVR into RAMmsb), the double-length F:Q shifts, or constants.
fn linkage(style: u32, out: &AluOutputs) -> ShiftInputs {
    let level = |pin: isa::am2901::ShiftPin| pin.level().unwrap_or(true);
    match style % 5 {
        0 => ShiftInputs {
            ram0: level(out.shift.ram3),
            ram3: level(out.shift.ram0),
            q0: level(out.shift.q3),
            q3: level(out.shift.q0),
        },
        1 => ShiftInputs {
            ram3: out.flags.n ^ out.flags.v,
            ..ShiftInputs::LOW
        },
        2 => ShiftInputs {
            q3: level(out.shift.ram0),
            ram0: level(out.shift.q3),
            ram3: out.flags.c,
            q0: !out.flags.c,
        },
        3 => ShiftInputs::all(true),
        _ => ShiftInputs::LOW,
    }
}

#[test]
fn random_programs_keep_every_model_in_step() {
    // Long runs where each cycle's state comes from the one before, on all three models.
    const CYCLES: usize = 3000;
    let mut rng = Rng::new(0x2901_0004);
    let mut cycles = 0;
    for width in Width::ALL {
        let mut ripple = SliceWord::new(width, CarryMode::Ripple);
        let mut lookahead = SliceWord::new(width, CarryMode::Lookahead);
        let mut fast = FastAlu::new(width);
        let mut constant = FastAlu::new(width);
        let mut carry = false;
        for _ in 0..CYCLES {
            let ctl = AluControl::new(
                Source::from_code(rng.below(8) as u8),
                Function::from_code(rng.below(8) as u8),
                Destination::from_code(rng.below(8) as u8),
                rng.below(16) as u8,
                rng.below(16) as u8,
            );
            let d = rng.next_u32();
            let style = rng.below(5);
            let by_fast = fast.step(&ctl, d, carry, |out| linkage(style, out));
            let by_ripple = ripple.step(&ctl, d, carry, |out| linkage(style, out));
            let by_lookahead = lookahead.step(&ctl, d, carry, |out| linkage(style, out));
            let by_constant = evaluate_const(&constant, &ctl, d, carry);
            clock_const(
                &mut constant,
                &ctl,
                &by_constant,
                linkage(style, &by_constant),
            );
            assert_eq!(by_constant, by_fast, "{width} {ctl:?}");
            assert_eq!(constant, fast, "{width} after {ctl:?}");
            assert_eq!(by_fast, by_ripple, "{width} {ctl:?}");
            assert_eq!(by_lookahead, by_ripple, "{width} {ctl:?}");
            for reg in 0..16u8 {
                assert_eq!(
                    fast.ram(reg),
                    ripple.ram(reg),
                    "{width} RAM[{reg}] after {ctl:?}"
                );
                assert_eq!(
                    lookahead.ram(reg),
                    ripple.ram(reg),
                    "{width} RAM[{reg}] after {ctl:?}"
                );
            }
            assert_eq!(fast.q(), ripple.q(), "{width} Q after {ctl:?}");
            assert_eq!(lookahead.q(), ripple.q(), "{width} Q after {ctl:?}");
            // A carry flip-flop: the next cycle's Cn is this one's C, half of the time.
            carry = if rng.bool() {
                by_fast.flags.c
            } else {
                rng.bool()
            };
            cycles += 1;
        }
    }
    assert_eq!(cycles, 8 * CYCLES);
}

/// The constant-width form on a word of another width (a caller's mistake) stays total and
/// keeps RAM and Q masked to the word's own width.
#[test]
fn the_constant_form_at_another_width_keeps_the_registers_in_range() {
    let mut rng = Rng::new(0x2901_0005);
    for width in Width::ALL.into_iter().filter(|w| w.bits() != 32) {
        let mut alu = FastAlu::new(width);
        for (src, func, dst) in all_controls() {
            let ctl = AluControl::new(src, func, dst, rng.below(16) as u8, rng.below(16) as u8);
            let (d, cn, shift_in) = (rng.next_u32(), rng.bool(), rng.shift_inputs());
            let out = alu.evaluate_bits::<32>(&ctl, d, cn);
            alu.clock_bits::<32>(&ctl, &out, shift_in);
            assert!(
                alu.registers().iter().all(|&r| r & !width.mask() == 0)
                    && alu.q() & !width.mask() == 0,
                "{width} {ctl:?}: {alu:?}"
            );
        }
    }
}
