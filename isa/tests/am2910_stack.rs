//! The Am2910 stack: depth 5 (Am2910) and 9 (Am2910A), /FULL, overwrite on full, pop from empty,
//! the popping instructions and nested subroutines.

mod am2910_support;

use am2910_support::{Word, run};
use isa::am2910::{EMPTY_TOS, Events, Inputs, Instruction, Sequencer, Variant};

const PUSH: Inputs = Inputs::new(Instruction::PUSH);
const CONT: Inputs = Inputs::new(Instruction::CONT);
const CRTN: Inputs = Inputs::new(Instruction::CRTN);

#[test]
fn stack_depth_is_five_or_nine() {
    assert_eq!(Variant::Am2910.stack_depth(), 5);
    assert_eq!(Variant::Am2910A.stack_depth(), 9);
}

#[test]
fn full_goes_low_after_the_last_push_and_a_push_on_full_overwrites_tos() {
    for variant in Variant::ALL {
        let depth = variant.stack_depth();
        let mut sequencer = Sequencer::new(variant).with_upc(0x100);
        let mut pushed = Vec::new();
        for count in 1..=depth {
            // /FULL reflects the stack before the edge: HIGH during the last push itself.
            assert!(sequencer.evaluate(&PUSH).full_n, "{variant:?} push {count}");
            pushed.push(sequencer.upc());
            assert_eq!(
                sequencer.clock(&PUSH),
                Events::NONE,
                "{variant:?} push {count}"
            );
            assert_eq!(sequencer.stack_pointer(), count);
            assert_eq!(sequencer.stack(), pushed.as_slice());
            assert_eq!(sequencer.is_full(), count == depth);
            assert_eq!(
                sequencer.evaluate(&CONT).full_n,
                count < depth,
                "{variant:?} /FULL after push {count}"
            );
        }
        // One more push: TOS is overwritten, SP stays, /FULL stays LOW.
        let overwriting = sequencer.upc();
        let events = sequencer.clock(&PUSH);
        assert!(events.push_on_full && !events.pop_on_empty, "{variant:?}");
        assert_eq!(sequencer.stack_pointer(), depth);
        *pushed.last_mut().unwrap() = overwriting;
        assert_eq!(sequencer.stack(), pushed.as_slice(), "{variant:?}");
        assert_eq!(sequencer.tos(), overwriting);
        assert!(!sequencer.evaluate(&CONT).full_n);
        // A pop takes the overwriting word and /FULL goes HIGH.
        let (outputs, events) = sequencer.step(&CRTN);
        assert_eq!((outputs.y, events), (overwriting, Events::NONE));
        assert_eq!(sequencer.stack_pointer(), depth - 1);
        assert!(sequencer.evaluate(&CONT).full_n);
    }
}

/// Every instruction and level that pops, with the Y it gives on an empty stack at uPC 0x123.
fn popping_cases() -> Vec<(&'static str, Inputs, u16, u16)> {
    use Instruction::*;
    // (name, inputs, register, expected Y)
    vec![
        ("CRTN pass", Inputs::new(CRTN), 0x456, EMPTY_TOS),
        ("LOOP pass", Inputs::new(LOOP), 0x456, 0x123),
        ("CJPP pass", Inputs::new(CJPP).with_d(0xABC), 0x456, 0xABC),
        ("RFCT R=0", Inputs::new(RFCT), 0, 0x123),
        (
            "TWB pass R!=0",
            Inputs::new(TWB).with_d(0xABC),
            0x456,
            0x123,
        ),
        ("TWB pass R=0", Inputs::new(TWB).with_d(0xABC), 0, 0x123),
        (
            "TWB fail R=0",
            Inputs::new(TWB).with_d(0xABC).with_cc(true),
            0,
            0xABC,
        ),
    ]
}

#[test]
fn a_pop_from_an_empty_stack_leaves_sp_at_zero_and_is_reported() {
    for variant in Variant::ALL {
        for (name, inputs, register, expected_y) in popping_cases() {
            let mut sequencer = Sequencer::new(variant)
                .with_upc(0x123)
                .with_register(register);
            let (outputs, events) = sequencer.step(&inputs);
            assert_eq!(outputs.y, expected_y, "{name}");
            assert!(events.pop_on_empty && !events.push_on_full, "{name}");
            assert_eq!(sequencer.stack_pointer(), 0, "{name}");
            assert_eq!(sequencer.stack(), &[] as &[u16], "{name}");
            assert_eq!(sequencer.tos(), EMPTY_TOS, "{name}");
            // The stack still works afterwards.
            let pushed = sequencer.upc();
            assert_eq!(sequencer.clock(&PUSH), Events::NONE);
            assert_eq!(sequencer.stack(), &[pushed], "{name}");
        }
    }
}

#[test]
fn the_same_pops_on_a_one_word_stack_are_not_reported() {
    for (name, inputs, register, _) in popping_cases() {
        let mut sequencer = Sequencer::new(Variant::Am2910)
            .with_upc(0x123)
            .with_register(register)
            .with_stack(&[0x789]);
        assert_eq!(sequencer.clock(&inputs), Events::NONE, "{name}");
        assert_eq!(sequencer.stack_pointer(), 0, "{name}");
    }
}

#[test]
fn reading_f_from_an_empty_stack_is_reported() {
    use Instruction::*;
    // CRTN pass, LOOP fail, RFCT and TWB fail with R != 0 take Y from F.
    let cases = [
        Inputs::new(CRTN),
        Inputs::new(LOOP).with_cc(true),
        Inputs::new(RFCT),
        Inputs::new(TWB).with_cc(true),
    ];
    for inputs in cases {
        let mut empty = Sequencer::new(Variant::Am2910)
            .with_upc(0x123)
            .with_register(7);
        let (outputs, events) = empty.step(&inputs);
        assert_eq!(outputs.y, EMPTY_TOS, "{}", inputs.instruction);
        assert!(events.empty_stack_read, "{}", inputs.instruction);

        let mut one_word = Sequencer::new(Variant::Am2910)
            .with_register(7)
            .with_stack(&[0x789]);
        let (outputs, events) = one_word.step(&inputs);
        assert_eq!(outputs.y, 0x789, "{}", inputs.instruction);
        assert!(!events.empty_stack_read, "{}", inputs.instruction);
    }
}

#[test]
fn jz_clears_the_stack_and_tos_then_reads_as_empty() {
    for variant in Variant::ALL {
        let mut sequencer = Sequencer::new(variant).with_stack(&[1, 2, 3, 4, 5, 6, 7, 8, 9, 10]);
        assert!(sequencer.is_full());
        assert_eq!(sequencer.clock(&Inputs::new(Instruction::JZ)), Events::NONE);
        assert_eq!(sequencer.stack_pointer(), 0);
        assert!(sequencer.evaluate(&CONT).full_n);
        let (outputs, events) = sequencer.step(&CRTN);
        assert_eq!(outputs.y, EMPTY_TOS);
        assert!(events.pop_on_empty && events.empty_stack_read);
    }
}

#[test]
fn crtn_loop_and_cjpp_pop_one_word_on_pass_and_hold_on_fail() {
    use Instruction::*;
    let start = Sequencer::new(Variant::Am2910)
        .with_upc(0x123)
        .with_stack(&[0x111, 0x222, 0x789]);
    // (instruction, Y on pass, Y on fail)
    for (instruction, pass_y, fail_y) in [
        (CRTN, 0x789, 0x123),
        (LOOP, 0x123, 0x789),
        (CJPP, 0xABC, 0x123),
    ] {
        let inputs = Inputs::new(instruction).with_d(0xABC);
        let mut passing = start.clone();
        assert_eq!(passing.step(&inputs).0.y, pass_y, "{instruction} pass");
        assert_eq!(passing.stack(), &[0x111, 0x222], "{instruction} pass");

        let mut failing = start.clone();
        assert_eq!(
            failing.step(&inputs.with_cc(true)).0.y,
            fail_y,
            "{instruction} fail"
        );
        assert_eq!(
            failing.stack(),
            &[0x111, 0x222, 0x789],
            "{instruction} fail"
        );
    }
}

/// Main at 0 calls level 1 at 100; level k calls level k+1 at 100k + 100, and the deepest level
/// returns at once. Every call site is followed by a CRTN; main halts at 2.
fn nested_calls(levels: u16) -> Vec<(u16, Word)> {
    let mut program = vec![(0, Word::new(Instruction::CJS).d(100))];
    for level in 1..=levels {
        let entry = 100 * level;
        if level < levels {
            program.push((entry, Word::new(Instruction::CJS).d(entry + 100)));
            program.push((entry + 1, Word::new(Instruction::CRTN)));
        } else {
            program.push((entry, Word::new(Instruction::CRTN)));
        }
    }
    program
}

#[test]
fn nested_subroutines_as_deep_as_the_stack_return_in_order() {
    for variant in Variant::ALL {
        let depth = u16::from(variant.stack_depth());
        // depth calls fill the stack exactly: main's and those of levels 1..depth-1.
        let result = run(variant, &nested_calls(depth), 2, 1000);
        assert!(result.halted, "{variant:?}");
        let mut expected: Vec<u16> = vec![0];
        expected.extend((1..=depth).map(|level| 100 * level));
        expected.extend((1..depth).rev().map(|level| 100 * level + 1));
        expected.push(1);
        assert_eq!(result.trace, expected, "{variant:?}");
        assert_eq!(result.events, [], "{variant:?}");
        assert_eq!(result.sequencer.stack_pointer(), 0);
    }
}

#[test]
fn one_call_deeper_than_the_stack_loses_a_return_address() {
    for variant in Variant::ALL {
        let depth = u16::from(variant.stack_depth());
        let result = run(variant, &nested_calls(depth + 1), 2, 1000);
        assert!(result.halted, "{variant:?}");
        // Level depth's call overwrote the return into level depth - 1, so after returning into
        // level depth the next return skips level depth - 1; main's return is still there.
        let mut expected: Vec<u16> = vec![0];
        expected.extend((1..=depth + 1).map(|level| 100 * level));
        expected.push(100 * depth + 1);
        expected.extend((1..depth - 1).rev().map(|level| 100 * level + 1));
        expected.push(1);
        assert_eq!(result.trace, expected, "{variant:?}");
        assert_eq!(result.events.len(), 1, "{variant:?}");
        let (address, events) = result.events[0];
        assert_eq!(address, 100 * depth, "{variant:?}: the overwriting CJS");
        assert!(events.push_on_full);
    }
}

#[test]
fn states_that_differ_only_in_popped_words_are_equal() {
    let fresh = Sequencer::new(Variant::Am2910).with_upc(0x124);
    let mut popped = Sequencer::new(Variant::Am2910).with_upc(0x123);
    popped.clock(&PUSH);
    popped.clock(&Inputs::new(Instruction::CJPP).with_d(0x124).with_ci(false));
    assert_eq!(popped.stack(), &[] as &[u16]);
    assert_eq!(popped, fresh);
    assert_ne!(popped, fresh.clone().with_stack(&[0x123]));
    assert_ne!(fresh, Sequencer::new(Variant::Am2910A).with_upc(0x124));
    assert_ne!(fresh, fresh.clone().with_register(1));
    assert_ne!(fresh, fresh.clone().with_upc(0x125));
}
