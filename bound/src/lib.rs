//! Static worst-case cycle bounds of a microprogram, from its control-flow graph.
//!
//! The product must show that one tracking iteration and one 0.1 mm increment fit their cycle
//! budgets on *every* path through the microcode, not only on the paths a test happens to take.
//! [`analyze`] gives, for a region of the program ([`Query`]), the most and the fewest cycles any
//! path through it takes and a path for each ([`Bound`]), or says why there is no bound
//! ([`Error`]).
//!
//! # The model
//!
//! Every microword takes one cycle. The next address of a word comes from Am2910 Table I
//! ([`isa::am2910::Instruction::action`]), so the analysis and the emulator share one reading of
//! the data sheet:
//!
//! * a test with `cc=ALWAYS` passes; any other condition may pass or fail (flags and live inputs
//!   are not tracked);
//! * the register/counter is tracked along each path as a known constant or unknown: `LDCT`, a
//!   passing `PUSH` and any word with `rld=LOAD` load it from `ba`; `RPCT`, `RFCT` and `TWB`
//!   test it before they decrement it, so a loop preloaded with N runs exactly N + 1 passes;
//! * the stack holds the return addresses pushed inside the region (the uPC, the word's address
//!   plus one): `CJS`/`JSRP` call, `CRTN` returns where its caller pushed, `RFCT`, `LOOP` and
//!   `TWB` loop back to the top of the stack; a subroutine is analysed in the context of each
//!   call, so its own branches and loops are bounded for that call;
//! * `JMAP` goes to the query's map targets, a passing `CJV` to its vector targets, `JZ` to 0;
//! * a word with `ydst=HALT` stops the clock: paths that halt do not reach an end.
//!
//! The analysis state is (address, counter, stack, counts of annotated loops). The graph of
//! reachable states is finite, and it is acyclic exactly when every loop on the way is bounded:
//! a counter loop with a known count changes the counter each pass, an annotated loop its count.
//! A cycle in it is a loop that nothing bounds, reported with its address range
//! ([`Error::UnboundedLoop`]); the query can exclude it ([`Exclusion`]) or bound it
//! ([`LoopBound`]). The bounds are the longest and the shortest paths in that graph.
//!
//! # Example
//!
//! ```
//! use bound::{Query, analyze};
//! use isa::am2910::Instruction;
//! use isa::image::{RomImage, SymbolMap};
//! use isa::microword::Decoded;
//!
//! // 0: LDCT 3; 1: RPCT 1 (four passes); 2: end.
//! let mut image = RomImage::new();
//! let words = [(Instruction::LDCT, 3), (Instruction::RPCT, 1), (Instruction::CONT, 0)];
//! for (address, (seq, ba)) in words.into_iter().enumerate() {
//!     image.set(address, Decoded { seq, ba, ..Decoded::DEFAULT }.encode());
//! }
//! let bound = analyze(&image, &SymbolMap::default(), &Query::new(0, 2)).unwrap();
//! assert_eq!((bound.worst_cycles, bound.best_cycles), (5, 5));
//! ```

mod error;
mod query;
mod report;
mod search;
mod step;

pub use error::{Error, LoopCause, UnboundedLoop};
pub use query::{
    DEFAULT_MAX_STATES, EndCycle, Exclusion, LOOP_BOUND_SUFFIX, LoopBound, Query, Returns, resolve,
};
pub use report::{Bound, Ending, Path, Place, Step};

use isa::image::{RomImage, SymbolMap};
use search::{Link, Search};
use step::Machine;

/// Bounds the region `query` describes in `image`; `symbols` names the places in the result.
pub fn analyze(image: &RomImage, symbols: &SymbolMap, query: &Query) -> Result<Bound, Error> {
    if query.to.is_empty() && query.returns == Returns::Error {
        return Err(Error::NoEnd);
    }
    let machine = Machine::new(image, symbols, query);
    let search = Search::run(&machine, query.end_cycle, query.max_states)?;
    let (Some(worst), Some(best)) = search.start_extremes() else {
        let mut to: Vec<String> = query
            .to
            .iter()
            .map(|&a| machine.place(a).to_string())
            .collect();
        if query.returns == Returns::End {
            to.push("a return".to_string());
        }
        return Err(Error::Unreachable {
            from: machine.place(query.from),
            to: to.join(" or "),
        });
    };
    let path = |want_worst: bool| {
        let (addresses, end) = search.path(want_worst);
        let end = match end {
            Link::End(a) => Ending::Reached(machine.place(a)),
            Link::Returned => Ending::Returned,
            Link::Node(_) => unreachable!("a path ends at an end"),
        };
        Path::new(symbols, &addresses, end)
    };
    Ok(Bound {
        from: machine.place(query.from),
        to: query.to.iter().map(|&a| machine.place(a)).collect(),
        end_cycle: query.end_cycle,
        worst_cycles: worst.cycles,
        best_cycles: best.cycles,
        worst_path: path(true),
        best_path: path(false),
        states: search.states(),
    })
}
