//! The result: the bounds and their paths, as data (JSON through serde) and as text.

use crate::query::EndCycle;
use isa::image::SymbolMap;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;

/// A microstore address with its name.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Place {
    /// The address.
    pub address: u16,
    /// `label+offset` from the nearest global label at or below, or the address in hex when no
    /// label is below it.
    pub name: String,
}

impl Place {
    /// The place of `address`, named from `symbols`.
    pub fn new(symbols: &SymbolMap, address: u16) -> Place {
        let name = symbols
            .describe(usize::from(address))
            .unwrap_or_else(|| format!("{address:#05x}"));
        Place { address, name }
    }
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let hex = format!("{:#05x}", self.address);
        if self.name == hex {
            f.write_str(&hex)
        } else {
            write!(f, "{} ({hex})", self.name)
        }
    }
}

/// One item of a path: a word's cycle, or a run of identical repetitions (a loop).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Step {
    /// One word, one cycle.
    Word(Place),
    /// `body`, `times` times in a row.
    Repeat {
        /// How many times in a row.
        times: u64,
        /// What repeats.
        body: Vec<Step>,
    },
}

impl Step {
    /// The cycles the step takes.
    pub fn cycles(&self) -> u64 {
        match self {
            Step::Word(_) => 1,
            Step::Repeat { times, body } => times * body.iter().map(Step::cycles).sum::<u64>(),
        }
    }

    fn push_addresses(&self, out: &mut Vec<u16>) {
        match self {
            Step::Word(p) => out.push(p.address),
            Step::Repeat { times, body } => {
                for _ in 0..*times {
                    for s in body {
                        s.push_addresses(out);
                    }
                }
            }
        }
    }
}

/// How a path ends.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// Control reached this end word (counted as the path's last step only with
    /// [`EndCycle::Included`]).
    Reached(Place),
    /// The last step returned to the region's caller ([`crate::Returns::End`]).
    Returned,
}

impl fmt::Display for Ending {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ending::Reached(p) => write!(f, "{p}"),
            Ending::Returned => f.write_str("return to the caller"),
        }
    }
}

/// A path through the region: the counted words in order, loops compressed, and its end.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Path {
    /// The counted cycles, in order.
    pub steps: Vec<Step>,
    /// Where it ends.
    pub end: Ending,
}

impl Path {
    /// The path of these counted addresses (loops are compressed here).
    pub fn new(symbols: &SymbolMap, addresses: &[u16], end: Ending) -> Path {
        Path {
            steps: compress(symbols, addresses),
            end,
        }
    }

    /// The cycles the path takes: the number of counted words.
    pub fn cycles(&self) -> u64 {
        self.steps.iter().map(Step::cycles).sum()
    }

    /// The counted addresses, loops expanded.
    pub fn addresses(&self) -> Vec<u16> {
        let mut out = Vec::new();
        for s in &self.steps {
            s.push_addresses(&mut out);
        }
        out
    }
}

/// The result of a bound query.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Bound {
    /// The start of the region.
    pub from: Place,
    /// The ends of the region.
    pub to: Vec<Place>,
    /// Whether the end word's cycle is counted.
    pub end_cycle: EndCycle,
    /// The most cycles any counted path takes.
    pub worst_cycles: u64,
    /// The fewest cycles any counted path takes.
    pub best_cycles: u64,
    /// A path that takes `worst_cycles`.
    pub worst_path: Path,
    /// A path that takes `best_cycles`.
    pub best_path: Path,
    /// How many analysis states (program point, counter, stack, loop counts) were explored.
    pub states: usize,
}

impl Bound {
    /// The JSON form.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a bound always serializes")
    }
}

impl fmt::Display for Bound {
    /// The human rendering: the region, both bounds and the worst path, one word a line with
    /// its address and `label+offset` (a run of four or more consecutive addresses on one line),
    /// a loop as `N x {` ... `}`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let to: Vec<String> = self.to.iter().map(Place::to_string).collect();
        let to = if to.is_empty() {
            "a return".to_string()
        } else {
            to.join(", ")
        };
        let end = match self.end_cycle {
            EndCycle::Excluded => "the end word's cycle not counted",
            EndCycle::Included => "the end word's cycle counted",
        };
        writeln!(f, "from {} to {to} ({end})", self.from)?;
        writeln!(f, "worst case: {} cycles", self.worst_cycles)?;
        writeln!(f, "best case:  {} cycles", self.best_cycles)?;
        writeln!(f, "worst path ({} cycles):", self.worst_path.cycles())?;
        write_steps(f, &self.worst_path.steps, 1)?;
        writeln!(f, "  -> {}", self.worst_path.end)
    }
}

fn write_steps(f: &mut fmt::Formatter<'_>, steps: &[Step], depth: usize) -> fmt::Result {
    let indent = "  ".repeat(depth);
    let mut i = 0;
    while i < steps.len() {
        match &steps[i] {
            Step::Word(first) => {
                // A run of consecutive addresses is one line: `0x001..0x020  body .. body+31`.
                let mut last = first;
                let mut j = i + 1;
                while let Some(Step::Word(p)) = steps.get(j) {
                    if p.address != last.address.wrapping_add(1) {
                        break;
                    }
                    last = p;
                    j += 1;
                }
                if j - i >= RUN_LINE {
                    writeln!(
                        f,
                        "{indent}{:#05x}..{:#05x}  {} .. {}  ({} words)",
                        first.address,
                        last.address,
                        first.name,
                        last.name,
                        j - i
                    )?;
                    i = j;
                } else {
                    writeln!(f, "{indent}{:#05x}  {}", first.address, first.name)?;
                    i += 1;
                }
            }
            Step::Repeat { times, body } => {
                let per: u64 = body.iter().map(Step::cycles).sum();
                writeln!(f, "{indent}{times} x {{  ({per} cycles each)")?;
                write_steps(f, body, depth + 1)?;
                writeln!(f, "{indent}}}")?;
                i += 1;
            }
        }
    }
    Ok(())
}

/// The shortest run of consecutive addresses that the text shows as one line.
const RUN_LINE: usize = 4;

/// The longest run of words one repeat may span, in tokens (words or inner repeats).
const MAX_PERIOD: usize = 256;

/// Token ids: addresses are `0..4096`, repeats are interned above them.
const FIRST_REPEAT: u32 = 1 << 12;

/// Compresses runs of identical repetitions, innermost (shortest) first, until nothing changes.
/// Tokens are interned ids, so comparing two repeats is comparing two integers.
fn compress(symbols: &SymbolMap, addresses: &[u16]) -> Vec<Step> {
    let mut repeats: Vec<(Vec<u32>, u64)> = Vec::new();
    let mut ids: HashMap<(Vec<u32>, u64), u32> = HashMap::new();
    let mut seq: Vec<u32> = addresses.iter().map(|&a| u32::from(a)).collect();
    loop {
        let mut changed = false;
        let mut period = 1;
        while period <= MAX_PERIOD && 2 * period <= seq.len() {
            let mut out = Vec::with_capacity(seq.len());
            let mut i = 0;
            while i < seq.len() {
                let body = &seq[i..(i + period).min(seq.len())];
                let mut times = 1;
                while i + (times + 1) * period <= seq.len()
                    && seq[i + times * period..i + (times + 1) * period] == *body
                {
                    times += 1;
                }
                if times >= 2 {
                    let key = (body.to_vec(), times as u64);
                    let next = FIRST_REPEAT + repeats.len() as u32;
                    let id = *ids.entry(key.clone()).or_insert_with(|| {
                        repeats.push(key);
                        next
                    });
                    out.push(id);
                    i += times * period;
                    changed = true;
                } else {
                    out.push(seq[i]);
                    i += 1;
                }
            }
            seq = out;
            period += 1;
        }
        if !changed {
            break;
        }
    }
    let mut places: HashMap<u16, Place> = HashMap::new();
    expand(symbols, &seq, &repeats, &mut places)
}

fn expand(
    symbols: &SymbolMap,
    tokens: &[u32],
    repeats: &[(Vec<u32>, u64)],
    places: &mut HashMap<u16, Place>,
) -> Vec<Step> {
    tokens
        .iter()
        .map(|&t| {
            if t < FIRST_REPEAT {
                let a = t as u16;
                Step::Word(
                    places
                        .entry(a)
                        .or_insert_with(|| Place::new(symbols, a))
                        .clone(),
                )
            } else {
                let (body, times) = &repeats[(t - FIRST_REPEAT) as usize];
                Step::Repeat {
                    times: *times,
                    body: expand(symbols, body, repeats, places),
                }
            }
        })
        .collect()
}
