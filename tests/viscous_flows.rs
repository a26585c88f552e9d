//! Viscous flows with analytic solutions (cases/poiseuille_2d.toml, cases/couette_2d.toml):
//! velocity profiles of body-force Poiseuille and impulsively started Couette flow between plates,
//! periodic in x, against their series solutions (validation.md), for both viscosity operators
//! (eq 4 and the strain-based eqs 27–30) at l0 = L/10 and L/20; and the closed periodic channel
//! itself: a seamless lattice, a fluid at rest stays at rest, a sliding plate only translates.
//!
//! Where the plates are: wall particles at the wall velocity impose no-slip not at the wall
//! surface but NO_SLIP_OFFSET·l0 behind it, so against the nominal plates the profiles carry a
//! first-order error (≈ 2·0.67·l0/L in u_max: 19 % for Poiseuille at L/10). The operators are
//! judged against the series for the plates where the discretisation puts them; the nominal error
//! is checked to be that first-order offset and nothing else (it halves with l0).

use cmps_core::setup::case::{Case, Region};
use cmps_core::scheme::operators::sbv::n0_sbv;
use cmps_core::model::particles::Kind;
use cmps_core::scheme::Simulation;
use cmps_core::model::weight::LatticeReference;

const POISEUILLE: &str = "cases/poiseuille_2d.toml";
const COUETTE: &str = "cases/couette_2d.toml";

/// Where no-slip acts, × l0 behind the wall surface. The steady Couette solution of either
/// operator summed over lattice rows (r_e = 3.1 l0, one wall and three dummy layers at the wall
/// velocity) is linear and reaches the wall velocity 0.66–0.69 l0 behind the surface for 10 to
/// 40 rows: the wall particles sit l0/2 behind it, and the dummies, which carry the wall velocity
/// instead of the flow's extension, pull the effective wall another 0.17 l0 back.
const NO_SLIP_OFFSET: f64 = 0.67;
/// Relative L2 error of u over all fluid particles, at every sample time, at l0 = L/20.
/// Measured 0.05–0.5 %; the margin covers the particle-scale pressure noise.
const PROFILE_TOLERANCE: f64 = 0.02;
/// The worst error at L/20 must be at most this fraction of the worst at L/10 (first order
/// would give ½; measured 0.22–0.34).
const CONVERGENCE_RATIO: f64 = 0.6;
/// Against the nominal plates, halving l0 must halve the error (a first-order wall offset):
/// measured ratios 0.49–0.54.
const NOMINAL_RATIO: (f64, f64) = (0.4, 0.6);
/// Largest |v| of a fluid particle relative to the largest exact u: what the pressure noise of a
/// closed channel does to the flow. Measured 0.2–0.3 %.
const CROSS_FLOW_TOLERANCE: f64 = 0.01;
/// Poiseuille: standard deviation of the fluid pressure relative to ρFL (the pressure a body
/// force F builds over the height). Measured 0.2 %.
const PRESSURE_UNIFORMITY: f64 = 0.01;
/// Sample times × L²/ν: the developing profile to nearly steady (the transient is 0.7 % at 0.5).
const SAMPLES: [f64; 4] = [0.05, 0.1, 0.2, 0.5];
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

/// The channel: its nominal height L (the fluid box) and kinematic viscosity.
fn channel(case: &Case) -> (f64, f64) {
    match &case.fluid.region[0] {
        Region::Box { min, max, .. } => (max[1] - min[1], case.fluid.kinematic_viscosity),
        other => panic!("expected a box region, got {other:?}"),
    }
}

/// The exact u(y, t) of a case with plates `offset` behind the nominal walls y = 0 and y = L,
/// for kinematic viscosity `nu`.
fn exact(path: &str, case: &Case, offset: f64, nu: f64) -> impl Fn(f64, f64) -> f64 {
    let (l, _) = channel(case);
    let force = case.fluid.gravity.first().copied().unwrap_or(0.0);
    let u0 = case.wall.iter().filter_map(|w| w.velocity.as_ref()).map(|v| v[0]).next().unwrap_or(0.0);
    let poiseuille_case = path == POISEUILLE;
    move |y, t| {
        if poiseuille_case {
            poiseuille(y + offset, t, force, nu, l + 2.0 * offset)
        } else {
            couette(y + offset, t, u0, nu, l + 2.0 * offset)
        }
    }
}

/// What one profile run measured.
#[derive(Default)]
struct ProfileRun {
    /// Per sample: (time [s], relative L2 error of u against each reference).
    errors: Vec<(f64, Vec<f64>)>,
    /// Largest |v| of a fluid particle relative to the largest exact u (first reference).
    cross_flow: f64,
    /// Largest standard deviation of the fluid pressure over the samples [Pa].
    pressure_spread: f64,
    surface_particles: usize,
    steps: u64,
    seconds: f64,
}

impl ProfileRun {
    /// The worst error against reference `r` over the samples.
    fn worst(&self, r: usize) -> f64 {
        self.errors.iter().map(|(_, e)| e[r]).fold(0.0, f64::max)
    }

    fn describe(&self, r: usize) -> String {
        self.errors.iter().map(|(t, e)| format!("t = {t:.2} s: {:.2} %", 100.0 * e[r])).collect::<Vec<_>>().join(", ")
    }
}

/// Runs `case` and compares u(y, t) of the fluid particles with each of `references` at the
/// sample times.
fn profile_run(case: &Case, references: &[&dyn Fn(f64, f64) -> f64]) -> ProfileRun {
    let (l, nu) = channel(case);
    let started = std::time::Instant::now();
    let mut sim = Simulation::<2>::new(case).expect("simulation");
    let n = sim.particles.len();
    let mut run = ProfileRun::default();
    for sample in SAMPLES {
        sim.run_until(sample * l * l / nu, |s| {
            assert_eq!(s.particles.len(), n, "no particle may leave a closed channel");
            run.surface_particles = run.surface_particles.max(s.diagnostics().surface_particles);
            Ok(())
        })
        .expect("run");
        let t = sim.time();
        let p = &sim.particles;
        let fluid: Vec<usize> = (0..n).filter(|&i| p.kind[i] == Kind::Fluid).collect();
        let errors = references
            .iter()
            .map(|exact| {
                let (mut err2, mut ref2) = (0.0, 0.0);
                for &i in &fluid {
                    let expected = exact(p.position[i][1], t);
                    err2 += (p.velocity[i][0] - expected).powi(2);
                    ref2 += expected.powi(2);
                }
                (err2 / ref2).sqrt()
            })
            .collect();
        run.errors.push((t, errors));
        let u_max = fluid.iter().map(|&i| references[0](p.position[i][1], t).abs()).fold(0.0, f64::max);
        let v_max = fluid.iter().map(|&i| p.velocity[i][1].abs()).fold(0.0, f64::max);
        run.cross_flow = run.cross_flow.max(v_max / u_max);
        let mean = fluid.iter().map(|&i| p.pressure[i]).sum::<f64>() / fluid.len() as f64;
        let spread = (fluid.iter().map(|&i| (p.pressure[i] - mean).powi(2)).sum::<f64>() / fluid.len() as f64).sqrt();
        run.pressure_spread = run.pressure_spread.max(spread);
    }
    run.steps = sim.step_count();
    run.seconds = started.elapsed().as_secs_f64();
    run
}

/// Both resolutions of one flow and one viscosity operator, against the series for the
/// effective plates (reference 0) and the nominal plates (reference 1).
fn validate(path: &str, viscosity: &str) {
    let base = load(path, &[]);
    let (l, nu) = channel(&base);
    let mut runs = Vec::new();
    for rows in [10.0, 20.0] {
        let l0 = l / rows;
        let case = load(path, &[("method.viscosity", format!("\"{viscosity}\"")), ("particles.spacing", l0.to_string())]);
        let effective = exact(path, &case, NO_SLIP_OFFSET * l0, nu);
        let nominal = exact(path, &case, 0.0, nu);
        let run = profile_run(&case, &[&effective, &nominal]);
        println!(
            "{path}, {viscosity}, l0 = L/{rows}: effective plates {} | nominal plates {} | |v|/u_max ≤ {:.2e}, pressure std ≤ {:.2e} Pa, {} steps in {:.1} s",
            run.describe(0),
            run.describe(1),
            run.cross_flow,
            run.pressure_spread,
            run.steps,
            run.seconds
        );
        assert_eq!(run.surface_particles, 0, "{path}, l0 = L/{rows}: a closed channel has no free surface");
        assert!(run.cross_flow < CROSS_FLOW_TOLERANCE, "{path}, {viscosity}, L/{rows}: |v|/u_max = {:.2e}, allowed {CROSS_FLOW_TOLERANCE}", run.cross_flow);
        if path == POISEUILLE {
            let scale = case.fluid.density * case.fluid.gravity[0] * l;
            assert!(run.pressure_spread < PRESSURE_UNIFORMITY * scale, "{path}, {viscosity}, L/{rows}: pressure std {:.3e} Pa, allowed {:.3e} Pa", run.pressure_spread, PRESSURE_UNIFORMITY * scale);
        }
        runs.push(run);
    }
    let (coarse, fine) = (&runs[0], &runs[1]);
    for (t, e) in &fine.errors {
        assert!(e[0] < PROFILE_TOLERANCE, "{path}, {viscosity}, L/20, t = {t:.3} s: relative L2 error {:.4}, allowed {PROFILE_TOLERANCE}", e[0]);
    }
    let ratio = fine.worst(0) / coarse.worst(0);
    assert!(ratio < CONVERGENCE_RATIO, "{path}, {viscosity}: worst error {:.4} at L/10, {:.4} at L/20 (ratio {ratio:.2}, must be < {CONVERGENCE_RATIO})", coarse.worst(0), fine.worst(0));
    let nominal = fine.worst(1) / coarse.worst(1);
    assert!(
        nominal > NOMINAL_RATIO.0 && nominal < NOMINAL_RATIO.1,
        "{path}, {viscosity}: against the nominal plates {:.4} at L/10, {:.4} at L/20 (ratio {nominal:.2}, expected first order in {NOMINAL_RATIO:?})",
        coarse.worst(1),
        fine.worst(1)
    );
}

#[test]
fn poiseuille_profiles_match_the_series_with_eq4_viscosity() {
    validate(POISEUILLE, "laplacian");
}

#[test]
fn poiseuille_profiles_match_the_series_with_strain_based_viscosity() {
    validate(POISEUILLE, "strain-based");
}

#[test]
fn couette_profiles_match_the_series_with_eq4_viscosity() {
    validate(COUETTE, "laplacian");
}

#[test]
fn couette_profiles_match_the_series_with_strain_based_viscosity() {
    validate(COUETTE, "strain-based");
}

/// The printed constant of eq 27 (Vⱼ = 1/n0) acts as a viscosity ν·n0_sbv/n0 = 0.75ν: it misses
/// the series for ν and follows the one for that smaller viscosity.
#[test]
fn paper_normalisation_gives_a_smaller_viscosity() {
    let base = load(POISEUILLE, &[]);
    let (l, nu) = channel(&base);
    let l0 = l / 20.0;
    let case = load(POISEUILLE, &[("method.viscosity", "\"strain-based\"".into()), ("method.strain_based_normalisation", "\"paper\"".into()), ("particles.spacing", l0.to_string())]);
    let r_e = case.method.radius_laplacian * l0;
    let nu_paper = nu * n0_sbv::<2>(l0, r_e) / LatticeReference::on_lattice::<2>(l0, r_e).n0;
    let for_nu = exact(POISEUILLE, &case, NO_SLIP_OFFSET * l0, nu);
    let for_nu_paper = exact(POISEUILLE, &case, NO_SLIP_OFFSET * l0, nu_paper);
    let run = profile_run(&case, &[&for_nu, &for_nu_paper]);
    println!("paper normalisation (ν_eff = {:.4} ν): against ν {} | against ν_eff {}", nu_paper / nu, run.describe(0), run.describe(1));
    /// Near the steady state, where u ∝ 1/ν, the profile for ν is missed by at least this
    /// (1/0.75 − 1 = 33 % when steady; measured 29 % at the last sample).
    const MISSED: f64 = 0.2;
    assert!(run.worst(1) < PROFILE_TOLERANCE, "paper form against the series for ν_eff = {nu_paper:.4e}: worst error {:.4}, allowed {PROFILE_TOLERANCE}", run.worst(1));
    let last = run.errors.last().map_or(0.0, |(_, e)| e[0]);
    assert!(last > MISSED, "paper form against the series for ν: {} — expected the last sample off by more than {MISSED}", run.describe(0));
}

/// Every fluid particle and every wall-layer particle of the periodic channel sees a full
/// lattice stencil, through the seam x = 0 ≡ period included.
#[test]
fn periodic_channel_lattice_has_full_number_density() {
    /// n − n0 relative to n0: both are sums of the same lattice weights, in another order.
    const ROUND_OFF: f64 = 1e-12;
    for path in [POISEUILLE, COUETTE] {
        let case = load(path, &[]);
        let sim = Simulation::<2>::new(&case).expect("simulation");
        let n0 = sim.references().number_density.n0;
        let (l, _) = channel(&case);
        let p = &sim.particles;
        let mut checked = 0;
        for i in 0..p.len() {
            let y = p.position[i][1];
            // Fluid rows, and the wall layers l0/2 behind the floor and the lid.
            let wall_layer = p.kind[i] == Kind::Wall && (y < 0.0 || y > l);
            if p.kind[i] == Kind::Fluid || wall_layer {
                let e = (p.number_density[i] - n0).abs() / n0;
                assert!(e < ROUND_OFF, "{path}: particle {i} ({:?}) at {:?} has n = {}, n0 = {n0}", p.kind[i], p.position[i].as_slice(), p.number_density[i]);
                checked += 1;
            }
        }
        let columns = ((case.domain.max[0] - case.domain.min[0]) / case.particles.spacing).round() as usize;
        let rows = (l / case.particles.spacing).round() as usize;
        assert_eq!(checked, columns * (rows + 2), "{path}: fluid and wall-layer particles");
    }
}

/// A closed periodic channel at rest, with no body force, stays at rest. Its pressure level is
/// fixed by the artificial compressibility c = ρα/Δt² (the MPS textbook's α = 0.45e-9 1/Pa,
/// the case default) or, with α = 0, by the textbook's doubled diagonal of a cluster that touches
/// no free surface; either way the PPE is regular and the pressure finite.
#[test]
fn closed_channel_at_rest_stays_at_rest() {
    /// Largest |u| [m/s] and displacement [m]: round-off in n* − n0 amplified by ρ/Δt² in the
    /// source, times Δt/ρ in the corrector.
    const AT_REST: f64 = 1e-12;
    for compressibility in ["0.45e-9", "0.0"] {
        let case = load(POISEUILLE, &[("fluid.gravity", "[0.0, 0.0]".into()), ("method.compressibility", compressibility.into()), ("particles.spacing", "0.01".into())]);
        let mut sim = Simulation::<2>::new(&case).expect("simulation");
        let start = sim.particles.position.clone();
        sim.run_until(0.05, |s| {
            assert_eq!(s.diagnostics().surface_particles, 0, "α = {compressibility}: no particle of a closed channel is on the free surface");
            Ok(())
        })
        .expect("run");
        let p = &sim.particles;
        let speed = p.velocity.iter().map(|u| u.norm()).fold(0.0, f64::max);
        let moved = (0..p.len()).map(|i| sim.space().displacement(&start[i], &p.position[i]).norm()).fold(0.0, f64::max);
        let pressure = p.pressure.iter().map(|x| x.abs()).fold(0.0, f64::max);
        println!("α = {compressibility}: after {} steps max |u| = {speed:.2e} m/s, max displacement {moved:.2e} m, max |p| = {pressure:.2e} Pa", sim.step_count());
        assert!(p.pressure.iter().all(|x| x.is_finite()), "α = {compressibility}: pressure not finite");
        assert!(speed < AT_REST && moved < AT_REST, "α = {compressibility}: max |u| = {speed:e} m/s, max displacement {moved:e} m, allowed {AT_REST}");
        assert!(p.free_surface.iter().all(|f| !f), "α = {compressibility}: free-surface particles in a closed channel");
    }
}

/// A plate with a prescribed velocity translates rigidly and wraps through the periodic seam:
/// the lid of the Couette case at 0.5 m/s crosses the 0.08 m period once in 0.2 s.
#[test]
fn moving_plate_translates_and_wraps() {
    /// Position error [m]: Δt-sized increments summed over the steps, and the wrap.
    const POSITION_ROUND_OFF: f64 = 1e-12;
    let speed = 0.5;
    let case = load(COUETTE, &[("wall.1.velocity", format!("[{speed}, 0.0]")), ("particles.spacing", "0.01".into())]);
    let (l, _) = channel(&case);
    let mut sim = Simulation::<2>::new(&case).expect("simulation");
    let start = sim.particles.clone();
    let end = 0.2;
    sim.run_until(end, |_| Ok(())).expect("run");
    let p = &sim.particles;
    assert_eq!(p.len(), start.len(), "particles lost");
    let period = case.domain.max[0] - case.domain.min[0];
    let (mut lid, mut floor) = (0, 0);
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid {
            continue;
        }
        let on_lid = start.position[i][1] > l;
        let shift = if on_lid { speed * sim.time() } else { 0.0 };
        let expected_x = (start.position[i][0] + shift).rem_euclid(period);
        let dx = (p.position[i][0] - expected_x).abs();
        let dx = dx.min(period - dx);
        assert!(dx < POSITION_ROUND_OFF && p.position[i][1] == start.position[i][1], "boundary particle {i}: at {:?}, expected ({expected_x}, {})", p.position[i].as_slice(), start.position[i][1]);
        assert_eq!(p.velocity[i], start.velocity[i], "boundary particle {i} changed velocity");
        if on_lid { lid += 1 } else { floor += 1 }
    }
    assert!(lid > 0 && floor > 0 && sim.time() * speed > period, "the lid ({lid} particles) must cross the period, the floor ({floor}) stays");
}
