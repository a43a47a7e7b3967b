//! The parameter sets of the interpolator, as data.
//!
//! A [`Profile`] fixes everything the machine and its golden model need besides the arm and the
//! job: the position unit of the reference DDA, the angle counts per turn (the table depth), the
//! binary scales of the fixed-point words, the iteration rate, the dead bands and the theta1 rule.
//! [`Profile::paper`] is the paper's machine (0.1 mm, 0.006°, 50,000 iterations/s = 100 cycles at
//! 5 MHz); [`Profile::precision`] is the finer machine the paper's notes ask for (0.05 mm,
//! 0.00275°, 100,000 iterations/s = 50 cycles).
//!
//! A TOML file may override any field of a built-in profile (see [`Profile::from_toml_str`]):
//!
//! ```toml
//! base = "paper"          # optional, the profile the other fields override (default "paper")
//! name = "paper-db"
//! [dead_band]
//! position_mm = 0.01
//! ```
//!
//! # The words and their scales
//!
//! With `u` = [`Profile::unit_mm`]:
//! * the reference DDA counts in `u / 2^dda_fraction_bits` (a fine DDA reference: the DDA runs at
//!   a fraction of the output unit, which the notes found to lower the error floor);
//! * fine position words (the table PROMs of the link lengths, Z, 2X, 2Y) count in
//!   `u / 2^position_fraction_bits`;
//! * R^2 words (CR^2, GR^2, HCR) count in `(u / 2^dda_fraction_bits)^2`, the R^2 scale: CR^2 is
//!   kept by adds only from the DDA's own counts (`(X+1)^2 - X^2 = 2X + 1`), so its LSB is the DDA
//!   unit squared; a finer R^2 word would only scale both sides of HCR (see [`Profile::r2_lsb_mm2`]);
//! * orientation words (unit vectors and their products) count in `2^-orientation_bits`.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the theta1 decision chooses between matching X and matching Y.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Theta1Choice {
    /// Every iteration, from the theta1 count (octant comparators): match X when
    /// `|sin theta1| > |cos theta1|` (the arm is nearer the Y axis, where X has the lever), else Y.
    #[default]
    PerIteration,
    /// The paper's rule: once per segment, match X when `IVPX >= IVPY` (the segment's chord is
    /// longer along X), else Y. Kept for comparison: radial lines err and lines crossing X = 0 run
    /// away.
    PerSegment,
}

impl Theta1Choice {
    /// Both choices, for studies.
    pub const ALL: [Theta1Choice; 2] = [Theta1Choice::PerIteration, Theta1Choice::PerSegment];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Theta1Choice::PerIteration => "per-iteration",
            Theta1Choice::PerSegment => "per-segment",
        }
    }
}

/// Where the theta2 decision takes its lever (`dZ/dtheta2 = r = ZAM`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Theta2Lever {
    /// The sign of the table sum `ZAM = a1 c2 + a2 c23 + a3 c234` (three lookups).
    #[default]
    Zam,
    /// `+1`: the paper restricts the working range to `ZAM > 0` (the job checks refuse
    /// `r < 200 mm`), so the sign is constant; saves the three lookups.
    Constant,
}

/// The band of the theta2 (Z) decision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Theta2Band {
    /// The profile's constant `dead_band.position_mm`.
    #[default]
    Constant,
    /// Step only when the step reduces the Z error: `|E| > r dtheta / 2`, half of what one step
    /// moves Z (`dZ/dtheta2 = r`). The band is the lever sum `ZAM` itself, read from tables
    /// scaled by `dtheta / 2` (H1..H3), so it costs nothing over the ZAM lever: the lever words
    /// accumulate in the Am2901's Q register and the band words compare E with Q.
    HalfStep,
}

/// Dead bands of the step former: a joint holds while `|E| <= band` (in the decision's own word).
///
/// A zero band costs nothing (the step former takes the sign of E, 0 only when E = 0); a non-zero
/// band costs two more ALU words for that decision (E - D, then E + D). The bands are given in
/// physical units and converted to each decision's word (see [`DeadBand::lsb`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct DeadBand {
    /// Band on the Z, X and Y errors, mm.
    pub position_mm: f64,
    /// Band on the reach error `CR^2 - GR^2`, mm^2.
    pub reach_mm2: f64,
    /// Band on the orientation errors (differences of direction cosines, dimensionless).
    pub orientation: f64,
}

/// The words whose dead band the step former applies, with their scales.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum BandWord {
    /// `CR^2 - GR^2` in R^2 units.
    Reach,
    /// `Z - Zref` in fine position units.
    Z,
    /// `2X - 2Xref` or `2Y - 2Yref` in fine position units.
    Lateral,
    /// `2 S234 S5 - 2 az` and `2 C5 - 2 SMC` in `2^-K`.
    Orientation2,
    /// `4 C6 - 4 CSC` in `2^-K`.
    Orientation4,
}

impl DeadBand {
    /// The band of `word` in that word's LSB, rounded to the nearest integer.
    pub fn lsb(&self, word: BandWord, profile: &Profile) -> i32 {
        let value = match word {
            BandWord::Reach => self.reach_mm2 / profile.r2_lsb_mm2(),
            BandWord::Z => self.position_mm / profile.fine_unit_mm(),
            BandWord::Lateral => 2.0 * self.position_mm / profile.fine_unit_mm(),
            BandWord::Orientation2 => 2.0 * self.orientation * profile.orientation_scale(),
            BandWord::Orientation4 => 4.0 * self.orientation * profile.orientation_scale(),
        };
        value.round().clamp(0.0, (1u32 << 30) as f64) as i32
    }
}

/// One parameter set of the interpolator (see the module docs for the scales).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Name, for reports.
    pub name: String,
    /// The position unit of the reference path, mm (0.1 in the paper).
    pub unit_mm: f64,
    /// Angle counts per turn: one joint step, and the depth of every table PROM.
    pub counts_per_turn: u32,
    /// The reference DDA counts in `unit_mm / 2^dda_fraction_bits`.
    pub dda_fraction_bits: u32,
    /// Fine position words count in `unit_mm / 2^position_fraction_bits`.
    pub position_fraction_bits: u32,
    /// Orientation words count in `2^-orientation_bits` (the orientation scale 2^K).
    pub orientation_bits: u32,
    /// Tracking iterations per second.
    pub iteration_rate_hz: u32,
    /// Microcycle clock, Hz.
    pub clock_hz: u32,
    /// Dead bands of the step former.
    #[serde(default)]
    pub dead_band: DeadBand,
    /// How theta1 chooses between X and Y.
    #[serde(default)]
    pub theta1_choice: Theta1Choice,
    /// Where theta2 takes its lever.
    #[serde(default)]
    pub theta2_lever: Theta2Lever,
    /// The band of theta2's decision (`HalfStep` takes the ZAM lever).
    #[serde(default)]
    pub theta2_band: Theta2Band,
    /// A study, in the float model only: theta1 on the azimuth error (the reference's signed
    /// distance from the arm's vertical plane) and theta2 on the elevation error (the position
    /// error along the direction a theta2 step moves the tool point) instead of the X/Y and Z
    /// tests. Both need products of a reference coordinate and a trigonometric term, so the
    /// machine would need a multiplier: the fixed-point model and the microprogram refuse it.
    #[serde(default)]
    pub azimuth_elevation: bool,
    /// A study, in the float model only: theta2 on the elevation error (as in
    /// `azimuth_elevation`), theta1 on the X/Y test. Three products of an error and a table sum
    /// (the elevation direction's components), so also a multiplier.
    #[serde(default)]
    pub elevation: bool,
    /// theta2 on a product-free stand-in for the elevation error (`track::elevation_weights`,
    /// `track::switch_weights`): the Z error where |Z| <= r / 2, the radial error signed by Z
    /// where |Z| > 2 r, their sum between, with the band of half a step's motion along that
    /// direction (`r dtheta / 2`, `|Z| dtheta / 2` or both). The radial error is the lateral
    /// coordinate theta1 does not test, over the sign of s1 or c1 (the comparators). No
    /// multiplier: the signs pick add or subtract, the regions two compares
    /// (`track::program::Theta2Switch`; the microprogram's tail, `microcode/README.md`). The
    /// microprogram runs it with the half-step band (`theta2_band = "half-step"`); with a
    /// constant band it is a study of the models only.
    #[serde(default)]
    pub elevation_switch: bool,
    /// Iterations per DDA period: 1 runs the ramp, the feed-rate accumulator and a whole DDA
    /// clock in every iteration; 4 staggers them (a *phased* DDA): iteration 0 of each period
    /// runs the ramp and the accumulator, iterations 1, 2, 3 each do one part of that clock (a
    /// line: one axis each, x, y, z; an arc: the major step, the minor step, the octant's end),
    /// so no iteration does more than one axis's work. The DDA then runs at
    /// `iteration_rate_hz / dda_phases`, which divides its highest feed by the same factor (see
    /// [`crate::dda::PhasedDda`]).
    #[serde(default = "default_dda_phases")]
    pub dda_phases: u32,
    /// Iterations run after the reference has stopped, to let the arm settle.
    pub settle_iterations: u32,
    /// Tracking is lost, and the machine faults with motion held, when the Z error or the
    /// lateral (X or Y) error of a decision exceeds this, mm (0: no check).
    #[serde(default = "default_lost_error_mm")]
    pub lost_error_mm: f64,
}

fn default_lost_error_mm() -> f64 {
    2.0
}

fn default_dda_phases() -> u32 {
    1
}

/// Why a profile cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// A field is out of its range.
    #[error("profile {profile}: {field} = {value} {why}")]
    Field {
        /// Profile name.
        profile: String,
        /// Field name.
        field: &'static str,
        /// The value, printed.
        value: String,
        /// What is wrong.
        why: &'static str,
    },
    /// The TOML text does not describe a profile.
    #[error("profile file: {0}")]
    Toml(String),
    /// The `base` of a profile file is not a built-in profile.
    #[error("profile file: unknown base profile {0:?} (paper, precision)")]
    UnknownBase(String),
}

impl Profile {
    /// The paper's machine: 0.1 mm unit, 60,000 counts per turn (0.006°), 50,000 iterations/s
    /// (100 cycles at 5 MHz, 10 iterations per 0.1 mm at 500 mm/s), theta1 chosen per iteration,
    /// a quarter-unit DDA reference (0.025 mm), a 0.04 mm dead band on the lateral test (about
    /// half the tip motion of one joint step: it stops the joints' ±1 limit cycle), on theta2
    /// the half-step band (theta2 steps only when that reduces its error; free beside the ZAM
    /// lever: `interp design` measures the choice) and the switched elevation test (the Z error
    /// near the shoulder's height, the radial error high above or far below it: 14 more cycles,
    /// 97 of 100, and issue 7's 0.15 mm met). The quarter-unit DDA clocks at most once an
    /// iteration, which caps the feed at 1,250 mm/s or more on a line and at 625 to 1,250 mm/s on
    /// an arc, depending on the segment (`robot::dda`).
    pub fn paper() -> Profile {
        Profile {
            name: "paper".into(),
            unit_mm: 0.1,
            counts_per_turn: 60_000,
            dda_fraction_bits: 2,
            position_fraction_bits: 6,
            orientation_bits: 20,
            iteration_rate_hz: 50_000,
            clock_hz: 5_000_000,
            dead_band: DeadBand {
                position_mm: 0.04,
                ..DeadBand::default()
            },
            theta1_choice: Theta1Choice::PerIteration,
            theta2_lever: Theta2Lever::Zam,
            theta2_band: Theta2Band::HalfStep,
            azimuth_elevation: false,
            elevation: false,
            elevation_switch: true,
            dda_phases: 1,
            settle_iterations: 2_000,
            lost_error_mm: default_lost_error_mm(),
        }
    }

    /// The finer machine: 0.05 mm unit, 131,072 counts per turn (0.00275°), 100,000
    /// iterations/s (50 cycles at 5 MHz), a half-unit DDA reference (0.025 mm: a quarter unit
    /// would need 2 a1 a2 read twice) run in periods of four iterations (`dda_phases`: one part
    /// of the DDA per iteration, which is what fits 50 cycles; lines up to 625 mm/s or more, arcs
    /// up to 568 mm/s or more), a
    /// 0.02 mm dead band on the lateral test and theta2's half-step band with the ZAM lever
    /// (`interp design` measures the choices).
    pub fn precision() -> Profile {
        Profile {
            name: "precision".into(),
            unit_mm: 0.05,
            counts_per_turn: 131_072,
            dda_fraction_bits: 1,
            position_fraction_bits: 5,
            orientation_bits: 20,
            iteration_rate_hz: 100_000,
            clock_hz: 5_000_000,
            dead_band: DeadBand {
                position_mm: 0.02,
                ..DeadBand::default()
            },
            theta1_choice: Theta1Choice::PerIteration,
            theta2_lever: Theta2Lever::Zam,
            theta2_band: Theta2Band::HalfStep,
            azimuth_elevation: false,
            elevation: false,
            elevation_switch: false,
            dda_phases: 4,
            settle_iterations: 4_000,
            lost_error_mm: default_lost_error_mm(),
        }
    }

    /// The built-in profile of that name.
    pub fn builtin(name: &str) -> Option<Profile> {
        match name {
            "paper" => Some(Profile::paper()),
            "precision" => Some(Profile::precision()),
            _ => None,
        }
    }

    /// The profile asks for a rule only the float model has (`azimuth_elevation`, `elevation`).
    pub fn float_only(&self) -> bool {
        self.azimuth_elevation || self.elevation
    }

    /// The profile asks for a rule the fixed-point model has and the microprogram does not
    /// (the switched elevation test with a constant theta2 band): it runs in the models only.
    pub fn model_only(&self) -> bool {
        self.float_only() || (self.elevation_switch && self.theta2_band != Theta2Band::HalfStep)
    }

    /// A profile from TOML: the built-in profile named by `base` (default `paper`) with the
    /// file's other fields overriding its own. The result is validated.
    pub fn from_toml_str(text: &str) -> Result<Profile, ProfileError> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| ProfileError::Toml(e.to_string()))?;
        let base_name = match table.remove("base") {
            None => "paper".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(other) => {
                return Err(ProfileError::Toml(format!(
                    "base must be a string, not {other}"
                )));
            }
        };
        let base = Profile::builtin(&base_name).ok_or(ProfileError::UnknownBase(base_name))?;
        let mut merged =
            toml::Table::try_from(&base).map_err(|e| ProfileError::Toml(e.to_string()))?;
        for (key, value) in table {
            match (merged.get_mut(&key), value) {
                (Some(toml::Value::Table(into)), toml::Value::Table(over)) => into.extend(over),
                (_, value) => {
                    merged.insert(key, value);
                }
            }
        }
        let profile: Profile = merged
            .try_into()
            .map_err(|e: toml::de::Error| ProfileError::Toml(e.to_string()))?;
        profile.validate()?;
        Ok(profile)
    }

    /// Checks the fields against what the machine can hold.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let field = |field: &'static str, value: String, why: &'static str| ProfileError::Field {
            profile: self.name.clone(),
            field,
            value,
            why,
        };
        if !(self.unit_mm > 0.0 && self.unit_mm.is_finite()) {
            return Err(field(
                "unit_mm",
                self.unit_mm.to_string(),
                "must be positive",
            ));
        }
        let n = self.counts_per_turn;
        if n < 64 || n % 8 != 0 || n >= 1 << 20 {
            return Err(field(
                "counts_per_turn",
                n.to_string(),
                "must be a multiple of 8 below 2^20 (20-bit counters, octant comparators)",
            ));
        }
        if self.dda_fraction_bits > 4 {
            return Err(field(
                "dda_fraction_bits",
                self.dda_fraction_bits.to_string(),
                "must be at most 4",
            ));
        }
        if self.position_fraction_bits < self.dda_fraction_bits || self.position_fraction_bits > 10
        {
            return Err(field(
                "position_fraction_bits",
                self.position_fraction_bits.to_string(),
                "must be between dda_fraction_bits and 10",
            ));
        }
        if !(8..=26).contains(&self.orientation_bits) {
            return Err(field(
                "orientation_bits",
                self.orientation_bits.to_string(),
                "must be 8..=26",
            ));
        }
        if self.iteration_rate_hz == 0 || self.iteration_rate_hz > self.clock_hz {
            return Err(field(
                "iteration_rate_hz",
                self.iteration_rate_hz.to_string(),
                "must be positive and at most clock_hz",
            ));
        }
        if self.theta2_band == Theta2Band::HalfStep && self.theta2_lever != Theta2Lever::Zam {
            return Err(field(
                "theta2_band",
                "half-step".into(),
                "needs theta2_lever = \"zam\" (the band is the lever sum)",
            ));
        }
        if !matches!(self.dda_phases, 1 | 4) {
            return Err(field(
                "dda_phases",
                self.dda_phases.to_string(),
                "must be 1 (whole DDA clocks) or 4 (one line axis per iteration)",
            ));
        }
        let band = &self.dead_band;
        for (name, v) in [
            ("dead_band.position_mm", band.position_mm),
            ("dead_band.reach_mm2", band.reach_mm2),
            ("dead_band.orientation", band.orientation),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(field(name, v.to_string(), "must be zero or positive"));
            }
        }
        Ok(())
    }

    /// One joint step, rad.
    pub fn dtheta_rad(&self) -> f64 {
        2.0 * PI / self.counts_per_turn as f64
    }

    /// The fastest any joint can turn: one step per iteration, rad/s.
    pub fn max_joint_rate_rad_s(&self) -> f64 {
        self.dtheta_rad() * self.iteration_rate_hz as f64
    }

    /// Microcycles available per iteration.
    pub fn cycles_per_iteration(&self) -> u32 {
        self.clock_hz / self.iteration_rate_hz
    }

    /// Tracking iterations per output unit of path at `feed_mm_s`.
    pub fn iterations_per_unit(&self, feed_mm_s: f64) -> f64 {
        self.iteration_rate_hz as f64 * self.unit_mm / feed_mm_s
    }

    /// The reference DDA's unit, mm.
    pub fn dda_unit_mm(&self) -> f64 {
        self.unit_mm / (1u64 << self.dda_fraction_bits) as f64
    }

    /// The fine position word's LSB, mm.
    pub fn fine_unit_mm(&self) -> f64 {
        self.unit_mm / (1u64 << self.position_fraction_bits) as f64
    }

    /// The lost-tracking limits in the decisions' words: (Z error in fine units, lateral error in
    /// its doubled fine word); `(0, 0)` when the check is off.
    pub fn lost_limits(&self) -> (i32, i32) {
        if self.lost_error_mm <= 0.0 {
            return (0, 0);
        }
        let z = (self.lost_error_mm / self.fine_unit_mm()).round() as i32;
        (z, 2 * z)
    }

    /// The R^2 scale: the LSB of CR^2, GR^2 and HCR, mm^2 (the DDA unit squared).
    pub fn r2_lsb_mm2(&self) -> f64 {
        let u = self.dda_unit_mm();
        u * u
    }

    /// The orientation scale `2^K`.
    pub fn orientation_scale(&self) -> f64 {
        (1u64 << self.orientation_bits) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_validate_and_rates() {
        for p in [Profile::paper(), Profile::precision()] {
            p.validate().unwrap();
        }
        let p = Profile::paper();
        assert_eq!(p.cycles_per_iteration(), 100);
        assert!((p.iterations_per_unit(500.0) - 10.0).abs() < 1e-12);
        assert!((p.max_joint_rate_rad_s() - 0.006f64.to_radians() * 50_000.0).abs() < 1e-9);
        assert_eq!(Profile::precision().cycles_per_iteration(), 50);
    }

    #[test]
    fn toml_overrides_a_base() {
        let p = Profile::from_toml_str(
            "base = \"precision\"\nname = \"x\"\n[dead_band]\nposition_mm = 0.01\n",
        )
        .unwrap();
        assert_eq!(p.name, "x");
        assert_eq!(p.counts_per_turn, 131_072);
        assert_eq!(p.dead_band.position_mm, 0.01);
        assert_eq!(p.dead_band.orientation, 0.0);
        assert!(Profile::from_toml_str("counts_per_turn = 1001").is_err());
        assert!(Profile::from_toml_str("bogus = 1").is_err());
        assert!(Profile::from_toml_str("base = \"nope\"").is_err());
    }
}
