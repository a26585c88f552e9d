//! A run on several MPI ranks (feature `mpi`): the single-process step on each rank's particles
//! and halo, the ranks meeting in the [`Partners`] calls of the step.
//!
//! Every rank builds the whole case ([`Simulation::new`]), so that every particle's global id is
//! its index in the one-process run, and keeps what its region of the decomposition owns. Before
//! each step a rank sends the particles that left its region to their new owners, rebalances
//! the cuts when the load has drifted by more than [`REBALANCE_ABOVE`], and receives from the
//! other ranks the halo: every particle within [`Distributed::halo_width`] of its region. Held
//! in increasing id, a rank's particles are a subset of the one-process run's in the same
//! order, so the neighbour sums at an owned particle are the one-process sums.
//!
//! Within the step the halo copies are refreshed from their owners after every stage
//! ([`crate::scheme::partners`]); the reductions are MPI all-reduces; the pressure Poisson
//! equation is assembled on each rank as on one process, its owned rows handed to hypre's PCG
//! with BoomerAMG (`cmps-hypre`) in one global numbering.
//!
//! What differs from one process, by design: the pressure solve (hypre's preconditioner
//! instead of cmps's own; both stop at the same relative residual), and the order of the sums
//! over ranks in the diagnostics. Not supported on several ranks: `method.compressibility = 0`
//! (its closed clusters would be found rank by rank), refused with an error.

use cmps_hypre::{Options, Rows};

use crate::analysis::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::model::particles::Particles;
use crate::parallel::decomposition::Decomposition;
use crate::parallel::halo::{Owned, overwrite, record_len, records};
use crate::parallel::mpi::Mpi;
use crate::scheme::Simulation;
use crate::scheme::any::AnySimulation;
use crate::scheme::partners::Partners;
use crate::scheme::ppe::{Ppe, PressureSolver, SolveParams, SolveReport};

/// The load imbalance (largest particle count over the mean, minus one) above which the ranks
/// cut the domain again before a step: a tenth, a tenth of the run's time lost at most waiting
/// for the busiest rank, for a rebalance that costs about one halo exchange.
pub const REBALANCE_ABOVE: f64 = 0.1;

/// How far beyond two neighbour radii the halo reaches, in particle spacings: the halo is
/// chosen at the start of a step, and an owned particle and a halo particle may each move
/// during it (by at most the Courant number, 0.2 by default, of a spacing in the predictor,
/// plus the collision and shifting corrections, each a small part of a spacing).
pub const HALO_MARGIN_SPACINGS: f64 = 1.0;

/// The largest `time.courant` on several ranks: a particle then moves at most 0.4 of a spacing
/// in the predictor, and an owned and a halo particle together stay within the halo's margin of
/// one spacing with a fifth of it left for the collision and shifting corrections.
pub const MAX_COURANT: f64 = 0.4;

/// What one rank of a job knows of the split of a simulation among the ranks. The simulation
/// itself stays the caller's ([`Simulation`] or [`AnySimulation`]), so that the single-process
/// outputs can write it.
pub struct Distributed<const D: usize> {
    decomposition: Decomposition<D>,
    layout: Layout,
    /// Each wavemaker's wall particles by id (wall particles are never removed).
    moving: Vec<Vec<u64>>,
    rebalances: usize,
    /// This rank's particles and halo while the simulation holds every particle of the run
    /// ([`Self::gather`]).
    stashed: Option<Particles<D>>,
}

/// Who is who among a rank's particles, and who refreshes whose copies.
#[derive(Default)]
struct Layout {
    /// The global id of each particle, increasing.
    id: Vec<u64>,
    /// Whether this rank owns it (`false`: a halo copy).
    owned: Vec<bool>,
    /// `sends[r]`: the owned particles whose copies rank r holds, in the order r receives them.
    sends: Vec<Vec<usize>>,
    /// `receives[r]`: the copies of rank r's particles, in the order r sends them.
    receives: Vec<Vec<usize>>,
}

impl<const D: usize> Distributed<D> {
    /// Splits `simulation`, the whole case on every rank (built, or restored from a checkpoint),
    /// among the ranks of `mpi`'s job: the particles' global ids are their indices in it.
    pub fn new(mpi: &Mpi, simulation: &mut Simulation<D>) -> Result<Self> {
        if mpi.size() > 1 && simulation.case().method.compressibility == 0.0 {
            return Err(Error::case(
                "method.compressibility",
                "0 is not supported on several ranks (the regularisation of closed fluid regions works on one process); leave the default",
            ));
        }
        let courant = simulation.case().time.courant;
        if mpi.size() > 1 && courant > MAX_COURANT {
            return Err(Error::case(
                "time.courant",
                format!("is {courant}; on several ranks at most {MAX_COURANT}, so that a particle moves less than the halo's margin in a step"),
            ));
        }
        let n = simulation.particles.len();
        let decomposition = Decomposition::balance_points(simulation.space(), simulation.cutoff(), mpi.size(), &simulation.particles.position)
            .map_err(|e| Error::case("domain", format!("cannot be cut for {} ranks: {e}", mpi.size())))?;
        let rank = mpi.rank();
        let owned = simulation.particles.position.iter().map(|x| decomposition.owner(x) == rank).collect();
        let moving = simulation.wavemaker_particles().into_iter().map(|w| w.into_iter().map(|i| i as u64).collect()).collect();
        let layout = Layout { id: (0..n as u64).collect(), owned, sends: Vec::new(), receives: Vec::new() };
        let mut distributed = Self { decomposition, layout, moving, rebalances: 0, stashed: None };
        distributed.localize(mpi, simulation)?;
        Ok(distributed)
    }

    /// The halo's reach beyond a rank's region: two neighbour radii (a stage may read a value
    /// that the same stage computed at a neighbour from its neighbours) and the margin for the
    /// step's motion ([`HALO_MARGIN_SPACINGS`]).
    pub fn halo_width(simulation: &Simulation<D>) -> f64 {
        2.0 * simulation.cutoff() + HALO_MARGIN_SPACINGS * simulation.spacing()
    }

    /// Advances `simulation` one time step on every rank; its diagnostics are the whole run's.
    ///
    /// An error on one rank ends the whole job (MPI abort, exit status 1) after printing it: the
    /// other ranks may be waiting in a collective of the step that the failing rank left.
    pub fn step(&mut self, mpi: &Mpi, simulation: &mut Simulation<D>) {
        if let Some(local) = self.stashed.take() {
            simulation.particles = local;
        }
        if let Err(e) = self.localize(mpi, simulation) {
            fail(mpi, &e);
        }
        let threshold = if D == 3 { STRONG_THRESHOLD_3D } else { STRONG_THRESHOLD_2D };
        let mut peers = Peers { mpi, layout: &mut self.layout, strong_threshold: threshold };
        if let Err(e) = simulation.step_with(&mut peers) {
            fail(mpi, &with_global_particle(e, &self.layout.id));
        }
    }

    /// How often the ranks have cut the domain again.
    pub fn rebalances(&self) -> usize {
        self.rebalances
    }
    /// The global ids of this rank's particles (halo copies too) and which it owns.
    pub fn ids(&self) -> (&[u64], &[bool]) {
        (&self.layout.id, &self.layout.owned)
    }

    /// Puts every particle of the run into `simulation` on rank 0, in the one-process order,
    /// until the next step: the state the single-process outputs write. Every rank must call it.
    pub fn gather(&mut self, mpi: &Mpi, simulation: &mut Simulation<D>) {
        if self.stashed.is_some() {
            return;
        }
        let own: Vec<usize> = (0..self.layout.id.len()).filter(|&i| self.layout.owned[i]).collect();
        let mut outgoing = vec![Vec::new(); mpi.size()];
        outgoing[0] = records(&simulation.particles, &self.layout.id, &own);
        let incoming = mpi.exchange(&outgoing);
        if mpi.rank() == 0 {
            let mut all = Owned::new(Particles::default(), Vec::new());
            all.receive(&incoming);
            self.stashed = Some(std::mem::replace(&mut simulation.particles, all.particles));
        }
    }

    /// Migration, rebalancing and the halo: the particles this rank holds for the next step.
    fn localize(&mut self, mpi: &Mpi, simulation: &mut Simulation<D>) -> Result<()> {
        let rank = mpi.rank();
        let mut particles = std::mem::take(&mut simulation.particles);
        particles.retain(&self.layout.owned);
        let ids = self.layout.id.iter().zip(&self.layout.owned).filter(|(_, owned)| **owned).map(|(id, _)| *id).collect();
        let mut owned = Owned::new(particles, ids);
        self.migrate(mpi, &mut owned);
        let mut counts = vec![0u64; mpi.size()];
        counts[rank] = owned.id.len() as u64;
        if Decomposition::<D>::imbalance(&mpi.sum(&counts)) > REBALANCE_ABOVE {
            self.decomposition = mpi
                .balance(simulation.space(), simulation.cutoff(), &owned.particles.position)
                .map_err(|e| Error::case("domain", format!("cannot be cut again for {} ranks: {e}", mpi.size())))?;
            self.migrate(mpi, &mut owned);
            self.rebalances += 1;
        }
        let sends = owned.halo_sends(&self.decomposition, rank, Self::halo_width(simulation));
        let outgoing: Vec<Vec<f64>> = sends.iter().map(|s| records(&owned.particles, &owned.id, s)).collect();
        let incoming = mpi.exchange(&outgoing);
        let local = owned.with_halo(&incoming);
        // The owned particles keep their order among the halo copies (both sorted by id).
        let owned_at: Vec<usize> = (0..local.id.len()).filter(|&i| local.owned[i]).collect();
        let len = record_len::<D>();
        let at = |id: u64| local.id.binary_search(&id).expect("a halo copy among the rank's particles");
        let receives = incoming.iter().map(|m| m.chunks_exact(len).map(|r| at(r[0].to_bits())).collect()).collect();
        let sends = sends.into_iter().map(|s| s.into_iter().map(|k| owned_at[k]).collect()).collect();
        let moving = self.moving.iter().map(|wall| (0..local.id.len()).filter(|&i| wall.binary_search(&local.id[i]).is_ok()).collect()).collect();
        simulation.replace_particles(local.particles, moving);
        self.layout = Layout { id: local.id, owned: local.owned, sends, receives };
        Ok(())
    }

    /// Sends the particles that left this rank's region to their owners.
    fn migrate(&self, mpi: &Mpi, owned: &mut Owned<D>) {
        let outgoing = owned.take_leaving(&self.decomposition, mpi.rank());
        owned.receive(&mpi.exchange(&outgoing));
    }
}

/// [`Distributed`] of a simulation of either dimension.
pub enum AnyDistributed {
    D2(Distributed<2>),
    D3(Distributed<3>),
}

impl AnyDistributed {
    /// [`Distributed::new`].
    pub fn new(mpi: &Mpi, simulation: &mut AnySimulation) -> Result<Self> {
        Ok(match simulation {
            AnySimulation::D2(s) => Self::D2(Distributed::new(mpi, s)?),
            AnySimulation::D3(s) => Self::D3(Distributed::new(mpi, s)?),
        })
    }

    /// [`Distributed::step`], then [`Distributed::gather`] if `gather(t)` is true on any rank
    /// at the step's new time t: on rank 0 the simulation then holds every particle, for the
    /// outputs ([`crate::io::run::Run::step_by`]). Returns the step's diagnostics.
    pub fn step(&mut self, mpi: &Mpi, simulation: &mut AnySimulation, gather: impl FnOnce(f64) -> bool) -> Diagnostics {
        match (self, &mut *simulation) {
            (Self::D2(d), AnySimulation::D2(s)) => d.step_and_gather(mpi, s, gather),
            (Self::D3(d), AnySimulation::D3(s)) => d.step_and_gather(mpi, s, gather),
            _ => panic!("the simulation split is not of the simulation's dimension"),
        }
        simulation.diagnostics().clone()
    }
}

impl<const D: usize> Distributed<D> {
    fn step_and_gather(&mut self, mpi: &Mpi, simulation: &mut Simulation<D>, gather: impl FnOnce(f64) -> bool) {
        self.step(mpi, simulation);
        let wanted = if gather(simulation.time()) { 1.0 } else { 0.0 };
        if mpi.max(wanted) > 0.0 {
            self.gather(mpi, simulation);
        }
    }
}

/// Prints `error` as this rank's and ends the job.
fn fail(mpi: &Mpi, error: &Error) -> ! {
    eprintln!("error: rank {} of {}: {error}", mpi.rank(), mpi.size());
    mpi.abort(1)
}

/// BoomerAMG's levels of aggressive coarsening: one. Measured on the dam break of
/// `cases/dam_break_2d.toml` at l0 = 0.002 m on two ranks, 290 steps, in two alternated pairs of
/// runs: 13.5 CG iterations a step instead of 6.6, and 0.65 and 0.64 times the step's wall time.
pub const AGGRESSIVE_LEVELS: usize = 1;

/// BoomerAMG's strength threshold in 2D: hypre's default, for 2D Laplacians.
const STRONG_THRESHOLD_2D: f64 = 0.25;
/// … and in 3D, where hypre's documentation recommends 0.5.
const STRONG_THRESHOLD_3D: f64 = 0.5;

/// An error naming a particle by its index on this rank, renamed by its global id.
fn with_global_particle(error: Error, id: &[u64]) -> Error {
    let global = |i: usize| id.get(i).map_or(i, |&id| id as usize);
    match error {
        Error::NonFinite { step, time, particle, quantity } => Error::NonFinite { step, time, particle: global(particle), quantity },
        Error::TimeStepTooSmall { step, time, dt, max_speed, particle } => Error::TimeStepTooSmall { step, time, dt, max_speed, particle: global(particle) },
        Error::Diverged { step, time, particle, position, what } => Error::Diverged { step, time, particle: global(particle), position, what },
        other => other,
    }
}

/// The other ranks, as the step of one rank sees them.
struct Peers<'a> {
    mpi: &'a Mpi,
    layout: &'a mut Layout,
    strong_threshold: f64,
}

impl Peers<'_> {
    /// Replaces the halo copies' `values` by their owners'.
    fn refresh_values(&self, values: &mut [f64]) {
        let outgoing: Vec<Vec<f64>> = self.layout.sends.iter().map(|s| s.iter().map(|&i| values[i]).collect()).collect();
        for (at, incoming) in self.layout.receives.iter().zip(self.mpi.exchange(&outgoing)) {
            assert_eq!(at.len(), incoming.len(), "one value per halo copy");
            for (&i, v) in at.iter().zip(incoming) {
                values[i] = v;
            }
        }
    }
}

impl<const D: usize> Partners<D> for Peers<'_> {
    fn owned(&self) -> Option<&[bool]> {
        Some(&self.layout.owned)
    }

    fn refresh(&self, particles: &mut Particles<D>) {
        let outgoing: Vec<Vec<f64>> = self.layout.sends.iter().map(|s| records(particles, &self.layout.id, s)).collect();
        for (at, incoming) in self.layout.receives.iter().zip(self.mpi.exchange(&outgoing)) {
            overwrite(particles, &self.layout.id, at, &incoming);
        }
    }

    fn max(&self, x: f64) -> f64 {
        self.mpi.max(x)
    }

    fn sum(&self, x: f64) -> f64 {
        let mut total = [x];
        self.mpi.sum_f64(&mut total);
        total[0]
    }

    fn sum_all(&self, x: &mut [f64]) {
        self.mpi.sum_f64(x);
    }

    fn count(&self, n: usize) -> usize {
        self.mpi.sum(&[n as u64])[0] as usize
    }

    fn solve(&self, solver: &mut PressureSolver, ppe: &Ppe<'_, D>, params: &SolveParams, pressure: &mut [f64]) -> SolveReport {
        solver.assemble(ppe.stencil, ppe.free_surface, ppe.laplacian, ppe.compressibility_term);
        let source = ppe.source;
        let owned = &self.layout.owned;
        // This rank's unknowns are rows first.. of the global system, in increasing id.
        let mut counts = vec![0.0; self.mpi.size()];
        let rank = self.mpi.rank();
        counts[rank] = solver.particle_of().iter().filter(|&&i| owned[i]).count() as f64;
        self.mpi.sum_f64(&mut counts);
        let first = counts[..rank].iter().sum::<f64>() as usize;
        let unknowns = counts.iter().sum::<f64>() as usize;
        let mut row = vec![f64::NAN; pressure.len()];
        for (k, &i) in solver.particle_of().iter().filter(|&&i| owned[i]).enumerate() {
            row[i] = (first + k) as f64;
        }
        self.refresh_values(&mut row);
        let rows = solver.numbered_rows(
            |i| owned[i],
            |i| {
                assert!(row[i].is_finite(), "particle {} is an unknown here but not on its owner", self.layout.id[i]);
                row[i] as usize
            },
        );
        let b: Vec<f64> = rows.particle.iter().map(|&i| source[i]).collect();
        let mut x: Vec<f64> = rows.particle.iter().map(|&i| pressure[i]).collect();
        let mut report = SolveReport { unknowns, converged: true, ..Default::default() };
        if unknowns > 0 {
            let options = Options {
                tolerance: params.tolerance,
                absolute_tolerance: params.absolute_tolerance,
                max_iterations: params.max_iterations,
                strong_threshold: self.strong_threshold,
                aggressive_levels: AGGRESSIVE_LEVELS,
            };
            let system = Rows { first, row_start: &rows.row_start, columns: &rows.columns, values: &rows.values };
            match cmps_hypre::solve(self.mpi.world(), &system, &b, &mut x, &options) {
                Ok(done) => {
                    report.iterations = done.iterations;
                    report.residual = done.relative_residual;
                    report.converged = done.converged;
                }
                Err(e) => {
                    eprintln!("rank {rank}: {e}");
                    report.converged = false;
                    report.residual = f64::NAN;
                }
            }
        }
        pressure.fill(0.0);
        for (&i, &p) in rows.particle.iter().zip(&x) {
            pressure[i] = p;
        }
        report
    }

    fn retain(&mut self, keep: &[bool]) {
        let layout = &mut *self.layout;
        let mut new_index = vec![usize::MAX; keep.len()];
        let mut next = 0;
        for (i, &k) in keep.iter().enumerate() {
            if k {
                new_index[i] = next;
                next += 1;
            }
        }
        let kept = |list: &mut Vec<usize>| {
            list.retain(|&i| keep[i]);
            list.iter_mut().for_each(|i| *i = new_index[*i]);
        };
        layout.sends.iter_mut().for_each(kept);
        layout.receives.iter_mut().for_each(kept);
        let mut k = keep.iter();
        layout.id.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        layout.owned.retain(|_| *k.next().unwrap_or(&true));
    }
}
