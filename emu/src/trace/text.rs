//! The text trace: one line per cycle, a stable format (snapshot tests diff it, so a changed
//! cycle count or value shows up as a changed line).
//!
//! ```text
//! 12 005 loop+2 y=00000003 ...Z T | AB ADD RAMF a=1 b=2 sl=LOAD CJP cc=Z ba=0x7 | r2=00000003 sr=...Z
//! ```
//!
//! Columns, separated by single spaces (no padding: a line is as short as its content):
//!
//! 1. the cycle number (from 0 at power-on), in decimal;
//! 2. the address of the executing word (the microaddress in the pipeline), three hex digits;
//! 3. `label+offset` from the nearest global label at or below it (`-` without one; cut to its
//!    first 1008 bytes, at a character boundary, should a label be longer);
//! 4. `y=` the Am2901 Y bus: a datapath word, as hex digits, one per four bits of the datapath
//!    (eight for 32 bits), without `0x`;
//! 5. the ALU flags of this cycle, `CVNZ` with `.` for a clear flag (what `sl=LOAD` would latch);
//! 6. the condition: `T` passed, `F` failed, `-` for ALWAYS;
//! 7. `|` and the microword: the fields that differ from their defaults, in the order and
//!    notation of `isa`'s disassembly (`isa::microword::Decoded`'s `Display`), except that the
//!    Am2901 source, function and destination and the Am2910 instruction stand as their bare
//!    mnemonics (`AB ADD RAMF`, `CJP` for `src=AB alu=ADD dst=RAMF`, `seq=CJP`; the four
//!    sets of mnemonics are disjoint); `nop` when every field is at its default;
//! 8. when anything changed at the edge: `|` and the changes, in a fixed order, as `name=value`:
//!    `r0`..`r15`, `q`, `sr` (status register), `cnt` (Am2910 register/counter), `sp` (stack
//!    depth), `tos`, `tab` (table data register), `tick`, `mbox` (words in the mailbox),
//!    `period`, `out`, `fault`, `steps` (step latch, per joint `+ - .`), `err`, `lev`,
//!    `t1`..`t6` (angle counters), `k0`..`k7`, `lo1`..`lo6`, `hi1`..`hi6`, `s0`..`s255`
//!    (a scratchpad word written with a new value); then the events of
//!    the edge as `@name` or `@name=value`: `@lookup=T:INDEX`, `@pop=WORD`, `@out=WORD` (every
//!    write, also of an unchanged value), `@strobe=SIGNS`, `@halt`, and the data sheet events
//!    `@push_on_full`, `@pop_on_empty`, `@empty_stack_read`, `@mailbox_empty`.
//!
//! Datapath words (`r`, `q`, `tab`, `period`, `out`, `fault`, `s`, `@out`) are hex digits as
//! in column 4 (`@pop`, a mailbox word, always eight); microaddresses (`cnt`, `tos`) are `0x`
//! and three hex digits; counts (`sp`, `tick`, `mbox`, `t`, `k`, `lo`, `hi`, the lookup's table
//! and index) are decimal.

use super::{TraceFilter, Watched, Worker};
use crate::host::Flow;
use crate::machine::Machine;
use crate::observe::{CycleInfo, Interest, Observer};
use isa::machine::{JOINTS, StatusRegister};
use isa::microword::MICROSTORE_WORDS;
use std::io::Write;

/// Writes the text trace to `W`. Lines are built in a buffer of 256 KiB and written in whole
/// buffers: by the tracing thread ([`TextTrace::new`]) or by a writer thread of the trace's
/// own ([`TextTrace::in_background`]).
pub struct TextTrace<W: Write> {
    sink: Sink<W>,
    filter: TraceFilter,
    watched: Watched,
    /// The line buffer: `FLUSH_AT + LINE_WINDOW` bytes, filled up to `pos`.
    buf: Vec<u8>,
    pos: usize,
    /// The most one line can take, rendered text and changes together.
    room: usize,
    /// Per address: `AAA label+offset y=`, rendered once.
    prefix: Vec<Rendered>,
    /// Per address: ` | ` and the compact microword, rendered once.
    word: Vec<Rendered>,
    error: Option<std::io::Error>,
    lines: u64,
    counter: Counter,
}

/// Where full buffers go.
enum Sink<W: Write> {
    /// Written by the tracing thread.
    Direct(W),
    /// Handed to a writer thread.
    Worker(Worker<W>),
    /// Taken back (after `into_inner` started).
    Gone,
}

/// Lines are written out once the buffer holds this much (256 KiB: to a file on this project's
/// machine a little faster than 1 MiB, the source of the kernel's copy staying in the L2 cache).
const FLUSH_AT: usize = 1 << 18;

/// The most the changes and events of one line take (all of them at once take about 1100
/// bytes), with the slack of the fixed-size copies.
const CHANGES_ROOM: usize = 4096;

/// Buffers a background trace keeps in flight (each `FLUSH_AT` and a line).
const BUFFERS: usize = 4;

impl<W: Write> TextTrace<W> {
    /// A trace of the cycles and addresses `filter` selects, written to `out` by the thread
    /// that runs the machine.
    pub fn new(out: W, filter: TraceFilter) -> Self {
        TextTrace::with_sink(Sink::Direct(out), filter)
    }

    fn with_sink(sink: Sink<W>, filter: TraceFilter) -> Self {
        TextTrace {
            sink,
            filter,
            watched: Watched::default(),
            buf: Vec::new(),
            pos: 0,
            room: 0,
            prefix: Vec::new(),
            word: Vec::new(),
            error: None,
            lines: 0,
            counter: Counter::new(),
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

    /// The writer back, with everything written to it (a background trace's thread has
    /// finished).
    pub fn into_inner(mut self) -> W {
        let _ = self.write_out();
        match std::mem::replace(&mut self.sink, Sink::Gone) {
            Sink::Direct(w) => w,
            Sink::Worker(worker) => worker.finish().0,
            // `sink` is only taken here, by value.
            Sink::Gone => unreachable!("the writer is taken once"),
        }
    }

    /// Writes the buffer's lines out (or hands them to the writer thread).
    fn write_out(&mut self) -> std::io::Result<()> {
        let n = std::mem::take(&mut self.pos);
        if n == 0 {
            return Ok(());
        }
        match &mut self.sink {
            Sink::Direct(w) => w.write_all(&self.buf[..n]),
            Sink::Worker(worker) => {
                let full = std::mem::take(&mut self.buf);
                let size = full.len();
                self.buf = worker.swap(full, n)?;
                self.buf.resize(size, 0);
                Ok(())
            }
            Sink::Gone => Ok(()),
        }
    }

    fn render_program(&mut self, machine: &Machine) {
        let program = machine.program();
        self.prefix = (0..MICROSTORE_WORDS as u16)
            .map(|a| {
                let mut p = Vec::with_capacity(32);
                p.extend_from_slice(&hex8(u32::from(a) << 20)[..3]);
                p.push(b' ');
                p.extend_from_slice(cut(program.place(a)).as_bytes());
                p.extend_from_slice(b" y=");
                Rendered::new(&p)
            })
            .collect();
        self.word = (0..MICROSTORE_WORDS as u16)
            .map(|a| {
                let mut w = b" | ".to_vec();
                w.extend_from_slice(cut(&compact_word(program.text(a))).as_bytes());
                Rendered::new(&w)
            })
            .collect();
        let widest = |r: &[Rendered]| r.iter().map(Rendered::padded).max().unwrap_or(0);
        self.room = 64 + widest(&self.prefix) + widest(&self.word) + CHANGES_ROOM;
        debug_assert!(self.room <= LINE_MAX, "a line fits its window");
        self.buf.resize(FLUSH_AT + LINE_WINDOW, 0);
    }
}

/// `text`, cut to the last character boundary within [`RENDERED_MAX`] less the rendered
/// text's own few bytes (only a label of about a thousand characters is).
fn cut(text: &str) -> &str {
    let max = RENDERED_MAX - 16;
    if text.len() <= max {
        return text;
    }
    let mut end = max;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    &text[..end]
}

impl<W: Write + Send + 'static> TextTrace<W> {
    /// A trace of the cycles and addresses `filter` selects, written to `out` by a thread of
    /// its own: the running thread formats lines and hands full buffers over (at most four
    /// buffers of about 256 KiB in flight, so memory stays flat; the running thread waits when
    /// the writer falls behind). Give it the file itself: it writes in whole buffers.
    ///
    /// It pays where the writer gets a CPU of its own: the kernel's copy into the page cache
    /// then overlaps the stepping and formatting (`uemu run --trace` uses it when the process
    /// has more than one CPU; `emu/README.md`, "Speed", has the figures of both).
    pub fn in_background(out: W, filter: TraceFilter) -> Self {
        TextTrace::with_sink(Sink::Worker(Worker::spawn(out, BUFFERS)), filter)
    }
}

/// The microword in the trace's notation: `isa`'s disassembly with the Am2901 source, function
/// and destination and the Am2910 instruction as bare mnemonics.
pub(crate) fn compact_word(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for token in text.split(' ') {
        if !out.is_empty() {
            out.push(' ');
        }
        let bare = ["src=", "alu=", "dst=", "seq="]
            .iter()
            .find_map(|p| token.strip_prefix(p));
        out.push_str(bare.unwrap_or(token));
    }
    out
}

/// Two lowercase hex digits per byte value, as the little-endian `u16` of their text.
const HEX2: [u16; 256] = {
    const HEX: &[u8; 16] = b"0123456789abcdef";
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = u16::from_le_bytes([HEX[i >> 4], HEX[i & 15]]);
        i += 1;
    }
    t
};

/// Eight lowercase hex digits of `v`, the most significant first (formed in a register: four
/// independent table reads, no stores to read back).
#[inline(always)]
pub(crate) fn hex8(v: u32) -> [u8; 8] {
    let pair = |shift: u32| u64::from(HEX2[((v >> shift) & 0xFF) as usize]);
    (pair(24) | pair(16) << 16 | pair(8) << 32 | pair(0) << 48).to_le_bytes()
}

/// Text rendered once and appended in fixed-size copies (not a call to `memcpy` for every
/// short string): the first 64 bytes (padded) in one piece, the rest in pieces of 32, and the
/// real length. Nearly every `AAA label+offset y=` and microword fits the first piece.
#[derive(Clone, Debug)]
struct Rendered {
    head: [u8; 64],
    rest: Box<[[u8; 32]]>,
    len: usize,
}

impl Rendered {
    fn new(bytes: &[u8]) -> Rendered {
        let (first, more) = bytes.split_at(bytes.len().min(64));
        let mut head = [b' '; 64];
        head[..first.len()].copy_from_slice(first);
        let rest = more
            .chunks(32)
            .map(|c| {
                let mut chunk = [b' '; 32];
                chunk[..c.len()].copy_from_slice(c);
                chunk
            })
            .collect();
        Rendered {
            head,
            rest,
            len: bytes.len(),
        }
    }

    /// The bytes an append writes (the padded length).
    fn padded(&self) -> usize {
        64 + self.rest.len() * 32
    }
}

/// The cycle number as text: the ASCII digits of up to sixteen digits held in one integer, the
/// first digit in the low byte (as they lie in memory), appended with one 16-byte store.
/// Consecutive cycle numbers whose last digit is not 9 cost a test and an add to the last
/// digit's byte; every tenth (and any jump) is formatted again. Numbers of seventeen digits and
/// more are formatted the usual way. (No byte is stored and read back wide: the earlier counters
/// that kept the text in memory stalled on that store's forwarding.)
#[derive(Clone, Debug)]
struct Counter {
    /// The text, `len` bytes from the low byte (the rest zero).
    text: u128,
    /// `1 << 8 * (len - 1)`: the last digit's unit.
    unit: u128,
    len: u32,
    value: u64,
    /// `value` has more than sixteen digits.
    wide: bool,
}

/// The first number of seventeen digits.
const WIDE: u64 = 10_000_000_000_000_000;

impl Counter {
    fn new() -> Self {
        let mut c = Counter {
            text: 0,
            unit: 0,
            len: 1,
            value: 0,
            wide: false,
        };
        c.set(0);
        c
    }

    /// Formats `v` afresh.
    #[cold]
    fn set(&mut self, v: u64) {
        self.value = v;
        self.wide = v >= WIDE;
        if self.wide {
            return;
        }
        let mut b = itoa::Buffer::new();
        let digits = b.format(v).as_bytes();
        let mut bytes = [0u8; 16];
        bytes[..digits.len()].copy_from_slice(digits);
        self.text = u128::from_le_bytes(bytes);
        self.len = digits.len() as u32;
        self.unit = 1 << (8 * (self.len - 1));
    }

    /// Appends the text of `v`.
    #[inline(always)]
    fn put(&mut self, cur: &mut Cursor, v: u64) {
        let last = (self.text >> (8 * (self.len - 1))) as u8;
        if v == self.value.wrapping_add(1) && last != b'9' && !self.wide {
            self.text += self.unit;
            self.value = v;
        } else if v != self.value || self.wide {
            self.set(v);
            if self.wide {
                cur.dec(v);
                return;
            }
        }
        cur.put_n(&self.text.to_le_bytes(), self.len as usize);
    }
}

/// A cursor writing one line into its window of the line buffer: [`LINE_WINDOW`] bytes from the
/// line's start, of which the line takes at most [`LINE_MAX`] (its `room`), so the fixed-size
/// copies (which may write past what they count) stay inside the window. Positions are taken
/// modulo [`LINE_MAX`], which they never reach: the compiler sees every fixed-size copy in
/// bounds and checks none.
struct Cursor<'a> {
    buf: &'a mut [u8; LINE_WINDOW],
    pos: usize,
}

/// The most one line takes: the widest rendered texts are cut to [`RENDERED_MAX`] so that
/// `64 + 2 (RENDERED_MAX + 64) + CHANGES_ROOM` stays below it.
const LINE_MAX: usize = 1 << 13;
/// The window a line is written into: twice [`LINE_MAX`].
const LINE_WINDOW: usize = 2 * LINE_MAX;
/// The most a rendered `label+offset` or microword takes (a longer label is cut there).
const RENDERED_MAX: usize = 1024;
const _: () = assert!(64 + 2 * (RENDERED_MAX + 64) + CHANGES_ROOM <= LINE_MAX);

impl Cursor<'_> {
    /// The cursor's position as the compiler can bound it.
    #[inline(always)]
    fn at(&self) -> usize {
        self.pos & (LINE_MAX - 1)
    }

    /// Appends `bytes`.
    #[inline(always)]
    fn put<const N: usize>(&mut self, bytes: &[u8; N]) {
        let p = self.at();
        self.buf[p..p + N].copy_from_slice(bytes);
        self.pos += N;
    }

    /// Copies `bytes` but counts only the first `n` of them.
    #[inline(always)]
    fn put_n<const N: usize>(&mut self, bytes: &[u8; N], n: usize) {
        let p = self.at();
        self.buf[p..p + N].copy_from_slice(bytes);
        self.pos += n;
    }

    #[inline(always)]
    fn byte(&mut self, b: u8) {
        let p = self.at();
        self.buf[p] = b;
        self.pos += 1;
    }

    #[inline]
    fn slice(&mut self, bytes: &[u8]) {
        let p = self.at();
        self.buf[p..p + bytes.len()].copy_from_slice(bytes);
        self.pos += bytes.len();
    }

    #[inline(always)]
    fn rendered(&mut self, r: &Rendered) {
        let start = self.pos;
        self.put(&r.head);
        if !r.rest.is_empty() {
            for chunk in r.rest.iter() {
                self.put(chunk);
            }
        }
        self.pos = start + r.len;
    }

    /// A datapath word: the hex digits of `v << shift` that `digits` counts.
    #[inline(always)]
    fn word(&mut self, v: u32, f: Format) {
        self.put_n(&hex8(v << f.shift), f.digits);
    }

    /// A microaddress: `0x` and three hex digits.
    #[inline]
    fn address(&mut self, a: u16) {
        self.put(b"0x");
        self.put_n(&hex8(u32::from(a) << 20), 3);
    }

    #[inline]
    fn dec(&mut self, v: u64) {
        let mut b = itoa::Buffer::new();
        self.slice(b.format(v).as_bytes());
    }

    #[inline]
    fn signed(&mut self, v: i64) {
        let mut b = itoa::Buffer::new();
        self.slice(b.format(v).as_bytes());
    }

    #[inline]
    fn flags(&mut self, sr: StatusRegister) {
        self.put(&FLAGS[flags_index(sr.c, sr.v, sr.n, sr.z)]);
    }

    #[inline]
    fn signs(&mut self, signs: &[i8; JOINTS]) {
        for &s in signs {
            self.byte(match s {
                0 => b'.',
                s if s > 0 => b'+',
                _ => b'-',
            });
        }
    }

    /// ` name=`, from a name padded to eight bytes and its length.
    #[inline(always)]
    fn name(&mut self, (text, len): (&[u8; 8], usize)) {
        self.put_n(text, len);
    }
}

/// How datapath words print: `digits` hex digits, of the word shifted left by `shift`.
#[derive(Clone, Copy)]
struct Format {
    digits: usize,
    shift: u32,
}

#[inline(always)]
fn flags_index(c: bool, v: bool, n: bool, z: bool) -> usize {
    usize::from(c) << 3 | usize::from(v) << 2 | usize::from(n) << 1 | usize::from(z)
}

/// `CVNZ` with `.` for clear, by [`flags_index`].
const FLAGS: [[u8; 4]; 16] = {
    let mut t = [[b'.'; 4]; 16];
    let mut i = 0;
    while i < 16 {
        if i & 8 != 0 {
            t[i][0] = b'C';
        }
        if i & 4 != 0 {
            t[i][1] = b'V';
        }
        if i & 2 != 0 {
            t[i][2] = b'N';
        }
        if i & 1 != 0 {
            t[i][3] = b'Z';
        }
        i += 1;
    }
    t
};

/// ` CVNZ C` (flags and condition) by [`flags_index`] and the condition (0 ALWAYS, 1 passed,
/// 2 failed), padded to eight bytes.
const FLAGS_CONDITION: [[[u8; 8]; 3]; 16] = {
    let mut t = [[[b' '; 8]; 3]; 16];
    let mut i = 0;
    while i < 16 {
        let mut c = 0;
        while c < 3 {
            let mut k = 0;
            while k < 4 {
                t[i][c][1 + k] = FLAGS[i][k];
                k += 1;
            }
            t[i][c][6] = [b'-', b'T', b'F'][c];
            c += 1;
        }
        i += 1;
    }
    t
};

/// ` P<digits>=` for `N` registers from number `first`, padded to eight bytes, and lengths.
const fn names<const N: usize>(prefix: u8, first: usize) -> [([u8; 8], usize); N] {
    let mut t = [([b' '; 8], 0); N];
    let mut i = 0;
    while i < N {
        let v = first + i;
        let mut s = [b' '; 8];
        s[1] = prefix;
        let len = if v >= 10 {
            s[2] = b'0' + (v / 10) as u8;
            s[3] = b'0' + (v % 10) as u8;
            s[4] = b'=';
            5
        } else {
            s[2] = b'0' + v as u8;
            s[3] = b'=';
            4
        };
        t[i] = (s, len);
        i += 1;
    }
    t
}

const RAM_NAMES: [([u8; 8], usize); 16] = names(b'r', 0);
const THETA_NAMES: [([u8; 8], usize); JOINTS] = names(b't', 1);
const K_NAMES: [([u8; 8], usize); isa::machine::KREGS] = names(b'k', 0);

#[inline(always)]
fn n(t: &([u8; 8], usize)) -> (&[u8; 8], usize) {
    (&t.0, t.1)
}

/// Appends one line of the text trace (without the newline) from the rendered prefix and
/// word of its address, and brings `watched` up to date.
#[inline(always)]
fn format_line(
    cur: &mut Cursor,
    info: &CycleInfo,
    machine: &Machine,
    watched: &mut Watched,
    f: Format,
    (prefix, word): (&Rendered, &Rendered),
    counter: &mut Counter,
) {
    counter.put(cur, info.cycle);
    cur.byte(b' ');
    cur.rendered(prefix);
    cur.word(info.y, f);
    let fl = info.flags;
    let cond = match info.condition {
        None => 0,
        Some(true) => 1,
        Some(false) => 2,
    };
    cur.put_n(
        &FLAGS_CONDITION[flags_index(fl.c, fl.v, fl.n, fl.z)][cond],
        7,
    );
    cur.rendered(word);
    // ` |` is written and taken back when nothing changed.
    let bar = cur.pos;
    cur.put(b" |");
    changes(cur, machine, watched, info.peripheral, f);
    if let Some((address, old, new)) = info.scratch {
        if old != new {
            cur.put(b" s");
            cur.dec(u64::from(address));
            cur.byte(b'=');
            cur.word(new, f);
        }
    }
    if let Some((table, index)) = info.lookup {
        cur.put(b" @lookup=");
        cur.dec(u64::from(table));
        cur.byte(b':');
        cur.dec(u64::from(index));
    }
    if info.popped.is_some()
        || info.output.is_some()
        || info.strobe.is_some()
        || info.halted
        || info.sequencer_events.any()
        || info.mailbox_empty_read
    {
        rare_events(cur, info, f);
    }
    if cur.pos == bar + 2 {
        cur.pos = bar;
    }
}

/// The events that few cycles have.
#[cold]
#[inline(never)]
fn rare_events(cur: &mut Cursor, info: &CycleInfo, f: Format) {
    if let Some(w) = info.popped {
        cur.put(b" @pop=");
        cur.put(&hex8(w));
    }
    if let Some(w) = info.output {
        cur.put(b" @out=");
        cur.word(w, f);
    }
    if let Some(s) = info.strobe {
        cur.put(b" @strobe=");
        cur.signs(&s.steps);
    }
    if info.halted {
        cur.put(b" @halt");
    }
    let e = info.sequencer_events;
    for (on, name) in [
        (e.push_on_full, &b" @push_on_full"[..]),
        (e.pop_on_empty, b" @pop_on_empty"),
        (e.empty_stack_read, b" @empty_stack_read"),
        (info.mailbox_empty_read, b" @mailbox_empty"),
    ] {
        if on {
            cur.slice(name);
        }
    }
}

/// Appends ` name=value` for every watched value that changed, in print order, and brings
/// `watched` up to `m`. Peripheral values are compared only when `peripheral`.
#[inline(always)]
fn changes(cur: &mut Cursor, m: &Machine, w: &mut Watched, peripheral: bool, f: Format) {
    // The core values are compared with the machine in place (no copy of the whole state:
    // this runs every traced cycle). A bit per changed register, in one pass the compiler can
    // vectorize.
    let ram = m.alu.registers();
    let mut changed = 0u32;
    // Four registers at a time: one wide comparison a group, the bits only for a group that
    // differs (a word writes at most one register). The ranges are four long: the fallbacks
    // are never taken.
    for g in 0..4 {
        let new: &[u32; 4] = ram[4 * g..4 * g + 4].try_into().unwrap_or(&[0; 4]);
        let old: &[u32; 4] = w.ram[4 * g..4 * g + 4].try_into().unwrap_or(&[0; 4]);
        if new != old {
            for (r, (n, o)) in new.iter().zip(old).enumerate() {
                changed |= u32::from(n != o) << (4 * g + r);
            }
        }
    }
    while changed != 0 {
        let r = changed.trailing_zeros() as usize;
        changed &= changed - 1;
        w.ram[r] = ram[r];
        cur.name(n(&RAM_NAMES[r & 15]));
        cur.word(ram[r], f);
    }
    let q = m.alu.q();
    if q != w.q {
        w.q = q;
        cur.put(b" q=");
        cur.word(q, f);
    }
    if m.status != w.sr {
        w.sr = m.status;
        cur.put(b" sr=");
        cur.flags(m.status);
    }
    let cnt = m.seq.register();
    if cnt != w.cnt {
        w.cnt = cnt;
        cur.put(b" cnt=");
        cur.address(cnt);
    }
    let sp = m.seq.stack_pointer();
    if sp != w.sp {
        w.sp = sp;
        cur.put(b" sp=");
        cur.dec(u64::from(sp));
    }
    let tos = m.seq.tos();
    if tos != w.tos {
        w.tos = tos;
        cur.put(b" tos=");
        cur.address(tos);
    }
    if m.table.data != w.tab {
        w.tab = m.table.data;
        cur.put(b" tab=");
        cur.word(w.tab, f);
    }
    if m.timer.tick != w.tick {
        w.tick = m.timer.tick;
        cur.put(b" tick=");
        cur.byte(b'0' + u8::from(w.tick));
    }
    let mbox = m.mailbox.depth - m.mailbox.space();
    if mbox != w.mbox {
        w.mbox = mbox;
        cur.put(b" mbox=");
        cur.dec(mbox as u64);
    }
    if peripheral {
        peripheral_changes(cur, m, w, f);
    }
}

/// The values only peripheral words change.
#[inline(never)]
fn peripheral_changes(cur: &mut Cursor, m: &Machine, w: &mut Watched, f: Format) {
    let old = *w;
    w.capture_peripheral(m);
    if w.period != old.period {
        cur.put(b" period=");
        cur.word(w.period, f);
    }
    if w.out != old.out {
        cur.put(b" out=");
        cur.word(w.out, f);
    }
    if w.fault != old.fault {
        cur.put(b" fault=");
        cur.word(w.fault, f);
    }
    if w.steps != old.steps {
        cur.put(b" steps=");
        cur.signs(&w.steps);
    }
    if w.err != old.err {
        cur.put(b" err=");
        cur.signs(&w.err);
    }
    if w.lev != old.lev {
        cur.put(b" lev=");
        cur.signs(&w.lev.map(|n| if n { -1 } else { 1 }));
    }
    for (j, (new, old)) in w.theta.iter().zip(&old.theta).enumerate() {
        if new != old {
            cur.name(n(&THETA_NAMES[j]));
            cur.dec(u64::from(*new));
        }
    }
    for (k, (new, old)) in w.k.iter().zip(&old.k).enumerate() {
        if new != old {
            cur.name(n(&K_NAMES[k]));
            cur.dec(u64::from(*new));
        }
    }
    for (j, (new, old)) in w.lo.iter().zip(&old.lo).enumerate() {
        if new != old {
            cur.put(b" lo");
            cur.byte(b'1' + j as u8);
            cur.byte(b'=');
            cur.signed(i64::from(*new));
        }
    }
    for (j, (new, old)) in w.hi.iter().zip(&old.hi).enumerate() {
        if new != old {
            cur.put(b" hi");
            cur.byte(b'1' + j as u8);
            cur.byte(b'=');
            cur.signed(i64::from(*new));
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
        if !self.filter.shows(info.address) {
            self.watched.update(machine, info.peripheral, |_, _| {});
            return Flow::Continue;
        }
        let digits = (machine.width().bits() / 4) as usize;
        let f = Format {
            digits,
            shift: 32 - 4 * digits as u32,
        };
        let a = usize::from(info.address) & (MICROSTORE_WORDS - 1);
        // The buffer holds `FLUSH_AT + LINE_WINDOW` bytes and `pos` is below `FLUSH_AT` here.
        let Some(window) = self
            .buf
            .get_mut(self.pos..self.pos + LINE_WINDOW)
            .and_then(|w| <&mut [u8; LINE_WINDOW]>::try_from(w).ok())
        else {
            unreachable!("the line buffer has a window after every line start")
        };
        let mut cur = Cursor {
            buf: window,
            pos: 0,
        };
        format_line(
            &mut cur,
            info,
            machine,
            &mut self.watched,
            f,
            (&self.prefix[a], &self.word[a]),
            &mut self.counter,
        );
        cur.byte(b'\n');
        debug_assert!(cur.pos <= self.room, "a line fits its room");
        self.pos += cur.pos;
        self.lines += 1;
        if self.pos >= FLUSH_AT {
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
        match &mut self.sink {
            Sink::Direct(w) => w.flush(),
            Sink::Worker(worker) => worker.flush(),
            Sink::Gone => Ok(()),
        }
    }
}

impl<W: Write> Drop for TextTrace<W> {
    fn drop(&mut self) {
        // A background trace dropped unfinished: its thread writes what it has and ends.
        if let Sink::Worker(worker) = std::mem::replace(&mut self.sink, Sink::Gone) {
            drop(worker.finish());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex8_matches_the_formatter() {
        for v in (0..=0xFFFFu32).chain((0..=0xFFFF).map(|v| v << 16 | 0x5a5a)) {
            assert_eq!(hex8(v), *format!("{v:08x}").as_bytes(), "{v:#x}");
        }
        for v in [
            0u32,
            1,
            9,
            10,
            15,
            16,
            0x1234_5678,
            0x9abc_def0,
            0xffff_ffff,
            0x0a0b_0c0d,
        ] {
            assert_eq!(hex8(v), *format!("{v:08x}").as_bytes(), "{v:#x}");
        }
    }

    #[test]
    fn the_counter_counts_up_and_jumps() {
        let mut c = Counter::new();
        let mut buf = [0u8; LINE_WINDOW];
        let mut text = |v: u64| {
            let mut cur = Cursor {
                buf: &mut buf,
                pos: 0,
            };
            c.put(&mut cur, v);
            let n = cur.pos;
            String::from_utf8(buf[..n].to_vec()).unwrap()
        };
        assert_eq!(text(0), "0");
        for v in 1..=100_001 {
            assert_eq!(text(v), v.to_string());
        }
        assert_eq!(text(7), "7");
        for start in [99_999_990, 9_999_999_990, 99_999_999_999_990, WIDE - 10] {
            for v in start..start + 20 {
                assert_eq!(text(v), v.to_string());
            }
        }
        for v in [u64::MAX - 1, u64::MAX, 12, 13, 99, 100] {
            assert_eq!(text(v), v.to_string());
        }
    }

    #[test]
    fn long_texts_are_cut_at_a_character_boundary() {
        assert_eq!(cut("loop+2"), "loop+2");
        let long = "é".repeat(RENDERED_MAX);
        let c = cut(&long);
        assert!(c.len() <= RENDERED_MAX - 16 && c.len() >= RENDERED_MAX - 18);
        assert!(long.starts_with(c));
    }

    #[test]
    fn the_compact_word_drops_four_field_names() {
        assert_eq!(
            compact_word("src=AB alu=ADD dst=RAMF a=1 b=2 sl=LOAD seq=CJP cc=Z ba=0x7 dsrc=TAB"),
            "AB ADD RAMF a=1 b=2 sl=LOAD CJP cc=Z ba=0x7 dsrc=TAB"
        );
        assert_eq!(compact_word("nop"), "nop");
    }
}
