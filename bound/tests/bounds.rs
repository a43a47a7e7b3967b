//! Bounds of small programs whose cycle counts can be worked out by hand.

mod support;

use bound::{
    EndCycle, Ending, Error, Exclusion, LoopBound, LoopCause, Query, Returns, Step, analyze,
};
use isa::am2910::Instruction::*;
use isa::image::{RomImage, SymbolMap};
use isa::microword::Condition::{MBOX, TICK, Z};
use support::Program;

fn between(p: &Program, from: &str, to: &str) -> (RomImage, SymbolMap, Query) {
    let (image, symbols) = p.build();
    let query = Query::between(&symbols, from, to).expect("labels exist");
    (image, symbols, query)
}

fn cycles(p: &Program, from: &str, to: &str) -> (u64, u64) {
    let (image, symbols, query) = between(p, from, to);
    let b = analyze(&image, &symbols, &query).expect("bounded");
    assert_eq!(
        b.worst_path.cycles(),
        b.worst_cycles,
        "the worst path takes the worst case"
    );
    assert_eq!(
        b.best_path.cycles(),
        b.best_cycles,
        "the best path takes the best case"
    );
    (b.worst_cycles, b.best_cycles)
}

#[test]
fn straight_line_counts_every_word_up_to_the_end() {
    let mut p = Program::new();
    p.label("start").conts(4).label("end").op(CONT);
    let (image, symbols, mut query) = between(&p, "start", "end");
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (4, 4));
    assert_eq!(b.worst_path.addresses(), [0, 1, 2, 3]);
    assert_eq!(
        b.worst_path.end,
        Ending::Reached(bound::Place::new(&symbols, 4))
    );
    assert_eq!(
        b.worst_path.steps[1],
        Step::Word(bound::Place::new(&symbols, 1))
    );
    assert_eq!(b.worst_path.steps.len(), 4, "no loop to compress");

    query.end_cycle = EndCycle::Included;
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (5, 5));
    assert_eq!(b.worst_path.addresses(), [0, 1, 2, 3, 4]);
}

/// start; CJP Z else; `then_len` words; CJP join; else: `else_len` words; join.
fn if_else(then_len: usize, else_len: usize) -> Program {
    let mut p = Program::new();
    p.label("start").op(CONT);
    p.op(CJP).when(Z).to("else");
    p.conts(then_len).op(CJP).to("join");
    p.label("else").conts(else_len);
    p.label("join").op(CONT);
    p
}

#[test]
fn if_else_takes_the_longer_arm_for_the_worst_and_the_shorter_for_the_best() {
    // then: 2 + 3 + 1 (the jump to join); else: 2 + 1.
    assert_eq!(cycles(&if_else(3, 1), "start", "join"), (6, 3));
    // then: 2 + 1 + 1; else: 2 + 5.
    assert_eq!(cycles(&if_else(1, 5), "start", "join"), (7, 4));
}

#[test]
fn the_worst_path_goes_through_the_longer_arm() {
    let p = if_else(1, 5);
    let (image, symbols, query) = between(&p, "start", "join");
    let b = analyze(&image, &symbols, &query).unwrap();
    let else_ = p.address_of("else");
    assert_eq!(
        b.worst_path.addresses(),
        [0, 1, else_, else_ + 1, else_ + 2, else_ + 3, else_ + 4]
    );
    assert_eq!(b.best_path.addresses(), [0, 1, 2, 3]);
}

#[test]
fn nested_subroutine_calls_return_where_they_were_called_from() {
    let mut p = Program::new();
    p.label("main").op(CJS).to("outer");
    p.op(CONT);
    p.op(CJS).to("outer"); // called twice: each return goes to its own caller
    p.label("end").op(CONT);
    // outer: 1 + call inner + 1 + return = 3 + inner.
    p.label("outer").op(CONT);
    p.op(CJS).to("inner");
    p.op(CONT);
    p.op(CRTN);
    // inner: CONT; CRTN Z (pass: return after 2), else two more words: 4.
    p.label("inner").op(CONT);
    p.op(CRTN).when(Z);
    p.op(CONT);
    p.op(CRTN);
    // main: CJS, CONT, CJS = 3, plus outer twice: 2 * (4 + inner).
    let worst = 3 + 2 * (4 + 4);
    let best = 3 + 2 * (4 + 2);
    assert_eq!(cycles(&p, "main", "end"), (worst, best));
}

#[test]
fn a_subroutine_bound_ends_at_its_return() {
    let mut p = Program::new();
    p.label("sub").op(CONT);
    p.op(CRTN).when(Z);
    p.conts(3).op(CRTN);
    let (image, symbols) = p.build();
    let mut query = Query::new(0, 0);
    query.to.clear();
    assert_eq!(analyze(&image, &symbols, &query), Err(Error::NoEnd));
    query.returns = Returns::End;
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (6, 2));
    assert_eq!(b.worst_path.end, Ending::Returned);
    query.returns = Returns::Error;
    query.to = vec![99];
    assert!(matches!(
        analyze(&image, &symbols, &query),
        Err(Error::UnknownReturn { .. })
    ));
}

#[test]
fn calls_deeper_than_the_stack_are_an_error() {
    let mut p = Program::new();
    p.label("main").op(CJS).to("a");
    p.label("end").op(CONT);
    p.label("a").op(CJS).to("b");
    p.op(CRTN);
    p.label("b").op(CRTN);
    let (image, symbols, mut query) = between(&p, "main", "end");
    // main, a, b, a+1 (the CRTN back to main's end).
    assert_eq!(analyze(&image, &symbols, &query).unwrap().worst_cycles, 4);
    query.stack_depth = 1;
    match analyze(&image, &symbols, &query) {
        Err(Error::StackOverflow { at, depth: 1 }) => assert_eq!(at.name, "a"),
        other => panic!("{other:?}"),
    }
}

/// LDCT n; body: `body` words; RPCT body; end.
fn rpct_loop(n: u16, body: usize) -> Program {
    let mut p = Program::new();
    p.label("start").op(LDCT).ba(n);
    p.label("body").conts(body);
    p.op(RPCT).to("body");
    p.label("end").op(CONT);
    p
}

#[test]
fn an_ldct_rpct_loop_runs_n_plus_one_passes() {
    for n in [0u16, 1, 2, 7, 100, 4095] {
        let passes = u64::from(n) + 1;
        assert_eq!(
            cycles(&rpct_loop(n, 2), "start", "end"),
            (1 + 3 * passes, 1 + 3 * passes),
            "n={n}"
        );
    }
}

#[test]
fn an_rpct_loop_compresses_to_one_repeat_in_the_path() {
    let p = rpct_loop(9, 1);
    let (image, symbols, query) = between(&p, "start", "end");
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!(b.worst_cycles, 21);
    assert_eq!(b.worst_path.steps.len(), 2, "{:#?}", b.worst_path.steps);
    match &b.worst_path.steps[1] {
        Step::Repeat { times: 10, body } => {
            let names: Vec<&str> = body
                .iter()
                .map(|s| match s {
                    Step::Word(p) => p.name.as_str(),
                    Step::Repeat { .. } => "repeat",
                })
                .collect();
            assert_eq!(names, ["body", "body+1"]);
        }
        other => panic!("{other:?}"),
    }
    let text = b.to_string();
    assert!(text.contains("10 x {"), "{text}");
    assert!(text.contains("worst case: 21 cycles"), "{text}");
}

#[test]
fn rld_on_any_word_loads_the_counter() {
    let mut p = Program::new();
    p.label("start").op(CONT).rld().ba(3);
    p.label("x").op(RPCT).to("x");
    p.label("end").op(CONT);
    assert_eq!(cycles(&p, "start", "end"), (5, 5));
}

#[test]
fn a_counter_loop_with_an_unknown_count_is_reported_and_a_known_start_value_bounds_it() {
    let mut p = Program::new();
    p.label("start").op(CONT);
    p.label("x").op(CONT);
    p.op(RPCT).to("x");
    p.label("end").op(CONT);
    let (image, symbols, mut query) = between(&p, "start", "end");
    match analyze(&image, &symbols, &query) {
        Err(Error::UnboundedLoop(l)) => {
            let bound::UnboundedLoop {
                first,
                last,
                branch,
                target,
                cause,
            } = *l;
            assert_eq!((first.address, last.address), (1, 2));
            assert_eq!((branch.address, target.address), (2, 1));
            assert_eq!(cause, LoopCause::CounterUnknown);
        }
        other => panic!("{other:?}"),
    }
    query.counter = Some(4);
    assert_eq!(
        analyze(&image, &symbols, &query).unwrap().worst_cycles,
        1 + 2 * 5
    );
    query.counter = None;
    query.loop_bounds.push(LoopBound {
        branch: 2,
        max_taken: 6,
    });
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (1 + 2 * 7, 1 + 2));
}

#[test]
fn an_rfct_loop_with_push_runs_n_plus_one_passes_and_pops() {
    for n in [0u16, 1, 5] {
        let mut p = Program::new();
        p.label("main").op(CJS).to("sub");
        p.label("end").op(CONT);
        // sub: PUSH n (loads the counter, pushes the loop top); two words; RFCT; CRTN.
        p.label("sub").op(PUSH).ba(n);
        p.label("top").conts(2);
        p.op(RFCT);
        p.op(CRTN); // returns to `end` only if RFCT popped the loop top
        let passes = u64::from(n) + 1;
        let expected = 1 + 1 + 3 * passes + 1;
        assert_eq!(cycles(&p, "main", "end"), (expected, expected), "n={n}");
    }
}

#[test]
fn a_conditional_push_loads_the_counter_only_when_it_passes() {
    let mut p = Program::new();
    p.label("start").op(LDCT).ba(2);
    p.op(PUSH).when(Z).ba(5); // pass: 6 passes; fail: the LDCT's 3
    p.label("top").op(RFCT);
    p.label("end").op(CONT);
    assert_eq!(cycles(&p, "start", "end"), (2 + 6, 2 + 3));
}

#[test]
fn twb_searches_at_most_n_plus_one_passes_and_pops_on_every_exit() {
    for n in [0u16, 3] {
        let mut p = Program::new();
        p.label("main").op(CJS).to("search");
        p.label("end").op(CONT);
        // search: PUSH n; top: CONT; TWB Z miss; found: CRTN; miss: 3 words; CRTN.
        p.label("search").op(PUSH).ba(n);
        p.label("top").op(CONT);
        p.op(TWB).when(Z).to("miss");
        p.label("found").op(CRTN);
        p.label("miss").conts(3).op(CRTN);
        let passes = u64::from(n) + 1;
        // Worst: every pass fails, then the miss arm. Best: the first pass finds it.
        let worst = 1 + 1 + 2 * passes + 4;
        let best = 1 + 1 + 2 + 1;
        assert_eq!(cycles(&p, "main", "end"), (worst, best), "n={n}");
    }
}

#[test]
fn cjpp_jumps_and_pops_the_return_address() {
    let mut p = Program::new();
    p.label("main").op(CJS).to("sub");
    p.op(CONT);
    p.label("end").op(CONT);
    p.label("sub").op(CJPP).when(Z).to("out");
    p.op(CRTN); // fail: return to main+1
    p.label("out").op(CJP).to("end"); // pass: popped, straight to end
    // Return: CJS, CJPP, CRTN, main+1 = 4. Out: CJS, CJPP, CJP = 3.
    assert_eq!(cycles(&p, "main", "end"), (4, 3));
}

#[test]
fn jrp_and_jsrp_take_the_counter_as_the_failing_address() {
    let mut p = Program::new();
    p.label("start").op(LDCT).to("far");
    p.op(JRP).when(Z).to("near");
    p.label("near").op(CJP).to("end");
    p.label("far").conts(4);
    p.label("end").op(CONT);
    assert_eq!(cycles(&p, "start", "end"), (6, 3));

    let mut p = Program::new();
    p.label("start").op(JRP).when(Z).to("end");
    p.label("end").op(CONT);
    let (image, symbols, query) = between(&p, "start", "end");
    assert!(matches!(
        analyze(&image, &symbols, &query),
        Err(Error::UnknownCounterTarget { .. })
    ));
}

#[test]
fn jz_goes_to_address_zero() {
    let mut p = Program::new();
    p.label("reset").op(CONT);
    p.op(CJP).to("end");
    p.label("start").op(CONT);
    p.op(JZ);
    p.label("end").op(CONT);
    assert_eq!(cycles(&p, "start", "end"), (4, 4));
}

/// dispatch: JMAP; a: 2 words + jump; b: 5 words + jump; c: 1 word + jump; end.
fn dispatch() -> Program {
    let mut p = Program::new();
    p.label("dispatch").op(JMAP);
    p.label("a").conts(2).op(CJP).to("end");
    p.label("b").conts(5).op(CJP).to("end");
    p.label("c").conts(1).op(CJP).to("end");
    p.label("end").op(CONT);
    p
}

#[test]
fn jmap_dispatches_to_the_given_targets_only() {
    let p = dispatch();
    let (image, symbols, query) = between(&p, "dispatch", "end");
    assert!(matches!(
        analyze(&image, &symbols, &query),
        Err(Error::NoMapTargets { .. })
    ));
    let q = query.clone().map_to(&symbols, &["a", "c"]).unwrap();
    let b = analyze(&image, &symbols, &q).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (4, 3));
    let q = query.map_to(&symbols, &["a", "b", "c"]).unwrap();
    let b = analyze(&image, &symbols, &q).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (7, 3));
    assert_eq!(b.worst_path.addresses()[1], p.address_of("b"));
}

#[test]
fn cjv_goes_to_the_vector_targets_when_it_passes() {
    let mut p = Program::new();
    p.label("start").op(CJV).when(Z);
    p.conts(1).op(CJP).to("end");
    p.label("vector").conts(4).op(CJP).to("end");
    p.label("end").op(CONT);
    let (image, symbols, mut query) = between(&p, "start", "end");
    assert!(matches!(
        analyze(&image, &symbols, &query),
        Err(Error::NoVectorTargets { .. })
    ));
    query.vector_targets = vec![p.address_of("vector")];
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (6, 3));
}

/// top: one word; wait: wait for the tick; iter: 3 words; back to top.
fn main_loop() -> Program {
    let mut p = Program::new();
    p.label("top").op(CONT);
    p.label("wait").op(CJP).unless(TICK).to("wait");
    p.label("iter").conts(3);
    p.op(CJP).to("top");
    p
}

#[test]
fn a_wait_loop_is_an_error_until_the_query_excludes_it() {
    let p = main_loop();
    let (image, symbols, query) = between(&p, "top", "top");
    match analyze(&image, &symbols, &query) {
        Err(e @ Error::UnboundedLoop(_)) => {
            let Error::UnboundedLoop(l) = &e else {
                unreachable!()
            };
            let bound::UnboundedLoop {
                first,
                last,
                branch,
                cause,
                ..
            } = &**l;
            assert_eq!((first.name.as_str(), last.name.as_str()), ("wait", "wait"));
            assert_eq!(branch.name, "wait");
            assert_eq!(*cause, LoopCause::Condition);
            assert!(e.to_string().contains("wait (0x001)"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // The tick has come: the wait's back edge is not part of the iteration.
    let q = query
        .clone()
        .exclude_edge(&symbols, "wait", "wait")
        .unwrap();
    let b = analyze(&image, &symbols, &q).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (6, 6));
    // Or count from the first word after the wait back to the top.
    let q = Query::between(&symbols, "iter", "top").unwrap();
    assert_eq!(analyze(&image, &symbols, &q).unwrap().worst_cycles, 4);
}

#[test]
fn a_wait_at_the_end_word_ends_the_region_instead_of_looping() {
    // From `wait` to `wait`: its own back edge reaches the end, so the spin without a tick is
    // the best case (one cycle) and the iteration is the worst.
    let p = main_loop();
    let (image, symbols, query) = between(&p, "wait", "wait");
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (6, 1));
}

#[test]
fn an_endless_fault_loop_is_reported_and_excluding_the_word_removes_it() {
    let mut p = Program::new();
    p.label("iter").op(CJP).when(Z).to("fault");
    p.conts(2);
    p.label("end").op(CONT);
    p.label("fault").op(CJP).to("fault");
    let (image, symbols, query) = between(&p, "iter", "end");
    match analyze(&image, &symbols, &query) {
        Err(Error::UnboundedLoop(l)) => {
            assert_eq!(
                (l.branch.name.as_str(), l.cause),
                ("fault", LoopCause::Endless)
            )
        }
        other => panic!("{other:?}"),
    }
    let mut q = query.clone();
    q.exclude.push(Exclusion::Word(p.address_of("fault")));
    assert_eq!(analyze(&image, &symbols, &q).unwrap().worst_cycles, 3);
    assert_eq!(q, query.exclude_word(&symbols, "fault").unwrap());
}

#[test]
fn a_wait_inside_the_region_names_its_address_range() {
    let mut p = Program::new();
    p.label("iter").op(CONT);
    p.label("wait").op(CONT);
    p.op(CONT);
    p.op(CJP).unless(MBOX).to("wait");
    p.label("end").op(CONT);
    let (image, symbols, query) = between(&p, "iter", "end");
    match analyze(&image, &symbols, &query) {
        Err(Error::UnboundedLoop(l)) => {
            let bound::UnboundedLoop {
                first,
                last,
                branch,
                target,
                cause,
            } = *l;
            assert_eq!(
                (first.name.as_str(), last.name.as_str()),
                ("wait", "wait+2")
            );
            assert_eq!(
                (branch.name.as_str(), target.name.as_str()),
                ("wait+2", "wait")
            );
            assert_eq!(cause, LoopCause::Condition);
        }
        other => panic!("{other:?}"),
    }
}

/// start; retry: 1 word; CJP Z retry (annotated `label`); end.
fn retry(label: &str) -> Program {
    let mut p = Program::new();
    p.label("start").op(CONT);
    p.label("retry").op(CONT);
    p.label(label).op(CJP).when(Z).to("retry");
    p.label("end").op(CONT);
    p
}

#[test]
fn a_loop_bounded_by_a_query_annotation_runs_at_most_k_plus_one_passes() {
    let p = retry("retry.again");
    let (image, symbols, query) = between(&p, "start", "end");
    assert!(matches!(
        analyze(&image, &symbols, &query),
        Err(Error::UnboundedLoop(_))
    ));
    for k in [0u32, 1, 3] {
        let q = query
            .clone()
            .bound_loop(&symbols, "retry.again", k)
            .unwrap();
        let b = analyze(&image, &symbols, &q).unwrap();
        assert_eq!(
            (b.worst_cycles, b.best_cycles),
            (1 + 2 * (u64::from(k) + 1), 3),
            "k={k}"
        );
    }
}

#[test]
fn a_loop_bounded_by_a_label_annotation() {
    let p = retry("retry.again_max3");
    let (image, symbols, query) = between(&p, "start", "end");
    assert_eq!(
        LoopBound::from_labels(&symbols),
        [LoopBound {
            branch: 2,
            max_taken: 3
        }]
    );
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (9, 3));
    // A query annotation on the same word replaces the label's.
    let q = query.bound_loop(&symbols, "retry.again_max3", 1).unwrap();
    assert_eq!(analyze(&image, &symbols, &q).unwrap().worst_cycles, 5);
}

#[test]
fn an_annotated_loop_counts_afresh_on_each_pass_of_an_outer_counter_loop() {
    let mut p = Program::new();
    p.label("start").op(LDCT).ba(2); // three outer passes
    p.label("outer").op(CONT);
    p.label("inner").op(CONT);
    p.label("inner.back_max1").op(CJP).when(Z).to("inner"); // inner: at most two passes
    p.op(RPCT).to("outer");
    p.label("end").op(CONT);
    let (image, symbols, query) = between(&p, "start", "end");
    let b = analyze(&image, &symbols, &query).unwrap();
    // Outer pass: outer + inner passes * 2 + RPCT.
    assert_eq!(
        (b.worst_cycles, b.best_cycles),
        (1 + 3 * (1 + 4 + 1), 1 + 3 * (1 + 2 + 1))
    );
}

#[test]
fn an_annotated_loop_keeps_its_count_across_a_call_from_inside_it() {
    let mut p = Program::new();
    p.label("start").op(CONT);
    p.label("top").op(CJS).to("sub");
    p.label("top.back_max2").op(CJP).when(Z).to("top");
    p.label("end").op(CONT);
    p.label("sub").op(CONT);
    p.op(CRTN);
    let (image, symbols, query) = between(&p, "start", "end");
    let b = analyze(&image, &symbols, &query).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (1 + 3 * 4, 1 + 4));
}

#[test]
fn loop_with_the_stack_top_is_unbounded_unless_annotated() {
    let mut p = Program::new();
    p.label("start").op(PUSH);
    p.label("top").conts(2);
    p.label("top.test").op(LOOP).when(Z);
    p.label("end").op(CONT);
    let (image, symbols, query) = between(&p, "start", "end");
    match analyze(&image, &symbols, &query) {
        Err(Error::UnboundedLoop(l)) => {
            let bound::UnboundedLoop { first, last, .. } = *l;
            assert_eq!((first.address, last.address), (1, 3))
        }
        other => panic!("{other:?}"),
    }
    let q = query.bound_loop(&symbols, "top.test", 2).unwrap();
    let b = analyze(&image, &symbols, &q).unwrap();
    assert_eq!((b.worst_cycles, b.best_cycles), (1 + 3 * 3, 1 + 3));
}

#[test]
fn paths_that_halt_are_not_counted_and_no_path_at_all_is_unreachable() {
    let mut p = Program::new();
    p.label("start").op(CJP).when(Z).to("stop");
    p.conts(1);
    p.label("end").op(CONT);
    p.label("stop").conts(9).op(CONT).halt();
    let (image, symbols, query) = between(&p, "start", "end");
    assert_eq!(analyze(&image, &symbols, &query).unwrap().worst_cycles, 2);
    let q = query.exclude_word(&symbols, "start+1").unwrap();
    match analyze(&image, &symbols, &q) {
        Err(e @ Error::Unreachable { .. }) => assert!(e.to_string().contains("end (0x002)"), "{e}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn running_into_an_unprogrammed_word_is_an_error() {
    let mut p = Program::new();
    p.label("start").op(CJP).when(Z).ba(0x100);
    p.label("end").op(CONT);
    let (image, symbols, query) = between(&p, "start", "end");
    match analyze(&image, &symbols, &query) {
        Err(Error::Unprogrammed { address, from }) => {
            assert_eq!(address.address, 0x100);
            assert_eq!(from.map(|f| f.address), Some(0));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_result_serializes_to_json_and_back() {
    let p = rpct_loop(3, 2);
    let (image, symbols, query) = between(&p, "start", "end");
    let b = analyze(&image, &symbols, &query).unwrap();
    let json = b.to_json();
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(value["worst_cycles"], 13);
    assert_eq!(value["from"]["name"], "start");
    assert_eq!(value["worst_path"]["steps"][1]["times"], 4);
    assert_eq!(value["worst_path"]["steps"][1]["body"][0]["name"], "body");
    assert_eq!(value["worst_path"]["end"]["reached"]["name"], "end");
    let back: bound::Bound = serde_json::from_str(&json).unwrap();
    assert_eq!(back, b);
}

#[test]
fn places_resolve_from_labels_offsets_and_numbers() {
    let p = rpct_loop(3, 2);
    let (_, symbols) = p.build();
    assert_eq!(bound::resolve(&symbols, "body"), Ok(1));
    assert_eq!(bound::resolve(&symbols, "body+2"), Ok(3));
    assert_eq!(bound::resolve(&symbols, "0x3"), Ok(3));
    assert_eq!(bound::resolve(&symbols, "4"), Ok(4));
    assert_eq!(
        bound::resolve(&symbols, "nowhere"),
        Err(Error::UnknownLabel("nowhere".into()))
    );
    assert!(bound::resolve(&symbols, "0x1000").is_err());
}

#[test]
fn a_counter_loop_around_a_branch_and_a_call_prints_as_one_repeat() {
    let mut p = Program::new();
    p.label("start").op(LDCT).ba(999);
    p.label("body").conts(20);
    p.op(CJP).when(Z).to("else");
    p.conts(10).op(CJP).to("join");
    p.label("else").conts(3);
    p.label("join").op(CJS).to("sub");
    p.op(RPCT).to("body");
    p.label("end").op(CONT);
    p.label("sub").conts(5).op(CRTN).when(Z);
    p.conts(5).op(CRTN);
    let (image, symbols, query) = between(&p, "start", "end");
    let b = analyze(&image, &symbols, &query).unwrap();
    // A pass: 20 + CJP + (10 + CJP | 3) + CJS + (12 | 6) + RPCT.
    assert_eq!(b.worst_cycles, 1 + 1000 * (20 + 1 + 11 + 1 + 12 + 1));
    assert_eq!(b.best_cycles, 1 + 1000 * (20 + 1 + 3 + 1 + 6 + 1));
    let text = b.to_string();
    let expected = "\
worst path (46001 cycles):
  0x000  start
  1000 x {  (46 cycles each)
    0x001..0x020  body .. body+31  (32 words)
    0x024  join
    0x027..0x032  sub .. sub+11  (12 words)
    0x025  join+1
  }
  -> end (0x026)
";
    assert!(text.ends_with(expected), "{text}");
}
