//! The table unit's address pipeline as the fast loop runs it: `isa`'s [`TableUnit`] keeps its
//! stages to itself and reads the PROM at every edge, so the emulator follows the same stages in
//! a ring of its own, with each lookup's PROM word read once when the lookup starts (the PROMs do
//! not change during a run). The full step clocks both; the fast loop clocks only the ring and
//! writes the data register, and [`Pipe::sync`] puts the stages back into the [`TableUnit`]
//! when a stretch ends, so the architectural state is the same either way.

use isa::machine::{TableFault, TableUnit};

/// Ring size: more than the longest pipeline (63 stages for a latency of 64).
const RING: usize = 64;

/// One stage of the address pipeline with the PROM word it addresses, packed into one word so
/// the ring moves a register, not a struct: the index in bits 19..0 (a count below 2^20), the
/// table in bits 27..24 (0: no lookup), bit 28 set when the read faults, the PROM word in bits
/// 63..32 (0 when it faults).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Stage(u64);

impl Stage {
    /// The index's bits.
    pub const INDEX_MASK: u32 = 0x000F_FFFF;
    /// Where the table number starts (four bits).
    pub const TAB_SHIFT: u32 = 24;
    /// The fault bit.
    pub const BAD: u64 = 1 << 28;
    /// Where the PROM word starts.
    pub const WORD_SHIFT: u32 = 32;

    /// A lookup of `tab` (1..=15) at `index` in `tables`.
    #[inline]
    pub fn lookup(tables: &[Vec<i32>], tab: u8, index: u32) -> Stage {
        let address =
            u64::from(index & Stage::INDEX_MASK) | u64::from(tab & 15) << Stage::TAB_SHIFT;
        match read(tables, tab, index) {
            Ok(value) => Stage::read(tab, index, value),
            Err(_) => Stage(address | Stage::BAD),
        }
    }

    /// A lookup of `tab` (1..=15) at `index` whose read gave `word`.
    #[inline]
    pub fn read(tab: u8, index: u32, word: u32) -> Stage {
        Stage(
            u64::from(index & Stage::INDEX_MASK)
                | u64::from(tab & 15) << Stage::TAB_SHIFT
                | u64::from(word) << Stage::WORD_SHIFT,
        )
    }

    /// The packed word (for the compiled blocks, `jit`, which keep a stage in a register).
    #[inline]
    pub fn bits(self) -> u64 {
        self.0
    }

    /// A stage from its packed word ([`bits`](Self::bits)).
    #[inline]
    pub fn from_bits(bits: u64) -> Stage {
        Stage(bits)
    }

    /// The table (0: no lookup).
    #[inline]
    pub fn tab(self) -> u8 {
        (self.0 >> Stage::TAB_SHIFT) as u8 & 15
    }

    /// The index.
    #[inline]
    pub fn index(self) -> u32 {
        self.0 as u32 & Stage::INDEX_MASK
    }

    /// Whether the read faults.
    #[inline]
    pub fn bad(self) -> bool {
        self.0 & Stage::BAD != 0
    }

    /// The PROM word.
    #[inline]
    pub fn value(self) -> u32 {
        (self.0 >> Stage::WORD_SHIFT) as u32
    }

    /// The data register's load from this stage as the oldest at an edge: its word, nothing
    /// without a lookup; returns the stage when its read faults.
    #[inline(always)]
    pub fn load(self, data: &mut u32) -> Option<Stage> {
        if self.tab() == 0 {
            None
        } else if self.bad() {
            Some(self)
        } else {
            *data = self.value();
            None
        }
    }
}

/// The PROM read of a lookup, as `TableUnit::clock` does it.
pub(crate) fn read(tables: &[Vec<i32>], table: u8, index: u32) -> Result<u32, TableFault> {
    match tables.get(usize::from(table).wrapping_sub(1)) {
        Some(t) if t.is_empty() => Err(TableFault::Empty { table }),
        Some(t) => match t.get(index as usize) {
            Some(&v) => Ok(v as u32),
            None => Err(TableFault::PastEnd {
                table,
                index,
                len: t.len(),
            }),
        },
        None => Err(TableFault::Empty { table }),
    }
}

/// The stages of the address pipeline, newest at `head`.
#[derive(Clone, Debug)]
pub(crate) struct Pipe {
    ring: [Stage; RING],
    head: usize,
    /// Stages less one (the latency less two): the oldest is `last` behind the newest.
    last: usize,
    /// The ring has moved on since the [`TableUnit`] was last brought up to date.
    dirty: bool,
}

impl Pipe {
    /// The pipeline of a table unit of `latency` at power-on (every stage empty).
    pub fn new(latency: u32) -> Pipe {
        Pipe {
            ring: [Stage::default(); RING],
            head: 0,
            last: (latency.max(2) - 2) as usize,
            dirty: false,
        }
    }

    /// The clock edge, as `TableUnit::clock`: the data register loads the word the oldest stage
    /// addresses (and holds when it has no lookup), the stages move on, and `issue` enters (or
    /// the address register holds). Returns the oldest stage when its read faults.
    ///
    /// The fast loop marks the ring [`dirty`](Self::touch) once for the stretch, not here.
    #[inline]
    pub fn clock(&mut self, data: &mut u32, issue: Option<Stage>) -> Option<Stage> {
        let oldest = self.ring[self.head.wrapping_sub(self.last) % RING];
        let newest = self.ring[self.head % RING];
        self.head = self.head.wrapping_add(1);
        self.ring[self.head % RING] = issue.unwrap_or(newest);
        oldest.load(data)
    }

    /// Whether the pipeline has one stage (latency 2, the default): the fast loop then keeps
    /// that stage in a register ([`sole`](Self::sole), [`set_sole`](Self::set_sole)) instead of
    /// clocking the ring.
    #[inline]
    pub fn is_single(&self) -> bool {
        self.last == 0
    }

    /// The one stage of a single-stage pipeline (the newest in any case).
    #[inline]
    pub fn sole(&self) -> Stage {
        self.ring[self.head % RING]
    }

    /// Puts the one stage of a single-stage pipeline back (and marks the ring ahead of the
    /// [`TableUnit`]).
    #[inline]
    pub fn set_sole(&mut self, stage: Stage) {
        self.ring[self.head % RING] = stage;
        self.dirty = true;
    }

    /// Marks the ring as ahead of the [`TableUnit`]: [`clock`](Self::clock)s follow.
    #[inline]
    pub fn touch(&mut self) {
        self.dirty = true;
    }

    /// The same edge for a [`TableUnit`] the caller clocks itself (the full step).
    #[inline]
    pub fn follow(&mut self, issue: Option<Stage>) {
        let newest = self.ring[self.head % RING];
        self.head = self.head.wrapping_add(1);
        self.ring[self.head % RING] = issue.unwrap_or(newest);
    }

    /// Reads every stage's word again (a socket was plugged in).
    pub fn reread(&mut self, tables: &[Vec<i32>]) {
        for s in &mut self.ring {
            if s.tab() != 0 {
                *s = Stage::lookup(tables, s.tab(), s.index());
            }
        }
    }

    /// Brings the [`TableUnit`]'s stages up to the ring's, keeping its data register: one
    /// clock per stage, oldest first.
    pub fn sync(&mut self, unit: &mut TableUnit) {
        if !self.dirty {
            return;
        }
        let data = unit.data;
        for k in (0..=self.last).rev() {
            let s = self.ring[self.head.wrapping_sub(k) % RING];
            // The reads these clocks do are not the machine's: their results are dropped.
            let _ = unit.clock(Some((s.tab(), s.index())));
        }
        unit.data = data;
        self.dirty = false;
    }
}
