//! The VCD trace: a value change dump that GTKWave and other waveform viewers open.
//!
//! Cycle *n* spans `[n*P, (n+1)*P)` with P the clock period (`$timescale` 1 ns when the clock
//! divides 1 GHz, else 1 ps). `clk` rises at `n*P` (the edge that loaded word *n*) and falls at
//! `n*P + P/2`. `upc` (the address of the executing word) and `y` (the Y bus) hold cycle *n*'s
//! values from `n*P`; registers, flags, ports, the step latch and the angle counters change at
//! the rising edges, so at `n*P` they show the state before cycle *n*'s edge, and cycle *n*'s
//! results appear at `(n+1)*P`. All signals sit in the scope `machine`. The cycle window of the
//! [`TraceFilter`] applies; the address filter does not (a waveform has no gaps).

use super::TraceFilter;
use crate::host::Flow;
use crate::machine::Machine;
use crate::observe::{CycleInfo, Interest, Observer};
use std::io::Write;

/// Signal indices.
const CLK: usize = 0;
const UPC: usize = 1;
const Y: usize = 2;
/// First of the signals that change at the edges (state).
const STATE: usize = 3;

/// Writes a VCD to `W` (give it a `BufWriter`).
pub struct VcdTrace<W: Write> {
    out: W,
    filter: TraceFilter,
    names: Vec<(String, u32)>,
    /// Values last written, `None` before the first.
    emitted: Vec<Option<u64>>,
    /// The state signals after the last edge (or at `begin`).
    state: Vec<u64>,
    period: u64,
    unit: &'static str,
    header: bool,
    dumped: bool,
    last_cycle: Option<u64>,
    line: Vec<u8>,
    error: Option<std::io::Error>,
}

impl<W: Write> VcdTrace<W> {
    /// A VCD of the cycles `filter` selects, for a machine clocked at `clock_hz` with a
    /// datapath of `datapath_bits`.
    pub fn new(out: W, filter: TraceFilter, clock_hz: u64, datapath_bits: u32) -> Self {
        let w = datapath_bits;
        let mut names: Vec<(String, u32)> =
            vec![("clk".into(), 1), ("upc".into(), 12), ("y".into(), w)];
        for flag in ["sr_c", "sr_v", "sr_n", "sr_z"] {
            names.push((flag.into(), 1));
        }
        for r in 0..16 {
            names.push((format!("r{r}"), w));
        }
        names.push(("q".into(), w));
        names.push(("cnt".into(), 12));
        names.push(("sp".into(), 4));
        names.push(("tab".into(), 32));
        names.push(("tick".into(), 1));
        names.push(("mbox".into(), 16));
        names.push(("out".into(), w));
        names.push(("fault".into(), w));
        names.push(("steps".into(), 12));
        for j in 1..=6 {
            names.push((format!("theta{j}"), 32));
        }
        let hz = clock_hz.max(1);
        let (period, unit) = if 1_000_000_000 % hz == 0 {
            (1_000_000_000 / hz, "1ns")
        } else {
            ((1_000_000_000_000 / hz).max(2), "1ps")
        };
        let n = names.len();
        VcdTrace {
            out,
            filter,
            names,
            emitted: vec![None; n],
            state: vec![0; n],
            period: period.max(2),
            unit,
            header: false,
            dumped: false,
            last_cycle: None,
            line: Vec::with_capacity(4096),
            error: None,
        }
    }

    /// The signal names and widths, in declaration order.
    pub fn signals(&self) -> impl Iterator<Item = (&str, u32)> {
        self.names.iter().map(|(n, w)| (n.as_str(), *w))
    }

    /// The clock period in timescale units, and the unit (`1ns` or `1ps`).
    pub fn period(&self) -> (u64, &'static str) {
        (self.period, self.unit)
    }

    /// The writer back.
    pub fn into_inner(self) -> W {
        self.out
    }

    fn capture(&mut self, m: &Machine) {
        let s = &mut self.state;
        let sr = m.status;
        s[STATE] = u64::from(sr.c);
        s[STATE + 1] = u64::from(sr.v);
        s[STATE + 2] = u64::from(sr.n);
        s[STATE + 3] = u64::from(sr.z);
        for (r, &v) in m.alu.registers().iter().enumerate() {
            s[STATE + 4 + r] = u64::from(v);
        }
        let mut i = STATE + 20;
        s[i] = u64::from(m.alu.q());
        i += 1;
        s[i] = u64::from(m.seq.register());
        i += 1;
        s[i] = u64::from(m.seq.stack_pointer());
        i += 1;
        s[i] = u64::from(m.table.data);
        i += 1;
        s[i] = u64::from(m.timer.tick);
        i += 1;
        s[i] = (m.mailbox.depth - m.mailbox.space()) as u64;
        i += 1;
        s[i] = u64::from(m.out_port);
        i += 1;
        s[i] = u64::from(m.fault_register);
        i += 1;
        s[i] = u64::from(m.steps.latch_word());
        i += 1;
        for &c in &m.angles.counters {
            s[i] = u64::from(c);
            i += 1;
        }
    }

    fn write_header(&mut self) {
        let l = &mut self.line;
        l.extend_from_slice(b"$version uemu (emu crate) $end\n");
        l.extend_from_slice(format!("$timescale {} $end\n", self.unit).as_bytes());
        l.extend_from_slice(b"$scope module machine $end\n");
        for (i, (name, width)) in self.names.iter().enumerate() {
            l.extend_from_slice(b"$var wire ");
            super::push_dec(l, u64::from(*width));
            l.push(b' ');
            push_id(l, i);
            l.push(b' ');
            l.extend_from_slice(name.as_bytes());
            l.extend_from_slice(b" $end\n");
        }
        l.extend_from_slice(b"$upscope $end\n$enddefinitions $end\n");
        self.header = true;
    }

    /// Writes every signal whose value differs from the last one written.
    fn emit(&mut self, values: &[(usize, u64)], with_state: bool) {
        for &(i, v) in values {
            self.emit_one(i, v);
        }
        if with_state {
            for i in STATE..self.names.len() {
                self.emit_one(i, self.state[i]);
            }
        }
    }

    #[inline]
    fn emit_one(&mut self, i: usize, v: u64) {
        if self.emitted[i] == Some(v) {
            return;
        }
        self.emitted[i] = Some(v);
        let l = &mut self.line;
        if self.names[i].1 == 1 {
            l.push(if v & 1 != 0 { b'1' } else { b'0' });
        } else {
            l.push(b'b');
            let bits = (64 - v.leading_zeros()).max(1);
            for k in (0..bits).rev() {
                l.push(if (v >> k) & 1 != 0 { b'1' } else { b'0' });
            }
            l.push(b' ');
        }
        push_id(l, i);
        l.push(b'\n');
    }

    fn timestamp(&mut self, t: u64) {
        self.line.push(b'#');
        super::push_dec(&mut self.line, t);
        self.line.push(b'\n');
    }

    fn flush_line(&mut self) -> Flow {
        if self.line.len() < 3500 {
            return Flow::Continue;
        }
        self.write_out()
    }

    fn write_out(&mut self) -> Flow {
        if let Err(e) = self.out.write_all(&self.line) {
            self.error = Some(e);
            self.line.clear();
            return Flow::Pause;
        }
        self.line.clear();
        Flow::Continue
    }
}

/// Appends the identifier code of signal `i` (printable ASCII from `!`).
fn push_id(l: &mut Vec<u8>, mut i: usize) {
    loop {
        l.push(b'!' + (i % 94) as u8);
        i /= 94;
        if i == 0 {
            break;
        }
        i -= 1;
    }
}

impl<W: Write> Observer for VcdTrace<W> {
    fn interest(&self, cycle: u64) -> Interest {
        if self.error.is_some() {
            return Interest::Idle { until: u64::MAX };
        }
        self.filter.interest(cycle)
    }

    fn begin(&mut self, machine: &Machine) {
        if !self.header {
            self.write_header();
        }
        self.capture(machine);
    }

    fn cycle(&mut self, info: &CycleInfo, machine: &Machine) -> Flow {
        let t = info.cycle * self.period;
        self.timestamp(t);
        let first = !self.dumped;
        if first {
            self.line.extend_from_slice(b"$dumpvars\n");
            self.dumped = true;
        }
        self.emit(
            &[
                (CLK, 1),
                (UPC, u64::from(info.address)),
                (Y, u64::from(info.y)),
            ],
            true,
        );
        if first {
            self.line.extend_from_slice(b"$end\n");
        }
        self.timestamp(t + self.period / 2);
        self.emit(&[(CLK, 0)], false);
        self.capture(machine);
        self.last_cycle = Some(info.cycle);
        self.flush_line()
    }

    fn finish(&mut self, _machine: &Machine) -> std::io::Result<()> {
        if !self.header {
            self.write_header();
        }
        if let Some(last) = self.last_cycle.take() {
            self.timestamp((last + 1) * self.period);
            self.emit(&[(CLK, 1)], true);
        }
        self.write_out();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()
    }
}
