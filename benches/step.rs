//! One full time step of the dam break (cases/dam_break_2d.toml), MPS and CMPS, at two
//! resolutions (three more with `CMPS_BENCH_LARGE=1`), on one thread and on two. The side
//! file records the CG iterations of the steps taken.

mod common;

use cmps_core::step::Simulation;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// Steps before timing starts: past the cold first solves, the column collapsing.
const WARM_UP_STEPS: usize = 5;
const THREADS: [usize; 2] = [1, 2];
const METHODS: [&str; 2] = ["mps", "cmps"];
/// The preconditioner of the benched steps: the case-file default.
const PRECONDITIONER: &str = "ic0";

fn time_step(c: &mut Criterion) {
    for n in common::sizes() {
        for method in METHODS {
            let (mut simulation, warm_up_iterations): (Simulation<2>, f64) = common::warmed_up(n, method, PRECONDITIONER, WARM_UP_STEPS);
            let count = simulation.particles.len();
            let mut group = c.benchmark_group(format!("step_{method}"));
            group.throughput(Throughput::Elements(count as u64));
            let (mut steps, mut iterations) = (0usize, 0usize);
            for threads in THREADS {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
                group.bench_function(BenchmarkId::new(format!("t{threads}"), n), |b| {
                    b.iter(|| {
                        pool.install(|| {
                            let d = simulation.step().expect("step");
                            steps += 1;
                            iterations += d.cg_iterations;
                        })
                    })
                });
            }
            group.finish();
            common::write_meta(
                &format!("step_{method}_{n}"),
                &[
                    ("particles", count.to_string()),
                    ("fluid_particles", simulation.particles.fluid_count().to_string()),
                    ("steps", steps.to_string()),
                    ("cg_iterations_per_step", format!("{:.2}", iterations as f64 / steps.max(1) as f64)),
                    ("warm_up_cg_iterations_per_step", format!("{warm_up_iterations:.2}")),
                    ("simulated_time", format!("{:e}", simulation.time())),
                ],
            );
        }
    }
}

criterion_group! { name = benches; config = common::criterion(); targets = time_step }
criterion_main!(benches);
