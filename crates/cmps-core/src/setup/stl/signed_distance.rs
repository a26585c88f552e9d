//! The signed distance to a closed surface near it, and its side far from it, on a uniform grid
//! of cells over the surface's bounding box.
//!
//! A cell is *near* when its centre lies within half a diagonal plus `reach` of the surface, at
//! distance d_c. It keeps the triangles within d_c plus two half diagonals of its centre, and
//! among them is the closest triangle of every point in the cell: that point is at most half a
//! diagonal from the centre, so its closest triangle is within d_c plus half a diagonal of it,
//! hence within d_c plus two half diagonals of the centre. So the distance in a near cell is
//! exact, with its sign from the pseudonormals ([`Surface::signed_distance_among`]).
//!
//! A *far* cell is farther than `reach` from the surface everywhere, and holds none of it:
//! face-adjacent far cells make pieces of space that the surface does not cut, each wholly inside
//! or wholly outside, decided once at one of its cells' centres by the exact distance over every
//! triangle. The grid reaches `reach` plus two cells beyond the surface's bounding box, so a
//! point beyond it is outside and far.

use super::surface::{Point, Surface};

/// The most cells a grid has: a finer one is coarsened to this (a cell takes 8 bytes).
const MAX_CELLS: usize = 1 << 22;
/// Slack on the radii, × the cell size, for the round-off of cell coordinates.
const RADIUS_SLACK: f64 = 1e-9;

#[derive(Clone, Copy, Debug)]
enum Cell {
    /// The index of its list of triangles.
    Near(u32),
    /// Whether it is inside the surface.
    Far(bool),
}

/// What [`SignedDistance::at`] knows of a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distance {
    /// The exact signed distance [m], positive outside (it may exceed the reach).
    Near(f64),
    /// Farther than the reach from the surface, on this side of it.
    Far { inside: bool },
}

/// A closed surface with its grid of near and far cells.
#[derive(Clone, Debug)]
pub struct SignedDistance {
    surface: Surface,
    /// The lower corner of the grid.
    min: Point,
    /// The side of a cell [m].
    h: f64,
    counts: [usize; 3],
    cells: Vec<Cell>,
    /// The near cells' flat indices, in grid order.
    near: Vec<usize>,
    /// The near cells' triangles, as compressed rows: those of near cell n are
    /// `triangles[starts[n]..starts[n + 1]]`, in ascending order.
    starts: Vec<usize>,
    triangles: Vec<u32>,
}

impl SignedDistance {
    /// The grid over `surface` with cells of side `cell` [m] (or larger, to stay within
    /// MAX_CELLS), exact within `reach` [m] of the surface.
    pub fn new(surface: Surface, reach: f64, cell: f64) -> Self {
        let (lo, hi) = surface.bounds();
        let mut h = cell;
        let (min, counts) = loop {
            let pad = reach + 2.0 * h;
            let counts: [usize; 3] = std::array::from_fn(|k| ((hi[k] - lo[k] + 2.0 * pad) / h).ceil() as usize + 1);
            let total = counts.iter().map(|&n| n as f64).product::<f64>();
            if total <= MAX_CELLS as f64 {
                break (lo.add_scalar(-pad), counts);
            }
            h *= (total / MAX_CELLS as f64).cbrt() * 1.01;
        };
        let total: usize = counts.iter().product();
        let half_diagonal = 0.5 * 3f64.sqrt() * h;
        let near_radius = half_diagonal + reach + RADIUS_SLACK * h;
        let list_radius = 3.0 * half_diagonal + reach + RADIUS_SLACK * h;
        let mut grid = Self { surface, min, h, counts, cells: Vec::new(), near: Vec::new(), starts: vec![0], triangles: Vec::new() };

        // Each cell centre's distance to the surface, where it is within the near radius.
        let mut nearest = vec![f64::INFINITY; total];
        for t in 0..grid.surface.len() {
            grid.for_each_cell_within(t, near_radius, |_| true, |flat, distance| nearest[flat] = nearest[flat].min(distance));
        }
        // The near cells, numbered in grid order.
        grid.cells = nearest.iter().map(|&d| if d <= near_radius { Cell::Near(0) } else { Cell::Far(false) }).collect();
        for (flat, cell) in grid.cells.iter_mut().enumerate() {
            if let Cell::Near(n) = cell {
                *n = grid.near.len() as u32;
                grid.near.push(flat);
            }
        }
        // Their lists: the triangles within two half diagonals of the centre's own distance (a
        // triangle farther is farther from every point of the cell than the closest one), as a
        // counting sort of the (near cell, triangle) pairs.
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for t in 0..grid.surface.len() {
            let cells = &grid.cells;
            let is_near = |flat: usize| matches!(cells[flat], Cell::Near(_));
            grid.for_each_cell_within(t, list_radius, is_near, |flat, distance| {
                if let Cell::Near(n) = cells[flat]
                    && distance <= nearest[flat] + 2.0 * half_diagonal + RADIUS_SLACK * h
                {
                    pairs.push((n, t as u32));
                }
            });
        }
        drop(nearest);
        let mut starts = vec![0usize; grid.near.len() + 1];
        for &(n, _) in &pairs {
            starts[n as usize + 1] += 1;
        }
        for n in 0..grid.near.len() {
            starts[n + 1] += starts[n];
        }
        let mut cursor = starts.clone();
        grid.triangles = vec![0; pairs.len()];
        for &(n, t) in &pairs {
            grid.triangles[cursor[n as usize]] = t;
            cursor[n as usize] += 1;
        }
        grid.starts = starts;
        drop(pairs);

        // The side of each piece of face-adjacent far cells, from its first cell's centre.
        let mut seen = vec![false; total];
        let mut queue = Vec::new();
        for seed in 0..total {
            if seen[seed] || matches!(grid.cells[seed], Cell::Near(_)) {
                continue;
            }
            let inside = grid.surface.signed_distance(&grid.centre(grid.unflat(seed))) < 0.0;
            seen[seed] = true;
            queue.push(seed);
            while let Some(flat) = queue.pop() {
                grid.cells[flat] = Cell::Far(inside);
                let index = grid.unflat(flat);
                for k in 0..3 {
                    for step in [-1isize, 1] {
                        let mut next = index;
                        let moved = index[k] as isize + step;
                        if moved < 0 || moved >= counts[k] as isize {
                            continue;
                        }
                        next[k] = moved as usize;
                        let next = grid.flat(next);
                        if !seen[next] && matches!(grid.cells[next], Cell::Far(_)) {
                            seen[next] = true;
                            queue.push(next);
                        }
                    }
                }
            }
        }
        grid
    }

    /// Calls `visit(cell, distance)` for every cell that `wanted` accepts whose centre is within
    /// `radius` of triangle t, with the centre's distance to it.
    fn for_each_cell_within(&self, t: usize, radius: f64, wanted: impl Fn(usize) -> bool, mut visit: impl FnMut(usize, f64)) {
        let [a, b, c] = self.surface.triangle(t);
        let (low, high) = (a.inf(&b).inf(&c).add_scalar(-radius), a.sup(&b).sup(&c).add_scalar(radius));
        let range: [(usize, usize); 3] = std::array::from_fn(|k| {
            let (first, last) = lattice_indices(low[k], high[k], self.min[k], self.h);
            let (first, last) = (first.max(0.0) as usize, last.min(self.counts[k] as f64 - 1.0));
            (first, if last < first as f64 { first } else { last as usize + 1 })
        });
        for k in range[2].0..range[2].1 {
            for j in range[1].0..range[1].1 {
                for i in range[0].0..range[0].1 {
                    let flat = self.flat([i, j, k]);
                    if !wanted(flat) {
                        continue;
                    }
                    let distance = self.surface.closest(t, &self.centre([i, j, k])).distance_squared.sqrt();
                    if distance <= radius {
                        visit(flat, distance);
                    }
                }
            }
        }
    }

    fn flat(&self, index: [usize; 3]) -> usize {
        index[0] + self.counts[0] * (index[1] + self.counts[1] * index[2])
    }

    fn unflat(&self, flat: usize) -> [usize; 3] {
        [flat % self.counts[0], (flat / self.counts[0]) % self.counts[1], flat / (self.counts[0] * self.counts[1])]
    }

    fn centre(&self, index: [usize; 3]) -> Point {
        self.min + Point::from_fn(|k, _| (index[k] as f64 + 0.5) * self.h)
    }

    /// The flat index of the cell holding p, if p is inside the grid.
    pub fn cell_of(&self, p: &Point) -> Option<usize> {
        let mut index = [0; 3];
        for k in 0..3 {
            let i = ((p[k] - self.min[k]) / self.h).floor();
            if !(i >= 0.0 && i < self.counts[k] as f64) {
                return None;
            }
            index[k] = i as usize;
        }
        Some(self.flat(index))
    }

    /// The near cells, in grid order: flat index and centre.
    pub fn near_cells(&self) -> Vec<(usize, Point)> {
        self.near.iter().map(|&flat| (flat, self.centre(self.unflat(flat)))).collect()
    }

    /// The side of a cell [m].
    pub fn cell_size(&self) -> f64 {
        self.h
    }

    /// The signed distance of p where it is within the reach, else its side.
    pub fn at(&self, p: &Point) -> Distance {
        match self.cell_of(p).map(|flat| self.cells[flat]) {
            None => Distance::Far { inside: false },
            Some(Cell::Far(inside)) => Distance::Far { inside },
            Some(Cell::Near(n)) => {
                let list = &self.triangles[self.starts[n as usize]..self.starts[n as usize + 1]];
                Distance::Near(self.surface.signed_distance_among(p, list.iter().map(|&t| t as usize)))
            }
        }
    }

    /// The surface.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }
}

/// The first and last indices k whose points origin + (k + ½)·step lie in [lo, hi], along one
/// axis of a lattice whose points sit half a step from its corner `origin` (the grid's cell
/// centres, the particles' lattice): ⌈(lo − origin)/step − ½⌉ and ⌊(hi − origin)/step − ½⌋, as
/// floats (the first above the last when none does).
pub fn lattice_indices(lo: f64, hi: f64, origin: f64, step: f64) -> (f64, f64) {
    (((lo - origin) / step - 0.5).ceil(), ((hi - origin) / step - 0.5).floor())
}

#[cfg(test)]
mod tests {
    use super::super::surface::fixtures::*;
    use super::super::surface::{INSIDE_WINDING, winding_number};
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Where the grid says near, its distance against the brute force over every triangle: both
    /// are the distance to a closest triangle by the same code, so the same bits, unless
    /// round-off leaves the closest triangle off the cell's list (within RADIUS_SLACK) and the
    /// grid finds one a few ulps (1.1e-16 at 0.5 m) farther.
    const SAME_DISTANCE: f64 = 1e-15;
    /// The capped grid's distance 1 mm inside the top face: its round-off at 1 m, with room.
    const FACE_ROUND_OFF: f64 = 1e-12;

    /// Against the brute force over every triangle: the grid's distance where it says near is
    /// the same (within SAME_DISTANCE), a point within the reach is never called far, and a far
    /// point's side is the winding number's.
    #[test]
    fn grid_distances_and_sides_match_the_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (vertices, triangles) in [l_shape(), icosphere(Point::new(0.5, 0.5, 0.15), 0.4, 3)] {
            let surface = Surface::new(vertices.clone(), &triangles).unwrap();
            let (min, max) = surface.bounds();
            let reach = 0.08;
            let grid = SignedDistance::new(surface.clone(), reach, 0.05);
            let (mut near, mut far) = (0, 0);
            for _ in 0..5000 {
                let p = Point::from_fn(|k, _| rng.random_range(min[k] - 0.3..max[k] + 0.3));
                let exact = surface.signed_distance(&p);
                match grid.at(&p) {
                    Distance::Near(d) => {
                        assert!((d - exact).abs() <= SAME_DISTANCE, "{p:?}: grid {d}, brute force {exact}");
                        near += 1;
                    }
                    Distance::Far { inside } => {
                        assert!(exact.abs() > reach, "{p:?} is {exact} from the surface, within the reach {reach}, but called far");
                        assert_eq!(inside, winding_number(&vertices, &triangles, &p) > INSIDE_WINDING, "{p:?}: far side");
                        far += 1;
                    }
                }
            }
            assert!(near > 500 && far > 500, "{near} near and {far} far samples");
        }
    }

    /// A fine cell on a large surface is coarsened to at most MAX_CELLS cells.
    #[test]
    fn the_grid_is_capped() {
        let (vertices, triangles) = cuboid(Point::zeros(), Point::new(1.0, 1.0, 1.0));
        let grid = SignedDistance::new(Surface::new(vertices, &triangles).unwrap(), 0.004, 0.001);
        assert!(grid.cells.len() <= MAX_CELLS && grid.cells.len() > MAX_CELLS / 2, "{} cells", grid.cells.len());
        assert_eq!(grid.at(&Point::new(0.5, 0.5, 0.5)), Distance::Far { inside: true });
        match grid.at(&Point::new(0.5, 0.5, 0.999)) {
            Distance::Near(d) => assert!((d + 0.001).abs() < FACE_ROUND_OFF, "distance {d}"),
            far => panic!("a point 1 mm inside the top face is {far:?}"),
        }
    }
}
