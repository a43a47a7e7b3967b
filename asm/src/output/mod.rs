//! Writers: pure functions from the one [`RomImage`] (the listing also reads the
//! [`Assembly`](crate::Assembly)) to the bytes or text of an output file. None touches the disk.
//!
//! | format | function | content |
//! |---|---|---|
//! | raw binary | [`binary`] | `isa::image`'s format: word 0 first, 12 bytes a word, least significant byte first, holes hold the fill word |
//! | Intel HEX, words | [`ihex::words`] | one record a word: address = word address, 12 data bytes, most significant first |
//! | Intel HEX, bytes | [`ihex::bytes`] | byte address = word * 12 + byte, bytes as in the raw binary |
//! | `$readmemh` / `$readmemb` | [`readmem::hex`], [`readmem::bin`] | one 96-bit word a line, `@addr` before each programmed range |
//! | PROM split | [`prom::split`] | one image per byte- or nibble-wide PROM, and a manifest |
//! | listing | [`listing::listing`] | address, word, fields, source line with file:line; symbols |
//! | symbol map | [`symbol_map_json`] | `isa::image::SymbolMap` as JSON |
//! | table image | [`table_binary`] | a `.table` section's 32-bit words, least significant byte first |

pub mod ihex;
pub mod listing;
pub mod prom;
pub mod readmem;

use crate::TableImage;
use isa::image::{RomImage, SymbolMap};
use isa::microword::FIELDS;

/// The raw binary image (the format `isa::image` defines and the emulator loads).
pub fn binary(image: &RomImage) -> Vec<u8> {
    image.to_binary()
}

/// The symbol map as pretty-printed JSON, ending in a newline.
pub fn symbol_map_json(map: &SymbolMap) -> String {
    let mut s =
        serde_json::to_string_pretty(map).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}

/// A table section's words, 4 bytes each, least significant byte first.
pub fn table_binary(table: &TableImage) -> Vec<u8> {
    table.words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// The microword table as text (what `uasm fields` prints): bits, name, default, values,
/// meaning, one field a line, in bit order.
pub fn field_table() -> String {
    let rows: Vec<[String; 5]> = FIELDS
        .iter()
        .map(|f| {
            let bits = f.bits_text();
            let values = f.values_text();
            let low = if f.active_low {
                " (pin active low)"
            } else {
                ""
            };
            [
                bits,
                f.name.to_string(),
                f.format_value(f.default),
                values,
                format!("{}{low}", f.meaning),
            ]
        })
        .collect();
    let header = ["bits", "field", "default", "values", "meaning"];
    let mut widths = header.map(str::len);
    for r in &rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.len());
        }
    }
    let mut out = String::new();
    let mut line = |cells: [&str; 5]| {
        let mut l = String::new();
        for (i, c) in cells.iter().enumerate() {
            if i == 4 {
                l.push_str(c);
            } else {
                l.push_str(&format!("{c:<w$}  ", w = widths[i]));
            }
        }
        out.push_str(l.trim_end());
        out.push('\n');
    };
    line(header);
    for r in &rows {
        line([&r[0], &r[1], &r[2], &r[3], &r[4]]);
    }
    out
}
