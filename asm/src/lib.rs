//! `uasm`, the microassembler of the Am2901/Am2910 interpolator.
//!
//! A source is one microinstruction per statement, written as `field=VALUE` items named
//! exactly as the microword table in [`isa::microword`] names them; every field not given takes
//! its table default. The language (labels, constants, register aliases, `.org`, `.include`,
//! macros, table data) is described in `docs/uasm.md`.
//!
//! [`assemble`] reads as the pipeline. Each pass pushes into one [`Diagnostics`] collector and
//! keeps going, so one run reports every error:
//!
//! 1. **lex** (module `lexer`): bytes to tokens, one logical line at a time;
//! 2. **parse**: statement structure, and expressions (module `expr`);
//! 3. **expand**: `.include` files read in place, macros substituted, items encoded into
//!    words where no symbol is needed. Passes 1 to 3 run line by line, so no token list of
//!    the whole program is ever held; a fast path takes plain `field=VALUE` lines straight
//!    from their tokens. The result is a compact program;
//! 4. **layout**: addresses for words and labels, `.org`, overlap and microstore checks, the
//!    symbol table;
//! 5. **resolve**: constants, and the fields whose values use symbols;
//! 6. **encode**: the [`RomImage`](isa::image::RomImage), the table images and the symbol map.
//!
//! The writers in [`output`] turn the image into files (pure functions returning bytes or
//! text); [`disasm`] turns an image back into source. The library does no file I/O: sources
//! come through a [`SourceProvider`], and only the `uasm` binary prints or writes.

pub mod assembly;
pub mod diag;
pub mod disasm;
mod expand;
mod expr;
mod layout;
mod lexer;
mod names;
pub mod output;
mod program;
mod resolve;
pub mod source;

pub use assembly::{Assembly, ListedWord, TableImage};
pub use diag::{Diagnostic, Diagnostics, ErrorKind, Label, Severity};
pub use source::{FileId, FileSystem, MemorySources, SourceProvider, Sources, Span};

use std::path::Path;

/// Settings of one assembly run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// Words the target microstore holds: a word at or past this address is an error.
    /// The default is the machine's [`isa::microword::MICROSTORE_WORDS`]. Raising it is only
    /// for measuring the assembler on programs larger than this machine's microstore; words at
    /// or past [`isa::microword::MICROSTORE_WORDS`] are then left out of [`Assembly::image`]
    /// and [`Assembly::words`].
    pub microstore_words: usize,
    /// How deep macro uses may nest.
    pub max_macro_depth: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            microstore_words: isa::microword::MICROSTORE_WORDS,
            max_macro_depth: 64,
        }
    }
}

/// An assembly that failed: every diagnostic found, and the sources they point into.
#[derive(Debug, thiserror::Error)]
#[error("{} error{} in the input", .diagnostics.error_count(), if .diagnostics.error_count() == 1 { "" } else { "s" })]
pub struct AssembleError {
    /// Errors and warnings, ordered by place.
    pub diagnostics: Diagnostics,
    /// The files read, for rendering.
    pub sources: Sources,
}

impl AssembleError {
    /// The diagnostics rendered rustc-like (see [`Diagnostics::render`]).
    pub fn render(&self, color: bool) -> String {
        self.diagnostics.render(&self.sources, color)
    }
}

/// Assembles the file `main` and everything it includes.
pub fn assemble(
    provider: &dyn SourceProvider,
    main: &Path,
    options: &Options,
) -> Result<Assembly, AssembleError> {
    assemble_with(provider, main, options, true)
}

/// [`assemble`], with or without the fast path for plain lines (tests compare the two).
pub(crate) fn assemble_with(
    provider: &dyn SourceProvider,
    main: &Path,
    options: &Options,
    fast_path: bool,
) -> Result<Assembly, AssembleError> {
    let mut diags = Diagnostics::new();
    let mut sources = Sources::new();
    let mut program = expand::expand(provider, &mut sources, main, options, &mut diags, fast_path);
    let mut symbols = layout::layout(&mut program, options, &mut diags);
    let tables = resolve::resolve(&mut program, &mut symbols, &mut diags);
    diags.sort_by_place();
    if diags.has_errors() {
        return Err(AssembleError {
            diagnostics: diags,
            sources,
        });
    }
    Ok(assembly::encode(program, symbols, tables, sources, diags))
}

/// Assembles one source text held in memory under the name `name` (an `.include` in it finds
/// no file): a convenience for tests and tools.
pub fn assemble_source(
    name: &str,
    text: &str,
    options: &Options,
) -> Result<Assembly, AssembleError> {
    let provider = MemorySources::new().with(name, text);
    assemble(&provider, Path::new(name), options)
}

#[cfg(test)]
mod fast_path_tests {
    //! The fast path for plain lines and the general path give the same result: the same image,
    //! symbols and listing, or the same diagnostics.

    use super::*;
    use proptest::prelude::*;

    fn both(text: &str) -> (String, String) {
        let files = MemorySources::new().with("t.uasm", text);
        let run = |fast| match assemble_with(&files, Path::new("t.uasm"), &Options::default(), fast)
        {
            Ok(a) => format!(
                "{}\n{:?}\n{}",
                output::listing::listing(&a),
                a.image,
                a.warnings.render(&a.sources, false)
            ),
            Err(e) => e.render(false),
        };
        (run(true), run(false))
    }

    #[test]
    fn the_examples_agree() {
        for text in [
            include_str!("../../tests/data/asm/ok/basic.uasm"),
            include_str!("../../tests/data/asm/ok/constants.uasm"),
            include_str!("../../tests/data/asm/ok/locals.uasm"),
            include_str!("../../tests/data/asm/ok/org.uasm"),
            include_str!("../../tests/data/asm/ok/macros.uasm"),
            include_str!("../../tests/data/asm/ok/table.uasm"),
            include_str!("../../tests/data/asm/ok/disassembly_format.uasm"),
            include_str!("../../tests/data/asm/ok/continuation.uasm"),
            include_str!("../../tests/data/asm/err/field_twice.uasm"),
            include_str!("../../tests/data/asm/err/value_range.uasm"),
            include_str!("../../tests/data/asm/err/unknown_value.uasm"),
            include_str!("../../tests/data/asm/err/undefined_label.uasm"),
            include_str!("../../tests/data/asm/err/syntax.uasm"),
            "a: .b: alu=ADD ba=.b imm=-5 // c\nx.y: nop\n.z: ba=x.y\nimm=1 -1\nimm=- 1 a=1+1 ba=$\n",
        ] {
            let (fast, general) = both(text);
            assert_eq!(fast, general, "{text}");
        }
    }

    const PIECES: &[&str] = &[
        "alu=ADD",
        "alu=add",
        "ALU=SUBR",
        "alu=ADX",
        "src=AB",
        "src=5",
        "a=1",
        "a=15",
        "a=16",
        "b=ACC",
        "imm=-1",
        "imm=-32768",
        "imm=-32769",
        "imm=0x1_0",
        "imm=1+2",
        "imm=(3)",
        "imm=1 +2",
        "imm=N*2",
        "ba=g",
        "ba=.l",
        "ba=g.l",
        "ba=g+1",
        "ba=$",
        "ba=nowhere",
        "seq=CJP",
        "cc=Z",
        "nop",
        "NOP",
        "g:",
        ".l:",
        "g.l:",
        "h:",
        "x",
        "=",
        ";c",
        "//c",
        "alu=ADD;c",
        "a=1//c",
        "imm=0b2",
        "spare=3",
        "tab=15",
        "averyveryverylongname=1",
        "alu=ADDITIONAL",
        "ALU=Add",
        "seq=twb",
        "tk=7",
        "tk=8",
        "spare=4",
        "b=g.l",
        "a=.l",
        "alu=g.l",
        "alu=.l",
        "alu=1",
        "cc=ALWAYS",
        "imm=0XfF",
        "imm=0x",
        "tab=010",
        "imm=9999999999999999999999",
        "\\\n",
    ];

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn generated_lines_agree(lines in prop::collection::vec(prop::collection::vec(prop::sample::select(PIECES), 0..6), 1..12)) {
            let mut text = String::from(".equ N, 2\n.reg ACC, 3\n");
            for l in lines {
                text.push_str(&l.join(" "));
                text.push('\n');
            }
            let (fast, general) = both(&text);
            prop_assert_eq!(fast, general, "{}", text);
        }
    }
}
