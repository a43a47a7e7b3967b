//! Words of 1 to 8 slices against a word-wide reference, and ripple against Am2902 lookahead.

mod am2901_common;

use am2901_common::{Reference, Rng, all_controls};
use isa::am2901::{AluControl, CarryMode, Function, SliceWord, Width};

/// Random vectors per (source, function, destination) and width.
const VECTORS_PER_CONTROL: usize = 24;

/// Loads the same random state into the reference and the words; the values are drawn near a
/// common base so that carries, borrows and propagates run across many slices.
fn load_random_state(
    rng: &mut Rng,
    reference: &mut Reference,
    words: &mut [&mut SliceWord],
) -> u32 {
    let mask = reference.mask() as u32;
    let base = rng.next_u32() & mask;
    for reg in 0..16u8 {
        let value = rng.word_near(base, mask);
        reference.ram[usize::from(reg)] = value;
        for word in words.iter_mut() {
            word.set_ram(reg, value);
        }
    }
    let q = rng.word_near(base, mask);
    reference.q = q;
    for word in words.iter_mut() {
        word.set_q(q);
    }
    base
}

#[test]
fn every_width_matches_the_word_reference_with_ripple_and_lookahead() {
    let mut rng = Rng::new(0x2901_0001);
    let mut vectors = 0;
    for width in Width::ALL {
        let mut reference = Reference::new(width.bits());
        let mut ripple = SliceWord::new(width, CarryMode::Ripple);
        let mut lookahead = SliceWord::new(width, CarryMode::Lookahead);
        let mask = width.mask();
        for (src, func, dst) in all_controls() {
            for _ in 0..VECTORS_PER_CONTROL {
                let base =
                    load_random_state(&mut rng, &mut reference, &mut [&mut ripple, &mut lookahead]);
                let ctl = AluControl::new(src, func, dst, rng.below(16) as u8, rng.below(16) as u8);
                // D may carry bits above the width; the word must ignore them.
                let d = rng.word_near(base, mask) | (rng.next_u32() & !mask);
                let cn = rng.bool();
                let shift_in = rng.shift_inputs();
                let at = || {
                    format!(
                        "{width} {src} {func} {dst} A={} B={} D={d:X} Cn={}",
                        ctl.a,
                        ctl.b,
                        u8::from(cn)
                    )
                };

                let expected = reference.evaluate(&ctl, d, cn);
                let by_ripple = ripple.evaluate_slices(&ctl, d, cn);
                let by_lookahead = lookahead.evaluate_slices(&ctl, d, cn);
                assert_eq!(by_ripple.word, expected, "ripple, {}", at());
                assert_eq!(by_lookahead.word, expected, "lookahead, {}", at());
                let n = width.slices();
                assert_eq!(
                    by_ripple.carry_in[..n],
                    by_lookahead.carry_in[..n],
                    "slice carries, {}",
                    at()
                );
                assert_eq!(
                    by_ripple.slices[..n],
                    by_lookahead.slices[..n],
                    "slice outputs, {}",
                    at()
                );

                reference.clock(&ctl, expected.f, shift_in);
                ripple.clock(&ctl, &by_ripple.word, shift_in);
                lookahead.clock(&ctl, &by_lookahead.word, shift_in);
                for reg in 0..16u8 {
                    assert_eq!(
                        ripple.ram(reg),
                        reference.ram[usize::from(reg)],
                        "ripple RAM[{reg}], {}",
                        at()
                    );
                    assert_eq!(
                        lookahead.ram(reg),
                        reference.ram[usize::from(reg)],
                        "lookahead RAM[{reg}], {}",
                        at()
                    );
                }
                assert_eq!(ripple.q(), reference.q, "ripple Q, {}", at());
                assert_eq!(lookahead.q(), reference.q, "lookahead Q, {}", at());
                vectors += 1;
            }
        }
    }
    assert_eq!(vectors, 8 * 512 * VECTORS_PER_CONTROL);
}

#[test]
fn ripple_and_lookahead_agree_on_every_function_along_full_carry_chains() {
    // The patterns where a carry has to cross every slice: R = not S (EXOR, EXNOR, ADD),
    // R = S (SUBS with ZB, AB), all ones plus a carry, and their one-off neighbours.
    let mut vectors = 0;
    for width in Width::ALL {
        let mask = width.mask();
        let mut ripple = SliceWord::new(width, CarryMode::Ripple);
        let mut lookahead = SliceWord::new(width, CarryMode::Lookahead);
        let mut reference = Reference::new(width.bits());
        let patterns = [
            0,
            mask,
            1,
            mask - 1,
            mask >> 1,
            (mask >> 1) + 1,
            0x5555_5555 & mask,
            0xAAAA_AAAA & mask,
        ];
        for func in Function::ALL {
            for &x in &patterns {
                for &y in &patterns {
                    for cn in [false, true] {
                        for model in [&mut ripple, &mut lookahead] {
                            model.set_ram(0, x);
                            model.set_ram(1, y);
                        }
                        reference.ram[0] = x;
                        reference.ram[1] = y;
                        let ctl = AluControl::new(
                            isa::am2901::Source::AB,
                            func,
                            isa::am2901::Destination::NOP,
                            0,
                            1,
                        );
                        let expected = reference.evaluate(&ctl, 0, cn);
                        let by_ripple = ripple.evaluate_slices(&ctl, 0, cn);
                        let by_lookahead = lookahead.evaluate_slices(&ctl, 0, cn);
                        let at = || format!("{width} {func} R={x:X} S={y:X} Cn={cn}");
                        assert_eq!(by_ripple.word, expected, "ripple, {}", at());
                        assert_eq!(by_lookahead.word, expected, "lookahead, {}", at());
                        assert_eq!(by_ripple.carry_in, by_lookahead.carry_in, "{}", at());
                        vectors += 1;
                    }
                }
            }
        }
    }
    assert_eq!(vectors, 8 * 8 * 64 * 2);
}

#[test]
fn a_word_is_its_slices_side_by_side() {
    // Slice k holds bits 4k+3..4k of every register, and the word flags are the MSB slice's.
    let mut rng = Rng::new(0x2901_0002);
    for width in Width::ALL {
        let mut word = SliceWord::new(width, CarryMode::Ripple);
        for reg in 0..16u8 {
            word.set_ram(reg, rng.next_u32());
        }
        word.set_q(rng.next_u32());
        for (k, slice) in word.slices().iter().enumerate() {
            for reg in 0..16u8 {
                assert_eq!(u32::from(slice.ram(reg)), word.ram(reg) >> (4 * k) & 15);
            }
            assert_eq!(u32::from(slice.q()), word.q() >> (4 * k) & 15);
        }
        assert_eq!(word.slices().len(), width.slices());
        for (src, func, dst) in all_controls() {
            let ctl = AluControl::new(src, func, dst, rng.below(16) as u8, rng.below(16) as u8);
            let out = word.evaluate_slices(&ctl, rng.next_u32(), rng.bool());
            let msb = &out.slices[width.slices() - 1];
            assert_eq!(out.word.flags.c, msb.alu.cn4);
            assert_eq!(out.word.flags.v, msb.alu.ovr);
            assert_eq!(out.word.flags.n, msb.alu.f3);
            assert_eq!(
                out.word.flags.z,
                out.slices[..width.slices()].iter().all(|s| s.alu.f_zero)
            );
            assert_eq!(out.word.shift.ram0, out.slices[0].shift.ram0);
            assert_eq!(out.word.shift.q3, msb.shift.q3);
        }
    }
}
