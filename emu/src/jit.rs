//! Native code for hot blocks: the block compiler of the fast loop, on Cranelift.
//!
//! A block ([`crate::block`]) that the fast loop has entered whole [`Options::jit_threshold`]
//! times is translated into one native function together with every block the run has used
//! (the *warm* blocks: entered at least a 256th as often, `WARM`), at most `REGION_WORDS`
//! words. The function is a graph, not a tree: each block is in it once, and its guards, its
//! end and the Am2910's next addresses jump between them (static addresses, four-case
//! choices, the register's values the program loads, and a return's address through one jump
//! table over the program's return points). So one function holds a whole tracking iteration
//! and runs on from iteration to iteration:
//!
//! - the timer's tick edges are clocked at the blocks that read `TICK` or acknowledge it (all
//!   that passed since the last such block; such a block must end by the next edge, else the
//!   fast loop runs it) and at the exit, where they go back to the loop;
//! - an idle word that has looped on itself `LATENCY + 1` times moves the cycle count to the
//!   next tick edge, as the fast loop does;
//! - the mark events of the words it runs are appended to a buffer the fast loop hands over;
//! - a strobe clocks through a callback (`State::strobe`: the counters, the angle sums and
//!   conditions, the event kept for the host) when the host takes its steps in batches
//!   (`Host::steps_in_batches`); for other hosts the function returns at each strobe.
//!
//! It returns to the loop at the end of the budget, when a buffer is full, at a word of the
//! full step, before any Am2910 edge that would raise a data-sheet event, and at a block no
//! function of the machine holds. A function can be entered at any of its blocks
//! (`State::entry`), and where it leaves for a block another function of the machine holds, it
//! goes on in that one with a tail call: the functions a run compiles later (for the paths it
//! takes later: the other half of a circle, a switch's rarer region) hold only the blocks the
//! earlier ones do not.
//!
//! The function works on a [`State`] the loop fills for the call: copies of the Am2901's RAM
//! and Q (`FastAlu::words_mut_32`, copied back after the call), the angle sums (the strobe
//! callback keeps them), the K registers and the table sockets' pointers, all at fixed offsets
//! from the state's address (the one pointer the code holds); pointers to the angle counters,
//! the scratchpad, the step former's latches, the Am2910's stack and the machine's functions,
//! loaded where a word uses them; and by value the status register, the table data register,
//! the single pipeline stage, `table_busy`, the live bits, the Am2910's register and stack
//! pointer, the next tick edge (the code keeps the data register, the stage and its cycle count
//! in variables; the status and `table_busy` within a block, `PipeKnown`; the others in
//! `State`). It executes the words one by one as `Core::datapath` does, its guards as
//! the loop does (the case from the status before the guard's edge and the register, the
//! register action after the datapath). Faults, host calls other than the strobes, and traces
//! stay in Rust.
//!
//! Everything about the words is a constant of the code: the Am2901 control (the function's
//! formulas are `FastAlu::evaluate_in`'s, with its selection masks folded, and only F where no
//! one reads the word's flags), D, the shift linkage, the condition's truth table, the lookup's
//! index adder (`fast::table_index`, its reduction modulo the turn included), the step
//! former's tables, the guard's four cases. The table pipeline is followed at compile time
//! after a block's first lookup (which stage holds a lookup, how many clocks keep it busy), so
//! a table word costs a load and a few moves.
//!
//! Cranelift's optimizer (the egraph pass) runs on a program's first function only, its main
//! loop; the later ones compile without it (`opt_level = none`): on the suite, compiling is
//! most of what a job's first run of a path costs.
//!
//! Only the 32-bit board with the single-stage pipeline (table latency 2) is compiled; other
//! configurations keep the interpreter. Machines of the same program (the same decoded words,
//! sockets and turn: `program_key`) share one module ([`Shared`]), which is freed when the last
//! machine holding it and the cache of recent programs let it go; forgetting the blocks
//! (`Machine::blocks_changed`) lets a machine's hold go. At most one function per block entry
//! and program: memory stays bounded. The module is the only unsafe code of the crate.
//!
//! [`Options::jit_threshold`]: crate::Options::jit_threshold

use crate::block::{Exit, FOLLOW, extra};
use crate::exec::{
    COND_ALWAYS, COND_STATUS, Op, ST_CLEAR, ST_POP, ST_PUSH, STEP_KEEP, Y_D, Y_F, Y_PC, Y_R, touch,
};
use crate::pipe::Stage;
use cranelift_codegen::ir::condcodes::IntCC;
use cranelift_codegen::ir::{
    AbiParam, BlockArg, InstBuilder, MemFlagsData, UserFuncName, Value, types,
};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext, Variable};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{Module, default_libcall_names};
use isa::am2901::{Destination, Load, function_row};
use isa::am2910::ADDRESS_MASK;
use isa::machine::ShiftSource;
use isa::microword::{DSource, Linkage, MICROSTORE_WORDS, YDest};
use std::mem::offset_of;
use std::sync::{Arc, Mutex, PoisonError};

/// What a compiled block reads and writes, filled by the fast loop for one call.
#[repr(C)]
pub(crate) struct State {
    /// In and out: the Am2901's sixteen RAM words (first: a word is at the state's address
    /// plus four times its number).
    pub ram: [u32; 16],
    /// In and out: its Q register.
    pub q: u32,
    /// `Core::sums`, by `AngleSel` code; the strobe callback keeps them up to date.
    pub sums: [u32; 16],
    /// The K registers.
    pub k: [u32; isa::machine::KREGS],
    /// The table sockets' words by table number (null for an empty socket).
    pub sockets: [*const i32; 16],
    /// The angle counters (`JOINTS` words), for `dsrc=ANG`.
    pub counters: *const u32,
    /// The scratchpad's words (`SCRATCH_WORDS`).
    pub scratch: *mut u32,
    /// The step former's error latches (`JOINTS`).
    pub err: *mut i8,
    /// Its lever latches (`JOINTS` bools).
    pub lever: *mut bool,
    /// The single stage of the table pipeline (`pipe::Stage::bits`).
    pub sole: u64,
    /// The step latch as `StepFormer::latch_word` gives it (`dsrc=STEPS`).
    pub latch_word: u32,
    /// The status register, packed as in `exec`.
    pub sr: u32,
    /// The table unit's data register.
    pub data: u32,
    /// `Machine::table_busy`.
    pub busy: u32,
    /// The live condition bits.
    pub live: u32,
    /// The Am2910's register.
    pub reg: u32,
    /// The Am2910's stack pointer (words on the stack).
    pub sp: u32,
    /// Its depth (5 or 9).
    pub depth: u32,
    /// The compiled code's own: the times an idle word has looped on itself (0 at each tick
    /// edge; the code sets it at its entry).
    pub idle: u32,
    /// Its stack (`MAX_STACK_DEPTH` words; the first `sp` hold values).
    pub stack: *mut u16,
    /// Cycles the call may run (to the end of the fast loop's stretch); it enters a block only
    /// when the budget holds all of it.
    pub budget: u64,
    /// Out: the cycles the call ran.
    pub done: u64,
    /// In and out: the cycle, counted from the call's first, at whose edge the timer ticks next
    /// (`i64::MAX` without a period); the code sets the `TICK` input at each tick edge it passes
    /// and moves this on by the period.
    pub tick: u64,
    /// The timer's period in cycles (0: none).
    pub period: u64,
    /// In and out: the marked address whose word executed last (`mark::OUTSIDE` if none): the
    /// code records the mark events of the words it runs through [`State::mark`].
    pub inside: u32,
    /// The host takes its step events in batches (`Host::steps_in_batches`): the code clocks
    /// each strobe through [`State::strobe`] and goes on; else it returns at a strobe.
    pub batch: u32,
    /// The address of the block the call starts at: one of the function's blocks
    /// ([`Compiled::sites`]), whose budget and mark events the fast loop has seen to.
    pub entry: u32,
    /// The machine's functions by block address, as code pointers (0: none,
    /// `Jit::entries`): where the code leaves for a block another function holds, it goes on
    /// there with a tail call.
    pub functions: *const usize,
    /// The call's [`Callbacks`] (set by [`Compiled::call`]).
    pub hooks: *mut core::ffi::c_void,
    /// `strobe_hook` (set by [`Compiled::call`]).
    pub strobe: usize,
    /// The mark events' buffer (set by [`Compiled::call`]): the code appends the events of the
    /// words it runs at `marks_len`, below `marks_cap`.
    pub marks: *mut crate::mark::MarkEvent,
    /// In and out: the events in `marks`.
    pub marks_len: u64,
    /// The room in `marks`.
    pub marks_cap: u64,
    /// The cycle of the call's first word (the mark events' cycles count from power-on).
    pub start: u64,
}

/// What compiled code calls back into the fast loop for, during a call.
pub(crate) trait Callbacks {
    /// Clocks the strobe of the word executing in cycle `cycle` (from the call's first), after
    /// `marks` mark events of the call: the step latch loads (its word into `latch_word`), the
    /// counters count, the angle sums follow (into `sums`), the event is kept for the host.
    /// Returns the angle unit's live bits, with bit [`FULL_SHIFT`] set when the call should
    /// return (its buffer is full).
    fn strobe(
        &mut self,
        cycle: u64,
        latch_word: &mut u32,
        sums: &mut [u32; 16],
        marks: usize,
    ) -> u32;
}

/// The bit of a callback's answer that asks the code to return to the fast loop.
pub(crate) const FULL_SHIFT: u32 = 31;

/// `State::strobe`: the call's [`Callbacks::strobe`], made for its type (no dynamic call).
///
/// # Safety
/// `state` is the state of a running [`Compiled::call`], whose `hooks` points at that call's
/// callbacks, a `C`.
unsafe extern "C" fn strobe_hook<C: Callbacks>(state: *mut State, cycle: u64) -> u32 {
    // SAFETY: the compiled code passes the state of its call (the caller's contract), alive
    // and not otherwise used while the code waits for this; `hooks` is the call's callbacks,
    // borrowed by `Compiled::call` for the call.
    unsafe {
        let state = &mut *state;
        let hooks = &mut *state.hooks.cast::<C>();
        hooks.strobe(
            cycle,
            &mut state.latch_word,
            &mut state.sums,
            state.marks_len as usize,
        )
    }
}

/// The address of [`strobe_hook`] for the type of `hooks`.
fn strobe_hook_of<C: Callbacks>(_hooks: &C) -> usize {
    strobe_hook::<C> as *const () as usize
}

/// The room for mark events a call gets: the code returns when it has less than two left (the
/// most one word records).
const MARK_ROOM: usize = 512;

/// A compiled block: `State` in, the outcome packed ([`left`], [`strobed`], [`address`],
/// [`pass`]), the cycles executed in `State::done`.
/// The module's way in from Rust: calls the function at its second argument (in Cranelift's
/// tail calling convention, so that functions go on in each other with tail calls) on the
/// state.
type EnterFn = unsafe extern "C" fn(*mut State, *const u8) -> u64;

/// The code left the block (or the blocks compiled after it) at a word whose next address is
/// [`address`]; the Am2910 has run, the fast loop goes on there.
pub(crate) fn left(outcome: u64) -> bool {
    outcome & LEFT != 0
}
/// With [`left`]: the word before the next address strobed (the fast loop clocks the strobe and
/// hands its event to the host).
pub(crate) fn strobed(outcome: u64) -> bool {
    outcome & STROBE != 0
}
/// The next address ([`left`]), or the address of the last word executed, whose Am2910 action
/// the fast loop runs (a stack action or a next address from the stack or the register).
pub(crate) fn address(outcome: u64) -> u16 {
    (outcome >> 16) as u16
}
/// The last word's condition (before its edge) when not [`left`].
pub(crate) fn pass(outcome: u64) -> bool {
    outcome & PASS != 0
}
const PASS: u64 = 1 << 8;
const LEFT: u64 = 1 << 9;
const STROBE: u64 = 1 << 10;
const END: u64 = 1 << 11;
const NOT_ENTERED: u64 = 1 << 12;
/// With [`LEFT`]: the code left for a block no function of the machine holds (the fast loop
/// runs it; the bit tells a reader of the outcome why).
const CHAIN: u64 = 1 << 13;

/// With [`left`]: the call's entry is not a block of the function; nothing ran.
pub(crate) fn not_entered(outcome: u64) -> bool {
    outcome & NOT_ENTERED != 0
}

/// A compiled block ready to call.
#[derive(Clone, Copy)]
pub(crate) struct Compiled {
    /// The function (tail calling convention: [`EnterFn`] calls it).
    code: *const u8,
    /// The module's trampoline.
    enter: EnterFn,
    /// The block reads the step latch (`State::latch_word` must be filled).
    pub reads_steps: bool,
}

// SAFETY: `code` points into a module that `Shared` owns and frees only when no machine holds
// it (see `Code`'s drop); the pointer is only called, by the machine that holds it.
unsafe impl Send for Compiled {}

impl Compiled {
    /// Runs the function on `state`, from the block at `State::entry`.
    ///
    /// The caller fills `state` from the machine for the stretch (every pointer to live storage
    /// of the sizes [`State`] documents, the sockets of the tables this block was compiled with)
    /// and takes the scalars back afterwards. The strobes go through `hooks`, and the mark
    /// events of the words the code runs are appended to `events`.
    #[inline]
    pub(crate) fn call(
        &self,
        state: &mut State,
        hooks: &mut impl Callbacks,
        events: &mut Vec<crate::mark::MarkEvent>,
    ) -> u64 {
        state.hooks = (&raw mut *hooks).cast();
        state.strobe = strobe_hook_of(&*hooks);
        events.reserve(MARK_ROOM);
        state.marks = events.as_mut_ptr();
        state.marks_len = events.len() as u64;
        state.marks_cap = events.capacity() as u64;
        // SAFETY: as below, for the function and those it goes on in (the machine's, through
        // `State::functions`).
        let outcome = unsafe { Self::run(self.enter, self.code, state) };
        debug_assert!(state.marks_len <= state.marks_cap, "the mark events' room");
        // SAFETY: the code wrote whole events (each field of a `MarkEvent`, a valid `MarkKind`)
        // into the slots from the old length up to `marks_len`, within the capacity `events`
        // has (`marks_cap`), and nothing else touched `events` meanwhile.
        unsafe { events.set_len(state.marks_len as usize) };
        outcome
    }

    /// One function's run on `state`.
    ///
    /// # Safety
    /// `code` is a function of the machine's [`Jit`], and `state` is filled as [`Self::call`]
    /// requires.
    unsafe fn run(enter: EnterFn, code: *const u8, state: &mut State) -> u64 {
        // SAFETY: `code` was compiled by `Code::compile` for this machine's words (the key of
        // its `Shared` is all of them) and stays alive while the machine's `Jit` holds that
        // `Shared` (`Jit::clear` drops the local copies with it, and the caller got this copy
        // from the `Jit` it holds for the call). The code reads and writes only through the
        // pointers of `state`, within the sizes `State` documents, which the caller
        // (`Core::run_compiled`) derives from live `&mut`/`&` borrows it holds for the call, and
        // only at indexes the code masks or proves in range (registers and joints are constants
        // below 16 and 6, the scratchpad index is `imm & 0xFF`, a lookup index is reduced
        // modulo the turn, which is every loaded table's length, `Machine::set_table`; a
        // socket's pointer is read only for a table the key says is loaded; the functions it
        // goes on in are the machine's, from the same module).
        unsafe { enter(state, code) }
    }
}

/// Compiled code for one program: machines that run the same words on the same board share it
/// (the suite makes a machine per job; without this each would compile the same blocks again).
///
/// The key is everything the compiled code depends on: every word as the fast loop decoded it
/// (with its breakpoint and mark flags), the counts per turn and which sockets hold tables.
/// Machines hold it through an `Arc`, and [`RECENT`] keeps the last few alive between
/// machines; the module's memory is freed when the last holder drops it.
struct Shared {
    key: Vec<u8>,
    inner: Mutex<Code>,
}

/// A module and the functions in it.
struct Code {
    module: Option<JITModule>,
    ctx: cranelift_codegen::Context,
    fctx: FunctionBuilderContext,
    /// Per address: the compiled block there, or `Err` when it cannot be compiled.
    compiled: Box<[Option<Result<Compiled, ()>>]>,
    /// The module's [`EnterFn`], made with its first function.
    enter: Option<EnterFn>,
}

impl Drop for Code {
    fn drop(&mut self) {
        self.compiled.fill(None);
        if let Some(module) = self.module.take() {
            // SAFETY: the pointers into this module's code live in `compiled`, just cleared,
            // and in the `Jit::local` tables of machines, each of which holds an `Arc` of the
            // `Shared` that owns this `Code`: the last one is gone when this runs, so no
            // pointer into the module is left and nothing runs its code.
            unsafe { module.free_memory() };
        }
    }
}

/// How many programs' code stays alive when no machine holds it.
const RECENT_PROGRAMS: usize = 4;

/// The programs compiled most recently (the last is the newest).
static RECENT: Mutex<Vec<Arc<Shared>>> = Mutex::new(Vec::new());

/// The shared code for `key`: a recent one with the same key, else a new one; with `share`
/// off, a new one of the machine's own that no other machine finds.
fn shared_for(key: Vec<u8>, share: bool) -> Option<Arc<Shared>> {
    if !share {
        return new_shared(key);
    }
    let mut recent = RECENT.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(i) = recent.iter().position(|s| s.key == key) {
        let s = recent.remove(i);
        recent.push(Arc::clone(&s));
        return Some(s);
    }
    let s = new_shared(key)?;
    if recent.len() >= RECENT_PROGRAMS {
        recent.remove(0);
    }
    recent.push(Arc::clone(&s));
    Some(s)
}

/// Empty code for `key`, in a module of its own.
fn new_shared(key: Vec<u8>) -> Option<Arc<Shared>> {
    Some(Arc::new(Shared {
        key,
        inner: Mutex::new(Code {
            module: Some(new_module()?),
            ctx: cranelift_codegen::Context::new(),
            fctx: FunctionBuilderContext::new(),
            compiled: vec![None; MICROSTORE_WORDS].into_boxed_slice(),
            enter: None,
        }),
    }))
}

/// The key of the machine's compiled code (see [`Shared`]): the counts per turn, the loaded
/// sockets and every field of every word but its block-only ones (`address`, `exit`, which a
/// block sets on its copies); its kernels are functions of its control, the same in every
/// machine of the process.
fn program_key(program: &Program<'_>, turn: u32) -> Vec<u8> {
    let mut key = Vec::with_capacity(MICROSTORE_WORDS * 64 + 32);
    key.extend_from_slice(&turn.to_le_bytes());
    key.extend(program.loaded.map(u8::from));
    for op in program.ops.iter() {
        let Op {
            touches,
            kernel,
            kernel_flags,
            wide,
            ctl,
            d_const,
            dsrc,
            imm,
            shift,
            seq,
            cc,
            pol,
            rld_n,
            ba,
            seq_d,
            ydst,
            tab,
            tp,
            tq,
            ts,
            tc,
            tk,
            index_offset,
            index_negate,
            stj,
            stm,
            lev,
            stb,
            step_joint,
            step_err,
            step_lever,
            cond_mode,
            cond_table,
            live_pass,
            cn_table,
            actions,
            address: _,
            exit: _,
        } = *op;
        key.extend_from_slice(&touches.to_le_bytes());
        key.extend_from_slice(&(kernel as usize).to_le_bytes());
        key.extend_from_slice(&(kernel_flags as usize).to_le_bytes());
        key.extend_from_slice(&[
            u8::from(wide),
            ctl.src.code(),
            ctl.func.code(),
            ctl.dst.code(),
            ctl.a,
            ctl.b,
            dsrc as u8,
            shift as u8,
            seq as u8,
            cc as u8,
            pol as u8,
            u8::from(rld_n),
            ydst as u8,
            tab,
            tp as u8,
            tq as u8,
            ts as u8,
            tc as u8,
            tk,
            stj as u8,
            stm as u8,
            lev as u8,
            stb as u8,
            step_joint,
            cond_mode,
            u8::from(live_pass),
            cn_table,
        ]);
        key.extend_from_slice(&d_const.to_le_bytes());
        key.extend_from_slice(&imm.to_le_bytes());
        key.extend_from_slice(&ba.to_le_bytes());
        key.extend_from_slice(&seq_d.to_le_bytes());
        key.extend_from_slice(&index_offset.to_le_bytes());
        key.extend_from_slice(&index_negate.to_le_bytes());
        key.extend_from_slice(&cond_table.to_le_bytes());
        key.extend(step_err.map(|v| v as u8));
        key.extend(step_lever.map(|v| v as u8));
        key.extend_from_slice(&actions);
    }
    key
}

/// A machine's JIT: its own table of the compiled blocks it has met and its hit counts, over the
/// code it shares with the machines of the same program.
pub(crate) struct Jit {
    shared: Option<Arc<Shared>>,
    /// The code is shared with the process's other machines of the same program
    /// ([`crate::Options::jit_share`]).
    share: bool,
    /// Per address: the compiled block there, as far as this machine knows.
    local: Box<[Option<Compiled>]>,
    /// The same as code pointers (0: none), for compiled code that goes on in another function.
    entries: Box<[usize]>,
    /// Per address: whole entries of the block there so far ([`NEVER`] when it cannot be
    /// compiled).
    hits: Box<[u32]>,
    threshold: u32,
    /// Functions this machine runs (compiled here or found).
    functions: u32,
    /// Counts per turn.
    turn: u32,
    /// Blocks this machine compiled itself (not found compiled by another machine).
    pub blocks_compiled: u64,
    /// Calls of compiled blocks.
    pub calls: u64,
    /// Cycles run by compiled code.
    pub cycles: u64,
    /// Host time spent compiling.
    pub compile_time: std::time::Duration,
}

/// `Jit::hits` at which a block looks for code another machine compiled.
const SHARED_PROBE: u32 = 16;

/// `Jit::hits`: never compiled.
const NEVER: u32 = u32::MAX;

/// A function holds the blocks entered at least `1 / WARM` as often as its entry block when it
/// is compiled: the code the run has used; the others stay with the fast loop until one of
/// them becomes hot itself.
const WARM: u64 = 256;

impl core::fmt::Debug for Jit {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Jit")
            .field("threshold", &self.threshold)
            .field("blocks_compiled", &self.blocks_compiled)
            .field("calls", &self.calls)
            .finish_non_exhaustive()
    }
}

/// Whether the JIT can run a machine of this datapath and table latency.
pub(crate) fn supported(mask: u32, latency: u32) -> bool {
    mask == u32::MAX && latency == 2 && cfg!(target_pointer_width = "64")
}

impl Jit {
    /// A JIT for a machine with `turn` counts per turn, compiling blocks after `threshold`
    /// whole entries; `None` where the host has no Cranelift backend.
    pub(crate) fn new(turn: u32, threshold: u32, share: bool) -> Option<Jit> {
        cranelift_native::builder().ok()?;
        Some(Jit {
            shared: None,
            share,
            local: vec![None; MICROSTORE_WORDS].into_boxed_slice(),
            entries: vec![0; MICROSTORE_WORDS].into_boxed_slice(),
            hits: vec![0; MICROSTORE_WORDS].into_boxed_slice(),
            threshold,
            functions: 0,
            turn,
            blocks_compiled: 0,
            calls: 0,
            cycles: 0,
            compile_time: std::time::Duration::ZERO,
        })
    }

    /// Forgets every compiled block (the blocks changed): the next hot block finds the code
    /// for the machine's words as they are now.
    pub(crate) fn clear(&mut self) {
        self.local.fill(None);
        self.entries.fill(0);
        self.hits.fill(0);
        self.functions = 0;
        self.shared = None;
    }

    /// The compiled block at `address`, counting this whole entry of its (interpreted) block
    /// `words` and compiling it (or finding it compiled) when it has become hot.
    #[inline]
    pub(crate) fn lookup(
        &mut self,
        address: usize,
        words: &[Op],
        program: &Program<'_>,
    ) -> Option<Compiled> {
        let a = address & (MICROSTORE_WORDS - 1);
        if let Some(c) = self.local[a] {
            self.calls += 1;
            return Some(c);
        }
        let hits = &mut self.hits[a];
        if *hits == NEVER {
            return None;
        }
        *hits += 1;
        // A block looks for code another machine of the same program compiled from its 16th
        // entry on, at every power of two up to 1024 and every 1024th entry after; it compiles
        // once it is hot.
        let probe = *hits >= SHARED_PROBE && (hits.is_power_of_two() || *hits % 1024 == 0);
        if !probe && *hits < self.hot() {
            return None;
        }
        self.compile_at(a, words, program)
    }

    /// The machine's functions by the address of their blocks, as code pointers (0: none), for
    /// `State::functions`.
    pub(crate) fn entries(&self) -> *const usize {
        self.entries.as_ptr()
    }

    /// Holds `c` for the block at `a`.
    fn hold(&mut self, a: usize, c: Compiled) {
        self.local[a] = Some(c);
        self.entries[a] = c.code as usize;
    }

    /// The block at `address` runs interpreted from now on (its function does not hold it).
    #[cold]
    pub(crate) fn forget(&mut self, address: usize) {
        let a = address & (MICROSTORE_WORDS - 1);
        self.local[a] = None;
        self.entries[a] = 0;
        self.hits[a] = NEVER;
    }

    /// Whole entries that make a block hot: the threshold for the machine's first function;
    /// an eighth of it once the machine runs compiled code, whose functions leave for the blocks
    /// that were cold when they were compiled (a rarer path, the other half of a circle): the
    /// function of such a block holds the code the run has used by then.
    fn hot(&self) -> u32 {
        if self.functions == 0 {
            self.threshold
        } else {
            (self.threshold / 8).max(1)
        }
    }

    #[cold]
    #[inline(never)]
    fn compile_at(&mut self, a: usize, words: &[Op], program: &Program<'_>) -> Option<Compiled> {
        // An idle word stays with the fast loop, which fast-forwards it.
        let idle = words.last().is_some_and(|w| w.touches & extra::IDLE != 0);
        let found = if idle {
            None
        } else {
            if self.shared.is_none() {
                self.shared = shared_for(program_key(program, self.turn), self.share);
            }
            let shared = self.shared.as_ref()?;
            // No machine waits for another's compile: it runs on interpreted and looks again
            // (a probe at its next power of two, a hot block at its next entry).
            let mut code = match shared.inner.try_lock() {
                Ok(code) => code,
                Err(std::sync::TryLockError::Poisoned(p)) => p.into_inner(),
                Err(std::sync::TryLockError::WouldBlock) => return None,
            };
            match code.compiled[a] {
                Some(found) => {
                    // Code another machine compiled: this machine takes every function there
                    // is for its blocks (a function runs from any of them, and goes on in the
                    // others).
                    for (t, c) in code.compiled.iter().enumerate() {
                        if let (None, Some(Ok(c))) = (self.local[t], c) {
                            self.local[t] = Some(*c);
                            self.entries[t] = c.code as usize;
                        }
                    }
                    found.ok()
                }
                None if self.hits[a] < self.hot() => return None,
                None => {
                    let started = std::time::Instant::now();
                    // The blocks this machine has entered at least 1/WARM as often as this
                    // one go into its function (with the idle words, which stay NEVER).
                    let root = u64::from(self.hits[a]);
                    let warm: Vec<bool> = self
                        .hits
                        .iter()
                        .zip(self.local.iter())
                        .enumerate()
                        .map(|(t, (&h, f))| {
                            t == a || (f.is_none() && (h == NEVER || u64::from(h) * WARM >= root))
                        })
                        .collect();
                    let made = code.compile(words, program, &warm, self.turn);
                    self.compile_time += started.elapsed();
                    match made {
                        Some((c, sites)) => {
                            // The function runs from any of its blocks: each address finds the
                            // newest function that holds it.
                            for t in sites {
                                let t = usize::from(t) & (MICROSTORE_WORDS - 1);
                                code.compiled[t] = Some(Ok(c));
                                self.local[t] = Some(c);
                                self.entries[t] = c.code as usize;
                            }
                            self.blocks_compiled += 1;
                            Some(c)
                        }
                        None => {
                            code.compiled[a] = Some(Err(()));
                            None
                        }
                    }
                }
            }
        };
        match found {
            Some(c) => {
                self.hold(a, c);
                self.functions += 1;
                self.calls += 1;
                Some(c)
            }
            None => {
                self.hits[a] = NEVER;
                None
            }
        }
    }
}

impl Code {
    /// Compiles one block (and the blocks it leads to); `None` when Cranelift refuses it (the
    /// block stays interpreted).
    fn compile(
        &mut self,
        words: &[Op],
        program: &Program<'_>,
        warm: &[bool],
        turn: u32,
    ) -> Option<(Compiled, Vec<u16>)> {
        // The program's first function (its main loop, which runs most of the cycles) goes
        // through Cranelift's optimizer; the later ones, for the paths a run takes later, do not.
        let optimize = self.enter.is_none();
        let enter = match self.enter {
            Some(e) => e,
            None => {
                let e = self.trampoline()?;
                self.enter = Some(e);
                e
            }
        };
        let module = self.module.as_mut()?;
        let ptr = module.target_config().pointer_type();
        self.ctx.clear();
        let sig = tail_signature(ptr);
        let id = module
            .declare_anonymous_function(&sig)
            .map_err(|_| ())
            .ok()?;
        self.ctx.func.signature = sig;
        self.ctx.func.name = UserFuncName::user(0, id.as_u32());
        let sites;
        {
            let frontend = module.target_config();
            let b = FunctionBuilder::new(&mut self.ctx.func, &mut self.fctx);
            words.first()?;
            let e = Emitter::new(b, ptr, turn, program, warm, frontend.default_call_conv);
            sites = e.function(words, frontend);
        }
        if optimize {
            // `Context::optimize` at `opt_level = speed`: the egraph pass (the module's ISA
            // compiles without it).
            let isa = module.isa();
            self.ctx.compute_cfg();
            self.ctx.compute_domtree();
            self.ctx.eliminate_unreachable_code(isa).ok()?;
            self.ctx.remove_constant_phis(isa).ok()?;
            self.ctx.func.dfg.resolve_all_aliases();
            self.ctx
                .egraph_pass(
                    isa,
                    &mut cranelift_codegen::control::ControlPlane::default(),
                )
                .ok()?;
        }
        let defined = module.define_function(id, &mut self.ctx);
        module.clear_context(&mut self.ctx);
        defined.ok()?;
        module.finalize_definitions().ok()?;
        let code = module.get_finalized_function(id);
        // The latch word is formed for the call when any word of the program reads it.
        let reads_steps = program.ops.iter().any(|op| op.dsrc == DSource::STEPS);
        Some((
            Compiled {
                code,
                enter,
                reads_steps,
            },
            sites,
        ))
    }

    /// The module's [`EnterFn`]: a function in the host's calling convention that calls its
    /// second argument (a function of [`tail_signature`]) on its first and returns the result.
    fn trampoline(&mut self) -> Option<EnterFn> {
        let module = self.module.as_mut()?;
        let ptr = module.target_config().pointer_type();
        self.ctx.clear();
        let mut sig = module.make_signature();
        sig.params.push(AbiParam::new(ptr));
        sig.params.push(AbiParam::new(ptr));
        sig.returns.push(AbiParam::new(types::I64));
        let id = module.declare_anonymous_function(&sig).ok()?;
        self.ctx.func.signature = sig;
        self.ctx.func.name = UserFuncName::user(0, id.as_u32());
        {
            let frontend = module.target_config();
            let mut b = FunctionBuilder::new(&mut self.ctx.func, &mut self.fctx);
            let block = b.create_block();
            b.append_block_params_for_function_params(block);
            b.switch_to_block(block);
            b.seal_block(block);
            let (state, code) = (b.block_params(block)[0], b.block_params(block)[1]);
            let callee = b.import_signature(tail_signature(ptr));
            let call = b.ins().call_indirect(callee, code, &[state]);
            let outcome = b.inst_results(call)[0];
            b.ins().return_(&[outcome]);
            b.finalize(frontend);
        }
        let defined = module.define_function(id, &mut self.ctx);
        module.clear_context(&mut self.ctx);
        defined.ok()?;
        module.finalize_definitions().ok()?;
        let code = module.get_finalized_function(id);
        // SAFETY: `code` is the entry of the function just defined with signature `sig`: two
        // pointer arguments and an i64 result in the host's default calling convention, which
        // is `extern "C"`'s.
        Some(unsafe { core::mem::transmute::<*const u8, EnterFn>(code) })
    }
}

/// The signature of a compiled function: the state in, the outcome out, in Cranelift's tail
/// calling convention (a function goes on in another with `return_call_indirect`).
fn tail_signature(ptr: types::Type) -> cranelift_codegen::ir::Signature {
    let mut sig = cranelift_codegen::ir::Signature::new(cranelift_codegen::isa::CallConv::Tail);
    sig.params.push(AbiParam::new(ptr));
    sig.returns.push(AbiParam::new(types::I64));
    sig
}

fn new_module() -> Option<JITModule> {
    let mut flags = settings::builder();
    flags.set("opt_level", "none").ok()?;
    // The verifier costs a good part of the compile time: it checks the IR in builds with debug
    // assertions (the tests, which also run the code against the reference), not in release.
    let verify = if cfg!(debug_assertions) {
        "true"
    } else {
        "false"
    };
    flags.set("enable_verifier", verify).ok()?;
    flags.set("use_colocated_libcalls", "false").ok()?;
    flags.set("is_pic", "false").ok()?;
    // Cranelift's tail calls (one function going on in another) need frame pointers.
    flags.set("preserve_frame_pointers", "true").ok()?;
    let isa = cranelift_native::builder()
        .ok()?
        .finish(settings::Flags::new(flags))
        .ok()?;
    Some(JITModule::new(JITBuilder::with_isa(
        isa,
        default_libcall_names(),
    )))
}

/// The table pipeline and the status register as far as the compiler knows them. Both live in
/// `State` (the variables they would be are parameters of every block): the code holds the
/// status within a block, loads it where the block first reads it, and stores the busy clocks
/// and a status it changed where the block ends (`Emitter::flush`).
#[derive(Clone, Copy)]
struct PipeKnown {
    /// `table_busy`, when known.
    busy: Option<u32>,
    /// The stage holds a lookup (its table is not 0).
    lookup: bool,
    /// The packed status register in the block so far.
    sr: Option<Value>,
    /// The block has changed it.
    sr_changed: bool,
}

impl PipeKnown {
    const UNKNOWN: PipeKnown = PipeKnown {
        busy: None,
        lookup: false,
        sr: None,
        sr_changed: false,
    };
}

/// The status register before a word's edge, as the block held it at the word's start: loaded
/// from `State` only where a word reads it ([`Emitter::sr_of`]).
#[derive(Clone, Copy)]
struct SrBefore(Option<Value>);

/// The most distinct words one function holds: every block the entry's leads to, each once,
/// as far as the compiler can follow them (the whole tracking loop of a microprogram, from one
/// timer tick through its strobe and its return to the next).
const REGION_WORDS: usize = 2048;

/// The table latency the compiled code is for (`supported`): an idle word's state is a fixed
/// point after `LATENCY + 1` executions in a row (`block::idles`).
const LATENCY: u32 = 2;

/// What the compiler needs of the machine to compile the blocks that follow a block.
pub(crate) struct Program<'p> {
    /// The machine's words (`Machine::ops`).
    pub ops: &'p [Op; MICROSTORE_WORDS],
    /// Whether table `tab` is plugged in, by number.
    pub loaded: [bool; 16],
    /// What the compiler asks of the words as a whole, found when it first does (the fast
    /// loop makes a `Program` for every stretch, and most stretches compile nothing).
    facts: std::cell::OnceCell<Facts>,
}

/// What the words do as a whole ([`Program::facts`]).
pub(crate) struct Facts {
    /// The values the program loads the Am2910's register with (its words' D where Table I or
    /// `rld` loads it), when there are at most four.
    pub register_loads: Vec<u16>,
    /// The addresses the program's pushes put on the Am2910's stack (the word after each word
    /// that can push), when there are at most 256: where a return can go.
    pub return_points: Vec<u16>,
    /// Some word is marked (the code tracks the marks only then).
    pub marked: bool,
}

impl<'p> Program<'p> {
    /// The program of a machine's words and sockets.
    pub(crate) fn new(ops: &'p [Op; MICROSTORE_WORDS], loaded: [bool; 16]) -> Program<'p> {
        Program {
            ops,
            loaded,
            facts: std::cell::OnceCell::new(),
        }
    }

    /// The words' [`Facts`].
    pub(crate) fn facts(&self) -> &Facts {
        self.facts.get_or_init(|| Facts::of(self.ops))
    }
}

impl Facts {
    fn of(ops: &[Op; MICROSTORE_WORDS]) -> Facts {
        let mut register_loads = Vec::new();
        let mut return_points = Vec::new();
        let mut marked = false;
        for (address, op) in ops.iter().enumerate() {
            if op.touches & touch::UNPROGRAMMED != 0 {
                continue;
            }
            marked |= op.touches & touch::MARK != 0;
            let loads = op.actions.iter().any(|&a| a >> 5 == crate::exec::REG_LOAD);
            if loads && !register_loads.contains(&op.seq_d) {
                register_loads.push(op.seq_d);
            }
            let pushes = op.actions.iter().any(|&a| (a >> 3) & 3 == ST_PUSH);
            let upc = (address as u16 + 1) & ADDRESS_MASK;
            if pushes && !return_points.contains(&upc) {
                return_points.push(upc);
            }
        }
        if register_loads.len() > 4 {
            register_loads.clear();
        }
        if return_points.len() > 256 {
            return_points.clear();
        }
        Facts {
            register_loads,
            return_points,
            marked,
        }
    }
}

/// A block of the function: where an entry into it checks the budget, where the function's
/// other blocks go on into it, and its words.
#[derive(Clone, Copy)]
struct Site {
    /// The entry (from the call's start and from the returns): the budget must hold the
    /// longest path from here to the next check ([`Emitter::checks`]); where a word of the
    /// block reads the `TICK` input or acknowledges it, the tick edges passed first.
    check: cranelift_codegen::ir::Block,
    /// The way in from another block of the function: the check again at a block that closes
    /// a loop (and at one that reads `TICK`), else straight into the words, whose budget the
    /// check before them has seen to.
    land: cranelift_codegen::ir::Block,
    body: cranelift_codegen::ir::Block,
    /// Its words.
    len: u64,
    /// A word of it reads the `TICK` input or acknowledges it.
    reads: bool,
}

/// The IR of one block and the blocks it leads to.
struct Emitter<'f, 'p> {
    b: FunctionBuilder<'f>,
    ptr: types::Type,
    st: Value,
    /// The status the last status-loading word emitted packed, with its flags.
    loaded: Option<Loaded>,
    budget: Value,
    turn: u32,
    data: Variable,
    /// The single stage's low half (`Stage::bits` below `WORD_SHIFT`: its index and table).
    sole: Variable,
    /// Its word (`Stage::bits` from `WORD_SHIFT`).
    sole_word: Variable,
    /// Cycles executed before the current block. (The Am2910's register and stack pointer,
    /// the next tick edge, an idle word's count, the marked word last run and the live
    /// condition bits stay in `State`, loaded and stored where a word uses them: they change a
    /// few times an iteration, and as variables they would be parameters of every block. The
    /// table's busy clocks and the status register stay there too, held within a block:
    /// [`PipeKnown`].)
    base: Variable,
    pipe: PipeKnown,
    exit: cranelift_codegen::ir::Block,
    /// The blocks compiled into the function by entry address, and those still to emit.
    sites: std::collections::HashMap<u16, Site>,
    queue: Vec<(u16, Vec<Op>)>,
    /// The address of the block being emitted when it is an idle word.
    idle_word: Option<u16>,
    /// The block of the returns and its targets ([`Self::returns`]).
    dispatch: Option<(
        cranelift_codegen::ir::Block,
        Vec<(u16, cranelift_codegen::ir::Block)>,
    )>,
    strobe_sig: cranelift_codegen::ir::SigRef,
    program: &'p Program<'p>,
    /// By address: a block there may go into the function (see [`WARM`]).
    warm: &'p [bool],
    /// The addresses of the function's blocks, when it is done.
    addresses: Vec<u16>,
    /// Back to the fast loop before the block at its parameter's address (the budget does not
    /// hold it, or the next tick edge comes before its end).
    out: cranelift_codegen::ir::Block,
    /// The block of [`Self::chain_to`].
    chain: cranelift_codegen::ir::Block,
    /// The signature of the functions ([`tail_signature`]).
    tail_sig: cranelift_codegen::ir::SigRef,
    /// By address: the word there may execute right after a marked word, so that its mark
    /// events depend on where the code came from.
    after_mark: Vec<bool>,
    /// Words emitted so far.
    emitted: usize,
    /// The address of the block being emitted.
    current: u16,
    /// The function's transfers from block to block: (from, to, words of `from` run before).
    edges: Vec<(u16, u16, u64)>,
}

/// Memory the code reads and writes, in regions that never share a byte, so that Cranelift's
/// alias analysis (in the optimized function) keeps a load's value across the stores of the
/// others and drops a store that a later one overwrites: the RAM words written every cycle do
/// not make the code load the angle sums again. Memory of no region (`State`'s scalars) may
/// alias all of them.
#[derive(Clone, Copy)]
enum Region {
    /// The Am2901's RAM and Q in `State`.
    Registers,
    /// The angle sums in `State` and the counters (the strobe callback writes them: a call).
    Angles,
    /// The step former's error and lever latches.
    Latches,
    /// The scratchpad.
    Scratch,
    /// The Am2910's stack.
    Stack,
    /// The mark events' buffer.
    Marks,
}

impl Region {
    const ALL: [Region; 6] = [
        Region::Registers,
        Region::Angles,
        Region::Latches,
        Region::Scratch,
        Region::Stack,
        Region::Marks,
    ];

    /// Its alias region in a function whose regions are `ALL`, inserted in order (`Emitter::new`).
    fn region(self) -> cranelift_codegen::ir::AliasRegion {
        use cranelift_codegen::entity::EntityRef;
        cranelift_codegen::ir::AliasRegion::new(self as usize)
    }

    fn description(self) -> &'static str {
        match self {
            Region::Registers => "RAM and Q",
            Region::Angles => "angle sums and counters",
            Region::Latches => "step latches",
            Region::Scratch => "scratchpad",
            Region::Stack => "Am2910 stack",
            Region::Marks => "mark events",
        }
    }
}

/// Memory that the call does not change: K, the sockets, the tables, the budget. Its loads are
/// pure for Cranelift (`can_move`: every address the code forms is valid on every path, the
/// sockets it reads being loaded by the program's key), so repeated loads of a socket's
/// pointer merge and unused ones go (15% fewer host instructions per cycle on `uemu bench`).
fn fixed() -> MemFlagsData {
    MemFlagsData::trusted().with_readonly().with_can_move()
}

/// Where RAM word `r` is in `State`.
fn ram_offset(r: usize) -> i32 {
    (offset_of!(State, ram) + (r & 15) * 4) as i32
}

fn mem() -> MemFlagsData {
    MemFlagsData::trusted()
}

/// `State`'s fields that hold during a call, loaded where a word uses them (not moved: each
/// stays one load at its use, no value held across the function).
fn held() -> MemFlagsData {
    MemFlagsData::trusted().with_readonly()
}

/// Plain memory in `region` ([`Region`]). The angles' (which the strobe callback changes) are
/// loads that Cranelift may merge between calls (and across the code's stores), not across them.
fn in_region(region: Region) -> MemFlagsData {
    mem().with_alias_region(Some(region.region()))
}

impl<'f, 'p> Emitter<'f, 'p> {
    fn new(
        mut b: FunctionBuilder<'f>,
        ptr: types::Type,
        turn: u32,
        program: &'p Program<'p>,
        warm: &'p [bool],
        call_conv: cranelift_codegen::isa::CallConv,
    ) -> Emitter<'f, 'p> {
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        b.seal_block(entry);
        let st = b.block_params(entry)[0];
        let data = b.declare_var(types::I32);
        let sole = b.declare_var(types::I32);
        let sole_word = b.declare_var(types::I32);
        let base = b.declare_var(types::I64);
        let exit = b.create_block();
        let out = b.create_block();
        b.append_block_param(out, types::I32);
        let chain = b.create_block();
        b.append_block_param(chain, types::I32);
        let tail_sig = b.import_signature(tail_signature(ptr));
        let budget = b
            .ins()
            .load(types::I64, fixed(), st, offset_of!(State, budget) as i32);
        let mut strobe = cranelift_codegen::ir::Signature::new(call_conv);
        strobe.params.push(AbiParam::new(ptr));
        strobe.params.push(AbiParam::new(types::I64));
        strobe.returns.push(AbiParam::new(types::I32));
        let strobe_sig = b.import_signature(strobe);
        // The function's regions, in the order of `Region` (`in_region`).
        for r in Region::ALL {
            let region = b
                .func
                .dfg
                .alias_regions
                .insert(cranelift_codegen::ir::AliasRegionData {
                    user_id: r as u32,
                    description: r.description().into(),
                });
            debug_assert_eq!(region, r.region(), "the alias regions' order");
        }
        Emitter {
            b,
            ptr,
            st,
            loaded: None,
            budget,
            turn,
            data,
            sole,
            sole_word,
            base,
            pipe: PipeKnown::UNKNOWN,
            exit,
            sites: std::collections::HashMap::new(),
            queue: Vec::new(),
            idle_word: None,
            dispatch: None,
            strobe_sig,
            program,
            warm,
            addresses: Vec::new(),
            out,
            chain,
            tail_sig,
            after_mark: after_marks(program),
            emitted: 0,
            current: 0,
            edges: Vec::new(),
        }
    }

    /// Switches to a block whose one predecessor has branched to it: sealed at once, so the
    /// frontend looks variables up without placeholders.
    fn enter(&mut self, block: cranelift_codegen::ir::Block) {
        self.b.switch_to_block(block);
        self.b.seal_block(block);
    }

    fn field(&mut self, ty: types::Type, offset: usize) -> Value {
        self.b.ins().load(ty, mem(), self.st, offset as i32)
    }

    /// A pointer of `State` that holds during the call, at its use.
    fn pointer(&mut self, offset: usize) -> Value {
        self.b.ins().load(self.ptr, held(), self.st, offset as i32)
    }

    fn set_field(&mut self, v: Value, offset: usize) {
        self.b.ins().store(mem(), v, self.st, offset as i32);
    }

    fn c32(&mut self, v: u32) -> Value {
        self.b.ins().iconst(types::I32, i64::from(v as i32))
    }

    /// The 32-bit scalars of `State` held in variables for the call, with their offsets: loaded
    /// at the entry, stored at the exit.
    fn scalars(&self) -> [(Variable, usize); 3] {
        // `State::sole` as its two halves (little-endian: the low one first).
        const _: () = assert!(Stage::WORD_SHIFT == 32 && cfg!(target_endian = "little"));
        [
            (self.sole, offset_of!(State, sole)),
            (self.sole_word, offset_of!(State, sole) + 4),
            (self.data, offset_of!(State, data)),
        ]
    }

    /// The whole function: entry loads, the entry block's words, every block they lead to, the
    /// exit block.
    fn function(
        mut self,
        words: &[Op],
        frontend: cranelift_codegen::isa::TargetFrontendConfig,
    ) -> Vec<u16> {
        for (var, off) in self.scalars() {
            let v = self.field(types::I32, off);
            self.b.def_var(var, v);
        }
        // A function that another one's call goes on in (`Compiled::call`) counts on from it.
        let done = self.field(types::I64, offset_of!(State, done));
        self.b.def_var(self.base, done);
        let zero = self.c32(0);
        self.set_field(zero, offset_of!(State, idle));
        let first = words.first().map_or(0, |w| w.address);
        // The call starts at any of the function's blocks (`State::entry`), whose budget and
        // mark events the fast loop has seen to. Every warm block goes in, whether the entry's
        // leads to it or not: one compile for the code the run has used.
        self.site(first, words.to_vec());
        for t in 0..MICROSTORE_WORDS as u16 {
            if self.warm[usize::from(t)] && !self.sites.contains_key(&t) {
                if let Some(words) = self.compilable(t) {
                    self.site(t, words);
                }
            }
        }
        let start = self.b.create_block();
        let entry = self.field(types::I32, offset_of!(State, entry));
        self.b.ins().jump(start, &[]);
        while let Some((address, words)) = self.queue.pop() {
            self.block(address, &words);
        }
        // Past the blocks: the pipeline and the registers as the code finds them in `State`
        // (`flush`).
        self.pipe = PipeKnown::UNKNOWN;
        self.dispatch();
        self.checks();
        self.enter(start);
        let mut switch = cranelift_frontend::Switch::new();
        let mut sites: Vec<(u16, Site)> = self.sites.iter().map(|(&a, &s)| (a, s)).collect();
        sites.sort_by_key(|&(a, _)| a);
        for &(a, site) in &sites {
            switch.set_entry(u128::from(a), site.check);
        }
        let stranger = self.b.create_block();
        switch.emit(&mut self.b, entry, stranger);
        self.enter(stranger);
        // Not a block of the function: back at once, nothing run.
        let entry64 = self.b.ins().uextend(types::I64, entry);
        let code = self.b.ins().ishl_imm_s(entry64, 16);
        let code = self.b.ins().bor_imm_u(code, (LEFT | NOT_ENTERED) as i64);
        let zero = self.b.ins().iconst(types::I64, 0);
        self.b
            .ins()
            .jump(self.exit, &[BlockArg::Value(code), BlockArg::Value(zero)]);
        self.addresses = sites.iter().map(|&(a, _)| a).collect();

        self.chains();
        self.b.switch_to_block(self.out);
        let address = self.b.block_params(self.out)[0];
        self.leave_to(address, 0, LEFT);

        // The exit: the ticks passed, then the scalars go back.
        let exit = self.exit;
        let outcome = self.b.append_block_param(exit, types::I64);
        let done = self.b.append_block_param(exit, types::I64);
        self.b.switch_to_block(exit);
        self.b.def_var(self.base, done);
        let store = self.b.create_block();
        self.ticks(store);
        self.b.switch_to_block(store);
        self.store_state(done);
        self.b.ins().return_(&[outcome]);
        self.b.seal_all_blocks();
        self.b.finalize(frontend);
        self.addresses
    }

    /// The words of the block at `address` when it goes into this function: it is there
    /// already, or it is warm and fits.
    fn compilable(&self, address: u16) -> Option<Vec<Op>> {
        let there = self.sites.contains_key(&address);
        if !there && !self.warm[usize::from(address) & (MICROSTORE_WORDS - 1)] {
            return None;
        }
        inlinable(self.program, address).filter(|w| there || self.emitted + w.len() <= REGION_WORDS)
    }

    /// The site of the block at `address` (its words `words`), queued for emission when new.
    /// The blocks' checks and landings ([`Site`]), once every block is emitted. A block that
    /// closes a loop of the function's transfers (the target of a back edge of a depth-first
    /// search from every block) checks again on every way in, as does one that reads `TICK`:
    /// every loop passes a check. A check asks the budget for the most cycles from there, through
    /// the blocks entered without a check, up to the next check or the function's end; when it
    /// does not hold them, the fast loop runs the block (the run's last cycles).
    fn checks(&mut self) {
        let reads: std::collections::HashSet<u16> = self
            .sites
            .iter()
            .filter(|(_, site)| site.reads)
            .map(|(&a, _)| a)
            .collect();
        let mut out: std::collections::HashMap<u16, Vec<(u16, u64)>> =
            std::collections::HashMap::new();
        for &(from, to, k) in &self.edges {
            out.entry(from).or_default().push((to, k));
        }
        let mut addresses: Vec<u16> = self.sites.keys().copied().collect();
        addresses.sort_unstable();
        // Back edges: a depth-first search with the blocks on its path marked.
        let mut checked = reads;
        let mut state: std::collections::HashMap<u16, u8> = std::collections::HashMap::new();
        for &root in &addresses {
            if state.contains_key(&root) {
                continue;
            }
            state.insert(root, 1);
            let mut stack = vec![(root, 0usize)];
            while let Some(&mut (a, ref mut i)) = stack.last_mut() {
                let next = out.get(&a).and_then(|e| e.get(*i)).map(|&(t, _)| t);
                *i += 1;
                match next {
                    Some(t) if checked.contains(&t) => {}
                    Some(t) => match state.get(&t) {
                        None => {
                            state.insert(t, 1);
                            stack.push((t, 0));
                        }
                        Some(1) => {
                            checked.insert(t);
                        }
                        Some(_) => {}
                    },
                    None => {
                        state.insert(a, 2);
                        stack.pop();
                    }
                }
            }
        }
        // The cycles each check asks for: the transfers into unchecked blocks make no loop.
        let mut need: std::collections::HashMap<u16, u64> = std::collections::HashMap::new();
        for &root in &addresses {
            let mut stack = vec![(root, false)];
            while let Some((a, expanded)) = stack.pop() {
                if need.contains_key(&a) {
                    continue;
                }
                let edges = out.get(&a).map_or(&[][..], Vec::as_slice);
                let open = |t: &u16| !checked.contains(t);
                if !expanded {
                    stack.push((a, true));
                    for (t, _) in edges.iter().filter(|(t, _)| open(t)) {
                        if !need.contains_key(t) {
                            stack.push((*t, false));
                        }
                    }
                    continue;
                }
                let own = self.sites[&a].len;
                let most = edges.iter().fold(own, |m, &(t, k)| {
                    m.max(k + if open(&t) { need[&t] } else { 0 })
                });
                need.insert(a, most);
            }
        }
        for &a in &addresses {
            let site = self.sites[&a];
            self.b.switch_to_block(site.check);
            let len = site.len as i64;
            if site.reads {
                // The tick edges passed by now. Only the blocks that read the `TICK` input (or
                // acknowledge it) and the exit need them: the others leave them to the next one.
                let on = self.b.create_block();
                self.ticks(on);
                self.b.switch_to_block(on);
            }
            let base = self.b.use_var(self.base);
            let left = self.b.ins().isub(self.budget, base);
            let mut whole =
                self.b
                    .ins()
                    .icmp_imm_u(IntCC::UnsignedGreaterThanOrEqual, left, need[&a] as i64);
            if site.reads {
                // Its last word's edge comes at the tick edge at the latest.
                let tick = self.field(types::I64, offset_of!(State, tick));
                let before = self.b.ins().isub(tick, base);
                let before =
                    self.b
                        .ins()
                        .icmp_imm_s(IntCC::SignedGreaterThanOrEqual, before, len - 1);
                whole = self.b.ins().band(whole, before);
            }
            let code = self.c32(u32::from(a));
            self.b
                .ins()
                .brif(whole, site.body, &[], self.out, &[BlockArg::Value(code)]);
            self.b.switch_to_block(site.land);
            let to = if checked.contains(&a) {
                site.check
            } else {
                site.body
            };
            self.b.ins().jump(to, &[]);
        }
    }

    fn site(&mut self, address: u16, words: Vec<Op>) -> Site {
        if let Some(&site) = self.sites.get(&address) {
            return site;
        }
        let site = Site {
            check: self.b.create_block(),
            land: self.b.create_block(),
            body: self.b.create_block(),
            len: words.len() as u64,
            reads: words.iter().any(reads_tick),
        };
        self.emitted += words.len();
        self.sites.insert(address, site);
        self.queue.push((address, words));
        site
    }

    /// The timer's tick edges up to `base` cycles (the fast loop's segment ends): each sets the
    /// `TICK` input and restarts an idle word's count; then on at `then`.
    fn ticks(&mut self, then: cranelift_codegen::ir::Block) {
        let head = self.b.create_block();
        let edge = self.b.create_block();
        self.b.ins().jump(head, &[]);
        self.b.switch_to_block(head);
        let base = self.b.use_var(self.base);
        let tick = self.field(types::I64, offset_of!(State, tick));
        let passed = self.b.ins().icmp(IntCC::UnsignedGreaterThan, base, tick);
        self.b.ins().brif(passed, edge, &[], then, &[]);
        self.enter(edge);
        self.tick_edge();
        self.b.ins().jump(head, &[]);
    }

    /// A tick edge's effects: the `TICK` input sets, an idle word's count restarts, the next
    /// edge moves on by the period.
    fn tick_edge(&mut self) {
        let live = self.field(types::I32, offset_of!(State, live));
        let live = self
            .b
            .ins()
            .bor_imm_s(live, i64::from(crate::fast::TICK_BIT));
        let tick = self.field(types::I64, offset_of!(State, tick));
        let period = self.b.ins().load(
            types::I64,
            fixed(),
            self.st,
            offset_of!(State, period) as i32,
        );
        let tick = self.b.ins().iadd(tick, period);
        let idle = self.c32(0);
        self.set_field(live, offset_of!(State, live));
        self.set_field(tick, offset_of!(State, tick));
        self.set_field(idle, offset_of!(State, idle));
    }

    /// One block of the function: the mark events of entering it, its words (its check and its
    /// landing come with the others' at the end, [`Self::checks`]).
    fn block(&mut self, address: u16, words: &[Op]) {
        let site = self.sites[&address];
        self.current = address;
        self.b.switch_to_block(site.body);
        self.pipe = PipeKnown::UNKNOWN;
        let marked = words[0].touches & touch::MARK != 0;
        if marked || self.after_mark[usize::from(address) & (MICROSTORE_WORDS - 1)] {
            self.marks(address, marked);
        }
        let idle = words.len() == 1 && words[0].touches & extra::IDLE != 0;
        self.idle_word = idle.then_some(address);
        self.path(words, 0);
    }

    /// The mark events of the word at `address` about to execute (`mark::crosses`, then
    /// `mark::cross` through `State::mark`).
    fn marks(&mut self, address: u16, marked: bool) {
        let inside = self.field(types::I32, offset_of!(State, inside));
        let crosses = if marked {
            self.b
                .ins()
                .icmp_imm_u(IntCC::NotEqual, inside, i64::from(address))
        } else {
            self.b
                .ins()
                .icmp_imm_u(IntCC::NotEqual, inside, i64::from(crate::mark::OUTSIDE))
        };
        let cross = self.b.create_block();
        let on = self.b.create_block();
        self.b.ins().brif(crosses, cross, &[], on, &[]);
        self.enter(cross);
        // Room for two events, else the fast loop records them (it goes on here).
        let len = self.field(types::I64, offset_of!(State, marks_len));
        let cap = self.field(types::I64, offset_of!(State, marks_cap));
        let room = self.b.ins().isub(cap, len);
        let room = self
            .b
            .ins()
            .icmp_imm_u(IntCC::UnsignedGreaterThanOrEqual, room, 2);
        let record = self.b.create_block();
        let out = self.b.create_block();
        self.b.ins().brif(room, record, &[], out, &[]);
        self.enter(out);
        self.leave(LEFT | u64::from(address) << 16, 0);
        self.enter(record);
        let buffer = self.field(self.ptr, offset_of!(State, marks));
        let base = self.b.use_var(self.base);
        // The leave of the marked word before, if any (`mark::cross`).
        let was = self
            .b
            .ins()
            .icmp_imm_u(IntCC::NotEqual, inside, i64::from(crate::mark::OUTSIDE));
        let leave = self.b.create_block();
        let after = self.b.create_block();
        self.b.append_block_param(after, types::I64);
        self.b
            .ins()
            .brif(was, leave, &[], after, &[BlockArg::Value(len)]);
        self.enter(leave);
        self.push_mark(buffer, len, inside, base, crate::mark::MarkKind::Leave);
        let len1 = self.b.ins().iadd_imm_s(len, 1);
        self.b.ins().jump(after, &[BlockArg::Value(len1)]);
        self.b.switch_to_block(after);
        self.b.seal_block(after);
        let len = self.b.block_params(after)[0];
        let len = if marked {
            let here = self.c32(u32::from(address));
            self.push_mark(buffer, len, here, base, crate::mark::MarkKind::Enter);
            self.b.ins().iadd_imm_s(len, 1)
        } else {
            len
        };
        self.set_field(len, offset_of!(State, marks_len));
        let now = self.c32(if marked {
            u32::from(address)
        } else {
            u32::from(crate::mark::OUTSIDE)
        });
        self.set_field(now, offset_of!(State, inside));
        self.b.ins().jump(on, &[]);
        self.enter(on);
    }

    /// Writes a mark event into slot `len` of the buffer at `buffer`: the marked `address`
    /// (an i32), the cycle `base` from the call's first (made absolute by the fast loop's
    /// start, `State::start`), its kind.
    fn push_mark(
        &mut self,
        buffer: Value,
        len: Value,
        address: Value,
        base: Value,
        kind: crate::mark::MarkKind,
    ) {
        use crate::mark::MarkEvent;
        let size = core::mem::size_of::<MarkEvent>() as i64;
        let at = self.b.ins().imul_imm_s(len, size);
        let at = self.b.ins().iadd(buffer, at);
        let address16 = self.b.ins().ireduce(types::I16, address);
        self.b.ins().store(
            in_region(Region::Marks),
            address16,
            at,
            offset_of!(MarkEvent, address) as i32,
        );
        let start = self.field(types::I64, offset_of!(State, start));
        let cycle = self.b.ins().iadd(start, base);
        self.b.ins().store(
            in_region(Region::Marks),
            cycle,
            at,
            offset_of!(MarkEvent, cycle) as i32,
        );
        let kind = self.b.ins().iconst(types::I8, kind as i64);
        self.b.ins().store(
            in_region(Region::Marks),
            kind,
            at,
            offset_of!(MarkEvent, kind) as i32,
        );
    }

    /// `State::busy` as the compiler knows it and the status if the block changed it
    /// ([`PipeKnown`]), where the code leaves a block.
    fn flush(&mut self) {
        if let Some(n) = self.pipe.busy {
            let v = self.c32(n);
            self.set_field(v, offset_of!(State, busy));
        }
        if self.pipe.sr_changed {
            let v = self.pipe.sr.expect("a changed status's value");
            self.set_field(v, offset_of!(State, sr));
        }
    }

    /// The packed status register at this point of the block.
    fn sr(&mut self) -> Value {
        match self.pipe.sr {
            Some(v) => v,
            None => {
                let v = self.field(types::I32, offset_of!(State, sr));
                self.pipe.sr = Some(v);
                v
            }
        }
    }

    /// The status before the current word's edge, to be read where the word reads it.
    fn sr_before(&self) -> SrBefore {
        SrBefore(self.pipe.sr)
    }

    /// The value of `sr`: held, or loaded now. A block stores its status only where it ends, so
    /// `State` still holds the block's first status when the block held none at the word's
    /// start (even after the word's own status load).
    fn sr_of(&mut self, sr: SrBefore) -> Value {
        match sr.0 {
            Some(v) => v,
            None if !self.pipe.sr_changed => self.sr(),
            None => self.field(types::I32, offset_of!(State, sr)),
        }
    }

    /// The status register holds `v` from this point of the block on.
    fn set_sr(&mut self, v: Value) {
        self.pipe.sr = Some(v);
        self.pipe.sr_changed = true;
    }

    /// Leaves the function with `outcome` after `k` more words of the current block.
    fn leave(&mut self, outcome: u64, k: u64) {
        self.flush();
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        let code = self.b.ins().iconst(types::I64, outcome as i64);
        self.b
            .ins()
            .jump(self.exit, &[BlockArg::Value(code), BlockArg::Value(done)]);
    }

    /// Goes on at `next` after `k` words of the current block: into the block at `next`
    /// compiled in this function (when the budget holds it), else back to the fast loop. An
    /// idle word that loops on itself counts, and past its fixed point moves the cycle count
    /// to the next tick edge (or the end of the budget) as the fast loop does.
    fn transfer(&mut self, next: u16, k: u64) {
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        self.b.def_var(self.base, done);
        if let Some(idle) = self.idle_word {
            if next == idle {
                let count = self.field(types::I32, offset_of!(State, idle));
                let count = self.b.ins().iadd_imm_s(count, 1);
                self.set_field(count, offset_of!(State, idle));
                let fixed_point =
                    self.b
                        .ins()
                        .icmp_imm_u(IntCC::UnsignedGreaterThan, count, i64::from(LATENCY));
                let tick = self.field(types::I64, offset_of!(State, tick));
                let last = self.b.ins().iadd_imm_s(self.budget, -1);
                let to = self.b.ins().umin(tick, last);
                let to = self.b.ins().iadd_imm_s(to, 1);
                let done = self.b.ins().select(fixed_point, to, done);
                self.b.def_var(self.base, done);
            } else {
                let zero = self.c32(0);
                self.set_field(zero, offset_of!(State, idle));
            }
        }
        let inner = self.compilable(next);
        match inner {
            Some(words) => {
                let site = self.site(next, words);
                self.edges.push((self.current, next, k));
                self.flush();
                self.b.ins().jump(site.land, &[]);
            }
            None => {
                let next = self.c32(u32::from(next));
                self.chain_to(next, 0);
            }
        }
    }

    /// Goes on at one of the targets of `case` (a value among the constants `targets`).
    fn transfer_cases(&mut self, case: Value, targets: &[u16], k: u64, strobe: bool) {
        let mut distinct: Vec<u16> = Vec::new();
        for &t in targets {
            if !distinct.contains(&t) {
                distinct.push(t);
            }
        }
        let next = self.b.ins().band_imm_s(case, 0xFFFF);
        let saved = self.pipe;
        for (i, &t) in distinct.iter().enumerate() {
            self.pipe = saved;
            if i + 1 == distinct.len() {
                self.go(t, k, strobe);
            } else {
                self.go_when(next, t, k, strobe);
            }
        }
    }

    /// Goes on at `t` ([`go`](Self::go)) when the run-time next address `next` is `t`; the code
    /// after this is the other case's.
    fn go_when(&mut self, next: Value, t: u16, k: u64, strobe: bool) {
        let is = self.b.ins().icmp_imm_u(IntCC::Equal, next, i64::from(t));
        self.when(is, |e| e.go(t, k, strobe));
    }

    /// Where `cond` holds, the code `then` emits (which ends its block); the code after this
    /// is the other case's.
    fn when(&mut self, cond: Value, then: impl FnOnce(&mut Self)) {
        let here = self.b.create_block();
        let other = self.b.create_block();
        self.b.ins().brif(cond, here, &[], other, &[]);
        self.enter(here);
        // What the side path learns of the registers does not hold on the main one.
        let saved = self.pipe;
        then(self);
        self.pipe = saved;
        self.enter(other);
    }

    /// After a word that strobed: for a host that takes its steps in batches the strobe clocks
    /// through `State::strobe` and the code goes on, else the fast loop takes over at `next`
    /// (it clocks the strobe and hands the event to the host). Then
    /// [`transfer`](Self::transfer).
    fn go(&mut self, next: u16, k: u64, strobe: bool) {
        if strobe {
            let full = self.clock_strobe(k, |e| e.leave(LEFT | STROBE | u64::from(next) << 16, k));
            self.when(full, |e| e.leave(LEFT | u64::from(next) << 16, k));
        }
        self.transfer(next, k);
    }

    /// The strobe of the word `k` words into the block, for a host that takes its steps in
    /// batches, through `State::strobe` (the code goes on after it); `back` emits the way back
    /// to the fast loop for the others. Returns the callback's request to return (an i32, 0
    /// or not).
    fn clock_strobe(&mut self, k: u64, back: impl FnOnce(&mut Self)) -> Value {
        let batch = self.b.ins().load(
            types::I32,
            fixed(),
            self.st,
            offset_of!(State, batch) as i32,
        );
        let unbatched = self.b.ins().icmp_imm_u(IntCC::Equal, batch, 0);
        self.when(unbatched, back);
        let base = self.b.use_var(self.base);
        let cycle = self.b.ins().iadd_imm_s(base, k as i64 - 1);
        let f = self.pointer(offset_of!(State, strobe));
        let call = self
            .b
            .ins()
            .call_indirect(self.strobe_sig, f, &[self.st, cycle]);
        let answer = self.b.inst_results(call)[0];
        let angles = self
            .b
            .ins()
            .band_imm_s(answer, i64::from(crate::fast::ANGLE_BITS));
        let live = self.field(types::I32, offset_of!(State, live));
        let live = self
            .b
            .ins()
            .band_imm_s(live, i64::from(!crate::fast::ANGLE_BITS));
        let live = self.b.ins().bor(live, angles);
        self.set_field(live, offset_of!(State, live));
        self.b.ins().ushr_imm_s(answer, i64::from(FULL_SHIFT))
    }

    /// One block's words from the current point, `k0` words into the block.
    fn path(&mut self, words: &[Op], k0: u64) {
        let (last, body) = words.split_last().unwrap_or_else(|| unreachable!());
        for (i, op) in body.iter().enumerate() {
            let sr = self.sr_before();
            if op.touches & extra::GUARD != 0 {
                let Exit::Choice(cases) = op.exit else {
                    unreachable!("a guard has a choice")
                };
                if let Some((fail, passed)) = by_condition(&cases) {
                    // The common guard (`CJP cc=.. ba=..`): one branch on the condition.
                    let pass = self.pass(op, sr);
                    self.datapath(op, sr);
                    let follows = |c: u32| c & FOLLOW != 0;
                    if follows(fail) && follows(passed) {
                        continue;
                    }
                    let stay = self.b.create_block();
                    let off = self.b.create_block();
                    let target = if follows(fail) {
                        self.b.ins().brif(pass, off, &[], stay, &[]);
                        passed
                    } else {
                        self.b.ins().brif(pass, stay, &[], off, &[]);
                        fail
                    };
                    self.enter(off);
                    let saved = self.pipe;
                    self.go(target as u16, k0 + i as u64 + 1, false);
                    self.pipe = saved;
                    self.enter(stay);
                    continue;
                }
                let case = self.case(op, sr);
                self.datapath(op, sr);
                self.case_register(op, case);
                // Leave the path when the case does not follow the block.
                let Exit::Choice(cases) = op.exit else {
                    unreachable!("a guard has a choice")
                };
                let targets: Vec<u16> = cases
                    .iter()
                    .filter(|&&c| c & FOLLOW == 0)
                    .map(|&c| c as u16)
                    .collect();
                if targets.is_empty() {
                    // Every case goes on to the next word.
                    continue;
                }
                let follow = self.b.ins().band_imm_s(case, i64::from(FOLLOW as i32));
                let stay = self.b.create_block();
                let off = self.b.create_block();
                self.b.ins().brif(follow, stay, &[], off, &[]);
                self.enter(off);
                let saved = self.pipe;
                self.transfer_cases(case, &targets, k0 + i as u64 + 1, false);
                self.pipe = saved;
                self.enter(stay);
            } else {
                self.datapath(op, sr);
            }
        }
        let k = k0 + words.len() as u64;
        let sr = self.sr_before();
        let strobe = last.stb == isa::microword::Strobe::STEP;
        match last.exit {
            Exit::Static(next) => {
                self.datapath(last, sr);
                self.go(next, k, strobe);
            }
            Exit::Choice(cases) => {
                if let Some((fail, passed)) = by_condition(&cases) {
                    let pass = self.pass(last, sr);
                    self.datapath(last, sr);
                    let there = self.b.create_block();
                    let other = self.b.create_block();
                    self.b.ins().brif(pass, there, &[], other, &[]);
                    let saved = self.pipe;
                    self.enter(there);
                    self.go(passed as u16, k, strobe);
                    self.pipe = saved;
                    self.enter(other);
                    self.go(fail as u16, k, strobe);
                    return;
                }
                let case = self.case(last, sr);
                self.datapath(last, sr);
                self.case_register(last, case);
                let targets = cases.map(|c| c as u16);
                self.transfer_cases(case, &targets, k, strobe);
            }
            Exit::Sequencer => {
                let pass = self.pass(last, sr);
                self.datapath(last, sr);
                self.sequencer(last, pass, k, strobe);
            }
        }
    }

    /// The Am2910 in full for a block's last word (`Core::sequence`) after its datapath, with
    /// `pass` its condition: Table I's action by case, each case with its action a constant.
    /// A case that would raise one of the data sheet's events (a push on the full stack, a pop
    /// or a read of the empty stack) goes back to the fast loop before the sequencer's edge:
    /// the loop runs it, counting the event.
    fn sequencer(&mut self, last: &Op, pass: Value, k: u64, strobe: bool) {
        // The cases that can happen: a word without a condition passes (cases 2, 3).
        let reachable: &[usize] = if last.cond_mode == COND_ALWAYS {
            &[2, 3]
        } else {
            &[0, 1, 2, 3]
        };
        // The distinct actions, each with the cases that take it.
        let mut actions: Vec<u8> = Vec::new();
        for &case in reachable {
            let a = last.actions[case];
            if !actions.contains(&a) {
                actions.push(a);
            }
        }
        // The register's zero test only where the actions differ by it.
        let by_zero = reachable.iter().any(|&case| {
            last.actions[case] != last.actions[case ^ 1] && reachable.contains(&(case ^ 1))
        });
        let zero = if by_zero {
            let reg = self.field(types::I32, offset_of!(State, reg));
            Some(self.b.ins().icmp_imm_s(IntCC::Equal, reg, 0))
        } else {
            None
        };
        let saved = self.pipe;
        for (n, &action) in actions.iter().enumerate() {
            self.pipe = saved;
            let here = self.b.create_block();
            if n + 1 < actions.len() {
                let other = self.b.create_block();
                // The cases of this action, as a test on the condition and the zero test.
                let mut hit: Option<Value> = None;
                for &case in reachable {
                    if last.actions[case] != action {
                        continue;
                    }
                    let when = |e: &mut Self, bit: Value, set: bool| {
                        if set {
                            bit
                        } else {
                            e.b.ins().bxor_imm_s(bit, 1)
                        }
                    };
                    let on_pass = reachable.len() == 4;
                    let mut is: Option<Value> = None;
                    if on_pass {
                        is = Some(when(self, pass, case >= 2));
                    }
                    if let Some(z) = zero {
                        let t = when(self, z, case & 1 != 0);
                        is = Some(match is {
                            Some(i) => self.b.ins().band(i, t),
                            None => t,
                        });
                    }
                    let is = is.unwrap_or_else(|| unreachable!("two actions differ by a test"));
                    hit = Some(match hit {
                        Some(h) => self.b.ins().bor(h, is),
                        None => is,
                    });
                }
                let hit = hit.unwrap_or_else(|| unreachable!("an action has a case"));
                self.b.ins().brif(hit, here, &[], other, &[]);
                self.enter(here);
                self.action(last, action, pass, k, strobe);
                self.enter(other);
            } else {
                self.b.ins().jump(here, &[]);
                self.enter(here);
                self.action(last, action, pass, k, strobe);
            }
        }
    }

    /// One Table I action (packed as in `exec`) of a block's last word.
    fn action(&mut self, last: &Op, action: u8, pass: Value, k: u64, strobe: bool) {
        let upc = (last.address + 1) & ADDRESS_MASK;
        let sp = self.field(types::I32, offset_of!(State, sp));
        let stack_op = (action >> 3) & 3;
        // The checks for the events: any of them hands the edge to the fast loop.
        let mut fine: Option<Value> = None;
        let mut need = |b: &mut FunctionBuilder<'_>, v: Value| {
            fine = Some(match fine {
                Some(f) => b.ins().band(f, v),
                None => v,
            });
        };
        if action & 7 == Y_F || stack_op == ST_POP {
            let v = self.b.ins().icmp_imm_s(IntCC::NotEqual, sp, 0);
            need(&mut self.b, v);
        }
        if stack_op == ST_PUSH {
            let limit = self.field(types::I32, offset_of!(State, depth));
            let v = self.b.ins().icmp(IntCC::UnsignedLessThan, sp, limit);
            need(&mut self.b, v);
        }
        if let Some(fine) = fine {
            let go = self.b.create_block();
            let back = self.b.create_block();
            self.b.ins().brif(fine, go, &[], back, &[]);
            self.enter(back);
            self.end(last, pass, k);
            self.enter(go);
        }
        let stack = self.pointer(offset_of!(State, stack));
        // Y, from the state before the edge.
        let reg = self.field(types::I32, offset_of!(State, reg));
        let y: Result<u16, Value> = match action & 7 {
            Y_PC => Ok(upc),
            Y_D => Ok(last.seq_d),
            Y_R => Err(reg),
            Y_F => {
                let top = self.b.ins().iadd_imm_s(sp, -1);
                let top = self.b.ins().uextend(self.ptr, top);
                let at = self.b.ins().ishl_imm_s(top, 1);
                let at = self.b.ins().iadd(stack, at);
                let word = self
                    .b
                    .ins()
                    .load(types::I16, in_region(Region::Stack), at, 0);
                Err(self.b.ins().uextend(types::I32, word))
            }
            _ => Ok(0),
        };
        match stack_op {
            ST_PUSH => {
                let new = self.b.ins().iadd_imm_s(sp, 1);
                let at = self.b.ins().uextend(self.ptr, sp);
                let at = self.b.ins().ishl_imm_s(at, 1);
                let at = self.b.ins().iadd(stack, at);
                let v = self.b.ins().iconst(types::I16, i64::from(upc));
                self.b.ins().store(in_region(Region::Stack), v, at, 0);
                self.set_field(new, offset_of!(State, sp));
            }
            ST_POP => {
                let new = self.b.ins().iadd_imm_s(sp, -1);
                self.set_field(new, offset_of!(State, sp));
            }
            ST_CLEAR => {
                let new = self.c32(0);
                self.set_field(new, offset_of!(State, sp));
            }
            _ => {}
        }
        match action >> 5 {
            crate::exec::REG_LOAD => {
                let v = self.c32(u32::from(last.seq_d));
                self.set_field(v, offset_of!(State, reg));
            }
            crate::exec::REG_DEC => {
                let dec = self.b.ins().iadd_imm_s(reg, -1);
                let dec = self.b.ins().band_imm_s(dec, i64::from(ADDRESS_MASK));
                self.set_field(dec, offset_of!(State, reg));
            }
            _ => {}
        }
        // The register's value as a next address is most often one the program loads it with
        // (a subroutine's address for JSRP, a loop's start for JRP), the stack's one a push put
        // there (a return): those go on in the code.
        let candidates = match action & 7 {
            Y_R => self.program.facts().register_loads.clone(),
            Y_F => self.program.facts().return_points.clone(),
            _ => Vec::new(),
        };
        match y {
            Ok(next) => self.go(next, k, strobe),
            Err(next) if !candidates.is_empty() => {
                if strobe {
                    let full = self.clock_strobe(k, |e| e.leave_to(next, k, LEFT | STROBE));
                    self.when(full, |e| e.leave_to(next, k, LEFT));
                }
                // The strobe (if any) has clocked: the candidates go on without it.
                if action & 7 == Y_F {
                    let base = self.b.use_var(self.base);
                    let done = self.b.ins().iadd_imm_s(base, k as i64);
                    self.b.def_var(self.base, done);
                    let dispatch = self.returns();
                    self.flush();
                    self.b.ins().jump(dispatch, &[BlockArg::Value(next)]);
                } else {
                    let saved = self.pipe;
                    for &t in &candidates {
                        self.pipe = saved;
                        self.go_when(next, t, k, false);
                    }
                    self.pipe = saved;
                    self.chain_to(next, k);
                }
            }
            Err(next) if strobe => self.leave_to(next, k, LEFT | STROBE),
            Err(next) => {
                self.chain_to(next, k);
            }
        }
    }

    /// The block that goes on at a return address (its parameter) for every return: into the
    /// block there for each of the program's return points, else back to the fast loop. Made
    /// at the first return (its targets queued), emitted once at the end ([`Self::dispatch`]).
    fn returns(&mut self) -> cranelift_codegen::ir::Block {
        if let Some((block, _)) = &self.dispatch {
            return *block;
        }
        let block = self.b.create_block();
        self.b.append_block_param(block, types::I32);
        let mut targets = Vec::new();
        for &t in &self.program.facts().return_points.clone() {
            let Some(words) = self.compilable(t) else {
                continue;
            };
            let site = self.site(t, words);
            targets.push((t, site.check));
        }
        self.dispatch = Some((block, targets));
        block
    }

    /// Emits the block of [`Self::returns`], if any return made it: a jump table.
    fn dispatch(&mut self) {
        let Some((block, targets)) = self.dispatch.take() else {
            return;
        };
        self.b.switch_to_block(block);
        let next = self.b.block_params(block)[0];
        let mut switch = cranelift_frontend::Switch::new();
        for (t, check) in targets {
            switch.set_entry(u128::from(t), check);
        }
        let otherwise = self.b.create_block();
        switch.emit(&mut self.b, next, otherwise);
        self.enter(otherwise);
        self.chain_to(next, 0);
    }

    /// Goes on at the run-time address `next`, `k` words into the block, in the function that
    /// holds its block ([`Self::chains`]).
    fn chain_to(&mut self, next: Value, k: u64) {
        self.flush();
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        self.b.def_var(self.base, done);
        self.b.ins().jump(self.chain, &[BlockArg::Value(next)]);
    }

    /// The block of [`Self::chain_to`]: with the budget left and a function of the machine
    /// that holds the block at its parameter's address (`State::functions`), the state goes
    /// back into `State` and that function goes on with a tail call; else back to the fast
    /// loop.
    fn chains(&mut self) {
        self.b.switch_to_block(self.chain);
        let next = self.b.block_params(self.chain)[0];
        let table = self.pointer(offset_of!(State, functions));
        let index = self.b.ins().uextend(self.ptr, next);
        let at = self.b.ins().ishl_imm_s(index, 3);
        let at = self.b.ins().iadd(table, at);
        let f = self.b.ins().load(self.ptr, fixed(), at, 0);
        let base = self.b.use_var(self.base);
        let room = self
            .b
            .ins()
            .icmp(IntCC::UnsignedGreaterThan, self.budget, base);
        let known = self.b.ins().icmp_imm_u(IntCC::NotEqual, f, 0);
        let go = self.b.ins().band(room, known);
        let on = self.b.create_block();
        let back = self.b.create_block();
        self.b.ins().brif(go, on, &[], back, &[]);
        self.enter(back);
        self.leave_to(next, 0, LEFT | CHAIN);
        self.enter(on);
        self.store_state(base);
        self.set_field(next, offset_of!(State, entry));
        let st = self.st;
        self.b.ins().return_call_indirect(self.tail_sig, f, &[st]);
    }

    /// The variables back into `State`, with `done`.
    fn store_state(&mut self, done: Value) {
        for (var, off) in self.scalars() {
            let v = self.b.use_var(var);
            self.set_field(v, off);
        }
        self.set_field(done, offset_of!(State, done));
    }

    /// Leaves the function for a next address computed at run time, `k` words after the header.
    fn leave_to(&mut self, next: Value, k: u64, flags: u64) {
        self.flush();
        let next = self.b.ins().uextend(types::I64, next);
        let next = self.b.ins().ishl_imm_s(next, 16);
        let code = self.b.ins().bor_imm_u(next, flags as i64);
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        self.b
            .ins()
            .jump(self.exit, &[BlockArg::Value(code), BlockArg::Value(done)]);
    }

    /// Back to the fast loop before the Am2910's edge of the last word (`k` words done), which
    /// the loop runs (the condition goes back with the word's address).
    fn end(&mut self, last: &Op, pass: Value, k: u64) {
        self.flush();
        let pass = self.b.ins().uextend(types::I64, pass);
        let pass = self.b.ins().ishl_imm_s(pass, 8);
        let code = self
            .b
            .ins()
            .bor_imm_u(pass, (END | u64::from(last.address) << 16) as i64);
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        self.b
            .ins()
            .jump(self.exit, &[BlockArg::Value(code), BlockArg::Value(done)]);
    }

    /// The condition (0 or 1, i8) of a word from the status register `sr` before its edge and
    /// the live bits.
    fn pass(&mut self, op: &Op, sr: SrBefore) -> Value {
        match op.cond_mode {
            COND_ALWAYS => self.b.ins().iconst(types::I8, 1),
            COND_STATUS if self.loaded.is_some_and(|l| Some(l.packed) == sr.0) => {
                let flags = self.loaded.unwrap_or_else(|| unreachable!());
                self.status_condition(op.cond_table, flags)
            }
            COND_STATUS => {
                let table = self.c32(u32::from(op.cond_table));
                let sr = self.sr_of(sr);
                let bits = self.b.ins().ushr(table, sr);
                let bit = self.b.ins().band_imm_s(bits, 1);
                self.b.ins().icmp_imm_s(IntCC::NotEqual, bit, 0)
            }
            _ => {
                let live = self.field(types::I32, offset_of!(State, live));
                let bits = self.b.ins().ushr_imm_s(live, i64::from(op.cc as u16));
                let bit = self.b.ins().band_imm_s(bits, 1);
                self.b
                    .ins()
                    .icmp_imm_s(IntCC::Equal, bit, i64::from(op.live_pass))
            }
        }
    }

    /// A status condition (its truth table over the packed status, `Op::cond_table`) from the
    /// flags of the word that loaded the status, without packing them: on the flags the table
    /// depends on, as one of them, `N ^ V` (LT, GE), `Z | N ^ V` (LE, GT) or a smaller table.
    fn status_condition(&mut self, table: u16, flags: Loaded) -> Value {
        use crate::exec::{SR_C, SR_N, SR_V, SR_Z};
        let at = |sr: u8| table >> sr & 1 != 0;
        let depends = |bit: u8| (0..16u8).any(|sr| at(sr) != at(sr ^ bit));
        let support: Vec<(u8, Value)> = [
            (SR_C, flags.c),
            (SR_V, flags.v),
            (SR_N, flags.n),
            (SR_Z, flags.z),
        ]
        .into_iter()
        .filter(|&(bit, _)| depends(bit))
        .collect();
        // The table as a function of the supporting flags alone (the others at 0).
        let sub = |index: u32| {
            let sr = support
                .iter()
                .enumerate()
                .filter(|&(i, _)| index >> i & 1 != 0)
                .fold(0, |sr, (_, &(bit, _))| sr | bit);
            at(sr)
        };
        let bits: Vec<u8> = support.iter().map(|&(bit, _)| bit).collect();
        let value = match bits.as_slice() {
            [] => return self.b.ins().iconst(types::I8, i64::from(at(0))),
            [_] => {
                let f = support[0].1;
                if sub(1) {
                    f
                } else {
                    self.b.ins().bxor_imm_s(f, 1)
                }
            }
            [v, n]
                if (*v, *n) == (SR_V, SR_N)
                    && sub(1) != sub(0)
                    && sub(2) != sub(0)
                    && sub(3) == sub(0) =>
            {
                // N ^ V, or its complement.
                let x = self.b.ins().bxor(flags.n, flags.v);
                if sub(1) {
                    x
                } else {
                    self.b.ins().bxor_imm_s(x, 1)
                }
            }
            [v, n, z]
                if (*v, *n, *z) == (SR_V, SR_N, SR_Z)
                    && (0..8).all(|i| {
                        sub(i) == sub(0) ^ ((i & 4 != 0) || ((i & 1) ^ (i >> 1 & 1)) != 0)
                    }) =>
            {
                // Z | N ^ V, or its complement.
                let x = self.b.ins().bxor(flags.n, flags.v);
                let x = self.b.ins().bor(x, flags.z);
                if sub(0) {
                    self.b.ins().bxor_imm_s(x, 1)
                } else {
                    x
                }
            }
            _ => {
                let mut index = self.c32(0);
                for (i, &(_, f)) in support.iter().enumerate() {
                    let f = if i == 0 {
                        f
                    } else {
                        self.b.ins().ishl_imm_s(f, i as i64)
                    };
                    index = self.b.ins().bor(index, f);
                }
                let small: u32 = (0..1u32 << support.len())
                    .filter(|&i| sub(i))
                    .fold(0, |t, i| t | 1 << i);
                let small = self.c32(small);
                let bits = self.b.ins().ushr(small, index);
                self.b.ins().band_imm_s(bits, 1)
            }
        };
        self.b.ins().icmp_imm_s(IntCC::NotEqual, value, 0)
    }

    /// A word's `Exit::Choice` case for the state before its edge (`Core::guard_case`).
    fn case(&mut self, op: &Op, sr: SrBefore) -> Value {
        let Exit::Choice(cases) = op.exit else {
            unreachable!("a choice")
        };
        // Only what the cases differ by: the condition (none without one), the register's zero
        // test.
        let always = op.cond_mode == COND_ALWAYS;
        let by_zero = cases[2] != cases[3] || (!always && cases[0] != cases[1]);
        let zero = if by_zero {
            let reg = self.field(types::I32, offset_of!(State, reg));
            Some(self.b.ins().icmp_imm_s(IntCC::Equal, reg, 0))
        } else {
            None
        };
        let half = |e: &mut Self, a: u32, b: u32| match zero {
            Some(z) if a != b => {
                let (a, b) = (e.c32(a), e.c32(b));
                e.b.ins().select(z, b, a)
            }
            _ => e.c32(a),
        };
        let passed = half(self, cases[2], cases[3]);
        if always || (cases[0], cases[1]) == (cases[2], cases[3]) {
            return passed;
        }
        let fail = half(self, cases[0], cases[1]);
        let pass = self.pass(op, sr);
        self.b.ins().select(pass, passed, fail)
    }

    /// The register action of a case, after the word's datapath.
    fn case_register(&mut self, op: &Op, case: Value) {
        let action = self.b.ins().ushr_imm_s(case, 16);
        let action = self.b.ins().band_imm_s(action, 3);
        let reg = self.field(types::I32, offset_of!(State, reg));
        let loaded = self.c32(u32::from(op.seq_d));
        let dec = self.b.ins().iadd_imm_s(reg, -1);
        let dec = self.b.ins().band_imm_s(dec, i64::from(ADDRESS_MASK));
        let is_load =
            self.b
                .ins()
                .icmp_imm_s(IntCC::Equal, action, i64::from(crate::exec::REG_LOAD));
        let is_dec = self
            .b
            .ins()
            .icmp_imm_s(IntCC::Equal, action, i64::from(crate::exec::REG_DEC));
        let r = self.b.ins().select(is_dec, dec, reg);
        let r = self.b.ins().select(is_load, loaded, r);
        self.set_field(r, offset_of!(State, reg));
    }

    /// `Core::datapath` for one word: D, the Am2901, the status load, the table unit, the
    /// scratchpad write, the step former, TACK and the static register action. `sr` is the
    /// status register before the edge.
    fn datapath(&mut self, op: &Op, sr: SrBefore) {
        let d = self.d_bus(op);
        let alu = self.am2901(op, d, sr);
        if op.touches & touch::STATUS != 0 {
            // `exec::pack_status`: each flag (0 or 1) at its bit.
            let mut at = |flag: Value, bit: u8| match bit.trailing_zeros() {
                0 => flag,
                shift => self.b.ins().ishl_imm_s(flag, i64::from(shift)),
            };
            let c = at(alu.c, crate::exec::SR_C);
            let v = at(alu.v, crate::exec::SR_V);
            let n = at(alu.n, crate::exec::SR_N);
            let z = at(alu.z, crate::exec::SR_Z);
            let cv = self.b.ins().bor(c, v);
            let nz = self.b.ins().bor(n, z);
            let packed = self.b.ins().bor(cv, nz);
            self.set_sr(packed);
            // A condition on this status reads the flags themselves (the packed status is then
            // only for the ways out and the blocks after, where the optimizer leaves it).
            self.loaded = Some(Loaded {
                packed,
                c: alu.c,
                v: alu.v,
                n: alu.n,
                z: alu.z,
            });
        }
        self.table(op);
        if op.touches & touch::SCRATCH_WRITE != 0 {
            let p = self.pointer(offset_of!(State, scratch));
            let addr = isa::machine::Scratchpad::address(op.imm) as i32;
            self.b
                .ins()
                .store(in_region(Region::Scratch), alu.y, p, addr * 4);
        }
        if op.touches & touch::STEP_FORMER != 0 {
            self.step_former(op, &alu, sr);
        }
        if op.touches & touch::BOARD != 0 && op.ydst == YDest::TACK {
            let live = self.field(types::I32, offset_of!(State, live));
            let cleared = self
                .b
                .ins()
                .band_imm_s(live, i64::from(!crate::fast::TICK_BIT));
            self.set_field(cleared, offset_of!(State, live));
        }
        if op.touches & (extra::REG_LOAD | extra::REG_DEC) != 0 {
            let r = if op.touches & extra::REG_LOAD != 0 {
                self.c32(u32::from(op.seq_d))
            } else {
                let reg = self.field(types::I32, offset_of!(State, reg));
                let dec = self.b.ins().iadd_imm_s(reg, -1);
                self.b.ins().band_imm_s(dec, i64::from(ADDRESS_MASK))
            };
            self.set_field(r, offset_of!(State, reg));
        }
    }

    /// The D bus of a word.
    fn d_bus(&mut self, op: &Op) -> Value {
        if op.touches & touch::D_BLOCK == 0 {
            return self.c32(op.d_const);
        }
        match op.dsrc {
            DSource::TAB => self.b.use_var(self.data),
            DSource::ANG => match isa::machine::joint_index(op.stj) {
                Some(j) => {
                    let p = self.pointer(offset_of!(State, counters));
                    self.b
                        .ins()
                        .load(types::I32, in_region(Region::Angles), p, (j * 4) as i32)
                }
                None => self.c32(0),
            },
            DSource::STEPS => self.field(types::I32, offset_of!(State, latch_word)),
            DSource::SCR => {
                let p = self.pointer(offset_of!(State, scratch));
                let addr = isa::machine::Scratchpad::address(op.imm) as i32;
                self.b
                    .ins()
                    .load(types::I32, in_region(Region::Scratch), p, addr * 4)
            }
            _ => self.c32(op.d_const),
        }
    }

    /// The Am2901 word, 32 bits: `FastAlu::evaluate_in` and `clock_in` with the control a
    /// constant, and `kernel`'s shift linkage (`step::shift_inputs`).
    fn am2901(&mut self, op: &Op, d: Value, sr: SrBefore) -> AluValues {
        let ctl = op.ctl;
        let zero = self.c32(0);
        // Where R and S come from: `Source::select` on one-hot words, as `SOURCE_MASKS` does.
        let (r_sel, s_sel) = ctl.src.select(1, 2, 4, 8);
        // The registers the word reads: A for R or S or Y (RAMA), B for S, Q for S or a shift
        // (whose linkage may take Q's ends).
        let shifts = matches!(
            ctl.dst,
            Destination::RAMQD | Destination::RAMD | Destination::RAMQU | Destination::RAMU
        );
        let a = if r_sel == 1 || s_sel == 1 || ctl.dst.y_is_ram_a() {
            self.reg_value(ctl.a_index())
        } else {
            zero
        };
        let b = if s_sel == 2 {
            self.reg_value(ctl.b_index())
        } else {
            zero
        };
        let q = if s_sel == 4 || shifts {
            self.q_value()
        } else {
            zero
        };
        let row = function_row(ctl.func);
        let d_k = if op.touches & touch::D_BLOCK == 0 {
            K::C(op.d_const)
        } else {
            K::V(d)
        };
        let r_k = match r_sel {
            1 => K::V(a),
            8 => d_k,
            _ => K::C(0),
        };
        let s_k = match s_sel {
            1 => K::V(a),
            2 => K::V(b),
            4 => K::V(q),
            _ => K::C(0),
        };
        let r = self.k_xor(r_k, K::C(row.r_invert));
        let s = self.k_xor(s_k, K::C(row.s_invert));
        if op.touches & (touch::STATUS | touch::STEP_FORMER | touch::SHIFT_SIGN) == 0 {
            // Nobody reads this word's flags: F alone, with the constants folded here.
            let f = self.f_only(op, &row, r, s, sr);
            let f = self.kv(f);
            let y = if ctl.dst.y_is_ram_a() { a } else { f };
            self.edge(op, f, q, zero, sr);
            return AluValues {
                y,
                c: zero,
                v: zero,
                n: zero,
                z: zero,
            };
        }
        // The status carry (the CY linkage reads it), and Cn: `StatusRegister::carry_in` by it
        // (`Op::cn_table`).
        let cn = match op.cn_table & 3 {
            0 => K::C(0),
            3 => K::C(1),
            _ => {
                let sr = self.sr_of(sr);
                let carry = self.b.ins().band_imm_s(sr, i64::from(crate::exec::SR_C));
                let table = self.c32(u32::from(op.cn_table));
                let cn = self.b.ins().ushr(table, carry);
                K::V(self.b.ins().band_imm_s(cn, 1))
            }
        };
        // C and V only where the status register or the shift linkage's sign reads them.
        let need_cv = op.touches & (touch::STATUS | touch::SHIFT_SIGN) != 0;
        let (f, c, v) = if row.logic {
            let f = self.f_only(op, &row, r, s, sr);
            let f = self.kv(f);
            if need_cv {
                // C = V = (F differs from all ones (OR) or zero (AND, NOTRS)) or Cn.
                let full = self.c32(row.logic_f_full);
                let differs = self.b.ins().icmp(IntCC::NotEqual, f, full);
                let differs = self.b.ins().uextend(types::I32, differs);
                let lc = self.k_or(K::V(differs), cn);
                let lc = self.kv(lc);
                (f, lc, lc)
            } else {
                (f, zero, zero)
            }
        } else {
            let carry_in = if row.invert_carry {
                self.k_xor(cn, K::C(1))
            } else {
                cn
            };
            let (rv, sv) = (self.kv(r), self.kv(s));
            let r64 = self.b.ins().uextend(types::I64, rv);
            let s64 = self.b.ins().uextend(types::I64, sv);
            let mut sum = self.b.ins().iadd(r64, s64);
            match carry_in {
                K::C(0) => {}
                K::C(c) => sum = self.b.ins().iadd_imm_s(sum, i64::from(c)),
                K::V(c) => {
                    let c64 = self.b.ins().uextend(types::I64, c);
                    sum = self.b.ins().iadd(sum, c64);
                }
            }
            let sum32 = self.b.ins().ireduce(types::I32, sum);
            // F: the sum, or its logic parts where the function takes them.
            let mut f = self.k_and(K::V(sum32), K::C(row.take_sum));
            if row.take_xor != 0 {
                let x = self.k_xor(r, s);
                let x = self.k_and(x, K::C(row.take_xor));
                f = self.k_or(f, x);
            }
            if row.take_and != 0 {
                let x = self.k_and(r, s);
                let x = self.k_and(x, K::C(row.take_and));
                f = self.k_or(f, x);
            }
            let f = self.k_xor(f, K::C(row.flip));
            let f = self.kv(f);
            if need_cv {
                // The sum of two 32-bit words and a carry is below 2^33: bit 32 is the carry.
                let carry_out = self.b.ins().ushr_imm_s(sum, 32);
                let carry_out = self.b.ins().ireduce(types::I32, carry_out);
                let rs = self.b.ins().bxor(rv, sv);
                let rss = self.b.ins().bxor(rs, sum32);
                let carry_into_msb = self.b.ins().ushr_imm_s(rss, 31);
                let c = if row.invert_carry {
                    self.b.ins().bxor_imm_s(carry_out, 1)
                } else {
                    carry_out
                };
                let v = self.b.ins().bxor(carry_out, carry_into_msb);
                (f, c, v)
            } else {
                (f, zero, zero)
            }
        };
        let n = self.b.ins().ushr_imm_s(f, 31);
        let z = self.b.ins().icmp_imm_s(IntCC::Equal, f, 0);
        let z = self.b.ins().uextend(types::I32, z);
        let y = if ctl.dst.y_is_ram_a() { a } else { f };
        let sign = self.b.ins().bxor(n, v);
        self.edge(op, f, q, sign, sr);
        AluValues { y, c, v, n, z }
    }

    /// F of a word whose flags nobody reads, from its R and S: the function's sum and logic
    /// parts (`function_row`), with the carry in by the status carry in `sr`.
    fn f_only(&mut self, op: &Op, row: &isa::am2901::FunctionRow, r: K, s: K, sr: SrBefore) -> K {
        let mut f = K::C(0);
        if row.take_sum != 0 {
            let cn = match op.cn_table & 3 {
                0 => K::C(0),
                3 => K::C(1),
                _ => {
                    let sr = self.sr_of(sr);
                    let carry = self.b.ins().band_imm_s(sr, i64::from(crate::exec::SR_C));
                    let table = self.c32(u32::from(op.cn_table));
                    let cn = self.b.ins().ushr(table, carry);
                    K::V(self.b.ins().band_imm_s(cn, 1))
                }
            };
            let carry_in = if row.invert_carry {
                self.k_xor(cn, K::C(1))
            } else {
                cn
            };
            let sum = self.k_add(r, s);
            let sum = self.k_add(sum, carry_in);
            f = self.k_and(sum, K::C(row.take_sum));
        }
        let mut logic = K::C(0);
        if row.take_xor != 0 {
            let x = self.k_xor(r, s);
            logic = self.k_and(x, K::C(row.take_xor));
        }
        if row.take_and != 0 {
            let x = self.k_and(r, s);
            let x = self.k_and(x, K::C(row.take_and));
            logic = self.k_or(logic, x);
        }
        let logic = self.k_xor(logic, K::C(row.flip));
        self.k_or(f, logic)
    }

    fn kv(&mut self, k: K) -> Value {
        match k {
            K::C(c) => self.c32(c),
            K::V(v) => v,
        }
    }

    fn k_and(&mut self, a: K, b: K) -> K {
        match (a, b) {
            (K::C(x), K::C(y)) => K::C(x & y),
            (K::C(0), _) | (_, K::C(0)) => K::C(0),
            (K::C(u32::MAX), o) | (o, K::C(u32::MAX)) => o,
            (K::V(x), K::C(m)) | (K::C(m), K::V(x)) => {
                K::V(self.b.ins().band_imm_s(x, i64::from(m as i32)))
            }
            (K::V(x), K::V(y)) => K::V(self.b.ins().band(x, y)),
        }
    }

    fn k_or(&mut self, a: K, b: K) -> K {
        match (a, b) {
            (K::C(x), K::C(y)) => K::C(x | y),
            (K::C(0), o) | (o, K::C(0)) => o,
            (K::C(u32::MAX), _) | (_, K::C(u32::MAX)) => K::C(u32::MAX),
            (K::V(x), K::C(m)) | (K::C(m), K::V(x)) => {
                K::V(self.b.ins().bor_imm_s(x, i64::from(m as i32)))
            }
            (K::V(x), K::V(y)) => K::V(self.b.ins().bor(x, y)),
        }
    }

    fn k_xor(&mut self, a: K, b: K) -> K {
        match (a, b) {
            (K::C(x), K::C(y)) => K::C(x ^ y),
            (K::C(0), o) | (o, K::C(0)) => o,
            (K::V(x), K::C(u32::MAX)) | (K::C(u32::MAX), K::V(x)) => K::V(self.b.ins().bnot(x)),
            (K::V(x), K::C(m)) | (K::C(m), K::V(x)) => {
                K::V(self.b.ins().bxor_imm_s(x, i64::from(m as i32)))
            }
            (K::V(x), K::V(y)) => K::V(self.b.ins().bxor(x, y)),
        }
    }

    fn k_add(&mut self, a: K, b: K) -> K {
        match (a, b) {
            (K::C(x), K::C(y)) => K::C(x.wrapping_add(y)),
            (K::C(0), o) | (o, K::C(0)) => o,
            (K::V(x), K::C(m)) | (K::C(m), K::V(x)) => {
                K::V(self.b.ins().iadd_imm_s(x, i64::from(m as i32)))
            }
            (K::V(x), K::V(y)) => K::V(self.b.ins().iadd(x, y)),
        }
    }

    /// The Am2901's clock edge for a word: RAM and Q load F, or F and Q shifted with the
    /// linkage's inputs (`sign` = N xor V, 0 or 1; the status carry from `sr` where the linkage
    /// reads it).
    fn edge(&mut self, op: &Op, f: Value, q: Value, sign: Value, sr: SrBefore) {
        let ctl = op.ctl;
        let zero = self.c32(0);
        let dst = ctl.dst;
        let down = matches!(dst, Destination::RAMQD | Destination::RAMD);
        let shifts = down || matches!(dst, Destination::RAMQU | Destination::RAMU);
        let (ram_in, q_in) = if shifts {
            let (r, qs) = isa::machine::linkage_sources(op.shift, down);
            let carry = if r == ShiftSource::Carry || qs == ShiftSource::Carry {
                let sr = self.sr_of(sr);
                self.b.ins().band_imm_s(sr, i64::from(crate::exec::SR_C))
            } else {
                zero
            };
            self.linkage(op.shift, down, f, q, sign, carry)
        } else {
            (zero, zero)
        };
        let b_reg = ctl.b_index();
        match dst.ram_load() {
            Load::Hold => {}
            Load::F => self.set_ram(b_reg, f),
            Load::ShiftDown => {
                let hi = self.b.ins().ishl_imm_s(ram_in, 31);
                let lo = self.b.ins().ushr_imm_s(f, 1);
                let w = self.b.ins().bor(hi, lo);
                self.set_ram(b_reg, w);
            }
            Load::ShiftUp => {
                let hi = self.b.ins().ishl_imm_s(f, 1);
                let w = self.b.ins().bor(hi, ram_in);
                self.set_ram(b_reg, w);
            }
        }
        match dst.q_load() {
            Load::Hold => {}
            Load::F => self.set_q(f),
            Load::ShiftDown => {
                let hi = self.b.ins().ishl_imm_s(q_in, 31);
                let lo = self.b.ins().ushr_imm_s(q, 1);
                let w = self.b.ins().bor(hi, lo);
                self.set_q(w);
            }
            Load::ShiftUp => {
                let hi = self.b.ins().ishl_imm_s(q, 1);
                let w = self.b.ins().bor(hi, q_in);
                self.set_q(w);
            }
        }
    }

    /// The register's value (RAM word `r`).
    fn reg_value(&mut self, r: usize) -> Value {
        self.b.ins().load(
            types::I32,
            in_region(Region::Registers),
            self.st,
            ram_offset(r),
        )
    }

    fn set_ram(&mut self, r: usize, v: Value) {
        self.b
            .ins()
            .store(in_region(Region::Registers), v, self.st, ram_offset(r));
    }

    fn q_value(&mut self) -> Value {
        self.b.ins().load(
            types::I32,
            in_region(Region::Registers),
            self.st,
            offset_of!(State, q) as i32,
        )
    }

    fn set_q(&mut self, v: Value) {
        self.b.ins().store(
            in_region(Region::Registers),
            v,
            self.st,
            offset_of!(State, q) as i32,
        );
    }

    /// `isa::machine::linkage_sources` for a constant linkage and direction: the bits (0 or 1)
    /// into RAM's and Q's open ends. `carry` is the status carry (0 or 1).
    fn linkage(
        &mut self,
        linkage: Linkage,
        down: bool,
        f: Value,
        q: Value,
        sign: Value,
        carry: Value,
    ) -> (Value, Value) {
        let (ram_in, q_in) = isa::machine::linkage_sources(linkage, down);
        let mut level = |source: ShiftSource| match source {
            ShiftSource::Zero => self.c32(0),
            ShiftSource::One => self.c32(1),
            ShiftSource::Sign => sign,
            ShiftSource::Carry => carry,
            ShiftSource::FLsb => self.b.ins().band_imm_s(f, 1),
            ShiftSource::FMsb => self.b.ins().ushr_imm_s(f, 31),
            ShiftSource::QLsb => self.b.ins().band_imm_s(q, 1),
            ShiftSource::QMsb => self.b.ins().ushr_imm_s(q, 31),
        };
        (level(ram_in), level(q_in))
    }

    /// The table unit's edge with the single stage: a lookup enters (and the data register
    /// loads the stage it replaces), or a busy pipeline clocks once more.
    fn table(&mut self, op: &Op) {
        if op.touches & touch::TABLE != 0 {
            self.load_data(self.pipe.lookup);
            let index = self.index(op);
            let socket = self.pointer(
                offset_of!(State, sockets) + usize::from(op.tab & 15) * self.ptr.bytes() as usize,
            );
            let index64 = self.b.ins().uextend(self.ptr, index);
            let at = self.b.ins().ishl_imm_s(index64, 2);
            let at = self.b.ins().iadd(socket, at);
            let word = self.b.ins().load(types::I32, fixed(), at, 0);
            // `Stage::read(tab, index, word)`, in its two halves.
            let address = self.b.ins().band_imm_s(index, i64::from(Stage::INDEX_MASK));
            let low = self
                .b
                .ins()
                .bor_imm_s(address, i64::from(op.tab & 15) << Stage::TAB_SHIFT);
            self.b.def_var(self.sole, low);
            self.b.def_var(self.sole_word, word);
            self.pipe.busy = Some(1);
            self.pipe.lookup = true;
        } else {
            match self.pipe.busy {
                Some(0) => {}
                Some(n) => {
                    self.load_data(self.pipe.lookup);
                    self.pipe.busy = Some(n - 1);
                }
                None => {
                    // Busy or not, as the call found the pipeline.
                    let busy = self.field(types::I32, offset_of!(State, busy));
                    let is_busy = self.b.ins().icmp_imm_s(IntCC::NotEqual, busy, 0);
                    let sole = self.b.use_var(self.sole);
                    let tab = self.b.ins().ushr_imm_s(sole, i64::from(Stage::TAB_SHIFT));
                    let tab = self.b.ins().band_imm_s(tab, 15);
                    let has = self.b.ins().icmp_imm_s(IntCC::NotEqual, tab, 0);
                    let load = self.b.ins().band(is_busy, has);
                    let word = self.b.use_var(self.sole_word);
                    let data = self.b.use_var(self.data);
                    let data = self.b.ins().select(load, word, data);
                    self.b.def_var(self.data, data);
                    // The pipeline is busy for at most one clock at a block's entry (a lookup
                    // keeps it busy for one, and the fast loop calls only with at most one):
                    // settled now.
                    self.pipe.busy = Some(0);
                    self.pipe.lookup = false;
                }
            }
        }
    }

    /// The data register loads the stage's word (`Stage::load`; no stage in a block faults):
    /// unconditionally when the stage is known to hold a lookup, else when it does.
    fn load_data(&mut self, known_lookup: bool) {
        let word = self.b.use_var(self.sole_word);
        if known_lookup {
            self.b.def_var(self.data, word);
        } else {
            let sole = self.b.use_var(self.sole);
            let tab = self.b.ins().ushr_imm_s(sole, i64::from(Stage::TAB_SHIFT));
            let tab = self.b.ins().band_imm_s(tab, 15);
            let data = self.b.use_var(self.data);
            let data = self.b.ins().select(tab, word, data);
            self.b.def_var(self.data, data);
        }
    }

    /// `fast::table_index`: `P + s Q + K + offset`, reduced modulo the turn.
    fn index(&mut self, op: &Op) -> Value {
        let st = self.st;
        // The index adder's operands are `sums[sel]`; zero terms (`sums[0]`, ZERO; K0, which
        // reads as zero; a zero offset) add nothing.
        let mut terms = Vec::with_capacity(3);
        for sel in [op.tp as usize & 15, op.tq as usize & 15] {
            if sel != 0 {
                let at = offset_of!(State, sums) + sel * 4;
                terms.push(
                    self.b
                        .ins()
                        .load(types::I32, in_region(Region::Angles), st, at as i32),
                );
            }
        }
        if op.index_negate != 0 && op.tq as usize & 15 != 0 {
            let q = terms.pop().expect("the Q operand");
            let q = self.b.ins().ineg(q);
            terms.push(q);
        }
        let tk = usize::from(op.tk) & (isa::machine::KREGS - 1);
        if tk != 0 {
            let at = offset_of!(State, k) + tk * 4;
            terms.push(self.b.ins().load(types::I32, held(), st, at as i32));
        }
        let mut v = match terms.split_first() {
            Some((&first, rest)) => rest.iter().fold(first, |v, &t| self.b.ins().iadd(v, t)),
            None => self.c32(0),
        };
        if op.index_offset != 0 {
            v = self
                .b
                .ins()
                .iadd_imm_s(v, i64::from(op.index_offset as i32));
        }
        let n = self.turn;
        if n.is_power_of_two() {
            self.b.ins().band_imm_s(v, i64::from(n - 1))
        } else {
            // Lemire's remainder (`fast::Modulus::reduce`): ((M v mod 2^64) n) >> 64.
            let magic = (u64::MAX / u64::from(n)).wrapping_add(1);
            let v64 = self.b.ins().uextend(types::I64, v);
            let m = self.b.ins().iconst(types::I64, magic as i64);
            let low = self.b.ins().imul(v64, m);
            let n64 = self.b.ins().iconst(types::I64, i64::from(n));
            let high = self.b.ins().umulhi(low, n64);
            self.b.ins().ireduce(types::I32, high)
        }
    }

    /// `StepFormer::clock` from the word's tables (`Core::rare`): the error latch by this
    /// cycle's N and Z, the lever latch by N and the condition on the status before the edge.
    fn step_former(&mut self, op: &Op, alu: &AluValues, sr: SrBefore) {
        let j = i32::from(op.step_joint);
        if op.step_err.iter().any(|&e| e != STEP_KEEP) {
            let p = self.pointer(offset_of!(State, err));
            let v = self.pick(&op.step_err, alu.n, alu.z, p, j);
            self.b.ins().store(in_region(Region::Latches), v, p, j);
        }
        if op.step_lever.iter().any(|&e| e != STEP_KEEP) {
            let cond = if op.cond_mode == COND_ALWAYS {
                self.c32(0)
            } else {
                let c = self.pass(op, sr);
                self.b.ins().uextend(types::I32, c)
            };
            let p = self.pointer(offset_of!(State, lever));
            let v = self.pick(&op.step_lever, alu.n, cond, p, j);
            self.b.ins().store(in_region(Region::Latches), v, p, j);
        }
    }

    /// `table[low | high << 1]` (`low`, `high` 0 or 1, i32) as an i8, the latch's old value
    /// (the byte at `latch + j`, loaded only then) where the entry is [`STEP_KEEP`]. Equal
    /// entries take no select (the later functions compile without the optimizer).
    fn pick(&mut self, table: &[i8; 4], low: Value, high: Value, latch: Value, j: i32) -> Value {
        let mut old = None;
        let mut entry = |e: &mut Self, v: i8| {
            if v == STEP_KEEP {
                *old.get_or_insert_with(|| {
                    e.b.ins()
                        .load(types::I8, in_region(Region::Latches), latch, j)
                })
            } else {
                e.b.ins().iconst(types::I8, i64::from(v))
            }
        };
        let mut half = |e: &mut Self, a: i8, b: i8| {
            if a == b {
                entry(e, a)
            } else {
                let (a, b) = (entry(e, a), entry(e, b));
                e.b.ins().select(low, b, a)
            }
        };
        let [t0, t1, t2, t3] = *table;
        if (t0, t1) == (t2, t3) {
            return half(self, t0, t1);
        }
        let under = half(self, t0, t1);
        let over = half(self, t2, t3);
        self.b.ins().select(high, over, under)
    }
}

/// The block at `address` as the fast loop would compile it, when there is one.
fn inlinable(program: &Program<'_>, address: u16) -> Option<Vec<Op>> {
    crate::block::compile(program.ops, address, |tab| {
        program.loaded[usize::from(tab & 15)]
    })
}

/// The cases of a choice (`Exit::Choice`) when only the condition picks among them (the
/// register's zero test does not, and no case acts on the register): the failing case and the
/// passing one.
fn by_condition(cases: &[u32; 4]) -> Option<(u32, u32)> {
    let acts = cases.iter().any(|&c| (c >> 16) & 3 != 0);
    (cases[0] == cases[1] && cases[2] == cases[3] && !acts).then_some((cases[0], cases[2]))
}

/// By address: whether the word there may execute right after a marked word (a static next
/// address of a marked word; every address when a marked word takes its next address from the
/// register or the stack).
fn after_marks(program: &Program<'_>) -> Vec<bool> {
    let mut after = vec![false; MICROSTORE_WORDS];
    if !program.facts().marked {
        return after;
    }
    for (address, op) in program.ops.iter().enumerate() {
        if op.touches & touch::MARK == 0 || op.touches & touch::UNPROGRAMMED != 0 {
            continue;
        }
        for &action in &op.actions {
            let next = match action & 7 {
                Y_PC => (address as u16 + 1) & ADDRESS_MASK,
                Y_D => op.seq_d,
                Y_R | Y_F => {
                    after.fill(true);
                    return after;
                }
                _ => 0,
            };
            after[usize::from(next) & (MICROSTORE_WORDS - 1)] = true;
        }
    }
    after
}

/// Whether a word reads the `TICK` input (its condition) or acknowledges the tick (`TACK`):
/// its block must end by the next tick edge, which the code clocks between blocks.
fn reads_tick(op: &Op) -> bool {
    let condition = op.cond_mode != COND_ALWAYS
        && op.cond_mode != COND_STATUS
        && op.cc == isa::microword::Condition::TICK;
    condition || (op.touches & touch::BOARD != 0 && op.ydst == YDest::TACK)
}

/// A 32-bit value of the code being built: a constant the compiler knows, or an IR value.
#[derive(Clone, Copy)]
enum K {
    C(u32),
    V(Value),
}

/// The outputs of one Am2901 word that the rest of the word reads (each flag 0 or 1, i32).
struct AluValues {
    y: Value,
    c: Value,
    v: Value,
    n: Value,
    z: Value,
}

/// The status a word loaded: the packed value (`Emitter::sr`'s) and its flags (each 0 or 1,
/// i32).
#[derive(Clone, Copy)]
struct Loaded {
    packed: Value,
    c: Value,
    v: Value,
    n: Value,
    z: Value,
}

/// A machine's JIT, or none (off, or a configuration it does not compile). A clone of a machine
/// gets a JIT of its own, empty: it finds the program's shared code as any machine does (or,
/// not sharing, compiles its own).
pub(crate) struct Slot {
    jit: Option<Box<Jit>>,
    turn: u32,
    threshold: u32,
    share: bool,
}

impl Slot {
    /// A JIT when `on` (and the host has a backend).
    pub(crate) fn new(on: bool, turn: u32, threshold: u32, share: bool) -> Slot {
        Slot {
            jit: if on {
                Jit::new(turn, threshold.max(1), share).map(Box::new)
            } else {
                None
            },
            turn,
            threshold,
            share,
        }
    }

    /// Takes the JIT out for a stretch of the fast loop ([`put`](Self::put) returns it).
    pub(crate) fn take(&mut self) -> Option<Box<Jit>> {
        self.jit.take()
    }

    /// Puts the JIT back after a stretch.
    pub(crate) fn put(&mut self, jit: Option<Box<Jit>>) {
        self.jit = jit;
    }

    /// Forgets every compiled block.
    pub(crate) fn clear(&mut self) {
        if let Some(j) = self.jit.as_deref_mut() {
            j.clear();
        }
    }

    /// The counts.
    pub(crate) fn stats(&self) -> crate::machine::JitStats {
        self.jit
            .as_deref()
            .map_or(crate::machine::JitStats::default(), |j| {
                crate::machine::JitStats {
                    blocks_compiled: j.blocks_compiled,
                    calls: j.calls,
                    cycles: j.cycles,
                    compile_time: j.compile_time,
                }
            })
    }
}

impl Clone for Slot {
    fn clone(&self) -> Slot {
        Slot::new(self.jit.is_some(), self.turn, self.threshold, self.share)
    }
}

impl core::fmt::Debug for Slot {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Slot").field("jit", &self.jit).finish()
    }
}
