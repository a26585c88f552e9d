//! The stiffness of the pressure gradient, and the time step it needs (`time.pressure_courant`).
//!
//! Expand a pair term of the gradient about particle i. Both gradients read
//! ⟨∇p⟩ᵢ ≈ ∇p + P_sᵢ mᵢ, with mᵢ = (d/n0) Σⱼ r_ij w/|r_ij|² the first moment of the
//! neighbourhood (zero on a full lattice) and P_sᵢ the zeroth-order coefficient of the pair term:
//! 2pᵢ for CMPS with the zero reference ((pᵢ + pⱼ), `operators::cmps`), 2(pᵢ − p̂ᵢ) for CMPS as
//! printed, and pᵢ − p̂ᵢ for MPS ((pⱼ − p̂ᵢ), eq 6). Move particle i by δ out of a regular
//! arrangement: mᵢ changes by about δ·k/l0² (k a number of order one for the weight
//! w = r_e/r − 1, which grows without bound at close range), and the pressure force
//! −P_sᵢ mᵢ/ρ pushes it back. The term is a spring of angular frequency ω ≈ √(k P_s/ρ)/l0, and
//! the explicit corrector is stable only for ωΔt < 2:
//!
//! Δt ≤ C_p · l0 · √(ρ / P_s),   P_s = maxᵢ P_sᵢ over the fluid particles
//!
//! (for CMPS with 2p̂ᵢ in place of 2pᵢ, see the `PressureGradient` impl of `Cmps`). C_p = 0.5 keeps the
//! stress scenes of tests/stress.rs stable; 1.0 lets the 1.5 m wide drop explode.
//!
//! For MPS, P_s is a pressure *difference* across one neighbourhood, of order |∇p|·r_e. For CMPS
//! it is twice the *absolute* pressure, so the spring stiffens with the depth of the water, and
//! at an impact with the pressure: a 1.5 m column dropped 2.5 cm onto the floor
//! (`cases/dam_break_splishsplash_2d.toml`, l0 = 0.01 m) reaches p = 1.3·10⁵ Pa at the floor in
//! the first step of contact, where Δt = 10⁻³ s gives ωΔt ≈ 2.5; the floor row then rebounds at
//! 1.7 m/s, is driven into the wall at 7.8 m/s the next step, and the run explodes (10⁶ m/s in
//! three steps). No limit taken from the speeds before the contact sees it coming, since the
//! pressure appears within one step: so the step is checked after its solve, and a step that
//! breaks the limit is taken again from its start with a smaller Δt
//! ([`crate::scheme::Simulation::step`]). The next step starts from the limit of the last one's
//! P_s, so a sustained pressure (deep still water) costs no repeated solves.
//!
//! A limit of the same form is the acoustic Courant condition of weakly compressible SPH with a
//! background pressure (Monaghan 1994, J. Comput. Phys. 110, 399), where √(P/ρ) plays the part
//! of the sound speed; here the fluid is incompressible and only the pair term's zeroth order
//! makes the spring.

/// The largest Δt that keeps the gradient's spring stable: C_p·l0·√(ρ/P_s), or `f64::INFINITY`
/// when P_s ≤ 0 or the limit is off (C_p = 0).
pub fn pressure_courant_step(pressure_courant: f64, l0: f64, density: f64, stiffness_pressure: f64) -> f64 {
    if pressure_courant > 0.0 && stiffness_pressure > 0.0 {
        pressure_courant * l0 * (density / stiffness_pressure).sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limit_is_the_spring_period_and_off_without_pressure() {
        // ρ = 1000, P_s = 10⁵ Pa: √(ρ/P_s) = 0.1 s/m.
        assert!((pressure_courant_step(0.5, 0.01, 1000.0, 1.0e5) - 0.5e-3).abs() < 1e-15);
        assert_eq!(pressure_courant_step(0.5, 0.01, 1000.0, 0.0), f64::INFINITY);
        assert_eq!(pressure_courant_step(0.0, 0.01, 1000.0, 1.0e5), f64::INFINITY);
    }
}
