//! Initial particles: fluid regions filled on the l0 lattice, and walls (a polyline with layers
//! laid along its normal, an open-top tank, a solid box obstacle, or a closed STL surface, whose
//! layers `crate::setup::stl` builds) made of wall and dummy particles.

use nalgebra::{SMatrix, Vector2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::setup::case::{Case, Region, Side, SolidBox, Tank, Wall};
use crate::setup::solitary_wave::SolitaryWave;
use crate::setup::stl::{Point, StlWall};
use crate::model::neighbour::{CellGrid, NeighbourList};
use crate::model::particles::{Kind, Particles, Vector};
use crate::model::space::Space;

/// Fluid particles closer than this (× l0) to a wall surface, or behind it, are not created.
const WALL_CLEARANCE: f64 = 0.25;
/// Two boundary particles closer than this (× l0) are one: the later one is dropped.
const DUPLICATE_DISTANCE: f64 = 0.5;
/// Slack (× l0) when a lattice count or an arc length should be an integer.
const LATTICE_SLACK: f64 = 1e-6;

fn vector<const D: usize>(v: &[f64]) -> Vector<D> {
    Vector::<D>::from_fn(|k, _| v[k])
}

/// The initial particles of a case, and for each boundary particle (they come first) the index
/// of the `[[wall]]` it belongs to.
pub struct Built<const D: usize> {
    pub particles: Particles<D>,
    pub wall_of: Vec<usize>,
}

/// A candidate boundary particle: position, kind, velocity, wall index.
type BoundaryPoint<const D: usize> = (Vector<D>, Kind, Vector<D>, usize);

/// Builds all particles of a validated case: walls first (with their velocity), then fluid.
pub fn build<const D: usize>(case: &Case) -> Result<Built<D>> {
    Ok(build_with::<D>(case, &stl_walls::<D>(case)?))
}

/// The case's STL walls, read and checked once for all the builds of a case (`None` for a wall
/// of another shape).
fn stl_walls<const D: usize>(case: &Case) -> Result<Vec<Option<StlWall>>> {
    let l0 = case.particles.spacing;
    case.wall
        .iter()
        .enumerate()
        .map(|(n, wall)| match &wall.stl {
            None => Ok(None),
            Some(_) if D != 3 => Err(Error::case(format!("wall[{n}].stl"), "STL walls are 3D surfaces")),
            Some(stl) => StlWall::load(stl, &format!("wall[{n}].stl"), l0, wall.wall_layers + wall.dummy_layers).map(Some),
        })
        .collect()
}

/// A point of a 3D case as the STL walls take it.
fn point<const D: usize>(x: &Vector<D>) -> Point {
    Point::from_fn(|k, _| if k < D { x[k] } else { 0.0 })
}

/// [`build`] with the case's STL walls given.
fn build_with<const D: usize>(case: &Case, stl: &[Option<StlWall>]) -> Built<D> {
    let l0 = case.particles.spacing;
    let mut boundary: Vec<BoundaryPoint<D>> = Vec::new();
    for (index, wall) in case.wall.iter().enumerate() {
        let u = wall.velocity.as_deref().map(vector::<D>).unwrap_or_else(Vector::<D>::zeros);
        let seam = wall.polyline.as_ref().map_or([false; 2], |p| {
            let last = p.len() - 1;
            [seam_at(case, &p[0], &p[1]), seam_at(case, &p[last], &p[last - 1])]
        });
        let particles = wall_particles::<D>(wall, stl[index].as_ref(), l0, seam);
        boundary.extend(particles.into_iter().map(|(x, kind)| (x, kind, u, index)));
    }
    // Wall layers before dummy layers, so that a duplicate keeps the wall particle.
    boundary.sort_by_key(|(_, kind, ..)| *kind as u8);
    let boundary = deduplicate(boundary, l0);

    let mut particles = Particles::<D>::default();
    for (x, kind, u, _) in &boundary {
        particles.push(*x, *u, *kind);
    }
    let wall_of = boundary.iter().map(|b| b.3).collect();
    let points: Vec<Vector<D>> = boundary.iter().map(|(x, ..)| *x).collect();
    let cutoff = DUPLICATE_DISTANCE * l0;
    let grid = bounding_space(&points, l0).map(|space| CellGrid::build(&points, &space, cutoff));
    let near_boundary = |x: &Vector<D>| -> bool {
        let mut near = false;
        if let Some(grid) = &grid {
            grid.for_each_near(x, |j| near |= (points[j] - x).norm() < cutoff);
        }
        near
    };
    let gravity = case.fluid.gravity.iter().map(|g| g * g).sum::<f64>().sqrt();
    for region in &case.fluid.region {
        for (x, u) in fill_region::<D>(region, l0, gravity) {
            let behind = |(wall, surface): (&Wall, &Option<StlWall>)| behind_wall::<D>(wall, surface.as_ref(), &x, l0);
            if case.wall.iter().zip(stl).any(behind) || near_boundary(&x) {
                continue;
            }
            particles.push(x, u, Kind::Fluid);
        }
    }
    Built { particles, wall_of }
}

/// The initial particles of a validated case, checked: every region gives fluid particles, every
/// particle lies in the domain box (wrapped into it across periodic axes), and there is fluid.
pub fn initial_particles<const D: usize>(case: &Case, space: &Space<D>) -> Result<Built<D>> {
    let stl = stl_walls::<D>(case)?;
    every_region_fills::<D>(case, &stl)?;
    let mut built = build_with::<D>(case, &stl);
    let particles = &mut built.particles;
    let keep: Vec<bool> = particles.position.iter_mut().map(|x| space.wrap(x)).collect();
    let outside = keep.iter().filter(|k| !**k).count();
    if outside > 0 {
        let first = keep.iter().position(|k| !*k).unwrap_or(0);
        return Err(Error::case(
            "domain",
            format!("{outside} initial particles (walls included) lie outside the domain box, e.g. at {:?}", particles.position[first].as_slice()),
        ));
    }
    if particles.fluid_count() == 0 {
        return Err(Error::case("fluid.region", "the regions hold no fluid particle (all behind walls or empty)"));
    }
    Ok(built)
}

/// Every region of a case with several must give fluid particles of its own (a region wholly
/// behind walls is a mistake even when another one fills). Each is built alone with the walls.
fn every_region_fills<const D: usize>(case: &Case, stl: &[Option<StlWall>]) -> Result<()> {
    if case.fluid.region.len() < 2 {
        return Ok(()); // initial_particles reports a lone region that holds nothing.
    }
    for (n, region) in case.fluid.region.iter().enumerate() {
        let mut alone = case.clone();
        alone.fluid.region = vec![region.clone()];
        if build_with::<D>(&alone, stl).particles.fluid_count() == 0 {
            return Err(Error::case(
                format!("fluid.region[{n}]"),
                "yields no fluid particle: all its lattice points are behind a wall or within half a spacing of one",
            ));
        }
    }
    Ok(())
}

/// Whether the open end `end` of a polyline, whose segment leads to `next`, is a periodic seam:
/// it lies on a face of the domain across which the box is periodic, and the segment leaves
/// that face (a wall running along the face is not a seam).
fn seam_at(case: &Case, end: &[f64], next: &[f64]) -> bool {
    let slack = LATTICE_SLACK * case.particles.spacing;
    let d = &case.domain;
    d.periodic.iter().map(|axis| axis.index()).filter(|&k| k < end.len()).any(|k| {
        ((end[k] - d.min[k]).abs() < slack || (end[k] - d.max[k]).abs() < slack) && (next[k] - end[k]).abs() > slack
    })
}

fn bounding_space<const D: usize>(points: &[Vector<D>], l0: f64) -> Option<Space<D>> {
    let first = points.first()?;
    let (mut min, mut max) = (*first, *first);
    for p in points {
        min = min.inf(p);
        max = max.sup(p);
    }
    Some(Space::new(min.add_scalar(-l0), max.add_scalar(l0), [false; D]))
}

/// Drops boundary particles that coincide (within DUPLICATE_DISTANCE·l0) with an earlier one.
fn deduplicate<const D: usize>(candidates: Vec<BoundaryPoint<D>>, l0: f64) -> Vec<BoundaryPoint<D>> {
    let points: Vec<Vector<D>> = candidates.iter().map(|(x, ..)| *x).collect();
    let Some(space) = bounding_space(&points, l0) else { return candidates };
    let cutoff = DUPLICATE_DISTANCE * l0;
    let grid = CellGrid::build(&points, &space, cutoff);
    let list = NeighbourList::build(&points, &space, &grid, cutoff);
    let mut keep = vec![true; points.len()];
    for i in 0..points.len() {
        if list.of(i).iter().any(|&j| j < i && keep[j]) {
            keep[i] = false;
        }
    }
    candidates.into_iter().zip(keep).filter_map(|(c, k)| k.then_some(c)).collect()
}

/// Lattice points of a region with their initial velocity: u = velocity + G·(x − c), or, in a
/// box with a solitary wave, the wave's field up to its surface ([`solitary_wave_fill`]).
/// `gravity` is |g| (the wave's celerity needs it).
pub fn fill_region<const D: usize>(region: &Region, l0: f64, gravity: f64) -> Vec<(Vector<D>, Vector<D>)> {
    let (points, centre, velocity, gradient) = match region {
        Region::Box { min, max, solitary_wave: Some(wave), .. } => {
            let wave = SolitaryWave::new(wave, min[D - 1], gravity);
            return solitary_wave_fill::<D>(&wave, &vector::<D>(min), &vector::<D>(max), l0);
        }
        Region::Box { min, max, velocity, velocity_gradient, .. } => {
            let (min, max) = (vector::<D>(min), vector::<D>(max));
            let counts: [usize; D] =
                std::array::from_fn(|k| ((max[k] - min[k]) / l0 + LATTICE_SLACK).floor() as usize);
            let points = lattice(counts)
                .map(|index| min + Vector::<D>::from_fn(|k, _| (index[k] as f64 + 0.5) * l0))
                .collect::<Vec<_>>();
            (points, (min + max) / 2.0, velocity, velocity_gradient)
        }
        Region::Circle { center, radius, lattice_offset, jitter, jitter_seed, velocity, velocity_gradient } => {
            let c = vector::<D>(center);
            let offset = lattice_offset.as_ref().map(|o| vector::<D>(o)).unwrap_or_else(Vector::<D>::zeros);
            let reach = (radius / l0).ceil() as usize + 1;
            let mut rng = ChaCha8Rng::seed_from_u64(jitter_seed.unwrap_or(0));
            let jitter = jitter.unwrap_or(0.0);
            let points = lattice([2 * reach + 1; D])
                .map(|index| c + Vector::<D>::from_fn(|k, _| (index[k] as f64 - reach as f64 + offset[k]) * l0))
                .filter(|x| (x - c).norm() < *radius)
                .map(|x| if jitter > 0.0 { x + Vector::<D>::from_fn(|_, _| rng.random_range(-jitter..jitter) * l0) } else { x })
                .collect::<Vec<_>>();
            (points, c, velocity, velocity_gradient)
        }
    };
    let u0 = velocity.as_ref().map(|v| vector::<D>(v)).unwrap_or_else(Vector::<D>::zeros);
    let g = gradient
        .as_ref()
        .map(|rows| SMatrix::<f64, D, D>::from_fn(|r, c| rows[r][c]))
        .unwrap_or_else(SMatrix::<f64, D, D>::zeros);
    points.into_iter().map(|x| (x, u0 + g * (x - centre))).collect()
}

/// The lattice points min + (k + ½)·l0 of a box of still water under the surface of a solitary
/// wave (the box's top raised by η(x)), with the wave's velocity (u along x, w along the last
/// axis): each column holds the points below its surface, round((d + η)/l0) of them.
fn solitary_wave_fill<const D: usize>(wave: &SolitaryWave, min: &Vector<D>, max: &Vector<D>, l0: f64) -> Vec<(Vector<D>, Vector<D>)> {
    let top = max[D - 1] + wave.wave_height;
    let counts: [usize; D] = std::array::from_fn(|k| {
        let upper = if k == D - 1 { top } else { max[k] };
        ((upper - min[k]) / l0 + LATTICE_SLACK).floor() as usize
    });
    lattice(counts)
        .map(|index| min + Vector::<D>::from_fn(|k, _| (index[k] as f64 + 0.5) * l0))
        .filter(|x| x[D - 1] < wave.surface(x[0]))
        .map(|x| {
            let (u, w) = wave.velocity(x[0], x[D - 1]);
            let mut velocity = Vector::<D>::zeros();
            velocity[0] = u;
            velocity[D - 1] = w;
            (x, velocity)
        })
        .collect()
}

/// All integer index tuples in [0, counts) in row-major order.
fn lattice<const D: usize>(counts: [usize; D]) -> impl Iterator<Item = [usize; D]> {
    let total: usize = counts.iter().product();
    (0..total).map(move |mut flat| {
        std::array::from_fn(|k| {
            let i = flat % counts[k];
            flat /= counts[k];
            i
        })
    })
}

/// The particles of one wall; `stl` is its surface, read and filled, if it is an STL wall (none
/// else: [`stl_walls`]), and `seam` says which open ends of a polyline lie on a periodic face.
fn wall_particles<const D: usize>(wall: &Wall, stl: Option<&StlWall>, l0: f64, seam: [bool; 2]) -> Vec<(Vector<D>, Kind)> {
    let layers = wall.wall_layers + wall.dummy_layers;
    let kind_of = |layer: usize| if layer < wall.wall_layers { Kind::Wall } else { Kind::Dummy };
    if let Some(surface) = stl {
        surface.layers().iter().map(|(x, layer)| (Vector::<D>::from_fn(|k, _| x[k]), kind_of(*layer))).collect()
    } else if let Some(points) = &wall.polyline {
        let vertices: Vec<Vector2<f64>> = points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        (0..layers)
            .flat_map(|layer| {
                polyline_layer(&vertices, wall.fluid_side, (layer as f64 + 0.5) * l0, l0, seam)
                    .into_iter()
                    .map(move |x| (Vector::<D>::from_fn(|k, _| x[k]), kind_of(layer)))
            })
            .collect()
    } else if let Some(tank) = &wall.tank {
        tank_particles::<D>(tank, l0, layers).into_iter().map(|(x, layer)| (x, kind_of(layer))).collect()
    } else if let Some(solid) = &wall.solid_box {
        box_particles::<D>(solid, l0, layers).into_iter().map(|(x, layer)| (x, kind_of(layer))).collect()
    } else {
        Vec::new()
    }
}

/// Unit normal of segment a→b pointing away from the fluid.
fn wall_normal(a: &Vector2<f64>, b: &Vector2<f64>, side: Side) -> Vector2<f64> {
    let t = (b - a).normalize();
    let left = Vector2::new(-t.y, t.x);
    match side {
        Side::Left => -left,
        Side::Right => left,
    }
}

/// Points spaced l0 along the polyline offset by `offset` away from the fluid, with mitred
/// corners. Sampling starts from the corners (interior vertices), so a tank whose sides are
/// multiples of l0 gets layers aligned with the fluid lattice and filled corners. An open end on
/// a periodic face (`seam`) is a seam instead: its segment is sampled from there, starting half
/// a spacing in, so that a wall across the period continues the fluid lattice min + (k + ½)·l0
/// through the seam with no point at max (seamless when the period is a multiple of l0 and the
/// end segment meets the face at a right angle).
fn polyline_layer(vertices: &[Vector2<f64>], side: Side, offset: f64, l0: f64, seam: [bool; 2]) -> Vec<Vector2<f64>> {
    let segments = vertices.len() - 1;
    let normals: Vec<Vector2<f64>> = (0..segments).map(|s| wall_normal(&vertices[s], &vertices[s + 1], side)).collect();
    let shifted: Vec<Vector2<f64>> = (0..vertices.len())
        .map(|v| {
            let n = if v == 0 {
                normals[0]
            } else if v == segments {
                normals[segments - 1]
            } else {
                let (n1, n2) = (normals[v - 1], normals[v]);
                // The offset lines meet at v + offset (n1 + n2)/(1 + n1·n2).
                (n1 + n2) / (1.0 + n1.dot(&n2)).max(0.1)
            };
            vertices[v] + offset * n
        })
        .collect();
    let slack = LATTICE_SLACK * l0;
    let from_seam = |from: Vector2<f64>, t: Vector2<f64>, end: f64| {
        (0..).map(move |m| (m as f64 + 0.5) * l0).take_while(move |&arc| arc < end).map(move |arc| from + t * arc)
    };
    let mut points = Vec::new();
    for s in 0..segments {
        let (a, b) = (shifted[s], shifted[s + 1]);
        let length = (b - a).norm();
        let t = (b - a) / length;
        let steps = (length / l0 + LATTICE_SLACK).floor() as usize;
        let (first, last) = (s == 0, s == segments - 1);
        if first && seam[0] {
            // Up to the open end b (inclusive), or short of the corner b, which comes next.
            points.extend(from_seam(a, t, if last { length + slack } else { length - slack }));
        } else if last && seam[1] {
            if !first {
                points.push(a);
            }
            points.extend(from_seam(b, -t, if first { length + slack } else { length - slack }));
        } else if segments == 1 {
            // Both ends open: one particle at the centre of each l0-long piece, so a wall from a
            // multiple of l0 down to the bed (a paddle) stops l0/2 above it, in line with the
            // fluid rows, and slides over the bed's particles.
            points.extend(from_seam(a, t, length + slack));
        } else if s == 0 {
            // From the first corner back towards the open end; the corner itself comes next.
            points.extend((1..=steps).map(|m| b - t * (m as f64 * l0)));
        } else {
            let last = s == segments - 1;
            points.extend(
                (0..=steps)
                    .map(|m| m as f64 * l0)
                    .filter(|&arc| last || arc < length - LATTICE_SLACK * l0)
                    .map(|arc| a + t * arc),
            );
        }
    }
    points
}

/// Lattice points of an open-top tank's walls: along each axis the interior coordinates
/// min + (k + ½)·s and the exterior ones (min or max) ∓ (j + ½)·l0; a point with any exterior
/// coordinate belongs to layer max(j).
///
/// The interior step s is l0 when the side is a whole number of spacings, and otherwise the
/// side divided into round(side/l0) equal steps (within half a spacing of l0 over the side): a
/// floor or wall must reach the far corner, or the water leaks through the gap left there.
fn tank_particles<const D: usize>(tank: &Tank, l0: f64, layers: usize) -> Vec<(Vector<D>, usize)> {
    let axes: Vec<Vec<(f64, Option<usize>)>> = (0..D)
        .map(|k| {
            let (min, max) = (tank.min[k], tank.max[k]);
            let n = (((max - min) / l0).round() as usize).max(1);
            let step = if ((max - min) / l0 - n as f64).abs() < LATTICE_SLACK { l0 } else { (max - min) / n as f64 };
            let mut coords: Vec<(f64, Option<usize>)> = (0..layers).map(|j| (min - (j as f64 + 0.5) * l0, Some(j))).collect();
            coords.extend((0..n).map(|i| (min + (i as f64 + 0.5) * step, None)));
            if k + 1 < D {
                coords.extend((0..layers).map(|j| (max + (j as f64 + 0.5) * l0, Some(j))));
            }
            coords
        })
        .collect();
    let counts: [usize; D] = std::array::from_fn(|k| axes[k].len());
    lattice(counts)
        .filter_map(|index| {
            let layer = (0..D).filter_map(|k| axes[k][index[k]].1).max()?;
            Some((Vector::<D>::from_fn(|k, _| axes[k][index[k]].0), layer))
        })
        .collect()
}

/// Lattice points of a solid box's layers: along each axis min + (k + ½)·l0 for k < n =
/// round((max − min)/l0); a point is in layer j when it is j steps in from the nearest face
/// (minₖ min(k, n − 1 − k)), and only the `layers` outer ones are kept: the core stays empty.
fn box_particles<const D: usize>(solid: &SolidBox, l0: f64, layers: usize) -> Vec<(Vector<D>, usize)> {
    let min = vector::<D>(&solid.min);
    let counts: [usize; D] = std::array::from_fn(|k| (((solid.max[k] - solid.min[k]) / l0).round() as usize).max(1));
    lattice(counts)
        .filter_map(|index| {
            let layer = (0..D).map(|k| index[k].min(counts[k] - 1 - index[k])).min()?;
            (layer < layers).then(|| (min + Vector::<D>::from_fn(|k, _| (index[k] as f64 + 0.5) * l0), layer))
        })
        .collect()
}

/// Whether a fluid lattice point lies behind (or within WALL_CLEARANCE·l0 of) a wall surface;
/// `stl` is the wall's surface if it is an STL wall, as for [`wall_particles`].
fn behind_wall<const D: usize>(wall: &Wall, stl: Option<&StlWall>, x: &Vector<D>, l0: f64) -> bool {
    let clearance = WALL_CLEARANCE * l0;
    if let Some(surface) = stl {
        surface.behind(&point(x), clearance)
    } else if let Some(points) = &wall.polyline {
        let p = Vector2::new(x[0], x[1]);
        let mut best = (f64::INFINITY, 0.0);
        for s in 1..points.len() {
            let (a, b) = (Vector2::new(points[s - 1][0], points[s - 1][1]), Vector2::new(points[s][0], points[s][1]));
            let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            let distance = (p - (a + (b - a) * t)).norm();
            if distance < best.0 {
                // Signed: positive on the fluid side.
                best = (distance, -(p - a).dot(&wall_normal(&a, &b, wall.fluid_side)));
            }
        }
        best.1 < clearance
    } else if let Some(tank) = &wall.tank {
        (0..D).any(|k| x[k] < tank.min[k] + clearance || (k + 1 < D && x[k] > tank.max[k] - clearance))
    } else if let Some(solid) = &wall.solid_box {
        (0..D).all(|k| x[k] > solid.min[k] - clearance && x[k] < solid.max[k] + clearance)
    } else {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_fill_counts_and_velocity_field() {
        let region = Region::Box {
            min: vec![0.0, 0.0],
            max: vec![0.146, 0.292],
            velocity: Some(vec![1.0, 0.0]),
            velocity_gradient: Some(vec![vec![0.0, 0.0], vec![0.0, 2.0]]),
            solitary_wave: None,
        };
        let points = fill_region::<2>(&region, 0.004, 9.81);
        assert_eq!(points.len(), 36 * 73);
        for (x, u) in &points {
            assert!((u[0] - 1.0).abs() < 1e-15);
            assert!((u[1] - 2.0 * (x[1] - 0.146)).abs() < 1e-12);
        }
    }

    /// A solitary wave H = 0.3 d on a box of still water d = 40 l0 deep, 20 d long, crest
    /// in the middle, travelling `direction`.
    fn solitary_box(direction: crate::setup::case::Direction) -> (Region, SolitaryWave, f64) {
        let (l0, d) = (0.005, 0.2);
        let table = crate::setup::case::SolitaryWave { wave_height: 0.3 * d, still_water_depth: d, crest: 2.0, direction };
        let wave = SolitaryWave::new(&table, 0.0, 9.81);
        let region = Region::Box { min: vec![0.0, 0.0], max: vec![4.0, d], velocity: None, velocity_gradient: None, solitary_wave: Some(table) };
        (region, wave, l0)
    }

    /// The columns of particles, by lattice column index: (x, particles' y and velocities).
    fn columns(points: &[(Vector<2>, Vector<2>)], l0: f64) -> std::collections::BTreeMap<i64, Vec<(f64, f64, Vector<2>)>> {
        let mut columns = std::collections::BTreeMap::<i64, Vec<(f64, f64, Vector<2>)>>::new();
        for (x, u) in points {
            columns.entry((x[0] / l0 - 0.5).round() as i64).or_default().push((x[0], x[1], *u));
        }
        columns
    }

    /// Each column's top (its highest particle + l0/2) is within l0/2 of the surface d + η(x):
    /// the lattice is kept, and its rows stop at the surface.
    #[test]
    fn solitary_wave_particles_fill_up_to_the_surface() {
        let (region, wave, l0) = solitary_box(crate::setup::case::Direction::Right);
        let points = fill_region::<2>(&region, l0, 9.81);
        let mut worst: f64 = 0.0;
        for column in columns(&points, l0).values() {
            let x = column[0].0;
            let top = column.iter().map(|c| c.1).fold(f64::MIN, f64::max) + 0.5 * l0;
            assert_eq!(column.len(), (top / l0).round() as usize, "a gap in the column at x = {x}");
            worst = worst.max((top - wave.surface(x)).abs());
        }
        assert!(worst <= 0.5 * l0 * (1.0 + 1e-9), "a column's top is {worst} m off the surface (l0 = {l0})");
        // Every lattice point is still on the lattice.
        for (x, _) in &points {
            let k = x / l0 - Vector::<2>::repeat(0.5);
            assert!((k - k.map(f64::round)).amax() < 1e-9, "{x:?} is off the lattice");
        }
    }

    /// The particles' volume above the still water is the wave's, ∫η dx = 2H/k, but for the
    /// lattice: the tails where η < l0/2 get no extra row, and lose the fraction
    /// 1 − tanh(kx₁) = 1 − √(1 − l0/(2H)) of the volume (sech²(kx₁) = l0/(2H)); in the core a
    /// column's height is off by up to l0/2 of either sign, errors that cancel along the wave.
    #[test]
    fn solitary_wave_particles_hold_the_wave_volume() {
        let (region, wave, l0) = solitary_box(crate::setup::case::Direction::Right);
        let points = fill_region::<2>(&region, l0, 9.81);
        let still = 4.0 * wave.depth;
        let volume = points.len() as f64 * l0 * l0 - still;
        let expected = 2.0 * wave.wave_height / wave.k;
        let tails = 1.0 - (1.0 - l0 / (2.0 * wave.wave_height)).sqrt();
        let error = volume / expected - 1.0;
        // Measured: −1.5 % with tails of 2.1 %.
        assert!(error < 0.0 && -error < tails + CORE_ROUNDING, "volume {volume} vs 2H/k = {expected}: {error:+.4}, tails {tails:.4}");
    }

    /// The columns' rounding in the wave's core, as a fraction of its volume: ±l0/2 per column of
    /// l0, of random sign along the ≈ 160 columns of the wave, sums to about 0.2 %; a margin of 2.5×.
    const CORE_ROUNDING: f64 = 0.005;

    /// A column's volume flux Σ u l0 is c η(x) (the field's flux u (d + η) = c η) but for the
    /// column's height being round((d + η)/l0) l0: off by at most the fraction l0/(2(d + η)).
    #[test]
    fn solitary_wave_velocity_carries_the_flux_of_the_wave() {
        for (direction, sign) in [(crate::setup::case::Direction::Right, 1.0), (crate::setup::case::Direction::Left, -1.0)] {
            let (region, wave, l0) = solitary_box(direction);
            let points = fill_region::<2>(&region, l0, 9.81);
            for column in columns(&points, l0).values() {
                let x = column[0].0;
                let flux: f64 = column.iter().map(|c| c.2[0] * l0).sum();
                let expected = sign * wave.celerity * wave.eta(x);
                let bound = expected.abs() * 0.5 * l0 / (wave.depth + wave.eta(x)) + 1e-15;
                assert!((flux - expected).abs() <= bound * (1.0 + 1e-9), "x = {x}: flux {flux} vs c η = {expected}");
            }
        }
    }

    #[test]
    fn circle_fill_is_symmetric_about_its_centre() {
        let region = Region::Circle { center: vec![0.0, 0.0], radius: 1.0, lattice_offset: None, jitter: None, jitter_seed: None, velocity: None, velocity_gradient: None };
        let points = fill_region::<2>(&region, 0.1, 9.81);
        let sum: Vector<2> = points.iter().map(|(x, _)| *x).sum();
        assert!(sum.norm() < 1e-12);
        // Gauss circle problem: the count approaches π R²/l0².
        let area = points.len() as f64 * 0.01;
        assert!((area - std::f64::consts::PI).abs() < 0.05 * std::f64::consts::PI, "area {area}");
    }

    /// The jitter moves each point by at most jitter·l0 per component, the same seed gives the
    /// same points, and another seed other points.
    #[test]
    fn circle_jitter_is_bounded_and_reproducible() {
        let circle = |jitter: Option<f64>, seed: Option<u64>| Region::Circle {
            center: vec![0.0, 0.0],
            radius: 1.0,
            lattice_offset: None,
            jitter,
            jitter_seed: seed,
            velocity: None,
            velocity_gradient: Some(vec![vec![-100.0, 0.0], vec![0.0, 100.0]]),
        };
        let l0 = 0.1;
        let plain = fill_region::<2>(&circle(None, None), l0, 9.81);
        let jittered = fill_region::<2>(&circle(Some(0.15), Some(3)), l0, 9.81);
        assert_eq!(plain.len(), jittered.len());
        let largest = plain.iter().zip(&jittered).map(|(a, b)| (a.0 - b.0).amax()).fold(0.0, f64::max);
        assert!(largest <= 0.15 * l0 && largest > 0.1 * l0, "largest displacement {largest}");
        // The velocity field is evaluated at the jittered point.
        let (x, u) = jittered[7];
        assert!((u - Vector::<2>::new(-100.0 * x[0], 100.0 * x[1])).norm() < 1e-12);
        assert_eq!(jittered, fill_region::<2>(&circle(Some(0.15), Some(3)), l0, 9.81));
        assert_ne!(jittered, fill_region::<2>(&circle(Some(0.15), Some(4)), l0, 9.81));
    }

    #[test]
    fn tank_polyline_layers_are_aligned_and_corners_filled() {
        let l0 = 0.1;
        let wall = Wall {
            polyline: Some(vec![vec![0.0, 1.0], vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 1.0]]),
            fluid_side: Side::Left,
            tank: None,
            solid_box: None,
            stl: None,
            wall_layers: 1,
            dummy_layers: 2,
            velocity: None,
        };
        let particles = wall_particles::<2>(&wall, None, l0, [false; 2]);
        // Each layer j is an open rectangle at offset (j + ½) l0: every point is on the lattice
        // (k + ½) l0, and the corner points (−(j + ½) l0, −(j + ½) l0) are present.
        for (x, _) in &particles {
            for k in 0..2 {
                let cell = x[k] / l0 - 0.5;
                assert!((cell - cell.round()).abs() < 1e-9, "{x:?} is off the lattice");
            }
        }
        for j in 0..3 {
            let c = -(j as f64 + 0.5) * l0;
            assert!(particles.iter().any(|(x, _)| (x[0] - c).abs() < 1e-9 && (x[1] - c).abs() < 1e-9), "corner {j}");
        }
        let walls = particles.iter().filter(|(_, k)| *k == Kind::Wall).count();
        // Layer 0: 10 points up each side (y = −0.05 … 0.95 minus the corner) and 12 along the bottom.
        assert_eq!(walls, 10 + 12 + 10, "wall particles");
    }

    /// A tank whose length is no whole number of spacings (3.22 m at l0 = 0.05 m, 64.4 l0): the
    /// floor's interior row is 64 equal steps that reach both walls, so no gap opens at the far
    /// corner; a side that is a whole number (0.5 m, 10 l0) keeps the step l0 exactly.
    #[test]
    fn tank_floor_reaches_the_far_wall_when_the_side_is_no_whole_number_of_spacings() {
        let (l0, length) = (0.05, 3.22);
        let tank = Tank { min: vec![0.0, 0.0], max: vec![length, 0.5] };
        let floor: Vec<f64> = tank_particles::<2>(&tank, l0, 1)
            .into_iter()
            .filter(|(x, layer)| *layer == 0 && x[1] < 0.0 && x[0] > 0.0 && x[0] < length)
            .map(|(x, _)| x[0])
            .collect();
        assert_eq!(floor.len(), 64, "interior floor particles");
        let step = length / 64.0;
        for (i, x) in floor.iter().enumerate() {
            assert!((x - (i as f64 + 0.5) * step).abs() < 1e-12, "floor particle {i} at x = {x}");
        }
        // The far wall's particle (at length + l0/2) follows the last floor particle after
        // (step + l0)/2, within 0.3 % of a spacing: no gap.
        assert!((length + 0.5 * l0 - floor[63] - 0.5 * (step + l0)).abs() < 1e-12, "gap at the far corner");
        let side: Vec<f64> = tank_particles::<2>(&tank, l0, 1).into_iter().filter(|(x, _)| x[0] < 0.0 && x[1] > 0.0).map(|(x, _)| x[1]).collect();
        assert_eq!(side, (0..10).map(|i| (i as f64 + 0.5) * l0).collect::<Vec<_>>(), "the side wall keeps the step l0");
    }

    /// A channel periodic in x, 0.8 m long at l0 = 0.1 m, floor at y = 0 with a bump on a
    /// second wall, lid at y = 0.5 sliding at 0.2 m/s.
    fn periodic_channel() -> Case {
        let text = cmps_test_support::CaseToml::new(&[0.0, -0.5], &[0.8, 1.0], 0.1, 0.1)
            .set("domain.periodic", r#"["x"]"#)
            .fluid_box(&[0.0, 0.0], &[0.8, 0.5])
            .polyline(&[[0.0, 0.0], [0.8, 0.0]])
            .polyline(&[[0.8, 0.5], [0.0, 0.5]])
            .set("wall.velocity", "[0.2, 0.0]");
        Case::from_toml_str(&text.to_string()).unwrap()
    }

    #[test]
    fn periodic_walls_and_fluid_continue_the_lattice_through_the_seam() {
        let case = periodic_channel();
        let l0 = case.particles.spacing;
        let p = build::<2>(&case).unwrap().particles;
        let space = Space::new(Vector::<2>::new(0.0, -0.5), Vector::<2>::new(0.8, 1.0), [true, false]);
        // Every particle on the lattice (k + ½)·l0 in x with k < 8, 8 per row, every row present.
        let mut rows = std::collections::BTreeMap::<i64, usize>::new();
        for x in &p.position {
            let k = x[0] / l0 - 0.5;
            assert!((k - k.round()).abs() < 1e-9 && k.round() >= 0.0 && k.round() < 8.0, "x = {} is off the periodic lattice", x[0]);
            *rows.entry((x[1] / l0 - 0.5).round() as i64).or_default() += 1;
        }
        let expected_rows: Vec<i64> = (-4..9).collect();
        assert_eq!(rows.keys().copied().collect::<Vec<_>>(), expected_rows, "rows y = (k + ½) l0");
        assert!(rows.values().all(|&n| n == 8), "8 particles in every row: {rows:?}");
        // No pair closer than l0 through the seam either.
        for i in 0..p.len() {
            for j in 0..i {
                let d = space.displacement(&p.position[i], &p.position[j]).norm();
                assert!(d > l0 * (1.0 - 1e-9), "particles {i} and {j} are {d} apart");
            }
        }
        // The lid and its dummies move; the floor and the fluid are at rest.
        for i in 0..p.len() {
            let expected = if p.kind[i] != Kind::Fluid && p.position[i][1] > 0.5 { 0.2 } else { 0.0 };
            assert_eq!(p.velocity[i], Vector::<2>::new(expected, 0.0), "velocity of particle {i} at {:?}", p.position[i].as_slice());
        }
        assert_eq!(p.fluid_count(), 8 * 5);
    }

    #[test]
    fn periodic_seam_of_a_polyline_with_corners() {
        let l0 = 0.1;
        // A floor with a trapezoidal bump, both open ends on the periodic faces x = 0 and 1.
        let vertices: Vec<Vector2<f64>> =
            [[0.0, 0.0], [0.3, 0.0], [0.5, 0.2], [0.7, 0.0], [1.0, 0.0]].iter().map(|p| Vector2::new(p[0], p[1])).collect();
        let layer = polyline_layer(&vertices, Side::Left, 0.5 * l0, l0, [true, true]);
        let flat: Vec<f64> = layer.iter().filter(|x| (x.y + 0.05).abs() < 1e-9).map(|x| x.x).collect();
        // From each seam inwards: 0.05, 0.15, 0.25 and 0.75, 0.85, 0.95; nothing at 0 or 1.
        for expected in [0.05, 0.15, 0.25, 0.75, 0.85, 0.95] {
            assert!(flat.iter().any(|x| (x - expected).abs() < 1e-9), "no point at x = {expected}: {flat:?}");
        }
        assert!(layer.iter().all(|x| x.x > 1e-9 && x.x < 1.0 - 1e-9), "a point on the seam: {layer:?}");
    }

    /// The layers of a box obstacle against a brute-force construction: every point of the l0
    /// lattice through box.min, inside the box, at depth δ (distance to the nearest face) below
    /// l0 is a wall particle, below (wall + dummy layers) l0 a dummy one, and none other exists.
    fn check_box_layers<const D: usize>(min: [f64; D], max: [f64; D], l0: f64) {
        let wall = Wall {
            polyline: None,
            fluid_side: Side::Left,
            tank: None,
            solid_box: Some(SolidBox { min: min.to_vec(), max: max.to_vec() }),
            stl: None,
            wall_layers: 1,
            dummy_layers: 2,
            velocity: None,
        };
        let key = |x: &Vector<D>| -> Vec<i64> { (0..D).map(|k| ((x[k] - min[k]) / l0 - 0.5).round() as i64).collect() };
        let mut built: Vec<(Vec<i64>, Kind)> = wall_particles::<D>(&wall, None, l0, [false; 2]).iter().map(|(x, kind)| (key(x), *kind)).collect();
        for (x, _) in wall_particles::<D>(&wall, None, l0, [false; 2]) {
            let cell = Vector::<D>::from_fn(|k, _| (x[k] - min[k]) / l0 - 0.5);
            assert!((cell - cell.map(f64::round)).amax() < 1e-9, "{x:?} is off the lattice through box.min");
        }
        let mut expected = Vec::new();
        // Brute force over a lattice reaching three spacings beyond the box on every side.
        let reach: Vec<i64> = (0..D).map(|k| ((max[k] - min[k]) / l0).round() as i64 + 3).collect();
        let total: i64 = reach.iter().map(|r| r + 3).product();
        for flat in 0..total {
            let mut rest = flat;
            let index: Vec<i64> = (0..D)
                .map(|k| {
                    let i = rest % (reach[k] + 3) - 3;
                    rest /= reach[k] + 3;
                    i
                })
                .collect();
            let x = Vector::<D>::from_fn(|k, _| min[k] + (index[k] as f64 + 0.5) * l0);
            let inside = (0..D).all(|k| x[k] > min[k] && x[k] < max[k]);
            let depth = (0..D).map(|k| (x[k] - min[k]).min(max[k] - x[k])).fold(f64::INFINITY, f64::min);
            if inside && depth < l0 {
                expected.push((index, Kind::Wall));
            } else if inside && depth < 3.0 * l0 {
                expected.push((index, Kind::Dummy));
            }
        }
        built.sort_by(|a, b| a.0.cmp(&b.0));
        expected.sort_by(|a, b| a.0.cmp(&b.0));
        println!("{D}D box {min:?}..{max:?}: {} particles ({} wall)", built.len(), built.iter().filter(|b| b.1 == Kind::Wall).count());
        assert_eq!(built, expected, "{D}D box {min:?}..{max:?}: layers differ from the brute-force construction");
    }

    #[test]
    fn box_obstacle_layers_match_brute_force() {
        check_box_layers::<2>([0.1, 0.2], [0.5, 0.45], 0.05);
        check_box_layers::<2>([0.0, 0.0], [0.1, 0.4], 0.05); // thinner than its layers: solid
        check_box_layers::<3>([0.1, 0.2, 0.0], [0.5, 0.6, 0.35], 0.05);
        check_box_layers::<3>([-0.2, 0.0, 0.0], [0.2, 0.15, 0.4], 0.05);
    }

    /// The unit cube of `tests/data/unit_cube.stl` (12 triangles), scaled and moved onto the box
    /// obstacle of [`fluid_inside_a_box_obstacle_is_left_out`], gives the same particles as
    /// `box = { min, max }`: positions (bit for bit: both lattices are min + (k + ½)·l0), kinds
    /// and velocities, the fluid in the same order. Inside a box the distance from its surface is
    /// the distance from the nearest face, (j + ½)·l0 in layer j, the box's own layer rule, and
    /// outside it the clearance leaves out no fluid lattice point of either (they are l0/2 from
    /// the faces).
    #[test]
    fn an_stl_cube_gives_the_particles_of_the_same_box() {
        let l0 = 0.05;
        let case = |obstacle: fn(cmps_test_support::CaseToml) -> cmps_test_support::CaseToml| {
            let text = cmps_test_support::CaseToml::new(&[-0.3, -0.3, -0.3], &[0.9, 0.7, 0.8], l0, 0.1)
                .fluid_box(&[0.0, 0.0, 0.0], &[0.6, 0.4, 0.3])
                .tank(&[0.0, 0.0, 0.0], &[0.6, 0.4, 0.5]);
            let mut case = Case::from_toml_str(&obstacle(text).set("wall.velocity", "[0.0, 0.1, 0.0]").to_string()).unwrap();
            case.locate_files(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/case.toml")));
            build::<3>(&case).unwrap().particles
        };
        let from_box = case(|c| c.solid_box(&[0.2, 0.1, 0.0], &[0.4, 0.3, 0.2]));
        let from_stl = case(|c| c.stl(r#"file = "unit_cube.stl", inside = "solid", scale = 0.2, translate = [0.2, 0.1, 0.0]"#));
        let sorted = |p: &Particles<3>| {
            let mut boundary: Vec<([u64; 3], Kind, [u64; 3])> = (0..p.len())
                .filter(|&i| p.kind[i] != Kind::Fluid)
                .map(|i| (p.position[i].map(f64::to_bits).into(), p.kind[i], p.velocity[i].map(f64::to_bits).into()))
                .collect();
            boundary.sort_by_key(|b| b.0);
            boundary
        };
        let count = |p: &Particles<3>, kind: Kind| p.kind.iter().filter(|k| **k == kind).count();
        println!("box: {} wall, {} dummy, {} fluid", count(&from_box, Kind::Wall), count(&from_box, Kind::Dummy), from_box.fluid_count());
        assert_eq!(sorted(&from_stl), sorted(&from_box), "the boundary particles differ");
        let fluid = |p: &Particles<3>| p.position.iter().zip(&p.kind).filter(|(_, k)| **k == Kind::Fluid).map(|(x, _)| *x).collect::<Vec<_>>();
        assert_eq!(fluid(&from_stl), fluid(&from_box), "the fluid particles differ");
        // The obstacle's own particles (moving at 0.1 m/s along y, the tank at rest): its 4³
        // lattice points, the outer layer's 4³ − 2³ wall ones and the core's 2³ dummy ones.
        let moving = |p: &Particles<3>, kind: Kind| (0..p.len()).filter(|&i| p.kind[i] == kind && p.velocity[i][1] != 0.0).count();
        assert_eq!((moving(&from_stl, Kind::Wall), moving(&from_stl, Kind::Dummy)), (4 * 4 * 4 - 2 * 2 * 2, 2 * 2 * 2));
    }

    /// A tank with a box obstacle on its floor in its water: the fluid is the region's lattice
    /// less the box's cells (the box is aligned with it), and no fluid particle is in the box or
    /// closer than l0 to a boundary particle; the boundary is the tank's and the box's particles.
    #[test]
    fn fluid_inside_a_box_obstacle_is_left_out() {
        let l0 = 0.05;
        let text = cmps_test_support::CaseToml::new(&[-0.3, -0.3, -0.3], &[0.9, 0.7, 0.8], l0, 0.1)
            .fluid_box(&[0.0, 0.0, 0.0], &[0.6, 0.4, 0.3])
            .tank(&[0.0, 0.0, 0.0], &[0.6, 0.4, 0.5])
            .solid_box(&[0.2, 0.1, 0.0], &[0.4, 0.3, 0.2]);
        let case = Case::from_toml_str(&text.to_string()).unwrap();
        let p = build::<3>(&case).unwrap().particles;
        assert_eq!(p.fluid_count(), 12 * 8 * 6 - 4 * 4 * 4, "fluid particles");
        let (tank, solid) = (&case.wall[0], &case.wall[1]);
        let expected_boundary = wall_particles::<3>(tank, None, l0, [false; 2]).len() + wall_particles::<3>(solid, None, l0, [false; 2]).len();
        assert_eq!(p.len() - p.fluid_count(), expected_boundary, "boundary particles (none merged: the box's bottom is l0 above the floor's)");
        for i in (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid) {
            let x = p.position[i];
            assert!(!(0.2..0.4).contains(&x[0]) || !(0.1..0.3).contains(&x[1]) || x[2] > 0.2, "fluid particle {i} at {:?} in the box", x.as_slice());
            for j in (0..p.len()).filter(|&j| p.kind[j] != Kind::Fluid) {
                assert!((p.position[j] - x).norm() > l0 * (1.0 - 1e-9), "fluid {i} at {:?} is within l0 of boundary {j}", x.as_slice());
            }
        }
    }
}
