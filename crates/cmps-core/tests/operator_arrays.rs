//! `output.operator_arrays` writes what the pressure gradient keeps, p̂ (eq 7), to the frames:
//! checked against its definition, brute force over each frame's own particles, and absent
//! without the switch.

use cmps_core::io::run::Run;
use cmps_core::io::{read_frame, read_times, FrameColumn};
use cmps_core::setup::case::Case;
use cmps_test_support::cli::temp_dir;
use cmps_test_support::CaseToml;

/// A water column at rest in a tank, CMPS, run a few steps with a frame each.
fn run(operator_arrays: bool, dir: &std::path::Path) {
    let text = CaseToml::new(&[-0.1, -0.1], &[0.5, 0.5], 0.02, 0.004)
        .fluid_box(&[0.0, 0.0], &[0.2, 0.2])
        .tank(&[0.0, 0.0], &[0.4, 0.4])
        .set("fluid.gravity", "[0.0, -9.81]")
        .set("method.pressure_gradient", "\"cmps\"")
        .set("output.interval", "1e-3")
        .set("output.operator_arrays", operator_arrays)
        .to_string();
    let case = Case::from_toml_str(&text).unwrap();
    let mut run = Run::create(&case, dir).unwrap();
    while !run.finished() {
        run.step().unwrap();
    }
}

#[test]
fn p_hat_is_the_minimum_pressure_of_each_neighbourhood() {
    let dir = temp_dir("p_hat");
    run(true, &dir);
    let path = dir.join("particles.vtkhdf");
    let times = read_times(&path).unwrap();
    assert!(times.len() >= 3, "frames at {times:?}");
    let initial = read_frame(&path, 0).unwrap();
    let FrameColumn::Scalar(p_hat) = &initial.extra.iter().find(|e| e.name == "p_hat").expect("p_hat is written").values else {
        panic!("p_hat is a scalar array")
    };
    assert!(p_hat.iter().all(|x| x.is_nan()), "no gradient has been evaluated in the initial frame");
    // p̂ᵢ was evaluated at r* over pᵢ and the non-dummy neighbours within r_e = 2.1 l0; the frame
    // holds rⁿ⁺¹, which the corrector moved by far less than 0.2 l0 in still water: so p̂ᵢ is no
    // larger than the pressure of any non-dummy particle within 1.9 l0 in the frame, and is the
    // pressure of pᵢ itself or of a non-dummy particle within 2.3 l0.
    let (inner, reach) = (1.9 * 0.02, 2.3 * 0.02);
    let mut checked = 0;
    for index in 1..times.len() {
        let frame = read_frame(&path, index).unwrap();
        let FrameColumn::Scalar(p_hat) = &frame.extra.iter().find(|e| e.name == "p_hat").unwrap().values else { unreachable!() };
        for i in 0..frame.pressure.len() {
            let distance = |j: usize| (0..3).map(|k| (frame.position[j][k] - frame.position[i][k]).powi(2)).sum::<f64>().sqrt();
            let near = |j: usize| distance(j) < reach;
            assert!(p_hat[i] <= frame.pressure[i], "frame {index}, particle {i}: p̂ = {} above p = {}", p_hat[i], frame.pressure[i]);
            let below = (0..frame.pressure.len()).find(|&j| distance(j) < inner && frame.kind[j] != 2 && frame.pressure[j] < p_hat[i]);
            assert!(below.is_none(), "frame {index}, particle {i}: p̂ = {} above the pressure of neighbour {below:?}", p_hat[i]);
            let source = (0..frame.pressure.len()).any(|j| (j == i || (near(j) && frame.kind[j] != 2)) && frame.pressure[j] == p_hat[i]);
            assert!(source, "frame {index}, particle {i}: p̂ = {} is the pressure of no neighbour", p_hat[i]);
            checked += 1;
        }
    }
    assert!(checked > 1000, "only {checked} particles checked");
}

#[test]
fn without_the_switch_frames_hold_only_the_fields() {
    let dir = temp_dir("no_p_hat");
    run(false, &dir);
    let frame = read_frame(&dir.join("particles.vtkhdf"), 1).unwrap();
    assert!(frame.extra.is_empty(), "extra arrays {:?}", frame.extra.iter().map(|e| &e.name).collect::<Vec<_>>());
}
