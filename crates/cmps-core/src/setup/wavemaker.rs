//! Wavemakers: walls that follow a prescribed trajectory. The piston of Goring (1978) generates
//! a first-order (Boussinesq) solitary wave η = H sech²(k(x − ct)).

use crate::setup::case::{Wavemaker as WavemakerCase, WavemakerKind};

/// The wave starts at this fraction of its height (validation.md: kλ = arccosh(1/√0.002)).
const START_FRACTION: f64 = 0.002;
/// Newton iterations for the implicit paddle position: the residual is a contraction with
/// factor (H/h) sech²θ < 1, and Newton converges in a handful of steps to round-off.
const NEWTON_ITERATIONS: usize = 50;
const NEWTON_TOLERANCE: f64 = 1e-14;

/// Goring's piston for a solitary wave of height H on depth h:
/// ξ(t) = (H/(kh)) [tanh(k(ct − ξ − λ)) + tanh(kλ)], k = √(3H/(4h³)), c = √(g(h + H)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PistonSolitary {
    pub wave_height: f64,
    pub depth: f64,
    pub k: f64,
    pub celerity: f64,
    /// kλ, the phase shift that starts the paddle at rest.
    pub k_lambda: f64,
    /// Time the paddle starts moving [s].
    pub start: f64,
}

impl PistonSolitary {
    pub fn new(wave_height: f64, depth: f64, gravity: f64, start: f64) -> Self {
        Self {
            wave_height,
            depth,
            k: (3.0 * wave_height / (4.0 * depth.powi(3))).sqrt(),
            celerity: (gravity * (depth + wave_height)).sqrt(),
            k_lambda: (1.0 / START_FRACTION.sqrt()).acosh(),
            start,
        }
    }

    /// Total stroke 2H/(kh) [m].
    pub fn stroke(&self) -> f64 {
        2.0 * self.wave_height / (self.k * self.depth)
    }

    /// Duration of the motion: the paddle is within 0.2 % of the stroke after this time [s].
    pub fn duration(&self) -> f64 {
        (2.0 * self.k_lambda / self.k + self.stroke()) / self.celerity
    }

    /// Paddle displacement ξ(t) [m], solved by Newton's method.
    pub fn position(&self, t: f64) -> f64 {
        let t = (t - self.start).max(0.0);
        let amplitude = self.wave_height / (self.k * self.depth);
        let offset = self.k_lambda.tanh();
        let mut xi = 0.0f64;
        for _ in 0..NEWTON_ITERATIONS {
            let theta = self.k * (self.celerity * t - xi) - self.k_lambda;
            let residual = xi - amplitude * (theta.tanh() + offset);
            let derivative = 1.0 + amplitude * self.k / theta.cosh().powi(2);
            let step = residual / derivative;
            xi -= step;
            if step.abs() < NEWTON_TOLERANCE * (1.0 + xi.abs()) {
                break;
            }
        }
        xi
    }

    /// Paddle velocity dξ/dt = (cH/h)/(cosh²θ + H/h) [m/s].
    pub fn velocity(&self, t: f64) -> f64 {
        if t < self.start {
            return 0.0;
        }
        let xi = self.position(t);
        let theta = self.k * (self.celerity * (t - self.start) - xi) - self.k_lambda;
        let ratio = self.wave_height / self.depth;
        self.celerity * ratio / (theta.cosh().powi(2) + ratio)
    }
}

/// A wavemaker of a case, with the wall it moves.
#[derive(Clone, Debug)]
pub struct Wavemaker {
    pub wall: usize,
    pub motion: PistonSolitary,
}

impl Wavemaker {
    pub fn from_case(case: &WavemakerCase, gravity: f64) -> Self {
        match case.kind {
            WavemakerKind::PistonSolitary => Self {
                wall: case.wall,
                motion: PistonSolitary::new(case.wave_height, case.still_water_depth, gravity, case.start),
            },
        }
    }

    /// Displacement along x between t0 and t1 [m].
    pub fn displacement(&self, t0: f64, t1: f64) -> f64 {
        self.motion.position(t1) - self.motion.position(t0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_solves_gorings_equation_and_velocity_is_its_derivative() {
        let piston = PistonSolitary::new(0.12, 0.3, 9.81, 0.0);
        let amplitude = piston.wave_height / (piston.k * piston.depth);
        for i in 0..200 {
            let t = i as f64 * piston.duration() / 200.0;
            let xi = piston.position(t);
            let theta = piston.k * (piston.celerity * t - xi) - piston.k_lambda;
            let residual = xi - amplitude * (theta.tanh() + piston.k_lambda.tanh());
            assert!(residual.abs() < 1e-12, "t = {t}: residual {residual:e}");
            let h = 1e-6;
            let numerical = (piston.position(t + h) - piston.position(t - h).max(0.0)) / (2.0 * h);
            if t > h {
                assert!((numerical - piston.velocity(t)).abs() < 1e-6, "t = {t}: {numerical} vs {}", piston.velocity(t));
            }
        }
        // At rest at the start (0.2 % of the peak speed), the full stroke at the end.
        let peak = piston.celerity * piston.wave_height / (piston.depth + piston.wave_height);
        assert!(piston.velocity(0.0) < 0.003 * peak);
        let end = piston.position(piston.duration());
        assert!((end - piston.stroke()).abs() < 0.003 * piston.stroke(), "{end} vs {}", piston.stroke());
        // The peak paddle speed is the depth-averaged fluid speed under the crest, cH/(h + H).
        let fastest = (0..1000).map(|i| piston.velocity(i as f64 * piston.duration() / 1000.0)).fold(0.0, f64::max);
        assert!((fastest - peak).abs() < 1e-3 * peak, "{fastest} vs {peak}");
    }
}
