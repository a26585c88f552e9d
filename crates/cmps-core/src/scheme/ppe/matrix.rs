//! The PPE matrix in compressed sparse column form, built straight from the neighbour lists
//! (no triplets, no sort of the whole matrix), and its parallel product with a vector.
//!
//! The matrix is symmetric, so column r holds the same entries as row r: column r is read
//! off the neighbours of unknown r. Each column gets a slot of |neighbours| + 1 entries (an
//! upper bound: dummy and free-surface neighbours take none) and records how many it used,
//! so the columns are filled in parallel without a counting pass. Row indices within a column
//! are sorted, the diagonal included.

use std::fmt;

use faer::dyn_stack::{MemStack, StackReq};
use faer::matrix_free::LinOp;
use faer::reborrow::ReborrowMut;
use faer::{MatMut, MatRef, Par};
use rayon::prelude::*;

/// Columns (or rows) handled by one rayon task: enough work (≈ 30 entries each) that task
/// overhead stays small, small enough that two cores share a 10⁴-unknown system evenly.
pub(crate) const ROWS_PER_TASK: usize = 256;

/// Per-column facts recorded during assembly.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ColumnInfo {
    /// Entries used in the column's slot.
    pub nnz: u32,
    /// Position of the diagonal within the column.
    pub diagonal_at: u32,
    /// Whether the unknown has a free-surface neighbour (p = 0) with a non-zero coefficient.
    pub touches_surface: bool,
}

/// A symmetric sparse matrix, each column in its own slot `start[c]..start[c] + info[c].nnz`.
#[derive(Clone, Default)]
pub struct PpeMatrix {
    pub(crate) dim: usize,
    pub(crate) start: Vec<usize>,
    pub(crate) info: Vec<ColumnInfo>,
    pub(crate) row: Vec<u32>,
    pub(crate) value: Vec<f64>,
}

impl fmt::Debug for PpeMatrix {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PpeMatrix {{ dim: {}, nonzeros: {} }}", self.dim, self.nonzeros())
    }
}

impl PpeMatrix {
    /// Entries stored (the diagonal included).
    pub fn nonzeros(&self) -> usize {
        self.info.iter().map(|c| c.nnz as usize).sum()
    }

    /// The rows and values of column `c`, rows increasing.
    #[inline]
    pub fn column(&self, c: usize) -> (&[u32], &[f64]) {
        let range = self.column_range(c);
        (&self.row[range.clone()], &self.value[range])
    }

    /// Where column `c`'s entries are stored in `row` and `value`.
    #[inline]
    pub(crate) fn column_range(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c]..self.start[c] + self.info[c].nnz as usize
    }

    /// Sizes the storage for `slots[c]` entries in column c, reusing memory.
    pub(crate) fn reset(&mut self, slots: impl Iterator<Item = usize>) {
        self.start.clear();
        self.start.push(0);
        let mut total = 0;
        for s in slots {
            total += s;
            self.start.push(total);
        }
        self.dim = self.start.len() - 1;
        self.info.clear();
        self.info.resize(self.dim, ColumnInfo::default());
        self.row.resize(total, 0);
        self.value.resize(total, 0.0);
    }

    /// Fills every column in parallel: `fill(c, rows, values)` writes column c into its slot
    /// (rows and values of the slot's length) and returns what it used. The columns are split
    /// recursively at column boundaries, so the result does not depend on the number of threads.
    pub(crate) fn fill_columns<F>(&mut self, fill: F)
    where
        F: Fn(usize, &mut [u32], &mut [f64]) -> ColumnInfo + Sync,
    {
        fn split<F>(first: usize, start: &[usize], info: &mut [ColumnInfo], row: &mut [u32], value: &mut [f64], fill: &F)
        where
            F: Fn(usize, &mut [u32], &mut [f64]) -> ColumnInfo + Sync,
        {
            let count = info.len();
            if count <= ROWS_PER_TASK {
                let base = start[first];
                for (k, slot) in info.iter_mut().enumerate() {
                    let c = first + k;
                    let range = start[c] - base..start[c + 1] - base;
                    *slot = fill(c, &mut row[range.clone()], &mut value[range]);
                }
                return;
            }
            let half = count / 2;
            let at = start[first + half] - start[first];
            let (info_left, info_right) = info.split_at_mut(half);
            let (row_left, row_right) = row.split_at_mut(at);
            let (value_left, value_right) = value.split_at_mut(at);
            rayon::join(
                || split(first, start, info_left, row_left, value_left, fill),
                || split(first + half, start, info_right, row_right, value_right, fill),
            );
        }
        let Self { start, info, row, value, .. } = self;
        split(0, start, info, row, value, &fill);
    }

    /// y = A x, rows in parallel; each row is summed in its stored order, so the result does
    /// not depend on the number of threads.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.par_iter_mut().with_min_len(ROWS_PER_TASK).enumerate().for_each(|(r, y_r)| {
            // Symmetric: column r is row r.
            let (rows, values) = self.column(r);
            let mut sum = 0.0;
            for (&j, &a) in rows.iter().zip(values) {
                sum += a * x[j as usize];
            }
            *y_r = sum;
        });
    }
}

/// Sorts the first `k` entries of a column's slot by row (an insertion sort: the entries come
/// as a few runs already sorted) and records them as column `c`.
pub(crate) fn finish_column(c: usize, rows: &mut [u32], values: &mut [f64], k: usize, touches_surface: bool) -> ColumnInfo {
    for t in 1..k {
        let mut u = t;
        while u > 0 && rows[u - 1] > rows[u] {
            rows.swap(u - 1, u);
            values.swap(u - 1, u);
            u -= 1;
        }
    }
    let diagonal_at = rows[..k].partition_point(|&r| (r as usize) < c);
    ColumnInfo { nnz: k as u32, diagonal_at: diagonal_at as u32, touches_surface }
}

/// Contiguous storage of column `j` of a faer matrix (CG's vectors always are).
pub(crate) fn column_slice<'a>(m: MatRef<'a, f64>, j: usize) -> &'a [f64] {
    m.col(j).try_as_col_major().expect("CG vectors are contiguous").as_slice()
}

pub(crate) fn column_slice_mut<'a>(m: MatMut<'a, f64>, j: usize) -> &'a mut [f64] {
    m.col_mut(j).try_as_col_major_mut().expect("CG vectors are contiguous").as_slice_mut()
}

impl LinOp<f64> for PpeMatrix {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }

    fn nrows(&self) -> usize {
        self.dim
    }

    fn ncols(&self) -> usize {
        self.dim
    }

    /// Uses rayon's current pool whatever `par` says: faer's own kernels stay sequential
    /// (`Par::Seq`) so that their reductions are fixed, and the parallel work is here.
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            self.multiply(column_slice(rhs, j), column_slice_mut(out.rb_mut(), j));
        }
    }

    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}
