//! The machine state: the chips and board blocks of `isa`, the pipeline register, the cycle
//! counter, the host-visible ports and the fault state. Stepping lives in `step` (full model) and
//! `fast` (the hot loop); running in `run`.

use crate::exec::{Op, touch};
use crate::program::Program;
use isa::am2901::{FastAlu, REGISTERS, Width};
use isa::am2910::{Sequencer, Variant};
use isa::machine::{
    AngleUnit, JOINTS, KREGS, LiveConditions, MachineConfig, Mailbox, Scratchpad, StatusRegister,
    StepFormer, TABLE_SLOTS, TableFault, TableUnit, Timer,
};
use isa::microword::MICROSTORE_WORDS;
use serde::Serialize;

/// A machine configuration the emulator cannot build.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The datapath is not 4 to 32 bits in steps of 4.
    #[error("datapath of {0} bits: an Am2901 word is 4 to 32 bits in steps of 4")]
    DatapathBits(u32),
    /// The stack depth is neither the Am2910's nor the Am2910A's.
    #[error("stack depth {0}: the Am2910 has 5 words, the Am2910A 9")]
    StackDepth(usize),
    /// Counts per turn outside what the 20-bit angle counters can hold.
    #[error("{0} counts per turn: must be from 4 to 1048576 (20-bit angle counters)")]
    CountsPerTurn(u32),
    /// A table latency below the two registers of the pipeline or absurdly long.
    #[error("table latency {0}: must be from 2 to 64 cycles")]
    TableLatency(u32),
    /// The vector does not fit the Am2910's 12-bit D inputs.
    #[error("vector {0:#x} does not fit the Am2910's 12-bit address")]
    Vector(u16),
    /// A clock of 0 Hz.
    #[error("the clock frequency must be above 0 Hz")]
    Clock,
    /// A table slot outside 1..=15.
    #[error("table slot {0} does not exist: tables are numbered 1 to {TABLE_SLOTS}")]
    TableSlot(usize),
    /// A table of the wrong length.
    #[error("table {slot} has {len} words; the machine has {expected} counts per turn")]
    TableLength {
        /// The slot.
        slot: usize,
        /// Its length.
        len: usize,
        /// Counts per turn.
        expected: usize,
    },
}

/// Checks a configuration; returns the datapath width and the Am2910 variant.
pub fn check_config(config: &MachineConfig) -> Result<(Width, Variant), ConfigError> {
    let width = Width::new(config.datapath_bits)
        .map_err(|_| ConfigError::DatapathBits(config.datapath_bits))?;
    let variant = match config.stack_depth {
        5 => Variant::Am2910,
        9 => Variant::Am2910A,
        d => return Err(ConfigError::StackDepth(d)),
    };
    if !(4..=1 << 20).contains(&config.counts_per_turn) {
        return Err(ConfigError::CountsPerTurn(config.counts_per_turn));
    }
    if !(2..=64).contains(&config.table_latency) {
        return Err(ConfigError::TableLatency(config.table_latency));
    }
    if config.vector > 0x0FFF {
        return Err(ConfigError::Vector(config.vector));
    }
    if config.clock_hz == 0 {
        return Err(ConfigError::Clock);
    }
    Ok((width, variant))
}

/// Options of the emulator that are not part of the machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// Turn the data sheet's defined-but-wrong happenings (Am2910 push on full, pop from empty,
    /// a return from the empty stack, reading the empty mailbox) into faults instead of counting
    /// them.
    pub strict: bool,
    /// Compile hot blocks of the fast loop to native code (on by default; only the 32-bit board
    /// with the default table latency of 2 is compiled, other machines always interpret). The
    /// behaviour is the same either way, cycle for cycle.
    pub jit: bool,
    /// Whole entries of a block before it is compiled ([`DEFAULT_JIT_THRESHOLD`] by default;
    /// tests set it low so that short random programs run compiled code).
    pub jit_threshold: u32,
    /// Share compiled code with the process's other machines of the same program (on by
    /// default): a machine picks up the functions another has compiled instead of compiling
    /// them again, and never waits for another's compile (it interprets meanwhile). Off, the
    /// machine compiles and keeps its own, so its compiles and calls into native code do not
    /// depend on what machines on other threads do at the same time.
    pub jit_share: bool,
}

/// [`Options::jit_threshold`]'s default: a block compiles after this many whole entries, into a
/// function with every block the run has used (`jit`); once a machine runs compiled code, the
/// blocks it leaves for compile after an eighth of it. On the suite's jobs (a few thousand to a
/// few hundred thousand iterations each) the first function compiles in the first job's first
/// tenth of a second of machine time, and each later path after a thousand entries; 100 000
/// left the short jobs interpreted, and 2048 to 16 384 give the same rate within the host's
/// swing (`interp suite --jit-threshold N`). Machines of the same program pick the code up
/// after a few entries.
pub const DEFAULT_JIT_THRESHOLD: u32 = 8_192;

impl Default for Options {
    fn default() -> Options {
        Options {
            strict: false,
            jit: true,
            jit_threshold: DEFAULT_JIT_THRESHOLD,
            jit_share: true,
        }
    }
}

impl Options {
    /// The default options in strict mode.
    pub fn strict() -> Options {
        Options {
            strict: true,
            ..Options::default()
        }
    }
}

/// What the block compiler has done in a machine ([`Machine::jit_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JitStats {
    /// Blocks compiled to native code.
    pub blocks_compiled: u64,
    /// Entries of compiled blocks (each runs a block, or its part up to a guard that left it).
    pub calls: u64,
    /// Cycles those entries ran in native code (of [`Machine::cycles`]).
    pub cycles: u64,
    /// Host time this machine spent compiling blocks (not counting code it found compiled by
    /// another machine of the same program): part of the run's time.
    pub compile_time: std::time::Duration,
}

/// A machine fault: the run cannot go on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fault {
    /// The Am2910 addressed a word that is not programmed.
    #[error("fetch from unprogrammed address {address:#05x}")]
    UnprogrammedFetch {
        /// The address fetched.
        address: u16,
    },
    /// A table lookup of an empty socket (or past a table's end).
    #[error("table lookup failed: {message}")]
    Table {
        /// The table number.
        table: u8,
        /// The table unit's message.
        #[serde(skip)]
        message: TableMessage,
    },
    /// Strict mode: a push onto the full Am2910 stack.
    #[error("Am2910 stack overflow: push onto the full stack by the word at {address:#05x}")]
    StackOverflow {
        /// The pushing word.
        address: u16,
    },
    /// Strict mode: a pop from the empty Am2910 stack.
    #[error("Am2910 stack underflow: pop from the empty stack by the word at {address:#05x}")]
    StackUnderflow {
        /// The popping word.
        address: u16,
    },
    /// Strict mode: the next address was taken from the empty stack (undefined on the chip).
    #[error("Am2910 read of the empty stack by the word at {address:#05x}")]
    EmptyStackRead {
        /// The reading word.
        address: u16,
    },
    /// Strict mode: the mailbox was read (D bus or /MAP) while empty.
    #[error("read of the empty mailbox by the word at {address:#05x}")]
    MailboxEmpty {
        /// The reading word.
        address: u16,
    },
}

/// The table unit's fault, kept as a copyable value for [`Fault::Table`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TableMessage(pub TableFault);

impl core::fmt::Display for TableMessage {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        self.0.fmt(f)
    }
}

impl Fault {
    /// The fault for a table unit error.
    pub fn table(fault: TableFault) -> Fault {
        let table = match fault {
            TableFault::Empty { table } | TableFault::PastEnd { table, .. } => table,
        };
        Fault::Table {
            table,
            message: TableMessage(fault),
        }
    }
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StopReason {
    /// A word with `ydst=HALT` executed.
    Halted,
    /// The cycle limit was reached without a halt (a runaway).
    CycleLimit,
    /// The pipeline holds a word at a breakpoint (it has not executed).
    Breakpoint,
    /// The host or an observer asked to pause.
    Paused,
    /// A machine fault.
    Fault {
        /// Which.
        fault: Fault,
    },
}

/// Where and why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Stop {
    /// Why.
    pub reason: StopReason,
    /// Cycles executed since power-on.
    pub cycle: u64,
    /// The address of the word in the pipeline register (the next to execute).
    pub address: u16,
}

impl core::fmt::Display for Stop {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match &self.reason {
            StopReason::Halted => write!(f, "halted after {} cycles", self.cycle),
            StopReason::CycleLimit => write!(
                f,
                "cycle limit: still running after {} cycles (pipeline at {:#05x}), no halt",
                self.cycle, self.address
            ),
            StopReason::Breakpoint => {
                write!(
                    f,
                    "breakpoint at {:#05x} after {} cycles",
                    self.address, self.cycle
                )
            }
            StopReason::Paused => write!(f, "paused after {} cycles", self.cycle),
            StopReason::Fault { fault } => {
                write!(f, "fault after {} cycles: {fault}", self.cycle)
            }
        }
    }
}

/// Counts of the data sheet's defined-but-wrong happenings (counted in the default mode).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct EventCounts {
    /// Am2910 pushes onto the full stack (TOS overwritten).
    pub push_on_full: u64,
    /// Am2910 pops from the empty stack.
    pub pop_on_empty: u64,
    /// Next addresses taken from the empty stack (read as 0).
    pub empty_stack_read: u64,
    /// Reads of the empty mailbox (D bus MBOX or /MAP), read as 0.
    pub mailbox_empty_read: u64,
}

/// The emulated machine: state of every block, the program, and the host ports.
///
/// Power-on ([`Machine::new`], [`Machine::reset`]): every block at its reset state, the
/// pipeline register holds word 0 and the Am2910's uPC is 1, as if a JZ had executed.
#[derive(Clone, Debug)]
pub struct Machine {
    pub(crate) config: MachineConfig,
    pub(crate) options: Options,
    pub(crate) width: Width,
    pub(crate) mask: u32,
    variant: Variant,
    pub(crate) program: Program,
    /// One entry per microstore address.
    pub(crate) ops: Box<[Op; MICROSTORE_WORDS]>,
    breakpoints: Vec<u16>,

    pub(crate) alu: FastAlu,
    pub(crate) status: StatusRegister,
    pub(crate) seq: Sequencer,
    /// The address of the word in the pipeline register.
    pub(crate) pc: u16,
    pub(crate) cycle: u64,

    pub(crate) angles: AngleUnit,
    pub(crate) table: TableUnit,
    /// Clock edges the table pipeline still changes at without a new lookup (0: settled, its
    /// clock is then a no-op and the fast loop skips it).
    pub(crate) table_busy: u32,
    pub(crate) timer: Timer,
    pub(crate) mailbox: Mailbox,
    pub(crate) steps: StepFormer,
    pub(crate) scratch: Scratchpad,
    pub(crate) fault_register: u32,
    pub(crate) out_port: u32,
    pub(crate) stop_request: bool,

    pub(crate) halted: bool,
    pub(crate) fault: Option<Stop>,
    pub(crate) events: EventCounts,
    /// The live condition inputs as of the last refresh, and whether they may be stale.
    pub(crate) live: LiveConditions,
    /// `live` as a bit per condition code, for the fast loop.
    pub(crate) live_bits: u16,
    pub(crate) live_dirty: bool,
    /// The table pipeline's stages as the fast loop runs them (see `pipe`).
    pub(crate) pipe: crate::pipe::Pipe,
    /// Per address, the fast loop's block there: where its words start in `block_ops` and how
    /// many there are (packed, see `fast`), [`NO_BLOCK`] when not compiled yet, [`NOT_A_BLOCK`]
    /// when the word cannot start one.
    pub(crate) block_of: Box<[u32]>,
    /// The words of the compiled blocks, one block after the other (at most one block per
    /// address of at most `block::MAX_BLOCK` words: memory stays bounded).
    pub(crate) block_ops: Vec<Op>,
    /// The fast loop's buffer of the strobes compiled code batched (kept for its allocation).
    pub(crate) batched: Vec<(usize, crate::host::StepEvent)>,
    /// The first cycle from which no faulting table lookup can still be in the pipeline.
    pub(crate) table_clean_from: u64,
    /// The observer's marked addresses and their events (see `mark`).
    pub(crate) marks: crate::mark::MarkState,
    /// The block compiler (`jit`), where the options and the machine allow it.
    pub(crate) jit: crate::jit::Slot,
}

/// `Machine::block_of`: not compiled yet.
pub(crate) const NO_BLOCK: u32 = u32::MAX;
/// `Machine::block_of`: the word at this address cannot start a block.
pub(crate) const NOT_A_BLOCK: u32 = u32::MAX - 1;

impl Machine {
    /// A machine of `config` with `program` loaded, at power-on; the table sockets are empty.
    pub fn new(
        config: MachineConfig,
        program: Program,
        options: Options,
    ) -> Result<Machine, ConfigError> {
        let (width, variant) = check_config(&config)?;
        let mask = width.mask();
        let ops: Box<[Op]> = (0..MICROSTORE_WORDS)
            .map(|a| match program.word(a as u16) {
                Some(d) => Op::compile(d, mask, config.vector, config.counts_per_turn),
                None => Op::unprogrammed(),
            })
            .collect();
        // Exactly MICROSTORE_WORDS entries: the conversion cannot fail.
        let ops: Box<[Op; MICROSTORE_WORDS]> = ops.try_into().unwrap_or_else(|_| unreachable!());
        let latency = config.table_latency;
        let jit = crate::jit::Slot::new(
            options.jit && crate::jit::supported(mask, latency),
            config.counts_per_turn,
            options.jit_threshold,
            options.jit_share,
        );
        let mut m = Machine {
            angles: AngleUnit::new(config.counts_per_turn),
            table: TableUnit::new(config.table_latency),
            mailbox: Mailbox::new(config.mailbox_depth),
            config,
            options,
            width,
            mask,
            variant,
            program,
            ops,
            breakpoints: Vec::new(),
            alu: FastAlu::new(width),
            status: StatusRegister::default(),
            seq: Sequencer::new(variant),
            pc: 0,
            cycle: 0,
            table_busy: 0,
            timer: Timer::default(),
            steps: StepFormer::default(),
            scratch: Scratchpad::default(),
            fault_register: 0,
            out_port: 0,
            stop_request: false,
            halted: false,
            fault: None,
            events: EventCounts::default(),
            live: LiveConditions::default(),
            live_bits: 0,
            live_dirty: true,
            pipe: crate::pipe::Pipe::new(latency),
            block_of: vec![NO_BLOCK; MICROSTORE_WORDS].into_boxed_slice(),
            block_ops: Vec::new(),
            batched: Vec::new(),
            table_clean_from: 0,
            marks: crate::mark::MarkState::default(),
            jit,
        };
        m.reset();
        Ok(m)
    }

    /// Power-on reset: every block reset, the mailbox emptied, the table contents kept (they
    /// are PROMs), breakpoints kept.
    pub fn reset(&mut self) {
        let tables = core::mem::take(&mut self.table.tables);
        self.alu = FastAlu::new(self.width);
        self.status = StatusRegister::default();
        self.seq = Sequencer::new(self.variant).with_upc(1);
        self.pc = 0;
        self.cycle = 0;
        self.angles = AngleUnit::new(self.config.counts_per_turn);
        self.table = TableUnit::new(self.config.table_latency);
        self.table.tables = tables;
        self.table_busy = 0;
        self.pipe = crate::pipe::Pipe::new(self.config.table_latency);
        self.timer = Timer::default();
        self.mailbox = Mailbox::new(self.config.mailbox_depth);
        self.steps = StepFormer::default();
        self.scratch = Scratchpad::default();
        self.fault_register = 0;
        self.out_port = 0;
        self.stop_request = false;
        self.halted = false;
        self.fault = None;
        self.events = EventCounts::default();
        self.live_dirty = true;
        self.table_clean_from = 0;
        self.marks.inside = crate::mark::OUTSIDE;
        self.marks.events.clear();
    }

    /// Forgets the compiled blocks (the words, breakpoints or table sockets changed).
    pub(crate) fn blocks_changed(&mut self) {
        self.block_ops.clear();
        self.block_of.fill(NO_BLOCK);
        self.jit.clear();
    }

    /// What the block compiler has done so far (zero when it is off).
    pub fn jit_stats(&self) -> JitStats {
        self.jit.stats()
    }

    /// Plugs a table PROM into socket `slot` (1..=15); it must hold exactly counts-per-turn
    /// words.
    pub fn set_table(&mut self, slot: usize, words: Vec<i32>) -> Result<(), ConfigError> {
        if !(1..=TABLE_SLOTS).contains(&slot) {
            return Err(ConfigError::TableSlot(slot));
        }
        let expected = self.config.counts_per_turn as usize;
        if words.len() != expected {
            return Err(ConfigError::TableLength {
                slot,
                len: words.len(),
                expected,
            });
        }
        self.table.tables[slot - 1] = words;
        self.blocks_changed();
        // Lookups in flight read the new contents at their edges.
        self.pipe.reread(&self.table.tables);
        // A settled pipeline may point at this socket: its next clock reads the new contents.
        self.table_busy = self.config.table_latency;
        Ok(())
    }

    /// Sets breakpoints: a run stops when the pipeline holds a word at one of these addresses
    /// (before it executes; not at the first cycle of a run, so a run can leave a breakpoint).
    pub fn set_breakpoints(&mut self, addresses: &[u16]) {
        for &a in &self.breakpoints {
            if let Some(op) = self.ops.get_mut(usize::from(a)) {
                op.touches &= !touch::BREAK;
            }
        }
        self.breakpoints = addresses
            .iter()
            .copied()
            .filter(|&a| usize::from(a) < MICROSTORE_WORDS)
            .collect();
        for &a in &self.breakpoints {
            self.ops[usize::from(a)].touches |= touch::BREAK;
        }
        self.blocks_changed();
    }

    /// Marks `addresses` for [`crate::MarkEvent`]s (the observer's [`crate::Observer::marks`]);
    /// the first cycle after this counts as entered when its word is marked.
    pub(crate) fn set_marks(&mut self, addresses: &[u16]) {
        for &a in &self.marks.addresses {
            if let Some(op) = self.ops.get_mut(usize::from(a)) {
                op.touches &= !touch::MARK;
            }
        }
        self.marks.addresses = addresses.to_vec();
        for &a in addresses {
            if let Some(op) = self.ops.get_mut(usize::from(a)) {
                op.touches |= touch::MARK;
            }
        }
        self.marks.inside = crate::mark::OUTSIDE;
        self.marks.events.clear();
        self.blocks_changed();
    }

    /// The configuration.
    pub fn config(&self) -> &MachineConfig {
        &self.config
    }

    /// The emulator options.
    pub fn options(&self) -> Options {
        self.options
    }

    /// The program.
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// The datapath width.
    pub fn width(&self) -> Width {
        self.width
    }

    /// Cycles executed since power-on.
    #[inline]
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    /// The address of the word in the pipeline register (the next to execute).
    #[inline]
    pub fn address(&self) -> u16 {
        self.pc
    }

    /// Elapsed machine time at the configured clock, in seconds.
    pub fn seconds(&self) -> f64 {
        self.cycle as f64 / self.config.clock_hz as f64
    }

    /// Am2901 register `r` (0..=15).
    pub fn register(&self, r: u8) -> u32 {
        self.alu.ram(r)
    }

    /// All sixteen Am2901 registers.
    pub fn registers(&self) -> [u32; REGISTERS] {
        *self.alu.registers()
    }

    /// The Am2901 Q register.
    pub fn q(&self) -> u32 {
        self.alu.q()
    }

    /// Sets an Am2901 register (for tests and debuggers).
    pub fn set_register(&mut self, r: u8, value: u32) {
        self.alu.set_ram(r, value);
    }

    /// The status register.
    pub fn status(&self) -> StatusRegister {
        self.status
    }

    /// The Am2910.
    pub fn sequencer(&self) -> &Sequencer {
        &self.seq
    }

    /// The angle unit (counters, constant registers, limits).
    pub fn angle_unit(&self) -> &AngleUnit {
        &self.angles
    }

    /// The six joint angle counters.
    pub fn angles(&self) -> [u32; JOINTS] {
        self.angles.counters
    }

    /// The constant angle registers.
    pub fn k_registers(&self) -> [u32; KREGS] {
        self.angles.k
    }

    /// The table unit.
    pub fn table_unit(&self) -> &TableUnit {
        &self.table
    }

    /// The iteration timer.
    pub fn timer(&self) -> &Timer {
        &self.timer
    }

    /// The step former (error and lever latches, step latch).
    pub fn step_former(&self) -> &StepFormer {
        &self.steps
    }

    /// The scratchpad RAM.
    pub fn scratchpad(&self) -> &Scratchpad {
        &self.scratch
    }

    /// The host mailbox FIFO.
    pub fn mailbox(&self) -> &Mailbox {
        &self.mailbox
    }

    /// Host side: writes a mailbox word; false when the FIFO is full.
    pub fn push_mailbox(&mut self, word: u32) -> bool {
        self.live_dirty = true;
        self.mailbox.push(word)
    }

    /// Free mailbox space, in words.
    pub fn mailbox_space(&self) -> usize {
        self.mailbox.space()
    }

    /// Host side: sets or clears the stop request (the `STOP` condition).
    pub fn set_stop_request(&mut self, stop: bool) {
        self.live_dirty = true;
        self.stop_request = stop;
    }

    /// The host's stop request.
    pub fn stop_request(&self) -> bool {
        self.stop_request
    }

    /// The fault register (non-zero holds motion).
    pub fn fault_register(&self) -> u32 {
        self.fault_register
    }

    /// The last value written to the host output port.
    pub fn out_port(&self) -> u32 {
        self.out_port
    }

    /// Whether a `HALT` word has executed.
    pub fn is_halted(&self) -> bool {
        self.halted
    }

    /// The machine fault that stopped the machine, if any.
    pub fn fault(&self) -> Option<Stop> {
        self.fault
    }

    /// Counts of the Am2910 and mailbox events counted in the default mode.
    pub fn events(&self) -> EventCounts {
        self.events
    }

    /// The live condition inputs now: the angle unit's comparators, the timer tick, the
    /// mailbox's ready and the host's stop request.
    pub fn live_conditions(&self) -> LiveConditions {
        let (t1xy, s1neg, c1neg, limit) = self.angles.conditions();
        LiveConditions {
            tick: self.timer.tick,
            mbox: self.mailbox.ready(),
            limit,
            t1xy,
            s1neg,
            c1neg,
            stop: self.stop_request,
        }
    }

    /// The whole architectural state, for comparing two models cycle by cycle.
    pub fn arch_state(&self) -> ArchState {
        ArchState {
            cycle: self.cycle,
            address: self.pc,
            ram: *self.alu.registers(),
            q: self.alu.q(),
            status: self.status,
            sequencer: SequencerState::of(&self.seq),
            angles: self.angles.clone(),
            table: self.table.clone(),
            timer: self.timer,
            mailbox: self.mailbox.clone(),
            steps: self.steps,
            scratch: self.scratch.clone(),
            fault_register: self.fault_register,
            out_port: self.out_port,
            halted: self.halted,
            events: self.events,
        }
    }
}

/// Every piece of architectural state, comparable between the fast machine and the reference.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ArchState {
    /// Cycles executed.
    pub cycle: u64,
    /// The address of the word in the pipeline.
    pub address: u16,
    /// Am2901 RAM.
    pub ram: [u32; REGISTERS],
    /// Am2901 Q.
    pub q: u32,
    /// Status register.
    pub status: StatusRegister,
    /// Am2910.
    pub sequencer: SequencerState,
    /// Angle unit.
    pub angles: AngleUnit,
    /// Table unit.
    pub table: TableUnit,
    /// Timer.
    pub timer: Timer,
    /// Mailbox.
    pub mailbox: Mailbox,
    /// Step former.
    pub steps: StepFormer,
    /// Scratchpad RAM.
    pub scratch: Scratchpad,
    /// Fault register.
    pub fault_register: u32,
    /// Output port.
    pub out_port: u32,
    /// Halted.
    pub halted: bool,
    /// Event counts.
    pub events: EventCounts,
}

/// The Am2910's observable state: uPC, register/counter and the words on the stack (words above
/// the stack pointer are not observable: a push writes before any read).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SequencerState {
    /// uPC.
    pub upc: u16,
    /// Register/counter.
    pub register: u16,
    /// The stack, bottom first.
    pub stack: Vec<u16>,
}

impl SequencerState {
    /// The observable state of a sequencer.
    pub fn of(seq: &Sequencer) -> SequencerState {
        SequencerState {
            upc: seq.upc(),
            register: seq.register(),
            stack: seq.stack().to_vec(),
        }
    }
}
