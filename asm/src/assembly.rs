//! Pass 6, encode: the result of a successful run. One [`RomImage`] that every writer reads,
//! the table PROM images of `.table` sections, the symbol map, and each word's origin for the
//! listing.

use crate::diag::Diagnostics;
use crate::layout::{ConstState, Def, Symbols};
use crate::program::Program;
use crate::source::{Sources, Span};
use isa::image::{RomImage, Symbol, SymbolKind, SymbolMap};
use isa::microword::{MICROSTORE_WORDS, Microword, WORD_BITS};

/// A hand-made table PROM image from a `.table N` section: 32-bit words from index 0.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableImage {
    /// The table number (the `tab` field value that selects it).
    pub number: u8,
    /// The words, in order.
    pub words: Vec<u32>,
}

/// One assembled word and where it came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ListedWord {
    /// Its address.
    pub address: usize,
    /// The word.
    pub word: Microword,
    /// The statement that made it (inside a macro body, for a macro's words).
    pub span: Span,
    /// The outermost macro use it came from: the macro's name and the use.
    pub macro_use: Option<(String, Span)>,
}

impl ListedWord {
    /// The place a listing shows: the outermost macro use, or the statement.
    pub fn origin(&self) -> Span {
        self.macro_use.as_ref().map_or(self.span, |(_, s)| *s)
    }
}

/// A successful assembly.
#[derive(Debug)]
pub struct Assembly {
    /// The microprogram.
    pub image: RomImage,
    /// Table sections, by table number.
    pub tables: Vec<TableImage>,
    /// Labels, constants and programmed ranges.
    pub symbols: SymbolMap,
    /// Every word, in source order.
    pub words: Vec<ListedWord>,
    /// Warnings (no errors: a run with errors returns [`crate::AssembleError`]).
    pub warnings: Diagnostics,
    /// The files read.
    pub sources: Sources,
}

/// Builds the outputs of a run that had no errors.
pub(crate) fn encode(
    program: Program,
    symbols: Symbols,
    tables: Vec<(u8, Vec<u32>)>,
    sources: Sources,
    warnings: Diagnostics,
) -> Assembly {
    let mut image = RomImage::new();
    let mut words = Vec::with_capacity(program.words.len());
    for rec in &program.words {
        if rec.address as usize >= MICROSTORE_WORDS {
            continue;
        }
        image.set(rec.address as usize, rec.word);
        words.push(ListedWord {
            address: rec.address as usize,
            word: rec.word,
            span: rec.span,
            macro_use: program
                .outermost_call(rec.ctx)
                .map(|x| (x.name.clone(), x.call)),
        });
    }

    let mut labels = Vec::new();
    let mut constants = Vec::new();
    for &sym in &symbols.order {
        let name = program.interner.full_name(sym);
        match symbols.defs[sym.0 as usize] {
            Def::Label { addr, span, .. } => labels.push(Symbol {
                name,
                value: i64::from(addr),
                kind: if program.interner.scope(sym).is_some() {
                    SymbolKind::Local
                } else {
                    SymbolKind::Label
                },
                defined_at: sources.location(span),
            }),
            Def::Const {
                state: ConstState::Value(v),
                span,
                ..
            } => constants.push(Symbol {
                name,
                value: v,
                kind: SymbolKind::Constant,
                defined_at: sources.location(span),
            }),
            _ => {}
        }
    }
    labels.sort_by_key(|s| s.value);
    labels.extend(constants);
    let map = SymbolMap {
        word_bits: WORD_BITS,
        programmed: image.programmed_ranges(),
        symbols: labels,
    };

    let mut tables: Vec<TableImage> = tables
        .into_iter()
        .map(|(number, words)| TableImage { number, words })
        .collect();
    tables.sort_by_key(|t| t.number);
    Assembly {
        image,
        tables,
        symbols: map,
        words,
        warnings,
        sources,
    }
}
