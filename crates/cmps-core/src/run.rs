//! A run with its outputs: a simulation of either dimension (erased here, once, for the CLI and
//! Python), the particle frames (`particles.vtkhdf`), the per-step `diagnostics.csv` and the case
//! as run (`case.toml`).

use std::path::{Path, PathBuf};

use crate::case::Case;
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::output::{DiagnosticsCsv, ParticleFile};
use crate::step::Simulation;

/// Frames are written at the first step at or past each multiple of `output.interval`; this
/// slack (relative to the interval) absorbs round-off in the accumulated time.
const FRAME_TIME_SLACK: f64 = 1e-9;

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
        case.check()?;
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

    /// Positions as a flat row-major N × D array.
    pub fn positions(&self) -> Vec<f64> {
        each_dimension!(self, s => s.particles.position.iter().flat_map(|x| x.iter().copied()).collect())
    }

    /// Velocities as a flat row-major N × D array.
    pub fn velocities(&self) -> Vec<f64> {
        each_dimension!(self, s => s.particles.velocity.iter().flat_map(|x| x.iter().copied()).collect())
    }

    pub fn pressure(&self) -> &[f64] {
        each_dimension!(self, s => &s.particles.pressure)
    }

    pub fn number_density(&self) -> &[f64] {
        each_dimension!(self, s => &s.particles.number_density)
    }

    /// Particle kinds as their codes ([`crate::particles::Kind::code`]).
    pub fn kind_codes(&self) -> Vec<u8> {
        each_dimension!(self, s => s.particles.kind.iter().map(|k| k.code()).collect())
    }

    pub fn free_surface(&self) -> &[bool] {
        each_dimension!(self, s => &s.particles.free_surface)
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
                if p.kind[i] != crate::particles::Kind::Fluid && u.iter().zip(new).any(|(a, b)| a != b) {
                    return Err(Error::case("velocities", format!("particle {i} is a {:?} particle: its velocity is the wall's", p.kind[i])));
                }
            }
            for (i, u) in p.velocity.iter_mut().enumerate() {
                u.copy_from_slice(&flat[i * d..(i + 1) * d]);
            }
            Ok(())
        })
    }

    /// Appends the current state as one frame.
    pub fn write_frame(&self, file: &mut ParticleFile) -> Result<()> {
        each_dimension!(self, s => file.write_frame(s.time(), &s.particles).map_err(Error::from))
    }

    /// Whether the clock has reached `until` (capped at `time.end`), with the round-off slack of
    /// [`Simulation::run_until`]: the stopping test of a driver that steps by hand (Python).
    pub fn reached(&self, until: f64) -> bool {
        self.time() >= until.min(self.case().time.end) * (1.0 - 1e-12)
    }
}

/// A simulation writing its outputs into a directory.
pub struct Run {
    pub simulation: AnySimulation,
    dir: PathBuf,
    frames: ParticleFile,
    diagnostics: DiagnosticsCsv,
    next_frame: f64,
}

impl Run {
    /// Creates `dir` and its outputs (overwriting earlier ones) and writes the initial state.
    pub fn create(case: &Case, dir: &Path) -> Result<Self> {
        let simulation = AnySimulation::new(case)?;
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.display().to_string(), source })?;
        let case_path = dir.join("case.toml");
        std::fs::write(&case_path, case.to_toml()).map_err(|source| Error::Io { path: case_path.display().to_string(), source })?;
        let mut frames = ParticleFile::create(&dir.join("particles.vtkhdf"))?;
        let columns = Diagnostics::columns(simulation.dimension());
        let mut diagnostics = DiagnosticsCsv::create(&dir.join("diagnostics.csv"), &columns, &Diagnostics::INTEGER_COLUMNS)?;
        simulation.write_frame(&mut frames)?;
        diagnostics.write_row(&simulation.diagnostics().values())?;
        let next_frame = case.output.interval;
        Ok(Self { simulation, dir: dir.to_path_buf(), frames, diagnostics, next_frame })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether the simulated time has reached `time.end`.
    pub fn finished(&self) -> bool {
        let end = self.simulation.case().time.end;
        self.simulation.time() >= end * (1.0 - 1e-12)
    }

    /// One step, its diagnostics row, and a frame when one is due.
    pub fn step(&mut self) -> Result<Diagnostics> {
        let row = self.simulation.step()?;
        self.diagnostics.write_row(&row.values())?;
        let interval = self.simulation.case().output.interval;
        if self.simulation.time() >= self.next_frame - FRAME_TIME_SLACK * interval || self.finished() {
            self.simulation.write_frame(&mut self.frames)?;
            while self.next_frame <= self.simulation.time() + FRAME_TIME_SLACK * interval {
                self.next_frame += interval;
            }
        }
        Ok(row)
    }

    /// Number of frames written so far.
    pub fn frame_count(&self) -> usize {
        self.frames.frame_count()
    }
}
