//! The orthographic view of a 3D frame: what a viewer infinitely far away sees when looking from
//! the direction (azimuth φ, elevation θ), with the last axis (z, against gravity) up.
//!
//! The viewer looks from the unit direction
//!
//! ```text
//! e = (cos θ sin φ, −cos θ cos φ, sin θ)          towards the viewer
//! r = (cos φ, sin φ, 0)                            the picture's right
//! u = e × r = (−sin θ sin φ, sin θ cos φ, cos θ)   the picture's up
//! ```
//!
//! (r, u, e is a right-handed orthonormal frame for every φ and θ, the top and bottom views
//! included). The azimuth turns the viewer about z from the −y side towards +x, the elevation
//! lifts it above the x–y plane: φ = θ = 0 is the front view, x to the right and z up, the
//! picture of a 2D run's x–y plane with y as z; φ = 90° looks from +x (y to the right); θ = 90°
//! looks down (x to the right, y up). A point p is drawn at the picture coordinates (p·r, p·u)
//! [m] and lies at the depth −p·e (larger is farther). The projection is orthographic, so a
//! particle is a disc of diameter l0 at every depth; the discs are painted far to near (the
//! painter's algorithm), so near particles hide those behind them, and a farther particle is
//! drawn darker (the depth cue of `picture.rs`).

use cmps_core::Error;

use super::{input, parse_numbers};

/// A direction of view, in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// φ [°]: 0 looks from −y (x to the right), 90 from +x.
    pub azimuth: f64,
    /// θ [°], −90 to 90: 0 looks horizontally, 90 straight down.
    pub elevation: f64,
}

/// The view of a 3D run when none is asked for: from the front-right and a little above, which
/// shows a tank's front, side and water surface at once.
pub const DEFAULT_VIEW: View = View { azimuth: 30.0, elevation: 20.0 };

impl View {
    /// `AZIMUTH,ELEVATION` in degrees (the value of `--view`).
    pub fn parse(text: &str) -> Result<Self, Error> {
        let v = parse_numbers("--view", text, 2, "azimuth,elevation in degrees")?;
        if !(-90.0..=90.0).contains(&v[1]) {
            return Err(input("--view", format!("`{text}`: the elevation is {} degrees, it must lie in -90..90", v[1])));
        }
        Ok(Self { azimuth: v[0], elevation: v[1] })
    }

    /// The unit vectors (r, u, e): the picture's right and up, and towards the viewer.
    pub fn axes(&self) -> [[f64; 3]; 3] {
        let (sp, cp) = self.azimuth.to_radians().sin_cos();
        let (st, ct) = self.elevation.to_radians().sin_cos();
        [[cp, sp, 0.0], [-st * sp, st * cp, ct], [ct * sp, -ct * cp, st]]
    }

    /// The picture coordinates (p·r, p·u) [m] of the point `p`, and its depth −p·e [m].
    pub fn place(&self, p: [f64; 3]) -> ([f64; 2], f64) {
        let [r, u, e] = self.axes();
        let dot = |a: [f64; 3]| a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
        ([dot(r), dot(u)], -dot(e))
    }

    /// What is printed after drawing: the direction and the picture's axes.
    pub fn describe(&self) -> String {
        let [r, u, e] = self.axes();
        // Four decimals, and no "-0.0000" for a component that is zero but for round-off.
        let v = |a: [f64; 3]| {
            let [x, y, z] = a.map(|c| if c.abs() < 5e-5 { 0.0 } else { c });
            format!("[{x:.4}, {y:.4}, {z:.4}]")
        };
        format!(
            "view from azimuth {} deg, elevation {} deg: the window's coordinates are metres along right = {}, up = {}; \
             towards the viewer = {}",
            self.azimuth,
            self.elevation,
            v(r),
            v(u),
            v(e)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round-off of the trigonometric functions on the axes.
    const ROUND_OFF: f64 = 1e-12;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < ROUND_OFF)
    }

    #[test]
    fn the_named_views_look_along_the_axes() {
        let front = View { azimuth: 0.0, elevation: 0.0 }.axes();
        assert!(close(front[0], [1.0, 0.0, 0.0]) && close(front[1], [0.0, 0.0, 1.0]) && close(front[2], [0.0, -1.0, 0.0]));
        let side = View { azimuth: 90.0, elevation: 0.0 }.axes();
        assert!(close(side[0], [0.0, 1.0, 0.0]) && close(side[1], [0.0, 0.0, 1.0]) && close(side[2], [1.0, 0.0, 0.0]));
        let top = View { azimuth: 0.0, elevation: 90.0 }.axes();
        assert!(close(top[0], [1.0, 0.0, 0.0]) && close(top[1], [0.0, 1.0, 0.0]) && close(top[2], [0.0, 0.0, 1.0]));
    }

    #[test]
    fn axes_are_a_right_handed_orthonormal_frame() {
        for azimuth in [-170.0, -30.0, 0.0, 30.0, 135.0] {
            for elevation in [-90.0, -45.0, 0.0, 20.0, 90.0] {
                let [r, u, e] = View { azimuth, elevation }.axes();
                let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                for (a, b, expected) in [(r, r, 1.0), (u, u, 1.0), (e, e, 1.0), (r, u, 0.0), (r, e, 0.0), (u, e, 0.0)] {
                    assert!((dot(a, b) - expected).abs() < ROUND_OFF, "{azimuth}, {elevation}");
                }
                let cross = [r[1] * u[2] - r[2] * u[1], r[2] * u[0] - r[0] * u[2], r[0] * u[1] - r[1] * u[0]];
                assert!(close(cross, e), "r × u = e at {azimuth}, {elevation}");
            }
        }
    }

    #[test]
    fn nearer_points_have_smaller_depth() {
        let view = View { azimuth: 0.0, elevation: 0.0 };
        // Looking from −y: the point at y = −1 is nearer than the one at y = 1, both drawn at (x, z).
        let (near, far) = (view.place([0.2, -1.0, 0.3]), view.place([0.2, 1.0, 0.3]));
        assert!(near.1 < far.1);
        assert!((near.0[0] - 0.2).abs() < ROUND_OFF && (near.0[1] - 0.3).abs() < ROUND_OFF);
    }

    #[test]
    fn parse_names_the_option() {
        assert_eq!(View::parse("30,20").unwrap(), DEFAULT_VIEW);
        for bad in ["30", "a,b", "0,91", "1,2,3"] {
            let message = View::parse(bad).unwrap_err().to_string();
            assert!(message.contains("--view"), "{bad}: {message}");
        }
    }
}
