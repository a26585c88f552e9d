//! Shared set-up of the criterion benches: the dam break of `cases/dam_break_2d.toml` (2D) and
//! of `cases/spheric2_dam_break_3d.toml` (3D) at a spacing chosen for a particle count, the
//! bench sizes, and the side files (JSON) that `scripts/bench_table.py` reads next to
//! criterion's estimates.

#![allow(dead_code)]

use std::path::PathBuf;
use std::time::Duration;

use cmps_core::setup::case::Case;
use cmps_core::scheme::Simulation;
use criterion::Criterion;

/// Fluid area of the dam-break column, 0.146 m × 0.292 m [m²].
const COLUMN_AREA: f64 = 0.146 * 0.292;
/// Length of the dam-break wall polyline (0.5 + 0.584 + 0.5 m) times its 1 wall + 3 dummy
/// layers [m]: wall and dummy particles ≈ this / l0.
const WALL_LAYERS_LENGTH: f64 = (0.5 + 0.584 + 0.5) * 4.0;

/// Particle count when the bench binary runs as a test (`cargo test --all-targets` runs each
/// bench once, without `--bench`): small, so the test suite only checks that the benches work.
const TEST_MODE_SIZE: usize = 2_000;

/// Spacing and largest time step of cases/dam_break_2d.toml [m, s].
const CASE_SPACING: f64 = 0.004;
const CASE_DT_MAX: f64 = 1.0e-3;

/// Particle counts of the default run; `CMPS_BENCH_LARGE=1` adds 10⁶ (and 3·10⁵ before it).
pub fn sizes() -> Vec<usize> {
    if test_mode() {
        return vec![TEST_MODE_SIZE];
    }
    let mut sizes = vec![10_000, 100_000];
    if large() {
        sizes.extend([300_000, 1_000_000]);
    }
    sizes
}

/// Particle count of the 3D scene in test mode: the case's walls keep their four layers inside
/// its domain at spacings up to 0.05 m, about 3·10⁴ particles.
const TEST_MODE_SIZE_3D: usize = 30_000;

/// Particle counts of the 3D scene: 10⁵, and 10⁶ with `CMPS_BENCH_LARGE=1`.
pub fn sizes_3d() -> Vec<usize> {
    if test_mode() {
        return vec![TEST_MODE_SIZE_3D];
    }
    let mut sizes = vec![100_000];
    if large() {
        sizes.push(1_000_000);
    }
    sizes
}

/// Whether criterion runs this binary as a test (it benchmarks only when given `--bench`).
pub fn test_mode() -> bool {
    !std::env::args().any(|a| a == "--bench")
}

/// Above this many particles a CG solve or a time step takes seconds to tens of seconds, and
/// criterion's ten samples would take too long: the benches time such sizes once by hand
/// (`single_*` entries of the side file) instead.
pub const CRITERION_MAX_PARTICLES: usize = 150_000;

/// Whether size `n` is timed by criterion (else once, by hand).
pub fn by_criterion(n: usize) -> bool {
    n <= CRITERION_MAX_PARTICLES
}

pub fn large() -> bool {
    std::env::var("CMPS_BENCH_LARGE").is_ok_and(|v| v == "1")
}

/// Criterion settings that keep a default `cargo bench` to a few minutes on two cores.
pub fn criterion() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .without_plots()
}

/// The spacing l0 that gives about `n` particles (fluid + wall + dummy) in the dam break:
/// the positive root of A/l0² + L/l0 = n.
pub fn spacing_for(n: usize) -> f64 {
    let n = n as f64;
    let u = (-WALL_LAYERS_LENGTH + (WALL_LAYERS_LENGTH * WALL_LAYERS_LENGTH + 4.0 * COLUMN_AREA * n).sqrt()) / (2.0 * COLUMN_AREA);
    1.0 / u
}

/// The dam-break case with about `n` particles, the given pressure gradient ("mps" | "cmps")
/// and preconditioner, and an end time far away (a bench steps as long as it likes).
pub fn dam_break(n: usize, method: &str, preconditioner: &str) -> Case {
    let text = case_text("dam_break_2d");
    let l0 = spacing_for(n);
    let overrides = [
        ("particles.spacing".to_string(), format!("{l0:e}")),
        // Δt_max in the case file's ratio to l0 (1 ms at 4 mm): with 1 ms at l0 ≤ 2.4 mm CMPS
        // blows up within 20 steps (at 0.7 mm within 5), with any preconditioner.
        ("time.dt_max".to_string(), format!("{:e}", CASE_DT_MAX * l0 / CASE_SPACING)),
        ("time.end".to_string(), "100.0".to_string()),
        ("method.pressure_gradient".to_string(), format!("\"{method}\"")),
        ("solver.preconditioner".to_string(), format!("\"{preconditioner}\"")),
    ];
    Case::from_toml_str_with_overrides(&text, &overrides).expect("valid dam-break case")
}

/// SPHERIC Test 2 (cases/spheric2_dam_break_3d.toml) with about `n` particles (fluid, wall and
/// dummy: the walls are most of them at coarse spacings), the given pressure gradient and
/// preconditioner, the case's own time-step control and an end time far away.
pub fn spheric2(n: usize, method: &str, preconditioner: &str) -> Case {
    let text = case_text("spheric2_dam_break_3d");
    let with = |l0: f64| {
        let overrides = [
            ("particles.spacing".to_string(), format!("{l0:e}")),
            ("time.end".to_string(), "100.0".to_string()),
            ("method.pressure_gradient".to_string(), format!("\"{method}\"")),
            ("solver.preconditioner".to_string(), format!("\"{preconditioner}\"")),
        ];
        Case::from_toml_str_with_overrides(&text, &overrides).expect("valid SPHERIC case")
    };
    // The count falls monotonically with the spacing: bisect on the case's own estimate.
    let (mut fine, mut coarse) = (SPHERIC_FINEST, SPHERIC_COARSEST);
    for _ in 0..SPACING_BISECTIONS {
        let mid = 0.5 * (fine + coarse);
        if with(mid).estimate_size().particles > n as f64 {
            fine = mid;
        } else {
            coarse = mid;
        }
    }
    with(0.5 * (fine + coarse))
}

/// Bracket of the SPHERIC scene's spacing [m]: about 1.6·10⁶ particles at the finer end (a
/// finer one the case's memory check may refuse), and at the coarser the largest spacing whose
/// wall layers stay inside the case's domain.
const SPHERIC_FINEST: f64 = 0.009;
const SPHERIC_COARSEST: f64 = 0.05;
/// Halvings of the bracket: the spacing to 0.05 m / 2¹⁶, the count to well under 0.1 %.
const SPACING_BISECTIONS: usize = 16;

fn case_text(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("cases/{name}.toml"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A simulation of `case` after `steps` steps (the collapse under way, warm pressures), with
/// the mean CG iterations of those steps.
pub fn warmed_up<const D: usize>(case: &Case, steps: usize) -> (Simulation<D>, f64) {
    let mut simulation = Simulation::<D>::new(case).expect("simulation");
    let mut iterations = 0;
    for _ in 0..steps {
        iterations += simulation.step().expect("warm-up step").cg_iterations;
    }
    (simulation, iterations as f64 / steps.max(1) as f64)
}

/// Where the side files go: `<target>/criterion/cmps-meta/` (criterion's own output is
/// `<target>/criterion/<group>/<bench>/new/estimates.json`).
pub fn meta_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target"));
    let dir = target.join("criterion").join("cmps-meta");
    std::fs::create_dir_all(&dir).expect("criterion output directory");
    dir
}

/// Writes `{"key": value, ...}` (numbers or pre-quoted strings) as `<meta_dir>/<name>.json`.
/// Nothing is written in test mode, so a test run leaves a bench run's files alone.
pub fn write_meta(name: &str, fields: &[(&str, String)]) {
    if test_mode() {
        return;
    }
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("  \"{k}\": {v}")).collect();
    let text = format!("{{\n{}\n}}\n", body.join(",\n"));
    std::fs::write(meta_dir().join(format!("{name}.json")), text).expect("bench side file");
}
