//! The JSON lines trace: one object per cycle with the text trace's content.
//!
//! ```text
//! {"cycle":12,"address":5,"place":"loop+2","y":3,"flags":"...Z","condition":true,"word":"src=AB alu=ADD dst=RAMF a=1 b=2","changes":{"r2":3,"sr":"...Z"},"events":{}}
//! ```
//!
//! Words, addresses and counts are JSON numbers (unsigned; limits signed); flags and per-joint
//! signs are strings as in the text trace; `condition` is `null` for ALWAYS. `events` holds
//! `lookup` (`[table, index]`), `pop`, `out`, `strobe`, `halt` and the data sheet events
//! (`push_on_full`, `pop_on_empty`, `empty_stack_read`, `mailbox_empty`) as `true`.

use super::{TraceFilter, Value, Watched, push_dec, push_flags, push_signed, push_signs};
use crate::host::Flow;
use crate::machine::Machine;
use crate::observe::{CycleInfo, Interest, Observer};
use std::io::Write;

/// Writes the JSON lines trace to `W` (give it a `BufWriter`).
pub struct JsonTrace<W: Write> {
    out: W,
    filter: TraceFilter,
    watched: Watched,
    line: Vec<u8>,
    error: Option<std::io::Error>,
}

impl<W: Write> JsonTrace<W> {
    /// A trace of the cycles and addresses `filter` selects.
    pub fn new(out: W, filter: TraceFilter) -> Self {
        JsonTrace {
            out,
            filter,
            watched: Watched::default(),
            line: Vec::with_capacity(512),
            error: None,
        }
    }

    /// The writer back.
    pub fn into_inner(self) -> W {
        self.out
    }
}

fn push_str(line: &mut Vec<u8>, s: &str) {
    // Writing into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *line, s);
}

fn push_json_value(line: &mut Vec<u8>, value: Value) {
    match value {
        Value::Word(w) => push_dec(line, u64::from(w)),
        Value::Address(a) => push_dec(line, u64::from(a)),
        Value::Count(c) => push_dec(line, c),
        Value::Signed(s) => push_signed(line, s),
        Value::Flags(f) => {
            line.push(b'"');
            push_flags(line, f.c, f.v, f.n, f.z);
            line.push(b'"');
        }
        Value::Signs(s) => {
            line.push(b'"');
            push_signs(line, &s);
            line.push(b'"');
        }
    }
}

impl<W: Write> Observer for JsonTrace<W> {
    fn interest(&self, cycle: u64) -> Interest {
        if self.error.is_some() {
            return Interest::Idle { until: u64::MAX };
        }
        self.filter.interest(cycle)
    }

    fn begin(&mut self, machine: &Machine) {
        self.watched = Watched::of(machine);
    }

    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow {
        if !self.filter.shows(info.address) {
            self.watched.update(machine, info.peripheral, |_, _| {});
            return Flow::Continue;
        }
        let program = machine.program();
        let line = &mut self.line;
        line.clear();
        line.extend_from_slice(b"{\"cycle\":");
        push_dec(line, info.cycle);
        line.extend_from_slice(b",\"address\":");
        push_dec(line, u64::from(info.address));
        line.extend_from_slice(b",\"place\":");
        push_str(line, program.place(info.address));
        line.extend_from_slice(b",\"y\":");
        push_dec(line, u64::from(info.y));
        line.extend_from_slice(b",\"flags\":\"");
        let f = info.flags;
        push_flags(line, f.c, f.v, f.n, f.z);
        line.extend_from_slice(match info.condition {
            None => b"\",\"condition\":null",
            Some(true) => b"\",\"condition\":true",
            Some(false) => b"\",\"condition\":false",
        });
        line.extend_from_slice(b",\"word\":");
        push_str(line, program.text(info.address));
        line.extend_from_slice(b",\"changes\":{");
        let mut first = true;
        self.watched
            .update(machine, info.peripheral, |name, value| {
                if !first {
                    line.push(b',');
                }
                first = false;
                line.push(b'"');
                line.extend_from_slice(name.as_bytes());
                line.extend_from_slice(b"\":");
                push_json_value(line, value);
            });
        if let Some((address, old, new)) = info.scratch {
            if old != new {
                if !first {
                    line.push(b',');
                }
                line.extend_from_slice(b"\"s");
                push_dec(line, u64::from(address));
                line.extend_from_slice(b"\":");
                push_dec(line, u64::from(new));
            }
        }
        line.extend_from_slice(b"},\"events\":{");
        let mut first = true;
        let mut key = |line: &mut Vec<u8>, name: &[u8]| {
            if !first {
                line.push(b',');
            }
            first = false;
            line.push(b'"');
            line.extend_from_slice(name);
            line.extend_from_slice(b"\":");
        };
        if let Some((table, index)) = info.lookup {
            key(line, b"lookup");
            line.push(b'[');
            push_dec(line, u64::from(table));
            line.push(b',');
            push_dec(line, u64::from(index));
            line.push(b']');
        }
        if let Some(w) = info.popped {
            key(line, b"pop");
            push_dec(line, u64::from(w));
        }
        if let Some(w) = info.output {
            key(line, b"out");
            push_dec(line, u64::from(w));
        }
        if let Some(s) = info.strobe {
            key(line, b"strobe");
            line.push(b'"');
            push_signs(line, &s.steps);
            line.push(b'"');
        }
        let e = info.sequencer_events;
        for (on, name) in [
            (info.halted, &b"halt"[..]),
            (e.push_on_full, b"push_on_full"),
            (e.pop_on_empty, b"pop_on_empty"),
            (e.empty_stack_read, b"empty_stack_read"),
            (info.mailbox_empty_read, b"mailbox_empty"),
        ] {
            if on {
                key(line, name);
                line.extend_from_slice(b"true");
            }
        }
        line.extend_from_slice(b"}}\n");
        if let Err(e) = self.out.write_all(line) {
            self.error = Some(e);
            return Flow::Pause;
        }
        Flow::Continue
    }

    fn finish(&mut self, _machine: &Machine) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()
    }
}
