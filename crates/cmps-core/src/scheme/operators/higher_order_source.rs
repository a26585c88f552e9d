//! HS, the higher-order source of Khayyer & Gotoh (2009, Coastal Eng. 56, 419–440): the PPE
//! source as the time derivative of the number density instead of its deviation from n0.
//!
//! # Derivation
//! The projection uⁿ⁺¹ = u* − (Δt/ρ)∇p with ∇·uⁿ⁺¹ = 0 gives ∇²p = (ρ/Δt)∇·u*, and the
//! continuity equation for the number density, (1/n)Dn/Dt = −∇·u, gives ∇·u* ≈ −(1/n0)(Dn/Dt)*.
//! Differentiate nᵢ = Σⱼ w(|r_ij|) along the motion, with r_ij = r_j − r_i, u_ij = u_j − u_i and
//! w = r_e/r − 1 (w' = −r_e/r²) inside r_e:
//!
//!   (Dn/Dt)ᵢ = Σⱼ w'(r_ij) (r_ij·u_ij)/r_ij = −Σⱼ (r_e/r_ij³)(r_ij·u_ij),
//!
//! so with the PPE written −⟨∇²p⟩ᵢ = bᵢ,
//!
//!   bᵢ = (ρ/(n0 Δt)) (Dn/Dt)ᵢ = −(ρ/(n0 Δt)) Σⱼ (r_e/r_ij³)(r_ij·u_ij),
//!
//! evaluated on the predicted state (r*, u*) over the neighbours of the number density (every
//! kind: walls and dummies carry the wall velocity). This is the published HS term (their
//! ⟨∇²p⟩ = (ρ/(n0Δt)) Σ (r_e/r³)(r_ij·u_ij)); the sign follows from r_ij and u_ij both being
//! "j minus i". A pair approaching (r_ij·u_ij < 0) raises n and gives b > 0, a pressure peak, as
//! the standard source γ(ρ/Δt²)(n* − n0)/n0 does for a compressed particle — but HS acts on the
//! rate, as the compressibility of the continuum does, instead of on the accumulated error, whose
//! particle-scale noise the standard source turns into pressure noise. Being a rate, it does not
//! restore a density that has drifted; the error-compensating source of Khayyer & Gotoh (2011)
//! adds that back.
//!
//! On a square or cubic lattice the second moment Σ (r_e/r) r̂ r̂ᵀ is isotropic, so for a linear
//! velocity field u = A x the sum is −tr(A) Σ(r_e/r)/d: zero for every divergence-free field
//! (tested to round-off), and the exact rate of change of n for a uniform expansion.

use rayon::prelude::*;

use super::{Context, NoParameters, Operator, PpeSource, SourceInput, Stencil};
use crate::model::particles::Vector;

/// HS (Khayyer & Gotoh 2009): bᵢ = (ρ/(n0 Δt)) (Dn/Dt)ᵢ.
pub struct HigherOrderSource {
    /// r_e [m] of the number density.
    r_e: f64,
    /// n0 of the number density's radius.
    n0: f64,
    /// ρ [kg/m³].
    density: f64,
}

impl Operator for HigherOrderSource {
    const NAME: &'static str = "higher-order";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, context: &Context) -> Self {
        let reference = context.references.number_density;
        Self { r_e: reference.r_e, n0: reference.n0, density: context.density }
    }
}

/// (Dn/Dt)ᵢ = −Σⱼ (r_e/r³)(r_ij·u_ij) over the neighbours within r_e, for every particle.
pub fn number_density_rate<const D: usize>(stencil: &Stencil<'_, D>, velocity: &[Vector<D>], r_e: f64, out: &mut [f64]) {
    let r_e2 = r_e * r_e;
    out.par_iter_mut().enumerate().for_each(|(i, rate)| {
        *rate = 0.0;
        for &j in stencil.neighbours.of(i) {
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            if r2 > 0.0 && r2 < r_e2 {
                *rate -= r_e / (r2 * r2.sqrt()) * r_ij.dot(&(velocity[j] - velocity[i]));
            }
        }
    });
}

impl<const D: usize> PpeSource<D> for HigherOrderSource {
    fn source(&mut self, input: &SourceInput<'_, D>, out: &mut [f64]) {
        number_density_rate(input.stencil, input.velocity, self.r_e, out);
        let scale = self.density / (self.n0 * input.dt);
        out.par_iter_mut().for_each(|b| *b *= scale);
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
    use crate::scheme::operators::number_density;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const L0: f64 = 0.1;
    const R_E: f64 = 2.1 * L0;
    /// Relative round-off of sums of a few dozen terms of size r_e|A|/l0.
    const ROUND_OFF: f64 = 1e-12;

    struct Cloud {
        position: Vec<Vector<2>>,
        kind: Vec<Kind>,
        space: Space<2>,
    }

    impl Cloud {
        fn rate(&self, velocity: &[Vector<2>]) -> Vec<f64> {
            let grid = CellGrid::build(&self.position, &self.space, R_E);
            let neighbours = NeighbourList::build(&self.position, &self.space, &grid, R_E);
            let stencil = Stencil { position: &self.position, kind: &self.kind, neighbours: &neighbours, space: &self.space, owned: None };
            let mut rate = vec![0.0; self.position.len()];
            number_density_rate(&stencil, velocity, R_E, &mut rate);
            rate
        }

        fn number_density(&self, position: &[Vector<2>]) -> Vec<f64> {
            let grid = CellGrid::build(position, &self.space, R_E);
            let neighbours = NeighbourList::build(position, &self.space, &grid, R_E);
            let stencil = Stencil { position, kind: &self.kind, neighbours: &neighbours, space: &self.space, owned: None };
            let mut n = vec![0.0; position.len()];
            number_density(&stencil, R_E, &mut n);
            n
        }
    }

    /// A 15 × 15 lattice, each point moved by up to `jitter`·l0.
    fn cloud(jitter: f64, seed: u64) -> Cloud {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let side = 15;
        let position = (0..side * side)
            .map(|k| {
                let offset = Vector::<2>::new(rng.random_range(-jitter..=jitter), rng.random_range(-jitter..=jitter));
                (Vector::<2>::new((k % side) as f64, (k / side) as f64) + offset) * L0
            })
            .collect();
        let space = Space::new(Vector::<2>::repeat(-L0), Vector::<2>::repeat(side as f64 * L0), [false; 2]);
        Cloud { position, kind: vec![Kind::Fluid; side * side], space }
    }

    fn interior(x: &Vector<2>) -> bool {
        x.iter().all(|c| *c > 4.0 * L0 && *c < 10.0 * L0)
    }

    #[test]
    fn linear_fields_on_a_lattice_give_minus_the_trace_times_the_second_moment() {
        let lattice = cloud(0.0, 0);
        // Σ (r_e/r) r̂ r̂ᵀ = (1/d) Σ r_e/r · I over the lattice offsets within r_e.
        let offsets = (-3..=3).flat_map(|a: i32| (-3..=3).map(move |b: i32| Vector::<2>::new(a as f64, b as f64) * L0));
        let half_moment: f64 = offsets.map(|r| r.norm()).filter(|&r| r > 0.0 && r < R_E).map(|r| R_E / r).sum::<f64>() / 2.0;
        for a in [[[0.0, 1.0], [0.0, 0.0]], [[0.0, -1.0], [1.0, 0.0]], [[2.0, 0.5], [-0.3, -2.0]], [[1.0, 0.0], [0.0, 1.0]], [[0.7, 0.2], [0.0, -0.1]]] {
            let expected = -(a[0][0] + a[1][1]) * half_moment;
            let velocity: Vec<Vector<2>> =
                lattice.position.iter().map(|x| Vector::<2>::new(a[0][0] * x[0] + a[0][1] * x[1], a[1][0] * x[0] + a[1][1] * x[1])).collect();
            let rate = lattice.rate(&velocity);
            let scale = R_E / L0 * 4.0;
            for (x, r) in lattice.position.iter().zip(&rate) {
                if interior(x) {
                    assert!((r - expected).abs() < ROUND_OFF * scale, "A = {a:?} at {x:?}: Dn/Dt = {r:e}, expected {expected:e}");
                }
            }
        }
    }

    /// Central difference of n along the motion, (n(r + uδ) − n(r − uδ))/(2δ): the brute-force
    /// oracle of Dn/Dt, with error O(δ²) while no pair crosses r_e within ±δ.
    #[test]
    fn the_rate_is_the_time_derivative_of_the_number_density_on_a_perturbed_cloud() {
        /// Measured 1.8·10⁻⁸, the round-off of differencing n at δ·|u| ≈ 10⁻⁶ l0 (the truncation
        /// error, of order δ²|u|² times the third derivative of n, is 10⁻¹²); five times that.
        const DIFFERENCE_ERROR: f64 = 1e-7;
        let c = cloud(0.2, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let velocity: Vec<Vector<2>> = c
            .position
            .iter()
            .map(|x| Vector::<2>::new((3.0 * x[1]).sin() + rng.random_range(-0.3..0.3), (2.0 * x[0]).cos() * x[1] + rng.random_range(-0.3..0.3)))
            .collect();
        let delta = 1e-6 * L0;
        let moved = |sign: f64| -> Vec<Vector<2>> { c.position.iter().zip(&velocity).map(|(x, u)| x + u * (sign * delta)).collect() };
        let (ahead, behind) = (c.number_density(&moved(1.0)), c.number_density(&moved(-1.0)));
        let rate = c.rate(&velocity);
        let mut worst: f64 = 0.0;
        for i in (0..c.position.len()).filter(|&i| interior(&c.position[i])) {
            let oracle = (ahead[i] - behind[i]) / (2.0 * delta);
            let scale = oracle.abs().max(R_E / L0);
            worst = worst.max((rate[i] - oracle).abs() / scale);
        }
        println!("HS Dn/Dt against the central difference of n: worst relative error {worst:.2e}");
        assert!(worst < DIFFERENCE_ERROR, "Dn/Dt departs {worst:e} from the difference of n, allowed {DIFFERENCE_ERROR}");
    }
}
