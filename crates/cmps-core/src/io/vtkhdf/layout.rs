//! The particle file on disk: a VTKHDF 2.x transient `PolyData`, the names of its datasets, and
//! the open handles to them (`Layout`) with what the committed frames occupy (`Extent`).
//!
//! ParaView (5.12+) and VTK (9.3+) open the file with `vtkHDFReader` as a time series; each particle
//! is a vertex cell. The layout is the one VTK's own `vtkHDFWriter` produces for a transient
//! poly data with a single part per time step:
//!
//! ```text
//! /VTKHDF                          attrs Version = [2, 0] (int64), Type = "PolyData" (fixed ASCII)
//!   NumberOfPoints     (parts)                 particles in each frame
//!   Points             (points, 3)  f64        2D positions padded with z = 0
//!   Vertices/NumberOfCells, NumberOfConnectivityIds   (parts)    = particles in the frame
//!   Vertices/Offsets      (cells + parts)  i64  0, 1, …, n per frame (n + 1 entries)
//!   Vertices/Connectivity (cells)          i64  0, 1, …, n - 1 per frame (frame-local point ids)
//!   Lines/, Polygons/, Strips/   the same four datasets, with no cells (one `0` offset per frame)
//!   PointData/velocity (points, 3) f64, pressure f64, number_density f64, kind u8, free_surface u8
//!             then the extra arrays, if any, in the order they were declared
//!   CellData/, FieldData/          empty
//!   Steps                          attr NSteps (int64)
//!     Values (nsteps) f64          time of each frame
//!     PartOffsets, NumberOfParts, PointOffsets (nsteps)
//!     CellOffsets, ConnectivityIdOffsets (nsteps, 4)   one column per topology above
//!     PointDataOffsets/<array> (nsteps)
//! ```
//!
//! The point data arrays are the fields of the field list ([`crate::model::fields::FIELDS`])
//! that the frames write, in its order and by its names; a vector is stored with three
//! components (2D padded with 0), a scalar as f64, a kind code or a flag as u8. The extra arrays
//! a method publishes ([`super::ExtraArray`]) follow, stored the same way.
//!
//! Every dataset is chunked with an unlimited first dimension and grows by one frame per
//! [`ParticleFile::write_frame`](super::ParticleFile::write_frame), so the particle count may
//! change from frame to frame. A frame is committed by bumping `Steps/NSteps` after all its data
//! is written, then the file is flushed: readers (VTK's included) only look at the first `NSteps`
//! steps, so data of a frame cut short by a crash is ignored, and
//! [`ParticleFile::open_append`](super::ParticleFile::open_append) trims it away.

use std::path::Path;

use hdf5::types::FixedAscii;
use hdf5::{Dataset, File, Group};

use super::h5::{Context, new_1d, new_2d, read_one, read_row, to_index};
use crate::io::{OutputError, OutputResult};
use crate::model::fields::{Column, Element, FIELDS, InFrames};

/// VTKHDF version written. Transient `PolyData` came with 2.0; nothing newer is used.
pub(super) const VERSION: [i64; 2] = [2, 0];
/// Value of the `Type` attribute (exactly 8 bytes, stored as a fixed-length ASCII string).
const TYPE: &str = "PolyData";
/// The four poly data topologies, in the order of the columns of `CellOffsets`.
pub(super) const TOPOLOGIES: [&str; 4] = ["Vertices", "Lines", "Polygons", "Strips"];
/// Rows per chunk of the per-particle datasets.
const PARTICLE_CHUNK: usize = 4096;
/// Rows per chunk of the per-frame datasets.
const FRAME_CHUNK: usize = 256;

/// The names of the groups, datasets and attributes, as VTKHDF spells them.
mod name {
    pub const ROOT: &str = "VTKHDF";
    pub const VERSION: &str = "Version";
    pub const TYPE: &str = "Type";
    pub const NUMBER_OF_POINTS: &str = "NumberOfPoints";
    pub const POINTS: &str = "Points";
    pub const NUMBER_OF_CELLS: &str = "NumberOfCells";
    pub const NUMBER_OF_CONNECTIVITY_IDS: &str = "NumberOfConnectivityIds";
    pub const OFFSETS: &str = "Offsets";
    pub const CONNECTIVITY: &str = "Connectivity";
    pub const POINT_DATA: &str = "PointData";
    pub const CELL_DATA: &str = "CellData";
    pub const FIELD_DATA: &str = "FieldData";
    pub const STEPS: &str = "Steps";
    pub const N_STEPS: &str = "NSteps";
    pub const POINT_DATA_OFFSETS: &str = "PointDataOffsets";
    pub const VALUES: &str = "Values";
    pub const PART_OFFSETS: &str = "PartOffsets";
    pub const NUMBER_OF_PARTS: &str = "NumberOfParts";
    pub const POINT_OFFSETS: &str = "PointOffsets";
    pub const CELL_OFFSETS: &str = "CellOffsets";
    pub const CONNECTIVITY_ID_OFFSETS: &str = "ConnectivityIdOffsets";
}
pub(super) use name::N_STEPS;

/// How a point data array is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Storage {
    /// `f64`, three components (2D vectors padded with 0).
    Vector,
    /// `f64`, one component.
    Scalar,
    /// `u8`, one component.
    Byte,
}

impl Storage {
    pub(super) fn of(element: Element) -> Self {
        match element {
            Element::Vector => Storage::Vector,
            Element::Scalar => Storage::Scalar,
            Element::Code | Element::Flag => Storage::Byte,
        }
    }

    /// The storage of an existing dataset, if it is one of ours.
    fn of_dataset(ds: &Dataset) -> Option<Self> {
        let dtype = ds.dtype().ok()?;
        match ds.shape().as_slice() {
            [_, 3] if dtype.is::<f64>() => Some(Storage::Vector),
            [_] if dtype.is::<f64>() => Some(Storage::Scalar),
            [_] if dtype.is::<u8>() => Some(Storage::Byte),
            _ => None,
        }
    }
}

/// A point data array as the frames store it: vectors with three components (z = 0 in 2D),
/// kind codes ([`crate::model::particles::Kind::code`]) and flags (0 or 1) as bytes.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameColumn {
    Vector(Vec<[f64; 3]>),
    Scalar(Vec<f64>),
    Byte(Vec<u8>),
}

impl FrameColumn {
    /// A particle field's (or an extra array's) values as the frames store them.
    pub fn of<const D: usize>(column: Column<'_, D>) -> Self {
        match column {
            Column::Vector(v) => FrameColumn::Vector(v.iter().map(pad).collect()),
            Column::Scalar(v) => FrameColumn::Scalar(v.to_vec()),
            Column::Code(v) => FrameColumn::Byte(v.iter().map(|k| k.code()).collect()),
            Column::Flag(v) => FrameColumn::Byte(v.iter().map(|&f| u8::from(f)).collect()),
        }
    }

    pub fn len(&self) -> usize {
        match self {
            FrameColumn::Vector(v) => v.len(),
            FrameColumn::Scalar(v) => v.len(),
            FrameColumn::Byte(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A `D`-vector with three components, padded with 0 (D ≤ 3; the writer checks).
pub(super) fn pad<const D: usize>(v: &nalgebra::SVector<f64, D>) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    out
}

/// How much of the flattened datasets the first `frames` frames occupy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Extent {
    pub(super) frames: usize,
    /// Entries of `NumberOfPoints` and of each topology's `NumberOf*` datasets.
    pub(super) parts: usize,
    /// Rows of `Points` and of each point data array.
    pub(super) points: usize,
    /// Vertex cells; `Vertices/Offsets` has `vertices + parts` entries.
    pub(super) vertices: usize,
    /// Entries of `Vertices/Connectivity`.
    pub(super) connectivity: usize,
}

/// The four datasets describing one topology (see [`TOPOLOGIES`]).
pub(super) struct Topology {
    pub(super) number_of_cells: Dataset,
    pub(super) number_of_connectivity_ids: Dataset,
    pub(super) offsets: Dataset,
    pub(super) connectivity: Dataset,
}

/// One point data array: `PointData/<name>` and its `Steps/PointDataOffsets/<name>`.
pub(super) struct PointArray {
    pub(super) name: String,
    pub(super) storage: Storage,
    pub(super) data: Dataset,
    pub(super) offsets: Dataset,
}

/// Open handles to every dataset of the layout.
pub(super) struct Layout {
    pub(super) steps: Group,
    pub(super) number_of_points: Dataset,
    pub(super) points: Dataset,
    /// In the order of [`TOPOLOGIES`].
    pub(super) topologies: Vec<Topology>,
    /// The fields the frames write as point data, in the order of [`FIELDS`].
    pub(super) point_data: Vec<PointArray>,
    /// The extra arrays: in the order declared in a new file, by name in an opened one.
    pub(super) extra: Vec<PointArray>,
    pub(super) values: Dataset,
    pub(super) part_offsets: Dataset,
    pub(super) number_of_parts: Dataset,
    pub(super) point_offsets: Dataset,
    pub(super) cell_offsets: Dataset,
    pub(super) connectivity_id_offsets: Dataset,
}

/// The point data fields, with how they are stored.
pub(super) fn point_data_fields() -> impl Iterator<Item = (&'static str, Storage)> {
    FIELDS.iter().filter(|f| f.frames == InFrames::PointData).map(|f| (f.name, Storage::of(f.element)))
}

impl Layout {
    /// Creates the groups, attributes and (empty) datasets in a new file, with point data arrays
    /// for the fields and then for `extra` (name and storage each).
    pub(super) fn create(file: &File, extra: &[(&str, Storage)]) -> hdf5::Result<Self> {
        let root = file.create_group(name::ROOT)?;
        root.new_attr_builder().with_data(&VERSION[..]).create(name::VERSION)?;
        let kind = FixedAscii::<8>::from_ascii(TYPE).map_err(|e| hdf5::Error::from(e.to_string()))?;
        root.new_attr::<FixedAscii<8>>().create(name::TYPE)?.write_scalar(&kind)?;

        let number_of_points = new_1d::<i64>(&root, name::NUMBER_OF_POINTS, FRAME_CHUNK)?;
        let points = new_2d::<f64>(&root, name::POINTS, 3, PARTICLE_CHUNK)?;
        let mut topologies = Vec::with_capacity(TOPOLOGIES.len());
        for topology in TOPOLOGIES {
            let group = root.create_group(topology)?;
            topologies.push(Topology {
                number_of_cells: new_1d::<i64>(&group, name::NUMBER_OF_CELLS, FRAME_CHUNK)?,
                number_of_connectivity_ids: new_1d::<i64>(&group, name::NUMBER_OF_CONNECTIVITY_IDS, FRAME_CHUNK)?,
                offsets: new_1d::<i64>(&group, name::OFFSETS, PARTICLE_CHUNK)?,
                connectivity: new_1d::<i64>(&group, name::CONNECTIVITY, PARTICLE_CHUNK)?,
            });
        }
        let mut arrays: Vec<(&str, Storage)> = point_data_fields().collect();
        arrays.extend_from_slice(extra);
        let point_group = root.create_group(name::POINT_DATA)?;
        let mut data = Vec::with_capacity(arrays.len());
        for &(array, storage) in &arrays {
            data.push(match storage {
                Storage::Vector => new_2d::<f64>(&point_group, array, 3, PARTICLE_CHUNK)?,
                Storage::Scalar => new_1d::<f64>(&point_group, array, PARTICLE_CHUNK)?,
                Storage::Byte => new_1d::<u8>(&point_group, array, PARTICLE_CHUNK)?,
            });
        }
        root.create_group(name::CELL_DATA)?;
        root.create_group(name::FIELD_DATA)?;

        let steps = root.create_group(name::STEPS)?;
        steps.new_attr::<i64>().create(name::N_STEPS)?.write_scalar(&0_i64)?;
        let offsets_group = steps.create_group(name::POINT_DATA_OFFSETS)?;
        let mut point_data = Vec::with_capacity(arrays.len());
        for (&(array, storage), data) in arrays.iter().zip(data) {
            let offsets = new_1d::<i64>(&offsets_group, array, FRAME_CHUNK)?;
            point_data.push(PointArray { name: array.to_string(), storage, data, offsets });
        }
        let extra = point_data.split_off(arrays.len() - extra.len());
        Ok(Self {
            number_of_points,
            points,
            topologies,
            point_data,
            extra,
            values: new_1d::<f64>(&steps, name::VALUES, FRAME_CHUNK)?,
            part_offsets: new_1d::<i64>(&steps, name::PART_OFFSETS, FRAME_CHUNK)?,
            number_of_parts: new_1d::<i64>(&steps, name::NUMBER_OF_PARTS, FRAME_CHUNK)?,
            point_offsets: new_1d::<i64>(&steps, name::POINT_OFFSETS, FRAME_CHUNK)?,
            cell_offsets: new_2d::<i64>(&steps, name::CELL_OFFSETS, TOPOLOGIES.len(), FRAME_CHUNK)?,
            connectivity_id_offsets: new_2d::<i64>(&steps, name::CONNECTIVITY_ID_OFFSETS, TOPOLOGIES.len(), FRAME_CHUNK)?,
            steps,
        })
    }

    /// Opens the layout of an existing file, checking that it is a transient VTKHDF `PolyData`
    /// with every point data field; the other point data arrays are its extra arrays.
    pub(super) fn open(path: &Path, file: &File) -> OutputResult<Self> {
        let not_ours = |what: &str| OutputError::invalid(path, format!("not a cmps VTKHDF particle file: {what}"));
        let root = file.group(name::ROOT).map_err(|_| not_ours("no /VTKHDF group"))?;
        let kind = root
            .attr(name::TYPE)
            .and_then(|a| a.read_scalar::<FixedAscii<8>>())
            .map_err(|_| not_ours("no readable Type attribute"))?;
        if kind.as_str() != TYPE {
            return Err(not_ours(&format!("Type is {:?}, not {TYPE:?}", kind.as_str())));
        }
        let version: Vec<i64> = root
            .attr(name::VERSION)
            .and_then(|a| a.read_raw())
            .map_err(|_| not_ours("no readable Version attribute"))?;
        if version.first() != Some(&VERSION[0]) {
            return Err(not_ours(&format!("VTKHDF version {version:?}, expected {}.x", VERSION[0])));
        }
        let group = |parent: &Group, name: &str| parent.group(name).map_err(|_| not_ours(&format!("no group {name}")));
        let dataset = |parent: &Group, name: &str| parent.dataset(name).map_err(|_| not_ours(&format!("no dataset {name}")));

        let mut topologies = Vec::with_capacity(TOPOLOGIES.len());
        for topology in TOPOLOGIES {
            let g = group(&root, topology)?;
            topologies.push(Topology {
                number_of_cells: dataset(&g, name::NUMBER_OF_CELLS)?,
                number_of_connectivity_ids: dataset(&g, name::NUMBER_OF_CONNECTIVITY_IDS)?,
                offsets: dataset(&g, name::OFFSETS)?,
                connectivity: dataset(&g, name::CONNECTIVITY)?,
            });
        }
        let point_group = group(&root, name::POINT_DATA)?;
        let steps = group(&root, name::STEPS)?;
        let offsets_group = group(&steps, name::POINT_DATA_OFFSETS)?;
        let array = |array: &str, storage: Option<Storage>| -> OutputResult<PointArray> {
            let data = dataset(&point_group, array)?;
            let storage = storage.or_else(|| Storage::of_dataset(&data)).ok_or_else(|| {
                not_ours(&format!("PointData/{array} is neither an f64 scalar, an f64 3-vector nor a u8 array"))
            })?;
            let offsets = dataset(&offsets_group, array)?;
            Ok(PointArray { name: array.to_string(), storage, data, offsets })
        };
        let point_data = point_data_fields().map(|(f, storage)| array(f, Some(storage))).collect::<OutputResult<Vec<_>>>()?;
        let mut names = point_group.member_names().context(path, "listing PointData")?;
        names.sort();
        let extra = names
            .iter()
            .filter(|n| point_data.iter().all(|a| a.name != **n))
            .map(|n| array(n, None))
            .collect::<OutputResult<Vec<_>>>()?;
        Ok(Self {
            number_of_points: dataset(&root, name::NUMBER_OF_POINTS)?,
            points: dataset(&root, name::POINTS)?,
            topologies,
            point_data,
            extra,
            values: dataset(&steps, name::VALUES)?,
            part_offsets: dataset(&steps, name::PART_OFFSETS)?,
            number_of_parts: dataset(&steps, name::NUMBER_OF_PARTS)?,
            point_offsets: dataset(&steps, name::POINT_OFFSETS)?,
            cell_offsets: dataset(&steps, name::CELL_OFFSETS)?,
            connectivity_id_offsets: dataset(&steps, name::CONNECTIVITY_ID_OFFSETS)?,
            steps,
        })
    }

    /// Every point data array: the fields', then the extra ones.
    pub(super) fn arrays(&self) -> impl Iterator<Item = &PointArray> {
        self.point_data.iter().chain(&self.extra)
    }

    /// The committed frame count, `Steps/NSteps`.
    pub(super) fn frame_count(&self, path: &Path) -> OutputResult<usize> {
        let n = self.steps.attr(name::N_STEPS).and_then(|a| a.read_scalar::<i64>()).context(path, "reading Steps/NSteps")?;
        to_index(path, Ok(n), "Steps/NSteps")
    }

    /// What the first `frames` frames occupy, from the `Steps` offsets of the last of them.
    pub(super) fn extent(&self, path: &Path, frames: usize) -> OutputResult<Extent> {
        let Some(last) = frames.checked_sub(1) else {
            return Ok(Extent::default());
        };
        let index = |ds: &Dataset, i: usize, what: &str| to_index(path, read_one(ds, i), what);
        let part = index(&self.part_offsets, last, "Steps/PartOffsets")?;
        let parts = part + index(&self.number_of_parts, last, "Steps/NumberOfParts")?;
        if parts != part + 1 {
            return Err(OutputError::invalid(path, "a frame with more than one part: not written by cmps"));
        }
        let vertices = &self.topologies[0];
        let cell_row = read_row(&self.cell_offsets, last).context(path, "reading Steps/CellOffsets")?;
        let conn_row = read_row(&self.connectivity_id_offsets, last).context(path, "reading Steps/ConnectivityIdOffsets")?;
        Ok(Extent {
            frames,
            parts,
            points: index(&self.point_offsets, last, "Steps/PointOffsets")? + index(&self.number_of_points, part, "NumberOfPoints")?,
            vertices: to_index(path, Ok(cell_row[0]), "Steps/CellOffsets")?
                + index(&vertices.number_of_cells, part, "Vertices/NumberOfCells")?,
            connectivity: to_index(path, Ok(conn_row[0]), "Steps/ConnectivityIdOffsets")?
                + index(&vertices.number_of_connectivity_ids, part, "Vertices/NumberOfConnectivityIds")?,
        })
    }
}
