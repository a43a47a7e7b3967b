//! A tiny way to write test and benchmark microprograms without the assembler: words are
//! [`Decoded`] values placed at addresses, encoded through `isa`'s table, with labels for the
//! symbol map. The emulator never depends on the assembler; its tests and its benchmark build
//! their images with this.

use isa::image::{RomImage, Symbol, SymbolKind, SymbolMap};
use isa::microword::{Decoded, WORD_BITS};

/// A microprogram under construction: words in address order from 0 (or from [`Self::org`]).
#[derive(Clone, Debug, Default)]
pub struct ImageBuilder {
    image: RomImage,
    next: usize,
    labels: Vec<(String, usize)>,
}

impl ImageBuilder {
    /// An empty program starting at address 0.
    pub fn new() -> ImageBuilder {
        ImageBuilder::default()
    }

    /// Continues at `address`.
    pub fn org(&mut self, address: usize) -> &mut Self {
        self.next = address;
        self
    }

    /// Names the next address (a global label, or `global.local` for a local one).
    pub fn label(&mut self, name: &str) -> &mut Self {
        self.labels.push((name.to_string(), self.next));
        self
    }

    /// The next address.
    pub fn here(&self) -> u16 {
        self.next as u16
    }

    /// Places a word at the next address.
    pub fn word(&mut self, word: Decoded) -> &mut Self {
        self.image.set(self.next, word.encode());
        self.next += 1;
        self
    }

    /// The image.
    pub fn image(&self) -> RomImage {
        self.image.clone()
    }

    /// The symbol map: labels (local ones have a `.` in the name) and programmed ranges.
    pub fn symbols(&self) -> SymbolMap {
        let mut symbols: Vec<Symbol> = self
            .labels
            .iter()
            .map(|(name, a)| Symbol {
                name: name.clone(),
                value: *a as i64,
                kind: if name.contains('.') {
                    SymbolKind::Local
                } else {
                    SymbolKind::Label
                },
                defined_at: "builder".to_string(),
            })
            .collect();
        symbols.sort_by_key(|s| s.value);
        SymbolMap {
            word_bits: WORD_BITS,
            programmed: self.image.programmed_ranges(),
            symbols,
        }
    }
}

/// `Decoded::DEFAULT`: the word that does nothing (`CONT`, ALU `OR` into nowhere).
pub const NOP: Decoded = Decoded::DEFAULT;
