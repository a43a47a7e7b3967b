//! Intel HEX, in two layouts.
//!
//! * [`words`]: one data record per programmed word. The record address is the **word**
//!   address; the record holds the word's 12 bytes **most significant first** (bits 95..88
//!   first, bits 7..0 last), the layout FPGA memory initialisers read for a 96-bit-wide memory.
//! * [`bytes`]: the byte-wide image a PROM programmer or `objcopy -I ihex` reads. The record
//!   address is the **byte** address, word * 12 + byte, with the bytes **least significant
//!   first** within each word, exactly as in the raw binary; records hold up to
//!   [`HexOptions::record_bytes`] bytes and never cross a hole or a 64 KiB boundary.
//!
//! Both write only programmed words (holes stay holes) and end with the end-of-file record
//! `:00000001FF`. Addresses past 16 bits get type-04 extended linear address records. Hex
//! digits are upper case, lines end in `\n`.

use isa::image::{RomImage, WORD_BYTES};

/// Settings of the byte-wide layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HexOptions {
    /// Data bytes per record, 1 to 255 (16 is the usual).
    pub record_bytes: usize,
}

impl Default for HexOptions {
    fn default() -> HexOptions {
        HexOptions { record_bytes: 16 }
    }
}

fn record(out: &mut String, kind: u8, address: u16, data: &[u8]) {
    use std::fmt::Write;
    let mut sum: u8 = (data.len() as u8)
        .wrapping_add((address >> 8) as u8)
        .wrapping_add(address as u8)
        .wrapping_add(kind);
    let _ = write!(out, ":{:02X}{address:04X}{kind:02X}", data.len());
    for &b in data {
        let _ = write!(out, "{b:02X}");
        sum = sum.wrapping_add(b);
    }
    let _ = writeln!(out, "{:02X}", sum.wrapping_neg());
}

/// Emits an extended linear address record when the upper 16 bits change.
fn upper_bits(out: &mut String, upper: &mut u32, address: u32) {
    let want = address >> 16;
    if want != *upper {
        *upper = want;
        record(out, 0x04, 0, &(want as u16).to_be_bytes());
    }
}

/// Whole words: record address = word address, bytes most significant first.
pub fn words(image: &RomImage) -> String {
    let mut out = String::new();
    let mut upper = 0;
    for (address, word) in image.programmed() {
        upper_bits(&mut out, &mut upper, address as u32);
        let mut bytes = word.to_le_bytes();
        bytes.reverse();
        record(&mut out, 0x00, address as u16, &bytes);
    }
    record(&mut out, 0x01, 0, &[]);
    out
}

/// Byte-wide: byte address = word * 12 + byte, bytes as in the raw binary.
pub fn bytes(image: &RomImage, options: &HexOptions) -> String {
    let per_record = options.record_bytes.clamp(1, 255);
    let mut out = String::new();
    let mut upper = 0;
    for (start, end) in image.programmed_ranges() {
        let mut data = Vec::with_capacity((end - start) * WORD_BYTES);
        for a in start..end {
            data.extend_from_slice(&image.word_or_fill(a).to_le_bytes());
        }
        data_records(
            &mut out,
            &mut upper,
            (start * WORD_BYTES) as u32,
            &data,
            per_record,
        );
    }
    record(&mut out, 0x01, 0, &[]);
    out
}

/// Data records for `data` from byte `address`, `per_record` bytes each.
fn data_records(
    out: &mut String,
    upper: &mut u32,
    mut address: u32,
    data: &[u8],
    per_record: usize,
) {
    let mut rest = data;
    while !rest.is_empty() {
        upper_bits(out, upper, address);
        let to_boundary = 0x1_0000 - (address & 0xFFFF) as usize;
        let n = per_record.min(rest.len()).min(to_boundary);
        record(out, 0x00, address as u16, &rest[..n]);
        rest = &rest[n..];
        address += n as u32;
    }
}

/// A byte array from address 0 as Intel HEX (16-byte records), for PROM images.
pub(crate) fn byte_array(data: &[u8]) -> String {
    let mut out = String::new();
    let mut upper = 0;
    data_records(&mut out, &mut upper, 0, data, 16);
    record(&mut out, 0x01, 0, &[]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn record_checksums() {
        let mut s = String::new();
        record(&mut s, 0x01, 0, &[]);
        assert_eq!(s, ":00000001FF\n");
        s.clear();
        record(&mut s, 0x04, 0, &[0x00, 0x01]);
        assert_eq!(s, ":020000040001F9\n");
    }
}
