//! Neighbour search on the dam break: the cell grid (counting sort), the CSR neighbour lists
//! through it, and the O(N²) brute-force oracle at small N for comparison.

mod common;

use std::hint::black_box;

use cmps_core::model::neighbour::{brute_force, CellGrid, NeighbourList};
use cmps_core::scheme::Simulation;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// Warm-up steps before positions are taken: the column has started to collapse.
const WARM_UP_STEPS: usize = 3;
/// Sizes at which brute force is also timed (it is O(N²)).
const BRUTE_FORCE_SIZES: [usize; 2] = [1_000, 4_000];

fn positions(n: usize) -> (Simulation<2>, f64) {
    let (simulation, _) = common::warmed_up::<2>(&common::dam_break(n, "mps", "amg"), WARM_UP_STEPS);
    let cutoff = simulation.case().largest_radius();
    (simulation, cutoff)
}

fn neighbour_search(c: &mut Criterion) {
    for n in common::sizes() {
        let (simulation, cutoff) = positions(n);
        let x = &simulation.particles.position;
        let space = simulation.space();
        let count = x.len();
        let mut grid = CellGrid::build(x, space, cutoff);
        let mut list = NeighbourList::build(x, space, &grid, cutoff);
        common::write_meta(
            &format!("neighbour_{n}"),
            &[("particles", count.to_string()), ("pairs", list.pair_count().to_string()), ("cutoff", format!("{cutoff:e}"))],
        );
        let mut group = c.benchmark_group("neighbour");
        group.throughput(Throughput::Elements(count as u64));
        group.bench_function(BenchmarkId::new("grid", n), |b| b.iter(|| grid.rebuild(black_box(x), space, cutoff)));
        group.bench_function(BenchmarkId::new("list", n), |b| b.iter(|| list.rebuild(black_box(x), space, &grid, cutoff)));
        group.bench_function(BenchmarkId::new("grid_and_list", n), |b| {
            b.iter(|| {
                grid.rebuild(black_box(x), space, cutoff);
                list.rebuild(x, space, &grid, cutoff);
            })
        });
        group.finish();
    }
    let brute_force_sizes: &[usize] = if common::test_mode() { &BRUTE_FORCE_SIZES[..1] } else { &BRUTE_FORCE_SIZES };
    for &n in brute_force_sizes {
        let (simulation, cutoff) = positions(n);
        let x = &simulation.particles.position;
        let space = simulation.space();
        let mut grid = CellGrid::build(x, space, cutoff);
        let mut list = NeighbourList::build(x, space, &grid, cutoff);
        let mut group = c.benchmark_group("neighbour_small");
        group.throughput(Throughput::Elements(x.len() as u64));
        group.bench_function(BenchmarkId::new("brute_force", n), |b| b.iter(|| brute_force(black_box(x), space, cutoff)));
        group.bench_function(BenchmarkId::new("grid_and_list", n), |b| {
            b.iter(|| {
                grid.rebuild(black_box(x), space, cutoff);
                list.rebuild(x, space, &grid, cutoff);
            })
        });
        group.finish();
    }
}

criterion_group! { name = benches; config = common::criterion(); targets = neighbour_search }
criterion_main!(benches);
