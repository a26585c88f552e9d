//! Walls from STL surfaces (3D): a closed triangulated surface read from a file, its wall and
//! dummy layers on the l0 lattice along its normal, on the side that is solid (inside the
//! surface of an obstacle, outside that of a container), and the fluid behind it left out.
//!
//! Let δ(x) be the distance of a point from the surface, positive on the solid side. A lattice
//! point origin + (k + ½)·l0 is in layer j = ⌈δ/l0⌉ − 1, the band j·l0 < δ ≤ (j + 1)·l0, and is
//! kept for j < wall_layers + dummy_layers: the first wall_layers layers are wall particles, the
//! rest dummy ones. These are the 2D polyline's layers at offsets (j + ½)·l0, read the other way
//! round: the polyline places points on offset curves, here the lattice points are sorted into
//! bands, so every particle sits on the fluid's lattice (when their origins agree). On a plane
//! face aligned with the lattice the two coincide; a box-shaped surface gives the particles of
//! `box = { min, max }`. Along a curved surface the lattice's staircase puts particles anywhere
//! within their band, and where the surface is concave seen from the fluid (a container's
//! corner) the bands are rounded about the edge, as distances from it are, where a tank's
//! layers are square (`docs/geometry.md` on the limits). A fluid point with
//! δ > −WALL_CLEARANCE·l0 (behind the surface or within the clearance of it) is not created.
//!
//! δ is exact near the surface and its sign from the pseudonormals of the closest feature
//! (`surface`), found through a grid of cells (`signed_distance`).

mod read;
mod signed_distance;
mod surface;
#[cfg(test)]
mod temp_file;

use std::path::Path;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::setup::case::{Inside, StlSurface};
use signed_distance::{Distance, SignedDistance, lattice_indices};
pub use surface::Point;
use surface::Surface;

/// An STL wall, read, placed, checked and filled: its layers, and where fluid may be.
#[derive(Clone, Debug)]
pub struct StlWall {
    distance: SignedDistance,
    inside: Inside,
    /// The lattice is origin + (k + ½)·l0.
    origin: Point,
    /// The lattice points of the layers, each with its layer.
    layers: Vec<(Point, usize)>,
}

impl StlWall {
    /// Reads the surface of `[[wall]] stl` (whose key is `key`, `wall[n].stl`), scales and moves
    /// it, checks it is a closed surface, and fills its `layers` layers at spacing `l0` [m]. An
    /// error names `key.file` and the file, and says what is wrong (`key.scale` if a vertex is
    /// not finite once placed).
    pub fn load(stl: &StlSurface, key: &str, l0: f64, layers: usize) -> Result<Self> {
        let path = Path::new(&stl.file);
        let fail = |message: String| Error::case(format!("{key}.file"), format!("{}: {message}", path.display()));
        let mesh = read::read(path).map_err(fail)?;
        let point = |v: &Option<Vec<f64>>| v.as_ref().filter(|v| v.len() == 3).map(|v| Point::new(v[0], v[1], v[2]));
        let translate = point(&stl.translate).unwrap_or_else(Point::zeros);
        let vertices: Vec<Point> = mesh.vertices.iter().map(|v| v * stl.scale + translate).collect();
        if let Some(v) = vertices.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
            return Err(Error::case(
                format!("{key}.scale"),
                format!(
                    "{}: the file's vertex {:?} is not finite once scaled by {:e} and moved by `translate`: `scale` or `translate` is too large",
                    path.display(),
                    mesh.vertices[v].as_slice(),
                    stl.scale
                ),
            ));
        }
        let surface = Surface::new(vertices, &mesh.triangles).map_err(|e| fail(e.to_string()))?;
        let origin = point(&stl.lattice_origin).unwrap_or_else(|| surface.bounds().0);
        let depth = layers as f64 * l0;
        let distance = SignedDistance::new(surface, depth, l0.max(depth / 2.0));
        let mut wall = Self { distance, inside: stl.inside, origin, layers: Vec::new() };
        wall.layers = wall.fill(l0, layers);
        if wall.layers.is_empty() {
            return Err(fail(format!(
                "no lattice point lies within {depth} m of the surface on its solid side: it is thinner than the spacing ({l0} m), or between the lattice's points"
            )));
        }
        Ok(wall)
    }

    /// The lattice points of the layers, each with its layer (0 the wall layer next to the
    /// surface), in a fixed order.
    pub fn layers(&self) -> &[(Point, usize)] {
        &self.layers
    }

    /// A signed distance (positive outside the surface) as the depth δ on the solid side.
    fn depth(&self, signed: f64) -> f64 {
        match self.inside {
            Inside::Solid => -signed,
            Inside::Fluid => signed,
        }
    }

    /// The lattice points with 0 < δ ≤ layers·l0, each with its layer ⌈δ/l0⌉ − 1, in a fixed
    /// order (the grid's near cells in turn, lattice order within each).
    fn fill(&self, l0: f64, layers: usize) -> Vec<(Point, usize)> {
        let thickness = layers as f64 * l0;
        let half_side = 0.5 * self.distance.cell_size();
        let half_diagonal = 3f64.sqrt() * half_side;
        let in_cell = |&(cell, centre): &(usize, Point)| -> Vec<(Point, usize)> {
            // δ changes by at most the distance moved: a cell whose centre is more than half a
            // diagonal on the fluid side holds no point of the layers.
            match self.distance.at(&centre) {
                Distance::Near(signed) if self.depth(signed) >= -half_diagonal => {}
                _ => return Vec::new(),
            }
            // The lattice indices whose points may lie in the cell (one more each side for the
            // round-off; the cell of each point decides).
            let range: [(i64, i64); 3] = std::array::from_fn(|k| {
                let (first, last) = lattice_indices(centre[k] - half_side, centre[k] + half_side, self.origin[k], l0);
                (first as i64 - 1, last as i64 + 1)
            });
            let mut points = Vec::new();
            for k in range[2].0..=range[2].1 {
                for j in range[1].0..=range[1].1 {
                    for i in range[0].0..=range[0].1 {
                        let x = self.origin + Point::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * l0;
                        if self.distance.cell_of(&x) != Some(cell) {
                            continue;
                        }
                        let Distance::Near(signed) = self.distance.at(&x) else { continue };
                        let depth = self.depth(signed);
                        if depth > 0.0 && depth <= thickness {
                            points.push((x, ((depth / l0).ceil() as usize).clamp(1, layers) - 1));
                        }
                    }
                }
            }
            points
        };
        self.distance.near_cells().par_iter().map(in_cell).collect::<Vec<_>>().concat()
    }

    /// Whether a fluid point lies on the solid side of the surface or within `clearance` [m]
    /// of it (`clearance` must not exceed the depth of the layers).
    pub fn behind(&self, x: &Point, clearance: f64) -> bool {
        match self.distance.at(x) {
            Distance::Near(signed) => self.depth(signed) > -clearance,
            Distance::Far { inside } => inside == (self.inside == Inside::Solid),
        }
    }

    /// The corners of the surface's bounding box [m].
    pub fn bounds(&self) -> (Point, Point) {
        self.distance.surface().bounds()
    }

    /// The volume the surface encloses [m³].
    pub fn volume(&self) -> f64 {
        self.distance.surface().volume()
    }
}

#[cfg(test)]
mod tests {
    use super::surface::fixtures::{cuboid, icosphere};
    use super::temp_file::TempFile;
    use super::*;

    /// An ASCII STL of the triangles, in the file's own units.
    fn ascii(vertices: &[Point], triangles: &[[usize; 3]]) -> String {
        let mut text = String::from("solid test\n");
        for t in triangles {
            text += "facet normal 0 0 0\n outer loop\n";
            for &v in t {
                let p = vertices[v];
                text += &format!("  vertex {:e} {:e} {:e}\n", p.x as f32, p.y as f32, p.z as f32);
            }
            text += " endloop\nendfacet\n";
        }
        text + "endsolid test\n"
    }

    fn stl(file: &TempFile, inside: Inside) -> StlSurface {
        StlSurface { file: file.name(), inside, scale: 1.0, translate: None, lattice_origin: None }
    }

    /// A placed vertex that is not finite (a scale too large for the file's coordinates) names
    /// `scale`.
    #[test]
    fn a_vertex_out_of_range_once_scaled_is_refused() {
        let (vertices, triangles) = cuboid(Point::zeros(), Point::repeat(1.0));
        let file = TempFile::new("huge.stl", ascii(&vertices, &triangles));
        let huge = StlSurface { scale: 1e308, translate: Some(vec![1e308, 0.0, 0.0]), ..stl(&file, Inside::Solid) };
        let message = StlWall::load(&huge, "wall[0].stl", 0.1, 2).unwrap_err().to_string();
        assert!(message.contains("wall[0].stl.scale") && message.contains("is not finite once scaled"), "{message}");
    }

    /// A sphere of radius R = 0.3 m as an icosphere of 5120 triangles (chordal error 0.34 mm),
    /// at l0 = 0.02 m with 1 wall and 3 dummy layers: every particle's distance from the
    /// sphere's analytic surface lies in its layer's band (j·l0, (j + 1)·l0] but for the chordal
    /// error (the mesh is within it of the sphere, so the two distances differ by at most it),
    /// and every lattice point of a band farther than that from its edges is there. Measured: the
    /// particles stray at most 0.23 mm out of their bands, all 8472 within the tolerance.
    #[test]
    fn sphere_layers_lie_in_their_bands_about_the_analytic_surface() {
        let (centre, radius, l0, layers) = (Point::new(0.1, -0.2, 0.3), 0.3, 0.02, 4);
        let (vertices, triangles) = icosphere(centre, radius, 4);
        // The mesh lies between the sphere and the sphere shrunk by the deepest point of a
        // face below it, its circumcentre: R − √(R² − ρ²), ρ the largest circumradius.
        let chordal = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| vertices[v]);
                let (ab, ac) = (b - a, c - a);
                let rho = ab.norm() * ac.norm() * (b - c).norm() / (2.0 * ab.cross(&ac).norm());
                radius - (radius * radius - rho * rho).sqrt()
            })
            .fold(0.0, f64::max);
        // The STL's f32 coordinates move a vertex by up to half an f32 ulp, 3e-8 m here.
        let tolerance = chordal + F32_ROUNDING;
        println!("{} triangles, chordal error {chordal:.3e} m", triangles.len());
        let file = TempFile::new("sphere.stl", ascii(&vertices, &triangles));
        let started = std::time::Instant::now();
        let wall = StlWall::load(&stl(&file, Inside::Solid), "wall[0].stl", l0, layers).unwrap();
        let built = wall.layers();
        println!("{} particles in {:.2} s", built.len(), started.elapsed().as_secs_f64());
        let origin = wall.origin;
        // The extreme vertices lie on the axes through the centre, at ±R, less the f32 rounding.
        assert!((origin - centre.add_scalar(-radius)).amax() <= F32_ROUNDING, "the lattice origin is the bounding box's corner: {origin:?}");
        let mut worst: f64 = 0.0;
        let mut found = std::collections::HashSet::new();
        for (x, layer) in built {
            let depth = radius - (x - centre).norm();
            let (low, high) = (*layer as f64 * l0, (*layer + 1) as f64 * l0);
            worst = worst.max(low - depth).max(depth - high);
            assert!(depth > low - tolerance && depth <= high + tolerance, "{x:?} of layer {layer} is {depth} m deep");
            found.insert(((x - origin) / l0).map(|c| (c - 0.5).round() as i64));
        }
        println!("largest excursion from a band: {worst:.3e} m (tolerance {tolerance:.3e} m)");
        // Brute force over the lattice: points deep inside a band must all be there.
        let n = (2.0 * radius / l0).ceil() as i64 + 1;
        let mut expected = 0;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let x = origin + Point::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * l0;
                    let depth = radius - (x - centre).norm();
                    let in_band = depth > tolerance && depth <= layers as f64 * l0 - tolerance;
                    let near_edge = (1..layers).any(|b| (depth - b as f64 * l0).abs() <= tolerance);
                    if in_band && !near_edge {
                        expected += 1;
                        assert!(found.contains(&nalgebra::Vector3::new(i, j, k)), "lattice point {x:?}, {depth} m deep, is missing");
                    }
                }
            }
        }
        assert!(expected as f64 > CHECKED_FRACTION * built.len() as f64, "{expected} of {} particles checked", built.len());
    }

    /// Half an ulp of f32 at 1 m, the coordinates' rounding in an STL file.
    const F32_ROUNDING: f64 = 6e-8;
    /// The sphere test's brute force leaves out the lattice points within its tolerance (0.34 mm)
    /// of a band's edge: 2.7 mm of the 80 mm depth (both sides of the 3 inner edges, one side of
    /// the outer two), about 3.4 % of the particles; at least this fraction must be checked.
    const CHECKED_FRACTION: f64 = 0.9;

    /// A container (`inside = "fluid"`): the layers lie outside the surface, and fluid is
    /// behind it outside, or within the clearance inside.
    #[test]
    fn a_container_has_its_layers_outside_and_its_fluid_inside() {
        let (l0, layers) = (0.05, 3);
        let (vertices, triangles) = cuboid(Point::zeros(), Point::new(0.4, 0.3, 0.25));
        let file = TempFile::new("container.stl", ascii(&vertices, &triangles));
        let wall = StlWall::load(&stl(&file, Inside::Fluid), "wall[0].stl", l0, layers).unwrap();
        let built = wall.layers();
        // Brute force: lattice points outside the box with their Euclidean distance in a band.
        let distance = |x: &Point| Point::from_fn(|k, _| (-x[k]).max(x[k] - [0.4, 0.3, 0.25][k]).max(0.0)).norm();
        let mut expected = Vec::new();
        for k in -4..10 {
            for j in -4..10 {
                for i in -4..12 {
                    let x = Point::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * l0;
                    let d = distance(&x);
                    if d > 0.0 && d <= layers as f64 * l0 {
                        expected.push(([i, j, k], (d / l0).ceil() as usize - 1));
                    }
                }
            }
        }
        let mut got: Vec<([i64; 3], usize)> = built.iter().map(|(x, layer)| (std::array::from_fn(|k| (x[k] / l0 - 0.5).round() as i64), *layer)).collect();
        got.sort();
        expected.sort();
        assert_eq!(got, expected, "the container's layers differ from the brute force");
        let clearance = 0.25 * l0;
        assert!(!wall.behind(&Point::new(0.2, 0.15, 0.1), clearance));
        assert!(wall.behind(&Point::new(0.2, 0.15, 0.25 - 0.2 * l0), clearance), "within the clearance of the lid");
        assert!(wall.behind(&Point::new(0.2, 0.15, 0.3), clearance), "outside, near");
        assert!(wall.behind(&Point::new(3.0, 0.15, 0.1), clearance), "outside, far");
    }

    /// A thick obstacle (a cube of 20 l0 with 2 layers): the grid's cells in its core are far,
    /// and `behind` takes their side there: a fluid point deep inside is behind the surface, one
    /// in a far cell outside is not (and the other way round for the same cube as a container).
    /// The layers are the cube's 20³ lattice points less the 16³ of its core.
    #[test]
    fn the_core_of_a_thick_obstacle_is_far_and_behind_the_surface() {
        let (l0, layers, side) = (0.05, 2, 1.0);
        let (vertices, triangles) = cuboid(Point::zeros(), Point::repeat(side));
        let file = TempFile::new("thick.stl", ascii(&vertices, &triangles));
        let wall = StlWall::load(&stl(&file, Inside::Solid), "wall[0].stl", l0, layers).unwrap();
        assert_eq!(wall.layers().len(), 20 * 20 * 20 - 16 * 16 * 16, "the layers' lattice points");
        let clearance = 0.25 * l0;
        let core = Point::repeat(0.5 * side);
        assert_eq!(wall.distance.at(&core), Distance::Far { inside: true });
        assert!(wall.behind(&core, clearance), "the core is behind the surface");
        // Outside, within the grid (which reaches the depth plus two cells, 0.2 m, beyond the
        // cube), farther than the near cells reach (their centres within 0.143 m of the surface).
        let outside = Point::new(side + 0.19, 0.5 * side, 0.5 * side);
        assert!(wall.distance.cell_of(&outside).is_some(), "{outside:?} is beyond the grid");
        assert_eq!(wall.distance.at(&outside), Distance::Far { inside: false });
        assert!(!wall.behind(&outside, clearance), "outside the obstacle");
        let container = StlWall::load(&stl(&file, Inside::Fluid), "wall[0].stl", l0, layers).unwrap();
        assert!(!container.behind(&core, clearance), "the container's core is the fluid's");
        assert!(container.behind(&outside, clearance), "outside the container");
    }

    /// A 10⁴-triangle mesh filled with 10⁵ lattice points takes seconds: an icosphere of 20480
    /// triangles whose layers at l0 = R/48 are 10⁵ particles.
    #[test]
    #[ignore = "asserts wall-clock seconds, which depend on the machine and its load: run it alone, in release, with `--ignored`"]
    fn a_large_mesh_is_filled_in_seconds() {
        let (radius, layers) = (1.0, 4);
        let l0 = radius / 48.0;
        let (vertices, triangles) = icosphere(Point::zeros(), radius, 5);
        let file = TempFile::new("large.stl", ascii(&vertices, &triangles));
        let started = std::time::Instant::now();
        let wall = StlWall::load(&stl(&file, Inside::Solid), "wall[0].stl", l0, layers).unwrap();
        let total = started.elapsed().as_secs_f64();
        let built = wall.layers();
        println!("{} triangles, {} particles in {total:.2} s", triangles.len(), built.len());
        assert!(built.len() > 100_000, "{} particles", built.len());
        assert!(total < LARGE_MESH_SECONDS, "{total:.1} s");
    }

    /// The large mesh's budget: measured 2.1 s alone in a release build (the tests' profile) on
    /// two cores, 3.3 s beside the other unit tests; a margin of 3.
    const LARGE_MESH_SECONDS: f64 = 10.0;
}
