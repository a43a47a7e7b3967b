//! No input makes any part of the Am2901 models panic, and out-of-range inputs are masked the
//! way the documentation says.

use isa::am2901::{
    AluControl, AluFlags, AluModel, AluOutputs, Am2901, CarryMode, Destination, FastAlu, Function,
    ShiftInputs, ShiftPin, ShiftPins, SliceWord, Source, Width, WidthError, alu, am2902,
};
use proptest::prelude::*;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 3000,
        // Keep proptest from writing regression files into the source tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn pin() -> impl Strategy<Value = ShiftPin> {
    prop_oneof![
        Just(ShiftPin::HighZ),
        any::<bool>().prop_map(ShiftPin::Drive)
    ]
}

fn pins() -> impl Strategy<Value = ShiftPins> {
    (pin(), pin(), pin(), pin()).prop_map(|(ram0, ram3, q0, q3)| ShiftPins { ram0, ram3, q0, q3 })
}

fn shift_inputs() -> impl Strategy<Value = ShiftInputs> {
    any::<[bool; 4]>().prop_map(|[ram0, ram3, q0, q3]| ShiftInputs { ram0, ram3, q0, q3 })
}

/// Any control word, with A and B over the whole u8 range.
fn control() -> impl Strategy<Value = AluControl> {
    (
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
    )
        .prop_map(|(src, func, dst, a, b)| {
            AluControl::new(
                Source::from_code(src),
                Function::from_code(func),
                Destination::from_code(dst),
                a,
                b,
            )
        })
}

/// An `AluOutputs` nobody computed: every field anything.
fn garbage_outputs() -> impl Strategy<Value = AluOutputs> {
    (any::<u32>(), any::<u32>(), any::<[bool; 4]>(), pins()).prop_map(
        |(y, f, [c, v, n, z], shift)| AluOutputs {
            y,
            f,
            flags: AluFlags { c, v, n, z },
            shift,
        },
    )
}

fn width() -> impl Strategy<Value = Width> {
    (1usize..=8).prop_map(|slices| Width::from_slices(slices).unwrap())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn widths_are_checked(bits in any::<u32>(), slices in any::<usize>()) {
        match Width::new(bits) {
            Ok(width) => {
                prop_assert!(bits % 4 == 0 && (4..=32).contains(&bits));
                prop_assert_eq!(width.bits(), bits);
                prop_assert_eq!(width.mask(), u32::MAX >> (32 - bits));
            }
            Err(error) => {
                prop_assert!(bits % 4 != 0 || !(4..=32).contains(&bits));
                prop_assert_eq!(error, WidthError::Bits(bits));
            }
        }
        match Width::from_slices(slices) {
            Ok(width) => prop_assert_eq!(width.slices(), slices),
            Err(error) => {
                prop_assert!(!(1..=8).contains(&slices));
                prop_assert_eq!(error, WidthError::Slices(slices));
            }
        }
    }

    #[test]
    fn the_slice_alu_and_the_am2902_take_anything(func in any::<u8>(), r in any::<u8>(), s in any::<u8>(), cn in any::<bool>(),
                                                  p_bar in any::<[bool; 4]>(), g_bar in any::<[bool; 4]>()) {
        let func = Function::from_code(func);
        let out = alu(func, r, s, cn);
        prop_assert!(out.f <= 15);
        prop_assert_eq!(out, alu(func, r & 15, s & 15, cn));
        let _ = am2902(cn, p_bar, g_bar);
    }

    #[test]
    fn a_slice_takes_anything(ctl in control(), ram in any::<[u8; 16]>(), q in any::<u8>(), d in any::<u8>(),
                              cn in any::<bool>(), shift_in in shift_inputs()) {
        let mut slice = Am2901::new();
        for (reg, &value) in (0u8..).zip(&ram) {
            slice.set_ram(reg, value);
            prop_assert_eq!(slice.ram(reg), value & 15);
        }
        slice.set_q(q);
        let mut masked = slice;
        let out = slice.evaluate(&ctl, d, cn);
        prop_assert_eq!(out, masked.evaluate(&ctl, d & 15, cn));
        prop_assert!(out.y <= 15);
        slice.clock(&ctl, &out, shift_in);
        masked.clock(&ctl, &out, shift_in);
        prop_assert_eq!(slice, masked);
        prop_assert!(slice.registers().iter().all(|&word| word <= 15) && slice.q() <= 15);
    }

    #[test]
    fn the_words_take_anything_and_agree(width in width(), ctl in control(), ram in any::<[u32; 16]>(), q in any::<u32>(),
                                         d in any::<u32>(), cn in any::<bool>(), shift_in in shift_inputs(),
                                         garbage in garbage_outputs()) {
        let mask = width.mask();
        let mut fast = FastAlu::new(width);
        let mut ripple = SliceWord::new(width, CarryMode::Ripple);
        let mut lookahead = SliceWord::new(width, CarryMode::Lookahead);
        for (reg, &value) in (0u8..).zip(&ram) {
            fast.set_ram(reg, value);
            ripple.set_ram(reg, value);
            lookahead.set_ram(reg, value);
            prop_assert_eq!(fast.ram(reg), value & mask);
            prop_assert_eq!(ripple.ram(reg), value & mask);
        }
        fast.set_q(q);
        ripple.set_q(q);
        lookahead.set_q(q);
        prop_assert_eq!(fast.q(), q & mask);

        let out = fast.evaluate(&ctl, d, cn);
        prop_assert!(out.y <= mask && out.f <= mask);
        prop_assert_eq!(out, fast.evaluate(&ctl, d & mask, cn));
        prop_assert_eq!(out, ripple.evaluate(&ctl, d, cn));
        prop_assert_eq!(out, lookahead.evaluate(&ctl, d, cn));

        // Clocking with outputs nobody computed, F above the width included, masks too.
        let (mut fast_garbage, mut ripple_garbage) = (fast.clone(), ripple.clone());
        fast_garbage.clock(&ctl, &garbage, shift_in);
        ripple_garbage.clock(&ctl, &garbage, shift_in);
        for reg in 0..16u8 {
            prop_assert!(fast_garbage.ram(reg) <= mask);
            prop_assert_eq!(fast_garbage.ram(reg), ripple_garbage.ram(reg));
        }
        prop_assert_eq!(fast_garbage.q(), ripple_garbage.q());

        let after_fast = fast.step(&ctl, d, cn, |_| shift_in);
        let after_ripple = ripple.step(&ctl, d, cn, |_| shift_in);
        prop_assert_eq!(after_fast, after_ripple);
        for reg in 0..16u8 {
            prop_assert!(fast.ram(reg) <= mask);
            prop_assert_eq!(fast.ram(reg), ripple.ram(reg));
        }
        prop_assert!(fast.q() <= mask);
        prop_assert_eq!(fast.q(), ripple.q());
    }
}
