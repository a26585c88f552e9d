//! Particle state as a struct of arrays: one `Vec` per field, indexed by particle.

use nalgebra::SVector;

/// A point or vector in `D` dimensions.
pub type Vector<const D: usize> = SVector<f64, D>;

/// What a particle is. Stored as `u8` in output files (the discriminant).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// Moves with the flow; the only kind whose momentum is counted.
    Fluid = 0,
    /// First layer of a wall: solved in the PPE like fluid, moves with the wall.
    Wall = 1,
    /// Layers behind a wall: counted in number density and viscosity only.
    Dummy = 2,
}

impl Kind {
    /// The value written to files and exposed to Python.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// The state of every particle. All vectors have the same length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles<const D: usize> {
    pub position: Vec<Vector<D>>,
    pub velocity: Vec<Vector<D>>,
    /// Pressure [Pa] from the last pressure solve.
    pub pressure: Vec<f64>,
    /// Particle number density n (eq 3's n, at the last evaluation).
    pub number_density: Vec<f64>,
    pub kind: Vec<Kind>,
    /// Whether the particle was on the free surface (Dirichlet p = 0) in the last solve.
    pub free_surface: Vec<bool>,
}

impl<const D: usize> Particles<D> {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Appends one particle at rest with zero pressure.
    pub fn push(&mut self, position: Vector<D>, velocity: Vector<D>, kind: Kind) {
        self.position.push(position);
        self.velocity.push(velocity);
        self.pressure.push(0.0);
        self.number_density.push(0.0);
        self.kind.push(kind);
        self.free_surface.push(false);
    }

    /// Keeps the particles for which `keep` is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        fn filter<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap_or(&true));
        }
        filter(&mut self.position, keep);
        filter(&mut self.velocity, keep);
        filter(&mut self.pressure, keep);
        filter(&mut self.number_density, keep);
        filter(&mut self.kind, keep);
        filter(&mut self.free_surface, keep);
    }

    /// Number of fluid particles.
    pub fn fluid_count(&self) -> usize {
        self.kind.iter().filter(|k| **k == Kind::Fluid).count()
    }
}
