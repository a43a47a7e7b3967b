//! The disassembler: a [`RomImage`] (and optionally its symbol map) back to `.uasm` source
//! that assembles to the identical image.
//!
//! Each programmed word becomes one statement of the fields that differ from their defaults,
//! as `isa::microword::Decoded`'s `Display` writes them (`nop` for the all-defaults word).
//! `.org` starts every run of words after a hole. With a symbol map, its labels are written
//! where they stand (a local label as `.name:` in its global's scope), its constants as
//! `.equ` lines, and a `ba=` value that is a label's address as the label's name.

use isa::image::{RomImage, Symbol, SymbolKind, SymbolMap};
use isa::microword::{FIELDS, FieldError, Microword, field_named};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;

/// The field whose value is written as a label name when a label has that address.
const ADDRESS_FIELD: &str = "ba";

/// An image that cannot be disassembled.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DisasmError {
    /// A word with a code that no value of its field has.
    #[error("word 0x{address:03X}: {problem}")]
    BadWord {
        /// Its address.
        address: usize,
        /// What is wrong.
        problem: FieldError,
    },
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

/// A label name the assembler reads back: `name`, or `global.local`.
fn usable(s: &Symbol) -> bool {
    match s.kind {
        SymbolKind::Label | SymbolKind::Constant => is_ident(s.name.as_str()),
        SymbolKind::Local => s
            .name
            .split_once('.')
            .is_some_and(|(g, l)| is_ident(g) && is_ident(l)),
    }
}

/// The source text of an image.
pub fn disassemble(image: &RomImage, symbols: Option<&SymbolMap>) -> Result<String, DisasmError> {
    for (address, w) in image.programmed() {
        w.check()
            .map_err(|problem| DisasmError::BadWord { address, problem })?;
    }
    let mut labels: BTreeMap<usize, Vec<&Symbol>> = BTreeMap::new();
    let mut constants: Vec<&Symbol> = Vec::new();
    for s in symbols
        .map(|m| m.symbols.as_slice())
        .unwrap_or(&[])
        .iter()
        .filter(|s| usable(s))
    {
        match s.kind {
            SymbolKind::Constant => constants.push(s),
            _ if s.value >= 0 => labels.entry(s.value as usize).or_default().push(s),
            _ => {}
        }
    }
    for v in labels.values_mut() {
        // Globals first, so that locals after them are in their scope.
        v.sort_by_key(|s| s.kind != SymbolKind::Label);
    }
    let label_names: BTreeSet<&str> = labels.values().flatten().map(|s| s.name.as_str()).collect();
    constants.retain(|c| !label_names.contains(c.name.as_str()));

    let mut out = String::new();
    let _ = writeln!(out, "; disassembled by uasm");
    for c in &constants {
        let _ = writeln!(out, ".equ {}, {}", c.name, c.value);
    }
    let addresses: BTreeSet<usize> = image
        .programmed()
        .map(|(a, _)| a)
        .chain(labels.keys().copied())
        .collect();
    let address_field = field_named(ADDRESS_FIELD);
    let mut here = 0usize;
    let mut scope: Option<String> = None;
    for a in addresses {
        if a != here {
            let _ = writeln!(out, ".org 0x{a:03X}");
            here = a;
        }
        for s in labels.get(&a).into_iter().flatten() {
            match s.kind {
                SymbolKind::Local => {
                    let (g, l) = s.name.split_once('.').unwrap_or(("", &s.name));
                    if scope.as_deref() == Some(g) {
                        let _ = writeln!(out, ".{l}:");
                    } else {
                        let _ = writeln!(out, "{}:", s.name);
                    }
                }
                _ => {
                    let _ = writeln!(out, "{}:", s.name);
                    scope = Some(s.name.clone());
                }
            }
        }
        if let Some(w) = image.get(a) {
            let _ = writeln!(
                out,
                "    {}",
                statement(w, address_field.map(|f| f.id), &labels, scope.as_deref())
            );
            here += 1;
        }
    }
    Ok(out)
}

/// One word as items: the fields that differ from their defaults, in table order.
fn statement(
    w: Microword,
    address_field: Option<isa::microword::FieldId>,
    labels: &BTreeMap<usize, Vec<&Symbol>>,
    scope: Option<&str>,
) -> String {
    let mut items = Vec::new();
    for f in FIELDS {
        let raw = w.get(f.id);
        if raw == f.default {
            continue;
        }
        let label = (Some(f.id) == address_field)
            .then(|| labels.get(&(raw as usize)).and_then(|v| v.first()))
            .flatten()
            .map(|s| match s.name.split_once('.') {
                Some((g, l)) if s.kind == SymbolKind::Local && scope == Some(g) => format!(".{l}"),
                _ => s.name.clone(),
            });
        items.push(format!(
            "{}={}",
            f.name,
            label.unwrap_or_else(|| f.format_value(raw))
        ));
    }
    if items.is_empty() {
        "nop".to_string()
    } else {
        items.join(" ")
    }
}
