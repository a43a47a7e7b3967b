//! The table PROM images: one sine table per scale, built from the arm and the profile.
//!
//! Every table `T` holds `N = counts_per_turn` words, `T[i] = round(scale * sin(2 pi i / N))`
//! (rounded half away from zero), read at the index the index adder forms; a cosine is the sine
//! a quarter turn on (`N/4` added to the index). The words are exactly what the machine's PROMs
//! hold, in the machine's table slots ([`TableId::slot`]).
//!
//! | slot | table | scale | unit | used for |
//! |---|---|---|---|---|
//! | 1 | `A1` | a1 | fine position LSB | Z, 2X, 2Y, ZAM |
//! | 2 | `A2` | a2 | fine position LSB | Z, 2X, 2Y, ZAM, ARM |
//! | 3 | `A3` | a3 | fine position LSB | Z, 2X, 2Y, ZAM, ARM |
//! | 4 | `R12` | 2 a1 a2 / m | R^2 LSB | GR^2 (looked up m times, see [`Tables::r12_repeat`]) |
//! | 5 | `R13` | 2 a1 a3 | R^2 LSB | GR^2 |
//! | 6 | `R23` | 2 a2 a3 | R^2 LSB | GR^2 |
//! | 7 | `U` | 2^K | orientation LSB | 2 SS, 2 SMC, 4 CSC |
//! | 8 | `U2` | 2^(K+1) | orientation LSB | 2 C5, 4 CSC, the 2 az register |
//! | 9 | `U4` | 2^(K+2) | orientation LSB | 4 C6 |
//!
//! The sine is evaluated on the first octant only and unfolded by symmetry, so the images obey
//! `T[N/2 - i] = T[i]`, `T[N - i] = -T[i]` and `T[N/4 + i] = T[N/4 - i]` exactly, whatever the
//! platform's last-bit behaviour of `sin` and `cos` near the octant's end.

use crate::kinematics::Geometry;
use crate::profile::Profile;
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt;

/// The tables of the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
pub enum TableId {
    /// `a1 sin`, fine position units.
    A1,
    /// `a2 sin`, fine position units.
    A2,
    /// `a3 sin`, fine position units.
    A3,
    /// `(2 a1 a2 / m) cos` of theta3, R^2 units.
    R12,
    /// `2 a1 a3 cos` of theta34, R^2 units.
    R13,
    /// `2 a2 a3 cos` of theta4, R^2 units.
    R23,
    /// Unit sine, `2^K`.
    U,
    /// Twice the unit sine, `2^(K+1)`.
    U2,
    /// Four times the unit sine, `2^(K+2)`.
    U4,
    /// `(a1 dtheta / 2) sin`, fine position units: half the tool point's move per theta2 step,
    /// a1's part (the half-step band of theta2, `Theta2Band::HalfStep`).
    H1,
    /// `(a2 dtheta / 2) sin`, fine position units.
    H2,
    /// `(a3 dtheta / 2) sin`, fine position units.
    H3,
}

impl TableId {
    /// Every table, in slot order.
    pub const ALL: [TableId; 12] = [
        TableId::A1,
        TableId::A2,
        TableId::A3,
        TableId::R12,
        TableId::R13,
        TableId::R23,
        TableId::U,
        TableId::U2,
        TableId::U4,
        TableId::H1,
        TableId::H2,
        TableId::H3,
    ];

    /// The PROM slot (the microword's `tab` value, 1..=15).
    pub fn slot(self) -> u8 {
        self as u8 + 1
    }

    /// The table's name.
    pub fn name(self) -> &'static str {
        match self {
            TableId::A1 => "A1",
            TableId::A2 => "A2",
            TableId::A3 => "A3",
            TableId::R12 => "R12",
            TableId::R13 => "R13",
            TableId::R23 => "R23",
            TableId::U => "U",
            TableId::U2 => "U2",
            TableId::U4 => "U4",
            TableId::H1 => "H1",
            TableId::H2 => "H2",
            TableId::H3 => "H3",
        }
    }
}

impl fmt::Display for TableId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One PROM image with its metadata.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// Which table.
    pub id: TableId,
    /// Name (as [`TableId::name`]).
    pub name: &'static str,
    /// PROM slot, 1..=15.
    pub slot: u8,
    /// Amplitude: the word for a quarter turn, before rounding.
    pub scale: f64,
    /// What the amplitude is, in words.
    pub meaning: String,
    /// The words, `words[i] = round(scale * sin(2 pi i / N))`.
    pub words: Vec<i32>,
}

/// Why the tables cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableError {
    /// A table's amplitude does not fit a 32-bit word.
    #[error("table {table}: amplitude {scale:.3e} does not fit a 32-bit word (profile {profile})")]
    TooLarge {
        /// Table.
        table: TableId,
        /// Amplitude.
        scale: f64,
        /// Profile name.
        profile: String,
    },
    /// The table depth is not a multiple of 4 (the quarter-turn offset must be exact).
    #[error("counts_per_turn = {0} is not a multiple of 4")]
    Depth(u32),
}

/// All table images of one arm and profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tables {
    /// Words per table, the counts per turn.
    pub counts_per_turn: u32,
    /// How many lookups of `R12` make the term `2 a1 a2 c3`: 1, or more when `2 a1 a2` does not
    /// fit a word in the profile's R^2 scale and the table holds a part of it.
    pub r12_repeat: u32,
    tables: Vec<Table>,
}

/// Largest amplitude a table may have: the sum of a few of them must stay well inside 31 bits.
const MAX_SCALE: f64 = (1u64 << 31) as f64 * 0.75;

/// `sin(2 pi i / n)` for `i` in `0..=n/4`, from the octant nearest to 0. The one rational value
/// inside the first octant, `sin 30° = 1/2`, is exact (f64 gives 0.49999999999999994, which would
/// round a tie the wrong way).
fn first_quadrant_sine(i: u32, n: u32) -> f64 {
    let (i, n) = (i as u64, n as u64);
    if 12 * i == n {
        0.5
    } else if 8 * i <= n {
        (2.0 * PI * i as f64 / n as f64).sin()
    } else {
        (2.0 * PI * (n / 4 - i) as f64 / n as f64).cos()
    }
}

/// `round(scale * sin(2 pi i / n))`, unfolded from the first quadrant (`n` a multiple of 4).
pub fn sine_word(scale: f64, i: u32, n: u32) -> i32 {
    let i = i % n;
    let quarter = n / 4;
    let (negative, j) = match i / quarter {
        0 => (false, i),
        1 => (false, 2 * quarter - i),
        2 => (true, i - 2 * quarter),
        _ => (true, n - i),
    };
    let v = (scale * first_quadrant_sine(j, n)).round() as i32;
    if negative { -v } else { v }
}

impl Tables {
    /// Builds every table for `geometry` and `profile`.
    pub fn build(geometry: &Geometry, profile: &Profile) -> Result<Tables, TableError> {
        let n = profile.counts_per_turn;
        if n % 4 != 0 || n == 0 {
            return Err(TableError::Depth(n));
        }
        let (a1, a2, a3) = (geometry.a1, geometry.a2, geometry.a3);
        let fine = 1.0 / profile.fine_unit_mm();
        let r2 = 1.0 / profile.r2_lsb_mm2();
        let k = profile.orientation_scale();
        // 2 a1 a2 c3 is the largest term: when it does not fit a word, the table holds a part of
        // it and the term is looked up that many times (one more cycle each).
        let r12_repeat = ((2.0 * a1 * a2 * r2 / MAX_SCALE).ceil() as u32).clamp(1, 4);
        let mut tables = Vec::with_capacity(TableId::ALL.len());
        for id in TableId::ALL {
            let (scale, meaning) = match id {
                TableId::A1 => (
                    a1 * fine,
                    format!("a1 = {a1} mm in {} mm", profile.fine_unit_mm()),
                ),
                TableId::A2 => (
                    a2 * fine,
                    format!("a2 = {a2} mm in {} mm", profile.fine_unit_mm()),
                ),
                TableId::A3 => (
                    a3 * fine,
                    format!("a3 = {a3} mm in {} mm", profile.fine_unit_mm()),
                ),
                TableId::R12 => (
                    2.0 * a1 * a2 * r2 / r12_repeat as f64,
                    format!("2 a1 a2 / {r12_repeat} in {} mm^2", profile.r2_lsb_mm2()),
                ),
                TableId::R13 => (
                    2.0 * a1 * a3 * r2,
                    format!("2 a1 a3 in {} mm^2", profile.r2_lsb_mm2()),
                ),
                TableId::R23 => (
                    2.0 * a2 * a3 * r2,
                    format!("2 a2 a3 in {} mm^2", profile.r2_lsb_mm2()),
                ),
                TableId::U => (k, format!("1 in 2^-{}", profile.orientation_bits)),
                TableId::U2 => (2.0 * k, format!("2 in 2^-{}", profile.orientation_bits)),
                TableId::U4 => (4.0 * k, format!("4 in 2^-{}", profile.orientation_bits)),
                TableId::H1 | TableId::H2 | TableId::H3 => {
                    let (name, a) = match id {
                        TableId::H1 => ("a1", a1),
                        TableId::H2 => ("a2", a2),
                        _ => ("a3", a3),
                    };
                    (
                        a * profile.dtheta_rad() / 2.0 * fine,
                        format!("{name} dtheta / 2 in {} mm", profile.fine_unit_mm()),
                    )
                }
            };
            if scale.is_nan() || scale.abs() > MAX_SCALE {
                return Err(TableError::TooLarge {
                    table: id,
                    scale,
                    profile: profile.name.clone(),
                });
            }
            let words = (0..n).map(|i| sine_word(scale, i, n)).collect();
            tables.push(Table {
                id,
                name: id.name(),
                slot: id.slot(),
                scale,
                meaning,
                words,
            });
        }
        Ok(Tables {
            counts_per_turn: n,
            r12_repeat,
            tables,
        })
    }

    /// The word at `index` (already reduced modulo N by the index adder) of table `id`.
    #[inline]
    pub fn lookup(&self, id: TableId, index: u32) -> i32 {
        self.tables[id as usize].words[index as usize]
    }

    /// One table with its metadata.
    pub fn table(&self, id: TableId) -> &Table {
        &self.tables[id as usize]
    }

    /// Every table, in slot order.
    pub fn iter(&self) -> impl Iterator<Item = &Table> {
        self.tables.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_word_symmetry_small() {
        let n = 64;
        for i in 0..n {
            assert_eq!(sine_word(1000.0, n - i, n), -sine_word(1000.0, i, n));
            assert_eq!(
                sine_word(1000.0, (n / 2 + n - i) % n, n),
                sine_word(1000.0, i, n)
            );
        }
        assert_eq!(sine_word(1000.0, 16, 64), 1000);
        assert_eq!(sine_word(1000.0, 48, 64), -1000);
        assert_eq!(sine_word(1000.0, 0, 64), 0);
    }
}
