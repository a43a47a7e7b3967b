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
//! The output is committed under `microcode/generated/`; `interp codegen` rewrites it and a test
//! fails when it is stale.

use robot::profile::Profile;
use robot::track::Interpolator;
use robot::track::program::{Decision, IterationProgram, Lever, Start, Term};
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
    /// test for theta2).
    #[error(
        "profile {profile}: the switched elevation test for theta2 (elevation_switch) is in the models only, not in the microprogram"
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
        return half_step_ops(d, keep, ops);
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
fn half_step_ops(d: &Decision, keep: Option<&str>, ops: &mut Vec<Op>) -> Result<(), CodegenError> {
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
        if i + 1 == terms.len() {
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
            fields = fields.replace("b=ACC", &format!("b={e}"));
        }
        ops.push(Op {
            fields,
            term: Some(*t),
            comment: format!("theta{j} E: {t}"),
        });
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
    let mut words: Vec<(String, String)> = Vec::new();
    for d in program.decisions(true) {
        let (Some(r), limit) = (
            kept_register(d.joint, profile),
            if d.joint == 1 { lz } else { ll },
        ) else {
            continue;
        };
        // The kept value is E less the constant band, or E itself with a half-step band.
        let band = if d.band_from_lever {
            0
        } else {
            profile.dead_band.lsb(d.band, profile)
        };
        let j = d.joint + 1;
        let hi = immediate(limit - band, d.joint)?;
        let lo = immediate(limit + band, d.joint)?;
        let mut first = format!("{hi} src=DA alu=SUBR cin=ONE a={r} dst=NOP sl=LOAD");
        if !words.is_empty() {
            // The previous check's `E < -limit` branch (each check's is on the next word).
            first.push_str(" seq=CJP cc=LT ba=fault_lost");
        }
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

/// The ALU words of one body, in order, each with the term whose lookup it needs.
fn body_ops(
    program: &IterationProgram,
    profile: &Profile,
    match_x: bool,
) -> Result<Vec<Op>, CodegenError> {
    let mut ops = Vec::new();
    for d in program.decisions(match_x) {
        let band = profile.dead_band.lsb(d.band, profile);
        decision_ops(d, band, kept_register(d.joint, profile), &mut ops)?;
    }
    Ok(ops)
}

/// Words of the caller (`track_call`: the tick wait and the JSRP) that start the body's first
/// lookups, so the table pipeline is full when the body's first word needs its word.
pub const CALLER_WORDS: usize = 2;

/// One body (`track_x` or `track_y`): the words, scheduled. Global word `g` of the iteration
/// (the caller's two words are 0 and 1) adds the term looked up in word `g - latency` and starts
/// the lookup of the term added in word `g + latency`.
fn body(label: &str, ops: &[Op], out: &mut String) -> Result<usize, CodegenError> {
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
        if b + 1 == words {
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
    if model.program.theta2_switch.is_some() {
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
        &body_ops(&model.program, profile, true)?,
        &body_ops(&model.program, profile, false)?,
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
    let nx = body("track_x", &body_ops(program, profile, true)?, &mut x)?;
    let ny = body("track_y", &body_ops(program, profile, false)?, &mut y)?;
    writeln!(
        out,
        "; track_x: {nx} words, track_y: {ny} words (one cycle each)."
    )
    .unwrap();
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
