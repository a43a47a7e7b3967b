//! The program as the expand pass leaves it and the later passes read it: a flat list of
//! elements (words, labels, `.org`, constants, table data) in source order, with macros and
//! includes already expanded.
//!
//! A word's fields given as names or symbol-free numbers are encoded as soon as they are read;
//! a field whose value uses a symbol or `$` becomes a [`Fixup`] that the resolve pass fills in.

use crate::expr::{ExprArena, ExprId};
use crate::names::{Interner, SymId};
use crate::source::Span;
use isa::microword::Microword;

/// The macro expansion a token came from (0: none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Ctx(pub(crate) u32);

impl Ctx {
    /// Top level: not inside a macro.
    pub(crate) const TOP: Ctx = Ctx(0);
}

/// One use of a macro.
#[derive(Clone, Debug)]
pub(crate) struct Expansion {
    /// The macro's name.
    pub(crate) name: String,
    /// The use: the macro name and its arguments.
    pub(crate) call: Span,
    /// The expansion the use itself sits in.
    pub(crate) parent: Ctx,
}

/// Whether a constant is a plain constant or a register alias.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ConstKind {
    /// `.equ` / `.const`
    Constant,
    /// `.reg`
    Register,
}

/// One element, in source order.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Elem {
    /// A microword (index into [`Program::words`]).
    Word(u32),
    /// `name:` or `.name:`
    Label { sym: SymId, span: Span, ctx: Ctx },
    /// `.org expr`
    Org { expr: ExprId, span: Span },
    /// `.equ name, expr`, `.const`, `.reg`
    Const {
        sym: SymId,
        expr: ExprId,
        span: Span,
        kind: ConstKind,
        ctx: Ctx,
    },
    /// `.table expr`
    Table { expr: ExprId, span: Span },
    /// One value of `.data`
    Data { expr: ExprId, span: Span },
}

/// One microword.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WordRec {
    /// The word so far: defaults, plus every field known without symbols.
    pub(crate) word: Microword,
    /// The statement (its items, without labels).
    pub(crate) span: Span,
    /// The macro expansion it came from.
    pub(crate) ctx: Ctx,
    /// Its address, once the layout pass has placed it ([`WordRec::UNPLACED`] if it could not).
    pub(crate) address: u32,
}

impl WordRec {
    /// The address of a word that has none (past the microstore).
    pub(crate) const UNPLACED: u32 = u32::MAX;
}

/// A field whose value needs symbols.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fixup {
    /// The word (index into [`Program::words`]).
    pub(crate) word: u32,
    /// The field's row in the microword table.
    pub(crate) field: u16,
    /// The value.
    pub(crate) expr: ExprId,
    /// The macro expansion it came from.
    pub(crate) ctx: Ctx,
}

/// The whole expanded program.
#[derive(Debug)]
pub(crate) struct Program {
    pub(crate) elems: Vec<Elem>,
    pub(crate) words: Vec<WordRec>,
    pub(crate) fixups: Vec<Fixup>,
    pub(crate) exprs: ExprArena,
    pub(crate) interner: Interner,
    pub(crate) expansions: Vec<Expansion>,
}

impl Program {
    pub(crate) fn new() -> Program {
        Program {
            elems: Vec::new(),
            words: Vec::new(),
            fixups: Vec::new(),
            exprs: ExprArena::default(),
            interner: Interner::new(),
            expansions: Vec::new(),
        }
    }

    /// The expansion behind a context.
    pub(crate) fn expansion(&self, ctx: Ctx) -> Option<&Expansion> {
        (ctx.0 > 0).then(|| &self.expansions[ctx.0 as usize - 1])
    }

    /// Adds "in this use of macro `m`" labels for every expansion around `ctx`.
    pub(crate) fn with_expansions(
        &self,
        mut d: crate::diag::Diagnostic,
        mut ctx: Ctx,
    ) -> crate::diag::Diagnostic {
        let mut hops = 0;
        while let Some(x) = self.expansion(ctx) {
            d = d.secondary(x.call, format!("in this use of macro `{}`", x.name));
            ctx = x.parent;
            hops += 1;
            if hops > 8 {
                d = d.note("(more macro uses around this one are not shown)");
                break;
            }
        }
        d
    }

    /// The outermost use of a macro around `ctx` (where a listing shows the word's source).
    pub(crate) fn outermost_call(&self, mut ctx: Ctx) -> Option<&Expansion> {
        let mut last = None;
        while let Some(x) = self.expansion(ctx) {
            last = Some(x);
            ctx = x.parent;
        }
        last
    }
}
