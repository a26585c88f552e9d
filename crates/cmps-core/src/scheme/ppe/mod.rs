//! The pressure Poisson equation: assembled as a sparse symmetric positive definite matrix and
//! solved by preconditioned conjugate gradient (faer). The only module that uses faer.
//!
//! Row i (a fluid or wall particle not on the free surface) reads
//! (Σⱼ aᵢⱼ + c) pᵢ − Σⱼ∈unknowns aᵢⱼ pⱼ = bᵢ, with aᵢⱼ = (2d/(λ0 n0)) w(|r_ij|) (eq 4 with its sign
//! flipped), c = ρα/Δt² the artificial compressibility, and bᵢ the source. Free-surface
//! neighbours (p = 0) only add to the diagonal; dummy particles take no part.
//!
//! The matrix is built column by column straight from the neighbour lists, in parallel
//! ([`PpeMatrix`]). faer's CG calls our operator product and preconditioners through its
//! `LinOp`/`Precond` traits: the product, Jacobi and the multigrid cycle ([`Amg`], the default)
//! run on rayon's pool, IC(0) ([`Ic0`]) is a sequential recurrence, and faer's own vector
//! kernels run with `Par::Seq`. Every output entry
//! is computed from its inputs in a fixed order, so a solve gives the same bits on any number
//! of threads. All storage is kept between solves: once the sizes have settled, a solve
//! allocates nothing.

mod amg;
mod matrix;
mod precond;

use std::mem::MaybeUninit;

use faer::dyn_stack::MemStack;
use faer::matrix_free::conjugate_gradient::{conjugate_gradient, conjugate_gradient_scratch, CgError, CgInfo, CgParams};
use faer::matrix_free::{IdentityPrecond, InitialGuessStatus, LinOp, Precond};
use faer::{Mat, Par};
use rayon::prelude::*;

pub use amg::Amg;
use amg::AmgPrecond;
pub use matrix::PpeMatrix;
use matrix::ROWS_PER_TASK;
pub use precond::{Ic0, Jacobi};

use crate::setup::case::Preconditioner;
use crate::scheme::operators::Stencil;
use crate::model::particles::Kind;
use crate::model::weight::LaplacianWeight;
#[cfg(test)]
use crate::model::weight::LatticeReference;

const NOT_UNKNOWN: usize = usize::MAX;

/// Settings of one solve (from `[solver]`).
#[derive(Clone, Copy, Debug)]
pub struct SolveParams {
    pub tolerance: f64,
    pub absolute_tolerance: f64,
    pub max_iterations: usize,
    pub preconditioner: Preconditioner,
}

/// How a solve went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveReport {
    pub unknowns: usize,
    pub iterations: usize,
    /// ‖Ap − b‖/‖b‖ at the end (0 when b = 0).
    pub residual: f64,
    pub converged: bool,
    /// Clusters of unknowns with no free-surface neighbour, whose diagonal was doubled.
    pub closed_clusters: usize,
}

/// What [`PressureSolver::assemble`] built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Assembly {
    pub unknowns: usize,
    /// Stored entries of the matrix, the diagonal included.
    pub nonzeros: usize,
    /// Clusters of unknowns with no free-surface neighbour, whose diagonal was doubled.
    pub closed_clusters: usize,
}

/// Rows of the PPE in compressed form ([`PressureSolver::numbered_rows`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NumberedRows {
    /// The particle of each row.
    pub particle: Vec<usize>,
    /// Row k's entries are `row_start[k]..row_start[k + 1]` of `columns` and `values`.
    pub row_start: Vec<usize>,
    pub columns: Vec<usize>,
    pub values: Vec<f64>,
}

/// The PPE of one instant, (−⟨∇²⟩ + c) p = b over the unknowns of `stencil`: every non-dummy
/// particle not on the free surface.
#[derive(Clone, Copy)]
pub struct Ppe<'a, const D: usize> {
    pub stencil: &'a Stencil<'a, D>,
    pub free_surface: &'a [bool],
    /// b at every particle.
    pub source: &'a [f64],
    /// The pair coefficient of ⟨∇²⟩.
    pub laplacian: &'a LaplacianWeight,
    /// c = ρα/Δt², the artificial compressibility (0 for none).
    pub compressibility_term: f64,
}

/// Reusable storage of the pressure solve.
#[derive(Default)]
pub struct PressureSolver {
    /// Unknown of each particle, or [`NOT_UNKNOWN`].
    row_of: Vec<usize>,
    /// Particle of each unknown, increasing.
    particle_of: Vec<usize>,
    matrix: PpeMatrix,
    closed_clusters: usize,
    jacobi: Jacobi,
    ic0: Ic0,
    amg: Amg,
    b: Option<Mat<f64>>,
    x: Option<Mat<f64>>,
    stack: Vec<MaybeUninit<u8>>,
    parent: Vec<usize>,
    cluster_state: Vec<u8>,
}

impl PressureSolver {
    /// Solves for the pressure of every particle: unknowns from the PPE, zero on the free surface
    /// and at dummy particles. `pressure` holds the warm start on entry.
    /// [`PressureSolver::assemble`] followed by [`PressureSolver::solve_assembled`].
    pub fn solve<const D: usize>(&mut self, ppe: &Ppe<'_, D>, params: &SolveParams, pressure: &mut [f64]) -> SolveReport {
        self.assemble(ppe.stencil, ppe.free_surface, ppe.laplacian, ppe.compressibility_term);
        self.solve_assembled(ppe.source, params, pressure)
    }

    /// Builds the matrix of the particles in `stencil` (unknowns: every non-dummy particle not
    /// on the free surface).
    pub fn assemble<const D: usize>(
        &mut self,
        stencil: &Stencil<'_, D>,
        free_surface: &[bool],
        laplacian: &LaplacianWeight,
        compressibility_term: f64,
    ) -> Assembly {
        let n = stencil.len();
        self.row_of.clear();
        self.row_of.resize(n, NOT_UNKNOWN);
        self.particle_of.clear();
        for i in 0..n {
            if stencil.kind[i] != Kind::Dummy && !free_surface[i] {
                self.row_of[i] = self.particle_of.len();
                self.particle_of.push(i);
            }
        }
        let m = self.particle_of.len();
        assert!(m < u32::MAX as usize, "{m} pressure unknowns do not fit the matrix's 32-bit row indices");
        let Self { row_of, particle_of, matrix, .. } = self;
        // Slot of column c: the neighbours of its particle, plus the diagonal. On several ranks
        // only the columns of the particles this process owns are handed on
        // ([`Self::numbered_rows`]): a halo copy's column is a unit diagonal.
        matrix.reset(particle_of.iter().map(|&i| if stencil.counts(i) { stencil.neighbours.of(i).len() + 1 } else { 1 }));
        matrix.fill_columns(|c, rows, values| {
            let i = particle_of[c];
            if !stencil.counts(i) {
                rows[0] = c as u32;
                values[0] = 1.0;
                return matrix::finish_column(c, rows, values, 1, true);
            }
            let mut diagonal = compressibility_term;
            let mut touches_surface = false;
            let mut k = 0;
            for &j in stencil.neighbours.of(i) {
                if stencil.kind[j] == Kind::Dummy {
                    continue;
                }
                let a_ij = laplacian.of(stencil.r_ij(i, j).norm());
                if a_ij == 0.0 {
                    continue;
                }
                diagonal += a_ij;
                match row_of[j] {
                    NOT_UNKNOWN => touches_surface = true,
                    r => {
                        rows[k] = r as u32;
                        values[k] = -a_ij;
                        k += 1;
                    }
                }
            }
            rows[k] = c as u32;
            values[k] = diagonal;
            k += 1;
            // The neighbour list is a few runs already sorted by index.
            matrix::finish_column(c, rows, values, k, touches_surface)
        });
        self.closed_clusters = if compressibility_term == 0.0 { self.regularise_closed_clusters() } else { 0 };
        Assembly { unknowns: m, nonzeros: self.matrix.nonzeros(), closed_clusters: self.closed_clusters }
    }

    /// Solves the last assembled system for `source` from the warm start in `pressure`, and
    /// writes the pressure of every particle (zero where there is no unknown). The particles
    /// must be those of the assembly.
    /// Runs on the solver's thread pool ([`crate::scheme::pool`]), as the time step does.
    pub fn solve_assembled(&mut self, source: &[f64], params: &SolveParams, pressure: &mut [f64]) -> SolveReport {
        crate::scheme::pool::install(|| self.solve_assembled_on_pool(source, params, pressure))
    }

    fn solve_assembled_on_pool(&mut self, source: &[f64], params: &SolveParams, pressure: &mut [f64]) -> SolveReport {
        assert_eq!(pressure.len(), self.row_of.len(), "pressure of the assembled particles");
        let m = self.particle_of.len();
        let mut report = SolveReport { unknowns: m, converged: true, closed_clusters: self.closed_clusters, ..Default::default() };
        if m == 0 {
            pressure.fill(0.0);
            return report;
        }
        let Self { particle_of, row_of, matrix, jacobi, ic0, amg, b, x, stack, .. } = self;
        let b = sized(b, m);
        let x = sized(x, m);
        gather(matrix::column_slice_mut(b.as_mut(), 0), particle_of, source);
        gather(matrix::column_slice_mut(x.as_mut(), 0), particle_of, pressure);
        let cg = CgParams {
            // Zero-initial-guess mode misreports SPD operators in faer 0.24: always pass the iterate.
            initial_guess: InitialGuessStatus::MaybeNonZero,
            abs_tolerance: params.absolute_tolerance,
            rel_tolerance: params.tolerance,
            max_iters: params.max_iterations,
            ..Default::default()
        };
        let result = match params.preconditioner {
            Preconditioner::Jacobi => {
                jacobi.factor(matrix);
                run_cg(x, &*jacobi, matrix, b, cg, stack)
            }
            Preconditioner::Ic0 => {
                ic0.factor(matrix);
                run_cg(x, &*ic0, matrix, b, cg, stack)
            }
            Preconditioner::Amg => {
                amg.factor(matrix);
                run_cg(x, AmgPrecond { amg: &*amg, matrix: &*matrix }, matrix, b, cg, stack)
            }
            Preconditioner::None => run_cg(x, IdentityPrecond { dim: m }, matrix, b, cg, stack),
        };
        match result {
            Ok(info) => {
                report.iterations = info.iter_count;
                report.residual = info.rel_residual;
            }
            Err(CgError::NoConvergence { rel_residual, .. }) => {
                report.iterations = params.max_iterations;
                report.residual = rel_residual;
                report.converged = false;
            }
            Err(_) => {
                report.converged = false;
                report.residual = f64::NAN;
            }
        }
        let x = matrix::column_slice(x.as_ref(), 0);
        pressure.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(row_of.par_iter()).for_each(|(p, &r)| {
            *p = if r == NOT_UNKNOWN { 0.0 } else { x[r] };
        });
        report
    }

    /// The last assembled matrix (unknowns in increasing particle index).
    pub fn matrix(&self) -> &PpeMatrix {
        &self.matrix
    }

    /// The particle of each unknown of the last assembly.
    pub fn particle_of(&self) -> &[usize] {
        &self.particle_of
    }

    /// The rows of the last assembly's unknowns whose particles `keep` selects, in compressed
    /// rows, each column renumbered as `number` of its particle: the block a rank hands a
    /// distributed solver, in the numbering of the whole system.
    pub fn numbered_rows(&self, keep: impl Fn(usize) -> bool, number: impl Fn(usize) -> usize) -> NumberedRows {
        let mut rows = NumberedRows { row_start: vec![0], ..Default::default() };
        for (r, &i) in self.particle_of.iter().enumerate() {
            if keep(i) {
                // The matrix is symmetric: column r is row r.
                let (entries, values) = self.matrix.column(r);
                rows.columns.extend(entries.iter().map(|&c| number(self.particle_of[c as usize])));
                rows.values.extend_from_slice(values);
                rows.row_start.push(rows.columns.len());
                rows.particle.push(i);
            }
        }
        rows
    }

    /// With no compressibility, a cluster of unknowns that touches no free-surface particle makes
    /// the matrix singular; as the MPS textbook does, double its diagonal. Returns the number of
    /// such clusters.
    fn regularise_closed_clusters(&mut self) -> usize {
        const OPEN: u8 = 1;
        const COUNTED: u8 = 2;
        let m = self.particle_of.len();
        let parent = &mut self.parent;
        parent.clear();
        parent.extend(0..m);
        fn root(parent: &mut [usize], mut a: usize) -> usize {
            while parent[a] != a {
                parent[a] = parent[parent[a]];
                a = parent[a];
            }
            a
        }
        for c in 0..m {
            let (rows, _) = self.matrix.column(c);
            for &r in rows {
                let (a, b) = (root(parent, r as usize), root(parent, c));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let state = &mut self.cluster_state;
        state.clear();
        state.resize(m, 0);
        for c in 0..m {
            if self.matrix.info[c].touches_surface {
                let top = root(parent, c);
                state[top] = OPEN;
            }
        }
        let mut closed = 0;
        for c in 0..m {
            let top = root(parent, c);
            if state[top] != OPEN {
                let at = self.matrix.start[c] + self.matrix.info[c].diagonal_at as usize;
                self.matrix.value[at] *= 2.0;
                if state[top] != COUNTED {
                    state[top] = COUNTED;
                    closed += 1;
                }
            }
        }
        closed
    }
}

/// An m × 1 faer matrix in `slot`, reusing its memory (faer's storage is aligned, so its SIMD
/// kernels see the same layout every step).
fn sized(slot: &mut Option<Mat<f64>>, m: usize) -> &mut Mat<f64> {
    let mat = slot.get_or_insert_with(|| Mat::zeros(m, 1));
    mat.resize_with(m, 1, |_, _| 0.0);
    mat
}

/// out[r] = values[particle_of[r]], in parallel.
fn gather(out: &mut [f64], particle_of: &[usize], values: &[f64]) {
    out.par_iter_mut().with_min_len(ROWS_PER_TASK).zip(particle_of.par_iter()).for_each(|(o, &i)| *o = values[i]);
}

/// faer's CG with its workspace in `stack` (grown when needed, never shrunk).
fn run_cg(
    x: &mut Mat<f64>,
    precond: impl Precond<f64>,
    matrix: &PpeMatrix,
    b: &Mat<f64>,
    params: CgParams<f64>,
    stack: &mut Vec<MaybeUninit<u8>>,
) -> Result<CgInfo<f64>, CgError<f64>> {
    // faer's kernels stay sequential; the operator and preconditioner use rayon themselves.
    let par = Par::Seq;
    let bytes = conjugate_gradient_scratch(&precond, matrix, 1, par).unaligned_bytes_required();
    if stack.len() < bytes {
        stack.resize(bytes, MaybeUninit::uninit());
    }
    debug_assert_eq!(LinOp::<f64>::nrows(matrix), x.nrows());
    conjugate_gradient(x.as_mut(), precond, matrix, b.as_ref(), params, |_| {}, par, MemStack::new(stack))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::particles::Vector;
    use crate::model::space::Space;

    /// A block of fluid on a lattice, its top rows on the free surface, slightly perturbed.
    fn block() -> (Vec<Vector<2>>, Vec<Kind>, Vec<bool>, Space<2>, LatticeReference) {
        block_of(20)
    }

    /// An n × n block (`block` is 20 × 20).
    fn block_of(n: usize) -> (Vec<Vector<2>>, Vec<Kind>, Vec<bool>, Space<2>, LatticeReference) {
        let l0 = 0.1;
        let position: Vec<Vector<2>> = (0..n * n)
            .map(|k| Vector::<2>::new((k % n) as f64 * l0 + 0.01 * ((k * 7) % 5) as f64 * l0, (k / n) as f64 * l0))
            .collect();
        let free_surface = (0..n * n).map(|k| k / n >= n - 2 || k % n == 0 || k % n == n - 1).collect();
        let space = Space::new(Vector::<2>::repeat(-0.2), Vector::<2>::repeat(n as f64 * l0 + 0.2), [false; 2]);
        (position, vec![Kind::Fluid; n * n], free_surface, space, LatticeReference::on_lattice::<2>(l0, 3.1 * l0))
    }

    fn params(preconditioner: Preconditioner) -> SolveParams {
        SolveParams { tolerance: 1e-10, absolute_tolerance: 0.0, max_iterations: 5000, preconditioner }
    }

    const ALL: [Preconditioner; 4] = [Preconditioner::Jacobi, Preconditioner::Ic0, Preconditioner::Amg, Preconditioner::None];

    /// The assembled matrix as a dense faer matrix.
    fn dense(matrix: &PpeMatrix) -> Mat<f64> {
        let mut a = Mat::<f64>::zeros(matrix.dim, matrix.dim);
        for c in 0..matrix.dim {
            let (rows, values) = matrix.column(c);
            for (&r, &v) in rows.iter().zip(values) {
                a[(r as usize, c)] = v;
            }
        }
        a
    }

    #[test]
    fn matrix_is_symmetric_with_positive_diagonal_and_cg_meets_its_tolerance() {
        let (position, kind, free_surface, space, reference) = block();
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let source: Vec<f64> = position.iter().map(|x| 1000.0 * (1.0 + x[0] - x[1])).collect();
        for preconditioner in ALL {
            let params = params(preconditioner);
            let mut solver = PressureSolver::default();
            let mut pressure = vec![0.0; position.len()];
            let report = solver.solve(&Ppe { stencil: &stencil, free_surface: &free_surface, source: &source, laplacian: &LaplacianWeight::standard::<2>(&reference), compressibility_term: 0.0 }, &params, &mut pressure);
            assert!(report.converged, "{preconditioner:?}: {report:?}");
            assert_eq!(report.closed_clusters, 0);
            let m = report.unknowns;
            let dense = dense(solver.matrix());
            for r in 0..m {
                let (rows, _) = solver.matrix().column(r);
                assert!(rows.windows(2).all(|w| w[0] < w[1]), "column {r} sorted");
                assert!(dense[(r, r)] > 0.0, "diagonal {r}");
                for c in 0..m {
                    assert_eq!(dense[(r, c)], dense[(c, r)], "symmetry at ({r}, {c})");
                }
            }
            // ‖Ap − b‖ ≤ tol ‖b‖, the solver's own criterion, checked independently.
            let x = Mat::<f64>::from_fn(m, 1, |r, _| pressure[solver.particle_of[r]]);
            let b = Mat::<f64>::from_fn(m, 1, |r, _| source[solver.particle_of[r]]);
            let residual = (&dense * &x - &b).norm_l2() / b.norm_l2();
            assert!(residual <= params.tolerance * (1.0 + 1e-6), "{preconditioner:?}: residual {residual:e}");
            assert!(pressure.iter().zip(&free_surface).all(|(p, s)| !*s || *p == 0.0), "Dirichlet p = 0");
            println!("{preconditioner:?}: {} iterations for {m} unknowns", report.iterations);
        }
    }

    /// The assembly's matrix is the one the triplet assembly of the first version built (same
    /// entries, same bits): rebuilt here the slow way from the definition.
    #[test]
    fn matrix_matches_its_definition_entry_by_entry() {
        let (position, kind, free_surface, space, reference) = block();
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let c = 123.0;
        let mut solver = PressureSolver::default();
        let assembly = solver.assemble(&stencil, &free_surface, &LaplacianWeight::standard::<2>(&reference), c);
        let unknowns: Vec<usize> = (0..position.len()).filter(|&i| !free_surface[i]).collect();
        assert_eq!(assembly.unknowns, unknowns.len());
        let a = dense(solver.matrix());
        for (r, &i) in unknowns.iter().enumerate() {
            let mut diagonal = c;
            for &j in neighbours.of(i) {
                let a_ij = LaplacianWeight::standard::<2>(&reference).of(stencil.r_ij(i, j).norm());
                diagonal += a_ij;
                if let Some(col) = unknowns.iter().position(|&u| u == j) {
                    assert_eq!(a[(r, col)], -a_ij, "entry ({i}, {j})");
                }
            }
            assert_eq!(a[(r, r)], diagonal, "diagonal of {i}");
        }
    }

    #[test]
    fn a_closed_cluster_without_compressibility_is_regularised() {
        let (position, kind, _, space, reference) = block();
        let free_surface = vec![false; position.len()];
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let source = vec![1.0; position.len()];
        for preconditioner in ALL {
            let mut pressure = vec![0.0; position.len()];
            let report = PressureSolver::default().solve(&Ppe { stencil: &stencil, free_surface: &free_surface, source: &source, laplacian: &LaplacianWeight::standard::<2>(&reference), compressibility_term: 0.0 }, &params(preconditioner), &mut pressure);
            assert_eq!(report.closed_clusters, 1);
            assert!(report.converged && pressure.iter().all(|p| p.is_finite()), "{preconditioner:?}: {report:?}");
        }
    }

    /// On a line of particles the matrix is banded and full within its band, so Cholesky has
    /// no fill: IC(0) is the exact factorisation and CG converges in one iteration.
    #[test]
    fn ic0_is_exact_cholesky_without_fill() {
        let l0 = 0.1;
        let n = 60;
        let position: Vec<Vector<2>> = (0..n).map(|k| Vector::<2>::new(k as f64 * l0, 0.0)).collect();
        let kind = vec![Kind::Fluid; n];
        let free_surface: Vec<bool> = (0..n).map(|k| k == 0 || k == n - 1).collect();
        let space = Space::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(7.0), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 3.1 * l0);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let source: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).sin()).collect();
        let mut pressure = vec![0.0; n];
        let report = PressureSolver::default().solve(&Ppe { stencil: &stencil, free_surface: &free_surface, source: &source, laplacian: &LaplacianWeight::standard::<2>(&reference), compressibility_term: 0.0 }, &params(Preconditioner::Ic0), &mut pressure);
        assert!(report.converged && report.iterations == 1, "{report:?}");
    }

    /// IC(0) needs markedly fewer iterations than Jacobi on the perturbed block, and a solve
    /// gives the same bits on one thread and on three.
    #[test]
    fn ic0_beats_jacobi_and_solves_do_not_depend_on_the_thread_count() {
        let (position, kind, free_surface, space, reference) = block();
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let source: Vec<f64> = position.iter().map(|x| 1000.0 * (1.0 + x[0] - x[1])).collect();
        let solve_on = |threads: usize, preconditioner: Preconditioner| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            pool.install(|| {
                let mut pressure = vec![0.0; position.len()];
                let report = PressureSolver::default().solve(&Ppe { stencil: &stencil, free_surface: &free_surface, source: &source, laplacian: &LaplacianWeight::standard::<2>(&reference), compressibility_term: 1.0 }, &params(preconditioner), &mut pressure);
                (report, pressure)
            })
        };
        let (jacobi, _) = solve_on(1, Preconditioner::Jacobi);
        let (ic0, _) = solve_on(1, Preconditioner::Ic0);
        println!("iterations: Jacobi {}, IC(0) {}", jacobi.iterations, ic0.iterations);
        assert!(2 * ic0.iterations < jacobi.iterations, "IC(0) {} vs Jacobi {}", ic0.iterations, jacobi.iterations);
        for preconditioner in ALL {
            let (one, p1) = solve_on(1, preconditioner);
            let (three, p3) = solve_on(3, preconditioner);
            assert_eq!(one, three, "{preconditioner:?}");
            assert!(p1.iter().zip(&p3).all(|(a, b)| a.to_bits() == b.to_bits()), "{preconditioner:?}: pressures differ");
        }
    }

    /// On a block of 14 400 unknowns (four levels): the V-cycle is a symmetric positive definite
    /// operator (what CG needs), and CG with it needs a fraction of IC(0)'s iterations.
    #[test]
    fn amg_cycle_is_symmetric_positive_definite_and_beats_ic0() {
        // ⟨Bu, v⟩ = ⟨u, Bv⟩ holds to round-off of sums of ≈ 10⁴ terms of either sign.
        const SYMMETRY: f64 = 1e-10;
        // Enough power iterations for two digits of the extreme eigenvalues of BA.
        const POWER_ITERATIONS: usize = 300;
        let (position, kind, free_surface, space, reference) = block_of(122);
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let mut solver = PressureSolver::default();
        let assembly = solver.assemble(&stencil, &free_surface, &LaplacianWeight::standard::<2>(&reference), 0.0);
        let m = assembly.unknowns;
        let mut amg = Amg::default();
        amg.factor(solver.matrix());
        let sizes = amg.sizes_below();
        println!("AMG: {m} unknowns, coarse levels {sizes:?}");
        assert!(sizes.len() >= 2 && *sizes.last().unwrap() <= 400, "{sizes:?}");
        let apply = |u: &[f64]| {
            let mut z = u.to_vec();
            amg.apply_in_place(solver.matrix(), &mut z);
            z
        };
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
        for seed in 0..3u64 {
            let u: Vec<f64> = (0..m).map(|k| ((k as u64 * 2654435761 + seed * 97) % 1000) as f64 / 500.0 - 1.0).collect();
            let v: Vec<f64> = (0..m).map(|k| ((k as u64 * 40503 + seed * 31 + 7) % 997) as f64 / 498.5 - 1.0).collect();
            let (bu, bv) = (apply(&u), apply(&v));
            let (ubv, buv) = (dot(&u, &bv), dot(&bu, &v));
            assert!((ubv - buv).abs() <= SYMMETRY * dot(&bu, &u).abs().max(dot(&bv, &v).abs()), "⟨u,Bv⟩ {ubv:e} ⟨Bu,v⟩ {buv:e}");
            assert!(dot(&bu, &u) > 0.0 && dot(&bv, &v) > 0.0, "positive");
        }
        // The spectrum of BA, by power iteration: λ_max, then λ_min from the top of λ_max − BA.
        let a = solver.matrix();
        let ba = |v: &[f64]| {
            let mut av = vec![0.0; m];
            a.multiply(v, &mut av);
            apply(&av)
        };
        let top = |shift: f64| {
            let mut v: Vec<f64> = (0..m).map(|k| 1.0 + ((k * 37) % 11) as f64 / 11.0).collect();
            let mut lambda = 0.0;
            for _ in 0..POWER_ITERATIONS {
                let norm = dot(&v, &v).sqrt();
                v.iter_mut().for_each(|x| *x /= norm);
                let w: Vec<f64> = ba(&v).iter().zip(&v).map(|(bav, v)| shift * v - bav).collect();
                lambda = dot(&w, &v).abs();
                v = w;
            }
            lambda
        };
        let lambda_max = top(0.0);
        let lambda_min = 1.01 * lambda_max - top(1.01 * lambda_max);
        println!("λ(BA) in [{lambda_min:.4}, {lambda_max:.4}], κ = {:.1}", lambda_max / lambda_min);
        assert!(lambda_min > 0.0, "BA has a non-positive eigenvalue {lambda_min}");
        let source: Vec<f64> = position.iter().map(|x| 1000.0 * (1.0 + x[0] - x[1])).collect();
        let solve = |preconditioner| {
            let mut pressure = vec![0.0; position.len()];
            PressureSolver::default().solve(&Ppe { stencil: &stencil, free_surface: &free_surface, source: &source, laplacian: &LaplacianWeight::standard::<2>(&reference), compressibility_term: 0.0 }, &params(preconditioner), &mut pressure)
        };
        let (ic0, amg) = (solve(Preconditioner::Ic0), solve(Preconditioner::Amg));
        println!("iterations: IC(0) {}, AMG {}", ic0.iterations, amg.iterations);
        assert!(amg.converged && 2 * amg.iterations < ic0.iterations, "AMG {amg:?} vs IC(0) {ic0:?}");
    }
}
