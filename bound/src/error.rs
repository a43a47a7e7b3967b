//! Why a bound cannot be given.

use crate::report::Place;
use serde::{Deserialize, Serialize};

/// What keeps a loop from being bounded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopCause {
    /// The loop is left on a condition (a status flag or a live input such as the timer tick),
    /// not on the register/counter.
    Condition,
    /// A counter loop whose count is not known where it runs (no `LDCT`, `PUSH` or `rld=LOAD` on
    /// the way from the start of the region).
    CounterUnknown,
    /// There is no way out of the loop at all (its exits are excluded, or it has none).
    Endless,
}

impl core::fmt::Display for LoopCause {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            LoopCause::Condition => "it is left on a condition, not on the counter",
            LoopCause::CounterUnknown => "the counter's value is not known there",
            LoopCause::Endless => "it has no way out",
        })
    }
}

/// A loop that nothing bounds: where it is, and what would bound it.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct UnboundedLoop {
    /// The lowest address in the loop.
    pub first: Place,
    /// The highest address in the loop.
    pub last: Place,
    /// The word whose backward transfer closes the loop (where a loop bound goes).
    pub branch: Place,
    /// Where it goes back to.
    pub target: Place,
    /// Why it is not bounded.
    pub cause: LoopCause,
}

impl core::fmt::Display for UnboundedLoop {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "unbounded loop {} .. {}: the word at {} goes back to {} and {}; exclude it or bound it \
             (a loop bound on {})",
            self.first, self.last, self.branch, self.target, self.cause, self.branch
        )
    }
}

/// Why a bound cannot be given.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// A place that names no label and is no address.
    #[error("unknown label or address `{0}`")]
    UnknownLabel(String),
    /// The query has no end.
    #[error("the query has no end: give an end word or let returns end the region")]
    NoEnd,
    /// A loop that nothing bounds.
    #[error("{0}")]
    UnboundedLoop(Box<UnboundedLoop>),
    /// No counted path reaches an end.
    #[error("no path from {from} reaches {to}")]
    Unreachable {
        /// The start of the region.
        from: Place,
        /// The ends, as text.
        to: String,
    },
    /// Control reaches a word the image does not program.
    #[error("control reaches {address}, which is not programmed{}", from.as_ref().map(|f| format!(" (from {f})")).unwrap_or_default())]
    Unprogrammed {
        /// The unprogrammed address.
        address: Place,
        /// The word that transfers there; `None` for the start of the region.
        from: Option<Place>,
    },
    /// A `JMAP` and no map targets in the query.
    #[error("the JMAP at {at} goes where the mapping source says: give the map targets")]
    NoMapTargets {
        /// The `JMAP` word.
        at: Place,
    },
    /// A `CJV` (or a load from the vector) and no vector targets in the query.
    #[error("the CJV at {at} may go to the vector: give the vector targets")]
    NoVectorTargets {
        /// The `CJV` word.
        at: Place,
    },
    /// `JRP` or `JSRP` taking the register/counter as the address while it is not known.
    #[error("the word at {at} may jump to the register/counter, whose value is not known there")]
    UnknownCounterTarget {
        /// The jumping word.
        at: Place,
    },
    /// The next address comes from the stack, and no known address is on it.
    #[error(
        "the word at {at} takes its next address from the stack, which holds no address pushed in the region"
    )]
    UnknownReturn {
        /// The word.
        at: Place,
    },
    /// A push onto a full stack.
    #[error("the word at {at} pushes onto a full stack ({depth} words)")]
    StackOverflow {
        /// The pushing word.
        at: Place,
        /// The stack depth.
        depth: usize,
    },
    /// The analysis would need more states than the query allows.
    #[error("more than {limit} analysis states: the region is too large for the state limit")]
    TooManyStates {
        /// The limit.
        limit: usize,
    },
}

impl Error {
    /// A short, stable name of the kind of error, for machine-readable output.
    pub fn kind(&self) -> &'static str {
        match self {
            Error::UnknownLabel(_) => "unknown_label",
            Error::NoEnd => "no_end",
            Error::UnboundedLoop(_) => "unbounded_loop",
            Error::Unreachable { .. } => "unreachable",
            Error::Unprogrammed { .. } => "unprogrammed",
            Error::NoMapTargets { .. } => "no_map_targets",
            Error::NoVectorTargets { .. } => "no_vector_targets",
            Error::UnknownCounterTarget { .. } => "unknown_counter_target",
            Error::UnknownReturn { .. } => "unknown_return",
            Error::StackOverflow { .. } => "stack_overflow",
            Error::TooManyStates { .. } => "too_many_states",
        }
    }

    /// Whether the query, rather than the program, is at fault: it names something that does not
    /// exist or leaves out what the analysis must be told.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            Error::UnknownLabel(_)
                | Error::NoEnd
                | Error::NoMapTargets { .. }
                | Error::NoVectorTargets { .. }
        )
    }
}
