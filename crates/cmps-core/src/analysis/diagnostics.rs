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

/// One row of `diagnostics.csv`; [`Diagnostics::fields`] describes its columns.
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
    /// The fields of a row, in the order of the columns of `diagnostics.csv`, each described once
    /// for the file's header and rows and for the Python `StepReport`.
    pub fn fields() -> &'static [Field] {
        static ALL: [Field; FIELDS.len()] = FIELDS;
        &ALL
    }

    /// The field called `name`.
    pub fn field(name: &str) -> Option<&'static Field> {
        Self::fields().iter().find(|f| f.name == name)
    }

    /// Column names of `diagnostics.csv` for dimension `d`.
    pub fn columns(d: usize) -> Vec<&'static str> {
        Self::fields().iter().flat_map(|f| f.columns(d)).collect()
    }

    /// Columns that hold integers.
    pub const INTEGER_COLUMNS: [&'static str; 5] = integer_columns();

    /// The values in the order of [`Diagnostics::columns`].
    pub fn values(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for field in Self::fields() {
            match field.value(self) {
                Value::Integer(n) => v.push(n as f64),
                Value::Real(x) => v.push(x),
                Value::Components(c) => v.extend(c),
            }
        }
        v
    }
}

/// One field of a [`Diagnostics`] row: its name, what it holds, and how it is read and laid out
/// in columns.
#[derive(Clone, Copy)]
pub struct Field {
    pub name: &'static str,
    /// What the field holds, with its unit.
    pub doc: &'static str,
    get: Get,
}

/// How a field is read from a row, and so which columns it fills.
#[derive(Clone, Copy)]
enum Get {
    /// One integer column, named after the field.
    Integer(fn(&Diagnostics) -> u64),
    /// One real column, named after the field.
    Real(fn(&Diagnostics) -> f64),
    /// A vector: one column per axis of the dimension (the first two names in 2D).
    PerAxis(fn(&Diagnostics) -> &[f64], [&'static str; 3]),
    /// A rotation r × u: in 2D its z component alone (the first name), in 3D three components
    /// (the other three).
    Rotation(fn(&Diagnostics) -> &[f64], [&'static str; 4]),
}

/// A field's value in one row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value<'a> {
    Integer(u64),
    Real(f64),
    /// The components of a vector or a rotation, one per column.
    Components(&'a [f64]),
}

impl Field {
    const fn integer(name: &'static str, doc: &'static str, get: fn(&Diagnostics) -> u64) -> Self {
        Self { name, doc, get: Get::Integer(get) }
    }

    const fn real(name: &'static str, doc: &'static str, get: fn(&Diagnostics) -> f64) -> Self {
        Self { name, doc, get: Get::Real(get) }
    }

    /// The field's value in `row`.
    pub fn value<'a>(&self, row: &'a Diagnostics) -> Value<'a> {
        match self.get {
            Get::Integer(get) => Value::Integer(get(row)),
            Get::Real(get) => Value::Real(get(row)),
            Get::PerAxis(get, _) | Get::Rotation(get, _) => Value::Components(get(row)),
        }
    }

    /// The field's columns in dimension `d`.
    pub fn columns(&self, d: usize) -> Vec<&'static str> {
        match self.get {
            Get::Integer(_) | Get::Real(_) => vec![self.name],
            Get::PerAxis(_, axes) => axes[..d].to_vec(),
            Get::Rotation(_, names) => if d == 2 { vec![names[0]] } else { names[1..].to_vec() },
        }
    }
}

const FIELDS: [Field; 19] = [
    Field::integer("step", "Step number (0 for the initial state).", |d| d.step),
    Field::real("time", "Simulated time after the step [s].", |d| d.time),
    Field::real("dt", "Time step taken [s] (0 for the initial state).", |d| d.dt),
    Field::integer("fluid_particles", "Fluid particles in the domain.", |d| d.fluid_particles as u64),
    Field::integer("removed_particles", "Fluid particles removed so far (left the domain, or got into a resting tank's wall or box).", |d| d.removed_particles as u64),
    Field {
        name: "momentum",
        doc: "Linear momentum G = Σ mᵢuᵢ of the fluid [kg m/s], one entry per axis.",
        get: Get::PerAxis(|d| &d.momentum, ["momentum_x", "momentum_y", "momentum_z"]),
    },
    Field {
        name: "angular_momentum",
        doc: "Angular momentum H = Σ rᵢ × mᵢuᵢ about the origin [kg m²/s]: (z,) in 2D, (x, y, z) in 3D.",
        get: Get::Rotation(|d| &d.angular_momentum, ["angular_momentum", "angular_momentum_x", "angular_momentum_y", "angular_momentum_z"]),
    },
    Field::real("kinetic_energy", "Kinetic energy of the fluid [J].", |d| d.kinetic_energy),
    Field::real("potential_energy", "Potential energy of the fluid, Σ −mᵢ g·rᵢ, zero at the origin [J].", |d| d.potential_energy),
    Field::real(
        "energy_explicit",
        "Change of the fluid's kinetic + potential energy in the predictor (gravity, viscosity) [J].",
        |d| d.energy_budget.explicit,
    ),
    Field::real("energy_collision", "Change of the fluid's energy in the collision stage (guard or DS) [J].", |d| d.energy_budget.collision),
    Field::real(
        "energy_pressure",
        "Change of the fluid's energy in the pressure correction, moving walls' work included [J].",
        |d| d.energy_budget.pressure,
    ),
    Field::real("energy_removed", "Minus the energy of the fluid particles that left the domain in the step [J].", |d| d.energy_budget.removed),
    Field::real("energy_shifting", "Change of the fluid's energy in the particle shifting [J].", |d| d.energy_budget.shifting),
    Field::real("max_speed", "Largest fluid speed [m/s].", |d| d.max_speed),
    Field::integer("surface_particles", "Fluid particles on the free surface.", |d| d.surface_particles as u64),
    Field::integer("cg_iterations", "Conjugate-gradient iterations of the pressure solve.", |d| d.cg_iterations as u64),
    Field::real("cg_residual", "Relative residual ‖Ap − b‖/‖b‖ the pressure solve reached.", |d| d.cg_residual),
    Field::real("wall_seconds", "Wall-clock seconds of the step.", |d| d.wall_seconds),
];

/// The names of the integer fields, checked at compile time to be `N`.
const fn integer_columns<const N: usize>() -> [&'static str; N] {
    let mut names = [""; N];
    let (mut i, mut n) = (0, 0);
    while i < FIELDS.len() {
        if let Get::Integer(_) = FIELDS[i].get {
            names[n] = FIELDS[i].name;
            n += 1;
        }
        i += 1;
    }
    assert!(n == N, "Diagnostics::INTEGER_COLUMNS must name every integer field");
    names
}

/// The change of the fluid's mechanical energy E = Σ ½ mᵢ|uᵢ|² − mᵢ g·rᵢ across each stage of one
/// step (crate::scheme::step) [J]. The five sum to the step's change of kinetic plus potential energy, so
/// a run's losses can be traced to the stage that takes them. The potential energy leaves out
/// gravity's components along periodic axes, so a particle that wraps changes nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBudget {
    /// Stages 2–3, the predictor: gravity and viscosity. A particle in free fall loses
    /// ½ m|g|²Δt² per step here (the first-order update r* = rⁿ + u*Δt).
    pub explicit: f64,
    /// Stage 4, the collision stage. With the guard a fluid pair in a single contact loses energy
    /// (restitution at most 1); against a moving wall, or through the position nudge under
    /// gravity, the guard can also give energy. DS gives energy when it pushes out a pair that
    /// starts the step closer than its distance.
    pub collision: f64,
    /// Stages 5–10, the pressure correction: the work of the pressure, a moving wall's included.
    pub pressure: f64,
    /// Stage 12: minus the energy of the particles that left the domain.
    pub removed: f64,
    /// Stage 11, particle shifting: the interpolation error of carrying the velocity to the
    /// shifted place, and the potential energy of the shift.
    pub shifting: f64,
}

impl EnergyBudget {
    pub fn values(&self) -> [f64; 5] {
        [self.explicit, self.collision, self.pressure, self.removed, self.shifting]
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
    fn the_fields_give_the_columns_and_values_of_both_dimensions() {
        let row = |d: usize| Diagnostics {
            step: 7,
            momentum: vec![1.0; d],
            angular_momentum: vec![2.0; if d == 2 { 1 } else { 3 }],
            cg_iterations: 12,
            ..Diagnostics::default()
        };
        assert_eq!(
            Diagnostics::columns(2),
            [
                "step", "time", "dt", "fluid_particles", "removed_particles", "momentum_x", "momentum_y", "angular_momentum",
                "kinetic_energy", "potential_energy", "energy_explicit", "energy_collision", "energy_pressure", "energy_removed",
                "energy_shifting", "max_speed", "surface_particles", "cg_iterations", "cg_residual", "wall_seconds",
            ]
        );
        let columns_3d = Diagnostics::columns(3);
        assert_eq!(
            columns_3d[5..11],
            ["momentum_x", "momentum_y", "momentum_z", "angular_momentum_x", "angular_momentum_y", "angular_momentum_z"]
        );
        for d in [2, 3] {
            let (columns, values) = (Diagnostics::columns(d), row(d).values());
            assert_eq!(columns.len(), values.len(), "{d}D");
            let at = |name: &str| values[columns.iter().position(|c| *c == name).unwrap()];
            assert_eq!((at("step"), at("momentum_y"), at("cg_iterations")), (7.0, 1.0, 12.0), "{d}D");
        }
        assert_eq!(Diagnostics::INTEGER_COLUMNS, ["step", "fluid_particles", "removed_particles", "surface_particles", "cg_iterations"]);
        let row_3d = row(3);
        assert_eq!(Diagnostics::field("angular_momentum").map(|f| f.value(&row_3d)), Some(Value::Components(&[2.0; 3])));
        assert!(Diagnostics::field("momentum_x").is_none());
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
