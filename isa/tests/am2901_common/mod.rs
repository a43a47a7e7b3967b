//! Helpers shared by the `am2901_*` tests: a seeded PRNG, Fig. 9 written out as printed, and a
//! word-wide reference model. None of it calls into `isa::am2901` for a result.
#![allow(dead_code)] // each test file uses a part

use isa::am2901::{
    AluControl, AluFlags, AluOutputs, Destination, Function, ShiftInputs, ShiftPin, ShiftPins,
    Source,
};

/// SplitMix64: small, seeded, good enough to spread test vectors.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }
    pub fn bool(&mut self) -> bool {
        self.next_u64() >> 63 != 0
    }
    pub fn shift_inputs(&mut self) -> ShiftInputs {
        let bits = self.next_u32();
        shift_inputs_from_bits(bits)
    }
    /// A word that often makes long carry, borrow and propagate chains with `base`: `base`
    /// itself, its complement, its neighbours, the extremes, or anything.
    pub fn word_near(&mut self, base: u32, mask: u32) -> u32 {
        let value = match self.below(10) {
            0 => base,
            1 => !base,
            2 => base.wrapping_add(1),
            3 => (!base).wrapping_add(1),
            4 => 0,
            5 => mask,
            6 => (mask >> 1) + 1, // the MSB alone
            _ => self.next_u32(),
        };
        value & mask
    }
}

/// RAM0, RAM3, Q0, Q3 from bits 0..3.
pub fn shift_inputs_from_bits(bits: u32) -> ShiftInputs {
    ShiftInputs {
        ram0: bits & 1 != 0,
        ram3: bits & 2 != 0,
        q0: bits & 4 != 0,
        q3: bits & 8 != 0,
    }
}

/// Every (source, function, destination), in code order.
pub fn all_controls() -> impl Iterator<Item = (Source, Function, Destination)> {
    Source::ALL.into_iter().flat_map(|src| {
        Function::ALL.into_iter().flat_map(move |func| {
            Destination::ALL
                .into_iter()
                .map(move |dst| (src, func, dst))
        })
    })
}

/// /P, /G, Cn+4 and OVR of one slice as Fig. 9 prints them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrintedFlags {
    pub p_bar: bool,
    pub g_bar: bool,
    pub cn4: bool,
    pub ovr: bool,
}

/// Fig. 9, transcribed literally: Pi = Ri + Si, Gi = RiSi after the complement the footnotes
/// prescribe (R for SUBR, NOTRS and EXOR, S for SUBS), then one row per function code.
pub fn printed_flags(function_code: u8, r: u8, s: u8, cn: bool) -> PrintedFlags {
    let r = if matches!(function_code, 1 | 5 | 6) {
        !r
    } else {
        r
    } & 15;
    let s = if function_code == 2 { !s } else { s } & 15;
    let bit = |x: u8, i: u8| (x >> i) & 1 == 1;
    let [p0, p1, p2, p3] = [0, 1, 2, 3].map(|i| bit(r, i) | bit(s, i));
    let [g0, g1, g2, g3] = [0, 1, 2, 3].map(|i| bit(r, i) & bit(s, i));
    let c4 = g3 | (p3 & g2) | (p3 & p2 & g1) | (p3 & p2 & p1 & g0) | (p3 & p2 & p1 & p0 & cn);
    let c3 = g2 | (p2 & g1) | (p2 & p1 & g0) | (p2 & p1 & p0 & cn);
    match function_code {
        0..=2 => PrintedFlags {
            p_bar: !(p3 & p2 & p1 & p0),
            g_bar: !(g3 | (p3 & g2) | (p3 & p2 & g1) | (p3 & p2 & p1 & g0)),
            cn4: c4,
            ovr: c3 ^ c4,
        },
        3 => {
            let cn4 = !(p3 & p2 & p1 & p0) | cn;
            PrintedFlags {
                p_bar: false,
                g_bar: p3 & p2 & p1 & p0,
                cn4,
                ovr: cn4,
            }
        }
        4 | 5 => {
            let cn4 = g3 | g2 | g1 | g0 | cn;
            PrintedFlags {
                p_bar: false,
                g_bar: !(g3 | g2 | g1 | g0),
                cn4,
                ovr: cn4,
            }
        }
        _ => {
            let (np0, np1, np2, np3) = (!p0, !p1, !p2, !p3);
            let (ng0, ng1, ng2, ng3) = (!g0, !g1, !g2, !g3);
            let low = np2 | (ng2 & np1) | (ng2 & ng1 & np0) | (ng2 & ng1 & ng0 & cn);
            let high = np3
                | (ng3 & np2)
                | (ng3 & ng2 & np1)
                | (ng3 & ng2 & ng1 & np0)
                | (ng3 & ng2 & ng1 & ng0 & cn);
            PrintedFlags {
                p_bar: g3 | g2 | g1 | g0,
                g_bar: g3 | (p3 & g2) | (p3 & p2 & g1) | (p3 & p2 & p1 & p0),
                cn4: !(g3 | (p3 & g2) | (p3 & p2 & g1) | (p3 & p2 & p1 & p0 & (g0 | !cn))),
                ovr: low ^ high,
            }
        }
    }
}

/// A word of `bits` bits computed word-wide, for checking the models against.
///
/// F and, for ADD, SUBR and SUBS, C and V come from u64 arithmetic (V by the sign rule). The
/// logic functions have no word-wide arithmetic meaning for C and V; for them the reference
/// carries Fig. 9's printed Cn+4 from nibble to nibble and takes the MSB nibble's printed OVR.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reference {
    pub bits: u32,
    pub ram: [u32; 16],
    pub q: u32,
}

impl Reference {
    pub fn new(bits: u32) -> Self {
        Self {
            bits,
            ram: [0; 16],
            q: 0,
        }
    }

    pub fn mask(&self) -> u64 {
        (1u64 << self.bits) - 1
    }

    fn signed(&self, x: u64) -> i64 {
        let shift = 64 - self.bits;
        ((x << shift) as i64) >> shift
    }

    pub fn evaluate(&self, ctl: &AluControl, d: u32, cn: bool) -> AluOutputs {
        let mask = self.mask();
        let a = u64::from(self.ram[usize::from(ctl.a & 15)]);
        let b = u64::from(self.ram[usize::from(ctl.b & 15)]);
        let q = u64::from(self.q);
        let d = u64::from(d) & mask;
        let (r, s) = match ctl.src.code() {
            0 => (a, q),
            1 => (a, b),
            2 => (0, q),
            3 => (0, b),
            4 => (0, a),
            5 => (d, a),
            6 => (d, q),
            _ => (d, 0),
        };
        let c = u64::from(cn);
        let not = |x: u64| !x & mask;
        let msb = self.bits - 1;
        let arithmetic = |x: u64, y: u64, signed_value: i64| {
            let sum = x + y + c;
            let range = -(1i64 << msb)..(1i64 << msb);
            (
                sum & mask,
                sum >> self.bits != 0,
                !range.contains(&signed_value),
            )
        };
        let (f, carry, overflow) = match ctl.func.code() {
            0 => arithmetic(r, s, self.signed(r) + self.signed(s) + c as i64),
            1 => arithmetic(not(r), s, self.signed(s) - self.signed(r) - 1 + c as i64),
            2 => arithmetic(r, not(s), self.signed(r) - self.signed(s) - 1 + c as i64),
            code => {
                let f = match code {
                    3 => r | s,
                    4 => r & s,
                    5 => not(r) & s,
                    6 => r ^ s,
                    _ => not(r ^ s),
                };
                let (carry, overflow) = self.printed_ripple(code, r, s, cn);
                (f, carry, overflow)
            }
        };
        let y = if ctl.dst.code() == 2 { a } else { f };
        let f_msb = (f >> msb) & 1 != 0;
        let q_msb = (q >> msb) & 1 != 0;
        let drive = |on: bool, level: bool| {
            if on {
                ShiftPin::Drive(level)
            } else {
                ShiftPin::HighZ
            }
        };
        let down = matches!(ctl.dst.code(), 4 | 5);
        let up = matches!(ctl.dst.code(), 6 | 7);
        AluOutputs {
            y: y as u32,
            f: f as u32,
            flags: AluFlags {
                c: carry,
                v: overflow,
                n: f_msb,
                z: f == 0,
            },
            shift: ShiftPins {
                ram0: drive(down, f & 1 != 0),
                ram3: drive(up, f_msb),
                q0: drive(down, q & 1 != 0),
                q3: drive(up, q_msb),
            },
        }
    }

    /// Cn+4 carried through the nibbles with the printed equations, and the MSB nibble's OVR.
    fn printed_ripple(&self, code: u8, r: u64, s: u64, cn: bool) -> (bool, bool) {
        let mut carry = cn;
        let mut overflow = false;
        for k in 0..self.bits / 4 {
            let flags = printed_flags(
                code,
                (r >> (4 * k)) as u8 & 15,
                (s >> (4 * k)) as u8 & 15,
                carry,
            );
            carry = flags.cn4;
            overflow = flags.ovr;
        }
        (carry, overflow)
    }

    pub fn clock(&mut self, ctl: &AluControl, f: u32, shift_in: ShiftInputs) {
        let mask = self.mask() as u32;
        let msb = self.bits - 1;
        let f = f & mask;
        let b = usize::from(ctl.b & 15);
        let q = self.q;
        match ctl.dst.code() {
            2 | 3 => self.ram[b] = f,
            4 | 5 => self.ram[b] = (f >> 1) | (u32::from(shift_in.ram3) << msb),
            6 | 7 => self.ram[b] = ((f << 1) & mask) | u32::from(shift_in.ram0),
            _ => {}
        }
        match ctl.dst.code() {
            0 => self.q = f,
            4 => self.q = (q >> 1) | (u32::from(shift_in.q3) << msb),
            6 => self.q = ((q << 1) & mask) | u32::from(shift_in.q0),
            _ => {}
        }
    }
}
