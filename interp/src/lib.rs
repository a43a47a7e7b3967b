//! The interpolator product on the emulated machine.
//!
//! * [`codegen`]: the tracking iteration's microcode, generated from the golden model's operation
//!   list (`robot::track::program`), so the microprogram and the model do the same terms in the
//!   same order by construction; the generated files are committed and a test fails when stale.
//! * [`design`]: the design-space report, accuracy against static microcycles per combination.

pub mod codegen;
pub mod design;
pub mod harness;
pub mod suite;
