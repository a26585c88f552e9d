//! What a time step needs from the other processes of a run on several ranks, and the run on
//! one process, which has none ([`Alone`]).
//!
//! On several ranks each rank holds the particles it owns and halo copies of the other ranks'
//! particles around its region (`crate::parallel`). Every stage computes at every particle it
//! holds, copies too; a copy near the halo's outer edge lacks neighbours, so its values are wrong
//! — and are replaced by its owner's before the next stage reads them ([`Partners::refresh`]).
//! The halo is two neighbour radii wide, because some stages read a neighbour's value of the
//! same stage (the strain-based viscosity's ν_t of j, the wall normal of j). What the step
//! reduces over particles (Δt's limits, the energies, the diagnostics) counts the owned
//! particles only, summed or maximised over the ranks. The pressure Poisson equation is one
//! system over all ranks, each owning the rows of its particles ([`Partners::solve`]).
//!
//! On one process every method is the identity, and the step is the single-process algorithm.

use std::borrow::Cow;

use super::ppe::{Ppe, PressureSolver, SolveParams, SolveReport};
use crate::model::particles::Particles;

/// The other ranks of the run, as the step sees them.
pub trait Partners<const D: usize> {
    /// Which particles this process owns (`None`: all).
    fn owned(&self) -> Option<&[bool]>;

    /// Replaces every halo copy in `particles` by its owner's particle, every field.
    fn refresh(&self, particles: &mut Particles<D>);

    /// The largest `x` over the ranks.
    fn max(&self, x: f64) -> f64;

    /// The sum of `x` over the ranks.
    fn sum(&self, x: f64) -> f64;

    /// The element-wise sum of `x` over the ranks.
    fn sum_all(&self, x: &mut [f64]);

    /// The sum of a count over the ranks.
    fn count(&self, n: usize) -> usize;

    /// The particles this process owns, in order.
    fn owned_particles<'a>(&self, particles: &'a Particles<D>) -> Cow<'a, Particles<D>> {
        match self.owned() {
            None => Cow::Borrowed(particles),
            Some(owned) => {
                let mut own = particles.clone();
                own.retain(owned);
                Cow::Owned(own)
            }
        }
    }

    /// The pressure of every particle from −⟨∇²p⟩ = b with `compressibility_term` on the
    /// diagonal: [`PressureSolver::solve`] on one process, one system over the ranks on several.
    #[allow(clippy::too_many_arguments)]
    fn solve(&self, solver: &mut PressureSolver, ppe: &Ppe<'_, D>, params: &SolveParams, pressure: &mut [f64]) -> SolveReport;

    /// Keeps the particles of `keep` (the step removed the others), so that [`Self::owned`]
    /// still describes the particles held.
    fn retain(&mut self, keep: &[bool]);
}

/// A run on one process.
pub struct Alone;

impl<const D: usize> Partners<D> for Alone {
    fn owned(&self) -> Option<&[bool]> {
        None
    }

    fn refresh(&self, _: &mut Particles<D>) {}

    fn max(&self, x: f64) -> f64 {
        x
    }

    fn sum(&self, x: f64) -> f64 {
        x
    }

    fn sum_all(&self, _: &mut [f64]) {}

    fn count(&self, n: usize) -> usize {
        n
    }

    fn solve(&self, solver: &mut PressureSolver, ppe: &Ppe<'_, D>, params: &SolveParams, pressure: &mut [f64]) -> SolveReport {
        solver.solve(ppe, params, pressure)
    }

    fn retain(&mut self, _: &[bool]) {}
}
