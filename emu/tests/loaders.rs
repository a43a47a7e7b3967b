//! Property tests of the run's loaders (`emu::load`): whatever the bytes, a ROM image, a symbol
//! map, a table PROM image or a mailbox word list either loads or is refused with an error that
//! names the file, and never panics; what loads round-trips.

use emu::load::{
    LoadError, load_mailbox_words, load_rom, load_symbols, load_table, parse_word, table_to_bytes,
};
use isa::image::WORD_BYTES;
use isa::microword::MICROSTORE_WORDS;
use proptest::prelude::*;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        // Keep proptest from writing regression files into the source tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A valid image and its symbol map: the benchmark's workload.
fn valid() -> (Vec<u8>, Vec<u8>) {
    let b = emu::bench::workload();
    let bytes = b.image().to_binary();
    let json = serde_json::to_vec(&b.symbols()).expect("a map serialises");
    (bytes, json)
}

fn names_the_file(e: &LoadError, file: &str) -> bool {
    match e {
        // The slot error is about an argument, not a file.
        LoadError::TableSlot { .. } => true,
        _ => e.to_string().starts_with(&format!("{file}:")),
    }
}

proptest! {
    #![proptest_config(config(600))]

    #[test]
    fn any_bytes_are_an_image_or_a_clear_error(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        match load_rom(&bytes, "rom.bin") {
            Ok(image) => {
                prop_assert_eq!(bytes.len() % WORD_BYTES, 0);
                prop_assert_eq!(image.len(), bytes.len() / WORD_BYTES);
                prop_assert_eq!(image.to_binary(), bytes);
            }
            Err(e) => prop_assert!(names_the_file(&e, "rom.bin"), "{e}"),
        }
    }

    #[test]
    fn a_valid_image_with_bytes_changed_loads_exactly_or_is_refused(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let (mut bytes, _) = valid();
        for (at, value) in &edits {
            let i = at.index(bytes.len());
            bytes[i] = *value;
        }
        if let Some(cut) = cut {
            bytes.truncate(cut.index(bytes.len() + 1));
        }
        match load_rom(&bytes, "edited.bin") {
            Ok(image) => prop_assert_eq!(image.to_binary(), bytes),
            Err(e) => prop_assert!(names_the_file(&e, "edited.bin"), "{e}"),
        }
    }

    #[test]
    fn any_symbol_text_is_a_map_or_a_clear_error(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..4),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let (bytes, mut json) = valid();
        for (at, value) in &edits {
            let i = at.index(json.len());
            json[i] = *value;
        }
        if let Some(cut) = cut {
            json.truncate(cut.index(json.len() + 1));
        }
        let mut image = load_rom(&bytes, "rom.bin").expect("the workload loads");
        match load_symbols(&json, "rom.json", &mut image) {
            Ok(map) => {
                // What the map does not mark programmed is a hole now.
                for a in 0..image.len() {
                    let inside = map.programmed.iter().any(|&(s, e)| (s..e).contains(&a));
                    prop_assert_eq!(image.get(a).is_some(), inside);
                }
            }
            Err(e) => prop_assert!(names_the_file(&e, "rom.json"), "{e}"),
        }
    }

    #[test]
    fn symbol_maps_with_any_ranges_are_checked(
        ranges in prop::collection::vec((0usize..MICROSTORE_WORDS + 4, 0usize..MICROSTORE_WORDS + 4), 0..4),
        word_bits in prop::sample::select(vec![isa::microword::WORD_BITS, 64, 0]),
    ) {
        let (bytes, _) = valid();
        let mut image = load_rom(&bytes, "rom.bin").expect("the workload loads");
        let map = isa::image::SymbolMap { word_bits, programmed: ranges.clone(), symbols: vec![] };
        let json = serde_json::to_vec(&map).expect("a map serialises");
        let len = image.len();
        let result = load_symbols(&json, "r.json", &mut image);
        let fits = word_bits == isa::microword::WORD_BITS
            && ranges.iter().all(|&(s, e)| s <= e && e <= len);
        prop_assert_eq!(result.is_ok(), fits, "{:?}", result);
        if let Err(e) = result {
            prop_assert!(names_the_file(&e, "r.json"), "{e}");
        }
    }

    #[test]
    fn table_images_load_only_at_their_length_and_round_trip(
        words in prop::collection::vec(any::<i32>(), 0..64),
        extra in 0usize..4,
        counts in 1u32..64,
    ) {
        let mut bytes = table_to_bytes(&words);
        bytes.extend(std::iter::repeat_n(0xa5, extra));
        match load_table(&bytes, "t.tab", counts) {
            Ok(loaded) => {
                prop_assert_eq!(extra, 0);
                prop_assert_eq!(words.len(), counts as usize);
                prop_assert_eq!(loaded, words);
            }
            Err(e) => {
                prop_assert!(bytes.len() != counts as usize * 4);
                prop_assert!(names_the_file(&e, "t.tab"), "{e}");
            }
        }
    }

    #[test]
    fn any_mailbox_text_is_words_or_the_line_of_the_bad_token(text in "\\PC{0,200}") {
        match load_mailbox_words(&text, "words.txt") {
            Ok(words) => {
                let tokens = text
                    .lines()
                    .flat_map(|l| l.split('#').next().unwrap_or("").split_whitespace())
                    .count();
                prop_assert_eq!(words.len(), tokens);
            }
            Err(e) => {
                prop_assert!(names_the_file(&e, "words.txt"), "{e}");
                let LoadError::MailboxWord { line, token, .. } = e else {
                    return Err(TestCaseError::fail("a mailbox list fails only on a word"));
                };
                let text_line = text.lines().nth(line - 1).expect("the line exists");
                prop_assert!(text_line.contains(&token));
                prop_assert!(parse_word(&token).is_none());
            }
        }
    }

    #[test]
    fn mailbox_words_in_every_notation_read_back(
        words in prop::collection::vec((any::<u32>(), 0u8..4), 0..20),
        comment in "[ a-z0-9]{0,12}",
    ) {
        let mut text = String::new();
        for (i, &(w, notation)) in words.iter().enumerate() {
            let token = match notation {
                0 => w.to_string(),
                1 => format!("0x{w:x}"),
                2 => format!("0b{w:b}"),
                _ if w >= 1 << 31 => format!("-{}", w.wrapping_neg()),
                _ => format!("{w}"),
            };
            text.push_str(&token);
            text.push(if i % 3 == 2 { '\n' } else { ' ' });
        }
        text.push_str(&format!("# {comment} 0xZZ\n"));
        let loaded = load_mailbox_words(&text, "w.txt").expect("well-formed words load");
        prop_assert_eq!(loaded, words.iter().map(|&(w, _)| w).collect::<Vec<_>>());
    }
}

#[test]
fn out_of_range_words_are_refused() {
    for token in [
        "4294967296",
        "-2147483649",
        "0x1_0000_0000",
        "0b",
        "--1",
        "0x",
        "1e3",
    ] {
        assert_eq!(parse_word(token), None, "{token}");
    }
    assert_eq!(parse_word("-2147483648"), Some(0x8000_0000));
    assert_eq!(parse_word("4_294_967_295"), Some(u32::MAX));
}
