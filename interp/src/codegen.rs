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
//! After the Z and the lateral decisions, two more words compare E with the profile's
//! lost-tracking limit (`Profile::lost_limits`) and branch to `fault_lost` (the second branch
//! rides on the next decision's first word).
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
    /// A lost-tracking check on the last decision: its second branch has no word to ride on.
    #[error("the lost-tracking check needs a decision after the checked one")]
    CheckAtEnd,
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

/// The ALU words of one decision: its E, its dead band, its lever.
fn decision_ops(d: &Decision, band: i32, ops: &mut Vec<Op>) -> Result<(), CodegenError> {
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
    if band != 0 {
        let imm = immediate(band, d.joint)?;
        ops.push(Op {
            fields: format!("{imm} src=DA alu=SUBR cin=ONE a=ACC dst=NOP {stj} stm=EHI"),
            term: None,
            comment: format!("theta{j}: E - band ({band}) > 0 ?"),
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

/// One body (`track_x` or `track_y`): the words, scheduled.
fn body(
    label: &str,
    program: &IterationProgram,
    profile: &Profile,
    match_x: bool,
    out: &mut String,
) -> Result<usize, CodegenError> {
    let mut ops = Vec::new();
    let (lost_z, lost_lateral) = profile.lost_limits();
    let mut pending_branch: Option<String> = None;
    for d in program.decisions(match_x) {
        let band = profile.dead_band.lsb(d.band, profile);
        let first = ops.len();
        decision_ops(d, band, &mut ops)?;
        if let Some(branch) = pending_branch.take() {
            ops[first].fields.push(' ');
            ops[first].fields.push_str(&branch);
        }
        // Lost tracking: after the Z and the lateral decisions, |E| past its limit faults. E is
        // still in ACC (the lever sum, when there is one, comes after and is not checked here:
        // the check words go right after E's own words).
        let limit = match d.joint {
            1 => lost_z,
            0 => lost_lateral,
            _ => 0,
        };
        if limit != 0 {
            let at = first + d.terms.len() + if band != 0 { 2 } else { 0 };
            let imm = immediate(limit, d.joint)?;
            let j = d.joint + 1;
            let check = [
                Op {
                    fields: format!("{imm} src=DA alu=SUBR cin=ONE a=ACC dst=NOP sl=LOAD"),
                    term: None,
                    comment: format!("theta{j} lost? E - {limit}"),
                },
                Op {
                    fields: format!(
                        "{imm} src=DA alu=ADD a=ACC dst=NOP sl=LOAD seq=CJP cc=LE pol=FALSE ba=fault_lost"
                    ),
                    term: None,
                    comment: format!("theta{j} lost? E + {limit}; fault when E > {limit}"),
                },
            ];
            ops.splice(at..at, check);
            pending_branch = Some("seq=CJP cc=LT ba=fault_lost".to_string());
        }
    }
    if pending_branch.is_some() {
        return Err(CodegenError::CheckAtEnd);
    }
    let latency = table_latency();
    let words = ops.len() + latency;
    writeln!(out, "{label}:").unwrap();
    for w in 0..words {
        let mut fields = Vec::new();
        let mut comment = Vec::new();
        if w >= latency {
            let op = &ops[w - latency];
            fields.push(op.fields.clone());
            comment.push(op.comment.clone());
        } else {
            comment.push("table pipeline fill".to_string());
        }
        if let Some(t) = ops.get(w).and_then(|op| op.term.as_ref()) {
            fields.push(lookup_fields(t));
        }
        if w == 0 {
            // A joint past its limit is a fault: checked once an iteration, before any step.
            fields.push("seq=CJP cc=LIMIT ba=fault_limit".to_string());
        }
        if w + 1 == words {
            fields.push("stb=STEP seq=CJP ba=track_done".to_string());
            comment.push("strobe the six steps".to_string());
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

/// The generated file for one profile: both bodies, with a header saying where it comes from.
pub fn generate(model: &Interpolator) -> Result<String, CodegenError> {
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
        "; Registers: ACC, CR2M, ZF, X2F, Y2F, AZ2 (microcode/regs.uasm). Jumps to track_done."
    )
    .unwrap();
    writeln!(out).unwrap();
    let mut x = String::new();
    let mut y = String::new();
    let nx = body("track_x", program, profile, true, &mut x)?;
    let ny = body("track_y", program, profile, false, &mut y)?;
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

/// Where the generated file of a profile lives, relative to the workspace root.
pub fn generated_path(profile: &Profile) -> String {
    format!("microcode/generated/track_{}.uasm", profile.name)
}
