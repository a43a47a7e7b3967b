//! The tracking iteration as microcode, generated from the golden model's operation list.
//!
//! [`IterationProgram`] lists, for each of the six decisions, the accumulator's start, the table
//! terms in order, the dead band and the lever. This module turns that list into `.uasm`: one ALU
//! word per term (the first term also takes the start register), and each term's table lookup
//! started [`table_latency`] words before the word that adds it, so the table unit streams one
//! word a cycle. The step former takes each decision's sign in the word that adds its last term;
//! the strobe rides on the last word. theta1 matches X or Y, so there are two bodies, `track_x`
//! and `track_y`, chosen by the caller from the T1XY comparator.
//!
//! The body is a subroutine: the caller picks `track_x` or `track_y` with one `JSRP` (the
//! Am2910's register holds `track_y`), and the last word strobes the steps and returns.
//!
//! Lost tracking: the Z and the lateral decisions leave their error, less the dead band, in the
//! registers `EZ` and `EL` (the dead band's first word writes it there for free). The macro
//! `lost_checks`, also generated, compares them with the profile's limits
//! (`Profile::lost_limits`) and branches to `fault_lost`; the iteration loops run it after each
//! body, where the DDA leaves cycles to spare.
//!
//! The switched elevation test for theta2 (`Profile::elevation_switch`, the paper profile): the
//! body leaves theta2's half-step band sum in Q and its Z error in `EZ` without testing them,
//! adds `Z dtheta / 2` and the lateral test theta1 does not take after theta6, and its last word
//! branches on the sign of Z into a generated tail (`switch_tail`): per sign of Z and of the
//! comparator, the two region compares and the region's band tests, each path strobing and
//! returning ([`SWITCH_TAIL_CYCLES`] words on the longest). No word is spent on a sign: each
//! block has its own add and subtract. The golden model is
//! `robot::track::FixedTracker`'s switched elevation and `robot::track::switch_weights`.
//!
//! The output is committed under `microcode/generated/`; `interp codegen` rewrites it and a test
//! fails when it is stale.

use robot::profile::Profile;
use robot::track::Interpolator;
use robot::track::program::{
    Decision, IterationProgram, Lever, SWITCH_TAIL_CYCLES, Start, Term, Theta2Switch,
};
use std::fmt::Write as _;

/// Cycles from the word that starts a lookup to the word that reads it: the latency of the
/// machine the microprogram runs on (`isa::machine::MachineConfig`).
pub fn table_latency() -> usize {
    isa::machine::MachineConfig::default().table_latency as usize
}

/// Why the operation list cannot be turned into microcode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodegenError {
    /// A start the ALU cannot do in one word with the first term.
    #[error("theta{joint}: a first term subtracted from a negated register needs two ALU words")]
    Unsupported {
        /// The joint (1-based).
        joint: usize,
    },
    /// The body's first word already branches: the joint-limit check has no room.
    #[error("the tracking body's first word has no room for the joint-limit check")]
    Crowded,
    /// `track_x` and `track_y` start with different lookups: the caller cannot start them.
    #[error("track_x and track_y differ in their first lookups")]
    CallerLookups,
    /// A half-step band whose lever is not a sum of added table terms.
    #[error("theta{joint}: a half-step band needs a lever sum of added table terms")]
    HalfStep {
        /// The joint (1-based).
        joint: usize,
    },
    /// A rule the microprogram does not implement (the fixed-point model's switched elevation
    /// test for theta2 with a constant theta2 band).
    #[error(
        "profile {profile}: the switched elevation test for theta2 (elevation_switch) runs in the microprogram with theta2_band = \"half-step\" only; with a constant band it is in the models only"
    )]
    ModelOnly {
        /// The profile's name.
        profile: String,
    },
    /// A dead band that no immediate can hold.
    #[error("theta{joint}: dead band {band} fits neither a 16-bit immediate nor imm << 16")]
    Band {
        /// The joint (1-based).
        joint: usize,
        /// The band, in its decision's word.
        band: i32,
    },
}

/// One ALU word of the body, with the lookup its term needs.
struct Op {
    /// The word's fields (ALU and step former), without the lookup.
    fields: String,
    /// The term this word adds (its lookup is started [`table_latency`] words earlier).
    term: Option<Term>,
    /// A comment for the listing.
    comment: String,
}

fn lookup_fields(t: &Term) -> String {
    format!(
        "tab={} tp={} tq={} ts={} tk={} tc={}",
        t.table.slot(),
        t.p.name(),
        t.q.name(),
        if t.minus_q { "MINUS" } else { "PLUS" },
        t.k,
        if t.cos { "COS" } else { "SIN" }
    )
}

/// The ALU fields of a term's word: the accumulator `ACC` takes the table word (D bus = TAB).
fn term_fields(first: Option<Start>, t: &Term, joint: usize) -> Result<String, CodegenError> {
    let sub = t.subtract;
    Ok(match first {
        // ACC <- ACC +/- D
        None if !sub => "dsrc=TAB src=DA alu=ADD a=ACC b=ACC dst=RAMF".to_string(),
        None => "dsrc=TAB src=DA alu=SUBR cin=ONE a=ACC b=ACC dst=RAMF".to_string(),
        // ACC <- +/- D
        Some(Start::Zero) if !sub => "dsrc=TAB src=DZ alu=ADD b=ACC dst=RAMF".to_string(),
        Some(Start::Zero) => "dsrc=TAB src=DZ alu=SUBR cin=ONE b=ACC dst=RAMF".to_string(),
        // ACC <- r +/- D
        Some(Start::Plus(r)) if !sub => {
            format!("dsrc=TAB src=DA alu=ADD a={} b=ACC dst=RAMF", r.name())
        }
        Some(Start::Plus(r)) => {
            format!(
                "dsrc=TAB src=DA alu=SUBR cin=ONE a={} b=ACC dst=RAMF",
                r.name()
            )
        }
        // ACC <- D - r
        Some(Start::Minus(r)) if !sub => {
            format!(
                "dsrc=TAB src=DA alu=SUBS cin=ONE a={} b=ACC dst=RAMF",
                r.name()
            )
        }
        Some(Start::Minus(_)) => return Err(CodegenError::Unsupported { joint: joint + 1 }),
    })
}

fn immediate(band: i32, joint: usize) -> Result<String, CodegenError> {
    if (-32768..=32767).contains(&band) {
        Ok(format!("dsrc=IMM imm={band}"))
    } else if band & 0xFFFF == 0 && (band >> 16) <= 32767 {
        Ok(format!("dsrc=IMMH imm={}", band >> 16))
    } else {
        Err(CodegenError::Band {
            joint: joint + 1,
            band,
        })
    }
}

/// A term word's `fields` (as [`term_fields`] writes them) with the part `from` of its ALU
/// destination replaced by `to`; every term word has it.
fn redirect(fields: &str, from: &str, to: &str) -> String {
    assert!(
        fields.contains(from),
        "a term word without `{from}`: {fields}"
    );
    fields.replacen(from, to, 1)
}

/// The ALU words of one decision: its E, its dead band, its lever. With `keep`, E less the band
/// is also written to that register (by the band's first word, or by a word of its own).
fn decision_ops(
    d: &Decision,
    band: i32,
    keep: Option<&str>,
    ops: &mut Vec<Op>,
) -> Result<(), CodegenError> {
    let j = d.joint + 1;
    let stj = format!("stj=J{j}");
    // The lever when it needs no ALU word: on the word that sets the error sign.
    let free_lever = match &d.lever {
        Lever::Sum { .. } => String::new(),
        Lever::MinusSignS1 => " lev=COND cc=S1NEG pol=FALSE".to_string(),
        Lever::SignC1 => " lev=COND cc=C1NEG pol=TRUE".to_string(),
        Lever::Plus => " lev=POS".to_string(),
        Lever::Minus => " lev=NEG".to_string(),
    };
    if d.band_from_lever {
        return half_step_ops(d, keep, true, ops);
    }
    let n = d.terms.len();
    for (i, t) in d.terms.iter().enumerate() {
        let first = (i == 0).then_some(d.start);
        let mut fields = term_fields(first, t, d.joint)?;
        if i + 1 == n && band == 0 {
            write!(fields, " {stj} stm=ERR{free_lever}").unwrap();
        }
        ops.push(Op {
            fields,
            term: Some(*t),
            comment: format!("theta{j} E: {t}"),
        });
    }
    if band == 0 {
        if let Some(r) = keep {
            ops.push(Op {
                fields: format!("src=ZA a=ACC alu=ADD b={r} dst=RAMF"),
                term: None,
                comment: format!("theta{j}: {r} = E, for the lost-tracking check"),
            });
        }
    } else {
        let imm = immediate(band, d.joint)?;
        let (dst, also) = match keep {
            Some(r) => (format!("b={r} dst=RAMF"), format!("; {r} = E - band")),
            None => ("dst=NOP".to_string(), String::new()),
        };
        ops.push(Op {
            fields: format!("{imm} src=DA alu=SUBR cin=ONE a=ACC {dst} {stj} stm=EHI"),
            term: None,
            comment: format!("theta{j}: E - band ({band}) > 0 ?{also}"),
        });
        ops.push(Op {
            fields: format!("{imm} src=DA alu=ADD a=ACC dst=NOP {stj} stm=ELO{free_lever}"),
            term: None,
            comment: format!("theta{j}: E + band < 0 ?"),
        });
    }
    if let Lever::Sum { name, terms } = &d.lever {
        let m = terms.len();
        for (i, t) in terms.iter().enumerate() {
            let first = (i == 0).then_some(Start::Zero);
            let mut fields = term_fields(first, t, d.joint)?;
            if i + 1 == m {
                write!(fields, " {stj} lev=FSIGN").unwrap();
            }
            ops.push(Op {
                fields,
                term: Some(*t),
                comment: format!("theta{j} lever {name}: {t}"),
            });
        }
    }
    Ok(())
}

/// A decision whose band is its lever sum (theta2's half-step band): the lever terms first,
/// summed in the Am2901's Q register (the last one latches the lever sign), then E (its last
/// term written to the kept register, or ACC), then `E - Q > 0 ?` and `E + Q < 0 ?`.
fn half_step_ops(
    d: &Decision,
    keep: Option<&str>,
    tests: bool,
    ops: &mut Vec<Op>,
) -> Result<(), CodegenError> {
    let j = d.joint + 1;
    let stj = format!("stj=J{j}");
    let Lever::Sum { name, terms } = &d.lever else {
        return Err(CodegenError::HalfStep { joint: j });
    };
    for (i, t) in terms.iter().enumerate() {
        let mut fields = if i == 0 {
            "dsrc=TAB src=DZ alu=ADD dst=QREG".to_string()
        } else {
            "dsrc=TAB src=DQ alu=ADD dst=QREG".to_string()
        };
        if t.subtract {
            return Err(CodegenError::HalfStep { joint: j });
        }
        if i + 1 == terms.len() && tests {
            write!(fields, " {stj} lev=FSIGN").unwrap();
        }
        ops.push(Op {
            fields,
            term: Some(*t),
            comment: format!("theta{j} lever and band {name}: Q += {t}"),
        });
    }
    let e = keep.unwrap_or("ACC");
    let n = d.terms.len();
    for (i, t) in d.terms.iter().enumerate() {
        let first = (i == 0).then_some(d.start);
        let mut fields = term_fields(first, t, d.joint)?;
        if i + 1 == n {
            fields = redirect(&fields, "b=ACC", &format!("b={e}"));
        }
        ops.push(Op {
            fields,
            term: Some(*t),
            comment: format!("theta{j} E: {t}"),
        });
    }
    if !tests {
        // The switched elevation test's tail reads Q and E (`switch_tail`).
        return Ok(());
    }
    ops.push(Op {
        fields: format!("src=AQ a={e} alu=SUBS cin=ONE dst=NOP {stj} stm=EHI"),
        term: None,
        comment: format!("theta{j}: E - Q > 0 ? (Q: half a step's change of E)"),
    });
    ops.push(Op {
        fields: format!("src=AQ a={e} alu=ADD dst=NOP {stj} stm=ELO"),
        term: None,
        comment: format!("theta{j}: E + Q < 0 ?"),
    });
    Ok(())
}

/// The register that keeps a decision's error for the lost-tracking check: `EZ` for theta2
/// (the Z test), `EL` for theta1 (the lateral test), none when the profile checks nothing.
fn kept_register(joint: usize, profile: &Profile) -> Option<&'static str> {
    let (z, lateral) = profile.lost_limits();
    match joint {
        1 if z != 0 => Some("EZ"),
        0 if lateral != 0 => Some("EL"),
        _ => None,
    }
}

/// The `lost_checks` macro: `fault_lost` when a kept error is past its limit. A kept value is
/// `E - band`, so `E > L` is `kept - (L - band) > 0` and `E < -L` is `kept + (L + band) < 0`;
/// each test's branch rides on the next word.
fn lost_checks(program: &IterationProgram, profile: &Profile) -> Result<String, CodegenError> {
    let (lz, ll) = profile.lost_limits();
    let switch = program.theta2_switch.is_some();
    let mut words: Vec<(String, String)> = Vec::new();
    // A check's `E < -limit` branch rides on the next word.
    let mut pending = false;
    for d in program.decisions(true) {
        let (Some(r), limit) = (
            kept_register(d.joint, profile),
            if d.joint == 1 { lz } else { ll },
        ) else {
            continue;
        };
        let j = d.joint + 1;
        // With the switched elevation test, theta1's E waits in the scratchpad (the test's tail
        // borrows EL): one word brings it back.
        let restore = switch && d.joint == 0;
        if restore {
            let mut w = format!("dsrc=SCR imm=S_EL src=DZ alu=ADD b={r} dst=RAMF");
            if pending {
                w.push_str(" seq=CJP cc=LT ba=fault_lost");
                pending = false;
            }
            words.push((w, format!("theta{j}: {r} = E (S_EL)")));
        }
        // The kept value is E less the constant band, or E itself with a half-step band (or
        // from the scratchpad).
        let band = if d.band_from_lever || restore {
            0
        } else {
            profile.dead_band.lsb(d.band, profile)
        };
        let hi = immediate(limit - band, d.joint)?;
        let lo = immediate(limit + band, d.joint)?;
        let mut first = format!("{hi} src=DA alu=SUBR cin=ONE a={r} dst=NOP sl=LOAD");
        if pending {
            // The previous check's `E < -limit` branch (each check's is on the next word).
            first.push_str(" seq=CJP cc=LT ba=fault_lost");
        }
        pending = true;
        words.push((first, format!("theta{j}: E - {limit} > 0 ?")));
        words.push((
            format!(
                "{lo} src=DA alu=ADD a={r} dst=NOP sl=LOAD seq=CJP cc=LE pol=FALSE ba=fault_lost"
            ),
            format!("theta{j}: E + {limit} < 0 ?; fault when E > {limit}"),
        ));
    }
    let mut out = String::new();
    let empty = words.is_empty();
    if empty {
        // No check: one word that leaves flags no `LT` branch takes.
        words.push((
            "dsrc=ZERO src=DZ alu=ADD dst=NOP sl=LOAD".to_string(),
            "no lost-tracking check: flags of 0 (the next word's LT branch is not taken)"
                .to_string(),
        ));
    }
    writeln!(
        out,
        "; lost_checks: {} words; fault_lost when |E| of theta2 (Z) or theta1 (lateral) is past",
        words.len()
    )
    .unwrap();
    writeln!(
        out,
        "; its limit ({lz} and {ll} in their words). Run after each tracking body; the word after it"
    )
    .unwrap();
    writeln!(
        out,
        "; carries the last test's branch, `seq=CJP cc=LT ba=fault_lost` (fault when E < -limit)."
    )
    .unwrap();
    writeln!(out, ".macro lost_checks").unwrap();
    for (w, c) in &words {
        writeln!(out, "    {w:<100} ; {c}").unwrap();
    }
    writeln!(out, ".endm").unwrap();
    Ok(out)
}

/// The ALU words of one body, in order, each with the term whose lookup it needs. With the
/// switched elevation test, theta2 leaves its half-step band sum in Q and its E in `EZ`, theta1
/// keeps its E in the scratchpad (`S_EL`, the tail borrows `EL`), and the body ends with the
/// test's two sums (`switch_sums`); `label` names the body, whose tail the last word enters.
fn body_ops(
    program: &IterationProgram,
    profile: &Profile,
    match_x: bool,
    label: &str,
) -> Result<Vec<Op>, CodegenError> {
    let mut ops = Vec::new();
    let switch = program.theta2_switch.as_ref();
    for d in program.decisions(match_x) {
        let band = profile.dead_band.lsb(d.band, profile);
        match (switch, d.joint) {
            (Some(_), 1) => half_step_ops(d, Some("EZ"), false, &mut ops)?,
            (Some(_), 0) => {
                let first = ops.len();
                decision_ops(d, band, None, &mut ops)?;
                if kept_register(0, profile).is_some() {
                    // The last E term's word: Y = E, into the scratchpad for `lost_checks`.
                    let last = (first..ops.len())
                        .rev()
                        .find(|&i| ops[i].term.is_some())
                        .expect("theta1 has terms");
                    ops[last].fields.push_str(" ydst=SCR imm=S_EL");
                    ops[last]
                        .comment
                        .push_str("; S_EL = E, for the lost-tracking check");
                }
            }
            _ => decision_ops(d, band, kept_register(d.joint, profile), &mut ops)?,
        }
    }
    if let Some(switch) = switch {
        switch_sums(program, switch, match_x, label, &mut ops)?;
    }
    Ok(ops)
}

/// The switched elevation test's sums, after theta6: `Z dtheta / 2` (its last word writes it
/// to the scratchpad `S_ZS` and twice it to `EL`, and latches its sign), then the lateral
/// decision theta1 does not take (halved into ACC by an arithmetic down shift: the radial
/// error), whose word branches on the sign of Z to the tail (`switch_tail`).
fn switch_sums(
    program: &IterationProgram,
    switch: &Theta2Switch,
    match_x: bool,
    label: &str,
    ops: &mut Vec<Op>,
) -> Result<(), CodegenError> {
    let theta2 = &program.theta2;
    if !theta2.band_from_lever
        || !matches!(&theta2.lever, Lever::Sum { terms, .. } if *terms == switch.r_band)
    {
        return Err(CodegenError::HalfStep { joint: 2 });
    }
    let n = switch.z_band.len();
    for (i, t) in switch.z_band.iter().enumerate() {
        let mut fields = term_fields((i == 0).then_some(Start::Zero), t, 1)?;
        let mut comment = format!("theta2 switch Z dtheta / 2: {t}");
        if i + 1 == n {
            fields = redirect(&fields, "b=ACC dst=RAMF", "b=EL dst=RAMU");
            fields.push_str(" ydst=SCR imm=S_ZS sl=LOAD");
            comment.push_str("; S_ZS = Zs, EL = 2 Zs, N = sign(Zs)");
        }
        ops.push(Op {
            fields,
            term: Some(*t),
            comment,
        });
    }
    let other = if match_x {
        &program.theta1_y
    } else {
        &program.theta1_x
    };
    let m = other.terms.len();
    for (i, t) in other.terms.iter().enumerate() {
        let mut fields = term_fields((i == 0).then_some(other.start), t, 0)?;
        let mut comment = format!("theta2 switch radial error ({}): {t}", other.quantity);
        if i + 1 == m {
            fields = redirect(&fields, "dst=RAMF", "dst=RAMD shift=ARITH");
            write!(fields, " seq=CJP cc=N ba={label}_zn").unwrap();
            comment.push_str("; ACC = E / 2; Zs < 0: the tail for negative Z");
        }
        ops.push(Op {
            fields,
            term: Some(*t),
            comment,
        });
    }
    Ok(())
}

/// The switched elevation test's tail, after the body's last word: per sign of Z (the body's
/// branch) and of the comparator `f` (s1 or c1, this tail's first branch), the two region
/// compares and the region's band tests, each path strobing the six steps and returning. On
/// entry: Q = r dtheta / 2, `EZ` = the Z error, ACC = the radial error (halved, unsigned by
/// `f`), `EL` = 2 Zs, `S_ZS` = Zs. The signs of Z and f pick add or subtract (`g = sign(Z) f`);
/// Q is doubled for the second compare by a rotate and rotated back. The golden model is
/// `FixedTracker::switched_elevation` and `robot::track::switch_weights`.
fn switch_tail(label: &str, match_x: bool) -> String {
    let flip = if match_x { "S1NEG" } else { "C1NEG" };
    // (label, word, comment), in order.
    let mut lines: Vec<(Option<String>, String, String)> = Vec::new();
    for zneg in [false, true] {
        let z = if zneg { "zn" } else { "zp" };
        let (alu, what, sign) = if zneg {
            ("alu=ADD", "2 Zs + r < 0 ?", "< 0")
        } else {
            ("alu=SUBS cin=ONE", "2 Zs - r > 0 ?", ">= 0")
        };
        lines.push((
            Some(format!("{label}_{z}")),
            format!(
                "src=AQ a=EL {alu} dst=RAMQU b=EL shift=ROT sl=LOAD seq=CJP cc={flip} ba={label}_{z}f"
            ),
            format!(
                "theta2 switch, Z {sign}: {what} (|Z| > r / 2: Z weighs); Q = 2 r; f < 0: {flip}"
            ),
        ));
        for f in [false, true] {
            let blk = format!("{label}_{z}{}", if f { "f" } else { "" });
            // g < 0: the radial error counts against Z's sign.
            let g_neg = zneg != f;
            let mut words = switch_block(&blk, zneg, g_neg);
            if f {
                // The comparator's branch lands on the block's first word.
                words[0].0 = Some(blk.clone());
            }
            lines.extend(words);
        }
    }
    let mut out = String::new();
    for (l, fields, comment) in lines {
        if let Some(l) = l {
            writeln!(out, "{l}:").unwrap();
        }
        writeln!(out, "    {fields:<100} ; {comment}").unwrap();
    }
    out
}

/// One block of the tail (`switch_tail`) for a sign of Z and of `g`: the second compare, the
/// band of both terms, then the three regions' band tests (both, `_wr`: the Z error alone,
/// `_wz`: the radial error alone). Nine words, as (label, fields, comment).
fn switch_block(blk: &str, zneg: bool, g_neg: bool) -> Vec<(Option<String>, String, String)> {
    let zs = "dsrc=SCR imm=S_ZS";
    let j2 = "dst=NOP stj=J2";
    let strobe = "stb=STEP seq=CRTN";
    // |Zs| added or subtracted, as `D op A` or `D op Q`: (add, subtract-from-the-register).
    let (plus_abs, minus_abs) = if zneg {
        ("alu=SUBR cin=ONE", "alu=ADD")
    } else {
        ("alu=ADD", "alu=SUBR cin=ONE")
    };
    // The second compare's ALU (|Zs| - 2 r, or its negation); the branches on the first
    // compare's flags (Z does not weigh) and on the second's (r does not weigh).
    let (c2, not_wz, not_wr) = if zneg {
        ("alu=ADD", "cc=LT pol=FALSE", "cc=LT")
    } else {
        ("alu=SUBS cin=ONE", "cc=LE", "cc=LE pol=FALSE")
    };
    let radial = if g_neg { "alu=ADD" } else { "alu=SUBS cin=ONE" };
    let lever = if g_neg { "POS" } else { "NEG" };
    vec![
        (
            None,
            format!(
                "{zs} src=DQ {c2} dst=RAMQD b=EL shift=ROT sl=LOAD seq=CJP {not_wz} ba={blk}_wr"
            ),
            "|Zs| - 2 r <= 0 ? (r weighs); Q = r; |Z| <= r / 2: the Z error alone".to_string(),
        ),
        (
            None,
            format!("{zs} src=DQ {plus_abs} dst=QREG seq=CJP {not_wr} ba={blk}_wz"),
            "Q = r + |Zs|, the band of both; |Z| > 2 r: the radial error alone".to_string(),
        ),
        (
            None,
            format!("src=AB a=EZ b=ACC {radial} dst=RAMF"),
            format!(
                "ACC = Z error {} radial error",
                if g_neg { "+" } else { "-" }
            ),
        ),
        (
            None,
            format!("src=AQ a=ACC alu=SUBS cin=ONE {j2} stm=EHI lev=POS"),
            "E - Q > 0 ?".to_string(),
        ),
        (
            None,
            format!("src=AQ a=ACC alu=ADD {j2} stm=ELO {strobe}"),
            "E + Q < 0 ?; strobe the six steps, return".to_string(),
        ),
        (
            Some(format!("{blk}_wr")),
            format!("src=AQ a=EZ alu=SUBS cin=ONE {j2} stm=EHI lev=POS"),
            "the Z error: E - r > 0 ?".to_string(),
        ),
        (
            None,
            format!("src=AQ a=EZ alu=ADD {j2} stm=ELO {strobe}"),
            "E + r < 0 ?; strobe the six steps, return".to_string(),
        ),
        (
            Some(format!("{blk}_wz")),
            format!("{zs} src=DA a=ACC {minus_abs} {j2} stm=EHI lev={lever}"),
            format!(
                "the radial error: E - |Zs| > 0 ? (lever {})",
                if g_neg { "+1" } else { "-1" }
            ),
        ),
        (
            None,
            format!("{zs} src=DA a=ACC {plus_abs} {j2} stm=ELO {strobe}"),
            "E + |Zs| < 0 ?; strobe the six steps, return".to_string(),
        ),
    ]
}

/// Words of the caller (`track_call`: the tick wait and the JSRP) that start the body's first
/// lookups, so the table pipeline is full when the body's first word needs its word.
pub const CALLER_WORDS: usize = 2;

/// One body (`track_x` or `track_y`): the words, scheduled. Global word `g` of the iteration
/// (the caller's two words are 0 and 1) adds the term looked up in word `g - latency` and starts
/// the lookup of the term added in word `g + latency`.
/// With a `tail` (the switched elevation test's), the last word branches into it and the tail
/// strobes; the tail's text follows the body.
fn body(
    label: &str,
    ops: &[Op],
    tail: Option<&str>,
    out: &mut String,
) -> Result<usize, CodegenError> {
    let latency = table_latency();
    let total = ops.len() + latency;
    let words = total - CALLER_WORDS.min(latency);
    let skip = total - words;
    writeln!(out, "{label}:").unwrap();
    for b in 0..words {
        let g = b + skip;
        let mut fields = Vec::new();
        let mut comment = Vec::new();
        if g >= latency {
            let op = &ops[g - latency];
            fields.push(op.fields.clone());
            comment.push(op.comment.clone());
        } else {
            comment.push("table pipeline fill".to_string());
        }
        if let Some(t) = ops.get(g).and_then(|op| op.term.as_ref()) {
            fields.push(lookup_fields(t));
        }
        if b == 0 {
            // A joint past its limit is a fault: checked once an iteration, before any step.
            if fields.iter().any(|f| f.contains("seq=")) {
                return Err(CodegenError::Crowded);
            }
            fields.push("seq=CJP cc=LIMIT ba=fault_limit".to_string());
        }
        if b + 1 == words && tail.is_none() {
            fields.push("stb=STEP seq=CRTN".to_string());
            comment.push("strobe the six steps, return".to_string());
        }
        let text = if fields.is_empty() {
            "nop".to_string()
        } else {
            fields.join(" ")
        };
        writeln!(out, "    {text:<100} ; {}", comment.join("; ")).unwrap();
    }
    if let Some(tail) = tail {
        out.push_str(tail);
    }
    Ok(words)
}

/// The `track_call` macro: the wait for the timer tick and the JSRP to the body, which also start
/// the body's first lookups (the same for `track_x` and `track_y`). The wait word repeats its
/// lookup while it waits; the last one, at the tick, is the one the body reads.
fn track_call(x: &[Op], y: &[Op]) -> Result<String, CodegenError> {
    let n = CALLER_WORDS.min(table_latency());
    let mut lookups = Vec::new();
    for g in 0..n {
        let tx = x.get(g).and_then(|op| op.term);
        let ty = y.get(g).and_then(|op| op.term);
        if tx != ty {
            return Err(CodegenError::CallerLookups);
        }
        lookups.push(
            tx.map(|t| format!(" {}", lookup_fields(&t)))
                .unwrap_or_default(),
        );
    }
    lookups.resize(CALLER_WORDS, String::new());
    let mut out = String::new();
    writeln!(
        out,
        "; track_call: wait for the tick, then JSRP cc=T1XY to track_x (else R: track_y); both"
    )
    .unwrap();
    writeln!(out, "; words start the body's first table lookups.").unwrap();
    writeln!(out, ".macro track_call").unwrap();
    let wait = format!("seq=CJP cc=TICK pol=FALSE ba=${}", lookups[0]);
    let call = format!("ydst=TACK seq=JSRP cc=T1XY ba=track_x{}", lookups[1]);
    writeln!(out, "    {wait:<100} ; idle until the tick").unwrap();
    writeln!(out, "    {call:<100} ; track (R = track_y)").unwrap();
    writeln!(out, ".endm").unwrap();
    Ok(out)
}

/// The generated files of one profile, as (path relative to the workspace root, text): the
/// tracking bodies ([`generated_path`]) and the `lost_checks` macro ([`generated_checks_path`],
/// included before the program that uses it).
pub fn generate(model: &Interpolator) -> Result<[(String, String); 2], CodegenError> {
    let profile = &model.profile;
    if model.program.theta2_switch.is_some() && !model.program.theta2.band_from_lever {
        return Err(CodegenError::ModelOnly {
            profile: profile.name.clone(),
        });
    }
    let mut checks = String::new();
    writeln!(
        checks,
        "; GENERATED by `cargo run -p interp -- codegen` for profile `{}`. Do not edit.",
        profile.name
    )
    .unwrap();
    checks.push_str(&lost_checks(&model.program, profile)?);
    checks.push('\n');
    checks.push_str(&track_call(
        &body_ops(&model.program, profile, true, "track_x")?,
        &body_ops(&model.program, profile, false, "track_y")?,
    )?);
    Ok([
        (generated_path(profile), bodies(model)?),
        (generated_checks_path(profile), checks),
    ])
}

/// The tracking bodies of one profile, with a header saying where they come from.
fn bodies(model: &Interpolator) -> Result<String, CodegenError> {
    let profile = &model.profile;
    let program = &model.program;
    let mut out = String::new();
    writeln!(
        out,
        "; GENERATED by `cargo run -p interp -- codegen` from the golden model's"
    )
    .unwrap();
    writeln!(
        out,
        "; operation list (robot::track::program) for profile `{}`.",
        profile.name
    )
    .unwrap();
    writeln!(out, "; Do not edit: a test fails when this file is stale.").unwrap();
    writeln!(out, ";").unwrap();
    writeln!(
        out,
        "; Each word adds one table term into ACC; its lookup was started {} words earlier.",
        table_latency()
    )
    .unwrap();
    writeln!(
        out,
        "; Registers: ACC, CR2M, ZF, X2F, Y2F, AZ2, EZ, EL (microcode/regs.uasm). Subroutines:"
    )
    .unwrap();
    writeln!(
        out,
        "; called by JSRP (track_x on T1XY, else the Am2910 register: track_y), return by CRTN."
    )
    .unwrap();
    writeln!(out).unwrap();
    let mut x = String::new();
    let mut y = String::new();
    // One body, with the switched elevation test's tail if the profile has it.
    let emit = |label: &str, match_x: bool, text: &mut String| {
        let tail = program
            .theta2_switch
            .as_ref()
            .map(|_| switch_tail(label, match_x));
        let ops = body_ops(program, profile, match_x, label)?;
        body(label, &ops, tail.as_deref(), text)
    };
    let nx = emit("track_x", true, &mut x)?;
    let ny = emit("track_y", false, &mut y)?;
    if program.theta2_switch.is_some() {
        writeln!(
            out,
            "; track_x: {nx} words, track_y: {ny} words, then the switched elevation test's tail:"
        )
        .unwrap();
        writeln!(
            out,
            "; {SWITCH_TAIL_CYCLES} more words on its longest path (Z and the radial error both weigh)."
        )
        .unwrap();
    } else {
        writeln!(
            out,
            "; track_x: {nx} words, track_y: {ny} words (one cycle each)."
        )
        .unwrap();
    }
    writeln!(out).unwrap();
    out.push_str(&x);
    out.push('\n');
    out.push_str(&y);
    Ok(out)
}

/// Where the generated tracking bodies of a profile live, relative to the workspace root.
pub fn generated_path(profile: &Profile) -> String {
    format!("microcode/generated/track_{}.uasm", profile.name)
}

/// Where the generated `lost_checks` macro of a profile lives, relative to the workspace root.
pub fn generated_checks_path(profile: &Profile) -> String {
    format!("microcode/generated/checks_{}.uasm", profile.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tail's paths as the model counts them: the first compare, then the block's words
    /// up to each path's strobe (both: the block's first five; `_wr` and `_wz` after the
    /// compares they follow).
    #[test]
    fn the_tails_longest_path_is_the_models_estimate() {
        for zneg in [false, true] {
            for g_neg in [false, true] {
                let words = switch_block("b", zneg, g_neg);
                let label = |i: usize| words[i].0.as_deref();
                let strobes = |i: usize| words[i].1.contains("stb=STEP seq=CRTN");
                assert_eq!((label(5), label(7)), (Some("b_wr"), Some("b_wz")));
                assert!(strobes(4) && strobes(6) && strobes(8));
                assert_eq!(words.iter().filter(|w| w.1.contains("stb=STEP")).count(), 3);
                // Words from `i` to the first strobe; each path runs the first compare, the
                // block's compares up to its branch, then its own words.
                let run = |i: usize| (i..words.len()).find(|&k| strobes(k)).unwrap() - i + 1;
                let paths = [1 + run(0), 1 + 1 + run(5), 1 + 2 + run(7)];
                assert_eq!(paths, [6, 4, 5]);
                assert_eq!(paths.iter().max(), Some(&(SWITCH_TAIL_CYCLES as usize)));
            }
        }
    }
}
