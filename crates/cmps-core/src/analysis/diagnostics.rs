//! Measured quantities of a state: momentum (eqs 8 and 15), energy, speeds, the dam-break
//! surge front. Sums over particles use compensated (Neumaier) summation so that conservation
//! can be shown down to round-off.

use crate::model::particles::{Kind, Particles, Vector};

/// Neumaier's compensated sum: the error does not grow with the number of terms.
#[derive(Clone, Copy, Debug, Default)]
pub struct CompensatedSum {
    sum: f64,
    compensation: f64,
}

impl CompensatedSum {
    #[inline]
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.compensation += (self.sum - t) + x;
        } else {
            self.compensation += (x - t) + self.sum;
        }
        self.sum = t;
    }

    pub fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

/// One row of `diagnostics.csv`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    pub fluid_particles: usize,
    pub removed_particles: usize,
    /// G = Σ mᵢuᵢ over fluid particles (eq 8) [kg m/s], one entry per axis.
    pub momentum: Vec<f64>,
    /// H = Σ rᵢ × mᵢuᵢ over fluid particles (eq 15) [kg m²/s]: one entry (z) in 2D, three in 3D.
    pub angular_momentum: Vec<f64>,
    /// Σ ½ mᵢ|uᵢ|² [J].
    pub kinetic_energy: f64,
    /// Σ −mᵢ g·rᵢ [J], zero at the origin of coordinates, with g's components along periodic
    /// axes left out ([`crate::scheme::Simulation::potential_gravity`]).
    pub potential_energy: f64,
    /// Where this step changed the fluid's mechanical energy, stage by stage.
    pub energy_budget: EnergyBudget,
    pub max_speed: f64,
    pub surface_particles: usize,
    pub cg_iterations: usize,
    pub cg_residual: f64,
    /// Wall-clock seconds of this step.
    pub wall_seconds: f64,
}

impl Diagnostics {
    /// Column names of `diagnostics.csv` for dimension `d`.
    pub fn columns(d: usize) -> Vec<&'static str> {
        let mut c = vec!["step", "time", "dt", "fluid_particles", "removed_particles", "momentum_x", "momentum_y"];
        if d == 3 {
            c.extend(["momentum_z", "angular_momentum_x", "angular_momentum_y", "angular_momentum_z"]);
        } else {
            c.push("angular_momentum");
        }
        c.extend(["kinetic_energy", "potential_energy"]);
        c.extend(EnergyBudget::COLUMNS);
        c.extend(["max_speed", "surface_particles", "cg_iterations", "cg_residual", "wall_seconds"]);
        c
    }

    /// Columns that hold integers.
    pub const INTEGER_COLUMNS: [&'static str; 5] =
        ["step", "fluid_particles", "removed_particles", "surface_particles", "cg_iterations"];

    /// The values in the order of [`Diagnostics::columns`].
    pub fn values(&self) -> Vec<f64> {
        let mut v = vec![self.step as f64, self.time, self.dt, self.fluid_particles as f64, self.removed_particles as f64];
        v.extend(&self.momentum);
        v.extend(&self.angular_momentum);
        v.extend([self.kinetic_energy, self.potential_energy]);
        v.extend(self.energy_budget.values());
        v.extend([
            self.max_speed,
            self.surface_particles as f64,
            self.cg_iterations as f64,
            self.cg_residual,
            self.wall_seconds,
        ]);
        v
    }
}

/// The change of the fluid's mechanical energy E = Σ ½ mᵢ|uᵢ|² − mᵢ g·rᵢ across each stage of one
/// step (crate::scheme::step) [J]. The four sum to the step's change of kinetic plus potential energy, so
/// a run's losses can be traced to the stage that takes them. The potential energy leaves out
/// gravity's components along periodic axes, so a particle that wraps changes nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBudget {
    /// Stages 2–3, the predictor: gravity and viscosity. A particle in free fall loses
    /// ½ m|g|²Δt² per step here (the first-order update r* = rⁿ + u*Δt).
    pub explicit: f64,
    /// Stage 4, the collision guard. A fluid pair in a single contact loses energy (restitution
    /// at most 1); against a moving wall, or through the position nudge under gravity, the guard
    /// can also give energy.
    pub collision: f64,
    /// Stages 5–10, the pressure correction: the work of the pressure, a moving wall's included.
    pub pressure: f64,
    /// Stage 11: minus the energy of the particles that left the domain.
    pub removed: f64,
}

impl EnergyBudget {
    /// The budget's columns in `diagnostics.csv`.
    pub const COLUMNS: [&'static str; 4] = ["energy_explicit", "energy_collision", "energy_pressure", "energy_removed"];

    pub fn values(&self) -> [f64; 4] {
        [self.explicit, self.collision, self.pressure, self.removed]
    }

    pub fn total(&self) -> f64 {
        self.values().iter().sum()
    }
}

/// The fluid's mechanical energy Σ ½ mᵢ|uᵢ|² − mᵢ g·rᵢ [J] (potential energy zero at the origin).
pub fn mechanical_energy<const D: usize>(particles: &Particles<D>, mass: f64, gravity: &Vector<D>) -> f64 {
    fluid_sum(particles, |x, u| 0.5 * mass * u.norm_squared() - mass * gravity.dot(x))
}

/// The fluid's potential energy Σ −mᵢ g·rᵢ [J], zero at the origin of coordinates.
pub fn potential_energy<const D: usize>(particles: &Particles<D>, mass: f64, gravity: &Vector<D>) -> f64 {
    fluid_sum(particles, |x, _| -mass * gravity.dot(x))
}

/// Σ f(rᵢ, uᵢ) over the fluid particles, compensated.
fn fluid_sum<const D: usize>(particles: &Particles<D>, f: impl Fn(&Vector<D>, &Vector<D>) -> f64) -> f64 {
    let mut sum = CompensatedSum::default();
    for i in 0..particles.len() {
        if particles.kind[i] == Kind::Fluid {
            sum.add(f(&particles.position[i], &particles.velocity[i]));
        }
    }
    sum.value()
}

/// Linear momentum G, angular momentum H about the origin, and kinetic energy of the fluid.
pub fn momentum<const D: usize>(particles: &Particles<D>, mass: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let mut g = [CompensatedSum::default(); D];
    let mut h = [CompensatedSum::default(); 3];
    let mut energy = CompensatedSum::default();
    for i in 0..particles.len() {
        if particles.kind[i] != Kind::Fluid {
            continue;
        }
        let (x, u) = (&particles.position[i], &particles.velocity[i]);
        for k in 0..D {
            g[k].add(mass * u[k]);
        }
        // r × m u; in 2D only the z component exists.
        if D == 2 {
            h[2].add(mass * x[0] * u[1]);
            h[2].add(-mass * x[1] * u[0]);
        } else {
            for k in 0..3 {
                let (a, b) = ((k + 1) % 3, (k + 2) % 3);
                h[k].add(mass * x[a] * u[b]);
                h[k].add(-mass * x[b] * u[a]);
            }
        }
        energy.add(0.5 * mass * u.norm_squared());
    }
    let g = g.iter().map(CompensatedSum::value).collect();
    let h = if D == 2 { vec![h[2].value()] } else { h.iter().map(CompensatedSum::value).collect() };
    (g, h, energy.value())
}

/// Largest speed among the particles whose kind `counts`, and the particle that has it (0 if
/// none counts).
pub fn max_speed<const D: usize>(particles: &Particles<D>, counts: impl Fn(Kind) -> bool) -> (f64, usize) {
    let mut best = (0.0, 0);
    for i in 0..particles.len() {
        if counts(particles.kind[i]) {
            let s = particles.velocity[i].norm();
            if s > best.0 {
                best = (s, i);
            }
        }
    }
    best
}

/// The dam-break surge front: the largest x of fluid particles within `height` of the floor
/// at y = `floor` (attached to it, not splashed above).
pub fn surge_front<const D: usize>(particles: &Particles<D>, floor: f64, height: f64) -> Option<f64> {
    (0..particles.len())
        .filter(|&i| particles.kind[i] == Kind::Fluid && particles.position[i][1] - floor < height)
        .map(|i| particles.position[i][0])
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
}

/// Free-surface height at a wave gauge at `x` (2D): the window |x' − x| < GAUGE_BINS·l0/2 is cut
/// into bins one spacing wide; the surface in a bin is its highest water particle plus l0/2
/// (particle centres sit half a spacing below the surface they stand for), and the gauge reads
/// the mean over the bins. Averaging bins takes out most of the ±l0/2 jitter of a single column,
/// and taking the top (not the water area per length) keeps the dilated particles of a crest
/// from reading low. Spray (a particle with fewer than GAUGE_MIN_NEIGHBOURS water neighbours
/// within 1.5 l0) is not water. NaN if the window holds no water.
pub fn surface_height<const D: usize>(particles: &Particles<D>, x: f64, l0: f64) -> f64 {
    let half_width = 0.5 * GAUGE_BINS as f64 * l0;
    let near: Vec<Vector<D>> = (0..particles.len())
        .filter(|&i| particles.kind[i] == Kind::Fluid && (particles.position[i][0] - x).abs() < half_width + 1.5 * l0)
        .map(|i| particles.position[i])
        .collect();
    let mut top = [f64::NEG_INFINITY; GAUGE_BINS];
    for p in &near {
        let offset = p[0] - (x - half_width);
        if !(0.0..2.0 * half_width).contains(&offset) {
            continue;
        }
        let neighbours = near.iter().filter(|q| (*q - p).norm() < 1.5 * l0).count() - 1;
        if neighbours >= GAUGE_MIN_NEIGHBOURS {
            let bin = ((offset / l0) as usize).min(GAUGE_BINS - 1);
            top[bin] = top[bin].max(p[D - 1] + 0.5 * l0);
        }
    }
    let filled: Vec<f64> = top.into_iter().filter(|t| t.is_finite()).collect();
    if filled.is_empty() { f64::NAN } else { filled.iter().sum::<f64>() / filled.len() as f64 }
}

/// Bins of a gauge's window: six spacings, short against a wave (a solitary wave's width ≈ 2/k
/// is tens of spacings) and enough bins to average the jitter.
const GAUGE_BINS: usize = 6;
/// A particle of the water surface has at least this many water neighbours within 1.5 l0 (a
/// flat surface gives 2 beside and 3 below); spray has fewer.
const GAUGE_MIN_NEIGHBOURS: usize = 2;

/// Sum of mᵢ|uᵢ| over fluid particles: the scale of the momentum-conservation checks.
pub fn momentum_scale<const D: usize>(particles: &Particles<D>, mass: f64) -> (f64, f64) {
    let (mut linear, mut angular) = (CompensatedSum::default(), CompensatedSum::default());
    for i in 0..particles.len() {
        if particles.kind[i] == Kind::Fluid {
            let (x, u): (&Vector<D>, &Vector<D>) = (&particles.position[i], &particles.velocity[i]);
            linear.add(mass * u.norm());
            angular.add(mass * x.norm() * u.norm());
        }
    }
    (linear.value(), angular.value())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensated_sum_recovers_small_terms() {
        let mut s = CompensatedSum::default();
        for x in [1.0, 1e100, 1.0, -1e100] {
            s.add(x);
        }
        assert_eq!(s.value(), 2.0);
    }

    #[test]
    fn momentum_of_a_rotating_pair() {
        let mut p = Particles::<2>::default();
        p.push(Vector::<2>::new(1.0, 0.0), Vector::<2>::new(0.0, 1.0), Kind::Fluid);
        p.push(Vector::<2>::new(-1.0, 0.0), Vector::<2>::new(0.0, -1.0), Kind::Fluid);
        p.push(Vector::<2>::new(5.0, 0.0), Vector::<2>::new(3.0, 3.0), Kind::Wall);
        let (g, h, e) = momentum(&p, 2.0);
        assert_eq!(g, vec![0.0, 0.0]);
        assert_eq!(h, vec![4.0]);
        assert_eq!(e, 2.0);
    }

    #[test]
    fn energy_of_a_pair_in_gravity() {
        let mut p = Particles::<2>::default();
        p.push(Vector::<2>::new(1.0, 2.0), Vector::<2>::new(3.0, 4.0), Kind::Fluid);
        p.push(Vector::<2>::new(-1.0, -0.5), Vector::<2>::new(0.0, 0.0), Kind::Fluid);
        p.push(Vector::<2>::new(0.0, 9.0), Vector::<2>::new(1.0, 1.0), Kind::Wall);
        let gravity = Vector::<2>::new(0.0, -10.0);
        // m g y: 2·10·(2 − 0.5) = 30 J; ½ m |u|²: ½·2·25 = 25 J. Walls count for neither.
        assert_eq!(potential_energy(&p, 2.0, &gravity), 30.0);
        assert_eq!(mechanical_energy(&p, 2.0, &gravity), 55.0);
    }
}
