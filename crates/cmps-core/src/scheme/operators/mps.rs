//! The standard MPS operators [KO96]: pressure gradient (eqs 6–7), Laplacian (eq 4) used for
//! viscosity and in the PPE, and the number-density source of the PPE.

use rayon::prelude::*;

use super::{PpeSource, PressureGradient, Stencil, Viscosity};
use crate::model::particles::{Kind, Vector};
use crate::model::weight::{w, LatticeReference};

/// Eq 6: ⟨∇p⟩ᵢ = (d/n0) Σⱼ (pⱼ − p̂ᵢ) r_ij/|r_ij|² w(|r_ij|), over non-dummy neighbours.
/// Not antisymmetric in (i, j), so it does not conserve momentum (paper section 3).
pub struct Mps;

impl<const D: usize> PressureGradient<D> for Mps {
    fn gradient(
        &self,
        stencil: &Stencil<'_, D>,
        pressure: &[f64],
        p_hat: &[f64],
        reference: &LatticeReference,
        out: &mut [Vector<D>],
    ) {
        let scale = D as f64 / reference.n0;
        out.par_iter_mut().enumerate().for_each(|(i, grad)| {
            *grad = Vector::<D>::zeros();
            if stencil.kind[i] != Kind::Fluid {
                return;
            }
            for &j in stencil.neighbours.of(i) {
                if stencil.kind[j] == Kind::Dummy {
                    continue;
                }
                let r_ij = stencil.r_ij(i, j);
                let r2 = r_ij.norm_squared();
                let w_ij = w(r2.sqrt(), reference.r_e);
                if w_ij > 0.0 {
                    *grad += r_ij * ((pressure[j] - p_hat[i]) * w_ij / r2);
                }
            }
            *grad *= scale;
        });
    }

    /// pᵢ − p̂ᵢ: (pⱼ − p̂ᵢ) = (pⱼ − pᵢ) + (pᵢ − p̂ᵢ).
    fn stiffness_pressure(&self, stencil: &Stencil<'_, D>, pressure: &[f64], p_hat: &[f64]) -> f64 {
        super::fluid_maximum(stencil, |i| pressure[i] - p_hat[i])
    }
}

/// The coefficient of eq 4 for one pair: (2d/(λ0 n0)) w(|r_ij|).
#[inline]
pub fn laplacian_weight<const D: usize>(reference: &LatticeReference, r: f64) -> f64 {
    2.0 * D as f64 / (reference.lambda0 * reference.n0) * w(r, reference.r_e)
}

/// Eq 4 applied to velocity: ν⟨∇²u⟩ᵢ = ν (2d/(λ0 n0)) Σⱼ (uⱼ − uᵢ) w(|r_ij|), over all
/// neighbours (wall and dummy particles carry the wall velocity: no slip).
pub struct Laplacian;

impl<const D: usize> Viscosity<D> for Laplacian {
    fn acceleration(
        &self,
        stencil: &Stencil<'_, D>,
        velocity: &[Vector<D>],
        kinematic_viscosity: f64,
        reference: &LatticeReference,
        out: &mut [Vector<D>],
    ) {
        out.par_iter_mut().enumerate().for_each(|(i, a)| {
            *a = Vector::<D>::zeros();
            if stencil.kind[i] != Kind::Fluid {
                return;
            }
            for &j in stencil.neighbours.of(i) {
                let coefficient = laplacian_weight::<D>(reference, stencil.r_ij(i, j).norm());
                *a += (velocity[j] - velocity[i]) * coefficient;
            }
            *a *= kinematic_viscosity;
        });
    }
}

/// The standard source: bᵢ = γ (ρ/Δt²)(n*ᵢ − n0)/n0, γ the relaxation coefficient.
pub struct StandardSource {
    pub relaxation: f64,
}

impl PpeSource for StandardSource {
    fn source(&self, n_star: &[f64], n0: f64, density: f64, dt: f64, out: &mut [f64]) {
        let scale = self.relaxation * density / (dt * dt * n0);
        out.par_iter_mut().zip(n_star.par_iter()).for_each(|(b, n)| *b = scale * (n - n0));
    }
}
