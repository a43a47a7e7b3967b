//! Pass 4, layout (collect symbols): walks the program in order, gives every word and label its
//! address, applies `.org`, checks the microstore bounds and overlapping words, defines labels
//! and constants (duplicates are errors), and opens `.table` sections for `.data`.
//!
//! Also home of the symbol table and the evaluation environment that layout and resolve share:
//! constants are evaluated lazily, on first use, with cycle detection.

use crate::Options;
use crate::diag::{Diagnostic, Diagnostics, ErrorKind};
use crate::expr::{self, Env, EvalError, ExprId};
use crate::names::SymId;
use crate::program::{ConstKind, Ctx, Elem, Program, WordRec};
use crate::source::Span;
use isa::microword::field_named;

/// Deepest chain of constants defined through other constants.
const MAX_CONST_DEPTH: u32 = 256;

/// The state of a constant's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ConstState {
    Pending,
    Busy,
    Value(i64),
    Failed,
}

/// What a symbol is defined as.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Def {
    None,
    Label {
        addr: u32,
        span: Span,
        ctx: Ctx,
    },
    Const {
        expr: ExprId,
        here: u32,
        span: Span,
        ctx: Ctx,
        kind: ConstKind,
        state: ConstState,
    },
}

impl Def {
    fn span(&self) -> Option<Span> {
        match *self {
            Def::None => None,
            Def::Label { span, .. } | Def::Const { span, .. } => Some(span),
        }
    }
}

/// A `.table` section being filled.
#[derive(Clone, Debug)]
pub(crate) struct TableBuild {
    pub(crate) number: u8,
    pub(crate) data: Vec<(ExprId, Span)>,
}

/// The symbol table and table sections.
#[derive(Debug)]
pub(crate) struct Symbols {
    /// Indexed by [`SymId`].
    pub(crate) defs: Vec<Def>,
    /// Defined symbols, in definition order.
    pub(crate) order: Vec<SymId>,
    /// Symbols that some element defines (for "defined further on").
    declared: Vec<bool>,
    pub(crate) tables: Vec<TableBuild>,
}

/// Which pass evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Only what the lines above define.
    Layout,
    /// Everything.
    Resolve,
}

/// The environment expressions are evaluated in.
pub(crate) struct SymbolEnv<'a> {
    pub(crate) program: &'a Program,
    pub(crate) symbols: &'a mut Symbols,
    pub(crate) diags: &'a mut Diagnostics,
    pub(crate) here: Option<u32>,
    pub(crate) phase: Phase,
    pub(crate) depth: u32,
}

impl Env for SymbolEnv<'_> {
    fn here(&self, span: Span) -> Result<i64, EvalError> {
        self.here.map(i64::from).ok_or(EvalError::NoHere(span))
    }

    fn symbol(&mut self, sym: SymId, span: Span) -> Result<i64, EvalError> {
        let i = sym.0 as usize;
        let def = self.symbols.defs.get(i).copied().unwrap_or(Def::None);
        match def {
            Def::None => {
                if self.phase == Phase::Layout && self.symbols.declared.get(i) == Some(&true) {
                    Err(EvalError::NotYet(sym, span))
                } else {
                    Err(EvalError::Undefined(sym, span))
                }
            }
            Def::Label { addr, .. } => Ok(i64::from(addr)),
            Def::Const {
                state: ConstState::Value(v),
                ..
            } => Ok(v),
            Def::Const {
                state: ConstState::Failed,
                ..
            } => Err(EvalError::Reported),
            Def::Const {
                state: ConstState::Busy,
                span: def_span,
                ctx,
                ..
            } => {
                let name = self.program.interner.full_name(sym);
                let d = Diagnostic::error(
                    ErrorKind::ConstantCycle,
                    format!("constant `{name}` is defined in terms of itself"),
                )
                .primary(def_span, "its value needs its own value")
                .secondary(span, "used here");
                let d = self.program.with_expansions(d, ctx);
                self.diags.push(d);
                self.set_state(sym, ConstState::Failed);
                Err(EvalError::Reported)
            }
            Def::Const {
                state: ConstState::Pending,
                ..
            } => self.const_value(sym, span),
        }
    }
}

impl SymbolEnv<'_> {
    fn set_state(&mut self, sym: SymId, new: ConstState) {
        if let Def::Const { state, .. } = &mut self.symbols.defs[sym.0 as usize] {
            *state = new;
        }
    }

    /// Evaluates a pending constant (its `$` is the address where it is defined).
    pub(crate) fn const_value(&mut self, sym: SymId, used: Span) -> Result<i64, EvalError> {
        let Def::Const {
            expr,
            here,
            span,
            ctx,
            ..
        } = self.symbols.defs[sym.0 as usize]
        else {
            return Err(EvalError::Undefined(sym, used));
        };
        if self.depth >= MAX_CONST_DEPTH {
            let d = Diagnostic::error(ErrorKind::Overflow, "constants nested too deeply").primary(
                span,
                format!("more than {MAX_CONST_DEPTH} constants defined through each other"),
            );
            self.diags.push(d);
            self.set_state(sym, ConstState::Failed);
            return Err(EvalError::Reported);
        }
        self.set_state(sym, ConstState::Busy);
        let saved_here = self.here.replace(here);
        self.depth += 1;
        let r = expr::eval(&self.program.exprs, expr, self);
        self.depth -= 1;
        self.here = saved_here;
        match r {
            Ok(v) => {
                self.set_state(sym, ConstState::Value(v));
                Ok(v)
            }
            Err(e @ EvalError::NotYet(..)) => {
                self.set_state(sym, ConstState::Pending);
                Err(e)
            }
            Err(e) => {
                if let Some(d) = expr::report(e, &self.program.interner, "a constant") {
                    let name = self.program.interner.full_name(sym);
                    let d = d.secondary(span, format!("in the value of `{name}`"));
                    let d = self.program.with_expansions(d, ctx);
                    self.diags.push(d);
                }
                self.set_state(sym, ConstState::Failed);
                Err(EvalError::Reported)
            }
        }
    }
}

/// A run of words with the same problem, reported once with a count.
struct Run {
    diag: Option<Diagnostic>,
    more: usize,
}

impl Run {
    fn new() -> Run {
        Run {
            diag: None,
            more: 0,
        }
    }

    fn flush(&mut self, diags: &mut Diagnostics) {
        if let Some(d) = self.diag.take() {
            let d = if self.more > 0 {
                d.note(format!(
                    "{} more word{} after it too",
                    self.more,
                    if self.more == 1 { "" } else { "s" }
                ))
            } else {
                d
            };
            diags.push(d);
        }
        self.more = 0;
    }
}

/// The table numbers `.table` takes: the codes of field `tab` other than its default (which
/// selects no table); 0..=255 if the table has no such field.
pub(crate) fn table_number_ok(n: i64) -> bool {
    match field_named("tab") {
        Some(f) => f.code_of_number(n).is_some_and(|c| c != f.default),
        None => (0..=255).contains(&n),
    }
}

fn table_numbers_expected() -> String {
    match field_named("tab") {
        Some(f) => format!(
            "a table number that field `tab` selects, other than its default {}",
            f.default
        ),
        None => "a number from 0 to 255".into(),
    }
}

/// Places every word and label.
pub(crate) fn layout(program: &mut Program, options: &Options, diags: &mut Diagnostics) -> Symbols {
    let n = program.interner.len();
    let mut symbols = Symbols {
        defs: vec![Def::None; n],
        order: Vec::new(),
        declared: vec![false; n],
        tables: Vec::new(),
    };
    for e in &program.elems {
        if let Elem::Label { sym, .. } | Elem::Const { sym, .. } = *e {
            symbols.declared[sym.0 as usize] = true;
        }
    }
    let limit = options.microstore_words;
    let mut owner: Vec<u32> = vec![u32::MAX; limit];
    let mut here: usize = 0;
    let mut past_end = Run::new();
    let mut overlap = Run::new();
    let mut table: Option<usize> = None;
    let mut orphan_data_reported = false;
    let program_ref: &Program = program;
    let mut placed: Vec<(u32, u32)> = Vec::with_capacity(program_ref.words.len());

    for elem in &program_ref.elems {
        match *elem {
            Elem::Word(w) => {
                let rec = program_ref.words[w as usize];
                if here >= limit {
                    overlap.flush(diags);
                    if past_end.diag.is_some() {
                        past_end.more += 1;
                    } else {
                        let d = Diagnostic::error(
                            ErrorKind::BeyondMicrostore,
                            "word past the end of the microstore",
                        )
                        .primary(
                            rec.span,
                            format!("this word would be at address 0x{here:03X}"),
                        )
                        .note(format!(
                            "the microstore holds {limit} words, addresses 0 to 0x{:03X}",
                            limit.saturating_sub(1)
                        ));
                        past_end.diag = Some(program_ref.with_expansions(d, rec.ctx));
                    }
                    here += 1;
                    continue;
                }
                past_end.flush(diags);
                let first = owner[here];
                if first != u32::MAX {
                    if overlap.diag.is_some() {
                        overlap.more += 1;
                    } else {
                        let first_rec = program_ref.words[first as usize];
                        let d = Diagnostic::error(
                            ErrorKind::OverlappingWords,
                            format!("address 0x{here:03X} is assembled twice"),
                        )
                        .primary(rec.span, "this word lands on an address already assembled")
                        .secondary(first_rec.span, "the word already there")
                        .note("an `.org` moved the address back over words assembled before");
                        let d = program_ref.with_expansions(d, rec.ctx);
                        overlap.diag = Some(program_ref.with_expansions(d, first_rec.ctx));
                    }
                } else {
                    overlap.flush(diags);
                    owner[here] = w;
                    placed.push((w, here as u32));
                }
                here += 1;
            }
            Elem::Label { sym, span, ctx } => {
                let addr = here.min(u32::MAX as usize) as u32;
                define(
                    program_ref,
                    &mut symbols,
                    diags,
                    sym,
                    Def::Label { addr, span, ctx },
                );
            }
            Elem::Const {
                sym,
                expr,
                span,
                kind,
                ctx,
            } => {
                let def = Def::Const {
                    expr,
                    here: here.min(u32::MAX as usize) as u32,
                    span,
                    ctx,
                    kind,
                    state: ConstState::Pending,
                };
                define(program_ref, &mut symbols, diags, sym, def);
            }
            Elem::Org { expr, span } => {
                past_end.flush(diags);
                overlap.flush(diags);
                let mut env = SymbolEnv {
                    program: program_ref,
                    symbols: &mut symbols,
                    diags,
                    here: Some(here.min(u32::MAX as usize) as u32),
                    phase: Phase::Layout,
                    depth: 0,
                };
                match expr::eval(&program_ref.exprs, expr, &mut env) {
                    Ok(v) if (0..=limit as i64).contains(&v) => here = v as usize,
                    Ok(v) => diags.push(
                        Diagnostic::error(
                            ErrorKind::BeyondMicrostore,
                            format!("`.org` address {v} is outside the microstore"),
                        )
                        .primary(
                            program_ref.exprs.span(expr),
                            format!(
                                "expected an address from 0 to 0x{:03X}",
                                limit.saturating_sub(1)
                            ),
                        ),
                    ),
                    Err(e) => {
                        if let Some(d) = expr::report(e, &program_ref.interner, "`.org`") {
                            diags.push(d.secondary(span, "in this `.org`"));
                        }
                    }
                }
            }
            Elem::Table { expr, span } => {
                orphan_data_reported = false;
                let mut env = SymbolEnv {
                    program: program_ref,
                    symbols: &mut symbols,
                    diags,
                    here: None,
                    phase: Phase::Layout,
                    depth: 0,
                };
                match expr::eval(&program_ref.exprs, expr, &mut env) {
                    Ok(v) if table_number_ok(v) => {
                        let number = v as u8;
                        table = Some(
                            match symbols.tables.iter().position(|t| t.number == number) {
                                Some(i) => i,
                                None => {
                                    symbols.tables.push(TableBuild {
                                        number,
                                        data: Vec::new(),
                                    });
                                    symbols.tables.len() - 1
                                }
                            },
                        );
                    }
                    Ok(v) => {
                        table = None;
                        diags.push(
                            Diagnostic::error(ErrorKind::ValueOutOfRange, format!("no table {v}"))
                                .primary(
                                    program_ref.exprs.span(expr),
                                    format!("expected {}", table_numbers_expected()),
                                ),
                        );
                    }
                    Err(e) => {
                        table = None;
                        if let Some(d) = expr::report(e, &program_ref.interner, "`.table`") {
                            diags.push(d.secondary(span, "in this `.table`"));
                        }
                    }
                }
            }
            Elem::Data { expr, span } => match table {
                Some(t) => symbols.tables[t].data.push((expr, span)),
                None => {
                    if !orphan_data_reported {
                        orphan_data_reported = true;
                        diags.push(
                            Diagnostic::error(
                                ErrorKind::TableData,
                                "`.data` outside a `.table` section",
                            )
                            .primary(span, "no table is open here")
                            .note("start the section with `.table N`"),
                        );
                    }
                }
            },
        }
    }
    past_end.flush(diags);
    overlap.flush(diags);
    for (w, addr) in placed {
        program.words[w as usize].address = addr;
    }
    debug_assert!(
        program
            .words
            .iter()
            .all(|w| w.address == WordRec::UNPLACED || (w.address as usize) < limit)
    );
    symbols
}

fn define(program: &Program, symbols: &mut Symbols, diags: &mut Diagnostics, sym: SymId, def: Def) {
    let slot = &mut symbols.defs[sym.0 as usize];
    if let Some(first) = slot.span() {
        let name = program.interner.full_name(sym);
        let (new_span, ctx) = match def {
            Def::Label { span, ctx, .. } | Def::Const { span, ctx, .. } => (span, ctx),
            Def::None => return,
        };
        let d = Diagnostic::error(
            ErrorKind::DuplicateSymbol,
            format!("`{name}` is defined twice"),
        )
        .primary(new_span, "defined again here")
        .secondary(first, "first defined here")
        .note("labels, constants and register aliases share one name space");
        diags.push(program.with_expansions(d, ctx));
        return;
    }
    *slot = def;
    symbols.order.push(sym);
}
