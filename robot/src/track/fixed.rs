//! The bit-exact fixed-point tracker: the golden model of the microprogram.
//!
//! Word widths (all two's complement, arithmetic modulo 2^32 like the Am2901 datapath):
//! * joint counters: counts `0..N`, N < 2^20 (20-bit up/down counters); sums and table indices
//!   modulo N (the angle unit's adders and the index adder with its modulo-N correction);
//! * table words: i32 (see [`crate::tables`]);
//! * `CR2M`: 32 bits modulo 2^32 (`CR^2 - a1^2 - a2^2 - a3^2` may wrap; only `HCR` must fit in
//!   31 bits, it does while the arm is within a few mm of the reference);
//! * `XR2`, `YR2`, `ZR2` (twice the reference coordinates in DDA units): at most 2 * 940 mm /
//!   0.025 mm = 75,200 for both built-in profiles, 18 bits with sign;
//! * `X2F`, `Y2F`, `ZF` (fine position words): at most 2 * 940 mm / 0.0015625 mm = 1.2 * 10^6,
//!   22 bits; every sum of position terms stays below 2^22;
//! * orientation sums: at most 14 * 2^(K+1) < 2^25 for K = 20.
//!
//! No floating point is used once the job is loaded.

use super::program::{Decision, IterationProgram, Lever, Register, Theta2Switch, sum_terms};
use super::{
    AngleCounters, Axis, Inputs, MachineLoad, Record, ReferenceInput, Tracker, comparators,
};
use crate::tables::Tables;

/// The fixed-point tracker (one job, from its [`MachineLoad`]).
#[derive(Debug, Clone)]
pub struct FixedTracker<'t> {
    tables: &'t Tables,
    program: &'t IterationProgram,
    counters: AngleCounters,
    k: [u32; 8],
    /// `CR^2 - C0`, R^2 units, modulo 2^32.
    cr2m: i32,
    /// Twice the reference coordinates, DDA units.
    r2: [i32; 3],
    /// Twice X and Y, and Z, of the reference in fine units.
    fine: [i32; 3],
    fine_step: [i32; 3],
    az2: i32,
    bands: [i32; 6],
    fault: bool,
    iteration: u64,
    /// Lost-tracking limits (Z, lateral), in the decisions' words; 0 for no check.
    lost: (i32, i32),
}

impl<'t> FixedTracker<'t> {
    /// A tracker with the machine state `load` (what the host writes at job start).
    pub fn new(
        tables: &'t Tables,
        program: &'t IterationProgram,
        load: &MachineLoad,
    ) -> FixedTracker<'t> {
        FixedTracker {
            tables,
            program,
            counters: load.counters.clone(),
            k: load.k,
            cr2m: load.cr2m,
            r2: load.reference2,
            fine: load.fine,
            fine_step: load.fine_step,
            az2: load.az2,
            bands: load.bands,
            fault: false,
            iteration: 0,
            lost: (0, 0),
        }
    }

    /// Checks for lost tracking with these limits (Z error, lateral error) in the decisions'
    /// words ([`crate::profile::Profile::lost_limits`]); `(0, 0)` checks nothing.
    pub fn with_lost_limits(mut self, limits: (i32, i32)) -> FixedTracker<'t> {
        self.lost = limits;
        self
    }

    /// The reference update for one DDA axis step (X = 0): two cycles for CR^2 (kept by adds,
    /// `(X+1)^2 - X^2 = 2X + 1`) and one for the fine word.
    fn reference_step(&mut self, axis: usize, step: i8) {
        match step {
            1 => {
                // CR2M + XR2 + 1 (carry in), then XR2 + 2.
                self.cr2m = self.cr2m.wrapping_add(self.r2[axis]).wrapping_add(1);
                self.r2[axis] = self.r2[axis].wrapping_add(2);
                self.fine[axis] = self.fine[axis].wrapping_add(self.fine_step[axis]);
            }
            -1 => {
                // XR2 - 2, then CR2M - XR2 - 1 (SUBR with carry in 0): -2X + 1.
                self.r2[axis] = self.r2[axis].wrapping_sub(2);
                self.cr2m = self.cr2m.wrapping_sub(self.r2[axis]).wrapping_sub(1);
                self.fine[axis] = self.fine[axis].wrapping_sub(self.fine_step[axis]);
            }
            _ => {}
        }
    }

    fn register(&self, r: Register) -> i32 {
        match r {
            Register::Cr2m => self.cr2m,
            Register::X2f => self.fine[0],
            Register::Y2f => self.fine[1],
            Register::Zf => self.fine[2],
            Register::Az2 => self.az2,
        }
    }

    /// The step former for one decision: E, its error sign (with the dead band) and the lever.
    fn decide(&self, d: &Decision, c: &[u32; 6], band: i32) -> (i32, i8, i8) {
        let e = d.evaluate(self.tables, c, &self.k, &|r| self.register(r));
        let sum = match &d.lever {
            Lever::Sum { terms, .. } => sum_terms(0, terms, self.tables, c, &self.k),
            _ => 0,
        };
        let err = fixed_error_sign(e, if d.band_from_lever { sum } else { band });
        let (_, s1neg, c1neg) = comparators(c[0], self.counters.n);
        let lever = match &d.lever {
            Lever::Sum { .. } => {
                if sum < 0 {
                    -1
                } else {
                    1
                }
            }
            Lever::MinusSignS1 => {
                if s1neg {
                    1
                } else {
                    -1
                }
            }
            Lever::SignC1 => {
                if c1neg {
                    -1
                } else {
                    1
                }
            }
            Lever::Plus => 1,
            Lever::Minus => -1,
        };
        (e, err, lever)
    }
}

impl FixedTracker<'_> {
    /// theta2's switched elevation test (`Profile::elevation_switch`, [`Theta2Switch`]) as the
    /// microprogram's tail runs it, from the Z error `ez` (theta2's E): returns the lever and
    /// the error sign it latches for theta2 (the step is `-lever * err`).
    ///
    /// The sums: `r = r dtheta / 2` (the half-step band's lever sum, in Q) and
    /// `zs = Z dtheta / 2` (the H tables' sine sum), in proportion to r and Z; `er`, the radial
    /// error, is the lateral decision theta1 does not take this iteration, halved by the
    /// Am2901's arithmetic down shift ([`Decision::evaluate_halved`]), signed by s1 or c1 as the
    /// comparators give it (`f`). With `g = sign(zs) f` and the region from [`switch_weights`]:
    /// * the Z error where `2 |Z| <= r`: `err = sign(ez)` past the band `r`, lever `+1`;
    /// * the radial error where `|Z| > 2 r`: `err = sign(er)` past `|zs|`, lever `-g` (the
    ///   step `-g sign(er)` moves the tool point along `-sign(Z) er`);
    /// * between: `E = ez - g er` past `r + |zs|`, lever `+1`.
    ///
    /// All in the Am2901's words, modulo 2^32. No product: the signs pick add or subtract.
    fn switched_elevation(
        &self,
        switch: &Theta2Switch,
        c: &[u32; 6],
        match_x: bool,
        ez: i32,
    ) -> (i8, i8) {
        let sum = |terms: &[super::program::Term]| sum_terms(0, terms, self.tables, c, &self.k);
        let (zs, r) = (sum(&switch.z_band), sum(&switch.r_band));
        let (_, s1neg, c1neg) = comparators(c[0], self.counters.n);
        let (other, flip) = if match_x {
            (&self.program.theta1_y, s1neg)
        } else {
            (&self.program.theta1_x, c1neg)
        };
        let er = other.evaluate_halved(self.tables, c, &self.k, &|r| self.register(r));
        // g < 0: the radial error's sign, sign(Z) times the comparator's, is negative.
        let g_negative = (zs < 0) != flip;
        let band = if self.program.theta2.band_from_lever {
            None
        } else {
            Some(self.bands[1])
        };
        match switch_weights(zs, r) {
            (false, _) => (1, fixed_error_sign(ez, band.unwrap_or(r))),
            (true, false) => (
                if g_negative { 1 } else { -1 },
                fixed_error_sign(er, band.unwrap_or(zs.wrapping_abs())),
            ),
            (true, true) => {
                let e = if g_negative {
                    ez.wrapping_add(er)
                } else {
                    ez.wrapping_sub(er)
                };
                let both = r.wrapping_add(zs.wrapping_abs());
                (1, fixed_error_sign(e, band.unwrap_or(both)))
            }
        }
    }
}

/// The switched elevation test's weights (`wz`, `wr`) for `z = Z dtheta / 2` and
/// `r = r dtheta / 2` as the microprogram's two compares give them: `wz` when `2 |z| > r`
/// (`2z - r` or `2z + r` by the sign of z), else the Z error alone, `(false, true)`; then `wr`
/// when `|z| <= 2 r` (`z - 2r` or `z + 2r`, the doubled r by a rotate of Q). The flags are the
/// Am2901's (`LE`, `LT`: the true sign of the 33-bit result), `2z` is the Zs word shifted up.
/// For `r >= 0` (the working range keeps `r >= 200 mm`) these are the float model's
/// `robot::track::elevation_weights`: `(false, true)` where `2 |z| <= r`, `(true, true)` up
/// to `|z| <= 2 r`, `(true, false)` above.
pub fn switch_weights(z: i32, r: i32) -> (bool, bool) {
    let wide = |v: i32| i64::from(v);
    let negative = z < 0;
    let z2 = z.wrapping_shl(1);
    let wz = if negative {
        // -(2z + r) > 0: LT of 2z + r.
        wide(z2) + wide(r) < 0
    } else {
        // 2z - r > 0: not LE.
        !(z2.wrapping_sub(r) == 0 || wide(z2) - wide(r) < 0)
    };
    if !wz {
        return (false, true);
    }
    let r2 = (r as u32).rotate_left(1) as i32;
    let wr = if negative {
        // -z - 2r <= 0: not LT of z + 2r.
        wide(z) + wide(r2) >= 0
    } else {
        // z - 2r <= 0: LE.
        z.wrapping_sub(r2) == 0 || wide(z) - wide(r2) < 0
    };
    (true, wr)
}

/// The step former's error sign: `sign(E)` without a band; with a band `D`, `-1` when
/// `E + D < 0`, else `+1` when `E - D > 0`, else 0 (the EHI word latches `E - D > 0`, the ELO
/// word after it overrides with `-1` when `E + D < 0`; both in wrapping 32-bit arithmetic).
pub fn fixed_error_sign(e: i32, band: i32) -> i8 {
    if band == 0 {
        return e.signum() as i8;
    }
    let low = e.wrapping_sub(band);
    let high = e.wrapping_add(band);
    if high < 0 {
        -1
    } else if low > 0 {
        1
    } else {
        0
    }
}

impl Tracker for FixedTracker<'_> {
    fn iterate(&mut self, input: &ReferenceInput) -> Record {
        for axis in 0..3 {
            self.reference_step(axis, input.steps[axis]);
        }
        let c = self.counters.counts;
        let match_x = match input.theta1_axis {
            Some(axis) => axis == Axis::X,
            None => comparators(c[0], self.counters.n).0,
        };
        let mut e = [0i32; 6];
        let mut levers = [0i8; 6];
        let mut steps = [0i8; 6];
        for d in self.program.decisions(match_x) {
            let (value, err, lever) = self.decide(d, &c, self.bands[d.joint]);
            e[d.joint] = value;
            levers[d.joint] = lever;
            steps[d.joint] = -lever * err;
        }
        if let Some(switch) = &self.program.theta2_switch {
            // e[1] stays the Z error: the lost-tracking check reads it (the microprogram's EZ).
            let (lever, err) = self.switched_elevation(switch, &c, match_x, e[1]);
            levers[1] = lever;
            steps[1] = -lever * err;
        }
        // A joint past its limit holds this iteration's steps (the microprogram checks before
        // any step). Lost tracking, the Z or the lateral error past its limit, is checked after
        // the strobe (the microprogram's `lost_checks` after the body): this iteration's steps
        // are out, the next ones are held.
        self.fault |= self.counters.limit();
        if self.fault {
            steps = [0; 6];
        }
        let (lz, llat) = self.lost;
        self.fault |=
            lz != 0 && (e[1].unsigned_abs() > lz as u32 || e[0].unsigned_abs() > llat as u32);
        let record = Record {
            iteration: self.iteration,
            segment: input.segment,
            reference: input.position,
            dda_clock: input.clock,
            reference_steps: input.steps,
            counts: self.counters.signed_counts(),
            e: Inputs::Fixed(e),
            levers,
            steps,
            theta1_axis: if match_x { Axis::X } else { Axis::Y },
            fault: self.fault,
        };
        self.counters.apply(&steps);
        self.iteration += 1;
        record
    }

    fn counts(&self) -> [i32; 6] {
        self.counters.signed_counts()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_sign_with_and_without_band() {
        assert_eq!(fixed_error_sign(5, 0), 1);
        assert_eq!(fixed_error_sign(-5, 0), -1);
        assert_eq!(fixed_error_sign(0, 0), 0);
        assert_eq!(fixed_error_sign(3, 3), 0);
        assert_eq!(fixed_error_sign(4, 3), 1);
        assert_eq!(fixed_error_sign(-3, 3), 0);
        assert_eq!(fixed_error_sign(-4, 3), -1);
    }
}
