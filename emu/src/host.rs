//! The host side of the machine: what a harness sees and drives while the microprogram runs.
//!
//! A run calls the [`Host`] back at the clock edges that concern it: after an edge that took a
//! word out of the mailbox (so the host can refill the FIFO as space frees; also once at the
//! start of every run), after a write to the output port, and after every step strobe. Each
//! callback may pause the run. A host that never pauses at a step and needs nothing of the
//! machine then ([`Host::steps_in_batches`], as [`Recorder`]) gets its steps in batches, in
//! order and each after the mark events before it, a little after their edges: the emulator's
//! native code runs on through the strobes. Between runs, the same things are reachable as plain methods of
//! [`crate::Machine`] (`push_mailbox`, `set_stop_request`, `out_port`, `angles`, ...), so a
//! harness can also poll: run a slice of cycles, look, push, run again.

use isa::machine::{JOINTS, Mailbox};
use serde::Serialize;
use std::collections::VecDeque;

/// Whether a run goes on after a callback.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop the run after this edge ([`crate::StopReason::Paused`]).
    Pause,
}

/// One step strobe, as the host's step outputs see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct StepEvent {
    /// The cycle whose edge strobed (0-based).
    pub cycle: u64,
    /// The step of each joint: -1, 0 or +1 (all 0 while the fault register holds motion).
    pub steps: [i8; JOINTS],
}

/// What a host can do during a callback: the host end of the mailbox and the stop request.
pub struct HostPort<'a> {
    pub(crate) mailbox: &'a mut Mailbox,
    pub(crate) stop: &'a mut bool,
    pub(crate) cycle: u64,
}

impl HostPort<'_> {
    /// Writes a word into the mailbox; false when the FIFO is full.
    pub fn push(&mut self, word: u32) -> bool {
        self.mailbox.push(word)
    }

    /// Free FIFO space, in words.
    pub fn space(&self) -> usize {
        self.mailbox.space()
    }

    /// Words waiting in the FIFO.
    pub fn len(&self) -> usize {
        self.mailbox.depth - self.mailbox.space()
    }

    /// Whether the FIFO is empty.
    pub fn is_empty(&self) -> bool {
        !self.mailbox.ready()
    }

    /// Sets or clears the stop request; the `STOP` condition sees it from the next cycle on.
    pub fn set_stop_request(&mut self, stop: bool) {
        *self.stop = stop;
    }

    /// Cycles executed so far.
    pub fn cycle(&self) -> u64 {
        self.cycle
    }
}

/// The harness's callbacks. Every method has a default that does nothing.
pub trait Host {
    /// The mailbox may have room: at the start of a run and after every edge that popped a word.
    fn mailbox_space(&mut self, port: &mut HostPort<'_>) -> Flow {
        let _ = port;
        Flow::Continue
    }

    /// A word was written to the output port at the edge of `cycle`.
    fn output(&mut self, cycle: u64, value: u32) -> Flow {
        let _ = (cycle, value);
        Flow::Continue
    }

    /// A step strobe happened.
    fn step(&mut self, event: &StepEvent) -> Flow {
        let _ = event;
        Flow::Continue
    }
    /// Whether the host takes its step events in batches: it never pauses at a step and needs
    /// nothing of the machine when it gets one, so the emulator may hand several over at once,
    /// in order and each after the mark events before it, some cycles after their edges (its
    /// native code then runs on through the strobes). The default is no: each event comes
    /// right after its edge.
    fn steps_in_batches(&self) -> bool {
        false
    }
}

/// A host that ignores everything.
impl Host for () {}

impl<H: Host + ?Sized> Host for &mut H {
    fn mailbox_space(&mut self, port: &mut HostPort<'_>) -> Flow {
        (**self).mailbox_space(port)
    }
    fn output(&mut self, cycle: u64, value: u32) -> Flow {
        (**self).output(cycle, value)
    }
    fn step(&mut self, event: &StepEvent) -> Flow {
        (**self).step(event)
    }
    fn steps_in_batches(&self) -> bool {
        (**self).steps_in_batches()
    }
}

/// A host that feeds a queue of words into the mailbox as space frees and records every output
/// and step event (with optional caps, so a long run keeps flat memory).
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    /// Words still to be written into the mailbox, first first.
    pub pending: VecDeque<u32>,
    /// Output port writes: (cycle, value), up to `keep` of them.
    pub outputs: Vec<(u64, u32)>,
    /// Step strobes, up to `keep` of them.
    pub steps: Vec<StepEvent>,
    /// How many of each to keep (`None`: all).
    pub keep: Option<usize>,
    /// Output writes seen in all.
    pub output_count: u64,
    /// Strobes seen in all.
    pub strobe_count: u64,
    /// The steps counted into whole words ([`Recorder::net_steps`] and
    /// [`Recorder::total_steps`] add the lanes not yet counted in).
    net: [i64; JOINTS],
    total: [u64; JOINTS],
    /// Steps up and steps down per joint since the last count into words: byte `j` is joint
    /// `j`'s, for at most [`LANE_STROBES`] strobes (a strobe adds at most one to a byte).
    ups: u64,
    downs: u64,
    in_lanes: u32,
}

/// The strobes a byte lane of [`Recorder`] holds before its counts go into words.
const LANE_STROBES: u32 = 255;

/// Byte `j` of each of the steps: 1 where joint `j` stepped at all, and 1 where it stepped down.
#[inline]
fn step_lanes(steps: &[i8; JOINTS]) -> (u64, u64) {
    let x = isa::machine::joint_bytes(steps);
    // A step is -1, 0 or +1: bit 0 of its byte is set unless it is 0, bit 7 when it is -1.
    const LOW: u64 = 0x0000_0101_0101_0101;
    (x & LOW, (x >> 7) & LOW)
}

impl Recorder {
    /// A recorder that keeps everything.
    pub fn new() -> Recorder {
        Recorder::default()
    }

    /// A recorder that keeps at most `keep` outputs and `keep` step events (counts go on).
    pub fn with_cap(keep: usize) -> Recorder {
        Recorder {
            keep: Some(keep),
            ..Recorder::default()
        }
    }

    /// Queues words for the mailbox.
    pub fn queue(&mut self, words: impl IntoIterator<Item = u32>) {
        self.pending.extend(words);
    }

    fn room(&self, len: usize) -> bool {
        self.keep.is_none_or(|k| len < k)
    }

    /// Net steps per joint over all strobes.
    pub fn net_steps(&self) -> [i64; JOINTS] {
        core::array::from_fn(|j| {
            let (up, down) = self.lane(j);
            self.net[j] + up as i64 - down as i64
        })
    }

    /// Steps (either direction) per joint over all strobes.
    pub fn total_steps(&self) -> [u64; JOINTS] {
        core::array::from_fn(|j| {
            let (up, down) = self.lane(j);
            self.total[j] + up + down
        })
    }

    /// Joint `j`'s steps up and down in the lanes.
    fn lane(&self, j: usize) -> (u64, u64) {
        ((self.ups >> (8 * j)) & 0xff, (self.downs >> (8 * j)) & 0xff)
    }

    /// The lanes counted into the words.
    #[cold]
    fn count_lanes(&mut self) {
        self.net = self.net_steps();
        self.total = self.total_steps();
        (self.ups, self.downs, self.in_lanes) = (0, 0, 0);
    }
}

impl Host for Recorder {
    fn mailbox_space(&mut self, port: &mut HostPort<'_>) -> Flow {
        while port.space() > 0 {
            match self.pending.pop_front() {
                Some(w) => {
                    port.push(w);
                }
                None => break,
            }
        }
        Flow::Continue
    }

    fn output(&mut self, cycle: u64, value: u32) -> Flow {
        self.output_count += 1;
        if self.room(self.outputs.len()) {
            self.outputs.push((cycle, value));
        }
        Flow::Continue
    }

    fn step(&mut self, event: &StepEvent) -> Flow {
        self.strobe_count += 1;
        // Counted in byte lanes, all joints at once (a long run strobes millions of times).
        let (stepped, down) = step_lanes(&event.steps);
        self.ups += stepped ^ down;
        self.downs += down;
        self.in_lanes += 1;
        if self.in_lanes == LANE_STROBES {
            self.count_lanes();
        }
        if self.room(self.steps.len()) {
            self.steps.push(*event);
        }
        Flow::Continue
    }
    /// A recorder never pauses and looks at nothing but the event.
    fn steps_in_batches(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The recorder's counts per joint (kept in byte lanes between counts into words)
        /// equal the plain sums of the steps, at every strobe of runs longer than a lane holds.
        #[test]
        fn step_counts_are_the_sums_of_the_steps(
            steps in proptest::collection::vec(proptest::array::uniform6(-1i8..=1), 0..1200),
        ) {
            let mut r = Recorder::with_cap(3);
            let (mut net, mut total) = ([0i64; JOINTS], [0u64; JOINTS]);
            for (i, s) in steps.iter().enumerate() {
                r.step(&StepEvent { cycle: i as u64, steps: *s });
                for j in 0..JOINTS {
                    net[j] += i64::from(s[j]);
                    total[j] += u64::from(s[j] != 0);
                }
                prop_assert_eq!(r.net_steps(), net);
                prop_assert_eq!(r.total_steps(), total);
            }
            prop_assert_eq!(r.strobe_count, steps.len() as u64);
            prop_assert_eq!(r.steps.len(), steps.len().min(3));
        }
    }
}
