//! The stress suite: water that falls, runs or is thrown onto walls and onto water, with both
//! pressure gradients and every viscosity. Each scene must run to its end with no fluid particle
//! faster than [`SPEED_MULTIPLE`] × its fastest free-fall speed, and with no pressure stage adding
//! more than [`ENERGY_GAIN_SHARE`] of ½MU² (M the fluid's mass, U that free-fall speed).
//!
//! Regression of a 1.5 m column dropped 2.5 cm onto the floor, which exploded with CMPS
//! (10⁶ m/s three steps after contact): the pair term (pᵢ + pⱼ) is a spring whose stiffness is
//! the absolute pressure, and the impact pressure made it unstable at Δt = 10⁻³ s. Fixed by the
//! pressure Courant limit (`cmps_core::scheme::operators::stiffness`); [`the_wide_drop_explodes_without_the_pressure_courant_limit`]
//! shows the scenes reach the instability. The scenes run at l0 = 0.02 m with Δt up to 2·10⁻³ s
//! (Courant 0.2 allows it), where a 1.5 m wide column dropped 2.5 cm explodes as the 0.01 m
//! scene did at 10⁻³ s: the spring's ωΔt grows like √Δt/l0. docs/robustness.md has the table.

use cmps_core::model::particles::{Kind, Vector};
use cmps_core::setup::case::Case;
use cmps_core::scheme::Simulation;
use cmps_core::Error;
use cmps_test_support::{vector, CaseToml};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Fastest fluid particle over the fastest free-fall speed of the scene. Measured at most 3.1
/// (the 25 l0 drop's splash at the floor's corners), bound with a 60 % margin; the exploding
/// runs reach 10⁴.
const SPEED_MULTIPLE: f64 = 5.0;
/// Largest single energy gain of a pressure stage, as a share of ½MU². Measured at most 0.058
/// (MPS, the 25 l0 drop), bound with a 70 % margin; the exploding runs reach 10⁷.
const ENERGY_GAIN_SHARE: f64 = 0.1;
const L0: f64 = 0.02;
const G: f64 = 9.81;
/// Time after the first contact that each scene runs on [s]: the impact and its first splash.
const AFTER_CONTACT: f64 = 0.1;

/// One scene: fluid boxes (min, max, velocity) in an open tank of the given inner size.
#[derive(Clone, Debug)]
struct Scene {
    name: String,
    tank: [f64; 2],
    boxes: Vec<([f64; 2], [f64; 2], [f64; 2])>,
    end: f64,
}

impl Scene {
    /// √(|u0|² + 2g·top): the fastest speed a particle could reach falling from the top.
    fn free_fall_speed(&self) -> f64 {
        self.boxes.iter().map(|(_, max, u)| (u[0] * u[0] + u[1] * u[1] + 2.0 * G * max[1]).sqrt()).fold(0.0, f64::max)
    }

    fn case(&self, l0: f64, gradient: &str, viscosity: &str, extra: &[(&str, &str)]) -> Case {
        let margin = 6.0 * l0;
        let mut toml = CaseToml::new(&[-margin, -margin], &[self.tank[0] + margin, self.tank[1] + margin], l0, self.end)
            .set("fluid.gravity", "[0.0, -9.81]")
            .tank(&[0.0, 0.0], &self.tank);
        for (min, max, u) in &self.boxes {
            toml = toml.fluid_box(min, max);
            if u != &[0.0, 0.0] {
                toml = toml.set("fluid.region.velocity", vector(u));
            }
        }
        let mut toml = toml
            .set("method.pressure_gradient", format!("\"{gradient}\""))
            .set("method.viscosity", format!("\"{viscosity}\""))
            .set("time.dt_max", "2.0e-3")
            .set("output.interval", "1.0");
        for (key, value) in extra {
            toml = toml.set(key, value);
        }
        Case::from_toml_str(&toml.to_string()).unwrap_or_else(|e| panic!("{}: {e}", self.name))
    }
}

/// A column of width w and height h with its lower left corner at (x, y).
fn column(x: f64, y: f64, w: f64, h: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    ([x, y], [x + w, y + h], [0.0, 0.0])
}

fn fall_time(height: f64) -> f64 {
    (2.0 * height / G).sqrt()
}

fn scenes() -> Vec<Scene> {
    let mut v = Vec::new();
    for gap in [0.5, 1.25, 5.0, 25.0] {
        let h = gap * L0;
        v.push(Scene { name: format!("drop onto the floor, gap {gap} l0"), tank: [2.1, h + 0.8], boxes: vec![column(0.3, h, 1.5, 0.5)], end: fall_time(h) + AFTER_CONTACT });
    }
    v.push(Scene {
        name: "drop into still water, 0.3 m".into(),
        tank: [2.0, 1.3],
        boxes: vec![column(0.0, 0.0, 2.0, 0.3), column(0.7, 0.6, 0.6, 0.4)],
        end: fall_time(0.3) + AFTER_CONTACT,
    });
    for gap in [0.5, 1.0, 3.0] {
        v.push(Scene {
            name: format!("column released at a wall, gap {gap} l0"),
            tank: [1.5, 1.0],
            boxes: vec![column(gap * L0, 0.0, 0.4, 0.8)],
            end: 0.25,
        });
    }
    v.push(Scene {
        name: "two columns colliding".into(),
        tank: [1.6, 0.8],
        boxes: vec![column(0.0, 0.0, 0.3, 0.6), column(1.3, 0.0, 0.3, 0.6)],
        end: 0.45,
    });
    v.push(Scene {
        name: "jet at 3 m/s on a vertical wall".into(),
        tank: [1.0, 0.8],
        boxes: vec![([0.3, 0.2], [0.7, 0.4], [3.0, 0.0])],
        end: 0.3 / 3.0 + AFTER_CONTACT,
    });
    v
}

/// The worst of one run: max speed / free-fall speed and largest pressure-stage gain / ½MU².
fn run(scene: &Scene, case: &Case) -> Result<(f64, f64), Error> {
    run_with_collision(scene, case).map(|(speed, gain, _)| (speed, gain))
}

/// [`run`], and the largest collision-stage gain / ½MU².
fn run_with_collision(scene: &Scene, case: &Case) -> Result<(f64, f64, f64), Error> {
    let u = scene.free_fall_speed();
    let mut simulation = Simulation::<2>::new(case)?;
    let scale = 0.5 * simulation.mass() * simulation.particles.fluid_count() as f64 * u * u;
    let (mut speed, mut gain, mut collision) = (0.0f64, 0.0f64, 0.0f64);
    simulation.run_until(scene.end, |s| {
        let d = s.diagnostics();
        speed = speed.max(d.max_speed);
        gain = gain.max(d.energy_budget.pressure);
        collision = collision.max(d.energy_budget.collision);
        Ok(())
    })?;
    Ok((speed / u, gain / scale, collision / scale))
}

fn check(runs: Vec<(Scene, &str, &str)>) {
    let rows: Vec<String> = runs
        .par_iter()
        .map(|(scene, gradient, viscosity)| {
            let case = scene.case(L0, gradient, viscosity, &[]);
            let (speed, gain) = run(scene, &case).unwrap_or_else(|e| panic!("{} ({gradient}, {viscosity}): {e}", scene.name));
            let row = format!("| {} | {gradient}, {viscosity} | {speed:.2} | {gain:.4} |", scene.name);
            assert!(speed <= SPEED_MULTIPLE, "{row}: max speed {speed:.2} × free fall > {SPEED_MULTIPLE}");
            assert!(gain <= ENERGY_GAIN_SHARE, "{row}: pressure stage gain {gain:.4} of ½MU² > {ENERGY_GAIN_SHARE}");
            row
        })
        .collect();
    println!("| scene | scheme | max speed / free fall | largest pressure gain / ½MU² |\n|---|---|---|---|");
    rows.iter().for_each(|r| println!("{r}"));
}

#[test]
fn every_scene_runs_with_both_gradients_and_the_laplacian_viscosity() {
    check(scenes().into_iter().flat_map(|s| [(s.clone(), "mps", "laplacian"), (s, "cmps", "laplacian")]).collect());
}

#[test]
fn the_impact_scenes_run_with_every_viscosity() {
    let impacts: Vec<Scene> = scenes().into_iter().filter(|s| s.name.contains("gap 1.25") || s.name.contains("jet")).collect();
    check(impacts.into_iter().flat_map(|s| ["mps", "cmps"].into_iter().flat_map(move |g| ["strain-based", "none"].map(|v| (s.clone(), g, v)))).collect());
}

#[test]
fn seeded_random_scenes_run() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let runs: Vec<(Scene, &str, &str)> = (0..24)
        .map(|k| {
            let (w, h) = (rng.random_range(0.2..1.2), rng.random_range(0.2..0.6));
            let gap = rng.random_range(0.5..10.0) * L0;
            let wall_gap = rng.random_range(0.5..3.0) * L0;
            let scene = Scene {
                name: format!("random {k}: {w:.2} × {h:.2} m, {:.1} l0 up, {:.1} l0 from the wall", gap / L0, wall_gap / L0),
                tank: [w + 0.6, gap + h + 0.3],
                boxes: vec![column(wall_gap, gap, w, h)],
                end: fall_time(gap) + AFTER_CONTACT,
            };
            (scene, ["mps", "cmps"][k % 2], ["laplacian", "strain-based", "none"][k % 3])
        })
        .collect();
    check(runs);
}

#[test]
fn the_wide_drop_explodes_without_the_pressure_courant_limit() {
    let scene = scenes().into_iter().find(|s| s.name.contains("gap 1.25")).expect("the 1.25 l0 drop");
    let case = scene.case(L0, "cmps", "laplacian", &[("time.pressure_courant", "0.0")]);
    match run(&scene, &case) {
        Err(Error::Diverged { .. } | Error::TimeStepTooSmall { .. }) => {}
        other => panic!("expected the run to diverge without the limit, got {other:?}"),
    }
}

/// Largest pressure-stage gain with DS (`method.collision = "dynamic-stabilisation"`) on the
/// impact scenes, as a share of ½MU². Measured 0.0175 (MPS, the jet; the guard's 0.0144), 0.0042
/// on the 1.5 m drop (CMPS, as with the guard): the worst × 1.4.
const DS_PRESSURE_GAIN_SHARE: f64 = 0.025;
/// Largest collision-stage gain with DS (pairs the pressure left closer than d pushed out), as a
/// share of ½MU². Measured 2.9e-3 (MPS, the jet), 1e-5 on the drops: the worst × 1.7.
const DS_COLLISION_GAIN_SHARE: f64 = 0.005;

/// The 1.5 m column dropped 1.25 l0 onto the floor, and the jet, with DS for both gradients:
/// the generic bounds, and DS's own measured bounds on the energy its stage and the pressure
/// stage may add.
#[test]
fn the_impact_scenes_run_with_dynamic_stabilisation() {
    let impacts: Vec<Scene> = scenes().into_iter().filter(|s| s.name.contains("gap 1.25") || s.name.contains("jet")).collect();
    let runs: Vec<(Scene, &str)> = impacts.into_iter().flat_map(|s| ["mps", "cmps"].map(|g| (s.clone(), g))).collect();
    let rows: Vec<String> = runs
        .par_iter()
        .map(|(scene, gradient)| {
            let case = scene.case(L0, gradient, "laplacian", &[("method.collision", "\"dynamic-stabilisation\"")]);
            let (speed, gain, collision) = run_with_collision(scene, &case).unwrap_or_else(|e| panic!("{} ({gradient}, DS): {e}", scene.name));
            let row = format!("| {} | {gradient}, DS | {speed:.2} | {gain:.4} | {collision:.2e} |", scene.name);
            assert!(speed <= SPEED_MULTIPLE, "{row}: max speed {speed:.2} × free fall > {SPEED_MULTIPLE}");
            assert!(gain <= DS_PRESSURE_GAIN_SHARE, "{row}: pressure stage gain {gain:.4} of ½MU² > {DS_PRESSURE_GAIN_SHARE}");
            assert!(collision <= DS_COLLISION_GAIN_SHARE, "{row}: DS stage gain {collision:.4} of ½MU² > {DS_COLLISION_GAIN_SHARE}");
            row
        })
        .collect();
    println!("| scene | scheme | max speed / free fall | largest pressure gain / ½MU² | largest DS gain / ½MU² |\n|---|---|---|---|---|");
    rows.iter().for_each(|r| println!("{r}"));
}

/// Largest fluid pressure ten steps after the intruder, over that of the same tank undisturbed:
/// measured 2.0 (the hole the intruder leaves at the surface and the particle pushed 0.3 l0 into
/// the wall disturb the still water), bound with a 50 % margin. Without the intruder's removal
/// the first step diverges (a particle at 62 m/s).
const AFTER_INTRUDER_PRESSURE: f64 = 3.0;

/// A fluid particle between the layers of a tank's side wall, as one that sank into the wall's
/// open top (the Lobovsky run at H/30 stalled on one, docs/robustness.md), is taken out at the
/// end of its step and counted as removed, and the water's pressure is hydrostatic again; a fluid
/// particle that overshoots the wall's surface by less than a spacing is left alone.
#[test]
fn a_fluid_particle_inside_a_tank_wall_is_taken_out() {
    let scene = Scene { name: "still water with an intruder in its wall".into(), tank: [0.6, 0.5], boxes: vec![column(0.0, 0.0, 0.6, 0.3)], end: 0.02 };
    let case = scene.case(L0, "mps", "laplacian", &[]);
    let mut simulation = Simulation::<2>::new(&case).expect("the scene");
    let p = &mut simulation.particles;
    let fluid: Vec<usize> = (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid).collect();
    // A particle of the surface's middle, whose removal the still water feels least.
    let top = *fluid.iter().filter(|&&i| (p.position[i][0] - 0.3).abs() < L0).max_by(|&&a, &&b| p.position[a][1].total_cmp(&p.position[b][1])).expect("water");
    let first_layer = *fluid.iter().find(|&&i| p.position[i][0] < L0 && (p.position[i][1] - 0.15).abs() < L0).expect("a particle at the left wall");
    // Just past the depth at which a particle is taken out, between the wall layer (l0/2 behind
    // the surface) and the first dummy layer (3l0/2), halfway between their rows: where a
    // particle sinking into the wall crosses it.
    p.position[top] = Vector::<2>::new(-1.2 * L0, 0.1 + 0.5 * L0);
    // l0/2 out in front of the surface, moved to 0.3 l0 behind it, halfway between the wall
    // layer's particles (0.54 l0 from the nearest).
    p.position[first_layer] = Vector::<2>::new(-0.3 * L0, p.position[first_layer][1] + 0.5 * L0);
    let count = p.fluid_count();
    simulation.step().expect("the step with the intruder");
    assert_eq!(simulation.diagnostics().removed_particles, 1, "the intruder, and only it, is removed");
    assert_eq!(simulation.particles.fluid_count(), count - 1);
    for _ in 0..10 {
        simulation.step().expect("the steps after");
    }
    // The same tank, undisturbed, over the same steps.
    let mut undisturbed = Simulation::<2>::new(&case).expect("the scene");
    for _ in 0..11 {
        undisturbed.step().expect("the undisturbed steps");
    }
    let largest = |s: &Simulation<2>| {
        let p = &s.particles;
        (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid).map(|i| p.pressure[i]).fold(0.0, f64::max)
    };
    let (worst, reference) = (largest(&simulation), largest(&undisturbed));
    println!("largest fluid pressure after the intruder: {:.3} ρgh, undisturbed {:.3} ρgh", worst / (1000.0 * G * 0.3), reference / (1000.0 * G * 0.3));
    assert!(worst < AFTER_INTRUDER_PRESSURE * reference, "largest fluid pressure {worst:.1} Pa against the undisturbed tank's {reference:.1} Pa");
}
