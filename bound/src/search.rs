//! The search: the longest and the shortest path through the graph of analysis states.
//!
//! Every reachable state is explored once (depth first, with an explicit stack, since a counter
//! loop of 4096 passes makes a deep graph), and each gets the most and the fewest cycles from it
//! to an end. A state met again while it is still being explored closes a cycle: a loop that
//! nothing bounds, since a counter loop with a known count never repeats a state (the count
//! differs) and an annotated loop carries its count in the state too.

use crate::error::{Error, LoopCause, UnboundedLoop};
use crate::query::EndCycle;
use crate::step::{Machine, Next, State};
use std::collections::HashMap;

/// A successor as the search keeps it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Link {
    /// Another state, by index.
    Node(u32),
    /// An end word reached.
    End(u16),
    /// A return to the caller.
    Returned,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    New,
    /// On the search stack at this frame.
    Open(usize),
    Done,
}

/// The cycles from a state to an end, and the successor that gives them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Extreme {
    pub cycles: u64,
    pub next: Link,
}

struct Node {
    state: State,
    status: Status,
    worst: Option<Extreme>,
    best: Option<Extreme>,
}

struct Frame {
    node: u32,
    links: Vec<Link>,
    next: usize,
}

/// The explored graph.
pub(crate) struct Search<'m, 'a> {
    machine: &'m Machine<'a>,
    end_cycles: u64,
    max_states: usize,
    nodes: Vec<Node>,
    index: HashMap<State, u32>,
}

impl<'m, 'a> Search<'m, 'a> {
    /// Explores every state reachable from the start.
    pub fn run(
        machine: &'m Machine<'a>,
        end_cycle: EndCycle,
        max_states: usize,
    ) -> Result<Self, Error> {
        let mut search = Search {
            machine,
            end_cycles: match end_cycle {
                EndCycle::Excluded => 0,
                EndCycle::Included => 1,
            },
            max_states,
            nodes: Vec::new(),
            index: HashMap::new(),
        };
        let start = search.intern(machine.start()?)?;
        let mut frames: Vec<Frame> = Vec::new();
        search.open(start, &mut frames)?;
        while let Some(frame) = frames.last_mut() {
            if frame.next < frame.links.len() {
                let link = frame.links[frame.next];
                frame.next += 1;
                if let Link::Node(id) = link {
                    match search.nodes[id as usize].status {
                        Status::New => search.open(id, &mut frames)?,
                        Status::Open(at) => return Err(search.cycle(&frames, at)),
                        Status::Done => {}
                    }
                }
            } else {
                let frame = frames.pop().expect("a frame is on the stack");
                search.close(frame);
            }
        }
        Ok(search)
    }

    /// The number of states explored.
    pub fn states(&self) -> usize {
        self.nodes.len()
    }

    /// The start state's worst and best, if any path reaches an end.
    pub fn start_extremes(&self) -> (Option<Extreme>, Option<Extreme>) {
        (self.nodes[0].worst, self.nodes[0].best)
    }

    /// The path that `pick` (worst or best) follows from the start: the counted addresses and
    /// the link it ends with.
    pub fn path(&self, worst: bool) -> (Vec<u16>, Link) {
        let mut addresses = Vec::new();
        let mut id = 0u32;
        loop {
            let node = &self.nodes[id as usize];
            addresses.push(node.state.pc);
            let extreme = if worst { node.worst } else { node.best };
            match extreme
                .expect("the path follows states that reach an end")
                .next
            {
                Link::Node(next) => id = next,
                end => {
                    if let (Link::End(a), 1) = (end, self.end_cycles) {
                        addresses.push(a);
                    }
                    return (addresses, end);
                }
            }
        }
    }

    fn intern(&mut self, state: State) -> Result<u32, Error> {
        if let Some(&id) = self.index.get(&state) {
            return Ok(id);
        }
        if self.nodes.len() >= self.max_states {
            return Err(Error::TooManyStates {
                limit: self.max_states,
            });
        }
        let id = self.nodes.len() as u32;
        self.index.insert(state.clone(), id);
        self.nodes.push(Node {
            state,
            status: Status::New,
            worst: None,
            best: None,
        });
        Ok(id)
    }

    fn open(&mut self, id: u32, frames: &mut Vec<Frame>) -> Result<(), Error> {
        let nexts = self.machine.successors(&self.nodes[id as usize].state)?;
        let mut links = Vec::with_capacity(nexts.len());
        for next in nexts {
            links.push(match next {
                Next::State(s) => Link::Node(self.intern(s)?),
                Next::End(a) => Link::End(a),
                Next::Returned => Link::Returned,
            });
        }
        self.nodes[id as usize].status = Status::Open(frames.len());
        frames.push(Frame {
            node: id,
            links,
            next: 0,
        });
        Ok(())
    }

    fn close(&mut self, frame: Frame) {
        let mut worst: Option<Extreme> = None;
        let mut best: Option<Extreme> = None;
        for &link in &frame.links {
            let rest = match link {
                Link::Node(id) => {
                    let n = &self.nodes[id as usize];
                    match (n.worst, n.best) {
                        (Some(w), Some(b)) => Some((w.cycles, b.cycles)),
                        _ => None,
                    }
                }
                Link::End(_) => Some((self.end_cycles, self.end_cycles)),
                Link::Returned => Some((0, 0)),
            };
            let Some((w, b)) = rest else { continue };
            // The first successor wins ties, so equal loop passes take equal paths.
            if worst.is_none_or(|x| w + 1 > x.cycles) {
                worst = Some(Extreme {
                    cycles: w + 1,
                    next: link,
                });
            }
            if best.is_none_or(|x| b + 1 < x.cycles) {
                best = Some(Extreme {
                    cycles: b + 1,
                    next: link,
                });
            }
        }
        let node = &mut self.nodes[frame.node as usize];
        node.worst = worst;
        node.best = best;
        node.status = Status::Done;
    }

    /// The error for the cycle from the frame at `at` to the top of the stack and back.
    fn cycle(&self, frames: &[Frame], at: usize) -> Error {
        let ring: Vec<&State> = frames[at..]
            .iter()
            .map(|f| &self.nodes[f.node as usize].state)
            .collect();
        let pcs: Vec<u16> = ring.iter().map(|s| s.pc).collect();
        // The edges of the ring, the closing one last; the branch is the last backward one.
        let n = pcs.len();
        let (branch, target) = (0..n)
            .rev()
            .map(|i| (pcs[i], pcs[(i + 1) % n]))
            .find(|(from, to)| to <= from)
            .expect("a cycle of addresses goes back somewhere");
        let endless = frames[at..].iter().all(|f| f.links.len() == 1);
        let unknown_counter = ring.iter().any(|s| {
            s.counter.is_none()
                && self
                    .machine
                    .word(s.pc)
                    .is_some_and(|w| Machine::tests_counter(w.seq))
        });
        let cause = if endless {
            LoopCause::Endless
        } else if unknown_counter {
            LoopCause::CounterUnknown
        } else {
            LoopCause::Condition
        };
        let m = self.machine;
        Error::UnboundedLoop(Box::new(UnboundedLoop {
            first: m.place(*pcs.iter().min().expect("a ring has a state")),
            last: m.place(*pcs.iter().max().expect("a ring has a state")),
            branch: m.place(branch),
            target: m.place(target),
            cause,
        }))
    }
}
