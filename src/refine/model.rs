//! What the optimiser sees of the train: one small trait, a design in and an evaluation out.
//!
//! The refinement ([`refine_with`](super::refine_with)), its pressure root find
//! ([`best_pressure`](super::pressure::best_pressure)), its active-set polish and its
//! local checks only ever ask a [`Model`] four things:
//!
//! - the parameters whose bounds and scales define the search space ([`Model::params`]): the
//!   unit box, the active bounds, the margin scales of the penalty;
//! - the evaluation of one design ([`Model::evaluate`]) and of many ([`Model::evaluate_many`],
//!   the batch kernel's entry point: the local check and every lockstep batch);
//! - the closed-form wheel-slip limit on the design's pressure ([`Model::slip_limit`]), the
//!   first guess of the pressure root find;
//! - how many kernel runs one evaluation costs ([`Model::runs_per_eval`]), for the counters.
//!
//! The stages that work in parallel ask for `M: Model + Sync`; inside them every search runs
//! as a [`lockstep`](crate::sim::lockstep) task, whose model (a
//! [`Fiber`](super::fiber::Fiber)) batches its evaluations with the other tasks'.
//!
//! An evaluation must keep the meaning the optimiser relies on: margins positive or zero when
//! satisfied, `outcome.t_finish_s` the time to minimise, and, for fixed other variables, the
//! wheel-slip and track-end margins falling and the finish margin rising with
//! `design.p0_gauge_pa`. [`Nominal`] is the model of `spec/model.md` with fixed coefficients
//! (what `trainsweep refine` optimises); `robust::RobustModel` evaluates the worst corners of an
//! uncertainty box and merges them into one such evaluation.

use crate::model::{Derived, Design, Params};
use crate::sim::batch::evaluate_many_derived;
use crate::sim::{evaluate_derived, evaluate_many, Evaluation, SimOptions};

/// The train as an optimiser sees it (see the module docs).
pub trait Model {
    /// Bounds (the search space) and the scales of the margins.
    fn params(&self) -> &Params;

    /// Evaluates one design; `design.p0_gauge_pa` is the pressure the optimiser chose.
    fn evaluate(&self, design: &Design, sim: &SimOptions) -> Evaluation;

    /// Evaluates many designs into `out` (same length); the same results as
    /// [`Model::evaluate`] on each.
    fn evaluate_many(&self, designs: &[Design], sim: &SimOptions, out: &mut [Evaluation]) {
        for (d, o) in designs.iter().zip(out.iter_mut()) {
            *o = self.evaluate(d, sim);
        }
    }

    /// The closed-form largest pressure of `design` that does not slip at the start (Pa).
    fn slip_limit(&self, design: &Design) -> f64;

    /// Kernel runs per evaluation.
    fn runs_per_eval(&self) -> u32 {
        1
    }
}

/// How a design becomes a train: the derived quantities the kernel integrates. The model's
/// rules give them ([`Ideal`]); a train built from real parts has its own inner radius, piston
/// mass and length (`parts::Assembly`), and a lockstep task queues its runs with the other
/// tasks' ([`Queued`](super::fiber::Queued)). [`Nominal`] and `robust::RobustModel` evaluate
/// through one, so every objective holds for ideal and built trains alike.
pub trait Build {
    /// The derived quantities of `d` under `p`.
    fn derived(&self, p: &Params, d: &Design) -> Derived;

    /// One run of `d` under `p`.
    fn evaluate(&self, p: &Params, d: &Design, sim: &SimOptions) -> Evaluation {
        evaluate_derived(p, d, self.derived(p, d), sim)
    }

    /// Runs of every design under `p` into `out` (same length): the same results as
    /// [`Build::evaluate`] on each.
    fn evaluate_many(
        &self,
        p: &Params,
        designs: &[Design],
        sim: &SimOptions,
        out: &mut [Evaluation],
    ) {
        let derived: Vec<Derived> = designs.iter().map(|d| self.derived(p, d)).collect();
        evaluate_many_derived(p, designs, &derived, sim, out);
    }
}

/// The trains of `spec/model.md`: every part sized from the design by the model's rules.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Ideal;

impl Build for Ideal {
    fn derived(&self, p: &Params, d: &Design) -> Derived {
        Derived::new(p, d)
    }

    /// The kernel sizes the train itself: no derived quantities to pass.
    fn evaluate_many(
        &self,
        p: &Params,
        designs: &[Design],
        sim: &SimOptions,
        out: &mut [Evaluation],
    ) {
        evaluate_many(p, designs, sim, out);
    }
}

/// The model of `spec/model.md` with the coefficients of `params`, its trains made by a
/// `Build` ([`Ideal`]: by the model's rules).
#[derive(Debug, Clone, Copy)]
pub struct Nominal<'a, B = Ideal>(pub &'a Params, pub B);

impl<B: Build> Model for Nominal<'_, B> {
    fn params(&self) -> &Params {
        self.0
    }

    fn evaluate(&self, design: &Design, sim: &SimOptions) -> Evaluation {
        self.1.evaluate(self.0, design, sim)
    }

    fn evaluate_many(&self, designs: &[Design], sim: &SimOptions, out: &mut [Evaluation]) {
        self.1.evaluate_many(self.0, designs, sim, out);
    }

    fn slip_limit(&self, design: &Design) -> f64 {
        self.1.derived(self.0, design).p0_gauge_max_pa
    }
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// `nominal` by example.
    #[test]
    fn example_nominal() {
        use crate::refine::model::{Ideal, Model, Nominal};
        use crate::{evaluate, Design, Params, SimOptions};
        let p = Params::default();
        let sim = SimOptions::default();
        let m = Nominal(&p, Ideal);
        assert_eq!(
            m.evaluate(&Design::TABLE4, &sim),
            evaluate(&p, &Design::TABLE4, &sim)
        );
        assert!((m.slip_limit(&Design::TABLE4) - 95_050.7).abs() < 0.05);
    }
}
