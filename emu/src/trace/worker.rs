//! A writer thread for a trace: the running thread fills buffers and hands them over; the
//! thread writes them and hands them back. A fixed number of buffers circulates, so memory
//! stays flat, and the running thread waits when the writer falls behind.

use std::io::{self, Write};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// What the running thread asks of the writer.
enum Job {
    /// Write the first `n` bytes of the buffer, then give it back.
    Write(Vec<u8>, usize),
    /// Flush the writer and answer when done.
    Flush(SyncSender<io::Result<()>>),
}

/// The running thread's end of a writer thread over `W`.
pub(crate) struct Worker<W> {
    jobs: SyncSender<Job>,
    /// Written buffers coming back, or the first write error.
    back: Receiver<io::Result<Vec<u8>>>,
    thread: JoinHandle<W>,
}

fn ended() -> io::Error {
    // The thread ends early only by a panic of the writer.
    io::Error::other("the trace writer thread ended")
}

impl<W: Write + Send + 'static> Worker<W> {
    /// Starts the thread, with `buffers` buffers in circulation (one of them is the caller's).
    pub(crate) fn spawn(mut out: W, buffers: usize) -> Worker<W> {
        let buffers = buffers.max(2);
        let (jobs, queue) = sync_channel::<Job>(buffers);
        let (give, back) = sync_channel::<io::Result<Vec<u8>>>(buffers);
        for _ in 1..buffers {
            // The channel has room for every buffer.
            let _ = give.send(Ok(Vec::new()));
        }
        // Like `std::thread::spawn`, this panics only when the system cannot start a thread.
        let thread = std::thread::spawn(move || {
            let mut failed = false;
            for job in queue {
                match job {
                    Job::Write(buf, n) if !failed => match out.write_all(&buf[..n]) {
                        Ok(()) => {
                            let _ = give.send(Ok(buf));
                        }
                        Err(e) => {
                            failed = true;
                            let _ = give.send(Err(e));
                        }
                    },
                    Job::Write(..) => {}
                    Job::Flush(reply) => {
                        let r = if failed {
                            Err(io::Error::other("an earlier trace write failed"))
                        } else {
                            out.flush()
                        };
                        let _ = reply.send(r);
                    }
                }
            }
            out
        });
        Worker { jobs, back, thread }
    }
}

impl<W> Worker<W> {
    /// Hands over the first `n` bytes of `full` and returns an empty buffer (one written
    /// earlier, or a new one): its length is whatever it had, its contents are stale.
    pub(crate) fn swap(&mut self, full: Vec<u8>, n: usize) -> io::Result<Vec<u8>> {
        self.jobs.send(Job::Write(full, n)).map_err(|_| ended())?;
        self.back.recv().map_err(|_| ended())?
    }

    /// Waits until everything handed over is written and the writer flushed.
    pub(crate) fn flush(&mut self) -> io::Result<()> {
        let (reply, answer) = sync_channel(1);
        self.jobs.send(Job::Flush(reply)).map_err(|_| ended())?;
        answer.recv().map_err(|_| ended())?
    }

    /// Ends the thread after it has written everything handed over; the writer back and the
    /// first error not yet reported. A panic of the thread (of the writer) goes on here.
    pub(crate) fn finish(self) -> (W, io::Result<()>) {
        let Worker { jobs, back, thread } = self;
        drop(jobs);
        let out = match thread.join() {
            Ok(out) => out,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        let mut result = Ok(());
        while let Ok(r) = back.try_recv() {
            if let Err(e) = r {
                result = Err(e);
            }
        }
        (out, result)
    }
}
