//! Quantities measured on a state: conservation diagnostics, wave gauges, the breaking of a
//! plunging wave; and the tools that measure the gauges and the breaking again from a run's
//! frames.

pub mod breaking;
pub mod diagnostics;
pub mod gauges;
pub mod remeasure;
