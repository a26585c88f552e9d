//! The numerical scheme: the operators a case chose, resolved once ([`Scheme`]), the simulation
//! that owns the particles ([`simulation`]) and its time step ([`step`]), the pressure Poisson
//! solve ([`ppe`]) and the thread pool the step runs on ([`pool`]).

pub mod any;
pub mod divergence;
pub mod operators;
pub mod partners;
pub mod pool;
pub mod ppe;
pub mod registry;
pub mod simulation;
pub mod step;

pub use simulation::Simulation;

use crate::error::{Error, Result};
use crate::setup::case::{Case, OnFailure, Time};
use operators::{Collision, Context, PpeSource, PressureGradient, References, Shifting, Viscosity};
use ppe::SolveParams;
use registry::Entry;

use crate::model::weight::{LaplacianWeight, LatticeReference};

/// What the time step reads, resolved once from the case: the operator of each stage, the PPE's
/// settings and the time-step control.
pub struct Scheme<const D: usize> {
    /// The lattice references of the three radii.
    pub references: References,
    /// The Laplacian's pair coefficient (`method.laplacian`), of the PPE and the viscosity.
    pub laplacian: LaplacianWeight,
    /// The neighbour search radius [m]: the largest radius any stage reads.
    pub cutoff: f64,
    pub pressure_gradient: Box<dyn PressureGradient<D>>,
    pub viscosity: Box<dyn Viscosity<D>>,
    pub source: Box<dyn PpeSource<D>>,
    /// `None` when the chosen stage changes nothing (no collision, a guard at distance 0).
    pub collision: Option<Box<dyn Collision<D>>>,
    /// `None` for no shifting.
    pub shifting: Option<Box<dyn Shifting<D>>>,
    /// β of the free-surface test n* < β n0.
    pub surface_threshold: f64,
    /// ρα/Δt² is added to the PPE diagonal; this is α [1/Pa].
    pub compressibility: f64,
    pub clamp_negative_pressure: bool,
    pub solve: SolveParams,
    pub on_failure: OnFailure,
    pub time: Time,
}

impl<const D: usize> Scheme<D> {
    /// The scheme of a case whose values have been checked ([`Case::check`]).
    pub fn new(case: &Case) -> Result<Self> {
        let (m, l0) = (&case.method, case.particles.spacing);
        let references = References {
            number_density: LatticeReference::on_lattice::<D>(l0, m.radius_number_density * l0),
            gradient: LatticeReference::on_lattice::<D>(l0, m.gradient_radius() * l0),
            laplacian: LatticeReference::on_lattice::<D>(l0, m.radius_laplacian * l0),
        };
        let laplacian = LaplacianWeight::on_lattice::<D>(m.laplacian, l0, &references.laplacian);
        let context = Context { l0, references, laplacian, density: case.fluid.density, kinematic_viscosity: case.fluid.kinematic_viscosity, wall_repulsion: m.wall_repulsion };
        fn chosen<'a, T: ?Sized>(entries: &'a [Entry<T>], key: &str, name: &str) -> Result<&'a Entry<T>> {
            registry::find(entries, name).ok_or_else(|| Error::case(format!("method.{key}"), format!("unknown variant `{name}`")))
        }
        let p = &m.parameters;
        let pressure_gradient = chosen(&registry::pressure_gradients::<D>(), "pressure_gradient", &m.pressure_gradient)?.build(p, &context);
        let viscosity = chosen(&registry::viscosities::<D>(), "viscosity", &m.viscosity)?.build(p, &context);
        let source = chosen(&registry::sources::<D>(), "source", &m.source)?.build(p, &context);
        let collision = Some(chosen(&registry::collisions::<D>(), "collision", &m.collision)?.build(p, &context)).filter(|c| c.is_active());
        let shifting = Some(chosen(&registry::shiftings::<D>(), "shifting", &m.shifting)?.build(p, &context)).filter(|s| s.is_active());
        let cutoff = [references.number_density.r_e, pressure_gradient.radius(), references.laplacian.r_e, source.radius()]
            .into_iter()
            .fold(0.0, f64::max);
        let s = &case.solver;
        Ok(Self {
            references,
            laplacian,
            cutoff,
            pressure_gradient,
            viscosity,
            source,
            collision,
            shifting,
            surface_threshold: m.surface_threshold,
            compressibility: m.compressibility,
            clamp_negative_pressure: m.clamp_negative_pressure,
            solve: SolveParams {
                tolerance: s.tolerance,
                absolute_tolerance: s.absolute_tolerance,
                max_iterations: s.max_iterations,
                preconditioner: s.preconditioner,
            },
            on_failure: s.on_failure,
            time: case.time.clone(),
        })
    }
}
