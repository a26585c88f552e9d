//! Determinism: a short dam break gives the same bits on one thread and on two, for MPS and
//! CMPS and every preconditioner. Every parallel stage computes each particle's (or each
//! matrix row's) value from its inputs in a fixed order, and reductions over particles are
//! sequential, so nothing depends on how rayon splits the work.

use cmps_core::setup::case::Case;
use cmps_core::analysis::diagnostics::Diagnostics;
use cmps_core::scheme::Simulation;

/// Spacing of the run (L/18, as the CI dam break): ≈ 1 900 particles.
const SPACING: f64 = 0.008;
/// Steps compared: past the cold first solves and into the collapse.
const STEPS: usize = 40;

/// Diagnostics of every step (wall time zeroed) and the bits of the final state, run on a
/// pool of `threads` threads.
fn run(threads: usize, method: &str, preconditioner: &str) -> (Vec<Diagnostics>, Vec<u64>) {
    let text = std::fs::read_to_string("cases/dam_break_2d.toml").expect("case file");
    let overrides = [
        ("particles.spacing".to_string(), SPACING.to_string()),
        ("method.pressure_gradient".to_string(), format!("\"{method}\"")),
        ("solver.preconditioner".to_string(), format!("\"{preconditioner}\"")),
    ];
    let case = Case::from_toml_str_with_overrides(&text, &overrides).expect("valid case");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    pool.install(|| {
        let mut simulation = Simulation::<2>::new(&case).expect("simulation");
        let mut rows = Vec::new();
        for _ in 0..STEPS {
            let mut d = simulation.step().expect("step").clone();
            d.wall_seconds = 0.0;
            rows.push(d);
        }
        let p = &simulation.particles;
        let state = p
            .position
            .iter()
            .chain(&p.velocity)
            .flat_map(|v| v.iter().copied())
            .chain(p.pressure.iter().copied())
            .map(f64::to_bits)
            .collect();
        (rows, state)
    })
}

/// Bit patterns of every number of a row (so −0 ≠ +0 and NaN = NaN).
fn bits(d: &Diagnostics) -> Vec<u64> {
    d.values().iter().map(|v| v.to_bits()).collect()
}

#[test]
fn dam_break_is_bitwise_the_same_on_one_and_two_threads() {
    for method in ["mps", "cmps"] {
        for preconditioner in ["jacobi", "ic0", "amg", "none"] {
            let (rows_1, state_1) = run(1, method, preconditioner);
            let (rows_2, state_2) = run(2, method, preconditioner);
            for (a, b) in rows_1.iter().zip(&rows_2) {
                assert_eq!(bits(a), bits(b), "{method}/{preconditioner}: step {} differs:\n 1 thread:  {a:?}\n 2 threads: {b:?}", a.step);
            }
            let differing = state_1.iter().zip(&state_2).filter(|(a, b)| a != b).count();
            assert_eq!(differing, 0, "{method}/{preconditioner}: {differing} of {} state values differ after {STEPS} steps", state_1.len());
            println!("{method}/{preconditioner}: {STEPS} steps bitwise equal, {} CG iterations in the last", rows_1[STEPS - 1].cg_iterations);
        }
    }
}
