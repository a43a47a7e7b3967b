//! `ubound`: its output and its exit codes (0 a bound, 1 no bound, 2 bad usage or input).

mod support;

use isa::am2910::Instruction::*;
use isa::microword::Condition::{TICK, Z};
use std::path::PathBuf;
use std::process::{Command, Output};
use support::Program;

/// top: a word; wait: wait for the tick; iter: a dispatch and a counter loop; back to top.
fn main_loop() -> Program {
    let mut p = Program::new();
    p.label("top").op(CONT);
    p.label("wait").op(CJP).unless(TICK).to("wait");
    p.label("iter").op(JMAP);
    p.label("short").op(CJP).to("loop");
    p.label("long").conts(3);
    p.label("loop").op(LDCT).ba(4);
    p.label("body").op(CONT);
    p.op(RPCT).to("body");
    p.op(CJP).when(Z).to("top");
    p.label("retry").op(CONT);
    p.label("retry.back_max2").op(CJP).when(Z).to("retry");
    p.op(CJP).to("top");
    p
}

/// Writes the image and the symbol map of `p` under a directory of its own.
fn files(name: &str, p: &Program) -> (PathBuf, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("ubound")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let (image, symbols) = p.build();
    let bin = dir.join("image.bin");
    let map = dir.join("image.json");
    std::fs::write(&bin, image.to_binary()).unwrap();
    std::fs::write(&map, serde_json::to_string_pretty(&symbols).unwrap()).unwrap();
    (bin, map)
}

fn ubound(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ubound"))
        .args(args)
        .output()
        .expect("ubound runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn prints_the_bound_and_the_worst_path() {
    let (bin, map) = files("ok", &main_loop());
    let out = ubound(&[
        bin.to_str().unwrap(),
        "--symbols",
        map.to_str().unwrap(),
        "--from",
        "top",
        "--to",
        "top",
        "--exclude",
        "wait->wait",
        "--map-targets",
        "short,long",
    ]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    // top, wait, JMAP, long x3, LDCT, 5 x (body, RPCT), CJP, then retry x3 (2 each), CJP.
    let worst = 1 + 1 + 1 + 3 + 1 + 10 + 1 + 6 + 1;
    assert!(
        stdout.contains(&format!("worst case: {worst} cycles")),
        "{stdout}"
    );
    // top, wait, JMAP, short, LDCT, 10, CJP back to top.
    assert!(stdout.contains("best case:  16 cycles"), "{stdout}");
    assert!(stdout.contains("5 x {"), "{stdout}");
    assert!(
        stdout.contains("0x004..0x007  long .. loop  (4 words)"),
        "{stdout}"
    );
    assert!(stdout.contains("-> top (0x000)"), "{stdout}");
}

#[test]
fn json_output_parses() {
    let (bin, map) = files("json", &main_loop());
    let out = ubound(&[
        bin.to_str().unwrap(),
        "--symbols",
        map.to_str().unwrap(),
        "--from",
        "iter",
        "--to",
        "top",
        "--map-targets",
        "short",
        "--loop-bound",
        "retry.back_max2=0",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // JMAP, short, LDCT, 10, CJP, retry once (2), CJP.
    assert_eq!(v["worst_cycles"], 1 + 1 + 1 + 10 + 1 + 2 + 1);
    assert_eq!(v["from"]["name"], "iter");
    assert_eq!(v["worst_path"]["end"]["reached"]["name"], "top");
}

#[test]
fn an_unbounded_loop_exits_with_1() {
    let (bin, map) = files("unbounded", &main_loop());
    let out = ubound(&[
        bin.to_str().unwrap(),
        "--symbols",
        map.to_str().unwrap(),
        "--from",
        "top",
        "--to",
        "top",
        "--map-targets",
        "short",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("unbounded loop wait (0x001) .. wait (0x001)"),
        "{stderr}"
    );

    let out = ubound(&[
        bin.to_str().unwrap(),
        "--symbols",
        map.to_str().unwrap(),
        "--from",
        "top",
        "--to",
        "top",
        "--map-targets",
        "short",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["error"]["kind"], "unbounded_loop");
}

#[test]
fn an_unreachable_end_exits_with_1() {
    let mut p = Program::new();
    p.label("start").op(CONT).halt();
    p.label("end").op(CONT);
    let (bin, map) = files("unreachable", &p);
    let out = ubound(&[
        bin.to_str().unwrap(),
        "--symbols",
        map.to_str().unwrap(),
        "--from",
        "start",
        "--to",
        "end",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no path from start (0x000) reaches end (0x001)"));
}

#[test]
fn bad_usage_and_unreadable_input_exit_with_2() {
    let (bin, map) = files("usage", &main_loop());
    let (bin, map) = (bin.to_str().unwrap(), map.to_str().unwrap());
    // Unknown label.
    let out = ubound(&[bin, "--symbols", map, "--from", "nowhere", "--to", "top"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("nowhere"));
    // No --to.
    assert_eq!(
        ubound(&[bin, "--symbols", map, "--from", "top"])
            .status
            .code(),
        Some(2)
    );
    // A JMAP without --map-targets.
    let out = ubound(&[bin, "--symbols", map, "--from", "iter", "--to", "top"]);
    assert_eq!(out.status.code(), Some(2));
    // A malformed loop bound.
    let out = ubound(&[
        bin,
        "--symbols",
        map,
        "--from",
        "iter",
        "--to",
        "top",
        "--loop-bound",
        "retry",
    ]);
    assert_eq!(out.status.code(), Some(2));
    // Missing and unreadable files.
    let out = ubound(&[
        "/nonexistent.bin",
        "--symbols",
        map,
        "--from",
        "top",
        "--to",
        "top",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = ubound(&[bin, "--symbols", bin, "--from", "top", "--to", "top"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("not a symbol map"));
    // An image that is not a whole number of words.
    let odd = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("ubound")
        .join("odd.bin");
    std::fs::write(&odd, [0u8; 5]).unwrap();
    let out = ubound(&[
        odd.to_str().unwrap(),
        "--symbols",
        map,
        "--from",
        "top",
        "--to",
        "top",
    ]);
    assert_eq!(out.status.code(), Some(2));
}
