//! The particle file's round trips (2D and 3D, changing counts, extra arrays), its resume
//! (append, truncate, a frame cut short) and its errors.

use super::*;
use crate::io::{OutputError, OutputResult, test_path};
use crate::model::fields::{Column, Element};
use crate::model::particles::{Kind, Particles, Vector};

#[path = "sample.rs"]
mod sample;
use sample::{extra_scalars, extra_vectors, frames_2d, particles};

/// What `read_frame` must return for `particles` written at `time` (without extra arrays).
fn expected<const D: usize>(time: f64, p: &Particles<D>) -> FrameData {
    FrameData {
        time,
        position: p.position.iter().map(pad).collect(),
        velocity: p.velocity.iter().map(pad).collect(),
        pressure: p.pressure.clone(),
        number_density: p.number_density.clone(),
        kind: p.kind.iter().map(|k| k.code()).collect(),
        free_surface: p.free_surface.iter().map(|&f| u8::from(f)).collect(),
        extra: Vec::new(),
    }
}

fn pad<const D: usize>(v: &Vector<D>) -> [f64; 3] {
    let mut out = [0.0; 3];
    out[..D].copy_from_slice(v.as_slice());
    out
}

fn remove(path: &std::path::Path) -> OutputResult<()> {
    std::fs::remove_file(path).map_err(|e| OutputError::io(path, e))
}

/// A new file at `path` holding `frames` (without extra arrays).
fn file_with(path: &std::path::Path, frames: &[(f64, Particles<2>)]) -> OutputResult<ParticleFile> {
    let mut file = ParticleFile::create(path, &[])?;
    for (t, p) in frames {
        file.write_frame(*t, p, &[])?;
    }
    Ok(file)
}

#[test]
fn round_trip_2d_changing_counts() -> OutputResult<()> {
    let path = test_path("round_trip_2d.vtkhdf");
    let frames = frames_2d();
    {
        let file = file_with(&path, &frames)?;
        assert_eq!(file.frame_count(), 3);
        assert_eq!(file.times()?, vec![0.0, 0.25, 0.5]);
    }
    assert_eq!(read_times(&path)?, vec![0.0, 0.25, 0.5]);
    for (i, (t, p)) in frames.iter().enumerate() {
        assert_eq!(read_frame(&path, i)?, expected(*t, p), "frame {i}");
    }
    assert!(matches!(
        read_frame(&path, 3),
        Err(OutputError::Invalid { .. })
    ));
    remove(&path)
}

#[test]
fn round_trip_3d() -> OutputResult<()> {
    let path = test_path("round_trip_3d.vtkhdf");
    let p = particles::<3>(6, 2.0);
    ParticleFile::create(&path, &[])?.write_frame(1.5, &p, &[])?;
    assert_eq!(read_times(&path)?, vec![1.5]);
    assert_eq!(read_frame(&path, 0)?, expected(1.5, &p));
    remove(&path)
}

#[test]
fn readable_while_open_and_after_each_frame() -> OutputResult<()> {
    let path = test_path("while_open.vtkhdf");
    let frames = frames_2d();
    let mut file = ParticleFile::create(&path, &[])?;
    assert_eq!(read_times(&path)?, Vec::<f64>::new());
    for (i, (t, p)) in frames.iter().enumerate() {
        file.write_frame(*t, p, &[])?;
        assert_eq!(read_times(&path)?.len(), i + 1);
        assert_eq!(read_frame(&path, i)?, expected(*t, p));
    }
    drop(file);
    remove(&path)
}

#[test]
fn append_and_truncate_for_resume() -> OutputResult<()> {
    let path = test_path("resume.vtkhdf");
    let frames = frames_2d();
    drop(file_with(&path, &frames)?);
    // Resume from a checkpoint at t = 0.3: frame 2 (t = 0.5) is stale.
    let replacement = particles::<2>(6, 100.0);
    {
        let mut file = ParticleFile::open_append(&path)?;
        assert_eq!(file.frame_count(), 3);
        file.truncate_after(0.3)?;
        assert_eq!(file.frame_count(), 2);
        file.write_frame(0.5, &replacement, &[])?;
        file.write_frame(0.75, &frames[0].1, &[])?;
    }
    assert_eq!(read_times(&path)?, vec![0.0, 0.25, 0.5, 0.75]);
    assert_eq!(read_frame(&path, 0)?, expected(0.0, &frames[0].1));
    assert_eq!(read_frame(&path, 1)?, expected(0.25, &frames[1].1));
    assert_eq!(read_frame(&path, 2)?, expected(0.5, &replacement));
    assert_eq!(read_frame(&path, 3)?, expected(0.75, &frames[0].1));
    {
        let mut file = ParticleFile::open_append(&path)?;
        file.truncate_after(10.0)?; // keeps everything
        assert_eq!(file.frame_count(), 4);
        file.truncate_after(-1.0)?; // drops everything
        assert_eq!(file.frame_count(), 0);
        file.write_frame(2.0, &frames[1].1, &[])?;
    }
    assert_eq!(read_times(&path)?, vec![2.0]);
    assert_eq!(read_frame(&path, 0)?, expected(2.0, &frames[1].1));
    remove(&path)
}

#[test]
fn uncommitted_frame_data_is_ignored_and_trimmed() -> OutputResult<()> {
    let path = test_path("partial.vtkhdf");
    let frames = frames_2d();
    {
        // Simulate a crash after the third frame's data went out but before NSteps was bumped.
        let mut file = file_with(&path, &frames)?;
        file.set_committed_frames(2)?;
    }
    assert_eq!(read_times(&path)?, vec![0.0, 0.25]);
    {
        let mut file = ParticleFile::open_append(&path)?;
        assert_eq!(file.frame_count(), 2);
        assert_eq!(file.point_rows(), 8);
        file.write_frame(0.5, &frames[0].1, &[])?;
    }
    assert_eq!(read_frame(&path, 2)?, expected(0.5, &frames[0].1));
    remove(&path)
}

#[test]
fn empty_frame_and_errors() -> OutputResult<()> {
    let path = test_path("empty.vtkhdf");
    let mut file = ParticleFile::create(&path, &[])?;
    file.write_frame(0.0, &Particles::<2>::default(), &[])?;
    let mut bad = particles::<2>(3, 0.0);
    bad.pressure.pop();
    assert!(matches!(
        file.write_frame(0.1, &bad, &[]),
        Err(OutputError::Invalid { .. })
    ));
    drop(file);
    assert_eq!(read_frame(&path, 0)?, FrameData::default());
    remove(&path)?;

    let missing = test_path("missing.vtkhdf");
    assert!(matches!(
        ParticleFile::open_append(&missing),
        Err(OutputError::Hdf5 { .. })
    ));
    assert!(read_times(&missing).is_err());
    Ok(())
}

/// The point data arrays of a file without extra arrays: those of every earlier file, which the
/// field list must keep (their order and types are checked by VTK, `tests/vtkhdf_reader.py`).
#[test]
fn point_data_arrays_are_the_fields_the_frames_write() -> OutputResult<()> {
    let path = test_path("arrays.vtkhdf");
    ParticleFile::create(&path, &[])?.write_frame(0.0, &particles::<2>(3, 0.0), &[])?;
    let file = hdf5::File::open(&path).map_err(|e| OutputError::hdf5(&path, "test", e))?;
    let names = |group: &str| -> OutputResult<Vec<String>> {
        let mut names = file.group(group).and_then(|g| g.member_names()).map_err(|e| OutputError::hdf5(&path, "test", e))?;
        names.sort();
        Ok(names)
    };
    let mut arrays = ["velocity", "pressure", "number_density", "kind", "free_surface"];
    arrays.sort();
    assert_eq!(names("VTKHDF/PointData")?, arrays);
    assert_eq!(names("VTKHDF/Steps/PointDataOffsets")?, arrays);
    drop(file);
    remove(&path)
}

fn extra_arrays() -> [ExtraArray; 2] {
    [ExtraArray::new("shifting", Element::Vector), ExtraArray::new("corrective", Element::Scalar)]
}

/// Writes `p` at `time` with the extra arrays of [`extra_arrays`], given in the other order.
fn write_with_extra<const D: usize>(file: &mut ParticleFile, time: f64, p: &Particles<D>) -> OutputResult<()> {
    let (vectors, scalars) = (extra_vectors(p), extra_scalars(p));
    file.write_frame(time, p, &[("corrective", Column::Scalar(&scalars)), ("shifting", Column::Vector(&vectors))])
}

/// What `read_frame` must return for `p` written by [`write_with_extra`]: the extra arrays by name.
fn expected_with_extra<const D: usize>(time: f64, p: &Particles<D>) -> FrameData {
    let extra = vec![
        ExtraData { name: "corrective".into(), values: FrameColumn::Scalar(extra_scalars(p)) },
        ExtraData { name: "shifting".into(), values: FrameColumn::Vector(extra_vectors(p).iter().map(pad).collect()) },
    ];
    FrameData { extra, ..expected(time, p) }
}

#[test]
fn extra_arrays_round_trip_and_resume() -> OutputResult<()> {
    let path = test_path("extra.vtkhdf");
    let frames = frames_2d();
    {
        let mut file = ParticleFile::create(&path, &extra_arrays())?;
        assert_eq!(file.extra_arrays(), ["shifting", "corrective"]);
        for (t, p) in &frames {
            write_with_extra(&mut file, *t, p)?;
        }
    }
    for (i, (t, p)) in frames.iter().enumerate() {
        assert_eq!(read_frame(&path, i)?, expected_with_extra(*t, p), "frame {i}");
    }
    {
        let mut file = ParticleFile::open_append(&path)?;
        assert_eq!(file.extra_arrays(), ["corrective", "shifting"], "by name once reopened");
        file.truncate_after(0.3)?;
        write_with_extra(&mut file, 0.5, &frames[0].1)?;
    }
    assert_eq!(read_times(&path)?, vec![0.0, 0.25, 0.5]);
    assert_eq!(read_frame(&path, 2)?, expected_with_extra(0.5, &frames[0].1));
    let p3 = particles::<3>(4, 5.0);
    let path_3d = test_path("extra_3d.vtkhdf");
    write_with_extra(&mut ParticleFile::create(&path_3d, &extra_arrays())?, 1.0, &p3)?;
    assert_eq!(read_frame(&path_3d, 0)?, expected_with_extra(1.0, &p3));
    remove(&path_3d)?;
    remove(&path)
}

#[test]
fn extra_arrays_must_be_declared_and_given_whole() -> OutputResult<()> {
    let path = test_path("extra_errors.vtkhdf");
    for names in [&["pressure"][..], &["position"], &[""], &["a/b"], &["twice", "twice"]] {
        let extra: Vec<_> = names.iter().map(|n| ExtraArray::new(*n, Element::Scalar)).collect();
        assert!(matches!(ParticleFile::create(&path, &extra), Err(OutputError::Invalid { .. })), "{names:?}");
    }
    let p = particles::<2>(3, 0.0);
    let (scalars, short, vectors) = (extra_scalars(&p), vec![1.0; 2], extra_vectors(&p));
    let mut file = ParticleFile::create(&path, &extra_arrays())?;
    let bad: [&[(&str, Column<'_, 2>)]; 5] = [
        &[],
        &[("corrective", Column::Scalar(&scalars))],
        &[("corrective", Column::Scalar(&short)), ("shifting", Column::Vector(&vectors))],
        &[("corrective", Column::Vector(&vectors)), ("shifting", Column::Vector(&vectors))],
        &[("corrective", Column::Scalar(&scalars)), ("shifting", Column::Vector(&vectors)), ("other", Column::Scalar(&scalars))],
    ];
    for (k, extra) in bad.iter().enumerate() {
        assert!(matches!(file.write_frame(0.0, &p, extra), Err(OutputError::Invalid { .. })), "case {k}");
    }
    assert_eq!(file.frame_count(), 0, "nothing written");
    let mut plain = ParticleFile::create(&test_path("plain.vtkhdf"), &[])?;
    let given = [("corrective", Column::Scalar(&scalars))];
    assert!(matches!(plain.write_frame(0.0, &p, &given), Err(OutputError::Invalid { .. })));
    remove(plain.path())?;
    drop(file);
    remove(&path)
}
