//! The bed must not brake the flow along it: a solitary wave running round a channel periodic
//! along x (cases/solitary_periodic.toml) keeps the fluid's horizontal momentum, because nothing
//! but the bed acts on the fluid along x and a frictionless bed acts only along its normal.
//!
//! With the wall pairs along r_ij (`wall_repulsion = "radial"`, the textbook), CMPS's repulsion
//! 2pᵢ makes the bed's particle lattice an egg crate and the bed takes up the wave's momentum;
//! with the repulsion along the bed's normal (`"normal"`, `operators/wall_normal.rs`) the
//! momentum stays, since CMPS's pairs between fluid particles cancel exactly.

use cmps_core::scheme::any::AnySimulation;
use cmps_core::setup::case::Case;

/// The run: 1 s, in which the crest travels about 6 h0, at h0/l0 = 12.
const END: f64 = 1.0;
const SPACING: &str = "0.025";
/// The share of the horizontal momentum that may change with normal wall repulsion: at
/// h0/l0 = 15 it changed by at most 0.3 % over 4 s (docs/refined_mps.md); in this run by
/// 0.74 %, and the bound leaves a margin of a third for the noise of a coarse run.
const NORMAL_TOLERANCE: f64 = 0.01;
/// With radial wall pairs CMPS loses more than this share of its momentum in the same run (it
/// lost 20.6 %): the effect the normal repulsion removes, so that the test shows it.
const RADIAL_LOSS: f64 = 0.1;

/// The horizontal momentum at the end over that at the start.
fn momentum_kept(wall_repulsion: &str) -> f64 {
    let text = std::fs::read_to_string("cases/solitary_periodic.toml").expect("case file");
    let overrides = [
        ("particles.spacing", SPACING.to_string()),
        ("method.pressure_gradient", "\"cmps\"".to_string()),
        ("method.wall_repulsion", format!("\"{wall_repulsion}\"")),
        ("time.end", END.to_string()),
    ];
    let overrides: Vec<(String, String)> = overrides.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let case = Case::from_toml_str_with_overrides(&text, &overrides).expect("valid case");
    let mut sim = AnySimulation::new(&case).expect("simulation");
    sim.step().expect("step");
    let start = sim.diagnostics().momentum[0];
    while !sim.reached(END) {
        sim.step().expect("step");
    }
    let end = sim.diagnostics().momentum[0];
    println!("CMPS, wall_repulsion = {wall_repulsion}: momentum {start:.3} → {end:.3} kg m/s per m ({:+.2} %)", 100.0 * (end / start - 1.0));
    end / start
}

#[test]
fn a_frictionless_bed_keeps_the_momentum_of_a_wave_running_along_it() {
    let normal = momentum_kept("normal");
    let radial = momentum_kept("radial");
    assert!((normal - 1.0).abs() < NORMAL_TOLERANCE, "normal wall repulsion: the momentum changed by {:+.2} %", 100.0 * (normal - 1.0));
    assert!(1.0 - radial > RADIAL_LOSS, "radial wall pairs kept {:.1} % of the momentum: the egg crate this test guards against is gone", 100.0 * radial);
}
