//! The fixed-point iteration as data: every table term, register operand, lever and dead band
//! of the six decisions, in the order the machine does them.
//!
//! [`IterationProgram::new`] builds the list for one set of tables; the fixed-point tracker
//! executes it term by term, [`IterationProgram::cycles`] counts its cycles and
//! [`IterationProgram::listing_markdown`] prints it for `docs/algorithm.md`. The microprogram
//! implements the same list: one table lookup and one ALU add per term.

use crate::profile::{BandWord, Profile, Theta2Band, Theta2Lever};
use crate::tables::{TableId, Tables};
use serde::Serialize;
use std::fmt::{self, Write as _};

/// An index adder operand: a joint counter or one of the sums the angle unit forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum AngleSource {
    /// 0.
    Zero,
    /// theta1.
    T1,
    /// theta2.
    T2,
    /// theta3.
    T3,
    /// theta4.
    T4,
    /// theta5.
    T5,
    /// theta6.
    T6,
    /// theta2 + theta3.
    T23,
    /// theta3 + theta4.
    T34,
    /// theta2 + theta3 + theta4.
    T234,
}

impl AngleSource {
    /// The name the microword uses (`ZERO`, `T1`, ..., `T234`).
    pub fn name(self) -> &'static str {
        match self {
            AngleSource::Zero => "ZERO",
            AngleSource::T1 => "T1",
            AngleSource::T2 => "T2",
            AngleSource::T3 => "T3",
            AngleSource::T4 => "T4",
            AngleSource::T5 => "T5",
            AngleSource::T6 => "T6",
            AngleSource::T23 => "T23",
            AngleSource::T34 => "T34",
            AngleSource::T234 => "T234",
        }
    }

    /// The operand's value in counts `0..n` for the counters `c` (the angle unit's adders).
    #[inline]
    pub fn value(self, c: &[u32; 6], n: u32) -> u32 {
        let sum = |a: u32, b: u32| {
            let s = a + b;
            if s >= n { s - n } else { s }
        };
        match self {
            AngleSource::Zero => 0,
            AngleSource::T1 => c[0],
            AngleSource::T2 => c[1],
            AngleSource::T3 => c[2],
            AngleSource::T4 => c[3],
            AngleSource::T5 => c[4],
            AngleSource::T6 => c[5],
            AngleSource::T23 => sum(c[1], c[2]),
            AngleSource::T34 => sum(c[2], c[3]),
            AngleSource::T234 => sum(sum(c[1], c[2]), c[3]),
        }
    }
}

/// The constant angle registers K0..K7, loaded by the host at job start (counts).
///
/// K0 reads zero. With the approach vector `a = (cos psi cos alpha, cos psi sin alpha, sin psi)`
/// and the orientation vector `o = (cos chi cos beta, cos chi sin beta, sin chi)`:
/// K1 = psi - alpha, K2 = -alpha - psi, K3 = chi - beta, K4 = -beta - chi, K5 = chi; K6 and K7
/// are unused (zero).
pub mod kreg {
    /// Zero.
    pub const ZERO: u8 = 0;
    /// psi - alpha.
    pub const PSI_MINUS_ALPHA: u8 = 1;
    /// -alpha - psi.
    pub const MINUS_ALPHA_MINUS_PSI: u8 = 2;
    /// chi - beta.
    pub const CHI_MINUS_BETA: u8 = 3;
    /// -beta - chi.
    pub const MINUS_BETA_MINUS_CHI: u8 = 4;
    /// chi.
    pub const CHI: u8 = 5;
    /// Names, by register number.
    pub const NAMES: [&str; 8] = [
        "0",
        "psi-alpha",
        "-alpha-psi",
        "chi-beta",
        "-beta-chi",
        "chi",
        "-",
        "-",
    ];
}

/// One table term of a sum: `± T[(P + s Q + K + c N/4) mod N]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Term {
    /// The table.
    pub table: TableId,
    /// Index adder operand P.
    pub p: AngleSource,
    /// Sign of Q in the index: true for minus.
    pub minus_q: bool,
    /// Index adder operand Q.
    pub q: AngleSource,
    /// Constant angle register, 0..=7.
    pub k: u8,
    /// Add a quarter turn (read the sine table as a cosine).
    pub cos: bool,
    /// Subtract the word from the accumulator instead of adding it.
    pub subtract: bool,
}

impl Term {
    fn new(
        table: TableId,
        p: AngleSource,
        minus_q: bool,
        q: AngleSource,
        k: u8,
        cos: bool,
        subtract: bool,
    ) -> Term {
        Term {
            table,
            p,
            minus_q,
            q,
            k,
            cos,
            subtract,
        }
    }

    /// `+ T[P]` or `+ T[P + N/4]`.
    fn plus(table: TableId, p: AngleSource, cos: bool) -> Term {
        Term::new(table, p, false, AngleSource::Zero, 0, cos, false)
    }

    /// The same term subtracted.
    fn negated(self) -> Term {
        Term {
            subtract: !self.subtract,
            ..self
        }
    }

    /// The table index for counters `c` and constant registers `k`, counts per turn `n`: the
    /// index adder with its modulo-N correction.
    #[inline]
    pub fn index(&self, c: &[u32; 6], k: &[u32; 8], n: u32) -> u32 {
        let n64 = n as u64;
        let p = self.p.value(c, n) as u64;
        let q = self.q.value(c, n) as u64;
        let q = if self.minus_q { (n64 - q) % n64 } else { q };
        let quarter = if self.cos { n64 / 4 } else { 0 };
        ((p + q + k[self.k as usize] as u64 + quarter) % n64) as u32
    }
}

impl fmt::Display for Term {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {}[{} {} {} + K{}{}]",
            if self.subtract { '-' } else { '+' },
            self.table,
            self.p.name(),
            if self.minus_q { '-' } else { '+' },
            self.q.name(),
            self.k,
            if self.cos { " + N/4" } else { "" }
        )
    }
}

/// A register of the Am2901 file that a decision starts its sum from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Register {
    /// `CR^2 - (a1^2 + a2^2 + a3^2)`, R^2 units, modulo 2^32.
    Cr2m,
    /// Reference Z, fine position units.
    Zf,
    /// Twice the reference X, fine position units.
    X2f,
    /// Twice the reference Y, fine position units.
    Y2f,
    /// `2 az = 2^(K+1) sin psi`, loaded at job start.
    Az2,
}

impl Register {
    /// Name, for listings.
    pub fn name(self) -> &'static str {
        match self {
            Register::Cr2m => "CR2M",
            Register::Zf => "ZF",
            Register::X2f => "X2F",
            Register::Y2f => "Y2F",
            Register::Az2 => "AZ2",
        }
    }
}

/// How a decision's accumulator starts, in the cycle of its first term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Start {
    /// From zero (the first term is loaded).
    Zero,
    /// From the register.
    Plus(Register),
    /// From the negated register (the first term minus the register).
    Minus(Register),
}

/// Where a joint's lever sign comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Lever {
    /// The sign of a table sum (the step former's FSIGN: negative when the sum's sign bit is
    /// set, otherwise positive).
    Sum {
        /// What the sum is.
        name: &'static str,
        /// Its terms.
        terms: Vec<Term>,
    },
    /// From the theta1 comparator S1NEG: `+1` when sin theta1 < 0, else `-1` (`-sign(s1)`).
    MinusSignS1,
    /// From the theta1 comparator C1NEG: `-1` when cos theta1 < 0, else `+1` (`sign(c1)`).
    SignC1,
    /// Constant `+1` in the working range.
    Plus,
    /// Constant `-1` in the working range.
    Minus,
}

/// One joint's decision: the quantity `E` (a sum of table terms and a register), its dead band
/// and its lever; the step is `-lever * sign(E)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// The joint, 0 for theta1.
    pub joint: usize,
    /// What E is.
    pub quantity: &'static str,
    /// The accumulator's start.
    pub start: Start,
    /// The table terms, in order.
    pub terms: Vec<Term>,
    /// Which dead band applies to E.
    pub band: BandWord,
    /// The band is the lever sum's value, not the profile's constant (theta2's half-step band:
    /// the sum's tables are scaled so that it is half a step's change of E).
    pub band_from_lever: bool,
    /// The lever.
    pub lever: Lever,
}

impl Decision {
    /// Evaluates E for counters `c` (wrapping 32-bit arithmetic, the machine's order).
    #[inline]
    pub fn evaluate(
        &self,
        tables: &Tables,
        c: &[u32; 6],
        k: &[u32; 8],
        registers: &impl Fn(Register) -> i32,
    ) -> i32 {
        sum_terms(self.start_value(registers), &self.terms, tables, c, k)
    }

    /// The accumulator's start: 0, or a register or its negation (modulo 2^32).
    #[inline]
    fn start_value(&self, registers: &impl Fn(Register) -> i32) -> i32 {
        match self.start {
            Start::Zero => 0,
            Start::Plus(r) => registers(r),
            Start::Minus(r) => registers(r).wrapping_neg(),
        }
    }

    /// E halved as the Am2901 halves the word that adds the last term (`RAMD` with the
    /// arithmetic linkage): the true 33-bit result of that add, less its low bit, with the true
    /// sign shifted in. The switched elevation test reads the other lateral decision so
    /// (`Theta2Switch`).
    pub fn evaluate_halved(
        &self,
        tables: &Tables,
        c: &[u32; 6],
        k: &[u32; 8],
        registers: &impl Fn(Register) -> i32,
    ) -> i32 {
        let Some((last, rest)) = self.terms.split_last() else {
            return self.evaluate(tables, c, k, registers) >> 1;
        };
        let d = i64::from(tables.lookup(last.table, last.index(c, k, tables.counts_per_turn)));
        let start = self.start_value(registers);
        // The last word's other operand: the sum so far, or (a one-term sum) the start as the
        // ALU takes it, `D - r` for a negated register.
        let a = match (self.start, rest.is_empty()) {
            (Start::Minus(r), true) => -i64::from(registers(r)),
            (_, true) => i64::from(start),
            (_, false) => i64::from(sum_terms(start, rest, tables, c, k)),
        };
        let full = if last.subtract { a - d } else { a + d };
        (full >> 1) as i32
    }
}

/// Adds the terms to `acc`, modulo 2^32.
#[inline]
pub fn sum_terms(mut acc: i32, terms: &[Term], tables: &Tables, c: &[u32; 6], k: &[u32; 8]) -> i32 {
    let n = tables.counts_per_turn;
    for t in terms {
        let v = tables.lookup(t.table, t.index(c, k, n));
        acc = if t.subtract {
            acc.wrapping_sub(v)
        } else {
            acc.wrapping_add(v)
        };
    }
    acc
}

/// The whole iteration: the decisions in machine order (theta3, theta2, theta1 by X or by Y,
/// theta4, theta5, theta6).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationProgram {
    /// theta3: `HCR = CR^2 - GR^2`, lever `sign(ARM)`.
    pub theta3: Decision,
    /// theta2: `Z - Zref`, lever `sign(ZAM)`.
    pub theta2: Decision,
    /// theta1 matching X: `2X - 2Xref`, lever `-sign(s1)`.
    pub theta1_x: Decision,
    /// theta1 matching Y: `2Y - 2Yref`, lever `sign(c1)`.
    pub theta1_y: Decision,
    /// theta4: `2 S234 S5 - 2 az`, lever `+1`.
    pub theta4: Decision,
    /// theta5: `2 C5 - 2 SMC`, lever `-1`.
    pub theta5: Decision,
    /// theta6: `4 C6 - 4 CSC`, lever `-1`.
    pub theta6: Decision,
    /// The switched elevation test for theta2, if the profile asks for it (the paper profile
    /// does; the microprogram runs it with the half-step band, `interp::codegen`'s tail).
    pub theta2_switch: Option<Theta2Switch>,
}

/// The sums the switched elevation test for theta2 reads besides theta2's and the other
/// lateral decision's E (`Profile::elevation_switch`): theta2 on the Z error where |Z| <= r/2,
/// on the Z error plus the radial error (signed by Z) up to |Z| = 2r, on the radial error
/// above, with the half-step band of the same weights. The region compares and the sign of Z
/// read the band's sums, which are in proportion to Z and r: the test needs no Z or r word
/// (with the same worst path errors on three random sets as with them). r is taken as
/// positive (the working range keeps r >= 200 mm).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Theta2Switch {
    /// `r dtheta / 2`: `h1 c2 + h2 c23 + h3 c234` (the half-step band's lever sum).
    pub r_band: Vec<Term>,
    /// `Z dtheta / 2`: `h1 s2 + h2 s23 + h3 s234`.
    pub z_band: Vec<Term>,
}

/// The cycle estimate of one iteration (the microprogram is the measurement).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct CycleEstimate {
    /// Table terms, one cycle each (levers included).
    pub lookups: u32,
    /// Cycles before the first table word is on the D bus (the table latency).
    pub pipeline_fill: u32,
    /// Two more cycles per decision with a non-zero dead band (`E - D` and `E + D`, not stored).
    pub dead_band: u32,
    /// The switched elevation test's tail on its longest path ([`SWITCH_TAIL_CYCLES`], in
    /// place of theta2's two band words), 0 without it; its lookups are in `lookups`.
    pub switch_tail: u32,
    /// Reference update per DDA axis step: 2 cycles for CR^2, 1 for the fine word.
    pub per_axis_step: u32,
    /// The DDA's own work in an iteration with a clock (an estimate, see [`DDA_CYCLES`]).
    pub dda: u32,
    /// Everything with no DDA clock: lookups, fill, dead bands and the feed-rate accumulator.
    pub best: u32,
    /// Everything with a DDA clock that steps all three axes (with a phased DDA, its largest
    /// part): the worst iteration. The microprogram's static bound is the measurement.
    pub worst: u32,
    /// The profile's cycles per iteration.
    pub available: u32,
}

/// Table latency of the machine (`MachineConfig::table_latency`).
pub const TABLE_LATENCY: u32 = 2;

/// Cycles of the switched elevation test's tail on its longest path (Z and r both weigh): the
/// two region compares, the band of both terms, their E and the two band tests. The Z test's
/// two band words are not run with it. `interp::codegen` generates the tail.
pub const SWITCH_TAIL_CYCLES: u32 = 6;

/// The DDA's cycles in an iteration, estimated from the register operations `robot::dda`
/// lists for a line: the deceleration compare, the ramp add and its limit compare, and the
/// feed-rate accumulator add (4, every iteration); on a clock the clock counters (2) and one
/// remainder add per axis (3).
pub const DDA_CYCLES: (u32, u32) = (4, 9);

impl IterationProgram {
    /// The decisions for `tables` (the repeat of the R12 term depends on the profile's R^2 scale)
    /// and the theta2 lever rule.
    pub fn new(
        tables: &Tables,
        theta2_lever: Theta2Lever,
        theta2_band: Theta2Band,
    ) -> IterationProgram {
        IterationProgram::with_switch(tables, theta2_lever, theta2_band, false)
    }

    /// [`IterationProgram::new`], with the switched elevation test for theta2 when `switch` (its
    /// sums read the H tables).
    pub fn with_switch(
        tables: &Tables,
        theta2_lever: Theta2Lever,
        theta2_band: Theta2Band,
        switch: bool,
    ) -> IterationProgram {
        use AngleSource::*;
        use TableId::*;
        let t = Term::new;
        let mut reach = Vec::new();
        for _ in 0..tables.r12_repeat {
            reach.push(Term::plus(R12, T3, true).negated());
        }
        reach.push(Term::plus(R13, T34, true).negated());
        reach.push(Term::plus(R23, T4, true).negated());
        let theta3 = Decision {
            joint: 2,
            quantity: "HCR = CR^2 - GR^2",
            start: Start::Plus(Register::Cr2m),
            terms: reach,
            band: BandWord::Reach,
            band_from_lever: false,
            lever: Lever::Sum {
                name: "ARM = a2 s3 + a3 s34",
                terms: vec![Term::plus(A2, T3, false), Term::plus(A3, T34, false)],
            },
        };
        // The arm's sums over its three links: `t1 x2 + t2 x23 + t3 x234` for the link tables
        // `[t1, t2, t3]` (A: the lengths, H: half a step's motion) and x = s or (`cos`) c.
        let arm = |tables: [TableId; 3], cos: bool| -> Vec<Term> {
            tables
                .into_iter()
                .zip([T2, T23, T234])
                .map(|(table, p)| Term::plus(table, p, cos))
                .collect()
        };
        let theta2 = Decision {
            joint: 1,
            quantity: "Z - Zref",
            start: Start::Minus(Register::Zf),
            terms: arm([A1, A2, A3], false),
            band: BandWord::Z,
            band_from_lever: theta2_band == Theta2Band::HalfStep,
            lever: match (theta2_lever, theta2_band) {
                (Theta2Lever::Zam, Theta2Band::Constant) => Lever::Sum {
                    name: "ZAM = r = a1 c2 + a2 c23 + a3 c234",
                    terms: arm([A1, A2, A3], true),
                },
                (_, Theta2Band::HalfStep) => Lever::Sum {
                    name: "ZAM dtheta / 2 = h1 c2 + h2 c23 + h3 c234",
                    terms: arm([H1, H2, H3], true),
                },
                (Theta2Lever::Constant, _) => Lever::Plus,
            },
        };
        // 2 r c1 = sum_i a_i [cos(th1 + Th_i) + cos(th1 - Th_i)], 2 r s1 likewise with sines.
        let lateral = |cos: bool| {
            let mut v = Vec::new();
            for (table, q) in [(A1, T2), (A2, T23), (A3, T234)] {
                v.push(t(table, T1, false, q, 0, cos, false));
                v.push(t(table, T1, true, q, 0, cos, false));
            }
            v
        };
        let theta1_x = Decision {
            joint: 0,
            quantity: "2X - 2Xref",
            start: Start::Minus(Register::X2f),
            terms: lateral(true),
            band: BandWord::Lateral,
            band_from_lever: false,
            lever: Lever::MinusSignS1,
        };
        let theta1_y = Decision {
            joint: 0,
            quantity: "2Y - 2Yref",
            start: Start::Minus(Register::Y2f),
            terms: lateral(false),
            band: BandWord::Lateral,
            band_from_lever: false,
            lever: Lever::SignC1,
        };
        // 2 S234 S5 = cos(th234 - th5) - cos(th234 + th5).
        let theta4 = Decision {
            joint: 3,
            quantity: "2 S234 S5 - 2 az",
            start: Start::Minus(Register::Az2),
            terms: vec![
                t(U, T234, true, T5, 0, true, false),
                t(U, T234, false, T5, 0, true, true),
            ],
            band: BandWord::Orientation2,
            band_from_lever: false,
            lever: Lever::Plus,
        };
        // 2 SMC = 2 cos psi sin(th1 - alpha) = sin(th1 + psi - alpha) + sin(th1 - alpha - psi).
        let theta5 = Decision {
            joint: 4,
            quantity: "2 C5 - 2 SMC",
            start: Start::Zero,
            terms: vec![
                Term::plus(U2, T5, true),
                t(U, T1, false, Zero, kreg::PSI_MINUS_ALPHA, false, true),
                t(U, T1, false, Zero, kreg::MINUS_ALPHA_MINUS_PSI, false, true),
            ],
            band: BandWord::Orientation2,
            band_from_lever: false,
            lever: Lever::Minus,
        };
        // 4 CSC = 4 C234 sin chi - 4 S234 cos chi cos(th1 - beta)
        //       = 2 sin(th234 + chi) + 2 sin(chi - th234)
        //         - sin(th234 + th1 + chi - beta) - sin(th234 + th1 - beta - chi)
        //         + sin(th1 - th234 + chi - beta) + sin(th1 - th234 - beta - chi).
        let theta6 = Decision {
            joint: 5,
            quantity: "4 C6 - 4 CSC",
            start: Start::Zero,
            terms: vec![
                Term::plus(U4, T6, true),
                t(U2, T234, false, Zero, kreg::CHI, false, true),
                t(U2, Zero, true, T234, kreg::CHI, false, true),
                t(U, T234, false, T1, kreg::CHI_MINUS_BETA, false, false),
                t(U, T234, false, T1, kreg::MINUS_BETA_MINUS_CHI, false, false),
                t(U, T1, true, T234, kreg::CHI_MINUS_BETA, false, true),
                t(U, T1, true, T234, kreg::MINUS_BETA_MINUS_CHI, false, true),
            ],
            band: BandWord::Orientation4,
            band_from_lever: false,
            lever: Lever::Minus,
        };
        let theta2_switch = switch.then(|| Theta2Switch {
            r_band: arm([H1, H2, H3], true),
            z_band: arm([H1, H2, H3], false),
        });
        IterationProgram {
            theta3,
            theta2,
            theta1_x,
            theta1_y,
            theta4,
            theta5,
            theta6,
            theta2_switch,
        }
    }

    /// The decisions one iteration runs, in order, with theta1 matching X (`true`) or Y.
    pub fn decisions(&self, match_x: bool) -> [&Decision; 6] {
        [
            &self.theta3,
            &self.theta2,
            if match_x {
                &self.theta1_x
            } else {
                &self.theta1_y
            },
            &self.theta4,
            &self.theta5,
            &self.theta6,
        ]
    }

    /// Counts the cycles of one iteration for `profile` (its dead bands and cycles available).
    pub fn cycles(&self, profile: &Profile) -> CycleEstimate {
        let decisions = self.decisions(true);
        let lookups = decisions
            .iter()
            .map(|d| {
                d.terms.len()
                    + match &d.lever {
                        Lever::Sum { terms, .. } => terms.len(),
                        _ => 0,
                    }
            })
            .sum::<usize>() as u32
            + self
                .theta2_switch
                .as_ref()
                .map_or(0, |w| w.z_band.len() + self.theta1_y.terms.len()) as u32;
        let switched = |d: &Decision| d.joint == 1 && self.theta2_switch.is_some();
        let dead_band = 2 * decisions
            .iter()
            .filter(|d| !switched(d))
            .filter(|d| d.band_from_lever || profile.dead_band.lsb(d.band, profile) != 0)
            .count() as u32;
        let switch_tail = if self.theta2_switch.is_some() {
            SWITCH_TAIL_CYCLES
        } else {
            0
        };
        let per_axis_step = 3;
        // The strobe rides on the word of the last term.
        let fixed = lookups + TABLE_LATENCY + dead_band + switch_tail;
        CycleEstimate {
            lookups,
            pipeline_fill: TABLE_LATENCY,
            dead_band,
            switch_tail,
            per_axis_step,
            dda: DDA_CYCLES.1,
            best: fixed + DDA_CYCLES.0,
            // A phased DDA (`dda_phases = 4`) does one part a period's iteration: the ramp and
            // the accumulator, or one axis step with a clock counter.
            worst: fixed
                + if profile.dda_phases > 1 {
                    DDA_CYCLES.0.max(per_axis_step + 2)
                } else {
                    3 * per_axis_step + DDA_CYCLES.1
                },
            available: profile.cycles_per_iteration(),
        }
    }

    /// The operation list of one iteration for `profile`, cycle by cycle, as Markdown (for
    /// `docs/algorithm.md`): every lookup with its index adder operands, every ALU operation and
    /// what the step former latches.
    pub fn listing_markdown(&self, profile: &Profile) -> String {
        let mut s = String::new();
        let mut cycle = 0u32;
        s.push_str("| cycle | joint | ALU (F = ...) | table | P | s | Q | K | c | step former |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
        let lookup_row =
            |s: &mut String, cycle: &str, joint: usize, alu: &str, t: &Term, latch: &str| {
                let _ = writeln!(
                    s,
                    "| {cycle} | theta{} | {alu} | {} | {} | {} | {} | K{} ({}) | {} | {latch} |",
                    joint + 1,
                    t.table,
                    t.p.name(),
                    if t.minus_q { "-" } else { "+" },
                    t.q.name(),
                    t.k,
                    kreg::NAMES[t.k as usize],
                    u8::from(t.cos),
                );
            };
        let alu_row = |s: &mut String, cycle: &str, joint: usize, alu: &str, latch: &str| {
            let _ = writeln!(
                s,
                "| {cycle} | theta{} | {alu} | | | | | | | {latch} |",
                joint + 1
            );
        };
        let switched = self.theta2_switch.is_some();
        let emit = |s: &mut String, d: &Decision, cycle: &mut u32, mark: &str| {
            let j = d.joint + 1;
            if let (true, Lever::Sum { name, terms }) = (d.band_from_lever, &d.lever) {
                // The half-step band: the lever sum first, in Q; then E; then E against Q (with
                // the switched elevation test, its tail does).
                let switch = switched && d.joint == 1;
                for (i, t) in terms.iter().enumerate() {
                    let alu = if i == 0 { "Q = T" } else { "Q = Q + T" };
                    let latch = match (i + 1 == terms.len(), switch) {
                        (true, false) => format!("FSIGN: lever{j} = sign({name}); Q = the band"),
                        (true, true) => format!("Q = {name} (the switched test's)"),
                        _ => String::new(),
                    };
                    *cycle += 1;
                    lookup_row(s, &format!("{cycle}{mark}"), d.joint, alu, t, &latch);
                }
                for (i, t) in d.terms.iter().enumerate() {
                    let op = if t.subtract { "- T" } else { "+ T" };
                    let alu = match (i, d.start) {
                        (0, Start::Plus(r)) => format!("{} {op}", r.name()),
                        (0, Start::Minus(r)) => format!("-{} {op}", r.name()),
                        (0, Start::Zero) => op.trim_start_matches("+ ").to_string(),
                        _ => format!("F {op}"),
                    };
                    let latch = if switch && i + 1 == d.terms.len() {
                        format!("EZ = E = {}", d.quantity)
                    } else {
                        String::new()
                    };
                    *cycle += 1;
                    lookup_row(s, &format!("{cycle}{mark}"), d.joint, &alu, t, &latch);
                }
                if switch {
                    return;
                }
                *cycle += 1;
                alu_row(
                    s,
                    &format!("{cycle}{mark}"),
                    d.joint,
                    "E - Q (not stored)",
                    &format!("EHI: err{j} = +1 if F > 0, else 0; E = {}", d.quantity),
                );
                *cycle += 1;
                alu_row(
                    s,
                    &format!("{cycle}{mark}"),
                    d.joint,
                    "E + Q (not stored)",
                    &format!("ELO: err{j} = -1 if F < 0"),
                );
                return;
            }
            let band = profile.dead_band.lsb(d.band, profile);
            let n = d.terms.len();
            for (i, t) in d.terms.iter().enumerate() {
                let op = if t.subtract { "- T" } else { "+ T" };
                let alu = match (i, d.start) {
                    (0, Start::Zero) => {
                        if t.subtract {
                            "-T".to_string()
                        } else {
                            "T".to_string()
                        }
                    }
                    (0, Start::Plus(r)) => format!("{} {op}", r.name()),
                    (0, Start::Minus(r)) => format!("-{} {op}", r.name()),
                    _ => format!("F {op}"),
                };
                let latch = if i + 1 == n && band == 0 {
                    format!("ERR: err{j} = sign(F), E = {}", d.quantity)
                } else {
                    String::new()
                };
                *cycle += 1;
                lookup_row(s, &format!("{cycle}{mark}"), d.joint, &alu, t, &latch);
            }
            if band != 0 {
                *cycle += 1;
                alu_row(
                    s,
                    &format!("{cycle}{mark}"),
                    d.joint,
                    &format!("E - D{j} (D{j} = {band}; not stored)"),
                    &format!("EHI: err{j} = +1 if F > 0, else 0; E = {}", d.quantity),
                );
                *cycle += 1;
                alu_row(
                    s,
                    &format!("{cycle}{mark}"),
                    d.joint,
                    &format!("E + D{j} (not stored)"),
                    &format!("ELO: err{j} = -1 if F < 0"),
                );
            }
            match &d.lever {
                Lever::Sum { name, terms } => {
                    for (i, t) in terms.iter().enumerate() {
                        let alu = if i == 0 { "T" } else { "F + T" };
                        let latch = if i + 1 == terms.len() {
                            format!("FSIGN: lever{} = sign({name})", d.joint + 1)
                        } else {
                            String::new()
                        };
                        *cycle += 1;
                        lookup_row(s, &format!("{cycle}{mark}"), d.joint, alu, t, &latch);
                    }
                }
                Lever::MinusSignS1 => {
                    let _ = writeln!(
                        s,
                        "| (with E) | theta{} | | | | | | | | COND S1NEG, pol FALSE: lever = -sign(s1) |",
                        d.joint + 1
                    );
                }
                Lever::SignC1 => {
                    let _ = writeln!(
                        s,
                        "| (with E) | theta{} | | | | | | | | COND C1NEG: lever = sign(c1) |",
                        d.joint + 1
                    );
                }
                Lever::Plus => {
                    let _ = writeln!(
                        s,
                        "| (with E) | theta{} | | | | | | | | POS: lever = +1 |",
                        d.joint + 1
                    );
                }
                Lever::Minus => {
                    let _ = writeln!(
                        s,
                        "| (with E) | theta{} | | | | | | | | NEG: lever = -1 |",
                        d.joint + 1
                    );
                }
            }
        };
        emit(&mut s, &self.theta3, &mut cycle, "");
        emit(&mut s, &self.theta2, &mut cycle, "");
        let branch = cycle;
        emit(&mut s, &self.theta1_x, &mut cycle, "");
        let mut y_cycle = branch;
        emit(&mut s, &self.theta1_y, &mut y_cycle, "'");
        emit(&mut s, &self.theta4, &mut cycle, "");
        emit(&mut s, &self.theta5, &mut cycle, "");
        emit(&mut s, &self.theta6, &mut cycle, "");
        if let Some(switch) = &self.theta2_switch {
            for (i, t) in switch.z_band.iter().enumerate() {
                let (alu, latch) = match (i, i + 1 == switch.z_band.len()) {
                    (0, _) => ("T", ""),
                    (_, false) => ("F + T", ""),
                    (_, true) => (
                        "F + T",
                        "Zs = Z dtheta / 2 (scratchpad), 2 Zs (EL), status N = sign(Zs)",
                    ),
                };
                cycle += 1;
                lookup_row(&mut s, &cycle.to_string(), 1, alu, t, latch);
            }
            // The lateral decision theta1 does not take: the X branch's is theta1's Y test.
            let radial = cycle;
            for (other, mark, at) in [
                (&self.theta1_y, "", &mut cycle),
                (&self.theta1_x, "'", &mut radial.clone()),
            ] {
                for (i, t) in other.terms.iter().enumerate() {
                    let op = if t.subtract { "- T" } else { "+ T" };
                    let alu = match (i, other.start) {
                        (0, Start::Plus(r)) => format!("{} {op}", r.name()),
                        (0, Start::Minus(r)) => format!("-{} {op}", r.name()),
                        (0, Start::Zero) => op.trim_start_matches("+ ").to_string(),
                        _ => format!("F {op}"),
                    };
                    let latch = if i + 1 == other.terms.len() {
                        format!(
                            "ACC = F / 2, the radial error ({}); branch on sign(Zs)",
                            other.quantity
                        )
                    } else {
                        String::new()
                    };
                    *at += 1;
                    lookup_row(&mut s, &format!("{at}{mark}"), 1, &alu, t, &latch);
                }
            }
            for (alu, latch) in [
                (
                    "2 Zs -/+ r",
                    "Z weighs: 2 \\|Zs\\| > r ? (branch on the comparator's sign f)",
                ),
                (
                    "Zs -/+ 2 r (Q rotated)",
                    "r weighs: \\|Zs\\| <= 2 r ? (branch: Z weighs or not)",
                ),
                ("Q = r + \\|Zs\\|", "branch: r weighs or not"),
                ("EZ -/+ ACC", "E = Z error - g radial error, g = sign(Zs) f"),
                (
                    "E - Q (not stored)",
                    "EHI: err2 = +1 if F > 0, else 0; lever2 = +1",
                ),
                ("E + Q (not stored)", "ELO: err2 = -1 if F < 0"),
            ] {
                cycle += 1;
                alu_row(&mut s, &cycle.to_string(), 1, alu, latch);
            }
        }
        let _ = writeln!(
            s,
            "| (with {cycle}) | all | | | | | | | | STEP: strobe, step_j = -lever_j err_j, counters count |"
        );
        if self.theta2_switch.is_some() {
            let _ = writeln!(
                s,
                "\nThe switched elevation test's tail (the last {SWITCH_TAIL_CYCLES} cycles above, its longest path: Z and r both weigh) \
                 branches on the sign of Zs, the comparator's sign f and the two compares; where only r weighs (|Z| <= r / 2), \
                 EZ - r and EZ + r test the Z error after the second compare (4 cycles); where only Z weighs (|Z| > 2 r), \
                 ACC -/+ |Zs| test the radial error with lever2 = -g (5 cycles)."
            );
        }
        let shift = profile.position_fraction_bits - profile.dda_fraction_bits;
        let _ = writeln!(
            s,
            "\nRows marked ' are the Y branch of theta1 (taken when the comparator T1XY is false, or by the per-segment flag), in place of the X rows with the same numbers. \
             The first table word reaches the D bus {TABLE_LATENCY} cycles after its lookup starts: add {TABLE_LATENCY} cycles of fill before cycle 1.\n\n\
             Reference update, before the decisions, per DDA step of one axis (X shown; Y and Z alike, ZF by 2^{shift}):\n\n\
             | DDA step | cycle | ALU |\n|---|---|---|\n\
             | +1 | 1 | CR2M = CR2M + XR2 + 1 (carry in 1) |\n\
             | +1 | 2 | XR2 = XR2 + 2 |\n\
             | +1 | 3 | X2F = X2F + 2^{} |\n\
             | -1 | 1 | XR2 = XR2 - 2 |\n\
             | -1 | 2 | CR2M = CR2M - XR2 - 1 (SUBR, carry in 0) |\n\
             | -1 | 3 | X2F = X2F - 2^{} |",
            shift + 1,
            shift + 1
        );
        s
    }
}

/// The generated part of `docs/algorithm.md` for one profile: the operation list and the cycle
/// estimate.
pub fn document_section(profile: &Profile, program: &IterationProgram) -> String {
    let c = program.cycles(profile);
    format!(
        "{}\nCycle estimate ({}): {} table terms + {} fill + {} dead band{} = {} cycles of tracking (the strobe rides \
         on the last word); + {} per DDA axis step (up to 3) and {} to {} for the DDA itself: **{} to {} of {} available**.\n",
        program.listing_markdown(profile),
        profile.name,
        c.lookups,
        c.pipeline_fill,
        c.dead_band,
        if c.switch_tail > 0 {
            format!(" + {} switched test's tail", c.switch_tail)
        } else {
            String::new()
        },
        c.lookups + c.pipeline_fill + c.dead_band + c.switch_tail,
        c.per_axis_step,
        DDA_CYCLES.0,
        DDA_CYCLES.1,
        c.best,
        c.worst,
        c.available
    )
}

/// The fence lines around a generated section.
pub fn fences(profile_name: &str) -> (String, String) {
    (
        format!(
            "<!-- BEGIN GENERATED by `robot program --profile {profile_name}`: do not edit -->"
        ),
        format!("<!-- END GENERATED {profile_name} -->"),
    )
}

/// The text between the fences of `profile_name` in `doc`, if both are there.
pub fn generated_section<'d>(doc: &'d str, profile_name: &str) -> Option<&'d str> {
    let (begin, end) = fences(profile_name);
    let start = doc.find(&begin)? + begin.len();
    let stop = start + doc[start..].find(&end)?;
    Some(doc[start..stop].trim_matches('\n'))
}

/// `doc` with the section of `profile_name` replaced by `content` (`None` without the fences).
pub fn replace_generated(doc: &str, profile_name: &str, content: &str) -> Option<String> {
    let (begin, end) = fences(profile_name);
    let start = doc.find(&begin)? + begin.len();
    let stop = start + doc[start..].find(&end)?;
    Some(format!(
        "{}\n{}\n{}",
        &doc[..start],
        content.trim_matches('\n'),
        &doc[stop..]
    ))
}
