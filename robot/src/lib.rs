//! The robot and the interpolation algorithm on the host: the yardstick.
//!
//! * [`kinematics`]: the paper's 6-axis elbow robot (a1 = 500, a2 = 400, a3 = 40 mm), forward and
//!   inverse kinematics, working range and singularity checks.
//! * [`job`]: motion jobs (lines and arcs with feed, ramp and held orientation), their TOML file
//!   format, the built-in default suite, and the checks that refuse a job before it runs.
//! * [`dda`]: Koren's DDA for 3-D lines and 2-D arcs in integer position units, paced per tracking
//!   iteration by a feed-rate accumulator, with acceleration and deceleration.
//! * [`profile`]: the parameter sets (`paper`, `precision`) as data.
//! * [`tables`]: the table PROM contents (sine tables scaled per link, per reach term, per unit).
//! * [`track`]: the tracking algorithm (sign tests, no inverse Jacobian) in floating point and in
//!   bit-exact fixed point, the golden model of the microprogram.
//! * [`measure`]: path error, orientation error, joint rates, lost-tracking detection and reports.
//! * [`random`]: seeded random reachable jobs (lines and arcs) in named regions across the
//!   working range, for studies.

pub mod dda;
pub mod job;
pub mod kinematics;
pub mod measure;
pub mod profile;
pub mod random;
pub mod tables;
pub mod track;
