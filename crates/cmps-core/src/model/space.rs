//! The computational box: its bounds and which axes are periodic (minimum-image displacements).

use crate::model::particles::Vector;

/// The domain box. Particles leaving it along a bounded axis are removed; along a periodic axis
/// they re-enter on the other side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Space<const D: usize> {
    pub min: Vector<D>,
    pub max: Vector<D>,
    /// `true` where the axis is periodic with period `max − min`.
    pub periodic: [bool; D],
}

impl<const D: usize> Space<D> {
    pub fn new(min: Vector<D>, max: Vector<D>, periodic: [bool; D]) -> Self {
        Self { min, max, periodic }
    }

    /// The vector from `from` to `to`, the nearest image along periodic axes.
    ///
    /// Exactly antisymmetric in floating point: `displacement(a, b) == -displacement(b, a)`
    /// bit for bit (subtraction and `round` are odd functions), which the momentum-conserving
    /// operators rely on.
    #[inline]
    pub fn displacement(&self, from: &Vector<D>, to: &Vector<D>) -> Vector<D> {
        let mut d = to - from;
        for k in 0..D {
            if self.periodic[k] {
                let period = self.max[k] - self.min[k];
                d[k] -= period * (d[k] / period).round();
            }
        }
        d
    }

    /// Maps a position back into the box along periodic axes; returns `false` if it lies
    /// outside along a bounded axis (or is not finite).
    pub fn wrap(&self, x: &mut Vector<D>) -> bool {
        for k in 0..D {
            if !x[k].is_finite() {
                return false;
            }
            if self.periodic[k] {
                let period = self.max[k] - self.min[k];
                x[k] = self.min[k] + (x[k] - self.min[k]).rem_euclid(period);
            } else if x[k] < self.min[k] || x[k] > self.max[k] {
                return false;
            }
        }
        true
    }
}
