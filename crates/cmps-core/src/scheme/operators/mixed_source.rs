//! A mixed source: the rate of HS and a small share of the number density's deviation,
//!
//!   bᵢ = (ρ/(n0 Δt)) (Dn/Dt)ᵢ + γ_m (ρ/Δt²)(n*ᵢ − n0)/n0.
//!
//! HS ([`super::higher_order_source`]) acts on the rate of compression only, so the density
//! error it leaves accumulates; the second term, the standard source with a small relaxation
//! γ_m, pulls n back towards n0 over about 1/γ_m steps without the pressure noise of the full
//! standard source. Mixing a velocity-divergence term with a small density-deviation term is the
//! source of Tanaka & Masunaga (2010, J. Comput. Phys. 229, 4279–4290); here the rate term is
//! HS's Dn/Dt, whose discretisation follows the number density itself.

use serde::{Deserialize, Serialize};

use super::{Context, HigherOrderSource, NoParameters, Operator, PpeSource, SourceInput, StandardSource};

/// HS plus γ_m times the standard source.
pub struct MixedSource {
    rate: HigherOrderSource,
    /// The standard source with relaxation γ_m.
    deviation: StandardSource,
}

/// The parameters of [`MixedSource`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MixedSourceParameters {
    /// γ_m ∈ (0, 1]: the share of the standard source. Default 0.01.
    pub mixed_relaxation: f64,
}

impl Default for MixedSourceParameters {
    fn default() -> Self {
        Self { mixed_relaxation: 0.01 }
    }
}

impl Operator for MixedSource {
    const NAME: &'static str = "mixed";
    type Parameters = MixedSourceParameters;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self {
        let deviation = StandardSource { relaxation: parameters.mixed_relaxation, n0: context.references.number_density.n0, density: context.density };
        Self { rate: HigherOrderSource::new::<D>(NoParameters {}, context), deviation }
    }

    fn problems(parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        let gamma = parameters.mixed_relaxation;
        if gamma > 0.0 && gamma <= 1.0 { vec![] } else { vec![("mixed_relaxation", format!("must be in (0, 1], got {gamma}"))] }
    }
}

impl<const D: usize> PpeSource<D> for MixedSource {
    fn source(&mut self, input: &SourceInput<'_, D>, out: &mut [f64]) {
        self.rate.source(input, out);
        self.deviation.add_to(input.n_star, input.dt, out);
    }

    fn radius(&self) -> f64 {
        PpeSource::<D>::radius(&self.rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::particles::{Kind, Vector};
    use crate::model::space::Space;
    use crate::model::weight::LatticeReference;
    use crate::scheme::operators::{number_density, References, StandardSource, Stencil};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Relative round-off of adding two sums of a few dozen terms.
    const ROUND_OFF: f64 = 1e-12;

    /// On a perturbed, moving cloud the mixed source is HS plus γ_m/γ times the standard source.
    #[test]
    fn it_is_hs_plus_a_share_of_the_standard_source() {
        let l0 = 0.1;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let position: Vec<Vector<2>> =
            (0..225).map(|k| Vector::<2>::new((k % 15) as f64 + rng.random_range(-0.2..0.2), (k / 15) as f64 + rng.random_range(-0.2..0.2)) * l0).collect();
        let velocity: Vec<Vector<2>> = (0..225).map(|_| Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
        let kind = vec![Kind::Fluid; 225];
        let space = Space::new(Vector::<2>::repeat(-l0), Vector::<2>::repeat(1.6), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let mut n_star = vec![0.0; 225];
        number_density(&stencil, reference.r_e, &mut n_star);
        let references = References { number_density: reference, gradient: reference, laplacian: reference };
        let context = Context { l0, references, laplacian: crate::model::weight::LaplacianWeight::standard::<2>(&reference), density: 1000.0, kinematic_viscosity: 0.0, wall_repulsion: Default::default() };
        let input = SourceInput { stencil: &stencil, n_star: &n_star, velocity: &velocity, dt: 1e-3 };
        let gamma_m = 0.03;
        let run = |source: &mut dyn PpeSource<2>| {
            let mut b = vec![0.0; 225];
            source.source(&input, &mut b);
            b
        };
        let mixed = run(&mut MixedSource::new::<2>(MixedSourceParameters { mixed_relaxation: gamma_m }, &context));
        let hs = run(&mut HigherOrderSource::new::<2>(NoParameters {}, &context));
        let standard = run(&mut StandardSource { relaxation: gamma_m, n0: reference.n0, density: 1000.0 });
        for i in 0..225 {
            let expected = hs[i] + standard[i];
            let scale = hs[i].abs() + standard[i].abs();
            assert!((mixed[i] - expected).abs() <= ROUND_OFF * scale, "particle {i}: {} vs HS + γ_m standard = {expected}", mixed[i]);
        }
        assert!(standard.iter().any(|b| b.abs() > 0.0) && hs.iter().any(|b| b.abs() > 0.0), "both terms take part");
    }
}
