//! Long calls that Ctrl-C stops. The work runs on its own thread with the GIL released while
//! the calling thread looks for Python's signals every 20 ms; Ctrl-C sets the call's stop flag,
//! which the stage reads between batches (through its observer), and `KeyboardInterrupt` is
//! raised once the stage has stopped, so nothing of it runs on. Other Python threads run
//! meanwhile.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

use pyo3::prelude::*;

use crate::errors::{guarded, is_interrupted, py_err};
use trainsweep::Error;

/// The stop flag of one call: 0 while running, 2 (SIGINT's number) once Ctrl-C was pressed,
/// as the engine's sweep reads its `RunOptions::stop` and the other stages their observer.
pub type Stop = Arc<AtomicUsize>;

/// Runs `work(&stop)` on a scoped thread; on Ctrl-C sets `stop` and, once `work` has returned,
/// raises `KeyboardInterrupt`. `work` looks at `stop` often (well under a second) and returns
/// soon after it is set (the sweep keeps every finished chunk). An error of its own that is
/// not an interruption (a bad spec, a full disk) is raised instead.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    what: &str,
    work: impl FnOnce(&Stop) -> Result<T, Error> + Send,
) -> PyResult<T> {
    let stop: Stop = Arc::new(AtomicUsize::new(0));
    let mut interrupt: Option<PyErr> = None;
    let result = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        let mut rx = Some(rx);
        let stop = &stop;
        s.spawn(move || tx.send(guarded(what, || work(stop))));
        loop {
            match wait(py, &mut rx) {
                Waited::Done(r) => break r,
                Waited::Signal(e) if interrupt.is_none() => {
                    stop.store(2, Ordering::SeqCst);
                    interrupt = Some(e);
                }
                Waited::Signal(_) | Waited::Nothing => {}
            }
        }
    });
    match (interrupt, result) {
        (_, Err(e)) if !is_interrupted(&e) => Err(py_err(e)),
        (Some(e), _) => Err(e),
        (None, r) => r.map_err(py_err),
    }
}

type Receiver<T> = mpsc::Receiver<Result<T, Error>>;

/// What 20 ms of waiting for a worker's result brought.
enum Waited<T> {
    Done(Result<T, Error>),
    /// Python's signal handlers raised (`KeyboardInterrupt` on Ctrl-C).
    Signal(PyErr),
    Nothing,
}

/// Waits up to 20 ms without the GIL for the worker's result; then, if there is none, runs
/// Python's signal handlers.
fn wait<T: Send>(py: Python<'_>, rx: &mut Option<Receiver<T>>) -> Waited<T> {
    // The receiver goes into the GIL-free closure and back: it is Send, not Sync.
    let r = rx.take().expect("the receiver is put back after each wait");
    let (r, got) = py.detach(move || {
        let got = r.recv_timeout(Duration::from_millis(20));
        (r, got)
    });
    *rx = Some(r);
    match got {
        Ok(r) => Waited::Done(r),
        Err(mpsc::RecvTimeoutError::Disconnected) => Waited::Done(Err(Error::Internal(
            "a worker thread stopped without a result".into(),
        ))),
        Err(mpsc::RecvTimeoutError::Timeout) => match py.check_signals() {
            Ok(()) => Waited::Nothing,
            Err(e) => Waited::Signal(e),
        },
    }
}
