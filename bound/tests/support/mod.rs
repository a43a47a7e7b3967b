//! A tiny microprogram builder for the tests: words through `isa::microword::Decoded`, labels
//! into a `SymbolMap`, branch targets by label, resolved when the program is built.

// Each test file uses a different part of the builder.
#![allow(dead_code)]

use isa::am2910::Instruction;
use isa::image::{RomImage, Symbol, SymbolKind, SymbolMap};
use isa::microword::{Condition, CounterLoad, Decoded, Polarity, WORD_BITS, YDest};

/// One word being written: its fields and, if `ba` is a label, the label.
pub struct Word {
    pub address: u16,
    pub decoded: Decoded,
    pub target: Option<String>,
}

impl Word {
    /// Tests condition `cc` (pass when true).
    pub fn when(&mut self, cc: Condition) -> &mut Self {
        self.decoded.cc = cc;
        self
    }
    /// Tests condition `cc` (pass when false).
    pub fn unless(&mut self, cc: Condition) -> &mut Self {
        self.decoded.cc = cc;
        self.decoded.pol = Polarity::FALSE;
        self
    }
    /// The branch address field is the address of `label`.
    pub fn to(&mut self, label: &str) -> &mut Self {
        self.target = Some(label.to_string());
        self
    }
    /// The branch address field holds `value` (a count, or a literal address).
    pub fn ba(&mut self, value: u16) -> &mut Self {
        self.decoded.ba = value;
        self
    }
    /// Pulls /RLD low: the counter loads the branch address field.
    pub fn rld(&mut self) -> &mut Self {
        self.decoded.rld = CounterLoad::LOAD;
        self
    }
    /// Halts the clock.
    pub fn halt(&mut self) -> &mut Self {
        self.decoded.ydst = YDest::HALT;
        self
    }
}

/// A program under construction.
#[derive(Default)]
pub struct Program {
    here: u16,
    words: Vec<Word>,
    labels: Vec<(String, u16)>,
}

impl Program {
    pub fn new() -> Program {
        Program::default()
    }

    /// Continues at `address`.
    pub fn org(&mut self, address: u16) -> &mut Self {
        self.here = address;
        self
    }

    /// The address of the next word.
    pub fn here(&self) -> u16 {
        self.here
    }

    /// Names the next word's address.
    pub fn label(&mut self, name: &str) -> &mut Self {
        self.labels.push((name.to_string(), self.here));
        self
    }

    /// Appends a word with sequencer instruction `seq` and every other field at its default.
    pub fn op(&mut self, seq: Instruction) -> &mut Word {
        let address = self.here;
        self.here += 1;
        self.words.push(Word {
            address,
            decoded: Decoded {
                seq,
                ..Decoded::DEFAULT
            },
            target: None,
        });
        self.words.last_mut().expect("just pushed")
    }

    /// Appends `n` CONT words.
    pub fn conts(&mut self, n: usize) -> &mut Self {
        for _ in 0..n {
            self.op(Instruction::CONT);
        }
        self
    }

    /// The address of a label.
    pub fn address_of(&self, name: &str) -> u16 {
        self.labels
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no label {name}"))
            .1
    }

    /// The image and the symbol map.
    pub fn build(&self) -> (RomImage, SymbolMap) {
        let mut image = RomImage::new();
        for w in &self.words {
            let mut d = w.decoded;
            if let Some(t) = &w.target {
                d.ba = self.address_of(t);
            }
            assert!(
                image.set(usize::from(w.address), d.encode()).is_none(),
                "word {} twice",
                w.address
            );
        }
        let mut symbols: Vec<Symbol> = self
            .labels
            .iter()
            .map(|(name, a)| Symbol {
                name: name.clone(),
                value: i64::from(*a),
                kind: if name.contains('.') {
                    SymbolKind::Local
                } else {
                    SymbolKind::Label
                },
                defined_at: "test:1:1".to_string(),
            })
            .collect();
        symbols.sort_by_key(|s| s.value);
        let map = SymbolMap {
            word_bits: WORD_BITS,
            programmed: image.programmed_ranges(),
            symbols,
        };
        (image, map)
    }
}
