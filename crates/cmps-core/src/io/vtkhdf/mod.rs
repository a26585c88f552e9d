//! Particle frames of a run in one HDF5 file, laid out as a VTKHDF 2.x transient `PolyData` that
//! ParaView and VTK open as a time series ([`layout`]). [`ParticleFile`] writes it, one frame per
//! call, with any extra arrays a method publishes; [`read_times`] and [`read_frame`] read it back.

mod h5;
pub mod layout;
mod reader;
mod writer;

pub use self::layout::FrameColumn;
pub use self::reader::{ExtraData, FrameData, read_frame, read_times};
pub use self::writer::{ExtraArray, ParticleFile};

#[cfg(test)]
mod tests;
