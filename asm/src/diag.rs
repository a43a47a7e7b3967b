//! Diagnostics: one collector through all passes, rendered rustc-like by codespan-reporting.
//!
//! Every pass pushes into one [`Diagnostics`] and keeps going; the library never prints. The CLI
//! renders the collected list with [`Diagnostics::render`].

use crate::source::{Sources, Span};
use codespan_reporting::diagnostic as cs;
use codespan_reporting::term;

/// How bad a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The input cannot be assembled; no output is written.
    Error,
    /// Suspicious but assembled.
    Warning,
}

/// What went wrong; the code is shown as `error[E0008]` and listed in `docs/uasm.md`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// A token where it does not belong, or a missing one.
    Syntax,
    /// A character that starts no token.
    BadCharacter,
    /// A malformed or too large number literal.
    BadNumber,
    /// A statement word that is neither a field, a macro nor `nop`.
    UnknownMnemonic,
    /// A `.name` that is no directive.
    UnknownDirective,
    /// A `name=` that is no field of the microword table.
    UnknownField,
    /// A name that is not a value of its field.
    UnknownValue,
    /// One field given two values in one word.
    FieldSetTwice,
    /// A value that does not fit its field (or a table word, table number, register).
    ValueOutOfRange,
    /// A reference to a label or constant that no statement defines.
    UndefinedSymbol,
    /// A label or constant defined twice.
    DuplicateSymbol,
    /// A word at or past the end of the microstore.
    BeyondMicrostore,
    /// Two words assembled at one address.
    OverlappingWords,
    /// A file that includes itself, directly or not.
    IncludeCycle,
    /// A source file that cannot be read.
    FileNotFound,
    /// A macro that expands itself, or expansions nested too deep.
    MacroRecursion,
    /// A macro used with the wrong arguments or where it cannot expand.
    MacroUse,
    /// A malformed macro definition.
    MacroDefinition,
    /// Division or remainder by zero.
    DivisionByZero,
    /// A result beyond 64-bit signed arithmetic, or a shift by more than 63.
    Overflow,
    /// A value needed before the symbols it uses are defined (`.org`, `.table`).
    NotKnownYet,
    /// A constant defined in terms of itself.
    ConstantCycle,
    /// `.data` outside a `.table` section.
    TableData,
    /// A register alias used in a field that is not a register address (warning).
    RegisterAliasElsewhere,
}

impl ErrorKind {
    /// The stable code.
    pub fn code(self) -> &'static str {
        match self {
            ErrorKind::Syntax => "E0001",
            ErrorKind::BadCharacter => "E0002",
            ErrorKind::BadNumber => "E0003",
            ErrorKind::UnknownMnemonic => "E0004",
            ErrorKind::UnknownDirective => "E0005",
            ErrorKind::UnknownField => "E0006",
            ErrorKind::UnknownValue => "E0007",
            ErrorKind::FieldSetTwice => "E0008",
            ErrorKind::ValueOutOfRange => "E0009",
            ErrorKind::UndefinedSymbol => "E0010",
            ErrorKind::DuplicateSymbol => "E0011",
            ErrorKind::BeyondMicrostore => "E0012",
            ErrorKind::OverlappingWords => "E0013",
            ErrorKind::IncludeCycle => "E0014",
            ErrorKind::FileNotFound => "E0015",
            ErrorKind::MacroRecursion => "E0016",
            ErrorKind::MacroUse => "E0017",
            ErrorKind::MacroDefinition => "E0018",
            ErrorKind::DivisionByZero => "E0019",
            ErrorKind::Overflow => "E0020",
            ErrorKind::NotKnownYet => "E0021",
            ErrorKind::ConstantCycle => "E0022",
            ErrorKind::TableData => "E0023",
            ErrorKind::RegisterAliasElsewhere => "W0001",
        }
    }
}

/// A place in the source that a diagnostic points at.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    /// Where.
    pub span: Span,
    /// What about it (may be empty).
    pub message: String,
    /// The place of the problem itself (`^^^`), or a related place (`---`).
    pub primary: bool,
}

/// One problem found in the input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// What kind of problem.
    pub kind: ErrorKind,
    /// The headline.
    pub message: String,
    /// Places in the source; the first primary one is where the problem is.
    pub labels: Vec<Label>,
    /// Extra lines: what was expected, suggestions.
    pub notes: Vec<String>,
}

impl Diagnostic {
    /// An error.
    pub fn error(kind: ErrorKind, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            kind,
            message: message.into(),
            labels: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// A warning.
    pub fn warning(kind: ErrorKind, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(kind, message)
        }
    }

    /// With the place of the problem.
    pub fn primary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
            primary: true,
        });
        self
    }

    /// With a related place.
    pub fn secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
            primary: false,
        });
        self
    }

    /// With a note.
    pub fn note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    /// With a note when there is one.
    pub fn maybe_note(self, note: Option<String>) -> Diagnostic {
        match note {
            Some(n) => self.note(n),
            None => self,
        }
    }

    /// The place of the problem, if it has one.
    pub fn primary_span(&self) -> Option<Span> {
        self.labels.iter().find(|l| l.primary).map(|l| l.span)
    }

    fn to_codespan(&self) -> cs::Diagnostic<crate::source::FileId> {
        let base = match self.severity {
            Severity::Error => cs::Diagnostic::error(),
            Severity::Warning => cs::Diagnostic::warning(),
        };
        base.with_code(self.kind.code())
            .with_message(&self.message)
            .with_labels(
                self.labels
                    .iter()
                    .map(|l| {
                        let label = if l.primary {
                            cs::Label::primary(l.span.file, l.span.range())
                        } else {
                            cs::Label::secondary(l.span.file, l.span.range())
                        };
                        label.with_message(&l.message)
                    })
                    .collect(),
            )
            .with_notes(self.notes.clone())
    }
}

/// The diagnostics of one run, in the order found.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    list: Vec<Diagnostic>,
}

impl Diagnostics {
    /// None yet.
    pub fn new() -> Diagnostics {
        Diagnostics::default()
    }

    /// Adds one.
    pub fn push(&mut self, d: Diagnostic) {
        self.list.push(d);
    }

    /// How many errors.
    pub fn error_count(&self) -> usize {
        self.list
            .iter()
            .filter(|d| d.severity == Severity::Error)
            .count()
    }

    /// How many warnings.
    pub fn warning_count(&self) -> usize {
        self.list
            .iter()
            .filter(|d| d.severity == Severity::Warning)
            .count()
    }

    /// Whether any is an error.
    pub fn has_errors(&self) -> bool {
        self.list.iter().any(|d| d.severity == Severity::Error)
    }

    /// All of them.
    pub fn iter(&self) -> impl Iterator<Item = &Diagnostic> {
        self.list.iter()
    }

    /// How many in all.
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Drops the diagnostics after the first `len` (a rolled-back attempt's).
    pub(crate) fn truncate(&mut self, len: usize) {
        self.list.truncate(len);
    }

    /// Orders by place (file load order, then offset), keeping the found order among equals;
    /// diagnostics without a place come first.
    pub(crate) fn sort_by_place(&mut self) {
        self.list
            .sort_by_key(|d| d.primary_span().map(|s| (s.file, s.start)));
    }

    /// Renders every diagnostic rustc-like: `error[E0006]: ...`, `--> file:line:col`, the source
    /// line with the span underlined, labels and notes. `color` adds ANSI colours.
    pub fn render(&self, sources: &Sources, color: bool) -> String {
        let config = term::Config::default();
        let mut out = String::new();
        for d in &self.list {
            let cd = d.to_codespan();
            let text = if color {
                let styles = term::Styles::default();
                let mut buffer = term::termcolor::Buffer::ansi();
                let mut w = term::StylesWriter::new(&mut buffer, &styles);
                match term::emit_to_write_style(&mut w, &config, sources, &cd) {
                    Ok(()) => String::from_utf8_lossy(buffer.as_slice()).into_owned(),
                    Err(e) => format!("error: cannot render a diagnostic: {e}\n"),
                }
            } else {
                term::emit_into_string(&config, sources, &cd)
                    .unwrap_or_else(|e| format!("error: cannot render a diagnostic: {e}\n"))
            };
            out.push_str(&text);
        }
        out
    }
}

/// The candidate closest to `word` within a small edit distance, for "did you mean" notes.
pub(crate) fn closest<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
    fold_case: bool,
) -> Option<&'a str> {
    let norm = |s: &str| {
        if fold_case {
            s.to_ascii_lowercase()
        } else {
            s.to_string()
        }
    };
    let w = norm(word);
    let limit = (w.chars().count() / 3).max(1);
    let mut best: Option<(usize, &'a str)> = None;
    for c in candidates {
        let cn = norm(c);
        if cn == w {
            continue;
        }
        let d = edit_distance(&w, &cn);
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Optimal-string-alignment distance (Levenshtein with adjacent transpositions).
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    if a.len().abs_diff(b.len()) > 3 {
        return usize::MAX;
    }
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        d[i * w] = i;
    }
    for (j, cell) in d.iter_mut().enumerate().take(w) {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[(i - 1) * w + j] + 1)
                .min(d[i * w + j - 1] + 1)
                .min(d[(i - 1) * w + j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[(i - 2) * w + j - 2] + 1);
            }
            d[i * w + j] = v;
        }
    }
    d[a.len() * w + b.len()]
}

/// `did you mean `x`?` for the closest candidate.
pub(crate) fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
    fold_case: bool,
    quote: impl Fn(&str) -> String,
) -> Option<String> {
    closest(word, candidates, fold_case).map(|c| format!("did you mean `{}`?", quote(c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_finds_typos_and_transpositions() {
        let names = ["alu", "src", "dst", "seq", "imm"];
        assert_eq!(closest("alx", names, true), Some("alu"));
        assert_eq!(
            closest("ALU", names, true),
            None,
            "an exact match is no suggestion"
        );
        assert_eq!(closest("sqe", names, true), Some("seq"));
        assert_eq!(closest("zzzz", names, true), None);
    }
}
