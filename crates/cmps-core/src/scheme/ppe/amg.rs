//! An aggregation multigrid preconditioner for the PPE's conjugate gradient: one symmetric
//! V-cycle of unsmoothed aggregation AMG.
//!
//! # Set-up (every solve, since the matrix changes every step)
//! - **Strength:** j is a strong neighbour of i when −a_ij ≥ θ √(a_ii a_jj) (Vaněk, Mandel &
//!   Brezina 1996, Computing 56, 179, eq 3.2). With θ = [`STRENGTH`] that keeps, on the fine
//!   level, the particles within about 2 l0 of the 3.1 l0 stencil.
//! - **Aggregation:** the greedy three passes of the same paper (§3): (1) a node whose strong
//!   neighbours are all free founds an aggregate with them; (2) a node left over joins the
//!   pass-1 aggregate of its strongest neighbour; (3) what is still left founds aggregates with
//!   its free strong neighbours. Sequential, in the order of the unknowns.
//! - **Coarse matrix:** with the piecewise-constant prolongation P (P_iI = 1 when i ∈ I), the
//!   Galerkin product A_c = Pᵀ A P sums the entries between two aggregates. It keeps what CG
//!   and the smoother need: symmetric positive definite (P has full column rank), non-positive
//!   off-diagonal entries and the row sums (so weak diagonal dominance) of A.
//! - Levels are added until a level has at most [`COARSEST`] unknowns, which is solved exactly
//!   by a dense Cholesky factorisation. If coarsening stalls above that size (no strong
//!   connections), the last level gets smoothing alone.
//!
//! # The cycle
//! On each level: [`SWEEPS`] damped Jacobi sweeps (ω = [`OMEGA`]) from zero, the residual
//! restricted by Pᵀ, the coarse level's cycle, the correction prolongated and scaled by
//! [`OVER_CORRECTION`] (the piecewise-constant coarse space underestimates the smooth error;
//! Blaheta 1988, J. Comput. Appl. Math. 24, 227, "overcorrection by aggregation"), and the same Jacobi sweeps
//! again. Post-smoothing mirrors pre-smoothing, so the cycle is a symmetric linear operator.
//! With an exact coarse solve it is positive definite, because the smoother converges in the
//! energy norm (ω λ_max(D⁻¹A) ≤ 2ω < 2 for a weakly diagonally dominant A) and the scaled
//! coarse correction is non-expansive for a factor below 2; for the nested cycles the unit
//! test measures the spectrum of BA (it must be positive for CG).
//!
//! Every loop computes each output from its inputs in a fixed order (the set-up is sequential,
//! the cycle's loops are parallel per row), so the preconditioner gives the same bits on any
//! number of threads. All storage is kept between solves.

use std::cell::RefCell;
use std::fmt;
use std::sync::Mutex;

use faer::dyn_stack::{MemStack, StackReq};
use faer::matrix_free::{LinOp, Precond};
use faer::reborrow::ReborrowMut;
use faer::{MatMut, MatRef, Par};
use rayon::prelude::*;

use super::matrix::{column_slice, column_slice_mut, finish_column, PpeMatrix, ROWS_PER_TASK};
use super::precond::Jacobi;

/// Strength threshold θ: on the fine level's 3.1 l0 stencil (a_ii ≈ 19) the neighbours at l0,
/// √2 l0 and most of those at 2 l0 (w = 2.1, 1.2, 0.55) are strong, those at √5 l0 and beyond
/// (w ≤ 0.39) are not. Chosen by a scan on the 2.25·10⁴-particle dam break: θ = 0.02 / 0.025 /
/// 0.03 / 0.035 / 0.04 / 0.05 gave 25.6 / 23.9 / 20.8 / 20.3 / 25.4 / 24.8 CG iterations per step.
const STRENGTH: f64 = 0.035;
/// A level this small is solved by dense Cholesky (≈ COARSEST² / 2 flops per cycle).
const COARSEST: usize = 400;
/// Coarsening that keeps more than this fraction of the unknowns has stalled: stop there.
const STALL: f64 = 0.8;
/// At most this many levels (a 10⁶-unknown system needs about six).
const MAX_LEVELS: usize = 16;
/// Jacobi damping: 2/3, the classic choice, well inside the 1 that weak diagonal dominance
/// (λ_max(D⁻¹A) ≤ 2) allows.
const OMEGA: f64 = 2.0 / 3.0;
/// Jacobi sweeps before and after the coarse correction (one: 34 iterations per step on the
/// same scan, and more time).
const SWEEPS: usize = 2;
/// Scaling of the coarse correction; below 2 keeps the cycle positive definite. 1.0 / 1.4 / 1.8
/// gave 41.9 / 29.4 / 24.8 iterations per step on that scan (θ = 0.05); 1.9 no better.
const OVER_CORRECTION: f64 = 1.8;

const FREE: u32 = u32::MAX;

/// One level below the finest: the map from the level above and this level's matrix.
#[derive(Clone, Default)]
struct Level {
    /// Aggregate (unknown of this level) of each unknown of the level above.
    aggregate: Vec<u32>,
    /// Members of each aggregate, increasing: `members[member_start[I]..member_start[I + 1]]`.
    member_start: Vec<usize>,
    members: Vec<u32>,
    /// Scratch of the counting sort.
    next: Vec<usize>,
    matrix: PpeMatrix,
}

/// Vectors of one level's cycle.
#[derive(Clone, Default)]
struct Work {
    b: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
}

/// The multigrid hierarchy of the last assembled matrix.
#[derive(Default)]
pub struct Amg {
    levels: Vec<Level>,
    /// 1/a_ii of every level, the finest first.
    diagonal: Vec<Jacobi>,
    /// Dense Cholesky factor (row-major lower triangle) of the coarsest level.
    coarse_factor: Vec<f64>,
    work: Mutex<Vec<Work>>,
    strong: Vec<u32>,
    strong_start: Vec<usize>,
    pass_one: Vec<bool>,
}

impl fmt::Debug for Amg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Amg {{ unknowns per level: {:?} }}", self.sizes_below())
    }
}

thread_local! {
    /// Position of each coarse column in the row being summed, or [`FREE`].
    static SLOT_OF: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
}

impl Amg {
    /// Builds the hierarchy of `a`, reusing memory.
    pub fn factor(&mut self, a: &PpeMatrix) {
        let mut depth = 0;
        loop {
            let fine = if depth == 0 { a } else { &self.levels[depth - 1].matrix };
            if self.diagonal.len() <= depth {
                self.diagonal.push(Jacobi::default());
            }
            self.diagonal[depth].factor(fine);
            let m = fine.dim;
            if m <= COARSEST || depth + 1 >= MAX_LEVELS {
                break;
            }
            if self.levels.len() <= depth {
                self.levels.push(Level::default());
            }
            // Split the borrow: the fine matrix is level depth − 1 (or `a`), the new one is depth.
            let (above, below) = self.levels.split_at_mut(depth);
            let fine = if depth == 0 { a } else { &above[depth - 1].matrix };
            let level = &mut below[0];
            let count = aggregate(fine, &self.diagonal[depth].inverse_diagonal, &mut self.strong_start, &mut self.strong, &mut self.pass_one, &mut level.aggregate);
            if count as f64 > STALL * m as f64 {
                break;
            }
            level.collect_members(count);
            level.galerkin(fine);
            depth += 1;
        }
        self.levels.truncate(depth);
        self.diagonal.truncate(depth + 1);
        let coarsest = if depth == 0 { a } else { &self.levels[depth - 1].matrix };
        if coarsest.dim <= COARSEST {
            dense_cholesky(coarsest, &mut self.coarse_factor);
        }
        let work = self.work.get_mut().expect("AMG work lock");
        work.resize_with(depth + 1, Work::default);
        for (l, w) in work.iter_mut().enumerate() {
            let m = if l == 0 { a.dim } else { self.levels[l - 1].matrix.dim };
            w.b.resize(m, 0.0);
            w.x.resize(m, 0.0);
            w.r.resize(m, 0.0);
        }
    }

    /// Unknowns of each coarse level.
    pub fn sizes_below(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.matrix.dim).collect()
    }

    /// z ← B z, one V-cycle from zero for the right-hand side z, with `a` the finest matrix.
    pub fn apply_in_place(&self, a: &PpeMatrix, z: &mut [f64]) {
        let mut work = self.work.lock().expect("AMG work lock");
        work[0].b.copy_from_slice(z);
        self.cycle(a, 0, &mut work);
        z.copy_from_slice(&work[0].x);
    }

    /// x_l ← B_l b_l on level `l` (work[l].b in, work[l].x out).
    fn cycle(&self, a: &PpeMatrix, l: usize, work: &mut [Work]) {
        let matrix = if l == 0 { a } else { &self.levels[l - 1].matrix };
        let d = &self.diagonal[l].inverse_diagonal;
        if l == self.levels.len() {
            let Work { b, x, r } = &mut work[0];
            if matrix.dim <= COARSEST {
                x.copy_from_slice(b);
                dense_solve(&self.coarse_factor, x);
            } else {
                // Coarsening stalled above COARSEST: smoothing alone, a symmetric polynomial
                // in D⁻¹A times D⁻¹.
                x.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(b.par_iter()).zip(d.par_iter()).for_each(|((x, b), d)| *x = OMEGA * d * b);
                for _ in 1..2 * SWEEPS {
                    jacobi_sweep(matrix, d, b, x, r);
                }
            }
            return;
        }
        let (this, rest) = work.split_first_mut().expect("a level's work");
        let Work { b, x, r } = this;
        x.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(b.par_iter()).zip(d.par_iter()).for_each(|((x, b), d)| *x = OMEGA * d * b);
        for _ in 1..SWEEPS {
            jacobi_sweep(matrix, d, b, x, r);
        }
        residual(matrix, b, x, r);
        let below = &self.levels[l];
        let coarse = &mut rest[0];
        coarse.b.par_iter_mut().with_min_len(ROWS_PER_TASK).enumerate().for_each(|(c, b_c)| {
            let members = &below.members[below.member_start[c]..below.member_start[c + 1]];
            *b_c = members.iter().map(|&i| r[i as usize]).sum();
        });
        self.cycle(a, l + 1, rest);
        let x_c = &rest[0].x;
        x.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(below.aggregate.par_iter()).for_each(|(x, &c)| *x += OVER_CORRECTION * x_c[c as usize]);
        for _ in 0..SWEEPS {
            jacobi_sweep(matrix, d, b, x, r);
        }
    }
}

impl Level {
    /// Inverts `aggregate` into the member lists (a counting sort, so members increase).
    fn collect_members(&mut self, count: usize) {
        self.member_start.clear();
        self.member_start.resize(count + 1, 0);
        for &c in &self.aggregate {
            self.member_start[c as usize + 1] += 1;
        }
        for c in 0..count {
            self.member_start[c + 1] += self.member_start[c];
        }
        self.members.resize(self.aggregate.len(), 0);
        self.next.clear();
        self.next.extend_from_slice(&self.member_start);
        for (i, &c) in self.aggregate.iter().enumerate() {
            self.members[self.next[c as usize]] = i as u32;
            self.next[c as usize] += 1;
        }
    }

    /// This level's matrix, Pᵀ A P of the level above: entry (I, J) sums a_ij over i ∈ I, j ∈ J,
    /// in the order of I's members and of their stored entries.
    fn galerkin(&mut self, fine: &PpeMatrix) {
        let Self { aggregate, member_start, members, matrix, .. } = self;
        let count = member_start.len() - 1;
        matrix.reset((0..count).map(|c| members[member_start[c]..member_start[c + 1]].iter().map(|&i| fine.info[i as usize].nnz as usize).sum()));
        matrix.fill_columns(|c, rows, values| {
            SLOT_OF.with_borrow_mut(|slot_of| {
                if slot_of.len() < count {
                    slot_of.resize(count, FREE);
                }
                let mut k = 0;
                for &i in &members[member_start[c]..member_start[c + 1]] {
                    let (fine_rows, fine_values) = fine.column(i as usize);
                    for (&j, &a_ij) in fine_rows.iter().zip(fine_values) {
                        let to = aggregate[j as usize];
                        match slot_of[to as usize] {
                            FREE => {
                                slot_of[to as usize] = k as u32;
                                rows[k] = to;
                                values[k] = a_ij;
                                k += 1;
                            }
                            s => values[s as usize] += a_ij,
                        }
                    }
                }
                for &r in &rows[..k] {
                    slot_of[r as usize] = FREE;
                }
                finish_column(c, rows, values, k, false)
            })
        });
    }
}

/// The greedy aggregation of the module's header into `aggregate`; returns the number of
/// aggregates.
fn aggregate(a: &PpeMatrix, inverse_diagonal: &[f64], strong_start: &mut Vec<usize>, strong: &mut Vec<u32>, pass_one: &mut Vec<bool>, aggregate: &mut Vec<u32>) -> usize {
    let m = a.dim;
    // Strong neighbours of each unknown, in stored order: −a_ij ≥ θ √(a_ii a_jj), i.e.
    // a_ij² d_i d_j ≥ θ² with a_ij < 0.
    strong_start.clear();
    strong.clear();
    strong_start.push(0);
    for i in 0..m {
        let (rows, values) = a.column(i);
        for (&j, &a_ij) in rows.iter().zip(values) {
            if j as usize != i && a_ij < 0.0 && a_ij * a_ij * inverse_diagonal[i] * inverse_diagonal[j as usize] >= STRENGTH * STRENGTH {
                strong.push(j);
            }
        }
        strong_start.push(strong.len());
    }
    let neighbours = |i: usize| &strong[strong_start[i]..strong_start[i + 1]];
    aggregate.clear();
    aggregate.resize(m, FREE);
    pass_one.clear();
    pass_one.resize(m, false);
    let mut count = 0u32;
    // Pass 1: a node with all its strong neighbours free founds an aggregate with them.
    for i in 0..m {
        if aggregate[i] != FREE || neighbours(i).is_empty() || neighbours(i).iter().any(|&j| aggregate[j as usize] != FREE) {
            continue;
        }
        aggregate[i] = count;
        pass_one[i] = true;
        for &j in neighbours(i) {
            aggregate[j as usize] = count;
            pass_one[j as usize] = true;
        }
        count += 1;
    }
    // Pass 2: a free node joins the pass-1 aggregate of its strongest neighbour.
    for i in 0..m {
        if aggregate[i] != FREE {
            continue;
        }
        let (rows, values) = a.column(i);
        let mut best: Option<(f64, u32)> = None;
        for (&j, &a_ij) in rows.iter().zip(values) {
            if pass_one[j as usize] && neighbours(i).contains(&j) && best.is_none_or(|(b, _)| a_ij < b) {
                best = Some((a_ij, aggregate[j as usize]));
            }
        }
        if let Some((_, c)) = best {
            aggregate[i] = c;
        }
    }
    // Pass 3: what is left founds aggregates with its free strong neighbours (alone if none).
    for i in 0..m {
        if aggregate[i] != FREE {
            continue;
        }
        aggregate[i] = count;
        for &j in neighbours(i) {
            if aggregate[j as usize] == FREE {
                aggregate[j as usize] = count;
            }
        }
        count += 1;
    }
    count as usize
}

/// r = b − A x, rows in parallel.
fn residual(a: &PpeMatrix, b: &[f64], x: &[f64], r: &mut [f64]) {
    r.par_iter_mut().with_min_len(ROWS_PER_TASK).enumerate().for_each(|(i, r_i)| {
        let (rows, values) = a.column(i);
        let mut ax = 0.0;
        for (&j, &a_ij) in rows.iter().zip(values) {
            ax += a_ij * x[j as usize];
        }
        *r_i = b[i] - ax;
    });
}

/// x ← x + ω D⁻¹ (b − A x), with r as scratch.
fn jacobi_sweep(a: &PpeMatrix, d: &[f64], b: &[f64], x: &mut [f64], r: &mut [f64]) {
    residual(a, b, x, r);
    x.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(r.par_iter()).zip(d.par_iter()).for_each(|((x, r), d)| *x += OMEGA * d * r);
}

/// The lower Cholesky factor of the (small, SPD) matrix `a`, dense and row-major, in `factor`.
fn dense_cholesky(a: &PpeMatrix, factor: &mut Vec<f64>) {
    let m = a.dim;
    factor.clear();
    factor.resize(m * m, 0.0);
    for c in 0..m {
        let (rows, values) = a.column(c);
        for (&r, &v) in rows.iter().zip(values) {
            factor[r as usize * m + c] = v;
        }
    }
    for j in 0..m {
        let (done, rest) = factor.split_at_mut(j * m);
        let row_j = &mut rest[..m];
        for k in 0..j {
            let row_k = &done[k * m..k * m + m];
            let s: f64 = row_j[..k].iter().zip(&row_k[..k]).map(|(a, b)| a * b).sum();
            row_j[k] = (row_j[k] - s) / row_k[k];
        }
        let s: f64 = row_j[..j].iter().map(|v| v * v).sum();
        // SPD in exact arithmetic; a round-off breakdown keeps the diagonal (still SPD).
        let pivot = row_j[j] - s;
        row_j[j] = if pivot > 0.0 { pivot.sqrt() } else { row_j[j].sqrt() };
    }
}

/// x ← (L Lᵀ)⁻¹ x with the dense row-major factor L.
fn dense_solve(factor: &[f64], x: &mut [f64]) {
    let m = x.len();
    for i in 0..m {
        let row = &factor[i * m..i * m + m];
        let s: f64 = row[..i].iter().zip(&x[..i]).map(|(a, b)| a * b).sum();
        x[i] = (x[i] - s) / row[i];
    }
    for i in (0..m).rev() {
        x[i] /= factor[i * m + i];
        let x_i = x[i];
        for k in 0..i {
            x[k] -= factor[i * m + k] * x_i;
        }
    }
}

/// The cycle as faer's preconditioner, bound to the finest matrix.
#[derive(Debug)]
pub struct AmgPrecond<'a> {
    pub amg: &'a Amg,
    pub matrix: &'a PpeMatrix,
}

impl LinOp<f64> for AmgPrecond<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.matrix.dim
    }
    fn ncols(&self) -> usize {
        self.matrix.dim
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            let z = column_slice_mut(out.rb_mut(), j);
            z.copy_from_slice(column_slice(rhs, j));
            self.amg.apply_in_place(self.matrix, z);
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

impl Precond<f64> for AmgPrecond<'_> {
    fn apply_in_place_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn apply_in_place(&self, mut rhs: MatMut<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for j in 0..rhs.ncols() {
            self.amg.apply_in_place(self.matrix, column_slice_mut(rhs.rb_mut(), j));
        }
    }
    fn conj_apply_in_place(&self, rhs: MatMut<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply_in_place(rhs, par, stack);
    }
}
