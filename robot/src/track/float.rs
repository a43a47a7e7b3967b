//! The floating-point tracker: the same decisions on the same joint counts, with every tested
//! quantity computed in f64 from the closed forms (no tables, no product-to-sum), for studies
//! and as the yardstick of the fixed-point model.
//!
//! Each E is expressed in the LSB of the fixed-point word it stands for (fine position units for
//! Z and 2X, R^2 units for HCR, `2^-K` for the orientation sums), so the two forms' records
//! compare directly, and the dead bands are the same numbers.

use super::{
    AngleCounters, Axis, BAND_WORDS, Inputs, Record, ReferenceInput, Tracker, comparators,
};
use crate::kinematics::{Geometry, Joints};
use crate::profile::Profile;
use nalgebra::Vector3;

/// The floating-point tracker.
#[derive(Debug, Clone)]
pub struct FloatTracker {
    geometry: Geometry,
    counters: AngleCounters,
    dtheta: f64,
    dda_unit_mm: f64,
    fine_unit_mm: f64,
    r2_lsb_mm2: f64,
    orientation_scale: f64,
    /// Target approach and orientation vectors.
    a: Vector3<f64>,
    o: Vector3<f64>,
    bands: [f64; 6],
    theta2_half_step: bool,
    azimuth_elevation: bool,
    elevation: bool,
    elevation_switch: bool,
    fault: bool,
    iteration: u64,
}

impl FloatTracker {
    /// A tracker starting at `counters`, holding the orientation whose approach vector is `a` and
    /// orientation vector `o`.
    pub fn new(
        geometry: Geometry,
        profile: &Profile,
        counters: AngleCounters,
        a: Vector3<f64>,
        o: Vector3<f64>,
    ) -> FloatTracker {
        FloatTracker {
            geometry,
            counters,
            dtheta: profile.dtheta_rad(),
            dda_unit_mm: profile.dda_unit_mm(),
            fine_unit_mm: profile.fine_unit_mm(),
            r2_lsb_mm2: profile.r2_lsb_mm2(),
            orientation_scale: profile.orientation_scale(),
            a,
            o,
            bands: BAND_WORDS.map(|w| profile.dead_band.lsb(w, profile) as f64),
            theta2_half_step: profile.theta2_band == crate::profile::Theta2Band::HalfStep,
            azimuth_elevation: profile.azimuth_elevation,
            elevation: profile.elevation || profile.azimuth_elevation,
            elevation_switch: profile.elevation_switch,
            fault: false,
            iteration: 0,
        }
    }

    fn joints(&self) -> Joints {
        self.counters
            .signed_counts()
            .map(|c| c as f64 * self.dtheta)
    }
}

/// The switched elevation test's weights of the Z error and the radial error for a tool point
/// at height `z` and radius `r` from the shoulder: (0, 1) below |Z| = r / 2 (the Z test), (1, 1)
/// up to |Z| = 2 r, (1, 0) above.
pub fn elevation_weights(z: f64, r: f64) -> (f64, f64) {
    let (az, ar) = (z.abs(), r.abs());
    if 2.0 * az <= ar {
        (0.0, 1.0)
    } else if az <= 2.0 * ar {
        (1.0, 1.0)
    } else {
        (1.0, 0.0)
    }
}

/// The step former's error sign on a real E: `+1` above the band, `-1` below it, else 0.
pub fn float_error_sign(e: f64, band: f64) -> i8 {
    if e > band {
        1
    } else if e < -band {
        -1
    } else {
        0
    }
}

impl Tracker for FloatTracker {
    fn iterate(&mut self, input: &ReferenceInput) -> Record {
        let q = self.joints();
        let g = &self.geometry;
        let reference = Vector3::from(input.position.map(|v| v as f64 * self.dda_unit_mm));
        let (s1, c1) = q[0].sin_cos();
        let (s234, c234) = (q[1] + q[2] + q[3]).sin_cos();
        let (s5, c5) = q[4].sin_cos();
        let c6 = q[5].cos();
        let p = g.tool_point(&q);
        let (t1xy, s1neg, c1neg) = comparators(self.counters.counts[0], self.counters.n);
        let axis = input
            .theta1_axis
            .unwrap_or(if t1xy { Axis::X } else { Axis::Y });
        let fine = self.fine_unit_mm;
        let k = self.orientation_scale;
        let (a, o) = (&self.a, &self.o);

        let mut e = [0f64; 6];
        let mut levers = [0i8; 6];
        // theta3: HCR = CR^2 - GR^2, lever sign(ARM).
        e[2] = (reference.norm_squared() - g.reach_squared(&q)) / self.r2_lsb_mm2;
        levers[2] = if g.arm_lever(&q) < 0.0 { -1 } else { 1 };
        // theta2: Z - Zref, lever sign(r).
        e[1] = (p.z - reference.z) / fine;
        levers[1] = if g.radial(&q) < 0.0 { -1 } else { 1 };
        // theta1: 2X - 2Xref (lever -sign(s1)) or 2Y - 2Yref (lever sign(c1)).
        match axis {
            Axis::X => {
                e[0] = 2.0 * (p.x - reference.x) / fine;
                levers[0] = if s1neg { 1 } else { -1 };
            }
            Axis::Y => {
                e[0] = 2.0 * (p.y - reference.y) / fine;
                levers[0] = if c1neg { -1 } else { 1 };
            }
        }
        // theta4: 2 S234 S5 - 2 az, lever +1.
        e[3] = 2.0 * (s234 * s5 - a.z) * k;
        levers[3] = 1;
        // theta5: 2 C5 - 2 SMC, SMC = S1 ax - C1 ay, lever -1.
        e[4] = 2.0 * (c5 - (s1 * a.x - c1 * a.y)) * k;
        levers[4] = -1;
        // theta6: 4 C6 - 4 CSC, CSC = C234 oz - S234 (C1 ox + S1 oy), lever -1.
        e[5] = 4.0 * (c6 - (c234 * o.z - s234 * (c1 * o.x + s1 * o.y))) * k;
        levers[5] = -1;

        if self.elevation {
            // theta2: the error along u2 = dP/dtheta2 / |dP/dtheta2| = (-Z c1, -Z s1, r) / |(Z, r)|.
            // E = (P - Pref) . u, lever +1: as the Z test, along the direction the joint moves
            // the point.
            let r = g.radial(&q);
            let len = r.hypot(p.z).max(1e-9);
            let u2 = Vector3::new(-p.z * c1, -p.z * s1, r) / len;
            e[1] = (p - reference).dot(&u2) / fine;
            levers[1] = 1;
        }
        if self.azimuth_elevation {
            // theta1: the error along u1 = (-s1, c1, 0), the way a theta1 step turns P (twice, in
            // the lateral word's units).
            let u1 = Vector3::new(-s1, c1, 0.0);
            e[0] = 2.0 * (p - reference).dot(&u1) / fine;
            levers[0] = 1;
        }
        // The weights of the switched elevation test (Z error, radial error), if it is on.
        let mut switch_weights = None;
        let mut switched = None;
        if self.elevation_switch {
            // theta2: u2 = (-Z radial + r z) / |(Z, r)| with its components replaced by 0 or 1
            // in three regions of the tool point's elevation seen from the shoulder (the
            // thresholds |Z| = r / 2 and |Z| = 2 r take one doubling each). The radial error is
            // the coordinate theta1 does not test, over the sign of s1 or c1 (the comparators):
            // Y - Yref = er s1 + el c1 with |s1| >= |c1| where theta1 tests X. No product.
            let (wz, wr) = elevation_weights(p.z, g.radial(&q));
            let er = match axis {
                Axis::X => (p.y - reference.y) * if s1neg { -1.0 } else { 1.0 },
                Axis::Y => (p.x - reference.x) * if c1neg { -1.0 } else { 1.0 },
            };
            let ez = p.z - reference.z;
            // e[1] stays the Z error (the lost-tracking word, as in the fixed-point model).
            switched = Some((wr * g.radial(&q).signum() * ez - wz * p.z.signum() * er) / fine);
            levers[1] = 1;
            switch_weights = Some((wz, wr));
        }
        let mut bands = self.bands;
        if self.theta2_half_step {
            // Step only when it reduces the error: half of what one step moves the point along
            // the error's direction, dZ = r dtheta for the Z test, |dP| = |(Z, r)| dtheta along
            // u2 for the elevation test.
            let lever = if self.elevation {
                g.radial(&q).hypot(p.z)
            } else if let Some((wz, wr)) = switch_weights {
                // Half of one step's motion along the weighted direction: the machine's band
                // sums, r dtheta / 2 (the ZAM lever's tables) and |Z| dtheta / 2.
                wr * g.radial(&q).abs() + wz * p.z.abs()
            } else {
                g.radial(&q).abs()
            };
            bands[1] = lever * self.dtheta / 2.0 / fine;
        }
        let mut steps = [0i8; 6];
        for j in 0..6 {
            let tested = if j == 1 {
                switched.unwrap_or(e[1])
            } else {
                e[j]
            };
            steps[j] = -levers[j] * float_error_sign(tested, bands[j]);
        }
        self.fault |= self.counters.limit();
        if self.fault {
            steps = [0; 6];
        }
        let record = Record {
            iteration: self.iteration,
            segment: input.segment,
            reference: input.position,
            dda_clock: input.clock,
            reference_steps: input.steps,
            counts: self.counters.signed_counts(),
            e: Inputs::Float(e),
            levers,
            steps,
            theta1_axis: axis,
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
