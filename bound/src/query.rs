//! What to bound: the region, what to leave out, and what the program cannot tell by itself.

use crate::error::Error;
use isa::am2910::{ADDRESS_MASK, Variant};
use isa::image::{SymbolKind, SymbolMap};
use serde::{Deserialize, Serialize};

/// Whether the end word's own cycle is part of the bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndCycle {
    /// Count the cycles from the start word's cycle up to, not including, the end word's cycle:
    /// the time from the start word entering the pipeline to the end word entering it.
    #[default]
    Excluded,
    /// Count the end word's cycle too.
    Included,
}

/// What a return (`CRTN` passing) means when the stack holds no return address pushed inside
/// the region.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Returns {
    /// The return address is not known: an error.
    #[default]
    Error,
    /// The region ends there (the bound of a subroutine, from its entry to its return): the
    /// `CRTN` word's cycle is counted, the caller's word is not.
    End,
}

/// A part of the program that the bound leaves out: paths through it are not counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exclusion {
    /// No counted path executes the word at this address (for example the idle loop).
    Word(u16),
    /// No counted path transfers control from the word at `from` to the word at `to` (for
    /// example the back edge of a loop waiting for the timer tick: the tick has come).
    Edge {
        /// The transferring word.
        from: u16,
        /// The next word.
        to: u16,
    },
}

/// An annotation: the word at `branch` transfers control backwards (to an address at or below
/// its own) at most `max_taken` times each time its loop is entered, so the loop body runs at
/// most `max_taken + 1` times, like a counter loop preloaded with N runs N + 1 passes.
///
/// The loop is the address range from the lowest target of those backward transfers up to
/// `branch`. It is entered afresh when control has left that range at the stack depth of the
/// loop or below (a call from inside the loop does not leave it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct LoopBound {
    /// The address of the branching word.
    pub branch: u16,
    /// How often its backward transfer is taken per entry, at most.
    pub max_taken: u32,
}

/// The suffix of a label that annotates the word it marks: `NAME_max<K>` (the last part of a
/// local label too, as in `poll.again_max3`) bounds that word's backward transfers to K.
pub const LOOP_BOUND_SUFFIX: &str = "_max";

impl LoopBound {
    /// The annotations the label naming convention gives: every label whose name ends in
    /// [`LOOP_BOUND_SUFFIX`] and a decimal number bounds the word it marks.
    pub fn from_labels(symbols: &SymbolMap) -> Vec<LoopBound> {
        let mut out: Vec<LoopBound> = symbols
            .symbols
            .iter()
            .filter(|s| {
                s.kind != SymbolKind::Constant && (0..=i64::from(ADDRESS_MASK)).contains(&s.value)
            })
            .filter_map(|s| {
                let (_, count) = s.name.rsplit_once(LOOP_BOUND_SUFFIX)?;
                if count.is_empty() || !count.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                Some(LoopBound {
                    branch: s.value as u16,
                    max_taken: count.parse().ok()?,
                })
            })
            .collect();
        out.sort_by_key(|b| (b.branch, b.max_taken));
        // Two labels on one word: the tighter bound wins.
        out.dedup_by_key(|b| b.branch);
        out
    }
}

/// A bound query: from which word to which, and how to treat what the program cannot say.
///
/// **What is counted.** Every microword takes one cycle. The bound counts the cycles of the
/// words executed on a path that starts with the word at `from` and ends the first time control
/// reaches one of the words in `to` (after at least one cycle, so `from` may be in `to`: one trip
/// around a loop); the end word's own cycle is counted only with [`EndCycle::Included`]. Paths
/// that never reach an end because they stop the clock (`ydst=HALT`) or run into an exclusion are
/// not counted. A path that can run forever without reaching an end is an error
/// ([`Error::UnboundedLoop`]) unless the query excludes or bounds its loop.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Query {
    /// The first word of the region.
    pub from: u16,
    /// The words that end the region.
    pub to: Vec<u16>,
    /// Whether the end word's cycle is counted.
    pub end_cycle: EndCycle,
    /// What a return to an unknown caller means.
    pub returns: Returns,
    /// Words and transfers that counted paths avoid. They are checked before the ends, so an
    /// excluded transfer into an end word does not end a path; the start word itself always runs.
    pub exclude: Vec<Exclusion>,
    /// Where a `JMAP` may go (the mapping source, here the mailbox head, is not in the program).
    pub map_targets: Vec<u16>,
    /// Where a passing `CJV` may go (the vector jumpers).
    pub vector_targets: Vec<u16>,
    /// Bounds on loops that the register/counter does not bound.
    pub loop_bounds: Vec<LoopBound>,
    /// The register/counter at `from`, when known; `None` means any value.
    pub counter: Option<u16>,
    /// The Am2910 stack depth: a push onto a full stack is an error. The stack is taken as
    /// empty at `from` (what a caller left below is not known, so a return that needs it is
    /// [`Error::UnknownReturn`] or, with [`Returns::End`], the end of the region).
    pub stack_depth: usize,
    /// A limit on the analysis states (program point, counter, stack, loop counts) explored.
    pub max_states: usize,
}

/// The default limit on analysis states.
pub const DEFAULT_MAX_STATES: usize = 1_000_000;

impl Query {
    /// The query from the word at `from` to the word at `to`, everything else at its default:
    /// end cycle excluded, returns to unknown callers are errors, nothing excluded, no map or
    /// vector targets, no loop bounds, counter unknown, the Am2910's five-word stack.
    pub fn new(from: u16, to: u16) -> Query {
        Query {
            from,
            to: vec![to],
            end_cycle: EndCycle::Excluded,
            returns: Returns::Error,
            exclude: Vec::new(),
            map_targets: Vec::new(),
            vector_targets: Vec::new(),
            loop_bounds: Vec::new(),
            counter: None,
            stack_depth: usize::from(Variant::Am2910.stack_depth()),
            max_states: DEFAULT_MAX_STATES,
        }
    }

    /// [`Query::new`] with the two places resolved by [`resolve`] and the loop bounds of the
    /// label naming convention ([`LoopBound::from_labels`]) added.
    pub fn between(symbols: &SymbolMap, from: &str, to: &str) -> Result<Query, Error> {
        let mut query = Query::new(resolve(symbols, from)?, resolve(symbols, to)?);
        query.loop_bounds = LoopBound::from_labels(symbols);
        Ok(query)
    }

    /// This query with the word at `place` excluded.
    pub fn exclude_word(mut self, symbols: &SymbolMap, place: &str) -> Result<Query, Error> {
        self.exclude.push(Exclusion::Word(resolve(symbols, place)?));
        Ok(self)
    }

    /// This query with the transfer from `from` to `to` excluded.
    pub fn exclude_edge(
        mut self,
        symbols: &SymbolMap,
        from: &str,
        to: &str,
    ) -> Result<Query, Error> {
        self.exclude.push(Exclusion::Edge {
            from: resolve(symbols, from)?,
            to: resolve(symbols, to)?,
        });
        Ok(self)
    }

    /// This query with the backward transfers of the word at `branch` bounded to `max_taken`
    /// per loop entry (replacing any bound on the same word).
    pub fn bound_loop(
        mut self,
        symbols: &SymbolMap,
        branch: &str,
        max_taken: u32,
    ) -> Result<Query, Error> {
        let branch = resolve(symbols, branch)?;
        self.loop_bounds.retain(|b| b.branch != branch);
        self.loop_bounds.push(LoopBound { branch, max_taken });
        Ok(self)
    }

    /// This query with the given `JMAP` targets.
    pub fn map_to(mut self, symbols: &SymbolMap, targets: &[&str]) -> Result<Query, Error> {
        for t in targets {
            self.map_targets.push(resolve(symbols, t)?);
        }
        Ok(self)
    }
}

/// The address a place names: a label (global, or local as `global.local`), a label plus a
/// decimal offset (`iter+3`), or a number (`0x1F`, `31`).
pub fn resolve(symbols: &SymbolMap, place: &str) -> Result<u16, Error> {
    let unknown = || Error::UnknownLabel(place.to_string());
    let place = place.trim();
    if let Some(number) = parse_number(place) {
        return u16::try_from(number)
            .ok()
            .filter(|&a| a <= ADDRESS_MASK)
            .ok_or_else(unknown);
    }
    let (name, offset) = match place.rsplit_once('+') {
        Some((name, offset)) => (
            name.trim(),
            parse_number(offset.trim()).ok_or_else(unknown)?,
        ),
        None => (place, 0),
    };
    let base = symbols.address_of(name).ok_or_else(unknown)?;
    let address = base.checked_add(offset as usize).ok_or_else(unknown)?;
    u16::try_from(address)
        .ok()
        .filter(|&a| a <= ADDRESS_MASK)
        .ok_or_else(unknown)
}

fn parse_number(text: &str) -> Option<u64> {
    if let Some(hex) = text.strip_prefix("0x").or_else(|| text.strip_prefix("0X")) {
        u64::from_str_radix(hex, 16).ok()
    } else if !text.is_empty() && text.bytes().all(|b| b.is_ascii_digit()) {
        text.parse().ok()
    } else {
        None
    }
}
