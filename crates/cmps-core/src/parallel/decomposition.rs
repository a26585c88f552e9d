//! The domain cut into one box per rank by orthogonal recursive bisection (ORB).
//!
//! A group of P ranks owns a box. If P > 1, the box is cut across its longest axis (the lowest
//! such axis on a tie) at a bin boundary, the ⌊P/2⌋ ranks below the cut and the ⌈P/2⌉ above;
//! the cut is the boundary where the share of particles below comes nearest to ⌊P/2⌋/P. Both
//! halves are cut again the same way until each box holds one rank. The counts come from a
//! histogram of the particles along the axis, which the caller supplies: on one
//! process it counts every particle, across ranks it is the sum of the ranks' own histograms
//! (one reduction per cut), so every rank computes the same cuts.
//!
//! Cuts lie on a grid of spacing `bin` from the domain's minimum corner: the particle spacing l0
//! in a run, so that a cut can balance the counts to about one particle layer (with bins of the
//! interaction radius, 3.1 l0, the SPHERIC tank at 64 ranks was 22 % out of balance; with l0, 6 %;
//! docs/scaling.md). The boxes tile the domain: every point of it has exactly one
//! owner ([`Decomposition::owner`]), which is why a particle is never lost or duplicated when it
//! moves to another rank.
//!
//! A rank needs, besides its own particles, every particle within the interaction radius r of
//! its box: its halo ([`Decomposition::halo_ranks`]). Along a periodic axis the distance to a box
//! is that of the nearest image, as the neighbour search measures it.

use crate::model::particles::Vector;
use crate::model::space::Space;

/// Why the domain cannot be cut for this many ranks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecompositionError {
    #[error("no ranks to decompose for")]
    NoRanks,
    #[error("a box of {bins} bin(s) cannot be cut for {ranks} ranks: use fewer ranks")]
    TooFewBins { bins: usize, ranks: usize },
    #[error("the cuts' grid spacing must be positive and finite and the domain at most {MAX_BINS} of it across, got {bin} m")]
    BadBin { bin: f64 },
}

/// An axis-aligned box: `min ≤ x < max` (the domain's own maximum included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region<const D: usize> {
    pub min: Vector<D>,
    pub max: Vector<D>,
}

/// Bins along one axis at most: a grid finer than this is a mistake, not a resolution.
const MAX_BINS: usize = 1 << 24;

/// The halo reaches this share beyond the radius: a point at the radius to within rounding is in
/// it whichever way its distance is rounded (a superset of the halo costs nothing).
const HALO_MARGIN: f64 = 1e-9;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Node {
    /// The box of one rank.
    Leaf { rank: usize },
    /// Points with x[axis] < at belong to the subtree `below`, the others to `above`.
    Cut { axis: usize, at: f64, below: usize, above: usize },
}

/// One box per rank, from recursive bisection.
#[derive(Clone, Debug, PartialEq)]
pub struct Decomposition<const D: usize> {
    space: Space<D>,
    /// The tree of cuts, the root first; each node's region alongside.
    nodes: Vec<(Node, Region<D>)>,
    /// `boxes[rank]`: the region the rank owns.
    boxes: Vec<Region<D>>,
}

impl<const D: usize> Decomposition<D> {
    /// Cuts `space` for `ranks` ranks on a grid of spacing `bin`. `histogram(region, axis, bins)`
    /// returns the number of particles in `region` in each of the `bins` bins along `axis`,
    /// the first bin starting at `region.min[axis]`.
    pub fn balance(
        space: &Space<D>,
        bin: f64,
        ranks: usize,
        histogram: &mut impl FnMut(&Region<D>, usize, usize) -> Vec<u64>,
    ) -> Result<Self, DecompositionError> {
        if ranks == 0 {
            return Err(DecompositionError::NoRanks);
        }
        let widest = (0..D).map(|k| space.max[k] - space.min[k]).fold(0.0, f64::max);
        if !(bin.is_finite() && bin > 0.0 && widest / bin <= MAX_BINS as f64) {
            return Err(DecompositionError::BadBin { bin });
        }
        let mut decomposition = Self { space: *space, nodes: Vec::new(), boxes: vec![Region { min: space.min, max: space.max }; ranks] };
        let whole = Region { min: space.min, max: space.max };
        decomposition.cut(whole, 0, ranks, bin, histogram)?;
        Ok(decomposition)
    }

    /// The decomposition of `positions` (all in `space`) counted on this process.
    pub fn balance_points(space: &Space<D>, bin: f64, ranks: usize, positions: &[Vector<D>]) -> Result<Self, DecompositionError> {
        Self::balance(space, bin, ranks, &mut |region, axis, bins| local_histogram(space, positions, region, axis, bins, bin))
    }

    /// Adds the subtree of `ranks` ranks from `first` owning `region`; returns its node index.
    fn cut(
        &mut self,
        region: Region<D>,
        first: usize,
        ranks: usize,
        bin: f64,
        histogram: &mut impl FnMut(&Region<D>, usize, usize) -> Vec<u64>,
    ) -> Result<usize, DecompositionError> {
        let index = self.nodes.len();
        if ranks == 1 {
            self.nodes.push((Node::Leaf { rank: first }, region));
            self.boxes[first] = region;
            return Ok(index);
        }
        // The longest axis with at least two cells; the others in order of length.
        let mut axes: Vec<usize> = (0..D).collect();
        axes.sort_by(|&a, &b| (region.max[b] - region.min[b]).total_cmp(&(region.max[a] - region.min[a])));
        let Some((axis, bins)) = axes.iter().map(|&k| (k, bin_count(&region, k, bin))).find(|&(_, bins)| bins >= 2) else {
            return Err(DecompositionError::TooFewBins { bins: (0..D).map(|k| bin_count(&region, k, bin).max(1)).product(), ranks });
        };
        let below_ranks = ranks / 2;
        let counts = histogram(&region, axis, bins);
        let total: u64 = counts.iter().sum();
        // Each side keeps at least as many bins as it has ranks (bins across the cut times those
        // of the other axes), so that it can be cut again.
        let across: usize = (0..D).filter(|&k| k != axis).map(|k| bin_count(&region, k, bin).max(1)).product();
        let lowest = below_ranks.div_ceil(across).max(1);
        let highest = bins.saturating_sub((ranks - below_ranks).div_ceil(across).max(1));
        if lowest > highest {
            return Err(DecompositionError::TooFewBins { bins: bins * across, ranks });
        }
        // The boundary after bin k nearest the target share; on a tie, the one nearest the
        // middle (an empty stretch of the domain leaves many boundaries equally good).
        let target = total as f64 * below_ranks as f64 / ranks as f64;
        let middle = bins as f64 * below_ranks as f64 / ranks as f64;
        let mut best = (f64::INFINITY, f64::INFINITY, lowest);
        let mut below: u64 = counts[..lowest - 1].iter().sum();
        for k in lowest..=highest {
            below += counts[k - 1];
            let miss = (below as f64 - target).abs();
            let off_middle = (k as f64 - middle).abs();
            if miss < best.0 || (miss == best.0 && off_middle < best.1) {
                best = (miss, off_middle, k);
            }
        }
        let cut = best.2;
        let at = region.min[axis] + cut as f64 * bin;
        let (mut lower, mut upper) = (region, region);
        lower.max[axis] = at;
        upper.min[axis] = at;
        self.nodes.push((Node::Cut { axis, at, below: 0, above: 0 }, region));
        let below_node = self.cut(lower, first, below_ranks, bin, histogram)?;
        let above_node = self.cut(upper, first + below_ranks, ranks - below_ranks, bin, histogram)?;
        self.nodes[index].0 = Node::Cut { axis, at, below: below_node, above: above_node };
        Ok(index)
    }

    pub fn ranks(&self) -> usize {
        self.boxes.len()
    }

    /// The region rank `rank` owns.
    pub fn region(&self, rank: usize) -> &Region<D> {
        &self.boxes[rank]
    }

    /// The rank that owns the point `x` (inside the domain).
    pub fn owner(&self, x: &Vector<D>) -> usize {
        let mut node = 0;
        loop {
            match self.nodes[node].0 {
                Node::Leaf { rank } => return rank,
                Node::Cut { axis, at, below, above } => node = if x[axis] < at { below } else { above },
            }
        }
    }

    /// Calls `visit(rank)` for every rank other than the owner of `x` whose region lies within
    /// `radius` of `x`: the ranks that need the particle at `x` in their halo.
    pub fn halo_ranks(&self, x: &Vector<D>, radius: f64, mut visit: impl FnMut(usize)) {
        let owner = self.owner(x);
        let reach = radius * (1.0 + HALO_MARGIN);
        let mut stack = vec![0usize];
        while let Some(node) = stack.pop() {
            let (kind, region) = &self.nodes[node];
            if distance_squared(&self.space, x, region) > reach * reach {
                continue;
            }
            match *kind {
                Node::Leaf { rank } => {
                    if rank != owner {
                        visit(rank);
                    }
                }
                Node::Cut { below, above, .. } => {
                    stack.push(above);
                    stack.push(below);
                }
            }
        }
    }

    /// The load imbalance of `counts` (particles per rank): the largest over the mean, minus one.
    pub fn imbalance(counts: &[u64]) -> f64 {
        let total: u64 = counts.iter().sum();
        if total == 0 {
            return 0.0;
        }
        let mean = total as f64 / counts.len() as f64;
        *counts.iter().max().unwrap_or(&0) as f64 / mean - 1.0
    }
}

/// Bins of width `bin` along `axis` in `region` (the last one may be cut short by the domain).
fn bin_count<const D: usize>(region: &Region<D>, axis: usize, bin: f64) -> usize {
    ((region.max[axis] - region.min[axis]) / bin - 1e-9).ceil().max(0.0) as usize
}

/// The histogram [`Decomposition::balance`] asks for, over the points of this process.
pub fn local_histogram<const D: usize>(
    space: &Space<D>,
    positions: &[Vector<D>],
    region: &Region<D>,
    axis: usize,
    bins: usize,
    bin: f64,
) -> Vec<u64> {
    let mut counts = vec![0u64; bins];
    for x in positions.iter().filter(|x| contains(space, region, x)) {
        let k = ((x[axis] - region.min[axis]) / bin).floor().max(0.0) as usize;
        counts[k.min(bins - 1)] += 1;
    }
    counts
}

/// Whether `x` is in `region`: `min ≤ x < max`, and `x = max` where the region ends at the
/// domain's maximum (as the tree's `x < at` tests route such a point).
fn contains<const D: usize>(space: &Space<D>, region: &Region<D>, x: &Vector<D>) -> bool {
    (0..D).all(|k| x[k] >= region.min[k] && (x[k] < region.max[k] || (x[k] == region.max[k] && region.max[k] == space.max[k])))
}

/// The squared distance from `x` to `region`, to the nearest periodic image along periodic axes.
fn distance_squared<const D: usize>(space: &Space<D>, x: &Vector<D>, region: &Region<D>) -> f64 {
    (0..D)
        .map(|k| {
            let gap = |y: f64| (region.min[k] - y).max(y - region.max[k]).max(0.0);
            let d = if space.periodic[k] {
                let period = space.max[k] - space.min[k];
                gap(x[k]).min(gap(x[k] - period)).min(gap(x[k] + period))
            } else {
                gap(x[k])
            };
            d * d
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud<const D: usize>(n: usize, space: &Space<D>, seed: u64) -> Vec<Vector<D>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| Vector::<D>::from_fn(|k, _| rng.random_range(space.min[k]..space.max[k]))).collect()
    }

    #[test]
    fn every_point_has_one_owner_whose_region_holds_it() {
        let space = Space::new(Vector::<2>::new(-0.3, 0.0), Vector::<2>::new(1.7, 0.5), [true, false]);
        let points = cloud(3000, &space, 1);
        for ranks in [1, 2, 3, 5, 8] {
            let d = Decomposition::balance_points(&space, 0.05, ranks, &points).unwrap();
            for x in &points {
                let owner = d.owner(x);
                assert!(contains(&space, d.region(owner), x), "{ranks} ranks: {x:?} outside its owner {owner}'s region");
                let holders = (0..ranks).filter(|&r| {
                    let b = d.region(r);
                    (0..2).all(|k| x[k] >= b.min[k] && x[k] < b.max[k])
                });
                assert_eq!(holders.count(), 1, "{ranks} ranks: {x:?} in more than one region");
            }
        }
    }

    /// Cutting at bin boundaries, each rank's count can miss the mean by at most the particles
    /// of one bin slab per cut: 3000 points over 40 slabs of 0.05 m are 75 a slab, against a mean
    /// of 375 at 8 ranks; three levels of cuts.
    const IMBALANCE_BOUND_8: f64 = 3.0 * 75.0 / 375.0;

    #[test]
    fn the_cuts_balance_the_counts() {
        let space = Space::new(Vector::<2>::zeros(), Vector::<2>::new(2.0, 0.5), [false; 2]);
        let points = cloud(3000, &space, 2);
        let d = Decomposition::balance_points(&space, 0.05, 8, &points).unwrap();
        let mut counts = vec![0u64; 8];
        for x in &points {
            counts[d.owner(x)] += 1;
        }
        let imbalance = Decomposition::<2>::imbalance(&counts);
        assert!(imbalance < IMBALANCE_BOUND_8, "counts {counts:?}, imbalance {imbalance}");
        // A dam-break column: the particles fill the left quarter, and so do most ranks' boxes.
        let column: Vec<_> = points.iter().map(|x| Vector::<2>::new(x[0] * 0.25, x[1])).collect();
        let d = Decomposition::balance_points(&space, 0.05, 4, &column).unwrap();
        assert!((0..4).all(|r| d.region(r).min[0] < 0.5), "{:?}", (0..4).map(|r| *d.region(r)).collect::<Vec<_>>());
    }

    /// The distance from `x` to `region` the long way: the nearest point of the region to each
    /// periodic image of `x`, measured with the space's minimum-image displacement.
    fn distance_by_images(space: &Space<3>, x: &Vector<3>, region: &Region<3>) -> f64 {
        let mut best = f64::INFINITY;
        for image in 0..27 {
            let mut y = *x;
            let mut shift = image;
            for k in 0..3 {
                let s = (shift % 3) as f64 - 1.0;
                shift /= 3;
                if !space.periodic[k] && s != 0.0 {
                    continue;
                }
                y[k] += s * (space.max[k] - space.min[k]);
            }
            let nearest = Vector::<3>::from_fn(|k, _| y[k].clamp(region.min[k], region.max[k]));
            best = best.min((nearest - y).norm());
        }
        best
    }

    #[test]
    fn halo_ranks_are_the_regions_within_the_radius_also_across_a_periodic_axis() {
        let space = Space::new(Vector::<3>::zeros(), Vector::<3>::new(1.0, 0.6, 0.4), [true, false, true]);
        let points = cloud(4000, &space, 3);
        let radius = 0.08;
        let d = Decomposition::balance_points(&space, 0.04, 6, &points).unwrap();
        let halo = |x: &Vector<3>| {
            let mut found = Vec::new();
            d.halo_ranks(x, radius, |r| found.push(r));
            found.sort_unstable();
            found
        };
        for x in points.iter().take(400) {
            let expected: Vec<usize> =
                (0..d.ranks()).filter(|&r| r != d.owner(x) && distance_by_images(&space, x, d.region(r)) <= radius).collect();
            assert_eq!(halo(x), expected, "at {x:?}");
        }
        // What the halo is for: every neighbour of a particle of another rank is sent there.
        for (i, x) in points.iter().enumerate().take(400) {
            for y in &points {
                let owner = d.owner(y);
                if owner != d.owner(x) && space.displacement(x, y).norm() < radius {
                    assert!(halo(x).contains(&owner), "particle {i} is a neighbour on rank {owner} but not in its halo");
                }
            }
        }
    }

    #[test]
    fn too_many_ranks_for_the_bins_is_an_error() {
        let space = Space::new(Vector::<2>::zeros(), Vector::<2>::new(0.1, 0.1), [false; 2]);
        let err = Decomposition::balance_points(&space, 0.05, 8, &[]).unwrap_err();
        assert!(matches!(err, DecompositionError::TooFewBins { .. }), "{err}");
        assert_eq!(Decomposition::balance_points(&space, 0.05, 0, &[]).unwrap_err(), DecompositionError::NoRanks);
        for bin in [0.0, -0.05, f64::NAN, f64::INFINITY, 1e-12] {
            let err = Decomposition::balance_points(&space, bin, 2, &[]).unwrap_err();
            assert!(matches!(err, DecompositionError::BadBin { .. }), "bin {bin}: {err}");
        }
    }

    #[test]
    fn every_bin_can_hold_a_rank_even_where_the_particles_crowd_one_end() {
        // Four bins for four ranks, every particle in the last one: the cuts must leave each
        // rank a bin rather than fail on a lopsided first cut.
        let space = Space::new(Vector::<2>::zeros(), Vector::<2>::new(0.2, 0.05), [false; 2]);
        let crowd = vec![Vector::<2>::new(0.19, 0.02); 10];
        for points in [crowd, Vec::new()] {
            let d = Decomposition::balance_points(&space, 0.05, 4, &points).unwrap();
            let widths: Vec<f64> = (0..4).map(|r| d.region(r).max[0] - d.region(r).min[0]).collect();
            assert!(widths.iter().all(|&w| (w - 0.05).abs() < 1e-12), "{widths:?}");
        }
    }
}
