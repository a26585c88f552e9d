//! The particle fields, each described once: its name, what its elements are, whether a
//! checkpoint keeps it and whether the frames write it.
//!
//! `particle_fields!` holds the list. Each place that needs every field expands the list its
//! own way: [`FIELDS`] (the table below, read at run time by the checkpoint, the frame writer and
//! reader, and the Python accessors), the particle arrays
//! ([`Particles`](super::particles::Particles), whose `push` and `retain` go over every column)
//! and a frame read back ([`FrameData`](crate::io::FrameData)). A field added to the list is
//! pushed, retained, checkpointed, written to the frames and read back without touching those.
//! What it does ask for: a getter of `cmps.Simulation` under its Python name (each getter hands
//! that name to one generic conversion) with its line in the `.pyi` stub (a test checks the stub
//! against the list), and, if the checkpoint keeps it, a new checkpoint version (see
//! [`crate::io::checkpoint`]); the tests that pin today's file layouts say so when they fail.

use super::particles::{Kind, Vector};

/// The list of particle fields, in the order files store them, handed to `$expand!` (a macro
/// in scope where this one is called).
///
/// Each entry: doc comment, name (as in the frames' `PointData`, the checkpoint and the Rust
/// struct), [`Element`] variant, then the name of the Python accessor of `cmps.Simulation`,
/// whether the checkpoint keeps the field (state the next step reads) and where the frames put it
/// ([`InFrames`] variant).
macro_rules! particle_fields {
    ($expand:ident) => {
        $expand! {
            /// Position [m].
            position: Vector { python: "positions", checkpoint: true, frames: Points },
            /// Velocity [m/s].
            velocity: Vector { python: "velocities", checkpoint: true, frames: PointData },
            /// Pressure [Pa] from the last pressure solve (the warm start of the next one).
            pressure: Scalar { python: "pressure", checkpoint: true, frames: PointData },
            /// Particle number density n (eq 3's n, at the last evaluation).
            number_density: Scalar { python: "number_density", checkpoint: true, frames: PointData },
            /// What the particle is.
            kind: Code { python: "kind", checkpoint: true, frames: PointData },
            /// Whether the particle was on the free surface (Dirichlet p = 0) in the last solve.
            free_surface: Flag { python: "free_surface", checkpoint: true, frames: PointData },
        }
    };
}
pub(crate) use particle_fields;

/// Expands the list into [`FIELDS`].
macro_rules! field_table {
    ($( $(#[doc = $doc:literal])* $name:ident: $element:ident {
        python: $python:literal, checkpoint: $checkpoint:literal, frames: $frames:ident $(,)?
    } ),* $(,)?) => {
        /// Every particle field, in the order of the list (`particle_fields!`).
        pub const FIELDS: &[Field] = &[$(
            Field {
                name: stringify!($name),
                python: $python,
                element: Element::$element,
                checkpoint: $checkpoint,
                frames: InFrames::$frames,
            },
        )*];
    };
}

particle_fields!(field_table);

/// The Rust type of one element of a field of [`Particles`](super::particles::Particles)
/// (`D` is the struct's dimension).
macro_rules! particle_element {
    (Vector) => { $crate::model::particles::Vector<D> };
    (Scalar) => { f64 };
    (Code) => { $crate::model::particles::Kind };
    (Flag) => { bool };
}
pub(crate) use particle_element;

/// One particle field, as the list describes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// The name in the frames (`PointData/<name>`), the checkpoint and the Rust struct.
    pub name: &'static str,
    /// The name of the accessor of `cmps.Simulation` (and of the `.pyi` stub's property).
    pub python: &'static str,
    pub element: Element,
    /// Whether the checkpoint keeps it: state that the next step reads.
    pub checkpoint: bool,
    pub frames: InFrames,
}

/// What a field's elements are, and so how files store them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Element {
    /// `D` f64: the frames pad it to three components, as VTK wants.
    Vector,
    /// One f64.
    Scalar,
    /// A [`Kind`], stored as its [`Kind::code`] (u8).
    Code,
    /// A bool, stored as a u8 0 or 1.
    Flag,
}

impl Element {
    /// Bytes of one element in a checkpoint of dimension `dimension`.
    pub fn checkpoint_bytes(self, dimension: usize) -> usize {
        match self {
            Element::Vector => 8 * dimension,
            Element::Scalar => 8,
            Element::Code | Element::Flag => 1,
        }
    }
}

/// Where the frames put a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InFrames {
    /// The VTK points themselves (the position).
    Points,
    /// A point data array named after the field.
    PointData,
    /// Not written: state the frames need not show.
    Omitted,
}

/// A field's array borrowed from the particles, or an extra array a method publishes to the
/// frames ([`crate::io::ExtraArray`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Column<'a, const D: usize> {
    Vector(&'a [Vector<D>]),
    Scalar(&'a [f64]),
    Code(&'a [Kind]),
    Flag(&'a [bool]),
}

impl<'a, const D: usize> Column<'a, D> {
    pub fn element(&self) -> Element {
        match self {
            Column::Vector(_) => Element::Vector,
            Column::Scalar(_) => Element::Scalar,
            Column::Code(_) => Element::Code,
            Column::Flag(_) => Element::Flag,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        match self {
            Column::Vector(v) => v.len(),
            Column::Scalar(v) => v.len(),
            Column::Code(v) => v.len(),
            Column::Flag(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A copy without the dimension: vectors flattened row-major, kinds as their codes.
    pub fn values(&self) -> Values {
        match self {
            Column::Vector(v) => Values::Vector(v.iter().flat_map(|x| x.iter().copied()).collect()),
            Column::Scalar(v) => Values::Scalar(v.to_vec()),
            Column::Code(v) => Values::Code(v.iter().map(|k| k.code()).collect()),
            Column::Flag(v) => Values::Flag(v.to_vec()),
        }
    }
}

/// A field's array of the particles, to change.
#[derive(Debug)]
pub enum ColumnMut<'a, const D: usize> {
    Vector(&'a mut Vec<Vector<D>>),
    Scalar(&'a mut Vec<f64>),
    Code(&'a mut Vec<Kind>),
    Flag(&'a mut Vec<bool>),
}

impl<const D: usize> ColumnMut<'_, D> {
    /// Shortens the array to `n` entries, or fills it up to `n` with the value of a particle at
    /// rest: zero vector, zero, fluid, false.
    pub fn resize_at_rest(self, n: usize) {
        match self {
            ColumnMut::Vector(v) => v.resize(n, Vector::zeros()),
            ColumnMut::Scalar(v) => v.resize(n, 0.0),
            ColumnMut::Code(v) => v.resize(n, Kind::Fluid),
            ColumnMut::Flag(v) => v.resize(n, false),
        }
    }

    /// Keeps the entries for which `keep` is true (entries past its end are kept), in order.
    pub fn retain(self, keep: &[bool]) {
        fn filter<T>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap_or(&true));
        }
        match self {
            ColumnMut::Vector(v) => filter(v, keep),
            ColumnMut::Scalar(v) => filter(v, keep),
            ColumnMut::Code(v) => filter(v, keep),
            ColumnMut::Flag(v) => filter(v, keep),
        }
    }

    /// Replaces the array with `values` (of the same element). A vector array must have a
    /// multiple of `D` numbers and every kind code must be known; the message says otherwise.
    pub fn set(self, values: Values) -> std::result::Result<(), String> {
        match (self, values) {
            (ColumnMut::Vector(v), Values::Vector(flat)) => {
                if flat.len() % D != 0 {
                    return Err(format!("{} numbers, not a multiple of the dimension {D}", flat.len()));
                }
                *v = flat.chunks_exact(D).map(Vector::<D>::from_column_slice).collect();
            }
            (ColumnMut::Scalar(v), Values::Scalar(x)) => *v = x,
            (ColumnMut::Code(v), Values::Code(codes)) => {
                let mut kinds = Vec::with_capacity(codes.len());
                for (i, &code) in codes.iter().enumerate() {
                    kinds.push(Kind::from_code(code).ok_or_else(|| format!("particle {i} has an unknown kind {code}"))?);
                }
                *v = kinds;
            }
            (ColumnMut::Flag(v), Values::Flag(x)) => *v = x,
            (column, values) => {
                return Err(format!("{:?} values for a {:?} field", values.element(), column.element()));
            }
        }
        Ok(())
    }

    pub fn element(&self) -> Element {
        match self {
            ColumnMut::Vector(_) => Element::Vector,
            ColumnMut::Scalar(_) => Element::Scalar,
            ColumnMut::Code(_) => Element::Code,
            ColumnMut::Flag(_) => Element::Flag,
        }
    }
}

/// A field's values without the dimension: what a checkpoint holds and Python receives.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// N × D, row-major.
    Vector(Vec<f64>),
    Scalar(Vec<f64>),
    /// [`Kind::code`] of each particle.
    Code(Vec<u8>),
    Flag(Vec<bool>),
}

impl Values {
    pub fn element(&self) -> Element {
        match self {
            Values::Vector(_) => Element::Vector,
            Values::Scalar(_) => Element::Scalar,
            Values::Code(_) => Element::Code,
            Values::Flag(_) => Element::Flag,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_only_the_position_is_the_points() {
        for (i, a) in FIELDS.iter().enumerate() {
            assert!(FIELDS[..i].iter().all(|b| b.name != a.name && b.python != a.python), "{} twice", a.name);
        }
        let points: Vec<_> = FIELDS.iter().filter(|f| f.frames == InFrames::Points).map(|f| f.name).collect();
        assert_eq!(points, ["position"], "the frames' points are the positions, and only they");
        assert_eq!(FIELDS[0].element, Element::Vector, "the position comes first: `Particles::len` counts it");
    }

    #[test]
    fn setting_a_column_checks_its_values() {
        let mut kinds = vec![Kind::Wall];
        ColumnMut::<2>::Code(&mut kinds).set(Values::Code(vec![0, 2])).unwrap();
        assert_eq!(kinds, [Kind::Fluid, Kind::Dummy]);
        let err = ColumnMut::<2>::Code(&mut kinds).set(Values::Code(vec![0, 7])).unwrap_err();
        assert!(err.contains("particle 1") && err.contains("kind 7"), "{err}");
        let mut vectors = Vec::new();
        ColumnMut::<2>::Vector(&mut vectors).set(Values::Vector(vec![1.0, 2.0, 3.0, 4.0])).unwrap();
        assert_eq!(vectors, [Vector::<2>::new(1.0, 2.0), Vector::<2>::new(3.0, 4.0)]);
        assert!(ColumnMut::<2>::Vector(&mut vectors).set(Values::Vector(vec![1.0])).is_err());
        assert!(ColumnMut::<2>::Flag(&mut Vec::new()).set(Values::Scalar(vec![1.0])).is_err());
    }
}
