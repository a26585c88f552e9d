//! SPS turbulence: the Smagorinsky eddy viscosity of the sub-particle-scale stress (Gotoh,
//! Shibahara & Sakai 2001, Comput. Fluid Dyn. J. 9(4), 339–347), which the strain-based
//! viscosity adds to ν ([`super::sbv`], `smagorinsky_constant`).
//!
//! # The model
//! Averaged over the particle scale, the momentum equation keeps a stress of the unresolved
//! motion, τ = −⟨u′u′⟩. The eddy-viscosity closure writes it as τ = 2ν_t S − ⅔k I; the
//! isotropic part ⅔k goes into the pressure (the PPE solves for the sum), and the rest adds ν_t
//! to ν in the viscous stress 2νS. Smagorinsky's ν_t is
//!
//!   ν_t = (C_s Δ)² |S|,   |S| = √(2 S:S),   S = ½(∇u + ∇uᵀ),   Δ = l0,
//!
//! with C_s of 0.1–0.2 in the MPS and SPH literature. For simple shear u = (γ̇y, 0), |S| = γ̇.
//!
//! # The strain rate of a particle
//! The pair strain of eq 29 sees only the part of ∇u along r_ij, and |S| needs the whole
//! tensor at each particle. It is GC's corrected gradient ([`super::corrected`]) of each
//! velocity component:
//!
//!   Gᵢ = Σⱼ w (r_ij/|r_ij|²) ⊗ (uⱼ − uᵢ),   Mᵢ = Σⱼ w r_ij ⊗ r_ij/|r_ij|²,   (∇u)ᵢᵀ = Mᵢ⁻¹ Gᵢ,
//!
//! exact for a linear velocity field on any arrangement of the neighbours (and, on a symmetric
//! lattice, for a quadratic one, whose second-order part is odd and cancels); where Mᵢ is nearly
//! singular (a splash) GC's lattice form (d/n0) Gᵢ instead. The sums run over every neighbour
//! within the Laplacian's r_e, the strain-based viscosity's radius: fluid, wall and dummy
//! particles, which carry the wall velocity, so that the shear at a no-slip wall counts.
//!
//! # In the viscous term
//! ν_t is evaluated at the fluid particles from uⁿ (stage 2 of the step), and is zero at wall and
//! dummy particles. The pair stress of eq 27 becomes 2(ν + ν̄_t)Sᵢⱼ with the pair's mean
//! ν̄_t = ½(ν_t,i + ν_t,j): symmetric in (i, j), so each pair term stays exactly odd and linear
//! momentum is conserved, and the sum is ∇·(2(ν + ν_t)S) to first order in the variation of ν_t
//! (exactly for simple shear with a linear ν_t on a lattice: the test
//! `varying_eddy_viscosity_gives_the_divergence_of_its_stress`). Next to a wall a pair counts
//! half the fluid particle's ν_t, as the eddy viscosity falls towards a wall.
//!
//! # The time step
//! The diffusion limit Δt ≤ D l0²/(ν + max ν_t) needs ν_t of the step's own state, so the step
//! evaluates the explicit terms before it chooses Δt ([`crate::scheme::step`]).

use nalgebra::SMatrix;
use rayon::prelude::*;

use super::corrected::correct;
use super::Stencil;
use crate::model::particles::{Kind, Vector};
use crate::model::weight::{w, LatticeReference};

/// The Smagorinsky eddy viscosity, and its field at the last evaluation.
#[derive(Clone, Debug)]
pub struct Sps {
    /// (C_s l0)² [m²].
    length_squared: f64,
    /// The radius the strain rate is taken over (the Laplacian's) with its n0.
    reference: LatticeReference,
    /// ν_t [m²/s] of each particle at the last evaluation (zero off the fluid).
    pub nu_t: Vec<f64>,
}

impl Sps {
    /// The model of constant C_s = `smagorinsky_constant` on the lattice of spacing `l0`, the
    /// strain rate taken over the radius of `reference`.
    pub fn new(smagorinsky_constant: f64, l0: f64, reference: LatticeReference) -> Self {
        Self { length_squared: (smagorinsky_constant * l0).powi(2), reference, nu_t: Vec::new() }
    }

    /// ν_t of every particle into [`Sps::nu_t`]; returns its largest value over the fluid this process owns.
    pub fn evaluate<const D: usize>(&mut self, stencil: &Stencil<'_, D>, velocity: &[Vector<D>]) -> f64 {
        let (length_squared, reference) = (self.length_squared, self.reference);
        self.nu_t.resize(stencil.len(), 0.0);
        self.nu_t.par_iter_mut().enumerate().for_each(|(i, nu_t)| {
            *nu_t = if stencil.kind[i] == Kind::Fluid {
                length_squared * strain_rate_magnitude(&velocity_gradient(stencil, velocity, &reference, i))
            } else {
                0.0
            };
        });
        self.nu_t.par_iter().enumerate().filter(|&(i, _)| stencil.counts(i)).map(|(_, &nu_t)| nu_t).reduce(|| 0.0, f64::max)
    }
}

/// (∇u)ᵢ, entry (a, b) = ∂u_a/∂x_b, by the moment-matrix correction over the neighbours within
/// the radius of `reference` (the module documentation).
pub fn velocity_gradient<const D: usize>(stencil: &Stencil<'_, D>, velocity: &[Vector<D>], reference: &LatticeReference, i: usize) -> SMatrix<f64, D, D> {
    let r_e = reference.r_e;
    let mut moment = SMatrix::<f64, D, D>::zeros();
    let mut g = SMatrix::<f64, D, D>::zeros();
    for &j in stencil.neighbours.of(i) {
        let r_ij = stencil.r_ij(i, j);
        let r2 = r_ij.norm_squared();
        let w_ij = w(r2.sqrt(), r_e);
        if w_ij > 0.0 {
            let scaled = r_ij * (w_ij / r2);
            g += scaled * (velocity[j] - velocity[i]).transpose();
            moment += scaled * r_ij.transpose();
        }
    }
    let lattice_scale = D as f64 / reference.n0;
    // Column a of Mᵢ⁻¹Gᵢ is ∇u_a.
    correct(&(moment * lattice_scale), &g).transpose() * lattice_scale
}

/// |S| = √(2 S:S) with S = ½(∇u + ∇uᵀ).
pub fn strain_rate_magnitude<const D: usize>(gradient: &SMatrix<f64, D, D>) -> f64 {
    let s = (gradient + gradient.transpose()) * 0.5;
    (2.0 * s.component_mul(&s).sum()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::space::Space;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Relative error of ν_t from a linear field, which the corrected gradient makes exact: the
    /// round-off of a D×D solve on pair sums (measured up to 2.9e-15 on the lattice and the
    /// perturbed cloud, 2D and 3D).
    const ROUND_OFF: f64 = 1e-12;

    const L0: f64 = 0.1;
    const R_E: f64 = 3.1 * L0;
    const C_S: f64 = 0.15;
    /// Largest displacement of a cloud point from its lattice site, × l0.
    const JITTER: f64 = 0.3;

    /// `side`^D points of spacing L0 off the origin, moved by up to `jitter` l0 each, with their
    /// neighbour lists, and which points are at least r_e from the edges (a full neighbourhood).
    fn cloud<const D: usize>(side: usize, jitter: f64, seed: u64) -> (Vec<Vector<D>>, Space<D>, NeighbourList, Vec<bool>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let origin = Vector::<D>::from_fn(|k, _| 0.37 - 0.21 * k as f64);
        let lattice: Vec<Vector<D>> = (0..side.pow(D as u32))
            .map(|mut cell| {
                origin
                    + Vector::<D>::from_fn(|_, _| {
                        let i = cell % side;
                        cell /= side;
                        i as f64 * L0
                    })
            })
            .collect();
        let positions: Vec<Vector<D>> = lattice
            .iter()
            .map(|x| if jitter > 0.0 { x + Vector::<D>::from_fn(|_, _| rng.random_range(-jitter..jitter) * L0) } else { *x })
            .collect();
        let interior = lattice.iter().map(|x| (0..D).all(|k| x[k] - origin[k] > R_E && origin[k] + (side - 1) as f64 * L0 - x[k] > R_E)).collect();
        let space = Space::new(origin.add_scalar(-L0), origin.add_scalar(side as f64 * L0), [false; D]);
        let grid = CellGrid::build(&positions, &space, R_E);
        let neighbours = NeighbourList::build(&positions, &space, &grid, R_E);
        (positions, space, neighbours, interior)
    }

    /// ν_t of every particle of `positions` moving with u = u0 + L x.
    fn eddy_viscosity<const D: usize>(positions: &[Vector<D>], space: &Space<D>, neighbours: &NeighbourList, gradient: &SMatrix<f64, D, D>) -> Vec<f64> {
        let kind = vec![Kind::Fluid; positions.len()];
        let stencil = Stencil { position: positions, kind: &kind, neighbours, space, owned: None };
        let u0 = Vector::<D>::from_fn(|k, _| 0.4 - 0.3 * k as f64);
        let velocity: Vec<Vector<D>> = positions.iter().map(|x| u0 + gradient * x).collect();
        let mut sps = Sps::new(C_S, L0, LatticeReference::on_lattice::<D>(L0, R_E));
        let largest = sps.evaluate(&stencil, &velocity);
        assert_eq!(largest, sps.nu_t.iter().copied().fold(0.0, f64::max));
        sps.nu_t
    }

    /// (C_s l0)² √(2 S:S) of the linear field of gradient `l`, written out by components.
    fn formula<const D: usize>(l: &SMatrix<f64, D, D>) -> f64 {
        let mut two_s_s = 0.0;
        for a in 0..D {
            for b in 0..D {
                let s_ab = 0.5 * (l[(a, b)] + l[(b, a)]);
                two_s_s += 2.0 * s_ab * s_ab;
            }
        }
        (C_S * L0).powi(2) * two_s_s.sqrt()
    }

    fn check<const D: usize>(name: &str, side: usize, gradient: SMatrix<f64, D, D>) {
        let expected = formula(&gradient);
        for (arrangement, jitter) in [("lattice", 0.0), ("perturbed cloud", JITTER)] {
            let (positions, space, neighbours, interior) = cloud::<D>(side, jitter, 11);
            let nu_t = eddy_viscosity(&positions, &space, &neighbours, &gradient);
            let mut worst: f64 = 0.0;
            for i in (0..positions.len()).filter(|&i| interior[i]) {
                worst = worst.max((nu_t[i] - expected).abs() / expected);
            }
            println!("{D}D {name} on the {arrangement}: ν_t = {expected:.6e} m²/s, worst relative error {worst:.2e}");
            assert!(worst < ROUND_OFF, "{D}D {name} on the {arrangement}: ν_t off (C_s l0)² |S| = {expected:e} by {worst:e}, allowed {ROUND_OFF}");
        }
    }

    #[test]
    fn simple_shear_gives_the_smagorinsky_viscosity_in_2d() {
        // u = (γ̇ y, 0), γ̇ = 3 /s: |S| = γ̇.
        let shear = SMatrix::<f64, 2, 2>::new(0.0, 3.0, 0.0, 0.0);
        assert!((formula(&shear) - (C_S * L0).powi(2) * 3.0).abs() < 1e-15);
        check::<2>("simple shear", 13, shear);
        check::<2>("rotation + extension", 13, SMatrix::<f64, 2, 2>::new(0.7, -1.3, 2.1, -0.7));
    }

    #[test]
    fn a_general_linear_field_gives_the_smagorinsky_viscosity_in_3d() {
        check::<3>("simple shear (0, 0, γ̇x)", 9, SMatrix::<f64, 3, 3>::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0));
        check::<3>("shear, extension and rotation", 9, SMatrix::<f64, 3, 3>::new(0.3, 1.2, -0.4, 0.1, -0.5, 0.7, 0.9, 0.2, 0.2));
    }

    /// A rigid motion has no strain, hence no eddy viscosity, even on a cloud.
    #[test]
    fn rigid_rotation_has_no_eddy_viscosity() {
        /// ν_t of a rotation at 1 rad/s, relative to that of a shear at 1 /s: round-off.
        const RIGID: f64 = 1e-12;
        let (positions, space, neighbours, interior) = cloud::<2>(13, JITTER, 5);
        let nu_t = eddy_viscosity(&positions, &space, &neighbours, &SMatrix::<f64, 2, 2>::new(0.0, -1.0, 1.0, 0.0));
        let scale = (C_S * L0).powi(2);
        for i in (0..positions.len()).filter(|&i| interior[i]) {
            assert!(nu_t[i] < RIGID * scale, "rotation: ν_t = {:e} at particle {i}", nu_t[i]);
        }
    }

    /// Wall and dummy particles carry no eddy viscosity.
    #[test]
    fn only_fluid_particles_have_an_eddy_viscosity() {
        let (positions, space, neighbours, _) = cloud::<2>(9, 0.0, 1);
        let kind: Vec<Kind> = (0..positions.len()).map(|i| [Kind::Fluid, Kind::Wall, Kind::Dummy][i % 3]).collect();
        let stencil = Stencil { position: &positions, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let velocity: Vec<Vector<2>> = positions.iter().map(|x| Vector::<2>::new(2.0 * x[1], 0.0)).collect();
        let mut sps = Sps::new(C_S, L0, LatticeReference::on_lattice::<2>(L0, R_E));
        sps.evaluate(&stencil, &velocity);
        for i in 0..positions.len() {
            assert_eq!(sps.nu_t[i] > 0.0, kind[i] == Kind::Fluid, "particle {i} ({:?}): ν_t = {}", kind[i], sps.nu_t[i]);
        }
    }
}
