//! Reading the inputs of a run from bytes: the ROM image, the symbol map, table PROM images and
//! the mailbox word list. The library reads no files itself; the names given are only for the
//! messages.

use isa::image::{ImageError, RomImage, SymbolMap};
use isa::machine::TABLE_SLOTS;
use isa::microword::{MICROSTORE_WORDS, WORD_BITS};

/// An input that cannot be used, with the name of the file it came from.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LoadError {
    /// The ROM image is not a valid raw binary image for this machine.
    #[error("{file}: {problem}")]
    Image {
        /// The file name.
        file: String,
        /// What is wrong (partial word, too long, a bad field code).
        problem: ImageError,
    },
    /// The symbol map is not valid JSON of the expected shape.
    #[error("{file}: not a symbol map: {message}")]
    SymbolSyntax {
        /// The file name.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// The symbol map was written for another microword width.
    #[error("{file}: the symbol map is for {found}-bit microwords, this machine has {WORD_BITS}")]
    SymbolWidth {
        /// The file name.
        file: String,
        /// The map's `word_bits`.
        found: u32,
    },
    /// A programmed range of the symbol map lies outside the microstore.
    #[error(
        "{file}: programmed range [{start:#x}, {end:#x}) is outside the {MICROSTORE_WORDS}-word microstore"
    )]
    SymbolRange {
        /// The file name.
        file: String,
        /// Range start.
        start: usize,
        /// Range end.
        end: usize,
    },
    /// The symbol map says an address is programmed that the image does not contain.
    #[error(
        "{file}: the symbol map marks address {address:#05x} programmed but the image has only {len} words"
    )]
    SymbolBeyondImage {
        /// The file name.
        file: String,
        /// The first such address.
        address: usize,
        /// The image length in words.
        len: usize,
    },
    /// A table slot number outside 1..=15.
    #[error("table slot {slot} does not exist: tables are numbered 1 to {TABLE_SLOTS}")]
    TableSlot {
        /// The slot as given.
        slot: usize,
    },
    /// A table PROM image of the wrong length.
    #[error(
        "{file}: a table image holds exactly {expected} little-endian 32-bit words ({} bytes, one per angle count), this file has {len} bytes",
        expected * 4
    )]
    TableLength {
        /// The file name.
        file: String,
        /// Words expected (counts per turn).
        expected: usize,
        /// The file length in bytes.
        len: usize,
    },
    /// A mailbox word list with a token that is not a 32-bit number.
    #[error(
        "{file}:{line}: `{token}` is not a 32-bit word (decimal, 0x hex, 0b binary, or negative decimal)"
    )]
    MailboxWord {
        /// The file name.
        file: String,
        /// 1-based line.
        line: usize,
        /// The token.
        token: String,
    },
}

/// Reads a raw binary ROM image (`isa::image` format); every word counts as programmed until a
/// symbol map restricts it.
pub fn load_rom(bytes: &[u8], file: &str) -> Result<RomImage, LoadError> {
    RomImage::from_binary(bytes).map_err(|problem| LoadError::Image {
        file: file.to_string(),
        problem,
    })
}

/// Reads a symbol map (JSON) and restricts `image` to its programmed ranges.
pub fn load_symbols(json: &[u8], file: &str, image: &mut RomImage) -> Result<SymbolMap, LoadError> {
    let map: SymbolMap = serde_json::from_slice(json).map_err(|e| LoadError::SymbolSyntax {
        file: file.to_string(),
        message: e.to_string(),
    })?;
    if map.word_bits != WORD_BITS {
        return Err(LoadError::SymbolWidth {
            file: file.to_string(),
            found: map.word_bits,
        });
    }
    for &(start, end) in &map.programmed {
        if start > end || end > MICROSTORE_WORDS {
            return Err(LoadError::SymbolRange {
                file: file.to_string(),
                start,
                end,
            });
        }
        if end > image.len() {
            return Err(LoadError::SymbolBeyondImage {
                file: file.to_string(),
                address: start.max(image.len()),
                len: image.len(),
            });
        }
    }
    image.restrict_to(&map.programmed);
    Ok(map)
}

/// Reads a table PROM image: exactly `counts_per_turn` little-endian `i32` words.
pub fn load_table(bytes: &[u8], file: &str, counts_per_turn: u32) -> Result<Vec<i32>, LoadError> {
    let expected = counts_per_turn as usize;
    if bytes.len() != expected * 4 {
        return Err(LoadError::TableLength {
            file: file.to_string(),
            expected,
            len: bytes.len(),
        });
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// Writes a table PROM image (the inverse of [`load_table`]).
pub fn table_to_bytes(words: &[i32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// Reads a mailbox word list: whitespace-separated numbers, `#` to the end of the line is a
/// comment. Numbers are decimal (possibly negative, stored as two's complement), `0x` hex or
/// `0b` binary; `_` may separate digits.
pub fn load_mailbox_words(text: &str, file: &str) -> Result<Vec<u32>, LoadError> {
    let mut words = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        for token in line.split_whitespace() {
            let word = parse_word(token).ok_or_else(|| LoadError::MailboxWord {
                file: file.to_string(),
                line: i + 1,
                token: token.to_string(),
            })?;
            words.push(word);
        }
    }
    Ok(words)
}

/// A 32-bit word: decimal, negative decimal, `0x` hex or `0b` binary, `_` separators allowed.
pub fn parse_word(token: &str) -> Option<u32> {
    let clean: String = token.chars().filter(|&c| c != '_').collect();
    let (neg, body) = match clean.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, clean.as_str()),
    };
    let magnitude = if let Some(hex) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        u64::from_str_radix(hex, 16).ok()?
    } else if let Some(bin) = body.strip_prefix("0b").or_else(|| body.strip_prefix("0B")) {
        u64::from_str_radix(bin, 2).ok()?
    } else {
        body.parse::<u64>().ok()?
    };
    if neg {
        (magnitude <= 1 << 31).then(|| (magnitude as i64).wrapping_neg() as u32)
    } else {
        u32::try_from(magnitude).ok()
    }
}
