//! Still water in a tank (cases/hydrostatic_2d.toml, cases/hydrostatic_3d.toml,
//! cases/hydrostatic_box_3d.toml with a box obstacle on the floor, and
//! cases/hydrostatic_stl_3d.toml with a sphere read from an STL file): after settling, the
//! pressure of inner fluid particles matches ρ g (y_s − y), y_s the free-surface height.

use cmps_core::setup::case::{Case, Region};
use cmps_core::model::particles::Kind;
use cmps_core::scheme::Simulation;
use cmps_core::setup::stl::StlWall;

/// Relative L2 error allowed in the time-averaged pressure of inner particles. MPS pressure
/// carries a particle-scale noise of a few percent of ρ g h; averaged over the last part of the
/// run the systematic error (the surface sits half a spacing off, walls are a one-sided stencil)
/// is what remains: a few percent at the 2D tanks' 40 particles of depth (CMPS with normal
/// repulsion 3.7 %, the largest measured below), 2.5 % in the 3D box case, 12 deep.
const PRESSURE_TOLERANCE: f64 = 0.05;
/// The STL sphere's pressure tolerance. Its case is 12 particles deep (0.3 m at l0 = 0.025 m)
/// like the box case, and its inner particles are all next to the sphere: measured 4.5 % over 68 inner
/// particles (see its test), a margin of a third.
const STL_PRESSURE_TOLERANCE: f64 = 0.06;
/// Inner particles: at least this many spacings from the walls and the surface.
const INNER_MARGIN: f64 = 3.0;
/// "Next to an obstacle": within this many spacings of its bounding box.
const NEAR_BOX: f64 = 2.0;
/// Pressure is averaged over this last fraction of the run.
const AVERAGE_FRACTION: f64 = 0.3;

/// What a run of still water measured.
struct Still {
    /// The relative L2 error of the time-averaged pressure of the inner particles (at least
    /// INNER_MARGIN spacings from the tank's walls and the surface; those next to an obstacle
    /// count).
    error: f64,
    /// The largest fluid speed over the averaging window [m/s].
    max_speed: f64,
    /// The largest speed over the averaging window of the fluid particles within NEAR_BOX
    /// spacings of an obstacle's bounding box (a box or an STL surface) [m/s].
    near_obstacle_speed: f64,
    /// √(g h) [m/s], g the case's gravity and h the height of its (first) region of water.
    celerity: f64,
}

/// Runs a case of still water in a tank and measures it ([`Still`]).
fn hydrostatic_run<const D: usize>(path: &str, overrides: &[(&str, &str)]) -> Still {
    let overrides: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let case = Case::from_path(std::path::Path::new(path)).and_then(|c| c.with_overrides(&overrides)).expect("valid case");
    let mut sim = Simulation::<D>::new(&case).expect("simulation");
    let end = case.time.end;
    let l0 = case.particles.spacing;
    let g = case.fluid.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let rho = case.fluid.density;
    let up = D - 1;
    let depth = match &case.fluid.region[0] {
        Region::Box { min, max, .. } => max[up] - min[up],
        other => panic!("{path}: the water is a box region, not {other:?}"),
    };
    let n = sim.particles.len();
    let mut sum_p = vec![0.0; n];
    let mut sum_y = vec![0.0; n];
    let mut samples = 0usize;
    let mut surface_sum = 0.0;
    let mut max_speed: f64 = 0.0;
    let mut near_box_speed: f64 = 0.0;
    let boxes: Vec<(Vec<f64>, Vec<f64>)> = case
        .wall
        .iter()
        .filter_map(|w| match (&w.solid_box, &w.stl) {
            (Some(b), _) => Some((b.min.clone(), b.max.clone())),
            (_, Some(stl)) => {
                let (min, max) = StlWall::load(stl, "wall.stl", l0, 1).expect("STL wall").bounds();
                Some((min.as_slice().to_vec(), max.as_slice().to_vec()))
            }
            _ => None,
        })
        .collect();
    let near_box = |x: &cmps_core::model::particles::Vector<D>| {
        boxes.iter().any(|(min, max)| (0..D).all(|k| x[k] > min[k] - NEAR_BOX * l0 && x[k] < max[k] + NEAR_BOX * l0))
    };
    while sim.time() < end * (1.0 - 1e-12) {
        sim.step().expect("step");
        assert_eq!(sim.particles.len(), n, "no particle may leave a tank at rest");
        if sim.time() >= (1.0 - AVERAGE_FRACTION) * end {
            let p = &sim.particles;
            let top = (0..n).filter(|&i| p.kind[i] == Kind::Fluid).map(|i| p.position[i][up]).fold(f64::MIN, f64::max);
            let top_row: Vec<f64> = (0..n)
                .filter(|&i| p.kind[i] == Kind::Fluid && p.position[i][up] > top - 0.5 * l0)
                .map(|i| p.position[i][up])
                .collect();
            surface_sum += top_row.iter().sum::<f64>() / top_row.len() as f64;
            max_speed = (0..n).filter(|&i| p.kind[i] == Kind::Fluid).map(|i| p.velocity[i].norm()).fold(max_speed, f64::max);
            near_box_speed = (0..n).filter(|&i| p.kind[i] == Kind::Fluid && near_box(&p.position[i])).map(|i| p.velocity[i].norm()).fold(near_box_speed, f64::max);
            for i in 0..n {
                sum_p[i] += p.pressure[i];
                sum_y[i] += p.position[i][up];
            }
            samples += 1;
        }
    }
    let y_s = surface_sum / samples as f64;
    let p = &sim.particles;
    let tank = case.wall[0].tank.as_ref().expect("tank wall");
    let (mut err2, mut ref2, mut count) = (0.0, 0.0, 0);
    for i in 0..n {
        if p.kind[i] != Kind::Fluid {
            continue;
        }
        let x = &p.position[i];
        let y = sum_y[i] / samples as f64;
        let inner = (0..D).all(|k| x[k] > tank.min[k] + INNER_MARGIN * l0)
            && (0..up).all(|k| x[k] < tank.max[k] - INNER_MARGIN * l0)
            && y < y_s - INNER_MARGIN * l0;
        if !inner {
            continue;
        }
        let expected = rho * g * (y_s - y);
        let measured = sum_p[i] / samples as f64;
        err2 += (measured - expected).powi(2);
        ref2 += expected.powi(2);
        count += 1;
    }
    assert!(count > 10, "too few inner particles ({count})");
    let error = (err2 / ref2).sqrt();
    println!("{path}: relative L2 pressure error {error:.4} over {count} inner particles, y_s = {y_s:.4} m, largest speed {max_speed:.2e} m/s ({near_box_speed:.2e} m/s next to an obstacle)");
    Still { error, max_speed, near_obstacle_speed: near_box_speed, celerity: (g * depth).sqrt() }
}

fn hydrostatic_error<const D: usize>(path: &str, overrides: &[(&str, &str)]) -> f64 {
    hydrostatic_run::<D>(path, overrides).error
}

#[test]
fn hydrostatic_2d_pressure_matches_rho_g_depth() {
    let error = hydrostatic_error::<2>("cases/hydrostatic_2d.toml", &[]);
    assert!(error < PRESSURE_TOLERANCE, "relative L2 error {error:.4} exceeds {PRESSURE_TOLERANCE}");
}

#[test]
fn hydrostatic_3d_pressure_matches_rho_g_depth() {
    let error = hydrostatic_error::<3>("cases/hydrostatic_3d.toml", &[]);
    assert!(error < PRESSURE_TOLERANCE, "relative L2 error {error:.4} exceeds {PRESSURE_TOLERANCE}");
}

#[test]
fn hydrostatic_2d_cmps_pressure_matches_rho_g_depth() {
    let error = hydrostatic_error::<2>("cases/hydrostatic_2d.toml", &[("method.pressure_gradient", "\"cmps\"")]);
    assert!(error < PRESSURE_TOLERANCE, "relative L2 error {error:.4} exceeds {PRESSURE_TOLERANCE}");
}

/// With the walls' repulsion along their normals (`method.wall_repulsion = "normal"`), the side
/// walls still carry their share of the vertical pressure gradient along them (the difference
/// pⱼ − pᵢ), so the tank holds the same pressure with either gradient: measured 0.0133 (MPS,
/// radial 0.0132) and 0.0374 (CMPS, radial 0.0417). The largest single speed in the tank rises
/// with it, 0.47 m/s for MPS (radial 0.39) and 0.61 m/s for CMPS (radial 0.24); where in the
/// tank that particle is was not looked at.
#[test]
fn hydrostatic_2d_with_normal_wall_repulsion() {
    for gradient in ["\"mps\"", "\"cmps\""] {
        let error = hydrostatic_error::<2>("cases/hydrostatic_2d.toml", &[("method.pressure_gradient", gradient), ("method.wall_repulsion", "\"normal\"")]);
        println!("{gradient}, normal wall repulsion: relative L2 error {error:.4}");
        assert!(error < PRESSURE_TOLERANCE, "{gradient}, normal wall repulsion: relative L2 error {error:.4} exceeds {PRESSURE_TOLERANCE}");
    }
}

/// Largest fluid speed over the last part of the run, relative to √(g h) = 1.7 m/s. The still
/// water of this scheme in 3D is not quite at rest: its kinetic energy grows from 6e-4 J at
/// 0.12 s to about 0.06 J at 0.6 s, with or without the box and at Δt = 2e-3 s as at 4e-3 s, its
/// free surface stirring (measured largest speed 0.24 m/s without the box, 0.34 m/s with it,
/// 0.20 m/s next to the box). The bound catches a box that leaks or drives a flow, not that.
const STILL_SPEED: f64 = 0.25;
/// Largest speed next to an obstacle (within NEAR_BOX spacings of its bounding box), relative
/// to √(g h): measured 0.20 m/s (0.12 √(g h)) next to the box and next to the STL sphere; the
/// bound, 0.26 m/s, is a margin of 30 %. A leaking obstacle drives its flow there first.
const NEAR_OBSTACLE_SPEED: f64 = 0.15;

/// The case of an obstacle in still water holds it: the relative L2 pressure error below
/// `tolerance`, the largest speed below STILL_SPEED √(g h), and that next to the obstacle below
/// NEAR_OBSTACLE_SPEED √(g h).
fn obstacle_holds_still(path: &str, tolerance: f64) {
    let Still { error, max_speed, near_obstacle_speed, celerity } = hydrostatic_run::<3>(path, &[]);
    assert!(error < tolerance, "relative L2 error {error:.4} exceeds {tolerance}");
    assert!(max_speed < STILL_SPEED * celerity, "largest speed {max_speed:.3e} m/s exceeds {STILL_SPEED} √(g h) = {:.3e} m/s", STILL_SPEED * celerity);
    assert!(
        near_obstacle_speed < NEAR_OBSTACLE_SPEED * celerity,
        "largest speed next to the obstacle {near_obstacle_speed:.3e} m/s exceeds {NEAR_OBSTACLE_SPEED} √(g h) = {:.3e} m/s",
        NEAR_OBSTACLE_SPEED * celerity
    );
}

/// The box's faces hold the water: the pressure above and beside the box (whose neighbours
/// include the box's wall particles) matches ρ g depth as in the plain tank (measured relative
/// L2 error 2.5 %, 184 inner particles), and no flow starts.
#[test]
fn hydrostatic_3d_with_a_box_obstacle_holds_still() {
    obstacle_holds_still("cases/hydrostatic_box_3d.toml", PRESSURE_TOLERANCE);
}

/// A sphere read from an STL file (320 triangles, radius 3 l0, held in the middle of the water)
/// holds the water as the box does: the pressure around it matches ρ g depth (within
/// STL_PRESSURE_TOLERANCE), and no flow starts. Measured: relative L2 error 4.5 % over 68 inner
/// particles (the box's 2.5 % over 184), largest speed 0.31 m/s (0.20 m/s next to the sphere).
/// The sphere fills most of the inner region, so its inner particles are all next to it and
/// shallower than the box case's; the error of both is mostly a uniform excess of 50–90 Pa
/// (the measured surface a few mm below the pressure's), which weighs more at shallow depth.
/// Resting on the floor instead (centre 3 l0 up) the error is 6.5 % over 120 particles, from
/// the same excess.
#[test]
fn hydrostatic_3d_with_an_stl_sphere_holds_still() {
    obstacle_holds_still("cases/hydrostatic_stl_3d.toml", STL_PRESSURE_TOLERANCE);
}
