//! The CMPS pressure gradient of Khayyer & Gotoh 2008, eq 25: an antisymmetric pair force, so
//! total linear momentum is conserved exactly and, the force being radial, angular momentum too.

use rayon::prelude::*;

use super::{PressureGradient, Stencil};
use crate::particles::{Kind, Vector};
use crate::weight::{w, LatticeReference};

/// Eq 25: ⟨∇p⟩ᵢ = (d/n0) Σⱼ [(pᵢ + pⱼ) − (p̂ᵢ + p̂ⱼ)] r_ij/|r_ij|² w(|r_ij|), over non-dummy
/// neighbours.
///
/// The pair term is evaluated by [`pair_term`], which is symmetric in (i, j) bit for bit, and
/// multiplies r_ij, which is exactly antisymmetric ([`crate::space::Space::displacement`]); so the
/// force of j on i is bitwise the negative of the force of i on j. Gathering per particle (rather
/// than scattering each pair to both ends) keeps that exactness while letting particles be
/// processed in parallel with a result independent of the thread count.
pub struct Cmps;

/// The scalar factor of one pair: [(pᵢ + pⱼ) − (p̂ᵢ + p̂ⱼ)] w/|r|². Symmetric in (i, j) exactly,
/// because IEEE addition is commutative and |r|² is computed from squares.
#[inline]
pub fn pair_term(p_i: f64, p_j: f64, p_hat_i: f64, p_hat_j: f64, r2: f64, r_e: f64) -> f64 {
    let w_ij = w(r2.sqrt(), r_e);
    if w_ij > 0.0 { ((p_i + p_j) - (p_hat_i + p_hat_j)) * w_ij / r2 } else { 0.0 }
}

impl<const D: usize> PressureGradient<D> for Cmps {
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
                *grad += r_ij * pair_term(pressure[i], pressure[j], p_hat[i], p_hat[j], r_ij.norm_squared(), reference.r_e);
            }
            *grad *= scale;
        });
    }
}
