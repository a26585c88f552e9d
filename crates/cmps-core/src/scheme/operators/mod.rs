//! The particle interaction models as traits, one implementation per file, each registered by
//! name in [`crate::scheme::registry`].
//!
//! A stage calls its operator once (dynamic dispatch per call), and the pair loops inside each
//! implementation are static. Every operator reads neighbours from a [`Stencil`]: the positions,
//! kinds and neighbour list of one instant; [`Stencil::sum_over_fluid`] is the pair loop they
//! share. An operator is built from its own parameters ([`Operator::Parameters`], keys of the
//! case's `[method]` table) and the [`Context`] of the run, and keeps its own scratch arrays.

pub mod cmps;
pub mod collision;
pub mod corrected;
pub mod divergence_source;
pub mod dynamic_stabilisation;
pub mod error_compensating_source;
pub mod higher_order_source;
pub mod mixed_source;
pub mod mps;
pub mod sbv;
pub mod shifting;
pub mod sps;
pub mod stiffness;
pub mod wall_normal;

use std::ops::MulAssign;

use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::model::neighbour::NeighbourList;
use crate::model::particles::{Kind, Vector};
use crate::model::space::Space;
use crate::model::weight::{w, LaplacianWeight, LatticeReference};

pub use cmps::Cmps;
pub use collision::{CollisionGuard, NoCollision};
pub use corrected::Corrected;
pub use divergence_source::DivergenceSource;
pub use dynamic_stabilisation::DynamicStabilisation;
pub use error_compensating_source::ErrorCompensatingSource;
pub use higher_order_source::HigherOrderSource;
pub use mps::{Laplacian, Mps, StandardSource};
pub use sbv::StrainBased;
pub use shifting::{FickianShifting, NoShifting, ShiftInput, Shifting};
pub use wall_normal::{WallNormals, WallRepulsion};

/// Positions, kinds and neighbours at one instant.
#[derive(Clone, Copy)]
pub struct Stencil<'a, const D: usize> {
    pub position: &'a [Vector<D>],
    pub kind: &'a [Kind],
    pub neighbours: &'a NeighbourList,
    pub space: &'a Space<D>,
    /// The particles this process owns, where a maximum over particles counts; `None`: all of
    /// them (one process). On several ranks the others are halo copies, whose sums lack
    /// neighbours beyond the halo and whose values the step takes from their owners
    /// ([`crate::scheme::partners`]).
    pub owned: Option<&'a [bool]>,
}

/// A per-particle quantity summed over pairs: a scalar or a vector.
pub trait PairSum: Copy + Send + MulAssign<f64> {
    fn zero() -> Self;
}

impl PairSum for f64 {
    fn zero() -> Self {
        0.0
    }
}

impl<const D: usize> PairSum for Vector<D> {
    fn zero() -> Self {
        Vector::<D>::zeros()
    }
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

    /// Whether particle i counts in a maximum over particles: this process owns it.
    #[inline]
    pub fn counts(&self, i: usize) -> bool {
        self.owned.is_none_or(|owned| owned[i])
    }

    /// The pair loop of every operator: for each fluid particle i, outᵢ = scale · Σⱼ, where
    /// `pair(i, j, &mut sum)` adds the term of neighbour j (or nothing, to skip it); zero at
    /// the other particles. In parallel over i, each sum in neighbour order, so the result does
    /// not depend on the thread count.
    #[inline]
    pub fn sum_over_fluid<T: PairSum>(&self, scale: f64, out: &mut [T], pair: impl Fn(usize, usize, &mut T) + Sync) {
        out.par_iter_mut().enumerate().for_each(|(i, sum)| {
            *sum = T::zero();
            if self.kind[i] != Kind::Fluid {
                return;
            }
            for &j in self.neighbours.of(i) {
                pair(i, j, sum);
            }
            *sum *= scale;
        });
    }
}

/// What every operator may read when it is built: the spacing, the lattice references of the
/// three radii, and the fluid's properties.
#[derive(Clone, Copy, Debug)]
pub struct Context {
    /// l0 [m].
    pub l0: f64,
    pub references: References,
    /// The Laplacian's pair coefficient (`method.laplacian`), of the viscosity and the PPE.
    pub laplacian: LaplacianWeight,
    /// ρ [kg/m³].
    pub density: f64,
    /// ν [m²/s].
    pub kinematic_viscosity: f64,
    /// How wall and dummy neighbours push in the pressure gradient (`method.wall_repulsion`).
    pub wall_repulsion: WallRepulsion,
}

/// Lattice reference values of the three radii.
#[derive(Clone, Copy, Debug)]
pub struct References {
    pub number_density: LatticeReference,
    pub gradient: LatticeReference,
    pub laplacian: LatticeReference,
}

/// An operator a case can name in `[method]`.
pub trait Operator: Sized {
    /// Its name in the case file (`pressure_gradient = "cmps"`).
    const NAME: &'static str;
    /// Its parameters: keys of `[method]`, each with a default (serialised to write the case
    /// as run), so that the operator alone knows them.
    type Parameters: Serialize + DeserializeOwned + Default;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self;

    /// What is wrong with `parameters`, as (key in `[method]`, message).
    fn problems(_parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        Vec::new()
    }
}

/// An operator without parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoParameters {}

/// ⟨∇p⟩ at fluid particles.
pub trait PressureGradient<const D: usize>: Send + Sync {
    /// Writes ⟨∇p⟩ᵢ for every fluid particle i and zero elsewhere; returns P_s, the largest
    /// zeroth-order coefficient of the pair term over the fluid particles, the stiffness that
    /// limits the time step ([`stiffness`]).
    fn gradient(&mut self, stencil: &Stencil<'_, D>, pressure: &[f64], out: &mut [Vector<D>]) -> f64;

    /// Its radius r_e [m].
    fn radius(&self) -> f64;

    /// The per-particle arrays it keeps, by name, as of its last evaluation (written to the
    /// frames with `output.operator_arrays`).
    fn published(&self) -> Vec<(&'static str, &[f64])> {
        Vec::new()
    }
}

/// maxᵢ f(i) over the fluid particles this process owns (0 if none), in parallel; a maximum does not depend on
/// the order of the reduction, so neither on the thread count.
pub fn fluid_maximum<const D: usize>(stencil: &Stencil<'_, D>, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    (0..stencil.len()).into_par_iter().filter(|&i| stencil.kind[i] == Kind::Fluid && stencil.counts(i)).map(f).reduce(|| 0.0, f64::max)
}

/// The viscous acceleration ν∇²u at fluid particles.
pub trait Viscosity<const D: usize>: Send + Sync {
    /// Writes the viscous acceleration of every fluid particle i and zero elsewhere; returns the
    /// largest viscosity it applied [m²/s] (0 for none), whose diffusion limits the time step:
    /// ν, or ν + max ν_t with an eddy viscosity of the state.
    fn acceleration(&mut self, stencil: &Stencil<'_, D>, velocity: &[Vector<D>], out: &mut [Vector<D>]) -> f64;
}

/// What the source of the pressure Poisson equation may read: the predicted state.
pub struct SourceInput<'a, const D: usize> {
    /// The stencil at r*.
    pub stencil: &'a Stencil<'a, D>,
    /// n* at r*.
    pub n_star: &'a [f64],
    /// u*.
    pub velocity: &'a [Vector<D>],
    pub dt: f64,
}

/// The right-hand side of the pressure Poisson equation.
pub trait PpeSource<const D: usize>: Send + Sync {
    /// Writes bᵢ for every particle, where the PPE is −⟨∇²p⟩ᵢ = bᵢ.
    fn source(&mut self, input: &SourceInput<'_, D>, out: &mut [f64]);

    /// The radius it reads neighbours within [m] (0 if it reads none).
    fn radius(&self) -> f64 {
        0.0
    }
}

/// A correction of the predicted velocities for particles that come too close.
pub trait Collision<const D: usize>: Send + Sync {
    /// Whether it changes anything (a guard at distance 0 does not, and the stage is skipped).
    fn is_active(&self) -> bool;

    /// Writes the velocity change of every particle (zero where none), from the predicted
    /// positions (the stencil) and velocities u*; the step then moves each particle by its
    /// change × `dt` (the step's Δt [s]), so an operator that aims at a position (DS) reads it.
    fn velocity_change(&mut self, stencil: &Stencil<'_, D>, velocity: &[Vector<D>], dt: f64, out: &mut [Vector<D>]);
}

/// No viscosity (inviscid runs).
pub struct NoViscosity;

impl Operator for NoViscosity {
    const NAME: &'static str = "none";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, _: &Context) -> Self {
        NoViscosity
    }
}

impl<const D: usize> Viscosity<D> for NoViscosity {
    fn acceleration(&mut self, _: &Stencil<'_, D>, _: &[Vector<D>], out: &mut [Vector<D>]) -> f64 {
        out.fill(Vector::<D>::zeros());
        0.0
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
