//! The energy budget of diagnostics.csv (`energy_explicit`, `energy_collision`,
//! `energy_pressure`, `energy_removed`): each stage's change of the fluid's kinetic plus
//! potential energy, against the analytic energy of the stage where there is one, and against
//! the step's whole change of energy where there is not.

use cmps_core::setup::case::Case;
use cmps_core::analysis::diagnostics::mechanical_energy;
use cmps_core::model::particles::{Kind, Particles, Vector};
use cmps_core::scheme::Simulation;
use cmps_test_support::CaseToml;

/// Relative to the energies compared: the stages are differences of compensated sums, so only
/// round-off separates them from the analytic values.
const ROUND_OFF: f64 = 1e-9;
/// A wrapping step's pressure work is the squeezed drop's, a small part of the jump that
/// gravity along the periodic axis would give one wrapping particle (measured: 0.04).
const WRAP_JUMP_SHARE: f64 = 0.5;
/// Steps of the free fall and of the budget checks: enough for the thrown drop to compress and
/// to reach the domain's edge, few enough for a test.
const STEPS: usize = 60;

/// A case with one fluid box; its particles are replaced by each test.
fn case(overrides: &[(&str, &str)]) -> Case {
    let text = CaseToml::new(&[-1.0, -1.0], &[1.0, 1.0], 0.01, 1.0)
        .fluid_box(&[0.0, 0.0], &[0.02, 0.02])
        .set("time.dt_max", "1.0e-3")
        .to_string();
    let overrides: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Case::from_toml_str_with_overrides(&text, &overrides).expect("valid case")
}

fn with_particles(case: &Case, particles: &[([f64; 2], [f64; 2])]) -> Simulation<2> {
    let mut sim = Simulation::<2>::new(case).expect("simulation");
    let mut p = Particles::<2>::default();
    for (x, u) in particles {
        p.push(Vector::<2>::from(*x), Vector::<2>::from(*u), Kind::Fluid);
    }
    sim.particles = p;
    sim
}

/// A lone particle falls freely: no neighbour, no pressure. The predictor u* = uⁿ + gΔt,
/// r* = rⁿ + u*Δt changes ½m|u|² + m|g|y by −½ m|g|²Δt² in every step, exactly.
#[test]
fn free_fall_loses_half_m_g2_dt2_per_step_in_the_predictor() {
    let case = case(&[("fluid.gravity", "[0.0, -9.81]")]);
    let mut sim = with_particles(&case, &[([0.0, 0.0], [0.3, 0.0])]);
    let m = sim.mass();
    for _ in 0..STEPS {
        let row = sim.step().expect("step").clone();
        let expected = -0.5 * m * 9.81 * 9.81 * row.dt * row.dt;
        let b = row.energy_budget;
        assert!((b.explicit - expected).abs() <= ROUND_OFF * expected.abs(), "step {}: {} vs {expected}", row.step, b.explicit);
        assert_eq!((b.collision, b.pressure, b.removed), (0.0, 0.0, 0.0), "step {}", row.step);
    }
}

/// Two fluid particles closer than the collision distance meet head on at relative speed v.
/// The guard's impulse leaves them separating at e·v, so the pair loses its reduced mass's share
/// ½ (m/2) v² (1 − e²). Alone they are both on the free surface: no pressure.
#[test]
fn head_on_collision_loses_the_inelastic_share_of_the_relative_energy() {
    let restitution = 0.2;
    let case = case(&[
        ("fluid.gravity", "[0.0, 0.0]"),
        ("method.viscosity", "\"none\""),
        ("method.collision_distance", "0.5"),
        ("method.collision_restitution", &restitution.to_string()),
    ]);
    let (v, l0) = (0.4, 0.01);
    // 0.3 l0 apart, approaching at 2v: after the first predictor they are 0.3 l0 − 2vΔt = 0.22 l0.
    let mut sim = with_particles(&case, &[([0.0, 0.0], [v, 0.0]), ([0.3 * l0, 0.0], [-v, 0.0])]);
    let m = sim.mass();
    let b = sim.step().expect("step").energy_budget;
    let expected = -0.5 * (m / 2.0) * (2.0 * v) * (2.0 * v) * (1.0 - restitution * restitution);
    assert!((b.collision - expected).abs() <= ROUND_OFF * expected.abs(), "{} vs {expected}", b.collision);
    assert_eq!((b.explicit, b.pressure, b.removed), (0.0, 0.0, 0.0));
    let separating = sim.particles.velocity[1][0] - sim.particles.velocity[0][0];
    assert!((separating - restitution * 2.0 * v).abs() <= ROUND_OFF * v, "separating at {separating}");
}

/// A jittered drop, squeezed, thrown at the domain's right edge.
const THROWN_DROP: &str = r#"[{ shape = "circle", center = [0.05, 0.05], radius = 0.05, jitter = 0.3, jitter_seed = 1, velocity = [1.0, 1.0], velocity_gradient = [[-20.0, 0.0], [0.0, -20.0]] }]"#;

/// What a run of [`stages_add_up`] exercised.
struct Exercised {
    removed: f64,
    collision: f64,
    pressure: f64,
    wrapped: usize,
    /// Largest |energy_pressure| of a step in which particles wrapped, over the potential jump
    /// m g_x·(period) × (particles wrapped) that gravity along the periodic axis would give.
    pressure_over_jump: f64,
}

/// Every step the four stages must add up to the change of kinetic plus potential energy that
/// the step made, and the row's energies must be the particles'.
fn stages_add_up(case: &Case) -> Exercised {
    let mut sim = Simulation::<2>::new(case).expect("simulation");
    let (m, g) = (sim.mass(), sim.potential_gravity());
    let width = case.domain.max[0] - case.domain.min[0];
    let mut energy = mechanical_energy(&sim.particles, m, &g);
    let mut seen = Exercised { removed: 0.0, collision: 0.0, pressure: 0.0, wrapped: 0, pressure_over_jump: 0.0 };
    for _ in 0..STEPS {
        let before: Vec<f64> = sim.particles.position.iter().map(|x| x[0]).collect();
        let row = sim.step().expect("step").clone();
        let now = mechanical_energy(&sim.particles, m, &g);
        let b = row.energy_budget;
        let scale = b.values().iter().map(|x| x.abs()).sum::<f64>() + row.potential_energy.abs();
        assert!((row.kinetic_energy + row.potential_energy - now).abs() <= ROUND_OFF * scale, "step {}: the row's energies", row.step);
        assert!(
            (b.total() - (now - energy)).abs() <= ROUND_OFF * scale,
            "step {}: stages {:?} sum to {}, the energy changed by {}",
            row.step,
            b,
            b.total(),
            now - energy
        );
        if sim.particles.len() == before.len() {
            let wrapped = before.iter().zip(&sim.particles.position).filter(|(a, x)| (x[0] - **a).abs() > 0.5 * width).count();
            if wrapped > 0 {
                let jump = m * case.fluid.gravity[0].abs() * width * wrapped as f64;
                seen.pressure_over_jump = seen.pressure_over_jump.max(b.pressure.abs() / jump);
            }
            seen.wrapped += wrapped;
        }
        seen.removed += b.removed.abs();
        seen.collision += b.collision.abs();
        seen.pressure += b.pressure.abs();
        energy = now;
    }
    seen
}

/// The drop leaves through the side: the pressure works, the guard acts on the jittered pairs,
/// and particles are removed.
#[test]
fn the_stages_add_up_to_each_steps_change_of_energy() {
    let case = case(&[("fluid.gravity", "[0.0, -9.81]"), ("domain.max", "[0.11, 0.3]"), ("fluid.region", THROWN_DROP)]);
    let seen = stages_add_up(&case);
    assert!(seen.removed > 0.0 && seen.collision > 0.0 && seen.pressure > 0.0, "every stage must act");
}

/// Periodic in x with a body force along x (a driven channel's): particles wrap, and the
/// potential energy leaves that axis out, so the wraps change nothing and the stages still add up.
#[test]
fn the_stages_add_up_across_a_periodic_axis_along_the_body_force() {
    let case = case(&[
        ("fluid.gravity", "[5.0, -9.81]"),
        ("domain.max", "[0.11, 1.0]"),
        ("domain.periodic", r#"["x"]"#),
        ("fluid.region", THROWN_DROP),
    ]);
    let seen = stages_add_up(&case);
    assert!(seen.wrapped > 0 && seen.pressure > 0.0, "particles must wrap: {}", seen.wrapped);
    assert!(seen.pressure_over_jump < WRAP_JUMP_SHARE, "a wrap's potential jump in the pressure stage: {}", seen.pressure_over_jump);
}
