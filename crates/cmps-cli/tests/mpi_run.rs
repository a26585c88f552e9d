//! `mpirun -np N cmps run` (feature `mpi`; `bash scripts/test.sh` runs it where Open MPI and
//! hypre are installed): the outputs of runs across ranks against the run on one process, on
//! the dam break interrupted on two ranks and resumed on three, the breaker case with its
//! wavemaker across ranks, and a solitary wave in a periodic channel, whose particles cross the
//! periodic boundary between ranks.
#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::Command;

use cmps_core::io::{read_csv, read_frame, read_times};
use cmps_test_support::cli::{temp_dir, workspace};
use cmps_test_support::cmps;

/// The relative difference of the kinetic and potential energies of diagnostics.csv at any
/// step, a run on ranks against one process. The runs differ only in the pressure solver
/// (hypre's BoomerAMG against cmps's own, both to the case's relative residual); measured
/// 1.5e-8 (dam break, 2 ranks then 3), 1.6e-7 (breaker, 2 ranks) and 1.9e-9 (periodic channel,
/// 3 ranks), with a margin of nineteen.
const ENERGY_TOLERANCE: f64 = 3e-6;
/// The difference of a row's or frame's time, in time steps. A run that stops at a checkpoint
/// (`--end`) ends on a step clipped by round-off (t = 0.1 s instead of 0.10000000000000007 s),
/// and Δt follows the largest speed, which the solvers give differently in the last digits.
/// Measured 5.3e-7 (dam break) and 0 (the breaker's and the channel's Δt stay at
/// `time.dt_max`), with a margin of nineteen.
const TIME_TOLERANCE: f64 = 1e-5;
/// The largest distance between a particle of the last frame on ranks and the same particle on
/// one process, in particle spacings: measured 1.8e-6 (dam break), 2.8e-6 (breaker) and 4.7e-8
/// (channel), with a margin of eighteen.
const POSITION_TOLERANCE: f64 = 5e-5;

/// `cmps run CASE --out OUT --quiet ARGS…` on `ranks` MPI ranks (oversubscribed on this
/// machine's cores), or on one process without mpirun.
fn cmps_run(ranks: usize, case: &str, out: &Path, args: &[&str]) {
    let case = workspace().join(case);
    let mut command = if ranks == 1 {
        cmps!()
    } else {
        let mut mpirun = Command::new("mpirun");
        mpirun.args(["--oversubscribe", "--timeout", "600", "-np", &ranks.to_string(), env!("CARGO_BIN_EXE_cmps")]);
        mpirun
    };
    command
        .arg("run")
        .arg(&case)
        .args(["--out", out.to_str().unwrap(), "--quiet"])
        .args(args)
        .env("RAYON_NUM_THREADS", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    let output = command.output().expect("mpirun (Open MPI's openmpi-bin) on PATH");
    assert!(output.status.success(), "{ranks} ranks, {args:?}: {}", String::from_utf8_lossy(&output.stderr));
}

/// The largest differences between two runs' outputs: energies (relative) over every
/// diagnostics row, particle positions (in spacings `l0`) in the last frame. The rows and the
/// frames must be as many, at the same steps; their times differ by the third, in time steps.
fn differences(expected: &Path, actual: &Path, l0: f64) -> (f64, f64, f64) {
    let (columns, rows) = read_csv(&expected.join("diagnostics.csv")).unwrap();
    let (other_columns, other_rows) = read_csv(&actual.join("diagnostics.csv")).unwrap();
    assert_eq!(columns, other_columns);
    assert_eq!(rows.len(), other_rows.len(), "diagnostics rows");
    let column = |name: &str| columns.iter().position(|c| c == name).unwrap();
    let (step, fluid) = (column("step"), column("fluid_particles"));
    let mut energy = 0.0f64;
    for (e, a) in rows.iter().zip(&other_rows) {
        assert_eq!((e[step], e[fluid]), (a[step], a[fluid]), "step and fluid particles");
        for name in ["kinetic_energy", "potential_energy"] {
            let k = column(name);
            energy = energy.max((a[k] - e[k]).abs() / e[k].abs().max(f64::MIN_POSITIVE));
        }
    }
    let frames = read_times(&expected.join("particles.vtkhdf")).unwrap();
    let other_frames = read_times(&actual.join("particles.vtkhdf")).unwrap();
    assert_eq!(frames.len(), other_frames.len(), "frames");
    let (t, other_t) = (column("time"), column("dt"));
    let dt = rows.iter().map(|r| r[other_t]).fold(0.0, f64::max);
    let mut time = 0.0f64;
    for (e, a) in rows.iter().map(|r| r[t]).zip(other_rows.iter().map(|r| r[t])).chain(frames.iter().copied().zip(other_frames.iter().copied())) {
        time = time.max((e - a).abs() / dt);
    }
    let last = frames.len() - 1;
    let e = read_frame(&expected.join("particles.vtkhdf"), last).unwrap();
    let a = read_frame(&actual.join("particles.vtkhdf"), last).unwrap();
    assert_eq!(e.position.len(), a.position.len(), "particles in the last frame");
    let position = e
        .position
        .iter()
        .zip(&a.position)
        .map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f64>().sqrt() / l0)
        .fold(0.0, f64::max);
    (energy, position, time)
}

/// Asserts that the run on ranks in `ranks` matches the run on one process in `alone` within
/// the tolerances, and prints by how much (`what`: which run).
fn assert_as_one_process(what: &str, alone: &Path, ranks: &Path, l0: f64) {
    let (energy, position, time) = differences(alone, ranks, l0);
    println!("{what}: energy {energy:.3e}, position {position:.3e} l0, time {time:.3e} Δt");
    assert!(time <= TIME_TOLERANCE, "{what}: times differ by {time:.3e} Δt");
    assert!(energy <= ENERGY_TOLERANCE, "{what}: energies differ by {energy:.3e}");
    assert!(position <= POSITION_TOLERANCE, "{what}: positions differ by {position:.3e} l0");
}

/// `case` run with `args` on one process and on `ranks` ranks, into `name`/alone and
/// `name`/ranks.
fn alone_and_on(ranks: usize, name: &str, case: &str, args: &[&str]) -> (PathBuf, PathBuf) {
    let dir = temp_dir(name);
    let (alone, on_ranks) = (dir.join("alone"), dir.join("ranks"));
    cmps_run(1, case, &alone, args);
    cmps_run(ranks, case, &on_ranks, args);
    (alone, on_ranks)
}

#[test]
fn a_dam_break_checkpointed_on_two_ranks_resumes_on_three_as_one_process_runs() {
    let dir = temp_dir("mpi_resume");
    let case = "cases/dam_break_2d.toml";
    let common = ["--set", "particles.spacing=0.01", "--set", "output.checkpoint_interval=0.1"];
    let alone = dir.join("alone");
    cmps_run(1, case, &alone, &[&common[..], &["--end", "0.3"]].concat());
    let ranks = dir.join("ranks");
    cmps_run(2, case, &ranks, &[&common[..], &["--end", "0.1"]].concat());
    cmps_run(3, case, &ranks, &[&common[..], &["--end", "0.3", "--resume"]].concat());
    assert_as_one_process("dam break, 2 ranks then 3", &alone, &ranks, 0.01);
}

#[test]
fn the_breaker_case_with_its_wavemaker_on_two_ranks_runs_as_on_one_process() {
    // At this coarse spacing the walls' dummy layers reach below the case's domain.
    let args = ["--set", "particles.spacing=0.03", "--set", "domain.min=[-0.6, -0.2]", "--end", "0.6"];
    let (alone, ranks) = alone_and_on(2, "mpi_breaker", "cases/solitary_plunging_030.toml", &args);
    assert_as_one_process("breaker, 2 ranks", &alone, &ranks, 0.03);
    let (columns, rows) = read_csv(&ranks.join("gauges.csv")).unwrap();
    let (expected_columns, expected_rows) = read_csv(&alone.join("gauges.csv")).unwrap();
    assert_eq!(columns, expected_columns, "gauges.csv of the run on ranks");
    assert_eq!(rows.len(), expected_rows.len(), "a gauge row per step");
}

#[test]
fn a_solitary_wave_in_a_periodic_channel_on_three_ranks_runs_as_on_one_process() {
    // At this coarse spacing the bed's dummy layers reach below the case's domain.
    let args = ["--set", "particles.spacing=0.04", "--set", "domain.min=[0.0, -0.2]", "--end", "0.5"];
    let (alone, ranks) = alone_and_on(3, "mpi_periodic", "cases/solitary_periodic.toml", &args);
    assert_as_one_process("periodic channel, 3 ranks", &alone, &ranks, 0.04);
}
