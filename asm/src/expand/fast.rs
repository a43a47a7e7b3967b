//! The fast path of the expand pass, for the line most programs are made of: labels, then
//! `field=VALUE` items (no blank around `=`), then perhaps a comment.
//!
//! Such a line is read straight from its tokens (from the [`crate::lexer`], as every line is),
//! without building a statement: a short field name and a plain value name are packed into
//! integers and each looked up with one probe of a perfect hash ([`FieldNames::field_in`],
//! [`FieldNames::value_in`]), and the code is set from a table ([`FieldNames::set`]). A lone
//! symbol (`name`, `.local`, `global.local`) or number is read as the expression parser reads
//! it; any other value (an expression) is parsed with the general machinery. The line is
//! committed only when every item is valid; any other line (a joined one, one with a lexical
//! error, one with a problem) is rolled back and left to the general path, which then reports
//! the problem. Both paths give the same program: a test assembles the examples and generated
//! programs both ways and compares.
//!
//! [`FieldNames::field_in`]: crate::names::FieldNames::field_in
//! [`FieldNames::value_in`]: crate::names::FieldNames::value_in
//! [`FieldNames::set`]: crate::names::FieldNames::set

use super::{Expander, FIELDS, Kind, Tok};
use crate::expr::{self, ExprId, ExprParser, NoSymbols, parse_number};
use crate::names::{SymId, pack_folded_in};
use crate::program::{Ctx, Elem, Fixup, WordRec};

use crate::source::{FileId, Span};
use isa::microword::Values;

/// What an item gives its field.
#[derive(Clone, Copy, Debug)]
enum Value {
    /// A code known now.
    Code(u64),
    /// An expression that needs symbols (already in the arena).
    Expr(ExprId),
}

/// The most fields the fast path tracks (a larger table leaves every line to the general
/// path).
const MAX_FIELDS: usize = 256;

/// Reused buffers.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    labels: Vec<Tok>,
    fixups: Vec<(u16, ExprId)>,
}

/// The word being built from a line's items.
struct Building {
    word: isa::microword::Microword,
    seen: [u64; MAX_FIELDS / 64],
    items: usize,
    first: u32,
    last: u32,
}

/// The kind of the token after `toks[k]` if it follows with nothing between.
#[inline]
fn adjacent(toks: &[Tok], k: usize) -> Option<Kind> {
    toks.get(k + 1)
        .filter(|n| n.span.start == toks[k].span.end)
        .map(|n| n.kind)
}

impl Expander<'_> {
    /// Takes the line `toks` of `file` if it is a plain line; returns `false` (having changed
    /// nothing) to leave it to the general path.
    pub(super) fn fast_line(&mut self, file: FileId, text: &str, toks: &[Tok]) -> bool {
        if toks.is_empty() {
            return false;
        }
        let mut scratch = std::mem::take(&mut self.fast);
        let arena_mark = self.program.exprs.mark();
        let diags_mark = self.diags.len();
        let r = self.fast_line_with(&mut scratch, file, text, toks);
        if r.is_none() {
            self.program.exprs.truncate(arena_mark);
            self.diags.truncate(diags_mark);
        }
        self.fast = scratch;
        r.is_some()
    }

    fn fast_line_with(
        &mut self,
        sc: &mut Scratch,
        file: FileId,
        text: &str,
        toks: &[Tok],
    ) -> Option<()> {
        if FIELDS.len() > MAX_FIELDS {
            return None;
        }
        let b = text.as_bytes();
        sc.labels.clear();
        sc.fixups.clear();
        let mut w = Building {
            word: self.default_word,
            seen: [0; MAX_FIELDS / 64],
            items: 0,
            first: 0,
            last: 0,
        };
        // The scope `.local` names in this line's values refer to: a global label on the line
        // opens a new one.
        let mut scope: Option<SymId> = self.scope;
        let mut k = 0;
        while k < toks.len() {
            let t = toks[k];
            let (s, e) = (t.span.start as usize, t.span.end as usize);
            let next = adjacent(toks, k);
            match t.kind {
                Kind::Ident if next == Some(Kind::Eq) => {
                    k = self.fast_item(sc, &mut w, text, toks, k, scope)?;
                }
                Kind::Ident if next.is_none() && b[s..e].eq_ignore_ascii_case(b"nop") => {
                    // `nop` sets no field.
                    if w.items == 0 {
                        w.first = t.span.start;
                    }
                    w.items += 1;
                    w.last = t.span.end;
                    k += 1;
                }
                Kind::Ident | Kind::QualIdent | Kind::DotIdent
                    if w.items == 0 && next == Some(Kind::Colon) =>
                {
                    match t.kind {
                        Kind::Ident => {
                            scope = Some(self.program.interner.intern(None, &text[s..e]));
                        }
                        Kind::DotIdent => {
                            scope?;
                        }
                        _ => {}
                    }
                    sc.labels.push(t);
                    k += 2;
                }
                _ => return None,
            }
        }

        // Commit: the labels, then the word and its fixups.
        for &t in &sc.labels {
            self.label(t, Ctx::TOP);
        }
        if w.items > 0 {
            let index = self.program.words.len() as u32;
            for &(field, expr) in &sc.fixups {
                self.program.fixups.push(Fixup {
                    word: index,
                    field,
                    expr,
                    ctx: Ctx::TOP,
                });
            }
            self.program.words.push(WordRec {
                word: w.word,
                span: Span {
                    file,
                    start: w.first,
                    end: w.last,
                },
                ctx: Ctx::TOP,
                address: WordRec::UNPLACED,
            });
            self.program.elems.push(Elem::Word(index));
        }
        Some(())
    }

    /// One `name=VALUE` item, `toks[k]` its name and `toks[k + 1]` its `=`, into `w`; returns
    /// the index of the token after it.
    fn fast_item(
        &mut self,
        sc: &mut Scratch,
        w: &mut Building,
        text: &str,
        toks: &[Tok],
        k: usize,
        scope: Option<SymId>,
    ) -> Option<usize> {
        let b = text.as_bytes();
        let name_tok = toks[k];
        let (ns, ne) = (name_tok.span.start as usize, name_tok.span.end as usize);
        let name = pack_folded_in(b, ns, ne);
        let vk = k + 2;
        // A plain value: one token right after the `=`, ending the item.
        let plain = match toks.get(vk) {
            Some(v)
                if v.span.start == toks[k + 1].span.end
                    && toks.get(vk + 1).is_none_or(|n| n.span.start != v.span.end) =>
            {
                Some(*v)
            }
            _ => None,
        };
        let (row, value, next, last) = match plain.map(|v| (v.kind, v.span)) {
            Some((Kind::Ident, v)) => {
                let (vs, ve) = (v.start as usize, v.end as usize);
                let row = self.fields.field_in(name, &b[ns..ne])?;
                let value = match FIELDS[row].values {
                    Values::Names(_) => {
                        let packed = pack_folded_in(b, vs, ve);
                        Value::Code(self.fields.value_in(row, packed, &b[vs..ve])?)
                    }
                    _ => {
                        let sym = self.program.interner.intern(None, &text[vs..ve]);
                        self.symbol_value(sym, v)
                    }
                };
                (row, value, vk + 1, v.end)
            }
            Some((kind @ (Kind::Number | Kind::QualIdent | Kind::DotIdent), v)) => {
                let row = self.fields.field_in(name, &b[ns..ne])?;
                let field = &FIELDS[row];
                if let Values::Names(_) = field.values {
                    return None;
                }
                let value_text = &text[v.range()];
                // As the expression parser reads a lone operand.
                let value = match kind {
                    Kind::Number => {
                        Value::Code(field.code_of_number(parse_number(value_text).ok()?)?)
                    }
                    Kind::QualIdent => {
                        let (g, l) = value_text.split_once('.')?;
                        let g = self.program.interner.intern(None, g);
                        let sym = self.program.interner.intern(Some(g), l);
                        self.symbol_value(sym, v)
                    }
                    _ => {
                        let sym = self.program.interner.intern(Some(scope?), &value_text[1..]);
                        self.symbol_value(sym, v)
                    }
                };
                (row, value, vk + 1, v.end)
            }
            _ => {
                let row = self.fields.field_in(name, &b[ns..ne])?;
                let field = &FIELDS[row];
                if let Values::Names(_) = field.values {
                    return None;
                }
                let (value, next) = self.fast_expr(toks, vk, scope, field)?;
                (row, value, next, toks[next - 1].span.end)
            }
        };
        let bit = 1u64 << (row % 64);
        if w.seen[row / 64] & bit != 0 {
            return None;
        }
        w.seen[row / 64] |= bit;
        match value {
            Value::Code(code) => w.word = self.fields.set(w.word, row, code)?,
            Value::Expr(e) => sc.fixups.push((row as u16, e)),
        }
        if w.items == 0 {
            w.first = name_tok.span.start;
        }
        w.items += 1;
        w.last = last;
        Some(next)
    }

    /// A value that is one symbol, at `span`.
    #[inline]
    fn symbol_value(&mut self, sym: SymId, span: Span) -> Value {
        Value::Expr(self.program.exprs.push(expr::Node::Sym(sym), span))
    }

    /// A value expression from `toks[vk]` (up to the next `=`), parsed with the general
    /// machinery; returns it and the index of the token after it.
    fn fast_expr(
        &mut self,
        toks: &[Tok],
        vk: usize,
        scope: Option<SymId>,
        field: &isa::microword::Field,
    ) -> Option<(Value, usize)> {
        let rest = toks.get(vk..)?;
        let rest = &rest[..rest
            .iter()
            .position(|t| t.kind == Kind::Eq)
            .unwrap_or(rest.len())];
        let mut pos = 0;
        let mark = self.program.exprs.mark();
        let e = ExprParser {
            sources: self.sources,
            interner: &mut self.program.interner,
            arena: &mut self.program.exprs,
            diags: self.diags,
            scope,
        }
        .parse(rest, &mut pos)?;
        // The value must end this item.
        if pos == 0 || adjacent(toks, vk + pos - 1).is_some() {
            return None;
        }
        let next = vk + pos;
        if self.program.exprs.is_constant(e) {
            let v = expr::eval(&self.program.exprs, e, &mut NoSymbols).ok()?;
            self.program.exprs.truncate(mark);
            return Some((Value::Code(field.code_of_number(v)?), next));
        }
        Some((Value::Expr(e), next))
    }
}
