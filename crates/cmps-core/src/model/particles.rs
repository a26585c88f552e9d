//! Particle state as a struct of arrays: one `Vec` per field of the field list
//! ([`super::fields`]), indexed by particle.

use nalgebra::SVector;

use super::fields::{Column, ColumnMut, FIELDS, particle_fields};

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
    /// Every kind, in the order of their codes.
    pub const ALL: [Kind; 3] = [Kind::Fluid, Kind::Wall, Kind::Dummy];

    /// The value written to files and exposed to Python.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The kind of a code read from a file, `None` for a code no kind has (a damaged or foreign
    /// file: the reader says which).
    pub fn from_code(code: u8) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.code() == code)
    }
}

/// Expands the field list into the struct of arrays and its column views.
macro_rules! define_particles {
    ($( $(#[doc = $doc:literal])* $name:ident: $element:ident { $($about:tt)* } ),* $(,)?) => {
        /// The state of every particle, one `Vec` per field of the field list
        /// ([`FIELDS`](super::fields::FIELDS)). All vectors have the same length.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct Particles<const D: usize> {
            $( $(#[doc = $doc])* pub $name: Vec<$crate::model::fields::particle_element!($element)>, )*
        }

        impl<const D: usize> Particles<D> {
            /// Every field's array, in the order of [`FIELDS`].
            pub fn columns(&self) -> [Column<'_, D>; FIELDS.len()] {
                [$( Column::$element(&self.$name), )*]
            }

            /// Every field's array, to change, in the order of [`FIELDS`].
            pub fn columns_mut(&mut self) -> [ColumnMut<'_, D>; FIELDS.len()] {
                [$( ColumnMut::$element(&mut self.$name), )*]
            }

            /// Particle i takes every field of `other`'s particle k.
            pub fn copy_from(&mut self, i: usize, other: &Self, k: usize) {
                $( self.$name[i] = other.$name[k]; )*
            }
        }
    };
}

particle_fields!(define_particles);

impl<const D: usize> Particles<D> {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Appends one particle: at `position` with `velocity`, every other field at rest (zero
    /// pressure, not on the surface).
    pub fn push(&mut self, position: Vector<D>, velocity: Vector<D>, kind: Kind) {
        let i = self.len();
        self.columns_mut().into_iter().for_each(|column| column.resize_at_rest(i + 1));
        self.position[i] = position;
        self.velocity[i] = velocity;
        self.kind[i] = kind;
    }

    /// Keeps the particles for which `keep` is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        self.columns_mut().into_iter().for_each(|column| column.retain(keep));
    }

    /// Number of fluid particles.
    pub fn fluid_count(&self) -> usize {
        self.kind.iter().filter(|k| **k == Kind::Fluid).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_decodes_to_its_kind_and_no_other_does() {
        for kind in Kind::ALL {
            assert_eq!(Kind::from_code(kind.code()), Some(kind));
        }
        assert!((Kind::ALL.len() as u8..=u8::MAX).all(|code| Kind::from_code(code).is_none()));
    }

    #[test]
    fn push_and_retain_keep_every_column_in_step() {
        let mut p = Particles::<2>::default();
        for i in 0..4 {
            p.push(Vector::<2>::new(i as f64, 0.0), Vector::<2>::new(0.0, i as f64), Kind::ALL[i % 3]);
        }
        p.pressure[2] = 5.0;
        p.free_surface[3] = true;
        assert!(p.columns().iter().all(|c| c.len() == 4));
        assert_eq!((p.pressure[0], p.number_density[1], p.free_surface[0]), (0.0, 0.0, false));
        p.retain(&[true, false, true]);
        assert!(p.columns().iter().all(|c| c.len() == 3), "entries past `keep` are kept");
        assert_eq!(p.position[1], Vector::<2>::new(2.0, 0.0));
        assert_eq!((p.pressure[1], p.kind[1], p.free_surface[2]), (5.0, Kind::Dummy, true));
    }
}
