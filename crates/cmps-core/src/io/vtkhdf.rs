//! Particle frames of a run in one HDF5 file, laid out as a VTKHDF 2.x transient `PolyData`.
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
//!   CellData/, FieldData/          empty
//!   Steps                          attr NSteps (int64)
//!     Values (nsteps) f64          time of each frame
//!     PartOffsets, NumberOfParts, PointOffsets (nsteps)
//!     CellOffsets, ConnectivityIdOffsets (nsteps, 4)   one column per topology above
//!     PointDataOffsets/<array> (nsteps)
//! ```
//!
//! Every dataset is chunked with an unlimited first dimension and grows by one frame per
//! [`ParticleFile::write_frame`], so the particle count may change from frame to frame. A frame is
//! committed by bumping `Steps/NSteps` after all its data is written, then the file is flushed:
//! readers (VTK's included) only look at the first `NSteps` steps, so data of a frame cut short by
//! a crash is ignored, and [`ParticleFile::open_append`] trims it away.

use std::path::{Path, PathBuf};

use hdf5::types::FixedAscii;
use hdf5::{Dataset, File, Group, H5Type};
use ndarray::ArrayView2;

use super::{OutputError, OutputResult};
use crate::model::particles::Particles;

/// VTKHDF version written. Transient `PolyData` came with 2.0; nothing newer is used.
const VERSION: [i64; 2] = [2, 0];
/// Value of the `Type` attribute (exactly 8 bytes, stored as a fixed-length ASCII string).
const TYPE: &str = "PolyData";
/// The four poly data topologies, in the order of the columns of `CellOffsets`.
const TOPOLOGIES: [&str; 4] = ["Vertices", "Lines", "Polygons", "Strips"];
/// Rows per chunk of the per-particle datasets.
const PARTICLE_CHUNK: usize = 4096;
/// Rows per chunk of the per-frame datasets.
const FRAME_CHUNK: usize = 256;

/// How a point data array is stored.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Field {
    /// `f64`, three components (2D vectors padded with 0).
    Vector,
    /// `f64`, one component.
    Scalar,
    /// `u8`, one component.
    Byte,
}

/// The point data arrays, by name. Their order is the order of [`Layout::point_data`].
const POINT_ARRAYS: [(&str, Field); 5] = [
    ("velocity", Field::Vector),
    ("pressure", Field::Scalar),
    ("number_density", Field::Scalar),
    ("kind", Field::Byte),
    ("free_surface", Field::Byte),
];

/// One frame read back from a [`ParticleFile`]. Vectors always have three components
/// (z = 0 for a 2D run); `kind` holds [`crate::model::particles::Kind::code`], `free_surface` 0 or 1.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameData {
    pub time: f64,
    pub position: Vec<[f64; 3]>,
    pub velocity: Vec<[f64; 3]>,
    pub pressure: Vec<f64>,
    pub number_density: Vec<f64>,
    pub kind: Vec<u8>,
    pub free_surface: Vec<u8>,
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

/// A VTKHDF particle file open for writing; see the [module docs](self) for the layout.
pub struct ParticleFile {
    path: PathBuf,
    file: File,
    layout: Layout,
    /// What the committed frames occupy; the next frame is appended right after.
    extent: Extent,
}

impl ParticleFile {
    /// Creates the file with no frames, replacing any file at `path`.
    pub fn create(path: &Path) -> OutputResult<Self> {
        let file = File::create(path).context(path, "creating the file")?;
        let layout = Layout::create(&file).context(path, "creating the VTKHDF layout")?;
        let mut this = Self {
            path: path.to_path_buf(),
            file,
            layout,
            extent: Extent::default(),
        };
        this.flush()?;
        Ok(this)
    }

    /// Opens a file written by [`ParticleFile`] to append frames after the ones it holds (for a
    /// resumed run). The file must exist. Data of a frame whose write was cut short is discarded.
    pub fn open_append(path: &Path) -> OutputResult<Self> {
        // HDF5 locks a file while any process has it open; say who usually holds it.
        let file = File::open_rw(path).context(
            path,
            "opening the file for appending (if the file is locked, close the program that \
             has it open, such as ParaView or an h5py session, and resume again)",
        )?;
        let layout = Layout::open(path, &file)?;
        let frames = layout.frame_count(path)?;
        let extent = layout.extent(path, frames)?;
        let mut this = Self {
            path: path.to_path_buf(),
            file,
            layout,
            extent,
        };
        this.layout
            .shrink_to(&this.extent)
            .context(path, "discarding uncommitted frame data")?;
        this.flush()?;
        Ok(this)
    }

    /// Drops the frames from the first one whose time is greater than `time` (or NaN) on, so a
    /// run resumed from a checkpoint at `time` does not leave later, stale frames behind. Frames
    /// are kept in the order they were written; the file does not shrink on disk.
    pub fn truncate_after(&mut self, time: f64) -> OutputResult<()> {
        let times = self.times()?;
        let keep = times
            .iter()
            .position(|&t| t > time || t.is_nan() || time.is_nan())
            .unwrap_or(times.len());
        if keep == self.extent.frames {
            return Ok(());
        }
        let extent = self.layout.extent(&self.path, keep)?;
        self.layout
            .shrink_to(&extent)
            .context(&self.path, "truncating frames")?;
        self.extent = extent;
        self.flush()
    }

    /// Appends one frame at `time` and flushes the file, so it stays readable should the run stop
    /// before the next frame.
    pub fn write_frame<const D: usize>(
        &mut self,
        time: f64,
        particles: &Particles<D>,
    ) -> OutputResult<()> {
        if D > 3 {
            return Err(OutputError::invalid(
                &self.path,
                format!("cannot write {D}-dimensional particles"),
            ));
        }
        let n = particles.len();
        let lengths = [
            particles.velocity.len(),
            particles.pressure.len(),
            particles.number_density.len(),
            particles.kind.len(),
            particles.free_surface.len(),
        ];
        if lengths.iter().any(|&len| len != n) {
            return Err(OutputError::invalid(
                &self.path,
                format!(
                    "particle fields have different lengths: {n} positions, {lengths:?} others"
                ),
            ));
        }
        let next = self
            .layout
            .append(&self.extent, time, particles)
            .context(&self.path, "writing a frame")?;
        self.extent = next;
        self.flush()
    }

    /// Number of frames in the file.
    pub fn frame_count(&self) -> usize {
        self.extent.frames
    }

    /// Times of the frames in the file, in order.
    pub fn times(&self) -> OutputResult<Vec<f64>> {
        read_range(&self.layout.values, 0, self.extent.frames)
            .context(&self.path, "reading Steps/Values")
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes HDF5's buffers to the file. [`write_frame`](Self::write_frame) already does.
    pub fn flush(&mut self) -> OutputResult<()> {
        self.file.flush().context(&self.path, "flushing")
    }
}

/// What a failed open for reading says: a file still being written by `cmps run` is locked.
const OPEN_FOR_READING: &str = "opening the file (if it is locked because `cmps run` is still \
     writing it, wait for the run to end, or set HDF5_USE_FILE_LOCKING=FALSE to read the frames \
     written so far)";

/// Times of all frames of a file written by [`ParticleFile`].
pub fn read_times(path: &Path) -> OutputResult<Vec<f64>> {
    let file = File::open(path).context(path, OPEN_FOR_READING)?;
    let layout = Layout::open(path, &file)?;
    let frames = layout.frame_count(path)?;
    read_range(&layout.values, 0, frames).context(path, "reading Steps/Values")
}

/// Frame `index` (0-based, in write order) of a file written by [`ParticleFile`].
pub fn read_frame(path: &Path, index: usize) -> OutputResult<FrameData> {
    let file = File::open(path).context(path, OPEN_FOR_READING)?;
    let layout = Layout::open(path, &file)?;
    let frames = layout.frame_count(path)?;
    if index >= frames {
        return Err(OutputError::invalid(
            path,
            format!("frame {index} requested, the file has {frames}"),
        ));
    }
    let part = to_index(
        path,
        read_one(&layout.part_offsets, index),
        "Steps/PartOffsets",
    )?;
    let n = to_index(
        path,
        read_one(&layout.number_of_points, part),
        "NumberOfPoints",
    )?;
    let first = to_index(
        path,
        read_one(&layout.point_offsets, index),
        "Steps/PointOffsets",
    )?;
    let mut frame = FrameData {
        time: read_one(&layout.values, index).context(path, "reading Steps/Values")?,
        position: read_rows(&layout.points, first, n).context(path, "reading Points")?,
        ..FrameData::default()
    };
    for ((name, _), (data, offsets)) in POINT_ARRAYS
        .iter()
        .zip(layout.point_data.iter().zip(&layout.point_data_offsets))
    {
        let at = to_index(path, read_one(offsets, index), name)?;
        let what = format!("reading PointData/{name}");
        match *name {
            "velocity" => frame.velocity = read_rows(data, at, n).context(path, &what)?,
            "pressure" => frame.pressure = read_range(data, at, n).context(path, &what)?,
            "number_density" => {
                frame.number_density = read_range(data, at, n).context(path, &what)?
            }
            "kind" => frame.kind = read_range(data, at, n).context(path, &what)?,
            _ => frame.free_surface = read_range(data, at, n).context(path, &what)?,
        }
    }
    Ok(frame)
}

/// How much of the flattened datasets the first `frames` frames occupy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Extent {
    frames: usize,
    /// Entries of `NumberOfPoints` and of each topology's `NumberOf*` datasets.
    parts: usize,
    /// Rows of `Points` and of each point data array.
    points: usize,
    /// Vertex cells; `Vertices/Offsets` has `vertices + parts` entries.
    vertices: usize,
    /// Entries of `Vertices/Connectivity`.
    connectivity: usize,
}

/// The four datasets describing one topology (see [`TOPOLOGIES`]).
struct Topology {
    number_of_cells: Dataset,
    number_of_connectivity_ids: Dataset,
    offsets: Dataset,
    connectivity: Dataset,
}

/// Open handles to every dataset of the layout.
struct Layout {
    steps: Group,
    number_of_points: Dataset,
    points: Dataset,
    /// In the order of [`TOPOLOGIES`].
    topologies: Vec<Topology>,
    /// In the order of [`POINT_ARRAYS`].
    point_data: Vec<Dataset>,
    values: Dataset,
    part_offsets: Dataset,
    number_of_parts: Dataset,
    point_offsets: Dataset,
    cell_offsets: Dataset,
    connectivity_id_offsets: Dataset,
    /// In the order of [`POINT_ARRAYS`].
    point_data_offsets: Vec<Dataset>,
}

impl Layout {
    /// Creates the groups, attributes and (empty) datasets in a new file.
    fn create(file: &File) -> hdf5::Result<Self> {
        let root = file.create_group("VTKHDF")?;
        root.new_attr_builder()
            .with_data(&VERSION[..])
            .create("Version")?;
        let kind =
            FixedAscii::<8>::from_ascii(TYPE).map_err(|e| hdf5::Error::from(e.to_string()))?;
        root.new_attr::<FixedAscii<8>>()
            .create("Type")?
            .write_scalar(&kind)?;

        let number_of_points = new_1d::<i64>(&root, "NumberOfPoints", FRAME_CHUNK)?;
        let points = new_2d::<f64>(&root, "Points", 3, PARTICLE_CHUNK)?;
        let mut topologies = Vec::with_capacity(TOPOLOGIES.len());
        for name in TOPOLOGIES {
            let group = root.create_group(name)?;
            topologies.push(Topology {
                number_of_cells: new_1d::<i64>(&group, "NumberOfCells", FRAME_CHUNK)?,
                number_of_connectivity_ids: new_1d::<i64>(
                    &group,
                    "NumberOfConnectivityIds",
                    FRAME_CHUNK,
                )?,
                offsets: new_1d::<i64>(&group, "Offsets", PARTICLE_CHUNK)?,
                connectivity: new_1d::<i64>(&group, "Connectivity", PARTICLE_CHUNK)?,
            });
        }
        let point_group = root.create_group("PointData")?;
        let mut point_data = Vec::with_capacity(POINT_ARRAYS.len());
        for (name, field) in POINT_ARRAYS {
            point_data.push(match field {
                Field::Vector => new_2d::<f64>(&point_group, name, 3, PARTICLE_CHUNK)?,
                Field::Scalar => new_1d::<f64>(&point_group, name, PARTICLE_CHUNK)?,
                Field::Byte => new_1d::<u8>(&point_group, name, PARTICLE_CHUNK)?,
            });
        }
        root.create_group("CellData")?;
        root.create_group("FieldData")?;

        let steps = root.create_group("Steps")?;
        steps
            .new_attr::<i64>()
            .create("NSteps")?
            .write_scalar(&0_i64)?;
        let offsets_group = steps.create_group("PointDataOffsets")?;
        let mut point_data_offsets = Vec::with_capacity(POINT_ARRAYS.len());
        for (name, _) in POINT_ARRAYS {
            point_data_offsets.push(new_1d::<i64>(&offsets_group, name, FRAME_CHUNK)?);
        }
        Ok(Self {
            number_of_points,
            points,
            topologies,
            point_data,
            values: new_1d::<f64>(&steps, "Values", FRAME_CHUNK)?,
            part_offsets: new_1d::<i64>(&steps, "PartOffsets", FRAME_CHUNK)?,
            number_of_parts: new_1d::<i64>(&steps, "NumberOfParts", FRAME_CHUNK)?,
            point_offsets: new_1d::<i64>(&steps, "PointOffsets", FRAME_CHUNK)?,
            cell_offsets: new_2d::<i64>(&steps, "CellOffsets", TOPOLOGIES.len(), FRAME_CHUNK)?,
            connectivity_id_offsets: new_2d::<i64>(
                &steps,
                "ConnectivityIdOffsets",
                TOPOLOGIES.len(),
                FRAME_CHUNK,
            )?,
            point_data_offsets,
            steps,
        })
    }

    /// Opens the layout of an existing file, checking that it is a transient VTKHDF `PolyData`.
    fn open(path: &Path, file: &File) -> OutputResult<Self> {
        let not_ours = |what: &str| {
            OutputError::invalid(path, format!("not a cmps VTKHDF particle file: {what}"))
        };
        let root = file
            .group("VTKHDF")
            .map_err(|_| not_ours("no /VTKHDF group"))?;
        let kind = root
            .attr("Type")
            .and_then(|a| a.read_scalar::<FixedAscii<8>>())
            .map_err(|_| not_ours("no readable Type attribute"))?;
        if kind.as_str() != TYPE {
            return Err(not_ours(&format!(
                "Type is {:?}, not {TYPE:?}",
                kind.as_str()
            )));
        }
        let version: Vec<i64> = root
            .attr("Version")
            .and_then(|a| a.read_raw())
            .map_err(|_| not_ours("no readable Version attribute"))?;
        if version.first() != Some(&VERSION[0]) {
            return Err(not_ours(&format!(
                "VTKHDF version {version:?}, expected {}.x",
                VERSION[0]
            )));
        }
        let group = |parent: &Group, name: &str| {
            parent
                .group(name)
                .map_err(|_| not_ours(&format!("no group {name}")))
        };
        let dataset = |parent: &Group, name: &str| {
            parent
                .dataset(name)
                .map_err(|_| not_ours(&format!("no dataset {name}")))
        };

        let mut topologies = Vec::with_capacity(TOPOLOGIES.len());
        for name in TOPOLOGIES {
            let g = group(&root, name)?;
            topologies.push(Topology {
                number_of_cells: dataset(&g, "NumberOfCells")?,
                number_of_connectivity_ids: dataset(&g, "NumberOfConnectivityIds")?,
                offsets: dataset(&g, "Offsets")?,
                connectivity: dataset(&g, "Connectivity")?,
            });
        }
        let point_group = group(&root, "PointData")?;
        let steps = group(&root, "Steps")?;
        let offsets_group = group(&steps, "PointDataOffsets")?;
        let mut point_data = Vec::with_capacity(POINT_ARRAYS.len());
        let mut point_data_offsets = Vec::with_capacity(POINT_ARRAYS.len());
        for (name, _) in POINT_ARRAYS {
            point_data.push(dataset(&point_group, name)?);
            point_data_offsets.push(dataset(&offsets_group, name)?);
        }
        Ok(Self {
            number_of_points: dataset(&root, "NumberOfPoints")?,
            points: dataset(&root, "Points")?,
            topologies,
            point_data,
            values: dataset(&steps, "Values")?,
            part_offsets: dataset(&steps, "PartOffsets")?,
            number_of_parts: dataset(&steps, "NumberOfParts")?,
            point_offsets: dataset(&steps, "PointOffsets")?,
            cell_offsets: dataset(&steps, "CellOffsets")?,
            connectivity_id_offsets: dataset(&steps, "ConnectivityIdOffsets")?,
            point_data_offsets,
            steps,
        })
    }

    /// The committed frame count, `Steps/NSteps`.
    fn frame_count(&self, path: &Path) -> OutputResult<usize> {
        let n = self
            .steps
            .attr("NSteps")
            .and_then(|a| a.read_scalar::<i64>())
            .context(path, "reading Steps/NSteps")?;
        to_index(path, Ok(n), "Steps/NSteps")
    }

    /// What the first `frames` frames occupy, from the `Steps` offsets of the last of them.
    fn extent(&self, path: &Path, frames: usize) -> OutputResult<Extent> {
        let Some(last) = frames.checked_sub(1) else {
            return Ok(Extent::default());
        };
        let index = |ds: &Dataset, i: usize, what: &str| to_index(path, read_one(ds, i), what);
        let part = index(&self.part_offsets, last, "Steps/PartOffsets")?;
        let parts = part + index(&self.number_of_parts, last, "Steps/NumberOfParts")?;
        if parts != part + 1 {
            return Err(OutputError::invalid(
                path,
                "a frame with more than one part: not written by cmps",
            ));
        }
        let vertices = &self.topologies[0];
        let cell_row =
            read_row(&self.cell_offsets, last).context(path, "reading Steps/CellOffsets")?;
        let conn_row = read_row(&self.connectivity_id_offsets, last)
            .context(path, "reading Steps/ConnectivityIdOffsets")?;
        Ok(Extent {
            frames,
            parts,
            points: index(&self.point_offsets, last, "Steps/PointOffsets")?
                + index(&self.number_of_points, part, "NumberOfPoints")?,
            vertices: to_index(path, Ok(cell_row[0]), "Steps/CellOffsets")?
                + index(&vertices.number_of_cells, part, "Vertices/NumberOfCells")?,
            connectivity: to_index(path, Ok(conn_row[0]), "Steps/ConnectivityIdOffsets")?
                + index(
                    &vertices.number_of_connectivity_ids,
                    part,
                    "Vertices/NumberOfConnectivityIds",
                )?,
        })
    }

    /// Resizes every dataset to exactly what `extent` occupies and sets `NSteps` to match.
    fn shrink_to(&self, extent: &Extent) -> hdf5::Result<()> {
        self.steps
            .attr("NSteps")?
            .write_scalar(&(extent.frames as i64))?;
        self.number_of_points.resize(extent.parts)?;
        self.points.resize((extent.points, 3))?;
        for (k, topology) in self.topologies.iter().enumerate() {
            let (cells, connectivity) = if k == 0 {
                (extent.vertices, extent.connectivity)
            } else {
                (0, 0)
            };
            topology.number_of_cells.resize(extent.parts)?;
            topology.number_of_connectivity_ids.resize(extent.parts)?;
            topology.offsets.resize(cells + extent.parts)?;
            topology.connectivity.resize(connectivity)?;
        }
        for ((_, field), data) in POINT_ARRAYS.iter().zip(&self.point_data) {
            match field {
                Field::Vector => data.resize((extent.points, 3))?,
                Field::Scalar | Field::Byte => data.resize(extent.points)?,
            }
        }
        for ds in [
            &self.values,
            &self.part_offsets,
            &self.number_of_parts,
            &self.point_offsets,
        ] {
            ds.resize(extent.frames)?;
        }
        self.cell_offsets
            .resize((extent.frames, TOPOLOGIES.len()))?;
        self.connectivity_id_offsets
            .resize((extent.frames, TOPOLOGIES.len()))?;
        for ds in &self.point_data_offsets {
            ds.resize(extent.frames)?;
        }
        Ok(())
    }

    /// Appends a frame after `at` and commits it by setting `NSteps`; returns the new extent.
    fn append<const D: usize>(
        &self,
        at: &Extent,
        time: f64,
        particles: &Particles<D>,
    ) -> hdf5::Result<Extent> {
        let n = particles.len();
        let n_id = n as i64;
        let pad = |v: &nalgebra::SVector<f64, D>| -> [f64; 3] {
            let mut out = [0.0; 3];
            for (o, x) in out.iter_mut().zip(v.iter()) {
                *o = *x;
            }
            out
        };
        let flat =
            |vs: &[nalgebra::SVector<f64, D>]| -> Vec<f64> { vs.iter().flat_map(pad).collect() };

        // Geometry and point data of the new part.
        append_1d(&self.number_of_points, at.parts, &[n_id])?;
        append_rows(&self.points, at.points, &flat(&particles.position), 3)?;
        for ((name, _), data) in POINT_ARRAYS.iter().zip(&self.point_data) {
            match *name {
                "velocity" => append_rows(data, at.points, &flat(&particles.velocity), 3)?,
                "pressure" => append_1d(data, at.points, &particles.pressure)?,
                "number_density" => append_1d(data, at.points, &particles.number_density)?,
                "kind" => {
                    let codes: Vec<u8> = particles.kind.iter().map(|k| k.code()).collect();
                    append_1d(data, at.points, &codes)?
                }
                _ => {
                    let flags: Vec<u8> = particles
                        .free_surface
                        .iter()
                        .map(|&f| u8::from(f))
                        .collect();
                    append_1d(data, at.points, &flags)?
                }
            }
        }
        // One vertex cell per particle; the other topologies get an empty part (a single 0 offset).
        for (k, topology) in self.topologies.iter().enumerate() {
            if k == 0 {
                let ids: Vec<i64> = (0..n_id).collect();
                let offsets: Vec<i64> = (0..=n_id).collect();
                append_1d(&topology.number_of_cells, at.parts, &[n_id])?;
                append_1d(&topology.number_of_connectivity_ids, at.parts, &[n_id])?;
                append_1d(&topology.offsets, at.vertices + at.parts, &offsets)?;
                append_1d(&topology.connectivity, at.connectivity, &ids)?;
            } else {
                append_1d(&topology.number_of_cells, at.parts, &[0_i64])?;
                append_1d(&topology.number_of_connectivity_ids, at.parts, &[0_i64])?;
                append_1d(&topology.offsets, at.parts, &[0_i64])?;
            }
        }
        // Where the new step starts in each flattened dataset.
        let step = at.frames;
        append_1d(&self.values, step, &[time])?;
        append_1d(&self.part_offsets, step, &[at.parts as i64])?;
        append_1d(&self.number_of_parts, step, &[1_i64])?;
        append_1d(&self.point_offsets, step, &[at.points as i64])?;
        append_rows(
            &self.cell_offsets,
            step,
            &[at.vertices as i64, 0, 0, 0],
            TOPOLOGIES.len(),
        )?;
        append_rows(
            &self.connectivity_id_offsets,
            step,
            &[at.connectivity as i64, 0, 0, 0],
            TOPOLOGIES.len(),
        )?;
        for ds in &self.point_data_offsets {
            append_1d(ds, step, &[at.points as i64])?;
        }
        // Commit.
        self.steps
            .attr("NSteps")?
            .write_scalar(&((step + 1) as i64))?;
        Ok(Extent {
            frames: step + 1,
            parts: at.parts + 1,
            points: at.points + n,
            vertices: at.vertices + n,
            connectivity: at.connectivity + n,
        })
    }
}

/// An empty 1D dataset that can grow without limit.
fn new_1d<T: H5Type>(group: &Group, name: &str, chunk: usize) -> hdf5::Result<Dataset> {
    group
        .new_dataset::<T>()
        .shape(0..)
        .chunk(chunk)
        .create(name)
}

/// An empty `(rows, columns)` dataset whose rows can grow without limit.
fn new_2d<T: H5Type>(
    group: &Group,
    name: &str,
    columns: usize,
    chunk: usize,
) -> hdf5::Result<Dataset> {
    group
        .new_dataset::<T>()
        .shape((0.., columns))
        .chunk((chunk, columns))
        .create(name)
}

/// Resizes a 1D dataset to `at + data.len()` and writes `data` from `at`.
fn append_1d<T: H5Type>(ds: &Dataset, at: usize, data: &[T]) -> hdf5::Result<()> {
    ds.resize(at + data.len())?;
    if !data.is_empty() {
        ds.write_slice(data, at..at + data.len())?;
    }
    Ok(())
}

/// Resizes a `(rows, columns)` dataset to `at + data.len() / columns` rows and writes the
/// row-major `data` from row `at`.
fn append_rows<T: H5Type>(ds: &Dataset, at: usize, data: &[T], columns: usize) -> hdf5::Result<()> {
    let rows = data.len() / columns;
    ds.resize((at + rows, columns))?;
    if rows > 0 {
        let view = ArrayView2::from_shape((rows, columns), data)?;
        ds.write_slice(view, (at..at + rows, ..))?;
    }
    Ok(())
}

/// Entries `start .. start + len` of a 1D dataset.
fn read_range<T: H5Type + Clone>(ds: &Dataset, start: usize, len: usize) -> hdf5::Result<Vec<T>> {
    if len == 0 {
        return Ok(Vec::new());
    }
    Ok(ds.read_slice_1d::<T, _>(start..start + len)?.to_vec())
}

/// Entry `i` of a 1D dataset.
fn read_one<T: H5Type + Clone>(ds: &Dataset, i: usize) -> hdf5::Result<T> {
    read_range(ds, i, 1)?
        .pop()
        .ok_or_else(|| hdf5::Error::from("empty read"))
}

/// Row `i` of a `(rows, 4)` offsets dataset.
fn read_row(ds: &Dataset, i: usize) -> hdf5::Result<[i64; 4]> {
    let row = ds.read_slice_1d::<i64, _>((i, ..))?.to_vec();
    row.try_into()
        .map_err(|r: Vec<i64>| hdf5::Error::from(format!("row of {} entries, expected 4", r.len())))
}

/// Rows `start .. start + rows` of a `(rows, 3)` dataset.
fn read_rows(ds: &Dataset, start: usize, rows: usize) -> hdf5::Result<Vec<[f64; 3]>> {
    if rows == 0 {
        return Ok(Vec::new());
    }
    let block = ds.read_slice_2d::<f64, _>((start..start + rows, ..))?;
    if block.ncols() != 3 {
        return Err(format!("{} columns, expected 3", block.ncols()).into());
    }
    Ok(block
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2]])
        .collect())
}

/// A stored count or offset as an index; negative values mean a corrupt file.
fn to_index(path: &Path, value: hdf5::Result<i64>, what: &str) -> OutputResult<usize> {
    let value = value.context(path, &format!("reading {what}"))?;
    usize::try_from(value).map_err(|_| OutputError::invalid(path, format!("{what} holds {value}")))
}

/// Attaches the file and the failing step to an HDF5 error.
trait Context<T> {
    fn context(self, path: &Path, what: &str) -> OutputResult<T>;
}

impl<T> Context<T> for hdf5::Result<T> {
    fn context(self, path: &Path, what: &str) -> OutputResult<T> {
        self.map_err(|e| OutputError::hdf5(path, what, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_path;
    use crate::model::particles::{Kind, Vector};

    /// `n` particles whose fields all differ and depend on `seed`.
    fn particles<const D: usize>(n: usize, seed: f64) -> Particles<D> {
        let mut p = Particles::<D>::default();
        for i in 0..n {
            let x = i as f64 + seed;
            let pos = Vector::<D>::from_fn(|d, _| x * 0.1 + d as f64 + 1.0 / 3.0);
            let vel = Vector::<D>::from_fn(|d, _| -x * 0.01 - d as f64 * 1e-7);
            let kind = [Kind::Fluid, Kind::Wall, Kind::Dummy][i % 3];
            p.push(pos, vel, kind);
            p.pressure[i] = 1000.0 * x + 0.125;
            p.number_density[i] = 6.5 - x * 1e-3;
            p.free_surface[i] = i % 2 == 1;
        }
        p
    }

    /// What `read_frame` must return for `particles` written at `time`.
    fn expected<const D: usize>(time: f64, p: &Particles<D>) -> FrameData {
        let pad = |v: &Vector<D>| {
            let mut out = [0.0; 3];
            out[..D].copy_from_slice(v.as_slice());
            out
        };
        FrameData {
            time,
            position: p.position.iter().map(pad).collect(),
            velocity: p.velocity.iter().map(pad).collect(),
            pressure: p.pressure.clone(),
            number_density: p.number_density.clone(),
            kind: p.kind.iter().map(|k| k.code()).collect(),
            free_surface: p.free_surface.iter().map(|&f| u8::from(f)).collect(),
        }
    }

    fn frames_2d() -> Vec<(f64, Particles<2>)> {
        vec![
            (0.0, particles(5, 0.0)),
            (0.25, particles(3, 7.0)),
            (0.5, particles(4, 11.0)),
        ]
    }

    #[test]
    fn round_trip_2d_changing_counts() -> OutputResult<()> {
        let path = test_path("round_trip_2d.vtkhdf");
        let frames = frames_2d();
        {
            let mut file = ParticleFile::create(&path)?;
            for (t, p) in &frames {
                file.write_frame(*t, p)?;
            }
            assert_eq!(file.frame_count(), 3);
            assert_eq!(file.times()?, vec![0.0, 0.25, 0.5]);
        }
        assert_eq!(read_times(&path)?, vec![0.0, 0.25, 0.5]);
        for (i, (t, p)) in frames.iter().enumerate() {
            assert_eq!(read_frame(&path, i)?, expected(*t, p), "frame {i}");
        }
        assert!(matches!(
            read_frame(&path, 3),
            Err(OutputError::Invalid { .. })
        ));
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn round_trip_3d() -> OutputResult<()> {
        let path = test_path("round_trip_3d.vtkhdf");
        let p = particles::<3>(6, 2.0);
        ParticleFile::create(&path)?.write_frame(1.5, &p)?;
        assert_eq!(read_times(&path)?, vec![1.5]);
        assert_eq!(read_frame(&path, 0)?, expected(1.5, &p));
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn readable_while_open_and_after_each_frame() -> OutputResult<()> {
        let path = test_path("while_open.vtkhdf");
        let frames = frames_2d();
        let mut file = ParticleFile::create(&path)?;
        assert_eq!(read_times(&path)?, Vec::<f64>::new());
        for (i, (t, p)) in frames.iter().enumerate() {
            file.write_frame(*t, p)?;
            assert_eq!(read_times(&path)?.len(), i + 1);
            assert_eq!(read_frame(&path, i)?, expected(*t, p));
        }
        drop(file);
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn append_and_truncate_for_resume() -> OutputResult<()> {
        let path = test_path("resume.vtkhdf");
        let frames = frames_2d();
        {
            let mut file = ParticleFile::create(&path)?;
            for (t, p) in &frames {
                file.write_frame(*t, p)?;
            }
        }
        // Resume from a checkpoint at t = 0.3: frame 2 (t = 0.5) is stale.
        let replacement = particles::<2>(6, 100.0);
        {
            let mut file = ParticleFile::open_append(&path)?;
            assert_eq!(file.frame_count(), 3);
            file.truncate_after(0.3)?;
            assert_eq!(file.frame_count(), 2);
            file.write_frame(0.5, &replacement)?;
            file.write_frame(0.75, &frames[0].1)?;
        }
        assert_eq!(read_times(&path)?, vec![0.0, 0.25, 0.5, 0.75]);
        assert_eq!(read_frame(&path, 0)?, expected(0.0, &frames[0].1));
        assert_eq!(read_frame(&path, 1)?, expected(0.25, &frames[1].1));
        assert_eq!(read_frame(&path, 2)?, expected(0.5, &replacement));
        assert_eq!(read_frame(&path, 3)?, expected(0.75, &frames[0].1));
        {
            let mut file = ParticleFile::open_append(&path)?;
            file.truncate_after(10.0)?; // keeps everything
            assert_eq!(file.frame_count(), 4);
            file.truncate_after(-1.0)?; // drops everything
            assert_eq!(file.frame_count(), 0);
            file.write_frame(2.0, &frames[1].1)?;
        }
        assert_eq!(read_times(&path)?, vec![2.0]);
        assert_eq!(read_frame(&path, 0)?, expected(2.0, &frames[1].1));
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn uncommitted_frame_data_is_ignored_and_trimmed() -> OutputResult<()> {
        let path = test_path("partial.vtkhdf");
        let frames = frames_2d();
        {
            let mut file = ParticleFile::create(&path)?;
            file.write_frame(frames[0].0, &frames[0].1)?;
            file.write_frame(frames[1].0, &frames[1].1)?;
            // Simulate a crash after a frame's data went out but before NSteps was bumped.
            file.write_frame(frames[2].0, &frames[2].1)?;
            file.layout
                .steps
                .attr("NSteps")
                .and_then(|a| a.write_scalar(&2_i64))
                .context(&path, "test")?;
            file.flush()?;
        }
        assert_eq!(read_times(&path)?, vec![0.0, 0.25]);
        {
            let mut file = ParticleFile::open_append(&path)?;
            assert_eq!(file.frame_count(), 2);
            assert_eq!(file.layout.points.shape(), vec![8, 3]);
            file.write_frame(0.5, &frames[0].1)?;
        }
        assert_eq!(read_frame(&path, 2)?, expected(0.5, &frames[0].1));
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn empty_frame_and_errors() -> OutputResult<()> {
        let path = test_path("empty.vtkhdf");
        let mut file = ParticleFile::create(&path)?;
        file.write_frame(0.0, &Particles::<2>::default())?;
        let mut bad = particles::<2>(3, 0.0);
        bad.pressure.pop();
        assert!(matches!(
            file.write_frame(0.1, &bad),
            Err(OutputError::Invalid { .. })
        ));
        drop(file);
        assert_eq!(read_frame(&path, 0)?, FrameData::default());
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))?;

        let missing = test_path("missing.vtkhdf");
        assert!(matches!(
            ParticleFile::open_append(&missing),
            Err(OutputError::Hdf5 { .. })
        ));
        assert!(read_times(&missing).is_err());
        Ok(())
    }
}
