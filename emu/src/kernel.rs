//! The Am2901 word for the fast loop: `isa`'s [`FastAlu`] called with its control fixed at
//! compile time. One function per source, function, destination, "flags wanted" and width (any,
//! or 32 bits through `FastAlu::evaluate_bits::<32>`; 2048 in all), picked per word at load:
//! the compiler folds `FastAlu`'s selection masks for the constant control, the 32-bit board's
//! mask, carry-out bit and MSB, and drops the flags where nothing reads them, so a word costs
//! what it does.

use crate::exec::{Op, SR_C, SR_N, SR_V, SR_Z};
use crate::step::shift_inputs;
use isa::am2901::{AluControl, Destination, FastAlu, Function, ShiftInputs, Source};

/// One cycle of the Am2901 (evaluate, shift linkage, clock) for a word, with the status register
/// `sr` in the packed form of `exec` (its carry feeds Cn through the word's `cin` and the CY
/// linkage). Returns Y in the low 32 bits and, when the kernel was chosen with flags, this
/// cycle's C, V, N, Z packed the same way in bits 32..35 (else 0): two registers, no memory.
pub(crate) type Kernel = fn(&mut FastAlu, &Op, u32, u8) -> u64;

fn kernel<const SRC: u8, const FUNC: u8, const DST: u8, const FLAGS: bool, const WIDE: bool>(
    alu: &mut FastAlu,
    op: &Op,
    d: u32,
    sr: u8,
) -> u64 {
    let dst = Destination::from_code(DST);
    let ctl = AluControl::new(
        Source::from_code(SRC),
        Function::from_code(FUNC),
        dst,
        op.ctl.a,
        op.ctl.b,
    );
    let carry = sr & SR_C != 0;
    let cn = (op.cn_table >> u8::from(carry)) & 1 != 0;
    // The 32-bit board's kernels have the width folded in too.
    let out = if WIDE {
        alu.evaluate_bits::<32>(&ctl, d, cn)
    } else {
        alu.evaluate(&ctl, d, cn)
    };
    let shift_in = if matches!(
        dst,
        Destination::RAMQD | Destination::RAMD | Destination::RAMQU | Destination::RAMU
    ) {
        shift_inputs(
            dst,
            op.shift,
            out.f,
            alu.q(),
            if WIDE { 31 } else { alu.width().msb() },
            out.flags.n ^ out.flags.v,
            carry,
        )
    } else {
        ShiftInputs::LOW
    };
    if WIDE {
        alu.clock_bits::<32>(&ctl, &out, shift_in);
    } else {
        alu.clock(&ctl, &out, shift_in);
    }
    let y = u64::from(out.y);
    if FLAGS {
        let f = out.flags;
        let packed = (u8::from(f.c) * SR_C)
            | (u8::from(f.v) * SR_V)
            | (u8::from(f.n) * SR_N)
            | (u8::from(f.z) * SR_Z);
        y | u64::from(packed) << 32
    } else {
        y
    }
}

macro_rules! by_flags {
    ($w:literal, $s:literal, $f:literal, $d:literal) => {
        [
            kernel::<$s, $f, $d, false, $w> as Kernel,
            kernel::<$s, $f, $d, true, $w> as Kernel,
        ]
    };
}
macro_rules! by_dst {
    ($w:literal, $s:literal, $f:literal) => {
        [
            by_flags!($w, $s, $f, 0),
            by_flags!($w, $s, $f, 1),
            by_flags!($w, $s, $f, 2),
            by_flags!($w, $s, $f, 3),
            by_flags!($w, $s, $f, 4),
            by_flags!($w, $s, $f, 5),
            by_flags!($w, $s, $f, 6),
            by_flags!($w, $s, $f, 7),
        ]
    };
}
macro_rules! by_func {
    ($w:literal, $s:literal) => {
        [
            by_dst!($w, $s, 0),
            by_dst!($w, $s, 1),
            by_dst!($w, $s, 2),
            by_dst!($w, $s, 3),
            by_dst!($w, $s, 4),
            by_dst!($w, $s, 5),
            by_dst!($w, $s, 6),
            by_dst!($w, $s, 7),
        ]
    };
}
macro_rules! by_src {
    ($w:literal) => {
        [
            by_func!($w, 0),
            by_func!($w, 1),
            by_func!($w, 2),
            by_func!($w, 3),
            by_func!($w, 4),
            by_func!($w, 5),
            by_func!($w, 6),
            by_func!($w, 7),
        ]
    };
}

/// By width (any, 32 bits), source, function, destination and flags.
static KERNELS: [[[[[Kernel; 2]; 8]; 8]; 8]; 2] = [by_src!(false), by_src!(true)];

/// The kernel for a control word; `flags` when the caller reads the flags, `wide` for a
/// 32-bit word (the width folded in; any width runs the other kernels).
pub(crate) fn kernel_for(ctl: &AluControl, flags: bool, wide: bool) -> Kernel {
    KERNELS[usize::from(wide)][ctl.src.code() as usize & 7][ctl.func.code() as usize & 7]
        [ctl.dst.code() as usize & 7][usize::from(flags)]
}
