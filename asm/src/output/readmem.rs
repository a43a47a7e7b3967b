//! Verilog memory files for `$readmemh` and `$readmemb`.
//!
//! One word a line, bit 95 first (the leftmost digit), 24 hex or 96 binary digits. Before each
//! programmed range an `@addr` line gives its word address in hex, so holes are skipped and a
//! simulator leaves them at its initial value. The file starts with one `//` comment line.
//! Load it into `reg [95:0] rom [0:4095]` with `$readmemh("prog.memh", rom);`.

use isa::image::RomImage;
use isa::microword::WORD_BITS;
use std::fmt::Write;

fn memory_file(image: &RomImage, radix_name: &str, digit: impl Fn(&mut String, u128)) -> String {
    let mut out = format!(
        "// uasm: {WORD_BITS}-bit words, {radix_name}, most significant digit first; @addr = word address (hex)\n"
    );
    for (start, end) in image.programmed_ranges() {
        let _ = writeln!(out, "@{start:03x}");
        for a in start..end {
            digit(&mut out, image.word_or_fill(a).0);
            out.push('\n');
        }
    }
    out
}

/// For `$readmemh`.
pub fn hex(image: &RomImage) -> String {
    let digits = WORD_BITS.div_ceil(4) as usize;
    memory_file(image, "hex", |out, w| {
        let _ = write!(out, "{w:0digits$x}");
    })
}

/// For `$readmemb`.
pub fn bin(image: &RomImage) -> String {
    let digits = WORD_BITS as usize;
    memory_file(image, "binary", |out, w| {
        let _ = write!(out, "{w:0digits$b}");
    })
}
