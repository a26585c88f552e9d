//! The pressure Poisson equation on hypre (Falgout & Yang 2002, "hypre: a library of high
//! performance preconditioners", LNCS 2331): conjugate gradients preconditioned by one
//! BoomerAMG V-cycle, on the rows each MPI rank owns, through hypre's IJ interface.
//!
//! Built with the feature `hypre` only (it links the system's libHYPRE and needs MPI); without
//! it the crate is empty. [`solve`] is the one entry point: each rank passes its contiguous block
//! of rows in the global numbering, with global column indices, and its part of b and of the
//! warm start x; it returns its part of the solution in x. The system must be symmetric positive
//! definite, as the PPE with its Dirichlet rows removed is.
//!
//! The convergence test is cmps's own, ‖r‖₂ ≤ max(tolerance·‖b‖₂, absolute_tolerance)
//! (`HYPRE_ParCSRPCGSetTwoNorm`), on CG's recursively updated residual r. BoomerAMG runs as a preconditioner: one V-cycle (no
//! tolerance), HMIS coarsening with extended+i interpolation of at most four entries per row, and
//! symmetric hybrid Gauss–Seidel smoothing, which keeps the preconditioner symmetric as CG needs
//! (the settings hypre's documentation recommends for Poisson-like problems on many ranks).

#[cfg(feature = "hypre")]
mod ffi;
#[cfg(feature = "hypre")]
mod solve;

#[cfg(feature = "hypre")]
pub use solve::{HypreError, Options, Report, Rows, solve};
/// The MPI bindings the communicators come from (a dev-dependency could not be optional).
#[cfg(feature = "hypre")]
pub use mpi;
