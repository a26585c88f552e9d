//! A closed triangulated surface: its checks (closed and manifold, consistently oriented, each
//! connected piece enclosing a positive volume or, inside another piece, a cavity), the exact
//! closest point of a triangle to a point, and the side of the surface a point is on, from the
//! angle-weighted pseudonormal of its closest feature.
//!
//! **The sign.** For a closed, consistently oriented triangle mesh, let c be the point of the
//! surface closest to p and N the pseudonormal of the feature c lies on: the face's normal in a
//! face's interior, the sum of the two faces' normals on an edge, and at a vertex the sum of its
//! faces' normals weighted by their angles at the vertex. Then (p − c)·N > 0 exactly when p is
//! outside (Bærentzen & Aanæs 2005, "Signed distance computation using the angle weighted
//! pseudonormal", IEEE TVCG 11(3), 243–253). Edge and vertex hits need no special care: they are
//! where the closest point lands on an edge or a vertex, and the pseudonormal is made for that.
//! Which of several equally close points is found does not matter, as the theorem holds for any.
//!
//! **The closest point** of a triangle is found by the Voronoi region of p among the triangle's
//! vertices, edges and face (Ericson 2005, *Real-Time Collision Detection*, §5.1.5).
//!
//! **Pieces.** A mesh may hold several bodies: its connected pieces, the triangles joined across
//! their shared edges. Each encloses a positive volume (its normals point out of it), but for a
//! cavity: a piece inside another, whose normals point into the cavity (out of the solid about
//! it), encloses a negative one. Whether a piece lies inside the others is told by their
//! generalised winding number at one of its vertices (the solid angles of their triangles summed
//! over 4π: Van Oosterom & Strackee 1983, Jacobson, Kavan & Sorkine-Hornung 2013), 1 inside and
//! 0 outside. A piece of negative volume inside no other is inverted.

use std::collections::BTreeMap;

use nalgebra::Vector3;

pub type Point = Vector3<f64>;

/// A triangle whose area is below this fraction of its longest edge squared has zero area to
/// round-off (three collinear vertices, or a repeated one): it is skipped.
const DEGENERATE_AREA: f64 = 1e-12;
/// A surface (or a piece of it) enclosing less than this fraction of its bounding box's volume
/// encloses nothing (a flat sheet traversed on both sides).
const FLAT_VOLUME: f64 = 1e-12;
/// The generalised winding number of closed surfaces is 1 inside and 0 outside (to round-off, off
/// the surfaces): a point is inside above half.
pub(super) const INSIDE_WINDING: f64 = 0.5;

/// What makes a mesh no closed surface.
#[derive(Clone, Debug, PartialEq)]
pub enum SurfaceError {
    /// No triangle of non-zero area.
    Empty,
    /// `edges` edges are used by one triangle only; `example` is one of them. `skipped`
    /// triangles of zero area were skipped before the check (which may have opened it).
    Open { edges: usize, example: [Point; 2], skipped: usize },
    /// `edges` edges are shared by more than two triangles; `example` is one of them, used by
    /// `triangles` triangles.
    NonManifold { edges: usize, example: [Point; 2], triangles: usize },
    /// `edges` edges are traversed in the same direction by both their triangles: one of the two
    /// is flipped.
    Inconsistent { edges: usize, example: [Point; 2] },
    /// The volume enclosed, by the divergence theorem over the triangles as oriented, is negative
    /// (every piece's, or in all, with a cavity larger than the solid about it).
    Inverted { volume: f64 },
    /// One of `pieces` connected pieces, of `triangles` triangles, one of whose vertices is
    /// `vertex`, encloses the negative volume `volume` and lies inside no other piece: it is no
    /// cavity, but an inverted body.
    InvertedPiece { volume: f64, pieces: usize, triangles: usize, vertex: Point },
    /// The volume enclosed (by a piece, if there are several) is zero to round-off.
    Flat { volume: f64 },
}

fn show(p: &Point) -> String {
    // Coordinates as the file's f32 would print them, not as their f64 expansions.
    format!("({}, {}, {})", p.x as f32, p.y as f32, p.z as f32)
}

impl std::fmt::Display for SurfaceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SurfaceError::Empty => write!(f, "holds no triangle of non-zero area"),
            SurfaceError::Open { edges, example: [a, b], skipped } => write!(
                f,
                "the surface is not closed: {edges} edge{} not shared by exactly two triangles, e.g. the edge {}–{} m, which only one triangle uses{}",
                if *edges == 1 { " is" } else { "s are" },
                show(a),
                show(b),
                match skipped {
                    0 => String::new(),
                    1 => " (1 zero-area triangle was skipped)".to_string(),
                    n => format!(" ({n} zero-area triangles were skipped)"),
                },
            ),
            SurfaceError::NonManifold { edges, example: [a, b], triangles } => write!(
                f,
                "the surface is not manifold: {edges} edge{} shared by more than two triangles, e.g. the edge {}–{} m, which {triangles} triangles use; \
                 every edge of a closed surface is shared by exactly two (a triangle written twice, or two bodies meeting along an edge)",
                if *edges == 1 { " is" } else { "s are" },
                show(a),
                show(b),
            ),
            SurfaceError::Inconsistent { edges, example: [a, b] } => write!(
                f,
                "the triangles are not consistently oriented: {edges} edge{} traversed in the same direction by both of {} triangles, e.g. the edge {}–{} m; \
                 every triangle's vertices must run counter-clockwise seen from outside",
                if *edges == 1 { " is" } else { "s are" },
                if *edges == 1 { "its" } else { "their" },
                show(a),
                show(b),
            ),
            SurfaceError::Inverted { volume } => write!(
                f,
                "the surface is inverted: its signed volume is {volume:.4e} m³, so its normals point inwards; flip it (reverse the vertex order of every triangle)"
            ),
            SurfaceError::InvertedPiece { volume, pieces, triangles, vertex } => write!(
                f,
                "the surface is inverted in part: one of its {pieces} connected pieces, the {triangles} triangles joined to the vertex {} m, encloses the signed volume \
                 {volume:.4e} m³ and lies inside no other piece (it is no cavity), so its normals point inwards; flip that piece (reverse the vertex order of its triangles)",
                show(vertex),
            ),
            SurfaceError::Flat { volume } => write!(f, "the surface encloses no volume ({volume:.4e} m³)"),
        }
    }
}

/// The part of a triangle a closest point lies on: a vertex, the edge from vertex e to vertex
/// e + 1 (mod 3), or the interior of the face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    Vertex(usize),
    Edge(usize),
    Face,
}

/// The closest point of a triangle to a point.
#[derive(Clone, Copy, Debug)]
pub struct Closest {
    pub distance_squared: f64,
    pub point: Point,
    pub feature: Feature,
}

/// The closest point of the triangle (a, b, c) to p, by p's Voronoi region (Ericson §5.1.5).
pub fn closest_on_triangle(p: &Point, a: &Point, b: &Point, c: &Point) -> Closest {
    let at = |point: Point, feature: Feature| Closest { distance_squared: (p - point).norm_squared(), point, feature };
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return at(*a, Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return at(*b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return at(a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return at(*c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return at(a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return at(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), Feature::Edge(1));
    }
    let denominator = 1.0 / (va + vb + vc);
    at(a + ab * (vb * denominator) + ac * (vc * denominator), Feature::Face)
}

/// Each undirected edge (low vertex, high vertex) with its uses: triangle, local edge, and
/// whether it runs low → high there.
type Edges = BTreeMap<(usize, usize), Vec<(usize, usize, bool)>>;

/// A closed, consistently oriented triangle mesh (normals by the right-hand rule pointing out)
/// with the pseudonormals of its faces, edges and vertices.
#[derive(Clone, Debug)]
pub struct Surface {
    vertices: Vec<Point>,
    triangles: Vec<[usize; 3]>,
    face_normals: Vec<Point>,
    /// Per triangle, per edge e (vertex e to e + 1): the sum of the two faces' unit normals.
    edge_normals: Vec<[Point; 3]>,
    /// Per vertex: its faces' unit normals weighted by their angles at it.
    vertex_normals: Vec<Point>,
    volume: f64,
}

impl Surface {
    /// Checks the mesh and builds its pseudonormals. Triangles of zero area are skipped first.
    pub fn new(vertices: Vec<Point>, triangles: &[[usize; 3]]) -> Result<Self, SurfaceError> {
        let corners = |t: &[usize; 3]| t.map(|v| vertices[v]);
        let given = triangles.len();
        let triangles: Vec<[usize; 3]> = triangles
            .iter()
            .copied()
            .filter(|t| {
                let [a, b, c] = corners(t);
                let longest = (b - a).norm_squared().max((c - b).norm_squared()).max((a - c).norm_squared());
                (b - a).cross(&(c - a)).norm() > DEGENERATE_AREA * longest
            })
            .collect();
        let skipped = given - triangles.len();
        if triangles.is_empty() {
            return Err(SurfaceError::Empty);
        }
        let mut edges = Edges::new();
        for (t, corners) in triangles.iter().enumerate() {
            for e in 0..3 {
                let (from, to) = (corners[e], corners[(e + 1) % 3]);
                edges.entry((from.min(to), from.max(to))).or_default().push((t, e, from < to));
            }
        }
        let segment = |(low, high): (usize, usize)| [vertices[low], vertices[high]];
        let open: Vec<_> = edges.iter().filter(|(_, uses)| uses.len() < 2).collect();
        if let Some(&(&key, _)) = open.first() {
            return Err(SurfaceError::Open { edges: open.len(), example: segment(key), skipped });
        }
        let shared: Vec<_> = edges.iter().filter(|(_, uses)| uses.len() > 2).collect();
        if let Some(&(&key, uses)) = shared.first() {
            return Err(SurfaceError::NonManifold { edges: shared.len(), example: segment(key), triangles: uses.len() });
        }
        let same_direction: Vec<_> = edges.iter().filter(|(_, uses)| uses[0].2 == uses[1].2).collect();
        if let Some(&(&key, _)) = same_direction.first() {
            return Err(SurfaceError::Inconsistent { edges: same_direction.len(), example: segment(key) });
        }

        let face_normals: Vec<Point> = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = corners(t);
                (b - a).cross(&(c - a)).normalize()
            })
            .collect();
        let mut edge_normals = vec![[Point::zeros(); 3]; triangles.len()];
        for uses in edges.values() {
            let ((t, e, _), (u, f, _)) = (uses[0], uses[1]);
            let sum = face_normals[t] + face_normals[u];
            edge_normals[t][e] = sum;
            edge_normals[u][f] = sum;
        }
        let mut vertex_normals = vec![Point::zeros(); vertices.len()];
        for (t, corner) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (v, next, previous) = (vertices[corner[k]], vertices[corner[(k + 1) % 3]], vertices[corner[(k + 2) % 3]]);
                let (u, w) = (next - v, previous - v);
                let angle = u.cross(&w).norm().atan2(u.dot(&w));
                vertex_normals[corner[k]] += angle * face_normals[t];
            }
        }
        // The divergence theorem: V = Σ a·(b × c)/6 over the triangles, taken about their centroid
        // (the bounding box's centre) to keep the round-off small, piece by piece.
        let (min, max) = bounds(&vertices);
        let centre = (min + max) / 2.0;
        let (piece_of, first) = pieces(triangles.len(), &edges);
        let (mut volumes, mut sizes) = (vec![0.0; first.len()], vec![0usize; first.len()]);
        let mut boxes = vec![(Point::repeat(f64::INFINITY), Point::repeat(f64::NEG_INFINITY)); first.len()];
        for (t, corner) in triangles.iter().enumerate() {
            let piece = piece_of[t];
            let [a, b, c] = corners(corner);
            for x in [a, b, c] {
                boxes[piece] = (boxes[piece].0.inf(&x), boxes[piece].1.sup(&x));
            }
            let [a, b, c] = [a, b, c].map(|x| x - centre);
            volumes[piece] += a.dot(&b.cross(&c)) / 6.0;
            sizes[piece] += 1;
        }
        let volume: f64 = volumes.iter().sum();
        for (&piece_volume, (low, high)) in volumes.iter().zip(&boxes) {
            let extent = high - low;
            // Negated, so that a volume that is not a number is flat too.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(piece_volume.abs() > FLAT_VOLUME * extent.x * extent.y * extent.z) {
                return Err(SurfaceError::Flat { volume: piece_volume });
            }
        }
        if volumes.iter().all(|&v| v < 0.0) {
            return Err(SurfaceError::Inverted { volume });
        }
        // A piece of negative volume must be a cavity: inside the others.
        for (piece, &piece_volume) in volumes.iter().enumerate().filter(|(_, v)| **v < 0.0) {
            let vertex = vertices[triangles[first[piece]][0]];
            let others = triangles.iter().zip(&piece_of).filter(|&(_, &p)| p != piece).map(|(t, _)| t);
            if winding_number(&vertices, others, &vertex) < INSIDE_WINDING {
                return Err(SurfaceError::InvertedPiece { volume: piece_volume, pieces: first.len(), triangles: sizes[piece], vertex });
            }
        }
        if volume < 0.0 {
            return Err(SurfaceError::Inverted { volume });
        }
        Ok(Self { vertices, triangles, face_normals, edge_normals, vertex_normals, volume })
    }

    /// The number of triangles (those of non-zero area).
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// The corners of triangle t.
    pub fn triangle(&self, t: usize) -> [Point; 3] {
        self.triangles[t].map(|v| self.vertices[v])
    }

    /// The enclosed volume [m³].
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// The corners of the bounding box of the triangles' vertices.
    pub fn bounds(&self) -> (Point, Point) {
        bounds(self.triangles.iter().flatten().map(|&v| &self.vertices[v]))
    }

    /// The closest point of triangle t to p.
    pub fn closest(&self, t: usize, p: &Point) -> Closest {
        let [a, b, c] = self.triangle(t);
        closest_on_triangle(p, &a, &b, &c)
    }

    /// The pseudonormal of a feature of triangle t (not of unit length).
    fn pseudonormal(&self, t: usize, feature: Feature) -> Point {
        match feature {
            Feature::Face => self.face_normals[t],
            Feature::Edge(e) => self.edge_normals[t][e],
            Feature::Vertex(k) => self.vertex_normals[self.triangles[t][k]],
        }
    }

    /// The signed distance from p to the closest of the triangles `candidates` (positive outside,
    /// negative inside): exact when they include the surface's closest triangle to p. Infinite
    /// if there are none.
    pub fn signed_distance_among(&self, p: &Point, candidates: impl IntoIterator<Item = usize>) -> f64 {
        let mut best: Option<(usize, Closest)> = None;
        for t in candidates {
            let c = self.closest(t, p);
            if best.is_none_or(|(_, b)| c.distance_squared < b.distance_squared) {
                best = Some((t, c));
            }
        }
        let Some((t, c)) = best else { return f64::INFINITY };
        let distance = c.distance_squared.sqrt();
        if (p - c.point).dot(&self.pseudonormal(t, c.feature)) < 0.0 { -distance } else { distance }
    }

    /// The exact signed distance from p, over every triangle (for a few points only).
    pub fn signed_distance(&self, p: &Point) -> f64 {
        self.signed_distance_among(p, 0..self.len())
    }
}

fn bounds<'a>(points: impl IntoIterator<Item = &'a Point>) -> (Point, Point) {
    points.into_iter().fold((Point::repeat(f64::INFINITY), Point::repeat(f64::NEG_INFINITY)), |(min, max), p| (min.inf(p), max.sup(p)))
}

/// The connected pieces of a mesh whose every edge is shared by two triangles, the triangles
/// joined across their edges (union-find with path halving): each triangle's piece, and each
/// piece's first triangle, the pieces numbered in the order of those.
fn pieces(count: usize, edges: &Edges) -> (Vec<usize>, Vec<usize>) {
    fn root(parent: &mut [usize], mut t: usize) -> usize {
        while parent[t] != t {
            parent[t] = parent[parent[t]];
            t = parent[t];
        }
        t
    }
    let mut parent: Vec<usize> = (0..count).collect();
    for uses in edges.values() {
        let (a, b) = (root(&mut parent, uses[0].0), root(&mut parent, uses[1].0));
        parent[a.max(b)] = a.min(b);
    }
    let mut piece_of_root = vec![usize::MAX; count];
    let (mut piece_of, mut first) = (Vec::with_capacity(count), Vec::new());
    for t in 0..count {
        let r = root(&mut parent, t);
        if piece_of_root[r] == usize::MAX {
            piece_of_root[r] = first.len();
            first.push(t);
        }
        piece_of.push(piece_of_root[r]);
    }
    (piece_of, first)
}

/// The generalised winding number about p of the triangles of closed surfaces: their solid
/// angles (Van Oosterom & Strackee 1983) summed over 4π, 1 inside and 0 outside (Jacobson,
/// Kavan & Sorkine-Hornung 2013, "Robust inside-outside segmentation using generalized winding
/// numbers", ACM TOG 32(4)).
pub fn winding_number<'a>(vertices: &[Point], triangles: impl IntoIterator<Item = &'a [usize; 3]>, p: &Point) -> f64 {
    triangles
        .into_iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| vertices[v] - p);
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let numerator = a.dot(&b.cross(&c));
            let denominator = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
            2.0 * numerator.atan2(denominator)
        })
        .sum::<f64>()
        / (4.0 * std::f64::consts::PI)
}

/// Test meshes, shared with the other tests of the STL walls.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    /// The 8 corners and 12 triangles (normals out) of the box `min`..`max`.
    pub fn cuboid(min: Point, max: Point) -> (Vec<Point>, Vec<[usize; 3]>) {
        let vertices = (0..8).map(|i| Point::new([min.x, max.x][i & 1], [min.y, max.y][(i >> 1) & 1], [min.z, max.z][i >> 2])).collect();
        // Per face: its four corners counter-clockwise seen from outside.
        let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let triangles = faces.iter().flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]]).collect();
        (vertices, triangles)
    }

    /// An L-shaped prism: the union of two boxes, with a concave (reflex) edge where they meet.
    pub fn l_shape() -> (Vec<Point>, Vec<[usize; 3]>) {
        // The L in the xy-plane, counter-clockwise, extruded along z from 0 to 0.3.
        let outline = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.4], [0.4, 0.4], [0.4, 1.0], [0.0, 1.0]];
        let n = outline.len();
        let mut vertices: Vec<Point> = outline.iter().map(|p| Point::new(p[0], p[1], 0.0)).collect();
        vertices.extend(outline.iter().map(|p| Point::new(p[0], p[1], 0.3)));
        let mut triangles = Vec::new();
        for i in 0..n {
            let j = (i + 1) % n;
            triangles.push([i, j, n + j]);
            triangles.push([i, n + j, n + i]);
        }
        // Bottom (seen from below: clockwise in xy) and top, as fans of two convex quads.
        for quad in [[0, 1, 2, 3], [0, 3, 4, 5]] {
            triangles.push([quad[0], quad[2], quad[1]]);
            triangles.push([quad[0], quad[3], quad[2]]);
            triangles.push([n + quad[0], n + quad[1], n + quad[2]]);
            triangles.push([n + quad[0], n + quad[2], n + quad[3]]);
        }
        (vertices, triangles)
    }

    /// An icosphere: the icosahedron's faces split `levels` times into four, projected onto the
    /// sphere of `radius` about `centre`. Its vertices lie on the sphere, its faces inside.
    pub fn icosphere(centre: Point, radius: f64, levels: usize) -> (Vec<Point>, Vec<[usize; 3]>) {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut unit: Vec<Point> = [[-1.0, g, 0.0], [1.0, g, 0.0], [-1.0, -g, 0.0], [1.0, -g, 0.0], [0.0, -1.0, g], [0.0, 1.0, g], [0.0, -1.0, -g], [0.0, 1.0, -g], [g, 0.0, -1.0], [g, 0.0, 1.0], [-g, 0.0, -1.0], [-g, 0.0, 1.0]]
            .iter()
            .map(|p| Point::new(p[0], p[1], p[2]).normalize())
            .collect();
        let mut triangles: Vec<[usize; 3]> = vec![
            [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
            [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut midpoint = std::collections::HashMap::new();
            let mut split = |a: usize, b: usize, unit: &mut Vec<Point>| -> usize {
                *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    unit.push(((unit[a] + unit[b]) / 2.0).normalize());
                    unit.len() - 1
                })
            };
            triangles = triangles
                .iter()
                .flat_map(|&[a, b, c]| {
                    let (ab, bc, ca) = (split(a, b, &mut unit), split(b, c, &mut unit), split(c, a, &mut unit));
                    [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
                })
                .collect();
        }
        (unit.iter().map(|u| centre + u * radius).collect(), triangles)
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Round-off allowed on a distance or a volume of order 1 computed two ways, or summed over
    /// a few triangles: ulps of 2.2e-16, with ample room.
    const ROUND_OFF: f64 = 1e-12;
    /// Round-off allowed on the cube's values (0.03 to 0.5, a few operations each): a few ulps
    /// of 0.5 (1.1e-16).
    const CUBE_ROUND_OFF: f64 = 1e-15;

    /// The meshes, each with its triangles reversed when paired with true, as one mesh (their
    /// vertices not shared).
    fn joined(meshes: &[((Vec<Point>, Vec<[usize; 3]>), bool)]) -> (Vec<Point>, Vec<[usize; 3]>) {
        let (mut vertices, mut triangles): (Vec<Point>, Vec<[usize; 3]>) = (Vec::new(), Vec::new());
        for ((v, t), flip) in meshes {
            let offset = vertices.len();
            triangles.extend(t.iter().map(|&[a, b, c]| if *flip { [a + offset, c + offset, b + offset] } else { [a + offset, b + offset, c + offset] }));
            vertices.extend_from_slice(v);
        }
        (vertices, triangles)
    }

    /// The closest point against a brute force over a fine barycentric grid of the triangle: it
    /// is no farther than any grid point, and within the grid's spacing of the nearest.
    #[test]
    fn closest_point_matches_a_dense_sampling_of_the_triangle() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let steps = 200;
        let mut features = std::collections::HashSet::new();
        for _ in 0..300 {
            let mut random = || Point::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let (a, b, c, p) = (random(), random(), random(), random() * 2.0);
            let found = closest_on_triangle(&p, &a, &b, &c);
            features.insert(format!("{:?}", found.feature));
            let mut nearest = f64::INFINITY;
            for i in 0..=steps {
                for j in 0..=steps - i {
                    let (u, v) = (i as f64 / steps as f64, j as f64 / steps as f64);
                    nearest = nearest.min((p - (a + (b - a) * u + (c - a) * v)).norm());
                }
            }
            let spacing = ((b - a).norm() + (c - a).norm()) / steps as f64;
            let distance = found.distance_squared.sqrt();
            assert!(distance <= nearest + ROUND_OFF, "closest point {distance} is farther than a sample ({nearest})");
            assert!(distance >= nearest - spacing, "closest point {distance} is nearer than the samples allow ({nearest}, spacing {spacing})");
        }
        assert_eq!(features.len(), 7, "every vertex, edge and the face were hit: {features:?}");
    }

    /// The sign from the pseudonormals against the winding number, at random points around a
    /// non-convex solid (an L-shaped prism, with a reflex edge) and around a sphere, including
    /// points aimed at edges and vertices.
    #[test]
    fn pseudonormal_sign_agrees_with_the_winding_number() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for (vertices, triangles) in [l_shape(), icosphere(Point::new(0.5, 0.5, 0.15), 0.4, 2)] {
            let surface = Surface::new(vertices.clone(), &triangles).unwrap();
            let (min, max) = surface.bounds();
            let mut points: Vec<Point> = (0..3000).map(|_| Point::from_fn(|k, _| rng.random_range(min[k] - 0.2..max[k] + 0.2))).collect();
            // Points just off vertices and edge midpoints, on either side.
            for t in 0..surface.len() {
                let [a, b, _] = surface.triangle(t);
                for q in [a, (a + b) / 2.0] {
                    points.extend((0..4).map(|_| q + Point::from_fn(|_, _| rng.random_range(-0.01..0.01))));
                }
            }
            for p in &points {
                let inside = winding_number(&vertices, &triangles, p) > INSIDE_WINDING;
                let d = surface.signed_distance(p);
                assert_eq!(d < 0.0, inside, "{p:?}: signed distance {d} but winding number {}", winding_number(&vertices, &triangles, p));
            }
        }
    }

    #[test]
    fn a_cube_encloses_its_volume_and_its_distances_are_the_faces() {
        let (vertices, triangles) = cuboid(Point::new(0.0, 0.0, 0.0), Point::new(0.2, 0.3, 0.5));
        let surface = Surface::new(vertices, &triangles).unwrap();
        assert!((surface.volume() - 0.03).abs() < CUBE_ROUND_OFF, "volume {}", surface.volume());
        assert!((surface.signed_distance(&Point::new(0.1, 0.1, 0.1)) + 0.1).abs() < CUBE_ROUND_OFF);
        assert!((surface.signed_distance(&Point::new(0.5, 0.1, 0.1)) - 0.3).abs() < CUBE_ROUND_OFF);
        // Off a corner: the distance to the vertex.
        assert!((surface.signed_distance(&Point::new(-0.3, -0.4, 0.5)) - 0.5).abs() < CUBE_ROUND_OFF);
    }

    #[test]
    fn open_non_manifold_inconsistent_inverted_and_empty_meshes_are_refused() {
        let (vertices, triangles) = cuboid(Point::new(0.0, 0.0, 0.0), Point::new(1.0, 1.0, 1.0));
        // One triangle missing: its three edges are used once.
        match Surface::new(vertices.clone(), &triangles[1..]) {
            Err(SurfaceError::Open { edges: 3, skipped: 0, example }) => {
                let corners = triangles[0].map(|v| vertices[v]);
                assert!(example.iter().all(|p| corners.contains(p)), "{example:?} is not an edge of the missing triangle");
            }
            other => panic!("expected an open surface, got {other:?}"),
        }
        // The same with a zero-area triangle skipped: the message says so.
        let mut open_with_sliver = triangles[1..].to_vec();
        open_with_sliver.push([0, 0, 1]);
        match Surface::new(vertices.clone(), &open_with_sliver) {
            Err(e @ SurfaceError::Open { edges: 3, skipped: 1, .. }) => {
                assert!(e.to_string().ends_with("which only one triangle uses (1 zero-area triangle was skipped)"), "{e}");
            }
            other => panic!("expected an open surface, got {other:?}"),
        }
        // One triangle too many (a duplicate): its three edges are used three times.
        let mut doubled = triangles.clone();
        doubled.push(triangles[0]);
        match Surface::new(vertices.clone(), &doubled) {
            Err(e @ SurfaceError::NonManifold { edges: 3, triangles: 3, .. }) => {
                assert!(e.to_string().starts_with("the surface is not manifold: 3 edges are shared by more than two triangles, e.g. the edge ("), "{e}");
            }
            other => panic!("expected a non-manifold surface, got {other:?}"),
        }
        // One triangle flipped: its three edges run the same way as their neighbours'.
        let mut flipped = triangles.clone();
        flipped[0].swap(1, 2);
        assert!(matches!(Surface::new(vertices.clone(), &flipped), Err(SurfaceError::Inconsistent { edges: 3, .. })));
        // Every triangle flipped: closed and consistent, but inside out.
        let inverted: Vec<[usize; 3]> = triangles.iter().map(|&[a, b, c]| [a, c, b]).collect();
        match Surface::new(vertices.clone(), &inverted) {
            Err(SurfaceError::Inverted { volume }) => assert!((volume + 1.0).abs() < ROUND_OFF, "volume {volume}"),
            other => panic!("expected an inverted surface, got {other:?}"),
        }
        assert_eq!(Surface::new(vertices.clone(), &[]).unwrap_err(), SurfaceError::Empty);
        // Zero-area triangles (a repeated vertex, three collinear vertices) are skipped.
        let mut slivers = triangles.clone();
        slivers.push([0, 0, 1]);
        assert_eq!(Surface::new(vertices.clone(), &slivers).unwrap().len(), 12);
        assert_eq!(Surface::new(vertices.clone(), &[[0, 0, 1], [1, 1, 1]]).unwrap_err(), SurfaceError::Empty);
        let message = Surface::new(vertices.clone(), &triangles[1..]).unwrap_err().to_string();
        assert!(message.starts_with("the surface is not closed: 3 edges are not shared by exactly two triangles, e.g. the edge ("), "{message}");
        let message = Surface::new(vertices, &inverted).unwrap_err().to_string();
        assert!(message.contains("normals point inwards; flip it"), "{message}");
    }

    /// A sheet traversed on both sides (a triangle twice, once each way round) is closed and
    /// consistently oriented, but encloses no volume.
    #[test]
    fn a_flat_mesh_is_refused() {
        let vertices = vec![Point::new(0.0, 0.0, 0.0), Point::new(1.0, 0.0, 0.2), Point::new(0.0, 1.0, 0.5)];
        match Surface::new(vertices, &[[0, 1, 2], [0, 2, 1]]) {
            Err(e @ SurfaceError::Flat { .. }) => assert!(e.to_string().starts_with("the surface encloses no volume"), "{e}"),
            other => panic!("expected a flat surface, got {other:?}"),
        }
    }

    /// Two cubes apart are two pieces: with one flipped the mesh is refused (that piece lies
    /// inside no other), with both flipped it is the inverted surface; a smaller cube flipped
    /// inside the first is a cavity, accepted, whose inside is outside the solid.
    #[test]
    fn a_flipped_piece_is_refused_unless_it_is_a_cavity() {
        let cube = |min: f64, max: f64| cuboid(Point::repeat(min), Point::repeat(max));
        let apart = |flip_second: bool| joined(&[(cube(0.0, 1.0), false), (cube(2.0, 3.0), flip_second)]);
        let (vertices, triangles) = apart(false);
        let volume = Surface::new(vertices, &triangles).unwrap().volume();
        assert!((volume - 2.0).abs() < ROUND_OFF, "volume {volume}");
        let (vertices, triangles) = apart(true);
        match Surface::new(vertices.clone(), &triangles) {
            Err(SurfaceError::InvertedPiece { volume, pieces: 2, triangles: 12, vertex }) => {
                assert!((volume + 1.0).abs() < ROUND_OFF, "volume {volume}");
                assert!(vertex.iter().all(|x| (2.0..=3.0).contains(x)), "{vertex:?} is no vertex of the flipped cube");
            }
            other => panic!("expected an inverted piece, got {other:?}"),
        }
        let message = Surface::new(vertices, &triangles).unwrap_err().to_string();
        assert!(message.starts_with("the surface is inverted in part: one of its 2 connected pieces, the 12 triangles joined to the vertex ("), "{message}");
        let (vertices, triangles) = joined(&[(cube(0.0, 1.0), true), (cube(2.0, 3.0), true)]);
        match Surface::new(vertices, &triangles) {
            Err(SurfaceError::Inverted { volume }) => assert!((volume + 2.0).abs() < ROUND_OFF, "volume {volume}"),
            other => panic!("expected an inverted surface, got {other:?}"),
        }
        let (vertices, triangles) = joined(&[(cube(0.0, 1.0), false), (cube(0.25, 0.75), true)]);
        let surface = Surface::new(vertices, &triangles).unwrap();
        assert!((surface.volume() - 0.875).abs() < ROUND_OFF, "volume {}", surface.volume());
        // The cavity's centre is outside the solid, a quarter from the cavity's walls.
        let d = surface.signed_distance(&Point::repeat(0.5));
        assert!((d - 0.25).abs() < ROUND_OFF, "distance {d} at the cavity's centre");
        let d = surface.signed_distance(&Point::repeat(0.1));
        assert!((d + 0.1).abs() < ROUND_OFF, "distance {d} in the solid");
    }
}
