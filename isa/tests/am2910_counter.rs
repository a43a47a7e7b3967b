//! The Am2910 register/counter: N+1 passes with RPCT and RFCT, TWB's four cases, /RLD overriding
//! hold and decrement, PUSH's conditional load and 12-bit loads.

mod am2910_support;

use am2910_support::{Word, run};
use isa::am2910::{Events, Inputs, Instruction, Sequencer, Variant};

const COUNTS: [u16; 9] = [0, 1, 2, 3, 4, 100, 2048, 4094, 4095];
const BODY: u16 = 0x21;
const HALT: u16 = 0x3F;

#[test]
fn an_rpct_loop_preloaded_with_n_runs_n_plus_one_passes() {
    use Instruction::*;
    for count in COUNTS {
        // 0x20: LDCT N; 0x21: body; 0x22: RPCT back to the body; 0x23: jump to HALT.
        let program = [
            (0, Word::new(CJP).d(0x20)),
            (0x20, Word::new(LDCT).d(count)),
            (BODY, Word::new(CONT)),
            (0x22, Word::new(RPCT).d(BODY)),
            (0x23, Word::new(CJP).d(HALT)),
        ];
        let result = run(Variant::Am2910, &program, HALT, 20_000);
        assert!(result.halted, "N={count}");
        assert_eq!(
            result.visits[usize::from(BODY)],
            u32::from(count) + 1,
            "N={count}"
        );
        assert_eq!(result.sequencer.register(), 0, "N={count}");
        assert_eq!(result.events, [], "N={count}");
    }
}

#[test]
fn an_rfct_loop_preloaded_with_n_runs_n_plus_one_passes() {
    use Instruction::*;
    for variant in Variant::ALL {
        for count in COUNTS {
            // 0x20: PUSH 0x21 and load N (the test passes); 0x21: body; 0x22: RFCT.
            let program = [
                (0, Word::new(CJP).d(0x20)),
                (0x20, Word::new(PUSH).d(count)),
                (BODY, Word::new(CONT)),
                (0x22, Word::new(RFCT)),
                (0x23, Word::new(CJP).d(HALT)),
            ];
            let result = run(variant, &program, HALT, 20_000);
            assert!(result.halted, "N={count}");
            assert_eq!(
                result.visits[usize::from(BODY)],
                u32::from(count) + 1,
                "N={count}"
            );
            assert_eq!(result.sequencer.register(), 0, "N={count}");
            assert_eq!(result.sequencer.stack_pointer(), 0, "N={count}: popped");
            assert_eq!(result.events, [], "N={count}");
        }
    }
}

#[test]
fn an_rfct_loop_loaded_by_ldct_with_a_failing_push_runs_n_plus_one_passes() {
    use Instruction::*;
    for count in COUNTS {
        // The failing PUSH must not reload the counter with its D (0xFFF).
        let program = [
            (0, Word::new(LDCT).d(count)),
            (1, Word::new(PUSH).d(0xFFF).fail()),
            (2, Word::new(CONT)),
            (3, Word::new(RFCT)),
            (4, Word::new(CJP).d(HALT)),
        ];
        let result = run(Variant::Am2910, &program, HALT, 20_000);
        assert!(result.halted, "N={count}");
        assert_eq!(result.visits[2], u32::from(count) + 1, "N={count}");
    }
}

#[test]
fn a_twb_search_loop_runs_n_plus_one_passes_when_nothing_is_found() {
    use Instruction::*;
    for count in COUNTS {
        // 0x20: PUSH 0x21, load N; 0x21: body; 0x22: TWB, exit to 0x30 when the count runs out.
        let program = |found: bool| {
            let twb = Word::new(TWB).d(0x30);
            [
                (0, Word::new(CJP).d(0x20)),
                (0x20, Word::new(PUSH).d(count)),
                (BODY, Word::new(CONT)),
                (0x22, if found { twb } else { twb.fail() }),
                (0x23, Word::new(CJP).d(HALT)),
                (0x30, Word::new(CJP).d(HALT)),
            ]
        };
        let result = run(Variant::Am2910, &program(false), HALT, 20_000);
        assert!(result.halted, "N={count}");
        assert_eq!(
            result.visits[usize::from(BODY)],
            u32::from(count) + 1,
            "N={count}"
        );
        assert_eq!(result.visits[0x30], 1, "N={count}: exit through D");
        assert_eq!(result.visits[0x23], 0, "N={count}");
        assert_eq!(result.sequencer.stack_pointer(), 0, "N={count}");

        let result = run(Variant::Am2910, &program(true), HALT, 20_000);
        assert_eq!(result.visits[usize::from(BODY)], 1, "N={count}: found");
        assert_eq!(result.visits[0x23], 1, "N={count}: continue");
        assert_eq!(result.sequencer.stack_pointer(), 0, "N={count}");
        assert_eq!(
            result.sequencer.register(),
            count.saturating_sub(1),
            "N={count}: decremented once"
        );
    }
}

#[test]
fn twb_four_cases() {
    let start = |register| {
        Sequencer::new(Variant::Am2910)
            .with_upc(0x123)
            .with_register(register)
            .with_stack(&[0x111, 0x789])
    };
    let twb = Inputs::new(Instruction::TWB).with_d(0xABC);
    // (R, CC HIGH = fail, Y, stack after, R after)
    let cases: [(u16, bool, u16, &[u16], u16); 4] = [
        (5, true, 0x789, &[0x111, 0x789], 4),
        (5, false, 0x123, &[0x111], 4),
        (0, true, 0xABC, &[0x111], 0),
        (0, false, 0x123, &[0x111], 0),
    ];
    for (register, cc, y, stack, register_after) in cases {
        let mut sequencer = start(register);
        let (outputs, events) = sequencer.step(&twb.with_cc(cc));
        let case = format!("R={register} CC={cc}");
        assert_eq!(outputs.y, y, "{case}");
        assert_eq!(events, Events::NONE, "{case}");
        assert_eq!(sequencer.stack(), stack, "{case}");
        assert_eq!(sequencer.register(), register_after, "{case}");
        assert_eq!(sequencer.upc(), y + 1, "{case}");
    }
}

#[test]
fn rld_low_loads_d_in_every_instruction_and_overrides_hold_and_decrement() {
    for instruction in Instruction::ALL {
        for register in [0, 5] {
            for cc in [false, true] {
                let mut sequencer = Sequencer::new(Variant::Am2910)
                    .with_register(register)
                    .with_stack(&[0x789]);
                let inputs = Inputs::new(instruction)
                    .with_d(0xABC)
                    .with_cc(cc)
                    .with_rld_n(false);
                sequencer.clock(&inputs);
                assert_eq!(
                    sequencer.register(),
                    0xABC,
                    "{instruction} R={register} CC={cc}"
                );
            }
        }
    }
}

#[test]
fn rld_does_not_change_the_register_test_of_the_same_cycle() {
    let rpct = Inputs::new(Instruction::RPCT).with_rld_n(false);
    // R = 5 would decrement to 4: /RLD loads D instead, and Y is still D because R != 0.
    let mut sequencer = Sequencer::new(Variant::Am2910)
        .with_upc(0x123)
        .with_register(5);
    assert_eq!(sequencer.step(&rpct.with_d(0xABC)).0.y, 0xABC);
    assert_eq!(sequencer.register(), 0xABC);
    // R = 0 falls through even though D (7) is loaded at the same edge.
    let mut sequencer = Sequencer::new(Variant::Am2910)
        .with_upc(0x123)
        .with_register(0);
    assert_eq!(sequencer.step(&rpct.with_d(7)).0.y, 0x123);
    assert_eq!(sequencer.register(), 7);
    // R = 1 with D = 0 loaded: the test saw 1, so the jump to D = 0 is taken.
    let mut sequencer = Sequencer::new(Variant::Am2910)
        .with_upc(0x123)
        .with_register(1);
    assert_eq!(sequencer.step(&rpct.with_d(0)).0.y, 0);
    assert_eq!(sequencer.register(), 0);
}

#[test]
fn push_loads_the_register_only_when_the_test_passes() {
    // (CC, /CCEN, loads)
    for (cc, ccen_n, loads) in [
        (false, false, true),
        (true, true, true),
        (false, true, true),
        (true, false, false),
    ] {
        let mut sequencer = Sequencer::new(Variant::Am2910)
            .with_upc(0x123)
            .with_register(0x456);
        let inputs = Inputs::new(Instruction::PUSH)
            .with_d(0xABC)
            .with_cc(cc)
            .with_ccen_n(ccen_n);
        let (outputs, _) = sequencer.step(&inputs);
        let case = format!("CC={cc} /CCEN={ccen_n}");
        assert_eq!(outputs.y, 0x123, "{case}");
        assert_eq!(sequencer.stack(), &[0x123], "{case}: always pushes");
        assert_eq!(
            sequencer.register(),
            if loads { 0xABC } else { 0x456 },
            "{case}"
        );
    }
}

#[test]
fn loads_keep_twelve_bits() {
    let mut sequencer = Sequencer::new(Variant::Am2910);
    sequencer.clock(&Inputs::new(Instruction::LDCT).with_d(0xFFFF));
    assert_eq!(sequencer.register(), 0xFFF);
    let (outputs, _) = sequencer.step(&Inputs::new(Instruction::JRP).with_cc(true));
    assert_eq!(outputs.y, 0xFFF, "Y from R");
}
