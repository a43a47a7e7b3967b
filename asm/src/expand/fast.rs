//! The fast path of the expand pass, for the line most programs are made of: labels, then
//! `field=VALUE` items (no blank around `=`), then perhaps a comment.
//!
//! Such a line is read straight from its bytes: names are packed into integers while they are
//! scanned and looked up in one probe ([`FieldNames::pair_packed`]). A value that is not a
//! plain name or number (an expression, `.local`, `global.local`) is lexed and parsed with the
//! general machinery, from its first byte. The line is committed only when every item is
//! valid; any other line, and any line with a problem, is rolled back and left to the general
//! path, which then reports the problem. Both paths give the same program: a test assembles
//! the examples and generated programs both ways and compares.
//!
//! [`FieldNames::pair_packed`]: crate::names::FieldNames::pair_packed

use super::{Expander, FIELDS, Kind, Tok};
use crate::expr::{self, ExprId, ExprParser, NoSymbols, parse_number};
use crate::lexer::{BLANK, IDENT_CONT, IDENT_START, LineLexer, class, skip_to_newline};
use crate::names::SymId;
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
    labels: Vec<(Kind, u32, u32)>,
    fixups: Vec<(u16, ExprId)>,
    toks: Vec<Tok>,
}

/// The word being built from a line's items.
struct Building {
    word: isa::microword::Microword,
    seen: [u64; MAX_FIELDS / 64],
    items: usize,
    first: u32,
    last: u32,
}

/// Scans an identifier from `i`, packing it lowercased as [`crate::names::pack_folded`]
/// does; returns the end and the packed name (`None` past 8 bytes). Eight bytes are
/// classified at once where the text has them.
#[inline(always)]
fn scan_packed(b: &[u8], i: usize) -> (usize, Option<u64>) {
    let Some(eight) = b.get(i..i + 8) else {
        let e = scan_ident(b, i);
        return (e, crate::names::pack_folded(&b[i..e]));
    };
    let mut w = [0u8; 8];
    w.copy_from_slice(eight);
    let v = u64::from_le_bytes(w);
    let len = (not_ident_bytes(v).trailing_zeros() / 8) as usize;
    if len == 8 {
        let e = scan_ident(b, i + 8);
        return (e, (e - i == 8).then(|| lowercase_ascii(v)));
    }
    let mask = (1u64 << (8 * len)) - 1;
    (i + len, Some(lowercase_ascii(v & mask)))
}

const ONES: u64 = 0x0101_0101_0101_0101;
const HIGHS: u64 = 0x8080_8080_8080_8080;

/// Per byte (of a word whose bytes are below 0x80), the high bit set where the byte is at
/// least `c`.
#[inline(always)]
fn at_least(low7: u64, c: u8) -> u64 {
    (low7 + (0x80 - u64::from(c)) * ONES) & HIGHS
}

/// The high bit of each byte of `v` that is not an identifier byte `[A-Za-z0-9_]`.
#[inline(always)]
fn not_ident_bytes(v: u64) -> u64 {
    let low7 = v & (0x7f * ONES);
    let folded = low7 | (0x20 * ONES);
    let letter = at_least(folded, b'a') & !at_least(folded, b'z' + 1);
    let digit = at_least(low7, b'0') & !at_least(low7, b'9' + 1);
    let underscore = at_least(low7, b'_') & !at_least(low7, b'_' + 1);
    !((letter | digit | underscore) & !v) & HIGHS
}

/// ASCII-lowercases the eight bytes of `v` at once.
#[inline(always)]
fn lowercase_ascii(v: u64) -> u64 {
    let low7 = v & (0x7f * ONES);
    let upper = at_least(low7, b'A') & !at_least(low7, b'Z' + 1) & !v;
    v | (upper >> 2)
}

#[inline]
fn scan_ident(b: &[u8], i: usize) -> usize {
    let rest = &b[i.min(b.len())..];
    i + rest
        .iter()
        .position(|&c| class(c) & IDENT_CONT == 0)
        .unwrap_or(rest.len())
}

#[inline]
fn ident_starts(b: &[u8], i: usize) -> bool {
    i < b.len() && class(b[i]) & IDENT_START != 0
}

/// Whether `b[i]` ends an item: a blank, the line end, a comment, the end of the text.
#[inline]
fn ends_item(b: &[u8], i: usize) -> bool {
    i >= b.len()
        || class(b[i]) & BLANK != 0
        || b[i] == b'\n'
        || b[i] == b';'
        || (b[i] == b'/' && i + 1 < b.len() && b[i + 1] == b'/')
}

impl Expander<'_> {
    /// Reads the line at byte `pos` of `file` if it is a plain line; returns where the next
    /// line starts, or `None` (having changed nothing) to leave it to the general path.
    pub(super) fn fast_line(&mut self, file: FileId, text: &str, pos: usize) -> Option<usize> {
        if pos >= text.len() {
            return None;
        }
        let mut scratch = std::mem::take(&mut self.fast);
        let arena_mark = self.program.exprs.mark();
        let diags_mark = self.diags.len();
        let r = self.fast_line_with(&mut scratch, file, text, pos);
        if r.is_none() {
            self.program.exprs.truncate(arena_mark);
            self.diags.truncate(diags_mark);
        }
        self.fast = scratch;
        r
    }

    fn fast_line_with(
        &mut self,
        sc: &mut Scratch,
        file: FileId,
        text: &str,
        pos: usize,
    ) -> Option<usize> {
        if FIELDS.len() > MAX_FIELDS {
            return None;
        }
        let b = text.as_bytes();
        let n = b.len();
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
        let mut i = pos;
        let end = loop {
            while i < n && class(b[i]) & BLANK != 0 {
                i += 1;
            }
            if i >= n {
                break n;
            }
            let c = b[i];
            if c == b'\n' {
                break i + 1;
            }
            if c == b';' || (c == b'/' && i + 1 < n && b[i + 1] == b'/') {
                break (skip_to_newline(b, i) + 1).min(n);
            }
            let s = i;
            if class(c) & IDENT_START != 0 {
                let (e, packed) = scan_packed(b, i);
                i = e;
                if i < n && b[i] == b'=' {
                    i = self.fast_item(sc, &mut w, file, text, s, e, packed, i + 1, scope)?;
                    continue;
                }
                if ends_item(b, i) && b[s..e].eq_ignore_ascii_case(b"nop") {
                    // `nop` sets no field.
                    if w.items == 0 {
                        w.first = s as u32;
                    }
                    w.items += 1;
                    w.last = e as u32;
                    continue;
                }
                if w.items > 0 {
                    return None;
                }
                if i < n && b[i] == b'.' && ident_starts(b, i + 1) {
                    i = scan_ident(b, i + 1);
                    if i < n && b[i] == b':' {
                        sc.labels.push((Kind::QualIdent, s as u32, i as u32));
                        i += 1;
                        continue;
                    }
                    return None;
                }
                if i < n && b[i] == b':' {
                    sc.labels.push((Kind::Ident, s as u32, e as u32));
                    scope = Some(self.program.interner.intern(None, &text[s..e]));
                    i += 1;
                    continue;
                }
                return None;
            }
            if c == b'.' && ident_starts(b, i + 1) && w.items == 0 {
                i = scan_ident(b, i + 1);
                if i < n && b[i] == b':' {
                    scope?;
                    sc.labels.push((Kind::DotIdent, s as u32, i as u32));
                    i += 1;
                    continue;
                }
            }
            return None;
        };

        // Commit: the labels, then the word and its fixups.
        for &(kind, s, e) in &sc.labels {
            self.label(
                Tok {
                    kind,
                    span: Span {
                        file,
                        start: s,
                        end: e,
                    },
                },
                Ctx::TOP,
            );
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
        Some(end)
    }

    /// One `name=VALUE` item whose value starts at `vs`, into `w`; returns where it ends.
    #[allow(clippy::too_many_arguments)]
    fn fast_item(
        &mut self,
        sc: &mut Scratch,
        w: &mut Building,
        file: FileId,
        text: &str,
        ns: usize,
        ne: usize,
        name: Option<u64>,
        vs: usize,
        scope: Option<SymId>,
    ) -> Option<usize> {
        let b = text.as_bytes();
        let mut i = vs;
        let mut found: Option<(usize, Value)> = None;
        if ident_starts(b, i) {
            let (e, value) = scan_packed(b, i);
            if ends_item(b, e) {
                // A plain name: one probe for (field, value) when both are short.
                if let (Some(f), Some(v)) = (name, value) {
                    if let Some((row, code)) = self.fields.pair_packed(f, v) {
                        found = Some((row, Value::Code(code)));
                    }
                }
                if found.is_none() {
                    let row = self.field_row(name, &b[ns..ne])?;
                    found = Some(match FIELDS[row].values {
                        Values::Names(_) => (row, Value::Code(self.fields.value(row, &b[i..e])?)),
                        _ => {
                            let sym = self.program.interner.intern(None, &text[i..e]);
                            let span = Span {
                                file,
                                start: i as u32,
                                end: e as u32,
                            };
                            (
                                row,
                                Value::Expr(self.program.exprs.push(expr::Node::Sym(sym), span)),
                            )
                        }
                    });
                }
                i = e;
            }
        }
        let (row, value) = match found {
            Some(f) => f,
            None => {
                let row = self.field_row(name, &b[ns..ne])?;
                let field = &FIELDS[row];
                if let Values::Names(_) = field.values {
                    return None;
                }
                let e = if b.get(i).is_some_and(u8::is_ascii_digit) {
                    scan_ident(b, i)
                } else {
                    i
                };
                if e > i && ends_item(b, e) {
                    let v = parse_number(&text[i..e]).ok()?;
                    i = e;
                    (row, Value::Code(field.code_of_number(v)?))
                } else {
                    (row, self.fast_expr(sc, file, text, &mut i, scope, field)?)
                }
            }
        };
        let bit = 1u64 << (row % 64);
        if w.seen[row / 64] & bit != 0 {
            return None;
        }
        w.seen[row / 64] |= bit;
        match value {
            Value::Code(code) => w.word = w.word.with(FIELDS[row].id, code).ok()?,
            Value::Expr(e) => sc.fixups.push((row as u16, e)),
        }
        if w.items == 0 {
            w.first = ns as u32;
        }
        w.items += 1;
        w.last = i as u32;
        Some(i)
    }

    /// The row of a field name, packed when short.
    #[inline(always)]
    fn field_row(&self, packed: Option<u64>, name: &[u8]) -> Option<usize> {
        match packed {
            Some(p) => self.fields.field_packed(p),
            None => self.fields.field(name),
        }
    }

    /// A value expression at `*i`, lexed and parsed with the general machinery.
    fn fast_expr(
        &mut self,
        sc: &mut Scratch,
        file: FileId,
        text: &str,
        i: &mut usize,
        scope: Option<SymId>,
        field: &isa::microword::Field,
    ) -> Option<Value> {
        let mut lexer = LineLexer::new(text, file);
        lexer.skip_to(*i);
        let mut toks = std::mem::take(&mut sc.toks);
        lexer.tokens_before_eq(&mut toks, self.diags);
        let mut pos = 0;
        let mark = self.program.exprs.mark();
        let parsed = ExprParser {
            sources: self.sources,
            interner: &mut self.program.interner,
            arena: &mut self.program.exprs,
            diags: self.diags,
            scope,
        }
        .parse(&toks, &mut pos);
        let end = (pos > 0).then(|| toks[pos - 1].span.end as usize);
        sc.toks = toks;
        let (e, end) = (parsed?, end?);
        // The value must end this item, on this physical line.
        if !ends_item(text.as_bytes(), end) || text.as_bytes()[*i..end].contains(&b'\n') {
            return None;
        }
        *i = end;
        if self.program.exprs.is_constant(e) {
            let v = expr::eval(&self.program.exprs, e, &mut NoSymbols).ok()?;
            self.program.exprs.truncate(mark);
            return Some(Value::Code(field.code_of_number(v)?));
        }
        Some(Value::Expr(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_while_scanning_matches_pack_folded() {
        let text = b"alu=ADD SrC=Ab z9_Q=x ABCDEFGH=1 abcdefghi=2 tail";
        let mut i = 0;
        while i < text.len() {
            if class(text[i]) & IDENT_START != 0 {
                let (e, packed) = scan_packed(text, i);
                assert_eq!(
                    packed,
                    crate::names::pack_folded(&text[i..e]),
                    "{:?}",
                    std::str::from_utf8(&text[i..e])
                );
                i = e;
            } else {
                i += 1;
            }
        }
        for c in 0..=255u8 {
            let expect = if c.is_ascii_uppercase() { c + 32 } else { c };
            assert_eq!(
                lowercase_ascii(u64::from(c) << 16) >> 16,
                u64::from(expect),
                "{c}"
            );
            let ident = c.is_ascii_alphanumeric() || c == b'_';
            let v = (u64::from(c) << 24) | (u64::from_le_bytes(*b"a_Z\0\0\0\0\0") & 0xff_ffff);
            assert_eq!(not_ident_bytes(v) & (0x80 << 24) == 0, ident, "{c}");
            assert_eq!(not_ident_bytes(v) & 0x80_8080, 0);
        }
        // Names near the end of the text (fewer than 8 bytes left).
        for text in [
            &b"ab"[..],
            b"abcdefgh",
            b"abcdefghij",
            b"A_1 ",
            b"ABCDEFGHI",
        ] {
            let (e, p) = scan_packed(text, 0);
            assert_eq!(p, crate::names::pack_folded(&text[..e]));
        }
    }
}
