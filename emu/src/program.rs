//! The microprogram as the emulator holds it: the image decoded once, through `isa`'s table, with
//! the symbol map's labels and the text the traces print.

use isa::image::{RomImage, SymbolKind, SymbolMap};
use isa::microword::{Decoded, MICROSTORE_WORDS};

/// A loaded microprogram: every programmed word decoded once, and the names of its addresses.
///
/// Built from a [`RomImage`] (and optionally a [`SymbolMap`]); independent of the machine's
/// configuration, so one program can be run on several machines.
#[derive(Clone, Debug)]
pub struct Program {
    image: RomImage,
    /// Per address: the decoded word, `None` where nothing is programmed.
    decoded: Vec<Option<Decoded>>,
    /// Per address: the disassembly (`Decoded`'s Display), empty where unprogrammed.
    text: Vec<String>,
    /// Per address: `label+offset`, or `-` without a label at or below it.
    place: Vec<String>,
    /// Global labels, ascending by address.
    globals: Vec<(u16, String)>,
    /// Every label (global and local), for breakpoints by name.
    symbols: Option<SymbolMap>,
}

impl Program {
    /// Decodes `image`. With `symbols`, the labels name addresses in traces and reports; the
    /// caller restricts the image to the map's programmed ranges beforehand (see
    /// [`crate::load::load_symbols`]).
    pub fn new(image: RomImage, symbols: Option<SymbolMap>) -> Program {
        let mut decoded = vec![None; MICROSTORE_WORDS];
        let mut text = vec![String::new(); MICROSTORE_WORDS];
        for (address, word) in image.programmed() {
            let d = word.decode();
            text[address] = d.to_string();
            decoded[address] = Some(d);
        }
        let mut globals: Vec<(u16, String)> = symbols
            .iter()
            .flat_map(|m| m.symbols.iter())
            .filter(|s| s.kind == SymbolKind::Label)
            .filter(|s| (0..MICROSTORE_WORDS as i64).contains(&s.value))
            .map(|s| (s.value as u16, s.name.clone()))
            .collect();
        globals.sort();
        let place = (0..MICROSTORE_WORDS)
            .map(|a| describe(&globals, a as u16))
            .collect();
        Program {
            image,
            decoded,
            text,
            place,
            globals,
            symbols,
        }
    }

    /// The image as loaded.
    pub fn image(&self) -> &RomImage {
        &self.image
    }

    /// The decoded word at `address`, if programmed.
    #[inline]
    pub fn word(&self, address: u16) -> Option<&Decoded> {
        self.decoded
            .get(usize::from(address))
            .and_then(Option::as_ref)
    }

    /// Whether `address` is programmed.
    #[inline]
    pub fn is_programmed(&self, address: u16) -> bool {
        self.word(address).is_some()
    }

    /// The disassembly of the word at `address` (empty when unprogrammed).
    #[inline]
    pub fn text(&self, address: u16) -> &str {
        self.text
            .get(usize::from(address))
            .map_or("", String::as_str)
    }

    /// `label+offset` for `address` (the nearest global label at or below it), or `-`.
    #[inline]
    pub fn place(&self, address: u16) -> &str {
        self.place
            .get(usize::from(address))
            .map_or("-", String::as_str)
    }

    /// The global labels, ascending by address.
    pub fn global_labels(&self) -> &[(u16, String)] {
        &self.globals
    }

    /// The symbol map, if one was loaded.
    pub fn symbols(&self) -> Option<&SymbolMap> {
        self.symbols.as_ref()
    }

    /// The address of a label (global or local, as the symbol map spells it).
    pub fn address_of(&self, label: &str) -> Option<u16> {
        let a = self.symbols.as_ref()?.address_of(label)?;
        u16::try_from(a)
            .ok()
            .filter(|&a| usize::from(a) < MICROSTORE_WORDS)
    }

    /// The address range `[start, end)` of the region of a global label: from the label to the
    /// next global label, or to the end of the image for the last one.
    pub fn region_of(&self, label: &str) -> Option<(u16, u16)> {
        let i = self.globals.iter().position(|(_, n)| n == label)?;
        Some((self.globals[i].0, self.region_end(i)))
    }

    /// The end of global label `i`'s region.
    pub(crate) fn region_end(&self, i: usize) -> u16 {
        match self.globals.get(i + 1) {
            Some(&(next, _)) => next,
            None => (self.image.len() as u16).max(self.globals[i].0 + 1),
        }
    }
}

/// `label+offset` from the sorted global labels.
fn describe(globals: &[(u16, String)], address: u16) -> String {
    let i = globals.partition_point(|(a, _)| *a <= address);
    match i.checked_sub(1).map(|i| &globals[i]) {
        Some((a, name)) if *a == address => name.clone(),
        Some((a, name)) => format!("{name}+{}", address - a),
        None => "-".to_string(),
    }
}
