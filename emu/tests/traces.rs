//! The trace writers: the VCD read back by an outside parser (the `vcd` crate) agrees with the
//! text trace; JSON lines carry the same content; filters select cycles and addresses.

mod common;

use common::{W, machine};
use emu::builder::ImageBuilder;
use emu::report::Profiler;
use emu::trace::{JsonTrace, TextTrace, TraceFilter, VcdTrace};
use emu::{Observer, Observers, Recorder, RunLimits};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::microword::{
    CarryIn, Condition, Decoded, Joint, Lever, Polarity, StatusLoad, StepMode, Strobe, YDest,
};
use std::collections::HashMap;

/// A small program with a loop, a call, a strobe and an output.
fn program() -> ImageBuilder {
    let mut b = ImageBuilder::new();
    b.label("main");
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 1,
        imm: 3,
        ..W
    }); // 0: r1 = 3
    b.label("main.loop");
    b.word(Decoded {
        seq: Seq::CJS,
        ba: 5,
        ..W
    }); // 1
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::SUBR,
        dst: Dst::RAMF,
        b: 1,
        sl: StatusLoad::LOAD,
        ..W
    }); // 2: r1 -= 1
    b.word(Decoded {
        seq: Seq::CJP,
        cc: Condition::Z,
        pol: Polarity::FALSE,
        ba: 1,
        ..W
    }); // 3
    b.word(Decoded {
        src: Src::ZA,
        alu: Fun::OR,
        dst: Dst::NOP,
        a: 2,
        ydst: YDest::HALT,
        ..W
    }); // 4
    b.label("step");
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: 2,
        stj: Joint::J1,
        stm: StepMode::ERR,
        lev: Lever::NEG,
        ..W
    }); // 5
    b.word(Decoded {
        src: Src::ZA,
        alu: Fun::OR,
        dst: Dst::NOP,
        a: 2,
        ydst: YDest::OUT,
        stb: Strobe::STEP,
        ..W
    }); // 6
    b.word(Decoded {
        seq: Seq::CRTN,
        ..W
    }); // 7
    b
}

fn parse_vcd(bytes: &[u8]) -> (u64, HashMap<String, Vec<(u64, u64)>>) {
    let mut parser = vcd::Parser::new(bytes);
    let header = parser.parse_header().expect("a VCD header");
    let mut names = HashMap::new();
    for item in &header.items {
        if let vcd::ScopeItem::Scope(scope) = item {
            for v in &scope.items {
                if let vcd::ScopeItem::Var(var) = v {
                    names.insert(var.code, var.reference.clone());
                }
            }
        }
    }
    let mut changes: HashMap<String, Vec<(u64, u64)>> = HashMap::new();
    let mut time = 0;
    for command in parser {
        match command.expect("a VCD command") {
            vcd::Command::Timestamp(t) => time = t,
            vcd::Command::ChangeScalar(code, v) => {
                changes
                    .entry(names[&code].clone())
                    .or_default()
                    .push((time, u64::from(v == vcd::Value::V1)));
            }
            vcd::Command::ChangeVector(code, bits) => {
                let value = bits
                    .iter()
                    .fold(0u64, |acc, b| acc << 1 | u64::from(b == vcd::Value::V1));
                changes
                    .entry(names[&code].clone())
                    .or_default()
                    .push((time, value));
            }
            _ => {}
        }
    }
    let period = match header.timescale {
        Some((n, vcd::TimescaleUnit::NS)) => 200 / u64::from(n),
        other => panic!("timescale {other:?}"),
    };
    (period, changes)
}

/// The value of a signal at time `t` (the last change at or before it).
fn at(changes: &HashMap<String, Vec<(u64, u64)>>, name: &str, t: u64) -> u64 {
    changes[name]
        .iter()
        .take_while(|(time, _)| *time <= t)
        .last()
        .map(|&(_, v)| v)
        .expect("a value")
}

#[test]
fn the_vcd_read_back_matches_the_text_trace() {
    let b = program();
    let mut m = machine(&b);
    let mut text = TextTrace::new(Vec::new(), TraceFilter::all());
    let mut vcd = VcdTrace::new(Vec::new(), TraceFilter::all(), 5_000_000, 32);
    let mut obs = Observers::new();
    obs.push(&mut text);
    obs.push(&mut vcd);
    let stop = m.run(&mut Recorder::new(), &mut obs, RunLimits::until(1000));
    obs.finish(&m).unwrap();
    drop(obs);
    let text = String::from_utf8(text.into_inner()).unwrap();
    let (period, changes) = parse_vcd(&vcd.into_inner());
    assert_eq!(period, 200);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len() as u64, stop.cycle);
    let mut regs = [0u64; 16];
    let mut t1 = 0u64;
    for (n, line) in lines.iter().enumerate() {
        let n = n as u64;
        let cols: Vec<&str> = line.split_whitespace().collect();
        let t = n * period;
        assert_eq!(
            at(&changes, "upc", t),
            u64::from_str_radix(cols[1], 16).unwrap(),
            "cycle {n} upc"
        );
        let y = cols[3].strip_prefix("y=").expect("the Y bus");
        assert_eq!(
            at(&changes, "y", t),
            u64::from_str_radix(y, 16).unwrap(),
            "cycle {n} y"
        );
        assert_eq!(at(&changes, "clk", t), 1);
        assert_eq!(at(&changes, "clk", t + period / 2), 0);
        // Registers before this cycle's edge at n*P, after it at (n+1)*P, as the text says.
        for (r, want) in regs.iter().enumerate() {
            assert_eq!(
                at(&changes, &format!("r{r}"), t),
                *want,
                "cycle {n} r{r} before the edge"
            );
        }
        if let Some(changes_col) = line.split(" | ").nth(2) {
            for change in changes_col.split(' ') {
                if let Some((name, value)) = change.split_once('=') {
                    if let Some(r) = name.strip_prefix('r').and_then(|r| r.parse::<usize>().ok()) {
                        regs[r] = u64::from_str_radix(value, 16).unwrap();
                    }
                    if name == "t1" {
                        t1 = value.parse().unwrap();
                    }
                }
            }
        }
        for (r, want) in regs.iter().enumerate() {
            assert_eq!(
                at(&changes, &format!("r{r}"), t + period),
                *want,
                "cycle {n} r{r} after the edge"
            );
        }
        assert_eq!(at(&changes, "theta1", t + period), t1, "cycle {n} theta1");
    }
    assert_eq!(t1, 3, "three strobes of +1: error +1, lever negative");
}

#[test]
fn json_lines_carry_the_text_content() {
    let b = program();
    let mut m = machine(&b);
    let mut text = TextTrace::new(Vec::new(), TraceFilter::all());
    let mut json = JsonTrace::new(Vec::new(), TraceFilter::all());
    let mut obs = Observers::new();
    obs.push(&mut text);
    obs.push(&mut json);
    m.run(&mut Recorder::new(), &mut obs, RunLimits::until(1000));
    drop(obs);
    let text = String::from_utf8(text.into_inner()).unwrap();
    let json = String::from_utf8(json.into_inner()).unwrap();
    assert_eq!(text.lines().count(), json.lines().count());
    for (t, j) in text.lines().zip(json.lines()) {
        let v: serde_json::Value = serde_json::from_str(j).expect("one JSON object a line");
        let cols: Vec<&str> = t.split_whitespace().collect();
        assert_eq!(
            v["cycle"].as_u64().unwrap(),
            cols[0].parse::<u64>().unwrap()
        );
        assert_eq!(v["place"].as_str().unwrap(), cols[2]);
        // The text trace's word is the disassembly with four field names dropped.
        let compact: Vec<&str> = v["word"]
            .as_str()
            .unwrap()
            .split(' ')
            .map(|f| {
                ["src=", "alu=", "dst=", "seq="]
                    .iter()
                    .find_map(|p| f.strip_prefix(p))
                    .unwrap_or(f)
            })
            .collect();
        assert_eq!(compact.join(" "), t.split(" | ").nth(1).unwrap());
        let changes = v["changes"].as_object().unwrap();
        let text_changes = t
            .split(" | ")
            .nth(2)
            .map_or(0, |c| c.split(' ').filter(|x| !x.starts_with('@')).count());
        assert_eq!(changes.len(), text_changes, "{t}");
    }
    insta::assert_snapshot!(json);
}

#[test]
fn filters_select_cycles_and_addresses() {
    let b = program();
    let m0 = machine(&b);
    let run = |filter: TraceFilter| {
        let mut m = m0.clone();
        let mut text = TextTrace::new(Vec::new(), filter);
        m.run(&mut Recorder::new(), &mut text, RunLimits::until(1000));
        String::from_utf8(text.into_inner()).unwrap()
    };
    let all = run(TraceFilter::all());
    let window = run(TraceFilter {
        from_cycle: 4,
        to_cycle: 9,
        addresses: None,
    });
    let want: Vec<&str> = all.lines().skip(4).take(5).collect();
    assert_eq!(
        window.lines().collect::<Vec<_>>(),
        want,
        "a window prints the same lines"
    );
    let region = m0.program().region_of("step").unwrap();
    assert_eq!(region, (5, 8));
    let only = run(TraceFilter {
        addresses: Some(region),
        ..TraceFilter::all()
    });
    let want: Vec<&str> = all
        .lines()
        .filter(|l| l.split_whitespace().nth(2).unwrap().starts_with("step"))
        .collect();
    assert_eq!(only.lines().collect::<Vec<_>>(), want);
}

#[test]
fn the_cycle_report() {
    let b = program();
    let mut m = machine(&b);
    let mut profiler = Profiler::new(&m);
    let stop = m.run(&mut Recorder::new(), &mut profiler, RunLimits::until(1000));
    let report = profiler.report(Some(&stop));
    assert_eq!(report.cycles, stop.cycle);
    let step = report.regions.iter().find(|r| r.label == "step").unwrap();
    // Three calls of three words each, the return included.
    assert_eq!((step.visits, step.min, step.max, step.cycles), (3, 3, 3, 9));
    let main = report.regions.iter().find(|r| r.label == "main").unwrap();
    // One visit of main, callees included, still open at the halt.
    assert_eq!(
        (main.visits, main.unfinished, main.cycles),
        (0, 1, stop.cycle - 9)
    );
    assert!((step.mean_us - 0.6).abs() < 1e-9, "3 cycles at 5 MHz");
    insta::assert_snapshot!(report.to_human());
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    assert_eq!(json["regions"][1]["label"], "step");
    assert_eq!(json["regions"][1]["histogram"][0]["count"], 3);
}

/// The benchmark workload traced for `cycles` cycles by `trace`; the trace's text.
fn bench_trace(cycles: u64, mut trace: TextTrace<Vec<u8>>) -> String {
    let mut m = emu::bench::workload_machine();
    let stop = m.run(&mut (), &mut trace, RunLimits::until(cycles));
    assert_eq!(stop.cycle, cycles);
    trace.finish(&m).expect("written to memory");
    assert_eq!(trace.lines(), cycles);
    String::from_utf8(trace.into_inner()).unwrap()
}

#[test]
fn a_background_trace_writes_the_same_text() {
    // About 2.5 MB: the background writer takes several full buffers.
    let cycles = 30_000;
    let direct = bench_trace(cycles, TextTrace::new(Vec::new(), TraceFilter::all()));
    let background = bench_trace(
        cycles,
        TextTrace::in_background(Vec::new(), TraceFilter::all()),
    );
    assert!(direct.len() > 2_000_000, "{} bytes", direct.len());
    assert_eq!(direct.lines().count() as u64, cycles);
    assert!(direct == background, "the two traces differ");
    // Consecutive cycle numbers, each line's first column.
    for (n, line) in direct.lines().enumerate() {
        assert_eq!(line.split(' ').next(), Some(n.to_string().as_str()));
    }
}

/// Takes `limit` bytes, then fails every write.
struct Failing {
    taken: usize,
    limit: usize,
}

impl std::io::Write for Failing {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.taken + buf.len() > self.limit {
            return Err(std::io::Error::other("disk full"));
        }
        self.taken += buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn a_failing_writer_stops_the_trace_with_its_error() {
    for background in [false, true] {
        let out = Failing {
            taken: 0,
            limit: 3_000_000,
        };
        let mut trace = if background {
            TextTrace::in_background(out, TraceFilter::all())
        } else {
            TextTrace::new(out, TraceFilter::all())
        };
        let mut m = emu::bench::workload_machine();
        let stop = m.run(&mut (), &mut trace, RunLimits::until(200_000));
        // The direct trace pauses the run at the failed write; the background trace learns of
        // the failure a few buffers later (or at the end), and reports it either way.
        if !background {
            assert_eq!(stop.reason, emu::StopReason::Paused);
        }
        let err = trace.finish(&m).expect_err("the write failed");
        assert!(
            err.to_string().contains("disk full") || err.to_string().contains("failed"),
            "{err}"
        );
        let out = trace.into_inner();
        assert!(out.taken <= 3_000_000);
    }
}

#[test]
fn observers_together_see_their_own_windows() {
    let b = program();
    let mut m = machine(&b);
    let window = |from_cycle, to_cycle| TraceFilter {
        from_cycle,
        to_cycle,
        addresses: None,
    };
    let mut all = TextTrace::new(Vec::new(), TraceFilter::all());
    let mut early = TextTrace::new(Vec::new(), window(2, 6));
    let mut late = TextTrace::new(Vec::new(), window(9, 12));
    let mut obs = Observers::new();
    obs.push(&mut all);
    obs.push(&mut early);
    obs.push(&mut late);
    m.run(&mut Recorder::new(), &mut obs, RunLimits::until(1000));
    drop(obs);
    let all = String::from_utf8(all.into_inner()).unwrap();
    let lines: Vec<&str> = all.lines().collect();
    assert!(lines.len() > 12);
    let early = String::from_utf8(early.into_inner()).unwrap();
    let late = String::from_utf8(late.into_inner()).unwrap();
    assert_eq!(early.lines().collect::<Vec<_>>(), lines[2..6]);
    assert_eq!(late.lines().collect::<Vec<_>>(), lines[9..12]);
}
