//! What a run starts from: the case file, the initial particles it describes (with the walls
//! read from STL files), the solitary wave a region may start with, the wavemakers, and where
//! the walls are solid.

pub mod case;
pub mod geometry;
pub mod solids;
pub mod solitary_wave;
pub mod stl;
pub mod wavemaker;
