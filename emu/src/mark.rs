//! Marked addresses: the cycles at which execution enters and leaves chosen words, stamped in
//! the fast loop as well as in the full step, so a harness can time stretches of the
//! microprogram (an iteration between two waits for the timer tick) without watching every
//! cycle.
//!
//! Per marked address `a`, with `address(c)` the address of the word executing in cycle `c`:
//! execution **enters** `a` at cycle `c` when `address(c) = a` and `address(c - 1) != a`, and
//! **leaves** it at cycle `c` when `address(c - 1) = a` and `address(c) != a` (so `c` is the
//! first cycle not spent at `a`, and the word at `a` ran `leave - enter` cycles in a row). The
//! first cycle after the marks were set, or after a reset, has no `c - 1`: a marked word there is
//! entered. An event is recorded only when the word at `c` executes (a stop before it records
//! nothing), and within one cycle the leave comes before the enter. These are exactly the events
//! an observer of every cycle would derive from [`crate::CycleInfo::address`]; a test checks
//! that on random programs.
//!
//! The fast loop ends a block before a marked word and runs a marked word as a block of its own,
//! so the check costs one comparison per block dispatch.

use serde::Serialize;

/// Whether execution entered or left a marked address.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum MarkKind {
    /// The word at the address executes in this cycle, and did not in the cycle before.
    Enter,
    /// The word at the address executed in the cycle before, and does not in this cycle.
    Leave,
}

/// One entry into or exit from a marked address.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[repr(C)]
pub struct MarkEvent {
    /// The marked address.
    pub address: u16,
    /// The cycle (0-based) of the first word executed at the address (`Enter`) or of the first
    /// word executed elsewhere (`Leave`).
    pub cycle: u64,
    /// Which.
    pub kind: MarkKind,
}

/// `MarkState::inside` when the last executed word was not a marked one.
pub(crate) const OUTSIDE: u16 = u16::MAX;

/// The marks of a machine: which marked word (if any) executed in the last cycle, and the events
/// not yet handed to the observer.
#[derive(Clone, Debug)]
pub(crate) struct MarkState {
    /// The marked addresses, as the observer gave them.
    pub addresses: Vec<u16>,
    /// The marked address whose word executed last, or [`OUTSIDE`].
    pub inside: u16,
    /// Events recorded since the last delivery, in cycle order.
    pub events: Vec<MarkEvent>,
}

impl Default for MarkState {
    fn default() -> Self {
        MarkState {
            addresses: Vec::new(),
            inside: OUTSIDE,
            events: Vec::new(),
        }
    }
}

/// Whether the word at `pc`, about to execute, enters or leaves a mark, with `inside` the marked
/// address whose word executed last ([`OUTSIDE`] if none) and `marked` whether the word at `pc`
/// is marked: the one test the fast loop makes per dispatch.
#[inline(always)]
pub(crate) fn crosses(inside: u16, pc: u16, marked: bool) -> bool {
    inside != pc && (inside != OUTSIDE || marked)
}

/// Records the events of executing the word at `pc` in `cycle`, after [`crosses`], and moves
/// `inside` on.
#[cold]
#[inline(never)]
pub(crate) fn cross(
    events: &mut Vec<MarkEvent>,
    inside: &mut u16,
    pc: u16,
    marked: bool,
    cycle: u64,
) {
    if *inside != OUTSIDE {
        events.push(MarkEvent {
            address: *inside,
            cycle,
            kind: MarkKind::Leave,
        });
        *inside = OUTSIDE;
    }
    if marked {
        events.push(MarkEvent {
            address: pc,
            cycle,
            kind: MarkKind::Enter,
        });
        *inside = pc;
    }
}
