//! The example sources in `tests/data/asm`: every `ok/*.uasm` assembles without errors and
//! its listing is snapshotted; every `err/*.uasm` fails with at least one error and its
//! rendered diagnostics (no colour) are snapshotted.

use asm::{MemorySources, Options, assemble, output};
use std::path::{Path, PathBuf};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/asm");

/// Every file under the data folder, in memory, keyed by its path relative to the folder (so
/// diagnostics show `err/x.uasm`, whatever the checkout's location).
fn data_files() -> MemorySources {
    fn walk(dir: &Path, base: &Path, out: &mut MemorySources) {
        for entry in std::fs::read_dir(dir).expect("the data folder") {
            let path = entry.expect("a data file").path();
            if path.is_dir() {
                walk(&path, base, out);
            } else {
                let rel = path.strip_prefix(base).expect("under the data folder");
                out.insert(rel, std::fs::read(&path).expect("readable"));
            }
        }
    }
    let mut m = MemorySources::new();
    walk(Path::new(DATA), Path::new(DATA), &mut m);
    m
}

fn relative(path: &Path) -> PathBuf {
    let base = Path::new(DATA).canonicalize().expect("the data folder");
    path.strip_prefix(&base).expect("a data file").to_path_buf()
}

#[test]
fn ok_examples_assemble_and_list() {
    let files = data_files();
    insta::glob!(DATA, "ok/*.uasm", |path| {
        let rel = relative(path);
        let asm = match assemble(&files, &rel, &Options::default()) {
            Ok(a) => a,
            Err(e) => panic!("{} should assemble:\n{}", rel.display(), e.render(false)),
        };
        let mut text = output::listing::listing(&asm);
        if !asm.warnings.is_empty() {
            text.push_str("\n; warnings\n");
            text.push_str(&asm.warnings.render(&asm.sources, false));
        }
        insta::assert_snapshot!(text);
    });
}

#[test]
fn err_examples_report_errors() {
    let files = data_files();
    insta::glob!(DATA, "err/*.uasm", |path| {
        let rel = relative(path);
        let e = match assemble(&files, &rel, &Options::default()) {
            Ok(_) => panic!("{} should not assemble", rel.display()),
            Err(e) => e,
        };
        assert!(
            e.diagnostics.error_count() >= 1,
            "{} produced no error",
            rel.display()
        );
        for d in e.diagnostics.iter() {
            assert!(
                d.primary_span().is_some(),
                "{}: every diagnostic points at the source: {}",
                rel.display(),
                d.message
            );
        }
        insta::assert_snapshot!(format!("{}\n{e}\n", e.render(false)));
    });
}

#[test]
fn errors_from_every_pass_are_reported_together() {
    let files = data_files();
    let e = assemble(
        &files,
        Path::new("err/many_errors.uasm"),
        &Options::default(),
    )
    .unwrap_err();
    let kinds: Vec<_> = e.diagnostics.iter().map(|d| d.kind).collect();
    for k in [
        asm::ErrorKind::UnknownField,
        asm::ErrorKind::UndefinedSymbol,
        asm::ErrorKind::DivisionByZero,
        asm::ErrorKind::OverlappingWords,
        asm::ErrorKind::ValueOutOfRange,
    ] {
        assert!(kinds.contains(&k), "{k:?} missing from {kinds:?}");
    }
}

#[test]
fn a_missing_main_file_is_an_error_not_a_panic() {
    let e = assemble(
        &MemorySources::new(),
        Path::new("nope.uasm"),
        &Options::default(),
    )
    .unwrap_err();
    assert_eq!(e.diagnostics.error_count(), 1);
    assert!(e.render(false).contains("cannot read `nope.uasm`"));
}
