//! The observer interface: how traces and reports watch a run without being part of it.
//!
//! A run asks its observer which cycles it wants ([`Observer::interest`]). Cycles nobody wants
//! run in the fast loop and cost the observer nothing; wanted cycles run through the full step,
//! which fills a [`CycleInfo`] and calls [`Observer::cycle`] after the edge.

use crate::host::{Flow, StepEvent};
use crate::machine::Machine;
use crate::mark::MarkEvent;
use isa::am2901::AluFlags;
use isa::am2910::{Events, StackOp, YSource};

/// What the full step saw in one cycle (combinational values before the edge, and what
/// happened at it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CycleInfo {
    /// The cycle number, from 0 at power-on.
    pub cycle: u64,
    /// The address of the word that executed.
    pub address: u16,
    /// The D bus.
    pub d: u32,
    /// The Am2901 Y bus.
    pub y: u32,
    /// The ALU flags of this cycle (latched only with `sl=LOAD`).
    pub flags: AluFlags,
    /// The condition multiplexer: `None` for ALWAYS, else whether the test passed.
    pub condition: Option<bool>,
    /// The Am2910's Y: the next address.
    pub next: u16,
    /// Where that came from.
    pub next_source: Option<YSource>,
    /// The Am2910 stack action.
    pub stack: Option<StackOp>,
    /// Am2910 happenings at the edge.
    pub sequencer_events: Events,
    /// The table lookup started: (table, index).
    pub lookup: Option<(u8, u32)>,
    /// The mailbox word taken out at the edge.
    pub popped: Option<u32>,
    /// The mailbox was read (D bus or /MAP) while empty.
    pub mailbox_empty_read: bool,
    /// The output port write.
    pub output: Option<u32>,
    /// The step strobe.
    pub strobe: Option<StepEvent>,
    /// This word halted the machine.
    pub halted: bool,
    /// A scratchpad write: (address, old value, new value).
    pub scratch: Option<(u8, u32, u32)>,
    /// The word touched more than the Am2901, the Am2910 and the status register (a Y-bus
    /// destination, a strobe, the step former): peripheral state may have changed.
    pub peripheral: bool,
}

/// Whether an observer wants to see cycles, and until when that holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interest {
    /// Call [`Observer::cycle`] for every cycle before `until`.
    Active {
        /// The first cycle this answer no longer covers.
        until: u64,
    },
    /// No calls before `until`.
    Idle {
        /// The first cycle to ask again at (`u64::MAX`: never).
        until: u64,
    },
}

impl Interest {
    /// The cycle the answer holds until.
    pub fn until(self) -> u64 {
        match self {
            Interest::Active { until } | Interest::Idle { until } => until,
        }
    }

    /// Whether active.
    pub fn is_active(self) -> bool {
        matches!(self, Interest::Active { .. })
    }
}

/// Watches a run. Trace writers and the cycle profiler implement it.
pub trait Observer {
    /// Which cycles from `cycle` on it wants. The default: every cycle.
    fn interest(&self, cycle: u64) -> Interest {
        let _ = cycle;
        Interest::Active { until: u64::MAX }
    }

    /// Called before the first wanted cycle of a stretch, with the state before it (so a
    /// writer can diff against it). May be called again within a stretch.
    fn begin(&mut self, machine: &Machine) {
        let _ = machine;
    }

    /// Called after the edge of every wanted cycle, with the machine after it.
    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow;

    /// Flushes what it has (at the end of the run).
    fn finish(&mut self, machine: &Machine) -> std::io::Result<()> {
        let _ = machine;
        Ok(())
    }

    /// Addresses whose entries and exits [`Observer::mark`] gets, in every cycle of the run,
    /// watched or not: the fast loop stamps them without leaving the fast path (see
    /// [`crate::mark`]). Asked once at the start of every run. The default: none.
    fn marks(&self) -> &[u16] {
        &[]
    }

    /// Execution entered or left one of [`Observer::marks`]. Events come in cycle order, each
    /// before the [`Observer::cycle`] call of its cycle when that cycle is watched, and at the
    /// latest when the run returns.
    fn mark(&mut self, event: &MarkEvent) {
        let _ = event;
    }

    /// [`Observer::mark`] for each of `events`, in order: the emulator hands the events its
    /// native code recorded over in runs, and an observer that has many may take a run at once.
    /// The default calls `mark` for each.
    fn mark_events(&mut self, events: &[MarkEvent]) {
        for e in events {
            self.mark(e);
        }
    }
}

/// The observer that wants nothing: runs stay in the fast loop.
impl Observer for () {
    fn interest(&self, _cycle: u64) -> Interest {
        Interest::Idle { until: u64::MAX }
    }
    fn cycle(&mut self, _info: &CycleInfo, _machine: &Machine) -> Flow {
        Flow::Continue
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn interest(&self, cycle: u64) -> Interest {
        (**self).interest(cycle)
    }
    fn marks(&self) -> &[u16] {
        (**self).marks()
    }
    fn mark(&mut self, event: &MarkEvent) {
        (**self).mark(event);
    }
    fn mark_events(&mut self, events: &[MarkEvent]) {
        (**self).mark_events(events);
    }
    fn begin(&mut self, machine: &Machine) {
        (**self).begin(machine);
    }
    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow {
        (**self).cycle(info, machine)
    }
    fn finish(&mut self, machine: &Machine) -> std::io::Result<()> {
        (**self).finish(machine)
    }
}

impl<O: Observer + ?Sized> Observer for Box<O> {
    fn interest(&self, cycle: u64) -> Interest {
        (**self).interest(cycle)
    }
    fn marks(&self) -> &[u16] {
        (**self).marks()
    }
    fn mark(&mut self, event: &MarkEvent) {
        (**self).mark(event);
    }
    fn mark_events(&mut self, events: &[MarkEvent]) {
        (**self).mark_events(events);
    }
    fn begin(&mut self, machine: &Machine) {
        (**self).begin(machine);
    }
    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow {
        (**self).cycle(info, machine)
    }
    fn finish(&mut self, machine: &Machine) -> std::io::Result<()> {
        (**self).finish(machine)
    }
}

/// Several observers at once, each seeing only the cycles it wants and the events of its own
/// marks. Each observer's [`Observer::interest`] is asked again when its last answer runs out,
/// at every [`Observer::begin`], and after it asked for a pause (as a run asks its observer).
#[derive(Default)]
pub struct Observers<'a> {
    list: Vec<&'a mut dyn Observer>,
    /// The last answer of each observer's `interest`.
    interest: Vec<Interest>,
    /// The union of the observers' marks.
    marks: Vec<u16>,
}

impl<'a> Observers<'a> {
    /// No observers.
    pub fn new() -> Self {
        Observers::default()
    }

    /// Adds one (its [`Observer::marks`] are taken now).
    pub fn push(&mut self, observer: &'a mut dyn Observer) {
        for &a in observer.marks() {
            if !self.marks.contains(&a) {
                self.marks.push(a);
            }
        }
        self.list.push(observer);
        // Asked at the first cycle.
        self.interest.push(Interest::Idle { until: 0 });
    }
}

impl Observer for Observers<'_> {
    fn interest(&self, cycle: u64) -> Interest {
        let mut active = false;
        let mut until = u64::MAX;
        for o in &self.list {
            let i = o.interest(cycle);
            active |= i.is_active();
            until = until.min(i.until());
        }
        if active {
            Interest::Active { until }
        } else {
            Interest::Idle { until }
        }
    }

    fn begin(&mut self, machine: &Machine) {
        let cycle = machine.cycles();
        for (o, interest) in self.list.iter_mut().zip(&mut self.interest) {
            *interest = o.interest(cycle);
            if interest.is_active() {
                o.begin(machine);
            }
        }
    }

    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow {
        let mut flow = Flow::Continue;
        for (o, interest) in self.list.iter_mut().zip(&mut self.interest) {
            if info.cycle >= interest.until() {
                *interest = o.interest(info.cycle);
            }
            if interest.is_active() && o.cycle(info, machine) == Flow::Pause {
                flow = Flow::Pause;
                // Its wishes may change with what made it pause.
                *interest = Interest::Idle { until: 0 };
            }
        }
        flow
    }

    fn marks(&self) -> &[u16] {
        &self.marks
    }

    fn mark(&mut self, event: &MarkEvent) {
        for o in &mut self.list {
            if o.marks().contains(&event.address) {
                o.mark(event);
            }
        }
    }

    fn finish(&mut self, machine: &Machine) -> std::io::Result<()> {
        let mut result = Ok(());
        for o in &mut self.list {
            let r = o.finish(machine);
            if result.is_ok() {
                result = r;
            }
        }
        result
    }
}
