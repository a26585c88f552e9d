//! The particle interaction models as traits, one implementation per variant.
//!
//! A stage picks its implementation once (dynamic dispatch per call), and the pair loops inside
//! each implementation are static. Every operator reads neighbours from a [`Stencil`]: the
//! positions, kinds and neighbour list of one instant.

pub mod cmps;
pub mod mps;
pub mod sbv;
pub mod stiffness;

use rayon::prelude::*;

use crate::model::neighbour::NeighbourList;
use crate::model::particles::{Kind, Vector};
use crate::model::space::Space;
use crate::model::weight::{w, LatticeReference};

pub use cmps::Cmps;
pub use mps::{Laplacian, Mps, StandardSource};
pub use sbv::StrainBased;

/// Positions, kinds and neighbours at one instant.
#[derive(Clone, Copy)]
pub struct Stencil<'a, const D: usize> {
    pub position: &'a [Vector<D>],
    pub kind: &'a [Kind],
    pub neighbours: &'a NeighbourList,
    pub space: &'a Space<D>,
}

impl<const D: usize> Stencil<'_, D> {
    /// r_ij = r_j − r_i (nearest image).
    #[inline]
    pub fn r_ij(&self, i: usize, j: usize) -> Vector<D> {
        self.space.displacement(&self.position[i], &self.position[j])
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// ⟨∇p⟩ at fluid particles.
pub trait PressureGradient<const D: usize>: Send + Sync {
    /// Writes ⟨∇p⟩ᵢ for every fluid particle i and zero elsewhere. `p_hat` is eq 7's minimum.
    fn gradient(
        &self,
        stencil: &Stencil<'_, D>,
        pressure: &[f64],
        p_hat: &[f64],
        reference: &LatticeReference,
        out: &mut [Vector<D>],
    );

    /// P_s: the largest zeroth-order coefficient of the pair term over the fluid particles, the
    /// stiffness that limits the time step ([`stiffness`]).
    fn stiffness_pressure(&self, stencil: &Stencil<'_, D>, pressure: &[f64], p_hat: &[f64]) -> f64;
}

/// maxᵢ f(i) over the fluid particles (0 if none), in parallel; a maximum does not depend on
/// the order of the reduction, so neither on the thread count.
pub fn fluid_maximum<const D: usize>(stencil: &Stencil<'_, D>, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    (0..stencil.len()).into_par_iter().filter(|&i| stencil.kind[i] == Kind::Fluid).map(f).reduce(|| 0.0, f64::max)
}

/// The viscous acceleration ν∇²u at fluid particles.
pub trait Viscosity<const D: usize>: Send + Sync {
    /// Writes the viscous acceleration of every fluid particle i and zero elsewhere.
    fn acceleration(
        &self,
        stencil: &Stencil<'_, D>,
        velocity: &[Vector<D>],
        kinematic_viscosity: f64,
        reference: &LatticeReference,
        out: &mut [Vector<D>],
    );
}

/// The right-hand side of the pressure Poisson equation.
pub trait PpeSource: Send + Sync {
    /// Writes bᵢ for every particle, where the PPE is −⟨∇²p⟩ᵢ = bᵢ.
    fn source(&self, n_star: &[f64], n0: f64, density: f64, dt: f64, out: &mut [f64]);
}

/// No viscosity (inviscid runs).
pub struct NoViscosity;

impl<const D: usize> Viscosity<D> for NoViscosity {
    fn acceleration(&self, _: &Stencil<'_, D>, _: &[Vector<D>], _: f64, _: &LatticeReference, out: &mut [Vector<D>]) {
        out.fill(Vector::<D>::zeros());
    }
}

/// Particle number density nᵢ = Σⱼ w(|r_ij|) over every neighbour (fluid, wall and dummy).
pub fn number_density<const D: usize>(stencil: &Stencil<'_, D>, r_e: f64, out: &mut [f64]) {
    out.par_iter_mut().enumerate().for_each(|(i, n)| {
        *n = stencil.neighbours.of(i).iter().map(|&j| w(stencil.r_ij(i, j).norm(), r_e)).sum();
    });
}

/// Pressure of dummy particles, extrapolated from the nearest wall particle w along gravity:
/// p_d = max(0, p_w + ρ g·(r_d − r_w)), the hydrostatic wall extrapolation of Adami, Hu & Adams
/// (2012, J. Comput. Phys. 231, 7057, eq 27 without wall acceleration). Operators that count
/// dummy particles (CMPS) then see a complete neighbourhood at walls; those that do not (MPS)
/// are unaffected. Dummy particles with no wall particle in reach get p = 0. Writes the whole
/// field into `out` (other particles keep their pressure), so the step can swap buffers rather
/// than allocate.
pub fn extrapolate_dummy_pressure<const D: usize>(
    stencil: &Stencil<'_, D>,
    density: f64,
    gravity: &Vector<D>,
    pressure: &[f64],
    out: &mut [f64],
) {
    out.par_iter_mut().enumerate().for_each(|(d, p)| {
        if stencil.kind[d] != Kind::Dummy {
            *p = pressure[d];
            return;
        }
        let nearest = stencil
            .neighbours
            .of(d)
            .iter()
            .filter(|&&j| stencil.kind[j] == Kind::Wall)
            .map(|&j| (stencil.r_ij(j, d), j))
            .min_by(|a, b| a.0.norm_squared().total_cmp(&b.0.norm_squared()));
        *p = nearest.map_or(0.0, |(r_wd, j)| (pressure[j] + density * gravity.dot(&r_wd)).max(0.0));
    });
}

/// p̂ᵢ = min(pᵢ, pⱼ) over the non-dummy neighbours within r_e (eq 7).
pub fn minimum_pressure<const D: usize>(stencil: &Stencil<'_, D>, pressure: &[f64], r_e: f64, out: &mut [f64]) {
    let r_e2 = r_e * r_e;
    out.par_iter_mut().enumerate().for_each(|(i, p_hat)| {
        *p_hat = stencil
            .neighbours
            .of(i)
            .iter()
            .filter(|&&j| stencil.kind[j] != Kind::Dummy && stencil.r_ij(i, j).norm_squared() < r_e2)
            .fold(pressure[i], |m, &j| m.min(pressure[j]));
    });
}
