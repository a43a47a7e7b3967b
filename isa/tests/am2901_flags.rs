//! The slice ALU and the Am2902 against Fig. 9 as printed, exhaustively over 4-bit R, S and Cn.

mod am2901_common;

use am2901_common::printed_flags;
use isa::am2901::{Function, alu, am2902};

/// F by the function table: plain 4-bit arithmetic and logic.
fn table_f(func: Function, r: u8, s: u8, cn: bool) -> u8 {
    let c = u8::from(cn);
    let f = match func {
        Function::ADD => r + s + c,
        Function::SUBR => s.wrapping_sub(r).wrapping_sub(1).wrapping_add(c),
        Function::SUBS => r.wrapping_sub(s).wrapping_sub(1).wrapping_add(c),
        Function::OR => r | s,
        Function::AND => r & s,
        Function::NOTRS => !r & s,
        Function::EXOR => r ^ s,
        Function::EXNOR => !(r ^ s),
    };
    f & 15
}

fn every_input() -> impl Iterator<Item = (Function, u8, u8, bool)> {
    Function::ALL.into_iter().flat_map(|func| {
        (0..16u8).flat_map(move |r| {
            (0..16u8).flat_map(move |s| [false, true].map(move |cn| (func, r, s, cn)))
        })
    })
}

#[test]
fn every_function_matches_the_printed_equations() {
    let mut checked = 0;
    for (func, r, s, cn) in every_input() {
        let got = alu(func, r, s, cn);
        let printed = printed_flags(func.code(), r, s, cn);
        let f = table_f(func, r, s, cn);
        let at = || format!("{func} R={r:X} S={s:X} Cn={}", u8::from(cn));
        assert_eq!(got.f, f, "F, {}", at());
        assert_eq!(got.cn4, printed.cn4, "Cn+4, {}", at());
        assert_eq!(got.ovr, printed.ovr, "OVR, {}", at());
        assert_eq!(got.p_bar, printed.p_bar, "/P, {}", at());
        assert_eq!(got.g_bar, printed.g_bar, "/G, {}", at());
        assert_eq!(got.f3, f & 8 != 0, "F3, {}", at());
        assert_eq!(got.f_zero, f == 0, "F=0, {}", at());
        checked += 1;
    }
    assert_eq!(checked, 8 * 16 * 16 * 2);
}

#[test]
fn arithmetic_flags_mean_carry_and_signed_overflow() {
    let signed = |x: u8| i16::from((x << 4) as i8 >> 4);
    for (func, r, s, cn) in every_input().filter(|&(func, ..)| func.code() <= 2) {
        let c = i16::from(cn);
        let (unsigned, signed_value) = match func {
            Function::ADD => (i16::from(r) + i16::from(s) + c, signed(r) + signed(s) + c),
            Function::SUBR => (
                i16::from(s) + 15 - i16::from(r) + c,
                signed(s) - signed(r) - 1 + c,
            ),
            _ => (
                i16::from(r) + 15 - i16::from(s) + c,
                signed(r) - signed(s) - 1 + c,
            ),
        };
        let got = alu(func, r, s, cn);
        let at = || format!("{func} R={r:X} S={s:X} Cn={c}");
        assert_eq!(
            got.cn4,
            unsigned > 15,
            "Cn+4 (no borrow after a subtraction), {}",
            at()
        );
        assert_eq!(got.ovr, !(-8..=7).contains(&signed_value), "OVR, {}", at());
    }
}

#[test]
fn carry_out_is_generate_or_propagate_and_carry_in_for_every_function() {
    // What makes ripple and lookahead agree: Cn+4 = G + P.Cn, and /P, /G do not depend on Cn.
    for (func, r, s, cn) in every_input() {
        let got = alu(func, r, s, cn);
        let other = alu(func, r, s, !cn);
        let at = || format!("{func} R={r:X} S={s:X} Cn={}", u8::from(cn));
        assert_eq!(got.cn4, !got.g_bar || (!got.p_bar && cn), "{}", at());
        assert_eq!(
            (got.p_bar, got.g_bar),
            (other.p_bar, other.g_bar),
            "{}",
            at()
        );
    }
}

#[test]
fn carry_in_has_no_effect_on_f_of_the_logic_functions() {
    for (func, r, s, _) in every_input().filter(|&(func, ..)| func.code() >= 3) {
        assert_eq!(
            alu(func, r, s, false).f,
            alu(func, r, s, true).f,
            "{func} R={r:X} S={s:X}"
        );
    }
}

#[test]
fn a_slice_uses_only_the_low_four_bits() {
    for (func, r, s, cn) in every_input() {
        for high in [0x10, 0xA0, 0xF0] {
            assert_eq!(alu(func, r | high, s | high, cn), alu(func, r, s, cn));
        }
    }
}

#[test]
fn am2902_is_the_ripple_recursion_unrolled() {
    // Every Cn and every /P0../P3, /G0../G3: 512 inputs.
    for bits in 0u32..512 {
        let cn = bits & 1 != 0;
        let p_bar = [1, 2, 3, 4].map(|i| bits >> i & 1 != 0);
        let g_bar = [5, 6, 7, 8].map(|i| bits >> i & 1 != 0);
        let ripple = |carry_in: bool, slices: usize| {
            (0..slices).fold(carry_in, |carry, i| !g_bar[i] || (!p_bar[i] && carry))
        };
        let got = am2902(cn, p_bar, g_bar);
        let at = || format!("Cn={cn} /P={p_bar:?} /G={g_bar:?}");
        assert_eq!(got.cn_x, ripple(cn, 1), "Cn+x, {}", at());
        assert_eq!(got.cn_y, ripple(cn, 2), "Cn+y, {}", at());
        assert_eq!(got.cn_z, ripple(cn, 3), "Cn+z, {}", at());
        assert_eq!(got.p_bar, p_bar.iter().any(|&p| p), "group /P, {}", at());
        assert_eq!(got.g_bar, !ripple(false, 4), "group /G, {}", at());
        // The group outputs carry a group of four: G + P.Cn is the ripple carry out.
        assert_eq!(
            !got.g_bar || (!got.p_bar && cn),
            ripple(cn, 4),
            "group carry, {}",
            at()
        );
    }
}
