//! Sample frames for the particle file's tests and for the `vtk_fixture` example, which includes
//! this file (`#[path]`), so the fixtures VTK checks are the frames the unit tests check. The
//! including module provides `Kind`, `Particles` and `Vector`.

use super::{Kind, Particles, Vector};

/// `n` particles whose fields all differ and depend on `seed`, with every kind and both surface
/// flags.
pub fn particles<const D: usize>(n: usize, seed: f64) -> Particles<D> {
    let mut p = Particles::<D>::default();
    for i in 0..n {
        let x = i as f64 + seed;
        let pos = Vector::<D>::from_fn(|d, _| x * 0.1 + d as f64 + 1.0 / 3.0);
        let vel = Vector::<D>::from_fn(|d, _| -x * 0.01 - d as f64 * 1e-7);
        p.push(pos, vel, Kind::ALL[i % Kind::ALL.len()]);
        p.pressure[i] = 1000.0 * x + 0.125;
        p.number_density[i] = 6.5 - x * 1e-3;
        p.free_surface[i] = i % 2 == 1;
    }
    p
}

/// Three 2D frames of changing particle counts, with their times.
pub fn frames_2d() -> Vec<(f64, Particles<2>)> {
    vec![(0.0, particles(5, 0.0)), (0.25, particles(3, 7.0)), (0.5, particles(4, 11.0))]
}

/// A vector per particle for an extra array, differing from the particles' own fields.
pub fn extra_vectors<const D: usize>(p: &Particles<D>) -> Vec<Vector<D>> {
    p.position.iter().map(|x| x.map(|c| 2.0 - c * 0.5)).collect()
}

/// A scalar per particle for an extra array.
pub fn extra_scalars<const D: usize>(p: &Particles<D>) -> Vec<f64> {
    p.pressure.iter().map(|x| x * 1e-3 - 0.75).collect()
}
