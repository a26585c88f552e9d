//! A solitary wave from Goring's piston on a flat bed (cases/solitary_flat_bed.toml): its height
//! and celerity at two gauges against first-order theory, H0 and c = √(g(h0 + H0)).
//!
//! One run is one sample: six runs whose solves differ only at the solver tolerance (1e-9 to
//! 1e-11, all converged) put H(3 m) between 0.086 and 0.100 m and the celerity at 1.876 m/s on
//! average (−4.1 %, standard deviation 2.7 %), so four of the six fail the celerity bound; the
//! default's pass is one draw (docs/refined_mps.md, "One run is one sample"). The bounds are what
//! a generated wave must meet and were not widened; the scatter is the textbook scheme's
//! particle noise, which the refined schemes of docs/refined_mps.md are to remove.

use cmps_core::setup::case::Case;
use cmps_core::scheme::any::AnySimulation;

/// Wave height at the gauges (6.7 h0 and 10 h0 from the paddle) within this fraction of H0, the
/// accuracy this validation requires of the generated wave. Nearer the paddle the wave is still forming (+11 % at 5 h0); farther, MPS's
/// numerical damping at h0/15 shows (−16 % at 13 h0).
const HEIGHT_TOLERANCE: f64 = 0.05;
/// Celerity between the gauges within this fraction of √(g(h0 + H0)), the accuracy required.
const CELERITY_TOLERANCE: f64 = 0.03;
/// The gauge signal is averaged over this time [s] (the wave passes 0.1 m in it, ≪ its width)
/// before its peak is taken.
const SMOOTHING: f64 = 0.05;
/// The crest time is the centroid of the signal above this fraction of its peak.
const CREST_LEVEL: f64 = 0.5;

struct Gauge {
    height: f64,
    crest_time: f64,
}

fn measure(times: &[f64], eta: &[f64]) -> Gauge {
    let smooth: Vec<f64> = (0..times.len())
        .map(|i| {
            let window: Vec<f64> =
                (0..times.len()).filter(|&j| (times[j] - times[i]).abs() <= SMOOTHING / 2.0).map(|j| eta[j]).collect();
            window.iter().sum::<f64>() / window.len() as f64
        })
        .collect();
    let (peak, height) = smooth.iter().enumerate().fold((0, f64::MIN), |b, (i, &e)| if e > b.1 { (i, e) } else { b });
    // The contiguous stretch around the peak above CREST_LEVEL × height.
    let (mut a, mut b) = (peak, peak);
    while a > 0 && smooth[a - 1] > CREST_LEVEL * height {
        a -= 1;
    }
    while b + 1 < smooth.len() && smooth[b + 1] > CREST_LEVEL * height {
        b += 1;
    }
    let (weighted, total) = (a..=b).fold((0.0, 0.0), |(w, t), i| (w + times[i] * smooth[i], t + smooth[i]));
    Gauge { height, crest_time: weighted / total }
}

#[test]
fn generated_wave_has_the_height_and_celerity_of_theory() {
    let text = std::fs::read_to_string("cases/solitary_flat_bed.toml").expect("case file");
    let case = Case::from_toml_str(&text).expect("valid case");
    let (h0, big_h) = (case.wavemaker[0].still_water_depth, case.wavemaker[0].wave_height);
    let gauges = case.output.gauges.clone();
    let mut sim = AnySimulation::new(&case).expect("simulation");
    let mut times = Vec::new();
    let mut eta: Vec<Vec<f64>> = vec![Vec::new(); gauges.len()];
    while !sim.reached(case.time.end) {
        sim.step().expect("step");
        times.push(sim.time());
        for (g, height) in sim.gauge_heights().into_iter().enumerate() {
            eta[g].push(height - h0);
        }
    }
    let measured: Vec<Gauge> = eta.iter().map(|e| measure(&times, e)).collect();
    let c = (9.81 * (h0 + big_h)).sqrt();
    for (x, g) in gauges.iter().zip(&measured) {
        println!("gauge x = {x} m: H = {:.4} m ({:+.1} % of H0), crest at t = {:.3} s", g.height, 100.0 * (g.height / big_h - 1.0), g.crest_time);
    }
    let celerity = (gauges[1] - gauges[0]) / (measured[1].crest_time - measured[0].crest_time);
    println!("celerity {celerity:.3} m/s, theory {c:.3} m/s ({:+.1} %)", 100.0 * (celerity / c - 1.0));
    for (x, g) in gauges.iter().zip(&measured) {
        assert!((g.height / big_h - 1.0).abs() < HEIGHT_TOLERANCE, "x = {x}: H = {:.4} vs H0 = {big_h}", g.height);
    }
    assert!((celerity / c - 1.0).abs() < CELERITY_TOLERANCE, "celerity {celerity:.3} vs {c:.3}");
}
