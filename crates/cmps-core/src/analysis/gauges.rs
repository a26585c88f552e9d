//! Wave gauges: the free-surface height at fixed x ([`surface_height`]), and the rows of
//! DIR/gauges.csv, written every step of a run (`output.gauges`) or measured again from a run's
//! frames ([`crate::analysis::remeasure::gauges`]), in the same columns either way.

use crate::model::particles::{Kind, Particles, Vector};

/// The columns of a gauges file: the time, then the surface at each gauge position x.
pub fn gauge_columns(positions: &[f64]) -> Vec<String> {
    std::iter::once("time".to_string()).chain(positions.iter().map(|x| format!("surface_at_x={x}"))).collect()
}

/// One row of a gauges file: the time, then the surface at each gauge.
pub fn gauge_row(time: f64, heights: impl IntoIterator<Item = f64>) -> Vec<f64> {
    std::iter::once(time).chain(heights).collect()
}

/// The free surface at each gauge position ([`surface_height`]).
pub fn surface_heights<'a, const D: usize>(particles: &'a Particles<D>, positions: &'a [f64], l0: f64) -> impl Iterator<Item = f64> + 'a {
    positions.iter().map(move |&x| surface_height(particles, x, l0))
}

/// Free-surface height at a wave gauge at `x` (2D): the window |x' − x| < GAUGE_BINS·l0/2 is cut
/// into bins one spacing wide; the surface in a bin is its highest water particle plus l0/2
/// (particle centres sit half a spacing below the surface they stand for), and the gauge reads
/// the mean over the bins. Averaging bins takes out most of the ±l0/2 jitter of a single column,
/// and taking the top (not the water area per length) keeps the dilated particles of a crest
/// from reading low. Spray (a particle with fewer than GAUGE_MIN_NEIGHBOURS water neighbours
/// within 1.5 l0) is not water. NaN if the window holds no water.
pub fn surface_height<const D: usize>(particles: &Particles<D>, x: f64, l0: f64) -> f64 {
    let half_width = 0.5 * GAUGE_BINS as f64 * l0;
    let near: Vec<Vector<D>> = (0..particles.len())
        .filter(|&i| particles.kind[i] == Kind::Fluid && (particles.position[i][0] - x).abs() < half_width + 1.5 * l0)
        .map(|i| particles.position[i])
        .collect();
    let mut top = [f64::NEG_INFINITY; GAUGE_BINS];
    for p in &near {
        let offset = p[0] - (x - half_width);
        if !(0.0..2.0 * half_width).contains(&offset) {
            continue;
        }
        let neighbours = near.iter().filter(|q| (*q - p).norm() < 1.5 * l0).count() - 1;
        if neighbours >= GAUGE_MIN_NEIGHBOURS {
            let bin = ((offset / l0) as usize).min(GAUGE_BINS - 1);
            top[bin] = top[bin].max(p[D - 1] + 0.5 * l0);
        }
    }
    let filled: Vec<f64> = top.into_iter().filter(|t| t.is_finite()).collect();
    if filled.is_empty() { f64::NAN } else { filled.iter().sum::<f64>() / filled.len() as f64 }
}

/// Bins of a gauge's window: six spacings, short against a wave (a solitary wave's width ≈ 2/k
/// is tens of spacings) and enough bins to average the jitter.
const GAUGE_BINS: usize = 6;
/// A particle of the water surface has at least this many water neighbours within 1.5 l0 (a
/// flat surface gives 2 beside and 3 below); spray has fewer.
const GAUGE_MIN_NEIGHBOURS: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;

    /// A still block of water on the lattice, particle centres at (i + ½) l0, up to y = depth.
    fn still_water(columns: usize, rows: usize, l0: f64) -> Particles<2> {
        let mut p = Particles::<2>::default();
        for i in 0..columns {
            for j in 0..rows {
                p.push(Vector::<2>::new((i as f64 + 0.5) * l0, (j as f64 + 0.5) * l0), Vector::<2>::zeros(), Kind::Fluid);
            }
        }
        p
    }

    #[test]
    fn a_still_surface_reads_its_depth_and_a_dry_window_nan() {
        let l0 = 0.5;
        let water = still_water(20, 4, l0);
        // The top particles sit half a spacing under the surface y = 4 l0 = 2.
        assert_eq!(surface_height(&water, 5.0, l0), 2.0);
        assert!(surface_height(&water, 40.0, l0).is_nan());
        assert_eq!(gauge_row(0.25, surface_heights(&water, &[5.0, 40.0], l0)).len(), 3);
    }

    #[test]
    fn spray_above_the_surface_is_not_water() {
        let l0 = 0.5;
        let mut water = still_water(20, 4, l0);
        water.push(Vector::<2>::new(5.25, 4.0), Vector::<2>::zeros(), Kind::Fluid);
        assert_eq!(surface_height(&water, 5.0, l0), 2.0);
    }

    #[test]
    fn columns_name_each_position() {
        assert_eq!(gauge_columns(&[1.5, 2.0]), ["time", "surface_at_x=1.5", "surface_at_x=2"]);
    }
}
