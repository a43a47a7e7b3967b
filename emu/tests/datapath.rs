//! Every Am2901 destination and every shift linkage, composed as the board wires them: values
//! against an independent statement of the linkage table, exact cycle counts, a trace snapshot.

mod common;

use common::{W, machine, traced};
use emu::builder::ImageBuilder;
use emu::{Recorder, StopReason};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::microword::{CarryIn, DSource, Decoded, Linkage, StatusLoad, YDest};

const F: u32 = 0x8000_0001;
const Q: u32 = 0x4000_0003;

/// Sets r1 = F and q = Q and the status carry, then one word `dst`/`shift` with F = r1 (an add
/// of zero: no overflow, so the true sign is F's MSB), then halts.
fn one_shift(dst: Dst, shift: Linkage, carry: bool) -> (u32, u32, u64) {
    let mut b = ImageBuilder::new();
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 1,
        dsrc: DSource::IMMH,
        imm: 0x8000,
        ..W
    });
    b.word(Decoded {
        src: Src::DA,
        alu: Fun::OR,
        dst: Dst::RAMF,
        a: 1,
        b: 1,
        imm: 1,
        ..W
    });
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::QREG,
        dsrc: DSource::IMMH,
        imm: 0x4000,
        ..W
    });
    b.word(Decoded {
        src: Src::DQ,
        alu: Fun::OR,
        dst: Dst::QREG,
        imm: 3,
        ..W
    });
    // Status C: all ones + 1 carries out; 0 + 0 does not.
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::ADD,
        dst: Dst::NOP,
        imm: if carry { 0xFFFF } else { 0 },
        cin: if carry { CarryIn::ONE } else { CarryIn::ZERO },
        sl: StatusLoad::LOAD,
        ..W
    });
    b.word(Decoded {
        src: Src::ZA,
        alu: Fun::ADD,
        dst,
        a: 1,
        b: 2,
        shift,
        ..W
    });
    b.word(Decoded {
        ydst: YDest::HALT,
        ..W
    });
    let mut m = machine(&b);
    let stop = m.run_for(100);
    assert_eq!(stop.reason, StopReason::Halted);
    (m.register(2), m.q(), stop.cycle)
}

/// The linkage, as `isa::microword::Linkage` documents it: (into RAM, into Q) for a down or up
/// shift of F with Q beside it.
fn expected_ins(shift: Linkage, down: bool, carry: bool) -> (u32, u32) {
    let (f0, fm, q0, qm) = (F & 1, F >> 31, Q & 1, Q >> 31);
    let sign = fm; // F msb xor OVR, OVR = 0 here
    let c = u32::from(carry);
    match (shift, down) {
        (Linkage::ZERO, _) => (0, 0),
        (Linkage::ONE, _) => (1, 1),
        (Linkage::ARITH, true) => (sign, 0),
        (Linkage::ARITH, false) => (0, 0),
        (Linkage::ROT, true) => (f0, q0),
        (Linkage::ROT, false) => (fm, qm),
        (Linkage::CY, _) => (c, 0),
        (Linkage::DZERO, true) => (0, f0),
        (Linkage::DZERO, false) => (qm, 0),
        (Linkage::DARITH, true) => (sign, f0),
        (Linkage::DARITH, false) => (qm, 0),
        (Linkage::DROT, true) => (q0, f0),
        (Linkage::DROT, false) => (qm, fm),
    }
}

#[test]
fn every_shift_destination_with_every_linkage() {
    for &shift in Linkage::ALL {
        for carry in [false, true] {
            for dst in [Dst::RAMQD, Dst::RAMD, Dst::RAMQU, Dst::RAMU] {
                let down = matches!(dst, Dst::RAMQD | Dst::RAMD);
                let (ram_in, q_in) = expected_ins(shift, down, carry);
                let (ram, q, cycles) = one_shift(dst, shift, carry);
                let want_ram = if down {
                    (F >> 1) | (ram_in << 31)
                } else {
                    (F << 1) | ram_in
                };
                let want_q = match dst {
                    Dst::RAMQD => (Q >> 1) | (q_in << 31),
                    Dst::RAMQU => (Q << 1) | q_in,
                    _ => Q,
                };
                assert_eq!(ram, want_ram, "{dst} {shift} carry={carry}: RAM");
                assert_eq!(q, want_q, "{dst} {shift} carry={carry}: Q");
                assert_eq!(cycles, 7);
            }
        }
    }
}

/// QREG, NOP, RAMA, RAMF, and the shifts once each, traced.
#[test]
fn every_destination_traced() {
    let mut b = ImageBuilder::new();
    b.label("dest");
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 1,
        imm: 0x1234,
        ..W
    }); // RAMF
    b.word(Decoded {
        src: Src::DA,
        alu: Fun::ADD,
        dst: Dst::QREG,
        a: 1,
        imm: 1,
        ..W
    }); // Q = r1 + 1
    b.word(Decoded {
        src: Src::ZQ,
        alu: Fun::OR,
        dst: Dst::NOP,
        ..W
    }); // Y = Q, nothing written
    b.word(Decoded {
        src: Src::AQ,
        alu: Fun::ADD,
        dst: Dst::RAMA,
        a: 1,
        b: 2,
        ..W
    }); // r2 = r1 + q, Y = r1
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::OR,
        dst: Dst::RAMD,
        b: 2,
        shift: Linkage::ROT,
        ..W
    });
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::OR,
        dst: Dst::RAMU,
        b: 2,
        shift: Linkage::ONE,
        ..W
    });
    b.word(Decoded {
        src: Src::ZA,
        alu: Fun::OR,
        dst: Dst::RAMQD,
        a: 1,
        b: 3,
        shift: Linkage::DZERO,
        ..W
    });
    b.word(Decoded {
        src: Src::ZA,
        alu: Fun::OR,
        dst: Dst::RAMQU,
        a: 1,
        b: 4,
        shift: Linkage::DROT,
        ..W
    });
    b.word(Decoded {
        src: Src::AB,
        alu: Fun::SUBS,
        cin: CarryIn::ONE,
        dst: Dst::NOP,
        a: 1,
        b: 1,
        sl: StatusLoad::LOAD,
        ..W
    });
    b.word(Decoded {
        src: Src::AB,
        alu: Fun::EXNOR,
        dst: Dst::RAMF,
        a: 1,
        b: 5,
        ..W
    });
    b.word(Decoded {
        ydst: YDest::HALT,
        ..W
    });
    let mut m = machine(&b);
    let (trace, stop) = traced(&mut m, &mut Recorder::new(), 100);
    assert_eq!(stop.cycle, 11);
    assert_eq!(m.register(1), 0x1234);
    assert_eq!(
        m.register(2),
        ((0x1234 + 0x1235) >> 1 | 0x8000_0000) << 1 | 1
    );
    assert_eq!(m.register(5), !0x1234u32, "EXNOR with r5 = 0");
    assert!(m.status().z && m.status().c, "r1 - r1 = 0 with no borrow");
    insta::assert_snapshot!(trace);
}
