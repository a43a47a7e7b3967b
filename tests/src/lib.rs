//! End-to-end tests of the product, in `tests/`: the interpolator microprogram assembled from
//! `microcode/`, run on the emulated machine and held against the golden model (step for step,
//! cycle budgets, static bounds, faults, trace and cycle-report snapshots). This library is empty
//! on purpose.
