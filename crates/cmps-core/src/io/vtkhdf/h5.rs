//! HDF5 helpers of the particle file: growable datasets, appends at an offset, reads of a range
//! or a row, and the error context that names the file and the step that failed.

use std::path::Path;

use hdf5::{Dataset, Group, H5Type};
use ndarray::ArrayView2;

use crate::io::{OutputError, OutputResult};

/// An empty 1D dataset that can grow without limit.
pub(super) fn new_1d<T: H5Type>(group: &Group, name: &str, chunk: usize) -> hdf5::Result<Dataset> {
    group.new_dataset::<T>().shape(0..).chunk(chunk).create(name)
}

/// An empty `(rows, columns)` dataset whose rows can grow without limit.
pub(super) fn new_2d<T: H5Type>(group: &Group, name: &str, columns: usize, chunk: usize) -> hdf5::Result<Dataset> {
    group.new_dataset::<T>().shape((0.., columns)).chunk((chunk, columns)).create(name)
}

/// Resizes a 1D dataset to `at + data.len()` and writes `data` from `at`.
pub(super) fn append_1d<T: H5Type>(ds: &Dataset, at: usize, data: &[T]) -> hdf5::Result<()> {
    ds.resize(at + data.len())?;
    if !data.is_empty() {
        ds.write_slice(data, at..at + data.len())?;
    }
    Ok(())
}

/// Resizes a `(rows, columns)` dataset to `at + data.len() / columns` rows and writes the
/// row-major `data` from row `at`.
pub(super) fn append_rows<T: H5Type>(ds: &Dataset, at: usize, data: &[T], columns: usize) -> hdf5::Result<()> {
    let rows = data.len() / columns;
    ds.resize((at + rows, columns))?;
    if rows > 0 {
        let view = ArrayView2::from_shape((rows, columns), data)?;
        ds.write_slice(view, (at..at + rows, ..))?;
    }
    Ok(())
}

/// Entries `start .. start + len` of a 1D dataset.
pub(super) fn read_range<T: H5Type + Clone>(ds: &Dataset, start: usize, len: usize) -> hdf5::Result<Vec<T>> {
    if len == 0 {
        return Ok(Vec::new());
    }
    Ok(ds.read_slice_1d::<T, _>(start..start + len)?.to_vec())
}

/// Entry `i` of a 1D dataset.
pub(super) fn read_one<T: H5Type + Clone>(ds: &Dataset, i: usize) -> hdf5::Result<T> {
    read_range(ds, i, 1)?.pop().ok_or_else(|| hdf5::Error::from("empty read"))
}

/// Row `i` of a `(rows, 4)` offsets dataset.
pub(super) fn read_row(ds: &Dataset, i: usize) -> hdf5::Result<[i64; 4]> {
    let row = ds.read_slice_1d::<i64, _>((i, ..))?.to_vec();
    row.try_into().map_err(|r: Vec<i64>| hdf5::Error::from(format!("row of {} entries, expected 4", r.len())))
}

/// Rows `start .. start + rows` of a `(rows, 3)` dataset.
pub(super) fn read_rows(ds: &Dataset, start: usize, rows: usize) -> hdf5::Result<Vec<[f64; 3]>> {
    if rows == 0 {
        return Ok(Vec::new());
    }
    let block = ds.read_slice_2d::<f64, _>((start..start + rows, ..))?;
    if block.ncols() != 3 {
        return Err(format!("{} columns, expected 3", block.ncols()).into());
    }
    Ok(block.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

/// A stored count or offset as an index; negative values mean a corrupt file.
pub(super) fn to_index(path: &Path, value: hdf5::Result<i64>, what: &str) -> OutputResult<usize> {
    let value = value.context(path, &format!("reading {what}"))?;
    usize::try_from(value).map_err(|_| OutputError::invalid(path, format!("{what} holds {value}")))
}

/// Attaches the file and the failing step to an HDF5 error.
pub(super) trait Context<T> {
    fn context(self, path: &Path, what: &str) -> OutputResult<T>;
}

impl<T> Context<T> for hdf5::Result<T> {
    fn context(self, path: &Path, what: &str) -> OutputResult<T> {
        self.map_err(|e| OutputError::hdf5(path, what, e))
    }
}
