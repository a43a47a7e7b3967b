//! The text trace: one line per cycle, a stable format (snapshot tests diff it, so a changed
//! cycle count or value shows up as a changed line).
//!
//! ```text
//!        12 005 loop+2           y=0x0000_0003 ...Z T | src=AB alu=ADD dst=RAMF a=1 b=2 sl=LOAD seq=CJP cc=Z ba=0x7 | r2=0x0000_0003 sr=...Z
//! ```
//!
//! Columns, separated by single spaces:
//!
//! 1. the cycle number (from 0 at power-on), right-aligned in 9 columns;
//! 2. the address of the executing word (the microaddress in the pipeline), three hex digits;
//! 3. `label+offset` from the nearest global label at or below it (`-` without one), padded
//!    to 16 columns;
//! 4. `y=` the Am2901 Y bus, in hex with `_` every four digits;
//! 5. the ALU flags of this cycle, `CVNZ` with `.` for a clear flag (what `sl=LOAD` would latch);
//! 6. the condition: `T` passed, `F` failed, `-` for ALWAYS;
//! 7. `|` and the microword as `isa` disassembles it (fields that differ from their defaults);
//! 8. when anything changed at the edge: `|` and the changes, in a fixed order, as `name=value`:
//!    `r0`..`r15`, `q`, `sr` (status register), `cnt` (Am2910 register/counter), `sp` (stack
//!    depth), `tos`, `tab` (table data register), `tick`, `mbox` (words in the mailbox),
//!    `period`, `out`, `fault`, `steps` (step latch, per joint `+ - .`), `err`, `lev`,
//!    `t1`..`t6` (angle counters), `k0`..`k7`, `lo1`..`lo6`, `hi1`..`hi6`, `s0`..`s255`
//!    (a scratchpad word written with a new value); then the events of
//!    the edge as `@name` or `@name=value`: `@lookup=T:INDEX`, `@pop=WORD`, `@out=WORD` (every
//!    write, also of an unchanged value), `@strobe=SIGNS`, `@halt`, and the data sheet events
//!    `@push_on_full`, `@pop_on_empty`, `@empty_stack_read`, `@mailbox_empty`.

use super::{
    DecimalCounter, Rendered, TraceFilter, Watched, push_address, push_dec, push_signs, push_value,
    push_word,
};
use crate::host::Flow;
use crate::machine::Machine;
use crate::observe::{CycleInfo, Interest, Observer};
use isa::microword::MICROSTORE_WORDS;
use std::io::Write;

/// Writes the text trace to `W`. Lines are built in a 1 MiB buffer of its own and written in
/// large blocks.
pub struct TextTrace<W: Write> {
    out: W,
    filter: TraceFilter,
    watched: Watched,
    buf: Vec<u8>,
    /// Per address: `AAA label+offset<pad> y=`, rendered once.
    prefix: Vec<Rendered>,
    /// Per address: ` | ` and the disassembly, rendered once.
    word: Vec<Rendered>,
    error: Option<std::io::Error>,
    lines: u64,
    counter: DecimalCounter,
}

const FLUSH_AT: usize = 1 << 20;

impl<W: Write> TextTrace<W> {
    /// A trace of the cycles and addresses `filter` selects.
    pub fn new(out: W, filter: TraceFilter) -> Self {
        TextTrace {
            out,
            filter,
            watched: Watched::default(),
            buf: Vec::with_capacity(FLUSH_AT + 4096),
            prefix: Vec::new(),
            word: Vec::new(),
            error: None,
            lines: 0,
            counter: DecimalCounter::new(),
        }
    }

    /// Lines written.
    pub fn lines(&self) -> u64 {
        self.lines
    }

    /// The first write error, if any (the trace stops writing after it).
    pub fn error(&self) -> Option<&std::io::Error> {
        self.error.as_ref()
    }

    /// The writer back, with everything written to it.
    pub fn into_inner(mut self) -> W {
        let _ = self.write_out();
        self.out
    }

    fn write_out(&mut self) -> std::io::Result<()> {
        let r = self.out.write_all(&self.buf);
        self.buf.clear();
        r
    }

    fn render_program(&mut self, machine: &Machine) {
        let program = machine.program();
        self.prefix = (0..MICROSTORE_WORDS as u16)
            .map(|a| {
                let mut p = Vec::with_capacity(32);
                push_address(&mut p, a);
                p.push(b' ');
                let place = program.place(a).as_bytes();
                p.extend_from_slice(place);
                p.resize(p.len() + 16usize.saturating_sub(place.len()), b' ');
                p.extend_from_slice(b" y=");
                Rendered::new(&p)
            })
            .collect();
        self.word = (0..MICROSTORE_WORDS as u16)
            .map(|a| {
                let mut w = b" | ".to_vec();
                w.extend_from_slice(program.text(a).as_bytes());
                Rendered::new(&w)
            })
            .collect();
    }
}

/// Appends one line of the text trace to `line` (without the newline), from the rendered
/// prefix and word of its address. `watched` is brought up to date.
pub(crate) fn format_line(
    line: &mut Vec<u8>,
    info: &CycleInfo,
    machine: &Machine,
    watched: &mut Watched,
    digits: u32,
    (prefix, word): (&Rendered, &Rendered),
    counter: &mut DecimalCounter,
) {
    // Nine columns, more for cycle numbers of ten digits and up. Read in place: the counter's
    // last store was one byte, which a copy of the whole array could not take straight from
    // the store buffer.
    let start = counter.start().min(11);
    let text = counter.text(info.cycle);
    if start == 11 {
        line.extend_from_slice(&text[11..]);
    } else {
        line.extend_from_slice(&text[start..]);
    }
    line.push(b' ');
    prefix.append(line);
    push_word(line, info.y, digits);
    let f = info.flags;
    line.extend_from_slice(&[
        b' ',
        if f.c { b'C' } else { b'.' },
        if f.v { b'V' } else { b'.' },
        if f.n { b'N' } else { b'.' },
        if f.z { b'Z' } else { b'.' },
        b' ',
        match info.condition {
            None => b'-',
            Some(true) => b'T',
            Some(false) => b'F',
        },
    ]);
    word.append(line);
    let mut first = true;
    let mut sep = |line: &mut Vec<u8>| {
        line.extend_from_slice(if first { b" | " } else { b" " });
        first = false;
    };
    watched.update(machine, info.peripheral, |name, value| {
        sep(line);
        // Names are two to five letters: byte by byte beats a call to `memcpy`.
        for &b in name.as_bytes() {
            line.push(b);
        }
        line.push(b'=');
        push_value(line, value, digits);
    });
    if let Some((address, old, new)) = info.scratch {
        if old != new {
            sep(line);
            line.push(b's');
            push_dec(line, u64::from(address));
            line.push(b'=');
            push_word(line, new, digits);
        }
    }
    if let Some((table, index)) = info.lookup {
        sep(line);
        line.extend_from_slice(b"@lookup=");
        push_dec(line, u64::from(table));
        line.push(b':');
        push_dec(line, u64::from(index));
    }
    if let Some(w) = info.popped {
        sep(line);
        line.extend_from_slice(b"@pop=");
        push_word(line, w, 8);
    }
    if let Some(w) = info.output {
        sep(line);
        line.extend_from_slice(b"@out=");
        push_word(line, w, digits);
    }
    if let Some(s) = info.strobe {
        sep(line);
        line.extend_from_slice(b"@strobe=");
        push_signs(line, &s.steps);
    }
    if info.halted {
        sep(line);
        line.extend_from_slice(b"@halt");
    }
    let e = info.sequencer_events;
    for (on, name) in [
        (e.push_on_full, &b"@push_on_full"[..]),
        (e.pop_on_empty, b"@pop_on_empty"),
        (e.empty_stack_read, b"@empty_stack_read"),
        (info.mailbox_empty_read, b"@mailbox_empty"),
    ] {
        if on {
            sep(line);
            line.extend_from_slice(name);
        }
    }
}

impl<W: Write> Observer for TextTrace<W> {
    fn interest(&self, cycle: u64) -> Interest {
        if self.error.is_some() {
            return Interest::Idle { until: u64::MAX };
        }
        self.filter.interest(cycle)
    }

    fn begin(&mut self, machine: &Machine) {
        if self.prefix.is_empty() {
            self.render_program(machine);
        }
        self.watched = Watched::of(machine);
    }

    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow {
        let digits = machine.width().bits() / 4;
        if !self.filter.shows(info.address) {
            self.watched.update(machine, info.peripheral, |_, _| {});
            return Flow::Continue;
        }
        let a = usize::from(info.address) & (MICROSTORE_WORDS - 1);
        format_line(
            &mut self.buf,
            info,
            machine,
            &mut self.watched,
            digits,
            (&self.prefix[a], &self.word[a]),
            &mut self.counter,
        );
        self.buf.push(b'\n');
        self.lines += 1;
        if self.buf.len() >= FLUSH_AT {
            if let Err(e) = self.write_out() {
                self.error = Some(e);
                return Flow::Pause;
            }
        }
        Flow::Continue
    }

    fn finish(&mut self, _machine: &Machine) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.write_out()?;
        self.out.flush()
    }
}
