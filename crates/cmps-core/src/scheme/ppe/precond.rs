//! Preconditioners for the PPE's conjugate gradient: Jacobi (the inverse diagonal) and the
//! incomplete Cholesky factorisation with zero fill, IC(0).
//!
//! # IC(0)
//! A ≈ L Lᵀ with L lower triangular on the pattern of A's lower triangle: the Cholesky
//! recurrences with every entry outside that pattern dropped (Saad, Iterative Methods for
//! Sparse Linear Systems, 2nd ed. 2003, §10.3.1, Algorithm 10.4 — the IKJ variant of IC(0),
//! which is ILU(0) for a symmetric matrix). Row i of L, in increasing column k:
//!
//!   L_ik = (a_ik − Σ_{j<k} L_ij L_kj) / L_kk,   L_ii = √(a_ii − Σ_{k<i} L_ik²),
//!
//! the sums over the pattern. The PPE matrix is an M-matrix (positive diagonal, non-positive
//! off-diagonal entries, weakly diagonally dominant and irreducibly so through the free-surface
//! rows or strictly through the compressibility term), for which IC(0) exists with positive
//! pivots (Meijerink & van der Vorst 1977, Math. Comp. 31, 148, Theorem 3.2). Applying it is
//! a forward solve with L and a backward solve with Lᵀ, each one pass over L.
//!
//! Both the factorisation and the solves are sequential recurrences in the order of the
//! unknowns, so they give the same bits on any number of threads.

use std::fmt;

use faer::dyn_stack::{MemStack, StackReq};
use faer::matrix_free::{LinOp, Precond};
use faer::reborrow::ReborrowMut;
use faer::{MatMut, MatRef, Par};
use rayon::prelude::*;

use super::matrix::{column_slice, column_slice_mut, PpeMatrix, ROWS_PER_TASK};

/// A pivot a_ii − Σ L_ik² below this fraction of a_ii is taken as a breakdown (which an
/// M-matrix does not have in exact arithmetic, but round-off on a near-singular closed cluster
/// might give); that row then keeps its Jacobi pivot √a_ii, which keeps the preconditioner SPD.
const PIVOT_FLOOR: f64 = 1e-12;

/// The Jacobi preconditioner: z = D⁻¹ r.
#[derive(Clone, Default)]
pub struct Jacobi {
    pub(crate) inverse_diagonal: Vec<f64>,
}

impl fmt::Debug for Jacobi {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Jacobi {{ dim: {} }}", self.inverse_diagonal.len())
    }
}

impl Jacobi {
    /// Takes the diagonal of `a`.
    pub fn factor(&mut self, a: &PpeMatrix) {
        self.inverse_diagonal.resize(a.dim, 0.0);
        self.inverse_diagonal.par_iter_mut().with_min_len(ROWS_PER_TASK).enumerate().for_each(|(c, d)| {
            let (_, values) = a.column(c);
            *d = 1.0 / values[a.info[c].diagonal_at as usize];
        });
    }
}

impl LinOp<f64> for Jacobi {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.inverse_diagonal.len()
    }
    fn ncols(&self) -> usize {
        self.inverse_diagonal.len()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            let (x, y) = (column_slice(rhs, j), column_slice_mut(out.rb_mut(), j));
            y.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(x).zip(&self.inverse_diagonal).for_each(|((y, x), d)| *y = x * d);
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

impl Precond<f64> for Jacobi {
    fn apply_in_place_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn apply_in_place(&self, mut rhs: MatMut<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            let x = column_slice_mut(rhs.rb_mut(), j);
            x.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(&self.inverse_diagonal).for_each(|(x, d)| *x *= d);
        }
    }
    fn conj_apply_in_place(&self, rhs: MatMut<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply_in_place(rhs, par, stack);
    }
}

/// IC(0): the strict lower triangle of L by rows (`row_start`, `col`, `value`, columns
/// increasing) and 1/L_ii.
#[derive(Clone, Default)]
pub struct Ic0 {
    row_start: Vec<usize>,
    col: Vec<u32>,
    value: Vec<f64>,
    inverse_diagonal: Vec<f64>,
    /// Dense row of L under construction (zero outside the current row's pattern).
    work: Vec<f64>,
    /// Rows whose pivot fell below [`PIVOT_FLOOR`] in the last factorisation.
    pub(crate) breakdowns: usize,
}

impl fmt::Debug for Ic0 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Ic0 {{ dim: {}, nonzeros below the diagonal: {} }}", self.inverse_diagonal.len(), self.col.len())
    }
}

impl Ic0 {
    /// Factorises `a` (symmetric, columns sorted with their diagonal), reusing memory.
    pub fn factor(&mut self, a: &PpeMatrix) {
        let m = a.dim;
        // Row i of A's strict lower triangle is column i above its diagonal (symmetry).
        self.row_start.clear();
        self.row_start.push(0);
        let mut total = 0;
        for info in &a.info {
            total += info.diagonal_at as usize;
            self.row_start.push(total);
        }
        self.col.resize(total, 0);
        self.value.resize(total, 0.0);
        self.inverse_diagonal.resize(m, 0.0);
        self.work.clear();
        self.work.resize(m, 0.0);
        self.breakdowns = 0;
        for i in 0..m {
            let (rows, values) = a.column(i);
            let below = a.info[i].diagonal_at as usize;
            let range = self.row_start[i]..self.row_start[i + 1];
            let mut pivot = values[below];
            for (slot, (&k, &a_ik)) in range.clone().zip(rows[..below].iter().zip(&values[..below])) {
                let k = k as usize;
                // Σ_{j<k} L_ij L_kj over row k's pattern; work holds L_ij for the j < k done.
                let mut s = a_ik;
                for t in self.row_start[k]..self.row_start[k + 1] {
                    s -= self.value[t] * self.work[self.col[t] as usize];
                }
                let l_ik = s * self.inverse_diagonal[k];
                self.work[k] = l_ik;
                self.col[slot] = k as u32;
                self.value[slot] = l_ik;
                pivot -= l_ik * l_ik;
            }
            let a_ii = values[below];
            let pivot = if pivot > PIVOT_FLOOR * a_ii {
                pivot
            } else {
                self.breakdowns += 1;
                a_ii
            };
            self.inverse_diagonal[i] = 1.0 / pivot.sqrt();
            for t in range {
                self.work[self.col[t] as usize] = 0.0;
            }
        }
    }

    /// z ← (L Lᵀ)⁻¹ z: forward solve with L, backward solve with Lᵀ.
    pub fn solve_in_place(&self, z: &mut [f64]) {
        let m = self.inverse_diagonal.len();
        for i in 0..m {
            let mut s = z[i];
            for t in self.row_start[i]..self.row_start[i + 1] {
                s -= self.value[t] * z[self.col[t] as usize];
            }
            z[i] = s * self.inverse_diagonal[i];
        }
        for i in (0..m).rev() {
            let x_i = z[i] * self.inverse_diagonal[i];
            z[i] = x_i;
            for t in self.row_start[i]..self.row_start[i + 1] {
                z[self.col[t] as usize] -= self.value[t] * x_i;
            }
        }
    }
}

impl LinOp<f64> for Ic0 {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.inverse_diagonal.len()
    }
    fn ncols(&self) -> usize {
        self.inverse_diagonal.len()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            let z = column_slice_mut(out.rb_mut(), j);
            z.copy_from_slice(column_slice(rhs, j));
            self.solve_in_place(z);
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

impl Precond<f64> for Ic0 {
    fn apply_in_place_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn apply_in_place(&self, mut rhs: MatMut<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            self.solve_in_place(column_slice_mut(rhs.rb_mut(), j));
        }
    }
    fn conj_apply_in_place(&self, rhs: MatMut<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply_in_place(rhs, par, stack);
    }
}
