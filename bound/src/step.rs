//! One abstract cycle: the analysis state and its successors, from Am2910 Table I.
//!
//! The next-address rules are not restated here: every successor comes from
//! [`Instruction::action`] (the Y source, the stack action and the register action for a test
//! result and a counter-zero test), applied to an abstract state in which the register/counter is
//! a known constant or unknown and the stack holds the return addresses pushed inside the region.

use crate::error::Error;
use crate::query::{Exclusion, Query, Returns};
use crate::report::Place;
use isa::am2910::{ADDRESS_MASK, Enable, Instruction, RegisterOp, StackOp, YSource};
use isa::image::{RomImage, SymbolMap};
use isa::microword::{Condition, CounterLoad, Decoded, MICROSTORE_WORDS, YDest};
use std::collections::{HashMap, HashSet};

/// The analysis state before a word executes.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) struct State {
    /// The word's address.
    pub pc: u16,
    /// The register/counter: a known value or unknown.
    pub counter: Option<u16>,
    /// The return addresses pushed inside the region, bottom first. Below them is the caller's
    /// stack, whose contents are not known.
    pub stack: Vec<u16>,
    /// The counts of the annotated loops that are active, sorted by branch.
    pub loops: Vec<LoopCount>,
}

/// How often an annotated branch has gone back since its loop was entered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct LoopCount {
    /// The annotated word.
    pub branch: u16,
    /// The lowest target it went back to: the loop is `low..=branch`.
    pub low: u16,
    /// Backward transfers taken.
    pub taken: u32,
    /// The stack depth (known part) at the branch.
    pub depth: usize,
}

/// Where a transfer leads.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Next {
    /// Another word of the region.
    State(State),
    /// An end word, reached.
    End(u16),
    /// A return to the region's caller ([`Returns::End`]).
    Returned,
}

/// The program and the query, prepared for the search.
pub(crate) struct Machine<'a> {
    words: Vec<Option<Decoded>>,
    symbols: &'a SymbolMap,
    query: &'a Query,
    ends: Vec<bool>,
    excluded_words: Vec<bool>,
    excluded_edges: HashSet<(u16, u16)>,
    loop_bounds: HashMap<u16, u32>,
}

impl<'a> Machine<'a> {
    /// Decodes the image (through [`isa::microword::Microword::decode`]) and indexes the query.
    pub fn new(image: &RomImage, symbols: &'a SymbolMap, query: &'a Query) -> Machine<'a> {
        let words = (0..MICROSTORE_WORDS)
            .map(|a| image.get(a).map(|w| w.decode()))
            .collect();
        let mut ends = vec![false; MICROSTORE_WORDS];
        for &e in &query.to {
            ends[usize::from(e & ADDRESS_MASK)] = true;
        }
        let mut excluded_words = vec![false; MICROSTORE_WORDS];
        let mut excluded_edges = HashSet::new();
        for x in &query.exclude {
            match *x {
                Exclusion::Word(a) => excluded_words[usize::from(a & ADDRESS_MASK)] = true,
                Exclusion::Edge { from, to } => {
                    excluded_edges.insert((from & ADDRESS_MASK, to & ADDRESS_MASK));
                }
            }
        }
        let mut loop_bounds = HashMap::new();
        for b in &query.loop_bounds {
            // Two bounds on one word: the tighter one holds.
            let e = loop_bounds
                .entry(b.branch & ADDRESS_MASK)
                .or_insert(b.max_taken);
            *e = (*e).min(b.max_taken);
        }
        Machine {
            words,
            symbols,
            query,
            ends,
            excluded_words,
            excluded_edges,
            loop_bounds,
        }
    }

    /// The place of an address.
    pub fn place(&self, address: u16) -> Place {
        Place::new(self.symbols, address)
    }

    /// The decoded word at an address, if programmed.
    pub fn word(&self, address: u16) -> Option<&Decoded> {
        self.words[usize::from(address & ADDRESS_MASK)].as_ref()
    }

    /// Whether the word's instruction tests the register/counter (RFCT, RPCT, TWB).
    pub fn tests_counter(instruction: Instruction) -> bool {
        [false, true]
            .into_iter()
            .any(|pass| instruction.action(pass, false) != instruction.action(pass, true))
    }

    /// The state the region starts in.
    pub fn start(&self) -> Result<State, Error> {
        let pc = self.query.from & ADDRESS_MASK;
        if self.word(pc).is_none() {
            return Err(Error::Unprogrammed {
                address: self.place(pc),
                from: None,
            });
        }
        Ok(State {
            pc,
            counter: self.query.counter.map(|c| c & ADDRESS_MASK),
            stack: Vec::new(),
            loops: Vec::new(),
        })
    }

    /// Every way the word at `state.pc` can go, without duplicates, in a fixed order (pass before
    /// fail, counter zero before non-zero, targets in the query's order).
    pub fn successors(&self, state: &State) -> Result<Vec<Next>, Error> {
        let word = self
            .word(state.pc)
            .expect("only programmed words become states");
        let mut out = Vec::new();
        if word.ydst == YDest::HALT {
            // The clock stops at this edge: the path never reaches an end.
            return Ok(out);
        }
        let seq = word.seq;
        let upc = (state.pc + 1) & ADDRESS_MASK;
        let passes: &[bool] = if word.cc == Condition::ALWAYS {
            &[true]
        } else {
            &[true, false]
        };
        let zeros: Vec<bool> = match (Self::tests_counter(seq), state.counter) {
            (false, _) => vec![false],
            (true, Some(r)) => vec![r == 0],
            (true, None) => vec![true, false],
        };
        for &pass in passes {
            for &zero in &zeros {
                let action = seq.action(pass, zero);
                let load = word.rld == CounterLoad::LOAD || action.register == RegisterOp::Load;
                let d_values: Vec<Option<u16>> = if action.y == YSource::D || load {
                    let d: Vec<u16> = match seq.enable() {
                        Enable::PL => vec![word.ba & ADDRESS_MASK],
                        Enable::MAP => self.query.map_targets.clone(),
                        Enable::VECT => self.query.vector_targets.clone(),
                    };
                    if d.is_empty() {
                        let at = self.place(state.pc);
                        return Err(match seq.enable() {
                            Enable::MAP => Error::NoMapTargets { at },
                            _ => Error::NoVectorTargets { at },
                        });
                    }
                    d.into_iter().map(|v| Some(v & ADDRESS_MASK)).collect()
                } else {
                    vec![None]
                };
                for d in d_values {
                    let target = match action.y {
                        YSource::PC => upc,
                        YSource::D => d.expect("D is read"),
                        YSource::Zero => 0,
                        YSource::R => state.counter.ok_or_else(|| Error::UnknownCounterTarget {
                            at: self.place(state.pc),
                        })?,
                        YSource::F => match state.stack.last() {
                            Some(&tos) => tos,
                            None if seq == Instruction::CRTN
                                && self.query.returns == Returns::End =>
                            {
                                push_new(&mut out, Next::Returned);
                                continue;
                            }
                            None => {
                                return Err(Error::UnknownReturn {
                                    at: self.place(state.pc),
                                });
                            }
                        },
                    };
                    let mut stack = state.stack.clone();
                    match action.stack {
                        StackOp::Hold => {}
                        StackOp::Push => {
                            if stack.len() >= self.query.stack_depth {
                                return Err(Error::StackOverflow {
                                    at: self.place(state.pc),
                                    depth: self.query.stack_depth,
                                });
                            }
                            // The Am2910 pushes the uPC: this word's address plus one (CI high).
                            stack.push(upc);
                        }
                        StackOp::Pop => {
                            // A pop below the region's pushes pops the caller's stack.
                            stack.pop();
                        }
                        StackOp::Clear => stack.clear(),
                    }
                    let counter = if load {
                        d
                    } else {
                        match action.register {
                            RegisterOp::Decrement => {
                                state.counter.map(|r| r.wrapping_sub(1) & ADDRESS_MASK)
                            }
                            _ => state.counter,
                        }
                    };
                    if let Some(next) = self.transfer(state, target, stack, counter)? {
                        push_new(&mut out, next);
                    }
                }
            }
        }
        Ok(out)
    }

    /// The transfer from `state` to `target`, or `None` when the query leaves it out.
    fn transfer(
        &self,
        state: &State,
        target: u16,
        stack: Vec<u16>,
        counter: Option<u16>,
    ) -> Result<Option<Next>, Error> {
        if self.excluded_words[usize::from(target)]
            || self.excluded_edges.contains(&(state.pc, target))
        {
            return Ok(None);
        }
        if self.ends[usize::from(target)] {
            return Ok(Some(Next::End(target)));
        }
        if self.word(target).is_none() {
            return Err(Error::Unprogrammed {
                address: self.place(target),
                from: Some(self.place(state.pc)),
            });
        }
        let mut loops = state.loops.clone();
        let bound = self
            .loop_bounds
            .get(&state.pc)
            .filter(|_| target <= state.pc);
        if let Some(&max) = bound {
            match loops.iter_mut().find(|l| l.branch == state.pc) {
                Some(count) => {
                    if count.taken >= max {
                        return Ok(None);
                    }
                    count.taken += 1;
                    count.low = count.low.min(target);
                }
                None => {
                    if max == 0 {
                        return Ok(None);
                    }
                    loops.push(LoopCount {
                        branch: state.pc,
                        low: target,
                        taken: 1,
                        depth: state.stack.len(),
                    });
                    loops.sort();
                }
            }
        }
        // Control that leaves a loop's range at the loop's depth or below has left the loop: the
        // next entry counts afresh (and the analysis does not tell states apart by stale counts).
        loops.retain(|l| (l.low..=l.branch).contains(&target) || stack.len() > l.depth);
        Ok(Some(Next::State(State {
            pc: target,
            counter,
            stack,
            loops,
        })))
    }
}

fn push_new(out: &mut Vec<Next>, next: Next) {
    if !out.contains(&next) {
        out.push(next);
    }
}
