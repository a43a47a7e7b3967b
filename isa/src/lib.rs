//! The bit-slice interpolator machine, as data and as exact models of its chips.
//!
//! * [`am2901`]: the Am2901 4-bit ALU slice and an N-slice word built from it, bit-exact to the
//!   data sheet (sources, functions, destinations, flags, shift pins), with Am2902 lookahead.
//! * [`am2910`]: the Am2910 microprogram sequencer, bit-exact to its Table I.
//! * [`microword`]: the microword format, declared once as a table of fields; encoding, decoding,
//!   disassembly and the generated reference document all derive from it.
//! * [`machine`]: the interpolator machine built from these parts: widths, the board logic around
//!   the chips (shift linkage, condition multiplexer, D-bus sources, table PROMs, angle unit, timer,
//!   ports, step latch) and its configuration.
//!
//! Only this crate knows where a field sits in the microword.

pub mod am2901;
pub mod am2910;
pub mod image;
pub mod machine;
pub mod microword;
mod mnemonic;
