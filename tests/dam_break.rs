//! Dam break (cases/dam_break_2d.toml, Koshizuka & Oka 1996 geometry): the surge front
//! Z = x/L against T = t √(2g/L), compared with the experiment of Koshizuka et al. (1995) and
//! with Martin & Moyce (1952) (same scaling), data in tests/data/ with their sources.

use cmps_core::case::Case;
use cmps_core::diagnostics::surge_front;
use cmps_core::step::Simulation;

/// RMS error in Z allowed over the data's range. Simulated fronts (MPS here, as in SPH codes)
/// lead both experiments by 0.2–0.5 L once the surge is established, at L/18 and at L/36 alike
/// (so it is not resolution): the experiments' gate opening is not modelled. A broken solver
/// (front stuck, or running at the Ritter speed 2√(gH)) is off by more than 1 L.
/// Measured 0.298 L (MPS vs Koshizuka, worst of the four at L/18; 0.328 at L/36): × 1.2, rounded up.
const FRONT_RMS_TOLERANCE: f64 = 0.36;
/// Spacing of the CI run (L/18); `CMPS_DAM_BREAK_SPACING` overrides it for a finer check.
const CI_SPACING: f64 = 0.008;
/// The front is the largest x of fluid particles within this many spacings of the floor.
const FRONT_HEIGHT: f64 = 2.0;

/// (T, Z) pairs of a data file with `#` comment lines and a header.
fn read_data(path: &str) -> Vec<(f64, f64)> {
    std::fs::read_to_string(path)
        .expect("data file")
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter_map(|l| {
            let mut it = l.split(',').map(|x| x.trim().parse::<f64>());
            Some((it.next()?.ok()?, it.next()?.ok()?))
        })
        .collect()
}

/// Simulated front history (T, Z) for the case at spacing `l0`.
fn front_history(l0: f64, method: &str, end: f64) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string("cases/dam_break_2d.toml").expect("case file");
    let overrides = [
        ("particles.spacing".to_string(), l0.to_string()),
        ("time.end".to_string(), end.to_string()),
        ("method.pressure_gradient".to_string(), format!("\"{method}\"")),
    ];
    let case = Case::from_toml_str_with_overrides(&text, &overrides).expect("valid case");
    let big_l: f64 = 0.146;
    let g: f64 = 9.81;
    let mut sim = Simulation::<2>::new(&case).expect("simulation");
    let mut history = vec![(0.0, 1.0)];
    while sim.time() < end * (1.0 - 1e-12) {
        sim.step().expect("step");
        if let Some(x) = surge_front(&sim.particles, 0.0, FRONT_HEIGHT * l0) {
            // The front particle's centre is half a spacing inside the water's edge.
            history.push((sim.time() * (2.0 * g / big_l).sqrt(), (x + 0.5 * l0) / big_l));
        }
    }
    history
}

fn interpolate(history: &[(f64, f64)], t: f64) -> f64 {
    let k = history.partition_point(|(ht, _)| *ht < t).clamp(1, history.len() - 1);
    let ((t0, z0), (t1, z1)) = (history[k - 1], history[k]);
    z0 + (z1 - z0) * (t - t0) / (t1 - t0)
}

fn rms_error(history: &[(f64, f64)], data: &[(f64, f64)]) -> f64 {
    let last = history.last().map(|h| h.0).unwrap_or(0.0);
    let used: Vec<&(f64, f64)> = data.iter().filter(|(t, _)| *t <= last).collect();
    assert!(used.len() >= 5, "the run does not cover the data");
    (used.iter().map(|(t, z)| (interpolate(history, *t) - z).powi(2)).sum::<f64>() / used.len() as f64).sqrt()
}

#[test]
fn surge_front_follows_the_experiments() {
    let koshizuka = read_data("tests/data/koshizuka_1995_dam_break_front.csv");
    let martin_moyce = read_data("tests/data/martin_moyce_1952_surge_front.csv");
    for method in ["mps", "cmps"] {
        let l0 = std::env::var("CMPS_DAM_BREAK_SPACING").ok().and_then(|v| v.parse().ok()).unwrap_or(CI_SPACING);
        let history = front_history(l0, method, 0.3);
        let rms_k = rms_error(&history, &koshizuka);
        let rms_m = rms_error(&history, &martin_moyce);
        println!("{method}: front RMS error vs Koshizuka 1995: {rms_k:.3} L; vs Martin & Moyce 1952: {rms_m:.3} a");
        for (t, z) in &koshizuka {
            println!("  T = {t:.3}: Z = {:.3} (experiment {z:.3})", interpolate(&history, *t));
        }
        assert!(rms_k < FRONT_RMS_TOLERANCE, "{method}: RMS {rms_k:.3} vs Koshizuka exceeds {FRONT_RMS_TOLERANCE}");
        assert!(rms_m < FRONT_RMS_TOLERANCE, "{method}: RMS {rms_m:.3} vs Martin & Moyce exceeds {FRONT_RMS_TOLERANCE}");
    }
}
