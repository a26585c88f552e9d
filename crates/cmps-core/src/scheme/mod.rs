//! The numerical scheme: the simulation and its time step, the particle interaction operators and
//! the pressure Poisson solve.

pub mod any;
pub mod operators;
pub mod pool;
pub mod ppe;
pub mod step;
