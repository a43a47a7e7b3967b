//! Passes 2 and 3, parse and expand (module `fast` holds the fast path for plain lines): statements from each line's tokens, `.include` files read
//! in place, macros substituted, and every microinstruction's items turned into a word.
//!
//! Lexing, parsing and expansion run line by line so that no token list of the whole program
//! is ever held: the output is the compact [`Program`]. Macros must be defined before their
//! first use (a use before the definition is reported with a note saying where it is).
//!
//! A statement is: labels (`name:`, `.name:`, `global.name:`), then either a directive or
//! items. An item is `field=VALUE`, `nop`, or a macro use `name arg, arg`. A macro used alone
//! on a statement expands to its body's lines (any number of words, labels, directives); a
//! macro used together with other items must expand to one line of items, which are merged
//! into the statement's word. Each field may be given once per word.

use crate::Options;
use crate::diag::{Diagnostic, Diagnostics, ErrorKind, did_you_mean};
use crate::expr::{self, ExprId, ExprParser, NoSymbols, is_binary_operator, parse_number};
use crate::lexer::{Kind, LineLexer, Tok};
use crate::names::{FieldNames, SymId};
use crate::program::{ConstKind, Ctx, Elem, Expansion, Fixup, Program, WordRec};
use crate::source::{FileId, SourceProvider, Sources, Span, normalize};
use isa::microword::{FIELDS, Field, Microword, Values};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

mod fast;

/// The directives, for "did you mean".
pub(crate) const DIRECTIVES: &[&str] = &[
    ".equ", ".const", ".reg", ".org", ".include", ".macro", ".endm", ".table", ".data",
];

/// Deepest `.include` nesting (cycles are caught before this).
const MAX_INCLUDE_DEPTH: usize = 64;

#[derive(Clone, Copy, Debug)]
enum BodyTok {
    Tok(Tok),
    Param(u16),
}

#[derive(Debug)]
struct Macro {
    name: String,
    params: Vec<String>,
    lines: Vec<Vec<BodyTok>>,
    /// The name in the `.macro` line.
    span: Span,
    /// The header had errors: record the body, define nothing.
    broken: bool,
}

/// The word of the statement being read.
#[derive(Debug, Default)]
struct WordBuilder {
    word: Microword,
    /// Per table row: where the field was set.
    set: Vec<Option<(Span, Ctx)>>,
    touched: Vec<u16>,
    fixups: Vec<(u16, ExprId, Ctx)>,
}

impl WordBuilder {
    fn reset(&mut self, default: Microword) {
        self.word = default;
        if self.set.len() != FIELDS.len() {
            self.set = vec![None; FIELDS.len()];
        }
        for &r in &self.touched {
            self.set[r as usize] = None;
        }
        self.touched.clear();
        self.fixups.clear();
    }
}

/// The state of the expand pass.
struct Expander<'a> {
    provider: &'a dyn SourceProvider,
    sources: &'a mut Sources,
    diags: &'a mut Diagnostics,
    options: &'a Options,
    fields: FieldNames,
    default_word: Microword,
    program: Program,
    macros: Vec<Macro>,
    macro_index: HashMap<String, usize>,
    /// Macros being expanded, outermost first.
    macro_stack: Vec<usize>,
    /// Files being read, outermost first, with the `.include` that opened each.
    include_stack: Vec<(FileId, Option<Span>)>,
    /// The last global label: the scope of `.local` names.
    scope: Option<SymId>,
    builder: WordBuilder,
    /// Unknown statement words, reported at the end (to say when a macro is defined later).
    unknown: Vec<(String, Span, Ctx)>,
    /// Whether plain lines take the fast path (off only in tests that compare the paths).
    fast_path: bool,
    fast: fast::Scratch,
}

/// Runs lex, parse and expand over the main file and everything it includes.
pub(crate) fn expand(
    provider: &dyn SourceProvider,
    sources: &mut Sources,
    main: &Path,
    options: &Options,
    diags: &mut Diagnostics,
    fast_path: bool,
) -> Program {
    let mut x = Expander {
        provider,
        sources,
        diags,
        options,
        fields: FieldNames::new(),
        default_word: Microword::default_word(),
        program: Program::new(),
        macros: Vec::new(),
        macro_index: HashMap::new(),
        macro_stack: Vec::new(),
        include_stack: Vec::new(),
        scope: None,
        builder: WordBuilder::default(),
        unknown: Vec::new(),
        fast_path,
        fast: fast::Scratch::default(),
    };
    let path = normalize(main);
    match x.load(&path) {
        Ok(id) => {
            x.include_stack.push((id, None));
            x.run_file(id);
            x.include_stack.pop();
        }
        Err(why) => x.diags.push(Diagnostic::error(
            ErrorKind::FileNotFound,
            format!("cannot read `{}`: {why}", path.display()),
        )),
    }
    x.report_unknown();
    x.program
}

impl Expander<'_> {
    fn text(&self, t: Tok) -> &str {
        self.sources.slice(t.span)
    }

    fn error(&mut self, d: Diagnostic, ctx: Ctx) {
        let d = self.program.with_expansions(d, ctx);
        self.diags.push(d);
    }

    /// Reads a file (once per run) into the source database.
    fn load(&mut self, path: &Path) -> Result<FileId, String> {
        if let Some(id) = self.sources.find(path) {
            return Ok(id);
        }
        let bytes = self.provider.read(path).map_err(|e| io_reason(&e))?;
        if bytes.len() >= u32::MAX as usize {
            return Err("the file is larger than 4 GiB".into());
        }
        match String::from_utf8(bytes) {
            Ok(text) => Ok(self.sources.add(path, text)),
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                let id = self.sources.add(path, text);
                let start = self.sources.text(id)[..]
                    .char_indices()
                    .map(|(i, _)| i)
                    .find(|&i| i >= at)
                    .unwrap_or(at) as u32;
                let end = self.sources.text(id)[start as usize..]
                    .chars()
                    .next()
                    .map_or(start, |c| start + c.len_utf8() as u32);
                self.diags.push(
                    Diagnostic::error(ErrorKind::BadCharacter, "the file is not valid UTF-8")
                        .primary(
                            Span {
                                file: id,
                                start,
                                end,
                            },
                            "the first bad byte is here",
                        ),
                );
                Ok(id)
            }
        }
    }

    fn run_file(&mut self, file: FileId) {
        let text = self.sources.shared_text(file);
        let mut lexer = LineLexer::new(&text, file);
        let mut line: Vec<Tok> = Vec::with_capacity(64);
        let mut recording: Option<Macro> = None;
        loop {
            let diags_before = self.diags.len();
            if !lexer.next_line(&mut line, self.diags) {
                break;
            }
            // A plain line, joined from none and lexed without a problem, may take the fast
            // path.
            if self.fast_path
                && recording.is_none()
                && !lexer.joined()
                && self.diags.len() == diags_before
                && self.fast_line(file, &text, &line)
            {
                continue;
            }
            let Some(&first) = line.first() else { continue };
            if let Some(m) = recording.as_mut() {
                if first.kind == Kind::DotIdent {
                    let name = self.sources.slice(first.span);
                    if name.eq_ignore_ascii_case(".endm") {
                        if let Some(extra) = line.get(1) {
                            self.diags.push(
                                Diagnostic::error(
                                    ErrorKind::Syntax,
                                    "unexpected text after `.endm`",
                                )
                                .primary(extra.span.to(line[line.len() - 1].span), ""),
                            );
                        }
                        let m = recording.take().expect("recording");
                        self.define_macro(m);
                        continue;
                    }
                    if name.eq_ignore_ascii_case(".macro") {
                        let d = Diagnostic::error(
                            ErrorKind::MacroDefinition,
                            "a macro definition cannot contain another",
                        )
                        .primary(first.span, "`.macro` inside a macro body")
                        .secondary(m.span, "this definition has no `.endm` yet");
                        self.diags.push(d);
                        continue;
                    }
                }
                let body = line
                    .iter()
                    .map(|&t| {
                        if t.kind == Kind::Ident {
                            let s = self.sources.slice(t.span);
                            if let Some(k) = m.params.iter().position(|p| p == s) {
                                return BodyTok::Param(k as u16);
                            }
                        }
                        BodyTok::Tok(t)
                    })
                    .collect();
                m.lines.push(body);
                continue;
            }
            if first.kind == Kind::DotIdent
                && self
                    .sources
                    .slice(first.span)
                    .eq_ignore_ascii_case(".macro")
            {
                recording = Some(self.macro_header(&line));
                continue;
            }
            self.line(&line, Ctx::TOP);
        }
        self.sources.set_line_starts(file, lexer.into_line_starts());
        if let Some(m) = recording {
            let end = text.len() as u32;
            self.diags.push(
                Diagnostic::error(
                    ErrorKind::MacroDefinition,
                    format!("macro `{}` has no `.endm`", m.name),
                )
                .primary(m.span, "this definition is not closed")
                .secondary(
                    Span {
                        file,
                        start: end,
                        end,
                    },
                    "the file ends here",
                )
                .note("end the body with a line `.endm`"),
            );
        }
    }

    /// `.macro name p1, p2`: the definition to record the body into.
    fn macro_header(&mut self, line: &[Tok]) -> Macro {
        let mut m = Macro {
            name: String::new(),
            params: Vec::new(),
            lines: Vec::new(),
            span: line[0].span,
            broken: false,
        };
        let Some(&name) = line.get(1).filter(|t| t.kind == Kind::Ident) else {
            let d = Diagnostic::error(
                ErrorKind::MacroDefinition,
                "expected a macro name after `.macro`",
            )
            .primary(
                line.get(1).map_or(line[0].span, |t| t.span),
                "expected a name",
            )
            .note("write `.macro name param, param` ... `.endm`");
            self.diags.push(d);
            m.broken = true;
            return m;
        };
        m.name = self.text(name).to_string();
        m.span = name.span;
        if FIELDS.iter().any(|f| f.name.eq_ignore_ascii_case(&m.name))
            || m.name.eq_ignore_ascii_case("nop")
        {
            self.diags.push(
                Diagnostic::error(
                    ErrorKind::MacroDefinition,
                    format!("a macro cannot be named `{}`", m.name),
                )
                .primary(name.span, "this is a field of the microword or `nop`"),
            );
            m.broken = true;
        }
        let mut pos = 2;
        while pos < line.len() {
            if !m.params.is_empty() || pos > 2 {
                if line[pos].kind != Kind::Comma {
                    self.diags.push(
                        Diagnostic::error(
                            ErrorKind::MacroDefinition,
                            "expected `,` between parameters",
                        )
                        .primary(
                            line[pos].span,
                            format!("found {}", line[pos].kind.describe()),
                        ),
                    );
                    m.broken = true;
                    break;
                }
                pos += 1;
            }
            let Some(&p) = line.get(pos).filter(|t| t.kind == Kind::Ident) else {
                self.diags.push(
                    Diagnostic::error(ErrorKind::MacroDefinition, "expected a parameter name")
                        .primary(
                            line.get(pos).map_or(line[pos - 1].span, |t| t.span),
                            "expected a name",
                        ),
                );
                m.broken = true;
                break;
            };
            let pname = self.text(p).to_string();
            if m.params.contains(&pname) {
                self.diags.push(
                    Diagnostic::error(
                        ErrorKind::MacroDefinition,
                        format!("parameter `{pname}` appears twice"),
                    )
                    .primary(p.span, ""),
                );
                m.broken = true;
            } else if FIELDS.iter().any(|f| f.name.eq_ignore_ascii_case(&pname)) {
                self.diags.push(
                    Diagnostic::error(
                        ErrorKind::MacroDefinition,
                        format!("parameter `{pname}` has the name of a field"),
                    )
                    .primary(p.span, "it would replace the field's name in the body")
                    .note(
                        "parameters replace every matching name in the body; choose another name",
                    ),
                );
                m.broken = true;
            }
            m.params.push(pname);
            pos += 1;
        }
        m
    }

    fn define_macro(&mut self, m: Macro) {
        if m.broken {
            return;
        }
        if let Some(&first) = self.macro_index.get(&m.name) {
            let d = Diagnostic::error(
                ErrorKind::MacroDefinition,
                format!("macro `{}` is defined twice", m.name),
            )
            .primary(m.span, "defined again here")
            .secondary(self.macros[first].span, "first defined here");
            self.diags.push(d);
            return;
        }
        self.macro_index.insert(m.name.clone(), self.macros.len());
        self.macros.push(m);
    }

    /// One logical line: labels, then a directive or a microinstruction.
    fn line(&mut self, toks: &[Tok], ctx: Ctx) {
        let mut i = 0;
        while i + 1 < toks.len()
            && toks[i + 1].kind == Kind::Colon
            && matches!(toks[i].kind, Kind::Ident | Kind::DotIdent | Kind::QualIdent)
        {
            self.label(toks[i], ctx);
            i += 2;
        }
        let rest = &toks[i..];
        let Some(first) = rest.first() else { return };
        match first.kind {
            Kind::DotIdent => self.directive(rest, ctx),
            Kind::Ident => self.instruction(rest, ctx),
            other => {
                let d = Diagnostic::error(
                    ErrorKind::Syntax,
                    "expected a label, a directive or a microinstruction",
                )
                .primary(first.span, format!("found {}", other.describe()))
                .note("a statement is `label:`, `.directive ...`, or `field=VALUE` items");
                self.error(d, ctx);
            }
        }
    }

    fn label(&mut self, t: Tok, ctx: Ctx) {
        let text = self.sources.slice(t.span);
        let sym = match t.kind {
            Kind::DotIdent => {
                match self.scope {
                    Some(s) => self.program.interner.intern(Some(s), &text[1..]),
                    None => {
                        let d = Diagnostic::error(
                        ErrorKind::UndefinedSymbol,
                        format!("local label `{text}` before any global label"),
                    )
                    .primary(t.span, "no global label above scopes this name")
                    .note("define a global label `name:` first; `.name` is then `name.name` outside");
                        self.error(d, ctx);
                        return;
                    }
                }
            }
            Kind::QualIdent => {
                let (g, l) = text.split_once('.').unwrap_or((text, ""));
                let g = self.program.interner.intern(None, g);
                self.program.interner.intern(Some(g), l)
            }
            _ => {
                let s = self.program.interner.intern(None, text);
                self.scope = Some(s);
                s
            }
        };
        self.program.elems.push(Elem::Label {
            sym,
            span: t.span,
            ctx,
        });
    }

    fn expr_parser(&mut self) -> ExprParser<'_> {
        ExprParser {
            sources: self.sources,
            interner: &mut self.program.interner,
            arena: &mut self.program.exprs,
            diags: self.diags,
            scope: self.scope,
        }
    }

    /// Reports tokens left over after a complete statement.
    fn expect_end(&mut self, toks: &[Tok], pos: usize, what: &str, ctx: Ctx) {
        if let Some(t) = toks.get(pos) {
            let d = Diagnostic::error(
                ErrorKind::Syntax,
                format!("unexpected {} after {what}", t.kind.describe()),
            )
            .primary(
                t.span.to(toks[toks.len() - 1].span),
                "expected the end of the line",
            );
            self.error(d, ctx);
        }
    }

    fn directive(&mut self, toks: &[Tok], ctx: Ctx) {
        let name = self.text(toks[0]).to_ascii_lowercase();
        match name.as_str() {
            ".equ" | ".const" => self.constant(toks, ctx, ConstKind::Constant, &name),
            ".reg" => self.constant(toks, ctx, ConstKind::Register, &name),
            ".org" => {
                let mut pos = 1;
                if let Some(expr) =
                    self.operand_expr(toks, &mut pos, "`.org` needs an address", ctx)
                {
                    self.expect_end(toks, pos, "the address", ctx);
                    self.program.elems.push(Elem::Org {
                        expr,
                        span: toks[0].span.to(toks[pos - 1].span),
                    });
                }
            }
            ".table" => {
                let mut pos = 1;
                if let Some(expr) =
                    self.operand_expr(toks, &mut pos, "`.table` needs a table number", ctx)
                {
                    self.expect_end(toks, pos, "the table number", ctx);
                    self.program.elems.push(Elem::Table {
                        expr,
                        span: toks[0].span.to(toks[pos - 1].span),
                    });
                }
            }
            ".data" => {
                let mut pos = 1;
                while let Some(expr) =
                    self.operand_expr(toks, &mut pos, "`.data` needs values", ctx)
                {
                    let span = self.program.exprs.span(expr);
                    self.program.elems.push(Elem::Data { expr, span });
                    match toks.get(pos) {
                        Some(t) if t.kind == Kind::Comma => pos += 1,
                        _ => {
                            self.expect_end(
                                toks,
                                pos,
                                "a `.data` value (separate values with `,`)",
                                ctx,
                            );
                            break;
                        }
                    }
                }
            }
            ".include" => self.include(toks, ctx),
            ".macro" => {
                let d = Diagnostic::error(
                    ErrorKind::MacroDefinition,
                    "`.macro` must start a line of a source file",
                )
                .primary(
                    toks[0].span,
                    "not after a label, and not inside a macro body",
                );
                self.error(d, ctx);
            }
            ".endm" => {
                let d = Diagnostic::error(ErrorKind::MacroDefinition, "`.endm` without `.macro`")
                    .primary(toks[0].span, "no macro definition is open");
                self.error(d, ctx);
            }
            _ => {
                let d = Diagnostic::error(
                    ErrorKind::UnknownDirective,
                    format!("unknown directive `{}`", self.text(toks[0])),
                )
                .primary(toks[0].span, "not a directive")
                .maybe_note(did_you_mean(
                    &name,
                    DIRECTIVES.iter().copied(),
                    true,
                    str::to_string,
                ))
                .note(format!("the directives are {}", DIRECTIVES.join(" ")));
                self.error(d, ctx);
            }
        }
    }

    /// An expression argument at `toks[*pos]`, with a message when it is missing.
    fn operand_expr(
        &mut self,
        toks: &[Tok],
        pos: &mut usize,
        missing: &str,
        ctx: Ctx,
    ) -> Option<ExprId> {
        if *pos >= toks.len() {
            let at = toks[toks.len() - 1].span;
            let d = Diagnostic::error(ErrorKind::Syntax, missing.to_string()).primary(
                Span {
                    start: at.end,
                    ..at
                },
                "expected an expression",
            );
            self.error(d, ctx);
            return None;
        }
        let e = self.expr_parser().parse(toks, pos);
        if e.is_none() {
            *pos = toks.len();
        }
        e
    }

    /// `.equ NAME, expr`, `.const NAME, expr`, `.reg NAME, expr`.
    fn constant(&mut self, toks: &[Tok], ctx: Ctx, kind: ConstKind, directive: &str) {
        let Some(&name) = toks.get(1).filter(|t| t.kind == Kind::Ident) else {
            let d = Diagnostic::error(
                ErrorKind::Syntax,
                format!("expected a name after `{directive}`"),
            )
            .primary(
                toks.get(1).map_or(toks[0].span, |t| t.span),
                "expected a name",
            )
            .note(format!("write `{directive} NAME, expression`"));
            self.error(d, ctx);
            return;
        };
        if !toks.get(2).is_some_and(|t| t.kind == Kind::Comma) {
            let at = toks.get(2).map_or(
                Span {
                    start: name.span.end,
                    ..name.span
                },
                |t| t.span,
            );
            let d = Diagnostic::error(ErrorKind::Syntax, "expected `,` after the name")
                .primary(at, "expected `,`")
                .note(format!("write `{directive} NAME, expression`"));
            self.error(d, ctx);
            return;
        }
        let mut pos = 3;
        let Some(expr) = self.operand_expr(toks, &mut pos, "expected a value after `,`", ctx)
        else {
            return;
        };
        self.expect_end(toks, pos, "the value", ctx);
        let sym = self
            .program
            .interner
            .intern(None, self.sources.slice(name.span));
        self.program.elems.push(Elem::Const {
            sym,
            expr,
            span: name.span,
            kind,
            ctx,
        });
    }

    /// `.include "file"`: the file is read here, relative to the including file's directory.
    fn include(&mut self, toks: &[Tok], ctx: Ctx) {
        let Some(&s) = toks
            .get(1)
            .filter(|t| matches!(t.kind, Kind::Str | Kind::OpenStr))
        else {
            let d = Diagnostic::error(
                ErrorKind::Syntax,
                "expected a file name in quotes after `.include`",
            )
            .primary(
                toks.get(1).map_or(toks[0].span, |t| t.span),
                "expected `\"file.uasm\"`",
            );
            self.error(d, ctx);
            return;
        };
        self.expect_end(toks, 2, "the file name", ctx);
        if s.kind == Kind::OpenStr {
            return;
        }
        let name = unquote(self.text(s));
        let base = self
            .sources
            .path(s.span.file)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let target: PathBuf = normalize(&base.join(&name));
        if let Some(at) = self
            .include_stack
            .iter()
            .position(|&(f, _)| self.sources.path(f) == target)
        {
            let chain: Vec<String> = self.include_stack[at..]
                .iter()
                .map(|&(f, _)| self.sources.name(f).to_string())
                .chain(std::iter::once(target.to_string_lossy().replace('\\', "/")))
                .collect();
            let mut d = Diagnostic::error(ErrorKind::IncludeCycle, "include cycle")
                .primary(s.span, "this includes a file that is already being read")
                .note(format!("the chain is {}", chain.join(" -> ")));
            for &(_, opened) in self.include_stack[at + 1..].iter().rev() {
                if let Some(o) = opened {
                    d = d.secondary(o, "included here");
                }
            }
            self.error(d, ctx);
            return;
        }
        if self.include_stack.len() >= MAX_INCLUDE_DEPTH {
            let d = Diagnostic::error(ErrorKind::IncludeCycle, "includes nested too deeply")
                .primary(s.span, format!("more than {MAX_INCLUDE_DEPTH} files deep"));
            self.error(d, ctx);
            return;
        }
        match self.load(&target) {
            Ok(id) => {
                self.include_stack.push((id, Some(s.span)));
                self.run_file(id);
                self.include_stack.pop();
            }
            Err(why) => {
                let d = Diagnostic::error(
                    ErrorKind::FileNotFound,
                    format!("cannot read include file `{name}`: {why}"),
                )
                .primary(s.span, "included here")
                .note(format!(
                    "include paths are relative to the including file's directory: looked for `{}`",
                    target.to_string_lossy().replace('\\', "/")
                ));
                self.error(d, ctx);
            }
        }
    }

    fn macro_named(&self, name: &str) -> Option<usize> {
        if self.macros.is_empty() {
            return None;
        }
        self.macro_index.get(name).copied()
    }

    /// A microinstruction statement.
    fn instruction(&mut self, toks: &[Tok], ctx: Ctx) {
        if toks.get(1).is_none_or(|t| t.kind != Kind::Eq) {
            if let Some(m) = self.macro_named(self.text(toks[0])) {
                let Some((args, end)) = self.macro_args(m, toks, 0, ctx) else {
                    return;
                };
                if end == toks.len() {
                    self.expand_lines(m, &args, toks, ctx);
                    return;
                }
            }
        }
        let mut b = std::mem::take(&mut self.builder);
        b.reset(self.default_word);
        self.items(toks, ctx, &mut b);
        let span = toks[0].span.to(toks[toks.len() - 1].span);
        let w = self.program.words.len() as u32;
        self.program.words.push(WordRec {
            word: b.word,
            span,
            ctx,
            address: WordRec::UNPLACED,
        });
        for &(field, expr, fctx) in &b.fixups {
            self.program.fixups.push(Fixup {
                word: w,
                field,
                expr,
                ctx: fctx,
            });
        }
        self.program.elems.push(Elem::Word(w));
        self.builder = b;
    }

    /// The arguments of a macro use at `toks[at]`: token ranges, and where the use ends.
    fn macro_args(
        &mut self,
        m: usize,
        toks: &[Tok],
        at: usize,
        ctx: Ctx,
    ) -> Option<(Vec<(usize, usize)>, usize)> {
        let n = self.macros[m].params.len();
        let mut args = Vec::with_capacity(n);
        let mut pos = at + 1;
        for k in 0..n {
            if k > 0 {
                if toks.get(pos).is_none_or(|t| t.kind != Kind::Comma) {
                    self.macro_arity_error(m, toks, at, pos, k, ctx);
                    return None;
                }
                pos += 1;
            }
            let start = pos;
            if toks.get(pos).is_some_and(|t| t.kind == Kind::Ident)
                && toks.get(pos + 1).is_some_and(|t| t.kind == Kind::Eq)
            {
                self.macro_arity_error(m, toks, at, pos, k, ctx);
                return None;
            }
            if !skip_expr(toks, &mut pos) {
                self.macro_arity_error(m, toks, at, pos, k, ctx);
                return None;
            }
            args.push((start, pos));
        }
        if n > 0 && toks.get(pos).is_some_and(|t| t.kind == Kind::Comma) {
            let mac = &self.macros[m];
            let d = Diagnostic::error(
                ErrorKind::MacroUse,
                format!("macro `{}` takes {} argument{}", mac.name, n, plural(n)),
            )
            .primary(toks[pos].span, "an argument too many starts here")
            .secondary(mac.span, "defined here");
            self.error(d, ctx);
            return None;
        }
        Some((args, pos))
    }

    fn macro_arity_error(
        &mut self,
        m: usize,
        toks: &[Tok],
        at: usize,
        pos: usize,
        given: usize,
        ctx: Ctx,
    ) {
        let mac = &self.macros[m];
        let n = mac.params.len();
        let span = toks.get(pos).map_or(
            Span {
                start: toks[toks.len() - 1].span.end,
                ..toks[at].span
            },
            |t| t.span,
        );
        let d = Diagnostic::error(
            ErrorKind::MacroUse,
            format!(
                "macro `{}` takes {n} argument{}, found {given}",
                mac.name,
                plural(n)
            ),
        )
        .primary(
            span,
            format!(
                "expected argument {} (`{}`)",
                given + 1,
                mac.params[given.min(n - 1)]
            ),
        )
        .secondary(mac.span, "defined here")
        .note(format!(
            "write `{} {}`; `field=VALUE` items may follow the arguments",
            mac.name,
            mac.params.join(", ")
        ));
        self.error(d, ctx);
    }

    /// Whether expanding macro `m` here would recurse or nest too deep (reported).
    fn expansion_blocked(&mut self, m: usize, call: Span, ctx: Ctx) -> bool {
        if let Some(at) = self.macro_stack.iter().position(|&x| x == m) {
            let chain: Vec<&str> = self.macro_stack[at..]
                .iter()
                .map(|&x| self.macros[x].name.as_str())
                .chain(std::iter::once(self.macros[m].name.as_str()))
                .collect();
            let d = Diagnostic::error(
                ErrorKind::MacroRecursion,
                format!("macro `{}` expands itself", self.macros[m].name),
            )
            .primary(call, "this use is inside its own expansion")
            .note(format!("the chain is {}", chain.join(" -> ")))
            .note("a macro expansion cannot stop, so it cannot use itself");
            self.error(d, ctx);
            return true;
        }
        if self.macro_stack.len() >= self.options.max_macro_depth {
            let d = Diagnostic::error(
                ErrorKind::MacroRecursion,
                "macro expansions nested too deeply",
            )
            .primary(
                call,
                format!("more than {} macros deep", self.options.max_macro_depth),
            );
            self.error(d, ctx);
            return true;
        }
        false
    }

    fn substitute(&self, m: usize, args: &[(usize, usize)], toks: &[Tok]) -> Vec<Vec<Tok>> {
        self.macros[m]
            .lines
            .iter()
            .map(|line| {
                let mut out = Vec::with_capacity(line.len());
                for bt in line {
                    match *bt {
                        BodyTok::Tok(t) => out.push(t),
                        BodyTok::Param(k) => {
                            let (s, e) = args[k as usize];
                            out.extend_from_slice(&toks[s..e]);
                        }
                    }
                }
                out
            })
            .collect()
    }

    fn push_expansion(&mut self, m: usize, call: Span, ctx: Ctx) -> Ctx {
        self.program.expansions.push(Expansion {
            name: self.macros[m].name.clone(),
            call,
            parent: ctx,
        });
        Ctx(self.program.expansions.len() as u32)
    }

    /// A macro alone on a statement: its lines, in place.
    fn expand_lines(&mut self, m: usize, args: &[(usize, usize)], toks: &[Tok], ctx: Ctx) {
        let call = toks[0].span.to(toks[toks.len() - 1].span);
        if self.expansion_blocked(m, call, ctx) {
            return;
        }
        let lines = self.substitute(m, args, toks);
        let inner = self.push_expansion(m, call, ctx);
        self.macro_stack.push(m);
        for line in &lines {
            self.line(line, inner);
        }
        self.macro_stack.pop();
    }

    /// The items of a microinstruction, into `b`.
    fn items(&mut self, toks: &[Tok], ctx: Ctx, b: &mut WordBuilder) {
        let mut i = 0;
        while i < toks.len() {
            let t = toks[i];
            if t.kind == Kind::Ident {
                if toks.get(i + 1).is_some_and(|n| n.kind == Kind::Eq) {
                    i = self.field_item(toks, i, ctx, b);
                    continue;
                }
                let text = self.text(t);
                if text.eq_ignore_ascii_case("nop") {
                    i += 1;
                    continue;
                }
                if let Some(m) = self.macro_named(text) {
                    match self.macro_item(m, toks, i, ctx, b) {
                        Some(end) => {
                            i = end;
                            continue;
                        }
                        None => return,
                    }
                }
                if let Some(row) = self.fields.field(text.as_bytes()) {
                    let f = &FIELDS[row];
                    let d = Diagnostic::error(
                        ErrorKind::Syntax,
                        format!("field `{}` needs a value", f.name),
                    )
                    .primary(t.span, format!("expected `{}=VALUE`", f.name))
                    .note(format!("`{}` takes {}", f.name, f.expected()));
                    self.error(d, ctx);
                    i += 1;
                    continue;
                }
                self.unknown.push((text.to_string(), t.span, ctx));
                return;
            }
            let d = Diagnostic::error(
                ErrorKind::Syntax,
                format!("expected `field=VALUE`, found {}", t.kind.describe()),
            )
            .primary(t.span, "not an item of a microinstruction")
            .note("items are `field=VALUE`, `nop`, or a macro with its arguments");
            self.error(d, ctx);
            i += 1;
            while i < toks.len()
                && !(toks[i].kind == Kind::Ident
                    && toks.get(i + 1).is_some_and(|n| n.kind == Kind::Eq))
            {
                i += 1;
            }
        }
    }

    /// A macro used among other items: its one line of items, merged into `b`.
    fn macro_item(
        &mut self,
        m: usize,
        toks: &[Tok],
        at: usize,
        ctx: Ctx,
        b: &mut WordBuilder,
    ) -> Option<usize> {
        let (args, end) = self.macro_args(m, toks, at, ctx)?;
        let call = toks[at].span.to(toks[end - 1].span);
        if self.expansion_blocked(m, call, ctx) {
            return Some(end);
        }
        let lines = self.substitute(m, &args, toks);
        if lines.is_empty() {
            return Some(end);
        }
        let plain = lines.len() == 1
            && lines[0][0].kind == Kind::Ident
            && lines[0].get(1).is_none_or(|t| t.kind != Kind::Colon);
        if !plain {
            let mac = &self.macros[m];
            let why = if lines.len() > 1 {
                format!("its body has {} lines, one word each", lines.len())
            } else {
                "its body has a label or a directive".to_string()
            };
            let d = Diagnostic::error(
                ErrorKind::MacroUse,
                format!(
                    "macro `{}` cannot be merged with other items into one word",
                    mac.name
                ),
            )
            .primary(call, why)
            .secondary(mac.span, "defined here")
            .note("use it alone on a statement, or give it one line of `field=VALUE` items");
            self.error(d, ctx);
            return Some(end);
        }
        let inner = self.push_expansion(m, call, ctx);
        self.macro_stack.push(m);
        self.items(&lines[0], inner, b);
        self.macro_stack.pop();
        Some(end)
    }

    /// `field=VALUE` at `toks[i]`; returns the index after it.
    fn field_item(&mut self, toks: &[Tok], i: usize, ctx: Ctx, b: &mut WordBuilder) -> usize {
        let name_tok = toks[i];
        let mut pos = i + 2;
        let Some(row) = self.fields.field(self.sources.bytes(name_tok.span)) else {
            let name = self.text(name_tok).to_string();
            let d = Diagnostic::error(ErrorKind::UnknownField, format!("unknown field `{name}`"))
                .primary(name_tok.span, "not a field of the microword")
                .maybe_note(did_you_mean(
                    &name,
                    FIELDS.iter().map(|f| f.name),
                    true,
                    |s| format!("{s}="),
                ))
                .note("`uasm fields` lists the fields");
            self.error(d, ctx);
            if !skip_expr(toks, &mut pos) {
                pos = pos.max(i + 3).min(toks.len());
            }
            return pos;
        };
        let field: &'static Field = &FIELDS[row];
        let value_missing = match toks.get(pos) {
            None => true,
            Some(v) => {
                v.kind == Kind::Ident && toks.get(pos + 1).is_some_and(|n| n.kind == Kind::Eq)
            }
        };
        if value_missing {
            let eq = toks[i + 1].span;
            let d = Diagnostic::error(
                ErrorKind::Syntax,
                format!("missing value for field `{}`", field.name),
            )
            .primary(eq, format!("expected {} after `=`", field.expected()));
            self.error(d, ctx);
            self.mark_set(row, name_tok.span.to(eq), ctx, b);
            return pos;
        }
        let value_tok = toks[pos];
        let mut code: Option<u64> = None;
        let item_end: Span;
        match field.values {
            Values::Names(names) => {
                let continues = toks
                    .get(pos + 1)
                    .is_some_and(|n| is_binary_operator(n.kind) || n.kind == Kind::LParen);
                if value_tok.kind != Kind::Ident || continues {
                    let start = pos;
                    if !skip_expr(toks, &mut pos) {
                        pos = (start + 1).min(toks.len());
                    }
                    let span = value_tok.span.to(toks[pos - 1].span);
                    let d = Diagnostic::error(
                        ErrorKind::UnknownValue,
                        format!("field `{}` takes a value name", field.name),
                    )
                    .primary(span, format!("expected {}", field.expected()));
                    self.error(d, ctx);
                    item_end = span;
                } else {
                    pos += 1;
                    item_end = value_tok.span;
                    code = self.fields.value(row, self.sources.bytes(value_tok.span));
                    if code.is_none() {
                        let text = self.text(value_tok).to_string();
                        let d = Diagnostic::error(
                            ErrorKind::UnknownValue,
                            format!("`{text}` is not a value of field `{}`", field.name),
                        )
                        .primary(value_tok.span, format!("expected {}", field.expected()))
                        .maybe_note(did_you_mean(
                            &text,
                            names.iter().copied(),
                            true,
                            str::to_string,
                        ));
                        self.error(d, ctx);
                    }
                }
            }
            Values::Unsigned | Values::Integer => {
                let single = toks
                    .get(pos + 1)
                    .is_none_or(|n| !is_binary_operator(n.kind));
                if value_tok.kind == Kind::Number && single {
                    pos += 1;
                    item_end = value_tok.span;
                    match parse_number(self.sources.slice(value_tok.span)) {
                        Ok(v) => code = self.number_code(field, v, value_tok.span, ctx),
                        Err(why) => {
                            let d = Diagnostic::error(
                                ErrorKind::BadNumber,
                                format!("bad number `{}`", self.text(value_tok)),
                            )
                            .primary(value_tok.span, why)
                            .note("numbers are decimal, 0x hex, 0b binary or 0o octal");
                            self.error(d, ctx);
                        }
                    }
                } else {
                    let mark = self.program.exprs.mark();
                    let e = self.expr_parser().parse(toks, &mut pos);
                    item_end = toks[pos.max(i + 3) - 1].span;
                    match e {
                        Some(e) if self.program.exprs.is_constant(e) => {
                            let span = self.program.exprs.span(e);
                            match expr::eval(&self.program.exprs, e, &mut NoSymbols) {
                                Ok(v) => code = self.number_code(field, v, span, ctx),
                                Err(err) => {
                                    if let Some(d) =
                                        expr::report(err, &self.program.interner, "a field value")
                                    {
                                        self.error(d, ctx);
                                    }
                                }
                            }
                            self.program.exprs.truncate(mark);
                        }
                        Some(e) => b.fixups.push((row as u16, e, ctx)),
                        None => {
                            if pos == i + 2 {
                                pos += 1;
                            }
                        }
                    }
                }
            }
        }
        self.mark_set(row, name_tok.span.to(item_end), ctx, b);
        if let Some(c) = code {
            match b.word.with(field.id, c) {
                Ok(w) => b.word = w,
                Err(e) => {
                    let d = Diagnostic::error(ErrorKind::ValueOutOfRange, e.to_string())
                        .primary(item_end, "");
                    self.error(d, ctx);
                }
            }
        }
        pos
    }

    /// The code of a number for a numeric field, or a range error.
    fn number_code(&mut self, field: &Field, v: i64, span: Span, ctx: Ctx) -> Option<u64> {
        let code = field.code_of_number(v);
        if code.is_none() {
            self.error(range_error(field, v, span), ctx);
        }
        code
    }

    /// Records that a field is set, reporting a second setting.
    fn mark_set(&mut self, row: usize, span: Span, ctx: Ctx, b: &mut WordBuilder) {
        match b.set[row] {
            Some((first, first_ctx)) => {
                let name = FIELDS[row].name;
                let mut d = Diagnostic::error(
                    ErrorKind::FieldSetTwice,
                    format!("field `{name}` is set twice in one word"),
                )
                .primary(span, "set again here")
                .secondary(first, "first set here");
                let m1 = self.program.expansion(first_ctx).map(|x| x.name.clone());
                let m2 = self.program.expansion(ctx).map(|x| x.name.clone());
                d = match (m1, m2) {
                    (Some(a), Some(c)) if a != c => {
                        d.note(format!("macros `{a}` and `{c}` both set `{name}`"))
                    }
                    (Some(a), None) | (None, Some(a)) => {
                        d.note(format!("macro `{a}` sets `{name}` too"))
                    }
                    _ => d.note("each field takes one value per word"),
                };
                d = self.program.with_expansions(d, ctx);
                if first_ctx != ctx {
                    d = self.program.with_expansions(d, first_ctx);
                }
                self.diags.push(d);
            }
            None => {
                b.set[row] = Some((span, ctx));
                b.touched.push(row as u16);
            }
        }
    }

    /// Unknown statement words, with a note when a macro of that name is defined later.
    fn report_unknown(&mut self) {
        let unknown = std::mem::take(&mut self.unknown);
        for (name, span, ctx) in unknown {
            let mut d = Diagnostic::error(
                ErrorKind::UnknownMnemonic,
                format!("unknown mnemonic `{name}`"),
            )
            .primary(span, "not a field, a macro or `nop`");
            if let Some(&m) = self.macro_index.get(&name) {
                let at = self.sources.location(self.macros[m].span);
                d = d.secondary(self.macros[m].span, "defined here, after its use").note(format!(
                    "macro `{name}` is defined further on, at {at}; a macro must be defined before its first use"
                ));
            } else {
                let mut candidates: Vec<&str> =
                    self.macros.iter().map(|m| m.name.as_str()).collect();
                candidates.push("nop");
                let fields_hint = did_you_mean(&name, FIELDS.iter().map(|f| f.name), true, |s| {
                    format!("{s}=VALUE")
                });
                d = d.maybe_note(
                    did_you_mean(&name, candidates, false, str::to_string).or(fields_hint),
                );
            }
            self.error(d, ctx);
        }
    }
}

/// The error for a number that does not fit a field.
pub(crate) fn range_error(field: &Field, v: i64, span: Span) -> Diagnostic {
    Diagnostic::error(
        ErrorKind::ValueOutOfRange,
        format!("value {v} does not fit field `{}`", field.name),
    )
    .primary(span, format!("expected {}", field.expected()))
    .note(format!(
        "`{}` is {} bit{} wide",
        field.name,
        field.width,
        plural(field.width as usize)
    ))
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Moves `pos` over one expression's tokens (structure only); `false` if none starts there.
fn skip_expr(toks: &[Tok], pos: &mut usize) -> bool {
    loop {
        while toks
            .get(*pos)
            .is_some_and(|t| matches!(t.kind, Kind::Minus | Kind::Tilde | Kind::Plus))
        {
            *pos += 1;
        }
        let Some(t) = toks.get(*pos) else {
            return false;
        };
        match t.kind {
            Kind::Number
            | Kind::Ident
            | Kind::DotIdent
            | Kind::QualIdent
            | Kind::Dollar
            | Kind::Str => *pos += 1,
            Kind::LParen => {
                let mut depth = 0usize;
                loop {
                    let Some(t) = toks.get(*pos) else {
                        return false;
                    };
                    *pos += 1;
                    match t.kind {
                        Kind::LParen => depth += 1,
                        Kind::RParen => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                }
            }
            _ => return false,
        }
        match toks.get(*pos) {
            Some(t) if is_binary_operator(t.kind) => *pos += 1,
            _ => return true,
        }
    }
}

/// The text of a string token without its quotes, with `\"` and `\\` unescaped.
fn unquote(s: &str) -> String {
    let inner = s.strip_prefix('"').unwrap_or(s);
    let inner = inner.strip_suffix('"').unwrap_or(inner);
    let mut out = String::with_capacity(inner.len());
    let mut chars = inner.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            if let Some(n) = chars.next() {
                out.push(n);
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// A short reason for an I/O error, without the OS error number.
pub(crate) fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        std::io::ErrorKind::IsADirectory => "it is a directory".to_string(),
        _ => {
            let s = e.to_string();
            s.split(" (os error").next().unwrap_or(&s).to_string()
        }
    }
}
