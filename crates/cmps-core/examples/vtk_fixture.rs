//! Writes the VTKHDF fixtures that `tests/python/test_vtkhdf_reader.py` checks with VTK's own reader.
//!
//! ```sh
//! cargo run --release -p cmps-core --example vtk_fixture -- DIR
//! python tests/vtkhdf_reader.py DIR/particles_2d.vtkhdf
//! ```
//!
//! Writes `particles_2d.vtkhdf` (three frames of changing particle counts), `particles_3d.vtkhdf`
//! (two frames) and `particles_single.vtkhdf` (one frame, which VTK treats as static data, not as
//! a time series), each with a `.json` of the frames it holds, computed from the particles handed
//! to the writer (not read back), so a wrong layout shows as a mismatch in VTK.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cmps_core::io::{OutputError, OutputResult, ParticleFile};
use cmps_core::model::particles::{Kind, Particles, Vector};

fn main() -> ExitCode {
    let args: Vec<_> = std::env::args_os().skip(1).collect();
    let [dir] = args.as_slice() else {
        eprintln!("usage: vtk_fixture DIR");
        return ExitCode::from(2);
    };
    match write_fixtures(&PathBuf::from(dir)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn write_fixtures(dir: &Path) -> OutputResult<()> {
    std::fs::create_dir_all(dir).map_err(|e| OutputError::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let frames_2d = [
        (0.0, particles::<2>(5, 0.0)),
        (0.25, particles::<2>(3, 7.0)),
        (0.5, particles::<2>(4, 11.0)),
    ];
    let frames_3d = [(0.0, particles::<3>(4, 1.0)), (0.1, particles::<3>(7, 3.0))];
    write_fixture(&dir.join("particles_2d.vtkhdf"), &frames_2d)?;
    write_fixture(&dir.join("particles_3d.vtkhdf"), &frames_3d)?;
    write_fixture(&dir.join("particles_single.vtkhdf"), &frames_2d[1..2])
}

/// `n` particles whose fields all differ and depend on `seed`, every kind and both surface flags.
fn particles<const D: usize>(n: usize, seed: f64) -> Particles<D> {
    let mut p = Particles::<D>::default();
    for i in 0..n {
        let x = i as f64 + seed;
        let pos = Vector::<D>::from_fn(|d, _| x * 0.1 + d as f64 + 1.0 / 3.0);
        let vel = Vector::<D>::from_fn(|d, _| -x * 0.01 - d as f64 * 1e-7);
        p.push(pos, vel, [Kind::Fluid, Kind::Wall, Kind::Dummy][i % 3]);
        p.pressure[i] = 1000.0 * x + 0.125;
        p.number_density[i] = 6.5 - x * 1e-3;
        p.free_surface[i] = i % 2 == 1;
    }
    p
}

/// Writes `frames` to `path` and their expected contents to `path` with a `.json` extension:
/// `{"frames": [{"time", "position", "velocity", "pressure", "number_density", "kind",
/// "free_surface"}, ...]}`, vectors padded to three components as VTK reads them.
fn write_fixture<const D: usize>(path: &Path, frames: &[(f64, Particles<D>)]) -> OutputResult<()> {
    let mut file = ParticleFile::create(path)?;
    let mut json = Vec::new();
    for (t, p) in frames {
        file.write_frame(*t, p)?;
        let vec3 = |v: &[Vector<D>]| {
            list(v.iter().map(|x| list((0..3).map(|d| num(if d < D { x[d] } else { 0.0 })))))
        };
        json.push(format!(
            "{{\"time\": {}, \"position\": {}, \"velocity\": {}, \"pressure\": {}, \
             \"number_density\": {}, \"kind\": {}, \"free_surface\": {}}}",
            num(*t),
            vec3(&p.position),
            vec3(&p.velocity),
            list(p.pressure.iter().map(|x| num(*x))),
            list(p.number_density.iter().map(|x| num(*x))),
            list(p.kind.iter().map(|k| k.code().to_string())),
            list(p.free_surface.iter().map(|&f| u8::from(f).to_string())),
        ));
    }
    drop(file);
    let json_path = path.with_extension("json");
    let text = format!("{{\"frames\": [\n{}\n]}}\n", json.join(",\n"));
    std::fs::write(&json_path, text).map_err(|e| OutputError::Io {
        path: json_path.display().to_string(),
        source: e,
    })
}

/// A finite `f64` as a JSON number that parses back to the same value.
fn num(x: f64) -> String {
    format!("{x:e}")
}

fn list(items: impl Iterator<Item = String>) -> String {
    format!("[{}]", items.collect::<Vec<_>>().join(", "))
}
