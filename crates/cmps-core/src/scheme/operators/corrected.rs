//! GC, the corrected pressure gradient of Khayyer & Gotoh (2011, J. Comput. Phys. 230,
//! 3093–3118): the pair sum of the gradient multiplied by the inverse of the neighbourhood's
//! moment matrix, which makes it exact for a linear pressure field on any arrangement.
//!
//! # Derivation
//! Write the pair sum of a gradient with the pair term Πᵢⱼ as
//!
//!   gᵢ = Σⱼ Πᵢⱼ r_ij w/|r_ij|²,   and   Mᵢ = Σⱼ w r_ij ⊗ r_ij/|r_ij|²
//!
//! (the sums over every neighbour within r_e: fluid, wall and dummy particles, the dummies
//! carrying the extrapolated wall pressure of [`super::extrapolate_dummy_pressure`]). For a
//! linear field, pⱼ − pᵢ = r_ij·∇p, so the difference pair term Πᵢⱼ = pⱼ − pᵢ gives
//! gᵢ = Mᵢ ∇p exactly, and ⟨∇p⟩ᵢ = Mᵢ⁻¹ gᵢ is exact whatever the arrangement: inside the fluid,
//! next to a wall, and in the truncated neighbourhood of the free surface. On a square or cubic
//! lattice Mᵢ = (n0/d) I, so GC reduces there to eq 6's (d/n0) gᵢ. The published GC multiplies
//! the CMPS pair sum by the same matrix; both pair terms are selectable (`gc_pair`):
//!
//! - `"neighbour-minimum"` (default): Πᵢⱼ = pⱼ − p̂ᵢ, eq 6's pair term:
//!   ⟨∇p⟩ᵢ ≈ ∇p + (pᵢ − p̂ᵢ) Mᵢ⁻¹ mᵢ. The zeroth-order term is a pressure difference across one
//!   neighbourhood, which repels particles that come close (Koshizuka et al. 1998) without the
//!   stiffness of the absolute pressure.
//! - `"difference"`: Πᵢⱼ = pⱼ − pᵢ. First-order consistent everywhere, no zeroth-order term, so
//!   no spring stiffened by the absolute pressure (P_s = 0, [`super::stiffness`]) — and no
//!   repulsion either: with the collision guard alone the solitary wave of
//!   `cases/solitary_flat_bed.toml` blew up within 0.5 s (particles pair and the pressure
//!   decouples), and so did it with ECS and shifting. It needs a stabilisation that keeps
//!   particles apart.
//! - `"sum"`: Πᵢⱼ = pᵢ + pⱼ, CMPS's pair term ([`super::cmps`]): ⟨∇p⟩ᵢ ≈ ∇p + 2pᵢ Mᵢ⁻¹ mᵢ, the
//!   zeroth-order error of CMPS kept (and only reshaped by Mᵢ⁻¹).
//!
//! # What it costs
//! Mᵢ ≠ Mⱼ, so the force of j on i is no longer the negative of that of i on j, whatever the
//! pair term: GC conserves linear momentum only to the order of its consistency, where CMPS
//! conserves it to round-off. The elliptical drop measures the cost (tests/elliptical_drop.rs,
//! docs/refined_mps.md); `pressure_gradient = "cmps"` stays the exactly antisymmetric choice.
//!
//! Where Mᵢ is nearly singular (a splashed particle with one or two neighbours in a line), its
//! inverse would amplify the sum without bound: below [`MIN_EIGENVALUE`] of its lattice value the
//! correction is left out and the gradient is eq 6's (d/n0) gᵢ.

use nalgebra::SMatrix;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::wall_normal::wall_pair;
use super::{minimum_pressure, Context, Operator, PressureGradient, Stencil, WallNormals, WallRepulsion};
use crate::model::particles::{Kind, Vector};
use crate::model::weight::{w, LatticeReference};

/// The smallest eigenvalue of (d/n0) Mᵢ (1 on a full lattice, about ½ across the normal of a
/// flat free surface) for which the correction is applied: a neighbourhood thinner than a
/// quarter of a lattice's in some direction is a splash or a thread, not a surface.
pub const MIN_EIGENVALUE: f64 = 0.25;

/// The pair term of GC.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GcPair {
    /// pⱼ − pᵢ.
    Difference,
    /// pᵢ + pⱼ (CMPS).
    Sum,
    /// pⱼ − p̂ᵢ (eq 6).
    #[default]
    NeighbourMinimum,
}

/// The parameters of [`Corrected`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CorrectedParameters {
    /// The pair term the moment matrix corrects: "difference" (pⱼ − pᵢ, first-order
    /// consistent, no repulsion), "sum" (pᵢ + pⱼ, CMPS's) or "neighbour-minimum" (pⱼ − p̂ᵢ, eq
    /// 6's). Default "neighbour-minimum".
    pub gc_pair: GcPair,
}

/// GC: ⟨∇p⟩ᵢ = Mᵢ⁻¹ Σⱼ Πᵢⱼ r_ij w/|r_ij|².
pub struct Corrected {
    pair: GcPair,
    reference: LatticeReference,
    /// p̂ (eq 7) at the last evaluation.
    p_hat: Vec<f64>,
    /// The walls' normals, with `wall_repulsion = "normal"` ([`WallRepulsion`]).
    normals: Option<WallNormals>,
}

impl Operator for Corrected {
    const NAME: &'static str = "gc";
    type Parameters = CorrectedParameters;

    fn new<const D: usize>(parameters: CorrectedParameters, context: &Context) -> Self {
        Self::with_walls(parameters.gc_pair, context.references.gradient, context.wall_repulsion)
    }
}

impl Corrected {
    /// GC with the pair term `pair` at the radius of `reference`.
    pub fn at(pair: GcPair, reference: LatticeReference) -> Self {
        Self::with_walls(pair, reference, WallRepulsion::Radial)
    }

    /// GC with the pair term `pair` at the radius of `reference`, with the walls pushing as
    /// `walls` says.
    pub fn with_walls(pair: GcPair, reference: LatticeReference, walls: WallRepulsion) -> Self {
        Self { pair, reference, p_hat: Vec::new(), normals: (walls == WallRepulsion::Normal).then(WallNormals::default) }
    }
}

impl<const D: usize> PressureGradient<D> for Corrected {
    /// P_s: 0 for the difference (no zeroth-order term), CMPS's 2p̂ᵢ for the sum and eq 6's
    /// pᵢ − p̂ᵢ for the neighbour minimum.
    fn gradient(&mut self, stencil: &Stencil<'_, D>, pressure: &[f64], out: &mut [Vector<D>]) -> f64 {
        let (r_e, n0) = (self.reference.r_e, self.reference.n0);
        self.p_hat.resize(stencil.len(), 0.0);
        minimum_pressure(stencil, pressure, r_e, &mut self.p_hat);
        if let Some(normals) = &mut self.normals {
            normals.update(stencil);
        }
        let (p_hat, pair, normals) = (&self.p_hat, self.pair, &self.normals);
        let stiffness = match pair {
            GcPair::Difference => 0.0,
            GcPair::Sum => super::fluid_maximum(stencil, |i| 2.0 * p_hat[i]),
            GcPair::NeighbourMinimum => super::fluid_maximum(stencil, |i| pressure[i] - p_hat[i]),
        };
        let lattice_scale = D as f64 / n0;
        out.par_iter_mut().enumerate().for_each(|(i, grad)| {
            *grad = Vector::<D>::zeros();
            if stencil.kind[i] != Kind::Fluid {
                return;
            }
            let mut moment = SMatrix::<f64, D, D>::zeros();
            for &j in stencil.neighbours.of(i) {
                let r_ij = stencil.r_ij(i, j);
                let r2 = r_ij.norm_squared();
                let w_ij = w(r2.sqrt(), r_e);
                if w_ij > 0.0 {
                    let term = match pair {
                        GcPair::Difference => pressure[j] - pressure[i],
                        GcPair::Sum => pressure[i] + pressure[j],
                        GcPair::NeighbourMinimum => pressure[j] - p_hat[i],
                    };
                    match normals {
                        Some(normals) if stencil.kind[j] != Kind::Fluid => {
                            *grad += wall_pair(&r_ij, &normals.of::<D>(j), term * w_ij / r2, (pressure[j] - pressure[i]) * w_ij / r2)
                        }
                        _ => *grad += r_ij * (term * w_ij / r2),
                    }
                    moment += r_ij * r_ij.transpose() * (w_ij / r2);
                }
            }
            *grad = correct(&(moment * lattice_scale), grad) * lattice_scale;
        });
        stiffness
    }

    fn radius(&self) -> f64 {
        self.reference.r_e
    }

    fn published(&self) -> Vec<(&'static str, &[f64])> {
        vec![("p_hat", &self.p_hat)]
    }
}

/// A⁻¹ g for the normalised moment matrix A = (d/n0) M, or g itself where A's smallest
/// eigenvalue is under [`MIN_EIGENVALUE`] — that is, where A − MIN_EIGENVALUE·I has no Cholesky
/// factor. `g` is one gradient (C = 1) or one per column (the velocity's, [`super::sps`]).
pub(super) fn correct<const D: usize, const C: usize>(a: &SMatrix<f64, D, D>, g: &SMatrix<f64, D, C>) -> SMatrix<f64, D, C> {
    let shifted = a - SMatrix::<f64, D, D>::identity() * MIN_EIGENVALUE;
    if shifted.cholesky().is_none() {
        return *g;
    }
    a.cholesky().map_or(*g, |c| c.solve(g))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::space::Space;
    use crate::scheme::operators::Mps;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Relative round-off of a 3×3 solve on sums of a few dozen O(1) terms.
    const ROUND_OFF: f64 = 1e-9;

    /// A 2D lattice of n × n particles at spacing l0, each moved by up to `jitter` l0.
    fn cloud(n: usize, jitter: f64, seed: u64) -> (Vec<Vector<2>>, Space<2>, LatticeReference, NeighbourList) {
        let l0 = 0.1;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let position: Vec<Vector<2>> = (0..n * n)
            .map(|k| {
                let offset = Vector::<2>::new(rng.random_range(-jitter..=jitter), rng.random_range(-jitter..=jitter));
                (Vector::<2>::new((k % n) as f64, (k / n) as f64) + offset) * l0
            })
            .collect();
        let space = Space::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(n as f64 * l0 + 1.0), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        (position, space, reference, neighbours)
    }

    fn gradient_of(op: &mut dyn PressureGradient<2>, position: &[Vector<2>], space: &Space<2>, neighbours: &NeighbourList, pressure: &[f64]) -> Vec<Vector<2>> {
        let kind = vec![Kind::Fluid; position.len()];
        let stencil = Stencil { position, kind: &kind, neighbours, space, owned: None };
        let mut grad = vec![Vector::<2>::zeros(); position.len()];
        op.gradient(&stencil, pressure, &mut grad);
        grad
    }

    /// The difference form is exact for a linear field on a perturbed cloud, at every particle
    /// but those of the corners (whose quarter neighbourhoods fail the eigenvalue test): the
    /// edges of the cloud, truncated as a free surface is, included. Eq 6 is not.
    #[test]
    fn difference_form_is_exact_for_a_linear_field_on_a_perturbed_cloud() {
        let (position, space, reference, neighbours) = cloud(15, 0.25, 3);
        let slope = Vector::<2>::new(3000.0, -9810.0);
        let pressure: Vec<f64> = position.iter().map(|x| 20_000.0 + slope.dot(x)).collect();
        let grad = gradient_of(&mut Corrected::at(GcPair::Difference, reference), &position, &space, &neighbours, &pressure);
        let mps = gradient_of(&mut Mps::at(reference), &position, &space, &neighbours, &pressure);
        let corner = |k: usize| !(2..=12).contains(&k);
        let mut worst_mps = 0.0_f64;
        for (i, g) in grad.iter().enumerate() {
            if corner(i % 15) && corner(i / 15) {
                continue;
            }
            assert!((g - slope).norm() <= ROUND_OFF * slope.norm(), "particle {i}: {g:?} vs {slope:?}");
            worst_mps = worst_mps.max((mps[i] - slope).norm() / slope.norm());
        }
        println!("eq 6 on the same cloud: worst relative error {worst_mps:.3}");
        assert!(worst_mps > 0.1, "the cloud is irregular enough to tell them apart ({worst_mps})");
    }

    /// On a lattice, GC is eq 6 in the interior (Mᵢ = (n0/d) I) whatever the pair term, for a
    /// constant pressure (the sum's 2pᵢmᵢ vanishes with mᵢ) and a linear one.
    #[test]
    fn on_a_lattice_it_is_eq_6_in_the_interior() {
        let (position, space, reference, neighbours) = cloud(15, 0.0, 1);
        let slope = Vector::<2>::new(0.0, -9810.0);
        let pressure: Vec<f64> = position.iter().map(|x| 20_000.0 + slope.dot(x)).collect();
        let centre = 7 * 15 + 7;
        for pair in [GcPair::Difference, GcPair::Sum, GcPair::NeighbourMinimum] {
            let grad = gradient_of(&mut Corrected::at(pair, reference), &position, &space, &neighbours, &pressure);
            assert!((grad[centre] - slope).norm() <= ROUND_OFF * slope.norm(), "{pair:?}: {:?}", grad[centre]);
        }
    }

    /// A particle with too few neighbours for a moment matrix falls back to eq 6's scaling
    /// instead of dividing by a near-zero eigenvalue.
    #[test]
    fn a_thread_of_particles_is_not_amplified() {
        let l0 = 0.1;
        let position: Vec<Vector<2>> = (0..5).map(|k| Vector::<2>::new(k as f64 * l0, 0.0)).collect();
        let space = Space::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(2.0), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let pressure: Vec<f64> = position.iter().map(|x| 100.0 * x[0]).collect();
        let grad = gradient_of(&mut Corrected::at(GcPair::Difference, reference), &position, &space, &neighbours, &pressure);
        let mps_scale = 2.0 / reference.n0;
        let raw: f64 = [-2.0, -1.0, 1.0, 2.0].iter().map(|k: &f64| (k * l0) * (100.0 * k * l0) * w(k.abs() * l0, reference.r_e) / (k * l0).powi(2)).sum();
        assert!((grad[2][0] - mps_scale * raw).abs() <= ROUND_OFF * raw.abs() * mps_scale, "{:?} vs {}", grad[2], mps_scale * raw);
        assert_eq!(grad[2][1], 0.0);
    }
}
