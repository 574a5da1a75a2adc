//! Long calls that Ctrl-C stops and that show their progress. The work runs on its own thread
//! with the GIL released and never calls Python: its observer ([`Forward`]) counts the work in
//! two atomics and sends the stage's progress lines over the channel that brings the result.
//! The calling thread waits on that channel 20 ms at a time; between waits, holding the GIL,
//! it runs Python's signal handlers and calls the progress callback with what changed. Ctrl-C
//! (or an exception of the callback) sets the call's stop flag, which the stage reads between
//! batches, and is raised once the stage has stopped, so nothing of it runs on. Other Python
//! threads run meanwhile.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering::SeqCst};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

use pyo3::prelude::*;

use crate::errors::{guarded, is_interrupted, py_err};
use trainsweep::observe::{observer, Observer, Stoppable};
use trainsweep::Error;

/// The stop flag of one call: 0 while running, 2 (SIGINT's number) once Ctrl-C was pressed
/// or the callback raised; the stages read it through their observer.
type Stop = Arc<AtomicUsize>;

/// Runs `work(obs)` on a scoped thread. `show`, when given, is called on this thread as
/// `show(done, total, line)` whenever the counts of [`Observer::work`] changed (at most every
/// 20 ms) and with each progress line of the stage (`line`, else `None`), and once more with
/// the final counts; `echo` prints the lines on stderr too, as the command line does. On
/// Ctrl-C, or when `show` raises, sets the stop flag and, once `work` has returned, raises
/// that. `work` looks at the flag often (well under a second) and returns soon after it is
/// set. An error of its own that is not an interruption (a bad spec, a full disk) is raised
/// instead.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    what: &str,
    show: Option<&Bound<'_, PyAny>>,
    echo: bool,
    work: impl FnOnce(&dyn Observer) -> Result<T, Error> + Send,
) -> PyResult<T> {
    let log = observer(!echo, what);
    let (stop, counts) = (Stop::default(), Counts::default());
    let mut call = Waiter {
        stop: &stop,
        counts: &counts,
        show,
        shown: (0, 0),
        raised: None,
    };
    let result = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        let obs = Forward {
            inner: Stoppable {
                inner: &*log,
                stop: &stop,
            },
            counts: &counts,
            lines: tx,
        };
        let worker = s.spawn(move || {
            let _ = obs.lines.send(Message::Done(guarded(what, || work(&obs))));
        });
        let result = call.wait_for(py, rx);
        // Joined, not only finished: its thread is gone when the call returns.
        let _ = worker.join();
        result
    });
    match (call.raised, result) {
        (_, Err(e)) if !is_interrupted(&e) => Err(py_err(e)),
        (Some(e), _) => Err(e),
        (None, r) => r.map_err(py_err),
    }
}

/// What the work thread sends the calling thread.
enum Message<T> {
    /// A progress line of the stage.
    Line(String),
    /// The stage's result, the last message.
    Done(Result<T, Error>),
}

/// The sums of [`Observer::work`] so far.
#[derive(Default)]
struct Counts {
    added: AtomicU64,
    done: AtomicU64,
}

impl Counts {
    /// `(done, total)`; `done` is read first, so it is never more than `total`.
    fn get(&self) -> (u64, u64) {
        let done = self.done.load(SeqCst);
        (done, self.added.load(SeqCst))
    }
}

/// The work thread's observer: the command's lines (or none) and the call's stop flag, the
/// work counted, the lines sent to the calling thread.
struct Forward<'a, T> {
    inner: Stoppable<'a>,
    counts: &'a Counts,
    lines: mpsc::Sender<Message<T>>,
}

impl<T: Send> Observer for Forward<'_, T> {
    fn say(&self, msg: &str) {
        self.inner.say(msg);
        // The calling thread is gone only once the call has returned.
        let _ = self.lines.send(Message::Line(msg.to_string()));
    }
    fn note(&self, text: &str) {
        self.inner.note(text);
    }
    fn stop(&self) -> Option<i32> {
        self.inner.stop()
    }
    fn stop_flag(&self) -> Option<Arc<AtomicUsize>> {
        self.inner.stop_flag()
    }
    fn work(&self, added: u64, done: u64) {
        self.counts.added.fetch_add(added, SeqCst);
        self.counts.done.fetch_add(done, SeqCst);
    }
}

/// The calling thread's side of one call.
struct Waiter<'a, 'py> {
    stop: &'a Stop,
    counts: &'a Counts,
    show: Option<&'a Bound<'py, PyAny>>,
    /// The counts `show` was last called with.
    shown: (u64, u64),
    /// What to raise once the work has returned: Ctrl-C's `KeyboardInterrupt`, or the
    /// callback's exception.
    raised: Option<PyErr>,
}

impl Waiter<'_, '_> {
    /// The work's result, once it came; meanwhile signals are handled and progress is shown.
    fn wait_for<T: Send>(
        &mut self,
        py: Python<'_>,
        rx: mpsc::Receiver<Message<T>>,
    ) -> Result<T, Error> {
        let mut rx = Some(rx);
        loop {
            let line = match wait(py, &mut rx) {
                Some(Message::Done(r)) => {
                    self.tell(None);
                    return r;
                }
                Some(Message::Line(line)) => Some(line),
                None => None,
            };
            if let Err(e) = py.check_signals() {
                self.raise(e);
            }
            self.tell(line);
        }
    }

    /// Calls `show` with the counts, if they changed or a line came (never after a raise).
    fn tell(&mut self, line: Option<String>) {
        let (Some(show), None) = (self.show, &self.raised) else {
            return;
        };
        let now = self.counts.get();
        if line.is_none() && now == self.shown {
            return;
        }
        self.shown = now;
        if let Err(e) = show.call1((now.0, now.1, line)) {
            self.raise(e);
        }
    }

    /// Stops the work; `e` is raised once it has stopped (the first one, if several came).
    fn raise(&mut self, e: PyErr) {
        if self.raised.is_none() {
            self.stop.store(2, SeqCst);
            self.raised = Some(e);
        }
    }
}

/// Waits up to 20 ms without the GIL for the worker's next message (`None`: none came).
fn wait<T: Send>(
    py: Python<'_>,
    rx: &mut Option<mpsc::Receiver<Message<T>>>,
) -> Option<Message<T>> {
    // The receiver goes into the GIL-free closure and back: it is Send, not Sync.
    let r = rx.take().expect("the receiver is put back after each wait");
    let (r, got) = py.detach(move || {
        let got = r.recv_timeout(Duration::from_millis(20));
        (r, got)
    });
    *rx = Some(r);
    match got {
        Ok(m) => Some(m),
        Err(mpsc::RecvTimeoutError::Disconnected) => Some(Message::Done(Err(Error::Internal(
            "a worker thread stopped without a result".into(),
        )))),
        Err(mpsc::RecvTimeoutError::Timeout) => None,
    }
}
