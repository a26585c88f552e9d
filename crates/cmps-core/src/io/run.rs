//! A run with its outputs: a simulation of either dimension ([`AnySimulation`]), the particle
//! frames (`particles.vtkhdf`), the per-step `diagnostics.csv` (and `gauges.csv`, `probes.csv`)
//! and the case as run (`case.toml`).

use std::path::{Path, PathBuf};

use crate::analysis::breaking::{BreakingRow, BreakingTracker};
use crate::analysis::gauges::{gauge_columns, gauge_row};
use crate::analysis::probes::{probe_columns, probe_row};
use crate::analysis::remeasure::{replay_breaking, replay_runup};
use crate::analysis::runup::{RunupRow, RunupTracker};
use crate::setup::case::Case;
use crate::io::checkpoint;
use crate::analysis::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::io::{DiagnosticsCsv, ParticleFile};
use crate::scheme::any::AnySimulation;

/// Frames are written at the first step at or past each multiple of `output.interval`; this
/// slack (relative to the interval) absorbs round-off in the accumulated time.
const FRAME_TIME_SLACK: f64 = 1e-9;

/// A simulation writing its outputs into a directory.
pub struct Run {
    pub simulation: AnySimulation,
    dir: PathBuf,
    frames: ParticleFile,
    diagnostics: DiagnosticsCsv,
    /// DIR/gauges.csv: time and the free-surface height at each gauge, every step.
    gauges: Option<DiagnosticsCsv>,
    /// DIR/probes.csv: time and the pressure at each probe, every step.
    probes: Option<DiagnosticsCsv>,
    /// DIR/breaking.csv, for 2D cases with a wavemaker: written with every frame.
    breaking: Option<(BreakingTracker, DiagnosticsCsv)>,
    /// DIR/runup.csv, for 2D cases with a wave: written with every frame.
    runup: Option<(RunupTracker, DiagnosticsCsv)>,
    next_frame: f64,
    /// Simulated time of the next checkpoint; `None` when `output.checkpoint_interval` is 0.
    next_checkpoint: Option<f64>,
}

impl Run {
    /// Creates `dir` and its outputs (overwriting earlier ones) and writes the initial state.
    pub fn create(case: &Case, dir: &Path) -> Result<Self> {
        let simulation = AnySimulation::new(case)?;
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.display().to_string(), source })?;
        // A checkpoint of an earlier run in this directory no longer matches its outputs.
        let stale = dir.join(checkpoint::FILE_NAME);
        match std::fs::remove_file(&stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::Io { path: stale.display().to_string(), source: e }),
            _ => {}
        }
        let case_path = dir.join("case.toml");
        std::fs::write(&case_path, case.to_toml()).map_err(|source| Error::Io { path: case_path.display().to_string(), source })?;
        let mut frames = ParticleFile::create(&dir.join("particles.vtkhdf"), &simulation.extra_arrays())?;
        let columns = Diagnostics::columns(simulation.dimension());
        let mut diagnostics = DiagnosticsCsv::create(&dir.join("diagnostics.csv"), &columns, &Diagnostics::INTEGER_COLUMNS)?;
        let gauges = match case.output.gauges.is_empty() {
            true => None,
            false => Some(create_series(&dir.join("gauges.csv"), &gauge_columns(&case.output.gauges), &gauge_row(simulation.time(), simulation.gauge_heights()))?),
        };
        let probes = match case.output.probes.is_empty() {
            true => None,
            false => Some(create_series(&dir.join("probes.csv"), &probe_columns(&case.output.probes), &probe_row(simulation.time(), simulation.probe_pressures()))?),
        };
        let mut breaking = match BreakingTracker::of_case(case) {
            Some(tracker) => Some((tracker, create_breaking_csv(&dir.join("breaking.csv"))?)),
            None => None,
        };
        observe_breaking(&simulation, &mut breaking)?;
        let mut runup = match RunupTracker::of_case(case) {
            Some(tracker) => Some((tracker, DiagnosticsCsv::create(&dir.join("runup.csv"), &RunupRow::COLUMNS, &[])?)),
            None => None,
        };
        observe_runup(&simulation, &mut runup)?;
        simulation.write_frame(&mut frames)?;
        diagnostics.write_row(&simulation.diagnostics().values())?;
        let next_frame = case.output.interval;
        let next_checkpoint = first_checkpoint_after(case, 0.0);
        Ok(Self { simulation, dir: dir.to_path_buf(), frames, diagnostics, gauges, probes, breaking, runup, next_frame, next_checkpoint })
    }

    /// Continues the run in `dir` from DIR/checkpoint.bin. The state is restored, and the outputs
    /// are reopened for appending without the rows and frames written after the checkpoint (by a
    /// run that went on and was killed), so the files end up as an uninterrupted run's. `case`
    /// must be the checkpoint's, except for `time.end`.
    pub fn resume(case: &Case, dir: &Path) -> Result<Self> {
        let (simulation, next_frame) = Self::restored(case, dir)?;
        let (time, step) = (simulation.time(), simulation.step_count());
        let case_path = dir.join("case.toml");
        std::fs::write(&case_path, case.to_toml()).map_err(|source| Error::Io { path: case_path.display().to_string(), source })?;
        let frames_path = dir.join("particles.vtkhdf");
        let breaking = match BreakingTracker::of_case(case) {
            Some(mut tracker) => {
                replay_breaking(&mut tracker, &frames_path, time, |_| Ok(()))?;
                let mut file = DiagnosticsCsv::open_append(&dir.join("breaking.csv"), &BreakingRow::INTEGER_COLUMNS)?;
                file.truncate_after("time", time)?;
                Some((tracker, file))
            }
            None => None,
        };
        let runup = match RunupTracker::of_case(case) {
            Some(mut tracker) => {
                replay_runup(&mut tracker, &frames_path, time, |_| Ok(()))?;
                let mut file = DiagnosticsCsv::open_append(&dir.join("runup.csv"), &[])?;
                file.truncate_after("time", time)?;
                Some((tracker, file))
            }
            None => None,
        };
        let mut frames = ParticleFile::open_append(&frames_path)?;
        frames.truncate_after(time)?;
        let mut diagnostics = DiagnosticsCsv::open_append(&dir.join("diagnostics.csv"), &Diagnostics::INTEGER_COLUMNS)?;
        if diagnostics.columns() != Diagnostics::columns(simulation.dimension()) {
            return Err(Error::Checkpoint {
                path: diagnostics.path().display().to_string(),
                message: "its columns are not those of this build's diagnostics".into(),
            });
        }
        diagnostics.truncate_after("step", step as f64)?;
        let gauges = match case.output.gauges.is_empty() {
            true => None,
            false => Some(reopen_series(&dir.join("gauges.csv"), &gauge_columns(&case.output.gauges), time)?),
        };
        let probes = match case.output.probes.is_empty() {
            true => None,
            false => Some(reopen_series(&dir.join("probes.csv"), &probe_columns(&case.output.probes), time)?),
        };
        let next_checkpoint = first_checkpoint_after(case, time);
        Ok(Self { simulation, dir: dir.to_path_buf(), frames, diagnostics, gauges, probes, breaking, runup, next_frame, next_checkpoint })
    }

    /// The state saved in DIR/checkpoint.bin, and the time of the next frame it had: what
    /// [`Self::resume`] continues from (and every rank of a run on several, which writes no
    /// outputs but rank 0's).
    pub fn restored(case: &Case, dir: &Path) -> Result<(AnySimulation, f64)> {
        let path = dir.join(checkpoint::FILE_NAME);
        let saved = checkpoint::read(&path)?;
        saved.check_case(case, &path)?;
        let mut simulation = AnySimulation::new(case)?;
        let next_frame = saved.next_frame;
        simulation.restore(saved, &path)?;
        Ok((simulation, next_frame))
    }

    /// Makes the outputs durable (fsync) and writes DIR/checkpoint.bin atomically; returns its
    /// path. The outputs go first, so a checkpoint never refers to rows that are not on disk.
    pub fn write_checkpoint(&mut self) -> Result<PathBuf> {
        self.frames.flush()?;
        let mut outputs = vec![self.frames.path().to_path_buf(), self.diagnostics.path().to_path_buf()];
        outputs.extend(self.gauges.iter().chain(&self.probes).map(|g| g.path().to_path_buf()));
        outputs.extend(self.breaking.iter().map(|(_, b)| b.path().to_path_buf()));
        outputs.extend(self.runup.iter().map(|(_, r)| r.path().to_path_buf()));
        for output in &outputs {
            std::fs::File::open(output)
                .and_then(|f| f.sync_all())
                .map_err(|source| Error::Io { path: output.display().to_string(), source })?;
        }
        let path = self.dir.join(checkpoint::FILE_NAME);
        self.simulation.write_checkpoint(&path, self.next_frame)?;
        Ok(path)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether the simulated time has reached `time.end`.
    pub fn finished(&self) -> bool {
        self.simulation.finished()
    }

    /// One step, its diagnostics row, and a frame when one is due.
    /// A step that diverged still writes its row and a frame of the state that tripped the
    /// check, so the failure can be seen.
    pub fn step(&mut self) -> Result<Diagnostics> {
        self.step_by(AnySimulation::step)
    }

    /// [`Self::step`] with the step taken by `advance`: on rank 0 of a run on several, the
    /// distributed step that leaves every particle in the simulation
    /// ([`crate::parallel::distributed::AnyDistributed::step`]).
    pub fn step_by(&mut self, advance: impl FnOnce(&mut AnySimulation) -> Result<Diagnostics>) -> Result<Diagnostics> {
        let row = match advance(&mut self.simulation) {
            Ok(row) => row,
            Err(e @ Error::Diverged { .. }) => {
                self.diagnostics.write_row(&self.simulation.diagnostics().values())?;
                self.simulation.write_frame(&mut self.frames)?;
                self.frames.flush()?;
                return Err(e);
            }
            Err(e) => return Err(e),
        };
        self.diagnostics.write_row(&row.values())?;
        if let Some(gauges) = &mut self.gauges {
            gauges.write_row(&gauge_row(self.simulation.time(), self.simulation.gauge_heights()))?;
        }
        if let Some(probes) = &mut self.probes {
            probes.write_row(&probe_row(self.simulation.time(), self.simulation.probe_pressures()))?;
        }
        let schedule = self.schedule();
        if schedule.frame_due(self.simulation.time()) {
            self.simulation.write_frame(&mut self.frames)?;
            observe_breaking(&self.simulation, &mut self.breaking)?;
            observe_runup(&self.simulation, &mut self.runup)?;
            while self.next_frame <= self.simulation.time() + FRAME_TIME_SLACK * schedule.interval {
                self.next_frame += schedule.interval;
            }
        }
        let every = self.simulation.case().output.checkpoint_interval;
        if let Some(next) = self.next_checkpoint
            && schedule.checkpoint_due(self.simulation.time())
        {
            self.write_checkpoint()?;
            self.next_checkpoint = Some(advance_past(next, self.simulation.time(), every));
        }
        Ok(row)
    }

    /// When the next outputs are due.
    pub fn schedule(&self) -> Schedule {
        let case = self.simulation.case();
        Schedule {
            next_frame: self.next_frame,
            interval: case.output.interval,
            next_checkpoint: self.next_checkpoint,
            checkpoint_interval: case.output.checkpoint_interval,
            end: case.time.end,
            every_step: self.gauges.is_some() || self.probes.is_some(),
        }
    }

    /// Number of frames written so far.
    pub fn frame_count(&self) -> usize {
        self.frames.frame_count()
    }
}

/// When a run's next outputs are due ([`Run::schedule`]).
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    next_frame: f64,
    interval: f64,
    next_checkpoint: Option<f64>,
    checkpoint_interval: f64,
    end: f64,
    /// Gauges or probes: a row every step.
    every_step: bool,
}

impl Schedule {
    /// Whether a step that ends at `time` writes a frame.
    fn frame_due(&self, time: f64) -> bool {
        time >= self.next_frame - FRAME_TIME_SLACK * self.interval || crate::scheme::any::reaches_end(time, self.end)
    }

    /// Whether a step that ends at `time` writes a checkpoint.
    fn checkpoint_due(&self, time: f64) -> bool {
        self.next_checkpoint.is_some_and(|next| time >= next - FRAME_TIME_SLACK * self.checkpoint_interval)
    }

    /// Whether the outputs of a step that ends at `time` read the particles (a frame, a
    /// checkpoint, gauges or probes) rather than the diagnostics alone: when a run on several
    /// ranks must gather them.
    pub fn reads_particles_at(&self, time: f64) -> bool {
        self.every_step || self.frame_due(time) || self.checkpoint_due(time)
    }
}

/// The first checkpoint time after `time` (`None` if checkpoints are off): the multiples of the
/// interval, accumulated as [`Run::step`] does, so a resumed run writes at the same steps.
fn first_checkpoint_after(case: &Case, time: f64) -> Option<f64> {
    let every = case.output.checkpoint_interval;
    (every > 0.0).then(|| advance_past(every, time, every))
}

fn advance_past(mut next: f64, time: f64, every: f64) -> f64 {
    while next <= time + FRAME_TIME_SLACK * every {
        next += every;
    }
    next
}

/// A per-step series of the run (gauges.csv, probes.csv): the file created with its header and
/// the initial state's row.
fn create_series(path: &Path, columns: &[String], first_row: &[f64]) -> Result<DiagnosticsCsv> {
    let mut file = DiagnosticsCsv::create(path, &columns.iter().map(String::as_str).collect::<Vec<_>>(), &[])?;
    file.write_row(first_row)?;
    Ok(file)
}

/// A per-step series reopened by a run resumed at `time`, without the rows after it; its
/// header must be `columns` (the case's), or the rows appended would not fit it.
fn reopen_series(path: &Path, columns: &[String], time: f64) -> Result<DiagnosticsCsv> {
    let mut file = DiagnosticsCsv::open_append(path, &[])?;
    if file.columns() != columns {
        return Err(Error::Checkpoint {
            path: path.display().to_string(),
            message: format!("its columns ({}) are not the case's ({})", file.columns().join(","), columns.join(",")),
        });
    }
    file.truncate_after("time", time)?;
    Ok(file)
}

fn create_breaking_csv(path: &Path) -> Result<DiagnosticsCsv> {
    Ok(DiagnosticsCsv::create(path, &BreakingRow::COLUMNS, &BreakingRow::INTEGER_COLUMNS)?)
}

/// Writes the breaking row of the current state when the run tracks a wave (2D).
fn observe_breaking(simulation: &AnySimulation, breaking: &mut Option<(BreakingTracker, DiagnosticsCsv)>) -> Result<()> {
    if let (AnySimulation::D2(s), Some((tracker, file))) = (simulation, breaking) {
        file.write_row(&tracker.observe(s.time(), &s.particles).values())?;
    }
    Ok(())
}

/// Writes the runup row of the current state when the run follows a wave (2D).
fn observe_runup(simulation: &AnySimulation, runup: &mut Option<(RunupTracker, DiagnosticsCsv)>) -> Result<()> {
    if let (AnySimulation::D2(s), Some((tracker, file))) = (simulation, runup) {
        file.write_row(&tracker.observe(s.time(), &s.particles).values())?;
    }
    Ok(())
}
