//! The listing: for each word in source order, its address, the word in hex (bit 95 at the
//! left, `_` every 16 bits), where it came from (`file:line`, and the macro for a macro's
//! words) and the source line; below, the word's fields as the disassembler writes them.
//! Then the table sections and the symbol table.
//!
//! ```text
//! 000  0000_0000_0000_0000_0000_0049  demo.uasm:5          start: alu=ADD src=AB
//!      = src=AB alu=ADD
//! ```

use crate::Assembly;
use isa::image::SymbolKind;
use isa::microword::WORD_BITS;
use std::fmt::Write;

/// The word in hex, grouped by 16 bits.
pub fn word_hex(w: u128) -> String {
    let digits = WORD_BITS.div_ceil(4) as usize;
    let raw = format!("{w:0digits$X}");
    let mut out = String::with_capacity(raw.len() + raw.len() / 4);
    let first = raw.len() % 4;
    for (i, c) in raw.chars().enumerate() {
        if i > 0 && (i + 4 - first) % 4 == 0 {
            out.push('_');
        }
        out.push(c);
    }
    out
}

/// The listing of a successful assembly.
pub fn listing(asm: &Assembly) -> String {
    let src = &asm.sources;
    let main = src.ids().next().map_or("", |id| src.name(id));
    let mut out = String::new();
    let _ = writeln!(out, "; uasm listing of {main}");
    let _ = writeln!(
        out,
        "; {} words; word in hex, bit {} at the left",
        asm.words.len(),
        WORD_BITS - 1
    );
    let places: Vec<String> = asm
        .words
        .iter()
        .map(|w| {
            let o = w.origin();
            let (line, _) = src.line_col(o.file, o.start);
            match &w.macro_use {
                Some((m, _)) => format!("{}:{line} ({m})", src.name(o.file)),
                None => format!("{}:{line}", src.name(o.file)),
            }
        })
        .collect();
    let place_width = places.iter().map(String::len).max().unwrap_or(0);
    let hex_width = word_hex(0).len();
    out.push('\n');
    for (w, place) in asm.words.iter().zip(&places) {
        let o = w.origin();
        let (line, _) = src.line_col(o.file, o.start);
        let text = src.line_text(o.file, line).trim();
        let _ = writeln!(
            out,
            "{:03X}  {}  {place:<place_width$}  {text}",
            w.address,
            word_hex(w.word.0)
        );
        let _ = writeln!(out, "{:3}  {:hex_width$}  = {}", "", "", w.word.decode());
    }
    for t in &asm.tables {
        let _ = writeln!(out);
        let _ = writeln!(out, "; table {}: {} words", t.number, t.words.len());
        for (i, chunk) in t.words.chunks(8).enumerate() {
            let words: Vec<String> = chunk.iter().map(|w| format!("{w:08X}")).collect();
            let _ = writeln!(out, "{:03X}  {}", i * 8, words.join(" "));
        }
    }
    if !asm.symbols.symbols.is_empty() {
        let _ = writeln!(out);
        let _ = writeln!(out, "; symbols");
        let name_width = asm
            .symbols
            .symbols
            .iter()
            .map(|s| s.name.len())
            .max()
            .unwrap_or(0);
        for s in &asm.symbols.symbols {
            let (kind, value) = match s.kind {
                SymbolKind::Label => ("label", format!("0x{:03X}", s.value)),
                SymbolKind::Local => ("local", format!("0x{:03X}", s.value)),
                SymbolKind::Constant => ("constant", s.value.to_string()),
            };
            let _ = writeln!(
                out,
                "{kind:<8}  {:<name_width$}  {value:>6}  {}",
                s.name, s.defined_at
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn word_hex_groups_by_16_bits() {
        assert_eq!(super::word_hex(0x49), "0000_0000_0000_0000_0000_0049");
    }
}
