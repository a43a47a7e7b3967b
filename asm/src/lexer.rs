//! Pass 1, lex: source text to tokens, one logical line at a time.
//!
//! Tokens are 16-byte values (kind, file, byte span); no token owns a string. A logical line
//! ends at a newline; a `\` at the end of a line (before an optional comment) joins the next
//! one. Comments (`;` or `//` to the end of the line) and blanks are skipped. A character that
//! starts no token is reported and skipped, so the line still assembles as far as it can.
//!
//! The lexer is a hand-written byte loop: logos 0.16 took longer to tokenize the benchmark
//! program (100,000 words, 22 MB) than the whole assembly may take. The token grammar is
//! also declared with logos in this module's tests, which check the two against each other on
//! random input.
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

/// Byte classes.
pub(crate) const IDENT_START: u8 = 1;
pub(crate) const IDENT_CONT: u8 = 2;
pub(crate) const BLANK: u8 = 4;

static CLASS: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut c = 0;
    while c < 256 {
        let b = c as u8;
        if b.is_ascii_alphabetic() || b == b'_' {
            t[c] = IDENT_START | IDENT_CONT;
        } else if b.is_ascii_digit() {
            t[c] = IDENT_CONT;
        } else if b == b' ' || b == b'\t' || b == b'\r' || b == 0x0c {
            t[c] = BLANK;
        }
        c += 1;
    }
    t
};

/// The class bits of a byte.
#[inline]
pub(crate) fn class(b: u8) -> u8 {
    CLASS[b as usize]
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

/// Reads a file's tokens line by line.
pub(crate) struct LineLexer<'s> {
    bytes: &'s [u8],
    pos: usize,
    file: FileId,
    at_end: bool,
}

impl<'s> LineLexer<'s> {
    pub(crate) fn new(text: &'s str, file: FileId) -> LineLexer<'s> {
        LineLexer {
            bytes: text.as_bytes(),
            pos: 0,
            file,
            at_end: false,
        }
    }

    /// The byte offset where the next line starts.
    pub(crate) fn position(&self) -> usize {
        self.pos
    }

    /// Continues at byte `pos`, the start of a line (after a line read some other way).
    pub(crate) fn skip_to(&mut self, pos: usize) {
        self.pos = pos;
    }

    /// Replaces `out` with the tokens of the next logical line (without its newline).
    /// Returns `false` when the text is used up and no line is left.
    pub(crate) fn next_line(&mut self, out: &mut Vec<Tok>, diags: &mut Diagnostics) -> bool {
        self.lex(out, diags, false)
    }

    /// Like [`LineLexer::next_line`], but stops before the first `=`: enough for one
    /// expression (which holds no `=`) of an item.
    pub(crate) fn tokens_before_eq(&mut self, out: &mut Vec<Tok>, diags: &mut Diagnostics) {
        self.lex(out, diags, true);
    }

    fn lex(&mut self, out: &mut Vec<Tok>, diags: &mut Diagnostics, stop_at_eq: bool) -> bool {
        out.clear();
        if self.at_end {
            return false;
        }
        let b = self.bytes;
        let n = b.len();
        let mut i = self.pos;
        let mut bad: Option<Span> = None;
        loop {
            while i < n && class(b[i]) & BLANK != 0 {
                i += 1;
            }
            if i >= n {
                self.at_end = true;
                break;
            }
            let start = i;
            let c = b[i];
            i += 1;
            let kind = match c {
                b'\n' => break,
                _ if class(c) & IDENT_START != 0 => {
                    while i < n && class(b[i]) & IDENT_CONT != 0 {
                        i += 1;
                    }
                    if i + 1 < n && b[i] == b'.' && class(b[i + 1]) & IDENT_START != 0 {
                        i += 2;
                        while i < n && class(b[i]) & IDENT_CONT != 0 {
                            i += 1;
                        }
                        Kind::QualIdent
                    } else {
                        Kind::Ident
                    }
                }
                b'0'..=b'9' => {
                    while i < n && class(b[i]) & IDENT_CONT != 0 {
                        i += 1;
                    }
                    Kind::Number
                }
                b'=' if stop_at_eq => break,
                b'=' => Kind::Eq,
                b'.' if i < n && class(b[i]) & IDENT_START != 0 => {
                    while i < n && class(b[i]) & IDENT_CONT != 0 {
                        i += 1;
                    }
                    Kind::DotIdent
                }
                b';' => {
                    i = skip_to_newline(b, i);
                    continue;
                }
                b'/' if i < n && b[i] == b'/' => {
                    i = skip_to_newline(b, i);
                    continue;
                }
                b'\\' => {
                    // A continuation: blanks, an optional comment, then the newline.
                    let mut j = i;
                    while j < n && class(b[j]) & BLANK != 0 {
                        j += 1;
                    }
                    if j < n && (b[j] == b';' || (b[j] == b'/' && j + 1 < n && b[j + 1] == b'/')) {
                        j = skip_to_newline(b, j);
                    }
                    if j < n && b[j] == b'\n' {
                        i = j + 1;
                        continue;
                    }
                    i = start;
                    self.bad_char(&mut i, &mut bad, diags);
                    continue;
                }
                b'"' => {
                    let mut closed = false;
                    while i < n && b[i] != b'\n' {
                        match b[i] {
                            b'"' => {
                                i += 1;
                                closed = true;
                                break;
                            }
                            // A backslash escapes the next character, but not the newline.
                            b'\\' if i + 1 < n && b[i + 1] != b'\n' => i += 2,
                            b'\\' => break,
                            _ => i += 1,
                        }
                    }
                    if closed { Kind::Str } else { Kind::OpenStr }
                }
                b',' => Kind::Comma,
                b':' => Kind::Colon,
                b'(' => Kind::LParen,
                b')' => Kind::RParen,
                b'+' => Kind::Plus,
                b'-' => Kind::Minus,
                b'*' => Kind::Star,
                b'/' => Kind::Slash,
                b'%' => Kind::Percent,
                b'<' if i < n && b[i] == b'<' => {
                    i += 1;
                    Kind::Shl
                }
                b'>' if i < n && b[i] == b'>' => {
                    i += 1;
                    Kind::Shr
                }
                b'&' => Kind::Amp,
                b'|' => Kind::Pipe,
                b'^' => Kind::Caret,
                b'~' => Kind::Tilde,
                b'$' => Kind::Dollar,
                _ => {
                    i = start;
                    self.bad_char(&mut i, &mut bad, diags);
                    continue;
                }
            };
            if bad.is_some() {
                flush_bad(&mut bad, diags);
            }
            let span = Span {
                file: self.file,
                start: start as u32,
                end: i as u32,
            };
            if kind == Kind::OpenStr {
                diags.push(
                    Diagnostic::error(ErrorKind::Syntax, "unterminated string")
                        .primary(span, "expected a closing `\"` on this line"),
                );
            }
            out.push(Tok { kind, span });
        }
        self.pos = i;
        flush_bad(&mut bad, diags);
        !(self.at_end && out.is_empty())
    }

    /// Skips one character that starts no token (all its UTF-8 bytes), joining it to the
    /// pending run of bad characters.
    #[cold]
    fn bad_char(&self, i: &mut usize, bad: &mut Option<Span>, diags: &mut Diagnostics) {
        let b = self.bytes;
        let start = *i;
        *i += 1;
        while *i < b.len() && (b[*i] & 0xC0) == 0x80 {
            *i += 1;
        }
        let s = Span {
            file: self.file,
            start: start as u32,
            end: *i as u32,
        };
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
}

/// The index of the newline at or after `i` (or the end).
#[inline]
pub(crate) fn skip_to_newline(b: &[u8], i: usize) -> usize {
    b[i..]
        .iter()
        .position(|&c| c == b'\n')
        .map_or(b.len(), |p| i + p)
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
    use logos::Logos;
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

    /// The token grammar, declared with logos: the oracle the hand-written lexer is checked
    /// against.
    #[derive(Logos, Clone, Copy, Debug, PartialEq, Eq)]
    #[logos(skip(
        r"[ \t\r\f]+|;[^\n]*|//[^\n]*|\\[ \t\r\f]*(;[^\n]*|//[^\n]*)?\n",
        allow_greedy = true
    ))]
    enum Oracle {
        #[token("\n")]
        Newline,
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

    type Tokens = Vec<(String, usize, usize)>;

    /// The tokens (without newlines), and whether some character started no token.
    fn oracle(src: &str) -> (Tokens, bool) {
        let mut lx = Oracle::lexer(src);
        let mut out = Vec::new();
        let mut bad = false;
        while let Some(t) = lx.next() {
            match t {
                Ok(Oracle::Newline) => {}
                Err(()) => bad = true,
                Ok(k) => out.push((format!("{k:?}"), lx.span().start, lx.span().end)),
            }
        }
        (out, bad)
    }

    fn hand(src: &str) -> (Tokens, bool) {
        let mut lx = LineLexer::new(src, FileId(0));
        let mut d = Diagnostics::new();
        let mut buf = Vec::new();
        let mut out = Vec::new();
        while lx.next_line(&mut buf, &mut d) {
            out.extend(buf.iter().map(|t| {
                (
                    format!("{:?}", t.kind),
                    t.span.start as usize,
                    t.span.end as usize,
                )
            }));
        }
        (out, d.iter().any(|d| d.kind == ErrorKind::BadCharacter))
    }

    /// Both see a bad character, or neither does and the tokens agree. (After a bad character
    /// the two recover differently: logos may swallow more than the one character.)
    fn agree(src: &str) -> Result<(), String> {
        let (h, hbad) = hand(src);
        let (o, obad) = oracle(src);
        if hbad != obad {
            return Err(format!("bad character: hand {hbad}, logos {obad}"));
        }
        if !hbad && h != o {
            return Err(format!("hand {h:?}\nlogos {o:?}"));
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn hand_lexer_matches_the_logos_grammar(src in "([a-zA-Z_0-9.\"\\\\;/=,:()+*%<>&|^~$@#-]|[ \t\r\n]|\u{e9}){0,60}") {
            prop_assert_eq!(agree(&src), Ok(()));
        }
    }

    #[test]
    fn hand_lexer_matches_on_the_examples() {
        for src in [
            "a: alu=ADD ; c\n.x: ba=g.y // c\n",
            "\"a\\\"b\" \"open\n x.y.z 0x1F_ff 1.x",
            "a\\\nb \\ // c\nd \\",
        ] {
            assert_eq!(agree(src), Ok(()), "{src:?}");
        }
    }
}
