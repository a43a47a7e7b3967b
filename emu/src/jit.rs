//! Native code for hot blocks: the block compiler of the fast loop, on Cranelift.
//!
//! A block ([`crate::block`]) that the fast loop has entered whole [`Options::jit_threshold`]
//! times is translated, with the blocks it leads to (a region of at most `REGION_WORDS` words,
//! `REGION_DEPTH` levels of blocks after the entry's), into one native function over a
//! [`State`] the loop fills for the call: pointers to the Am2901's RAM and Q
//! (`FastAlu::words_mut_32`), the angle sums and K registers, the angle counters, the
//! scratchpad, the step former's latches, the table sockets and the Am2910's stack, and by value
//! the status register, the table data register, the single pipeline stage, `table_busy`, the
//! live bits, the Am2910's register and stack pointer. The function executes the words one by one as
//! `Core::datapath` does, its guards as the loop does (the case from the status before the
//! guard's edge and the register, the register action after the datapath), the blocks' ends as
//! the loop or the Am2910 would (static next addresses, four-case choices, stack actions, a
//! register value compared with the values the program loads), and loops back to its entry
//! while the budget holds another pass. It returns to the loop at a strobe, at a next address
//! it does not compile (an idle or marked word, a word of the full step, a stack value), at the
//! end of the budget, and before any Am2910 edge that would raise a data-sheet event. Marks,
//! idles, faults, strobes, host calls and traces stay in Rust.
//!
//! Everything about the words is a constant of the code: the Am2901 control (the function's
//! formulas are `FastAlu::evaluate_in`'s, with its selection masks folded), D, the shift
//! linkage, the condition's truth table, the lookup's index adder (`fast::table_index`, its
//! reduction modulo the turn included), the step former's tables, the guard's four cases. The
//! table pipeline is followed at compile time after the block's first lookup (which stage
//! holds a lookup, how many clocks keep it busy), so a table word costs a load and a few moves.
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
    /// The Am2901's sixteen RAM words.
    pub ram: *mut u32,
    /// Its Q register.
    pub q: *mut u32,
    /// `Core::sums`, by `AngleSel` code (16 words).
    pub sums: *const u32,
    /// The K registers (`KREGS` words).
    pub k: *const u32,
    /// The angle counters (`JOINTS` words), for `dsrc=ANG`.
    pub counters: *const u32,
    /// The scratchpad's words (`SCRATCH_WORDS`).
    pub scratch: *mut u32,
    /// The step former's error latches (`JOINTS`).
    pub err: *mut i8,
    /// Its lever latches (`JOINTS` bools).
    pub lever: *mut bool,
    /// The table sockets' words by table number (16 pointers; null for an empty socket).
    pub sockets: *const *const i32,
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
    /// Its stack (`MAX_STACK_DEPTH` words; the first `sp` hold values).
    pub stack: *mut u16,
    /// Cycles the call may run (to the end of the fast loop's segment); it enters a block only
    /// when the budget holds all of it.
    pub budget: u64,
    /// Out: the cycles the call ran.
    pub done: u64,
}

/// A compiled block: `State` in, the outcome packed ([`left`], [`strobed`], [`address`],
/// [`pass`]), the cycles executed in `State::done`.
type BlockFn = unsafe extern "C" fn(*mut State) -> u64;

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

/// A compiled block ready to call.
#[derive(Clone, Copy)]
pub(crate) struct Compiled {
    code: BlockFn,
    /// The block reads the step latch (`State::latch_word` must be filled).
    pub reads_steps: bool,
}

impl Compiled {
    /// Runs the block on `state`.
    ///
    /// The caller fills `state` from the machine for the stretch (every pointer to live storage
    /// of the sizes [`State`] documents, the sockets of the tables this block was compiled with)
    /// and takes the scalars back afterwards.
    #[inline]
    pub(crate) fn call(&self, state: &mut State) -> u64 {
        // SAFETY: `code` was compiled by `Code::compile` for this machine's words (the key of
        // its `Shared` is all of them) and stays alive while the machine's `Jit` holds that
        // `Shared` (`Jit::clear` drops the local copies with it, and the caller got this copy
        // from the `Jit` it holds for the call). The code reads and writes only through the
        // pointers of `state`, within the sizes `State` documents, which the caller
        // (`Core::run_compiled`) derives from live `&mut`/`&` borrows it holds for the call, and
        // only at indexes the code masks or proves in range (registers and joints are constants
        // below 16 and 6, the scratchpad index is `imm & 0xFF`, a lookup index is reduced
        // modulo the turn, which is every loaded table's length, `Machine::set_table`; a
        // socket's pointer is read only for a table the key says is loaded).
        unsafe { (self.code)(state) }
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

/// The shared code for `key`: a recent one with the same key, else a new one.
fn shared_for(key: Vec<u8>) -> Option<Arc<Shared>> {
    let mut recent = RECENT.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(i) = recent.iter().position(|s| s.key == key) {
        let s = recent.remove(i);
        recent.push(Arc::clone(&s));
        return Some(s);
    }
    let s = Arc::new(Shared {
        key,
        inner: Mutex::new(Code {
            module: Some(new_module()?),
            ctx: cranelift_codegen::Context::new(),
            fctx: FunctionBuilderContext::new(),
            compiled: vec![None; MICROSTORE_WORDS].into_boxed_slice(),
        }),
    });
    if recent.len() >= RECENT_PROGRAMS {
        recent.remove(0);
    }
    recent.push(Arc::clone(&s));
    Some(s)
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
    /// Per address: the compiled block there, as far as this machine knows.
    local: Box<[Option<Compiled>]>,
    /// Per address: whole entries of the block there so far ([`NEVER`] when it cannot be
    /// compiled).
    hits: Box<[u32]>,
    threshold: u32,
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
    pub(crate) fn new(turn: u32, threshold: u32) -> Option<Jit> {
        cranelift_native::builder().ok()?;
        Some(Jit {
            shared: None,
            local: vec![None; MICROSTORE_WORDS].into_boxed_slice(),
            hits: vec![0; MICROSTORE_WORDS].into_boxed_slice(),
            threshold,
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
        self.hits.fill(0);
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
        // Early, a block may find its code compiled by another machine of the same program;
        // it compiles once it is hot.
        if *hits != SHARED_PROBE && *hits < self.threshold {
            return None;
        }
        self.compile_at(a, words, program)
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
                self.shared = shared_for(program_key(program, self.turn));
            }
            let shared = self.shared.as_ref()?;
            let mut code = shared.inner.lock().unwrap_or_else(PoisonError::into_inner);
            match code.compiled[a] {
                Some(found) => found.ok(),
                None if self.hits[a] < self.threshold => return None,
                None => {
                    let started = std::time::Instant::now();
                    let made = code.compile(words, program, self.turn);
                    self.compile_time += started.elapsed();
                    code.compiled[a] = Some(made.ok_or(()));
                    self.blocks_compiled += u64::from(made.is_some());
                    made
                }
            }
        };
        match found {
            Some(c) => {
                self.local[a] = Some(c);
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
    fn compile(&mut self, words: &[Op], program: &Program<'_>, turn: u32) -> Option<Compiled> {
        let module = self.module.as_mut()?;
        let ptr = module.target_config().pointer_type();
        self.ctx.clear();
        let mut sig = module.make_signature();
        sig.params.push(AbiParam::new(ptr));
        sig.returns.push(AbiParam::new(types::I64));
        let id = module
            .declare_anonymous_function(&sig)
            .map_err(|_| ())
            .ok()?;
        self.ctx.func.signature = sig;
        self.ctx.func.name = UserFuncName::user(0, id.as_u32());
        {
            let frontend = module.target_config();
            let b = FunctionBuilder::new(&mut self.ctx.func, &mut self.fctx);
            let first = words.first()?;
            let marked = first.touches & touch::MARK != 0;
            Emitter::new(
                b,
                ptr,
                turn,
                program,
                first.address,
                words.len() as u64,
                marked,
            )
            .function(words, frontend);
        }
        let defined = module.define_function(id, &mut self.ctx);
        module.clear_context(&mut self.ctx);
        defined.ok()?;
        module.finalize_definitions().ok()?;
        let code = module.get_finalized_function(id);
        // SAFETY: `code` is the entry of the function just defined with signature `sig`:
        // one pointer argument and an i64 result in the host's default calling convention,
        // which is `extern "C"`'s.
        let code = unsafe { core::mem::transmute::<*const u8, BlockFn>(code) };
        // The latch word is formed for the call when any word of the program reads it.
        let reads_steps = program.ops.iter().any(|op| op.dsrc == DSource::STEPS);
        Some(Compiled { code, reads_steps })
    }
}

fn new_module() -> Option<JITModule> {
    let mut flags = settings::builder();
    flags.set("opt_level", "speed").ok()?;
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
    let isa = cranelift_native::builder()
        .ok()?
        .finish(settings::Flags::new(flags))
        .ok()?;
    Some(JITModule::new(JITBuilder::with_isa(
        isa,
        default_libcall_names(),
    )))
}

/// The table pipeline as far as the compiler knows it.
#[derive(Clone, Copy)]
struct PipeKnown {
    /// `table_busy`, when known.
    busy: Option<u32>,
    /// The stage holds a lookup (its table is not 0).
    lookup: bool,
}

impl PipeKnown {
    const UNKNOWN: PipeKnown = PipeKnown {
        busy: None,
        lookup: false,
    };
}

/// The most words one function holds (the entry block and the blocks compiled into it after
/// its guards and its end), and how deep blocks are nested in it.
const REGION_WORDS: usize = 128;
const REGION_DEPTH: u32 = 2;

/// What the compiler needs of the machine to compile the blocks that follow a block.
pub(crate) struct Program<'p> {
    /// The machine's words (`Machine::ops`).
    pub ops: &'p [Op; MICROSTORE_WORDS],
    /// Whether table `tab` is plugged in, by number.
    pub loaded: [bool; 16],
    /// The values the program loads the Am2910's register with (its words' D where Table I or
    /// `rld` loads it), when there are at most four.
    pub register_loads: Vec<u16>,
}

impl<'p> Program<'p> {
    /// The program of a machine's words and sockets.
    pub(crate) fn new(ops: &'p [Op; MICROSTORE_WORDS], loaded: [bool; 16]) -> Program<'p> {
        let mut register_loads = Vec::new();
        for op in ops.iter() {
            let loads = op.touches & touch::UNPROGRAMMED == 0
                && op.actions.iter().any(|&a| a >> 5 == crate::exec::REG_LOAD);
            if loads && !register_loads.contains(&op.seq_d) {
                register_loads.push(op.seq_d);
            }
        }
        if register_loads.len() > 4 {
            register_loads.clear();
        }
        Program {
            ops,
            loaded,
            register_loads,
        }
    }
}

/// The IR of one block and the blocks it leads to.
struct Emitter<'f, 'p> {
    b: FunctionBuilder<'f>,
    ptr: types::Type,
    st: Value,
    ram_ptr: Value,
    q_ptr: Value,
    budget: Value,
    turn: u32,
    sr: Variable,
    data: Variable,
    sole: Variable,
    busy: Variable,
    live: Variable,
    reg: Variable,
    /// The Am2910's stack pointer.
    sp: Variable,
    /// Cycles executed before the loop header was last entered.
    base: Variable,
    pipe: PipeKnown,
    exit: cranelift_codegen::ir::Block,
    header: cranelift_codegen::ir::Block,
    /// The entry block's address and length: a transfer back to it loops.
    root: u16,
    root_len: u64,
    /// The entry block is a marked word.
    root_marked: bool,
    program: &'p Program<'p>,
    /// Words emitted so far.
    emitted: usize,
}

/// Memory that the call does not change: sums, K, counters, sockets, the tables, the budget.
/// Its loads are pure for Cranelift (`can_move`: every address the code forms is valid on every
/// path, the sockets it reads being loaded by the program's key), so repeated loads of a
/// socket's pointer or a sum merge and unused ones go (15% fewer host instructions per cycle on
/// `uemu bench`).
fn fixed() -> MemFlagsData {
    MemFlagsData::trusted().with_readonly().with_can_move()
}

fn mem() -> MemFlagsData {
    MemFlagsData::trusted()
}

impl<'f, 'p> Emitter<'f, 'p> {
    fn new(
        mut b: FunctionBuilder<'f>,
        ptr: types::Type,
        turn: u32,
        program: &'p Program<'p>,
        root: u16,
        root_len: u64,
        root_marked: bool,
    ) -> Emitter<'f, 'p> {
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        b.seal_block(entry);
        let st = b.block_params(entry)[0];
        let sr = b.declare_var(types::I32);
        let data = b.declare_var(types::I32);
        let sole = b.declare_var(types::I64);
        let busy = b.declare_var(types::I32);
        let live = b.declare_var(types::I32);
        let reg = b.declare_var(types::I32);
        let sp = b.declare_var(types::I32);
        let base = b.declare_var(types::I64);
        let exit = b.create_block();
        let header = b.create_block();
        let ram_ptr = b
            .ins()
            .load(ptr, fixed(), st, offset_of!(State, ram) as i32);
        let q_ptr = b.ins().load(ptr, fixed(), st, offset_of!(State, q) as i32);
        let budget = b
            .ins()
            .load(types::I64, fixed(), st, offset_of!(State, budget) as i32);
        Emitter {
            b,
            ptr,
            st,
            ram_ptr,
            q_ptr,
            budget,
            turn,
            sr,
            data,
            sole,
            busy,
            live,
            reg,
            sp,
            base,
            pipe: PipeKnown::UNKNOWN,
            exit,
            header,
            root,
            root_len,
            root_marked,
            program,
            emitted: 0,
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

    fn set_field(&mut self, v: Value, offset: usize) {
        self.b.ins().store(mem(), v, self.st, offset as i32);
    }

    fn pointer(&mut self, offset: usize) -> Value {
        self.b.ins().load(self.ptr, fixed(), self.st, offset as i32)
    }

    fn c32(&mut self, v: u32) -> Value {
        self.b.ins().iconst(types::I32, i64::from(v as i32))
    }

    /// The 32-bit scalars of `State` held in variables for the call, with their offsets: loaded
    /// at the entry, stored at the exit.
    fn scalars(&self) -> [(Variable, usize); 6] {
        [
            (self.sr, offset_of!(State, sr)),
            (self.data, offset_of!(State, data)),
            (self.busy, offset_of!(State, busy)),
            (self.live, offset_of!(State, live)),
            (self.reg, offset_of!(State, reg)),
            (self.sp, offset_of!(State, sp)),
        ]
    }

    /// The whole function: entry loads, the loop header, the blocks, the exit block.
    fn function(mut self, words: &[Op], frontend: cranelift_codegen::isa::TargetFrontendConfig) {
        for (var, off) in self.scalars() {
            let v = self.field(types::I32, off);
            self.b.def_var(var, v);
        }
        let sole = self.field(types::I64, offset_of!(State, sole));
        self.b.def_var(self.sole, sole);
        let zero = self.b.ins().iconst(types::I64, 0);
        self.b.def_var(self.base, zero);
        self.b.ins().jump(self.header, &[]);
        self.b.switch_to_block(self.header);
        self.pipe = PipeKnown::UNKNOWN;
        self.path(words, 0, 0);

        // The exit: the scalars go back.
        let exit = self.exit;
        let outcome = self.b.append_block_param(exit, types::I64);
        let done = self.b.append_block_param(exit, types::I64);
        self.b.switch_to_block(exit);
        for (var, off) in self.scalars() {
            let v = self.b.use_var(var);
            self.set_field(v, off);
        }
        let v = self.b.use_var(self.sole);
        self.set_field(v, offset_of!(State, sole));
        self.set_field(done, offset_of!(State, done));
        self.b.ins().return_(&[outcome]);
        self.b.seal_all_blocks();
        self.b.finalize(frontend);
    }

    /// Leaves the function with `outcome` after `k` more words since the header.
    fn leave(&mut self, outcome: u64, k: u64) {
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        let code = self.b.ins().iconst(types::I64, outcome as i64);
        self.b
            .ins()
            .jump(self.exit, &[BlockArg::Value(code), BlockArg::Value(done)]);
    }

    /// Goes on at `next` after `k` words since the header: back to the header when `next` is
    /// the entry block and the budget holds it whole, into the block at `next` compiled here
    /// when there is room and the budget holds it, else back to the fast loop.
    fn transfer(&mut self, next: u16, k: u64, depth: u32) {
        if self.root_marked && next == self.root {
            // The fast loop records a marked word's events at its dispatch: the word runs once
            // a call (the loop records its leaving when the call went on past it).
            self.leave(LEFT | u64::from(next) << 16, k);
            return;
        }
        let base = self.b.use_var(self.base);
        let done = self.b.ins().iadd_imm_s(base, k as i64);
        let left = self.b.ins().isub(self.budget, done);
        if next == self.root {
            // Back to the entry block: again when the budget holds it whole.
            let whole = self.b.ins().icmp_imm_u(
                IntCC::UnsignedGreaterThanOrEqual,
                left,
                self.root_len as i64,
            );
            let again = self.b.create_block();
            let out = self.b.create_block();
            self.b.ins().brif(whole, again, &[], out, &[]);
            self.enter(again);
            self.b.def_var(self.base, done);
            self.b.ins().jump(self.header, &[]);
            self.enter(out);
            self.leave(LEFT | u64::from(next) << 16, k);
            return;
        }
        let inner = if depth < REGION_DEPTH && self.emitted < REGION_WORDS {
            inlinable(self.program, next).filter(|w| self.emitted + w.len() <= REGION_WORDS)
        } else {
            None
        };
        let Some(words) = inner else {
            self.leave(LEFT | u64::from(next) << 16, k);
            return;
        };
        let whole =
            self.b
                .ins()
                .icmp_imm_u(IntCC::UnsignedGreaterThanOrEqual, left, words.len() as i64);
        let go = self.b.create_block();
        let out = self.b.create_block();
        self.b.ins().brif(whole, go, &[], out, &[]);
        self.enter(out);
        self.leave(LEFT | u64::from(next) << 16, k);
        self.enter(go);
        self.path(&words, k, depth + 1);
    }

    /// Goes on at one of the targets of `case` (a value among the constants `targets`).
    fn transfer_cases(&mut self, case: Value, targets: &[u16], k: u64, depth: u32, strobe: bool) {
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
                self.go(t, k, depth, strobe);
            } else {
                self.go_when(next, t, k, depth, strobe);
            }
        }
    }

    /// Goes on at `t` ([`go`](Self::go)) when the run-time next address `next` is `t`; the code
    /// after this is the other case's.
    fn go_when(&mut self, next: Value, t: u16, k: u64, depth: u32, strobe: bool) {
        let is = self.b.ins().icmp_imm_u(IntCC::Equal, next, i64::from(t));
        let here = self.b.create_block();
        let other = self.b.create_block();
        self.b.ins().brif(is, here, &[], other, &[]);
        self.enter(here);
        self.go(t, k, depth, strobe);
        self.enter(other);
    }

    /// After a word that strobed, the fast loop takes over at `next` (it hands the event to
    /// the host); else [`transfer`](Self::transfer).
    fn go(&mut self, next: u16, k: u64, depth: u32, strobe: bool) {
        if strobe {
            self.leave(LEFT | STROBE | u64::from(next) << 16, k);
        } else {
            self.transfer(next, k, depth);
        }
    }

    /// One block's words from the current point, `k0` words after the header.
    fn path(&mut self, words: &[Op], k0: u64, depth: u32) {
        self.emitted += words.len();
        let (last, body) = words.split_last().unwrap_or_else(|| unreachable!());
        for (i, op) in body.iter().enumerate() {
            let sr = self.b.use_var(self.sr);
            if op.touches & extra::GUARD != 0 {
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
                self.transfer_cases(case, &targets, k0 + i as u64 + 1, depth, false);
                self.pipe = saved;
                self.enter(stay);
            } else {
                self.datapath(op, sr);
            }
        }
        let k = k0 + words.len() as u64;
        let sr = self.b.use_var(self.sr);
        let strobe = last.stb == isa::microword::Strobe::STEP;
        match last.exit {
            Exit::Static(next) => {
                self.datapath(last, sr);
                self.go(next, k, depth, strobe);
            }
            Exit::Choice(cases) => {
                let case = self.case(last, sr);
                self.datapath(last, sr);
                self.case_register(last, case);
                let targets = cases.map(|c| c as u16);
                self.transfer_cases(case, &targets, k, depth, strobe);
            }
            Exit::Sequencer => {
                let pass = self.pass(last, sr);
                self.datapath(last, sr);
                self.sequencer(last, pass, k, depth, strobe);
            }
        }
    }

    /// The Am2910 in full for a block's last word (`Core::sequence`) after its datapath, with
    /// `pass` its condition: Table I's action by case, each case with its action a constant.
    /// A case that would raise one of the data sheet's events (a push on the full stack, a pop
    /// or a read of the empty stack) goes back to the fast loop before the sequencer's edge:
    /// the loop runs it, counting the event.
    fn sequencer(&mut self, last: &Op, pass: Value, k: u64, depth: u32, strobe: bool) {
        let reg = self.b.use_var(self.reg);
        let zero = self.b.ins().icmp_imm_s(IntCC::Equal, reg, 0);
        let pass32 = self.b.ins().uextend(types::I32, pass);
        let pass2 = self.b.ins().ishl_imm_s(pass32, 1);
        let zero32 = self.b.ins().uextend(types::I32, zero);
        let index = self.b.ins().bor(pass2, zero32);
        // The distinct actions, each with the cases that take it.
        let mut actions: Vec<u8> = Vec::new();
        for &a in &last.actions {
            if !actions.contains(&a) {
                actions.push(a);
            }
        }
        let saved = self.pipe;
        for (n, &action) in actions.iter().enumerate() {
            self.pipe = saved;
            let here = self.b.create_block();
            if n + 1 < actions.len() {
                let other = self.b.create_block();
                let mut hit: Option<Value> = None;
                for (case, &a) in last.actions.iter().enumerate() {
                    if a == action {
                        let is = self.b.ins().icmp_imm_s(IntCC::Equal, index, case as i64);
                        hit = Some(match hit {
                            Some(h) => self.b.ins().bor(h, is),
                            None => is,
                        });
                    }
                }
                let hit = hit.unwrap_or_else(|| unreachable!("an action has a case"));
                self.b.ins().brif(hit, here, &[], other, &[]);
                self.enter(here);
                self.action(last, action, pass, k, depth, strobe);
                self.enter(other);
            } else {
                self.b.ins().jump(here, &[]);
                self.enter(here);
                self.action(last, action, pass, k, depth, strobe);
            }
        }
    }

    /// One Table I action (packed as in `exec`) of a block's last word.
    fn action(&mut self, last: &Op, action: u8, pass: Value, k: u64, depth: u32, strobe: bool) {
        let upc = (last.address + 1) & ADDRESS_MASK;
        let sp = self.b.use_var(self.sp);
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
        let reg = self.b.use_var(self.reg);
        let y: Result<u16, Value> = match action & 7 {
            Y_PC => Ok(upc),
            Y_D => Ok(last.seq_d),
            Y_R => Err(reg),
            Y_F => {
                let top = self.b.ins().iadd_imm_s(sp, -1);
                let top = self.b.ins().uextend(self.ptr, top);
                let at = self.b.ins().ishl_imm_s(top, 1);
                let at = self.b.ins().iadd(stack, at);
                let word = self.b.ins().load(types::I16, mem(), at, 0);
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
                self.b.ins().store(mem(), v, at, 0);
                self.b.def_var(self.sp, new);
            }
            ST_POP => {
                let new = self.b.ins().iadd_imm_s(sp, -1);
                self.b.def_var(self.sp, new);
            }
            ST_CLEAR => {
                let new = self.c32(0);
                self.b.def_var(self.sp, new);
            }
            _ => {}
        }
        match action >> 5 {
            crate::exec::REG_LOAD => {
                let v = self.c32(u32::from(last.seq_d));
                self.b.def_var(self.reg, v);
            }
            crate::exec::REG_DEC => {
                let dec = self.b.ins().iadd_imm_s(reg, -1);
                let dec = self.b.ins().band_imm_s(dec, i64::from(ADDRESS_MASK));
                self.b.def_var(self.reg, dec);
            }
            _ => {}
        }
        // The register's value as a next address is most often one the program loads it with
        // (a subroutine's address for JSRP, a loop's start for JRP): those go on in the code.
        let candidates = if action & 7 == Y_R && !strobe {
            self.program.register_loads.clone()
        } else {
            Vec::new()
        };
        match y {
            Ok(next) => self.go(next, k, depth, strobe),
            Err(next) if !candidates.is_empty() => {
                let saved = self.pipe;
                for &t in &candidates {
                    self.pipe = saved;
                    self.go_when(next, t, k, depth, strobe);
                }
                self.pipe = saved;
                self.leave_to(next, k, LEFT);
            }
            Err(next) => {
                let flags = if strobe { LEFT | STROBE } else { LEFT };
                self.leave_to(next, k, flags);
            }
        }
    }

    /// Leaves the function for a next address computed at run time, `k` words after the header.
    fn leave_to(&mut self, next: Value, k: u64, flags: u64) {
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
    fn pass(&mut self, op: &Op, sr: Value) -> Value {
        match op.cond_mode {
            COND_ALWAYS => self.b.ins().iconst(types::I8, 1),
            COND_STATUS => {
                let table = self.c32(u32::from(op.cond_table));
                let bits = self.b.ins().ushr(table, sr);
                let bit = self.b.ins().band_imm_s(bits, 1);
                self.b.ins().icmp_imm_s(IntCC::NotEqual, bit, 0)
            }
            _ => {
                let live = self.b.use_var(self.live);
                let bits = self.b.ins().ushr_imm_s(live, i64::from(op.cc as u16));
                let bit = self.b.ins().band_imm_s(bits, 1);
                self.b
                    .ins()
                    .icmp_imm_s(IntCC::Equal, bit, i64::from(op.live_pass))
            }
        }
    }

    /// A word's `Exit::Choice` case for the state before its edge (`Core::guard_case`).
    fn case(&mut self, op: &Op, sr: Value) -> Value {
        let Exit::Choice(cases) = op.exit else {
            unreachable!("a choice")
        };
        let pass = self.pass(op, sr);
        let reg = self.b.use_var(self.reg);
        let zero = self.b.ins().icmp_imm_s(IntCC::Equal, reg, 0);
        let [c0, c1, c2, c3] = cases.map(|c| self.c32(c));
        let fail = self.b.ins().select(zero, c1, c0);
        let passed = self.b.ins().select(zero, c3, c2);
        self.b.ins().select(pass, passed, fail)
    }

    /// The register action of a case, after the word's datapath.
    fn case_register(&mut self, op: &Op, case: Value) {
        let action = self.b.ins().ushr_imm_s(case, 16);
        let action = self.b.ins().band_imm_s(action, 3);
        let reg = self.b.use_var(self.reg);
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
        self.b.def_var(self.reg, r);
    }

    /// `Core::datapath` for one word: D, the Am2901, the status load, the table unit, the
    /// scratchpad write, the step former, TACK and the static register action. `sr` is the
    /// status register before the edge.
    fn datapath(&mut self, op: &Op, sr: Value) {
        let d = self.d_bus(op);
        let alu = self.am2901(op, d, sr);
        if op.touches & touch::STATUS != 0 {
            // `exec::pack_status`: each flag (0 or 1) at its bit.
            let at = |bit: u8| i64::from(bit.trailing_zeros());
            let c = self.b.ins().ishl_imm_s(alu.c, at(crate::exec::SR_C));
            let v = self.b.ins().ishl_imm_s(alu.v, at(crate::exec::SR_V));
            let n = self.b.ins().ishl_imm_s(alu.n, at(crate::exec::SR_N));
            let z = self.b.ins().ishl_imm_s(alu.z, at(crate::exec::SR_Z));
            let cv = self.b.ins().bor(c, v);
            let nz = self.b.ins().bor(n, z);
            let packed = self.b.ins().bor(cv, nz);
            self.b.def_var(self.sr, packed);
        }
        self.table(op);
        if op.touches & touch::SCRATCH_WRITE != 0 {
            let p = self.pointer(offset_of!(State, scratch));
            let addr = isa::machine::Scratchpad::address(op.imm) as i32;
            self.b.ins().store(mem(), alu.y, p, addr * 4);
        }
        if op.touches & touch::STEP_FORMER != 0 {
            self.step_former(op, &alu, sr);
        }
        if op.touches & touch::BOARD != 0 && op.ydst == YDest::TACK {
            let live = self.b.use_var(self.live);
            let cleared = self
                .b
                .ins()
                .band_imm_s(live, i64::from(!crate::fast::TICK_BIT));
            self.b.def_var(self.live, cleared);
        }
        if op.touches & (extra::REG_LOAD | extra::REG_DEC) != 0 {
            let r = if op.touches & extra::REG_LOAD != 0 {
                self.c32(u32::from(op.seq_d))
            } else {
                let reg = self.b.use_var(self.reg);
                let dec = self.b.ins().iadd_imm_s(reg, -1);
                self.b.ins().band_imm_s(dec, i64::from(ADDRESS_MASK))
            };
            self.b.def_var(self.reg, r);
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
                    self.b.ins().load(types::I32, fixed(), p, (j * 4) as i32)
                }
                None => self.c32(0),
            },
            DSource::STEPS => self.field(types::I32, offset_of!(State, latch_word)),
            DSource::SCR => {
                let p = self.pointer(offset_of!(State, scratch));
                let addr = isa::machine::Scratchpad::address(op.imm) as i32;
                self.b.ins().load(types::I32, mem(), p, addr * 4)
            }
            _ => self.c32(op.d_const),
        }
    }

    /// A constant mask applied with `and`, folded when it is 0 or all ones.
    fn and_c(&mut self, v: Value, m: u32) -> Value {
        match m {
            0 => self.c32(0),
            u32::MAX => v,
            _ => self.b.ins().band_imm_s(v, i64::from(m as i32)),
        }
    }

    fn xor_c(&mut self, v: Value, m: u32) -> Value {
        match m {
            0 => v,
            u32::MAX => self.b.ins().bnot(v),
            _ => self.b.ins().bxor_imm_s(v, i64::from(m as i32)),
        }
    }

    /// The Am2901 word, 32 bits: `FastAlu::evaluate_in` and `clock_in` with the control a
    /// constant, and `kernel`'s shift linkage (`step::shift_inputs`).
    fn am2901(&mut self, op: &Op, d: Value, sr: Value) -> AluValues {
        let ctl = op.ctl;
        let a = self.reg_value(ctl.a_index());
        let b = self.reg_value(ctl.b_index());
        let q = self.b.ins().load(types::I32, mem(), self.q_ptr, 0);
        let zero = self.c32(0);
        // Where R and S come from: `Source::select` on one-hot words, as `SOURCE_MASKS` does.
        let (r_sel, s_sel) = ctl.src.select(1, 2, 4, 8);
        let r_raw = match r_sel {
            1 => a,
            8 => d,
            _ => zero,
        };
        let s_raw = match s_sel {
            1 => a,
            2 => b,
            4 => q,
            _ => zero,
        };
        let row = function_row(ctl.func);
        let r = self.xor_c(r_raw, row.r_invert);
        let s = self.xor_c(s_raw, row.s_invert);

        // Cn: `StatusRegister::carry_in` by the status carry (`Op::cn_table`).
        let carry = self.b.ins().band_imm_s(sr, i64::from(crate::exec::SR_C));
        let table = self.c32(u32::from(op.cn_table));
        let cn = self.b.ins().ushr(table, carry);
        let cn = self.b.ins().band_imm_s(cn, 1);
        let carry_in = if row.invert_carry {
            self.b.ins().bxor_imm_s(cn, 1)
        } else {
            cn
        };
        let r64 = self.b.ins().uextend(types::I64, r);
        let s64 = self.b.ins().uextend(types::I64, s);
        let c64 = self.b.ins().uextend(types::I64, carry_in);
        let sum = self.b.ins().iadd(r64, s64);
        let sum = self.b.ins().iadd(sum, c64);
        let carry_out = self.b.ins().ushr_imm_s(sum, 32);
        let carry_out = self.b.ins().ireduce(types::I32, carry_out);
        let carry_out = self.b.ins().band_imm_s(carry_out, 1);
        let sum32 = self.b.ins().ireduce(types::I32, sum);
        let rs = self.b.ins().bxor(r, s);
        let rss = self.b.ins().bxor(rs, sum32);
        let carry_into_msb = self.b.ins().ushr_imm_s(rss, 31);

        let sum_part = self.and_c(sum32, row.take_sum);
        let xor_part = self.and_c(rs, row.take_xor);
        let rands = self.b.ins().band(r, s);
        let and_part = self.and_c(rands, row.take_and);
        let logic = self.b.ins().bor(xor_part, and_part);
        let logic = self.xor_c(logic, row.flip);
        let f = self.b.ins().bor(sum_part, logic);

        let (c, v) = if row.logic {
            // C = V = (F differs from all ones (OR) or zero (AND, NOTRS)) or Cn.
            let full = self.c32(row.logic_f_full);
            let differs = self.b.ins().icmp(IntCC::NotEqual, f, full);
            let differs = self.b.ins().uextend(types::I32, differs);
            let lc = self.b.ins().bor(differs, cn);
            (lc, lc)
        } else {
            let c = if row.invert_carry {
                self.b.ins().bxor_imm_s(carry_out, 1)
            } else {
                carry_out
            };
            let v = self.b.ins().bxor(carry_out, carry_into_msb);
            (c, v)
        };
        let n = self.b.ins().ushr_imm_s(f, 31);
        let z = self.b.ins().icmp_imm_s(IntCC::Equal, f, 0);
        let z = self.b.ins().uextend(types::I32, z);
        let y = if ctl.dst.y_is_ram_a() { a } else { f };

        // The edge.
        let dst = ctl.dst;
        let down = matches!(dst, Destination::RAMQD | Destination::RAMD);
        let shifts = down || matches!(dst, Destination::RAMQU | Destination::RAMU);
        let (ram_in, q_in) = if shifts {
            let sign = self.b.ins().bxor(n, v);
            let c_sr = carry;
            self.linkage(op.shift, down, f, q, sign, c_sr)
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
        AluValues { y, c, v, n, z }
    }

    /// The register's value (RAM word `r`).
    fn reg_value(&mut self, r: usize) -> Value {
        self.b
            .ins()
            .load(types::I32, mem(), self.ram_ptr, (r * 4) as i32)
    }

    fn set_ram(&mut self, r: usize, v: Value) {
        self.b.ins().store(mem(), v, self.ram_ptr, (r * 4) as i32);
    }

    fn set_q(&mut self, v: Value) {
        self.b.ins().store(mem(), v, self.q_ptr, 0);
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
            let sockets = self.pointer(offset_of!(State, sockets));
            let socket = self.b.ins().load(
                self.ptr,
                fixed(),
                sockets,
                i32::from(op.tab & 15) * self.ptr.bytes() as i32,
            );
            let index64 = self.b.ins().uextend(self.ptr, index);
            let at = self.b.ins().ishl_imm_s(index64, 2);
            let at = self.b.ins().iadd(socket, at);
            let word = self.b.ins().load(types::I32, fixed(), at, 0);
            // `Stage::read(tab, index, word)`.
            let word64 = self.b.ins().uextend(types::I64, word);
            let word64 = self
                .b
                .ins()
                .ishl_imm_s(word64, i64::from(Stage::WORD_SHIFT));
            let address = self.b.ins().band_imm_s(index, i64::from(Stage::INDEX_MASK));
            let address = self.b.ins().uextend(types::I64, address);
            let stage = self.b.ins().bor(word64, address);
            let stage = self
                .b
                .ins()
                .bor_imm_s(stage, i64::from(op.tab & 15) << Stage::TAB_SHIFT);
            self.b.def_var(self.sole, stage);
            let busy = self.c32(1);
            self.b.def_var(self.busy, busy);
            self.pipe = PipeKnown {
                busy: Some(1),
                lookup: true,
            };
        } else {
            match self.pipe.busy {
                Some(0) => {}
                Some(n) => {
                    self.load_data(self.pipe.lookup);
                    let busy = self.c32(n - 1);
                    self.b.def_var(self.busy, busy);
                    self.pipe.busy = Some(n - 1);
                }
                None => {
                    // Busy or not, as the call found the pipeline.
                    let busy = self.b.use_var(self.busy);
                    let is_busy = self.b.ins().icmp_imm_s(IntCC::NotEqual, busy, 0);
                    let sole = self.b.use_var(self.sole);
                    let tab = self.b.ins().ushr_imm_s(sole, i64::from(Stage::TAB_SHIFT));
                    let tab = self.b.ins().band_imm_s(tab, 15);
                    let has = self.b.ins().icmp_imm_s(IntCC::NotEqual, tab, 0);
                    let load = self.b.ins().band(is_busy, has);
                    let word = self.b.ins().ushr_imm_s(sole, i64::from(Stage::WORD_SHIFT));
                    let word = self.b.ins().ireduce(types::I32, word);
                    let data = self.b.use_var(self.data);
                    let data = self.b.ins().select(load, word, data);
                    self.b.def_var(self.data, data);
                    let is_busy32 = self.b.ins().uextend(types::I32, is_busy);
                    let busy = self.b.ins().isub(busy, is_busy32);
                    self.b.def_var(self.busy, busy);
                }
            }
        }
    }

    /// The data register loads the stage's word (`Stage::load`; no stage in a block faults):
    /// unconditionally when the stage is known to hold a lookup, else when it does.
    fn load_data(&mut self, known_lookup: bool) {
        let sole = self.b.use_var(self.sole);
        let word = self.b.ins().ushr_imm_s(sole, i64::from(Stage::WORD_SHIFT));
        let word = self.b.ins().ireduce(types::I32, word);
        if known_lookup {
            self.b.def_var(self.data, word);
        } else {
            let tab = self.b.ins().ushr_imm_s(sole, i64::from(Stage::TAB_SHIFT));
            let tab = self.b.ins().band_imm_s(tab, 15);
            let data = self.b.use_var(self.data);
            let data = self.b.ins().select(tab, word, data);
            self.b.def_var(self.data, data);
        }
    }

    /// `fast::table_index`: `P + s Q + K + offset`, reduced modulo the turn.
    fn index(&mut self, op: &Op) -> Value {
        let sums = self.pointer(offset_of!(State, sums));
        // An index adder operand: `sums[sel]`, where `sums[0]` (ZERO) is 0.
        let mut operand = |sel: usize| {
            if sel == 0 {
                self.c32(0)
            } else {
                self.b
                    .ins()
                    .load(types::I32, fixed(), sums, (sel * 4) as i32)
            }
        };
        let p = operand(op.tp as usize & 15);
        let q = operand(op.tq as usize & 15);
        let q = if op.index_negate != 0 {
            self.b.ins().ineg(q)
        } else {
            q
        };
        let tk = usize::from(op.tk) & (isa::machine::KREGS - 1);
        let kp = self.pointer(offset_of!(State, k));
        let k = self.b.ins().load(types::I32, fixed(), kp, (tk * 4) as i32);
        let v = self.b.ins().iadd(p, q);
        let v = self.b.ins().iadd(v, k);
        let v = self
            .b
            .ins()
            .iadd_imm_s(v, i64::from(op.index_offset as i32));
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
    fn step_former(&mut self, op: &Op, alu: &AluValues, sr: Value) {
        let j = i32::from(op.step_joint);
        let n = alu.n;
        let z = self.b.ins().ishl_imm_s(alu.z, 1);
        let err_index = self.b.ins().bor(n, z);
        if op.step_err.iter().any(|&e| e != STEP_KEEP) {
            let p = self.pointer(offset_of!(State, err));
            let old = self.b.ins().load(types::I8, mem(), p, j);
            let v = self.pick(&op.step_err, err_index, old);
            self.b.ins().store(mem(), v, p, j);
        }
        if op.step_lever.iter().any(|&e| e != STEP_KEEP) {
            let cond = if op.cond_mode == COND_ALWAYS {
                self.c32(0)
            } else {
                let c = self.pass(op, sr);
                self.b.ins().uextend(types::I32, c)
            };
            let cond = self.b.ins().ishl_imm_s(cond, 1);
            let lever_index = self.b.ins().bor(n, cond);
            let p = self.pointer(offset_of!(State, lever));
            let old = self.b.ins().load(types::I8, mem(), p, j);
            let v = self.pick(&op.step_lever, lever_index, old);
            self.b.ins().store(mem(), v, p, j);
        }
    }

    /// `table[index]` (index 0..4, i32) as an i8, `old` where the entry is [`STEP_KEEP`].
    fn pick(&mut self, table: &[i8; 4], index: Value, old: Value) -> Value {
        let entries = table.map(|e| {
            if e == STEP_KEEP {
                old
            } else {
                self.b.ins().iconst(types::I8, i64::from(e))
            }
        });
        let bit0 = self.b.ins().band_imm_s(index, 1);
        let bit1 = self.b.ins().band_imm_s(index, 2);
        let low = self.b.ins().select(bit0, entries[1], entries[0]);
        let high = self.b.ins().select(bit0, entries[3], entries[2]);
        self.b.ins().select(bit1, high, low)
    }
}

/// The block at `address` as the fast loop would compile it, when it may follow another in a
/// function: not a marked or idle word (those are blocks of their own for the loop's checks).
fn inlinable(program: &Program<'_>, address: u16) -> Option<Vec<Op>> {
    let words = crate::block::compile(program.ops, address, |tab| {
        program.loaded[usize::from(tab & 15)]
    })?;
    let first = words.first()?;
    let last = words.last()?;
    if first.touches & touch::MARK != 0 || last.touches & extra::IDLE != 0 {
        return None;
    }
    Some(words)
}

/// The outputs of one Am2901 word that the rest of the word reads (each flag 0 or 1, i32).
struct AluValues {
    y: Value,
    c: Value,
    v: Value,
    n: Value,
    z: Value,
}

/// A machine's JIT, or none (off, or a configuration it does not compile). A clone of a machine
/// gets a JIT of its own, empty: it finds the program's shared code as any machine does.
pub(crate) struct Slot {
    jit: Option<Box<Jit>>,
    turn: u32,
    threshold: u32,
}

impl Slot {
    /// A JIT when `on` (and the host has a backend).
    pub(crate) fn new(on: bool, turn: u32, threshold: u32) -> Slot {
        Slot {
            jit: if on {
                Jit::new(turn, threshold.max(1)).map(Box::new)
            } else {
                None
            },
            turn,
            threshold,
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
        Slot::new(self.jit.is_some(), self.turn, self.threshold)
    }
}

impl core::fmt::Debug for Slot {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Slot").field("jit", &self.jit).finish()
    }
}
