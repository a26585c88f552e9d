//! Writing the particle file: [`ParticleFile`] creates it (with the extra arrays a method
//! publishes), appends one frame per call and commits it, and for a resumed run reopens it,
//! trims a frame cut short and drops the frames after the checkpoint.

use std::path::{Path, PathBuf};

use hdf5::File;

use super::h5::{Context, append_1d, append_rows, read_range};
use super::layout::{Extent, FrameColumn, Layout, N_STEPS, PointArray, Storage, TOPOLOGIES};
use crate::io::{OutputError, OutputResult};
use crate::model::fields::{Column, Element, FIELDS, InFrames};
use crate::model::particles::Particles;

/// An array a method publishes to the frames beside the particle fields, to look at in ParaView
/// while debugging it (its corrective matrix as vectors, its shifting vector): declared when the
/// file is created, given with every frame ([`ParticleFile::write_frame`]) and read back in
/// [`FrameData::extra`](super::FrameData::extra). Usually an [`Element::Scalar`] or an
/// [`Element::Vector`] of `D` components.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExtraArray {
    /// The name of the point data array: not a field's, unique, without `/`.
    pub name: String,
    pub element: Element,
}

impl ExtraArray {
    pub fn new(name: impl Into<String>, element: Element) -> Self {
        Self { name: name.into(), element }
    }
}

/// A VTKHDF particle file open for writing; see [`super::layout`] for the layout.
pub struct ParticleFile {
    path: PathBuf,
    file: File,
    layout: Layout,
    /// What the committed frames occupy; the next frame is appended right after.
    extent: Extent,
}

impl ParticleFile {
    /// Creates the file with no frames, replacing any file at `path`. Every frame then carries
    /// the `extra` arrays (none for a plain run) after the particle fields.
    pub fn create(path: &Path, extra: &[ExtraArray]) -> OutputResult<Self> {
        for (i, array) in extra.iter().enumerate() {
            let taken = FIELDS.iter().any(|f| f.name == array.name) || extra[..i].iter().any(|a| a.name == array.name);
            if array.name.is_empty() || array.name.contains('/') || taken {
                return Err(OutputError::invalid(
                    path,
                    format!("extra array name {:?}: it must be non-empty, without '/', and not a field's or another extra array's", array.name),
                ));
            }
        }
        let extra: Vec<(&str, Storage)> = extra.iter().map(|a| (a.name.as_str(), Storage::of(a.element))).collect();
        let file = File::create(path).context(path, "creating the file")?;
        let layout = Layout::create(&file, &extra).context(path, "creating the VTKHDF layout")?;
        let mut this = Self { path: path.to_path_buf(), file, layout, extent: Extent::default() };
        this.flush()?;
        Ok(this)
    }

    /// Opens a file written by [`ParticleFile`] to append frames after the ones it holds (for a
    /// resumed run), with the extra arrays it was created with. The file must exist. Data of a
    /// frame whose write was cut short is discarded.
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
        let mut this = Self { path: path.to_path_buf(), file, layout, extent };
        this.layout.shrink_to(&this.extent).context(path, "discarding uncommitted frame data")?;
        this.flush()?;
        Ok(this)
    }

    /// Drops the frames from the first one whose time is greater than `time` (or NaN) on, so a
    /// run resumed from a checkpoint at `time` does not leave later, stale frames behind. Frames
    /// are kept in the order they were written; the file does not shrink on disk.
    pub fn truncate_after(&mut self, time: f64) -> OutputResult<()> {
        let times = self.times()?;
        let keep = times.iter().position(|&t| t > time || t.is_nan() || time.is_nan()).unwrap_or(times.len());
        if keep == self.extent.frames {
            return Ok(());
        }
        let extent = self.layout.extent(&self.path, keep)?;
        self.layout.shrink_to(&extent).context(&self.path, "truncating frames")?;
        self.extent = extent;
        self.flush()
    }

    /// Appends one frame at `time` and flushes the file, so it stays readable should the run stop
    /// before the next frame. `extra` gives each extra array of the file by name, with one value
    /// per particle.
    pub fn write_frame<const D: usize>(
        &mut self,
        time: f64,
        particles: &Particles<D>,
        extra: &[(&str, Column<'_, D>)],
    ) -> OutputResult<()> {
        if D > 3 {
            return Err(OutputError::invalid(&self.path, format!("cannot write {D}-dimensional particles")));
        }
        let n = particles.len();
        if let Some((field, column)) = FIELDS.iter().zip(particles.columns()).find(|(_, c)| c.len() != n) {
            return Err(OutputError::invalid(
                &self.path,
                format!("particle fields have different lengths: {n} positions, {} {}", column.len(), field.name),
            ));
        }
        let extra = self.extra_columns(n, extra)?;
        let next = self.layout.append(&self.extent, time, particles, &extra).context(&self.path, "writing a frame")?;
        self.extent = next;
        self.flush()
    }

    /// The extra arrays of a frame in the order of the file's, checked against them.
    fn extra_columns<'a, const D: usize>(
        &self,
        n: usize,
        given: &[(&str, Column<'a, D>)],
    ) -> OutputResult<Vec<Column<'a, D>>> {
        let invalid = |message: String| OutputError::invalid(&self.path, message);
        if let Some((name, _)) = given.iter().find(|(name, _)| self.layout.extra.iter().all(|a| a.name != *name)) {
            return Err(invalid(format!("the file has no extra array {name:?} (it has {:?})", self.extra_arrays())));
        }
        let mut columns = Vec::with_capacity(self.layout.extra.len());
        for array in &self.layout.extra {
            let mut matching = given.iter().filter(|(name, _)| *name == array.name);
            let (Some((_, column)), None) = (matching.next(), matching.next()) else {
                return Err(invalid(format!("extra array {:?}: give it once with every frame", array.name)));
            };
            if Storage::of(column.element()) != array.storage || column.len() != n {
                return Err(invalid(format!(
                    "extra array {:?}: {} {:?} values given, the file stores {:?} values for {n} particles",
                    array.name,
                    column.len(),
                    column.element(),
                    array.storage
                )));
            }
            columns.push(*column);
        }
        Ok(columns)
    }

    /// The names of the file's extra arrays, in the order frames store them.
    pub fn extra_arrays(&self) -> Vec<&str> {
        self.layout.extra.iter().map(|a| a.name.as_str()).collect()
    }

    /// Number of frames in the file.
    pub fn frame_count(&self) -> usize {
        self.extent.frames
    }

    /// Times of the frames in the file, in order.
    pub fn times(&self) -> OutputResult<Vec<f64>> {
        read_range(&self.layout.values, 0, self.extent.frames).context(&self.path, "reading Steps/Values")
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes HDF5's buffers to the file. [`write_frame`](Self::write_frame) already does.
    pub fn flush(&mut self) -> OutputResult<()> {
        self.file.flush().context(&self.path, "flushing")
    }

    /// Sets `Steps/NSteps` without the data behind it, as a crash between a frame's data and its
    /// commit leaves the file.
    #[cfg(test)]
    pub(super) fn set_committed_frames(&mut self, frames: i64) -> OutputResult<()> {
        self.layout.steps.attr(N_STEPS).and_then(|a| a.write_scalar(&frames)).context(&self.path, "test")?;
        self.flush()
    }

    /// Rows of the `Points` dataset, committed or not.
    #[cfg(test)]
    pub(super) fn point_rows(&self) -> usize {
        self.layout.points.shape()[0]
    }
}

impl Layout {
    /// Resizes every dataset to exactly what `extent` occupies and sets `NSteps` to match.
    fn shrink_to(&self, extent: &Extent) -> hdf5::Result<()> {
        self.steps.attr(N_STEPS)?.write_scalar(&(extent.frames as i64))?;
        self.number_of_points.resize(extent.parts)?;
        self.points.resize((extent.points, 3))?;
        for (k, topology) in self.topologies.iter().enumerate() {
            let (cells, connectivity) = if k == 0 { (extent.vertices, extent.connectivity) } else { (0, 0) };
            topology.number_of_cells.resize(extent.parts)?;
            topology.number_of_connectivity_ids.resize(extent.parts)?;
            topology.offsets.resize(cells + extent.parts)?;
            topology.connectivity.resize(connectivity)?;
        }
        for array in self.arrays() {
            match array.storage {
                Storage::Vector => array.data.resize((extent.points, 3))?,
                Storage::Scalar | Storage::Byte => array.data.resize(extent.points)?,
            }
        }
        for ds in [&self.values, &self.part_offsets, &self.number_of_parts, &self.point_offsets] {
            ds.resize(extent.frames)?;
        }
        self.cell_offsets.resize((extent.frames, TOPOLOGIES.len()))?;
        self.connectivity_id_offsets.resize((extent.frames, TOPOLOGIES.len()))?;
        for array in self.arrays() {
            array.offsets.resize(extent.frames)?;
        }
        Ok(())
    }

    /// Appends a frame after `at` and commits it by setting `NSteps`; returns the new extent.
    /// `extra` holds the extra arrays' columns in the order of [`Layout::extra`].
    fn append<const D: usize>(
        &self,
        at: &Extent,
        time: f64,
        particles: &Particles<D>,
        extra: &[Column<'_, D>],
    ) -> hdf5::Result<Extent> {
        let n = particles.len();
        let n_id = n as i64;

        // Geometry and point data of the new part.
        append_1d(&self.number_of_points, at.parts, &[n_id])?;
        append_point_array(&self.points, at, FrameColumn::of(Column::Vector(&particles.position)))?;
        let fields = FIELDS.iter().zip(particles.columns()).filter(|(f, _)| f.frames == InFrames::PointData);
        let columns = fields.map(|(_, column)| column).chain(extra.iter().copied());
        for (array, column) in self.arrays().zip(columns) {
            append_point_array(&array.data, at, FrameColumn::of(column))?;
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
        append_rows(&self.cell_offsets, step, &[at.vertices as i64, 0, 0, 0], TOPOLOGIES.len())?;
        append_rows(&self.connectivity_id_offsets, step, &[at.connectivity as i64, 0, 0, 0], TOPOLOGIES.len())?;
        for PointArray { offsets, .. } in self.arrays() {
            append_1d(offsets, step, &[at.points as i64])?;
        }
        // Commit.
        self.steps.attr(N_STEPS)?.write_scalar(&((step + 1) as i64))?;
        Ok(Extent {
            frames: step + 1,
            parts: at.parts + 1,
            points: at.points + n,
            vertices: at.vertices + n,
            connectivity: at.connectivity + n,
        })
    }
}

/// Appends the values of the new part to a per-point dataset (the points or a point data array).
fn append_point_array(ds: &hdf5::Dataset, at: &Extent, values: FrameColumn) -> hdf5::Result<()> {
    match values {
        FrameColumn::Vector(v) => append_rows(ds, at.points, v.as_flattened(), 3),
        FrameColumn::Scalar(v) => append_1d(ds, at.points, &v),
        FrameColumn::Byte(v) => append_1d(ds, at.points, &v),
    }
}
