//! The safe wrapper of hypre's PCG with BoomerAMG: every handle is destroyed when dropped,
//! every call's error code is checked.

use std::fmt;
use std::ptr;
use std::sync::Once;

use mpi::raw::AsRaw;
use mpi::topology::SimpleCommunicator;

use crate::ffi::{self, BigInt, Handle, Int};

/// This rank's block of rows of a symmetric positive definite matrix, in compressed rows:
/// local row k is global row `first + k`, with global columns
/// `columns[row_start[k]..row_start[k + 1]]` and their values.
#[derive(Clone, Copy, Debug)]
pub struct Rows<'a> {
    pub first: usize,
    pub row_start: &'a [usize],
    pub columns: &'a [usize],
    pub values: &'a [f64],
}

/// When the solve stops.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// ‖b − Ax‖₂ ≤ tolerance·‖b‖₂.
    pub tolerance: f64,
    /// … or ‖b − Ax‖₂ ≤ absolute_tolerance.
    pub absolute_tolerance: f64,
    pub max_iterations: usize,
    /// BoomerAMG's strength threshold: 0.25 is hypre's default (2D Laplacians); 0.5 is what its
    /// documentation suggests in 3D.
    pub strong_threshold: f64,
    /// Levels coarsened aggressively (BoomerAMG's `AggNumLevels`; 0: none). On two ranks of the
    /// 2D dam break one level cuts the step's wall time to 0.64–0.73 of none's, at twice the CG
    /// iterations: the set-up, not the cycle, is the larger cost of a solve warm-started each
    /// step (docs/scaling.md).
    pub aggressive_levels: usize,
}

/// What the solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    pub iterations: usize,
    /// ‖b − Ax‖₂/‖b‖₂ at the end, as hypre reports it.
    pub relative_residual: f64,
    pub converged: bool,
}

/// A hypre call that failed, or a system that does not fit hypre's 32-bit indices.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HypreError {
    pub call: &'static str,
    pub code: i32,
}

impl fmt::Display for HypreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "hypre: {} failed with error code {}", self.call, self.code)
    }
}

impl std::error::Error for HypreError {}

fn check(call: &'static str, code: Int) -> Result<(), HypreError> {
    if code == 0 {
        return Ok(());
    }
    // SAFETY: clears hypre's global error flag; no arguments.
    unsafe { ffi::HYPRE_ClearAllErrors() };
    Err(HypreError { call, code })
}

fn index(call: &'static str, value: usize) -> Result<BigInt, HypreError> {
    BigInt::try_from(value).map_err(|_| HypreError { call, code: -1 })
}

/// A hypre object, destroyed with its destructor when dropped.
struct Owned {
    handle: Handle,
    destroy: unsafe extern "C" fn(Handle) -> Int,
}

impl Drop for Owned {
    fn drop(&mut self) {
        if !self.handle.is_null() {
            // SAFETY: the handle was created by the matching create call and is destroyed once.
            unsafe { (self.destroy)(self.handle) };
        }
    }
}

static INIT: Once = Once::new();

/// Solves A x = b on the ranks of `comm` (every rank calls it with its own rows, in rank order
/// of `first`). `b` and `x` are this rank's parts; `x` holds the warm start and receives the
/// solution.
pub fn solve(comm: &SimpleCommunicator, rows: &Rows, b: &[f64], x: &mut [f64], options: &Options) -> Result<Report, HypreError> {
    let n = rows.row_start.len().saturating_sub(1);
    assert!(b.len() == n && x.len() == n, "b and x of this rank's {n} rows");
    assert!(rows.row_start.first().is_none_or(|&s| s == 0), "row_start begins at 0");
    assert!(rows.row_start.windows(2).all(|w| w[0] <= w[1]), "row_start never decreases");
    assert_eq!(rows.row_start.last().copied().unwrap_or(0), rows.columns.len(), "row_start ends at the entries' count");
    assert_eq!(rows.columns.len(), rows.values.len(), "one value per column index");
    // SAFETY: hypre's initialisation, once per process, after MPI's (the communicator exists);
    // then the global error flag cleared of anything an earlier call left.
    let mut init = 0;
    INIT.call_once(|| init = unsafe { ffi::HYPRE_Init() });
    check("HYPRE_Init", init)?;
    unsafe { ffi::HYPRE_ClearAllErrors() };
    let raw = comm.as_raw();
    let lower = index("row range", rows.first)?;
    // An empty block is [first, first − 1], as hypre's IJ interface wants it.
    let upper = index("row range", rows.first + n)? - 1;
    let global_rows: Vec<BigInt> = (0..n).map(|k| index("row index", rows.first + k)).collect::<Result<_, _>>()?;
    let mut counts: Vec<Int> = rows.row_start.windows(2).map(|w| index("row length", w[1] - w[0])).collect::<Result<_, _>>()?;
    let columns: Vec<BigInt> = rows.columns.iter().map(|&c| index("column index", c)).collect::<Result<_, _>>()?;
    let n_int = index("row count", n)?;

    // SAFETY (every block below): the handles are created here and destroyed by `Owned`; the
    // arrays passed outlive the calls and have the lengths the calls are told.
    let matrix = {
        let mut handle = ptr::null_mut();
        check("HYPRE_IJMatrixCreate", unsafe { ffi::HYPRE_IJMatrixCreate(raw, lower, upper, lower, upper, &mut handle) })?;
        Owned { handle, destroy: ffi::HYPRE_IJMatrixDestroy }
    };
    check("HYPRE_IJMatrixSetObjectType", unsafe { ffi::HYPRE_IJMatrixSetObjectType(matrix.handle, ffi::PARCSR) })?;
    check("HYPRE_IJMatrixInitialize", unsafe { ffi::HYPRE_IJMatrixInitialize(matrix.handle) })?;
    check("HYPRE_IJMatrixSetValues", unsafe {
        ffi::HYPRE_IJMatrixSetValues(matrix.handle, n_int, counts.as_mut_ptr(), global_rows.as_ptr(), columns.as_ptr(), rows.values.as_ptr())
    })?;
    check("HYPRE_IJMatrixAssemble", unsafe { ffi::HYPRE_IJMatrixAssemble(matrix.handle) })?;
    let mut parcsr = ptr::null_mut();
    check("HYPRE_IJMatrixGetObject", unsafe { ffi::HYPRE_IJMatrixGetObject(matrix.handle, &mut parcsr) })?;

    let vector = |values: &[f64]| -> Result<(Owned, Handle), HypreError> {
        let mut handle = ptr::null_mut();
        check("HYPRE_IJVectorCreate", unsafe { ffi::HYPRE_IJVectorCreate(raw, lower, upper, &mut handle) })?;
        let owned = Owned { handle, destroy: ffi::HYPRE_IJVectorDestroy };
        check("HYPRE_IJVectorSetObjectType", unsafe { ffi::HYPRE_IJVectorSetObjectType(handle, ffi::PARCSR) })?;
        check("HYPRE_IJVectorInitialize", unsafe { ffi::HYPRE_IJVectorInitialize(handle) })?;
        check("HYPRE_IJVectorSetValues", unsafe { ffi::HYPRE_IJVectorSetValues(handle, n_int, global_rows.as_ptr(), values.as_ptr()) })?;
        check("HYPRE_IJVectorAssemble", unsafe { ffi::HYPRE_IJVectorAssemble(handle) })?;
        let mut object = ptr::null_mut();
        check("HYPRE_IJVectorGetObject", unsafe { ffi::HYPRE_IJVectorGetObject(handle, &mut object) })?;
        Ok((owned, object))
    };
    let (_b_ij, par_b) = vector(b)?;
    let (x_ij, par_x) = vector(x)?;

    let amg = {
        let mut handle = ptr::null_mut();
        check("HYPRE_BoomerAMGCreate", unsafe { ffi::HYPRE_BoomerAMGCreate(&mut handle) })?;
        Owned { handle, destroy: ffi::HYPRE_BoomerAMGDestroy }
    };
    unsafe {
        check("HYPRE_BoomerAMGSetTol", ffi::HYPRE_BoomerAMGSetTol(amg.handle, 0.0))?;
        check("HYPRE_BoomerAMGSetMaxIter", ffi::HYPRE_BoomerAMGSetMaxIter(amg.handle, 1))?;
        // HMIS coarsening (10), extended+i interpolation (6) of at most 4 entries per row.
        check("HYPRE_BoomerAMGSetCoarsenType", ffi::HYPRE_BoomerAMGSetCoarsenType(amg.handle, 10))?;
        check("HYPRE_BoomerAMGSetInterpType", ffi::HYPRE_BoomerAMGSetInterpType(amg.handle, 6))?;
        check("HYPRE_BoomerAMGSetPMaxElmts", ffi::HYPRE_BoomerAMGSetPMaxElmts(amg.handle, 4))?;
        // Symmetric hybrid Gauss–Seidel (6), one sweep down and one up: a symmetric cycle.
        check("HYPRE_BoomerAMGSetRelaxType", ffi::HYPRE_BoomerAMGSetRelaxType(amg.handle, 6))?;
        check("HYPRE_BoomerAMGSetNumSweeps", ffi::HYPRE_BoomerAMGSetNumSweeps(amg.handle, 1))?;
        check("HYPRE_BoomerAMGSetStrongThreshold", ffi::HYPRE_BoomerAMGSetStrongThreshold(amg.handle, options.strong_threshold))?;
        check("HYPRE_BoomerAMGSetPrintLevel", ffi::HYPRE_BoomerAMGSetPrintLevel(amg.handle, 0))?;
        let aggressive = index("aggressive_levels", options.aggressive_levels)?;
        check("HYPRE_BoomerAMGSetAggNumLevels", ffi::HYPRE_BoomerAMGSetAggNumLevels(amg.handle, aggressive))?;
    }
    let pcg = {
        let mut handle = ptr::null_mut();
        check("HYPRE_ParCSRPCGCreate", unsafe { ffi::HYPRE_ParCSRPCGCreate(raw, &mut handle) })?;
        Owned { handle, destroy: ffi::HYPRE_ParCSRPCGDestroy }
    };
    let max_iterations = index("max_iterations", options.max_iterations)?;
    unsafe {
        check("HYPRE_ParCSRPCGSetTol", ffi::HYPRE_ParCSRPCGSetTol(pcg.handle, options.tolerance))?;
        check("HYPRE_ParCSRPCGSetAbsoluteTol", ffi::HYPRE_ParCSRPCGSetAbsoluteTol(pcg.handle, options.absolute_tolerance))?;
        check("HYPRE_ParCSRPCGSetMaxIter", ffi::HYPRE_ParCSRPCGSetMaxIter(pcg.handle, max_iterations))?;
        check("HYPRE_ParCSRPCGSetTwoNorm", ffi::HYPRE_ParCSRPCGSetTwoNorm(pcg.handle, 1))?;
        check(
            "HYPRE_ParCSRPCGSetPrecond",
            ffi::HYPRE_ParCSRPCGSetPrecond(pcg.handle, ffi::HYPRE_BoomerAMGSolve, ffi::HYPRE_BoomerAMGSetup, amg.handle),
        )?;
        check("HYPRE_ParCSRPCGSetup", ffi::HYPRE_ParCSRPCGSetup(pcg.handle, parcsr, par_b, par_x))?;
    }
    // Not converging sets the ERROR_CONV bit, which is a result, not a failure; any other bit
    // is an error.
    let code = unsafe { ffi::HYPRE_ParCSRPCGSolve(pcg.handle, parcsr, par_b, par_x) };
    check("HYPRE_ParCSRPCGSolve", code & !ffi::ERROR_CONV)?;
    if code != 0 {
        unsafe { ffi::HYPRE_ClearAllErrors() };
    }
    let mut iterations: Int = 0;
    let mut relative_residual = 0.0;
    unsafe {
        check("HYPRE_ParCSRPCGGetNumIterations", ffi::HYPRE_ParCSRPCGGetNumIterations(pcg.handle, &mut iterations))?;
        check(
            "HYPRE_ParCSRPCGGetFinalRelativeResidualNorm",
            ffi::HYPRE_ParCSRPCGGetFinalRelativeResidualNorm(pcg.handle, &mut relative_residual),
        )?;
        check("HYPRE_IJVectorGetValues", ffi::HYPRE_IJVectorGetValues(x_ij.handle, n_int, global_rows.as_ptr(), x.as_mut_ptr()))?;
    }
    drop(pcg);
    drop(amg);
    // hypre's PCG also returns without the flag on a breakdown; judge by the residual it reports
    // (relative to ‖b‖; b = 0 has x = 0 and converges at once).
    let norm_b = global_norm(comm, b);
    let converged = code & ffi::ERROR_CONV == 0
        && (norm_b == 0.0 || relative_residual <= options.tolerance || relative_residual * norm_b <= options.absolute_tolerance);
    Ok(Report { iterations: iterations as usize, relative_residual, converged })
}

/// ‖v‖₂ over every rank's part.
fn global_norm(comm: &SimpleCommunicator, v: &[f64]) -> f64 {
    use mpi::collective::{CommunicatorCollectives, SystemOperation};
    let local: f64 = v.iter().map(|x| x * x).sum();
    let mut total = 0.0f64;
    comm.all_reduce_into(&local, &mut total, SystemOperation::sum());
    total.sqrt()
}
