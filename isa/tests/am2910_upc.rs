//! The Am2910 uPC register: it loads Y + CI (12 bits) at every edge, JZ included.

mod am2910_support;

use am2910_support::{Word, run_from};
use isa::am2910::{Inputs, Instruction, Sequencer, Variant};

const CONT: Inputs = Inputs::new(Instruction::CONT);

#[test]
fn ci_high_loads_y_plus_one() {
    let mut sequencer = Sequencer::new(Variant::Am2910).with_upc(0x123);
    for address in 0x123..0x130 {
        assert_eq!(sequencer.step(&CONT).0.y, address);
        assert_eq!(sequencer.upc(), address + 1);
    }
    let jump = Inputs::new(Instruction::CJP).with_d(0x456);
    assert_eq!(sequencer.step(&jump).0.y, 0x456);
    assert_eq!(sequencer.upc(), 0x457);
}

#[test]
fn ci_low_loads_y_and_repeats_the_word() {
    let mut sequencer = Sequencer::new(Variant::Am2910).with_upc(0x123);
    for _ in 0..3 {
        assert_eq!(sequencer.step(&CONT.with_ci(false)).0.y, 0x123);
        assert_eq!(sequencer.upc(), 0x123);
    }
    let jump = Inputs::new(Instruction::CJP).with_d(0x456).with_ci(false);
    assert_eq!(sequencer.step(&jump).0.y, 0x456);
    assert_eq!(sequencer.upc(), 0x456);
    assert_eq!(
        sequencer.step(&CONT).0.y,
        0x456,
        "the jump target runs again"
    );
}

#[test]
fn the_upc_wraps_at_twelve_bits() {
    let mut sequencer = Sequencer::new(Variant::Am2910).with_upc(0xFFF);
    assert_eq!(sequencer.step(&CONT).0.y, 0xFFF);
    assert_eq!(sequencer.upc(), 0);
    let jump = Inputs::new(Instruction::CJP).with_d(0xFFF);
    assert_eq!(sequencer.step(&jump).0.y, 0xFFF);
    assert_eq!(sequencer.upc(), 0);
    // A word at 0xFFF with CI HIGH pushes 0 as its return address.
    let mut sequencer = Sequencer::new(Variant::Am2910).with_upc(0xFFF);
    sequencer.clock(&CONT);
    sequencer.clock(&Inputs::new(Instruction::PUSH));
    assert_eq!(sequencer.stack(), &[0]);
}

#[test]
fn d_above_bit_eleven_is_ignored() {
    let sequencer = Sequencer::new(Variant::Am2910);
    let jump = Inputs::new(Instruction::CJP).with_d(0xF123);
    assert_eq!(sequencer.evaluate(&jump).y, 0x123);
}

#[test]
fn jz_puts_zero_on_y_and_leaves_the_upc_at_ci() {
    for (ci, upc) in [(true, 1), (false, 0)] {
        let mut sequencer = Sequencer::new(Variant::Am2910).with_upc(0x123);
        let (outputs, _) = sequencer.step(&Inputs::new(Instruction::JZ).with_ci(ci));
        assert_eq!(outputs.y, 0);
        assert_eq!(sequencer.upc(), upc, "CI={ci}");
    }
}

#[test]
fn after_jz_the_word_at_one_follows_the_word_at_zero() {
    use Instruction::*;
    // R = 1: the RPCT at 0 jumps to the JZ at 0x40 once; back at 0 it falls through to uPC, which
    // is 0 + CI = 1. Had JZ cleared uPC, the word at 0 would run twice.
    let program = [
        (0, Word::new(RPCT).d(0x40)),
        (1, Word::new(CJP).d(0x3F)),
        (0x40, Word::new(JZ)),
    ];
    let start = Sequencer::new(Variant::Am2910).with_register(1);
    let result = run_from(start, &program, 0x3F, 10);
    assert!(result.halted);
    assert_eq!(result.trace, [0, 0x40, 0, 1]);
}

#[test]
fn power_on_state() {
    for variant in Variant::ALL {
        let sequencer = Sequencer::new(variant);
        assert_eq!(sequencer.variant(), variant);
        assert_eq!(sequencer.upc(), 0);
        assert_eq!(sequencer.register(), 0);
        assert_eq!(sequencer.stack_pointer(), 0);
        assert!(!sequencer.is_full());
    }
}
