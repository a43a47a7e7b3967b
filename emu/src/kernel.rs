//! The Am2901 word for the fast loop: `isa`'s [`FastAlu`] called with its control fixed at
//! compile time. One function per source, function, destination and "flags wanted" (1024 in
//! all), picked per word at load: the compiler folds `FastAlu`'s selection masks for the
//! constant control and drops the flags where nothing reads them, so a word costs what it does.

use crate::exec::{Op, SR_C, SR_N, SR_V, SR_Z};
use crate::step::shift_inputs;
use isa::am2901::{AluControl, Destination, FastAlu, Function, ShiftInputs, Source};

/// One cycle of the Am2901 (evaluate, shift linkage, clock) for a word, with the status register
/// `sr` in the packed form of `exec` (its carry feeds Cn through the word's `cin` and the CY
/// linkage). Returns Y in the low 32 bits and, when the kernel was chosen with flags, this
/// cycle's C, V, N, Z packed the same way in bits 32..35 (else 0): two registers, no memory.
pub(crate) type Kernel = fn(&mut FastAlu, &Op, u32, u8) -> u64;

fn kernel<const SRC: u8, const FUNC: u8, const DST: u8, const FLAGS: bool>(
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
    let out = alu.evaluate(&ctl, d, cn);
    let shift_in = if matches!(
        dst,
        Destination::RAMQD | Destination::RAMD | Destination::RAMQU | Destination::RAMU
    ) {
        shift_inputs(
            dst,
            op.shift,
            out.f,
            alu.q(),
            alu.width().msb(),
            out.flags.n ^ out.flags.v,
            carry,
        )
    } else {
        ShiftInputs::LOW
    };
    alu.clock(&ctl, &out, shift_in);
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
    ($s:literal, $f:literal, $d:literal) => {
        [
            kernel::<$s, $f, $d, false> as Kernel,
            kernel::<$s, $f, $d, true> as Kernel,
        ]
    };
}
macro_rules! by_dst {
    ($s:literal, $f:literal) => {
        [
            by_flags!($s, $f, 0),
            by_flags!($s, $f, 1),
            by_flags!($s, $f, 2),
            by_flags!($s, $f, 3),
            by_flags!($s, $f, 4),
            by_flags!($s, $f, 5),
            by_flags!($s, $f, 6),
            by_flags!($s, $f, 7),
        ]
    };
}
macro_rules! by_func {
    ($s:literal) => {
        [
            by_dst!($s, 0),
            by_dst!($s, 1),
            by_dst!($s, 2),
            by_dst!($s, 3),
            by_dst!($s, 4),
            by_dst!($s, 5),
            by_dst!($s, 6),
            by_dst!($s, 7),
        ]
    };
}

static KERNELS: [[[[Kernel; 2]; 8]; 8]; 8] = [
    by_func!(0),
    by_func!(1),
    by_func!(2),
    by_func!(3),
    by_func!(4),
    by_func!(5),
    by_func!(6),
    by_func!(7),
];

/// The kernel for a control word; `flags` when the caller reads the flags.
pub(crate) fn kernel_for(ctl: &AluControl, flags: bool) -> Kernel {
    KERNELS[ctl.src.code() as usize & 7][ctl.func.code() as usize & 7][ctl.dst.code() as usize & 7]
        [usize::from(flags)]
}
