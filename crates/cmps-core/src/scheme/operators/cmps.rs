//! The CMPS pressure gradient of Khayyer & Gotoh 2008, eq 25: an antisymmetric, radial pair
//! force, so total linear momentum is conserved exactly and angular momentum by the pressure
//! forces too.
//!
//! # The reference pressure, and the paper's "modification in the averaging process"
//!
//! Eq 25 reads ⟨∇p⟩ᵢ = (d/n0) Σⱼ [(pᵢ + pⱼ) − (Pᵢ + Pⱼ)] r_ij/|r_ij|² w, with P = p̂ (eq 7) as
//! printed. Expand p to first order, pⱼ = pᵢ + ∇p·r_ij, and write mᵢ = (d/n0) Σⱼ r_ij w/|r_ij|²
//! (zero for a full, symmetric neighbourhood; pointing into the fluid near a free surface):
//!
//! ⟨∇p⟩ᵢ ≈ ∇p − ∇P + 2 (pᵢ − Pᵢ) mᵢ,
//!
//! using Σⱼ (Pⱼ − Pᵢ) r_ij w/|r_ij|² ≈ (n0/d) ∇P. The minimum over a neighbourhood of a smooth
//! field is that field shifted by a constant, p̂ ≈ p − |∇p| r_min, so ∇p̂ ≈ ∇p and the printed
//! form has *no* first-order gradient in the interior: on a lattice with a linear pressure field
//! it returns exactly zero (tested below), and a hydrostatic tank collapses (83 % pressure error
//! in cases/hydrostatic_2d.toml). The same holds for any reference that is a symmetric function
//! of (p̂ᵢ, p̂ⱼ) — only a reference that does not follow the pressure field keeps consistency.
//!
//! We therefore take P = 0, the free-surface pressure ("zero", the default): the pair term
//! becomes (pᵢ + pⱼ), which is consistent in the interior (∇p + 2pᵢmᵢ with mᵢ = 0), still purely
//! repulsive for p ≥ 0 (the stabilising role of p̂ in eq 6, Koshizuka et al. 1998), exactly
//! antisymmetric, and its only error is the zeroth-order 2pᵢmᵢ on truncated neighbourhoods, which
//! vanishes at the surface itself (pᵢ = 0 there) — the paper's "overestimation close to the free
//! surface" is this term, and with P = 0 it is bounded by the pressure of the first interior
//! rows. The same symmetric pair form is the standard momentum-conserving SPH pressure force
//! (Monaghan 1992, Annu. Rev. Astron. Astrophys. 30, 543, eq 3.3 with ρᵢ = ρⱼ). The printed form
//! stays selectable as `cmps_reference = "neighbour-minimum"` for comparison.

use serde::{Deserialize, Serialize};

use super::wall_normal::wall_pair;
use super::{minimum_pressure, Context, Operator, PressureGradient, Stencil, WallNormals, WallRepulsion};
use crate::model::particles::{Kind, Vector};
use crate::model::weight::{w, LatticeReference};

/// The reference pressure of the CMPS pair term.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CmpsReference {
    /// Eq 25 with the pressures themselves: (pᵢ + pⱼ).
    #[default]
    Zero,
    /// Eq 25 as printed: (pᵢ + pⱼ) − (p̂ᵢ + p̂ⱼ).
    NeighbourMinimum,
}

/// The parameters of [`Cmps`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CmpsParameters {
    /// The reference pressure subtracted in the pair term (eq 25): "zero" (consistent; see the
    /// module doc) or "neighbour-minimum" ((p̂ᵢ + p̂ⱼ) as printed). Default "zero".
    pub cmps_reference: CmpsReference,
}

/// Eq 25 with the reference pressure of [`CmpsReference`], over all neighbours: dummy particles
/// carry the extrapolated wall pressure ([`super::extrapolate_dummy_pressure`]), without which
/// a fluid particle next to a wall has a truncated neighbourhood and the 2pᵢmᵢ error of a deep
/// particle (large pᵢ) would push it into the wall.
///
/// The pair term is evaluated by [`pair_term`], which is symmetric in (i, j) bit for bit, and
/// multiplies r_ij, which is exactly antisymmetric ([`crate::model::space::Space::displacement`]); so the
/// force of j on i is bitwise the negative of the force of i on j. Gathering per particle (rather
/// than scattering each pair to both ends) keeps that exactness while letting particles be
/// processed in parallel with a result independent of the thread count.
pub struct Cmps {
    reference: CmpsReference,
    lattice: LatticeReference,
    /// p̂ (eq 7) at the last evaluation.
    p_hat: Vec<f64>,
    /// The walls' normals, with `wall_repulsion = "normal"` ([`WallRepulsion`]): pairs with a
    /// wall are not pairs of the fluid's momentum balance, so they need not be antisymmetric.
    normals: Option<WallNormals>,
}

impl Operator for Cmps {
    const NAME: &'static str = "cmps";
    type Parameters = CmpsParameters;

    fn new<const D: usize>(parameters: CmpsParameters, context: &Context) -> Self {
        Self::with_walls(parameters.cmps_reference, context.references.gradient, context.wall_repulsion)
    }
}

impl Cmps {
    /// Eq 25 with `reference`, at the radius of `lattice`.
    pub fn at(reference: CmpsReference, lattice: LatticeReference) -> Self {
        Self::with_walls(reference, lattice, WallRepulsion::Radial)
    }

    /// Eq 25 with `reference`, at the radius of `lattice`, with the walls pushing as `walls` says.
    pub fn with_walls(reference: CmpsReference, lattice: LatticeReference, walls: WallRepulsion) -> Self {
        Self { reference, lattice, p_hat: Vec::new(), normals: (walls == WallRepulsion::Normal).then(WallNormals::default) }
    }
}

/// The scalar factor of one pair: [(pᵢ + pⱼ) − (Pᵢ + Pⱼ)] w/|r|². Symmetric in (i, j) exactly,
/// because IEEE addition is commutative and |r|² is computed from squares.
#[inline]
pub fn pair_term(p_i: f64, p_j: f64, reference_i: f64, reference_j: f64, r2: f64, r_e: f64) -> f64 {
    let w_ij = w(r2.sqrt(), r_e);
    if w_ij > 0.0 { ((p_i + p_j) - (reference_i + reference_j)) * w_ij / r2 } else { 0.0 }
}

impl<const D: usize> PressureGradient<D> for Cmps {
    /// P_s = maxᵢ 2(pᵢ − Pᵢ): the (pᵢ + pⱼ) − (Pᵢ + Pⱼ) pair term is (pⱼ − pᵢ) − (Pⱼ − Pᵢ) +
    /// 2(pᵢ − Pᵢ). With the zero reference it is twice the absolute pressure, which makes CMPS
    /// stiffer than MPS in deep water and at impacts ([`super::stiffness`]). There it is taken
    /// as 2p̂ᵢ, the smallest pressure of the neighbourhood: the unstable mode moves a whole
    /// neighbourhood (the rows at a floor), while one particle's pressure spike, whose neighbours
    /// carry less, is no spring of that stiffness — and limiting Δt by such spikes makes the
    /// still-water pressure noisier (the source is γρ(n* − n0)/(n0Δt²)): 17 % error in the 2D
    /// hydrostatic tank with 2pᵢ.
    fn gradient(&mut self, stencil: &Stencil<'_, D>, pressure: &[f64], out: &mut [Vector<D>]) -> f64 {
        let r_e = self.lattice.r_e;
        self.p_hat.resize(stencil.len(), 0.0);
        minimum_pressure(stencil, pressure, r_e, &mut self.p_hat);
        if let Some(normals) = &mut self.normals {
            normals.update(stencil);
        }
        let (p_hat, zero, normals) = (&self.p_hat, self.reference == CmpsReference::Zero, &self.normals);
        let stiffness = super::fluid_maximum(stencil, |i| if zero { 2.0 * p_hat[i] } else { 2.0 * (pressure[i] - p_hat[i]) });
        let reference_of = |i: usize| if zero { 0.0 } else { p_hat[i] };
        stencil.sum_over_fluid(D as f64 / self.lattice.n0, out, |i, j, grad: &mut Vector<D>| {
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            let term = pair_term(pressure[i], pressure[j], reference_of(i), reference_of(j), r2, r_e);
            match normals {
                Some(normals) if stencil.kind[j] != Kind::Fluid => {
                    *grad += wall_pair(&r_ij, &normals.of::<D>(j), term, pair_term(pressure[j], -pressure[i], 0.0, 0.0, r2, r_e))
                }
                _ => *grad += r_ij * term,
            }
        });
        stiffness
    }

    fn radius(&self) -> f64 {
        self.lattice.r_e
    }

    fn published(&self) -> Vec<(&'static str, &[f64])> {
        vec![("p_hat", &self.p_hat)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::particles::Kind;
    use crate::scheme::operators::Mps;
    use crate::model::space::Space;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Round-off bound on sums of O(1) pair forces over a few thousand pairs.
    const ROUND_OFF: f64 = 1e-12;

    struct Cloud {
        position: Vec<Vector<2>>,
        kind: Vec<Kind>,
        pressure: Vec<f64>,
        space: Space<2>,
        neighbours: NeighbourList,
        reference: LatticeReference,
    }

    fn random_cloud(seed: u64) -> Cloud {
        let l0 = 0.1;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let position: Vec<Vector<2>> = (0..400).map(|_| Vector::<2>::new(rng.random_range(0.0..2.0), rng.random_range(0.0..2.0))).collect();
        let pressure = (0..400).map(|_| rng.random_range(0.0..1.0)).collect();
        let space = Space::new(Vector::<2>::repeat(-0.1), Vector::<2>::repeat(2.1), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        Cloud { kind: vec![Kind::Fluid; 400], position, pressure, space, neighbours, reference }
    }

    /// Σᵢ Fᵢ and Σᵢ rᵢ × Fᵢ of the pressure forces Fᵢ = −⟨∇p⟩ᵢ (unit volume and density).
    fn totals(cloud: &Cloud, gradient: &mut dyn PressureGradient<2>) -> (f64, f64) {
        let stencil = Stencil { position: &cloud.position, kind: &cloud.kind, neighbours: &cloud.neighbours, space: &cloud.space, owned: None };
        let mut grad = vec![Vector::<2>::zeros(); 400];
        gradient.gradient(&stencil, &cloud.pressure, &mut grad);
        let force: Vector<2> = grad.iter().map(|g| -g).sum();
        let moment: f64 = cloud.position.iter().zip(&grad).map(|(x, g)| -(x[0] * g[1] - x[1] * g[0])).sum();
        let scale: f64 = grad.iter().map(|g| g.norm()).sum();
        (force.norm() / scale, moment.abs() / scale)
    }

    #[test]
    fn cmps_pressure_forces_sum_to_zero_and_mps_do_not() {
        let cloud = random_cloud(7);
        for reference in [CmpsReference::Zero, CmpsReference::NeighbourMinimum] {
            let (force, moment) = totals(&cloud, &mut Cmps::at(reference, cloud.reference));
            assert!(force < ROUND_OFF, "{reference:?}: relative net force {force:e}");
            assert!(moment < ROUND_OFF, "{reference:?}: relative net moment {moment:e}");
        }
        let (force, moment) = totals(&cloud, &mut Mps::at(cloud.reference));
        println!("MPS on a random cloud: relative net force {force:.3e}, moment {moment:.3e}");
        assert!(force > 1e3 * ROUND_OFF && moment > 1e3 * ROUND_OFF, "MPS is not antisymmetric: {force:e} {moment:e}");
    }

    #[test]
    fn pair_forces_are_bitwise_antisymmetric() {
        let cloud = random_cloud(11);
        let stencil = Stencil { position: &cloud.position, kind: &cloud.kind, neighbours: &cloud.neighbours, space: &cloud.space, owned: None };
        for i in 0..400 {
            for &j in cloud.neighbours.of(i) {
                let (r_ij, r_ji) = (stencil.r_ij(i, j), stencil.r_ij(j, i));
                let f_ij = r_ij * pair_term(cloud.pressure[i], cloud.pressure[j], 0.1, 0.3, r_ij.norm_squared(), cloud.reference.r_e);
                let f_ji = r_ji * pair_term(cloud.pressure[j], cloud.pressure[i], 0.3, 0.1, r_ji.norm_squared(), cloud.reference.r_e);
                assert_eq!(f_ij, -f_ji, "pair ({i}, {j})");
            }
        }
    }

    /// On a lattice with p = c − ρg·y, interior particles: the "zero" reference gives ∇p (as eq 6
    /// does), while eq 25 as printed gives zero — the inconsistency derived in the module doc.
    #[test]
    fn linear_pressure_on_a_lattice() {
        let l0 = 0.1;
        let n = 15;
        let position: Vec<Vector<2>> = (0..n * n).map(|k| Vector::<2>::new((k % n) as f64 * l0, (k / n) as f64 * l0)).collect();
        let slope = 9810.0;
        let pressure: Vec<f64> = position.iter().map(|x| 20_000.0 - slope * x[1]).collect();
        let kind = vec![Kind::Fluid; n * n];
        let space = Space::new(Vector::<2>::repeat(-0.1), Vector::<2>::repeat(2.0), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let gradient_of = |mut op: Box<dyn PressureGradient<2>>| {
            let mut grad = vec![Vector::<2>::zeros(); n * n];
            op.gradient(&stencil, &pressure, &mut grad);
            grad[7 * n + 7]
        };
        let expected = Vector::<2>::new(0.0, -slope);
        for (name, g) in [("zero", gradient_of(Box::new(Cmps::at(CmpsReference::Zero, reference)))), ("mps", gradient_of(Box::new(Mps::at(reference))))] {
            assert!((g - expected).norm() < 1e-9 * slope, "{name}: {g:?} vs {expected:?}");
        }
        let printed = gradient_of(Box::new(Cmps::at(CmpsReference::NeighbourMinimum, reference)));
        assert!(printed.norm() < 1e-9 * slope, "eq 25 as printed: {printed:?}");
    }
}
