//! The pressure solve on the dam break: matrix assembly, the sparse matrix-vector product, and
//! one CG solve from zero (cold) and from the previous step's pressure (warm), per
//! preconditioner; and, as the "before", the first version's assemble-and-solve with Jacobi
//! ([`baseline`]). The side file records unknowns, non-zeros and CG iterations.

mod baseline;
mod common;

use std::hint::black_box;
use std::time::Instant;

use cmps_core::setup::case::Preconditioner;
use cmps_core::model::neighbour::{CellGrid, NeighbourList};
use cmps_core::scheme::operators::mps::StandardSourceParameters;
use cmps_core::scheme::operators::{self, PpeSource, SourceInput, StandardSource, Stencil};
use cmps_core::model::particles::Kind;
use cmps_core::scheme::ppe::{PressureSolver, SolveParams};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// Warm-up steps: the collapse under way, so the warm start is a real previous pressure.
const WARM_UP_STEPS: usize = 5;
const PRECONDITIONERS: [(&str, Preconditioner); 3] = [("jacobi", Preconditioner::Jacobi), ("ic0", Preconditioner::Ic0), ("amg", Preconditioner::Amg)];

fn pressure_solve(c: &mut Criterion) {
    // hypre runs on MPI: a one-process job here (no mpirun needed), finalised at the end.
    #[cfg(feature = "hypre")]
    let _universe = mpi::initialize().expect("MPI initialised once");
    for n in common::sizes() {
        let (simulation, _) = common::warmed_up::<2>(&common::dam_break(n, "mps", "amg"), WARM_UP_STEPS);
        let case = simulation.case().clone();
        let p = &simulation.particles;
        let space = simulation.space();
        let references = simulation.references();
        let cutoff = case.largest_radius();
        // The PPE of the current positions, as stages 5–8 of a step build it.
        let grid = CellGrid::build(&p.position, space, cutoff);
        let neighbours = NeighbourList::build(&p.position, space, &grid, cutoff);
        let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &neighbours, space, owned: None };
        let mut n_star = vec![0.0; p.len()];
        operators::number_density(&stencil, references.number_density.r_e, &mut n_star);
        let n0 = references.number_density.n0;
        let free_surface: Vec<bool> =
            (0..p.len()).map(|i| p.kind[i] != Kind::Dummy && n_star[i] < case.method.surface_threshold * n0).collect();
        let dt = simulation.diagnostics().dt;
        let mut source = vec![0.0; p.len()];
        let mut standard = StandardSource { relaxation: StandardSourceParameters::default().source_relaxation, n0, density: case.fluid.density };
        standard.source(&SourceInput { stencil: &stencil, n_star: &n_star, velocity: &p.velocity, dt }, &mut source);
        let compressibility_term = case.fluid.density * case.method.compressibility / (dt * dt);
        let mut solver = PressureSolver::default();
        let assembly = solver.assemble(&stencil, &free_surface, &cmps_core::model::weight::LaplacianWeight::standard::<2>(&references.laplacian), compressibility_term);
        let count = p.len();
        let mut meta = vec![
            ("particles", count.to_string()),
            ("unknowns", assembly.unknowns.to_string()),
            ("nonzeros", assembly.nonzeros.to_string()),
        ];

        let mut group = c.benchmark_group("pressure");
        group.throughput(Throughput::Elements(count as u64));
        group.bench_function(BenchmarkId::new("assemble", n), |b| {
            b.iter(|| solver.assemble(black_box(&stencil), &free_surface, &cmps_core::model::weight::LaplacianWeight::standard::<2>(&references.laplacian), compressibility_term))
        });
        let x: Vec<f64> = (0..assembly.unknowns).map(|r| 1.0 + (r % 7) as f64).collect();
        let mut y = vec![0.0; assembly.unknowns];
        group.bench_function(BenchmarkId::new("spmv", n), |b| b.iter(|| solver.matrix().multiply(black_box(&x), &mut y)));
        let mut pressure = vec![0.0; count];
        for (name, preconditioner) in PRECONDITIONERS {
            let params = SolveParams {
                tolerance: case.solver.tolerance,
                absolute_tolerance: case.solver.absolute_tolerance,
                max_iterations: case.solver.max_iterations,
                preconditioner,
            };
            for (start, initial) in [("cold", None), ("warm", Some(&p.pressure))] {
                let reset = |pressure: &mut Vec<f64>| match initial {
                    Some(previous) => pressure.copy_from_slice(previous),
                    None => pressure.fill(0.0),
                };
                reset(&mut pressure);
                let started = Instant::now();
                let report = solver.solve_assembled(&source, &params, &mut pressure);
                let seconds = started.elapsed().as_secs_f64();
                assert!(report.converged, "{name} {start}: {report:?}");
                meta.push((leak(format!("iterations_{name}_{start}")), report.iterations.to_string()));
                meta.push((leak(format!("single_seconds_{name}_{start}")), format!("{seconds:e}")));
                if !common::by_criterion(n) {
                    continue;
                }
                group.bench_function(BenchmarkId::new(format!("solve_{start}_{name}"), n), |b| {
                    b.iter(|| {
                        reset(&mut pressure);
                        solver.solve_assembled(black_box(&source), &params, &mut pressure)
                    })
                });
            }
        }
        #[cfg(feature = "hypre")]
        hypre::solves(&mut group, &mut meta, &solver, &source, &p.pressure, &case, n);
        // The first version: assembly and Jacobi-CG in one, every step.
        for (start, initial) in [("cold", None), ("warm", Some(&p.pressure))] {
            let reset = |pressure: &mut Vec<f64>| match initial {
                Some(previous) => pressure.copy_from_slice(previous),
                None => pressure.fill(0.0),
            };
            let solve = |pressure: &mut Vec<f64>| {
                baseline::solve_v0(&stencil, &free_surface, &source, &references.laplacian, compressibility_term, case.solver.tolerance, case.solver.max_iterations, pressure)
            };
            reset(&mut pressure);
            let started = Instant::now();
            let iterations = solve(&mut pressure);
            meta.push((leak(format!("iterations_v0_{start}")), iterations.to_string()));
            meta.push((leak(format!("single_seconds_v0_{start}")), format!("{:e}", started.elapsed().as_secs_f64())));
            if common::by_criterion(n) {
                group.bench_function(BenchmarkId::new(format!("v0_assemble_and_solve_{start}_jacobi"), n), |b| {
                    b.iter(|| {
                        reset(&mut pressure);
                        solve(&mut pressure)
                    })
                });
            }
        }
        group.finish();
        common::write_meta(&format!("pressure_{n}"), &meta);
    }
}

/// The same system on hypre's PCG with BoomerAMG (`--features hypre`), cold and warm: each solve
/// copies the matrix into hypre's IJ form and sets the hierarchy up, as ours factors its own.
#[cfg(feature = "hypre")]
mod hypre {
    use super::*;
    use criterion::measurement::WallTime;
    use criterion::BenchmarkGroup;

    pub fn solves(
        group: &mut BenchmarkGroup<'_, WallTime>,
        meta: &mut Vec<(&'static str, String)>,
        solver: &PressureSolver,
        source: &[f64],
        previous: &[f64],
        case: &cmps_core::setup::case::Case,
        n: usize,
    ) {
        let world = mpi::topology::SimpleCommunicator::world();
        let all = solver.numbered_rows(|_| true, |i| solver.particle_of().partition_point(|&k| k < i));
        let rows = cmps_hypre::Rows { first: 0, row_start: &all.row_start, columns: &all.columns, values: &all.values };
        let particle_of = solver.particle_of();
        let b: Vec<f64> = particle_of.iter().map(|&i| source[i]).collect();
        let options = cmps_hypre::Options {
            tolerance: case.solver.tolerance,
            absolute_tolerance: case.solver.absolute_tolerance,
            max_iterations: case.solver.max_iterations,
            strong_threshold: 0.25,
            // As the distributed step sets it (cmps-core, parallel::distributed::AGGRESSIVE_LEVELS).
            aggressive_levels: 1,
        };
        for (start, initial) in [("cold", None), ("warm", Some(previous))] {
            let reset = |x: &mut Vec<f64>| match initial {
                Some(previous) => *x = particle_of.iter().map(|&i| previous[i]).collect(),
                None => *x = vec![0.0; particle_of.len()],
            };
            let mut x = Vec::new();
            reset(&mut x);
            let started = Instant::now();
            let report = cmps_hypre::solve(&world, &rows, &b, &mut x, &options).expect("hypre solve");
            let seconds = started.elapsed().as_secs_f64();
            assert!(report.converged, "hypre {start}: {report:?}");
            meta.push((leak(format!("iterations_hypre_{start}")), report.iterations.to_string()));
            meta.push((leak(format!("single_seconds_hypre_{start}")), format!("{seconds:e}")));
            if !common::by_criterion(n) {
                continue;
            }
            group.bench_function(BenchmarkId::new(format!("solve_{start}_hypre"), n), |bencher| {
                bencher.iter(|| {
                    reset(&mut x);
                    cmps_hypre::solve(&world, &rows, black_box(&b), &mut x, &options).expect("hypre solve")
                })
            });
        }
    }
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

criterion_group! { name = benches; config = common::criterion(); targets = pressure_solve }
criterion_main!(benches);
