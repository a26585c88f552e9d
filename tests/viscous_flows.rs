//! Viscous flows with analytic solutions (cases/poiseuille_2d.toml, cases/couette_2d.toml):
//! velocity profiles of body-force Poiseuille and impulsively started Couette flow between plates,
//! periodic in x, against their series solutions, for both viscosity operators (eq 4 and the
//! strain-based eqs 27–30); and the closed periodic channel itself (seamless lattice, a fluid at
//! rest stays at rest, a sliding plate just translates).

use cmps_core::case::Case;
use cmps_core::particles::Kind;
use cmps_core::step::Simulation;

const POISEUILLE: &str = "cases/poiseuille_2d.toml";
const COUETTE: &str = "cases/couette_2d.toml";

/// Series terms are summed until they fall below this fraction of the leading amplitude.
const SERIES_CUTOFF: f64 = 1e-12;

/// Body-force Poiseuille flow from rest between y = 0 and y = L (validation.md):
/// u = (F/2ν) y(L − y) − Σ_{n odd} (4FL²/(νπ³n³)) sin(nπy/L) exp(−n²π²νt/L²).
fn poiseuille(y: f64, t: f64, force: f64, nu: f64, l: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut u = force / (2.0 * nu) * y * (l - y);
    let lead = 4.0 * force * l * l / (nu * pi.powi(3));
    for n in (1..).step_by(2) {
        let n = n as f64;
        let term = lead / n.powi(3) * (-(n * pi / l).powi(2) * nu * t).exp();
        u -= term * (n * pi * y / l).sin();
        if term < SERIES_CUTOFF * lead {
            break;
        }
    }
    u
}

/// Impulsively started Couette flow, lid y = L at U0 (validation.md):
/// u = U0 y/L + Σ_{n≥1} (2U0/(nπ)) (−1)ⁿ sin(nπy/L) exp(−n²π²νt/L²).
fn couette(y: f64, t: f64, u0: f64, nu: f64, l: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut u = u0 * y / l;
    let lead = 2.0 * u0 / pi;
    for n in 1.. {
        let m = n as f64;
        let term = lead / m * (-(m * pi / l).powi(2) * nu * t).exp();
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        u += sign * term * (m * pi * y / l).sin();
        if term < SERIES_CUTOFF * lead {
            break;
        }
    }
    u
}

fn load(path: &str, overrides: &[(&str, String)]) -> Case {
    let text = std::fs::read_to_string(path).expect("case file");
    let overrides: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    Case::from_toml_str_with_overrides(&text, &overrides).expect("valid case")
}

/// The channel height L: the fluid box of the case.
fn channel_height(case: &Case) -> f64 {
    match &case.fluid.region[0] {
        cmps_core::case::Region::Box { min, max, .. } => max[1] - min[1],
        other => panic!("expected a box region, got {other:?}"),
    }
}

/// What one profile run measured.
struct ProfileRun {
    /// (time [s], relative L2 error of u over all fluid particles) at each sample.
    errors: Vec<(f64, f64)>,
    /// Largest |v| of a fluid particle over the samples, relative to the largest exact u.
    cross_flow: f64,
    /// Largest standard deviation of the fluid pressure over the samples [Pa].
    pressure_spread: f64,
    surface_particles: usize,
    steps: u64,
    seconds: f64,
}

/// Runs a case and compares u(y, t) with `exact` at the times `samples` (× L²/ν).
fn profile_run(path: &str, overrides: &[(&str, String)], exact: &dyn Fn(f64, f64) -> f64, samples: &[f64]) -> ProfileRun {
    let case = load(path, overrides);
    let l = channel_height(&case);
    let nu = case.fluid.kinematic_viscosity;
    let started = std::time::Instant::now();
    let mut sim = Simulation::<2>::new(&case).expect("simulation");
    let n = sim.particles.len();
    let mut run = ProfileRun { errors: Vec::new(), cross_flow: 0.0, pressure_spread: 0.0, surface_particles: 0, steps: 0, seconds: 0.0 };
    for &sample in samples {
        sim.run_until(sample * l * l / nu, |s| {
            assert_eq!(s.particles.len(), n, "no particle may leave a closed channel");
            run.surface_particles = run.surface_particles.max(s.diagnostics().surface_particles);
            Ok(())
        })
        .expect("run");
        let t = sim.time();
        let p = &sim.particles;
        let fluid: Vec<usize> = (0..n).filter(|&i| p.kind[i] == Kind::Fluid).collect();
        let (mut err2, mut ref2, mut u_max, mut v_max) = (0.0, 0.0, 0.0f64, 0.0f64);
        for &i in &fluid {
            let expected = exact(p.position[i][1], t);
            err2 += (p.velocity[i][0] - expected).powi(2);
            ref2 += expected.powi(2);
            u_max = u_max.max(expected.abs());
            v_max = v_max.max(p.velocity[i][1].abs());
        }
        run.errors.push((t, (err2 / ref2).sqrt()));
        run.cross_flow = run.cross_flow.max(v_max / u_max);
        let mean = fluid.iter().map(|&i| p.pressure[i]).sum::<f64>() / fluid.len() as f64;
        let spread = (fluid.iter().map(|&i| (p.pressure[i] - mean).powi(2)).sum::<f64>() / fluid.len() as f64).sqrt();
        run.pressure_spread = run.pressure_spread.max(spread);
    }
    run.steps = sim.step_count();
    run.seconds = started.elapsed().as_secs_f64();
    run
}

fn report(name: &str, run: &ProfileRun) {
    let errors: Vec<String> = run.errors.iter().map(|(t, e)| format!("t = {t:.3} s: {:.2} %", 100.0 * e)).collect();
    println!(
        "{name}: {} | |v|/u_max ≤ {:.2e}, pressure std ≤ {:.3e} Pa, surface ≤ {}, {} steps in {:.1} s",
        errors.join(", "),
        run.cross_flow,
        run.pressure_spread,
        run.surface_particles,
        run.steps,
        run.seconds
    );
}

#[test]
fn explore() {
    let samples = [0.05, 0.1, 0.2, 0.5];
    let only = std::env::var("ONLY").unwrap_or_default();
    for path in [POISEUILLE, COUETTE] {
        if !path.contains(only.as_str()) { continue; }
        for viscosity in ["laplacian", "strain-based"] {
            for spacing in std::env::var("SPACINGS").unwrap_or("0.01,0.005".into()).split(',').map(|v| v.parse::<f64>().unwrap()) {
                let case = load(path, &[]);
                let (nu, l) = (case.fluid.kinematic_viscosity, channel_height(&case));
                let force = case.fluid.gravity[0];
                let u0 = case.wall.iter().filter_map(|w| w.velocity.as_ref()).map(|v| v[0]).next().unwrap_or(0.0);
                let shift = std::env::var("SHIFT").map(|v| v.parse::<f64>().unwrap()).unwrap_or(0.0) * spacing;
                let exact = move |y: f64, t: f64| if path == POISEUILLE { poiseuille(y + shift, t, force, nu, l + 2.0 * shift) } else { couette(y + shift, t, u0, nu, l + 2.0 * shift) };
                let run = profile_run(path, &[("method.viscosity", format!("\"{viscosity}\"")), ("particles.spacing", spacing.to_string())], &exact, &samples);
                report(&format!("{path} {viscosity} l0 = {spacing}"), &run);
            }
        }
    }
}
