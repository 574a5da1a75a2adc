//! Lockstep: many sequential searches of one [`Model`] run side by side, so that their
//! evaluations fill the batch kernel's lanes together.
//!
//! Nelder-Mead, the pressure root find and the active-set polish are sequential: each trial
//! point depends on the result of the last. The starts of a refinement, though, share nothing,
//! and one start alone would evaluate one design at a time through the scalar kernel. So each
//! task (a start, a polish, a screening run, a sample's root find) runs on a stack of its own (a
//! stackful coroutine, `corosensei`) and sees a [`Fiber`] as its model. A [`Fiber`] does not
//! evaluate: it suspends its task with the design it asks for. When every live task of a
//! thread has asked or finished, the scheduler ([`lockstep_here`]) evaluates all the designs
//! asked for with one [`Model::evaluate_many`] (the SIMD kernel) and resumes each task with its
//! own result. [`lockstep`] spreads the tasks over the rayon pool's threads, one scheduler each.
//!
//! The searches stay plain sequential code (argmin's Nelder-Mead included), and a task sees the
//! same evaluations in the same order as when it runs alone. The batch kernel gives the same
//! bits as the scalar one (`tests/batch.rs`), so every result is exactly that of running the
//! task alone, for any number of threads and any batch.
//!
//! A task must not start rayon work of its own: [`Fiber`] is not `Sync`, so the functions that
//! do (they take `M: Model + Sync`) cannot be given one.
//!
//! ```
//! use trainsweep::refine::lockstep::lockstep;
//! use trainsweep::refine::{best_pressure_for, Model, Nominal};
//! use trainsweep::{Design, Params, SimOptions};
//! let (p, sim) = (Params::default(), SimOptions::default());
//! let mut d = Design::TABLE4;
//! (d.tank_radius_m, d.gear_radius_m) = (0.095, 0.003);
//! let strokes = [0.2, 0.25, 0.3];
//! let side_by_side = lockstep(&Nominal(&p), &sim, &strokes, |m, &s| {
//!     best_pressure_for(m, &Design { stroke_m: s, ..d }, &sim)
//! });
//! for (ch, &s) in side_by_side.iter().zip(&strokes) {
//!     let alone = best_pressure_for(&Nominal(&p), &Design { stroke_m: s, ..d }, &sim);
//!     assert_eq!(*ch, alone); // the same bits
//! }
//! ```

use corosensei::stack::DefaultStack;
use corosensei::{Coroutine, CoroutineResult, Yielder};
use rayon::prelude::*;

use crate::model::{Design, Params};
use crate::sim::{Evaluation, SimOptions};

use super::model::Model;

/// Most tasks one scheduler keeps live at once (more only cost stack memory; the kernel's
/// lanes are full well below this).
pub const WINDOW: usize = 256;

/// Stack of each task. The searches need a few kilobytes; the kernel runs on the scheduler's
/// own stack. Pages are touched only when used.
const STACK_BYTES: usize = 256 * 1024;

/// What a suspended task asks the scheduler for.
enum Ask {
    One(Design),
    Many(Vec<Design>),
}

/// What the scheduler resumes a task with.
enum Reply {
    /// The first resume.
    Start,
    One(Evaluation),
    Many(Vec<Evaluation>),
}

/// The model a lockstep task sees: the scheduler's model, whose evaluations at the
/// scheduler's [`SimOptions`] are made in batches with the other tasks' (see the module docs).
pub struct Fiber<'a, M: ?Sized> {
    model: &'a M,
    sim: SimOptions,
    yielder: &'a Yielder<Reply, Ask>,
}

impl<M: Model + ?Sized> Model for Fiber<'_, M> {
    fn params(&self) -> &Params {
        self.model.params()
    }

    fn evaluate(&self, design: &Design, sim: &SimOptions) -> Evaluation {
        if *sim != self.sim {
            return self.model.evaluate(design, sim);
        }
        match self.yielder.suspend(Ask::One(*design)) {
            Reply::One(e) => e,
            _ => unreachable!("a lockstep reply matches its request"),
        }
    }

    fn evaluate_many(&self, designs: &[Design], sim: &SimOptions, out: &mut [Evaluation]) {
        assert_eq!(designs.len(), out.len(), "one output slot per design");
        if *sim != self.sim || designs.is_empty() {
            return self.model.evaluate_many(designs, sim, out);
        }
        match self.yielder.suspend(Ask::Many(designs.to_vec())) {
            Reply::Many(e) => out.copy_from_slice(&e),
            _ => unreachable!("a lockstep reply matches its request"),
        }
    }

    fn slip_limit(&self, design: &Design) -> f64 {
        self.model.slip_limit(design)
    }

    fn runs_per_eval(&self) -> u32 {
        self.model.runs_per_eval()
    }
}

/// Runs `f` on every task side by side, spread over the current rayon pool (one scheduler per
/// thread, tasks dealt out in turn), and returns the results in task order: the same results
/// as `f(model, task)` on each.
pub fn lockstep<M, T, R, F>(model: &M, sim: &SimOptions, tasks: &[T], f: F) -> Vec<R>
where
    M: Model + Sync + ?Sized,
    T: Sync,
    R: Send,
    F: Fn(&Fiber<'_, M>, &T) -> R + Sync,
{
    let parts = rayon::current_num_threads().clamp(1, tasks.len().max(1));
    let mut per_part: Vec<std::vec::IntoIter<R>> = (0..parts)
        .into_par_iter()
        .map(|k| {
            let mine: Vec<&T> = tasks.iter().skip(k).step_by(parts).collect();
            lockstep_here(model, sim, mine, |m, t| f(m, t)).into_iter()
        })
        .collect();
    (0..tasks.len())
        .map(|i| per_part[i % parts].next().expect("one result per task"))
        .collect()
}

/// One live task of a scheduler.
struct Live<R> {
    index: usize,
    co: Coroutine<Reply, Ask, R, DefaultStack>,
    reply: Reply,
}

/// [`lockstep`] on the calling thread alone: at most [`WINDOW`] tasks live at once, a new one
/// started as soon as one finishes.
pub fn lockstep_here<M, T, R, F>(model: &M, sim: &SimOptions, tasks: Vec<T>, f: F) -> Vec<R>
where
    M: Model + ?Sized,
    F: Fn(&Fiber<'_, M>, T) -> R,
{
    let n = tasks.len();
    let mut results: Vec<Option<R>> = (0..n).map(|_| None).collect();
    let mut queue = tasks.into_iter().enumerate();
    let mut stacks: Vec<DefaultStack> = Vec::new();
    let mut live: Vec<Live<R>> = Vec::new();
    let (sim, f) = (*sim, &f);
    let start = |index: usize, task: T, stacks: &mut Vec<DefaultStack>| {
        let stack = stacks
            .pop()
            .unwrap_or_else(|| DefaultStack::new(STACK_BYTES).expect("a task stack"));
        let body = move |yielder: &Yielder<Reply, Ask>, _: Reply| {
            f(
                &Fiber {
                    model,
                    sim,
                    yielder,
                },
                task,
            )
        };
        // SAFETY: the coroutine borrows `model`, `f` and the task's data, which outlive this
        // function; every coroutine lives in `live`, a local of this function, and is either
        // run to completion or dropped (which unwinds it) before the function returns. None
        // is forgotten.
        let co = unsafe { Coroutine::with_stack_unchecked(stack, body) };
        Live {
            index,
            co,
            reply: Reply::Start,
        }
    };
    for (i, t) in queue.by_ref().take(WINDOW) {
        live.push(start(i, t, &mut stacks));
    }
    let mut designs: Vec<Design> = Vec::new();
    let mut asks: Vec<(usize, usize, Option<usize>)> = Vec::new();
    let mut out: Vec<Evaluation> = Vec::new();
    while !live.is_empty() {
        designs.clear();
        asks.clear();
        let mut k = 0;
        while k < live.len() {
            let reply = std::mem::replace(&mut live[k].reply, Reply::Start);
            match live[k].co.resume(reply) {
                CoroutineResult::Yield(Ask::One(d)) => {
                    asks.push((k, designs.len(), None));
                    designs.push(d);
                    k += 1;
                }
                CoroutineResult::Yield(Ask::Many(ds)) => {
                    asks.push((k, designs.len(), Some(ds.len())));
                    designs.extend(ds);
                    k += 1;
                }
                CoroutineResult::Return(r) => {
                    let done = live.swap_remove(k);
                    results[done.index] = Some(r);
                    stacks.push(done.co.into_stack());
                    if let Some((i, t)) = queue.next() {
                        live.push(start(i, t, &mut stacks));
                    }
                }
            }
        }
        if designs.is_empty() {
            continue;
        }
        if out.is_empty() {
            out.push(model.evaluate(&designs[0], &sim));
        }
        out.resize(designs.len(), out[0]);
        model.evaluate_many(&designs, &sim, &mut out);
        for &(k, s, many) in &asks {
            live[k].reply = match many {
                None => Reply::One(out[s]),
                Some(len) => Reply::Many(out[s..s + len].to_vec()),
            };
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every task ran to completion"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::{best_pressure_for, Nominal};

    #[test]
    fn more_tasks_than_the_window_give_each_its_own_answer_in_order() {
        let (p, sim) = (Params::default(), SimOptions::default());
        let strokes: Vec<f64> = (0..(WINDOW + 37)).map(|i| 0.1 + 0.001 * i as f64).collect();
        let design = |s: f64| Design {
            stroke_m: s,
            tank_radius_m: 0.09,
            gear_radius_m: 0.003,
            ..Design::TABLE4
        };
        let got = lockstep_here(&Nominal(&p), &sim, strokes.clone(), |m, s| {
            best_pressure_for(m, &design(s), &sim)
        });
        for (g, s) in got.iter().zip(&strokes) {
            assert_eq!(*g, best_pressure_for(&Nominal(&p), &design(*s), &sim));
        }
    }

    #[test]
    fn a_batch_request_and_single_ones_mix() {
        let (p, sim) = (Params::default(), SimOptions::default());
        let m = Nominal(&p);
        let got = lockstep(&m, &sim, &[1usize, 5, 0, 3], |f, &n| {
            let designs = vec![Design::TABLE4; n];
            let mut out = vec![m.evaluate(&Design::TABLE4, &sim); n];
            f.evaluate_many(&designs, &sim, &mut out);
            (out.len(), f.evaluate(&Design::TABLE4, &sim))
        });
        let alone = m.evaluate(&Design::TABLE4, &sim);
        assert_eq!(got, [1, 5, 0, 3].map(|n| (n, alone)));
    }

    #[test]
    fn a_panicking_task_panics_the_caller_and_unwinds_the_others() {
        let (p, sim) = (Params::default(), SimOptions::default());
        let r = std::panic::catch_unwind(|| {
            lockstep_here(&Nominal(&p), &sim, vec![0, 1, 2], |f, i| {
                let e = f.evaluate(&Design::TABLE4, &sim);
                assert!(i != 1, "task 1 fails");
                e
            })
        });
        assert!(r.is_err());
    }
}
