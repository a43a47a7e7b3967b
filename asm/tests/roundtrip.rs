//! assemble -> disassemble -> assemble gives the identical image: on the examples, on
//! generated programs (random words, labels, jumps, `.org` gaps), with and without the
//! symbol map; and the disassembly format of `isa::microword::Decoded` reads back.

use asm::{MemorySources, Options, assemble, disasm::disassemble, output};
use isa::image::RomImage;
use isa::microword::{FIELDS, Microword, Values};
use proptest::prelude::*;
use std::path::Path;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/asm");

fn assemble_text(text: &str) -> asm::Assembly {
    let files = MemorySources::new().with("t.uasm", text);
    assemble(&files, Path::new("t.uasm"), &Options::default())
        .unwrap_or_else(|e| panic!("{}\n--- source\n{text}", e.render(false)))
}

/// The image as the emulator would load it: from the raw binary, restricted to the map's
/// programmed ranges.
fn reloaded(asm: &asm::Assembly) -> RomImage {
    let mut image = RomImage::from_binary(&output::binary(&asm.image)).unwrap();
    image.restrict_to(&asm.symbols.programmed);
    image
}

fn check_round_trip(asm: &asm::Assembly) {
    // With the symbol map: labels, constants, `.org` for the holes.
    let text = disassemble(&asm.image, Some(&asm.symbols)).unwrap();
    let again = assemble_text(&text);
    assert_eq!(again.image, asm.image, "with symbols:\n{text}");
    assert_eq!(reloaded(&again), reloaded(asm));
    let labels = |m: &isa::image::SymbolMap| {
        m.labels()
            .into_iter()
            .map(|(a, n)| (a, n.to_string()))
            .collect::<Vec<_>>()
    };
    assert_eq!(labels(&again.symbols), labels(&asm.symbols));
    // From the raw binary alone: every word up to the last counts as programmed.
    let raw = RomImage::from_binary(&output::binary(&asm.image)).unwrap();
    let text = disassemble(&raw, None).unwrap();
    assert_eq!(assemble_text(&text).image, raw, "without symbols:\n{text}");
}

#[test]
fn the_examples_round_trip() {
    let mut files = MemorySources::new();
    let mut names = Vec::new();
    for dir in ["ok", "ok/inc"] {
        for e in std::fs::read_dir(Path::new(DATA).join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                let rel = format!("{dir}/{}", p.file_name().unwrap().to_string_lossy());
                files.insert(&rel, std::fs::read(&p).unwrap());
                if dir == "ok" {
                    names.push(rel);
                }
            }
        }
    }
    assert!(names.len() >= 5);
    for n in names {
        let asm = assemble(&files, Path::new(&n), &Options::default())
            .unwrap_or_else(|e| panic!("{}", e.render(false)));
        check_round_trip(&asm);
    }
}

/// A value for a field, as source text: a name, or a number in some radix.
fn value_text(field: usize, pick: u64, radix: u8) -> String {
    let f = &FIELDS[field];
    match f.values {
        Values::Names(names) => names[(pick % names.len() as u64) as usize].to_string(),
        Values::Unsigned | Values::Integer => {
            let v = pick % (f.value_mask() + 1);
            match radix % 4 {
                0 => format!("{v}"),
                1 => format!("0x{v:X}"),
                2 => format!("0b{v:b}"),
                _ if f.values == Values::Integer && v > f.value_mask() / 2 => {
                    format!("-{}", (f.value_mask() + 1) - v)
                }
                _ => format!("0o{v:o}"),
            }
        }
    }
}

#[derive(Clone, Debug)]
struct Statement {
    label: Option<bool>,
    fields: Vec<(usize, u64, u8)>,
    jump: Option<usize>,
    gap: u8,
}

fn statement() -> impl Strategy<Value = Statement> {
    (
        prop::option::of(any::<bool>()),
        prop::collection::vec((0..FIELDS.len(), any::<u64>(), any::<u8>()), 0..8),
        prop::option::of(0usize..64),
        any::<u8>(),
    )
        .prop_map(|(label, fields, jump, gap)| Statement {
            label,
            fields,
            jump,
            gap,
        })
}

/// A program text from statements: global labels `g{k}`, local labels `.l{k}`, jumps to
/// global labels (forward or backward), and an occasional `.org` gap.
fn program_text(stmts: &[Statement]) -> String {
    let globals: usize = stmts.iter().filter(|s| s.label == Some(true)).count();
    let mut text = String::new();
    let mut g = 0;
    let mut address = 0u32;
    for (i, s) in stmts.iter().enumerate() {
        if s.gap < 8 {
            address += u32::from(s.gap) + 1;
            text.push_str(&format!(".org {address}\n"));
        }
        match s.label {
            Some(true) => {
                text.push_str(&format!("g{g}: "));
                g += 1;
            }
            Some(false) if g > 0 => text.push_str(&format!(".l{i}: ")),
            _ => {}
        }
        let mut seen = std::collections::HashSet::new();
        let mut items = Vec::new();
        for &(f, pick, radix) in &s.fields {
            if FIELDS[f].name == "ba" && s.jump.is_some() || !seen.insert(f) {
                continue;
            }
            items.push(format!("{}={}", FIELDS[f].name, value_text(f, pick, radix)));
        }
        if let (Some(j), true) = (s.jump, globals > 0) {
            if isa::microword::field_named("ba").is_some() {
                items.push(format!("ba=g{}", j % globals));
            }
        }
        if items.is_empty() {
            items.push("nop".into());
        }
        text.push_str(&items.join(" "));
        text.push('\n');
        address += 1;
    }
    text
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn generated_programs_round_trip(stmts in prop::collection::vec(statement(), 1..60)) {
        let asm = assemble_text(&program_text(&stmts));
        check_round_trip(&asm);
    }

    /// Any word built through the table disassembles (Decoded's Display) to text that
    /// assembles back to the same word.
    #[test]
    fn decoded_display_reads_back(codes in prop::collection::vec(any::<u64>(), FIELDS.len())) {
        let mut w = Microword::default_word();
        for (f, c) in FIELDS.iter().zip(&codes) {
            let code = match f.values {
                Values::Names(n) => c % n.len() as u64,
                _ => c % (f.value_mask() + 1),
            };
            w = w.with(f.id, code).unwrap();
        }
        let text = w.decode().to_string();
        let asm = assemble_text(&text);
        prop_assert_eq!(asm.image.get(0), Some(w), "{}", text);
    }
}
