//! `mpirun -np N cmps run CASE`: the case on N MPI ranks (feature `mpi`, docs/scaling.md).
//!
//! Every rank builds the whole case, or restores it from DIR/checkpoint.bin, and keeps its share
//! ([`AnyDistributed`]). After each step whose outputs read the particles (a frame, a checkpoint,
//! gauges and probes, which are every step's) rank 0 gathers them all and writes the outputs of
//! a run on one process ([`Run::step_by`]); the other rows need only the diagnostics, which are
//! reduced over the ranks. The same files, read by ParaView, `cmps render` and
//! Python unchanged, and a checkpoint that resumes on any number of ranks. Only rank 0 prints.
//!
//! A failure during the run (a diverged step, an output that cannot be written) ends the whole
//! job with exit status 1 once the failing rank has printed it, since the other ranks may be
//! waiting for it in a collective. Signals end the job too (mpirun passes them on): the run
//! resumes from its last periodic checkpoint (`output.checkpoint_interval`).

use std::path::Path;
use std::time::Instant;

use cmps_core::io::run::Run;
use cmps_core::parallel::distributed::AnyDistributed;
use cmps_core::parallel::mpi::Mpi;
use cmps_core::scheme::any::AnySimulation;
use cmps_core::setup::case::Case;
use cmps_core::Error;

use crate::{Failure, Progress, RUN_FAILED, Unconverged, finish_run};

pub fn run(case: &Case, dir: &Path, resume: bool, quiet: bool) -> Result<(), Failure> {
    let Some(mpi) = Mpi::initialize() else {
        return Err(Failure::Exit { code: RUN_FAILED, message: "error: MPI was initialised twice".into() });
    };
    let rank = mpi.rank();
    // An error every rank has is reported by rank 0; the others exit with the status alone.
    let failure = |e: Error| if rank == 0 { Failure::Error(e) } else { Failure::Exit { code: RUN_FAILED, message: String::new() } };
    // Rank 0 holds the outputs with its simulation; the others the simulation alone.
    let setup: Result<(Option<Run>, Option<AnySimulation>), Error> = if rank == 0 {
        if resume { Run::resume(case, dir) } else { Run::create(case, dir) }.map(|run| (Some(run), None))
    } else if resume {
        Run::restored(case, dir).map(|(simulation, _)| (None, Some(simulation)))
    } else {
        AnySimulation::new(case).map(|simulation| (None, Some(simulation)))
    };
    // Every rank stops if one could not start: the others would wait for it.
    let failed = mpi.max(if setup.is_err() { 1.0 } else { 0.0 }) > 0.0;
    let (mut run, mut alone) = match setup {
        Ok(_) if failed => return Err(Failure::Exit { code: RUN_FAILED, message: String::new() }),
        Ok(parts) => parts,
        Err(e) => return Err(failure(e)),
    };
    let simulation = match (&mut run, &mut alone) {
        (Some(run), _) => &mut run.simulation,
        (None, Some(simulation)) => simulation,
        (None, None) => unreachable!("every rank holds a simulation"),
    };
    let end = case.time.end;
    let first_step = simulation.step_count();
    let progress = Progress::new(quiet || rank != 0, end);
    progress.log(&format!(
        "{}: {} particles ({} fluid) on {} MPI ranks, l0 = {} m, {} t = {end} s, output in {}",
        case.meta.name,
        simulation.particle_count(),
        simulation.diagnostics().fluid_particles,
        mpi.size(),
        case.particles.spacing,
        if resume { format!("resumed at step {first_step} (t = {:.6e} s) to", simulation.time()) } else { "to".into() },
        dir.display()
    ));
    // The split is decided from the case, the same on every rank: its errors are every rank's.
    let mut split = AnyDistributed::new(&mpi, simulation).map_err(failure)?;
    let started = Instant::now();
    let mut unconverged = Unconverged::default();
    loop {
        match (&mut run, &mut alone) {
            (Some(run), _) => {
                if run.finished() {
                    break;
                }
                // Rank 0 knows when the outputs read the particles; the others follow.
                let schedule = run.schedule();
                match run.step_by(|simulation| Ok(split.step(&mpi, simulation, |t| schedule.reads_particles_at(t)))) {
                    Ok(row) => {
                        unconverged.observe(&row, case, &progress);
                        progress.update(&row, first_step, started.elapsed());
                    }
                    Err(e) => {
                        progress.finish();
                        eprintln!("error: rank 0 of {}: {e}", mpi.size());
                        mpi.abort(i32::from(RUN_FAILED));
                    }
                }
            }
            (None, Some(simulation)) => {
                if simulation.finished() {
                    break;
                }
                split.step(&mpi, simulation, |_| false);
            }
            (None, None) => unreachable!("every rank holds a simulation"),
        }
    }
    if let Some(run) = &run {
        finish_run(run, &progress, &unconverged, started, &format!(" on {} ranks", mpi.size()));
    }
    Ok(())
}
