//! The semi-implicit MPS time step [KO96], stage by stage; CMPS [KG08] swaps only the pressure
//! gradient (stage 9), selected in the case file.

use std::time::Instant;

use rayon::prelude::*;

use crate::setup::case::{Case, OnFailure, PressureGradientKind, ViscosityKind};
use crate::analysis::diagnostics::{self, Diagnostics, EnergyBudget};
use crate::error::{Error, Result};
use crate::setup::geometry;
use crate::model::neighbour::{CellGrid, NeighbourList};
use crate::scheme::operators::stiffness::pressure_courant_step;
use crate::scheme::operators::{
    self, Cmps, Laplacian, Mps, NoViscosity, PpeSource, PressureGradient, StandardSource, Stencil, StrainBased, Viscosity,
};
use crate::model::particles::{Kind, Particles, Vector};
use crate::scheme::ppe::{PressureSolver, SolveParams, SolveReport};
use crate::model::space::Space;
use crate::setup::wavemaker::Wavemaker;
use crate::model::weight::LatticeReference;

/// Lattice reference values of the three radii.
#[derive(Clone, Copy, Debug)]
pub struct References {
    pub number_density: LatticeReference,
    pub gradient: LatticeReference,
    pub laplacian: LatticeReference,
}

/// Per-step scratch arrays, kept between steps so the loop does not allocate.
#[derive(Default)]
struct Scratch<const D: usize> {
    grid: CellGrid<D>,
    neighbours: NeighbourList,
    acceleration: Vec<Vector<D>>,
    n_star: Vec<f64>,
    source: Vec<f64>,
    p_hat: Vec<f64>,
    grad_p: Vec<Vector<D>>,
    velocity_change: Vec<Vector<D>>,
    keep: Vec<bool>,
    /// The pressure field with dummy pressures extrapolated; swapped with the particles'.
    pressure_with_dummies: Vec<f64>,
    /// The particles at the start of the step, to take it again with a smaller Δt.
    start: Particles<D>,
}

/// The bounds beyond which a run has diverged (`[divergence]`, `time.dt_min`), resolved once.
#[derive(Clone, Copy, Debug)]
struct DivergenceBounds {
    /// [m/s]; infinite when the case has no reference speed (no gravity, nothing moving).
    max_speed: f64,
    /// Largest energy one pressure stage may add [J].
    pressure_energy_gain: f64,
    /// [s].
    dt_min: f64,
}

/// One pass of stages 1–10.
struct Attempt {
    report: SolveReport,
    budget: EnergyBudget,
    /// The fluid's mechanical energy at the end of the pass, the mark of the removal stage.
    energy: f64,
    /// The pressure Courant limit of this pass's stiffness pressure [s].
    limit: f64,
}

/// Attempts at one step before its Δt is taken as it is: each takes Δt from the limit of its
/// stiffness pressure, so more than a couple means the pressure is not settling.
const STEP_ATTEMPTS: usize = 8;
/// Fraction of the pressure Courant limit a repeated step takes, so that the limit of its own
/// (slightly different) pressure does not reject it again.
const RETRY_MARGIN: f64 = 0.8;

/// A running simulation: the particles, the method, and the clock.
pub struct Simulation<const D: usize> {
    case: Case,
    pub particles: Particles<D>,
    space: Space<D>,
    l0: f64,
    density: f64,
    kinematic_viscosity: f64,
    gravity: Vector<D>,
    /// mᵢ = ρ l0^d.
    mass: f64,
    references: References,
    pressure_gradient: Box<dyn PressureGradient<D>>,
    viscosity: Box<dyn Viscosity<D>>,
    source: Box<dyn PpeSource>,
    solver: PressureSolver,
    // The clock and counters: with the particles, the state a checkpoint saves (crate::io::checkpoint).
    pub(crate) time: f64,
    pub(crate) step_count: u64,
    pub(crate) removed: usize,
    pub(crate) last: Diagnostics,
    /// P_s of the last step [Pa], whose pressure Courant limit caps the next Δt.
    pub(crate) stiffness_pressure: f64,
    bounds: DivergenceBounds,
    scratch: Scratch<D>,
    /// Each wavemaker with the indices of the particles of its wall. Boundary particles come
    /// first and are never removed, so these indices stay valid.
    wavemakers: Vec<(Wavemaker, Vec<usize>)>,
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
        let m = &case.method;
        let references = References {
            number_density: LatticeReference::on_lattice::<D>(l0, m.radius_number_density * l0),
            gradient: LatticeReference::on_lattice::<D>(l0, m.gradient_radius() * l0),
            laplacian: LatticeReference::on_lattice::<D>(l0, m.radius_laplacian * l0),
        };
        let geometry::Built { mut particles, wall_of } = geometry::build::<D>(case);
        let g = case.fluid.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
        let wavemakers = case
            .wavemaker
            .iter()
            .map(|w| {
                let moving = (0..wall_of.len()).filter(|&i| wall_of[i] == w.wall).collect();
                (Wavemaker::from_case(w, g), moving)
            })
            .collect();
        let keep: Vec<bool> = particles.position.iter_mut().map(|x| space.wrap(x)).collect();
        let outside = keep.iter().filter(|k| !**k).count();
        if outside > 0 {
            let first = keep.iter().position(|k| !*k).unwrap_or(0);
            return Err(Error::case(
                "domain",
                format!("{outside} initial particles (walls included) lie outside the domain box, e.g. at {:?}", particles.position[first].as_slice()),
            ));
        }
        if particles.fluid_count() == 0 {
            return Err(Error::case("fluid.region", "the regions hold no fluid particle (all behind walls or empty)"));
        }
        let pressure_gradient: Box<dyn PressureGradient<D>> = match m.pressure_gradient {
            PressureGradientKind::Mps => Box::new(Mps),
            PressureGradientKind::Cmps => Box::new(Cmps { reference: m.cmps_reference }),
        };
        let viscosity: Box<dyn Viscosity<D>> = match m.viscosity {
            ViscosityKind::Laplacian => Box::new(Laplacian),
            ViscosityKind::StrainBased => Box::new(StrainBased::new::<D>(l0, &references.laplacian, m.strain_based_normalisation)),
            ViscosityKind::None => Box::new(NoViscosity),
        };
        let mut simulation = Self {
            case: case.clone(),
            space,
            l0,
            density: case.fluid.density,
            kinematic_viscosity: case.fluid.kinematic_viscosity,
            gravity: vector(&case.fluid.gravity),
            mass: case.fluid.density * l0.powi(D as i32),
            references,
            pressure_gradient,
            viscosity,
            source: Box::new(StandardSource { relaxation: m.source_relaxation }),
            solver: PressureSolver::default(),
            time: 0.0,
            step_count: 0,
            removed: 0,
            last: Diagnostics::default(),
            stiffness_pressure: 0.0,
            bounds: divergence_bounds(case, &particles, g),
            scratch: Scratch::default(),
            particles: Particles::default(),
            wavemakers,
        };
        particles.number_density = simulation.number_density_of(&particles);
        simulation.particles = particles;
        simulation.last = simulation.measure(0.0, SolveReport::default(), 0.0);
        Ok(simulation)
    }

    fn number_density_of(&mut self, particles: &Particles<D>) -> Vec<f64> {
        let s = &mut self.scratch;
        let cutoff = self.case.largest_radius();
        s.grid.rebuild(&particles.position, &self.space, cutoff);
        s.neighbours.rebuild(&particles.position, &self.space, &s.grid, cutoff);
        let stencil = Stencil { position: &particles.position, kind: &particles.kind, neighbours: &s.neighbours, space: &self.space };
        let mut n = vec![0.0; particles.len()];
        operators::number_density(&stencil, self.references.number_density.r_e, &mut n);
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
        &self.references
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
    /// Diagnostics of the last step (or of the initial state).
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.last
    }

    /// The next time step: Courant, pressure Courant (of the last step's stiffness pressure),
    /// diffusion and `dt_max` limits, clipped to end at `time.end`.
    fn time_step(&self) -> Result<f64> {
        let t = &self.case.time;
        // Every particle that moves counts, walls too (a wavemaker must not jump a spacing).
        let (max_speed, particle) = diagnostics::max_speed(&self.particles, |_| true);
        let mut dt = t.dt_max;
        if max_speed > 0.0 {
            dt = dt.min(t.courant * self.l0 / max_speed);
        }
        dt = dt.min(pressure_courant_step(t.pressure_courant, self.l0, self.density, self.stiffness_pressure));
        if self.case.method.viscosity != ViscosityKind::None && self.kinematic_viscosity > 0.0 {
            dt = dt.min(t.diffusion_number * self.l0 * self.l0 / self.kinematic_viscosity);
        }
        self.check_time_step(dt, max_speed, particle)?;
        let remaining = t.end - self.time;
        if remaining > 0.0 && remaining < dt * (1.0 + 1e-9) {
            dt = remaining;
        }
        Ok(dt)
    }

    fn check_time_step(&self, dt: f64, max_speed: f64, particle: usize) -> Result<()> {
        if dt < self.bounds.dt_min {
            return Err(Error::TimeStepTooSmall { step: self.step_count, time: self.time, dt, max_speed, particle });
        }
        Ok(())
    }

    /// Advances one time step (on a thread of the solver's pool, see [`crate::scheme::pool`]); returns
    /// its diagnostics.
    pub fn step(&mut self) -> Result<&Diagnostics> {
        crate::scheme::pool::install(|| self.step_on_pool())
    }

    /// The step, taken again from its start with a smaller Δt while its solve breaks the
    /// pressure Courant limit ([`operators::stiffness`]); then the divergence checks.
    fn step_on_pool(&mut self) -> Result<&Diagnostics> {
        let started = Instant::now();
        let mut dt = self.time_step()?;
        self.scratch.start.clone_from(&self.particles);
        for count in 1..=STEP_ATTEMPTS {
            let mut attempt = self.advance(dt)?;
            if attempt.limit >= dt || count == STEP_ATTEMPTS {
                self.finish_step(dt, &mut attempt)?;
                self.last = self.measure(dt, attempt.report, started.elapsed().as_secs_f64());
                self.last.energy_budget = attempt.budget;
                self.check_divergence()?;
                return Ok(&self.last);
            }
            std::mem::swap(&mut self.particles, &mut self.scratch.start);
            self.scratch.start.clone_from(&self.particles);
            dt = RETRY_MARGIN * attempt.limit;
            let (max_speed, particle) = diagnostics::max_speed(&self.particles, |_| true);
            self.check_time_step(dt, max_speed, particle)?;
        }
        unreachable!("the last attempt is always taken")
    }

    /// Stages 1–10 over Δt.
    fn advance(&mut self, dt: f64) -> Result<Attempt> {
        let n = self.particles.len();
        let cutoff = self.case.largest_radius();
        let potential_gravity = self.potential_gravity();
        let Self { particles: p, scratch: s, space, references, .. } = self;
        s.acceleration.resize(n, Vector::<D>::zeros());
        s.velocity_change.resize(n, Vector::<D>::zeros());
        // The fluid's mechanical energy, marked after each stage for the energy budget.
        let (mass, gravity) = (self.mass, self.gravity);
        let energy = |p: &Particles<D>| diagnostics::mechanical_energy(p, mass, &potential_gravity);
        let mut budget = EnergyBudget::default();
        let mut mark = energy(p);

        // 1. Neighbours at rⁿ.
        s.grid.rebuild(&p.position, space, cutoff);
        s.neighbours.rebuild(&p.position, space, &s.grid, cutoff);
        // 2. Explicit terms: a = g + ν⟨∇²u⟩ (eq 4).
        {
            let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space };
            self.viscosity.acceleration(&stencil, &p.velocity, self.kinematic_viscosity, &references.laplacian, &mut s.acceleration);
        }
        // Wavemakers: the wall velocity that carries the paddle exactly to ξ(t + Δt).
        for (wavemaker, moving) in &self.wavemakers {
            let speed = wavemaker.displacement(self.time, self.time + dt) / dt;
            for &i in moving {
                p.velocity[i] = Vector::<D>::zeros();
                p.velocity[i][0] = speed;
            }
        }
        // 3. Predictor: u* = uⁿ + aΔt, r* = rⁿ + u*Δt (walls move with their own velocity).
        p.velocity.par_iter_mut().zip(s.acceleration.par_iter()).zip(p.kind.par_iter()).for_each(|((u, a), kind)| {
            if *kind == Kind::Fluid {
                *u += (a + gravity) * dt;
            }
        });
        p.position.par_iter_mut().zip(p.velocity.par_iter()).for_each(|(x, u)| *x += u * dt);
        budget.explicit = since(&mut mark, energy(p));
        // 4. Collision guard on the predicted state (pairwise symmetric).
        let m = &self.case.method;
        if m.collision_distance > 0.0 {
            let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space };
            collision_guard(&stencil, &p.velocity, m.collision_distance * self.l0, m.collision_restitution, &mut s.velocity_change);
            for i in 0..n {
                p.velocity[i] += s.velocity_change[i];
                p.position[i] += s.velocity_change[i] * dt;
            }
        }
        budget.collision = since(&mut mark, energy(p));
        for x in p.position.iter_mut() {
            space.wrap(x);
        }
        // 5. Number density n* at r*.
        s.grid.rebuild(&p.position, space, cutoff);
        s.neighbours.rebuild(&p.position, space, &s.grid, cutoff);
        let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space };
        s.n_star.resize(n, 0.0);
        operators::number_density(&stencil, references.number_density.r_e, &mut s.n_star);
        // 6. Free surface: n* < β n0 (Dirichlet p = 0).
        let n0 = references.number_density.n0;
        let beta = m.surface_threshold;
        for i in 0..n {
            p.free_surface[i] = p.kind[i] != Kind::Dummy && s.n_star[i] < beta * n0;
        }
        p.number_density.copy_from_slice(&s.n_star);
        // 7–8. PPE: −⟨∇²p⟩ = γ(ρ/Δt²)(n* − n0)/n0, solved by preconditioned CG from the last p.
        s.source.resize(n, 0.0);
        self.source.source(&s.n_star, n0, self.density, dt, &mut s.source);
        let solve = SolveParams {
            tolerance: self.case.solver.tolerance,
            absolute_tolerance: self.case.solver.absolute_tolerance,
            max_iterations: self.case.solver.max_iterations,
            preconditioner: self.case.solver.preconditioner,
        };
        let compressibility_term = self.density * m.compressibility / (dt * dt);
        let report = self.solver.solve(&stencil, &p.free_surface, &s.source, &references.laplacian, compressibility_term, &solve, &mut p.pressure);
        if !report.converged && (self.case.solver.on_failure == OnFailure::Fail || !report.residual.is_finite()) {
            return Err(Error::PpeNotConverged { step: self.step_count + 1, time: self.time + dt, iterations: report.iterations, residual: report.residual });
        }
        if m.clamp_negative_pressure {
            p.pressure.iter_mut().for_each(|x| *x = x.max(0.0));
        }
        s.pressure_with_dummies.resize(n, 0.0);
        operators::extrapolate_dummy_pressure(&stencil, self.density, &self.gravity, &p.pressure, &mut s.pressure_with_dummies);
        std::mem::swap(&mut p.pressure, &mut s.pressure_with_dummies);
        // 9. Pressure gradient at r* with p̂ (eq 7): MPS eq 6 or CMPS eq 25.
        s.p_hat.resize(n, 0.0);
        s.grad_p.resize(n, Vector::<D>::zeros());
        operators::minimum_pressure(&stencil, &p.pressure, references.gradient.r_e, &mut s.p_hat);
        self.stiffness_pressure = self.pressure_gradient.stiffness_pressure(&stencil, &p.pressure, &s.p_hat);
        let limit = pressure_courant_step(self.case.time.pressure_courant, self.l0, self.density, self.stiffness_pressure);
        self.pressure_gradient.gradient(&stencil, &p.pressure, &s.p_hat, &references.gradient, &mut s.grad_p);
        // 10. Corrector: uⁿ⁺¹ = u* − (Δt/ρ)⟨∇p⟩, rⁿ⁺¹ = r* − (Δt²/ρ)⟨∇p⟩.
        let scale = dt / self.density;
        p.velocity.par_iter_mut().zip(p.position.par_iter_mut()).zip(s.grad_p.par_iter()).for_each(|((u, x), g)| {
            *u -= g * scale;
            *x -= g * (scale * dt);
        });
        budget.pressure = since(&mut mark, energy(p));
        Ok(Attempt { report, budget, energy: mark, limit })
    }

    /// Stage 11 of an accepted step: the clock advances, particles that left the domain are
    /// removed, and non-finite values stop the run.
    fn finish_step(&mut self, dt: f64, attempt: &mut Attempt) -> Result<()> {
        let n = self.particles.len();
        let potential_gravity = self.potential_gravity();
        let (mass, space) = (self.mass, &self.space);
        let p = &mut self.particles;
        let s = &mut self.scratch;
        self.time += dt;
        self.step_count += 1;
        for i in 0..n {
            if p.kind[i] == Kind::Fluid && !(p.velocity[i].iter().all(|v| v.is_finite()) && p.pressure[i].is_finite()) {
                let quantity = if p.pressure[i].is_finite() { "velocity" } else { "pressure" };
                return Err(Error::NonFinite { step: self.step_count, time: self.time, particle: i, quantity });
            }
        }
        s.keep.clear();
        s.keep.extend(p.position.iter_mut().map(|x| space.wrap(x)));
        let leaving = s.keep.iter().filter(|k| !**k).count();
        if let Some(i) = (0..n).find(|&i| !s.keep[i] && p.kind[i] != Kind::Fluid) {
            return Err(Error::case(
                "domain",
                format!("{:?} particle {i} left the domain at step {} (t = {:.6e} s): the domain must contain the walls' motion", p.kind[i], self.step_count, self.time),
            ));
        }
        if leaving > 0 {
            p.retain(&s.keep);
            self.removed += leaving;
            if p.fluid_count() == 0 {
                return Err(Error::NoFluidLeft { step: self.step_count, time: self.time });
            }
            attempt.budget.removed = since(&mut attempt.energy, diagnostics::mechanical_energy(p, mass, &potential_gravity));
        }
        Ok(())
    }

    /// Stops a run whose state has clearly diverged ([`DivergenceBounds`]).
    fn check_divergence(&self) -> Result<()> {
        let (speed, i) = diagnostics::max_speed(&self.particles, |kind| kind == Kind::Fluid);
        let gain = self.last.energy_budget.pressure;
        let what = if speed > self.bounds.max_speed {
            format!("speed {speed:.3e} m/s exceeds divergence.max_speed = {:.3e} m/s", self.bounds.max_speed)
        } else if gain > self.bounds.pressure_energy_gain {
            format!(
                "the pressure stage added {gain:.3e} J to the fluid, more than divergence.pressure_energy_gain allows ({:.3e} J); fastest particle {speed:.3e} m/s",
                self.bounds.pressure_energy_gain
            )
        } else {
            return Ok(());
        };
        Err(Error::Diverged { step: self.step_count, time: self.time, particle: i, position: self.particles.position[i].iter().copied().collect(), what })
    }

    fn measure(&self, dt: f64, report: SolveReport, wall_seconds: f64) -> Diagnostics {
        let (momentum, angular_momentum, kinetic_energy) = diagnostics::momentum(&self.particles, self.mass);
        Diagnostics {
            step: self.step_count,
            time: self.time,
            dt,
            fluid_particles: self.particles.fluid_count(),
            removed_particles: self.removed,
            momentum,
            angular_momentum,
            kinetic_energy,
            potential_energy: diagnostics::potential_energy(&self.particles, self.mass, &self.potential_gravity()),
            energy_budget: EnergyBudget::default(),
            max_speed: diagnostics::max_speed(&self.particles, |kind| kind == Kind::Fluid).0,
            surface_particles: (0..self.particles.len())
                .filter(|&i| self.particles.kind[i] == Kind::Fluid && self.particles.free_surface[i])
                .count(),
            cg_iterations: report.iterations,
            cg_residual: report.residual,
            wall_seconds,
        }
    }

    /// Runs until `time.end` (or `until`, if earlier), calling `each` after every step.
    pub fn run_until(&mut self, until: f64, mut each: impl FnMut(&Self) -> Result<()>) -> Result<()> {
        let end = until.min(self.case.time.end);
        while self.time < end * (1.0 - 1e-12) {
            self.step()?;
            each(self)?;
        }
        Ok(())
    }
}

/// The bounds of `[divergence]` and the default `time.dt_min`, from the case and its initial
/// particles: U = max(√(2|g|L), the fastest initial speed of any particle), L the largest
/// extent of the domain box. A wavemaker's paddle, at most √(g(h0 + H0)), stays below √(2|g|L).
/// `g` is |g| [m/s²].
fn divergence_bounds<const D: usize>(case: &Case, particles: &Particles<D>, g: f64) -> DivergenceBounds {
    let d = &case.divergence;
    let extent = case.domain.min.iter().zip(&case.domain.max).map(|(a, b)| b - a).fold(0.0, f64::max);
    let u = (2.0 * g * extent).sqrt().max(diagnostics::max_speed(particles, |_| true).0);
    let max_speed = d.max_speed.unwrap_or(if u > 0.0 { d.speed_factor * u } else { f64::INFINITY });
    let fluid_mass = particles.fluid_count() as f64 * case.fluid.density * case.particles.spacing.powi(D as i32);
    let pressure_energy_gain = if u > 0.0 { d.pressure_energy_gain * 0.5 * fluid_mass * u * u } else { f64::INFINITY };
    let dt_min = case.time.dt_min.unwrap_or((case.time.courant * case.particles.spacing / max_speed).min(DT_MIN_OF_DT_MAX * case.time.dt_max));
    DivergenceBounds { max_speed, pressure_energy_gain, dt_min }
}

/// The default `time.dt_min` is at most this fraction of `dt_max`: slow flows (a Couette lid at
/// 5 mm/s, a weakly driven Poiseuille channel) have a speed bound whose Courant step exceeds
/// their diffusion-limited Δt.
const DT_MIN_OF_DT_MAX: f64 = 1e-3;

/// The change of `mark` to `now`, which becomes the new mark.
fn since(mark: &mut f64, now: f64) -> f64 {
    let change = now - *mark;
    *mark = now;
    change
}

/// The collision guard: fluid pairs approaching closer than `distance` exchange the impulse of
/// an inelastic collision (restitution e) along their line; equal masses, so the change of i
/// is the exact negative of that of j and momentum is kept. Against wall and dummy particles
/// (infinite mass, moving with the wall) the fluid particle alone rebounds.
pub fn collision_guard<const D: usize>(
    stencil: &Stencil<'_, D>,
    velocity: &[Vector<D>],
    distance: f64,
    restitution: f64,
    out: &mut [Vector<D>],
) {
    let d2 = distance * distance;
    out.par_iter_mut().enumerate().for_each(|(i, du)| {
        *du = Vector::<D>::zeros();
        if stencil.kind[i] != Kind::Fluid {
            return;
        }
        for &j in stencil.neighbours.of(i) {
            let r_ij = stencil.r_ij(i, j);
            let r2 = r_ij.norm_squared();
            if r2 >= d2 || r2 == 0.0 {
                continue;
            }
            let e_ij = r_ij / r2.sqrt();
            let approach = (velocity[j] - velocity[i]).dot(&e_ij);
            if approach >= 0.0 {
                continue;
            }
            let share = if stencil.kind[j] == Kind::Fluid { 0.5 } else { 1.0 };
            *du += e_ij * ((1.0 + restitution) * share * approach);
        }
    });
}
