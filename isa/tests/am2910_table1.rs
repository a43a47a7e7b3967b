//! Table I of the Am2910 data sheet, as text lines in `data/am2910/table1.txt`, against the model:
//! both the table-level [`Instruction::action`] and the pin-level [`Sequencer`].

use isa::am2910::{
    Action, Enable, Events, Inputs, Instruction, RegisterOp, Sequencer, StackOp, Variant, YSource,
};

const TABLE: &str = include_str!("data/am2910/table1.txt");

/// The register condition a line applies to.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RegisterCase {
    Zero,
    NonZero,
    Either,
}

impl RegisterCase {
    fn covers(self, register_zero: bool) -> bool {
        match self {
            Self::Zero => register_zero,
            Self::NonZero => !register_zero,
            Self::Either => true,
        }
    }
}

#[derive(Debug)]
struct Line {
    number: usize,
    instruction: Instruction,
    pass: bool,
    register_case: RegisterCase,
    action: Action,
    enable: Enable,
}

fn named<T: Copy>(all: &[T], name: impl Fn(T) -> &'static str, token: &str, line: usize) -> T {
    all.iter()
        .copied()
        .find(|&value| name(value) == token)
        .unwrap_or_else(|| panic!("line {line}: unknown name {token:?}"))
}

fn lines() -> Vec<Line> {
    let mut lines = Vec::new();
    for (index, text) in TABLE.lines().enumerate() {
        let number = index + 1;
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = text.split_whitespace().collect();
        assert_eq!(fields.len(), 8, "line {number}: {text:?}");
        let code: u8 = fields[0].parse().expect("code");
        assert!(code < 16, "line {number}: code {code}");
        let instruction = Instruction::from_code(code);
        assert_eq!(instruction.mnemonic(), fields[1], "line {number}: mnemonic");
        let pass = match fields[2] {
            "pass" => true,
            "fail" => false,
            other => panic!("line {number}: test {other:?}"),
        };
        let register_case = match fields[3] {
            "0" => RegisterCase::Zero,
            "nz" => RegisterCase::NonZero,
            "-" => RegisterCase::Either,
            other => panic!("line {number}: R {other:?}"),
        };
        let action = Action {
            y: named(&YSource::ALL, YSource::name, fields[4], number),
            stack: named(&StackOp::ALL, StackOp::name, fields[5], number),
            register: named(&RegisterOp::ALL, RegisterOp::name, fields[6], number),
        };
        let enable = named(&Enable::ALL, Enable::name, fields[7], number);
        lines.push(Line {
            number,
            instruction,
            pass,
            register_case,
            action,
            enable,
        });
    }
    lines
}

/// The line for one case; panics unless exactly one line covers it.
fn line_for(lines: &[Line], instruction: Instruction, pass: bool, register_zero: bool) -> &Line {
    let matching: Vec<&Line> = lines
        .iter()
        .filter(|line| {
            line.instruction == instruction
                && line.pass == pass
                && line.register_case.covers(register_zero)
        })
        .collect();
    assert_eq!(
        matching.len(),
        1,
        "{instruction} pass={pass} R=0:{register_zero}: {matching:?}"
    );
    matching[0]
}

/// The (CC, /CCEN) levels that give this test result.
fn condition_levels(pass: bool) -> &'static [(bool, bool)] {
    if pass {
        &[(false, false), (false, true), (true, true)]
    } else {
        &[(true, false)]
    }
}

#[test]
fn the_file_covers_every_case_exactly_once() {
    let lines = lines();
    assert_eq!(lines.len(), 38);
    for instruction in Instruction::ALL {
        for pass in [false, true] {
            for register_zero in [false, true] {
                line_for(&lines, instruction, pass, register_zero);
            }
        }
    }
}

#[test]
fn instruction_action_and_enable_follow_the_file() {
    let lines = lines();
    for instruction in Instruction::ALL {
        for pass in [false, true] {
            for register_zero in [false, true] {
                let line = line_for(&lines, instruction, pass, register_zero);
                assert_eq!(
                    instruction.action(pass, register_zero),
                    line.action,
                    "line {}: R=0:{register_zero}",
                    line.number
                );
                assert_eq!(instruction.enable(), line.enable, "line {}", line.number);
            }
        }
    }
}

// Distinct 12-bit values, so every Y source and every stack action can be told apart.
const UPC: u16 = 0x123;
const REGISTER: u16 = 0x456;
const BELOW_TOS: u16 = 0x222;
const TOS: u16 = 0x789;
const BOTTOM: u16 = 0x111;
const D: u16 = 0xABC;
/// D as driven, with junk above bit 11 that the chip must ignore.
const D_PINS: u16 = 0x5000 | D;

#[test]
fn the_sequencer_follows_the_file_at_the_pins() {
    let lines = lines();
    for line in &lines {
        let registers: &[u16] = match line.register_case {
            RegisterCase::Zero => &[0],
            RegisterCase::NonZero => &[REGISTER],
            RegisterCase::Either => &[0, REGISTER],
        };
        for variant in Variant::ALL {
            for &register in registers {
                for &(cc, ccen_n) in condition_levels(line.pass) {
                    for ci in [false, true] {
                        check_line(line, variant, register, cc, ccen_n, ci);
                    }
                }
            }
        }
    }
}

fn check_line(line: &Line, variant: Variant, register: u16, cc: bool, ccen_n: bool, ci: bool) {
    let context = format!(
        "line {} ({}): {variant:?} R={register:#x} CC={cc} /CCEN={ccen_n} CI={ci}",
        line.number, line.instruction
    );
    let before = Sequencer::new(variant)
        .with_upc(UPC)
        .with_register(register)
        .with_stack(&[BOTTOM, BELOW_TOS, TOS]);
    let inputs = Inputs::new(line.instruction)
        .with_d(D_PINS)
        .with_cc(cc)
        .with_ccen_n(ccen_n)
        .with_ci(ci);
    assert_eq!(inputs.condition_passes(), line.pass, "{context}");

    let outputs = before.evaluate(&inputs);
    let expected_y = match line.action.y {
        YSource::PC => UPC,
        YSource::D => D,
        YSource::R => register,
        YSource::F => TOS,
        YSource::Zero => 0,
    };
    assert_eq!(outputs.y, expected_y, "{context}: Y");
    assert_eq!(outputs.enable(), line.enable, "{context}: enable");
    let lows = [outputs.pl_n, outputs.map_n, outputs.vect_n]
        .iter()
        .filter(|&&level| !level)
        .count();
    assert_eq!(lows, 1, "{context}: exactly one enable LOW");
    assert!(outputs.full_n, "{context}: /FULL");
    assert_eq!(before.action(&inputs), line.action, "{context}: action");

    let mut after = before.clone();
    let events = after.clock(&inputs);
    assert_eq!(events, Events::NONE, "{context}: events");
    assert_eq!(after.upc(), expected_y + u16::from(ci), "{context}: uPC");
    let expected_stack: &[u16] = match line.action.stack {
        StackOp::Hold => &[BOTTOM, BELOW_TOS, TOS],
        StackOp::Push => &[BOTTOM, BELOW_TOS, TOS, UPC],
        StackOp::Pop => &[BOTTOM, BELOW_TOS],
        StackOp::Clear => &[],
    };
    assert_eq!(after.stack(), expected_stack, "{context}: stack");
    assert_eq!(
        usize::from(after.stack_pointer()),
        expected_stack.len(),
        "{context}: SP"
    );
    let expected_register = match line.action.register {
        RegisterOp::Hold => register,
        RegisterOp::Load => D,
        RegisterOp::Decrement => register - 1,
    };
    assert_eq!(after.register(), expected_register, "{context}: register");

    // step is evaluate and clock in one.
    let mut stepped = before.clone();
    assert_eq!(stepped.step(&inputs), (outputs, events), "{context}: step");
    assert_eq!(stepped, after, "{context}: step state");
}

#[test]
fn ccen_high_forces_a_pass_for_every_conditional_instruction() {
    let lines = lines();
    let mut conditional = Vec::new();
    let mut conditional_branch = Vec::new();
    for instruction in Instruction::ALL {
        for register_zero in [false, true] {
            let pass = line_for(&lines, instruction, true, register_zero).action;
            let fail = line_for(&lines, instruction, false, register_zero).action;
            if pass != fail && !conditional.contains(&instruction) {
                conditional.push(instruction);
            }
            if (pass.y, pass.stack) != (fail.y, fail.stack)
                && !conditional_branch.contains(&instruction)
            {
                conditional_branch.push(instruction);
            }
            let register = if register_zero { 0 } else { REGISTER };
            let sequencer = Sequencer::new(Variant::Am2910)
                .with_register(register)
                .with_stack(&[TOS]);
            for cc in [false, true] {
                let inputs = Inputs::new(instruction).with_cc(cc).with_ccen_n(true);
                assert_eq!(
                    sequencer.action(&inputs),
                    pass,
                    "{instruction} R={register} CC={cc} /CCEN HIGH"
                );
            }
            // And with /CCEN LOW, CC decides.
            let failing = Inputs::new(instruction).with_cc(true);
            assert_eq!(sequencer.action(&failing), fail, "{instruction} fails");
        }
    }
    // [DS10]: CC is a test in 9 instructions' branching, 10 counting PUSH's conditional load.
    use Instruction::*;
    assert_eq!(
        conditional_branch,
        [CJS, CJP, JSRP, CJV, JRP, CRTN, CJPP, LOOP, TWB]
    );
    assert_eq!(
        conditional,
        [CJS, CJP, PUSH, JSRP, CJV, JRP, CRTN, CJPP, LOOP, TWB]
    );
}
