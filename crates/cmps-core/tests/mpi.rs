//! Halo exchange and migration across MPI ranks, against the one-process brute force (feature
//! `mpi`; `bash scripts/test.sh` runs it where `mpirun` is installed).
//!
//! The test starts itself under `mpirun -np 2` and `-np 3` (oversubscribed on a two-core
//! machine); each rank then runs [`worker`]. Every rank generates the same cloud, so each can
//! hold the whole one-process answer as its oracle while it works only on its own particles.
#![cfg(feature = "mpi")]

use std::process::Command;
use std::time::{Duration, Instant};

use cmps_core::model::neighbour::{CellGrid, NeighbourList, brute_force};
use cmps_core::model::particles::{Kind, Particles, Vector};
use cmps_core::model::space::Space;
use cmps_core::model::weight::w;
use cmps_core::parallel::decomposition::Decomposition;
use cmps_core::parallel::distributed::Distributed;
use cmps_core::parallel::halo::Owned;
use cmps_core::parallel::mpi::Mpi;
use cmps_core::scheme::Simulation;
use cmps_core::setup::case::Case;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Set in the ranks' environment: run the worker instead of starting mpirun.
const WORKER: &str = "CMPS_MPI_WORKER";
/// A job that has not finished by then is hung (it takes a few seconds).
const JOB_TIMEOUT: Duration = Duration::from_secs(300);
/// The imbalance (largest count over the mean, minus one) above which the worker rebalances,
/// as a run would: a tenth.
const REBALANCE_ABOVE: f64 = 0.1;

#[test]
fn halo_and_migration_across_two_and_three_ranks_match_one_process() {
    if std::env::var_os(WORKER).is_some() {
        return worker();
    }
    for ranks in [2, 3] {
        let (status, _) = job("halo_and_migration_across_two_and_three_ranks_match_one_process", ranks);
        assert!(status.success(), "the {ranks}-rank job failed: {status}");
    }
}

/// The cases of the step's test, coarse: the dam break of `cases/dam_break_2d.toml` (406 fluid
/// particles) over its first 0.3 s, where the column collapses and its front runs most of the way
/// to the far wall; and the breaker `cases/solitary_plunging_030.toml` (2 250 fluid particles)
/// over 0.6 s, its piston wavemaker pushing the solitary wave out (the walls' dummy layers need
/// the deeper domain at this spacing).
const CASES: [(&str, &[(&str, &str)]); 2] = [
    ("dam_break_2d", &[("particles.spacing", "0.01"), ("time.end", "0.3")]),
    ("solitary_plunging_030", &[("particles.spacing", "0.03"), ("domain.min", "[-0.6, -0.2]"), ("time.end", "0.6")]),
];

fn coarse(name: &str) -> Case {
    let (_, overrides) = CASES.iter().find(|(n, _)| *n == name).expect("a case of CASES");
    let text = std::fs::read_to_string(format!("{}/../../cases/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let overrides: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Case::from_toml_str_with_overrides(&text, &overrides).unwrap()
}

/// Where the worker of the step's test writes what rank 0 gathered, and which case it runs.
const RESULT: &str = "CMPS_MPI_RESULT";
const CASE: &str = "CMPS_MPI_CASE";

/// The largest distance [spacings] between a particle on several ranks and the same particle
/// of the one-process run at the end. The runs differ only in the pressure solver (hypre's
/// BoomerAMG against cmps's own), both converged to a relative residual of 1e-9; measured
/// (dam break, breaker) 1.8e-6, 2.8e-6 on 2 ranks and 7.2e-6, 2.2e-6 on 3, with a margin of
/// fourteen.
const POSITION_TOLERANCE: f64 = 1e-4;
/// The difference of t at any step, in time steps (Δt follows the largest speed): measured
/// 1.3e-6, 0 (the breaker's Δt is `time.dt_max`) and 4.2e-6, 0, with a margin of twenty-four.
const TIME_TOLERANCE: f64 = 1e-4;
/// The relative difference of the kinetic and potential energies at any step: measured 1.7e-8,
/// 1.6e-7 and 7.0e-8, 1.3e-7, with a margin of six.
const ENERGY_TOLERANCE: f64 = 1e-6;

#[test]
fn the_dam_break_and_the_breaker_on_two_and_three_ranks_match_one_process() {
    if std::env::var_os(WORKER).is_some() {
        return step_worker(&coarse(&std::env::var(CASE).unwrap()));
    }
    for (name, _) in CASES {
        let mut alone = Simulation::<2>::new(&coarse(name)).unwrap();
        let mut expected = vec![alone.diagnostics().clone()];
        while alone.time() < alone.case().time.end {
            expected.push(alone.step().unwrap().clone());
        }
        for ranks in [2, 3] {
            compare_with_ranks(name, ranks, &alone, &expected);
        }
    }
}

/// The `ranks`-rank job of case `name` against the one-process run `alone` with its
/// diagnostics `expected` (one per step, the initial state first).
fn compare_with_ranks(name: &str, ranks: usize, alone: &Simulation<2>, expected: &[cmps_core::analysis::diagnostics::Diagnostics]) {
    let path = std::env::temp_dir().join(format!("cmps-mpi-{name}-{ranks}-{}", std::process::id()));
    let test = "the_dam_break_and_the_breaker_on_two_and_three_ranks_match_one_process";
    let (status, _) = job_with(test, ranks, &[(RESULT, path.to_str().unwrap()), (CASE, name)]);
    assert!(status.success(), "the {ranks}-rank job of {name} failed: {status}");
    let text = std::fs::read_to_string(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let mut lines = text.lines();
    let mut worst_energy = 0.0f64;
    let mut worst_time = 0.0f64;
    for (step, e) in expected.iter().enumerate() {
        let numbers: Vec<f64> = lines.next().expect("a line per step").split(' ').map(|x| x.parse().unwrap()).collect();
        let [time, kinetic, potential, fluid] = numbers[..] else { panic!("step {step}: {numbers:?}") };
        assert_eq!(fluid as usize, e.fluid_particles, "{name}, {ranks} ranks, step {step}: fluid particles");
        worst_time = worst_time.max((time - e.time).abs() / e.dt.max(f64::MIN_POSITIVE));
        let relative = |x: f64, reference: f64| (x - reference).abs() / reference.abs().max(f64::MIN_POSITIVE);
        worst_energy = worst_energy.max(relative(kinetic, e.kinetic_energy).max(relative(potential, e.potential_energy)));
    }
    let l0 = alone.spacing();
    let mut worst_position = 0.0f64;
    for (i, line) in lines.enumerate() {
        let x: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        worst_position = worst_position.max((alone.particles.position[i] - Vector::<2>::new(x[0], x[1])).norm() / l0);
    }
    println!("{name}, {ranks} ranks: largest differences: energy {worst_energy:.3e}, time {worst_time:.3e} Δt, position {worst_position:.3e} l0");
    assert!(worst_time <= TIME_TOLERANCE, "{name}, {ranks} ranks: times differ by {worst_time:.3e} Δt");
    assert!(worst_energy <= ENERGY_TOLERANCE, "{name}, {ranks} ranks: energies differ by {worst_energy:.3e}");
    assert!(worst_position <= POSITION_TOLERANCE, "{name}, {ranks} ranks: positions differ by {worst_position:.3e} l0");
}

/// A rank of the step's job: the run, with every particle counted across the ranks at every
/// step; rank 0 writes each step's time, energies and fluid count, then the final positions.
fn step_worker(case: &Case) {
    let mpi = Mpi::initialize().expect("MPI initialised once");
    let mut simulation = Simulation::<2>::new(case).unwrap();
    let total = simulation.particles.len();
    let mut run = Distributed::new(&mpi, &mut simulation).unwrap();
    let mut out = String::new();
    let mut line = |d: &cmps_core::analysis::diagnostics::Diagnostics| {
        out += &format!("{:?} {:?} {:?} {}\n", d.time, d.kinetic_energy, d.potential_energy, d.fluid_particles);
    };
    line(simulation.diagnostics());
    let mut counted = vec![0u64; total];
    while simulation.time() < case.time.end {
        run.step(&mpi, &mut simulation);
        let d = simulation.diagnostics().clone();
        line(&d);
        counted.fill(0);
        let (ids, owned) = run.ids();
        for (&id, _) in ids.iter().zip(owned).filter(|(_, o)| **o) {
            counted[id as usize] += 1;
        }
        let copies = mpi.sum(&counted);
        if let Some(id) = copies.iter().position(|&c| c > 1) {
            panic!("step {}: particle {id} is owned by {} ranks", d.step, copies[id]);
        }
        let present = copies.iter().filter(|&&c| c == 1).count();
        assert_eq!(present, total - d.removed_particles, "step {}: particles owned by some rank", d.step);
    }
    run.gather(&mpi, &mut simulation);
    if mpi.rank() == 0 {
        assert_eq!(simulation.particles.len(), total, "every particle gathered once");
        for x in &simulation.particles.position {
            out += &format!("{:?} {:?}\n", x[0], x[1]);
        }
        std::fs::write(std::env::var(RESULT).unwrap(), out).unwrap();
    }
}

/// How long the other ranks may take to be stopped after one panics: a rank waiting in a
/// collective for ever would take the job's whole timeout.
const ABORT_WITHIN: Duration = Duration::from_secs(60);

#[test]
fn a_panic_on_one_rank_ends_the_whole_job() {
    if std::env::var_os(WORKER).is_some() {
        let mpi = Mpi::initialize().expect("MPI initialised once");
        if mpi.rank() == 1 {
            panic!("a deliberate panic on rank 1");
        }
        // The other ranks wait in a collective that rank 1 never joins.
        mpi.sum(&[1]);
        return;
    }
    let (status, took) = job("a_panic_on_one_rank_ends_the_whole_job", 3);
    assert!(!status.success(), "the job reported success");
    assert!(took < ABORT_WITHIN, "the job took {took:?} to end after the panic");
}

/// Runs the test `name` of this binary as an MPI job of `ranks` ranks (oversubscribed on this
/// machine's cores); returns its exit status and how long it took.
fn job(name: &str, ranks: usize) -> (std::process::ExitStatus, Duration) {
    job_with(name, ranks, &[])
}

/// [`job`] with `env` set in the ranks' environment.
fn job_with(name: &str, ranks: usize, env: &[(&str, &str)]) -> (std::process::ExitStatus, Duration) {
    let mut job = Command::new("mpirun")
        // mpirun's own timeout ends the ranks too, where killing mpirun would leave them.
        .args(["--oversubscribe", "--timeout", &JOB_TIMEOUT.as_secs().to_string(), "-np", &ranks.to_string()])
        .arg(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture"])
        .env(WORKER, "1")
        .env("RAYON_NUM_THREADS", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .envs(env.iter().copied())
        .spawn()
        .expect("mpirun (Open MPI's openmpi-bin) on PATH");
    let start = Instant::now();
    loop {
        if let Some(status) = job.try_wait().unwrap() {
            return (status, start.elapsed());
        }
        if start.elapsed() > JOB_TIMEOUT + Duration::from_secs(30) {
            let _ = job.kill();
            panic!("the {ranks}-rank job of {name} hung");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A cloud with every field set to something particle-specific.
fn cloud<const D: usize>(n: usize, space: &Space<D>, seed: u64) -> Particles<D> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::<D>::default();
    for i in 0..n {
        let x = Vector::<D>::from_fn(|k, _| rng.random_range(space.min[k]..space.max[k]));
        let u = Vector::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        p.push(x, u, Kind::ALL[i % 3]);
        p.pressure[i] = rng.random_range(0.0..1e4);
        p.free_surface[i] = i % 5 == 0;
    }
    p
}

/// This rank's share of `all` as a file would hand it out: every `size`-th particle.
fn dealt<const D: usize>(all: &Particles<D>, mpi: &Mpi) -> Owned<D> {
    let mut mine = all.clone();
    let keep: Vec<bool> = (0..all.len()).map(|i| i % mpi.size() == mpi.rank()).collect();
    mine.retain(&keep);
    Owned::new(mine, (0..all.len() as u64).filter(|i| keep[*i as usize]).collect())
}

/// Sends the particles that left this rank's region to their owners.
fn migrate<const D: usize>(owned: &mut Owned<D>, decomposition: &Decomposition<D>, mpi: &Mpi) {
    let outgoing = owned.take_leaving(decomposition, mpi.rank());
    let incoming = mpi.exchange(&outgoing);
    owned.receive(&incoming);
}

/// Every particle is on exactly one rank, in that rank's region, with its fields.
fn check_ownership<const D: usize>(owned: &Owned<D>, decomposition: &Decomposition<D>, expected: &Particles<D>, mpi: &Mpi, when: &str) {
    let mut on_this_rank = vec![0u64; expected.len()];
    for (i, &id) in owned.id.iter().enumerate() {
        on_this_rank[id as usize] += 1;
        let x = owned.particles.position[i];
        assert_eq!(decomposition.owner(&x), mpi.rank(), "{when}: particle {id} outside rank {}'s region", mpi.rank());
        assert_eq!(x, expected.position[id as usize], "{when}: particle {id} at the wrong place");
        assert_eq!(owned.particles.velocity[i], expected.velocity[id as usize], "{when}: particle {id}'s velocity");
        assert_eq!(owned.particles.kind[i], expected.kind[id as usize]);
    }
    let copies = mpi.sum(&on_this_rank);
    if let Some(id) = copies.iter().position(|&c| c != 1) {
        panic!("{when}: particle {id} is on {} ranks", copies[id]);
    }
}

/// This rank's neighbour lists (by global id) and number densities, with the halo exchanged,
/// against the one-process brute force and sum.
fn check_halo<const D: usize>(owned: &Owned<D>, decomposition: &Decomposition<D>, all: &Particles<D>, space: &Space<D>, radius: f64, mpi: &Mpi) {
    let oracle = brute_force(&all.position, space, radius);
    let grid = CellGrid::build(&all.position, space, radius);
    let list = NeighbourList::build(&all.position, space, &grid, radius);
    let density = |p: &Particles<D>, list: &NeighbourList, i: usize| -> f64 {
        list.of(i).iter().map(|&j| w(space.displacement(&p.position[i], &p.position[j]).norm(), radius)).sum()
    };
    let incoming = mpi.exchange(&owned.halo_outgoing(decomposition, mpi.rank(), radius));
    let local = owned.with_halo(&incoming);
    let grid = CellGrid::build(&local.particles.position, space, radius);
    let local_list = NeighbourList::build(&local.particles.position, space, &grid, radius);
    for i in (0..local.id.len()).filter(|&i| local.owned[i]) {
        let global = local.id[i] as usize;
        let mut found: Vec<usize> = local_list.of(i).iter().map(|&j| local.id[j] as usize).collect();
        found.sort_unstable();
        assert_eq!(found, oracle[global], "rank {}: neighbours of particle {global}", mpi.rank());
        assert_eq!(
            density(&local.particles, &local_list, i).to_bits(),
            density(all, &list, global).to_bits(),
            "rank {}: number density of particle {global}",
            mpi.rank()
        );
    }
}

fn worker() {
    let mpi = Mpi::initialize().expect("MPI initialised once");

    // 3D, two periodic axes: the halo across the periodic boundaries.
    let space3 = Space::new(Vector::<3>::zeros(), Vector::<3>::new(0.8, 0.5, 0.4), [true, false, true]);
    let all3 = cloud(2500, &space3, 8);
    let mut owned3 = dealt(&all3, &mpi);
    let decomposition3 = mpi.balance(&space3, 0.093, &owned3.particles.position).unwrap();
    migrate(&mut owned3, &decomposition3, &mpi);
    check_ownership(&owned3, &decomposition3, &all3, &mpi, "3D, first migration");
    check_halo(&owned3, &decomposition3, &all3, &space3, 0.093, &mpi);

    // 2D, periodic along x: particles drift along x and jitter in y for 24 rounds, migrating
    // every round and rebalancing when the load drifts.
    let space = Space::new(Vector::<2>::new(-0.2, 0.0), Vector::<2>::new(1.0, 0.5), [true, false]);
    let radius = 0.062;
    let mut expected = cloud(3000, &space, 7);
    let mut owned = dealt(&expected, &mpi);
    let mut decomposition = mpi.balance(&space, radius, &owned.particles.position).unwrap();
    migrate(&mut owned, &decomposition, &mpi);
    check_ownership(&owned, &decomposition, &expected, &mpi, "2D, first migration");
    let mut rebalanced = 0;
    for round in 0..24 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + round);
        // Faster on the left half: the counts per rank drift.
        let shift: Vec<Vector<2>> =
            expected.position.iter().map(|x| Vector::<2>::new(if x[0] < 0.4 { 0.04 } else { 0.01 }, rng.random_range(-0.01..0.01))).collect();
        let move_to = |x: &mut Vector<2>, s: &Vector<2>| {
            *x += s;
            x[1] = x[1].clamp(0.0, 0.5);
            assert!(space.wrap(x));
        };
        for (x, &id) in owned.particles.position.iter_mut().zip(&owned.id) {
            move_to(x, &shift[id as usize]);
        }
        for (x, s) in expected.position.iter_mut().zip(&shift) {
            move_to(x, s);
        }
        migrate(&mut owned, &decomposition, &mpi);
        let mut counts = vec![0u64; mpi.size()];
        counts[mpi.rank()] = owned.id.len() as u64;
        let counts = mpi.sum(&counts);
        if Decomposition::<2>::imbalance(&counts) > REBALANCE_ABOVE {
            decomposition = mpi.balance(&space, radius, &owned.particles.position).unwrap();
            migrate(&mut owned, &decomposition, &mpi);
            rebalanced += 1;
        }
        check_ownership(&owned, &decomposition, &expected, &mpi, &format!("2D, round {round}"));
        if round % 8 == 7 {
            check_halo(&owned, &decomposition, &expected, &space, radius, &mpi);
        }
    }
    assert!(rebalanced > 0, "the drift was meant to unbalance the ranks");
    if mpi.rank() == 0 {
        println!("{} ranks: halo and migration match one process ({rebalanced} rebalances)", mpi.size());
    }
}
