//! Running: cycles until a halt, a fault, the cycle limit, a breakpoint or a pause; the fast
//! loop where nobody watches, the full step where an observer does or a word needs it.

use crate::exec::touch;
use crate::fast::FastExit;
use crate::host::{Flow, Host, HostPort};
use crate::machine::{Fault, Machine, Stop, StopReason};
use crate::mark;
use crate::observe::{CycleInfo, Interest, Observer};

/// Where a run ends at the latest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunLimits {
    /// Stop when this many cycles have executed since power-on (an absolute count).
    pub max_cycles: u64,
}

impl RunLimits {
    /// Run until the machine has executed `max_cycles` cycles in all.
    pub fn until(max_cycles: u64) -> RunLimits {
        RunLimits { max_cycles }
    }
}

/// Words the lean loop of watched cycles leaves to the general one: an unprogrammed word or a
/// breakpoint (stops), a marked word (mark events), and the words that call the host or stop
/// (SLOW: the mailbox, the output port, a halt; BOARD: the strobe).
const LEAN_EXCLUDE: u16 =
    touch::UNPROGRAMMED | touch::BREAK | touch::MARK | touch::SLOW | touch::BOARD;

impl Machine {
    /// Runs with no host callbacks and no observer.
    pub fn run_for(&mut self, cycles: u64) -> Stop {
        let limits = RunLimits::until(self.cycle.saturating_add(cycles));
        self.run(&mut (), &mut (), limits)
    }

    /// Runs until a halt, a machine fault, `limits`, a breakpoint (not at the first cycle of the
    /// run), or a pause asked by `host` or `observer`.
    ///
    /// A machine that has halted or faulted stays so: running it again returns the same stop
    /// until [`Machine::reset`].
    pub fn run<H: Host + ?Sized, O: Observer + ?Sized>(
        &mut self,
        host: &mut H,
        observer: &mut O,
        limits: RunLimits,
    ) -> Stop {
        if let Some(stop) = self.fault {
            return stop;
        }
        if self.halted {
            return self.stop(StopReason::Halted);
        }
        if self.feed(host) == Flow::Pause {
            return self.stop(StopReason::Paused);
        }
        if observer.marks() != self.marks.addresses.as_slice() {
            self.set_marks(observer.marks());
        }
        let start = self.cycle;
        let mut info = CycleInfo::default();
        let mut watch = Interest::Idle { until: self.cycle };
        loop {
            let touches = self.ops[usize::from(self.pc)].touches;
            if touches & touch::UNPROGRAMMED != 0 {
                return self.set_fault(Fault::UnprogrammedFetch { address: self.pc });
            }
            if self.cycle >= limits.max_cycles {
                return self.stop(StopReason::CycleLimit);
            }
            if touches & touch::BREAK != 0 && self.cycle != start {
                return self.stop(StopReason::Breakpoint);
            }
            if self.cycle >= watch.until() {
                watch = observer.interest(self.cycle);
                if watch.until() <= self.cycle {
                    // An observer that answers for no cycle at all is asked again next cycle.
                    watch = match watch {
                        Interest::Active { .. } => Interest::Active {
                            until: self.cycle + 1,
                        },
                        Interest::Idle { .. } => Interest::Idle {
                            until: self.cycle + 1,
                        },
                    };
                }
                if watch.is_active() {
                    observer.begin(self);
                }
            }
            if watch.is_active() && self.marks.inside == mark::OUTSIDE {
                // Watched cycles of words with no host-visible effect, outside every marked
                // region: the full step and the observer, nothing else to check.
                let until = limits.max_cycles.min(watch.until());
                let mut ran = false;
                while self.cycle < until
                    && self.ops[usize::from(self.pc)].touches & LEAN_EXCLUDE == 0
                {
                    ran = true;
                    let fault = self.step_full(&mut info);
                    let flow = observer.cycle(&info, self);
                    if let Some(fault) = fault {
                        return self.set_fault(fault);
                    }
                    if flow == Flow::Pause {
                        return self.stop(StopReason::Paused);
                    }
                }
                if ran {
                    continue;
                }
            }
            let budget = self.fast_budget(limits.max_cycles.min(watch.until()));
            if watch.is_active() || touches & touch::NOT_FAST != 0 || budget == 0 {
                let marked = touches & touch::MARK != 0;
                if mark::crosses(self.marks.inside, self.pc, marked) {
                    let marks = &mut self.marks;
                    mark::cross(
                        &mut marks.events,
                        &mut marks.inside,
                        self.pc,
                        marked,
                        self.cycle,
                    );
                    self.deliver_marks(observer);
                }
                let fault = self.step_full(&mut info);
                let mut flow = Flow::Continue;
                if watch.is_active() && observer.cycle(&info, self) == Flow::Pause {
                    flow = Flow::Pause;
                }
                if let Some(event) = info.strobe {
                    if host.step(&event) == Flow::Pause {
                        flow = Flow::Pause;
                    }
                }
                if let Some(value) = info.output {
                    if host.output(info.cycle, value) == Flow::Pause {
                        flow = Flow::Pause;
                    }
                }
                if info.popped.is_some() && self.feed(host) == Flow::Pause {
                    flow = Flow::Pause;
                }
                if let Some(fault) = fault {
                    return self.set_fault(fault);
                }
                if info.halted {
                    return self.stop(StopReason::Halted);
                }
                if flow == Flow::Pause {
                    return self.stop(StopReason::Paused);
                }
            } else {
                // The fast loop hands its strobes to the host itself, after their edges, as below
                // for the full step (and before a fault at the same edge).
                let exit = self.run_fast(budget, host, observer);
                self.deliver_marks(observer);
                match exit {
                    FastExit::Done => {}
                    FastExit::Fault(fault) => return self.set_fault(fault),
                    FastExit::Paused => return self.stop(StopReason::Paused),
                }
            }
        }
    }

    /// How many cycles the fast loop may run before `limit` (it runs the timer's ticks itself).
    fn fast_budget(&self, limit: u64) -> u64 {
        limit.saturating_sub(self.cycle)
    }

    /// Hands the recorded mark events to the observer.
    #[inline]
    fn deliver_marks<O: Observer + ?Sized>(&mut self, observer: &mut O) {
        if !self.marks.events.is_empty() {
            for event in self.marks.events.drain(..) {
                observer.mark(&event);
            }
        }
    }

    /// Offers the host the mailbox's free space.
    fn feed<H: Host + ?Sized>(&mut self, host: &mut H) -> Flow {
        self.live_dirty = true;
        let mut port = HostPort {
            mailbox: &mut self.mailbox,
            stop: &mut self.stop_request,
            cycle: self.cycle,
        };
        host.mailbox_space(&mut port)
    }

    fn stop(&self, reason: StopReason) -> Stop {
        Stop {
            reason,
            cycle: self.cycle,
            address: self.pc,
        }
    }

    fn set_fault(&mut self, fault: Fault) -> Stop {
        let stop = self.stop(StopReason::Fault { fault });
        self.fault = Some(stop);
        stop
    }
}
