//! Probe one job on the machine (debugging aid).
use interp::harness::*;
use robot::kinematics::Geometry;
use robot::profile::Profile;
use robot::track::{Form, Interpolator};
use std::path::Path;
fn main() {
    let name = std::env::args().nth(1).unwrap_or("edge-x-100".into());
    let cycles: u64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(200_000);
    let model = Interpolator::new(Geometry::PAPER, &Profile::paper()).unwrap();
    let job = robot::job::default_suite().into_iter().find(|j| j.name == name).unwrap();
    let t = std::time::Instant::now();
    let run = model.run(&job, Form::Fixed).unwrap();
    eprintln!("model: {} records in {:?}", run.records.len(), t.elapsed());
    let prog = Microprogram::assemble(Path::new("."), "paper").unwrap();
    let words = job_words(&job, &model, &prog).unwrap();
    eprintln!("{} mailbox words", words.len());
    let t = std::time::Instant::now();
    let m = run_words(&prog, &model, words, cycles, None).unwrap();
    eprintln!("machine: {} strobes, {} cycles, stop {:?}, fault {:#x}, out {:?} in {:?}", m.strobes.len(), m.cycles, m.stop, m.fault, m.outputs, t.elapsed());
    let mut shown = 0;
    for (i, (c, s)) in m.strobes.iter().enumerate() {
        let r = &run.records[i];
        if r.steps != *s && shown < 5 {
            eprintln!("it {i} cycle {c}: model {:?} machine {:?} counts {:?} ref {:?}", r.steps, s, r.counts, r.reference);
            shown += 1;
        }
    }
}
