//! The strain-based viscosity of Khayyer & Gotoh 2008 (CMPS-SBV, eqs 26–30): the viscous
//! acceleration as the divergence of a pair stress Tᵢⱼ = 2μSᵢⱼ, with the consistent constant
//! derived below in place of the printed 1/n0.
//!
//! # The operator
//! With r_ij = r_j − r_i, r = |r_ij| and Δu = u_j − u_i:
//! - pair strain rate (eqs 28–29): (∂u_a/∂x_b)ᵢⱼ = Δu_a r_b / r², so
//!   Sᵢⱼ = (Δu ⊗ r_ij + r_ij ⊗ Δu)/(2r²);
//! - kernel gradient (eq 30): ∇ᵢwᵢⱼ = ∂w(|r_j − r_i|)/∂r_i = r_e r_ij / r³. The paper prints
//!   −r_e x_ij/r³, which is this with the SPH convention x_ij = x_i − x_j; read with eq 29's
//!   x_ij = x_j − x_i it would flip the sign and make the operator anti-diffusive;
//! - divergence (eqs 26–27): ν∇²u ≈ (1/(ρN)) Σⱼ Tᵢⱼ·∇ᵢwᵢⱼ = (2ν/N) Σⱼ Sᵢⱼ·∇ᵢwᵢⱼ, and
//!   Sᵢⱼ·∇ᵢwᵢⱼ = (r_e/(2r³)) [Δu + r̂ (r̂·Δu)], so
//!
//!   ⟨ν∇²u⟩ᵢ = (ν/N) Σⱼ (r_e/r³) [Δu + r̂ (r̂·Δu)],   N = n0 in the paper (Vⱼ = 1/n0).
//!
//! Each pair term is odd in (i, j): the force of j on i is exactly minus that of i on j, so
//! linear momentum is conserved; it is not along r_ij, so angular momentum is not (paper §6).
//!
//! # Consistency on a lattice (the derivation of N)
//! For a quadratic field u_a = u_a(0) + x·∇u_a + ½ x·Hᵃx, the Taylor series of Δu ends at second
//! order; the first-order part is odd in r_ij and cancels on a symmetric stencil. On a square
//! (cubic) lattice only even moments with paired indices survive:
//! M2 = Σ (r_e/r) x̂², M4 = Σ (r_e/r) x̂⁴, M22 = Σ (r_e/r) x̂²ŷ² (so M2 = M4 + (d − 1) M22), and
//!
//!   Σⱼ (r_e/r³)[Δu + r̂(r̂·Δu)]_a = ½ [M2 tr Hᵃ + M4 Hᵃ_aa + M22 Σ_{b≠a} Hᵃ_bb + 2 M22 Σ_{c≠a} Hᶜ_ac]
//!
//! exactly (to round-off). Compare eq 4: (2d/(λ0 n0)) Σ w Δu = ∇²u exactly for every quadratic
//! field, because only the second moment Σ w r² = λ0 n0 enters.
//! - Isotropic limit (M4 = 3 M22, continuum): the sum is (M22/2)[(d + 3)∇²u + 2∇(∇·u)]. The
//!   pair strain of eq 29 sees only the part of ∇u along r̂, so the operator is not
//!   ∇·(2S) = ∇²u + ∇(∇·u): with a constant fixed so that ∇²u comes out right it reproduces
//!   **ν[∇²u + (2/(d + 3))∇(∇·u)]**, which is ν∇²u for divergence-free fields (the case of
//!   incompressible flow). In 3D this is the viscous term of a traceless (zero bulk viscosity)
//!   stress; in 2D it is not.
//! - Paper constant N = n0: in the continuum Σ (r_e/r) = d·n0, so the operator gives
//!   (d + 3)/(2(d + 2))·ν∇²u = 5/8 ν∇²u (2D), 3/5 ν∇²u (3D) for divergence-free fields. On the
//!   lattice, for simple shear u = (y², 0): n0_sbv/n0 = 0.822 (2D, r_e = 2.1 l0), 0.752
//!   (2D, 3.1 l0), 0.690 (2D, 4.0 l0), 0.648 (3D, 3.1 l0). The printed form under-estimates the
//!   viscosity by a quarter to a third.
//! - Consistent constant: N = n0_sbv = ½ (M2 + M22) = ½ Σⱼ (r_e/|r_j|) ŷ_j² (1 + x̂_j²), summed
//!   over the lattice like n0 and λ0 ([`crate::model::weight::LatticeReference`]). It makes simple shear
//!   exact, and by the lattice symmetry every field u_a = f(x_b) with b ≠ a (the Poiseuille and
//!   Couette fields). The square lattice's fourth moment is not isotropic (M4/(3 M22) = 1.21 at
//!   r_e = 3.1 l0 in 2D, 1.02 in 3D), and one constant cannot fix that: pure extension
//!   u = (x², −2xy) comes out 11 % too strong in 2D (0.9 % in 3D). The unit tests check the
//!   lattice formula above to round-off and the isotropic limit within that anisotropy.
//!
//! # Sensitivity to the particle arrangement
//! Eq 30's gradient does not vanish at the cut-off (|∇w| = 1/r_e at r = r_e, while w itself is
//! continuous), so the operator jumps whenever a neighbour crosses r_e. On a square lattice
//! sheared by γ (rows k shifted by k·γ·l0, as the layers of a shear flow slide) the first pair
//! crosses r_e = 3.1 l0 at γ = 0.066, and the response to simple shear jumps by 8 % (eq 4 moves
//! by 0.2 %): see the test `sheared_lattice_shows_the_jump_at_the_cut_off`. A flow whose
//! particles are sheared by more than a few per cent therefore sees a viscosity a few per cent
//! off, whatever l0.
//!
//! # Turbulence
//! With `smagorinsky_constant` C_s > 0 the pair stress carries ν + ν̄_t, the mean of the two
//! particles' Smagorinsky eddy viscosities ν_t = (C_s l0)² |S| of the SPS model ([`super::sps`]).

use serde::{Deserialize, Serialize};

use super::sps::Sps;
use super::{Context, Operator, Stencil, Viscosity};
use crate::model::particles::Vector;
use crate::model::weight::LatticeReference;

/// The constant N of eq 27.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StrainBasedNormalisation {
    /// n0 of eq 27 replaced by the lattice constant that makes simple shear exact.
    #[default]
    Consistent,
    /// Eq 27 as printed: Vⱼ = 1/n0.
    Paper,
}

/// The parameters of [`StrainBased`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StrainBasedParameters {
    /// "consistent" (exact for simple shear on the lattice, see the module doc) or "paper" (1/n0
    /// as printed, which under-estimates ν by about a quarter). Default "consistent".
    pub strain_based_normalisation: StrainBasedNormalisation,
    /// C_s of the SPS turbulence model (Gotoh, Shibahara & Sakai 2001): the Smagorinsky eddy
    /// viscosity ν_t = (C_s l0)² √(2 S:S) is added to ν ([`super::sps`]); 0.1–0.2 is usual.
    /// Dimensionless, ≥ 0. Default 0 (off: the laminar operator, bit for bit).
    pub smagorinsky_constant: f64,
}

/// Eqs 27–30: ⟨ν∇²u⟩ᵢ = (ν/N) Σⱼ (r_e/r³)[Δu + r̂(r̂·Δu)] over all neighbours within r_e (wall
/// and dummy particles carry the wall velocity: no slip), N from [`StrainBasedNormalisation`];
/// with the SPS model, ν + ½(ν_t,i + ν_t,j) in place of ν.
#[derive(Clone, Debug)]
pub struct StrainBased {
    /// The constant N that replaces n0 in eq 27 (n0 itself for the paper's form).
    pub n: f64,
    /// r_e [m] of the Laplacian's radius.
    pub r_e: f64,
    /// ν [m²/s].
    pub nu: f64,
    /// The eddy viscosity of the SPS model, `None` when C_s = 0.
    pub sps: Option<Sps>,
}

impl Operator for StrainBased {
    const NAME: &'static str = "strain-based";
    type Parameters = StrainBasedParameters;

    fn new<const D: usize>(parameters: StrainBasedParameters, context: &Context) -> Self {
        let laminar = Self::at::<D>(context.l0, &context.references.laplacian, parameters.strain_based_normalisation, context.kinematic_viscosity);
        laminar.with_sps(parameters.smagorinsky_constant, context.l0, &context.references.laplacian)
    }

    fn problems(parameters: &StrainBasedParameters) -> Vec<(&'static str, String)> {
        let c_s = parameters.smagorinsky_constant;
        if c_s.is_finite() && c_s >= 0.0 {
            return Vec::new();
        }
        vec![("smagorinsky_constant", format!("must be a finite number ≥ 0 (0 for no turbulence model, usually 0.1–0.2), got {c_s}"))]
    }
}

impl StrainBased {
    /// The operator of viscosity `nu` at the radius of `reference` on the lattice of spacing `l0`.
    pub fn at<const D: usize>(l0: f64, reference: &LatticeReference, normalisation: StrainBasedNormalisation, nu: f64) -> Self {
        let n = match normalisation {
            StrainBasedNormalisation::Consistent => n0_sbv::<D>(l0, reference.r_e),
            StrainBasedNormalisation::Paper => reference.n0,
        };
        Self { n, r_e: reference.r_e, nu, sps: None }
    }

    /// The operator with the SPS eddy viscosity of constant `smagorinsky_constant` (none for 0),
    /// its strain rate taken over the radius of `reference` on the lattice of spacing `l0`.
    pub fn with_sps(self, smagorinsky_constant: f64, l0: f64, reference: &LatticeReference) -> Self {
        let sps = (smagorinsky_constant > 0.0).then(|| Sps::new(smagorinsky_constant, l0, *reference));
        Self { sps, ..self }
    }
}

/// n0_sbv = ½ Σⱼ (r_e/|r_j|) ŷ_j² (1 + x̂_j²) over the square (cubic) lattice of spacing `l0`
/// around one particle, self excluded: the constant that makes the operator exact for
/// u = (y², 0) (see the module documentation).
pub fn n0_sbv<const D: usize>(l0: f64, r_e: f64) -> f64 {
    let reach = (r_e / l0).ceil() as i64 + 1;
    let side = (2 * reach + 1) as usize;
    let mut sum = 0.0;
    for cell in 0..side.pow(D as u32) {
        let mut rest = cell;
        let r = Vector::<D>::from_fn(|_, _| {
            let offset = (rest % side) as i64 - reach;
            rest /= side;
            offset as f64 * l0
        });
        let r2 = r.norm_squared();
        if r2 > 0.0 && r2 < r_e * r_e {
            sum += r_e / r2.sqrt() * (r[1] * r[1] / r2) * (1.0 + r[0] * r[0] / r2);
        }
    }
    0.5 * sum
}

/// One pair without the constant: (r_e/r³)[Δu + r_ij (r_ij·Δu)/r²] = 2 Sᵢⱼ·∇ᵢwᵢⱼ (eqs 28–30),
/// zero outside 0 < r < r_e. Exactly odd: `pair_term(-r, -du) == -pair_term(r, du)` bit for
/// bit (the dot product and r² are even, every other factor flips sign exactly).
#[inline]
pub fn pair_term<const D: usize>(r_ij: &Vector<D>, du: &Vector<D>, r_e: f64) -> Vector<D> {
    let r2 = r_ij.norm_squared();
    if !(r2 > 0.0 && r2 < r_e * r_e) {
        return Vector::<D>::zeros();
    }
    (du + r_ij * (r_ij.dot(du) / r2)) * (r_e / (r2 * r2.sqrt()))
}

impl<const D: usize> Viscosity<D> for StrainBased {
    /// ν, or ν + max ν_t with the SPS model.
    fn acceleration(&mut self, stencil: &Stencil<'_, D>, velocity: &[Vector<D>], out: &mut [Vector<D>]) -> f64 {
        let (r_e, nu) = (self.r_e, self.nu);
        let Some(sps) = &mut self.sps else {
            stencil.sum_over_fluid(nu / self.n, out, |i, j, a: &mut Vector<D>| {
                *a += pair_term(&stencil.r_ij(i, j), &(velocity[j] - velocity[i]), r_e);
            });
            return nu;
        };
        let largest = sps.evaluate(stencil, velocity);
        let nu_t = &sps.nu_t;
        stencil.sum_over_fluid(1.0 / self.n, out, |i, j, a: &mut Vector<D>| {
            *a += pair_term(&stencil.r_ij(i, j), &(velocity[j] - velocity[i]), r_e) * (nu + 0.5 * (nu_t[i] + nu_t[j]));
        });
        nu + largest
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::particles::Kind;
    use crate::scheme::operators::Laplacian;
    use crate::model::space::Space;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Relative error from round-off: the pair sums cancel first-order terms of size |∇u|·l0
    /// weighted by r_e/r³ ~ 1/l0², against a result of size |H| ~ 1.
    const ROUND_OFF: f64 = 1e-9;
    /// Largest relative departure of the consistent operator from the isotropic limit
    /// ν[∇²u + (2/(d+3))∇(∇·u)] on the square lattice at r_e = 3.1 l0: M4/(3 M22) = 1.21 shifts
    /// the non-shear responses by up to 11.3 %.
    const LATTICE_ANISOTROPY_2D: f64 = 0.12;
    /// As LATTICE_ANISOTROPY_2D on the cubic lattice, whose fourth moment is nearly isotropic
    /// (M4/(3 M22) = 1.02): measured up to 0.9 %.
    const LATTICE_ANISOTROPY_3D: f64 = 0.012;
    /// Σᵢ aᵢ over a random cloud, relative to Σᵢ |aᵢ|: the pair terms cancel exactly, so what
    /// remains is the round-off of summing per particle.
    const MOMENTUM_ROUND_OFF: f64 = 1e-13;

    const L0: f64 = 0.1;
    const R_E: f64 = 3.1 * L0;
    const NU: f64 = 0.7;

    /// u_a(x) = g_a·x + ½ x·Hᵃx; `hessian[a]` is Hᵃ.
    struct Field<const D: usize> {
        name: &'static str,
        gradient: [[f64; D]; D],
        hessian: [[[f64; D]; D]; D],
    }

    impl<const D: usize> Field<D> {
        fn at(&self, x: &Vector<D>) -> Vector<D> {
            Vector::<D>::from_fn(|a, _| {
                (0..D).map(|b| self.gradient[a][b] * x[b] + (0..D).map(|c| 0.5 * x[b] * self.hessian[a][b][c] * x[c]).sum::<f64>()).sum()
            })
        }
        fn laplacian(&self) -> Vector<D> {
            Vector::<D>::from_fn(|a, _| (0..D).map(|b| self.hessian[a][b][b]).sum())
        }
        fn grad_div(&self) -> Vector<D> {
            Vector::<D>::from_fn(|a, _| (0..D).map(|c| self.hessian[c][a][c]).sum())
        }
        fn is_shear(&self) -> bool {
            (0..D).all(|a| (0..D).all(|b| (0..D).all(|c| self.hessian[a][b][c] == 0.0 || (b == c && b != a))))
        }
    }

    fn quadratic(name: &'static str, entries: &[(usize, usize, usize, f64)]) -> Field<3> {
        let mut hessian = [[[0.0; 3]; 3]; 3];
        for &(a, b, c, h) in entries {
            hessian[a][b][c] = h;
            hessian[a][c][b] = h;
        }
        Field { name, gradient: [[0.0; 3]; 3], hessian }
    }

    /// (y², 0), (0, x²), (x², 0), (xy, 0), the divergence-free (x², −2xy), and in 3D (0, 0, y²).
    fn fields<const D: usize>() -> Vec<Field<D>> {
        let all = [
            quadratic("(y², 0)", &[(0, 1, 1, 2.0)]),
            quadratic("(0, x²)", &[(1, 0, 0, 2.0)]),
            quadratic("(x², 0)", &[(0, 0, 0, 2.0)]),
            quadratic("(xy, 0)", &[(0, 0, 1, 1.0)]),
            quadratic("(x², −2xy)", &[(0, 0, 0, 2.0), (1, 0, 1, -2.0)]),
            quadratic("(0, 0, y²)", &[(2, 1, 1, 2.0)]),
        ];
        all.into_iter()
            .filter(|f| f.hessian.iter().enumerate().all(|(a, h)| h.iter().flatten().all(|&v| v == 0.0) || a < D))
            .map(|f| Field {
                name: f.name,
                gradient: std::array::from_fn(|a| std::array::from_fn(|b| f.gradient[a][b])),
                hessian: std::array::from_fn(|a| std::array::from_fn(|b| std::array::from_fn(|c| f.hessian[a][b][c]))),
            })
            .collect()
    }

    /// A lattice of `side`^D points of spacing L0 off the origin, its neighbour lists, and which
    /// points are interior (a full stencil around them).
    fn lattice<const D: usize>(side: usize) -> (Vec<Vector<D>>, Space<D>, Vec<bool>) {
        let origin = Vector::<D>::from_fn(|k, _| 0.37 - 0.21 * k as f64);
        let positions: Vec<Vector<D>> = (0..side.pow(D as u32))
            .map(|mut cell| {
                origin
                    + Vector::<D>::from_fn(|_, _| {
                        let i = cell % side;
                        cell /= side;
                        i as f64 * L0
                    })
            })
            .collect();
        let space = Space::new(origin.add_scalar(-L0), origin.add_scalar(side as f64 * L0), [false; D]);
        let interior = positions
            .iter()
            .map(|x| (0..D).all(|k| x[k] - origin[k] > R_E && origin[k] + (side - 1) as f64 * L0 - x[k] > R_E))
            .collect();
        (positions, space, interior)
    }

    fn accelerations<const D: usize>(
        operator: &mut dyn Viscosity<D>,
        positions: &[Vector<D>],
        space: &Space<D>,
        velocity: &[Vector<D>],
        r_e: f64,
    ) -> Vec<Vector<D>> {
        let grid = CellGrid::build(positions, space, r_e);
        let neighbours = NeighbourList::build(positions, space, &grid, r_e);
        let kind = vec![Kind::Fluid; positions.len()];
        let stencil = Stencil { position: positions, kind: &kind, neighbours: &neighbours, space, owned: None };
        let mut out = vec![Vector::<D>::zeros(); positions.len()];
        operator.acceleration(&stencil, velocity, &mut out);
        out
    }

    /// M2, M4, M22 summed over the test lattice around its centre point (independent of
    /// [`n0_sbv`]).
    fn moments<const D: usize>(positions: &[Vector<D>], centre: usize) -> (f64, f64, f64) {
        let (mut m2, mut m4, mut m22) = (0.0, 0.0, 0.0);
        for x in positions {
            let r = x - positions[centre];
            let d = r.norm();
            if d > 0.0 && d < R_E {
                let (ex, ey) = (r[0] / d, r[1] / d);
                m2 += R_E / d * ex * ex;
                m4 += R_E / d * ex.powi(4);
                m22 += R_E / d * ex * ex * ey * ey;
            }
        }
        (m2, m4, m22)
    }

    fn check_quadratic_fields<const D: usize>(side: usize, anisotropy: f64) {
        let (positions, space, interior) = lattice::<D>(side);
        let reference = LatticeReference::on_lattice::<D>(L0, R_E);
        let sbv = StrainBased::at::<D>(L0, &reference, StrainBasedNormalisation::Consistent, NU);
        let centre = positions.len() / 2;
        let (m2, m4, m22) = moments(&positions, centre);
        assert!((0.5 * (m2 + m22) - sbv.n).abs() < ROUND_OFF * sbv.n, "n0_sbv {} vs ½(M2 + M22) = {}", sbv.n, 0.5 * (m2 + m22));
        let interior_count = interior.iter().filter(|&&k| k).count();
        assert!(interior_count > 0);
        for field in fields::<D>() {
            let velocity: Vec<Vector<D>> = positions.iter().map(|x| field.at(x)).collect();
            let expected = field.laplacian() * NU;
            let isotropic = (field.laplacian() + field.grad_div() * (2.0 / (D as f64 + 3.0))) * NU;
            // The lattice formula of the module documentation.
            let h = &field.hessian;
            let lattice_sum = Vector::<D>::from_fn(|a, _| {
                let trace: f64 = (0..D).map(|b| h[a][b][b]).sum();
                let others: f64 = (0..D).filter(|&b| b != a).map(|b| h[a][b][b]).sum();
                let cross: f64 = (0..D).filter(|&c| c != a).map(|c| h[c][a][c]).sum();
                0.5 * (m2 * trace + m4 * h[a][a][a] + m22 * others + 2.0 * m22 * cross)
            });
            let predicted = lattice_sum * (NU / sbv.n);
            let laplacian = accelerations::<D>(&mut Laplacian::at::<D>(reference, NU), &positions, &space, &velocity, reference.r_e);
            let strain = accelerations::<D>(&mut sbv.clone(), &positions, &space, &velocity, reference.r_e);
            let scale = NU * 2.0;
            let mut worst_isotropic: f64 = 0.0;
            for i in (0..positions.len()).filter(|&i| interior[i]) {
                let e = (laplacian[i] - expected).norm();
                assert!(e < ROUND_OFF * scale, "{D}D eq 4 on {}: {:?} vs ν∇²u = {:?}", field.name, laplacian[i].as_slice(), expected.as_slice());
                let e = (strain[i] - predicted).norm();
                assert!(e < ROUND_OFF * scale, "{D}D SBV on {}: {:?} vs lattice formula {:?}", field.name, strain[i].as_slice(), predicted.as_slice());
                if field.is_shear() {
                    let e = (strain[i] - expected).norm();
                    assert!(e < ROUND_OFF * scale, "{D}D SBV on shear {}: {:?} vs ν∇²u = {:?}", field.name, strain[i].as_slice(), expected.as_slice());
                }
                worst_isotropic = worst_isotropic.max((strain[i] - isotropic).norm() / isotropic.norm());
            }
            println!("{D}D {}: SBV {:?}, ν∇²u {:?}, isotropic limit {:?} (relative departure {worst_isotropic:.4})",
                field.name, strain[centre].as_slice(), expected.as_slice(), isotropic.as_slice());
            assert!(worst_isotropic < anisotropy, "{D}D SBV on {}: departs {worst_isotropic:.4} from ν[∇²u + 2/(d+3) ∇(∇·u)], allowed {anisotropy}", field.name);
        }
    }

    #[test]
    fn quadratic_fields_give_nu_laplacian_on_a_square_lattice() {
        check_quadratic_fields::<2>(13, LATTICE_ANISOTROPY_2D);
    }

    #[test]
    fn quadratic_fields_give_nu_laplacian_on_a_cubic_lattice() {
        check_quadratic_fields::<3>(9, LATTICE_ANISOTROPY_3D);
    }

    #[test]
    fn linear_fields_give_zero() {
        let (positions, space, interior) = lattice::<2>(13);
        let reference = LatticeReference::on_lattice::<2>(L0, R_E);
        let sbv = StrainBased::at::<2>(L0, &reference, StrainBasedNormalisation::Consistent, NU);
        for gradient in [[[1.0, 0.0], [0.0, -1.0]], [[0.0, 2.0], [0.0, 0.0]], [[0.3, -0.7], [1.1, 0.4]]] {
            let field = Field::<2> { name: "linear", gradient, hessian: [[[0.0; 2]; 2]; 2] };
            let velocity: Vec<Vector<2>> = positions.iter().map(|x| field.at(x) + Vector::<2>::new(0.5, -0.25)).collect();
            // Scale of one pair term: ν |∇u| l0 · r_e/l0³.
            let scale = NU * 2.0 * R_E / (L0 * L0);
            for (name, a) in [
                ("eq 4", accelerations::<2>(&mut Laplacian::at::<2>(reference, NU), &positions, &space, &velocity, reference.r_e)),
                ("SBV", accelerations::<2>(&mut sbv.clone(), &positions, &space, &velocity, reference.r_e)),
            ] {
                for i in (0..positions.len()).filter(|&i| interior[i]) {
                    assert!(a[i].norm() < ROUND_OFF * scale, "{name} on ∇u = {gradient:?}: {:?}, expected 0", a[i].as_slice());
                }
            }
        }
    }

    /// The printed constant 1/n0 scales the consistent operator by n0_sbv/n0, well below 1.
    #[test]
    fn paper_normalisation_under_estimates_shear_viscosity() {
        /// The ratios are quoted to four digits in the module documentation.
        const QUOTED: f64 = 5e-5;
        for (r_e, expected) in [(2.1, 0.8223), (3.1, 0.7523), (4.0, 0.6900)] {
            let reference = LatticeReference::on_lattice::<2>(L0, r_e * L0);
            let paper = StrainBased::at::<2>(L0, &reference, StrainBasedNormalisation::Paper, NU);
            let consistent = StrainBased::at::<2>(L0, &reference, StrainBasedNormalisation::Consistent, NU);
            let ratio = consistent.n / paper.n;
            assert!((ratio - expected).abs() < QUOTED, "r_e = {r_e} l0: paper/consistent = {ratio:.5}, documented {expected}");
        }
        let reference = LatticeReference::on_lattice::<3>(L0, R_E);
        let ratio = n0_sbv::<3>(L0, R_E) / reference.n0;
        assert!((ratio - 0.6481).abs() < QUOTED, "3D r_e = 3.1 l0: paper/consistent = {ratio:.5}, documented 0.6481");
    }

    /// Lattice shear γ up to which no neighbour crosses r_e = 3.1 l0 (the first crossing is at
    /// γ = 3 − √(3.1² − 1) = 0.066).
    const SMALL_SHEAR: f64 = 0.06;
    /// Departure of either operator from ν∇²u for simple shear on a lattice sheared by at most
    /// SMALL_SHEAR: measured 0.2 % (eq 4) and 0.05 % (strain-based).
    const SHEARED_LATTICE_DRIFT: f64 = 0.005;
    /// The jump of the strain-based operator once pairs have crossed r_e (γ = 0.1): measured 8.4 %.
    const CUT_OFF_JUMP: f64 = 0.05;

    #[test]
    fn sheared_lattice_shows_the_jump_at_the_cut_off() {
        let reference = LatticeReference::on_lattice::<2>(L0, R_E);
        let sbv = StrainBased::at::<2>(L0, &reference, StrainBasedNormalisation::Consistent, NU);
        let field = quadratic("(y², 0)", &[(0, 1, 1, 2.0)]);
        let side = 21i64;
        let departure = |gamma: f64, operator: &mut dyn Viscosity<2>| {
            let positions: Vec<Vector<2>> = (0..side * side)
                .map(|c| {
                    let (m, k) = (c % side - side / 2, c / side - side / 2);
                    Vector::<2>::new((m as f64 + k as f64 * gamma) * L0, k as f64 * L0)
                })
                .collect();
            let velocity: Vec<Vector<2>> = positions.iter().map(|x| Vector::<2>::new(field.at(&Vector::<3>::new(x[0], x[1], 0.0))[0], 0.0)).collect();
            let space = Space::new(Vector::<2>::repeat(-(side as f64) * L0), Vector::<2>::repeat(side as f64 * L0), [false; 2]);
            let a = accelerations::<2>(operator, &positions, &space, &velocity, reference.r_e);
            let centre = (side * side / 2) as usize;
            (a[centre][0] - 2.0 * NU).abs() / (2.0 * NU)
        };
        for gamma in [0.0, 0.02, 0.04, SMALL_SHEAR] {
            for (name, operator) in [("eq 4", &mut Laplacian::at::<2>(reference, NU) as &mut dyn Viscosity<2>), ("SBV", &mut sbv.clone())] {
                let e = departure(gamma, operator);
                assert!(e < SHEARED_LATTICE_DRIFT, "{name} on a lattice sheared by γ = {gamma}: departs {e:.4} from ν∇²u, allowed {SHEARED_LATTICE_DRIFT}");
            }
        }
        let (e_sbv, e_lap) = (departure(0.1, &mut sbv.clone()), departure(0.1, &mut Laplacian::at::<2>(reference, NU)));
        println!("γ = 0.1: SBV departs {e_sbv:.4}, eq 4 departs {e_lap:.4}");
        assert!(e_sbv > CUT_OFF_JUMP && e_lap < SHEARED_LATTICE_DRIFT, "γ = 0.1: SBV departs {e_sbv:.4} (expected a jump > {CUT_OFF_JUMP}), eq 4 {e_lap:.4} (expected < {SHEARED_LATTICE_DRIFT})");
    }

    /// C_s of the SPS tests.
    const C_S: f64 = 0.15;

    /// The operator of `parameters` as a case builds it, at the radius R_E on the lattice L0.
    fn from_parameters<const D: usize>(parameters: StrainBasedParameters, nu: f64) -> StrainBased {
        let reference = LatticeReference::on_lattice::<D>(L0, R_E);
        let references = super::super::References { number_density: reference, gradient: reference, laplacian: reference };
        let laplacian = crate::model::weight::LaplacianWeight::standard::<D>(&reference);
        let context = Context { l0: L0, references, laplacian, density: 1000.0, kinematic_viscosity: nu, wall_repulsion: Default::default() };
        <StrainBased as Operator>::new::<D>(parameters, &context)
    }

    /// A random cloud of fluid, wall and dummy particles with random velocities.
    fn random_cloud(seed: u64) -> (Vec<Vector<2>>, Space<2>, Vec<Vector<2>>, Vec<Kind>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let space = Space::new(Vector::<2>::zeros(), Vector::<2>::new(1.2, 1.0), [true, false]);
        let positions: Vec<Vector<2>> = (0..900).map(|_| Vector::<2>::new(rng.random_range(0.0..1.2), rng.random_range(0.0..1.0))).collect();
        let velocity: Vec<Vector<2>> = (0..900).map(|_| Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
        let kind = positions.iter().map(|x| if x[1] < 0.1 { Kind::Dummy } else if x[1] < 0.2 { Kind::Wall } else { Kind::Fluid }).collect();
        (positions, space, velocity, kind)
    }

    fn accelerations_of_kinds(operator: &mut dyn Viscosity<2>, positions: &[Vector<2>], space: &Space<2>, velocity: &[Vector<2>], kind: &[Kind]) -> (Vec<Vector<2>>, f64) {
        let grid = CellGrid::build(positions, space, R_E);
        let neighbours = NeighbourList::build(positions, space, &grid, R_E);
        let stencil = Stencil { position: positions, kind, neighbours: &neighbours, space, owned: None };
        let mut out = vec![Vector::<2>::zeros(); positions.len()];
        let nu = operator.acceleration(&stencil, velocity, &mut out);
        (out, nu)
    }

    /// `smagorinsky_constant = 0` (the default) is the laminar operator, bit for bit.
    #[test]
    fn zero_smagorinsky_constant_is_the_laminar_operator_bit_for_bit() {
        let (positions, space, velocity, kind) = random_cloud(3);
        let reference = LatticeReference::on_lattice::<2>(L0, R_E);
        let mut laminar = StrainBased::at::<2>(L0, &reference, StrainBasedNormalisation::Consistent, NU);
        let mut zero = from_parameters::<2>(StrainBasedParameters { smagorinsky_constant: 0.0, ..Default::default() }, NU);
        assert!(zero.sps.is_none() && StrainBasedParameters::default().smagorinsky_constant == 0.0);
        let (a, nu_a) = accelerations_of_kinds(&mut laminar, &positions, &space, &velocity, &kind);
        let (b, nu_b) = accelerations_of_kinds(&mut zero, &positions, &space, &velocity, &kind);
        assert_eq!(a, b, "C_s = 0 changed the strain-based viscosity");
        assert_eq!((nu_a, nu_b), (NU, NU), "the diffusivity of C_s = 0 is ν");
    }

    /// With the SPS model the pair terms are still exactly odd: Σ aᵢ over a cloud with no walls
    /// vanishes to round-off; the diffusivity is ν + max ν_t.
    #[test]
    fn sps_conserves_momentum_and_reports_its_largest_viscosity() {
        let (positions, space, velocity, _) = random_cloud(9);
        let kind = vec![Kind::Fluid; positions.len()];
        let mut sps = from_parameters::<2>(StrainBasedParameters { smagorinsky_constant: C_S, ..Default::default() }, NU);
        let (a, nu) = accelerations_of_kinds(&mut sps, &positions, &space, &velocity, &kind);
        let total: Vector<2> = a.iter().sum();
        let magnitude: f64 = a.iter().map(|x| x.norm()).sum();
        assert!(total.norm() < MOMENTUM_ROUND_OFF * magnitude, "Σ aᵢ = {:?} against Σ|aᵢ| = {magnitude:e}", total.as_slice());
        let largest = sps.sps.as_ref().map_or(0.0, |s| s.nu_t.iter().copied().fold(0.0, f64::max));
        assert!(largest > 0.0 && nu == NU + largest, "diffusivity {nu} vs ν + max ν_t = {}", NU + largest);
    }

    /// Simple shear u = (y², 0) on a lattice, ν = 0: ν_t = (C_s l0)² 2y varies along y, and the
    /// operator gives ∇·(2ν_t S) = ν_t ∇²u + 2S·∇ν_t = (8 (C_s l0)² y, 0), exactly (the module
    /// documentation of `sps`; measured 1.2e-14 in 2D, 3.4e-15 in 3D, within ROUND_OFF).
    #[test]
    fn varying_eddy_viscosity_gives_the_divergence_of_its_stress() {
        for dimension in [2, 3] {
            let error = if dimension == 2 { divergence_of_eddy_stress::<2>(19) } else { divergence_of_eddy_stress::<3>(17) };
            assert!(error < ROUND_OFF, "{dimension}D: ∇·(2ν_t S) off by {error:e} (relative), allowed {ROUND_OFF}");
        }
    }

    /// The largest relative error of the eddy part of the strain-based viscosity for u = (y², 0).
    fn divergence_of_eddy_stress<const D: usize>(side: usize) -> f64 {
        let (positions, space, interior) = lattice::<D>(side);
        let mut sps = from_parameters::<D>(StrainBasedParameters { smagorinsky_constant: C_S, ..Default::default() }, 0.0);
        let velocity: Vec<Vector<D>> = positions.iter().map(|x| Vector::<D>::from_fn(|k, _| if k == 0 { x[1] * x[1] } else { 0.0 })).collect();
        let a = accelerations::<D>(&mut sps, &positions, &space, &velocity, R_E);
        let c = (C_S * L0).powi(2);
        let (mut worst, mut count): (f64, usize) = (0.0, 0);
        // Points whose neighbours are interior too (ν_t of a neighbour at the lattice's edge
        // misses the quadratic part); they lie above y = 0, where |S| = 2y.
        let deep = |i: usize| (0..positions.len()).all(|j| interior[j] || (positions[j] - positions[i]).norm() >= R_E);
        for i in (0..positions.len()).filter(|&i| interior[i] && deep(i)) {
            assert!(positions[i][1] > 0.0);
            let expected = 8.0 * c * positions[i][1];
            let e = (a[i] - Vector::<D>::from_fn(|k, _| if k == 0 { expected } else { 0.0 })).norm() / expected;
            worst = worst.max(e);
            count += 1;
        }
        assert!(count > 0, "no point with an interior neighbourhood");
        println!("{D}D: ∇·(2ν_t S) for u = (y², 0), worst relative error {worst:.2e} over {count} points");
        worst
    }

    #[test]
    fn pair_terms_are_antisymmetric_and_conserve_momentum() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let space = Space::new(Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.8), [true, false]);
        let positions: Vec<Vector<2>> =
            (0..700).map(|_| Vector::<2>::new(rng.random_range(0.0..1.0), rng.random_range(0.0..0.8))).collect();
        let velocity: Vec<Vector<2>> =
            (0..700).map(|_| Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
        let l0 = 0.04;
        let reference = LatticeReference::on_lattice::<2>(l0, 3.1 * l0);
        for normalisation in [StrainBasedNormalisation::Consistent, StrainBasedNormalisation::Paper] {
            let sbv = StrainBased::at::<2>(l0, &reference, normalisation, NU);
            let a = accelerations::<2>(&mut sbv.clone(), &positions, &space, &velocity, reference.r_e);
            let total: Vector<2> = a.iter().sum();
            let magnitude: f64 = a.iter().map(|x| x.norm()).sum();
            assert!(total.norm() < MOMENTUM_ROUND_OFF * magnitude, "{normalisation:?}: Σ aᵢ = {:?} against Σ|aᵢ| = {magnitude:e}", total.as_slice());
        }
        for _ in 0..1000 {
            let r = Vector::<2>::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
            let du = Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            assert_eq!(pair_term(&-r, &-du, 0.124), -pair_term(&r, &du, 0.124), "pair term at r = {r:?}");
        }
    }
}
