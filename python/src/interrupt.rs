//! Long calls that Ctrl-C stops. The work runs on its own thread with the GIL released while
//! the calling thread looks for Python's signals every 20 ms, so `KeyboardInterrupt` comes
//! within a second and other Python threads run meanwhile.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use pyo3::prelude::*;

use crate::errors::{guarded, is_interrupted, py_err};
use trainsweep::Error;

/// The stop flag of one call: 0 while running, 2 (SIGINT's number) once Ctrl-C was pressed,
/// as the engine's sweep reads its `RunOptions::stop`.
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
        let run = s.spawn(|| guarded(what, || work(&stop)));
        while !run.is_finished() {
            if interrupt.is_none() {
                interrupt = wait_for_signal(py).err();
                if interrupt.is_some() {
                    stop.store(2, Ordering::SeqCst);
                }
            } else {
                py.detach(|| std::thread::sleep(Duration::from_millis(20)));
            }
        }
        run.join()
            .unwrap_or_else(|_| Err(Error::Internal(format!("the {what} thread panicked"))))
    });
    match (interrupt, result) {
        (_, Err(e)) if !is_interrupted(&e) => Err(py_err(e)),
        (Some(e), _) => Err(e),
        (None, r) => r.map_err(py_err),
    }
}

/// Runs `work` on a thread of its own and returns its result; on Ctrl-C raises
/// `KeyboardInterrupt` at once and leaves the thread to finish on its own, its result
/// dropped. For the stages that cannot stop halfway (refine, robust): they write nothing
/// themselves, so an abandoned one leaves no file behind.
pub fn abandonable<T: Send + 'static>(
    py: Python<'_>,
    what: &'static str,
    work: impl FnOnce() -> Result<T, Error> + Send + 'static,
) -> PyResult<T> {
    let run: JoinHandle<Result<T, Error>> = std::thread::spawn(move || guarded(what, work));
    while !run.is_finished() {
        wait_for_signal(py)?;
    }
    run.join()
        .unwrap_or_else(|_| Err(Error::Internal(format!("the {what} thread panicked"))))
        .map_err(py_err)
}

/// Sleeps 20 ms without the GIL, then runs Python's signal handlers (`KeyboardInterrupt` on
/// Ctrl-C).
fn wait_for_signal(py: Python<'_>) -> PyResult<()> {
    py.detach(|| std::thread::sleep(Duration::from_millis(20)));
    py.check_signals()
}

/// The error a stopped call returns from its thread.
pub fn stopped(done: u64, total: u64) -> Error {
    Error::Interrupted {
        signal: 2,
        done,
        total,
    }
}

/// Whether Ctrl-C was pressed.
pub fn is_set(stop: &Stop) -> bool {
    stop.load(Ordering::Relaxed) != 0
}
