//! Particle shifting: a small displacement after the corrector that moves each particle away
//! from where its neighbours crowd, so that the arrangement stays regular without a force, with
//! the velocity carried to the new place.
//!
//! # Derivation
//! Fickian shifting (Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231, 1499–1523) moves a
//! particle down the gradient of the particle concentration C, δrᵢ = −D_s ∇Cᵢ, with the
//! diffusivity D_s = A h |uᵢ| Δt of their eq. 20, so that it scales with the distance the
//! particle travels in the step (no motion, no shifting) and the coefficient A is a number of
//! order one. In MPS the concentration is the number density, and its gradient normalised as
//! eq 6 is the first moment
//!
//!   cᵢ = (d/n0) Σⱼ r_ij w(|r_ij|)/|r_ij|²
//!
//! (over every neighbour: walls and dummies repel as fluid does), zero on a regular lattice and
//! pointing towards the crowded side, which grows like δ·k/l0² when particle i is δ out of its
//! place (k ≈ 1.7 at r_e = 2.1 l0). So, with h = l0,
//!
//!   δrᵢ = −A l0 |uᵢ| Δt cᵢ,
//!
//! which takes a share 1.7 A |uᵢ|Δt/l0 of a displacement δ back per step: with the Courant
//! number at most 0.2 and A = 2, at most about two thirds at the fastest particle.
//!
//! At the free surface the neighbourhood is truncated and cᵢ points into the fluid, so the rule
//! above would pull surface particles off the surface and spread the surface layer. There the
//! normal component is removed (the free-surface treatment of Lind et al. 2012, section 3.3,
//! kept in the optimised shifting of Khayyer, Gotoh & Shimizu 2017, J. Comput. Phys. 332,
//! 236–256): for a particle on the surface or with a surface particle among its neighbours,
//! with n̂ᵢ = −cᵢ/|cᵢ| the outward normal, δrᵢ ← (I − n̂ᵢn̂ᵢᵀ) δrᵢ. Shifting there moves particles
//! along the surface only.
//!
//! The velocity is a field, not a property of the particle, so the particle takes the velocity
//! at its new place, to first order uᵢ + (δrᵢ·∇)uᵢ, with ∇u by eq 6's form:
//! (δrᵢ·∇)uᵢ ≈ (d/n0) Σⱼ (uⱼ − uᵢ)(r_ij·δrᵢ) w/|r_ij|² (Xu, Stansby & Laurence 2009, J. Comput.
//! Phys. 228, 6703–6725).
//!
//! Shifting moves mass without a force, so it changes the momentum and the energy by the
//! interpolation error: the energy budget counts it (`energy_shifting`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Context, NoParameters, Operator, Stencil};
use crate::model::particles::{Kind, Vector};
use crate::model::weight::{w, LatticeReference};

/// The largest shift of one step, × l0: the neighbour list of the step was built before the
/// corrector, and a tenth of a spacing keeps every pair within its cutoff's margin.
pub const MAX_SHIFT: f64 = 0.1;

/// What shifting reads: the corrected positions, with the step's neighbour list.
pub struct ShiftInput<'a, const D: usize> {
    pub stencil: &'a Stencil<'a, D>,
    pub free_surface: &'a [bool],
    pub velocity: &'a [Vector<D>],
    pub dt: f64,
}

/// A displacement of the particles after the corrector.
pub trait Shifting<const D: usize>: Send + Sync {
    /// Writes δrᵢ and the velocity change (δrᵢ·∇)u of every fluid particle, zero elsewhere.
    fn shift(&mut self, input: &ShiftInput<'_, D>, displacement: &mut [Vector<D>], velocity_change: &mut [Vector<D>]);

    /// Whether it moves anything (the step skips the stage otherwise).
    fn is_active(&self) -> bool {
        true
    }
}

/// No shifting.
pub struct NoShifting;

impl Operator for NoShifting {
    const NAME: &'static str = "none";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, _: &Context) -> Self {
        NoShifting
    }
}

impl<const D: usize> Shifting<D> for NoShifting {
    fn is_active(&self) -> bool {
        false
    }

    fn shift(&mut self, _: &ShiftInput<'_, D>, displacement: &mut [Vector<D>], velocity_change: &mut [Vector<D>]) {
        displacement.fill(Vector::<D>::zeros());
        velocity_change.fill(Vector::<D>::zeros());
    }
}

/// Fickian shifting with the free-surface treatment: δrᵢ = −A l0 |uᵢ| Δt cᵢ, tangential at the
/// surface.
pub struct FickianShifting {
    /// A.
    coefficient: f64,
    l0: f64,
    reference: LatticeReference,
}

/// The parameters of [`FickianShifting`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FickianShiftingParameters {
    /// A, the shifting coefficient of D_s = A l0 |u| Δt (Lind et al. 2012 use 1 to 6). Default 2.
    pub shifting_coefficient: f64,
}

impl Default for FickianShiftingParameters {
    fn default() -> Self {
        Self { shifting_coefficient: 2.0 }
    }
}

impl Operator for FickianShifting {
    const NAME: &'static str = "fickian";
    type Parameters = FickianShiftingParameters;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self {
        Self { coefficient: parameters.shifting_coefficient, l0: context.l0, reference: context.references.number_density }
    }

    fn problems(parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        let a = parameters.shifting_coefficient;
        if a > 0.0 && a <= 20.0 { vec![] } else { vec![("shifting_coefficient", format!("must be in (0, 20], got {a}"))] }
    }
}

impl<const D: usize> Shifting<D> for FickianShifting {
    fn shift(&mut self, input: &ShiftInput<'_, D>, displacement: &mut [Vector<D>], velocity_change: &mut [Vector<D>]) {
        let stencil = input.stencil;
        let (r_e, scale) = (self.reference.r_e, D as f64 / self.reference.n0);
        // The first moment of each neighbourhood, in `displacement` until it becomes δr there.
        stencil.sum_over_fluid(scale, displacement, |i, j, c: &mut Vector<D>| {
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            let w_ij = w(r2.sqrt(), r_e);
            if w_ij > 0.0 {
                *c += r_ij * (w_ij / r2);
            }
        });
        let (a, l0, max_shift) = (self.coefficient, self.l0, MAX_SHIFT * self.l0);
        let near_surface = |i: usize| input.free_surface[i] || stencil.neighbours.of(i).iter().any(|&j| input.free_surface[j] && stencil.kind[j] == Kind::Fluid);
        displacement.par_iter_mut().enumerate().for_each(|(i, dr)| {
            let c = *dr;
            *dr = Vector::<D>::zeros();
            if stencil.kind[i] != Kind::Fluid {
                return;
            }
            *dr = -c * (a * l0 * input.velocity[i].norm() * input.dt);
            if near_surface(i) && c.norm() > 0.0 {
                let normal = -c / c.norm();
                *dr -= normal * normal.dot(dr);
            }
            let length = dr.norm();
            if length > max_shift {
                *dr *= max_shift / length;
            }
        });
        let u = input.velocity;
        let displacement = &*displacement;
        stencil.sum_over_fluid(scale, velocity_change, |i, j, du: &mut Vector<D>| {
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            let w_ij = w(r2.sqrt(), r_e);
            if w_ij > 0.0 {
                *du += (u[j] - u[i]) * (r_ij.dot(&displacement[i]) * w_ij / r2);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::space::Space;
    use crate::scheme::operators::References;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const L0: f64 = 0.1;
    const N: usize = 15;
    /// Round-off of sums of a few dozen O(1) terms, relative.
    const ROUND_OFF: f64 = 1e-12;

    fn shifting() -> FickianShifting {
        let reference = LatticeReference::on_lattice::<2>(L0, 2.1 * L0);
        let references = References { number_density: reference, gradient: reference, laplacian: reference };
        let context = Context { l0: L0, references, laplacian: crate::model::weight::LaplacianWeight::standard::<2>(&reference), density: 1000.0, kinematic_viscosity: 0.0, wall_repulsion: Default::default() };
        FickianShifting::new::<2>(FickianShiftingParameters::default(), &context)
    }

    /// Shifts of a lattice of N × N particles with `jitter`, velocity field `u`, top row flagged
    /// as the free surface.
    fn shifts(position: &[Vector<2>], u: impl Fn(&Vector<2>) -> Vector<2>) -> (Vec<Vector<2>>, Vec<Vector<2>>, Vec<bool>) {
        let space = Space::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(3.0), [false; 2]);
        let grid = CellGrid::build(position, &space, 2.1 * L0);
        let neighbours = NeighbourList::build(position, &space, &grid, 2.1 * L0);
        let kind = vec![Kind::Fluid; position.len()];
        let stencil = Stencil { position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let free_surface: Vec<bool> = (0..position.len()).map(|k| k / N == N - 1).collect();
        let velocity: Vec<Vector<2>> = position.iter().map(&u).collect();
        let (mut dr, mut du) = (vec![Vector::<2>::zeros(); position.len()], vec![Vector::<2>::zeros(); position.len()]);
        shifting().shift(&ShiftInput { stencil: &stencil, free_surface: &free_surface, velocity: &velocity, dt: 1e-2 }, &mut dr, &mut du);
        (dr, du, free_surface)
    }

    fn lattice(jitter: f64, seed: u64) -> Vec<Vector<2>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..N * N).map(|k| Vector::<2>::new((k % N) as f64 + rng.random_range(-jitter..=jitter), (k / N) as f64 + rng.random_range(-jitter..=jitter)) * L0).collect()
    }

    /// A regular lattice is left where it is in the interior, whatever its velocity.
    #[test]
    fn a_regular_lattice_does_not_move() {
        let (dr, _, _) = shifts(&lattice(0.0, 1), |x| Vector::<2>::new(1.0 + x[1], -x[0]));
        let centre = 7 * N + 7;
        assert!(dr[centre].norm() <= ROUND_OFF * L0, "{:?}", dr[centre]);
    }

    /// One particle displaced by δ in a lattice is moved back towards its place (and no further
    /// than its place); surface particles move along the surface only.
    #[test]
    fn a_displaced_particle_is_moved_back_and_the_surface_stays_flat() {
        let mut position = lattice(0.0, 1);
        let centre = 7 * N + 7;
        let delta = Vector::<2>::new(0.2 * L0, 0.1 * L0);
        position[centre] += delta;
        let (dr, _, free_surface) = shifts(&position, |_| Vector::<2>::new(1.0, 0.0));
        let back = -dr[centre].dot(&delta) / delta.norm_squared();
        println!("share of δ taken back in one step: {back:.3}");
        assert!(back > 0.0 && back < 1.0, "the shift {:?} must point back towards the place, not past it", dr[centre]);
        let mut jittered = lattice(0.2, 4);
        for (k, x) in jittered.iter_mut().enumerate() {
            if k / N == N - 1 {
                x[1] = (N - 1) as f64 * L0;
            }
        }
        let (dr, _, _) = shifts(&jittered, |_| Vector::<2>::new(1.0, 0.0));
        for i in (0..N * N).filter(|&i| free_surface[i]) {
            // The normal of a flat surface over an irregular interior is not exactly vertical:
            // the tangential projection keeps the vertical shift small, not zero.
            assert!(dr[i][1].abs() <= 0.5 * dr[i].norm() + ROUND_OFF, "surface particle {i}: {:?}", dr[i]);
        }
    }

    /// The velocity change is (δr·∇)u: exact for a linear field on a lattice's interior.
    #[test]
    fn the_velocity_is_carried_to_the_new_place() {
        let mut position = lattice(0.0, 1);
        let centre = 7 * N + 7;
        position[centre] += Vector::<2>::new(0.2 * L0, 0.1 * L0);
        let gradient = nalgebra::Matrix2::new(0.5, 2.0, -1.0, 0.3);
        let (dr, du, _) = shifts(&position, |x| Vector::<2>::new(1.0, 0.0) + gradient * x);
        let expected = gradient * dr[centre];
        println!("du {:?} expected {:?}", du[centre], expected);
        // Eq 6's gradient is exact for a linear field at a particle of a symmetric
        // neighbourhood; the displaced particle's neighbourhood is not, so allow its first-order
        // error: the measured relative error is printed.
        let error = (du[centre] - expected).norm() / expected.norm();
        println!("relative error of (δr·∇)u at the displaced particle: {error:.3}");
        assert!(error < DISPLACED_GRADIENT_ERROR, "{:?} vs {:?}", du[centre], expected);
    }

    /// Eq 6's ∇u at a particle 0.22 l0 out of its lattice place: measured 0.073, × 2.
    const DISPLACED_GRADIENT_ERROR: f64 = 0.15;
}
