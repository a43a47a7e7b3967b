//! Constant expressions: the arena they are stored in, the parser (C precedence) and the
//! checked 64-bit evaluator.
//!
//! Operators, loosest first: `|`, `^`, `&`, `<<` `>>`, `+` `-`, `*` `/` `%`, then unary `-` `~`
//! `+`. Operands: numbers (decimal, `0x`, `0b`, `0o`, `_` separators), names (labels,
//! constants, register aliases), `.local`, `global.local`, `$` (the current word's address),
//! parentheses. Arithmetic is signed 64-bit; overflow, division by zero and shifts outside 0..63
//! are errors.

use crate::diag::{Diagnostic, Diagnostics, ErrorKind};
use crate::lexer::{Kind, Tok};
use crate::names::{Interner, SymId};
use crate::source::{Sources, Span};

/// Deepest expression tree the parser builds (the evaluator recurses on it).
const MAX_DEPTH: u32 = 200;

/// Names a node of the arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ExprId(pub(crate) u32);

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BinOp {
    Or,
    Xor,
    And,
    Shl,
    Shr,
    Add,
    Sub,
    Mul,
    Div,
    Rem,
}

/// Unary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum UnOp {
    Neg,
    Not,
}

/// One node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Node {
    Num(i64),
    Sym(SymId),
    Here,
    Unary(UnOp, ExprId),
    Binary(BinOp, ExprId, ExprId),
}

/// Every expression of a program.
#[derive(Clone, Debug, Default)]
pub(crate) struct ExprArena {
    nodes: Vec<(Node, Span)>,
}

impl ExprArena {
    pub(crate) fn push(&mut self, node: Node, span: Span) -> ExprId {
        self.nodes.push((node, span));
        ExprId(self.nodes.len() as u32 - 1)
    }

    pub(crate) fn node(&self, e: ExprId) -> Node {
        self.nodes[e.0 as usize].0
    }

    pub(crate) fn span(&self, e: ExprId) -> Span {
        self.nodes[e.0 as usize].1
    }

    /// A mark to roll back to (after folding an expression to a number).
    pub(crate) fn mark(&self) -> usize {
        self.nodes.len()
    }

    pub(crate) fn truncate(&mut self, mark: usize) {
        self.nodes.truncate(mark);
    }

    /// Whether an expression uses no symbol and no `$`, so it can be folded now.
    pub(crate) fn is_constant(&self, e: ExprId) -> bool {
        match self.node(e) {
            Node::Num(_) => true,
            Node::Sym(_) | Node::Here => false,
            Node::Unary(_, a) => self.is_constant(a),
            Node::Binary(_, a, b) => self.is_constant(a) && self.is_constant(b),
        }
    }
}

/// Binding power of a binary operator token (C precedence).
fn binding(kind: Kind) -> Option<(u8, BinOp)> {
    Some(match kind {
        Kind::Pipe => (1, BinOp::Or),
        Kind::Caret => (2, BinOp::Xor),
        Kind::Amp => (3, BinOp::And),
        Kind::Shl => (4, BinOp::Shl),
        Kind::Shr => (4, BinOp::Shr),
        Kind::Plus => (5, BinOp::Add),
        Kind::Minus => (5, BinOp::Sub),
        Kind::Star => (6, BinOp::Mul),
        Kind::Slash => (6, BinOp::Div),
        Kind::Percent => (6, BinOp::Rem),
        _ => return None,
    })
}

/// Whether a token continues an expression after an operand.
pub(crate) fn is_binary_operator(kind: Kind) -> bool {
    binding(kind).is_some()
}

/// Parses a number literal: decimal, `0x` hex, `0b` binary, `0o` octal, with `_` separators.
pub(crate) fn parse_number(text: &str) -> Result<i64, String> {
    match parse_plain_number(text.as_bytes()) {
        Some(v) => Ok(v),
        None => parse_any_number(text),
    }
}

/// [`parse_number`] for any text: every radix, `_` separators, the errors.
fn parse_any_number(text: &str) -> Result<i64, String> {
    let bytes = text.as_bytes();
    let (radix, digits, name) = if bytes.len() > 1 && bytes[0] == b'0' {
        match bytes[1] {
            b'x' | b'X' => (16, &text[2..], "hexadecimal"),
            b'b' | b'B' => (2, &text[2..], "binary"),
            b'o' | b'O' => (8, &text[2..], "octal"),
            _ => (10, text, "decimal"),
        }
    } else {
        (10, text, "decimal")
    };
    let mut value: u64 = 0;
    let mut any = false;
    for c in digits.chars() {
        if c == '_' {
            continue;
        }
        let Some(d) = c.to_digit(radix) else {
            return Err(format!("`{c}` is not a {name} digit"));
        };
        any = true;
        value = value
            .checked_mul(u64::from(radix))
            .and_then(|v| v.checked_add(u64::from(d)))
            .ok_or_else(|| "the number does not fit 64-bit signed arithmetic".to_string())?;
    }
    if !any {
        return Err(format!("a {name} number needs at least one digit"));
    }
    i64::try_from(value).map_err(|_| "the number does not fit 64-bit signed arithmetic".into())
}

/// The commonest numbers, decimal or `0x` hex without `_` and too short to overflow, read
/// in one loop; `None` leaves any other text to [`parse_number`]'s general reading.
#[inline]
fn parse_plain_number(b: &[u8]) -> Option<i64> {
    let mut value: i64 = 0;
    match b {
        [b'0', b'x' | b'X', digits @ ..] if !digits.is_empty() && digits.len() <= 15 => {
            for &c in digits {
                let d = match c {
                    b'0'..=b'9' => c - b'0',
                    b'a'..=b'f' => c - b'a' + 10,
                    b'A'..=b'F' => c - b'A' + 10,
                    _ => return None,
                };
                value = value << 4 | i64::from(d);
            }
        }
        _ if !b.is_empty() && b.len() <= 18 => {
            for &c in b {
                if !c.is_ascii_digit() {
                    return None;
                }
                value = value * 10 + i64::from(c - b'0');
            }
        }
        _ => return None,
    }
    Some(value)
}

/// What the parser needs around it.
pub(crate) struct ExprParser<'a> {
    pub(crate) sources: &'a Sources,
    pub(crate) interner: &'a mut Interner,
    pub(crate) arena: &'a mut ExprArena,
    pub(crate) diags: &'a mut Diagnostics,
    /// The global label that scopes `.local` names.
    pub(crate) scope: Option<SymId>,
}

impl ExprParser<'_> {
    /// Parses one expression from `toks[*pos..]`, advancing `pos` past it. On an error (already
    /// reported) returns `None` with `pos` past the malformed part.
    pub(crate) fn parse(&mut self, toks: &[Tok], pos: &mut usize) -> Option<ExprId> {
        self.expr(toks, pos, 0, 0).map(|(e, _)| e)
    }

    fn too_deep(&mut self, span: Span) {
        self.diags.push(
            Diagnostic::error(ErrorKind::Syntax, "expression nested too deeply")
                .primary(span, format!("more than {MAX_DEPTH} levels"))
                .note("split it with `.equ` constants"),
        );
    }

    fn expr(
        &mut self,
        toks: &[Tok],
        pos: &mut usize,
        min_bp: u8,
        nesting: u32,
    ) -> Option<(ExprId, u32)> {
        let (mut lhs, mut depth) = self.operand(toks, pos, nesting)?;
        while let Some(t) = toks.get(*pos) {
            let Some((bp, op)) = binding(t.kind) else {
                break;
            };
            if bp <= min_bp {
                break;
            }
            *pos += 1;
            let (rhs, rd) = self.expr(toks, pos, bp, nesting + 1)?;
            depth = depth.max(rd) + 1;
            let (ls, rs) = (self.arena.span(lhs), self.arena.span(rhs));
            // Operands from different files (a macro argument and the body): the operator's
            // place stands for the whole.
            let span = if ls.file == rs.file {
                ls.to(rs)
            } else {
                t.span
            };
            if depth > MAX_DEPTH {
                self.too_deep(span);
                return None;
            }
            lhs = self.arena.push(Node::Binary(op, lhs, rhs), span);
        }
        Some((lhs, depth))
    }

    fn operand(&mut self, toks: &[Tok], pos: &mut usize, nesting: u32) -> Option<(ExprId, u32)> {
        let Some(&t) = toks.get(*pos) else {
            let at = toks.last().map(|t| Span {
                start: t.span.end,
                ..t.span
            });
            let d = Diagnostic::error(ErrorKind::Syntax, "expected an expression");
            self.diags.push(match at {
                Some(s) => d.primary(s, "the line ends here"),
                None => d,
            });
            return None;
        };
        if nesting > MAX_DEPTH {
            self.too_deep(t.span);
            *pos = toks.len();
            return None;
        }
        *pos += 1;
        let text = self.sources.slice(t.span);
        let node = match t.kind {
            Kind::Number => match parse_number(text) {
                Ok(v) => Node::Num(v),
                Err(why) => {
                    self.diags.push(
                        Diagnostic::error(ErrorKind::BadNumber, format!("bad number `{text}`"))
                            .primary(t.span, why)
                            .note("numbers are decimal, 0x hex, 0b binary or 0o octal"),
                    );
                    return None;
                }
            },
            Kind::Ident => Node::Sym(self.interner.intern(None, text)),
            Kind::QualIdent => {
                let (g, l) = text.split_once('.').unwrap_or((text, ""));
                let g = self.interner.intern(None, g);
                Node::Sym(self.interner.intern(Some(g), l))
            }
            Kind::DotIdent => match self.scope {
                Some(scope) => Node::Sym(self.interner.intern(Some(scope), &text[1..])),
                None => {
                    self.diags.push(
                        Diagnostic::error(
                            ErrorKind::UndefinedSymbol,
                            format!("local label `{text}` used before any global label"),
                        )
                        .primary(t.span, "no global label above scopes this name"),
                    );
                    return None;
                }
            },
            Kind::Dollar => Node::Here,
            Kind::LParen => {
                let (inner, d) = self.expr(toks, pos, 0, nesting + 1)?;
                match toks.get(*pos) {
                    Some(c) if c.kind == Kind::RParen => {
                        *pos += 1;
                        let span = t.span.to(c.span);
                        // Keep the parenthesised span for messages about the whole group.
                        self.arena.nodes[inner.0 as usize].1 = span;
                        return Some((inner, d));
                    }
                    other => {
                        let d = Diagnostic::error(ErrorKind::Syntax, "unclosed parenthesis")
                            .secondary(t.span, "opened here");
                        self.diags.push(match other {
                            Some(o) => d.primary(
                                o.span,
                                format!("expected `)`, found {}", o.kind.describe()),
                            ),
                            None => {
                                let last = toks[toks.len() - 1].span;
                                d.primary(
                                    Span {
                                        start: last.end,
                                        ..last
                                    },
                                    "expected `)` before the end of the line",
                                )
                            }
                        });
                        return None;
                    }
                }
            }
            Kind::Minus | Kind::Tilde | Kind::Plus => {
                let (inner, d) = self.operand(toks, pos, nesting + 1)?;
                let span = t.span.to(self.arena.span(inner));
                return Some(match t.kind {
                    Kind::Plus => (inner, d),
                    Kind::Minus => (self.arena.push(Node::Unary(UnOp::Neg, inner), span), d + 1),
                    _ => (self.arena.push(Node::Unary(UnOp::Not, inner), span), d + 1),
                });
            }
            other => {
                *pos -= 1;
                self.diags.push(
                    Diagnostic::error(ErrorKind::Syntax, "expected an expression")
                        .primary(t.span, format!("found {}", other.describe()))
                        .note("an expression is a number, a name, `$` or `(`...`)` with operators"),
                );
                return None;
            }
        };
        Some((self.arena.push(node, t.span), 1))
    }
}

/// Why an expression has no value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EvalError {
    /// Already reported (a constant that failed on its own).
    Reported,
    /// A symbol no statement defines.
    Undefined(SymId, Span),
    /// A symbol defined further on, where only values known so far are allowed.
    NotYet(SymId, Span),
    /// `$` where there is no current word.
    NoHere(Span),
    /// Division or remainder by zero.
    DivisionByZero(Span),
    /// Overflow or a bad shift.
    Overflow(Span, &'static str),
}

/// Supplies symbol values and `$` to [`eval`].
pub(crate) trait Env {
    /// The value of a symbol.
    fn symbol(&mut self, sym: SymId, span: Span) -> Result<i64, EvalError>;
    /// The address of the current word.
    fn here(&self, span: Span) -> Result<i64, EvalError>;
}

/// Evaluates with checked arithmetic.
pub(crate) fn eval(arena: &ExprArena, e: ExprId, env: &mut dyn Env) -> Result<i64, EvalError> {
    let span = arena.span(e);
    match arena.node(e) {
        Node::Num(v) => Ok(v),
        Node::Sym(s) => env.symbol(s, span),
        Node::Here => env.here(span),
        Node::Unary(op, a) => {
            let a = eval(arena, a, env)?;
            match op {
                UnOp::Neg => a
                    .checked_neg()
                    .ok_or(EvalError::Overflow(span, "negation overflows")),
                UnOp::Not => Ok(!a),
            }
        }
        Node::Binary(op, a, b) => {
            let x = eval(arena, a, env)?;
            let y = eval(arena, b, env)?;
            let over =
                EvalError::Overflow(span, "the result does not fit 64-bit signed arithmetic");
            match op {
                BinOp::Or => Ok(x | y),
                BinOp::Xor => Ok(x ^ y),
                BinOp::And => Ok(x & y),
                BinOp::Add => x.checked_add(y).ok_or(over),
                BinOp::Sub => x.checked_sub(y).ok_or(over),
                BinOp::Mul => x.checked_mul(y).ok_or(over),
                BinOp::Div | BinOp::Rem if y == 0 => Err(EvalError::DivisionByZero(arena.span(b))),
                BinOp::Div => x.checked_div(y).ok_or(over),
                BinOp::Rem => x.checked_rem(y).ok_or(over),
                BinOp::Shl | BinOp::Shr if !(0..64).contains(&y) => Err(EvalError::Overflow(
                    arena.span(b),
                    "a shift count must be from 0 to 63",
                )),
                BinOp::Shl => {
                    let r = x << y;
                    if r >> y == x { Ok(r) } else { Err(over) }
                }
                BinOp::Shr => Ok(x >> y),
            }
        }
    }
}

/// Turns an evaluation error into a diagnostic (or nothing, when already reported).
pub(crate) fn report(err: EvalError, interner: &Interner, what: &str) -> Option<Diagnostic> {
    Some(match err {
        EvalError::Reported => return None,
        EvalError::Undefined(sym, span) => {
            let name = interner.full_name(sym);
            let kind = if interner.scope(sym).is_some() {
                "local label"
            } else {
                "symbol"
            };
            Diagnostic::error(
                ErrorKind::UndefinedSymbol,
                format!("undefined {kind} `{name}`"),
            )
            .primary(span, "not defined anywhere")
        }
        EvalError::NotYet(sym, span) => Diagnostic::error(
            ErrorKind::NotKnownYet,
            format!("`{}` is not known at this point", interner.full_name(sym)),
        )
        .primary(span, "defined further on")
        .note(format!("{what} needs a value from the lines above it")),
        EvalError::NoHere(span) => {
            Diagnostic::error(ErrorKind::Syntax, format!("`$` has no value in {what}"))
                .primary(span, "`$` is the address of the current microword")
        }
        EvalError::DivisionByZero(span) => {
            Diagnostic::error(ErrorKind::DivisionByZero, "division by zero")
                .primary(span, "this is 0")
        }
        EvalError::Overflow(span, why) => {
            Diagnostic::error(ErrorKind::Overflow, "arithmetic overflow").primary(span, why)
        }
    })
}

/// An environment without symbols, for folding symbol-free expressions.
pub(crate) struct NoSymbols;

impl Env for NoSymbols {
    fn symbol(&mut self, _: SymId, _: Span) -> Result<i64, EvalError> {
        Err(EvalError::Reported)
    }

    fn here(&self, span: Span) -> Result<i64, EvalError> {
        Err(EvalError::NoHere(span))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lexer::LineLexer;
    use std::path::Path;

    fn value(src: &str) -> Result<i64, String> {
        let mut sources = Sources::new();
        let id = sources.add(Path::new("e"), src.to_string());
        let mut d = Diagnostics::new();
        let mut toks = Vec::new();
        let mut lx = LineLexer::new(sources.text(id), id);
        lx.next_line(&mut toks, &mut d);
        let mut interner = Interner::new();
        let mut arena = ExprArena::default();
        let mut pos = 0;
        let e = ExprParser {
            sources: &sources,
            interner: &mut interner,
            arena: &mut arena,
            diags: &mut d,
            scope: None,
        }
        .parse(&toks, &mut pos);
        if pos != toks.len() {
            return Err("trailing".into());
        }
        match e {
            Some(e) => eval(&arena, e, &mut NoSymbols).map_err(|e| format!("{e:?}")),
            None => Err(d
                .iter()
                .next()
                .map(|d| d.message.clone())
                .unwrap_or_default()),
        }
    }

    #[test]
    fn c_precedence_and_radixes() {
        assert_eq!(value("1 + 2 * 3"), Ok(7));
        assert_eq!(value("(1 + 2) * 3"), Ok(9));
        assert_eq!(value("1 << 4 | 1"), Ok(17));
        assert_eq!(value("6 & 3 ^ 1"), Ok(3));
        assert_eq!(value("0x1_0 + 0b11 + 0o17 + 1_000"), Ok(16 + 3 + 15 + 1000));
        assert_eq!(value("-7 / 2"), Ok(-3));
        assert_eq!(value("-7 % 2"), Ok(-1));
        assert_eq!(value("~0"), Ok(-1));
        assert_eq!(value("- -3"), Ok(3));
        assert_eq!(value("10 - 4 - 3"), Ok(3));
        assert_eq!(value("1 << 2 + 1"), Ok(8));
        assert_eq!(value("-8 >> 1"), Ok(-4));
    }

    #[test]
    fn errors_are_values_not_panics() {
        assert!(value("1 / 0").unwrap_err().contains("DivisionByZero"));
        assert!(value("5 % (2 - 2)").unwrap_err().contains("DivisionByZero"));
        assert!(
            value("0x7fff_ffff_ffff_ffff + 1")
                .unwrap_err()
                .contains("Overflow")
        );
        assert!(value("1 << 64").unwrap_err().contains("Overflow"));
        assert!(value("3 << 62").unwrap_err().contains("Overflow"));
        assert!(
            value("-(-0x7fff_ffff_ffff_ffff - 1)")
                .unwrap_err()
                .contains("Overflow")
        );
        assert!(value("0x1_0000_0000_0000_0000").is_err());
        assert!(value("0b102").is_err());
        assert!(value("0x").is_err());
        assert!(value("(1 + 2").is_err());
        assert!(value(&"(".repeat(500)).is_err());
        assert!(value("1+".repeat(300).trim_end_matches('+')).is_err());
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_number("010"), Ok(10));
        assert_eq!(parse_number("0XfF"), Ok(255));
        assert!(parse_number("12a").is_err());
        assert_eq!(
            parse_number("999999999999999999"),
            Ok(999_999_999_999_999_999)
        );
        assert_eq!(parse_number("0xFFFFFFFFFFFFFFF"), Ok(0xFFF_FFFF_FFFF_FFFF));
    }

    proptest::proptest! {
        /// The quick reading of plain numbers agrees with the general one wherever it answers.
        #[test]
        fn plain_numbers_read_as_any_numbers(text in "(0[xXbBoO])?[0-9a-fA-FxX_]{0,20}") {
            if let Some(v) = parse_plain_number(text.as_bytes()) {
                proptest::prop_assert_eq!(parse_any_number(&text), Ok(v));
            }
        }
    }
}
