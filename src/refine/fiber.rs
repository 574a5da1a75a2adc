//! The refinement's searches side by side: each start, polish, screening run or sample's root
//! find is a [`lockstep`](crate::sim::lockstep) task whose model is a [`Fiber`], so their
//! evaluations fill the batch kernel's lanes together ([`Model::evaluate_many`]).
//!
//! A [`Fiber`] is the scheduler's model as one task sees it: an evaluation at the scheduler's
//! [`SimOptions`] suspends the task until the batch is evaluated. Results are exactly those
//! of running each task alone (the lockstep module says why).
//!
//! When the tasks' trains differ in how they are built (each part combination of the parts
//! search is its own [`Build`]), the batching sits one level lower: [`lockstep_built`] gives
//! each task a [`Queue`], whose [`Queued`] builds ask for single runs (parameters, design,
//! derived quantities), and a batch is evaluated with one kernel call per distinct parameter
//! set (the nominal model and the corners of a robust one).

use crate::error::Result;
use crate::model::{Derived, Design, Params};
use crate::observe::Observer;
use crate::sim::batch::{blank, evaluate_many_derived};
use crate::sim::lockstep::{side_by_side, side_by_side_par, Asker};
use crate::sim::{Evaluation, SimOptions};

use super::model::{Build, Model};

/// The model a lockstep task sees (see the module docs).
pub struct Fiber<'a, M: ?Sized> {
    model: &'a M,
    sim: SimOptions,
    kernel: &'a Asker<'a, Design, Evaluation>,
}

impl<M: Model + ?Sized> Model for Fiber<'_, M> {
    fn params(&self) -> &Params {
        self.model.params()
    }

    fn evaluate(&self, design: &Design, sim: &SimOptions) -> Evaluation {
        // Other options than the scheduler's (no caller does this) run here, on the task's
        // stack, one at a time.
        if *sim != self.sim {
            return self.model.evaluate(design, sim);
        }
        self.kernel.ask(*design)
    }

    fn evaluate_many(&self, designs: &[Design], sim: &SimOptions, out: &mut [Evaluation]) {
        assert_eq!(designs.len(), out.len(), "one output slot per design");
        if *sim != self.sim {
            return self.model.evaluate_many(designs, sim, out);
        }
        out.copy_from_slice(&self.kernel.ask_many(designs.to_vec()));
    }

    fn slip_limit(&self, design: &Design) -> f64 {
        self.model.slip_limit(design)
    }

    fn runs_per_eval(&self) -> u32 {
        self.model.runs_per_eval()
    }
}

/// One batch of designs through the model's batch evaluation.
fn answer<M: Model + ?Sized>(model: &M, sim: &SimOptions, designs: &[Design]) -> Vec<Evaluation> {
    let mut out = vec![blank(); designs.len()];
    model.evaluate_many(designs, sim, &mut out);
    out
}

/// `f` on every task side by side over the current rayon pool, results in task order: the same
/// results as `f(model, task)` on each. Stops between batches when `obs` asks
/// ([`crate::error::Error::Interrupted`]).
pub fn lockstep<M, T, R>(
    model: &M,
    sim: &SimOptions,
    tasks: &[T],
    obs: &dyn Observer,
    f: impl Fn(&Fiber<'_, M>, &T) -> R + Sync,
) -> Result<Vec<R>>
where
    M: Model + Sync + ?Sized,
    T: Sync,
    R: Send,
{
    let sim = *sim;
    side_by_side_par(
        tasks,
        obs,
        |ds| answer(model, &sim, ds),
        |kernel, t| f(&Fiber { model, sim, kernel }, t),
    )
}

/// [`lockstep`] on the calling thread alone.
pub fn lockstep_here<M, T, R>(
    model: &M,
    sim: &SimOptions,
    tasks: Vec<T>,
    obs: &dyn Observer,
    f: impl Fn(&Fiber<'_, M>, T) -> R,
) -> Result<Vec<R>>
where
    M: Model + ?Sized,
{
    let sim = *sim;
    side_by_side(
        tasks,
        obs,
        |ds| answer(model, &sim, ds),
        |kernel, t| f(&Fiber { model, sim, kernel }, t),
    )
}

/// One run a [`Queued`] build asks for.
pub struct Run {
    params: Params,
    design: Design,
    derived: Derived,
}

/// What a task of [`lockstep_built`] asks the kernel through.
pub struct Queue<'a> {
    kernel: &'a Asker<'a, Run, Evaluation>,
    sim: SimOptions,
}

impl<'a> Queue<'a> {
    /// Trains made by `build` whose runs at the scheduler's options wait for the batch.
    pub fn build<B: Build>(&self, build: B) -> Queued<'a, B> {
        Queued {
            build,
            kernel: self.kernel,
            sim: self.sim,
        }
    }
}

/// A [`Build`] inside a lockstep task (see the module docs).
pub struct Queued<'a, B> {
    build: B,
    kernel: &'a Asker<'a, Run, Evaluation>,
    sim: SimOptions,
}

impl<B: Build> Queued<'_, B> {
    /// The run of `d` under `p` that waits for the batch.
    fn run(&self, p: &Params, d: &Design) -> Run {
        Run {
            params: p.clone(),
            design: *d,
            derived: self.build.derived(p, d),
        }
    }
}

impl<B: Build> Build for Queued<'_, B> {
    fn derived(&self, p: &Params, d: &Design) -> Derived {
        self.build.derived(p, d)
    }

    fn evaluate(&self, p: &Params, d: &Design, sim: &SimOptions) -> Evaluation {
        if *sim != self.sim {
            return self.build.evaluate(p, d, sim);
        }
        self.kernel.ask(self.run(p, d))
    }

    fn evaluate_many(
        &self,
        p: &Params,
        designs: &[Design],
        sim: &SimOptions,
        out: &mut [Evaluation],
    ) {
        assert_eq!(designs.len(), out.len(), "one output slot per design");
        if *sim != self.sim {
            return self.build.evaluate_many(p, designs, sim, out);
        }
        let runs = designs.iter().map(|d| self.run(p, d)).collect();
        out.copy_from_slice(&self.kernel.ask_many(runs));
    }
}

/// One batch of runs: a batch-kernel call per distinct parameter set, results in run order.
fn answer_runs(sim: &SimOptions, runs: &[Run]) -> Vec<Evaluation> {
    let mut out = vec![blank(); runs.len()];
    let mut done = vec![false; runs.len()];
    for first in 0..runs.len() {
        if done[first] {
            continue;
        }
        let params = &runs[first].params;
        let mine: Vec<usize> = (first..runs.len())
            .filter(|&i| !done[i] && runs[i].params == *params)
            .collect();
        let designs: Vec<Design> = mine.iter().map(|&i| runs[i].design).collect();
        let derived: Vec<Derived> = mine.iter().map(|&i| runs[i].derived).collect();
        let mut got = vec![blank(); mine.len()];
        evaluate_many_derived(params, &designs, &derived, sim, &mut got);
        for (&i, e) in mine.iter().zip(got) {
            (out[i], done[i]) = (e, true);
        }
    }
    out
}

/// `f` on every task side by side over the current rayon pool, each with a [`Queue`] whose
/// builds batch their runs at `sim` with the other tasks': results in task order, the same as
/// running each task with its builds alone. Stops between batches when `obs` asks.
pub fn lockstep_built<T, R>(
    sim: &SimOptions,
    tasks: &[T],
    obs: &dyn Observer,
    f: impl Fn(&Queue<'_>, &T) -> R + Sync,
) -> Result<Vec<R>>
where
    T: Sync,
    R: Send,
{
    let sim = *sim;
    side_by_side_par(
        tasks,
        obs,
        |runs| answer_runs(&sim, runs),
        |kernel, t| f(&Queue { kernel, sim }, t),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Material, Placement};
    use crate::observe::Quiet;
    use crate::refine::{
        polish_refined, search_one, Candidate, Ideal, Nominal, RefineOptions, Source,
    };

    #[test]
    fn whole_searches_side_by_side_end_exactly_where_they_end_alone() {
        let p = Params::default();
        let opts = RefineOptions::default();
        let m = Nominal(&p, Ideal);
        let starts: Vec<Candidate> = [
            (Material::Pvc, Placement::Behind, 0.2),
            (Material::GalvanizedSteel, Placement::Behind, 0.35),
            (Material::Titanium, Placement::Underneath, 0.25),
        ]
        .into_iter()
        .map(|(material, placement, stroke_m)| {
            let d = Design {
                material,
                placement,
                stroke_m,
                tank_radius_m: 0.09,
                gear_radius_m: 0.003,
                ..Design::TABLE4
            };
            Candidate::from_evaluation(&p, &m.evaluate(&d, &opts.sim), Source::Given)
        })
        .collect();
        let alone = |c: &Candidate| {
            let mut r = search_one(&m, c, &opts).unwrap();
            polish_refined(&m, &mut r, &opts);
            r
        };
        let side_by_side = lockstep(&m, &opts.sim, &starts, &Quiet, |f, c| {
            let mut r = search_one(f, c, &opts).unwrap();
            polish_refined(f, &mut r, &opts);
            r
        })
        .unwrap();
        for (r, c) in side_by_side.iter().zip(&starts) {
            assert_eq!(*r, alone(c), "the same search, evaluation for evaluation");
        }
    }

    #[test]
    fn a_batch_request_and_single_ones_mix() {
        let (p, sim) = (Params::default(), SimOptions::default());
        let m = Nominal(&p, Ideal);
        let alone = m.evaluate(&Design::TABLE4, &sim);
        let got = lockstep(&m, &sim, &[1usize, 5, 0, 3], &Quiet, |f, &n| {
            let mut out = vec![alone; n];
            f.evaluate_many(&vec![Design::TABLE4; n], &sim, &mut out);
            (out, f.evaluate(&Design::TABLE4, &sim))
        })
        .unwrap();
        for (n, (many, one)) in [1, 5, 0, 3].into_iter().zip(got) {
            assert_eq!((many, one), (vec![alone; n], alone));
        }
    }
    /// The module by example.
    #[test]
    fn example_module() {
        use crate::refine::fiber::lockstep;
        use crate::refine::{best_pressure, Ideal, Nominal};
        use crate::{Design, Params, SimOptions};
        let (p, sim) = (Params::default(), SimOptions::default());
        let d = |s: f64| Design {
            stroke_m: s,
            tank_radius_m: 0.095,
            gear_radius_m: 0.003,
            ..Design::TABLE4
        };
        let strokes = [0.2, 0.25, 0.3];
        let side_by_side = lockstep(
            &Nominal(&p, Ideal),
            &sim,
            &strokes,
            &crate::Quiet,
            |m, &s| best_pressure(m, &d(s), &sim),
        )
        .unwrap();
        for (ch, &s) in side_by_side.iter().zip(&strokes) {
            assert_eq!(*ch, best_pressure(&Nominal(&p, Ideal), &d(s), &sim)); // the same bits
        }
    }
}
