//! The semi-implicit MPS time step [KO96], stage by stage, each stage calling the operator the
//! case chose ([`super::Scheme`]); CMPS [KG08] swaps the pressure gradient (stage 9).

use std::time::Instant;

use rayon::prelude::*;

use super::operators::stiffness::pressure_courant_step;
use super::operators::{self, ShiftInput, SourceInput, Stencil};
use super::partners::{Alone, Partners};
use super::ppe::{Ppe, SolveReport};
use super::Simulation;
use crate::analysis::diagnostics::{self, Diagnostics, EnergyBudget};
use crate::error::{Error, Result};
use crate::model::particles::{Kind, Particles, Vector};
use crate::setup::case::OnFailure;

/// One pass of stages 1–11.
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

impl<const D: usize> Simulation<D> {
    /// The next time step: Courant, pressure Courant (of the last step's stiffness pressure),
    /// diffusion (of `nu`, the viscosity the explicit terms applied) and `dt_max` limits,
    /// clipped to end at `time.end`.
    fn time_step(&self, nu: f64, partners: &impl Partners<D>) -> Result<f64> {
        let t = &self.scheme.time;
        // Every particle that moves counts, walls too (a wavemaker must not jump a spacing).
        // Halo copies are copies of other ranks' particles, so a maximum may count them.
        let (local_speed, particle) = diagnostics::max_speed(&self.particles, |_| true);
        let max_speed = partners.max(local_speed);
        let mut dt = t.dt_max;
        if max_speed > 0.0 {
            dt = dt.min(t.courant * self.l0 / max_speed);
        }
        dt = dt.min(pressure_courant_step(t.pressure_courant, self.l0, self.density, self.stiffness_pressure));
        if nu > 0.0 {
            dt = dt.min(t.diffusion_number * self.l0 * self.l0 / nu);
        }
        self.check_time_step(dt, max_speed, particle)?;
        Ok(approach_end(dt, t.end - self.time))
    }

    fn check_time_step(&self, dt: f64, max_speed: f64, particle: usize) -> Result<()> {
        if dt < self.bounds.dt_min {
            return Err(Error::TimeStepTooSmall { step: self.step_count, time: self.time, dt, max_speed, particle });
        }
        Ok(())
    }

    /// Advances one time step (on a thread of the solver's pool, see [`crate::scheme::pool`]);
    /// returns its diagnostics.
    pub fn step(&mut self) -> Result<&Diagnostics> {
        crate::scheme::pool::install(|| self.step_with(&mut Alone))
    }

    /// The step among `partners`, the other ranks of a run on several
    /// ([`crate::scheme::partners`]), on the calling thread (MPI is called from it); taken
    /// again from its start with a smaller Δt while its solve breaks the pressure Courant limit
    /// ([`operators::stiffness`]); then the divergence checks.
    pub fn step_with(&mut self, partners: &mut impl Partners<D>) -> Result<&Diagnostics> {
        let started = Instant::now();
        // Stages 1–2 come before Δt, whose diffusion limit needs the state's eddy viscosity.
        let nu = partners.max(self.explicit_terms(partners.owned()));
        let mut dt = self.time_step(nu, partners)?;
        self.scratch.start.clone_from(&self.particles);
        for count in 1..=STEP_ATTEMPTS {
            let mut attempt = self.advance(dt, partners)?;
            if attempt.limit >= dt || count == STEP_ATTEMPTS {
                self.finish_step(dt, &mut attempt, partners)?;
                self.last = self.measure(dt, attempt.report, started.elapsed().as_secs_f64(), partners);
                self.last.energy_budget = attempt.budget;
                self.bounds.check(&self.particles, self.last.energy_budget.pressure, self.step_count, self.time)?;
                return Ok(&self.last);
            }
            std::mem::swap(&mut self.particles, &mut self.scratch.start);
            self.scratch.start.clone_from(&self.particles);
            // The explicit terms of rⁿ, uⁿ stand; the collision stage reads the neighbours at rⁿ.
            self.neighbours_at_start();
            dt = RETRY_MARGIN * attempt.limit;
            let (max_speed, particle) = diagnostics::max_speed(&self.particles, |_| true);
            self.check_time_step(dt, partners.max(max_speed), particle)?;
        }
        unreachable!("the last attempt is always taken")
    }

    /// Stage 1, the neighbours at rⁿ.
    fn neighbours_at_start(&mut self) {
        let Self { particles: p, scratch: s, space, scheme, .. } = self;
        s.grid.rebuild(&p.position, space, scheme.cutoff);
        s.neighbours.rebuild(&p.position, space, &s.grid, scheme.cutoff);
    }

    /// Stages 1–2: the neighbours at rⁿ and the viscous acceleration ν⟨∇²u⟩ (eq 4, or eqs 27–30
    /// with the SPS eddy viscosity); returns the largest viscosity applied, which limits Δt.
    fn explicit_terms(&mut self, owned: Option<&[bool]>) -> f64 {
        self.neighbours_at_start();
        let Self { particles: p, scratch: s, space, scheme, .. } = self;
        s.acceleration.resize(p.len(), Vector::<D>::zeros());
        let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned };
        scheme.viscosity.acceleration(&stencil, &p.velocity, &mut s.acceleration)
    }

    /// Stages 3–11 over Δt, from the explicit terms and the neighbours at rⁿ.
    /// Every stage that a later stage reads at neighbours ends with `partners.refresh`: the halo
    /// copies take their owners' values (nothing on one process).
    fn advance(&mut self, dt: f64, partners: &impl Partners<D>) -> Result<Attempt> {
        let n = self.particles.len();
        let potential_gravity = self.potential_gravity();
        let Self { particles: p, scratch: s, space, scheme, solids, .. } = self;
        let cutoff = scheme.cutoff;
        let owned = partners.owned();
        s.velocity_change.resize(n, Vector::<D>::zeros());
        // The fluid's mechanical energy, marked after each stage for the energy budget.
        let (mass, gravity, density) = (self.mass, self.gravity, self.density);
        let energy = |p: &Particles<D>| partners.sum(diagnostics::mechanical_energy(&partners.owned_particles(p), mass, &potential_gravity));
        let mut budget = EnergyBudget::default();
        let mut mark = energy(p);

        // 1–2. Neighbours at rⁿ and a = g + ν⟨∇²u⟩: [`Self::explicit_terms`], before Δt.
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
        partners.refresh(p);
        budget.explicit = since(&mut mark, energy(p));
        // 4. Collision stage on the predicted state (pairwise antisymmetric): Δu, and r* += ΔuΔt.
        if let Some(collision) = &mut scheme.collision {
            let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned };
            collision.velocity_change(&stencil, &p.velocity, dt, &mut s.velocity_change);
            for i in 0..n {
                p.velocity[i] += s.velocity_change[i];
                p.position[i] += s.velocity_change[i] * dt;
            }
            partners.refresh(p);
        }
        budget.collision = since(&mut mark, energy(p));
        for x in p.position.iter_mut() {
            space.wrap(x);
        }
        // 5. Number density n* at r*.
        s.grid.rebuild(&p.position, space, cutoff);
        s.neighbours.rebuild(&p.position, space, &s.grid, cutoff);
        s.n_star.resize(n, 0.0);
        operators::number_density(
            &Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned },
            scheme.references.number_density.r_e,
            &mut s.n_star,
        );
        // 6. Free surface: n* < β n0 (Dirichlet p = 0); so is a fluid particle inside a resting
        // tank's wall or box, whose number density there is no water's ([`crate::setup::solids`]):
        // it carries no pressure, and the step's end takes it out if it is still inside.
        let n0 = scheme.references.number_density.n0;
        let beta = scheme.surface_threshold;
        for i in 0..n {
            p.free_surface[i] = p.kind[i] != Kind::Dummy && (s.n_star[i] < beta * n0 || (p.kind[i] == Kind::Fluid && solids.contain(&p.position[i])));
        }
        p.number_density.copy_from_slice(&s.n_star);
        partners.refresh(p);
        s.n_star.copy_from_slice(&p.number_density);
        // 7–8. PPE: −⟨∇²p⟩ = b (the chosen source), solved by preconditioned CG from the last p.
        let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned };
        s.source.resize(n, 0.0);
        scheme.source.source(&SourceInput { stencil: &stencil, n_star: &s.n_star, velocity: &p.velocity, dt }, &mut s.source);
        let compressibility_term = density * scheme.compressibility / (dt * dt);
        let ppe = Ppe { stencil: &stencil, free_surface: &p.free_surface, source: &s.source, laplacian: &scheme.laplacian, compressibility_term };
        let report = partners.solve(&mut self.solver, &ppe, &scheme.solve, &mut p.pressure);
        if !report.converged && (scheme.on_failure == OnFailure::Fail || !report.residual.is_finite()) {
            return Err(Error::PpeNotConverged { step: self.step_count + 1, time: self.time + dt, iterations: report.iterations, residual: report.residual });
        }
        if scheme.clamp_negative_pressure {
            p.pressure.iter_mut().for_each(|x| *x = x.max(0.0));
        }
        partners.refresh(p);
        s.pressure_with_dummies.resize(n, 0.0);
        let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned };
        operators::extrapolate_dummy_pressure(&stencil, density, &gravity, &p.pressure, &mut s.pressure_with_dummies);
        std::mem::swap(&mut p.pressure, &mut s.pressure_with_dummies);
        partners.refresh(p);
        // 9. Pressure gradient at r*: MPS eq 6 or CMPS eq 25, with its stiffness P_s.
        s.grad_p.resize(n, Vector::<D>::zeros());
        let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned };
        self.stiffness_pressure = partners.max(scheme.pressure_gradient.gradient(&stencil, &p.pressure, &mut s.grad_p));
        let limit = pressure_courant_step(scheme.time.pressure_courant, self.l0, density, self.stiffness_pressure);
        // 10. Corrector: uⁿ⁺¹ = u* − (Δt/ρ)⟨∇p⟩, rⁿ⁺¹ = r* − (Δt²/ρ)⟨∇p⟩.
        let scale = dt / density;
        p.velocity.par_iter_mut().zip(p.position.par_iter_mut()).zip(s.grad_p.par_iter()).for_each(|((u, x), g)| {
            *u -= g * scale;
            *x -= g * (scale * dt);
        });
        partners.refresh(p);
        budget.pressure = since(&mut mark, energy(p));
        // 11. Shifting at rⁿ⁺¹ with the step's neighbours: δr, and the velocity carried along.
        if let Some(shifting) = &mut scheme.shifting {
            s.shift.resize(n, Vector::<D>::zeros());
            {
                let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &s.neighbours, space, owned };
                let input = ShiftInput { stencil: &stencil, free_surface: &p.free_surface, velocity: &p.velocity, dt };
                shifting.shift(&input, &mut s.shift, &mut s.velocity_change);
            }
            p.position.par_iter_mut().zip(p.velocity.par_iter_mut()).zip(s.shift.par_iter().zip(s.velocity_change.par_iter())).for_each(|((x, u), (dr, du))| {
                *x += dr;
                *u += du;
            });
            partners.refresh(p);
            budget.shifting = since(&mut mark, energy(p));
        }
        Ok(Attempt { report, budget, energy: mark, limit })
    }

    /// Stage 12 of an accepted step: the clock advances, particles that left the domain are
    /// removed, and non-finite values stop the run.
    fn finish_step(&mut self, dt: f64, attempt: &mut Attempt, partners: &mut impl Partners<D>) -> Result<()> {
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
        // A fluid particle inside a resting tank's wall or box has left the fluid as one out
        // of the domain has ([`crate::setup::solids`]).
        if !self.solids.is_empty() {
            let solids = &self.solids;
            s.keep.par_iter_mut().zip(p.position.par_iter()).zip(p.kind.par_iter()).for_each(|((keep, x), kind)| {
                *keep &= *kind != Kind::Fluid || !solids.contain(x);
            });
        }
        let owns = |i: usize| partners.owned().is_none_or(|owned| owned[i]);
        let leaving = partners.count((0..n).filter(|&i| !s.keep[i] && owns(i)).count());
        if let Some(i) = (0..n).find(|&i| !s.keep[i] && p.kind[i] != Kind::Fluid) {
            return Err(Error::case(
                "domain",
                format!("{:?} particle {i} left the domain at step {} (t = {:.6e} s): the domain must contain the walls' motion", p.kind[i], self.step_count, self.time),
            ));
        }
        if leaving > 0 {
            p.retain(&s.keep);
            partners.retain(&s.keep);
            self.removed += leaving;
            if partners.count(partners.owned_particles(p).fluid_count()) == 0 {
                return Err(Error::NoFluidLeft { step: self.step_count, time: self.time });
            }
            let energy = diagnostics::mechanical_energy(&partners.owned_particles(p), mass, &potential_gravity);
            attempt.budget.removed = since(&mut attempt.energy, partners.sum(energy));
        }
        Ok(())
    }

}

/// Δt clipped to end the run at `time.end` without a sliver of a step: when less than two steps
/// remain, the rest is split into two equal steps. A last step of a small fraction of Δt would
/// be harmful, not just wasteful: the standard source asks the PPE to remove the accumulated
/// number-density error within the step, so its pressure grows as 1/Δt² and the velocity
/// correction as 1/Δt (a 3.9·10⁻⁵ s step after 10⁻³ s steps gave a still CMPS tank a pressure
/// 650 times its own and 1.5 m/s of speed, in one step).
fn approach_end(dt: f64, remaining: f64) -> f64 {
    if remaining <= 0.0 {
        dt
    } else if remaining < dt * (1.0 + 1e-9) {
        remaining
    } else if remaining < 2.0 * dt {
        0.5 * remaining
    } else {
        dt
    }
}

/// The change of `mark` to `now`, which becomes the new mark.
fn since(mark: &mut f64, now: f64) -> f64 {
    let change = now - *mark;
    *mark = now;
    change
}


#[cfg(test)]
mod tests {
    use crate::scheme::Simulation;
    use crate::setup::case::Case;

    /// Relative round-off of Δt = D l0²/(ν + max ν_t), ν_t from the corrected gradient of a
    /// linear field (exact to a few ulp).
    const ROUND_OFF: f64 = 1e-12;

    /// A block of fluid in simple shear u = (γ̇ y, 0) without gravity or walls, its Δt limited
    /// by diffusion (`time.diffusion_number` small), with the strain-based viscosity at C_s.
    fn first_step(smagorinsky_constant: f64) -> (f64, f64) {
        let (l0, shear, nu, diffusion) = (0.01, 5.0, 1.0e-6, 1.0e-4);
        let text = cmps_test_support::CaseToml::new(&[-0.5, -0.5], &[0.5, 0.5], l0, 1.0)
            .fluid_box(&[-0.1, -0.1], &[0.1, 0.1])
            .set("fluid.region.velocity_gradient", format!("[[0.0, {shear}], [0.0, 0.0]]"))
            .set("fluid.gravity", "[0.0, 0.0]")
            .set("fluid.kinematic_viscosity", nu)
            .set("method.viscosity", "\"strain-based\"")
            .set("method.smagorinsky_constant", smagorinsky_constant)
            .set("time.diffusion_number", diffusion);
        let case = Case::from_toml_str(&text.to_string()).unwrap();
        let mut simulation = Simulation::<2>::new(&case).unwrap();
        let dt = simulation.step().unwrap().dt;
        (dt, diffusion * l0 * l0 / (nu + (smagorinsky_constant * l0).powi(2) * shear))
    }

    /// A run whose end falls just after a whole number of steps ends with two equal steps of
    /// at least half of Δt, not with a sliver, and lands on the end exactly.
    #[test]
    fn a_run_ends_without_a_sliver_of_a_step() {
        use super::approach_end;
        let dt = 1.0e-3;
        assert_eq!(approach_end(dt, 5.0e-3), dt);
        assert_eq!(approach_end(dt, 0.4e-3), 0.4e-3);
        let (mut time, end) = (0.0, 10.039e-3);
        let mut steps = Vec::new();
        while time < end * (1.0 - 1e-12) {
            let step = approach_end(dt, end - time);
            steps.push(step);
            time += step;
        }
        assert!((time - end).abs() < ROUND_OFF * end, "ends at {time:e}, not {end:e}");
        let shortest = steps.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(shortest >= 0.5 * dt, "a step of {shortest:e} s among {steps:?}");
        assert_eq!(steps.len(), 11, "{steps:?}");
    }

    /// The diffusion limit of the first step sees ν + max ν_t of the initial state, ν_t =
    /// (C_s l0)² γ̇ (Δt = 4.8e-4 s); without the model it sees ν alone, and `time.dt_max` binds
    /// (1e-3 s).
    #[test]
    fn the_diffusion_limit_sees_the_eddy_viscosity() {
        let (dt, expected) = first_step(0.2);
        assert!((dt / expected - 1.0).abs() < ROUND_OFF, "Δt = {dt:e} s, expected D l0²/(ν + (C_s l0)² γ̇) = {expected:e} s");
        let (laminar, expected) = first_step(0.0);
        assert!(laminar > 2.0 * dt && laminar <= expected * (1.0 + ROUND_OFF), "laminar Δt = {laminar:e} s, eddy {dt:e} s, diffusion limit of ν {expected:e} s");
    }
}
