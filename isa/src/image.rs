//! The ROM image and the symbol map: what the assembler writes and the emulator loads.
//!
//! The assembler owns the writers for the other formats (Intel HEX, `$readmemh`, PROM splits,
//! listings); the raw binary format and the symbol map are defined here because both sides read
//! or write them.
//!
//! **Raw binary format.** Word 0 first; each word is `WORD_BITS / 8` = 12 bytes, least
//! significant byte first (bit 0 of the word is bit 0 of the first byte). Words that no source
//! line programmed hold [`RomImage::fill`] in the file; the symbol map says which words are
//! programmed.

use crate::microword::{MICROSTORE_WORDS, Microword, WORD_BITS};
use serde::{Deserialize, Serialize};

/// Bytes per word in the raw binary format.
pub const WORD_BYTES: usize = (WORD_BITS / 8) as usize;

/// A microprogram image: up to [`MICROSTORE_WORDS`] words, each programmed or not.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RomImage {
    words: Vec<Option<Microword>>,
    /// The word written for unprogrammed addresses in formats that cannot leave a hole.
    pub fill: Microword,
}

/// A problem loading an image.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ImageError {
    /// The file length is not a whole number of words.
    #[error("{len} bytes is not a whole number of {WORD_BYTES}-byte words")]
    PartialWord {
        /// The file length.
        len: usize,
    },
    /// More words than the microstore holds.
    #[error("{words} words do not fit the {MICROSTORE_WORDS}-word microstore")]
    TooLong {
        /// Words in the file.
        words: usize,
    },
    /// A word that the machine cannot execute.
    #[error("word {address:#05x}: {problem}")]
    BadWord {
        /// Its address.
        address: usize,
        /// What is wrong.
        problem: crate::microword::FieldError,
    },
}

impl Default for RomImage {
    fn default() -> Self {
        Self::new()
    }
}

impl RomImage {
    /// An empty image (nothing programmed) filled with the all-defaults word.
    pub fn new() -> RomImage {
        RomImage {
            words: Vec::new(),
            fill: Microword::default_word(),
        }
    }

    /// Programs one word. Returns the word that was there before, if any.
    pub fn set(&mut self, address: usize, word: Microword) -> Option<Microword> {
        assert!(
            address < MICROSTORE_WORDS,
            "address {address} past the microstore"
        );
        if self.words.len() <= address {
            self.words.resize(address + 1, None);
        }
        self.words[address].replace(word)
    }

    /// The word at an address, if programmed.
    pub fn get(&self, address: usize) -> Option<Microword> {
        self.words.get(address).copied().flatten()
    }

    /// The word at an address, or the fill word.
    pub fn word_or_fill(&self, address: usize) -> Microword {
        self.get(address).unwrap_or(self.fill)
    }

    /// One past the highest programmed address.
    pub fn len(&self) -> usize {
        self.words.len()
    }

    /// Whether nothing is programmed.
    pub fn is_empty(&self) -> bool {
        self.words.iter().all(Option::is_none)
    }

    /// Programmed addresses, ascending, with their words.
    pub fn programmed(&self) -> impl Iterator<Item = (usize, Microword)> + '_ {
        self.words
            .iter()
            .enumerate()
            .filter_map(|(a, w)| w.map(|w| (a, w)))
    }

    /// The programmed address ranges, as half-open `[start, end)` pairs.
    pub fn programmed_ranges(&self) -> Vec<(usize, usize)> {
        let mut out: Vec<(usize, usize)> = Vec::new();
        for (a, _) in self.programmed() {
            match out.last_mut() {
                Some(last) if last.1 == a => last.1 = a + 1,
                _ => out.push((a, a + 1)),
            }
        }
        out
    }

    /// The raw binary image (see the module docs), `len()` words long.
    pub fn to_binary(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.words.len() * WORD_BYTES);
        for a in 0..self.words.len() {
            out.extend_from_slice(&self.word_or_fill(a).to_le_bytes());
        }
        out
    }

    /// Reads a raw binary image; every word counts as programmed. Each word is checked.
    pub fn from_binary(bytes: &[u8]) -> Result<RomImage, ImageError> {
        if bytes.len() % WORD_BYTES != 0 {
            return Err(ImageError::PartialWord { len: bytes.len() });
        }
        let n = bytes.len() / WORD_BYTES;
        if n > MICROSTORE_WORDS {
            return Err(ImageError::TooLong { words: n });
        }
        let mut image = RomImage::new();
        for (address, chunk) in bytes.chunks_exact(WORD_BYTES).enumerate() {
            let mut b = [0u8; WORD_BYTES];
            b.copy_from_slice(chunk);
            let word = Microword::from_le_bytes(b);
            word.check()
                .map_err(|problem| ImageError::BadWord { address, problem })?;
            image.set(address, word);
        }
        Ok(image)
    }

    /// Marks as unprogrammed every address outside `ranges` (from a symbol map).
    pub fn restrict_to(&mut self, ranges: &[(usize, usize)]) {
        for (a, w) in self.words.iter_mut().enumerate() {
            if !ranges.iter().any(|&(s, e)| (s..e).contains(&a)) {
                *w = None;
            }
        }
    }
}

/// What kind of thing a symbol names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SymbolKind {
    /// A global label (a microstore address).
    Label,
    /// A local label (a microstore address), named `global.local`.
    Local,
    /// A named constant.
    Constant,
}

/// One symbol of the map.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Symbol {
    /// The name.
    pub name: String,
    /// Its value: the address for labels.
    pub value: i64,
    /// What it names.
    pub kind: SymbolKind,
    /// Where it is defined, `file:line:col`.
    pub defined_at: String,
}

/// The symbol map (JSON) that the assembler writes and the emulator's traces and reports read.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SymbolMap {
    /// Word width in bits, for a sanity check against the machine.
    pub word_bits: u32,
    /// Programmed address ranges, half-open `[start, end)`.
    pub programmed: Vec<(usize, usize)>,
    /// Every symbol, labels sorted by address.
    pub symbols: Vec<Symbol>,
}

impl SymbolMap {
    /// Labels (global and local) sorted by address.
    pub fn labels(&self) -> Vec<(usize, &str)> {
        let mut v: Vec<(usize, &str)> = self
            .symbols
            .iter()
            .filter(|s| s.kind != SymbolKind::Constant && s.value >= 0)
            .map(|s| (s.value as usize, s.name.as_str()))
            .collect();
        v.sort();
        v
    }

    /// The address of a label.
    pub fn address_of(&self, name: &str) -> Option<usize> {
        self.symbols
            .iter()
            .find(|s| s.kind != SymbolKind::Constant && s.name == name)
            .map(|s| s.value as usize)
    }

    /// `label+offset` for an address: the nearest global label at or below it.
    pub fn describe(&self, address: usize) -> Option<String> {
        let best = self
            .symbols
            .iter()
            .filter(|s| s.kind == SymbolKind::Label && s.value >= 0 && s.value as usize <= address)
            .max_by_key(|s| s.value)?;
        let off = address - best.value as usize;
        Some(if off == 0 {
            best.name.clone()
        } else {
            format!("{}+{off}", best.name)
        })
    }
}
