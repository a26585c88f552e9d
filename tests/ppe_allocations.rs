//! The pressure solve allocates nothing once its buffers have grown: assembly, IC(0) or Jacobi
//! set-up and CG reuse the solver's storage, so the time-step loop does not allocate once warm.
//! Counted with a global allocator that counts calls; the neighbour search is checked too.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use cmps_core::setup::case::{Case, Preconditioner};
use cmps_core::model::neighbour::{CellGrid, NeighbourList};
use cmps_core::scheme::operators::{self, Stencil};
use cmps_core::model::particles::Kind;
use cmps_core::scheme::ppe::{Ppe, PressureSolver, SolveParams};
use cmps_core::scheme::Simulation;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Rounds measured after the warm-up; the fewest allocations of them must be zero.
const STEADY_ROUNDS: usize = 3;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    f();
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

#[test]
fn pressure_solve_and_neighbour_search_reuse_their_storage() {
    assert!(allocations_in(|| drop(std::hint::black_box(vec![0u8; 16]))) >= 1, "the counting allocator counts");
    let text = std::fs::read_to_string("cases/dam_break_2d.toml").expect("case file");
    let case = Case::from_toml_str_with_overrides(&text, &[("particles.spacing".into(), "0.008".into())]).expect("case");
    let mut simulation = Simulation::<2>::new(&case).expect("simulation");
    for _ in 0..5 {
        simulation.step().expect("step");
    }
    let p = &simulation.particles;
    let space = simulation.space();
    let references = simulation.references();
    let cutoff = case.largest_radius();
    let mut grid = CellGrid::build(&p.position, space, cutoff);
    let mut neighbours = NeighbourList::build(&p.position, space, &grid, cutoff);
    let free_surface: Vec<bool> = (0..p.len()).map(|i| p.kind[i] != Kind::Dummy && p.free_surface[i]).collect();
    let source: Vec<f64> = p.number_density.iter().map(|n| 1e6 * (n - references.number_density.n0)).collect();
    let mut pressure = p.pressure.clone();
    let mut solver = PressureSolver::default();
    let mut n_star = vec![0.0; p.len()];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
        pool.install(|| {
            for preconditioner in [Preconditioner::Ic0, Preconditioner::Amg, Preconditioner::Jacobi, Preconditioner::None] {
                let params = SolveParams { tolerance: 1e-9, absolute_tolerance: 0.0, max_iterations: 5000, preconditioner };
                let mut round = || {
                    grid.rebuild(&p.position, space, cutoff);
                    neighbours.rebuild(&p.position, space, &grid, cutoff);
                    let stencil = Stencil { position: &p.position, kind: &p.kind, neighbours: &neighbours, space, owned: None };
                    operators::number_density(&stencil, references.number_density.r_e, &mut n_star);
                    pressure.copy_from_slice(&p.pressure);
                    let report = solver.solve(&Ppe { stencil: &stencil, free_surface: &free_surface, source: &source, laplacian: &cmps_core::model::weight::LaplacianWeight::standard::<2>(&references.laplacian), compressibility_term: 1.0 }, &params, &mut pressure);
                    assert!(report.converged, "{report:?}");
                };
                round(); // grows the buffers
                // A worker thread of a fresh pool may allocate its thread-local state the first
                // time it steals work, in any round: the steady state is the fewest of a few.
                let count = (0..STEADY_ROUNDS).map(|_| allocations_in(&mut round)).min().unwrap_or(0);
                assert_eq!(count, 0, "{threads} thread(s), {preconditioner:?}: {count} allocations in a repeated neighbour search and solve");
            }
        });
    }
}
