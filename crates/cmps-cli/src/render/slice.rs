//! A cut plane through a 3D frame: the particles of one lattice layer about the plane
//! `AXIS = VALUE`, drawn as a 2D picture in the other two axes.
//!
//! The layer is the particles with `VALUE − l0/2 ≤ p_AXIS < VALUE + l0/2`: half a spacing either
//! side, half-open so that a plane between two lattice layers takes exactly one of them and a
//! plane through a layer takes that layer alone. The picture's axes keep their order (a slice
//! across x shows y to the right and z up, across y x and z, across z x and y), so a slice along
//! the gravity axis is seen from above and the others from the side, z up. Everything else is as
//! in a 2D picture: walls in their colours under the fluid, the window in the plane's metres.

use cmps_core::Error;

use super::input;

/// The names of the axes, in order.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// The plane `axis = value` [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slice {
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
    pub value: f64,
}

impl Slice {
    /// `AXIS=VALUE` (the value of `--slice`), AXIS one of x, y, z and VALUE in metres.
    pub fn parse(text: &str) -> Result<Self, Error> {
        let Some((name, value)) = text.split_once('=') else {
            return Err(input("--slice", format!("`{text}`: expected AXIS=VALUE, e.g. y=0.1 (a plane y = 0.1 m)")));
        };
        let name = name.trim();
        let axis = AXES
            .iter()
            .position(|a| a.eq_ignore_ascii_case(name))
            .ok_or_else(|| input("--slice", format!("`{text}`: the axis `{name}` is not x, y or z")))?;
        let value = value
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| input("--slice", format!("`{text}`: `{}` is not a number (the plane's {name} [m])", value.trim())))?;
        Ok(Self { axis, value })
    }

    /// The axes drawn to the right and up.
    pub fn plane_axes(&self) -> [usize; 2] {
        match self.axis {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        }
    }

    /// Whether the point `p` lies in the layer of spacing `l0` about the plane.
    pub fn holds(&self, p: [f64; 3], l0: f64) -> bool {
        let d = p[self.axis] - self.value;
        (-0.5 * l0..0.5 * l0).contains(&d)
    }

    /// The picture coordinates of `p`: its two coordinates in the plane.
    pub fn place(&self, p: [f64; 3]) -> [f64; 2] {
        let [a, b] = self.plane_axes();
        [p[a], p[b]]
    }

    /// What is printed after drawing: the plane, its layer and the axes drawn.
    pub fn describe(&self, l0: f64) -> String {
        let [a, b] = self.plane_axes();
        let name = AXES[self.axis];
        format!(
            "slice {name} = {} m: the particles with {name} in [{}, {}) m, {} to the right and {} up",
            self.value,
            self.value - 0.5 * l0,
            self.value + 0.5 * l0,
            AXES[a],
            AXES[b]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_between_layers_takes_exactly_one() {
        // Binary fractions, so the planes halfway between two layers are exactly halfway.
        let l0 = 0.25;
        // Lattice layers at y = 0.125, 0.375, ..: planes through a layer and halfway between two.
        let layers: Vec<f64> = (0..10).map(|k| 0.125 + l0 * k as f64).collect();
        for value in [0.375, 0.5, 1.0, 1.1, 2.375] {
            let slice = Slice { axis: 1, value };
            let held = layers.iter().filter(|&&y| slice.holds([0.0, y, 0.0], l0)).count();
            assert_eq!(held, 1, "plane y = {value}");
        }
    }

    #[test]
    fn the_picture_keeps_the_other_axes_in_order() {
        let p = [1.0, 2.0, 3.0];
        assert_eq!(Slice::parse("x=0").unwrap().place(p), [2.0, 3.0]);
        assert_eq!(Slice::parse("Y = 0.5").unwrap().place(p), [1.0, 3.0]);
        assert_eq!(Slice::parse("z=-1e-2").unwrap().place(p), [1.0, 2.0]);
    }

    #[test]
    fn bad_slices_name_the_option() {
        for (bad, expected) in [("y", "AXIS=VALUE"), ("w=0.5", "not x, y or z"), ("y=abc", "not a number"), ("y=inf", "not a number")] {
            let message = Slice::parse(bad).unwrap_err().to_string();
            assert!(message.contains("--slice") && message.contains(expected), "{bad}: {message}");
        }
    }
}
