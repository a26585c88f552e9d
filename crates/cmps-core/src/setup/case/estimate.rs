//! The size of a case before it is built: about how many particles its regions and walls make
//! and how much memory the run needs, so that an absurd case is refused with the estimate
//! instead of failing an allocation.

use super::{Case, Region, Wall};

/// Bytes of state per particle beyond its `d` vectors: pressure and number density (f64), kind
/// and free-surface flag (one byte each); plus 2d f64 for position and velocity.
const STATE_BYTES_FIXED: f64 = 18.0;
/// Per-step scratch per particle beyond its `d` vectors: n*, the PPE source, p̂ (f64), the keep
/// flag (byte), the cell grid's cell index and order (usize each); plus 3d f64 for the
/// acceleration, the pressure gradient and the collision guard's velocity change.
const SCRATCH_BYTES_FIXED: f64 = 41.0;
/// Per neighbour within the largest radius: its index in the neighbour list (usize), its entry
/// in the assembled PPE matrix (u32 row, f64 value), and the multigrid hierarchy's share (the
/// coarse Galerkin matrices). Set from a measurement: the 2D dam break at 999 084 particles (30
/// neighbours each) peaked at 1 600 bytes per particle (docs/performance.md),
/// (1 600 − 139)/30 = 48.7 per neighbour once the state and scratch above are taken off.
const BYTES_PER_NEIGHBOUR: f64 = 49.0;
/// Per cell of a grid: its start offset and the counting sort's working copy (usize each).
const BYTES_PER_CELL: f64 = 16.0;
/// Cell side of the wall builder's de-duplication grid, × l0 (half a spacing, over the walls'
/// bounding box): the finest grid of a run.
const WALL_GRID_CELL: f64 = 0.5;
/// Memory assumed available where /proc/meminfo cannot be read.
pub const FALLBACK_MEMORY_BYTES: f64 = 16.0 * GIB;
const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// What a case will need: [`Case::estimate_size`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeEstimate {
    /// Particles of the fluid regions and of the walls (with their dummy layers).
    pub particles: f64,
    /// Of which fluid.
    pub fluid: f64,
    /// The largest wall: its index and its particle count (wall and dummy layers).
    pub largest_wall: Option<(usize, f64)>,
    /// Lattice neighbours of a particle within the largest radius (π R² in 2D, 4πR³/3 in 3D).
    pub neighbours: f64,
    /// Bytes per particle: state, scratch and neighbour lists.
    pub bytes_per_particle: f64,
    /// Cells of the finest cell grid over the domain.
    pub cells: f64,
    /// Total bytes: particles × bytes per particle + cells × bytes per cell.
    pub bytes: f64,
}

impl Case {
    /// Estimates the size of the run from the shapes alone (nothing is allocated). Items with
    /// invalid vectors (reported by [`Case::problems`]) are skipped; the result may be infinite.
    pub fn estimate_size(&self) -> SizeEstimate {
        let d = self.domain.dimension;
        let l0 = self.particles.spacing;
        let fluid: f64 = self.fluid.region.iter().map(|r| region_particles(r, d, l0)).sum();
        let per_wall: Vec<f64> = self.wall.iter().map(|w| wall_particles(w, d, l0)).collect();
        let particles = fluid + per_wall.iter().sum::<f64>();
        let largest_wall = per_wall.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1));
        let radius = self.largest_radius() / l0;
        let neighbours = if d == 3 { 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3) } else { std::f64::consts::PI * radius * radius };
        let df = d as f64;
        let bytes_per_particle =
            16.0 * df + STATE_BYTES_FIXED + 24.0 * df + SCRATCH_BYTES_FIXED + BYTES_PER_NEIGHBOUR * neighbours;
        // The neighbour grid over the domain (cells of the largest radius), and the wall
        // builder's over the walls' bounding box.
        let domain_cells: f64 = if self.domain.min.len() == d && self.domain.max.len() == d {
            (0..d).map(|k| ((self.domain.max[k] - self.domain.min[k]).abs() / (radius * l0)).floor() + 1.0).product()
        } else {
            1.0
        };
        let wall_cells: f64 = match wall_bounds(&self.wall, d) {
            Some((min, max)) => {
                let margin = 2.0 * l0 * (1.0 + self.wall.iter().map(|w| w.wall_layers as f64 + w.dummy_layers as f64).fold(0.0, f64::max));
                (0..d).map(|k| ((max[k] - min[k] + 2.0 * margin) / (WALL_GRID_CELL * l0)).floor() + 1.0).product()
            }
            None => 0.0,
        };
        let cells = domain_cells + wall_cells;
        let bytes = particles * bytes_per_particle + cells * BYTES_PER_CELL;
        SizeEstimate { particles, fluid, largest_wall, neighbours, bytes_per_particle, cells, bytes }
    }
}

/// Lattice points of a region: its volume over l0^d (a box counts its partial rows in full).
fn region_particles(region: &Region, d: usize, l0: f64) -> f64 {
    match region {
        Region::Box { min, max, .. } if min.len() == d && max.len() == d => {
            (0..d).map(|k| ((max[k] - min[k]) / l0).max(0.0).floor() + 1.0).product()
        }
        Region::Circle { radius, .. } => {
            let r = radius.abs() / l0;
            if d == 3 { 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) } else { std::f64::consts::PI * r * r }
        }
        _ => 0.0,
    }
}

/// Wall and dummy particles: the wall surface over l0^(d−1), times the layers, on the surface
/// grown by the layers' thickness. An STL wall counts none: its file is read only when the
/// particles are built.
fn wall_particles(wall: &Wall, d: usize, l0: f64) -> f64 {
    let layers = wall.wall_layers as f64 + wall.dummy_layers as f64;
    let thickness = 2.0 * layers * l0;
    if let Some(points) = &wall.polyline {
        let length: f64 = points
            .windows(2)
            .filter(|p| p[0].len() == d && p[1].len() == d)
            .map(|p| (0..d).map(|k| (p[1][k] - p[0][k]).powi(2)).sum::<f64>().sqrt())
            .sum();
        return layers * ((length + thickness) / l0 + points.len() as f64);
    }
    if let Some(solid) = &wall.solid_box {
        if solid.min.len() != d || solid.max.len() != d {
            return 0.0;
        }
        let e: Vec<f64> = (0..d).map(|k| (solid.max[k] - solid.min[k]).abs()).collect();
        let surface = if d == 3 { 2.0 * (e[0] * e[1] + e[1] * e[2] + e[0] * e[2]) } else { 2.0 * (e[0] + e[1]) };
        return layers * surface / l0.powi(d as i32 - 1) + layers.powi(d as i32);
    }
    let Some(tank) = &wall.tank else { return 0.0 };
    if tank.min.len() != d || tank.max.len() != d {
        return 0.0;
    }
    let e: Vec<f64> = (0..d).map(|k| (tank.max[k] - tank.min[k]).abs() + thickness).collect();
    let surface = if d == 3 { e[0] * e[1] + 2.0 * (e[0] + e[1]) * e[2] } else { e[0] + 2.0 * e[1] };
    layers * surface / l0.powi(d as i32 - 1)
}

/// The bounding box of the walls' surfaces (polyline vertices, tank and box corners).
fn wall_bounds(walls: &[Wall], d: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let corners = walls.iter().flat_map(|w| {
        let tank = w.tank.iter().flat_map(|t| [&t.min, &t.max]);
        let solid = w.solid_box.iter().flat_map(|b| [&b.min, &b.max]);
        w.polyline.iter().flatten().chain(tank).chain(solid).collect::<Vec<_>>()
    });
    let mut bounds: Option<(Vec<f64>, Vec<f64>)> = None;
    for p in corners.filter(|p| p.len() == d) {
        let (min, max) = bounds.get_or_insert_with(|| (p.clone(), p.clone()));
        for k in 0..d {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    bounds
}

/// Memory the run may use, in bytes, and where that figure comes from: `MemAvailable` of
/// /proc/meminfo, or [`FALLBACK_MEMORY_BYTES`].
pub fn available_memory() -> (f64, &'static str) {
    let from_meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|text| {
        let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
        let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib * 1024.0)
    });
    match from_meminfo {
        Some(bytes) => (bytes, "MemAvailable in /proc/meminfo"),
        None => (FALLBACK_MEMORY_BYTES, "the fixed cap used where /proc/meminfo cannot be read"),
    }
}

/// The problem of a case too large for `available` bytes, or `None`.
pub(super) fn too_large(estimate: &SizeEstimate, available: f64, source: &str) -> Option<(String, String)> {
    if estimate.bytes.is_finite() && estimate.bytes <= available {
        return None;
    }
    // Name the key of the largest part: the grid, the fluid, or the largest wall.
    let grid = estimate.cells * BYTES_PER_CELL;
    let fluid = estimate.fluid * estimate.bytes_per_particle;
    let (wall_index, wall) = estimate.largest_wall.map_or((0, 0.0), |(i, n)| (i, n * estimate.bytes_per_particle));
    let key = if grid >= fluid.max(wall) {
        "domain".to_string()
    } else if wall > fluid {
        format!("wall[{wall_index}]")
    } else {
        "particles.spacing".to_string()
    };
    Some((
        key,
        format!(
            "the case needs about {:.3e} particles ({:.3e} fluid, the rest wall and dummy) of {:.0} bytes each \
             (~{:.0} neighbours within the largest radius) and {:.3e} grid cells: about {:.3e} GiB, \
             more than the {:.1} GiB of memory available ({source}); use a larger spacing or a smaller case",
            estimate.particles,
            estimate.fluid,
            estimate.bytes_per_particle,
            estimate.neighbours,
            estimate.cells,
            estimate.bytes / GIB,
            available / GIB,
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dam_break(spacing: f64) -> Case {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/dam_break_2d.toml")).unwrap();
        let mut case = Case::from_toml_str(&text).unwrap();
        case.particles.spacing = spacing;
        case
    }

    /// The estimate counts lattice points of the shapes, so it may differ from the particles
    /// built (walls remove fluid near them, corners are shared) by this fraction.
    const COUNT_TOLERANCE: f64 = 0.25;

    #[test]
    fn the_estimate_is_close_to_the_particles_built() {
        let case = dam_break(0.01);
        let built = crate::scheme::Simulation::<2>::new(&case).unwrap().particles.len() as f64;
        let estimate = case.estimate_size();
        assert!(
            (estimate.particles - built).abs() <= COUNT_TOLERANCE * built,
            "estimated {} particles, built {built}",
            estimate.particles
        );
        assert!((estimate.neighbours - 30.2).abs() < 0.1, "π 3.1² ≈ 30.2 neighbours, got {}", estimate.neighbours);
    }

    #[test]
    fn a_tiny_spacing_is_refused_with_the_estimate() {
        let case = dam_break(1e-7);
        let problems = case.problems();
        let p = problems.iter().find(|p| p.message.contains("memory")).expect("a memory problem");
        assert_eq!(p.key, "particles.spacing");
        assert!(p.message.contains("e12 particles"), "{}", p.message);
        assert!(too_large(&dam_break(0.004).estimate_size(), FALLBACK_MEMORY_BYTES, "test").is_none());
    }
}
