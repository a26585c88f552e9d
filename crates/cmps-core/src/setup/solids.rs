//! Where the resting tanks and boxes of a case are solid, for the step to take out fluid
//! particles that got into them.
//!
//! A tank's walls are open at the top: their wall and dummy layers end at the tank's height
//! with nothing over them. Water thrown above a tank can land on the top of a wall, and a fluid
//! particle that sinks between its layers has a number density far above n0 with wall and
//! dummy neighbours on every side: the PPE gives it a pressure of 10⁸ Pa, the pressure's Courant
//! limit takes Δt to 10⁻⁵ s, and the run stalls (measured on `cases/lobovsky_2014_dam_break_3d.toml`
//! at l0 = 0.01 m: a particle of the splash over the far corner sank into a side wall's top at
//! t = 0.98 s, 1.5·10⁸ Pa, Δt from 7.7·10⁻⁴ to 1.3·10⁻⁵ s; docs/robustness.md). Such a particle
//! has left the fluid as surely as one thrown out of the domain: the step gives it the free
//! surface's pressure (its number density there is no water's, and a PPE that reads it as
//! compression kicks the whole tank: a particle put 1.2 l0 into a 2D tank's wall made the first
//! step's pressure Courant limit cut Δt to 10⁻⁵ s, where the standard source's 1/Δt² threw a
//! particle in the middle of the water to 2.7·10⁴ m/s), and at its end removes it as one
//! that left the domain.
//!
//! A particle counts as inside when it is more than [`DEPTH_SPACINGS`] spacings behind the wall's
//! surface: past the first wall layer (l0/2 behind the surface), where no fluid particle of a
//! running flow is, while the fluid's own first layer (l0/2 in front) and a brief overshoot of
//! the surface are left alone. For a tank, "behind" is beyond any of its five walls' planes
//! (below the floor or outside the sides), at any height: water that has gone over a side has
//! left the tank. Moving boxes, and walls from polylines and STL surfaces, are not checked.

use crate::model::particles::Vector;
use crate::setup::case::Case;

/// How far behind a wall's surface a fluid particle is taken out, in spacings.
pub const DEPTH_SPACINGS: f64 = 1.0;

/// The solid regions of a case's resting tanks and boxes.
#[derive(Clone, Debug, Default)]
pub struct Solids<const D: usize> {
    /// Inner corners of each tank.
    tanks: Vec<(Vector<D>, Vector<D>)>,
    /// Corners of each resting box.
    boxes: Vec<(Vector<D>, Vector<D>)>,
    /// DEPTH_SPACINGS · l0 [m].
    depth: f64,
}

impl<const D: usize> Solids<D> {
    /// The tanks and resting boxes of `case`.
    pub fn of(case: &Case) -> Self {
        let vector = |v: &[f64]| Vector::<D>::from_fn(|k, _| v[k]);
        let resting = |velocity: &Option<Vec<f64>>| velocity.as_ref().is_none_or(|v| v.iter().all(|&c| c == 0.0));
        let mut solids = Self { depth: DEPTH_SPACINGS * case.particles.spacing, ..Default::default() };
        for wall in &case.wall {
            if let Some(tank) = &wall.tank {
                solids.tanks.push((vector(&tank.min), vector(&tank.max)));
            }
            if let Some(solid) = wall.solid_box.as_ref().filter(|_| resting(&wall.velocity)) {
                solids.boxes.push((vector(&solid.min), vector(&solid.max)));
            }
        }
        solids
    }

    /// Whether nothing is checked.
    pub fn is_empty(&self) -> bool {
        self.tanks.is_empty() && self.boxes.is_empty()
    }

    /// Whether `x` is more than the depth behind the surface of a tank's wall or inside a box.
    pub fn contain(&self, x: &Vector<D>) -> bool {
        let d = self.depth;
        let in_a_tank_wall =
            |(min, max): &(Vector<D>, Vector<D>)| (0..D).any(|k| x[k] < min[k] - d || (k + 1 < D && x[k] > max[k] + d));
        let in_a_box = |(min, max): &(Vector<D>, Vector<D>)| (0..D).all(|k| x[k] > min[k] + d && x[k] < max[k] - d);
        self.tanks.iter().any(in_a_tank_wall) || self.boxes.iter().any(in_a_box)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(walls: &str) -> Case {
        Case::from_toml_str(&format!(
            "schema_version = 1\n[domain]\ndimension = 3\nmin = [-1.0, -1.0, -1.0]\nmax = [2.0, 2.0, 2.0]\n[particles]\nspacing = 0.1\n\
             [fluid]\ndensity = 1000.0\nkinematic_viscosity = 1e-6\ngravity = [0.0, 0.0, -9.81]\n[[fluid.region]]\nshape = \"box\"\n\
             min = [0.0, 0.0, 0.0]\nmax = [0.5, 0.5, 0.5]\n[time]\nend = 0.1\n{walls}"
        ))
        .expect("the test's case")
    }

    /// Against the definition, point by point on a grid that steps through every face: behind a
    /// tank's floor or side by more than l0 (at any height), or deeper than l0 inside a resting
    /// box; a moving box is not checked.
    #[test]
    fn points_behind_a_tank_wall_or_deep_in_a_box_are_inside() {
        let solids = Solids::<3>::of(&case(
            "[[wall]]\ntank = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 0.8] }\n\
             [[wall]]\nbox = { min = [0.6, 0.6, 0.0], max = [0.9, 0.9, 0.3] }\n\
             [[wall]]\nbox = { min = [0.1, 0.6, 0.0], max = [0.4, 0.9, 0.3] }\nvelocity = [0.0, 0.1, 0.0]\n",
        ));
        let l0 = 0.1;
        let mut inside = 0;
        for a in -15..=25 {
            for b in -15..=25 {
                for c in [-0.15, 0.15, 0.25, 0.75, 0.95, 1.2] {
                    let x = Vector::<3>::new(a as f64 * 0.05 + 0.001, b as f64 * 0.05 + 0.001, c);
                    let behind_tank = x[0] < -l0 || x[0] > 1.0 + l0 || x[1] < -l0 || x[1] > 1.0 + l0 || x[2] < -l0;
                    let in_box = (0.6 + l0..0.9 - l0).contains(&x[0]) && (0.6 + l0..0.9 - l0).contains(&x[1]) && (l0..0.3 - l0).contains(&x[2]);
                    assert_eq!(solids.contain(&x), behind_tank || in_box, "{x:?}");
                    inside += usize::from(behind_tank || in_box);
                }
            }
        }
        assert!(inside > 100, "the grid reaches the solids ({inside} points)");
        // The fluid's first layer and an overshoot of the surface by half a spacing are not inside.
        for x in [Vector::<3>::new(0.05, 0.5, 0.3), Vector::<3>::new(-0.05, 0.5, 0.3), Vector::<3>::new(0.5, 0.5, -0.09), Vector::<3>::new(0.65, 0.7, 0.2)] {
            assert!(!solids.contain(&x), "{x:?}");
        }
    }
}
