//! Pass 5, resolve: every constant's value (errors in unused constants are reported too),
//! register aliases checked against the register address fields, each field value that needs
//! symbols evaluated and encoded through the table, and the `.data` words of table sections.

use crate::diag::{Diagnostic, Diagnostics, ErrorKind};
use crate::expand::range_error;
use crate::expr::{self, Node};
use crate::layout::{ConstState, Def, Phase, SymbolEnv, Symbols};
use crate::program::{ConstKind, Program, WordRec};
use isa::microword::{FIELDS, field_named};

/// The fields that address the register file: a `.reg` alias must fit them, and using one
/// elsewhere draws a warning. Looked up by name; a name the table lacks is skipped.
pub(crate) const REGISTER_FIELDS: &[&str] = &["a", "b"];

/// Fills in every value that needed symbols.
/// Returns each table section's number and words.
pub(crate) fn resolve(
    program: &mut Program,
    symbols: &mut Symbols,
    diags: &mut Diagnostics,
) -> Vec<(u8, Vec<u32>)> {
    let order = symbols.order.clone();
    {
        let program_ref: &Program = program;
        let mut env = SymbolEnv {
            program: program_ref,
            symbols,
            diags,
            here: None,
            phase: Phase::Resolve,
            depth: 0,
        };
        for &sym in &order {
            let Def::Const {
                state, span, kind, ..
            } = env.symbols.defs[sym.0 as usize]
            else {
                continue;
            };
            if state == ConstState::Pending {
                let _ = env.const_value(sym, span);
            }
            if kind == ConstKind::Register {
                if let Def::Const {
                    state: ConstState::Value(v),
                    span,
                    ctx,
                    ..
                } = env.symbols.defs[sym.0 as usize]
                {
                    for f in REGISTER_FIELDS.iter().filter_map(|n| field_named(n)) {
                        if f.code_of_number(v).is_none() {
                            let name = program_ref.interner.full_name(sym);
                            let d = Diagnostic::error(
                                ErrorKind::ValueOutOfRange,
                                format!("register alias `{name}` is {v}, not a register address"),
                            )
                            .primary(span, format!("field `{}` takes {}", f.name, f.expected()));
                            env.diags.push(program_ref.with_expansions(d, ctx));
                            break;
                        }
                    }
                }
            }
        }
    }

    let mut updates: Vec<(u32, isa::microword::Microword)> = Vec::new();
    {
        let program_ref: &Program = program;
        let mut env = SymbolEnv {
            program: program_ref,
            symbols,
            diags,
            here: None,
            phase: Phase::Resolve,
            depth: 0,
        };
        let mut last: Option<(u32, isa::microword::Microword)> = None;
        for fx in &program_ref.fixups {
            let rec = program_ref.words[fx.word as usize];
            if rec.address == WordRec::UNPLACED {
                continue;
            }
            let field = &FIELDS[fx.field as usize];
            env.here = Some(rec.address);
            let value = expr::eval(&program_ref.exprs, fx.expr, &mut env);
            let span = program_ref.exprs.span(fx.expr);
            let v = match value {
                Ok(v) => v,
                Err(e) => {
                    if let Some(mut d) = expr::report(e, &program_ref.interner, "a field value") {
                        if let expr::EvalError::Undefined(sym, _) = e {
                            d = d.maybe_note(suggest_symbol(program_ref, env.symbols, sym));
                        }
                        env.diags.push(program_ref.with_expansions(d, fx.ctx));
                    }
                    continue;
                }
            };
            if let Node::Sym(sym) = program_ref.exprs.node(fx.expr) {
                if let Def::Const {
                    kind: ConstKind::Register,
                    ..
                } = env.symbols.defs[sym.0 as usize]
                {
                    if !REGISTER_FIELDS
                        .iter()
                        .any(|n| n.eq_ignore_ascii_case(field.name))
                    {
                        let name = program_ref.interner.full_name(sym);
                        let d = Diagnostic::warning(
                            ErrorKind::RegisterAliasElsewhere,
                            format!("register alias `{name}` used in field `{}`", field.name),
                        )
                        .primary(span, "not a register address field")
                        .note(format!(
                            "register aliases are meant for {}",
                            REGISTER_FIELDS.join(", ")
                        ));
                        env.diags.push(program_ref.with_expansions(d, fx.ctx));
                    }
                }
            }
            let Some(code) = field.code_of_number(v) else {
                env.diags
                    .push(program_ref.with_expansions(range_error(field, v, span), fx.ctx));
                continue;
            };
            let word = match last {
                Some((w, word)) if w == fx.word => word,
                Some(done) => {
                    updates.push(done);
                    rec.word
                }
                None => rec.word,
            };
            match word.with(field.id, code) {
                Ok(nw) => last = Some((fx.word, nw)),
                Err(e) => {
                    let d = Diagnostic::error(ErrorKind::ValueOutOfRange, e.to_string())
                        .primary(span, "");
                    env.diags.push(d);
                    last = Some((fx.word, word));
                }
            }
        }
        if let Some(done) = last {
            updates.push(done);
        }
    }
    for (w, word) in updates {
        program.words[w as usize].word = word;
    }
    table_words(program, symbols, diags)
}

/// Evaluates the `.data` words of each table section.
fn table_words(
    program: &Program,
    symbols: &mut Symbols,
    diags: &mut Diagnostics,
) -> Vec<(u8, Vec<u32>)> {
    let tables = symbols.tables.clone();
    let mut env = SymbolEnv {
        program,
        symbols,
        diags,
        here: None,
        phase: Phase::Resolve,
        depth: 0,
    };
    let mut out = Vec::with_capacity(tables.len());
    for t in tables {
        let mut words = Vec::with_capacity(t.data.len());
        for (e, span) in t.data {
            match expr::eval(&program.exprs, e, &mut env) {
                Ok(v) if (-(1i64 << 31)..(1i64 << 32)).contains(&v) => words.push(v as u32),
                Ok(v) => {
                    env.diags.push(
                        Diagnostic::error(
                            ErrorKind::ValueOutOfRange,
                            format!("table word {v} does not fit 32 bits"),
                        )
                        .primary(span, "expected a number from -2147483648 to 4294967295"),
                    );
                    words.push(0);
                }
                Err(err) => {
                    if let Some(d) = expr::report(err, &program.interner, "`.data`") {
                        env.diags.push(d);
                    }
                    words.push(0);
                }
            }
        }
        out.push((t.number, words));
    }
    out
}

/// "did you mean" for an undefined symbol: the closest defined name (same scope first).
fn suggest_symbol(
    program: &Program,
    symbols: &Symbols,
    sym: crate::names::SymId,
) -> Option<String> {
    let want = program.interner.full_name(sym);
    let names: Vec<String> = symbols
        .order
        .iter()
        .map(|&s| program.interner.full_name(s))
        .collect();
    crate::diag::did_you_mean(
        &want,
        names.iter().map(String::as_str),
        false,
        str::to_string,
    )
    .or_else(|| {
        let local = program.interner.name(sym);
        let other = symbols.order.iter().find(|&&s| {
            program.interner.scope(s).is_some() && program.interner.name(s) == local && s != sym
        })?;
        Some(format!(
            "`{}` is a local label of another scope",
            program.interner.full_name(*other)
        ))
    })
}
