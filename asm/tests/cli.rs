//! The `uasm` binary: exit codes (0 ok, 1 input errors, 2 usage, 3 output errors), no output
//! written on an error, `--format all`, disassembly, `fields`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/asm");

fn uasm(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uasm"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("uasm runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uasm-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn help_shows_an_example_and_the_exit_codes() {
    let out = uasm(&["assemble", "--help"], Path::new(DATA));
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Examples:") && text.contains("uasm assemble microcode/main.uasm"),
        "{text}"
    );
    assert!(
        text.contains("Exit status:") && text.contains("3  an output file could not be written"),
        "{text}"
    );
}

#[test]
fn usage_errors_exit_2() {
    let dir = Path::new(DATA);
    assert_eq!(uasm(&["assemble"], dir).status.code(), Some(2));
    assert_eq!(uasm(&["frobnicate"], dir).status.code(), Some(2));
    assert_eq!(
        uasm(&["assemble", "ok/basic.uasm", "--prom-width", "5"], dir)
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        uasm(&["assemble", "ok/basic.uasm", "--format", "elf"], dir)
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        uasm(&["assemble", "ok/basic.uasm", "--prom-order", "1,2,x"], dir)
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn a_good_source_writes_every_output() {
    let dir = scratch("all");
    let src = Path::new(DATA).join("ok/table.uasm");
    let out = uasm(
        &[
            "assemble",
            src.to_str().unwrap(),
            "-o",
            "prog",
            "--format",
            "all",
            "--listing",
            "prog.lst",
            "--symbols",
            "prog.json",
        ],
        &dir,
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let names = files_in(&dir);
    for want in [
        "prog.bin",
        "prog.hex",
        "prog.bytes.hex",
        "prog.memh",
        "prog.memb",
        "prog.proms.txt",
        "prog.bank0.chip00.bin",
        "prog.bank0.chip11.bin",
        "prog.table01.bin",
        "prog.table02.bin",
        "prog.lst",
        "prog.json",
    ] {
        assert!(
            names.contains(&want.to_string()),
            "{want} missing from {names:?}"
        );
    }
    assert!(
        !names.iter().any(|n| n.contains("uasm-tmp")),
        "temporary files left: {names:?}"
    );
    let lib = asm::assemble(&asm::FileSystem, &src, &asm::Options::default()).unwrap();
    assert_eq!(
        std::fs::read(dir.join("prog.bin")).unwrap(),
        asm::output::binary(&lib.image)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_exit_1_and_write_nothing() {
    let dir = scratch("err");
    std::fs::write(dir.join("old.bin"), b"previous build").unwrap();
    let src = Path::new(DATA).join("err/many_errors.uasm");
    let out = uasm(
        &[
            "assemble",
            src.to_str().unwrap(),
            "-o",
            "old.bin",
            "--listing",
            "new.lst",
            "--color",
            "never",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("error[E0006]: unknown field `alx`") && err.contains("no output written"),
        "{err}"
    );
    assert_eq!(files_in(&dir), vec!["old.bin".to_string()]);
    assert_eq!(
        std::fs::read(dir.join("old.bin")).unwrap(),
        b"previous build"
    );
    let missing = uasm(&["assemble", "no_such.uasm", "-o", "x.bin"], &dir);
    assert_eq!(missing.status.code(), Some(1));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_output_exits_3_and_leaves_nothing() {
    let dir = scratch("io");
    let src = Path::new(DATA).join("ok/basic.uasm");
    let out = uasm(
        &[
            "assemble",
            src.to_str().unwrap(),
            "-o",
            "good.bin",
            "--listing",
            "no/such/dir/x.lst",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write `no/such/dir/x.lst`"));
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn disassembly_assembles_back_and_fields_lists_the_table() {
    let dir = scratch("dis");
    let src = Path::new(DATA).join("ok/org.uasm");
    let s = src.to_str().unwrap();
    assert_eq!(
        uasm(&["assemble", s, "-o", "p.bin", "--symbols", "p.json"], &dir)
            .status
            .code(),
        Some(0)
    );
    let out = uasm(
        &[
            "disassemble",
            "p.bin",
            "--symbols",
            "p.json",
            "-o",
            "p.dis.uasm",
        ],
        &dir,
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        uasm(&["assemble", "p.dis.uasm", "-o", "q.bin"], &dir)
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        std::fs::read(dir.join("p.bin")).unwrap(),
        std::fs::read(dir.join("q.bin")).unwrap()
    );
    std::fs::write(dir.join("bad.bin"), b"12345").unwrap();
    assert_eq!(
        uasm(&["disassemble", "bad.bin"], &dir).status.code(),
        Some(1)
    );
    let fields = uasm(&["fields"], &dir);
    let text = String::from_utf8_lossy(&fields.stdout);
    for f in isa::microword::FIELDS {
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().nth(1) == Some(f.name)),
            "{} missing:\n{text}",
            f.name
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
