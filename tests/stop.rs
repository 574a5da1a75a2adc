//! Stages stopped through their observer: refine and robust return `Interrupted` within a
//! batch of the request, write nothing, and leave no worker thread running. One test in this
//! binary, so the thread count of the process is the stages' alone.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use trainsweep::pipeline::{self, Observer, Quiet, RefineConfig, RobustConfig, SweepJob};
use trainsweep::sweep::Spec;
use trainsweep::{Error, Params};

/// Says stop (SIGINT) once it has been asked `after` times, and remembers when.
struct StopAfter {
    asked: AtomicUsize,
    after: usize,
    since: Mutex<Option<Instant>>,
}

impl StopAfter {
    fn new(after: usize) -> Self {
        StopAfter {
            asked: AtomicUsize::new(0),
            after,
            since: Mutex::new(None),
        }
    }
}

impl Observer for StopAfter {
    fn say(&self, _: &str) {}
    fn stop(&self) -> Option<i32> {
        if self.asked.fetch_add(1, Ordering::SeqCst) < self.after {
            return None;
        }
        self.since.lock().unwrap().get_or_insert_with(Instant::now);
        Some(2)
    }
}

/// The threads of this process.
fn threads() -> usize {
    std::fs::read_dir("/proc/self/task").unwrap().count()
}

/// The thread count once it has not changed for 200 ms.
fn steady_threads() -> usize {
    let t = Instant::now();
    let (mut n, mut same) = (threads(), 0);
    while same < 20 {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "the thread count never settles"
        );
        std::thread::sleep(Duration::from_millis(10));
        let m = threads();
        (n, same) = if m == n { (n, same + 1) } else { (m, 0) };
    }
    n
}

/// Waits (up to a minute: a pool's threads exit after it is dropped, not at once) for the
/// thread count to fall to `n`, and says how long it took.
fn settle_to(n: usize, what: &str) -> Duration {
    let t = Instant::now();
    while threads() > n {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "{what}: {} threads still running, {n} before",
            threads()
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    t.elapsed()
}

fn sweep(dir: &Path) {
    let smoke = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/smoke.toml");
    let mut spec = Spec::from_file(&smoke).unwrap();
    spec.output.dir = dir.to_path_buf();
    let job = SweepJob::new(spec, Params::default());
    let plan = job.plan(&Quiet).unwrap();
    pipeline::sweep(&plan, &job.options, &Quiet).unwrap();
}

/// Runs `stage` with an observer that stops it after `after` questions; checks what it says,
/// that `dir` gained nothing and that its threads are gone; prints the times.
fn stopped<T: std::fmt::Debug>(
    name: &str,
    dir: &Path,
    after: usize,
    stage: impl FnOnce(&StopAfter) -> trainsweep::Result<T>,
) {
    let files_before = walk(dir);
    let before = steady_threads();
    let obs = StopAfter::new(after);
    let r = stage(&obs);
    let returned = Instant::now();
    let err = r.expect_err("the stage was stopped");
    assert!(
        matches!(
            err,
            Error::Interrupted {
                signal: 2,
                total: 0,
                ..
            }
        ),
        "{name}: {err}"
    );
    assert_eq!(err.exit_code(), 130);
    assert!(err.to_string().contains("it wrote nothing"), "{err}");
    let asked_at = obs.since.lock().unwrap().expect("it asked after the stop");
    let gone = settle_to(before, name);
    assert_eq!(walk(dir), files_before, "{name} wrote nothing");
    eprintln!(
        "{name}: returned {:.1} ms after the stop was first answered; its threads gone {:.1} ms \
         later ({} questions)",
        (returned - asked_at).as_secs_f64() * 1e3,
        gone.as_secs_f64() * 1e3,
        obs.asked.load(Ordering::SeqCst)
    );
}

/// Every file under `dir`, relative, with its size.
fn walk(dir: &Path) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, e.metadata().unwrap().len()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn refine_and_robust_stopped_by_their_observer_write_nothing_and_leave_no_thread() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("smoke");
    sweep(&data);
    // What stays after a stage: this thread, the harness's and rayon's global pool (started
    // by the sweep), once the sweep's own pool has gone.
    let base = steady_threads();
    let refine = RefineConfig {
        top: 4,
        ..RefineConfig::of(&data)
    };
    // Stopped early (in the searches) and late (in the local checks' batches).
    for after in [20, 400] {
        stopped("refine", tmp.path(), after, |obs| {
            pipeline::refine(&refine, obs)
        });
    }
    let robust = RobustConfig {
        top: 4,
        draws: 1000,
        ..RobustConfig::of(&data)
    };
    for after in [20, 600] {
        stopped("robust", tmp.path(), after, |obs| {
            pipeline::robust(&robust, obs)
        });
    }
    assert_eq!(
        steady_threads(),
        base,
        "the stopped stages left no thread behind"
    );
}
