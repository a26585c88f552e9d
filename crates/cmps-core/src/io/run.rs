//! A run with its outputs: a simulation of either dimension ([`AnySimulation`]), the particle
//! frames (`particles.vtkhdf`), the per-step `diagnostics.csv` and the case as run (`case.toml`).

use std::path::{Path, PathBuf};

use crate::analysis::breaking::{BreakingRow, BreakingTracker};
use crate::setup::case::Case;
use crate::io::checkpoint;
use crate::analysis::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::io::{DiagnosticsCsv, ParticleFile};
use crate::model::particles::{Kind, Particles, Vector};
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
    /// DIR/breaking.csv, for 2D cases with a wavemaker: written with every frame.
    breaking: Option<(BreakingTracker, DiagnosticsCsv)>,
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
        let mut gauges = None;
        if !case.output.gauges.is_empty() {
            let columns = gauge_columns(&case.output.gauges);
            let mut file = DiagnosticsCsv::create(&dir.join("gauges.csv"), &columns.iter().map(String::as_str).collect::<Vec<_>>(), &[])?;
            file.write_row(&gauge_row(&simulation))?;
            gauges = Some(file);
        }
        let mut breaking = match breaking_tracker(case) {
            Some(tracker) => Some((tracker, create_breaking_csv(&dir.join("breaking.csv"))?)),
            None => None,
        };
        observe_breaking(&simulation, &mut breaking)?;
        simulation.write_frame(&mut frames)?;
        diagnostics.write_row(&simulation.diagnostics().values())?;
        let next_frame = case.output.interval;
        let next_checkpoint = first_checkpoint_after(case, 0.0);
        Ok(Self { simulation, dir: dir.to_path_buf(), frames, diagnostics, gauges, breaking, next_frame, next_checkpoint })
    }

    /// Continues the run in `dir` from DIR/checkpoint.bin. The state is restored, and the outputs
    /// are reopened for appending without the rows and frames written after the checkpoint (by a
    /// run that went on and was killed), so the files end up as an uninterrupted run's. `case`
    /// must be the checkpoint's, except for `time.end`.
    pub fn resume(case: &Case, dir: &Path) -> Result<Self> {
        let path = dir.join(checkpoint::FILE_NAME);
        let saved = checkpoint::read(&path)?;
        saved.check_case(case, &path)?;
        let mut simulation = AnySimulation::new(case)?;
        let (time, step, next_frame) = (saved.time, saved.step_count, saved.next_frame);
        simulation.restore(saved, &path)?;
        let case_path = dir.join("case.toml");
        std::fs::write(&case_path, case.to_toml()).map_err(|source| Error::Io { path: case_path.display().to_string(), source })?;
        let frames_path = dir.join("particles.vtkhdf");
        let breaking = match breaking_tracker(case) {
            Some(mut tracker) => {
                replay_breaking(&mut tracker, &frames_path, time, |_| Ok(()))?;
                let mut file = DiagnosticsCsv::open_append(&dir.join("breaking.csv"), &BreakingRow::INTEGER_COLUMNS)?;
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
            false => {
                let mut file = DiagnosticsCsv::open_append(&dir.join("gauges.csv"), &[])?;
                file.truncate_after("time", time)?;
                Some(file)
            }
        };
        let next_checkpoint = first_checkpoint_after(case, time);
        Ok(Self { simulation, dir: dir.to_path_buf(), frames, diagnostics, gauges, breaking, next_frame, next_checkpoint })
    }

    /// Makes the outputs durable (fsync) and writes DIR/checkpoint.bin atomically; returns its
    /// path. The outputs go first, so a checkpoint never refers to rows that are not on disk.
    pub fn write_checkpoint(&mut self) -> Result<PathBuf> {
        self.frames.flush()?;
        let mut outputs = vec![self.frames.path().to_path_buf(), self.diagnostics.path().to_path_buf()];
        outputs.extend(self.gauges.iter().map(|g| g.path().to_path_buf()));
        outputs.extend(self.breaking.iter().map(|(_, b)| b.path().to_path_buf()));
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
        let end = self.simulation.case().time.end;
        self.simulation.time() >= end * (1.0 - 1e-12)
    }

    /// One step, its diagnostics row, and a frame when one is due.
    /// A step that diverged still writes its row and a frame of the state that tripped the
    /// check, so the failure can be seen.
    pub fn step(&mut self) -> Result<Diagnostics> {
        let row = match self.simulation.step() {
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
            gauges.write_row(&gauge_row(&self.simulation))?;
        }
        let interval = self.simulation.case().output.interval;
        if self.simulation.time() >= self.next_frame - FRAME_TIME_SLACK * interval || self.finished() {
            self.simulation.write_frame(&mut self.frames)?;
            observe_breaking(&self.simulation, &mut self.breaking)?;
            while self.next_frame <= self.simulation.time() + FRAME_TIME_SLACK * interval {
                self.next_frame += interval;
            }
        }
        let every = self.simulation.case().output.checkpoint_interval;
        if let Some(next) = self.next_checkpoint
            && self.simulation.time() >= next - FRAME_TIME_SLACK * every
        {
            self.write_checkpoint()?;
            self.next_checkpoint = Some(advance_past(next, self.simulation.time(), every));
        }
        Ok(row)
    }

    /// Number of frames written so far.
    pub fn frame_count(&self) -> usize {
        self.frames.frame_count()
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

/// Brings a fresh tracker to the state it had at `time` by observing the frames written up to
/// then (the tracker remembers when the wave broke).
fn replay_breaking(
    tracker: &mut BreakingTracker,
    frames: &Path,
    time: f64,
    mut each: impl FnMut(BreakingRow) -> Result<()>,
) -> Result<()> {
    for_each_frame(frames, time, |t, particles| each(tracker.observe(t, particles)))
}

/// Calls `each` with the time and the particles (positions and kinds) of every frame of a 2D
/// run's particle file up to `time`.
fn for_each_frame(frames: &Path, time: f64, mut each: impl FnMut(f64, &Particles<2>) -> Result<()>) -> Result<()> {
    for (index, t) in crate::io::read_times(frames)?.into_iter().enumerate().filter(|(_, t)| *t <= time) {
        let frame = crate::io::read_frame(frames, index)?;
        let mut particles = Particles::<2>::default();
        for (i, (x, &code)) in frame.position.iter().zip(&frame.kind).enumerate() {
            let kind = Kind::from_code(code).ok_or_else(|| {
                Error::from(crate::io::OutputError::invalid(frames, format!("frame {index}: particle {i} has an unknown kind {code}")))
            })?;
            particles.push(Vector::<2>::new(x[0], x[1]), Vector::<2>::zeros(), kind);
        }
        each(t, &particles)?;
    }
    Ok(())
}

/// The case a run in `dir` was made with (DIR/case.toml).
fn case_of_run(dir: &Path) -> Result<Case> {
    let case_path = dir.join("case.toml");
    let text = std::fs::read_to_string(&case_path).map_err(|e| Error::Parse {
        message: format!("{}: cannot read it ({e}): is {} the output directory of `cmps run`?", case_path.display(), dir.display()),
    })?;
    Case::from_toml_str(&text)
}

/// Writes `path` through `path.partial`, renamed over it once `fill` succeeds, so a failure
/// leaves any old file as it was and no partial one.
fn write_replacing(path: &Path, columns: &[&str], integers: &[&str], fill: impl FnOnce(&mut DiagnosticsCsv) -> Result<()>) -> Result<()> {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    let partial = PathBuf::from(name);
    let mut file = DiagnosticsCsv::create(&partial, columns, integers)?;
    let filled = fill(&mut file);
    drop(file);
    if let Err(e) = filled {
        let _ = std::fs::remove_file(&partial);
        return Err(e);
    }
    std::fs::rename(&partial, path).map_err(|source| Error::Io { path: path.display().to_string(), source })
}

/// Measures the free surface at `positions` (x) on every frame of the 2D run in `dir`, as the
/// case's gauges do at every step ([`crate::analysis::diagnostics::surface_height`]), and writes `path` in
/// the columns of DIR/gauges.csv; returns the number of frames measured. For gauges placed after
/// the run, e.g. along a beach to follow a wave's height.
pub fn remeasure_gauges(dir: &Path, positions: &[f64], path: &Path) -> Result<usize> {
    let case = case_of_run(dir)?;
    if case.domain.dimension != 2 {
        return Err(Error::case("domain.dimension", format!("{}: gauges are measured from the frames of 2D runs only", dir.display())));
    }
    if positions.is_empty() {
        return Err(Error::case("--at", "give at least one position"));
    }
    if let Some(x) = positions.iter().find(|x| !(x.is_finite() && **x >= case.domain.min[0] && **x <= case.domain.max[0])) {
        return Err(Error::case("--at", format!("{x} is not inside the domain along x ({} to {})", case.domain.min[0], case.domain.max[0])));
    }
    let l0 = case.particles.spacing;
    let columns = gauge_columns(positions);
    let mut rows = 0;
    write_replacing(path, &columns.iter().map(String::as_str).collect::<Vec<_>>(), &[], |file| {
        for_each_frame(&dir.join("particles.vtkhdf"), f64::INFINITY, |t, particles| {
            rows += 1;
            let row: Vec<f64> = std::iter::once(t).chain(surface_heights(particles, positions, l0)).collect();
            Ok(file.write_row(&row)?)
        })
    })?;
    Ok(rows)
}

/// Measures the breaking diagnostics of a run again from its frames, with this build's tracker
/// (for runs made before the tracker changed), and replaces DIR/breaking.csv; returns the number
/// of frames measured. The case is DIR/case.toml; it must be 2D with a wavemaker. The new file is
/// written beside the old one and renamed over it, so a failure leaves the old one.
pub fn remeasure_breaking(dir: &Path) -> Result<usize> {
    let case = case_of_run(dir)?;
    let Some(mut tracker) = breaking_tracker(&case) else {
        return Err(Error::case(
            "wavemaker",
            format!("{}: the run has no wavemaker (or is not 2D), so no wave to measure", dir.join("case.toml").display()),
        ));
    };
    let mut rows = 0;
    write_replacing(&dir.join("breaking.csv"), &BreakingRow::COLUMNS, &BreakingRow::INTEGER_COLUMNS, |file| {
        replay_breaking(&mut tracker, &dir.join("particles.vtkhdf"), f64::INFINITY, |row| {
            rows += 1;
            Ok(file.write_row(&row.values())?)
        })
    })?;
    Ok(rows)
}

/// The breaking tracker of a case: 2D cases with a wavemaker have one (it follows the first).
fn breaking_tracker(case: &Case) -> Option<BreakingTracker> {
    let w = case.wavemaker.first().filter(|_| case.domain.dimension == 2)?;
    Some(BreakingTracker::new(w.still_water_depth, w.wave_height, case.particles.spacing))
}

fn create_breaking_csv(path: &Path) -> Result<DiagnosticsCsv> {
    Ok(DiagnosticsCsv::create(path, &BreakingRow::COLUMNS, &BreakingRow::INTEGER_COLUMNS)?)
}

/// Every region of a case with several must give fluid particles of its own (a region wholly
/// behind walls is a mistake even when another one fills). Each is built alone with the walls.
pub(crate) fn every_region_fills<const D: usize>(case: &Case) -> Result<()> {
    if case.fluid.region.len() < 2 {
        return Ok(()); // Simulation::new reports a lone region that holds nothing.
    }
    for (n, region) in case.fluid.region.iter().enumerate() {
        let mut alone = case.clone();
        alone.fluid.region = vec![region.clone()];
        if crate::setup::geometry::build::<D>(&alone).particles.fluid_count() == 0 {
            return Err(Error::case(
                format!("fluid.region[{n}]"),
                "yields no fluid particle: all its lattice points are behind a wall or within half a spacing of one",
            ));
        }
    }
    Ok(())
}

/// The still-water level of a wavemaker case is y = h0 (the bed at the paddle is at y = 0).
fn observe_breaking(simulation: &AnySimulation, breaking: &mut Option<(BreakingTracker, DiagnosticsCsv)>) -> Result<()> {
    if let (AnySimulation::D2(s), Some((tracker, file))) = (simulation, breaking) {
        file.write_row(&tracker.observe(s.time(), &s.particles).values())?;
    }
    Ok(())
}

/// The columns of a gauges file: the time, then the surface at each gauge position x.
fn gauge_columns(positions: &[f64]) -> Vec<String> {
    std::iter::once("time".to_string()).chain(positions.iter().map(|x| format!("surface_at_x={x}"))).collect()
}

/// The free surface at each gauge position ([`crate::analysis::diagnostics::surface_height`]).
pub(crate) fn surface_heights<'a, const D: usize>(particles: &'a Particles<D>, positions: &'a [f64], l0: f64) -> impl Iterator<Item = f64> + 'a {
    positions.iter().map(move |&x| crate::analysis::diagnostics::surface_height(particles, x, l0))
}

fn gauge_row(simulation: &AnySimulation) -> Vec<f64> {
    std::iter::once(simulation.time()).chain(simulation.gauge_heights()).collect()
}
