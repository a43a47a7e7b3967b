//! The `uemu` binary: runs, traces, reports, exit codes, and clear errors (never a panic) for bad
//! images, tables, symbol maps and arguments. The committed images in `tests/data/emu/` are built
//! here from `Decoded` words; a test fails when they are stale (`UPDATE_EMU_DATA=1` rewrites them).

mod common;

use common::W;
use emu::builder::ImageBuilder;
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::microword::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/emu")
}

/// The committed test programs: (file stem, program).
fn programs() -> Vec<(&'static str, ImageBuilder)> {
    let halt = Decoded {
        ydst: YDest::HALT,
        ..W
    };
    // count: r1 counts 1..5, each written to the output port, then halt.
    let mut count = ImageBuilder::new();
    count.label("main");
    count.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 2,
        imm: 5,
        ..W
    });
    count.label("loop");
    count.word(Decoded {
        src: Src::ZB,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: 1,
        ydst: YDest::OUT,
        ..W
    });
    count.word(Decoded {
        src: Src::AB,
        alu: Fun::SUBS,
        cin: CarryIn::ONE,
        dst: Dst::NOP,
        a: 1,
        b: 2,
        sl: StatusLoad::LOAD,
        ..W
    });
    count.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::Z,
        pol: Polarity::FALSE,
        ba: 1,
        ..W
    });
    count.label("done");
    count.word(halt);
    // runaway: a loop without end.
    let mut runaway = ImageBuilder::new();
    runaway.label("spin");
    runaway.word(Decoded {
        seq: Seq::CJP,
        ba: 0,
        ..W
    });
    // table: one lookup of table 1 at theta1 = 3, read two words later into the output port.
    let mut table = ImageBuilder::new();
    table.label("main");
    table.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        imm: 3,
        ydst: YDest::ANG,
        stj: Joint::J1,
        ..W
    });
    table.word(Decoded {
        tab: 1,
        tp: AngleSel::T1,
        ..W
    });
    table.word(W);
    table.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        dsrc: DSource::TAB,
        ydst: YDest::OUT,
        ..W
    });
    table.word(halt);
    // mailbox: echo mailbox words to the output port until the FIFO is empty.
    let mut mailbox = ImageBuilder::new();
    mailbox.label("main");
    mailbox.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::MBOX,
        pol: Polarity::FALSE,
        ba: 3,
        ..W
    });
    mailbox.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        dsrc: DSource::MBOX,
        ydst: YDest::OUT,
        ..W
    });
    mailbox.word(Decoded {
        seq: Seq::CJP,
        ba: 0,
        ..W
    });
    mailbox.label("empty");
    mailbox.word(halt);
    // overflow: six nested calls on the five-deep stack.
    let mut overflow = ImageBuilder::new();
    overflow.label("main");
    for a in 0..6u16 {
        overflow.word(Decoded {
            seq: Seq::CJS,
            ba: a + 1,
            ..W
        });
    }
    overflow.word(halt);
    // fault: writes a fault code and halts (the microprogram's own fault report).
    let mut fault = ImageBuilder::new();
    fault.word(Decoded {
        src: Src::DZ,
        dst: Dst::NOP,
        imm: 7,
        ydst: YDest::FAULT,
        ..W
    });
    fault.word(halt);
    vec![
        ("count", count),
        ("runaway", runaway),
        ("table", table),
        ("mailbox", mailbox),
        ("overflow", overflow),
        ("fault", fault),
    ]
}

/// Every committed file and its bytes.
fn committed_files() -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    for (name, b) in programs() {
        files.push((format!("{name}.bin"), b.image().to_binary()));
        files.push((
            format!("{name}.json"),
            (serde_json::to_string_pretty(&b.symbols()).unwrap() + "\n").into_bytes(),
        ));
    }
    // Table 1 for table.bin: 16 counts per turn, word i = 100 * i - 7.
    let table: Vec<i32> = (0..16).map(|i| 100 * i - 7).collect();
    files.push(("table16.tab".into(), emu::load::table_to_bytes(&table)));
    files.push((
        "words.txt".into(),
        b"# mailbox words for mailbox.bin\n0x11 0x22\n-1   # two's complement\n0b101\n".to_vec(),
    ));
    // Bad images: a partial word, and a word with a condition code past the last name.
    let mut partial = programs()[0].1.image().to_binary();
    partial.push(0);
    files.push(("partial.bin".into(), partial));
    let cc = isa::microword::field(FieldId::Cc);
    let bad = Microword(Microword::default_word().0 | (u128::from(cc.value_mask()) << cc.lsb));
    files.push(("badfield.bin".into(), bad.to_le_bytes().to_vec()));
    files
}

#[test]
fn committed_images_are_current() {
    let update = std::env::var_os("UPDATE_EMU_DATA").is_some();
    for (name, bytes) in committed_files() {
        let path = data().join(&name);
        if update {
            std::fs::create_dir_all(data()).unwrap();
            std::fs::write(&path, &bytes).unwrap();
        }
        let on_disk = std::fs::read(&path).unwrap_or_default();
        assert!(
            on_disk == bytes,
            "{} is stale: run with UPDATE_EMU_DATA=1",
            path.display()
        );
    }
}

fn uemu(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uemu"))
        .args(args)
        .current_dir(data())
        .output()
        .expect("uemu runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit code and standard error; a panic would show as code 101 and fail every check.
fn run(args: &[&str]) -> (i32, String, String) {
    let o = uemu(args);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "uemu panicked: {err}");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        err,
    )
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("uemu-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn a_program_that_halts_exits_0() {
    let (code, _, err) = run(&["run", "count.bin", "--symbols", "count.json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("halted after 17 cycles"), "{err}");
    assert!(err.contains("3.400 us at 5000000 Hz"), "{err}");
    assert!(err.contains("out port: 5 writes, last 0x00000005"), "{err}");
}

#[test]
fn traces_and_reports_are_written() {
    let trace = tmp("count.trace");
    let report = tmp("count.report.json");
    let (code, _, err) = run(&[
        "run",
        "count.bin",
        "--symbols",
        "count.json",
        "--trace",
        trace.to_str().unwrap(),
        "--report",
        "json",
        "--report-file",
        report.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(text.lines().count(), 17);
    assert!(
        text.lines().next().unwrap().contains(" 000 main "),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["cycles"], 17);
    assert_eq!(json["regions"][1]["label"], "loop");

    // The label filter and a human report on standard output.
    let (code, out, _) = run(&[
        "run",
        "count.bin",
        "--symbols",
        "count.json",
        "--trace",
        trace.to_str().unwrap(),
        "--trace-label",
        "done",
        "--report",
        "human",
    ]);
    assert_eq!(code, 0);
    assert_eq!(std::fs::read_to_string(&trace).unwrap().lines().count(), 1);
    assert!(out.contains("17 cycles, 3.400 us at 5000000 Hz"), "{out}");

    for (format, start) in [("vcd", "$version"), ("json", "{\"cycle\":0")] {
        let (code, _, _) = run(&[
            "run",
            "count.bin",
            "--trace",
            trace.to_str().unwrap(),
            "--trace-format",
            format,
        ]);
        assert_eq!(code, 0);
        assert!(
            std::fs::read_to_string(&trace).unwrap().starts_with(start),
            "{format}"
        );
    }
    let (code, _, _) = run(&[
        "run",
        "count.bin",
        "--trace",
        trace.to_str().unwrap(),
        "--from-cycle",
        "3",
        "--to-cycle",
        "5",
    ]);
    assert_eq!(code, 0);
    let window = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(
        window
            .lines()
            .map(|l| l.split_whitespace().next().unwrap())
            .collect::<Vec<_>>(),
        ["3", "4"]
    );
}

#[test]
fn runaways_faults_and_fault_codes_exit_1() {
    let (code, _, err) = run(&["run", "runaway.bin", "--max-cycles", "1e4"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("cycle limit: still running after 10000 cycles"),
        "{err}"
    );

    let (code, _, err) = run(&["run", "overflow.bin", "--strict"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("Am2910 stack overflow: push onto the full stack by the word at 0x005"),
        "{err}"
    );
    let (code, _, err) = run(&["run", "overflow.bin"]);
    assert_eq!(code, 0, "counted, not a fault, by default");
    assert!(err.contains("1 pushes on a full stack"), "{err}");

    let (code, _, err) = run(&["run", "table.bin", "--counts-per-turn", "16"]);
    assert_eq!(code, 1);
    assert!(err.contains("table 1 is not loaded"), "{err}");

    let (code, _, err) = run(&["run", "fault.bin"]);
    assert_eq!(code, 1);
    assert!(err.contains("fault register 0x00000007"), "{err}");
}

#[test]
fn tables_breakpoints_and_the_mailbox() {
    let (code, _, err) = run(&[
        "run",
        "table.bin",
        "--counts-per-turn",
        "16",
        "--table",
        "1=table16.tab",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("last 0x00000125"), "table[3] = 293: {err}");

    let (code, _, err) = run(&[
        "run",
        "count.bin",
        "--symbols",
        "count.json",
        "--break",
        "done",
    ]);
    assert_eq!(code, 0);
    assert!(err.contains("breakpoint at 0x004 after 16 cycles"), "{err}");
    let (code, _, err) = run(&["run", "count.bin", "--break", "0x2"]);
    assert_eq!(code, 0);
    assert!(err.contains("breakpoint at 0x002 after 2 cycles"), "{err}");

    let (code, _, err) = run(&[
        "run",
        "mailbox.bin",
        "--mailbox-file",
        "words.txt",
        "--mailbox-depth",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("out port: 4 writes, last 0x00000005"), "{err}");
    assert!(err.contains("out 0xffffffff"), "{err}");
}

#[test]
fn bad_inputs_exit_2_with_clear_messages() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", "partial.bin"],
            "partial.bin: 61 bytes is not a whole number of 12-byte words",
        ),
        (
            &["run", "badfield.bin"],
            "badfield.bin: word 0x000: field `cc` cannot hold 15: expected one of ALWAYS",
        ),
        (&["run", "missing.bin"], "missing.bin: cannot read"),
        (
            &["run", "count.bin", "--symbols", "words.txt"],
            "words.txt: not a symbol map",
        ),
        (
            &[
                "run",
                "table.bin",
                "--counts-per-turn",
                "16",
                "--table",
                "2=count.bin",
            ],
            "count.bin: a table image holds exactly 16 little-endian 32-bit words (64 bytes, one per angle count), this file has 60 bytes",
        ),
        (
            &["run", "table.bin", "--table", "1=table16.tab"],
            "holds exactly 60000",
        ),
        (
            &["run", "table.bin", "--table", "16=table16.tab"],
            "table slot 16 does not exist",
        ),
        (
            &["run", "table.bin", "--table", "table16.tab"],
            "expected N=FILE",
        ),
        (
            &["run", "count.bin", "--break", "nowhere"],
            "no --symbols map",
        ),
        (
            &[
                "run",
                "count.bin",
                "--symbols",
                "count.json",
                "--break",
                "nowhere",
            ],
            "no such label",
        ),
        (
            &["run", "count.bin", "--break", "0x1000"],
            "outside the 4096-word microstore",
        ),
        (
            &["run", "count.bin", "--clock-hz", "fast"],
            "not a clock frequency",
        ),
        (
            &["run", "count.bin", "--max-cycles", "lots"],
            "not a whole number of cycles",
        ),
        (
            &["run", "count.bin", "--counts-per-turn", "2"],
            "2 counts per turn",
        ),
        (&["run", "count.bin", "--stack-depth", "7"], "stack depth 7"),
        (
            &["run", "count.bin", "--from-cycle", "5"],
            "trace filters need --trace FILE",
        ),
        (
            &[
                "run",
                "count.bin",
                "--trace-label",
                "loop",
                "--trace",
                "/dev/null",
            ],
            "no such global label",
        ),
        (
            &["run", "count.bin", "--trace", "/nonexistent-dir/t.txt"],
            "cannot write",
        ),
        (
            &["run", "mailbox.bin", "--mailbox-file", "count.json"],
            "is not a 32-bit word",
        ),
        (&["run"], "ROM"),
        (&["run", "count.bin", "--no-such-flag"], "--no-such-flag"),
        (&["frobnicate"], "frobnicate"),
    ];
    for (args, message) in cases {
        let (code, _, err) = run(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(message),
            "{args:?}: expected `{message}` in: {err}"
        );
    }
    // Too long for the microstore, and a symbol map for another word width.
    let long = tmp("long.bin");
    std::fs::write(&long, vec![0u8; 4097 * 12]).unwrap();
    let (code, _, err) = run(&["run", long.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("4097 words do not fit the 4096-word microstore"),
        "{err}"
    );
    let map = tmp("wide.json");
    std::fs::write(
        &map,
        r#"{"word_bits": 80, "programmed": [[0, 5]], "symbols": []}"#,
    )
    .unwrap();
    let (code, _, err) = run(&["run", "count.bin", "--symbols", map.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("the symbol map is for 80-bit microwords, this machine has 96"),
        "{err}"
    );
}

#[test]
fn help_documents_the_exit_codes() {
    let (code, out, _) = run(&["run", "--help"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("Exit codes:") && out.contains("2  bad usage"),
        "{out}"
    );
}

#[test]
fn the_bench_subcommand_reports_rates_and_memory() {
    let trace = tmp("bench.trace");
    let (code, out, err) = run(&[
        "bench",
        "--cycles",
        "2e5",
        "--trace-cycles",
        "1e4",
        "--trace-file",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("tracing off: 200000 cycles"), "{out}");
    assert!(out.contains("text trace:  10000 cycles"), "{out}");
    assert!(out.contains("peak memory (VmHWM)"), "{out}");
    assert!(!trace.exists(), "the bench removes its trace");
}
