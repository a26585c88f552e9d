//! Reading the particle file back: the frame times ([`read_times`]) and one frame with every
//! field the frames write and every extra array ([`read_frame`]).

use std::path::Path;

use hdf5::File;

use super::h5::{Context, read_one, read_range, read_rows, to_index};
use super::layout::{FrameColumn, Layout, PointArray, Storage};
use crate::io::{OutputError, OutputResult};
use crate::model::fields::{FIELDS, InFrames, particle_fields};

/// The type of one element of a field of [`FrameData`], as the frames store it.
macro_rules! frame_element {
    (Vector) => { [f64; 3] };
    (Scalar) => { f64 };
    (Code) => { u8 };
    (Flag) => { u8 };
}

/// Expands the field list into [`FrameData`].
macro_rules! define_frame_data {
    ($( $(#[doc = $doc:literal])* $name:ident: $element:ident { $($about:tt)* } ),* $(,)?) => {
        /// One frame read back from a [`ParticleFile`](super::ParticleFile): one array per field of
        /// the field list ([`FIELDS`]) as the frames store it ([`FrameColumn`]). Vectors always
        /// have three components (z = 0 for a 2D run); `kind` holds
        /// [`crate::model::particles::Kind::code`], `free_surface` 0 or 1. A field the frames do
        /// not write reads back empty.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct FrameData {
            /// Simulated time of the frame [s].
            pub time: f64,
            $( $(#[doc = $doc])* pub $name: Vec<frame_element!($element)>, )*
            /// The extra arrays a method published ([`super::ExtraArray`]), by name.
            pub extra: Vec<ExtraData>,
        }

        impl FrameData {
            /// Every field's array, to fill, in the order of [`FIELDS`].
            fn columns_mut(&mut self) -> [FrameColumnMut<'_>; FIELDS.len()] {
                [$( FrameColumnMut::$element(&mut self.$name), )*]
            }
        }
    };
}

particle_fields!(define_frame_data);

/// An extra array of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtraData {
    pub name: String,
    pub values: FrameColumn,
}

/// A field's array of a [`FrameData`], to fill.
enum FrameColumnMut<'a> {
    Vector(&'a mut Vec<[f64; 3]>),
    Scalar(&'a mut Vec<f64>),
    Code(&'a mut Vec<u8>),
    Flag(&'a mut Vec<u8>),
}

impl FrameColumnMut<'_> {
    /// Fills the array with `values`; false if they are stored otherwise than the field.
    fn set(self, values: FrameColumn) -> bool {
        match (self, values) {
            (FrameColumnMut::Vector(v), FrameColumn::Vector(x)) => *v = x,
            (FrameColumnMut::Scalar(v), FrameColumn::Scalar(x)) => *v = x,
            (FrameColumnMut::Code(v) | FrameColumnMut::Flag(v), FrameColumn::Byte(x)) => *v = x,
            _ => return false,
        }
        true
    }
}

impl FrameData {
    /// Number of particles in the frame.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// What a failed open for reading says: a file still being written by `cmps run` is locked.
const OPEN_FOR_READING: &str = "opening the file (if it is locked because `cmps run` is still \
     writing it, wait for the run to end, or set HDF5_USE_FILE_LOCKING=FALSE to read the frames \
     written so far)";

/// Times of all frames of a file written by [`ParticleFile`](super::ParticleFile).
pub fn read_times(path: &Path) -> OutputResult<Vec<f64>> {
    let file = File::open(path).context(path, OPEN_FOR_READING)?;
    let layout = Layout::open(path, &file)?;
    let frames = layout.frame_count(path)?;
    read_range(&layout.values, 0, frames).context(path, "reading Steps/Values")
}

/// Frame `index` (0-based, in write order) of a file written by
/// [`ParticleFile`](super::ParticleFile).
pub fn read_frame(path: &Path, index: usize) -> OutputResult<FrameData> {
    let file = File::open(path).context(path, OPEN_FOR_READING)?;
    let layout = Layout::open(path, &file)?;
    let frames = layout.frame_count(path)?;
    if index >= frames {
        return Err(OutputError::invalid(path, format!("frame {index} requested, the file has {frames}")));
    }
    let part = to_index(path, read_one(&layout.part_offsets, index), "Steps/PartOffsets")?;
    let n = to_index(path, read_one(&layout.number_of_points, part), "NumberOfPoints")?;
    let first = to_index(path, read_one(&layout.point_offsets, index), "Steps/PointOffsets")?;
    let mut frame = FrameData {
        time: read_one(&layout.values, index).context(path, "reading Steps/Values")?,
        ..FrameData::default()
    };
    let mut point_data = layout.point_data.iter();
    for (field, column) in FIELDS.iter().zip(frame.columns_mut()) {
        let values = match field.frames {
            InFrames::Points => FrameColumn::Vector(read_rows(&layout.points, first, n).context(path, "reading Points")?),
            InFrames::PointData => match point_data.next() {
                Some(array) => read_array(path, array, index, n)?,
                None => return Err(OutputError::invalid(path, format!("no point data array {}", field.name))),
            },
            InFrames::Omitted => continue,
        };
        if !column.set(values) {
            return Err(OutputError::invalid(path, format!("PointData/{} is not stored as the field is", field.name)));
        }
    }
    for array in &layout.extra {
        frame.extra.push(ExtraData { name: array.name.clone(), values: read_array(path, array, index, n)? });
    }
    Ok(frame)
}

/// The `n` values of frame `index` of a point data array.
fn read_array(path: &Path, array: &PointArray, index: usize, n: usize) -> OutputResult<FrameColumn> {
    let at = to_index(path, read_one(&array.offsets, index), &format!("Steps/PointDataOffsets/{}", array.name))?;
    let what = format!("reading PointData/{}", array.name);
    Ok(match array.storage {
        Storage::Vector => FrameColumn::Vector(read_rows(&array.data, at, n).context(path, &what)?),
        Storage::Scalar => FrameColumn::Scalar(read_range(&array.data, at, n).context(path, &what)?),
        Storage::Byte => FrameColumn::Byte(read_range(&array.data, at, n).context(path, &what)?),
    })
}
