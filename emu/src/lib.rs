//! The cycle-exact emulator of the Am2901/Am2910 interpolator machine.
//!
//! One microword executes per cycle, with no exceptions; every count in a trace or report is a
//! count of machine cycles. The crate keeps the layers apart: the machine state ([`Machine`]),
//! the one-cycle step (the full step and the fast loop, both private, both checked against the
//! plain [`reference::Reference`]), the timing ([`run`](Machine::run) with [`RunLimits`]),
//! traces ([`trace`]: text, JSON lines, VCD) as observers ([`Observer`]) and cycle reports
//! ([`report`]). The only decoding of microwords goes through `isa::microword`.
//!
//! # One cycle
//!
//! In cycle *n* the pipeline register holds word *n*. From the state before the edge,
//! combinationally:
//!
//! 1. The D bus, by `dsrc`: IMM is `imm` sign-extended to 32 bits; IMMH is `imm << 16`; TAB the
//!    table unit's data register; MBOX the mailbox head (0 when empty, a fault in strict mode);
//!    ANG the counter of joint `stj`, zero-extended; STEPS the step latch
//!    (`StepFormer::latch_word`); ZERO 0; SCR the scratchpad word at `imm` bits 7..0. Masked to
//!    the datapath.
//! 2. The Am2901 word (`MachineConfig::datapath_bits`, 32 = eight slices) evaluates src, alu,
//!    dst, a, b with D and Cn = `StatusRegister::carry_in(cin)`: Y, F, C, V, N, Z and the
//!    word-end shift pins.
//! 3. The condition: `isa::machine::condition(cc, pol, status, live)` where the live inputs are
//!    the angle unit's comparators, the timer's tick flip-flop, the mailbox's ready and the host's
//!    stop request, all as of the start of the cycle. ALWAYS drives the Am2910's /CCEN high;
//!    otherwise /CCEN is low and CC is high when the test fails.
//! 4. The Am2910 executes `seq` with D = `ba` under /PL, the mailbox head's bits 11..0 under
//!    /MAP (JMAP; 0 when empty), `MachineConfig::vector` under /VECT; /RLD low when `rld=LOAD`;
//!    CI = 1. Its Y is the next microaddress.
//!
//! At the rising edge, all at once, in this order where one block feeds the next:
//!
//! 5. The Am2901 clocks RAM\[B\] and Q. For shift destinations the open ends get
//!    `linkage_inputs(shift, down, F0, Fmsb, Q0, Qmsb, Fmsb ^ OVR, status C)` (down for RAMD and
//!    RAMQD, up for RAMU and RAMQU).
//! 6. The status register loads C, V, N, Z when `sl=LOAD`.
//! 7. The Am2910 clocks; the pipeline register loads the word at Y.
//! 8. The table unit clocks, with a lookup when `tab != 0` at
//!    `AngleUnit::index(tp, tq, ts, tk, tc)` of the counters before the edge: a lookup started by
//!    word *n* is on the D bus for `dsrc=TAB` in word *n* + latency (2 by default). An empty
//!    socket is a machine fault.
//! 9. The timer clocks: loads the period Y when `ydst=TIMER`, clears its tick when `ydst=TACK`.
//! 10. The mailbox pops its head when `dsrc=MBOX`.
//! 11. The Y-bus destination: KREG loads `K[tk]`, ANG the counter of `stj`, LIMLO and LIMHI
//!     the limits of `stj` (Y as signed), OUT the host output port, FAULT the fault register
//!     (non-zero holds motion), SCR the scratchpad word at `imm` bits 7..0 (a read of the same
//!     word in the same cycle saw the old value), HALT stops the machine after this edge.
//! 12. The step former clocks `stj`'s error and lever latches from this cycle's N and Z and the
//!     condition (false for ALWAYS); then, when `stb=STEP`, the strobe (held, all zero, while the
//!     fault register is non-zero, including a value written by this same word) sets the step
//!     latch and the angle counters count the steps (modulo a turn, after an ANG load by the same
//!     word); the host gets a step event.
//!
//! Power-on: the Am2910 and every block reset, the pipeline register holds word 0 and the uPC
//! is 1, as if a JZ had executed.
//!
//! # Stops and faults
//!
//! A run ([`Machine::run`]) stops at a halt (after the HALT word's edge), at the cycle limit, at a
//! breakpoint (before the word executes), at a pause asked by the host or an observer, or at a
//! machine fault: the fetch of an unprogrammed word (found before it executes, so the cycle count
//! is that of the edge that fetched it; a HALT word's own fetch of the next word is not checked,
//! since that word never executes), an empty table socket, and in strict mode the Am2910's push
//! on a full stack, pop from an empty stack, return through the empty stack, and reads of the
//! empty mailbox. Without strict mode those are counted ([`EventCounts`]) and the machine goes on
//! as the data sheet says.

pub mod bench;
mod block;
pub mod builder;
mod exec;
mod fast;
pub mod host;
#[allow(unsafe_code)]
mod jit;
mod kernel;
#[allow(unsafe_code)]
mod lanes;
pub mod load;
mod machine;
pub mod mark;
pub mod observe;
mod pipe;
pub mod program;
pub mod reference;
pub mod report;
mod run;
mod step;
pub mod trace;

pub use host::{Flow, Host, HostPort, Recorder, StepEvent};
pub use machine::{
    ArchState, ConfigError, DEFAULT_JIT_THRESHOLD, EventCounts, Fault, JitStats, Machine, Options,
    SequencerState, Stop, StopReason, TableMessage, check_config,
};
pub use mark::{MarkEvent, MarkKind};
pub use observe::{CycleInfo, Interest, Observer, Observers};
pub use program::Program;
pub use run::RunLimits;
