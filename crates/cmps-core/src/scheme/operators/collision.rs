//! The collision stage after the predictor, and the MPS textbook's collision guard: fluid pairs
//! that approach closer than a fraction of l0 exchange the impulse of an inelastic collision
//! along their line, so that the PPE sees no pair at near-zero range, where w = r_e/r − 1 grows
//! without bound.

use serde::{Deserialize, Serialize};

use super::{Collision, Context, NoParameters, Operator, Stencil, WallNormals};
use rayon::prelude::*;

use crate::model::particles::{Kind, Vector};

/// Fluid pairs approaching closer than `distance` exchange the impulse of an inelastic
/// collision (restitution e) along their line; equal masses, so the change of i is the exact
/// negative of that of j and momentum is kept.
///
/// Against the wall (wall and dummy particles: infinite mass, moving with the wall) the fluid
/// particle alone rebounds, once, along the wall's normal (the mean of the normals of the solid
/// particles within `wall_distance`, [`WallNormals`]), relative to their mean velocity. That
/// reach is at least [`wall_reach`]: a wall layer on the square lattice has holes,
/// l0·√(D − 1)/2 from their particles (0.71 l0 in 3D), and a particle crossing a layer through a
/// hole is never nearer its particles than that; a guard at `distance` = 0.5 l0 alone lets it
/// through (measured: the surge of SPHERIC Test 2 at l0 = H/11 crossed the four layers of the
/// far wall in 3D, and the run exploded). The rebound goes along the normal, not along each
/// pair's line: near a hole those lines lie almost along the wall, and a particle sliding along
/// the wall would be braked by every wall particle it passes (the egg crate of
/// `wall_normal`; measured: pair lines slowed SPHERIC Test 2's surge by 2 % at 0.4 s). Where
/// the solid particles in reach have no normal, the mean direction to them stands in.
pub struct CollisionGuard {
    /// [m].
    pub distance: f64,
    /// [m].
    pub wall_distance: f64,
    /// e ∈ [0, 1].
    pub restitution: f64,
    normals: WallNormals,
}

/// The guard's least reach from a wall or dummy particle, × l0: the radius l0·√(D − 1)/2 of a
/// wall layer's holes, widened so that a particle crossing the layer through a hole's centre is
/// caught within l0/4 of the layer (at 0.2 l0 per step, the Courant limit, it takes two steps
/// there): √((D − 1)/4 + 1/16), 0.56 in 2D and 0.75 in 3D.
pub fn wall_reach(dimension: usize) -> f64 {
    ((dimension as f64 - 1.0) / 4.0 + 1.0 / 16.0).sqrt()
}

/// The parameters of [`CollisionGuard`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CollisionGuardParameters {
    /// Guard distance, × l0: pairs approaching closer exchange an impulse. 0 disables. Default 0.5.
    pub collision_distance: f64,
    /// Restitution coefficient. Default 0.2.
    pub collision_restitution: f64,
}

impl Default for CollisionGuardParameters {
    fn default() -> Self {
        Self { collision_distance: 0.5, collision_restitution: 0.2 }
    }
}

impl Operator for CollisionGuard {
    const NAME: &'static str = "guard";
    type Parameters = CollisionGuardParameters;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self {
        let distance = parameters.collision_distance * context.l0;
        let wall_distance = if distance > 0.0 { distance.max(wall_reach(D) * context.l0) } else { 0.0 };
        Self { distance, wall_distance, restitution: parameters.collision_restitution, normals: WallNormals::default() }
    }

    fn problems(parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        let mut problems = Vec::new();
        let (distance, e) = (parameters.collision_distance, parameters.collision_restitution);
        if !(0.0..1.0).contains(&distance) {
            problems.push(("collision_distance", format!("must be in [0, 1) (units of the spacing), got {distance}")));
        }
        if !(0.0..=1.0).contains(&e) {
            problems.push(("collision_restitution", format!("must be in [0, 1], got {e}")));
        }
        problems
    }
}

impl<const D: usize> Collision<D> for CollisionGuard {
    fn is_active(&self) -> bool {
        self.distance > 0.0
    }

    fn velocity_change(&mut self, stencil: &Stencil<'_, D>, velocity: &[Vector<D>], _dt: f64, out: &mut [Vector<D>]) {
        let (d2, wall_d2) = (self.distance * self.distance, self.wall_distance * self.wall_distance);
        let restitution = self.restitution;
        if wall_d2 > 0.0 {
            self.normals.update(stencil);
        }
        let normals = &self.normals;
        out.par_iter_mut().enumerate().for_each(|(i, du)| {
            *du = Vector::<D>::zeros();
            if stencil.kind[i] != Kind::Fluid {
                return;
            }
            // Into the wall: the sum of the solid neighbours' inward normals in reach (and of the
            // unit vectors to them, where they have none), and the sum of their velocities.
            let (mut into_wall, mut towards_wall) = (Vector::<D>::zeros(), Vector::<D>::zeros());
            let (mut wall_velocity, mut walls) = (Vector::<D>::zeros(), 0usize);
            for &j in stencil.neighbours.of(i) {
                let r_ij = stencil.r_ij(i, j);
                let r2 = r_ij.norm_squared();
                if r2 == 0.0 {
                    continue;
                }
                if stencil.kind[j] != Kind::Fluid {
                    if r2 < wall_d2 {
                        into_wall -= normals.of::<D>(j);
                        towards_wall += r_ij / r2.sqrt();
                        wall_velocity += velocity[j];
                        walls += 1;
                    }
                } else if r2 < d2 {
                    let e_ij = r_ij / r2.sqrt();
                    let approach = (velocity[j] - velocity[i]).dot(&e_ij);
                    if approach < 0.0 {
                        *du += e_ij * ((1.0 + restitution) * 0.5 * approach);
                    }
                }
            }
            let direction = if into_wall.norm_squared() > 0.0 { into_wall } else { towards_wall };
            let norm = direction.norm();
            if walls > 0 && norm > 0.0 {
                let e = direction / norm;
                let approach = (wall_velocity / walls as f64 - velocity[i]).dot(&e);
                if approach < 0.0 {
                    *du += e * ((1.0 + restitution) * approach);
                }
            }
        });
    }
}

/// No collision stage.
pub struct NoCollision;

impl Operator for NoCollision {
    const NAME: &'static str = "none";
    type Parameters = NoParameters;

    fn new<const D: usize>(_: NoParameters, _: &Context) -> Self {
        NoCollision
    }
}

impl<const D: usize> Collision<D> for NoCollision {
    fn is_active(&self) -> bool {
        false
    }

    fn velocity_change(&mut self, _: &Stencil<'_, D>, _: &[Vector<D>], _: f64, out: &mut [Vector<D>]) {
        out.fill(Vector::<D>::zeros());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::space::Space;

    const L0: f64 = 0.1;

    /// The guard's velocity changes for particles at `position` of `kind` moving at `velocity`.
    fn guard<const D: usize>(position: &[Vector<D>], kind: &[Kind], velocity: &[Vector<D>]) -> Vec<Vector<D>> {
        let space = Space::new(Vector::<D>::repeat(-1.0), Vector::<D>::repeat(2.0), [false; D]);
        let grid = CellGrid::build(position, &space, 2.1 * L0);
        let neighbours = NeighbourList::build(position, &space, &grid, 2.1 * L0);
        let stencil = Stencil { position, kind, neighbours: &neighbours, space: &space, owned: None };
        let mut guard = CollisionGuard { distance: 0.5 * L0, wall_distance: wall_reach(D) * L0, restitution: 0.2, normals: WallNormals::default() };
        let mut du = vec![Vector::<D>::zeros(); position.len()];
        guard.velocity_change(&stencil, velocity, 1e-3, &mut du);
        du
    }

    /// A 3D floor: a wall layer z = 0 on the lattice (x, y) = (k + ½)·l0 over a dummy layer
    /// z = −l0 (so the wall particles' normal is +z), and one fluid particle at `x`.
    fn floor(x: Vector<3>) -> (Vec<Vector<3>>, Vec<Kind>) {
        let mut position: Vec<Vector<3>> = (0..2)
            .flat_map(|layer| (0..6).flat_map(move |a| (0..6).map(move |b| Vector::<3>::new((a as f64 + 0.5) * L0, (b as f64 + 0.5) * L0, -(layer as f64) * L0))))
            .collect();
        let mut kind: Vec<Kind> = (0..72).map(|k| if k < 36 { Kind::Wall } else { Kind::Dummy }).collect();
        position.push(x);
        kind.push(Kind::Fluid);
        (position, kind)
    }

    /// A fluid particle crossing the floor's wall layer through a hole's centre (0.1 l0 above
    /// the layer, 0.71 l0 from the four nearest wall particles), moving into the wall and along
    /// it: it rebounds along the normal with the restitution (w → −e·w) and keeps its speed
    /// along the wall. The old pairwise guard at 0.5 l0 left it untouched.
    #[test]
    fn a_particle_crossing_a_3d_wall_layer_through_a_hole_rebounds_along_the_normal() {
        let (position, kind) = floor(Vector::<3>::new(3.0 * L0, 3.0 * L0, 0.1 * L0));
        let mut velocity = vec![Vector::<3>::zeros(); position.len()];
        velocity[72] = Vector::<3>::new(0.3, 0.0, -2.0);
        let du = guard(&position, &kind, &velocity);
        let u = velocity[72] + du[72];
        assert!((u - Vector::<3>::new(0.3, 0.0, 0.2 * 2.0)).norm() < 1e-12, "velocity after the guard {u:?}");
        assert!(du[..72].iter().all(|d| d.norm() == 0.0), "wall particles do not move");
        // Moving away from the wall: no change.
        velocity[72] = Vector::<3>::new(0.3, 0.0, 2.0);
        assert_eq!(guard(&position, &kind, &velocity)[72], Vector::<3>::zeros());
    }

    /// A fluid particle sliding fast along the floor and sinking slowly, 0.55 l0 above the wall
    /// layer and 0.45 l0 behind one wall particle (0.71 l0 from it, the line to it leaning 39°
    /// forward): only the sinking is reversed; its speed along the floor stays (the pair line
    /// would have braked it by (1 + e)·|u·e_ij|·sin 39° ≈ 1.0 m/s of its 2 m/s).
    #[test]
    fn a_particle_sliding_along_the_floor_keeps_its_speed_along_it() {
        let (position, kind) = floor(Vector::<3>::new(2.05 * L0, 2.5 * L0, 0.55 * L0));
        let mut velocity = vec![Vector::<3>::zeros(); position.len()];
        velocity[72] = Vector::<3>::new(2.0, 0.0, -0.1);
        let u = velocity[72] + guard(&position, &kind, &velocity)[72];
        assert!((u - Vector::<3>::new(2.0, 0.0, 0.02)).norm() < 1e-12, "velocity after the guard {u:?}");
    }

    /// Two fluid particles approaching head-on closer than 0.5 l0: the changes are opposite
    /// (momentum kept) and the relative normal speed is reversed with the restitution.
    #[test]
    fn a_fluid_pair_keeps_its_momentum_and_rebounds_with_the_restitution() {
        let position = vec![Vector::<2>::new(0.5, 0.5), Vector::<2>::new(0.5 + 0.4 * L0, 0.5)];
        let velocity = vec![Vector::<2>::new(1.0, 0.5), Vector::<2>::new(-1.0, 0.0)];
        let du = guard(&position, &[Kind::Fluid, Kind::Fluid], &velocity);
        assert!((du[0] + du[1]).norm() < 1e-15, "momentum: {:?}", du[0] + du[1]);
        let relative = (velocity[1] + du[1] - velocity[0] - du[0])[0];
        assert!((relative - 0.2 * 2.0).abs() < 1e-12, "relative speed after {relative}");
        assert!((du[0][1]).abs() < 1e-15, "no change across the line");
    }

    /// The reach of the wall guard in 2D and 3D, and the holes it covers.
    #[test]
    fn the_wall_reach_covers_the_holes_of_a_wall_layer() {
        for dimension in [2, 3] {
            let hole = ((dimension as f64 - 1.0) / 4.0).sqrt();
            let reach = wall_reach(dimension);
            // A particle at a hole's centre a quarter spacing from the layer is within reach.
            assert!((hole * hole + 1.0 / 16.0).sqrt() <= reach + 1e-15 && reach < 1.0, "{dimension}D: reach {reach}");
        }
        assert!((wall_reach(3) - 0.75).abs() < 1e-15);
    }
}
