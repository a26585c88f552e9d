//! The pressure Poisson equation: assembled as a sparse symmetric positive definite matrix and
//! solved by preconditioned conjugate gradient (faer). The only module that uses faer.
//!
//! Row i (a fluid or wall particle not on the free surface) reads
//! (Σⱼ aᵢⱼ + c) pᵢ − Σⱼ∈unknowns aᵢⱼ pⱼ = bᵢ, with aᵢⱼ = (2d/(λ0 n0)) w(|r_ij|) (eq 4 with its sign
//! flipped), c = ρα/Δt² the artificial compressibility, and bᵢ the source. Free-surface
//! neighbours (p = 0) only add to the diagonal; dummy particles take no part.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::matrix_free::conjugate_gradient::{conjugate_gradient, conjugate_gradient_scratch, CgError, CgParams};
use faer::matrix_free::{IdentityPrecond, InitialGuessStatus};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Col, Mat, Par};

use crate::case::Preconditioner;
use crate::operators::mps::laplacian_weight;
use crate::operators::Stencil;
use crate::particles::Kind;
use crate::weight::LatticeReference;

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

/// Reusable storage of the pressure solve.
#[derive(Default)]
pub struct PressureSolver {
    row_of: Vec<usize>,
    particle_of: Vec<usize>,
    triplets: Vec<Triplet<usize, usize, f64>>,
    diagonal: Vec<f64>,
    touches_surface: Vec<bool>,
}

impl PressureSolver {
    /// Solves for the pressure of every particle: unknowns from the PPE, zero on the free surface
    /// and at dummy particles. `pressure` holds the warm start on entry.
    pub fn solve<const D: usize>(
        &mut self,
        stencil: &Stencil<'_, D>,
        free_surface: &[bool],
        source: &[f64],
        reference: &LatticeReference,
        compressibility_term: f64,
        params: &SolveParams,
        pressure: &mut [f64],
    ) -> SolveReport {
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
        self.triplets.clear();
        self.diagonal.clear();
        self.diagonal.resize(m, compressibility_term);
        self.touches_surface.clear();
        self.touches_surface.resize(m, false);
        for (row, &i) in self.particle_of.iter().enumerate() {
            for &j in stencil.neighbours.of(i) {
                if stencil.kind[j] == Kind::Dummy {
                    continue;
                }
                let a_ij = laplacian_weight::<D>(reference, stencil.r_ij(i, j).norm());
                if a_ij == 0.0 {
                    continue;
                }
                self.diagonal[row] += a_ij;
                match self.row_of[j] {
                    NOT_UNKNOWN => self.touches_surface[row] = true,
                    col => self.triplets.push(Triplet::new(row, col, -a_ij)),
                }
            }
        }
        let closed_clusters = if compressibility_term == 0.0 { self.regularise_closed_clusters() } else { 0 };
        self.triplets.extend((0..m).map(|r| Triplet::new(r, r, self.diagonal[r])));
        for i in 0..n {
            if self.row_of[i] == NOT_UNKNOWN {
                pressure[i] = 0.0;
            }
        }
        let mut report = SolveReport { unknowns: m, converged: true, closed_clusters, ..Default::default() };
        if m == 0 {
            return report;
        }
        let matrix = match SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &self.triplets) {
            Ok(matrix) => matrix,
            Err(_) => {
                report.converged = false;
                report.residual = f64::INFINITY;
                return report;
            }
        };
        let b = Mat::<f64>::from_fn(m, 1, |r, _| source[self.particle_of[r]]);
        let mut x = Mat::<f64>::from_fn(m, 1, |r, _| pressure[self.particle_of[r]]);
        let cg = CgParams {
            // Zero-initial-guess mode misreports SPD operators in faer 0.24: always pass the iterate.
            initial_guess: InitialGuessStatus::MaybeNonZero,
            abs_tolerance: params.absolute_tolerance,
            rel_tolerance: params.tolerance,
            max_iters: params.max_iterations,
            ..Default::default()
        };
        let par = Par::Seq;
        let result = match params.preconditioner {
            Preconditioner::Jacobi => {
                let inverse_diagonal = Col::<f64>::from_fn(m, |r| 1.0 / self.diagonal[r]).into_diagonal();
                let mut buffer = MemBuffer::new(conjugate_gradient_scratch(&inverse_diagonal, &matrix, 1, par));
                conjugate_gradient(x.as_mut(), &inverse_diagonal, &matrix, b.as_ref(), cg, |_| {}, par, MemStack::new(&mut buffer))
            }
            Preconditioner::None => {
                let mut buffer = MemBuffer::new(conjugate_gradient_scratch(IdentityPrecond { dim: m }, &matrix, 1, par));
                conjugate_gradient(x.as_mut(), IdentityPrecond { dim: m }, &matrix, b.as_ref(), cg, |_| {}, par, MemStack::new(&mut buffer))
            }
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
        for (r, &i) in self.particle_of.iter().enumerate() {
            pressure[i] = x[(r, 0)];
        }
        report
    }

    /// With no compressibility, a cluster of unknowns that touches no free-surface particle makes
    /// the matrix singular; as the MPS textbook does, double its diagonal. Returns the number of
    /// such clusters.
    fn regularise_closed_clusters(&mut self) -> usize {
        let m = self.particle_of.len();
        let mut parent: Vec<usize> = (0..m).collect();
        fn root(parent: &mut [usize], mut a: usize) -> usize {
            while parent[a] != a {
                parent[a] = parent[parent[a]];
                a = parent[a];
            }
            a
        }
        for t in &self.triplets {
            let (a, b) = (root(&mut parent, t.row), root(&mut parent, t.col));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
        let mut open = vec![false; m];
        for r in 0..m {
            if self.touches_surface[r] {
                let top = root(&mut parent, r);
                open[top] = true;
            }
        }
        let mut closed = std::collections::BTreeSet::new();
        for r in 0..m {
            let top = root(&mut parent, r);
            if !open[top] {
                self.diagonal[r] *= 2.0;
                closed.insert(top);
            }
        }
        closed.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbour::{CellGrid, NeighbourList};
    use crate::particles::Vector;
    use crate::space::Space;
    use faer::sparse::SparseColMatRef;

    /// A block of fluid on a lattice, its top rows on the free surface, slightly perturbed.
    fn block() -> (Vec<Vector<2>>, Vec<Kind>, Vec<bool>, Space<2>, LatticeReference) {
        let l0 = 0.1;
        let n = 20;
        let position: Vec<Vector<2>> = (0..n * n)
            .map(|k| Vector::<2>::new((k % n) as f64 * l0 + 0.01 * ((k * 7) % 5) as f64 * l0, (k / n) as f64 * l0))
            .collect();
        let free_surface = (0..n * n).map(|k| k / n >= n - 2 || k % n == 0 || k % n == n - 1).collect();
        let space = Space::new(Vector::<2>::repeat(-0.2), Vector::<2>::repeat(2.2), [false; 2]);
        (position, vec![Kind::Fluid; n * n], free_surface, space, LatticeReference::on_lattice::<2>(l0, 3.1 * l0))
    }

    #[test]
    fn matrix_is_symmetric_with_positive_diagonal_and_cg_meets_its_tolerance() {
        let (position, kind, free_surface, space, reference) = block();
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space };
        let source: Vec<f64> = position.iter().map(|x| 1000.0 * (1.0 + x[0] - x[1])).collect();
        let params = SolveParams { tolerance: 1e-10, absolute_tolerance: 0.0, max_iterations: 2000, preconditioner: Preconditioner::Jacobi };
        let mut solver = PressureSolver::default();
        let mut pressure = vec![0.0; position.len()];
        let report = solver.solve(&stencil, &free_surface, &source, &reference, 0.0, &params, &mut pressure);
        assert!(report.converged, "{report:?}");
        assert_eq!(report.closed_clusters, 0);
        // Rebuild the matrix from the solver's triplets and check it.
        let m = report.unknowns;
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &solver.triplets).unwrap();
        let a: SparseColMatRef<'_, usize, f64> = a.as_ref();
        let dense = a.to_dense();
        for r in 0..m {
            assert!(dense[(r, r)] > 0.0, "diagonal {r}");
            for c in 0..m {
                assert_eq!(dense[(r, c)], dense[(c, r)], "symmetry at ({r}, {c})");
            }
        }
        // ‖Ap − b‖ ≤ tol ‖b‖, the solver's own criterion, checked independently.
        let x = Mat::<f64>::from_fn(m, 1, |r, _| pressure[solver.particle_of[r]]);
        let b = Mat::<f64>::from_fn(m, 1, |r, _| source[solver.particle_of[r]]);
        let residual = (&dense * &x - &b).norm_l2() / b.norm_l2();
        assert!(residual <= params.tolerance * (1.0 + 1e-6), "residual {residual:e}");
        assert!(pressure.iter().zip(&free_surface).all(|(p, s)| !*s || *p == 0.0), "Dirichlet p = 0");
    }

    #[test]
    fn a_closed_cluster_without_compressibility_is_regularised() {
        let (position, kind, _, space, reference) = block();
        let free_surface = vec![false; position.len()];
        let grid = CellGrid::build(&position, &space, reference.r_e);
        let neighbours = NeighbourList::build(&position, &space, &grid, reference.r_e);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space };
        let source = vec![1.0; position.len()];
        let params = SolveParams { tolerance: 1e-10, absolute_tolerance: 0.0, max_iterations: 5000, preconditioner: Preconditioner::Jacobi };
        let mut pressure = vec![0.0; position.len()];
        let report = PressureSolver::default().solve(&stencil, &free_surface, &source, &reference, 0.0, &params, &mut pressure);
        assert_eq!(report.closed_clusters, 1);
        assert!(report.converged && pressure.iter().all(|p| p.is_finite()), "{report:?}");
    }
}
