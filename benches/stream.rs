//! The machine's memory bandwidth, measured as STREAM's triad a = b + s·c (McCalpin 1995,
//! "Memory bandwidth and machine balance", IEEE TCCA Newsletter) on arrays far larger than the
//! caches, on one thread and on all of rayon's: the yardstick of the SpMV and neighbour-search
//! throughputs in `scripts/bench_table.py`.

mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rayon::prelude::*;

/// Elements per array: 3 × 128 MiB, well past any last-level cache.
const LEN: usize = 1 << 24;
/// Bytes STREAM counts per triad element: read b and c, write a (write-allocate not counted).
const BYTES_PER_ELEMENT: u64 = 3 * 8;
/// Elements per rayon task: large blocks, so the loop streams.
const CHUNK: usize = 1 << 16;

fn triad(c: &mut Criterion) {
    // As a test (`cargo test --all-targets`), a short array: only check that it runs.
    let len = if common::test_mode() { 1 << 12 } else { LEN };
    let b: Vec<f64> = (0..len).map(|i| i as f64).collect();
    let d: Vec<f64> = (0..len).map(|i| 0.5 * i as f64).collect();
    let mut a = vec![0.0; len];
    let s = 3.0;
    let mut group = c.benchmark_group("stream");
    group.throughput(Throughput::Bytes(BYTES_PER_ELEMENT * len as u64));
    group.bench_function(BenchmarkId::new("triad", "t1"), |bench| {
        bench.iter(|| {
            for ((a, b), d) in a.iter_mut().zip(&b).zip(&d) {
                *a = b + s * d;
            }
            black_box(&a);
        })
    });
    group.bench_function(BenchmarkId::new("triad", "all"), |bench| {
        bench.iter(|| {
            a.par_chunks_mut(CHUNK).zip(b.par_chunks(CHUNK)).zip(d.par_chunks(CHUNK)).for_each(|((a, b), d)| {
                for ((a, b), d) in a.iter_mut().zip(b).zip(d) {
                    *a = b + s * d;
                }
            });
            black_box(&a);
        })
    });
    group.finish();
    common::write_meta("stream", &[("elements", len.to_string()), ("bytes_per_element", BYTES_PER_ELEMENT.to_string()), ("threads", rayon::current_num_threads().to_string())]);
}

criterion_group! { name = benches; config = common::criterion(); targets = triad }
criterion_main!(benches);
