//! Lockstep: many sequential computations run side by side, so that the designs they ask the
//! kernel for fill its SIMD lanes together.
//!
//! Nelder-Mead, a pressure root find, a golden-section search over the tank length: each asks
//! for one evaluation at a time, and each trial point depends on the result of the last. Many
//! of them share nothing, though (the starts of a refinement, the part combinations of a
//! catalogue scan), and one alone would run through the scalar kernel. So each *task* runs on a
//! stack of its own (a stackful coroutine: `corosensei`) and asks its [`Asker`] instead of the
//! kernel. Asking suspends the task. When every live task of a thread has asked or finished,
//! the scheduler hands all the questions to one `answer` call (the batch kernel) and resumes
//! each task with its own answer.
//!
//! The tasks stay plain sequential code. A task gets the same answers in the same order as it
//! would alone, and the batch kernel gives the same bits as the scalar one (`tests/batch.rs`),
//! so every result is exactly that of running the task alone, for any batch and any number of
//! threads. A task must not start rayon work of its own: while it waited, rayon could run other
//! jobs on the task's small stack, or block the thread that has to resume the other tasks.
//! Nothing that can start rayon work is handed an [`Asker`], which is not `Sync`.
//!
//! Before each batch the scheduler asks its [`Observer`] whether to stop; when it says so, the
//! live tasks are unwound (their stacks dropped) and the scheduler returns
//! [`Error::Interrupted`](crate::error::Error::Interrupted). A stage built on it stops within one
//! batch of the request. It counts its tasks to the observer ([`Observer::work`]): all of them
//! when it starts, each one as it finishes.

use std::cell::RefCell;

use corosensei::stack::DefaultStack;
use corosensei::{Coroutine, CoroutineResult, Yielder};
use rayon::prelude::*;

use crate::error::Result;
use crate::observe::{self, Observer};

/// Most tasks one scheduler keeps live at once (more would only cost stack memory: the
/// kernel's lanes are full well below this).
pub const WINDOW: usize = 256;

/// Stack of each task. The tasks need a few kilobytes (the kernel runs on the scheduler's own
/// stack), more in a debug build; pages are only touched when used.
const STACK_BYTES: usize = 1024 * 1024;

thread_local! {
    /// Each thread's finished tasks' stacks, for the next tasks (mapping a stack costs more
    /// than a short task).
    static STACKS: RefCell<Vec<DefaultStack>> = const { RefCell::new(Vec::new()) };
}

/// A stack for a new task: a pooled one, or a new mapping.
fn take_stack() -> DefaultStack {
    STACKS
        .with(|s| s.borrow_mut().pop())
        .unwrap_or_else(|| DefaultStack::new(STACK_BYTES).expect("a task stack"))
}

/// A finished task's stack back to this thread's pool (at most [`WINDOW`] kept).
fn give_stack(stack: DefaultStack) {
    STACKS.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < WINDOW {
            s.push(stack);
        }
    });
}

/// What a suspended task asks for.
enum Ask<Q> {
    One(Q),
    Many(Vec<Q>),
}

/// What the scheduler resumes a task with. (A reply moves once per evaluation; boxing the
/// large variant would allocate once per evaluation instead.)
#[allow(clippy::large_enum_variant)]
enum Reply<A> {
    /// The first resume.
    Start,
    One(A),
    Many(Vec<A>),
}

/// A task's way to the kernel: each question suspends the task until its scheduler has
/// answered the whole batch.
pub struct Asker<'y, Q, A> {
    yielder: &'y Yielder<Reply<A>, Ask<Q>>,
}

impl<Q, A> Asker<'_, Q, A> {
    /// The answer to one question.
    pub fn ask(&self, q: Q) -> A {
        match self.yielder.suspend(Ask::One(q)) {
            Reply::One(a) => a,
            _ => unreachable!("a reply matches its question"),
        }
    }

    /// The answers to several questions, in order.
    pub fn ask_many(&self, qs: Vec<Q>) -> Vec<A> {
        if qs.is_empty() {
            return Vec::new();
        }
        match self.yielder.suspend(Ask::Many(qs)) {
            Reply::Many(a) => a,
            _ => unreachable!("a reply matches its question"),
        }
    }
}

/// One live task of a scheduler.
struct Live<Q, A, R> {
    index: usize,
    co: Coroutine<Reply<A>, Ask<Q>, R, DefaultStack>,
    reply: Reply<A>,
}

/// Runs `f` on every task side by side on the calling thread and returns the results in task
/// order. `answer` gets every batch of questions and returns their answers in order (one each).
/// At most [`WINDOW`] tasks are live at once; a new one starts as soon as one finishes.
///
/// # Errors
/// [`Error::Interrupted`](crate::error::Error::Interrupted) when `obs` asks to stop before a batch
/// (the live tasks are unwound).
///
/// # Panics
/// When a task or `answer` panics (the other tasks are unwound), or `answer` returns the wrong
/// number of answers.
pub fn side_by_side<Q, A, T, R>(
    tasks: Vec<T>,
    obs: &dyn Observer,
    mut answer: impl FnMut(&[Q]) -> Vec<A>,
    f: impl Fn(&Asker<'_, Q, A>, T) -> R,
) -> Result<Vec<R>> {
    let mut results: Vec<Option<R>> = (0..tasks.len()).map(|_| None).collect();
    obs.work(tasks.len() as u64, 0);
    let mut queue = tasks.into_iter().enumerate();
    let f = &f;
    let start = |index: usize, task: T| {
        let stack = take_stack();
        let body =
            move |yielder: &Yielder<Reply<A>, Ask<Q>>, _: Reply<A>| f(&Asker { yielder }, task);
        // SAFETY: the coroutine borrows `f` and whatever the task and the questions borrow,
        // all of which outlive this function. Every coroutine lives in `live`, a local of this
        // function, and is run to completion or dropped (which unwinds it) before the function
        // returns; none is forgotten.
        let co = unsafe { Coroutine::with_stack_unchecked(stack, body) };
        Live {
            index,
            co,
            reply: Reply::Start,
        }
    };
    let mut live: Vec<Live<Q, A, R>> = Vec::new();
    for (i, t) in queue.by_ref().take(WINDOW) {
        live.push(start(i, t));
    }
    let mut questions: Vec<Q> = Vec::new();
    // Who asked, in the questions' order: (live slot, how many for a batch question).
    let mut askers: Vec<(usize, Option<usize>)> = Vec::new();
    while !live.is_empty() {
        questions.clear();
        askers.clear();
        let mut k = 0;
        while k < live.len() {
            let reply = std::mem::replace(&mut live[k].reply, Reply::Start);
            match live[k].co.resume(reply) {
                CoroutineResult::Yield(Ask::One(q)) => {
                    askers.push((k, None));
                    questions.push(q);
                    k += 1;
                }
                CoroutineResult::Yield(Ask::Many(qs)) => {
                    askers.push((k, Some(qs.len())));
                    questions.extend(qs);
                    k += 1;
                }
                CoroutineResult::Return(r) => {
                    // The last task moves into slot k and is resumed next.
                    let done = live.swap_remove(k);
                    results[done.index] = Some(r);
                    obs.work(0, 1);
                    give_stack(done.co.into_stack());
                    if let Some((i, t)) = queue.next() {
                        live.push(start(i, t));
                    }
                }
            }
        }
        if questions.is_empty() {
            continue;
        }
        // Dropping `live` on the way out unwinds the suspended tasks.
        observe::check(obs)?;
        let answers = answer(&questions);
        assert_eq!(answers.len(), questions.len(), "one answer per question");
        let mut answers = answers.into_iter();
        for &(k, many) in &askers {
            live[k].reply = match many {
                None => Reply::One(answers.next().expect("counted above")),
                Some(n) => Reply::Many(answers.by_ref().take(n).collect()),
            };
        }
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every task ran to completion"))
        .collect())
}

/// Fewest tasks per scheduler when [`side_by_side_par`] splits them: their batches should fill
/// the widest kernel's 32 lanes (four vectors of eight), or a second thread gains little.
pub const MIN_TASKS_PER_THREAD: usize = 32;

/// [`side_by_side`] spread over the current rayon pool: one scheduler per thread (fewer when
/// there are fewer than [`MIN_TASKS_PER_THREAD`] tasks each), the tasks dealt out in turn (so
/// long and short ones mix), the results in task order.
pub fn side_by_side_par<Q, A, T, R>(
    tasks: &[T],
    obs: &dyn Observer,
    answer: impl Fn(&[Q]) -> Vec<A> + Sync,
    f: impl Fn(&Asker<'_, Q, A>, &T) -> R + Sync,
) -> Result<Vec<R>>
where
    T: Sync,
    R: Send,
{
    let parts = rayon::current_num_threads()
        .min(tasks.len() / MIN_TASKS_PER_THREAD)
        .max(1);
    let mut per_part: Vec<std::vec::IntoIter<R>> = (0..parts)
        .into_par_iter()
        .map(|k| {
            let mine: Vec<&T> = tasks.iter().skip(k).step_by(parts).collect();
            side_by_side(mine, obs, &answer, |a, t| f(a, t)).map(Vec::into_iter)
        })
        .collect::<Result<_>>()?;
    Ok((0..tasks.len())
        .map(|i| per_part[i % parts].next().expect("one result per task"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observe::Quiet;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Squares, answered in batches; each task sums the squares of its own numbers.
    fn sums(tasks: Vec<Vec<u64>>) -> Vec<u64> {
        let answer = |qs: &[u64]| qs.iter().map(|q| q * q).collect();
        side_by_side(tasks, &Quiet, answer, |k, mine| {
            let one: u64 = mine.iter().map(|&x| k.ask(x)).sum();
            one + k.ask_many(mine.clone()).iter().sum::<u64>()
        })
        .unwrap()
    }

    #[test]
    fn more_tasks_than_the_window_each_get_their_own_answers_in_order() {
        let tasks: Vec<Vec<u64>> = (0..(WINDOW as u64 + 37))
            .map(|i| (0..(i % 7)).map(|j| i + j).collect())
            .collect();
        let want: Vec<u64> = tasks
            .iter()
            .map(|t| 2 * t.iter().map(|x| x * x).sum::<u64>())
            .collect();
        assert_eq!(sums(tasks), want);
    }

    #[test]
    fn batches_hold_every_live_question() {
        let mut sizes = Vec::new();
        let answer = |qs: &[u32]| {
            sizes.push(qs.len());
            qs.to_vec()
        };
        side_by_side(vec![3u32, 1, 2], &Quiet, answer, |k, n| {
            (0..n).map(|i| k.ask(i)).sum::<u32>()
        })
        .unwrap();
        assert_eq!(sizes, [3, 2, 1]);
    }

    #[test]
    fn the_pool_version_gives_the_same_results_in_order() {
        let tasks: Vec<u64> = (0..1000).collect();
        let answer = |qs: &[u64]| qs.iter().map(|q| q + 1).collect();
        let got = side_by_side_par(&tasks, &Quiet, answer, |k, &t| k.ask(t) * 10).unwrap();
        assert_eq!(got, (1..=1000).map(|t| t * 10).collect::<Vec<u64>>());
    }

    #[test]
    fn a_panicking_task_panics_the_caller_and_unwinds_the_others() {
        let r = std::panic::catch_unwind(|| {
            let answer = |qs: &[u32]| qs.to_vec();
            side_by_side(vec![0u32, 1, 2], &Quiet, answer, |k, i| {
                let a = k.ask(i);
                assert!(i != 1, "task 1 fails");
                a + k.ask(i)
            })
        });
        assert!(r.is_err());
    }

    /// Answers until `after` batches were asked, then asks to stop.
    struct StopAfter {
        batches: AtomicUsize,
        after: usize,
    }

    impl Observer for StopAfter {
        fn say(&self, _: &str) {}
        fn stop(&self) -> Option<i32> {
            (self.batches.fetch_add(1, Ordering::SeqCst) >= self.after).then_some(2)
        }
    }

    #[test]
    fn a_stop_between_batches_unwinds_the_live_tasks_and_says_interrupted() {
        let obs = StopAfter {
            batches: AtomicUsize::new(0),
            after: 3,
        };
        // Each task holds a value whose drop counts, so an unwound task is seen.
        let dropped = AtomicUsize::new(0);
        struct Guard<'a>(&'a AtomicUsize);
        impl Drop for Guard<'_> {
            fn drop(&mut self) {
                self.0.fetch_add(1, Ordering::SeqCst);
            }
        }
        let answer = |qs: &[u32]| qs.to_vec();
        let r = side_by_side(vec![10u32; 5], &obs, answer, |k, n| {
            let _g = Guard(&dropped);
            (0..n).map(|i| k.ask(i)).sum::<u32>()
        });
        assert!(
            matches!(
                r,
                Err(crate::error::Error::Interrupted {
                    signal: 2,
                    total: 0,
                    ..
                })
            ),
            "{r:?}"
        );
        assert_eq!(dropped.load(Ordering::SeqCst), 5, "every live task unwound");
        assert_eq!(
            obs.batches.load(Ordering::SeqCst),
            4,
            "asked before each batch"
        );
    }

    /// Counts what it is told through [`Observer::work`].
    #[derive(Default)]
    struct Counted {
        added: AtomicUsize,
        done: AtomicUsize,
    }

    impl Observer for Counted {
        fn say(&self, _: &str) {}
        fn work(&self, added: u64, done: u64) {
            self.added.fetch_add(added as usize, Ordering::SeqCst);
            let done = self.done.fetch_add(done as usize, Ordering::SeqCst) + done as usize;
            assert!(
                done <= self.added.load(Ordering::SeqCst),
                "done before added"
            );
        }
    }

    #[test]
    fn every_task_is_counted_when_the_schedulers_start_and_when_it_finishes() {
        let obs = Counted::default();
        let tasks: Vec<u64> = (0..(3 * WINDOW as u64 + 5)).collect();
        let answer = |qs: &[u64]| qs.to_vec();
        side_by_side_par(&tasks, &obs, answer, |k, &t| k.ask(t)).unwrap();
        assert_eq!(obs.added.load(Ordering::SeqCst), tasks.len());
        assert_eq!(obs.done.load(Ordering::SeqCst), tasks.len());
    }

    /// The module by example.
    #[test]
    fn example_module() {
        use crate::sim::lockstep::side_by_side;
        use crate::{evaluate, evaluate_many, Design, Params, Quiet, SimOptions};
        let (p, sim) = (Params::default(), SimOptions::default());
        // Each task walks the pressure down until its design no longer slips.
        let strokes = vec![0.15, 0.2, 0.3];
        let answer = |ds: &[Design]| {
            let mut out = vec![evaluate(&p, &ds[0], &sim); ds.len()];
            evaluate_many(&p, ds, &sim, &mut out);
            out
        };
        let found = side_by_side(strokes, &Quiet, answer, |kernel, stroke| {
            let mut d = Design {
                stroke_m: stroke,
                tank_radius_m: 0.095,
                ..Design::TABLE4
            };
            while kernel.ask(d).margins.wheel_slip_n < 0.0 {
                d.p0_gauge_pa -= 1000.0;
            }
            d.p0_gauge_pa
        })
        .unwrap();
        assert!(found.iter().all(|&p0| p0 < Design::TABLE4.p0_gauge_pa));
    }
}
