//! Quantities measured on a state: conservation diagnostics, the breaking of a plunging wave.

pub mod breaking;
pub mod diagnostics;
