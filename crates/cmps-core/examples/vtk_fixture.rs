//! Writes the VTKHDF fixtures that `tests/python/test_vtkhdf_reader.py` checks with VTK's own reader.
//!
//! ```sh
//! cargo run --release -p cmps-core --example vtk_fixture -- DIR
//! python tests/vtkhdf_reader.py DIR/particles_2d.vtkhdf
//! ```
//!
//! Writes `particles_2d.vtkhdf` (three frames of changing particle counts), `particles_3d.vtkhdf`
//! (two frames), `particles_single.vtkhdf` (one frame, which VTK treats as static data, not as
//! a time series) and `particles_extra.vtkhdf` (the 2D frames with an extra scalar and an extra
//! vector array), each with a `.json` of the frames it holds, computed from the particles handed
//! to the writer (not read back), so a wrong layout shows as a mismatch in VTK. The frames are
//! those of the particle file's unit tests (`src/io/vtkhdf/sample.rs`, included here).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cmps_core::io::{ExtraArray, OutputError, OutputResult, ParticleFile};
use cmps_core::model::fields::{Column, Element, FIELDS, InFrames};
use cmps_core::model::particles::{Kind, Particles, Vector};

#[path = "../src/io/vtkhdf/sample.rs"]
mod sample;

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
    let frames_2d = sample::frames_2d();
    let frames_3d = [(0.0, sample::particles::<3>(4, 1.0)), (0.1, sample::particles::<3>(7, 3.0))];
    write_fixture(&dir.join("particles_2d.vtkhdf"), &frames_2d, false)?;
    write_fixture(&dir.join("particles_3d.vtkhdf"), &frames_3d, false)?;
    write_fixture(&dir.join("particles_single.vtkhdf"), &frames_2d[1..2], false)?;
    write_fixture(&dir.join("particles_extra.vtkhdf"), &frames_2d, true)
}

/// Writes `frames` to `path` (with the sample extra arrays `corrective` and `shifting` if
/// `with_extra`) and their expected contents to `path` with a `.json` extension:
/// `{"frames": [{"time", "position", "velocity", "pressure", "number_density", "kind",
/// "free_surface", "extra": {NAME: values}}, ...]}`, one key per field of the field list,
/// vectors padded to three components as VTK reads them.
fn write_fixture<const D: usize>(path: &Path, frames: &[(f64, Particles<D>)], with_extra: bool) -> OutputResult<()> {
    let declared = [ExtraArray::new("corrective", Element::Scalar), ExtraArray::new("shifting", Element::Vector)];
    let mut file = ParticleFile::create(path, if with_extra { &declared } else { &[] })?;
    let mut json = Vec::new();
    for (t, p) in frames {
        let (scalars, vectors) = (sample::extra_scalars(p), sample::extra_vectors(p));
        let extra = [("corrective", Column::Scalar(&scalars)), ("shifting", Column::Vector(&vectors))];
        let extra: &[(&str, Column<'_, D>)] = if with_extra { &extra } else { &[] };
        file.write_frame(*t, p, extra)?;
        let written = FIELDS.iter().zip(p.columns()).filter(|(f, _)| f.frames != InFrames::Omitted);
        let mut entries = vec![format!("\"time\": {}", num(*t))];
        entries.extend(written.map(|(f, column)| format!("\"{}\": {}", f.name, json_values(column))));
        let extra = extra.iter().map(|(name, column)| format!("\"{name}\": {}", json_values(*column)));
        entries.push(format!("\"extra\": {{{}}}", extra.collect::<Vec<_>>().join(", ")));
        json.push(format!("{{{}}}", entries.join(", ")));
    }
    drop(file);
    let json_path = path.with_extension("json");
    let text = format!("{{\"frames\": [\n{}\n]}}\n", json.join(",\n"));
    std::fs::write(&json_path, text).map_err(|e| OutputError::Io {
        path: json_path.display().to_string(),
        source: e,
    })
}

/// A column as a JSON list: vectors as lists of three numbers, kinds as their codes, flags 0 or 1.
fn json_values<const D: usize>(column: Column<'_, D>) -> String {
    match column {
        Column::Vector(v) => list(v.iter().map(|x: &Vector<D>| list((0..3).map(|d| num(if d < D { x[d] } else { 0.0 }))))),
        Column::Scalar(v) => list(v.iter().map(|x| num(*x))),
        Column::Code(v) => list(v.iter().map(|k: &Kind| k.code().to_string())),
        Column::Flag(v) => list(v.iter().map(|&f| u8::from(f).to_string())),
    }
}

/// A finite `f64` as a JSON number that parses back to the same value.
fn num(x: f64) -> String {
    format!("{x:e}")
}

fn list(items: impl Iterator<Item = String>) -> String {
    format!("[{}]", items.collect::<Vec<_>>().join(", "))
}
