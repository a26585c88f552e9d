//! A divergence source: the PPE source as the velocity divergence of the gradient's own adjoint,
//! with an optional relaxation of the number density on a physical time,
//!
//!   bᵢ = −(ρ/Δt) ⟨∇·u*⟩ᵢ + (ρ/(Δt τ)) (n*ᵢ − n0)/n0,
//!   ⟨∇·u⟩ᵢ = (d/n0) Σⱼ (u_ij·r_ij) w(|r_ij|)/|r_ij|²   (the MPS divergence, Koshizuka & Oka 1996),
//!
//! over the neighbours within the pressure gradient's r_e, with its n0.
//!
//! # Why this divergence
//! The pressure does work on the fluid through the gradient: with volumes V = l0^d and
//! Fᵢ = −V⟨∇p⟩ᵢ, the power Σᵢ uᵢ·Fᵢ of the CMPS pair force (pᵢ + pⱼ) r_ij w/|r_ij|² is, after
//! swapping i and j in the pⱼ half (r_ji = −r_ij),
//!
//!   −V (d/n0) Σᵢ Σⱼ (pᵢ + pⱼ) uᵢ·r_ij w/r² = V Σᵢ pᵢ (d/n0) Σⱼ (u_ij·r_ij) w/r² = V Σᵢ pᵢ ⟨∇·u⟩ᵢ,
//!
//! so this divergence is the negative adjoint of the CMPS gradient, as ∇· is of ∇ in the
//! continuum (∫u·∇p = −∫p∇·u with p = 0 on the surface). HS's Dn/Dt is a divergence too,
//! −n0⟨∇·u⟩ with the kernel −w'(r)/r = r_e/r³ instead of w/r²: the exact rate of n, so it keeps
//! each particle's n at its start and shares the number density's bias on a disordered
//! arrangement (a disordered set at n = n0 fills more volume).
//!
//! Being the adjoint pays only with the matching matrix: the pressure stage cannot add energy
//! when the PPE's matrix is GᵀG (the exact projection), not with eq 4's Laplacian, which this
//! source is solved with. docs/refined_mps.md derives this and measures both: with eq 4's matrix
//! this source keeps a solitary wave worse than the standard one, and it is kept as a measured
//! option, not a default.
//!
//! # The relaxation
//! A rate alone lets the accumulated divergence error drift the volume. The second term asks
//! for ⟨∇·u⟩ = (n* − n0)/(n0 τ), a compressed particle expanding back over the time τ (the
//! standard source is this term with τ = Δt/γ, a time that shrinks with the step, so its
//! pressure grows as 1/Δt²; with a fixed τ it grows as 1/Δt only, and halving the step does not
//! double its kick). τ = 0 (the default) leaves it out.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Context, Operator, PpeSource, SourceInput, Stencil};
use crate::model::particles::Vector;
use crate::model::weight::w;

/// bᵢ = −(ρ/Δt)⟨∇·u*⟩ᵢ + (ρ/(Δt τ))(n*ᵢ − n0)/n0.
pub struct DivergenceSource {
    /// r_e [m] and n0 of the pressure gradient.
    r_e: f64,
    n0_gradient: f64,
    /// n0 of the number density's radius, which n* is measured at.
    n0: f64,
    /// ρ [kg/m³].
    density: f64,
    /// τ [s]; 0 for none.
    relaxation_time: f64,
}

/// The parameters of [`DivergenceSource`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DivergenceSourceParameters {
    /// τ [s] ≥ 0: the time over which a number-density error is relaxed; 0 (the default): none.
    pub divergence_relaxation_time: f64,
}

impl Operator for DivergenceSource {
    const NAME: &'static str = "divergence";
    type Parameters = DivergenceSourceParameters;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self {
        let (gradient, density) = (context.references.gradient, context.references.number_density);
        Self {
            r_e: gradient.r_e,
            n0_gradient: gradient.n0,
            n0: density.n0,
            density: context.density,
            relaxation_time: parameters.divergence_relaxation_time,
        }
    }

    fn problems(parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        let tau = parameters.divergence_relaxation_time;
        if tau >= 0.0 && tau.is_finite() {
            vec![]
        } else {
            vec![("divergence_relaxation_time", format!("must be a time ≥ 0 s (0 for none), got {tau}"))]
        }
    }
}

/// ⟨∇·u⟩ᵢ = (d/n0) Σⱼ (u_ij·r_ij) w/|r_ij|² within r_e, for every particle.
pub fn divergence<const D: usize>(stencil: &Stencil<'_, D>, velocity: &[Vector<D>], r_e: f64, n0: f64, out: &mut [f64]) {
    let scale = D as f64 / n0;
    out.par_iter_mut().enumerate().for_each(|(i, div)| {
        let mut sum = 0.0;
        for &j in stencil.neighbours.of(i) {
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            let w_ij = if r2 > 0.0 { w(r2.sqrt(), r_e) } else { 0.0 };
            if w_ij > 0.0 {
                sum += (velocity[j] - velocity[i]).dot(&r_ij) * w_ij / r2;
            }
        }
        *div = scale * sum;
    });
}

impl<const D: usize> PpeSource<D> for DivergenceSource {
    fn source(&mut self, input: &SourceInput<'_, D>, out: &mut [f64]) {
        divergence(input.stencil, input.velocity, self.r_e, self.n0_gradient, out);
        let rate = -self.density / input.dt;
        let relaxation = if self.relaxation_time > 0.0 { self.density / (input.dt * self.relaxation_time * self.n0) } else { 0.0 };
        let n0 = self.n0;
        out.par_iter_mut().zip(input.n_star.par_iter()).for_each(|(b, n)| *b = rate * *b + relaxation * (n - n0));
    }

    fn radius(&self) -> f64 {
        self.r_e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::particles::Kind;
    use crate::model::space::Space;
    use crate::model::weight::LatticeReference;
    use crate::scheme::operators::cmps::CmpsReference;
    use crate::scheme::operators::{Cmps, PressureGradient};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const L0: f64 = 0.1;
    /// Relative round-off of sums of a few dozen terms of size |A|.
    const ROUND_OFF: f64 = 1e-12;

    /// Random velocities in [−1, 1]² m/s for `n` particles.
    fn random_velocity(n: usize, rng: &mut ChaCha8Rng) -> Vec<Vector<2>> {
        (0..n).map(|_| Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect()
    }

    /// A 15 × 15 lattice, each point moved by up to `jitter`·l0, and its neighbours.
    fn cloud(jitter: f64, seed: u64) -> (Vec<Vector<2>>, Space<2>, NeighbourList, LatticeReference) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let side = 15;
        let position: Vec<Vector<2>> = (0..side * side)
            .map(|k| {
                let offset = Vector::<2>::new(rng.random_range(-jitter..=jitter), rng.random_range(-jitter..=jitter));
                (Vector::<2>::new((k % side) as f64, (k / side) as f64) + offset) * L0
            })
            .collect();
        let space = Space::new(Vector::<2>::repeat(-L0), Vector::<2>::repeat(side as f64 * L0), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(L0, 2.1 * L0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        (position, space, neighbours, reference)
    }

    fn interior(x: &Vector<2>) -> bool {
        x.iter().all(|c| *c > 4.0 * L0 && *c < 10.0 * L0)
    }

    /// On the lattice the MPS divergence of u = A x is tr(A), exactly, for every A.
    #[test]
    fn linear_fields_on_a_lattice_give_the_trace() {
        let (position, space, neighbours, reference) = cloud(0.0, 0);
        let kind = vec![Kind::Fluid; position.len()];
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        for a in [[[0.0, 1.0], [0.0, 0.0]], [[0.0, -1.0], [1.0, 0.0]], [[2.0, 0.5], [-0.3, -2.0]], [[1.0, 0.0], [0.0, 1.0]], [[0.7, 0.2], [0.0, -0.1]]] {
            let velocity: Vec<Vector<2>> = position.iter().map(|x| Vector::<2>::new(a[0][0] * x[0] + a[0][1] * x[1], a[1][0] * x[0] + a[1][1] * x[1])).collect();
            let mut div = vec![0.0; position.len()];
            divergence(&stencil, &velocity, reference.r_e, reference.n0, &mut div);
            let trace = a[0][0] + a[1][1];
            for (x, d) in position.iter().zip(&div) {
                if interior(x) {
                    assert!((d - trace).abs() < ROUND_OFF * 4.0, "A = {a:?} at {x:?}: ⟨∇·u⟩ = {d}, expected {trace}");
                }
            }
        }
    }

    /// bᵢ = −(ρ/Δt)⟨∇·u⟩ᵢ + (ρ/(Δt τ))(nᵢ − n0)/n0 on a perturbed, moving cloud: the source is
    /// the rate and the relaxation, each with its own scale.
    #[test]
    fn the_source_is_the_rate_plus_the_relaxation() {
        use crate::model::weight::LaplacianWeight;
        use crate::scheme::operators::{number_density, Context, References, WallRepulsion};
        let (position, space, neighbours, reference) = cloud(0.2, 7);
        let kind = vec![Kind::Fluid; position.len()];
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let velocity = random_velocity(position.len(), &mut ChaCha8Rng::seed_from_u64(8));
        let mut n_star = vec![0.0; position.len()];
        number_density(&stencil, reference.r_e, &mut n_star);
        let references = References { number_density: reference, gradient: reference, laplacian: reference };
        let context = Context { l0: L0, references, laplacian: LaplacianWeight::standard::<2>(&reference), density: 1000.0, kinematic_viscosity: 0.0, wall_repulsion: WallRepulsion::Radial };
        let (dt, tau) = (1e-3, 0.05);
        let input = SourceInput { stencil: &stencil, n_star: &n_star, velocity: &velocity, dt };
        let mut b = vec![0.0; position.len()];
        DivergenceSource::new::<2>(DivergenceSourceParameters { divergence_relaxation_time: tau }, &context).source(&input, &mut b);
        let mut div = vec![0.0; position.len()];
        divergence(&stencil, &velocity, reference.r_e, reference.n0, &mut div);
        for i in 0..position.len() {
            let (rate, relaxation) = (-1000.0 / dt * div[i], 1000.0 / (dt * tau) * (n_star[i] - reference.n0) / reference.n0);
            assert!((b[i] - rate - relaxation).abs() <= ROUND_OFF * (rate.abs() + relaxation.abs()), "particle {i}: {} against {rate} + {relaxation}", b[i]);
        }
        assert!(n_star.iter().any(|n| (n - reference.n0).abs() > 1e-3 * reference.n0), "the cloud has a density error to relax");
    }

    /// The adjoint identity Σᵢ uᵢ·⟨∇p⟩ᵢ = −Σᵢ pᵢ⟨∇·u⟩ᵢ of the CMPS gradient on a perturbed cloud
    /// with random pressures and velocities: the pressure's power is V Σ p⟨∇·u⟩.
    #[test]
    fn it_is_the_negative_adjoint_of_the_cmps_gradient_on_a_perturbed_cloud() {
        let (position, space, neighbours, reference) = cloud(0.3, 5);
        let kind = vec![Kind::Fluid; position.len()];
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let pressure: Vec<f64> = position.iter().map(|_| rng.random_range(0.0..1.0)).collect();
        let velocity = random_velocity(position.len(), &mut rng);
        let mut grad = vec![Vector::<2>::zeros(); position.len()];
        Cmps::at(CmpsReference::Zero, reference).gradient(&stencil, &pressure, &mut grad);
        let mut div = vec![0.0; position.len()];
        divergence(&stencil, &velocity, reference.r_e, reference.n0, &mut div);
        let power: f64 = velocity.iter().zip(&grad).map(|(u, g)| u.dot(g)).sum();
        let adjoint: f64 = pressure.iter().zip(&div).map(|(p, d)| p * d).sum();
        let scale: f64 = velocity.iter().zip(&grad).map(|(u, g)| u.norm() * g.norm()).sum();
        println!("Σ u·∇p = {power:.6e}, −Σ p∇·u = {:.6e}", -adjoint);
        assert!((power + adjoint).abs() < ROUND_OFF * scale, "Σ u·∇p = {power:e} against −Σ p ∇·u = {:e}", -adjoint);
    }
}
