//! How a wall pushes on the fluid in the pressure gradient: the wall's own normal at every wall
//! and dummy particle, and the pair term of a wall neighbour split along it.
//!
//! # Why the repulsion of a wall goes along its normal
//! The pair terms of eq 6 and eq 25 hold a zeroth-order, repulsive part: eq 6's (pⱼ − p̂ᵢ) is
//! (pⱼ − pᵢ) + (pᵢ − p̂ᵢ), and CMPS's (pᵢ + pⱼ) is (pⱼ − pᵢ) + 2pᵢ. Between fluid particles it
//! keeps them apart. Between a fluid particle and the wall particles under it, it acts along
//! each r_ij, and the wall particles sit on a lattice: a fluid particle that slides along the
//! wall feels a force that points away from the nearest wall particle, so along the wall it
//! alternates with period l0 — an egg-crate potential whose depth grows with the absolute
//! pressure (2pᵢ for CMPS, about ρ g h at the bed). A slow near-bed flow is caught in it and
//! the wall takes up its momentum, as a rough bed would. Measured on a solitary wave
//! (H0/h0 = 0.3, h0/l0 = 15) running in a channel periodic along x, where nothing but the bed
//! could change the fluid's horizontal momentum: CMPS lost 47 % of it in 1.5 s, MPS 3 % in 1.5 s
//! and 17 % in 2 s; with the repulsion along the bed's normal both keep it (CMPS to 10⁻³,
//! docs/refined_mps.md).
//!
//! The wall is frictionless in the pressure (no-slip is the viscous term's business), so its
//! repulsion should push along its normal only. With `wall_repulsion = "normal"` the pair term Πᵢⱼ
//! of a wall or dummy neighbour j acts along nⱼ, and along the wall only the difference
//! (pⱼ − pᵢ) remains:
//!
//!   Πᵢⱼ (r_ij·nⱼ) nⱼ + (pⱼ − pᵢ) (r_ij − (r_ij·nⱼ) nⱼ),
//!
//! so the wall's share of the tangential gradient stays consistent (a linear pressure field is
//! still differentiated exactly where eq 6 is), and the corrugation goes. Pairs between fluid
//! particles are unchanged, so CMPS stays exactly antisymmetric between them.
//!
//! # The normal
//! nⱼ at a wall particle is the direction opposite the sum of r_jk over its wall and dummy
//! neighbours k: the solid lies on one side of the wall layer, so the sum points into it (on a
//! flat bed straight down, at a convex corner along the diagonal). A dummy particle, whose
//! solid neighbourhood can be nearly symmetric, takes the normal of its nearest wall particle.
//! It is found from the particles at each step, so it follows moving walls (the paddle) and
//! needs no geometry; a wall particle with no solid neighbour has no normal, and its pairs keep
//! the radial form.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::Stencil;
use crate::model::particles::{Kind, Vector};

/// How wall and dummy neighbours enter the pressure gradient (`method.wall_repulsion`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallRepulsion {
    /// The pair term along r_ij, as between fluid particles (the MPS textbook).
    #[default]
    Radial,
    /// The pair term along the wall's normal, the difference pⱼ − pᵢ along the wall.
    Normal,
}

/// nⱼ of every wall and dummy particle (zero at fluid particles and where there is none),
/// kept as D numbers per particle so that one operator serves both dimensions.
#[derive(Default)]
pub struct WallNormals {
    normal: Vec<f64>,
    /// The wall particles' normals, which the dummies copy (scratch of [`Self::update`]).
    wall: Vec<f64>,
}

impl WallNormals {
    /// The normals of the particles of `stencil`.
    pub fn update<const D: usize>(&mut self, stencil: &Stencil<'_, D>) {
        let solid = |k: usize| stencil.kind[k] != Kind::Fluid;
        self.wall.resize(D * stencil.len(), 0.0);
        self.wall.par_chunks_mut(D).enumerate().for_each(|(j, n)| {
            n.fill(0.0);
            if stencil.kind[j] == Kind::Wall {
                let inward: Vector<D> = stencil.neighbours.of(j).iter().filter(|&&k| solid(k)).map(|&k| stencil.r_ij(j, k)).sum();
                let length = inward.norm();
                if length > 0.0 {
                    n.copy_from_slice((-inward / length).as_slice());
                }
            }
        });
        let wall = &self.wall;
        self.normal.resize(D * stencil.len(), 0.0);
        self.normal.par_chunks_mut(D).enumerate().for_each(|(d, n)| {
            // A wall particle keeps its own; a dummy takes its nearest wall particle's.
            let source = match stencil.kind[d] {
                Kind::Wall => Some(d),
                Kind::Dummy => stencil
                    .neighbours
                    .of(d)
                    .iter()
                    .copied()
                    .filter(|&j| stencil.kind[j] == Kind::Wall)
                    .min_by(|&a, &b| stencil.r_ij(d, a).norm_squared().total_cmp(&stencil.r_ij(d, b).norm_squared())),
                Kind::Fluid => None,
            };
            match source {
                Some(j) => n.copy_from_slice(&wall[D * j..D * (j + 1)]),
                None => n.fill(0.0),
            }
        });
    }

    /// nⱼ (zero where there is none).
    #[inline]
    pub fn of<const D: usize>(&self, j: usize) -> Vector<D> {
        Vector::<D>::from_column_slice(&self.normal[D * j..D * (j + 1)])
    }
}

/// The pair vector of a wall or dummy neighbour with normal `n_j`: `term` (the gradient's pair
/// term over |r|², times w) along the normal, `difference` ((pⱼ − pᵢ) w/|r|²) along the wall;
/// `term` along r_ij where there is no normal.
#[inline]
pub fn wall_pair<const D: usize>(r_ij: &Vector<D>, n_j: &Vector<D>, term: f64, difference: f64) -> Vector<D> {
    if *n_j == Vector::<D>::zeros() {
        return r_ij * term;
    }
    let normal = n_j * r_ij.dot(n_j);
    normal * term + (r_ij - normal) * difference
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::space::Space;

    /// Round-off of a sum of a few dozen unit vectors.
    const ROUND_OFF: f64 = 1e-12;
    /// Relative round-off of a gradient summed from pressures of 2·10⁴ Pa over a few dozen pairs.
    const GRADIENT_ROUND_OFF: f64 = 1e-9;

    /// An L-shaped wall (a bed y = 0 and a side x = 0, one wall layer and two dummy layers
    /// outside it): normals +y along the bed, +x along the side, the diagonal at the corner.
    #[test]
    fn normals_of_a_bed_and_a_side_wall() {
        let l0 = 0.1;
        let mut position = Vec::new();
        let mut kind = Vec::new();
        for a in -2..20 {
            for b in -2..20 {
                let (x, y) = (a as f64 * l0, b as f64 * l0);
                let layer = (-a).max(-b);
                if layer < 0 {
                    continue;
                }
                position.push(Vector::<2>::new(x, y));
                kind.push(if layer == 0 { Kind::Wall } else { Kind::Dummy });
            }
        }
        let space = Space::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(3.0), [false; 2]);
        let cutoff = 3.1 * l0;
        let grid = CellGrid::build(&position, &space, cutoff);
        let neighbours = NeighbourList::build(&position, &space, &grid, cutoff);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let mut normals = WallNormals::default();
        normals.update(&stencil);
        for (k, x) in position.iter().enumerate() {
            let n = normals.of::<2>(k);
            let expected = if x[0] > 0.35 && x[1] < 0.35 {
                Vector::<2>::new(0.0, 1.0)
            } else if x[1] > 0.35 && x[0] < 0.35 {
                Vector::<2>::new(1.0, 0.0)
            } else if (x[0] - x[1]).abs() < 1e-9 {
                Vector::<2>::new(1.0, 1.0).normalize()
            } else {
                continue;
            };
            // Away from the wall's ends, whose neighbourhoods are cut.
            if x[0] > 1.5 || x[1] > 1.5 {
                continue;
            }
            assert!((n - expected).norm() < ROUND_OFF, "{:?} at {x:?}: normal {n:?}, expected {expected:?}", kind[k]);
        }
    }

    /// A lattice of fluid on a bed (one wall layer, three dummy layers) with a linear pressure
    /// p = c + G·x: at the first fluid rows, where a third of the neighbours are wall and dummy
    /// particles, the normal repulsion gives what the radial one gives — the lattice's symmetry
    /// cancels what the split changes of the repulsive part — which for CMPS and GC, whose sums
    /// take in the dummies, is G itself.
    #[test]
    fn normal_repulsion_keeps_the_gradient_of_a_linear_field_at_the_bed() {
        use crate::model::weight::LatticeReference;
        use crate::scheme::operators::cmps::{Cmps, CmpsReference};
        use crate::scheme::operators::corrected::{Corrected, GcPair};
        use crate::scheme::operators::{Mps, PressureGradient};
        let l0 = 0.1;
        let (mut position, mut kind) = (Vec::new(), Vec::new());
        for a in 0..20 {
            for b in -3..12 {
                position.push(Vector::<2>::new((a as f64 + 0.5) * l0, (b as f64 + 0.5) * l0));
                kind.push(match b {
                    -1 => Kind::Wall,
                    b if b < -1 => Kind::Dummy,
                    _ => Kind::Fluid,
                });
            }
        }
        let slope = Vector::<2>::new(300.0, -9810.0);
        let pressure: Vec<f64> = position.iter().map(|x| 20_000.0 + slope.dot(x)).collect();
        let space = Space::new(Vector::<2>::new(-0.5, -0.5), Vector::<2>::new(2.5, 1.7), [false; 2]);
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let cutoff = 3.1 * l0;
        let grid = CellGrid::build(&position, &space, cutoff);
        let neighbours = NeighbourList::build(&position, &space, &grid, cutoff);
        let stencil = Stencil { position: &position, kind: &kind, neighbours: &neighbours, space: &space, owned: None };
        let gradient_of = |mut op: Box<dyn PressureGradient<2>>| {
            let mut grad = vec![Vector::<2>::zeros(); position.len()];
            op.gradient(&stencil, &pressure, &mut grad);
            grad
        };
        let make = |name: &str, walls: WallRepulsion| -> Box<dyn PressureGradient<2>> {
            match name {
                "mps" => Box::new(Mps::with_walls(reference, walls)),
                "cmps" => Box::new(Cmps::with_walls(CmpsReference::Zero, reference, walls)),
                _ => Box::new(Corrected::with_walls(GcPair::NeighbourMinimum, reference, walls)),
            }
        };
        // MPS leaves the dummies out of eq 6, so its first rows are not exact either way.
        for (name, exact) in [("mps", false), ("cmps", true), ("gc", true)] {
            let (normal, radial) = (gradient_of(make(name, WallRepulsion::Normal)), gradient_of(make(name, WallRepulsion::Radial)));
            for (k, x) in position.iter().enumerate() {
                // The first three rows, away from the lattice's ends.
                if kind[k] != Kind::Fluid || x[1] > 0.3 || x[0] < 0.5 || x[0] > 1.5 {
                    continue;
                }
                let scale = GRADIENT_ROUND_OFF * slope.norm();
                assert!((normal[k] - radial[k]).norm() < scale, "{name} at {x:?}: normal {:?}, radial {:?}", normal[k], radial[k]);
                if exact {
                    assert!((normal[k] - slope).norm() < scale, "{name} at {x:?}: {:?} against G = {slope:?}", normal[k]);
                }
            }
        }
    }

    /// The split keeps the normal part of the term and the tangential part of the difference.
    #[test]
    fn wall_pair_splits_along_the_normal() {
        let r = Vector::<2>::new(0.3, -0.4);
        let n = Vector::<2>::new(0.0, 1.0);
        let f = wall_pair(&r, &n, 2.0, 0.5);
        assert!((f - Vector::<2>::new(0.15, -0.8)).norm() < ROUND_OFF, "{f:?}");
        // With no normal the pair is radial.
        let f = wall_pair(&r, &Vector::<2>::zeros(), 2.0, 0.5);
        assert!((f - r * 2.0).norm() < ROUND_OFF, "{f:?}");
    }
}
