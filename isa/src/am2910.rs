//! The Am2910 microprogram controller (\[DS10\] Table I), bit-exact at the pins.
//!
//! The model is split the way the chip is used on a board:
//!
//! * [`Instruction::enable`] tells, from I3..I0 alone, which of /PL, /MAP, /VECT goes LOW, so the
//!   board can first put the right source on D;
//! * [`Sequencer::evaluate`] is the combinational part: Y and the enables for the current state
//!   and inputs (Y may depend on D);
//! * [`Sequencer::clock`] is the CP rising edge: uPC <- Y + CI, the stack push/pop/clear and the
//!   register/counter load/decrement. It returns [`Events`] for happenings the data sheet defines
//!   but that a correct microprogram should not cause (a push onto a full stack, a pop from an empty
//!   one, Y taken from an empty stack), so an emulator can offer a strict mode;
//! * [`Sequencer::step`] does both at once for the emulator's hot loop.
//!
//! Table I itself is data: [`Instruction::action`] gives the Y source, stack and register action
//! for a test result, and the tests check it line by line against `isa/tests/data/am2910/`.
//!
//! # Readings of the points the data sheet leaves open
//!
//! * **JZ and uPC.** Fig. 1 routes CLEAR to the Y multiplexer, not to the uPC register, so JZ
//!   puts 0 on Y and the uPC register loads 0 + CI like in any other cycle: with CI HIGH, the word
//!   at address 1 follows the word at address 0.
//! * **TOS of an empty stack** (after JZ, at power-on, or after the last pop) is undefined on the
//!   chip. Here it reads as [`EMPTY_TOS`] (0), and an instruction that selects F while the stack is
//!   empty reports [`Events::empty_stack_read`].
//! * **Pop from an empty stack** leaves SP at 0 and changes nothing else; it reports
//!   [`Events::pop_on_empty`].
//! * **Push onto a full stack** overwrites TOS and leaves SP unchanged; it reports
//!   [`Events::push_on_full`].
//! * **/FULL** is decoded from SP: it is LOW while the stack holds [`Variant::stack_depth`] items,
//!   that is from the cycle after the fifth (ninth) push on, stays LOW across overwriting pushes and
//!   goes HIGH again after a pop or JZ.
//! * **Register test before decrement, and /RLD.** The R = 0 test of RFCT, RPCT and TWB uses the
//!   register as it is before the edge. /RLD LOW loads D at the edge in any instruction and wins
//!   over hold, decrement and the instruction's own load; it does not change the R = 0 test of the
//!   same cycle. A decrement happens only when R != 0, so the counter never wraps by itself.
//! * **PUSH** always pushes and loads the register from D only when the test passes (this is the
//!   tenth conditional instruction of p. 6-165).
//! * **Widths.** Only the low 12 bits of D are used; Y, uPC, the register and the stack words are
//!   always 12 bits.
//! * **Power-on** state is undefined on the chip (boards force JZ during reset). [`Sequencer::new`]
//!   gives uPC = 0, R = 0 and an empty stack whose words are 0.
//! * **/OE** is not modelled: Y is always driven.

/// The sixteen Am2910 instructions, I3..I0. The discriminant is the code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Instruction {
    /// Jump zero (reset): Y = 0, clear the stack.
    JZ = 0,
    /// Conditional jump to subroutine at D.
    CJS = 1,
    /// Jump to the map address (D via /MAP).
    JMAP = 2,
    /// Conditional jump to D (pipeline).
    CJP = 3,
    /// Push uPC; conditionally load the counter.
    PUSH = 4,
    /// Conditional jump to subroutine at R (fail) or D (pass).
    JSRP = 5,
    /// Conditional jump to the vector (D via /VECT).
    CJV = 6,
    /// Conditional jump to R (fail) or D (pass).
    JRP = 7,
    /// Repeat loop from the stack while the counter is not zero.
    RFCT = 8,
    /// Repeat from D while the counter is not zero.
    RPCT = 9,
    /// Conditional return.
    CRTN = 10,
    /// Conditional jump to D and pop.
    CJPP = 11,
    /// Load the counter and continue.
    LDCT = 12,
    /// Test end of loop.
    LOOP = 13,
    /// Continue.
    CONT = 14,
    /// Three-way branch.
    TWB = 15,
}

impl Instruction {
    /// Every instruction, in code order.
    pub const ALL: [Instruction; 16] = [
        Self::JZ,
        Self::CJS,
        Self::JMAP,
        Self::CJP,
        Self::PUSH,
        Self::JSRP,
        Self::CJV,
        Self::JRP,
        Self::RFCT,
        Self::RPCT,
        Self::CRTN,
        Self::CJPP,
        Self::LDCT,
        Self::LOOP,
        Self::CONT,
        Self::TWB,
    ];
    /// The data sheet mnemonics, in code order.
    pub const MNEMONICS: [&'static str; 16] = [
        "JZ", "CJS", "JMAP", "CJP", "PUSH", "JSRP", "CJV", "JRP", "RFCT", "RPCT", "CRTN", "CJPP",
        "LDCT", "LOOP", "CONT", "TWB",
    ];
    /// The 4-bit code.
    pub const fn code(self) -> u8 {
        self as u8
    }
    /// The instruction for a 4-bit code (only the low four bits are used).
    pub const fn from_code(code: u8) -> Self {
        Self::ALL[(code & 15) as usize]
    }
    /// The data sheet mnemonic.
    pub const fn mnemonic(self) -> &'static str {
        Self::MNEMONICS[self as usize]
    }
}

impl core::fmt::Display for Instruction {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.mnemonic())
    }
}

/// Every 12-bit path of the chip (D, Y, uPC, register, stack) keeps only these bits.
pub const ADDRESS_MASK: u16 = 0x0FFF;

/// What F (the top of stack) reads as while the stack is empty; the chip leaves it undefined.
pub const EMPTY_TOS: u16 = 0;

/// The deepest stack of any variant ([`Variant::Am2910A`]).
pub const MAX_STACK_DEPTH: usize = 9;

/// Which of the three active-LOW enables goes LOW, telling the board which source drives D.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Enable {
    /// /PL: the pipeline register's branch address field drives D.
    PL,
    /// /MAP: the mapping PROM drives D (JMAP only).
    MAP,
    /// /VECT: the vector source drives D (CJV only).
    VECT,
}

impl Enable {
    /// Every enable, in pin order.
    pub const ALL: [Enable; 3] = [Self::PL, Self::MAP, Self::VECT];

    /// The data sheet name of the pin, without the overbar.
    pub const fn name(self) -> &'static str {
        match self {
            Self::PL => "PL",
            Self::MAP => "MAP",
            Self::VECT => "VECT",
        }
    }
}

/// The source the Y multiplexer selects (\[DS10\] Table I: PC, D, R, F, 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum YSource {
    /// The uPC register.
    PC,
    /// The D inputs.
    D,
    /// The register/counter.
    R,
    /// The top of the stack.
    F,
    /// All zeros (JZ).
    Zero,
}

impl YSource {
    /// Every source, in the order of Table I's legend.
    pub const ALL: [YSource; 5] = [Self::PC, Self::D, Self::R, Self::F, Self::Zero];

    /// The name Table I uses: `PC`, `D`, `R`, `F` or `0`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::PC => "PC",
            Self::D => "D",
            Self::R => "R",
            Self::F => "F",
            Self::Zero => "0",
        }
    }
}

/// What the stack does at the clock edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StackOp {
    /// Nothing changes.
    Hold,
    /// SP increments (unless the stack is full) and uPC is written to the new TOS.
    Push,
    /// SP decrements (unless the stack is empty).
    Pop,
    /// SP becomes 0 (JZ).
    Clear,
}

impl StackOp {
    /// Every stack action.
    pub const ALL: [StackOp; 4] = [Self::Hold, Self::Push, Self::Pop, Self::Clear];

    /// The lower-case name: `hold`, `push`, `pop` or `clear`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::Push => "push",
            Self::Pop => "pop",
            Self::Clear => "clear",
        }
    }
}

/// What the register/counter does at the clock edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RegisterOp {
    /// Nothing changes.
    Hold,
    /// The register loads D.
    Load,
    /// The counter decrements by one.
    Decrement,
}

impl RegisterOp {
    /// Every register action.
    pub const ALL: [RegisterOp; 3] = [Self::Hold, Self::Load, Self::Decrement];

    /// The lower-case name: `hold`, `load` or `dec`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::Load => "load",
            Self::Decrement => "dec",
        }
    }
}

/// One line of Table I: where Y comes from and what the stack and the register do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Action {
    /// The Y multiplexer's source.
    pub y: YSource,
    /// The stack action at the edge.
    pub stack: StackOp,
    /// The register/counter action at the edge (before any /RLD override).
    pub register: RegisterOp,
}

impl Action {
    const fn new(y: YSource, stack: StackOp, register: RegisterOp) -> Self {
        Self { y, stack, register }
    }
}

impl Instruction {
    /// Which enable goes LOW for this instruction: /MAP for JMAP, /VECT for CJV, /PL otherwise.
    ///
    /// It depends on I3..I0 only, so the board can learn which source drives D before it
    /// evaluates Y with that D.
    #[inline]
    pub const fn enable(self) -> Enable {
        match self {
            Self::JMAP => Enable::MAP,
            Self::CJV => Enable::VECT,
            _ => Enable::PL,
        }
    }

    /// Table I: the action for a test result (`pass`) and for the register being zero
    /// (`register_zero`, the value before any decrement). Instructions that do not test the
    /// register ignore `register_zero`; unconditional ones ignore `pass`. /RLD is not part of the
    /// table; [`Sequencer::action`] applies it.
    pub const fn action(self, pass: bool, register_zero: bool) -> Action {
        use RegisterOp::{Decrement, Hold as RHold, Load};
        use StackOp::{Clear, Hold, Pop, Push};
        use YSource::{D, F, PC, R, Zero};
        match (self, pass, register_zero) {
            (Self::JZ, _, _) => Action::new(Zero, Clear, RHold),
            (Self::CJS, false, _) => Action::new(PC, Hold, RHold),
            (Self::CJS, true, _) => Action::new(D, Push, RHold),
            (Self::JMAP, _, _) => Action::new(D, Hold, RHold),
            (Self::CJP, false, _) => Action::new(PC, Hold, RHold),
            (Self::CJP, true, _) => Action::new(D, Hold, RHold),
            (Self::PUSH, false, _) => Action::new(PC, Push, RHold),
            (Self::PUSH, true, _) => Action::new(PC, Push, Load),
            (Self::JSRP, false, _) => Action::new(R, Push, RHold),
            (Self::JSRP, true, _) => Action::new(D, Push, RHold),
            (Self::CJV, false, _) => Action::new(PC, Hold, RHold),
            (Self::CJV, true, _) => Action::new(D, Hold, RHold),
            (Self::JRP, false, _) => Action::new(R, Hold, RHold),
            (Self::JRP, true, _) => Action::new(D, Hold, RHold),
            (Self::RFCT, _, false) => Action::new(F, Hold, Decrement),
            (Self::RFCT, _, true) => Action::new(PC, Pop, RHold),
            (Self::RPCT, _, false) => Action::new(D, Hold, Decrement),
            (Self::RPCT, _, true) => Action::new(PC, Hold, RHold),
            (Self::CRTN, false, _) => Action::new(PC, Hold, RHold),
            (Self::CRTN, true, _) => Action::new(F, Pop, RHold),
            (Self::CJPP, false, _) => Action::new(PC, Hold, RHold),
            (Self::CJPP, true, _) => Action::new(D, Pop, RHold),
            (Self::LDCT, _, _) => Action::new(PC, Hold, Load),
            (Self::LOOP, false, _) => Action::new(F, Hold, RHold),
            (Self::LOOP, true, _) => Action::new(PC, Pop, RHold),
            (Self::CONT, _, _) => Action::new(PC, Hold, RHold),
            (Self::TWB, false, false) => Action::new(F, Hold, Decrement),
            (Self::TWB, true, false) => Action::new(PC, Pop, Decrement),
            (Self::TWB, false, true) => Action::new(D, Pop, RHold),
            (Self::TWB, true, true) => Action::new(PC, Pop, RHold),
        }
    }
}

/// Table I flattened for the hot path, indexed by [`action_index`].
const ACTIONS: [Action; 64] = {
    let mut table = [Action::new(YSource::Zero, StackOp::Clear, RegisterOp::Hold); 64];
    let mut index = 0;
    while index < 64 {
        let instruction = Instruction::from_code((index >> 2) as u8);
        table[index] = instruction.action(index & 2 != 0, index & 1 != 0);
        index += 1;
    }
    table
};

#[inline(always)]
const fn action_index(instruction: Instruction, pass: bool, register_zero: bool) -> usize {
    ((instruction as usize) << 2) | ((pass as usize) << 1) | (register_zero as usize)
}

/// The chip variant, which sets the stack depth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Variant {
    /// The Am2910: a five-word stack.
    Am2910,
    /// The Am2910A (and the InnovASIC IA2910A): a nine-word stack.
    Am2910A,
}

impl Variant {
    /// Both variants.
    pub const ALL: [Variant; 2] = [Self::Am2910, Self::Am2910A];

    /// The number of words the stack holds: 5 or 9.
    #[inline]
    pub const fn stack_depth(self) -> u8 {
        match self {
            Self::Am2910 => 5,
            Self::Am2910A => 9,
        }
    }
}

/// The pin levels the sequencer sees during one cycle. For every `bool`, `true` means HIGH.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Inputs {
    /// I3..I0.
    pub instruction: Instruction,
    /// CC, active LOW: with /CCEN LOW, CC HIGH fails the test and CC LOW passes it.
    pub cc: bool,
    /// /CCEN, active LOW: LOW enables the CC test; HIGH forces a pass whatever CC is.
    pub ccen_n: bool,
    /// /RLD, active LOW: LOW loads D into the register at the edge in any instruction, overriding
    /// hold, decrement and the instruction's own load.
    pub rld_n: bool,
    /// CI, active HIGH: the carry into the uPC incrementer. HIGH: uPC <- Y + 1; LOW: uPC <- Y
    /// (the word repeats).
    pub ci: bool,
    /// D11..D0, active HIGH; bits 15..12 are ignored.
    pub d: u16,
}

impl Inputs {
    /// The usual levels for `instruction`: CC LOW, /CCEN LOW (so the test passes), /RLD HIGH,
    /// CI HIGH, D = 0.
    #[inline]
    pub const fn new(instruction: Instruction) -> Self {
        Self {
            instruction,
            cc: false,
            ccen_n: false,
            rld_n: true,
            ci: true,
            d: 0,
        }
    }

    /// These inputs with D set.
    #[inline]
    pub const fn with_d(self, d: u16) -> Self {
        Self { d, ..self }
    }

    /// These inputs with the CC pin at `level` (`true` = HIGH).
    #[inline]
    pub const fn with_cc(self, level: bool) -> Self {
        Self { cc: level, ..self }
    }

    /// These inputs with the /CCEN pin at `level` (`true` = HIGH, forcing a pass).
    #[inline]
    pub const fn with_ccen_n(self, level: bool) -> Self {
        Self {
            ccen_n: level,
            ..self
        }
    }

    /// These inputs with the /RLD pin at `level` (`false` = LOW, loading the register).
    #[inline]
    pub const fn with_rld_n(self, level: bool) -> Self {
        Self {
            rld_n: level,
            ..self
        }
    }

    /// These inputs with the CI pin at `level` (`true` = HIGH, incrementing).
    #[inline]
    pub const fn with_ci(self, level: bool) -> Self {
        Self { ci: level, ..self }
    }

    /// Whether the condition test passes: it fails only when /CCEN is LOW and CC is HIGH.
    #[inline]
    pub const fn condition_passes(&self) -> bool {
        self.ccen_n || !self.cc
    }
}

/// The pin levels the sequencer drives. For every `bool`, `true` means HIGH.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Outputs {
    /// Y11..Y0, the next microprogram address; bits 15..12 are always 0.
    pub y: u16,
    /// /PL, active LOW.
    pub pl_n: bool,
    /// /MAP, active LOW.
    pub map_n: bool,
    /// /VECT, active LOW.
    pub vect_n: bool,
    /// /FULL, active LOW: LOW while the stack holds as many words as it can.
    pub full_n: bool,
}

impl Outputs {
    /// The enable that is LOW (exactly one of /PL, /MAP, /VECT always is).
    #[inline]
    pub const fn enable(&self) -> Enable {
        if !self.map_n {
            Enable::MAP
        } else if !self.vect_n {
            Enable::VECT
        } else {
            Enable::PL
        }
    }
}

/// Happenings at one edge that the data sheet defines but a correct microprogram avoids.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Events {
    /// A push onto a full stack: TOS was overwritten and SP did not move.
    pub push_on_full: bool,
    /// A pop from an empty stack: SP stayed at 0.
    pub pop_on_empty: bool,
    /// Y was taken from F while the stack was empty, so Y was [`EMPTY_TOS`] (undefined on the chip).
    pub empty_stack_read: bool,
}

impl Events {
    /// No event.
    pub const NONE: Events = Events {
        push_on_full: false,
        pop_on_empty: false,
        empty_stack_read: false,
    };

    /// Whether any event happened.
    #[inline]
    pub const fn any(&self) -> bool {
        // Without short-circuit: one test of three flags, no branch each.
        self.push_on_full | self.pop_on_empty | self.empty_stack_read
    }
}

/// The Am2910's state: uPC, register/counter, stack and stack pointer.
///
/// SP counts the words on the stack (0 = empty, [`Variant::stack_depth`] = full) and so points to
/// the last word written, 1-based. /FULL is decoded from it. Two states are equal when everything
/// observable is: variant, uPC, register and the words on the stack (not stale words above SP).
#[derive(Clone, Debug)]
pub struct Sequencer {
    variant: Variant,
    depth: u8,
    upc: u16,
    register: u16,
    stack_pointer: u8,
    /// Slot 0 always holds [`EMPTY_TOS`]; the words sit in 1..=SP, so `stack[SP]` is F for any
    /// SP. Sixteen slots let an index masked to four bits never go out of bounds.
    stack: [u16; STACK_SLOTS],
}

const STACK_SLOTS: usize = 16;
const STACK_INDEX_MASK: usize = STACK_SLOTS - 1;
const _: () = assert!(MAX_STACK_DEPTH < STACK_SLOTS);

impl PartialEq for Sequencer {
    fn eq(&self, other: &Self) -> bool {
        self.variant == other.variant
            && self.upc == other.upc
            && self.register == other.register
            && self.stack() == other.stack()
    }
}

impl Eq for Sequencer {}

impl core::hash::Hash for Sequencer {
    fn hash<H: core::hash::Hasher>(&self, state: &mut H) {
        self.variant.hash(state);
        self.upc.hash(state);
        self.register.hash(state);
        self.stack().hash(state);
    }
}

impl Sequencer {
    /// The power-on state (undefined on the chip): uPC = 0, R = 0, an empty stack of zeros.
    pub const fn new(variant: Variant) -> Self {
        Self {
            variant,
            depth: variant.stack_depth(),
            upc: 0,
            register: 0,
            stack_pointer: 0,
            stack: [EMPTY_TOS; STACK_SLOTS],
        }
    }

    /// This state with uPC set (low 12 bits), for tests and debuggers.
    pub const fn with_upc(mut self, upc: u16) -> Self {
        self.upc = upc & ADDRESS_MASK;
        self
    }

    /// This state with the register/counter set (low 12 bits), for tests and debuggers.
    pub const fn with_register(mut self, register: u16) -> Self {
        self.register = register & ADDRESS_MASK;
        self
    }

    /// This state with the stack emptied and then `words` pushed in order, bottom first (low 12
    /// bits each). Pushing more words than the stack holds overwrites TOS as the chip does.
    pub fn with_stack(mut self, words: &[u16]) -> Self {
        self.stack_pointer = 0;
        for &word in words {
            self.push(word & ADDRESS_MASK);
        }
        self
    }

    /// The chip variant.
    #[inline]
    pub const fn variant(&self) -> Variant {
        self.variant
    }

    /// The uPC register.
    #[inline]
    pub const fn upc(&self) -> u16 {
        self.upc
    }

    /// The register/counter.
    #[inline]
    pub const fn register(&self) -> u16 {
        self.register
    }

    /// The stack pointer: the number of words on the stack.
    #[inline]
    pub const fn stack_pointer(&self) -> u8 {
        self.stack_pointer
    }

    /// The words on the stack, bottom first; the last one is TOS.
    #[inline]
    pub fn stack(&self) -> &[u16] {
        let top = usize::from(self.stack_pointer);
        self.stack.get(1..=top).unwrap_or(&[])
    }

    /// F, the top of the stack, or [`EMPTY_TOS`] when the stack is empty.
    #[inline]
    pub fn tos(&self) -> u16 {
        self.stack[usize::from(self.stack_pointer) & STACK_INDEX_MASK]
    }

    /// Whether the stack holds as many words as it can (/FULL LOW).
    #[inline]
    pub const fn is_full(&self) -> bool {
        self.stack_pointer >= self.depth
    }

    /// The Table I action this cycle for these inputs, with the /RLD override applied to the
    /// register action.
    #[inline]
    pub fn action(&self, inputs: &Inputs) -> Action {
        let mut action = ACTIONS[action_index(
            inputs.instruction,
            inputs.condition_passes(),
            self.register == 0,
        )];
        if !inputs.rld_n {
            action.register = RegisterOp::Load;
        }
        action
    }

    #[inline]
    fn select_y(&self, source: YSource, d: u16) -> u16 {
        // A match measured faster here than indexing an array of the five inputs.
        match source {
            YSource::PC => self.upc,
            YSource::D => d & ADDRESS_MASK,
            YSource::R => self.register,
            YSource::F => self.tos(),
            YSource::Zero => 0,
        }
    }

    #[inline]
    fn outputs(&self, instruction: Instruction, y: u16) -> Outputs {
        let enable = instruction.enable();
        Outputs {
            y,
            pl_n: !matches!(enable, Enable::PL),
            map_n: !matches!(enable, Enable::MAP),
            vect_n: !matches!(enable, Enable::VECT),
            full_n: !self.is_full(),
        }
    }

    /// The combinational outputs for the current state and these inputs: Y and the enables.
    #[inline]
    pub fn evaluate(&self, inputs: &Inputs) -> Outputs {
        let action = self.action(inputs);
        self.outputs(inputs.instruction, self.select_y(action.y, inputs.d))
    }

    /// The CP rising edge: uPC <- Y + CI (12 bits), the stack and register actions of Table I.
    #[inline]
    pub fn clock(&mut self, inputs: &Inputs) -> Events {
        self.step(inputs).1
    }

    /// [`evaluate`](Self::evaluate) and then [`clock`](Self::clock) in one pass: the outputs
    /// before the edge and the events at it.
    #[inline]
    pub fn step(&mut self, inputs: &Inputs) -> (Outputs, Events) {
        let (_, outputs, events) = self.step_action(inputs);
        (outputs, events)
    }

    /// The edge of a cycle whose Table I line is Y = uPC with the stack and the register held
    /// (CONT, a failed CJP, ...; `/RLD` HIGH), the commonest one: uPC <- uPC + CI. Returns Y
    /// (the uPC before the edge). The same as [`step`](Self::step) with such inputs; no event.
    #[inline(always)]
    pub fn advance(&mut self, ci: bool) -> u16 {
        let y = self.upc;
        self.upc = y.wrapping_add(u16::from(ci)) & ADDRESS_MASK;
        y
    }

    /// [`step`](Self::step), also returning the Table I line it applied ([`action`](Self::action)
    /// before the edge), for a caller that reports it.
    #[inline(always)]
    pub fn step_action(&mut self, inputs: &Inputs) -> (Action, Outputs, Events) {
        let action = self.action(inputs);
        let y = self.select_y(action.y, inputs.d);
        let outputs = self.outputs(inputs.instruction, y);
        let mut events = Events {
            empty_stack_read: matches!(action.y, YSource::F) && self.stack_pointer == 0,
            ..Events::NONE
        };
        // The stack sees the uPC from before the edge: the address of this word plus CI.
        match action.stack {
            StackOp::Hold => {}
            StackOp::Push => events.push_on_full = self.push(self.upc),
            StackOp::Pop => events.pop_on_empty = self.pop(),
            StackOp::Clear => self.stack_pointer = 0,
        }
        self.register = match action.register {
            RegisterOp::Hold => self.register,
            RegisterOp::Load => inputs.d & ADDRESS_MASK,
            RegisterOp::Decrement => self.register.wrapping_sub(1) & ADDRESS_MASK,
        };
        self.upc = y.wrapping_add(u16::from(inputs.ci)) & ADDRESS_MASK;
        (action, outputs, events)
    }

    /// Pushes `word`; returns whether the stack was full (TOS overwritten, SP unchanged).
    #[inline]
    fn push(&mut self, word: u16) -> bool {
        let full = self.is_full();
        if !full {
            self.stack_pointer += 1;
        }
        // SP >= 1 here, so slot 0 (the empty-stack value) is never written.
        self.stack[usize::from(self.stack_pointer) & STACK_INDEX_MASK] = word;
        full
    }

    /// Pops; returns whether the stack was empty (SP stays 0).
    #[inline]
    fn pop(&mut self) -> bool {
        let empty = self.stack_pointer == 0;
        if !empty {
            self.stack_pointer -= 1;
        }
        empty
    }
}
