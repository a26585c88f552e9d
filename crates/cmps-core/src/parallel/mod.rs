//! Running one case on several ranks: the domain cut into one region per rank, the halo copies
//! and migrating particles that ranks send each other, and (with the `mpi` feature) the MPI
//! transport that sends them. docs/scaling.md says what is built and what is not yet.

pub mod decomposition;
#[cfg(feature = "mpi")]
pub mod distributed;
pub mod halo;
#[cfg(feature = "mpi")]
pub mod mpi;
