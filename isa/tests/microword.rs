//! The microword table checks itself, round-trips every value, and keeps its document fresh.

use isa::microword::{FIELDS, Microword, Values, WORD_BITS, field, reference_markdown};
use proptest::prelude::*;

#[test]
fn fields_cover_the_word_without_overlap() {
    let mut owner = vec![None::<&str>; WORD_BITS as usize];
    for f in FIELDS {
        assert!(f.width > 0, "{} has no bits", f.name);
        assert!(f.msb() < WORD_BITS, "{} ends past the word", f.name);
        for bit in f.lsb..=f.msb() {
            if let Some(other) = owner[bit as usize] {
                panic!("bit {bit} belongs to both {other} and {}", f.name);
            }
            owner[bit as usize] = Some(f.name);
        }
    }
    let free: Vec<usize> = (0..WORD_BITS as usize)
        .filter(|&b| owner[b].is_none())
        .collect();
    assert!(free.is_empty(), "bits not in any field: {free:?}");
}

#[test]
fn table_rows_are_in_bit_order_and_ids_match_rows() {
    for (i, f) in FIELDS.iter().enumerate() {
        assert_eq!(f.id as usize, i, "{} is not in its row", f.name);
        if i > 0 {
            assert_eq!(
                FIELDS[i - 1].msb() + 1,
                f.lsb,
                "{} does not follow its neighbour",
                f.name
            );
        }
    }
}

#[test]
fn names_are_unique_and_every_value_and_default_fits() {
    for (i, f) in FIELDS.iter().enumerate() {
        assert!(
            FIELDS[..i]
                .iter()
                .all(|g| !g.name.eq_ignore_ascii_case(f.name)),
            "{} twice",
            f.name
        );
        assert!(f.accepts(f.default), "default of {} does not fit", f.name);
        if let Values::Names(names) = f.values {
            assert!(
                names.len() as u64 <= f.value_mask() + 1,
                "{} has more names than codes",
                f.name
            );
            for (j, n) in names.iter().enumerate() {
                assert!(
                    names[..j].iter().all(|m| !m.eq_ignore_ascii_case(n)),
                    "{}: {n} twice",
                    f.name
                );
            }
        }
    }
}

#[test]
fn every_value_of_every_field_round_trips() {
    for f in FIELDS {
        let codes: Vec<u64> = match f.values {
            Values::Names(names) => (0..names.len() as u64).collect(),
            _ if f.width <= 16 => (0..=f.value_mask()).collect(),
            _ => vec![0, 1, f.value_mask()],
        };
        for code in codes {
            let w = Microword::default_word().with(f.id, code).unwrap();
            assert_eq!(w.get(f.id), code, "{}={code}", f.name);
            let d = w.decode();
            assert_eq!(d.raw(f.id), code, "{}={code} decode", f.name);
            assert_eq!(d.encode(), w, "{}={code} re-encode", f.name);
            for g in FIELDS.iter().filter(|g| g.id != f.id) {
                assert_eq!(
                    w.get(g.id),
                    g.default,
                    "setting {} disturbed {}",
                    f.name,
                    g.name
                );
            }
            // The disassembly names the value the way a source would.
            let text = d.to_string();
            if code != f.default {
                assert!(
                    text.contains(&format!("{}={}", f.name, f.format_value(code))),
                    "{text}"
                );
            }
        }
        let past = f.value_mask() + 1;
        if f.width < 64 {
            assert!(
                Microword::default_word().with(f.id, past).is_err(),
                "{} took {past}",
                f.name
            );
        }
    }
}

#[test]
fn named_and_numbered_values_parse_back() {
    let imm = field(isa::microword::FieldId::Imm);
    assert_eq!(imm.code_of_number(-1), Some(0xFFFF));
    assert_eq!(imm.code_of_number(-32768), Some(0x8000));
    assert_eq!(imm.code_of_number(-32769), None);
    assert_eq!(imm.code_of_number(65535), Some(0xFFFF));
    assert_eq!(imm.code_of_number(65536), None);
    let ba = field(isa::microword::FieldId::Ba);
    assert_eq!(ba.code_of_number(-1), None);
    assert_eq!(ba.code_of_number(4095), Some(4095));
    let src = field(isa::microword::FieldId::Src);
    assert_eq!(src.code_of("dz"), Some(7));
    assert_eq!(src.code_of("XX"), None);
}

#[test]
fn default_word_disassembles_as_nop() {
    assert_eq!(Microword::default_word().decode().to_string(), "nop");
    assert!(Microword::default_word().check().is_ok());
}

#[test]
fn generated_document_is_fresh() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/microword.md");
    let on_disk = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        on_disk == reference_markdown(),
        "docs/microword.md is stale: run `cargo run -p isa --bin isa-doc` and commit it"
    );
}

proptest! {
    #[test]
    fn decoding_any_word_never_panics(raw in any::<u128>()) {
        let w = Microword(raw);
        let d = w.decode();
        let _ = d.to_string();
        let ok = w.check().is_ok();
        // A word that checks clean survives a decode/encode round trip.
        if ok {
            prop_assert_eq!(d.encode(), w);
        }
    }
}
