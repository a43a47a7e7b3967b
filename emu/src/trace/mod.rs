//! Trace writers: observers that write one record per cycle.
//!
//! * [`TextTrace`]: the stable text format, one line per cycle (see [`text`]).
//! * [`JsonTrace`]: JSON lines with the same content.
//! * [`VcdTrace`]: a value change dump for GTKWave.
//!
//! All stream through the writer they are given (wrap files in a `BufWriter`); none allocates
//! per cycle. They print only what changed: each keeps the watched state ([`Watched`]) of the
//! previous cycle and compares. A [`TraceFilter`] limits a trace to a cycle window (cycles
//! outside it run in the fast loop) and, for the text and JSON traces, to an address range
//! (cycles outside it are followed but not printed).

mod json;
pub mod text;
mod vcd;
mod worker;

pub use json::JsonTrace;
pub use text::TextTrace;
pub use vcd::VcdTrace;
use worker::Worker;

use crate::machine::Machine;
use crate::observe::Interest;
use isa::machine::{JOINTS, KREGS, StatusRegister};

/// Which cycles and addresses a trace shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceFilter {
    /// The first cycle traced.
    pub from_cycle: u64,
    /// The first cycle no longer traced (`u64::MAX`: to the end).
    pub to_cycle: u64,
    /// Only words at addresses in `[start, end)` (text and JSON).
    pub addresses: Option<(u16, u16)>,
}

impl Default for TraceFilter {
    fn default() -> Self {
        TraceFilter {
            from_cycle: 0,
            to_cycle: u64::MAX,
            addresses: None,
        }
    }
}

impl TraceFilter {
    /// Every cycle, every address.
    pub fn all() -> TraceFilter {
        TraceFilter::default()
    }

    /// The observer interest for this window.
    pub fn interest(&self, cycle: u64) -> Interest {
        if cycle < self.from_cycle {
            Interest::Idle {
                until: self.from_cycle,
            }
        } else if cycle < self.to_cycle {
            Interest::Active {
                until: self.to_cycle,
            }
        } else {
            Interest::Idle { until: u64::MAX }
        }
    }

    /// Whether a word at `address` is shown.
    #[inline]
    pub fn shows(&self, address: u16) -> bool {
        self.addresses
            .is_none_or(|(s, e)| (s..e).contains(&address))
    }
}

/// The state the traces watch, as of one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Watched {
    /// Am2901 RAM.
    pub ram: [u32; 16],
    /// Am2901 Q.
    pub q: u32,
    /// The status register.
    pub sr: StatusRegister,
    /// The Am2910 register/counter.
    pub cnt: u16,
    /// The Am2910 stack pointer (words on the stack).
    pub sp: u8,
    /// The Am2910 top of stack.
    pub tos: u16,
    /// The table data register.
    pub tab: u32,
    /// The timer's tick flip-flop.
    pub tick: bool,
    /// The timer period.
    pub period: u32,
    /// Words in the mailbox.
    pub mbox: usize,
    /// The output port.
    pub out: u32,
    /// The fault register.
    pub fault: u32,
    /// The step latch.
    pub steps: [i8; JOINTS],
    /// The error signs.
    pub err: [i8; JOINTS],
    /// The lever signs (true: negative).
    pub lev: [bool; JOINTS],
    /// The angle counters.
    pub theta: [u32; JOINTS],
    /// The constant angle registers.
    pub k: [u32; KREGS],
    /// Lower limits.
    pub lo: [i32; JOINTS],
    /// Upper limits.
    pub hi: [i32; JOINTS],
}

/// A watched value, typed for formatting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Value {
    /// A datapath word (hex).
    Word(u32),
    /// A microaddress or Am2910 count (3 hex digits).
    Address(u16),
    /// An unsigned count (decimal).
    Count(u64),
    /// A signed count (decimal).
    Signed(i64),
    /// Status flags (`CVNZ`, `.` for clear).
    Flags(StatusRegister),
    /// Per-joint signs (`+`, `-`, `.`).
    Signs([i8; JOINTS]),
}

/// Names of the watched values, in print order.
const RAM_NAMES: [&str; 16] = [
    "r0", "r1", "r2", "r3", "r4", "r5", "r6", "r7", "r8", "r9", "r10", "r11", "r12", "r13", "r14",
    "r15",
];
const THETA_NAMES: [&str; JOINTS] = ["t1", "t2", "t3", "t4", "t5", "t6"];
const K_NAMES: [&str; KREGS] = ["k0", "k1", "k2", "k3", "k4", "k5", "k6", "k7"];
const LO_NAMES: [&str; JOINTS] = ["lo1", "lo2", "lo3", "lo4", "lo5", "lo6"];
const HI_NAMES: [&str; JOINTS] = ["hi1", "hi2", "hi3", "hi4", "hi5", "hi6"];

impl Watched {
    /// The watched state of a machine.
    pub fn of(m: &Machine) -> Watched {
        let mut w = Watched::default();
        w.capture_core(m);
        w.capture_peripheral(m);
        w
    }

    /// The values any cycle may change.
    #[inline]
    fn capture_core(&mut self, m: &Machine) {
        self.ram = *m.alu.registers();
        self.q = m.alu.q();
        self.sr = m.status;
        self.cnt = m.seq.register();
        self.sp = m.seq.stack_pointer();
        self.tos = m.seq.tos();
        self.tab = m.table.data;
        self.tick = m.timer.tick;
        self.mbox = m.mailbox.depth - m.mailbox.space();
    }

    /// The values only peripheral words change.
    #[inline]
    fn capture_peripheral(&mut self, m: &Machine) {
        self.period = m.timer.period;
        self.out = m.out_port;
        self.fault = m.fault_register;
        self.steps = m.steps.latch;
        self.err = m.steps.err;
        self.lev = m.steps.lever_neg;
        self.theta = m.angles.counters;
        self.k = m.angles.k;
        self.lo = m.angles.limit_lo;
        self.hi = m.angles.limit_hi;
    }

    /// Brings `self` up to `m`, calling `sink` for every value that changed, in print order.
    /// Peripheral values are compared only when `peripheral` (a word that may change them ran).
    #[inline]
    pub fn update(
        &mut self,
        m: &Machine,
        peripheral: bool,
        mut sink: impl FnMut(&'static str, Value),
    ) {
        // The core values are compared with the machine in place (no copy of the whole state:
        // this runs every traced cycle).
        let ram = m.alu.registers();
        // A bit per changed register, in one pass the compiler can vectorize.
        let mut changed = 0u32;
        for (r, (new, old)) in ram.iter().zip(&self.ram).enumerate() {
            changed |= u32::from(new != old) << r;
        }
        while changed != 0 {
            let r = changed.trailing_zeros() as usize;
            changed &= changed - 1;
            self.ram[r] = ram[r];
            sink(RAM_NAMES[r], Value::Word(ram[r]));
        }
        let q = m.alu.q();
        if q != self.q {
            self.q = q;
            sink("q", Value::Word(q));
        }
        if m.status != self.sr {
            self.sr = m.status;
            sink("sr", Value::Flags(m.status));
        }
        let cnt = m.seq.register();
        if cnt != self.cnt {
            self.cnt = cnt;
            sink("cnt", Value::Address(cnt));
        }
        let sp = m.seq.stack_pointer();
        if sp != self.sp {
            self.sp = sp;
            sink("sp", Value::Count(u64::from(sp)));
        }
        let tos = m.seq.tos();
        if tos != self.tos {
            self.tos = tos;
            sink("tos", Value::Address(tos));
        }
        if m.table.data != self.tab {
            self.tab = m.table.data;
            sink("tab", Value::Word(self.tab));
        }
        if m.timer.tick != self.tick {
            self.tick = m.timer.tick;
            sink("tick", Value::Count(u64::from(self.tick)));
        }
        let mbox = m.mailbox.depth - m.mailbox.space();
        if mbox != self.mbox {
            self.mbox = mbox;
            sink("mbox", Value::Count(mbox as u64));
        }
        if !peripheral {
            return;
        }
        let old = *self;
        self.capture_peripheral(m);
        if self.period != old.period {
            sink("period", Value::Word(self.period));
        }
        if self.out != old.out {
            sink("out", Value::Word(self.out));
        }
        if self.fault != old.fault {
            sink("fault", Value::Word(self.fault));
        }
        if self.steps != old.steps {
            sink("steps", Value::Signs(self.steps));
        }
        if self.err != old.err {
            sink("err", Value::Signs(self.err));
        }
        if self.lev != old.lev {
            sink(
                "lev",
                Value::Signs(self.lev.map(|n| if n { -1 } else { 1 })),
            );
        }
        changed_counts(&THETA_NAMES, &self.theta, &old.theta, &mut sink);
        changed_counts(&K_NAMES, &self.k, &old.k, &mut sink);
        for (name, (new, old)) in LO_NAMES.iter().zip(self.lo.iter().zip(&old.lo)) {
            if new != old {
                sink(name, Value::Signed(i64::from(*new)));
            }
        }
        for (name, (new, old)) in HI_NAMES.iter().zip(self.hi.iter().zip(&old.hi)) {
            if new != old {
                sink(name, Value::Signed(i64::from(*new)));
            }
        }
    }
}

/// Reports the counts that differ.
#[inline]
fn changed_counts(
    names: &[&'static str],
    new: &[u32],
    old: &[u32],
    sink: &mut impl FnMut(&'static str, Value),
) {
    for (name, (n, o)) in names.iter().zip(new.iter().zip(old)) {
        if n != o {
            sink(name, Value::Count(u64::from(*n)));
        }
    }
}

/// Two decimal digits per value below 100.
const DEC2: [[u8; 2]; 100] = {
    let mut t = [[0u8; 2]; 100];
    let mut i = 0;
    while i < 100 {
        t[i] = [b'0' + (i / 10) as u8, b'0' + (i % 10) as u8];
        i += 1;
    }
    t
};

/// The decimal digits of `v`, right-aligned in a 20-byte array; returns the array and where
/// the digits start.
#[inline]
fn dec_digits(mut v: u64) -> ([u8; 20], usize) {
    let mut tmp = [b' '; 20];
    let mut i = tmp.len();
    while v >= 100 {
        let d = DEC2[(v % 100) as usize];
        v /= 100;
        i -= 2;
        tmp[i] = d[0];
        tmp[i + 1] = d[1];
    }
    if v >= 10 {
        let d = DEC2[v as usize];
        i -= 2;
        tmp[i] = d[0];
        tmp[i + 1] = d[1];
    } else {
        i -= 1;
        tmp[i] = b'0' + v as u8;
    }
    (tmp, i)
}

/// Appends a decimal number.
#[inline]
pub(crate) fn push_dec(buf: &mut Vec<u8>, v: u64) {
    let (tmp, i) = dec_digits(v);
    buf.extend_from_slice(&tmp[i..]);
}

/// Appends a signed decimal number.
#[inline]
pub(crate) fn push_signed(buf: &mut Vec<u8>, v: i64) {
    if v < 0 {
        buf.push(b'-');
    }
    push_dec(buf, v.unsigned_abs());
}

/// Appends flags as `CVNZ` with `.` for a clear flag.
#[inline]
pub(crate) fn push_flags(buf: &mut Vec<u8>, c: bool, v: bool, n: bool, z: bool) {
    buf.extend_from_slice(&[
        if c { b'C' } else { b'.' },
        if v { b'V' } else { b'.' },
        if n { b'N' } else { b'.' },
        if z { b'Z' } else { b'.' },
    ]);
}

/// Appends per-joint signs as `+`, `-`, `.`.
#[inline]
pub(crate) fn push_signs(buf: &mut Vec<u8>, signs: &[i8; JOINTS]) {
    for &s in signs {
        buf.push(match s {
            0 => b'.',
            s if s > 0 => b'+',
            _ => b'-',
        });
    }
}
