//! No input, however broken, makes the assembler (or the disassembler) panic: random bytes,
//! random token soup, and mutated valid programs. Bounded so it runs in seconds.

use asm::{MemorySources, Options, assemble, disasm::disassemble};
use proptest::prelude::*;
use std::path::Path;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/asm");

/// Assembles `main.uasm` (which may include `lib.uasm` and itself); every diagnostic renders,
/// and a success lists and disassembles.
fn survive(main: &[u8], lib: &[u8]) {
    let files = MemorySources::new()
        .with("main.uasm", main)
        .with("lib.uasm", lib)
        .with("dir/x.uasm", lib);
    let options = Options {
        max_macro_depth: 16,
        ..Options::default()
    };
    match assemble(&files, Path::new("main.uasm"), &options) {
        Ok(asm) => {
            let _ = asm::output::listing::listing(&asm);
            let _ = asm.warnings.render(&asm.sources, true);
            let text = disassemble(&asm.image, Some(&asm.symbols))
                .expect("an assembled image disassembles");
            let again = asm::assemble_source("d.uasm", &text, &Options::default())
                .expect("the disassembly assembles");
            assert_eq!(again.image, asm.image);
        }
        Err(e) => {
            assert!(e.diagnostics.error_count() > 0);
            let _ = e.render(false);
            let _ = e.render(true);
        }
    }
}

const SOUP: &[&str] = &[
    "alu",
    "=",
    "ADD",
    "src",
    "AB",
    "ba",
    "imm",
    "seq",
    "CJP",
    "a",
    "b",
    "nop",
    "x",
    "loop",
    ".loop",
    "g.l",
    ":",
    ",",
    "(",
    ")",
    "+",
    "-",
    "*",
    "/",
    "%",
    "<<",
    ">>",
    "&",
    "|",
    "^",
    "~",
    "$",
    "0",
    "1",
    "0x",
    "0xFFF",
    "0b2",
    "99999999999999999999",
    "-1",
    ".equ",
    ".const",
    ".reg",
    ".org",
    ".include",
    "\"lib.uasm\"",
    "\"main.uasm\"",
    "\"dir/x.uasm\"",
    "\"",
    ".macro",
    ".endm",
    ".table",
    ".data",
    ".bogus",
    "m",
    "p",
    "\n",
    "\n",
    "\n",
    " ",
    "\\",
    "\\\n",
    ";c",
    "//c",
    "@",
    "é",
    "\t",
    "4096",
    "0xFFFF_FFFF_FFFF",
    "1/0",
    "m m",
    "self",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(SOUP), 0..120).prop_map(|parts| {
        let mut s = String::new();
        for p in parts {
            s.push_str(p);
            if !p.starts_with('\n') {
                s.push(' ');
            }
        }
        s
    })
}

fn examples() -> Vec<Vec<u8>> {
    let mut v = Vec::new();
    for dir in ["ok", "err"] {
        for e in std::fs::read_dir(Path::new(DATA).join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                v.push(std::fs::read(p).unwrap());
            }
        }
    }
    v
}

#[derive(Clone, Debug)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, &'static str),
    Duplicate(usize, usize),
    Flip(usize, u8),
}

fn apply(mut text: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = text.len().max(1);
        match *e {
            Edit::Delete(at, len) => {
                let at = at % n;
                let end = (at + len % 16).min(text.len());
                if at < end {
                    text.drain(at..end);
                }
            }
            Edit::Insert(at, s) => {
                let at = (at % n).min(text.len());
                text.splice(at..at, s.bytes());
            }
            Edit::Duplicate(at, len) => {
                let at = (at % n).min(text.len());
                let end = (at + len % 200).min(text.len());
                let copy = text[at..end].to_vec();
                text.splice(at..at, copy);
            }
            Edit::Flip(at, byte) => {
                if !text.is_empty() {
                    let at = at % text.len();
                    text[at] = byte;
                }
            }
        }
    }
    text
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<usize>()).prop_map(|(a, l)| Edit::Delete(a, l)),
        (any::<usize>(), prop::sample::select(SOUP)).prop_map(|(a, s)| Edit::Insert(a, s)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, l)| Edit::Duplicate(a, l)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Edit::Flip(a, b)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_bytes_do_not_panic(main in prop::collection::vec(any::<u8>(), 0..400), lib in prop::collection::vec(any::<u8>(), 0..100)) {
        survive(&main, &lib);
    }

    #[test]
    fn token_soup_does_not_panic(main in soup(), lib in soup()) {
        survive(main.as_bytes(), lib.as_bytes());
    }

    #[test]
    fn mutated_programs_do_not_panic(pick in any::<prop::sample::Index>(), edits in prop::collection::vec(edit(), 1..8)) {
        let all = examples();
        let base = pick.get(&all).clone();
        survive(&apply(base.clone(), &edits), &base);
    }

    #[test]
    fn random_images_do_not_panic_the_disassembler(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        if let Ok(image) = isa::image::RomImage::from_binary(&bytes) {
            let text = disassemble(&image, None).expect("a checked image disassembles");
            let again = asm::assemble_source("d.uasm", &text, &Options::default()).expect("its disassembly assembles");
            prop_assert_eq!(again.image, image);
        }
    }
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let deep = format!("imm={}1{}\n", "(".repeat(5000), ")".repeat(5000));
    survive(deep.as_bytes(), b"");
    let long = format!("imm={}\n", vec!["1"; 5000].join("+"));
    survive(long.as_bytes(), b"");
    let mut chain = String::new();
    for i in 0..2000 {
        chain.push_str(&format!(".equ C{i}, C{} + 1\n", i + 1));
    }
    chain.push_str(".equ C2000, 0\nimm=C0\n");
    survive(chain.as_bytes(), b"");
    let mut macros = String::new();
    for i in 0..100 {
        macros.push_str(&format!(".macro m{i}\n m{}\n.endm\n", i + 1));
    }
    macros.push_str(".macro m100\n nop\n.endm\n m0\n");
    survive(macros.as_bytes(), b"");
}

#[test]
fn odd_options_are_errors_not_panics() {
    let files = MemorySources::new().with("m.uasm", "nop\n.org 1\nnop\n");
    for words in [0, 1, 2] {
        let options = Options {
            microstore_words: words,
            max_macro_depth: 0,
        };
        let r = assemble(&files, Path::new("m.uasm"), &options);
        assert_eq!(r.is_ok(), words == 2, "{words} words");
    }
}
