//! ECS, the error-compensating source of Khayyer & Gotoh (2011, J. Comput. Phys. 230,
//! 3093–3118): HS ([`super::higher_order_source`]) plus two terms that grow with the errors HS
//! leaves, so that a drifted number density is pulled back where it has drifted and nowhere
//! else.
//!
//! # Derivation
//! HS is the projection's ∇·u* written as the rate of the number density; it is silent about the
//! density error nᵢ − n0 that the time integration accumulates. Khayyer & Gotoh add, with the
//! state of the current step k (here the predicted one, n* and (Dn/Dt)*, the state HS reads),
//!
//!   bᵢ = (ρ/(n0 Δt)) (Dn/Dt)ᵢ                 (HS)
//!      + αᵢ (ρ/(n0 Δt)) (Dn/Dt)ᵢ              (αᵢ = |n*ᵢ − n0|/n0)
//!      + βᵢ (ρ/Δt²)(n*ᵢ − n0)/n0             (βᵢ = |Δt (Dn/Dt)ᵢ/n0|),
//!
//! with −⟨∇²p⟩ᵢ = bᵢ. Both coefficients are dimensionless measures of the instantaneous error:
//! αᵢ the relative density deviation, βᵢ the relative change of the density over one step. The
//! last term is the standard source with a relaxation coefficient βᵢ set by the flow itself in
//! place of the fixed γ — near zero where the particles are at rest in a settled arrangement
//! (so the pressure noise of the standard source does not appear there) and large where they
//! are being compressed quickly (an impact), where the density has to be restored fast. The
//! second term strengthens the rate where the density is already off. Where the density has
//! drifted but nothing moves, βᵢ = 0 and nothing restores it: the compensation acts only with
//! motion, which is when the error grows.

use rayon::prelude::*;

use super::higher_order_source::number_density_rate;
use super::{Context, NoParameters, Operator, PpeSource, SourceInput};

/// ECS (Khayyer & Gotoh 2011): HS and the two error-compensating terms.
pub struct ErrorCompensatingSource {
    /// r_e [m] of the number density.
    r_e: f64,
    /// n0 of the number density's radius.
    n0: f64,
    /// ρ [kg/m³].
    density: f64,
}

impl Operator for ErrorCompensatingSource {
    const NAME: &'static str = "error-compensating";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, context: &Context) -> Self {
        let reference = context.references.number_density;
        Self { r_e: reference.r_e, n0: reference.n0, density: context.density }
    }
}

impl<const D: usize> PpeSource<D> for ErrorCompensatingSource {
    fn source(&mut self, input: &SourceInput<'_, D>, out: &mut [f64]) {
        number_density_rate(input.stencil, input.velocity, self.r_e, out);
        let (n0, dt, density) = (self.n0, input.dt, self.density);
        out.par_iter_mut().zip(input.n_star.par_iter()).for_each(|(b, n)| {
            let rate = *b;
            let deviation = (n - n0) / n0;
            let alpha = deviation.abs();
            let beta = (dt * rate / n0).abs();
            *b = (1.0 + alpha) * density * rate / (n0 * dt) + beta * density * deviation / (dt * dt);
        });
    }

    fn radius(&self) -> f64 {
        self.r_e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::particles::{Kind, Vector};
    use crate::model::space::Space;
    use crate::model::weight::LatticeReference;
    use crate::scheme::operators::{number_density, References, Stencil};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Error of the central-difference oracle of the rate (h = 10⁻⁷ s), relative to the source
    /// scale ρ|u|/(Δt l0) with |u| ≤ 1 m/s: its round-off is ~10⁻¹⁵/h of n ≈ 10, measured
    /// ≤ 10⁻¹⁰ of that scale.
    const ORACLE_ERROR: f64 = 1e-8;

    fn context(reference: LatticeReference) -> Context {
        let references = References { number_density: reference, gradient: reference, laplacian: reference };
        Context { l0: 0.1, references, laplacian: crate::model::weight::LaplacianWeight::standard::<2>(&reference), density: 1000.0, kinematic_viscosity: 0.0, wall_repulsion: Default::default() }
    }

    /// On a lattice moving rigidly or at rest the source is zero (HS's rate is zero and so is
    /// βᵢ, whatever n* − n0 is at the edges); on a perturbed, moving cloud it is HS's rate times
    /// (1 + α) plus β times the standard source with γ = 1, each evaluated from n* and the
    /// brute-force rate (Dn/Dt)ᵢ = Σⱼ dw/dt.
    #[test]
    fn it_is_hs_with_the_two_compensating_terms() {
        let l0 = 0.1;
        let n = 15;
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let space = Space::new(Vector::<2>::repeat(-l0), Vector::<2>::repeat(1.6), [false; 2]);
        let kind = vec![Kind::Fluid; n * n];
        let dt = 1e-3;
        for (jitter, moving) in [(0.0, false), (0.2, true)] {
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            let position: Vec<Vector<2>> = (0..n * n)
                .map(|k| Vector::<2>::new((k % n) as f64 + rng.random_range(-0.5..0.5) * jitter, (k / n) as f64 + rng.random_range(-0.5..0.5) * jitter) * l0)
                .collect();
            let velocity: Vec<Vector<2>> = (0..n * n)
                .map(|_| if moving { Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) } else { Vector::<2>::new(0.3, -0.2) })
                .collect();
            let grid = CellGrid::build(&position, &space, reference.r_e);
            let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
            let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
            let mut n_star = vec![0.0; n * n];
            number_density(&stencil, reference.r_e, &mut n_star);
            let mut b = vec![0.0; n * n];
            ErrorCompensatingSource::new::<2>(NoParameters {}, &context(reference)).source(&SourceInput { stencil: &stencil, n_star: &n_star, velocity: &velocity, dt }, &mut b);
            for i in 0..n * n {
                // (Dn/Dt)ᵢ by a central difference of nᵢ along the motion, brute force over all pairs.
                let h = 1e-7;
                let n_at = |s: f64| -> f64 {
                    (0..n * n).filter(|&j| j != i).map(|j| crate::model::weight::w(((position[j] + velocity[j] * s) - (position[i] + velocity[i] * s)).norm(), reference.r_e)).sum()
                };
                let rate = (n_at(h) - n_at(-h)) / (2.0 * h);
                let (n0, rho) = (reference.n0, 1000.0);
                let deviation = (n_star[i] - n0) / n0;
                let expected = (1.0 + deviation.abs()) * rho * rate / (n0 * dt) + (dt * rate / n0).abs() * rho * deviation / (dt * dt);
                let scale = rho / (dt * l0);
                assert!((b[i] - expected).abs() <= ORACLE_ERROR * scale, "jitter {jitter}, particle {i}: {} vs {expected}", b[i]);
                if !moving {
                    assert!(b[i].abs() <= ORACLE_ERROR * scale, "rigid motion, particle {i}: b = {}", b[i]);
                }
            }
        }
    }
}
