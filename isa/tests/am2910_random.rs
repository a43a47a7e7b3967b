//! Random input sequences against the Am2910 model: nothing panics, and invariants that follow
//! from the data sheet hold at every edge (12-bit paths, one enable, /FULL from SP, uPC = Y + CI,
//! stack and register effects of the cycle's action, events exactly when they happen).

use isa::am2910::{
    ADDRESS_MASK, EMPTY_TOS, Events, Inputs, Instruction, RegisterOp, Sequencer, StackOp, Variant,
    YSource,
};
use proptest::prelude::*;

fn inputs() -> impl Strategy<Value = Inputs> {
    // Codes 16..20 add extra pushes, so full stacks are common even at depth 9.
    (
        0u8..20,
        any::<bool>(),
        any::<bool>(),
        prop::bool::weighted(0.9),
        prop::bool::weighted(0.8),
        any::<u16>(),
    )
        .prop_map(|(code, cc, ccen_n, rld_n, ci, d)| {
            let code = match code {
                16 | 18 => Instruction::PUSH.code(),
                17 => Instruction::CJS.code(),
                19 => Instruction::JSRP.code(),
                code => code,
            };
            Inputs {
                instruction: Instruction::from_code(code),
                cc,
                ccen_n,
                rld_n,
                ci,
                d,
            }
        })
}

/// Checks one edge; `shadow` is the expected stack, kept with a plain `Vec`.
fn check_edge(sequencer: &mut Sequencer, inputs: &Inputs, shadow: &mut Vec<u16>) {
    let depth = usize::from(sequencer.variant().stack_depth());
    let before = sequencer.clone();
    let action = before.action(inputs);
    let outputs = before.evaluate(inputs);
    assert_eq!(before.evaluate(inputs), outputs, "evaluate is pure");

    assert!(outputs.y <= ADDRESS_MASK);
    let lows = [outputs.pl_n, outputs.map_n, outputs.vect_n]
        .into_iter()
        .filter(|&level| !level)
        .count();
    assert_eq!(lows, 1);
    assert_eq!(outputs.enable(), inputs.instruction.enable());
    assert_eq!(outputs.full_n, shadow.len() < depth);
    let expected_y = match action.y {
        YSource::PC => before.upc(),
        YSource::D => inputs.d & ADDRESS_MASK,
        YSource::R => before.register(),
        YSource::F => shadow.last().copied().unwrap_or(EMPTY_TOS),
        YSource::Zero => 0,
    };
    assert_eq!(outputs.y, expected_y);

    let mut clocked = before.clone();
    let events = clocked.clock(inputs);
    let (step_outputs, step_events) = sequencer.step(inputs);
    assert_eq!((step_outputs, step_events), (outputs, events));
    assert_eq!(*sequencer, clocked);

    let mut expected_events = Events {
        empty_stack_read: action.y == YSource::F && shadow.is_empty(),
        ..Events::NONE
    };
    match action.stack {
        StackOp::Hold => {}
        StackOp::Push if shadow.len() == depth => {
            *shadow.last_mut().unwrap() = before.upc();
            expected_events.push_on_full = true;
        }
        StackOp::Push => shadow.push(before.upc()),
        StackOp::Pop => expected_events.pop_on_empty = shadow.pop().is_none(),
        StackOp::Clear => shadow.clear(),
    }
    assert_eq!(events, expected_events);
    assert_eq!(sequencer.stack(), shadow.as_slice());
    assert_eq!(usize::from(sequencer.stack_pointer()), shadow.len());
    assert!(sequencer.stack().iter().all(|&word| word <= ADDRESS_MASK));

    let expected_register = if !inputs.rld_n {
        inputs.d & ADDRESS_MASK
    } else {
        match action.register {
            RegisterOp::Hold => before.register(),
            RegisterOp::Load => inputs.d & ADDRESS_MASK,
            RegisterOp::Decrement => {
                assert_ne!(before.register(), 0, "decrement only when R != 0");
                before.register() - 1
            }
        }
    };
    assert_eq!(sequencer.register(), expected_register);
    assert_eq!(
        sequencer.upc(),
        (outputs.y + u16::from(inputs.ci)) & ADDRESS_MASK
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_input_sequences_keep_the_invariants(
        nine_deep in any::<bool>(),
        upc in any::<u16>(),
        register in any::<u16>(),
        sequence in prop::collection::vec(inputs(), 1..400),
    ) {
        let variant = if nine_deep { Variant::Am2910A } else { Variant::Am2910 };
        let mut sequencer = Sequencer::new(variant).with_upc(upc).with_register(register);
        prop_assert!(sequencer.upc() <= ADDRESS_MASK && sequencer.register() <= ADDRESS_MASK);
        let mut shadow = Vec::new();
        for inputs in &sequence {
            check_edge(&mut sequencer, inputs, &mut shadow);
        }
    }

    #[test]
    fn with_stack_keeps_at_most_the_depth(
        nine_deep in any::<bool>(),
        words in prop::collection::vec(any::<u16>(), 0..20),
    ) {
        let variant = if nine_deep { Variant::Am2910A } else { Variant::Am2910 };
        let depth = usize::from(variant.stack_depth());
        let sequencer = Sequencer::new(variant).with_stack(&words);
        let mut expected: Vec<u16> = words.iter().map(|&word| word & ADDRESS_MASK).collect();
        if expected.len() > depth {
            let last = expected[expected.len() - 1];
            expected.truncate(depth);
            expected[depth - 1] = last;
        }
        prop_assert_eq!(sequencer.stack(), expected.as_slice());
        prop_assert_eq!(sequencer.tos(), expected.last().copied().unwrap_or(EMPTY_TOS));
    }
}
