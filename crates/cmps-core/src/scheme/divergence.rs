//! When a run has diverged: the bounds of `[divergence]` and `time.dt_min`, resolved once from
//! the case and its initial particles, and the check after every step.

use crate::analysis::diagnostics;
use crate::error::{Error, Result};
use crate::model::particles::{Kind, Particles};
use crate::setup::case::Case;

/// The bounds beyond which a run has diverged.
#[derive(Clone, Copy, Debug)]
pub struct DivergenceBounds {
    /// [m/s]; infinite when the case has no reference speed (no gravity, nothing moving).
    pub max_speed: f64,
    /// Largest energy one pressure stage may add [J].
    pub pressure_energy_gain: f64,
    /// [s].
    pub dt_min: f64,
}

/// The default `time.dt_min` is at most this fraction of `dt_max`: slow flows (a Couette lid at
/// 5 mm/s, a weakly driven Poiseuille channel) have a speed bound whose Courant step exceeds
/// their diffusion-limited Δt.
const DT_MIN_OF_DT_MAX: f64 = 1e-3;

impl DivergenceBounds {
    /// The bounds of `[divergence]` and the default `time.dt_min`, from the case and its initial
    /// particles: U = max(√(2|g|L), the fastest initial speed of any particle), L the largest
    /// extent of the domain box. A wavemaker's paddle, at most √(g(h0 + H0)), stays below
    /// √(2|g|L). `g` is |g| [m/s²].
    pub fn new<const D: usize>(case: &Case, particles: &Particles<D>, g: f64) -> Self {
        let d = &case.divergence;
        let extent = case.domain.min.iter().zip(&case.domain.max).map(|(a, b)| b - a).fold(0.0, f64::max);
        let u = (2.0 * g * extent).sqrt().max(diagnostics::max_speed(particles, |_| true).0);
        let max_speed = d.max_speed.unwrap_or(if u > 0.0 { d.speed_factor * u } else { f64::INFINITY });
        let fluid_mass = particles.fluid_count() as f64 * case.fluid.density * case.particles.spacing.powi(D as i32);
        let pressure_energy_gain = if u > 0.0 { d.pressure_energy_gain * 0.5 * fluid_mass * u * u } else { f64::INFINITY };
        let dt_min = case.time.dt_min.unwrap_or((case.time.courant * case.particles.spacing / max_speed).min(DT_MIN_OF_DT_MAX * case.time.dt_max));
        Self { max_speed, pressure_energy_gain, dt_min }
    }

    /// Stops a run whose state after step `step` at `time` has clearly diverged: a fluid
    /// particle faster than `max_speed`, or a pressure stage that added `pressure_gain` [J]
    /// beyond `pressure_energy_gain`.
    pub fn check<const D: usize>(&self, particles: &Particles<D>, pressure_gain: f64, step: u64, time: f64) -> Result<()> {
        let (speed, i) = diagnostics::max_speed(particles, |kind| kind == Kind::Fluid);
        let what = if speed > self.max_speed {
            format!("speed {speed:.3e} m/s exceeds divergence.max_speed = {:.3e} m/s", self.max_speed)
        } else if pressure_gain > self.pressure_energy_gain {
            format!(
                "the pressure stage added {pressure_gain:.3e} J to the fluid, more than divergence.pressure_energy_gain allows ({:.3e} J); fastest particle {speed:.3e} m/s",
                self.pressure_energy_gain
            )
        } else {
            return Ok(());
        };
        Err(Error::Diverged { step, time, particle: i, position: particles.position[i].iter().copied().collect(), what })
    }
}
