//! The data sheet's source, function and destination tables ([DS01] Figs. 3, 4, 5), kept as
//! text under `tests/data/am2901/`, checked against the slice and both word models.

mod am2901_common;

use am2901_common::{Rng, shift_inputs_from_bits};
use isa::am2901::{
    AluControl, AluFlags, AluModel, AluOutputs, Am2901, CarryMode, Destination, FastAlu, Function,
    ShiftInputs, ShiftPin, SliceWord, Source, Width,
};

const SOURCES: &str = include_str!("data/am2901/sources.txt");
const FUNCTIONS: &str = include_str!("data/am2901/functions.txt");
const DESTINATIONS: &str = include_str!("data/am2901/destinations.txt");

/// The table's rows: comment and blank lines dropped, the rest split at whitespace.
fn rows(table: &str) -> Vec<Vec<&str>> {
    table
        .lines()
        .map(str::trim)
        .filter(|line| !line.is_empty() && !line.starts_with('#'))
        .map(|line| line.split_whitespace().collect())
        .collect()
}

/// Every table has eight rows, codes 0..7 in order, with this many columns.
fn check_shape(table: &[Vec<&str>], columns: usize) {
    assert_eq!(table.len(), 8);
    for (code, row) in table.iter().enumerate() {
        assert_eq!(row.len(), columns, "{row:?}");
        assert_eq!(row[0], code.to_string(), "{row:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// The models under test, behind one interface: load a state, run one cycle.

struct Cycle {
    out: AluOutputs,
    ram: [u32; 16],
    q: u32,
}

trait Model {
    fn describe(&self) -> String;
    fn bits(&self) -> u32;
    fn cycle(
        &mut self,
        ram: &[u32; 16],
        q: u32,
        ctl: &AluControl,
        d: u32,
        cn: bool,
        shift_in: ShiftInputs,
    ) -> Cycle;
}

impl Model for Am2901 {
    fn describe(&self) -> String {
        "Am2901".into()
    }
    fn bits(&self) -> u32 {
        4
    }
    fn cycle(
        &mut self,
        ram: &[u32; 16],
        q: u32,
        ctl: &AluControl,
        d: u32,
        cn: bool,
        shift_in: ShiftInputs,
    ) -> Cycle {
        for (reg, &value) in (0u8..).zip(ram) {
            self.set_ram(reg, value as u8);
        }
        self.set_q(q as u8);
        let out = self.evaluate(ctl, d as u8, cn);
        self.clock(ctl, &out, shift_in);
        Cycle {
            out: AluOutputs {
                y: out.y.into(),
                f: out.alu.f.into(),
                flags: AluFlags {
                    c: out.alu.cn4,
                    v: out.alu.ovr,
                    n: out.alu.f3,
                    z: out.alu.f_zero,
                },
                shift: out.shift,
            },
            ram: self.registers().map(u32::from),
            q: self.q().into(),
        }
    }
}

fn word_cycle(
    model: &mut impl AluModel,
    ram: &[u32; 16],
    q: u32,
    ctl: &AluControl,
    d: u32,
    cn: bool,
    shift_in: ShiftInputs,
) -> Cycle {
    for (reg, &value) in (0u8..).zip(ram) {
        model.set_ram(reg, value);
    }
    model.set_q(q);
    let out = model.step(ctl, d, cn, |_| shift_in);
    Cycle {
        out,
        ram: std::array::from_fn(|reg| model.ram(reg as u8)),
        q: model.q(),
    }
}

impl Model for SliceWord {
    fn describe(&self) -> String {
        format!("SliceWord {} {:?}", self.width(), self.carry())
    }
    fn bits(&self) -> u32 {
        self.width().bits()
    }
    fn cycle(
        &mut self,
        ram: &[u32; 16],
        q: u32,
        ctl: &AluControl,
        d: u32,
        cn: bool,
        shift_in: ShiftInputs,
    ) -> Cycle {
        word_cycle(self, ram, q, ctl, d, cn, shift_in)
    }
}

impl Model for FastAlu {
    fn describe(&self) -> String {
        format!("FastAlu {}", self.width())
    }
    fn bits(&self) -> u32 {
        self.width().bits()
    }
    fn cycle(
        &mut self,
        ram: &[u32; 16],
        q: u32,
        ctl: &AluControl,
        d: u32,
        cn: bool,
        shift_in: ShiftInputs,
    ) -> Cycle {
        word_cycle(self, ram, q, ctl, d, cn, shift_in)
    }
}

fn width(bits: u32) -> Width {
    Width::new(bits).unwrap()
}

/// The 4-bit models: the chip, a one-slice word, the fast word.
fn four_bit_models() -> Vec<Box<dyn Model>> {
    vec![
        Box::new(Am2901::new()),
        Box::new(SliceWord::new(width(4), CarryMode::Ripple)),
        Box::new(FastAlu::new(width(4))),
    ]
}

/// Every model at 4, 16 and 32 bits.
fn all_models() -> Vec<Box<dyn Model>> {
    let mut models = four_bit_models();
    for bits in [16, 32] {
        models.push(Box::new(SliceWord::new(width(bits), CarryMode::Ripple)));
        models.push(Box::new(SliceWord::new(width(bits), CarryMode::Lookahead)));
        models.push(Box::new(FastAlu::new(width(bits))));
    }
    models
}

fn mask(bits: u32) -> u32 {
    u32::MAX >> (32 - bits)
}

// ---------------------------------------------------------------------------------------------
// Fig. 3: sources

#[test]
fn source_table() {
    let table = rows(SOURCES);
    check_shape(&table, 4);
    let mut rng = Rng::new(0x2901_0005);
    for row in &table {
        let src = Source::from_code(row[0].parse().unwrap());
        assert_eq!(src.mnemonic(), row[1]);
        assert_eq!(Source::MNEMONICS[usize::from(src.code())], row[1]);
        for model in all_models().iter_mut() {
            let m = mask(model.bits());
            for _ in 0..256 {
                let (a, b) = (rng.below(16) as u8, rng.below(16) as u8);
                let mut ram: [u32; 16] = std::array::from_fn(|_| rng.next_u32() & m);
                // Distinct words most of the time, so that a wrong pick shows.
                ram[usize::from(b)] = rng.next_u32() & m;
                let (q, d) = (rng.next_u32() & m, rng.next_u32() & m);
                let operand = |name: &str| match name {
                    "A" => ram[usize::from(a)],
                    "B" => ram[usize::from(b)],
                    "Q" => q,
                    "D" => d,
                    "0" => 0,
                    other => panic!("unknown operand {other}"),
                };
                let (r, s) = (operand(row[2]), operand(row[3]));
                // ADD shows R + S, NOTRS tells R from S.
                for (func, expected) in [
                    (Function::ADD, r.wrapping_add(s) & m),
                    (Function::NOTRS, !r & s & m),
                ] {
                    let ctl = AluControl::new(src, func, Destination::NOP, a, b);
                    let got = model.cycle(&ram, q, &ctl, d, false, ShiftInputs::LOW).out.f;
                    assert_eq!(
                        got,
                        expected,
                        "{} {src} {func} A={a} B={b}",
                        model.describe()
                    );
                }
            }
        }
        // The chip's own operand selection, exhaustively over A, B, Q and D.
        for bits in 0..1u32 << 16 {
            let [a_word, b_word, q, d] = [0, 4, 8, 12].map(|i| (bits >> i & 15) as u8);
            let mut slice = Am2901::new();
            slice.set_ram(0, a_word);
            slice.set_ram(1, b_word);
            slice.set_q(q);
            let pick = |name: &str| match name {
                "A" => a_word,
                "B" => b_word,
                "Q" => q,
                "D" => d,
                _ => 0,
            };
            let ctl = AluControl::new(src, Function::ADD, Destination::NOP, 0, 1);
            assert_eq!(
                slice.operands(&ctl, d),
                (pick(row[2]), pick(row[3])),
                "{src}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Fig. 4: functions

/// A recursive-descent evaluator for the F column. Precedence, tightest first: ~, + -, &, ^, |.
struct Expression<'a> {
    text: &'a [u8],
    at: usize,
    r: i64,
    s: i64,
    cn: i64,
}

impl Expression<'_> {
    fn evaluate(text: &str, r: u32, s: u32, cn: bool, bits: u32) -> u32 {
        let mut parser = Expression {
            text: text.as_bytes(),
            at: 0,
            r: r.into(),
            s: s.into(),
            cn: cn.into(),
        };
        let value = parser.or();
        assert_eq!(parser.at, parser.text.len(), "trailing text in {text:?}");
        (value as u32) & mask(bits)
    }
    fn peek(&self) -> Option<u8> {
        self.text.get(self.at).copied()
    }
    fn eat(&mut self, token: &str) -> bool {
        let found = self.text[self.at..].starts_with(token.as_bytes());
        if found {
            self.at += token.len();
        }
        found
    }
    fn or(&mut self) -> i64 {
        let mut value = self.xor();
        while self.eat("|") {
            value |= self.xor();
        }
        value
    }
    fn xor(&mut self) -> i64 {
        let mut value = self.and();
        while self.eat("^") {
            value ^= self.and();
        }
        value
    }
    fn and(&mut self) -> i64 {
        let mut value = self.sum();
        while self.eat("&") {
            value &= self.sum();
        }
        value
    }
    fn sum(&mut self) -> i64 {
        let mut value = self.unary();
        loop {
            if self.eat("+") {
                value = value.wrapping_add(self.unary());
            } else if self.eat("-") {
                value = value.wrapping_sub(self.unary());
            } else {
                return value;
            }
        }
    }
    fn unary(&mut self) -> i64 {
        if self.eat("~") {
            return !self.unary();
        }
        if self.eat("(") {
            let value = self.or();
            assert!(
                self.eat(")"),
                "missing ) in {:?}",
                String::from_utf8_lossy(self.text)
            );
            return value;
        }
        if self.eat("Cn") {
            return self.cn;
        }
        if self.eat("R") {
            return self.r;
        }
        if self.eat("S") {
            return self.s;
        }
        let start = self.at;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.at += 1;
        }
        assert!(
            self.at > start,
            "unexpected text at {start} in {:?}",
            String::from_utf8_lossy(self.text)
        );
        std::str::from_utf8(&self.text[start..self.at])
            .unwrap()
            .parse()
            .unwrap()
    }
}

#[test]
fn the_expression_evaluator_follows_its_precedence() {
    assert_eq!(
        Expression::evaluate("~R&S", 0b1100, 0b1010, false, 4),
        0b0010
    );
    assert_eq!(Expression::evaluate("S+~R+Cn", 3, 5, true, 4), 2);
    assert_eq!(Expression::evaluate("R|S^R", 1, 3, false, 4), 1 | (3 ^ 1));
    assert_eq!(Expression::evaluate("R-1", 0, 0, false, 8), 0xFF);
    assert_eq!(Expression::evaluate("~(R^S)", 0xF0, 0x0F, false, 8), 0);
}

#[test]
fn function_table() {
    let table = rows(FUNCTIONS);
    check_shape(&table, 3);
    let mut rng = Rng::new(0x2901_0006);
    for row in &table {
        let func = Function::from_code(row[0].parse().unwrap());
        assert_eq!(func.mnemonic(), row[1]);
        assert_eq!(Function::MNEMONICS[usize::from(func.code())], row[1]);
        let logic = !row[2].contains("Cn");
        for model in all_models().iter_mut() {
            let bits = model.bits();
            let m = mask(bits);
            // Exhaustive at 4 bits, random above.
            let vectors: Vec<(u32, u32, bool)> = if bits == 4 {
                (0..512)
                    .map(|i| (i & 15, i >> 4 & 15, i >> 8 != 0))
                    .collect()
            } else {
                (0..512)
                    .map(|_| (rng.next_u32() & m, rng.next_u32() & m, rng.bool()))
                    .collect()
            };
            for (r, s) in vectors.iter().map(|&(r, s, _)| (r, s)) {
                for cn in [false, true] {
                    let mut ram = [0; 16];
                    ram[2] = r;
                    ram[7] = s;
                    let ctl = AluControl::new(Source::AB, func, Destination::NOP, 2, 7);
                    let out = model.cycle(&ram, 0, &ctl, 0, cn, ShiftInputs::LOW).out;
                    let expected = Expression::evaluate(row[2], r, s, cn, bits);
                    let at = || format!("{} {func} R={r:X} S={s:X} Cn={cn}", model.describe());
                    assert_eq!(out.f, expected, "{}", at());
                    assert_eq!(out.y, expected, "Y = F, {}", at());
                    if logic {
                        // "Cn has no effect on F for the logic functions."
                        assert_eq!(expected, Expression::evaluate(row[2], r, s, !cn, bits));
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Fig. 5: destinations

/// The level a register-column term stands for.
fn term(name: &str, f: u32, q: u32, shift_in: ShiftInputs) -> u32 {
    let bit = |word: u32, index: &str| word >> index.parse::<u32>().unwrap() & 1;
    match name {
        "RAM0in" => shift_in.ram0.into(),
        "RAM3in" => shift_in.ram3.into(),
        "Q0in" => shift_in.q0.into(),
        "Q3in" => shift_in.q3.into(),
        _ if name.starts_with('F') => bit(f, &name[1..]),
        _ if name.starts_with('Q') => bit(q, &name[1..]),
        other => panic!("unknown term {other}"),
    }
}

/// A register column: `None` for "-", else the value loaded.
fn register_column(cell: &str, f: u32, q: u32, shift_in: ShiftInputs) -> Option<u32> {
    match cell {
        "-" => None,
        "F" => Some(f),
        _ => {
            let inner = cell
                .strip_prefix('{')
                .and_then(|c| c.strip_suffix('}'))
                .expect("{...}");
            let terms: Vec<&str> = inner.split(',').collect();
            assert_eq!(terms.len(), 4, "{cell}");
            Some(
                terms
                    .iter()
                    .fold(0, |word, name| word << 1 | term(name, f, q, shift_in)),
            )
        }
    }
}

#[test]
fn destination_table() {
    let table = rows(DESTINATIONS);
    check_shape(&table, 9);
    let pin_names = ["RAM0", "RAM3", "Q0", "Q3"];
    for row in &table {
        let dst = Destination::from_code(row[0].parse().unwrap());
        assert_eq!(dst.mnemonic(), row[1]);
        assert_eq!(Destination::MNEMONICS[usize::from(dst.code())], row[1]);
        // The table checks itself: a pin is "in" exactly when a register column shifts it in.
        for (column, name) in pin_names.iter().enumerate() {
            let used =
                row[2].contains(&format!("{name}in")) || row[3].contains(&format!("{name}in"));
            assert_eq!(row[5 + column] == "in", used, "{dst} {name}");
        }
        for model in four_bit_models().iter_mut() {
            // (A, B): distinct, and the same register (RAMA then shows the old word on Y).
            for (a, b) in [(4, 11), (11, 4), (6, 6)] {
                // Every F, Q and level on the shift pins; the old words of A and B (which only
                // Y under RAMA and the "-" columns show) from a few pairs.
                for bits in 0..1u32 << 13 {
                    let [f, q, pins] = [0, 4, 8].map(|i| bits >> i & 15);
                    let (old_a, old_b) = [(0, 15), (9, 6)][(bits >> 12) as usize];
                    let shift_in = shift_inputs_from_bits(pins);
                    let mut ram: [u32; 16] = std::array::from_fn(|reg| (reg as u32 * 7 + 3) & 15);
                    ram[a] = old_a;
                    ram[b] = old_b;
                    let old_ram_a = ram[a];
                    // F = D through DZ and OR.
                    let ctl = AluControl::new(Source::DZ, Function::OR, dst, a as u8, b as u8);
                    let after = model.cycle(&ram, q, &ctl, f, false, shift_in);
                    let at = || {
                        format!(
                            "{} {dst} A={a} B={b} F={f:X} Q={q:X} {shift_in:?}",
                            model.describe()
                        )
                    };
                    assert_eq!(after.out.f, f, "F, {}", at());
                    let y = match row[4] {
                        "F" => f,
                        "A" => old_ram_a,
                        other => panic!("unknown Y {other}"),
                    };
                    assert_eq!(after.out.y, y, "Y, {}", at());
                    let pins = [
                        after.out.shift.ram0,
                        after.out.shift.ram3,
                        after.out.shift.q0,
                        after.out.shift.q3,
                    ];
                    for (column, pin) in pins.iter().enumerate() {
                        let expected = match row[5 + column] {
                            "Z" | "in" => ShiftPin::HighZ,
                            name => ShiftPin::Drive(term(name, f, q, shift_in) != 0),
                        };
                        assert_eq!(*pin, expected, "{}, {}", pin_names[column], at());
                    }
                    let mut expected_ram = ram;
                    if let Some(value) = register_column(row[2], f, q, shift_in) {
                        expected_ram[b] = value;
                    }
                    let expected_q = register_column(row[3], f, q, shift_in).unwrap_or(q);
                    assert_eq!(after.ram, expected_ram, "RAM, {}", at());
                    assert_eq!(after.q, expected_q, "Q, {}", at());
                }
            }
        }
    }
}
