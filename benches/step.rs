//! One full time step of the dam break (cases/dam_break_2d.toml), MPS and CMPS, at two
//! resolutions (two more with `CMPS_BENCH_LARGE=1`), and of the 3D dam break of SPHERIC Test 2
//! (cases/spheric2_dam_break_3d.toml) at 10⁵ particles (and 10⁶), on one thread and on two.
//! The side file records the CG iterations of the steps taken. Set-up and warm-up are not
//! timed.

mod common;

use std::time::{Duration, Instant};

use cmps_core::scheme::Simulation;
use cmps_core::setup::case::Case;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// Steps before timing starts: past the cold first solves, the column collapsing.
const WARM_UP_STEPS: usize = 5;
/// Steps timed from one state before the bench starts again from a fresh warmed-up one: every
/// timed step is one of steps 6–15 of the collapse, whatever the number of iterations
/// criterion asks for, so MPS and CMPS and both thread counts time the same stretch of flow.
const STEPS_PER_STATE: usize = 10;
const THREADS: [usize; 2] = [1, 2];
/// Steps timed by hand per thread count above [`common::CRITERION_MAX_PARTICLES`].
const SINGLE_STEPS: usize = 2;
const METHODS: [&str; 2] = ["mps", "cmps"];
/// The preconditioner of the benched steps: the case-file default.
const PRECONDITIONER: &str = "amg";

fn time_step(c: &mut Criterion) {
    for n in common::sizes() {
        for method in METHODS {
            if !common::by_criterion(n) && method != "mps" {
                continue; // minutes per step at 10⁶: MPS stands for both there
            }
            bench_scene::<2>(c, "step", n, method, &common::dam_break(n, method, PRECONDITIONER));
        }
    }
    for n in common::sizes_3d() {
        for method in METHODS {
            if !common::by_criterion(n) && method != "mps" {
                continue;
            }
            bench_scene::<3>(c, "step3d", n, method, &common::spheric2(n, method, PRECONDITIONER));
        }
    }
}

/// Times the steps of `case` (a scene at about `n` particles with pressure gradient `method`)
/// on each thread count as group `<group>_<method>`, and writes the side file
/// `<group>_<method>_<n>`.
fn bench_scene<const D: usize>(c: &mut Criterion, group: &str, n: usize, method: &str, case: &Case) {
    let (mut simulation, warm_up_iterations): (Simulation<D>, f64) = common::warmed_up(case, WARM_UP_STEPS);
    let count = simulation.particles.len();
    let name = format!("{group}_{method}");
    let mut group = c.benchmark_group(&name);
    group.throughput(Throughput::Elements(count as u64));
    let (mut steps, mut iterations) = (0usize, 0usize);
    let mut single = Vec::new();
    for threads in THREADS {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
        if !common::by_criterion(n) {
            // Seconds per step: time a few steps by hand.
            let started = Instant::now();
            for _ in 0..SINGLE_STEPS {
                pool.install(|| iterations += simulation.step().expect("step").cg_iterations);
                steps += 1;
            }
            let seconds = started.elapsed().as_secs_f64() / SINGLE_STEPS as f64;
            single.push((leak(format!("single_seconds_t{threads}")), format!("{seconds:e}")));
            continue;
        }
        group.bench_function(BenchmarkId::new(format!("t{threads}"), n), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    if simulation.step_count() >= (WARM_UP_STEPS + STEPS_PER_STATE) as u64 {
                        simulation = common::warmed_up(case, WARM_UP_STEPS).0;
                    }
                    let started = Instant::now();
                    let d = pool.install(|| simulation.step().expect("step").clone());
                    total += started.elapsed();
                    steps += 1;
                    iterations += d.cg_iterations;
                }
                total
            })
        });
    }
    group.finish();
    let mut meta = vec![
        ("particles", count.to_string()),
        ("fluid_particles", simulation.particles.fluid_count().to_string()),
        ("spacing", format!("{:e}", case.particles.spacing)),
        ("steps", steps.to_string()),
        ("cg_iterations_per_step", format!("{:.2}", iterations as f64 / steps.max(1) as f64)),
        ("warm_up_cg_iterations_per_step", format!("{warm_up_iterations:.2}")),
        ("simulated_time", format!("{:e}", simulation.time())),
    ];
    meta.extend(single);
    common::write_meta(&format!("{name}_{n}"), &meta);
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

criterion_group! { name = benches; config = common::criterion(); targets = time_step }
criterion_main!(benches);
