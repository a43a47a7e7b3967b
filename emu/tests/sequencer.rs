//! Every Am2910 instruction, passing and failing where that matters, with the exact sequence of
//! addresses (so the exact cycle count) and a snapshot of the text trace.

mod common;

use common::{W, addresses, machine_with, traced};
use emu::builder::ImageBuilder;
use emu::{Options, Recorder, StopReason};
use isa::am2901::{Destination as Dst, Function as Fun, Source as Src};
use isa::am2910::Instruction as Seq;
use isa::machine::MachineConfig;
use isa::microword::{CarryIn, Condition as Cc, DSource, Decoded, Polarity, StatusLoad, YDest};

/// A word that must never execute: it halts, and the address sequence shows it.
const TRAP: Decoded = Decoded {
    ydst: YDest::HALT,
    ..W
};
const HALT: Decoded = Decoded {
    ydst: YDest::HALT,
    ..W
};

fn on_z(seq: Seq, ba: u16) -> Decoded {
    Decoded {
        seq,
        cc: Cc::Z,
        ba,
        ..W
    }
}
fn on_not_z(seq: Seq, ba: u16) -> Decoded {
    Decoded {
        seq,
        cc: Cc::Z,
        pol: Polarity::FALSE,
        ba,
        ..W
    }
}

/// CJP, CJS, CRTN, CJV, JRP, JSRP, PUSH, CJPP, LDCT, CONT, each passing and failing.
#[test]
fn branches_calls_and_returns() {
    let mut b = ImageBuilder::new();
    let sub = 23;
    b.label("start");
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 0,
        sl: StatusLoad::LOAD,
        ..W
    }); // 0: Z=1
    b.word(on_z(Seq::CJP, 3)); // 1: pass
    b.word(TRAP); // 2
    b.word(on_not_z(Seq::CJP, 2)); // 3: fail
    b.word(on_z(Seq::CJS, sub)); // 4: pass, push 5
    b.word(on_not_z(Seq::CJS, 2)); // 5: fail
    b.word(Decoded {
        seq: Seq::CJV,
        cc: Cc::Z,
        pol: Polarity::FALSE,
        ..W
    }); // 6: fail
    b.word(Decoded {
        seq: Seq::CJV,
        cc: Cc::Z,
        ..W
    }); // 7: pass, to the vector (9)
    b.word(TRAP); // 8
    b.word(Decoded {
        seq: Seq::LDCT,
        ba: 12,
        ..W
    }); // 9: R = 12
    b.word(on_not_z(Seq::JRP, 2)); // 10: fail, to R
    b.word(TRAP); // 11
    b.word(on_z(Seq::JRP, 14)); // 12: pass, to D
    b.word(TRAP); // 13
    b.word(Decoded {
        seq: Seq::LDCT,
        ba: sub,
        ..W
    }); // 14: R = sub
    b.word(on_not_z(Seq::JSRP, 2)); // 15: fail, call R
    b.word(on_z(Seq::JSRP, sub)); // 16: pass, call D
    b.word(Decoded {
        seq: Seq::PUSH,
        ba: 3,
        ..W
    }); // 17: push 18, R = 3
    b.word(on_not_z(Seq::CJPP, 2)); // 18: fail, no pop
    b.word(on_z(Seq::CJPP, 21)); // 19: pass, pop
    b.word(TRAP); // 20
    b.word(on_not_z(Seq::CRTN, 0)); // 21: fail
    b.word(HALT); // 22
    b.label("sub");
    b.word(on_z(Seq::CRTN, 0)); // 23: return
    let config = MachineConfig {
        vector: 9,
        ..MachineConfig::default()
    };
    let mut m = machine_with(&b, config, Options::strict());
    let (trace, stop) = traced(&mut m, &mut Recorder::new(), 100);
    assert_eq!(stop.reason, StopReason::Halted);
    assert_eq!(
        addresses(&trace),
        [
            0, 1, 3, 4, 23, 5, 6, 7, 9, 10, 12, 14, 15, 23, 16, 23, 17, 18, 19, 21, 22
        ]
    );
    assert_eq!(stop.cycle, 21);
    assert_eq!(m.sequencer().stack(), &[] as &[u16]);
    assert_eq!(m.sequencer().register(), 3);
    insta::assert_snapshot!(trace);
}

/// RPCT, PUSH with RFCT, LOOP, TWB (all four outcomes), JMAP from the mailbox, JZ.
#[test]
fn loops_maps_and_reset() {
    let inc = |r: u8| Decoded {
        src: Src::ZB,
        alu: Fun::ADD,
        cin: CarryIn::ONE,
        dst: Dst::RAMF,
        b: r,
        ..W
    };
    let mut b = ImageBuilder::new();
    b.label("start");
    b.word(Decoded {
        seq: Seq::LDCT,
        ba: 2,
        ..W
    }); // 0: R = 2
    b.word(Decoded {
        seq: Seq::RPCT,
        ba: 1,
        ..inc(1)
    }); // 1: three times
    b.word(Decoded {
        seq: Seq::PUSH,
        ba: 1,
        ..W
    }); // 2: push 3, R = 1
    b.word(inc(2)); // 3
    b.word(Decoded {
        seq: Seq::RFCT,
        ..W
    }); // 4: back to 3 once, then pop
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 3,
        imm: 2,
        ..W
    }); // 5: r3 = 2
    b.word(Decoded {
        seq: Seq::PUSH,
        cc: Cc::TICK,
        ..W
    }); // 6: fails: push 7, R kept
    b.word(Decoded {
        src: Src::ZB,
        alu: Fun::SUBR,
        dst: Dst::RAMF,
        b: 3,
        sl: StatusLoad::LOAD,
        ..W
    }); // 7: r3 -= 1
    b.word(Decoded {
        seq: Seq::LOOP,
        cc: Cc::Z,
        ..W
    }); // 8: fail to 7, then pass
    b.word(Decoded {
        seq: Seq::LDCT,
        ba: 1,
        ..W
    }); // 9: R = 1
    b.word(Decoded {
        seq: Seq::PUSH,
        cc: Cc::TICK,
        ..W
    }); // 10: push 11
    b.word(Decoded {
        seq: Seq::TWB,
        cc: Cc::TICK,
        ba: 13,
        ..W
    }); // 11: fail R=1: F; fail R=0: D, pop
    b.word(TRAP); // 12
    b.word(Decoded {
        seq: Seq::PUSH,
        cc: Cc::TICK,
        ..W
    }); // 13: push 14
    b.word(Decoded {
        seq: Seq::TWB,
        cc: Cc::TICK,
        pol: Polarity::FALSE,
        ba: 12,
        ..W
    }); // 14: pass R=0: PC, pop
    // 15: the host's command word names the entry point; the same word takes it out.
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::RAMF,
        b: 4,
        dsrc: DSource::MBOX,
        seq: Seq::JMAP,
        ..W
    });
    b.word(TRAP); // 16
    b.label("again");
    b.word(Decoded { seq: Seq::JZ, ..W }); // 17: back to 0, stack cleared
    b.word(TRAP); // 18
    b.label("done");
    b.word(HALT); // 19
    let mut m = machine_with(&b, MachineConfig::default(), Options::strict());
    let mut host = Recorder::new();
    host.queue([0x0000_0011, 0xABCD_E013]);
    let (trace, stop) = traced(&mut m, &mut host, 200);
    assert_eq!(stop.reason, StopReason::Halted);
    let pass = [
        0, 1, 1, 1, 2, 3, 4, 3, 4, 5, 6, 7, 8, 7, 8, 9, 10, 11, 11, 13, 14, 15,
    ];
    let mut expected: Vec<u16> = pass.to_vec();
    expected.push(17);
    expected.extend(pass);
    expected.push(19);
    assert_eq!(addresses(&trace), expected);
    assert_eq!(stop.cycle, 46);
    assert_eq!(m.register(1), 6);
    assert_eq!(m.register(2), 4);
    assert_eq!(m.register(4), 0xABCD_E013);
    assert_eq!(m.sequencer().stack(), &[] as &[u16]);
    assert_eq!(m.events(), emu::EventCounts::default());
    insta::assert_snapshot!(trace);
}

/// A condition sees the status register as of the start of the cycle: the flags of the word
/// before, not of its own ALU operation; and a word without `sl=LOAD` keeps the old flags.
#[test]
fn conditions_see_flags_one_cycle_old() {
    let mut b = ImageBuilder::new();
    // 0: F = 0 and latch Z; its own CJP sees the reset status (Z clear): falls through.
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::NOP,
        sl: StatusLoad::LOAD,
        ..on_z(Seq::CJP, 3)
    });
    // 1: F = 1, not latched; sees Z set by word 0: jumps.
    b.word(Decoded {
        src: Src::DZ,
        alu: Fun::OR,
        dst: Dst::NOP,
        imm: 1,
        ..on_z(Seq::CJP, 4)
    });
    b.word(TRAP); // 2
    b.word(TRAP); // 3
    // 4: Z is still set (word 1 did not load it).
    b.word(on_z(Seq::CJP, 6));
    b.word(TRAP); // 5
    b.word(HALT); // 6
    let mut m = machine_with(&b, MachineConfig::default(), Options::default());
    let (trace, stop) = traced(&mut m, &mut Recorder::new(), 50);
    assert_eq!(stop.reason, StopReason::Halted);
    assert_eq!(addresses(&trace), [0, 1, 4, 6]);
    insta::assert_snapshot!(trace);
}
