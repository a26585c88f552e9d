//! The standard MPS operators [KO96]: pressure gradient (eqs 6–7), Laplacian (eq 4) used for
//! viscosity and in the PPE, and the number-density source of the PPE.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::wall_normal::wall_pair;
use super::{minimum_pressure, Context, NoParameters, Operator, PpeSource, PressureGradient, SourceInput, Stencil, Viscosity, WallNormals, WallRepulsion};
use crate::model::particles::{Kind, Vector};
use crate::model::weight::{w, LaplacianWeight, LatticeReference};

/// Eq 6: ⟨∇p⟩ᵢ = (d/n0) Σⱼ (pⱼ − p̂ᵢ) r_ij/|r_ij|² w(|r_ij|), over non-dummy neighbours.
/// Not antisymmetric in (i, j), so it does not conserve momentum (paper section 3). Wall
/// neighbours push along r_ij or along the wall's normal ([`WallRepulsion`]).
pub struct Mps {
    reference: LatticeReference,
    /// p̂ (eq 7) at the last evaluation.
    p_hat: Vec<f64>,
    /// The walls' normals, with `wall_repulsion = "normal"`.
    normals: Option<WallNormals>,
}

impl Operator for Mps {
    const NAME: &'static str = "mps";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, context: &Context) -> Self {
        Self::with_walls(context.references.gradient, context.wall_repulsion)
    }
}

impl Mps {
    /// Eq 6 at the radius of `reference`.
    pub fn at(reference: LatticeReference) -> Self {
        Self::with_walls(reference, WallRepulsion::Radial)
    }

    /// Eq 6 at the radius of `reference`, with the walls pushing as `walls` says.
    pub fn with_walls(reference: LatticeReference, walls: WallRepulsion) -> Self {
        Self { reference, p_hat: Vec::new(), normals: (walls == WallRepulsion::Normal).then(WallNormals::default) }
    }
}

impl<const D: usize> PressureGradient<D> for Mps {
    /// P_s = maxᵢ (pᵢ − p̂ᵢ): (pⱼ − p̂ᵢ) = (pⱼ − pᵢ) + (pᵢ − p̂ᵢ).
    fn gradient(&mut self, stencil: &Stencil<'_, D>, pressure: &[f64], out: &mut [Vector<D>]) -> f64 {
        let r_e = self.reference.r_e;
        self.p_hat.resize(stencil.len(), 0.0);
        minimum_pressure(stencil, pressure, r_e, &mut self.p_hat);
        if let Some(normals) = &mut self.normals {
            normals.update(stencil);
        }
        let (p_hat, normals) = (&self.p_hat, &self.normals);
        let stiffness = super::fluid_maximum(stencil, |i| pressure[i] - p_hat[i]);
        stencil.sum_over_fluid(D as f64 / self.reference.n0, out, |i, j, grad: &mut Vector<D>| {
            if stencil.kind[j] == Kind::Dummy {
                return;
            }
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            let w_ij = w(r2.sqrt(), r_e);
            if w_ij > 0.0 {
                let term = (pressure[j] - p_hat[i]) * w_ij / r2;
                match normals {
                    Some(normals) if stencil.kind[j] != Kind::Fluid => {
                        *grad += wall_pair(&r_ij, &normals.of::<D>(j), term, (pressure[j] - pressure[i]) * w_ij / r2)
                    }
                    _ => *grad += r_ij * term,
                }
            }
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

/// Eq 4 applied to velocity: ν⟨∇²u⟩ᵢ = ν (2d/(λ0 n0)) Σⱼ (uⱼ − uᵢ) w(|r_ij|), over all
/// neighbours (wall and dummy particles carry the wall velocity: no slip); with
/// `method.laplacian = "higher-order"`, HL's pair coefficient in place of eq 4's.
pub struct Laplacian {
    weight: LaplacianWeight,
    /// ν [m²/s].
    nu: f64,
}

impl Operator for Laplacian {
    const NAME: &'static str = "laplacian";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, context: &Context) -> Self {
        Self { weight: context.laplacian, nu: context.kinematic_viscosity }
    }
}

impl Laplacian {
    /// Eq 4 of viscosity `nu` at the radius of `reference`.
    pub fn at<const D: usize>(reference: LatticeReference, nu: f64) -> Self {
        Self { weight: LaplacianWeight::standard::<D>(&reference), nu }
    }
}

impl<const D: usize> Viscosity<D> for Laplacian {
    fn acceleration(&mut self, stencil: &Stencil<'_, D>, velocity: &[Vector<D>], out: &mut [Vector<D>]) -> f64 {
        let weight = &self.weight;
        stencil.sum_over_fluid(self.nu, out, |i, j, a: &mut Vector<D>| {
            let coefficient = weight.of(stencil.r_ij(i, j).norm());
            *a += (velocity[j] - velocity[i]) * coefficient;
        });
        self.nu
    }
}

/// The standard source: bᵢ = γ (ρ/Δt²)(n*ᵢ − n0)/n0, γ the relaxation coefficient.
pub struct StandardSource {
    /// γ ∈ (0, 1].
    pub relaxation: f64,
    /// n0 of the number density's radius.
    pub n0: f64,
    /// ρ [kg/m³].
    pub density: f64,
}

/// The parameters of [`StandardSource`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StandardSourceParameters {
    /// γ ∈ (0, 1]: relaxation of the PPE source term. Default 0.2 (the MPS textbook).
    pub source_relaxation: f64,
}

impl Default for StandardSourceParameters {
    fn default() -> Self {
        Self { source_relaxation: 0.2 }
    }
}

impl Operator for StandardSource {
    const NAME: &'static str = "standard";
    type Parameters = StandardSourceParameters;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self {
        Self { relaxation: parameters.source_relaxation, n0: context.references.number_density.n0, density: context.density }
    }

    fn problems(parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        let gamma = parameters.source_relaxation;
        if gamma > 0.0 && gamma <= 1.0 { vec![] } else { vec![("source_relaxation", format!("must be in (0, 1], got {gamma}"))] }
    }
}

impl StandardSource {
    /// Adds bᵢ to `out` (the share of a mixed source, [`super::mixed_source`]).
    pub fn add_to(&self, n_star: &[f64], dt: f64, out: &mut [f64]) {
        let (scale, n0) = (self.scale(dt), self.n0);
        out.par_iter_mut().zip(n_star.par_iter()).for_each(|(b, n)| *b += scale * (n - n0));
    }

    /// γρ/(Δt² n0).
    fn scale(&self, dt: f64) -> f64 {
        self.relaxation * self.density / (dt * dt * self.n0)
    }
}

impl<const D: usize> PpeSource<D> for StandardSource {
    fn source(&mut self, input: &SourceInput<'_, D>, out: &mut [f64]) {
        let (scale, n0) = (self.scale(input.dt), self.n0);
        out.par_iter_mut().zip(input.n_star.par_iter()).for_each(|(b, n)| *b = scale * (n - n0));
    }
}
