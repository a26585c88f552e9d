//! DS, the dynamic stabilisation of Tsuruta, Khayyer & Gotoh (2013, Comput. Fluids 82, 158–164),
//! as the collision stage (`method.collision = "dynamic-stabilisation"`): a pair that the
//! predictor brought closer than a minimum distance d gets the equal and opposite velocity change
//! along its line that puts it back at d within the step, and no more.
//!
//! **Principle** (the paper's: a pairwise repulsion that conserves linear momentum, acts only on
//! pairs closer than a threshold distance, and is sized from the step, so that the minimum
//! distance holds at the step's end whatever the approach speed, instead of a fixed coefficient
//! of restitution). The paper writes the term as an extra pressure-gradient-like acceleration; it
//! is derived here from that principle for the stage it fills, and the paper's printed equations
//! were not at hand to compare term by term.
//!
//! **Derivation.** The predictor gives r*ᵢ = rⁿᵢ + u*ᵢΔt; this stage changes u*ᵢ by Δuᵢ and the
//! step moves r*ᵢ by ΔuᵢΔt ([`super::Collision`]). Take a pair at s = |r*ᵢⱼ| < d, r*ᵢⱼ = r*ⱼ − r*ᵢ,
//! eᵢⱼ = r*ᵢⱼ/s. Ask for (a) a central correction, Δuᵢ ∥ eᵢⱼ ∥ Δuⱼ; (b) linear momentum kept,
//! mᵢΔuᵢ + mⱼΔuⱼ = 0; (c) the pair at distance d along its line after the move,
//! (Δuⱼ − Δuᵢ)·eᵢⱼ Δt = d − s. Then
//!
//! Δuᵢ = −mⱼ/(mᵢ + mⱼ) · (d − s)/Δt · eᵢⱼ,   Δuⱼ = +mᵢ/(mᵢ + mⱼ) · (d − s)/Δt · eᵢⱼ,
//!
//! the impulse μ(d − s)/Δt (μ the reduced mass) of a force μ(d − s)/Δt² over the step, which is
//! the paper's pressure-like form. Equal fluid masses give the share ½. A wall or dummy particle
//! has infinite mass (its motion is prescribed): the fluid particle takes the whole correction,
//! share 1, and the wall is not moved. Each particle gathers the sum of its pairs' terms (the
//! pairs of a cluster are corrected as if each were alone, as the paper sums them).
//!
//! **Relative velocity.** The term reads positions only, but the positions are the predicted
//! ones, r*ᵢⱼ = rⁿᵢⱼ + u*ᵢⱼΔt, so it is the relative velocity that decides: a pair that meets head
//! on from rⁿ ≥ d has its approach speed cut to (d − |rⁿᵢⱼ|)/Δt ≤ 0 at most, so its relative
//! kinetic energy falls (a perfectly inelastic contact at distance d); a wall that moves (a
//! wavemaker) has already moved to r*, so the fluid is kept d from where the wall will be. A
//! pair that the pressure corrector left closer than d is pushed out to d within the next step,
//! at (d − s)/Δt: that can add energy (`energy_collision` in diagnostics.csv counts it).
//!
//! **Conservation.** The pair term is a scalar function of |r*ᵢⱼ|² times r*ᵢⱼ, and r*ⱼᵢ is bitwise
//! −r*ᵢⱼ ([`crate::model::space::Space::displacement`]), so the term of j on i is bitwise the
//! negative of that of i on j: linear momentum is kept to the round-off of the gathers, and
//! angular momentum too, the impulses being along the lines of centres. A regular lattice of
//! spacing l0 > d (at rest or in rigid motion) is left unchanged.

use serde::{Deserialize, Serialize};

use super::{Collision, Context, Operator, Stencil};
use crate::model::particles::{Kind, Vector};

/// DS: pairs closer than `distance` after the predictor are put back at `distance` within the
/// step by equal and opposite velocity changes along their line (the fluid particle alone
/// against walls).
pub struct DynamicStabilisation {
    /// d [m].
    pub distance: f64,
}

/// The parameters of [`DynamicStabilisation`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DynamicStabilisationParameters {
    /// d, × l0: the minimum distance DS keeps between a pair (fluid–fluid and fluid–wall) at the
    /// end of each step. In [0, 1); 0 disables. Default 0.8.
    pub stabilisation_distance: f64,
}

impl Default for DynamicStabilisationParameters {
    fn default() -> Self {
        Self { stabilisation_distance: 0.8 }
    }
}

impl Operator for DynamicStabilisation {
    const NAME: &'static str = "dynamic-stabilisation";
    type Parameters = DynamicStabilisationParameters;

    fn new<const D: usize>(parameters: Self::Parameters, context: &Context) -> Self {
        Self { distance: parameters.stabilisation_distance * context.l0 }
    }

    fn problems(parameters: &Self::Parameters) -> Vec<(&'static str, String)> {
        let d = parameters.stabilisation_distance;
        if (0.0..1.0).contains(&d) {
            Vec::new()
        } else {
            vec![("stabilisation_distance", format!("must be in [0, 1) (units of the spacing), got {d}"))]
        }
    }
}

/// The velocity change of i from its pair with j, r_ij = r*ⱼ − r*ᵢ: −share · (d − s)/Δt · r_ij/s
/// for s = |r_ij| < d, zero otherwise; `share` is ½ against a fluid particle, 1 against a wall.
/// A function of r_ij and |r_ij|² alone, so that the term of the pair (j, i) is bitwise its
/// negative.
#[inline]
fn pair_term<const D: usize>(r_ij: &Vector<D>, distance: f64, share: f64, dt: f64) -> Vector<D> {
    let s2 = r_ij.norm_squared();
    if s2 >= distance * distance || s2 == 0.0 {
        return Vector::<D>::zeros();
    }
    let s = s2.sqrt();
    r_ij * (-share * (distance - s) / (s * dt))
}

impl<const D: usize> Collision<D> for DynamicStabilisation {
    fn is_active(&self) -> bool {
        self.distance > 0.0
    }

    fn velocity_change(&mut self, stencil: &Stencil<'_, D>, _velocity: &[Vector<D>], dt: f64, out: &mut [Vector<D>]) {
        let distance = self.distance;
        stencil.sum_over_fluid(1.0, out, |i, j, du: &mut Vector<D>| {
            let share = if stencil.kind[j] == Kind::Fluid { 0.5 } else { 1.0 };
            *du += pair_term(&stencil.r_ij(i, j), distance, share, dt);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList};
    use crate::model::space::Space;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const L0: f64 = 0.1;
    const DT: f64 = 1e-3;
    /// Round-off of a distance of order l0 after a move of order l0 (a few ulps of 0.1 m).
    const DISTANCE_ROUND_OFF: f64 = 1e-15;
    /// Round-off bound on a sum of O(1) velocity changes over a few thousand pairs, relative to
    /// the sum of their magnitudes (measured 2e-17 on the cloud below).
    const ROUND_OFF: f64 = 1e-13;

    struct Cloud {
        position: Vec<Vector<2>>,
        kind: Vec<Kind>,
        space: Space<2>,
        neighbours: NeighbourList,
    }

    impl Cloud {
        fn new(position: Vec<Vector<2>>, kind: Vec<Kind>) -> Self {
            let space = Space::new(Vector::<2>::repeat(-1.0), Vector::<2>::repeat(3.0), [false; 2]);
            let grid = CellGrid::build(&position, &space, 2.1 * L0);
            let neighbours = NeighbourList::build(&position, &space, &grid, 2.1 * L0);
            Cloud { position, kind, space, neighbours }
        }

        fn velocity_change(&self, ds: &mut DynamicStabilisation, velocity: &[Vector<2>]) -> Vec<Vector<2>> {
            let stencil = Stencil { position: &self.position, kind: &self.kind, neighbours: &self.neighbours, space: &self.space, owned: None };
            let mut out = vec![Vector::<2>::repeat(f64::NAN); self.position.len()];
            ds.velocity_change(&stencil, velocity, DT, &mut out);
            out
        }
    }

    fn ds() -> DynamicStabilisation {
        DynamicStabilisation { distance: 0.8 * L0 }
    }

    /// 400 fluid particles uniformly at random in a 2 m square (many pairs closer than d), with
    /// random velocities.
    fn random_cloud(seed: u64) -> (Cloud, Vec<Vector<2>>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let position = (0..400).map(|_| Vector::<2>::new(rng.random_range(0.0..2.0), rng.random_range(0.0..2.0))).collect();
        let velocity = (0..400).map(|_| Vector::<2>::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
        (Cloud::new(position, vec![Kind::Fluid; 400]), velocity)
    }

    /// A predicted pair: rⁿ one spacing apart, approaching head on at 2v, so that r* is 0.5 l0
    /// apart. After the stage's move the pair is exactly d apart, with momentum unchanged.
    #[test]
    fn a_pair_approaching_head_on_ends_the_step_at_the_minimum_distance() {
        let v = 0.25 * L0 / DT;
        let x_n = [Vector::<2>::new(0.5, 0.5), Vector::<2>::new(0.5 + L0 * 0.6, 0.5 + L0 * 0.8)];
        let e = (x_n[1] - x_n[0]) / L0;
        let velocity = vec![e * v, -e * v];
        let position: Vec<Vector<2>> = (0..2).map(|k| x_n[k] + velocity[k] * DT).collect();
        let cloud = Cloud::new(position.clone(), vec![Kind::Fluid; 2]);
        let mut ds = ds();
        let du = cloud.velocity_change(&mut ds, &velocity);
        assert_eq!(du[0], -du[1], "momentum");
        let after: Vec<Vector<2>> = (0..2).map(|k| position[k] + du[k] * DT).collect();
        let s = (after[1] - after[0]).norm();
        assert!((s - ds.distance).abs() < DISTANCE_ROUND_OFF, "separation {s} vs d = {}", ds.distance);
        // The approach speed 2v is cut to (d − l0)/Δt: closing, but slower (an inelastic contact).
        let closing = ((velocity[1] + du[1]) - (velocity[0] + du[0])).dot(&e);
        let expected = (ds.distance - L0) / DT;
        assert!((closing - expected).abs() < 1e-12 * v, "closing speed {closing} vs {expected}");
        assert!(closing.abs() < 2.0 * v);
    }

    /// Against a wall particle, moving towards the fluid as a wavemaker's paddle: the fluid
    /// particle alone is corrected, and ends d from the wall particle's predicted position.
    #[test]
    fn a_particle_meeting_a_moving_wall_ends_the_step_at_the_minimum_distance_from_it() {
        let wall_speed = 0.1 * L0 / DT;
        let fluid_speed = -0.3 * L0 / DT;
        let velocity = vec![Vector::<2>::new(fluid_speed, 0.0), Vector::<2>::new(wall_speed, 0.0)];
        let x_n = [Vector::<2>::new(0.5 + L0, 0.5), Vector::<2>::new(0.5, 0.5)];
        let position: Vec<Vector<2>> = (0..2).map(|k| x_n[k] + velocity[k] * DT).collect();
        let cloud = Cloud::new(position.clone(), vec![Kind::Fluid, Kind::Wall]);
        let mut ds = ds();
        let du = cloud.velocity_change(&mut ds, &velocity);
        assert_eq!(du[1], Vector::<2>::zeros(), "the wall is not corrected");
        let s = (position[0] + du[0] * DT - position[1]).norm();
        assert!((s - ds.distance).abs() < DISTANCE_ROUND_OFF, "separation {s} vs d = {}", ds.distance);
    }

    #[test]
    fn pair_terms_are_bitwise_antisymmetric_and_momentum_is_kept() {
        let (cloud, velocity) = random_cloud(3);
        let stencil = Stencil { position: &cloud.position, kind: &cloud.kind, neighbours: &cloud.neighbours, space: &cloud.space, owned: None };
        let mut acting = 0;
        for i in 0..400 {
            for &j in cloud.neighbours.of(i) {
                let (f_ij, f_ji) = (pair_term(&stencil.r_ij(i, j), 0.8 * L0, 0.5, DT), pair_term(&stencil.r_ij(j, i), 0.8 * L0, 0.5, DT));
                assert_eq!(f_ij, -f_ji, "pair ({i}, {j})");
                acting += usize::from(f_ij != Vector::<2>::zeros());
            }
        }
        let du = cloud.velocity_change(&mut ds(), &velocity);
        let net: Vector<2> = du.iter().sum();
        let scale: f64 = du.iter().map(|u| u.norm()).sum();
        println!("{} acting pair terms; relative net momentum change {:.3e}", acting, net.norm() / scale);
        assert!(acting > 100, "the cloud must exercise the term: {acting} pair terms act");
        assert!(net.norm() <= ROUND_OFF * scale, "net momentum change {:.3e} of {scale:.3e}", net.norm());
    }

    /// A lattice of spacing l0 > d with walls below, moving rigidly or at rest: no change.
    #[test]
    fn a_regular_lattice_is_left_alone() {
        let n = 12;
        let position: Vec<Vector<2>> = (0..n * n).map(|k| Vector::<2>::new((k % n) as f64 * L0, (k / n) as f64 * L0)).collect();
        let kind: Vec<Kind> = (0..n * n).map(|k| if k < 2 * n { Kind::Wall } else { Kind::Fluid }).collect();
        let cloud = Cloud::new(position, kind);
        for velocity in [Vector::<2>::zeros(), Vector::<2>::new(3.0, -1.0)] {
            let du = cloud.velocity_change(&mut ds(), &vec![velocity; n * n]);
            assert!(du.iter().all(|u| *u == Vector::<2>::zeros()), "velocity {velocity:?}");
        }
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_count() {
        let (cloud, velocity) = random_cloud(5);
        let with = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            pool.install(|| cloud.velocity_change(&mut ds(), &velocity))
        };
        let one = with(1);
        assert!(one.iter().any(|u| *u != Vector::<2>::zeros()));
        assert_eq!(one, with(4));
    }

    #[test]
    fn the_distance_must_be_below_one_spacing() {
        for (d, ok) in [(0.0, true), (0.8, true), (1.0, false), (-0.1, false), (f64::NAN, false)] {
            let problems = DynamicStabilisation::problems(&DynamicStabilisationParameters { stabilisation_distance: d });
            assert_eq!(problems.is_empty(), ok, "{d}: {problems:?}");
        }
    }
}
