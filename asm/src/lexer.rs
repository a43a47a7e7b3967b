//! Pass 1, lex: source text to tokens, one logical line at a time.
//!
//! Tokens are 16-byte values (kind, file, byte span); no token owns a string. A logical line
//! ends at a newline; a `\` at the end of a line (before an optional comment) joins the next
//! one. Comments (`;` or `//` to the end of the line) and blanks are skipped. A character that
//! starts no token is reported and skipped, so the line still assembles as far as it can.
//!
//! The token grammar is declared with logos (the private `Raw` enum, derived with
//! `#[derive(Logos)]`); [`LineLexer`] drives a [`logos::Lexer`] over the whole file and cuts
//! its tokens into lines. Besides the tokens below, the grammar has the newline, the
//! continuation (`\`, blanks, an optional comment, the newline; a joined line is flagged,
//! [`LineLexer::joined`]) and a lowest-priority catch-all for one character, so logos itself
//! never fails: each character that starts no token is one such match, and a run of them is
//! reported once. An unterminated string is a token of its own (`OpenStr`), reported and
//! kept.
//!
//! Most of a program is `name=value` items, and logos spends its time per match more than per
//! byte: so the grammar also matches a whole item with nothing between its parts (`name=name`,
//! `name=global.local`, `name=number`) as one token, which [`LineLexer`] cuts back into its
//! three tokens (the same tokens as matched one by one). That, with the fast path of the expand
//! pass, took the 100,000-word benchmark (`cargo bench -p asm`) from 0.62 to about 1.05 M
//! words/s. The lexer also records where lines start as it passes them
//! ([`LineLexer::into_line_starts`]), so the text is not scanned for them again.
//!
//! | kind | pattern |
//! |---|---|
//! | `Ident` | `[A-Za-z_][A-Za-z0-9_]*` |
//! | `DotIdent` | `\.[A-Za-z_][A-Za-z0-9_]*` |
//! | `QualIdent` | `[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*` |
//! | `Number` | `[0-9][0-9A-Za-z_]*` (digits checked by the parser) |
//! | `Str` | `"` ... `"` on one line, `\` escapes the next character |
//! | punctuation | `= , : ( ) + - * / % << >> & \| ^ ~ $` |

use crate::diag::{Diagnostic, Diagnostics, ErrorKind};
use crate::source::{FileId, Span};
use logos::Logos;

/// What a token is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// `name`
    Ident,
    /// `.name`: a directive, or a local label.
    DotIdent,
    /// `global.local`
    QualIdent,
    /// A number in any radix; its digits are checked by the parser.
    Number,
    /// `"text"`
    Str,
    /// `"text` without the closing quote.
    OpenStr,
    /// `=`
    Eq,
    /// `,`
    Comma,
    /// `:`
    Colon,
    /// `(`
    LParen,
    /// `)`
    RParen,
    /// `+`
    Plus,
    /// `-`
    Minus,
    /// `*`
    Star,
    /// `/`
    Slash,
    /// `%`
    Percent,
    /// `<<`
    Shl,
    /// `>>`
    Shr,
    /// `&`
    Amp,
    /// `|`
    Pipe,
    /// `^`
    Caret,
    /// `~`
    Tilde,
    /// `$`: the address of the current word.
    Dollar,
}

impl Kind {
    /// How the token is written, for "expected" messages.
    pub(crate) fn describe(self) -> &'static str {
        match self {
            Kind::Ident => "a name",
            Kind::DotIdent => "a `.name`",
            Kind::QualIdent => "a `global.local` name",
            Kind::Number => "a number",
            Kind::Str | Kind::OpenStr => "a string",
            Kind::Eq => "`=`",
            Kind::Comma => "`,`",
            Kind::Colon => "`:`",
            Kind::LParen => "`(`",
            Kind::RParen => "`)`",
            Kind::Plus => "`+`",
            Kind::Minus => "`-`",
            Kind::Star => "`*`",
            Kind::Slash => "`/`",
            Kind::Percent => "`%`",
            Kind::Shl => "`<<`",
            Kind::Shr => "`>>`",
            Kind::Amp => "`&`",
            Kind::Pipe => "`|`",
            Kind::Caret => "`^`",
            Kind::Tilde => "`~`",
            Kind::Dollar => "`$`",
        }
    }
}

/// One token: its kind and where its text is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Tok {
    pub(crate) kind: Kind,
    pub(crate) span: Span,
}

/// The token grammar, as logos reads it: [`Kind`]'s tokens, plus the line structure (newline,
/// continuation) and a catch-all for a character that starts no token.
#[derive(Logos, Clone, Copy, Debug, PartialEq, Eq)]
#[logos(skip(r"[ \t\r\f]+|;[^\n]*|//[^\n]*", allow_greedy = true))]
enum Raw {
    #[token("\n")]
    Newline,
    /// `\`, blanks, an optional comment, then the newline: the next line joins this one.
    #[regex(r"\\[ \t\r\f]*(;[^\n]*|//[^\n]*)?\n", allow_greedy = true)]
    Join,
    /// One character that starts no token (any longer match wins over it).
    #[regex(".", priority = 0)]
    Bad,
    /// `name=name` with nothing between: one match for the three tokens of the commonest
    /// item, cut apart again by [`LineLexer`] (so every line yields the same tokens as without
    /// it; it only saves the lexer two matches an item).
    #[regex("[A-Za-z_][A-Za-z0-9_]*=[A-Za-z_][A-Za-z0-9_]*")]
    ItemIdent,
    /// `name=global.local`
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*=[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*")]
    ItemQualIdent,
    /// `name=number`
    #[regex("[A-Za-z_][A-Za-z0-9_]*=[0-9][0-9A-Za-z_]*")]
    ItemNumber,
    #[regex("[A-Za-z_][A-Za-z0-9_]*")]
    Ident,
    #[regex(r"\.[A-Za-z_][A-Za-z0-9_]*")]
    DotIdent,
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*")]
    QualIdent,
    #[regex("[0-9][0-9A-Za-z_]*")]
    Number,
    #[regex(r#""([^"\\\n]|\\[^\n])*""#)]
    Str,
    #[regex(r#""([^"\\\n]|\\[^\n])*"#)]
    OpenStr,
    #[token("=")]
    Eq,
    #[token(",")]
    Comma,
    #[token(":")]
    Colon,
    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("%")]
    Percent,
    #[token("<<")]
    Shl,
    #[token(">>")]
    Shr,
    #[token("&")]
    Amp,
    #[token("|")]
    Pipe,
    #[token("^")]
    Caret,
    #[token("~")]
    Tilde,
    #[token("$")]
    Dollar,
}

/// Reads a file's tokens line by line, with a [`logos::Lexer`].
pub(crate) struct LineLexer<'s> {
    lex: logos::Lexer<'s, Raw>,
    file: FileId,
    at_end: bool,
    joined: bool,
    /// Where the lines read so far start (every `\n` ends a newline or a continuation).
    line_starts: Vec<u32>,
}

impl<'s> LineLexer<'s> {
    pub(crate) fn new(text: &'s str, file: FileId) -> LineLexer<'s> {
        LineLexer {
            lex: Raw::lexer(text),
            file,
            at_end: false,
            joined: false,
            line_starts: vec![0],
        }
    }

    /// Where the text's lines start (0, and one past every `\n`), once [`LineLexer::next_line`]
    /// has returned `false`: recorded on the way, so the source database need not scan the
    /// text for them again.
    pub(crate) fn into_line_starts(self) -> Vec<u32> {
        self.line_starts
    }

    /// Whether the line last read was joined from several with `\`.
    pub(crate) fn joined(&self) -> bool {
        self.joined
    }

    /// Replaces `out` with the tokens of the next logical line (without its newline).
    /// Returns `false` when the text is used up and no line is left.
    pub(crate) fn next_line(&mut self, out: &mut Vec<Tok>, diags: &mut Diagnostics) -> bool {
        out.clear();
        self.joined = false;
        if self.at_end {
            return false;
        }
        let mut bad: Option<Span> = None;
        loop {
            let Some(raw) = self.lex.next() else {
                self.at_end = true;
                break;
            };
            let r = self.lex.span();
            let span = Span {
                file: self.file,
                start: r.start as u32,
                end: r.end as u32,
            };
            let kind = match raw {
                Ok(Raw::Newline) => {
                    self.line_starts.push(span.end);
                    break;
                }
                Ok(Raw::Join) => {
                    self.line_starts.push(span.end);
                    self.joined = true;
                    continue;
                }
                // `Bad` matches any character, so logos reports no error; were it to, the
                // text it skipped would be reported the same way.
                Ok(Raw::Bad) | Err(()) => {
                    bad_char(span, &mut bad, diags);
                    continue;
                }
                Ok(Raw::ItemIdent) => {
                    self.item(out, span, Kind::Ident, &mut bad, diags);
                    continue;
                }
                Ok(Raw::ItemQualIdent) => {
                    self.item(out, span, Kind::QualIdent, &mut bad, diags);
                    continue;
                }
                Ok(Raw::ItemNumber) => {
                    self.item(out, span, Kind::Number, &mut bad, diags);
                    continue;
                }
                Ok(Raw::Ident) => Kind::Ident,
                Ok(Raw::DotIdent) => Kind::DotIdent,
                Ok(Raw::QualIdent) => Kind::QualIdent,
                Ok(Raw::Number) => Kind::Number,
                Ok(Raw::Str) => Kind::Str,
                Ok(Raw::OpenStr) => Kind::OpenStr,
                Ok(Raw::Eq) => Kind::Eq,
                Ok(Raw::Comma) => Kind::Comma,
                Ok(Raw::Colon) => Kind::Colon,
                Ok(Raw::LParen) => Kind::LParen,
                Ok(Raw::RParen) => Kind::RParen,
                Ok(Raw::Plus) => Kind::Plus,
                Ok(Raw::Minus) => Kind::Minus,
                Ok(Raw::Star) => Kind::Star,
                Ok(Raw::Slash) => Kind::Slash,
                Ok(Raw::Percent) => Kind::Percent,
                Ok(Raw::Shl) => Kind::Shl,
                Ok(Raw::Shr) => Kind::Shr,
                Ok(Raw::Amp) => Kind::Amp,
                Ok(Raw::Pipe) => Kind::Pipe,
                Ok(Raw::Caret) => Kind::Caret,
                Ok(Raw::Tilde) => Kind::Tilde,
                Ok(Raw::Dollar) => Kind::Dollar,
            };
            if bad.is_some() {
                flush_bad(&mut bad, diags);
            }
            if kind == Kind::OpenStr {
                diags.push(
                    Diagnostic::error(ErrorKind::Syntax, "unterminated string")
                        .primary(span, "expected a closing `\"` on this line"),
                );
            }
            out.push(Tok { kind, span });
        }
        flush_bad(&mut bad, diags);
        !(self.at_end && out.is_empty())
    }
}

impl LineLexer<'_> {
    /// Cuts an item match (`name=value`, spanning `span`) into its three tokens.
    #[inline]
    fn item(
        &self,
        out: &mut Vec<Tok>,
        span: Span,
        value: Kind,
        bad: &mut Option<Span>,
        diags: &mut Diagnostics,
    ) {
        if bad.is_some() {
            flush_bad(bad, diags);
        }
        // The name holds no `=`, so the first one is the item's.
        let eq = span.start
            + first_eq(
                self.lex.source().as_bytes(),
                span.start as usize,
                span.end as usize,
            ) as u32;
        let at = |start: u32, end: u32| Span { start, end, ..span };
        out.extend_from_slice(&[
            Tok {
                kind: Kind::Ident,
                span: at(span.start, eq),
            },
            Tok {
                kind: Kind::Eq,
                span: at(eq, eq + 1),
            },
            Tok {
                kind: value,
                span: at(eq + 1, span.end),
            },
        ]);
    }
}

/// The index, from `start`, of the first `=` in `text[start..end]` (which holds one, after a
/// name without one): for a name of up to 7 bytes, found in the eight bytes at `start` at
/// once, without a branch per byte.
#[inline]
fn first_eq(text: &[u8], start: usize, end: usize) -> usize {
    if let Some(eight) = text.get(start..start + 8) {
        let word = u64::from_le_bytes(eight.try_into().unwrap_or_default());
        // A byte of `x` is zero where `word` holds `=`; the lowest such byte is found exactly
        // (the borrow of the subtraction runs only upward, past it).
        let x = word ^ 0x3d3d_3d3d_3d3d_3d3d;
        let zero = x.wrapping_sub(0x0101_0101_0101_0101) & !x & 0x8080_8080_8080_8080;
        if zero != 0 {
            return zero.trailing_zeros() as usize / 8;
        }
    }
    text[start..end]
        .iter()
        .position(|&b| b == b'=')
        .unwrap_or_default()
}

/// Joins the bad character at `s` to the pending run of bad characters (first reporting the
/// pending run if `s` does not continue it).
#[cold]
fn bad_char(s: Span, bad: &mut Option<Span>, diags: &mut Diagnostics) {
    *bad = Some(match *bad {
        Some(prev) if prev.end == s.start => prev.to(s),
        Some(prev) => {
            let mut one = Some(prev);
            flush_bad(&mut one, diags);
            s
        }
        None => s,
    });
}

#[cold]
fn flush_bad(bad: &mut Option<Span>, diags: &mut Diagnostics) {
    if let Some(s) = bad.take() {
        diags.push(
            Diagnostic::error(ErrorKind::BadCharacter, "unexpected character")
                .primary(s, "no token starts here")
                .note(
                    "a statement holds labels `name:`, `field=VALUE` items, macro uses and \
                     expressions; comments start with `;` or `//`",
                ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn kinds(src: &str) -> Vec<Vec<Kind>> {
        let mut lx = LineLexer::new(src, FileId(0));
        let mut d = Diagnostics::new();
        let mut buf = Vec::new();
        let mut lines = Vec::new();
        while lx.next_line(&mut buf, &mut d) {
            lines.push(buf.iter().map(|t| t.kind).collect());
        }
        lines
    }

    #[test]
    fn lines_comments_and_continuations() {
        use Kind::*;
        assert_eq!(
            kinds("a: alu=ADD ; c\n.x: ba=g.y // c\n imm=(1<<2) \\ ; more\n b=$\n"),
            vec![
                vec![Ident, Colon, Ident, Eq, Ident],
                vec![DotIdent, Colon, Ident, Eq, QualIdent],
                vec![
                    Ident, Eq, LParen, Number, Shl, Number, RParen, Ident, Eq, Dollar
                ],
            ]
        );
        assert_eq!(kinds("nop"), vec![vec![Ident]]);
        assert_eq!(kinds(""), Vec::<Vec<Kind>>::new());
        assert_eq!(kinds("\n\nnop\n"), vec![vec![], vec![], vec![Ident]]);
    }

    #[test]
    fn bad_characters_are_reported_once_per_run_and_skipped() {
        let mut lx = LineLexer::new("alu=ADD @@\u{e9} src=AB\n", FileId(0));
        let mut d = Diagnostics::new();
        let mut buf = Vec::new();
        assert!(lx.next_line(&mut buf, &mut d));
        assert_eq!(buf.len(), 6);
        assert_eq!(d.len(), 1);
        assert_eq!(
            d.iter().next().unwrap().primary_span().unwrap().range(),
            8..12
        );
    }

    /// The tokens (kind, start, end), and the byte ranges reported as bad characters.
    type Lexed = (Vec<(Kind, u32, u32)>, Vec<(usize, usize)>);

    fn spans(src: &str) -> Lexed {
        let mut lx = LineLexer::new(src, FileId(0));
        let mut d = Diagnostics::new();
        let mut buf = Vec::new();
        let mut out = Vec::new();
        while lx.next_line(&mut buf, &mut d) {
            out.extend(buf.iter().map(|t| (t.kind, t.span.start, t.span.end)));
        }
        let bad = d
            .iter()
            .filter(|d| d.kind == ErrorKind::BadCharacter)
            .map(|d| {
                let r = d.primary_span().unwrap().range();
                (r.start, r.end)
            })
            .collect();
        (out, bad)
    }

    #[test]
    fn the_grammar_on_examples() {
        use Kind::*;
        assert_eq!(
            spans("\"a\\\"b\" \"open\n x.y.z 0x1F_ff 1.x"),
            (
                vec![
                    (Str, 0, 6),
                    (OpenStr, 7, 12),
                    (QualIdent, 14, 17),
                    (DotIdent, 17, 19),
                    (Number, 20, 27),
                    (Number, 28, 29),
                    (DotIdent, 29, 31),
                ],
                vec![]
            )
        );
        // A `\` that continues no line is one bad character; what follows it still lexes.
        assert_eq!(
            spans("\\/A"),
            (vec![(Slash, 1, 2), (Ident, 2, 3)], vec![(0, 1)])
        );
        assert_eq!(
            spans("a\\\nb \\ // c\nd \\"),
            (
                vec![(Ident, 0, 1), (Ident, 3, 4), (Ident, 12, 13)],
                vec![(14, 15)]
            )
        );
        assert_eq!(
            spans("a<b >> . .x 1<<2 \"x\\"),
            (
                vec![
                    (Ident, 0, 1),
                    (Ident, 2, 3),
                    (Shr, 4, 6),
                    (DotIdent, 9, 11),
                    (Number, 12, 13),
                    (Shl, 13, 15),
                    (Number, 15, 16),
                    (OpenStr, 17, 19),
                ],
                vec![(1, 2), (7, 8), (19, 20)]
            )
        );
        assert_eq!(kinds("a \\\n\\\nb"), vec![vec![Ident, Ident]]);
    }

    #[test]
    fn the_first_eq_is_found() {
        let text = "a=b ab=c abcdefg=h abcdefgh=i a=b=c abc=1234567 _=x a=";
        let mut start = 0;
        for item in text.split(' ') {
            let end = start + item.len();
            let found = first_eq(text.as_bytes(), start, end);
            assert_eq!(found, item.find('=').unwrap(), "{item}");
            start = end + 1;
        }
    }

    /// Line starts the way the source database finds them.
    fn scanned_line_starts(src: &str) -> Vec<u32> {
        std::iter::once(0)
            .chain(src.match_indices('\n').map(|(i, _)| i as u32 + 1))
            .collect()
    }

    fn lexed_line_starts(src: &str) -> Vec<u32> {
        let mut lx = LineLexer::new(src, FileId(0));
        let mut d = Diagnostics::new();
        let mut buf = Vec::new();
        while lx.next_line(&mut buf, &mut d) {}
        lx.into_line_starts()
    }

    #[test]
    fn line_starts_are_recorded_on_the_way() {
        for src in [
            "",
            "\n",
            "a\nb",
            "a \\ ; c\nb\n\n",
            "\"x\n\"\n; c\n// d\n@\n",
        ] {
            assert_eq!(lexed_line_starts(src), scanned_line_starts(src), "{src:?}");
        }
    }

    #[test]
    fn joined_lines_are_flagged() {
        let mut lx = LineLexer::new("a \\ ; c\nb\nc\n", FileId(0));
        let mut d = Diagnostics::new();
        let mut buf = Vec::new();
        assert!(lx.next_line(&mut buf, &mut d));
        assert!(lx.joined());
        assert_eq!(buf.len(), 2);
        assert!(lx.next_line(&mut buf, &mut d));
        assert!(!lx.joined());
        assert!(!lx.next_line(&mut buf, &mut d));
    }

    /// The grammar without the item tokens: every token matched one by one, as the items cut
    /// apart must give them (punctuation other than `=` and the shifts lumped together).
    #[derive(Logos, Clone, Copy, Debug, PartialEq, Eq)]
    #[logos(skip(r"[ \t\r\f]+|;[^\n]*|//[^\n]*", allow_greedy = true))]
    enum OneByOne {
        #[token("\n")]
        Newline,
        #[regex(r"\\[ \t\r\f]*(;[^\n]*|//[^\n]*)?\n", allow_greedy = true)]
        Join,
        #[regex(".", priority = 0)]
        Bad,
        #[regex("[A-Za-z_][A-Za-z0-9_]*")]
        Ident,
        #[regex(r"\.[A-Za-z_][A-Za-z0-9_]*")]
        DotIdent,
        #[regex(r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*")]
        QualIdent,
        #[regex("[0-9][0-9A-Za-z_]*")]
        Number,
        #[regex(r#""([^"\\\n]|\\[^\n])*""#)]
        #[regex(r#""([^"\\\n]|\\[^\n])*"#)]
        Str,
        #[token("=")]
        Eq,
        #[token("<<")]
        #[token(">>")]
        Shift,
        #[regex(r"[,:()+\-*/%&|^~$]")]
        Punct,
    }

    /// The tokens as (kind, start, end) with the kinds [`OneByOne`] tells apart.
    fn one_by_one(src: &str) -> Vec<(OneByOne, u32, u32)> {
        let mut lex = OneByOne::lexer(src);
        let mut out = Vec::new();
        while let Some(t) = lex.next() {
            let r = lex.span();
            match t {
                Ok(OneByOne::Newline | OneByOne::Join | OneByOne::Bad) | Err(()) => {}
                Ok(k) => out.push((k, r.start as u32, r.end as u32)),
            }
        }
        out
    }

    fn coarse(kind: Kind) -> OneByOne {
        match kind {
            Kind::Ident => OneByOne::Ident,
            Kind::DotIdent => OneByOne::DotIdent,
            Kind::QualIdent => OneByOne::QualIdent,
            Kind::Number => OneByOne::Number,
            Kind::Str | Kind::OpenStr => OneByOne::Str,
            Kind::Eq => OneByOne::Eq,
            Kind::Shl | Kind::Shr => OneByOne::Shift,
            _ => OneByOne::Punct,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        /// Items matched whole and cut apart give the tokens matched one by one.
        #[test]
        fn items_cut_apart_are_the_tokens_one_by_one(src in "([a-zA-Z_0-9.=+<>\"@ \t\n]|\u{e9}|alu=ADD|ba=g\\.l){0,40}") {
            let (toks, _) = spans(&src);
            let cut: Vec<_> = toks.iter().map(|&(k, s, e)| (coarse(k), s, e)).collect();
            prop_assert_eq!(cut, one_by_one(&src));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// On any text: tokens come in order and never overlap; each token's text lexes
        /// alone to that same token; a bad character is reported as a whole character.
        #[test]
        fn tokens_are_ordered_and_relex_to_themselves(src in "([a-zA-Z_0-9.\"\\\\;/=,:()+*%<>&|^~$@#-]|[ \t\r\n]|\u{e9}){0,60}") {
            let (toks, bad) = spans(&src);
            let mut last = 0;
            for &(kind, s, e) in &toks {
                prop_assert!(last <= s && s < e, "{:?}", toks);
                last = e;
                let (alone, alone_bad) = spans(&src[s as usize..e as usize]);
                prop_assert_eq!(alone, vec![(kind, 0, e - s)]);
                prop_assert!(alone_bad.is_empty());
            }
            for (s, e) in bad {
                prop_assert!(src.is_char_boundary(s) && src.is_char_boundary(e));
            }
            prop_assert_eq!(lexed_line_starts(&src), scanned_line_starts(&src));
        }
    }
}
