//! For random small programs, the static bounds equal the longest and the shortest of the
//! concrete paths, enumerated by brute force through the `isa` Am2910 model (every pass/fail
//! choice, every map target), and the reported paths are concrete paths of those lengths.

mod support;

use bound::{Error, Query, analyze};
use isa::am2910::{Inputs, Instruction, Sequencer, Variant};
use isa::image::RomImage;
use isa::microword::{Condition, CounterLoad, Decoded, Microword, YDest};
use proptest::prelude::*;
use std::collections::HashSet;
use support::Program;

/// One generated word: a kind and two random numbers that pick its target, count or condition.
type Gene = (u8, u16, u16);

const CONDITIONS: [Condition; 4] = [
    Condition::ALWAYS,
    Condition::Z,
    Condition::N,
    Condition::TICK,
];

/// The main part at 0..main.len(), `end` right after it, then the subroutines. Every branch goes
/// forward (or to a later subroutine), so the program is acyclic, except for the counter loops
/// that `counted` allows (an RPCT on itself, bounded by the known counter).
fn program(main: &[Gene], subs: &[Vec<Gene>], counted: bool) -> (Program, Vec<u16>) {
    let mut p = Program::new();
    let end = main.len() as u16;
    let mut sub_at = Vec::new();
    let mut at = end + 1;
    for s in subs {
        sub_at.push(at);
        at += s.len() as u16 + 1;
    }
    // The map targets are the last two words of main and `end`; a JMAP may only sit before them.
    let map_targets: Vec<u16> = [end.saturating_sub(2), end.saturating_sub(1), end].into();
    p.label("start");
    for (pc, &(kind, x, y)) in main.iter().enumerate() {
        let pc = pc as u16;
        let cc = CONDITIONS[usize::from(y % 4)];
        let forward = pc + 1 + x % (end - pc);
        match kind % 9 {
            0 => {
                p.op(Instruction::CONT);
            }
            1 => {
                p.op(Instruction::LDCT).ba(x % 4);
            }
            2 | 3 => {
                p.op(Instruction::CJP).when(cc).ba(forward);
            }
            4 if !subs.is_empty() => {
                p.op(Instruction::CJS)
                    .when(cc)
                    .ba(sub_at[usize::from(x) % subs.len()]);
            }
            5 if pc + 2 < map_targets[0] => {
                p.op(Instruction::JMAP);
            }
            6 if y % 8 == 0 => {
                p.op(Instruction::CONT).halt();
            }
            7 if counted => {
                p.op(Instruction::RPCT).ba(pc);
            }
            8 => {
                p.op(Instruction::CONT).rld().ba(x % 3);
            }
            _ => {
                p.op(Instruction::CJPP).when(cc).ba(forward);
            }
        }
    }
    p.label("end").op(Instruction::CONT);
    for (i, s) in subs.iter().enumerate() {
        let base = sub_at[i];
        let last = base + s.len() as u16;
        p.label(&format!("sub{i}"));
        for (j, &(kind, x, y)) in s.iter().enumerate() {
            let pc = base + j as u16;
            let cc = CONDITIONS[usize::from(y % 4)];
            match kind % 4 {
                0 => {
                    p.op(Instruction::CONT);
                }
                1 => {
                    p.op(Instruction::CJP).when(cc).ba(pc + 1 + x % (last - pc));
                }
                2 if i + 1 < subs.len() => {
                    let callee = i + 1 + usize::from(x) % (subs.len() - i - 1);
                    p.op(Instruction::CJS).when(cc).ba(sub_at[callee]);
                }
                _ => {
                    p.op(Instruction::CRTN).when(cc);
                }
            }
        }
        p.op(Instruction::CRTN);
    }
    (p, map_targets)
}

/// Every concrete path from `from` until control reaches `end`, as the addresses executed, by
/// running the `isa` sequencer through every choice of condition level and map target.
fn concrete_paths(image: &RomImage, from: u16, end: u16, map_targets: &[u16]) -> Vec<Vec<u16>> {
    let mut out = Vec::new();
    // The analysis is told the counter starts at 0, as the sequencer model's does.
    let start = Sequencer::new(Variant::Am2910).with_upc(from + 1);
    let mut todo = vec![(start, from, Vec::new())];
    while let Some((seq, pc, mut path)) = todo.pop() {
        assert!(path.len() < 10_000, "a generated program loops");
        path.push(pc);
        let word: Decoded = image
            .get(usize::from(pc))
            .map(Microword::decode)
            .expect("programmed");
        if word.ydst == YDest::HALT {
            continue;
        }
        let levels: &[Option<bool>] = if word.cc == Condition::ALWAYS {
            &[None]
        } else {
            &[Some(false), Some(true)]
        };
        let ds: Vec<u16> = if word.seq == Instruction::JMAP {
            map_targets.to_vec()
        } else {
            vec![word.ba]
        };
        for &level in levels {
            for &d in &ds {
                let inputs = Inputs::new(word.seq)
                    .with_d(d)
                    .with_ccen_n(level.is_none())
                    .with_cc(level.unwrap_or(false))
                    .with_rld_n(word.rld != CounterLoad::LOAD);
                let mut next = seq.clone();
                let (outputs, _) = next.step(&inputs);
                if outputs.y == end {
                    out.push(path.clone());
                } else {
                    todo.push((next, outputs.y, path.clone()));
                }
            }
        }
    }
    out
}

fn check(main: &[Gene], subs: &[Vec<Gene>], counted: bool) -> Result<(), TestCaseError> {
    let (p, map_targets) = program(main, subs, counted);
    let (image, symbols) = p.build();
    let end = p.address_of("end");
    let mut query = Query::new(0, end);
    query.map_targets = map_targets.clone();
    query.counter = Some(0);
    let paths = concrete_paths(&image, 0, end, &map_targets);
    let result = analyze(&image, &symbols, &query);
    if paths.is_empty() {
        prop_assert!(
            matches!(result, Err(Error::Unreachable { .. })),
            "{result:?}"
        );
        return Ok(());
    }
    let bound = result.map_err(|e| TestCaseError::fail(e.to_string()))?;
    let longest = paths.iter().map(Vec::len).max().unwrap() as u64;
    let shortest = paths.iter().map(Vec::len).min().unwrap() as u64;
    for path in &paths {
        prop_assert!(bound.worst_cycles >= path.len() as u64);
        prop_assert!(bound.best_cycles <= path.len() as u64);
    }
    prop_assert_eq!(bound.worst_cycles, longest, "the bound is achieved");
    prop_assert_eq!(bound.best_cycles, shortest);
    let set: HashSet<&Vec<u16>> = paths.iter().collect();
    let worst = bound.worst_path.addresses();
    let best = bound.best_path.addresses();
    prop_assert_eq!(worst.len() as u64, longest);
    prop_assert!(
        set.contains(&worst),
        "the worst path {:?} is a concrete path",
        worst
    );
    prop_assert!(
        set.contains(&best),
        "the best path {:?} is a concrete path",
        best
    );
    Ok(())
}

fn gene() -> impl Strategy<Value = Gene> {
    (any::<u8>(), any::<u16>(), any::<u16>())
}

fn genes() -> impl Strategy<Value = (Vec<Gene>, Vec<Vec<Gene>>)> {
    (
        prop::collection::vec(gene(), 1..12),
        prop::collection::vec(prop::collection::vec(gene(), 0..5), 0..4),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn the_static_bounds_are_the_extremes_of_the_concrete_paths_of_acyclic_programs(
        (main, subs) in genes()
    ) {
        check(&main, &subs, false)?;
    }

    #[test]
    fn the_static_bounds_are_the_extremes_of_the_concrete_paths_with_counter_loops(
        (main, subs) in genes()
    ) {
        check(&main, &subs, true)?;
    }
}

#[test]
fn the_generator_makes_calls_dispatches_and_halts() {
    // A fixed program of each kind, so a generator that silently stopped making them would fail.
    let main: Vec<Gene> = vec![
        (4, 0, 1),
        (5, 0, 0),
        (2, 0, 1),
        (0, 0, 0),
        (6, 0, 8),
        (0, 0, 0),
    ];
    let subs = vec![vec![(2, 0, 1), (3, 0, 1)], vec![(1, 0, 2)]];
    let (p, map_targets) = program(&main, &subs, false);
    let (image, _) = p.build();
    let seqs: Vec<Instruction> = image.programmed().map(|(_, w)| w.decode().seq).collect();
    for wanted in [
        Instruction::CJS,
        Instruction::JMAP,
        Instruction::CJP,
        Instruction::CRTN,
    ] {
        assert!(seqs.contains(&wanted), "{wanted:?} in {seqs:?}");
    }
    assert!(
        image
            .programmed()
            .any(|(_, w)| w.decode().ydst == YDest::HALT)
    );
    let paths = concrete_paths(&image, 0, p.address_of("end"), &map_targets);
    assert!(paths.len() > 2, "{paths:?}");
    check(&main, &subs, false).unwrap();
}
