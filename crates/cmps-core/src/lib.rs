//! # cmps-core
//!
//! The Moving Particle Semi-implicit method (MPS) of Koshizuka & Oka [KO96] and its
//! momentum-conserving Corrected form (CMPS) of Khayyer & Gotoh [KG08], for incompressible
//! free-surface flow.
//!
//! ```
//! use cmps_core::{setup::case::Case, scheme::Simulation};
//! let case = Case::from_toml_str(r#"
//! schema_version = 1
//! [domain]
//! dimension = 2
//! min = [-0.1, -0.1]
//! max = [0.5, 0.5]
//! [particles]
//! spacing = 0.02
//! [fluid]
//! gravity = [0.0, -9.81]
//! [[fluid.region]]
//! shape = "box"
//! min = [0.0, 0.0]
//! max = [0.2, 0.2]
//! [[wall]]
//! tank = { min = [0.0, 0.0], max = [0.4, 0.4] }
//! [time]
//! end = 0.01
//! "#).unwrap();
//! let mut simulation = Simulation::<2>::new(&case).unwrap();
//! simulation.run_until(0.01, |_| Ok(())).unwrap();
//! assert!(simulation.time() >= 0.01 - 1e-12);
//! ```
//!
//! References: [KO96] S. Koshizuka, Y. Oka, Nucl. Sci. Eng. 123 (1996) 421–434.
//! [KG08] A. Khayyer, H. Gotoh, Annual J. Hydraulic Eng. JSCE 52 (2008), "Refined simulation of
//! solitary plunging breaker by CMPS method" (equation numbers in this crate are that paper's).

pub mod analysis;
pub mod error;
pub mod io;
pub mod model;
pub mod parallel;
pub mod scheme;
pub mod setup;

pub use error::{Error, Result};
