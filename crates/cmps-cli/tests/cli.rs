//! The `cmps` binary: exit codes, messages and the files of a run.

use cmps_test_support::cli::{coarse_dam_break, run_case, temp_dir, workspace};
use cmps_test_support::cmps;

#[test]
fn run_writes_frames_diagnostics_and_the_case_as_run() {
    let out = temp_dir("run");
    let status = coarse_dam_break(cmps!(), &out).args(["--end", "0.02", "--quiet"]).status().unwrap();
    assert!(status.success());
    let csv = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "step,time,dt,fluid_particles,removed_particles,momentum_x,momentum_y,angular_momentum,kinetic_energy,\
         potential_energy,energy_explicit,energy_collision,energy_pressure,energy_removed,energy_shifting,max_speed,surface_particles,cg_iterations,cg_residual,wall_seconds"
    );
    assert!(csv.lines().count() > 10, "one row per step");
    let as_run = std::fs::read_to_string(out.join("case.toml")).unwrap();
    assert!(as_run.contains("spacing = 0.01"), "overrides are in the case as run");
    assert!(as_run.contains("source_relaxation"), "defaults are written out");
    let times = cmps_core::io::read_times(&out.join("particles.vtkhdf")).unwrap();
    assert_eq!(times.len(), 3, "frames at 0, 0.01, 0.02: {times:?}");
}

#[test]
fn bad_input_exits_2_with_the_key_named() {
    let dir = temp_dir("bad");
    let base = std::fs::read_to_string(workspace().join("cases/dam_break_2d.toml")).unwrap();
    let cases = [
        ("spacing = 0.004", "spacing = -0.004", "particles.spacing"),
        ("[time]", "[time]\nfinish = 3.0", "finish"),
        ("dimension = 2", "dimension = 4", "domain.dimension"),
        ("gravity = [0.0, -9.81]", "gravity = [0.0, -9.81, 0.0]", "fluid.gravity"),
        ("surface_threshold = 0.97", "surface_threshold = \"high\"", "surface_threshold"),
        ("end = 1.0", "end = 1.0 +", "line"),
    ];
    for (n, (from, to, expected)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{n}.toml"));
        std::fs::write(&path, base.replacen(from, to, 1)).unwrap();
        for command in ["check", "run"] {
            let mut command_line = cmps!();
            command_line.arg(command).arg(&path);
            if command == "run" {
                command_line.args(["--out", dir.join("out").to_str().unwrap()]);
            }
            let output = command_line.output().unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(2), "{command} {to}: {stderr}");
            assert!(stderr.contains(expected), "{command} {to}: expected `{expected}` in: {stderr}");
            assert!(!stderr.contains("panicked"), "{stderr}");
        }
    }
}

#[test]
fn a_run_started_as_several_mpi_ranks_is_refused_before_it_writes() {
    for (variable, size) in [("OMPI_COMM_WORLD_SIZE", "3"), ("PMI_SIZE", "2"), ("SLURM_STEP_NUM_TASKS", "4")] {
        let out = temp_dir("mpi_ranks").join("out");
        let output = coarse_dam_break(cmps!(), &out).args(["--end", "0.01", "--quiet"]).env(variable, size).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{variable}={size}: {stderr}");
        assert!(stderr.contains(&format!("one of {size} MPI ranks")) && stderr.contains(variable), "{stderr}");
        assert!(!out.exists(), "nothing written");
    }
    // One rank (mpirun -np 1) is a plain run.
    let out = temp_dir("mpi_one_rank").join("out");
    let status = coarse_dam_break(cmps!(), &out).args(["--end", "0.005", "--quiet"]).env("OMPI_COMM_WORLD_SIZE", "1").status().unwrap();
    assert!(status.success());
}

#[test]
fn check_lists_every_problem() {
    let dir = temp_dir("check");
    let base = std::fs::read_to_string(workspace().join("cases/dam_break_2d.toml")).unwrap();
    let path = dir.join("two.toml");
    std::fs::write(&path, base.replacen("density = 1000.0", "density = 0.0", 1).replacen("courant = 0.2", "courant = -1.0", 1)).unwrap();
    let output = cmps!().arg("check").arg(&path).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr.contains("fluid.density") && stderr.contains("time.courant"), "{stderr}");
}

#[test]
fn a_failing_solve_exits_1_with_the_step() {
    let out = temp_dir("fail");
    let output = coarse_dam_break(cmps!(), &out).args(["--set", "solver.max_iterations=1", "--quiet"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("step 1") && stderr.contains("did not converge"), "{stderr}");
    // The frame written before the failure is still readable.
    let times = cmps_core::io::read_times(&out.join("particles.vtkhdf")).unwrap();
    assert_eq!(times, vec![0.0]);
}

#[test]
fn check_accepts_every_shipped_case() {
    for entry in std::fs::read_dir(workspace().join("cases")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let output = cmps!().arg("check").arg(&path).output().unwrap();
            assert!(output.status.success(), "{}: {}", path.display(), String::from_utf8_lossy(&output.stderr));
        }
    }
}

#[test]
fn breaking_remeasures_a_runs_frames_to_the_rows_written_during_the_run() {
    // The solitary wave at a coarse spacing for a few frames: the tracker replayed on the frames
    // must give the rows the run wrote, bit for bit (same definitions, same particles).
    let out = temp_dir("breaking");
    let status = run_case(cmps!(), "solitary_flat_bed.toml", &out)
        .args(["--end", "0.3", "--set", "particles.spacing=0.025", "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
    let during = std::fs::read(out.join("breaking.csv")).unwrap();
    let remeasured = cmps!().arg("breaking").arg(&out).output().unwrap();
    assert!(remeasured.status.success(), "{}", String::from_utf8_lossy(&remeasured.stderr));
    assert!(String::from_utf8_lossy(&remeasured.stdout).contains("7 frames measured"));
    assert_eq!(std::fs::read(out.join("breaking.csv")).unwrap(), during);
    assert!(!out.join("breaking.csv.partial").exists());
    // Gauges measured on the frames at the case's own positions give, at each frame's time, the
    // row that the run wrote to gauges.csv at that step.
    let measured = cmps!().arg("gauges").arg(&out).args(["--at", "2.0,3.0"]).output().unwrap();
    assert!(measured.status.success(), "{}", String::from_utf8_lossy(&measured.stderr));
    let per_step = std::fs::read_to_string(out.join("gauges.csv")).unwrap();
    let per_frame = std::fs::read_to_string(out.join("gauges_frames.csv")).unwrap();
    assert_eq!(per_frame.lines().next(), per_step.lines().next(), "same columns");
    assert_eq!(per_frame.lines().count(), 1 + 7);
    for row in per_frame.lines().skip(1) {
        let time = row.split(',').next().unwrap();
        assert!(per_step.lines().any(|r| r == row), "frame at t = {time}: {row} is not a row of gauges.csv");
    }
    let outside = cmps!().arg("gauges").arg(&out).args(["--at", "2.0,99"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&outside.stderr);
    assert_eq!(outside.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("99 is not inside the domain"), "{stderr}");
    // A run without a wavemaker has no wave to measure: bad input, and no file is left.
    let dam = temp_dir("breaking-dam");
    let status = coarse_dam_break(cmps!(), &dam).args(["--end", "0.01", "--quiet"]).status().unwrap();
    assert!(status.success());
    let refused = cmps!().arg("breaking").arg(&dam).output().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no wavemaker") && !dam.join("breaking.csv").exists(), "{stderr}");
}

#[test]
fn runup_remeasures_a_runs_frames_to_the_rows_written_during_the_run() {
    // The breaking runup case at d/8 for a few frames: the shoreline tracker replayed on the
    // frames gives the rows the run wrote, bit for bit, and `cmps runup` prints the maximum.
    let out = temp_dir("runup");
    let status = run_case(cmps!(), "runup_synolakis_breaking.toml", &out)
        .args(["--end", "0.15", "--set", "particles.spacing=0.025", "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
    let during = std::fs::read(out.join("runup.csv")).unwrap();
    let remeasured = cmps!().arg("runup").arg(&out).output().unwrap();
    let stdout = String::from_utf8_lossy(&remeasured.stdout);
    assert!(remeasured.status.success(), "{}", String::from_utf8_lossy(&remeasured.stderr));
    assert!(stdout.contains("4 frames measured; max runup R = ") && stdout.contains("R/d = "), "{stdout}");
    assert_eq!(std::fs::read(out.join("runup.csv")).unwrap(), during);
    assert!(!out.join("runup.csv.partial").exists());
    // A run without a wave has no beach to run up: bad input, and no file is left.
    let dam = temp_dir("runup-dam");
    let status = coarse_dam_break(cmps!(), &dam).args(["--end", "0.01", "--quiet"]).status().unwrap();
    assert!(status.success());
    let refused = cmps!().arg("runup").arg(&dam).output().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no wavemaker or solitary wave") && !dam.join("runup.csv").exists(), "{stderr}");
}
