//! Neighbour search: a uniform cell grid built by counting sort, giving neighbour lists in blocks.
//!
//! Cells have a side of at least the cut-off, so all neighbours of a particle lie in its own
//! cell and the 3^D cells around it. Particles are sorted into cells by a stable counting sort
//! (no per-cell `Vec`), with a copy of their positions in that order, so the cells around a
//! particle are scanned as 3^(D−1) contiguous runs of memory (the three cells along x are
//! adjacent in the sort). The lists are built in one parallel pass over blocks of consecutive
//! particles, each block by one task in a fixed order into its own storage, so the result does
//! not depend on the number of threads. All storage is kept between rebuilds.

use rayon::prelude::*;

use crate::model::particles::Vector;
use crate::model::space::Space;

/// Particles per block of the neighbour lists, each built by one rayon task: a few thousand
/// candidate checks per task.
const PARTICLES_PER_TASK: usize = 128;

/// Particles binned into cells: `order[cell_start[c]..cell_start[c + 1]]` are the particles of
/// cell `c`, in increasing index, and `sorted_position[k]` is the position of `order[k]`.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    cells: [usize; D],
    cell_size: [f64; D],
    origin: [f64; D],
    periodic: [bool; D],
    cell_of: Vec<usize>,
    cell_start: Vec<usize>,
    order: Vec<usize>,
    sorted_position: Vec<Vector<D>>,
    /// Counting-sort cursor, kept to avoid an allocation per rebuild.
    next: Vec<usize>,
}

impl<const D: usize> Default for CellGrid<D> {
    fn default() -> Self {
        Self {
            cells: [1; D],
            cell_size: [1.0; D],
            origin: [0.0; D],
            periodic: [false; D],
            cell_of: Vec::new(),
            cell_start: Vec::new(),
            order: Vec::new(),
            sorted_position: Vec::new(),
            next: Vec::new(),
        }
    }
}

/// Up to three distinct cell coordinates along one axis: the cell of a point and its two
/// neighbours, dropped outside a bounded axis and wrapped (without repeats) along a periodic one.
#[derive(Clone, Copy)]
struct Around {
    coords: [usize; 3],
    len: usize,
}

impl Around {
    fn new(centre: usize, n: usize, periodic: bool) -> Self {
        let mut around = Self { coords: [0; 3], len: 0 };
        for delta in [-1i64, 0, 1] {
            let c = centre as i64 + delta;
            let c = if periodic {
                c.rem_euclid(n as i64) as usize
            } else if (0..n as i64).contains(&c) {
                c as usize
            } else {
                continue;
            };
            // With fewer than three cells along a periodic axis, offsets wrap onto one cell.
            if !around.coords[..around.len].contains(&c) {
                around.coords[around.len] = c;
                around.len += 1;
            }
        }
        around
    }

    fn as_slice(&self) -> &[usize] {
        &self.coords[..self.len]
    }
}

impl<const D: usize> CellGrid<D> {
    /// Bins `positions` (all inside `space`) with cells of side ≥ `cutoff`.
    pub fn build(positions: &[Vector<D>], space: &Space<D>, cutoff: f64) -> Self {
        let mut grid = Self::default();
        grid.rebuild(positions, space, cutoff);
        grid
    }

    /// As [`CellGrid::build`], reusing this grid's memory.
    pub fn rebuild(&mut self, positions: &[Vector<D>], space: &Space<D>, cutoff: f64) {
        for k in 0..D {
            let length = space.max[k] - space.min[k];
            // A periodic axis needs whole cells over the period; a bounded one gets a margin.
            let n = if space.periodic[k] {
                ((length / cutoff).floor() as usize).max(1)
            } else {
                ((length / cutoff).floor() as usize + 1).max(1)
            };
            self.cells[k] = n;
            self.cell_size[k] = if space.periodic[k] { length / n as f64 } else { cutoff.max(length / n as f64) };
            self.origin[k] = space.min[k];
            self.periodic[k] = space.periodic[k];
        }
        let total: usize = self.cells.iter().product();
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.par_extend(positions.par_iter().map(|x| self.cell_index(x)));
        self.cell_of = cell_of;
        self.cell_start.clear();
        self.cell_start.resize(total + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c + 1] += 1;
        }
        for c in 0..total {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.order.clear();
        self.order.resize(positions.len(), 0);
        self.next.clear();
        self.next.extend_from_slice(&self.cell_start[..total]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.order[self.next[c]] = i;
            self.next[c] += 1;
        }
        self.sorted_position.clear();
        self.sorted_position.par_extend(self.order.par_iter().map(|&i| positions[i]));
    }

    fn cell_coords(&self, x: &Vector<D>) -> [usize; D] {
        let mut coords = [0; D];
        for k in 0..D {
            let c = ((x[k] - self.origin[k]) / self.cell_size[k]).floor();
            coords[k] = (c.max(0.0) as usize).min(self.cells[k] - 1);
        }
        coords
    }

    fn cell_index(&self, x: &Vector<D>) -> usize {
        self.flatten(&self.cell_coords(x))
    }

    fn flatten(&self, coords: &[usize; D]) -> usize {
        let mut index = 0;
        for k in (0..D).rev() {
            index = index * self.cells[k] + coords[k];
        }
        index
    }

    /// Calls `visit(k, x_j)` for every particle j = `order[k]` in the cells around `x` (each
    /// cell once), a superset of the particles within the cut-off of `x`. The cells are visited
    /// in the order of their offsets (x fastest, −1, 0, +1), along x in runs of adjacent cells,
    /// which are contiguous in the sort.
    #[inline]
    fn for_each_near_sorted(&self, x: &Vector<D>, mut visit: impl FnMut(usize, &Vector<D>)) {
        let centre = self.cell_coords(x);
        let around: [Around; D] = std::array::from_fn(|k| Around::new(centre[k], self.cells[k], self.periodic[k]));
        // Runs along axis 0: one run of up to three adjacent cells unless the axis wraps.
        let first = around[0].as_slice();
        let contiguous = first.windows(2).all(|w| w[1] == w[0] + 1);
        let rows: usize = around[1..].iter().map(|a| a.len).product();
        for row in 0..rows {
            let mut rest = row;
            let mut coords = [0usize; D];
            for k in 1..D {
                let a = around[k].as_slice();
                coords[k] = a[rest % a.len()];
                rest /= a.len();
            }
            let mut run = |lo: usize, hi: usize| {
                coords[0] = lo;
                let c_lo = self.flatten(&coords);
                let (from, to) = (self.cell_start[c_lo], self.cell_start[c_lo + hi - lo + 1]);
                for k in from..to {
                    visit(k, &self.sorted_position[k]);
                }
            };
            if contiguous {
                run(first[0], first[first.len() - 1]);
            } else {
                for &c in first {
                    run(c, c);
                }
            }
        }
    }

    /// Calls `visit(j)` for every particle in the cells around `x` (each cell once): a superset
    /// of the particles within the cut-off of `x`.
    pub fn for_each_near(&self, x: &Vector<D>, mut visit: impl FnMut(usize)) {
        self.for_each_near_sorted(x, |k, _| visit(self.order[k]));
    }
}

/// Neighbour lists, built in one pass: the particles are split into blocks of
/// [`PARTICLES_PER_TASK`] consecutive indices, and each block's lists are written by one task into
/// the block's own compressed-row storage. Each particle's list is ordered by cell then index and
/// the blocks are fixed by the indices alone, so the lists do not depend on the number of
/// threads; each block's storage is kept between rebuilds.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    blocks: Vec<Block>,
    len: usize,
    cutoff: f64,
}

/// The lists of one block: those of its k-th particle are `indices[offsets[k]..offsets[k + 1]]`.
#[derive(Clone, Debug, Default)]
struct Block {
    offsets: Vec<usize>,
    indices: Vec<usize>,
}

impl NeighbourList {
    /// All pairs closer than `cutoff` (self excluded), found through `grid`.
    pub fn build<const D: usize>(
        positions: &[Vector<D>],
        space: &Space<D>,
        grid: &CellGrid<D>,
        cutoff: f64,
    ) -> Self {
        let mut list = Self::default();
        list.rebuild(positions, space, grid, cutoff);
        list
    }

    /// As [`NeighbourList::build`], reusing this list's memory.
    pub fn rebuild<const D: usize>(
        &mut self,
        positions: &[Vector<D>],
        space: &Space<D>,
        grid: &CellGrid<D>,
        cutoff: f64,
    ) {
        self.cutoff = cutoff;
        let cutoff2 = cutoff * cutoff;
        let n = positions.len();
        debug_assert_eq!(grid.order.len(), n, "the grid is of these positions");
        self.len = n;
        self.blocks.resize_with(n.div_ceil(PARTICLES_PER_TASK), Block::default);
        self.blocks.par_iter_mut().enumerate().for_each(|(b, block)| {
            block.offsets.clear();
            block.indices.clear();
            block.offsets.push(0);
            for i in b * PARTICLES_PER_TASK..((b + 1) * PARTICLES_PER_TASK).min(n) {
                grid.for_each_near_sorted(&positions[i], |k, x_j| {
                    let j = grid.order[k];
                    if j != i && space.displacement(&positions[i], x_j).norm_squared() < cutoff2 {
                        block.indices.push(j);
                    }
                });
                block.offsets.push(block.indices.len());
            }
        });
    }

    /// The neighbours of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[usize] {
        let block = &self.blocks[i / PARTICLES_PER_TASK];
        let k = i % PARTICLES_PER_TASK;
        &block.indices[block.offsets[k]..block.offsets[k + 1]]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Total number of (directed) pairs.
    pub fn pair_count(&self) -> usize {
        self.blocks.iter().map(|block| block.indices.len()).sum()
    }

    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }
}

/// The oracle: every pair checked, O(N²). Lists are sorted by index.
pub fn brute_force<const D: usize>(positions: &[Vector<D>], space: &Space<D>, cutoff: f64) -> Vec<Vec<usize>> {
    (0..positions.len())
        .map(|i| {
            (0..positions.len())
                .filter(|&j| j != i && space.displacement(&positions[i], &positions[j]).norm() < cutoff)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn check<const D: usize>(positions: &[Vector<D>], space: &Space<D>, cutoff: f64) {
        let grid = CellGrid::build(positions, space, cutoff);
        let list = NeighbourList::build(positions, space, &grid, cutoff);
        let oracle = brute_force(positions, space, cutoff);
        for (i, expected) in oracle.iter().enumerate() {
            let mut found = list.of(i).to_vec();
            found.sort_unstable();
            assert_eq!(&found, expected, "neighbours of particle {i}");
        }
    }

    fn random_cloud<const D: usize>(n: usize, space: &Space<D>, seed: u64) -> Vec<Vector<D>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| Vector::<D>::from_fn(|k, _| rng.random_range(space.min[k]..space.max[k])))
            .collect()
    }

    #[test]
    fn random_clouds_match_brute_force_2d_and_3d() {
        let space2 = Space::new(Vector::<2>::new(-1.0, 0.0), Vector::<2>::new(1.0, 0.5), [false; 2]);
        check(&random_cloud(800, &space2, 1), &space2, 0.07);
        let space3 = Space::new(Vector::<3>::zeros(), Vector::<3>::new(1.0, 0.6, 0.4), [false; 3]);
        check(&random_cloud(800, &space3, 2), &space3, 0.15);
    }

    #[test]
    fn periodic_clouds_match_brute_force() {
        let space2 = Space::new(Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.5), [true, false]);
        check(&random_cloud(600, &space2, 3), &space2, 0.08);
        // Two cells only along the periodic axis: offsets wrap onto the same cell.
        let narrow = Space::new(Vector::<2>::zeros(), Vector::<2>::new(0.25, 1.0), [true, false]);
        check(&random_cloud(300, &narrow, 4), &narrow, 0.1);
        let space3 = Space::new(Vector::<3>::zeros(), Vector::<3>::repeat(0.5), [true, true, false]);
        check(&random_cloud(600, &space3, 5), &space3, 0.12);
    }

    #[test]
    fn lattice_matches_brute_force() {
        // Pairs at exactly the cut-off distance are the hard case for a lattice.
        let l0 = 0.1;
        let positions: Vec<Vector<2>> = (0..20 * 20)
            .map(|k| Vector::<2>::new((k % 20) as f64 * l0, (k / 20) as f64 * l0))
            .collect();
        let space = Space::new(Vector::<2>::repeat(-0.05), Vector::<2>::repeat(2.0), [false; 2]);
        check(&positions, &space, 3.1 * l0);
        let positions3: Vec<Vector<3>> = (0..8 * 8 * 8)
            .map(|k| Vector::<3>::new((k % 8) as f64, (k / 8 % 8) as f64, (k / 64) as f64) * l0)
            .collect();
        let space3 = Space::new(Vector::<3>::repeat(-0.05), Vector::<3>::repeat(1.0), [false; 3]);
        check(&positions3, &space3, 2.1 * l0);
    }
}
