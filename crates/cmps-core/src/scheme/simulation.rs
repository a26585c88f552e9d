//! A running simulation: the particles, the scheme that moves them, and the clock.

use crate::analysis::diagnostics::{self, Diagnostics, EnergyBudget};
use crate::error::{Error, Result};
use crate::io::ExtraArray;
use crate::model::fields::Element;
use crate::model::neighbour::{CellGrid, NeighbourList};
use crate::model::particles::{Kind, Particles, Vector};
use crate::model::space::Space;
use crate::scheme::divergence::DivergenceBounds;
use crate::scheme::operators::{self, References, Stencil};
use crate::scheme::partners::{Alone, Partners};
use crate::scheme::ppe::{PressureSolver, SolveReport};
use crate::scheme::Scheme;
use crate::setup::case::Case;
use crate::setup::geometry;
use crate::setup::solids::Solids;
use crate::setup::wavemaker::Wavemaker;

/// Per-step scratch arrays, kept between steps so the loop does not allocate.
#[derive(Default)]
pub(super) struct Scratch<const D: usize> {
    pub grid: CellGrid<D>,
    pub neighbours: NeighbourList,
    pub acceleration: Vec<Vector<D>>,
    pub n_star: Vec<f64>,
    pub source: Vec<f64>,
    pub grad_p: Vec<Vector<D>>,
    /// The velocity change of the collision stage, then of shifting.
    pub velocity_change: Vec<Vector<D>>,
    /// δr of shifting.
    pub shift: Vec<Vector<D>>,
    pub keep: Vec<bool>,
    /// The pressure field with dummy pressures extrapolated; swapped with the particles'.
    pub pressure_with_dummies: Vec<f64>,
    /// The particles at the start of the step, to take it again with a smaller Δt.
    pub start: Particles<D>,
}

/// A running simulation: the particles, the scheme, and the clock.
pub struct Simulation<const D: usize> {
    /// The case it was built from, for the outputs (the step reads only `scheme`).
    case: Case,
    pub particles: Particles<D>,
    pub(super) scheme: Scheme<D>,
    pub(super) space: Space<D>,
    pub(super) l0: f64,
    pub(super) density: f64,
    pub(super) gravity: Vector<D>,
    /// mᵢ = ρ l0^d.
    pub(super) mass: f64,
    pub(super) solver: PressureSolver,
    // The clock and counters: with the particles, the state a checkpoint saves (crate::io::checkpoint).
    pub(crate) time: f64,
    pub(crate) step_count: u64,
    pub(crate) removed: usize,
    pub(crate) last: Diagnostics,
    /// P_s of the last step [Pa], whose pressure Courant limit caps the next Δt.
    pub(crate) stiffness_pressure: f64,
    pub(super) bounds: DivergenceBounds,
    pub(super) scratch: Scratch<D>,
    /// Each wavemaker with the indices of the particles of its wall. Boundary particles come
    /// first and are never removed, so these indices stay valid.
    pub(super) wavemakers: Vec<(Wavemaker, Vec<usize>)>,
    /// The resting tanks and boxes, whose insides no fluid particle may stay in.
    pub(super) solids: Solids<D>,
}

impl<const D: usize> Simulation<D> {
    /// Builds the initial particles of a case. The case must be of dimension `D`.
    pub fn new(case: &Case) -> Result<Self> {
        case.check()?;
        if case.domain.dimension != D {
            return Err(Error::case("domain.dimension", format!("is {}, but this simulation is {D}D", case.domain.dimension)));
        }
        let l0 = case.particles.spacing;
        let vector = |v: &[f64]| Vector::<D>::from_fn(|k, _| v.get(k).copied().unwrap_or(0.0));
        let mut periodic = [false; D];
        for axis in &case.domain.periodic {
            periodic[axis.index()] = true;
        }
        let space = Space::new(vector(&case.domain.min), vector(&case.domain.max), periodic);
        let scheme = Scheme::new(case)?;
        let geometry::Built { mut particles, wall_of } = geometry::initial_particles::<D>(case, &space)?;
        let g = case.fluid.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
        let wavemakers = case
            .wavemaker
            .iter()
            .map(|w| {
                let moving = (0..wall_of.len()).filter(|&i| wall_of[i] == w.wall).collect();
                (Wavemaker::from_case(w, g), moving)
            })
            .collect();
        let mut simulation = Self {
            case: case.clone(),
            space,
            l0,
            density: case.fluid.density,
            gravity: vector(&case.fluid.gravity),
            mass: case.fluid.density * l0.powi(D as i32),
            scheme,
            solver: PressureSolver::default(),
            time: 0.0,
            step_count: 0,
            removed: 0,
            last: Diagnostics::default(),
            stiffness_pressure: 0.0,
            bounds: DivergenceBounds::new(case, &particles, g),
            scratch: Scratch::default(),
            particles: Particles::default(),
            wavemakers,
            solids: Solids::of(case),
        };
        particles.number_density = simulation.number_density_of(&particles);
        simulation.particles = particles;
        simulation.last = simulation.measure(0.0, SolveReport::default(), 0.0, &Alone);
        Ok(simulation)
    }

    fn number_density_of(&mut self, particles: &Particles<D>) -> Vec<f64> {
        let s = &mut self.scratch;
        let cutoff = self.scheme.cutoff;
        s.grid.rebuild(&particles.position, &self.space, cutoff);
        s.neighbours.rebuild(&particles.position, &self.space, &s.grid, cutoff);
        let stencil = Stencil { position: &particles.position, kind: &particles.kind, neighbours: &s.neighbours, space: &self.space, owned: None };
        let mut n = vec![0.0; particles.len()];
        operators::number_density(&stencil, self.scheme.references.number_density.r_e, &mut n);
        n
    }

    pub fn case(&self) -> &Case {
        &self.case
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn step_count(&self) -> u64 {
        self.step_count
    }
    pub fn references(&self) -> &References {
        &self.scheme.references
    }
    pub fn mass(&self) -> f64 {
        self.mass
    }
    /// The gravity of the potential energy: its components along the bounded axes. Along a
    /// periodic axis a particle that wraps would make the potential jump; there the body force's
    /// work is kinetic energy gained in the predictor (a driven periodic channel).
    pub fn potential_gravity(&self) -> Vector<D> {
        Vector::<D>::from_fn(|k, _| if self.space.periodic[k] { 0.0 } else { self.gravity[k] })
    }
    pub fn space(&self) -> &Space<D> {
        &self.space
    }
    /// The neighbour radius of the scheme: the largest r_e of its operators.
    pub fn cutoff(&self) -> f64 {
        self.scheme.cutoff
    }
    /// The initial particle spacing l0.
    pub fn spacing(&self) -> f64 {
        self.l0
    }

    /// The particles of each wavemaker's wall, by index.
    #[cfg(feature = "mpi")]
    pub(crate) fn wavemaker_particles(&self) -> Vec<Vec<usize>> {
        self.wavemakers.iter().map(|(_, moving)| moving.clone()).collect()
    }

    /// Replaces the particles by `particles`, among which `moving[w]` are the particles of
    /// wavemaker w's wall: a rank's particles and halo of a run on several
    /// ([`crate::parallel::distributed`]).
    #[cfg(feature = "mpi")]
    pub(crate) fn replace_particles(&mut self, particles: Particles<D>, moving: Vec<Vec<usize>>) {
        assert_eq!(moving.len(), self.wavemakers.len(), "one list per wavemaker");
        self.particles = particles;
        for ((_, indices), now) in self.wavemakers.iter_mut().zip(moving) {
            *indices = now;
        }
    }
    /// Diagnostics of the last step (or of the initial state).
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.last
    }

    /// The frames' extra arrays: those the scheme's operators publish, with
    /// `output.operator_arrays` (none otherwise).
    pub fn extra_arrays(&self) -> Vec<ExtraArray> {
        self.operator_arrays().into_iter().map(|(name, _)| ExtraArray::new(name, Element::Scalar)).collect()
    }

    /// The values of [`Self::extra_arrays`] for a frame of the current state: NaN where an
    /// operator's array does not describe these particles (before its first evaluation, or
    /// after the step removed particles, which it evaluated before the removal).
    pub fn extra_values(&self) -> Vec<(&'static str, Vec<f64>)> {
        let n = self.particles.len();
        self.operator_arrays()
            .into_iter()
            .map(|(name, values)| (name, if values.len() == n { values.to_vec() } else { vec![f64::NAN; n] }))
            .collect()
    }

    fn operator_arrays(&self) -> Vec<(&'static str, &[f64])> {
        if self.case.output.operator_arrays { self.scheme.pressure_gradient.published() } else { Vec::new() }
    }

    /// The diagnostics of the current state over every rank (`partners`, [`Alone`] on one
    /// process): sums over the particles each rank owns, the largest speed over all.
    pub(super) fn measure(&self, dt: f64, report: SolveReport, wall_seconds: f64, partners: &impl Partners<D>) -> Diagnostics {
        let own = partners.owned_particles(&self.particles);
        let (mut momentum, mut angular_momentum, kinetic_energy) = diagnostics::momentum(&own, self.mass);
        partners.sum_all(&mut momentum);
        partners.sum_all(&mut angular_momentum);
        let surface = (0..own.len()).filter(|&i| own.kind[i] == Kind::Fluid && own.free_surface[i]).count();
        Diagnostics {
            step: self.step_count,
            time: self.time,
            dt,
            fluid_particles: partners.count(own.fluid_count()),
            removed_particles: self.removed,
            momentum,
            angular_momentum,
            kinetic_energy: partners.sum(kinetic_energy),
            potential_energy: partners.sum(diagnostics::potential_energy(&own, self.mass, &self.potential_gravity())),
            energy_budget: EnergyBudget::default(),
            max_speed: partners.max(diagnostics::max_speed(&own, |kind| kind == Kind::Fluid).0),
            surface_particles: partners.count(surface),
            cg_iterations: report.iterations,
            cg_residual: report.residual,
            wall_seconds: partners.max(wall_seconds),
        }
    }

    /// Runs until `time.end` (or `until`, if earlier), calling `each` after every step.
    pub fn run_until(&mut self, until: f64, mut each: impl FnMut(&Self) -> Result<()>) -> Result<()> {
        let end = until.min(self.scheme.time.end);
        while self.time < end * (1.0 - 1e-12) {
            self.step()?;
            each(self)?;
        }
        Ok(())
    }
}
