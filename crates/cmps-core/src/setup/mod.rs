//! What a run starts from: the case file, the initial particles it describes, and the wavemakers.

pub mod case;
pub mod geometry;
pub mod wavemaker;
