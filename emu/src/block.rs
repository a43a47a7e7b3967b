//! Blocks for the fast loop: runs of fast words whose next address does not depend on the
//! machine state, or depends on it only through the condition and the register with the stack
//! held (a guard: CJP, RPCT, ...), ending at the first word whose next address comes from the
//! stack or the register (or before a word the fast loop cannot run, a marked or idle word, after
//! a strobe, at [`MAX_BLOCK`]), compiled once per entry address.
//!
//! At a guard the block goes on along one successor ([`likely`]: the fall-through); the fast
//! loop evaluates the guard's case at its word, from the status register before its edge, the
//! live inputs and the register, and leaves the block right after that word's edge when the
//! case goes elsewhere ([`FOLLOW`] marks the cases that stay).
//!
//! A block costs one dispatch, one budget test and one Am2910 evaluation for all its words, and
//! a status load that a later word of the same block overwrites before anything reads the status
//! register is dropped, so its word runs a kernel without flags. Both are exact: the words still
//! execute one by one, each at its own clock edge, and the tests compare the fast loop with the
//! full step and the reference model cycle by cycle on random programs.
//!
//! The status register is live after every guard (the block may end there), so a status load
//! is dropped only when a later word overwrites it before any read and any guard.
//!
//! A block is only entered whole (the budget must cover it; a guard may leave it earlier), and only where no table lookup in
//! it can fault: its words use loaded sockets (the index is taken modulo the table length, so a
//! loaded socket never faults), and no faulting lookup is still in the table pipeline. The only
//! fault left is the Am2910's in strict mode, at the last word, after every earlier edge.

use crate::exec::{COND_ALWAYS, COND_STATUS, Op, ST_HOLD, Y_D, Y_PC, Y_ZERO, touch};
use isa::am2901::Destination;
use isa::am2910::ADDRESS_MASK;
use isa::microword::{Linkage, MICROSTORE_WORDS};

/// The longest block: bounds the compile work and the memory of the block cache (48: the
/// precision profile's tracking body, 33 words from its limit test to its strobing return, fits).
pub(crate) const MAX_BLOCK: usize = 48;

/// Flag bits a block adds to its copies of the words ([`Op::touches`]).
pub(crate) mod extra {
    /// The word loads the Am2910 register from its D (`rld=LOAD` or Table I's load).
    pub const REG_LOAD: u16 = 1 << 14;
    /// The word decrements the Am2910 register.
    pub const REG_DEC: u16 = 1 << 15;
    /// An idle word (see [`super::idles`]): a block of its own, which the fast loop
    /// fast-forwards once the word has looped on itself long enough.
    pub const IDLE: u16 = 1 << 13;
    /// A guard (see [`super::Exit::Choice`]): a word inside a block (never its last, so the bit
    /// is [`IDLE`]'s, which only a block's last word carries) whose next address depends on
    /// the state; the block follows one of its successors, and the fast loop leaves the block
    /// after the word when it goes elsewhere.
    pub const GUARD: u16 = IDLE;
    /// A word of a block with none of these runs only its kernel (and its status load): no D
    /// from a block, no scratchpad write, lookup, step former, register action or guard.
    pub const PLAIN_MASK: u16 = GUARD
        | REG_LOAD
        | REG_DEC
        | super::touch::D_BLOCK
        | super::touch::SCRATCH_WRITE
        | super::touch::TABLE
        | super::touch::STEP_FORMER
        | super::touch::BOARD;
}

/// How a block's last word picks the next address.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Exit {
    /// Static: the block stopped before a word the fast loop cannot run, or at [`MAX_BLOCK`]
    /// (the register action is in the word's flags, as for every word of the body).
    Static(u16),
    /// Table I gives a static action for every case the word can see: by
    /// `pass * 2 + register_zero`, the next address in bits 15..0 and the register action
    /// (`REG_HOLD`, `REG_LOAD`, `REG_DEC` of `exec`) in bits 17..16. On a guard (a word inside
    /// the block, [`extra::GUARD`]) bit 31 ([`FOLLOW`]) marks the cases that go on to the
    /// block's next word; the others leave the block after the word.
    Choice([u32; 4]),
    /// The Am2910 in full (stack actions, Y from the register or the stack).
    Sequencer,
}

/// The bit of a guard's [`Exit::Choice`] case that stays in the block.
pub(crate) const FOLLOW: u32 = 1 << 31;

/// A compiled block: the words in execution order, with the block's kernels and flags; the last
/// one carries the block's [`Exit`].
pub(crate) type Block = Vec<Op>;

/// The next address and register action of one Table I action packed as in `exec`, when it holds
/// the stack and takes Y from uPC, D or zero.
fn static_action(op: &Op, action: u8, address: u16) -> Option<(u16, u8)> {
    if (action >> 3) & 3 != ST_HOLD {
        return None;
    }
    let next = match action & 7 {
        Y_PC => (address + 1) & ADDRESS_MASK,
        Y_D => op.seq_d,
        Y_ZERO => 0,
        _ => return None,
    };
    Some((next, action >> 5))
}

/// The exit of a word whose next address depends on the state.
fn dynamic_exit(op: &Op, address: u16) -> Exit {
    let mut cases = [0; 4];
    for (case, slot) in cases.iter_mut().enumerate() {
        // ALWAYS passes: the failing cases never happen; they copy the passing ones.
        let seen = if op.cond_mode == COND_ALWAYS {
            case | 2
        } else {
            case
        };
        match static_action(op, op.actions[seen], address) {
            Some((next, reg)) => *slot = u32::from(next) | u32::from(reg) << 16,
            None => return Exit::Sequencer,
        }
    }
    Exit::Choice(cases)
}

/// The next address of a word when it does not depend on the state: the Am2910 action is the
/// same for every condition result the word can see and every register value, holds the stack,
/// and takes Y from uPC, D or zero. Returns the next address and the register action's flag.
fn static_next(op: &Op, address: u16) -> Option<(u16, u16)> {
    let cases: &[usize] = if op.cond_mode == COND_ALWAYS {
        &[2, 3]
    } else {
        &[0, 1, 2, 3]
    };
    let action = op.actions[cases[0]];
    if cases.iter().any(|&c| op.actions[c] != action) {
        return None;
    }
    let (next, reg) = static_action(op, action, address)?;
    let reg = match reg {
        crate::exec::REG_LOAD => extra::REG_LOAD,
        crate::exec::REG_DEC => extra::REG_DEC,
        _ => 0,
    };
    Some((next, reg))
}

/// The successor a block follows past a guard: the fall-through, else the first case's. The
/// microprograms branch off to their rare cases (a fault, a limit: `seq=CJP cc=LT
/// ba=fault_lost`, `cc=LIMIT`) and wait on live inputs in idle words, which are blocks of their
/// own; their handlers sit at lower addresses as often as at higher ones, so the direction of a
/// branch says nothing.
fn likely(cases: &[u32; 4], address: u16) -> u16 {
    let fall = (address + 1) & ADDRESS_MASK;
    if cases.iter().any(|&c| c as u16 == fall) {
        fall
    } else {
        cases[0] as u16
    }
}

/// Whether a word reads the status register (conservatively): a status condition, a carry-in
/// from the status carry, or the CY shift linkage.
fn reads_status(op: &Op) -> bool {
    let cn_from_carry = op.cn_table == 0b01 || op.cn_table == 0b10;
    op.cond_mode == COND_STATUS
        || cn_from_carry
        || (op.touches & touch::SHIFT != 0 && op.shift == Linkage::CY)
}

/// Whether a word is idle: once it loops on itself, every further cycle of it leaves the machine
/// as it found it, so the fast loop may skip them to the end of its budget (where the timer is
/// about to tick, an observer wants a cycle, or the run ends).
///
/// Its next address is itself for some condition result and register, by an action that holds
/// the stack and does not count the register down; the condition reads no status (ALWAYS or a
/// live input: the live inputs do not change in a fast stretch); the Am2901 writes neither RAM
/// nor Q (`dst=NOP`); no scratchpad write, no step former; a status load only when the word reads
/// no status (else the flags could feed back through the carry and alternate). Its D is then the
/// same every cycle once the table pipeline has settled (the word's own lookup, the same every
/// cycle since the counters and K registers do not change, fills it in `latency` edges, or the
/// pipeline drains in fewer), so after `latency + 1` executions in a row the whole state is a
/// fixed point of the word: the status register, the data register and every stage repeat, the
/// Am2910's uPC and register hold.
pub(crate) fn idles(op: &Op, address: u16, exit: &Exit, reg: u16) -> bool {
    let loops = match *exit {
        Exit::Static(next) => next == address && reg & extra::REG_DEC == 0,
        Exit::Choice(cases) => {
            let to_self = |c: u32| c as u16 == address;
            cases.iter().any(|&c| to_self(c))
                && cases
                    .iter()
                    .all(|&c| !to_self(c) || (c >> 16) as u8 != crate::exec::REG_DEC)
        }
        Exit::Sequencer => false,
    };
    loops
        && op.cond_mode != COND_STATUS
        && op.ctl.dst == Destination::NOP
        && op.touches & (touch::SCRATCH_WRITE | touch::STEP_FORMER | touch::BOARD) == 0
        && !(op.touches & touch::STATUS != 0 && reads_status(op))
}

/// Compiles the block at `start`, or `None` when its first word cannot be in one (not a fast
/// word, or a lookup in an empty socket). `loaded(tab)` says whether table `tab` is plugged in.
pub(crate) fn compile(
    ops: &[Op; MICROSTORE_WORDS],
    start: u16,
    loaded: impl Fn(u8) -> bool,
) -> Option<Block> {
    let mut words: Vec<Op> = Vec::new();
    // Each word's exit: the last one's is the block's, a `Choice` before it makes a guard.
    let mut exits: Vec<Exit> = Vec::new();
    let mut address = start;
    loop {
        let op = ops[usize::from(address) & (MICROSTORE_WORDS - 1)];
        if op.touches & touch::NOT_FAST != 0 || (op.tab != 0 && !loaded(op.tab)) {
            break;
        }
        let mut op = op;
        op.address = address;
        let (word_exit, reg) = match static_next(&op, address) {
            Some((next, reg)) => (Exit::Static(next), reg),
            None => (dynamic_exit(&op, address), 0),
        };
        // A marked or idle word runs as a block of its own: the fast loop checks marks and
        // idling per dispatch only.
        let idle = idles(&op, address, &word_exit, reg);
        let alone = idle || op.touches & touch::MARK != 0;
        if alone && !words.is_empty() {
            break;
        }
        op.touches |= reg;
        if idle {
            op.touches |= extra::IDLE;
        }
        words.push(op);
        exits.push(word_exit);
        // A strobe ends the block: the fast loop hands its event to the host after the block,
        // and the words after it see the counters it moved (the angle sums, the conditions).
        let strobes = op.stb == isa::microword::Strobe::STEP;
        if alone || strobes || words.len() >= MAX_BLOCK {
            break;
        }
        match word_exit {
            Exit::Static(next) => address = next,
            // A guard: the block goes on along the likely successor.
            Exit::Choice(cases) => address = likely(&cases, address),
            Exit::Sequencer => break,
        }
    }
    let exit = exits.pop()?;
    // The guards: every `Choice` before the last word, its cases to the next word followed.
    for (i, word_exit) in exits.iter().enumerate() {
        if let Exit::Choice(mut cases) = *word_exit {
            let next = words[i + 1].address;
            for case in &mut cases {
                if *case as u16 == next {
                    *case |= FOLLOW;
                }
            }
            words[i].exit = Exit::Choice(cases);
            words[i].touches |= extra::GUARD;
        }
    }
    // Status liveness, backwards from the end of the block (where it is live, as after every
    // guard: the block may end there).
    let mut live = true;
    for op in words.iter_mut().rev() {
        if op.touches & extra::GUARD != 0 {
            live = true;
        }
        let writes = op.touches & touch::STATUS != 0;
        if writes && !live {
            op.touches &= !touch::STATUS;
        }
        let flags = op.touches & (touch::STATUS | touch::STEP_FORMER | touch::SHIFT_SIGN) != 0;
        op.kernel = crate::kernel::kernel_for(&op.ctl, flags, op.wide);
        live = reads_status(op) || (live && !writes);
    }
    if let Some(last) = words.last_mut() {
        last.exit = exit;
    }
    Some(words)
}
