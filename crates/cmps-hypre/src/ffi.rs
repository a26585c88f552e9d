//! The part of hypre's C API (version 2.26, as Debian's libhypre-dev ships it) that the solve
//! uses: the IJ matrix and vector interface, ParCSR PCG and BoomerAMG. Types as that build
//! defines them: `HYPRE_Int` and `HYPRE_BigInt` are C `int` (no `--enable-bigint`), `HYPRE_Real`
//! and `HYPRE_Complex` are `double`; handles are opaque pointers.

use std::ffi::{c_int, c_void};

use mpi::ffi::MPI_Comm;

pub type Int = c_int;
pub type BigInt = c_int;
pub type Handle = *mut c_void;

/// `HYPRE_PARCSR`, the object type of IJ matrices and vectors.
pub const PARCSR: Int = 5555;
/// `HYPRE_ERROR_CONV`: the solver did not converge (a flag, not a failure of the call).
pub const ERROR_CONV: Int = 256;

/// A solver or preconditioner entry point, as `HYPRE_ParCSRPCGSetPrecond` takes it.
pub type SolverFn = unsafe extern "C" fn(solver: Handle, a: Handle, b: Handle, x: Handle) -> Int;

#[link(name = "HYPRE")]
unsafe extern "C" {
    pub fn HYPRE_Init() -> Int;
    pub fn HYPRE_ClearAllErrors() -> Int;

    pub fn HYPRE_IJMatrixCreate(comm: MPI_Comm, ilower: BigInt, iupper: BigInt, jlower: BigInt, jupper: BigInt, matrix: *mut Handle) -> Int;
    pub fn HYPRE_IJMatrixSetObjectType(matrix: Handle, kind: Int) -> Int;
    pub fn HYPRE_IJMatrixInitialize(matrix: Handle) -> Int;
    pub fn HYPRE_IJMatrixSetValues(matrix: Handle, nrows: Int, ncols: *mut Int, rows: *const BigInt, cols: *const BigInt, values: *const f64) -> Int;
    pub fn HYPRE_IJMatrixAssemble(matrix: Handle) -> Int;
    pub fn HYPRE_IJMatrixGetObject(matrix: Handle, object: *mut Handle) -> Int;
    pub fn HYPRE_IJMatrixDestroy(matrix: Handle) -> Int;

    pub fn HYPRE_IJVectorCreate(comm: MPI_Comm, jlower: BigInt, jupper: BigInt, vector: *mut Handle) -> Int;
    pub fn HYPRE_IJVectorSetObjectType(vector: Handle, kind: Int) -> Int;
    pub fn HYPRE_IJVectorInitialize(vector: Handle) -> Int;
    pub fn HYPRE_IJVectorSetValues(vector: Handle, nvalues: Int, indices: *const BigInt, values: *const f64) -> Int;
    pub fn HYPRE_IJVectorAssemble(vector: Handle) -> Int;
    pub fn HYPRE_IJVectorGetObject(vector: Handle, object: *mut Handle) -> Int;
    pub fn HYPRE_IJVectorGetValues(vector: Handle, nvalues: Int, indices: *const BigInt, values: *mut f64) -> Int;
    pub fn HYPRE_IJVectorDestroy(vector: Handle) -> Int;

    pub fn HYPRE_ParCSRPCGCreate(comm: MPI_Comm, solver: *mut Handle) -> Int;
    pub fn HYPRE_ParCSRPCGSetTol(solver: Handle, tol: f64) -> Int;
    pub fn HYPRE_ParCSRPCGSetAbsoluteTol(solver: Handle, tol: f64) -> Int;
    pub fn HYPRE_ParCSRPCGSetMaxIter(solver: Handle, max_iter: Int) -> Int;
    pub fn HYPRE_ParCSRPCGSetTwoNorm(solver: Handle, two_norm: Int) -> Int;
    pub fn HYPRE_ParCSRPCGSetPrecond(solver: Handle, precond: SolverFn, precond_setup: SolverFn, precond_solver: Handle) -> Int;
    pub fn HYPRE_ParCSRPCGSetup(solver: Handle, a: Handle, b: Handle, x: Handle) -> Int;
    pub fn HYPRE_ParCSRPCGSolve(solver: Handle, a: Handle, b: Handle, x: Handle) -> Int;
    pub fn HYPRE_ParCSRPCGGetNumIterations(solver: Handle, iterations: *mut Int) -> Int;
    pub fn HYPRE_ParCSRPCGGetFinalRelativeResidualNorm(solver: Handle, norm: *mut f64) -> Int;
    pub fn HYPRE_ParCSRPCGDestroy(solver: Handle) -> Int;

    pub fn HYPRE_BoomerAMGCreate(solver: *mut Handle) -> Int;
    pub fn HYPRE_BoomerAMGSetTol(solver: Handle, tol: f64) -> Int;
    pub fn HYPRE_BoomerAMGSetMaxIter(solver: Handle, max_iter: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetCoarsenType(solver: Handle, coarsen_type: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetInterpType(solver: Handle, interp_type: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetPMaxElmts(solver: Handle, p_max_elmts: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetRelaxType(solver: Handle, relax_type: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetNumSweeps(solver: Handle, num_sweeps: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetStrongThreshold(solver: Handle, strong_threshold: f64) -> Int;
    pub fn HYPRE_BoomerAMGSetPrintLevel(solver: Handle, print_level: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetAggNumLevels(solver: Handle, agg_num_levels: Int) -> Int;
    pub fn HYPRE_BoomerAMGSetup(solver: Handle, a: Handle, b: Handle, x: Handle) -> Int;
    pub fn HYPRE_BoomerAMGSolve(solver: Handle, a: Handle, b: Handle, x: Handle) -> Int;
    pub fn HYPRE_BoomerAMGDestroy(solver: Handle) -> Int;
}
