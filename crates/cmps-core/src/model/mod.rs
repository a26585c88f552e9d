//! The particles and their space: the field list and the state arrays it makes, the domain box
//! with its periodic axes, the weight function and its lattice references, and the neighbour
//! search.

pub mod fields;
pub mod neighbour;
pub mod particles;
pub mod space;
pub mod weight;
