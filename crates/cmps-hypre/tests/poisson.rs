//! hypre's PCG with BoomerAMG on a Poisson system whose solution is known, on 1, 2 and 3 MPI
//! ranks (feature `hypre`; `bash scripts/test.sh` runs it where hypre and mpirun are installed).
//!
//! The system is the 5-point Laplacian on an m × m grid with Dirichlet boundaries (diagonal 4,
//! −1 to each grid neighbour), symmetric positive definite with smallest eigenvalue
//! λ_min = 8 sin²(π/(2(m + 1))). With b = A x* and a solve that stops at ‖b − Ax‖ ≤ tol‖b‖, the
//! error is bounded without any fit: ‖x − x*‖ ≤ ‖A⁻¹‖ ‖b − Ax‖ ≤ tol‖b‖/λ_min. The test starts
//! itself under `mpirun -np N`; each rank owns a contiguous block of rows.
#![cfg(feature = "hypre")]

use std::process::Command;
use std::time::{Duration, Instant};

use cmps_hypre::mpi::collective::SystemOperation;
use cmps_hypre::mpi::traits::*;
use cmps_hypre::{Options, Rows, mpi, solve};

const WORKER: &str = "CMPS_HYPRE_WORKER";
/// A job that has not finished by then is hung (it takes a second).
const JOB_TIMEOUT: Duration = Duration::from_secs(300);
/// Grid points per side.
const M: usize = 60;
/// The solve's relative tolerance: cmps's default.
const TOLERANCE: f64 = 1e-9;

#[test]
fn pcg_with_boomeramg_solves_a_known_poisson_system_on_one_two_and_three_ranks() {
    if std::env::var_os(WORKER).is_some() {
        return worker();
    }
    let exe = std::env::current_exe().unwrap();
    for ranks in [1, 2, 3] {
        let mut job = Command::new("mpirun")
            // mpirun's own timeout ends the ranks too, where killing mpirun would leave them.
            .args(["--oversubscribe", "--timeout", &JOB_TIMEOUT.as_secs().to_string(), "-np", &ranks.to_string()])
            .arg(&exe)
            .args(["--exact", "pcg_with_boomeramg_solves_a_known_poisson_system_on_one_two_and_three_ranks", "--nocapture"])
            .env(WORKER, "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .spawn()
            .expect("mpirun (Open MPI's openmpi-bin) on PATH");
        let start = Instant::now();
        let status = loop {
            if let Some(status) = job.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > JOB_TIMEOUT + Duration::from_secs(30) {
                let _ = job.kill();
                panic!("the {ranks}-rank job hung");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        assert!(status.success(), "the {ranks}-rank job failed: {status}");
    }
}

/// The known solution: smooth, with a rough part, so that no grid mode is missing.
fn exact(row: usize) -> f64 {
    let (i, j) = ((row % M) as f64, (row / M) as f64);
    (0.1 * i).sin() * (0.07 * j).cos() + 0.3 * (((row * 7919) % 101) as f64 / 101.0 - 0.5)
}

/// Row `row` of the Laplacian: (columns, values), columns increasing.
fn laplacian_row(row: usize) -> Vec<(usize, f64)> {
    let (i, j) = (row % M, row / M);
    let mut entries = Vec::new();
    if j > 0 {
        entries.push((row - M, -1.0));
    }
    if i > 0 {
        entries.push((row - 1, -1.0));
    }
    entries.push((row, 4.0));
    if i + 1 < M {
        entries.push((row + 1, -1.0));
    }
    if j + 1 < M {
        entries.push((row + M, -1.0));
    }
    entries
}

fn worker() {
    let universe = mpi::initialize().expect("MPI initialised once");
    let world = universe.world();
    // A failed assertion on one rank ends the job rather than leaving the others waiting.
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        report(info);
        mpi::topology::SimpleCommunicator::world().abort(1);
    }));
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    let total = M * M;
    let (first, end) = (rank * total / size, (rank + 1) * total / size);
    let (mut row_start, mut columns, mut values) = (vec![0], Vec::new(), Vec::new());
    for row in first..end {
        for (c, v) in laplacian_row(row) {
            columns.push(c);
            values.push(v);
        }
        row_start.push(columns.len());
    }
    let rows = Rows { first, row_start: &row_start, columns: &columns, values: &values };
    let b_of = |row: usize| laplacian_row(row).iter().map(|&(c, v)| v * exact(c)).sum::<f64>();
    let b: Vec<f64> = (first..end).map(b_of).collect();
    let norm_b = (0..total).map(|r| b_of(r).powi(2)).sum::<f64>().sqrt();
    let lambda_min = 8.0 * (std::f64::consts::PI / (2.0 * (M as f64 + 1.0))).sin().powi(2);
    let options = Options { tolerance: TOLERANCE, absolute_tolerance: 0.0, max_iterations: 500, strong_threshold: 0.25, aggressive_levels: 0 };

    let mut x = vec![0.0; end - first];
    let report = solve(&world, &rows, &b, &mut x, &options).expect("hypre solve");
    assert!(report.converged && report.relative_residual <= TOLERANCE, "{size} ranks: {report:?}");
    let local: f64 = x.iter().zip(first..end).map(|(x, r)| (x - exact(r)).powi(2)).sum();
    let mut error = 0.0f64;
    world.all_reduce_into(&local, &mut error, SystemOperation::sum());
    let error = error.sqrt();
    let bound = TOLERANCE * norm_b / lambda_min;
    assert!(error <= bound, "{size} ranks: ‖x − x*‖ = {error:e} above the bound tol‖b‖/λ_min = {bound:e}");
    if rank == 0 {
        println!("{size} ranks: {} iterations, residual {:.2e}, ‖x − x*‖ = {error:.2e} (bound {bound:.2e})", report.iterations, report.relative_residual);
    }

    // Started from the solution, nothing is left to do.
    let mut warm: Vec<f64> = (first..end).map(exact).collect();
    let report = solve(&world, &rows, &b, &mut warm, &options).expect("warm solve");
    assert!(report.converged && report.iterations <= 1, "{size} ranks, warm start at the solution: {report:?}");

    // Too few iterations: reported as not converged, not as an error.
    let mut x = vec![0.0; end - first];
    let report = solve(&world, &rows, &b, &mut x, &Options { max_iterations: 2, ..options }).expect("a short solve");
    assert!(!report.converged && report.iterations == 2, "{size} ranks, two iterations: {report:?}");
}
