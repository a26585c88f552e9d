//! A simulation of either dimension: [`Simulation`] erased once, for the CLI and Python, which
//! learn the dimension from the case at run time.

use std::path::Path;

use crate::analysis::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::io::{ExtraArray, ParticleFile};
use crate::io::checkpoint::{self, Checkpoint};
use crate::analysis::gauges::surface_heights;
use crate::analysis::probes::probe_pressures;
use crate::model::fields::{Column, FIELDS, Values};
use crate::model::particles::Kind;
use crate::scheme::Simulation;
use crate::setup::case::Case;

/// A simulation in 2D or 3D.
pub enum AnySimulation {
    D2(Simulation<2>),
    D3(Simulation<3>),
}

macro_rules! each_dimension {
    ($value:expr, $s:ident => $body:expr) => {
        match $value {
            AnySimulation::D2($s) => $body,
            AnySimulation::D3($s) => $body,
        }
    };
}

impl AnySimulation {
    /// Builds the simulation of a case in the case's dimension.
    pub fn new(case: &Case) -> Result<Self> {
        match case.domain.dimension {
            2 => Ok(Self::D2(Simulation::new(case)?)),
            3 => Ok(Self::D3(Simulation::new(case)?)),
            d => Err(Error::case("domain.dimension", format!("must be 2 or 3, got {d}"))),
        }
    }

    pub fn dimension(&self) -> usize {
        match self {
            Self::D2(_) => 2,
            Self::D3(_) => 3,
        }
    }

    pub fn step(&mut self) -> Result<Diagnostics> {
        each_dimension!(self, s => s.step().cloned())
    }

    /// Whether the simulated time has reached `time.end`.
    pub fn finished(&self) -> bool {
        reaches_end(self.time(), self.case().time.end)
    }

    pub fn time(&self) -> f64 {
        each_dimension!(self, s => s.time())
    }

    pub fn step_count(&self) -> u64 {
        each_dimension!(self, s => s.step_count())
    }

    pub fn diagnostics(&self) -> &Diagnostics {
        each_dimension!(self, s => s.diagnostics())
    }

    pub fn case(&self) -> &Case {
        each_dimension!(self, s => s.case())
    }

    pub fn particle_count(&self) -> usize {
        each_dimension!(self, s => s.particles.len())
    }

    /// A copy of the particle field `name` ([`Field::name`](crate::model::fields::Field::name)),
    /// or `None` if the field list has no such field.
    pub fn field(&self, name: &str) -> Option<Values> {
        each_dimension!(self, s => FIELDS.iter().zip(s.particles.columns()).find(|(f, _)| f.name == name).map(|(_, c)| c.values()))
    }

    /// Replaces every velocity from a flat row-major N × D array. Only fluid velocities are
    /// free: wall and dummy particles must keep theirs.
    pub fn set_velocities(&mut self, flat: &[f64]) -> Result<()> {
        let d = self.dimension();
        each_dimension!(self, s => {
            let p = &mut s.particles;
            if flat.len() != p.len() * d {
                return Err(Error::case("velocities", format!("expected {} × {d} values, got {}", p.len(), flat.len())));
            }
            if let Some(bad) = flat.iter().position(|v| !v.is_finite()) {
                return Err(Error::case("velocities", format!("value of particle {} is not finite", bad / d)));
            }
            for (i, u) in p.velocity.iter_mut().enumerate() {
                let new = &flat[i * d..(i + 1) * d];
                if p.kind[i] != Kind::Fluid && u.iter().zip(new).any(|(a, b)| a != b) {
                    return Err(Error::case("velocities", format!("particle {i} is a {:?} particle: its velocity is the wall's", p.kind[i])));
                }
            }
            for (i, u) in p.velocity.iter_mut().enumerate() {
                u.copy_from_slice(&flat[i * d..(i + 1) * d]);
            }
            Ok(())
        })
    }

    /// Free-surface heights at the case's gauges ([`crate::analysis::gauges::surface_height`]).
    pub fn gauge_heights(&self) -> Vec<f64> {
        let case = self.case();
        let l0 = case.particles.spacing;
        each_dimension!(self, s => surface_heights(&s.particles, &case.output.gauges, l0).collect())
    }

    /// Pressures at the case's probes ([`crate::analysis::probes::probe_pressure`]).
    pub fn probe_pressures(&self) -> Vec<f64> {
        let probes = &self.case().output.probes;
        each_dimension!(self, s => probe_pressures(&s.particles, probes).collect())
    }

    /// Writes the whole state, with the time of the next frame, to `path` ([`checkpoint::write`]).
    pub fn write_checkpoint(&self, path: &Path, next_frame: f64) -> Result<()> {
        each_dimension!(self, s => checkpoint::write(path, s, next_frame))
    }

    /// Replaces the state with a checkpoint's (read from `path`, for messages).
    pub fn restore(&mut self, checkpoint: Checkpoint, path: &Path) -> Result<()> {
        each_dimension!(self, s => checkpoint.restore(s, path))
    }

    /// The frames' extra arrays ([`Simulation::extra_arrays`]).
    pub fn extra_arrays(&self) -> Vec<ExtraArray> {
        each_dimension!(self, s => s.extra_arrays())
    }

    /// Appends the current state as one frame, with its extra arrays.
    pub fn write_frame(&self, file: &mut ParticleFile) -> Result<()> {
        each_dimension!(self, s => {
            let values = s.extra_values();
            let extra: Vec<_> = values.iter().map(|(name, v)| (*name, Column::Scalar(v))).collect();
            file.write_frame(s.time(), &s.particles, &extra).map_err(Error::from)
        })
    }

    /// Whether the clock has reached `until` (capped at `time.end`), with the round-off slack of
    /// [`Simulation::run_until`]: the stopping test of a driver that steps by hand (Python).
    pub fn reached(&self, until: f64) -> bool {
        reaches_end(self.time(), until.min(self.case().time.end))
    }
}

/// Whether a run at `time` has reached its `time.end`, within the round-off of summed steps.
pub fn reaches_end(time: f64, end: f64) -> bool {
    time >= end * (1.0 - 1e-12)
}
