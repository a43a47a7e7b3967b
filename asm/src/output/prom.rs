//! The word split into byte-wide (or nibble-wide) PROM images, one file per chip and bank,
//! with a manifest of which word bits each chip holds.
//!
//! Word bits 8k+7..8k are *slice* k (4k+3..4k for nibble-wide chips). [`ChipOrder`] says which
//! slice chip 0, 1, ... holds. With [`PromOptions::invert_active_low`] every bit of a field the
//! table marks `active_low` is inverted, so the PROM drives the board pin's level. Addresses
//! with no programmed word hold [`PromFill`]. A bank is [`PromOptions::depth`] words; a
//! program longer than one bank is split over several.
//!
//! Which bit belongs to which field is asked of the table (`Microword::get` on one-bit
//! probes), so this module knows no field position itself.

use crate::output::ihex;
use isa::image::RomImage;
use isa::microword::{FIELDS, Field, MICROSTORE_WORDS, Microword, WORD_BITS};
use std::fmt::Write;

/// Data width of one PROM.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChipWidth {
    /// 8 outputs (e.g. 82S181-style byte-wide PROMs).
    Byte,
    /// 4 outputs (e.g. 82S129-style nibble-wide PROMs); the image holds one nibble per byte,
    /// in the low 4 bits.
    Nibble,
}

impl ChipWidth {
    /// Bits per chip.
    pub fn bits(self) -> u32 {
        match self {
            ChipWidth::Byte => 8,
            ChipWidth::Nibble => 4,
        }
    }
}

/// Which slice of the word each chip holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ChipOrder {
    /// Chip 0 holds the least significant slice (bits 7..0).
    LsbFirst,
    /// Chip 0 holds the most significant slice (bits 95..88).
    MsbFirst,
    /// Chip i holds slice `order[i]`; a permutation of all slices.
    Custom(Vec<usize>),
}

/// What an address without a programmed word holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PromFill {
    /// The image's fill word (the all-defaults word), inverted like any other word.
    Word,
    /// This chip value, as burnt (not inverted); masked to the chip width.
    Raw(u8),
}

/// File format of each PROM image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PromFileFormat {
    /// One byte per address.
    Binary,
    /// Intel HEX, byte address = PROM address.
    IntelHex,
}

/// Settings of the split.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PromOptions {
    /// Chip data width.
    pub width: ChipWidth,
    /// Chip numbering.
    pub order: ChipOrder,
    /// Invert the bits of active-low fields.
    pub invert_active_low: bool,
    /// Unprogrammed addresses.
    pub fill: PromFill,
    /// Words per chip (a bank).
    pub depth: usize,
    /// File format.
    pub format: PromFileFormat,
    /// Prefix of the file names (`prog` gives `prog.bank0.chip00.bin`); empty for none.
    pub name_stem: String,
}

impl Default for PromOptions {
    fn default() -> PromOptions {
        PromOptions {
            width: ChipWidth::Byte,
            order: ChipOrder::LsbFirst,
            invert_active_low: false,
            fill: PromFill::Word,
            depth: MICROSTORE_WORDS,
            format: PromFileFormat::Binary,
            name_stem: String::new(),
        }
    }
}

/// Bad split settings.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PromError {
    /// The custom order is not a permutation of the slices.
    #[error("the chip order must list each of the {slices} slices 0..{} once", .slices - 1)]
    BadOrder {
        /// Slices in the word.
        slices: usize,
    },
    /// A depth of 0 or past the microstore.
    #[error("the PROM depth must be from 1 to {MICROSTORE_WORDS} words")]
    BadDepth,
}

/// One PROM image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PromFile {
    /// File name, e.g. `prog.bank0.chip03.bin` (`bank0.chip03.bin` without a stem).
    pub name: String,
    /// Bank number (address range `bank * depth ..`).
    pub bank: usize,
    /// Chip number within the bank.
    pub chip: usize,
    /// The word bits it holds, least significant first: chip data bit i is word bit `bits[i]`.
    pub bits: Vec<u32>,
    /// The file contents.
    pub contents: Vec<u8>,
}

/// The split: every PROM image and the manifest text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PromSet {
    /// One per chip and bank.
    pub files: Vec<PromFile>,
    /// Which bits are in which chip, and the settings used.
    pub manifest: String,
}

/// The field a word bit belongs to, and the bit's place in the field (from the table).
pub fn bit_owner(bit: u32) -> Option<(&'static Field, u32)> {
    let probe = Microword(1u128 << bit);
    FIELDS.iter().find_map(|f| {
        let v = probe.get(f.id);
        (v != 0).then(|| (f, v.trailing_zeros()))
    })
}

/// The bits of every active-low field.
pub fn active_low_mask() -> u128 {
    (0..WORD_BITS)
        .filter(|&b| bit_owner(b).is_some_and(|(f, _)| f.active_low))
        .fold(0u128, |m, b| m | (1u128 << b))
}

/// Splits the image.
pub fn split(image: &RomImage, options: &PromOptions) -> Result<PromSet, PromError> {
    let cw = options.width.bits();
    let slices = WORD_BITS.div_ceil(cw) as usize;
    let order: Vec<usize> = match &options.order {
        ChipOrder::LsbFirst => (0..slices).collect(),
        ChipOrder::MsbFirst => (0..slices).rev().collect(),
        ChipOrder::Custom(v) => {
            let mut seen = vec![false; slices];
            if v.len() != slices
                || v.iter()
                    .any(|&s| s >= slices || std::mem::replace(&mut seen[s], true))
            {
                return Err(PromError::BadOrder { slices });
            }
            v.clone()
        }
    };
    if options.depth == 0 || options.depth > MICROSTORE_WORDS {
        return Err(PromError::BadDepth);
    }
    let invert = if options.invert_active_low {
        active_low_mask()
    } else {
        0
    };
    let banks = image.len().div_ceil(options.depth).max(1);
    let chip_mask = (1u128 << cw) - 1;
    let ext = match options.format {
        PromFileFormat::Binary => "bin",
        PromFileFormat::IntelHex => "hex",
    };

    let mut files = Vec::with_capacity(banks * slices);
    for bank in 0..banks {
        let base = bank * options.depth;
        // Chip-major buffers, filled word by word.
        let mut chips: Vec<Vec<u8>> = vec![Vec::with_capacity(options.depth); slices];
        for a in base..base + options.depth {
            let word = match (image.get(a), options.fill) {
                (Some(w), _) => Some(w.0 ^ invert),
                (None, PromFill::Word) => Some(image.fill.0 ^ invert),
                (None, PromFill::Raw(_)) => None,
            };
            for (chip, &slice) in order.iter().enumerate() {
                let v = match (word, options.fill) {
                    (Some(w), _) => ((w >> (slice as u32 * cw)) & chip_mask) as u8,
                    (None, PromFill::Raw(r)) => r & chip_mask as u8,
                    (None, PromFill::Word) => 0,
                };
                chips[chip].push(v);
            }
        }
        for (chip, data) in chips.into_iter().enumerate() {
            let slice = order[chip] as u32;
            let bits: Vec<u32> = (0..cw)
                .map(|i| slice * cw + i)
                .filter(|&b| b < WORD_BITS)
                .collect();
            let contents = match options.format {
                PromFileFormat::Binary => data,
                PromFileFormat::IntelHex => ihex::byte_array(&data).into_bytes(),
            };
            let stem = if options.name_stem.is_empty() {
                String::new()
            } else {
                format!("{}.", options.name_stem)
            };
            files.push(PromFile {
                name: format!("{stem}bank{bank}.chip{chip:02}.{ext}"),
                bank,
                chip,
                bits,
                contents,
            });
        }
    }
    let manifest = manifest(image, options, &files, banks, invert);
    Ok(PromSet { files, manifest })
}

fn manifest(
    image: &RomImage,
    options: &PromOptions,
    files: &[PromFile],
    banks: usize,
    invert: u128,
) -> String {
    let cw = options.width.bits();
    let mut m = String::new();
    let _ = writeln!(m, "# uasm PROM split");
    let _ = writeln!(
        m,
        "word: {WORD_BITS} bits; chips: {} bits wide, {} words deep, {} per bank; banks: {banks}",
        cw,
        options.depth,
        files.len() / banks
    );
    let order = match &options.order {
        ChipOrder::LsbFirst => "lsb-first (chip 0 holds the least significant bits)".to_string(),
        ChipOrder::MsbFirst => "msb-first (chip 0 holds the most significant bits)".to_string(),
        ChipOrder::Custom(v) => format!(
            "custom: chip i holds slice {}",
            v.iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(",")
        ),
    };
    let _ = writeln!(m, "order: {order}");
    let inverted: Vec<&str> = FIELDS
        .iter()
        .filter(|f| f.active_low)
        .map(|f| f.name)
        .collect();
    let _ = writeln!(
        m,
        "active-low fields inverted: {}",
        if options.invert_active_low {
            if inverted.is_empty() {
                "none in the table".to_string()
            } else {
                inverted.join(", ")
            }
        } else {
            "no".into()
        }
    );
    let fill = match options.fill {
        PromFill::Word => format!(
            "the fill word {:0d$X}{}",
            image.fill.0 ^ invert,
            if invert != 0 { " (inverted)" } else { "" },
            d = WORD_BITS.div_ceil(4) as usize
        ),
        PromFill::Raw(r) => format!("raw chip value {r:#04X}"),
    };
    let _ = writeln!(m, "unprogrammed addresses: {fill}");
    let _ = writeln!(
        m,
        "data bits: Dn=field[bit], `/` marks an inverted bit; `-` a bit of no field"
    );
    let name_width = files.iter().map(|f| f.name.len()).max().unwrap_or(0);
    for bank in 0..banks {
        let _ = writeln!(m);
        let _ = writeln!(
            m,
            "bank {bank}: addresses 0x{:03X}..0x{:03X}",
            bank * options.depth,
            (bank + 1) * options.depth - 1
        );
        for f in files.iter().filter(|f| f.bank == bank) {
            let hi = f.bits.last().copied().unwrap_or(0);
            let lo = f.bits.first().copied().unwrap_or(0);
            let mut line = format!(
                "  chip {:02}  {:<name_width$}  word bits {hi:>2}..{lo:<2} ",
                f.chip, f.name
            );
            for (i, &b) in f.bits.iter().enumerate().rev() {
                let inv = if invert >> b & 1 == 1 { "/" } else { "" };
                let owner = match bit_owner(b) {
                    Some((field, _)) if field.width == 1 => field.name.to_string(),
                    Some((field, k)) => format!("{}[{k}]", field.name),
                    None => "-".into(),
                };
                let _ = write!(line, " D{i}={inv}{owner}");
            }
            let _ = writeln!(m, "{line}");
        }
    }
    m
}
