//! The MPS kernel w(r) = r_e/r − 1 [KO96] and its lattice reference values n0 and λ0 (eq 5).

/// The MPS weight function: w(r) = r_e/r − 1 for 0 < r < r_e, else 0.
#[inline]
pub fn w(r: f64, r_e: f64) -> f64 {
    if r > 0.0 && r < r_e { r_e / r - 1.0 } else { 0.0 }
}

/// Reference values of one radius, summed over a perfect lattice of spacing l0 around one
/// particle (self excluded). They differ from the continuous integrals, so every code that is
/// consistent at rest takes them from the lattice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeReference {
    /// Radius of influence r_e [m].
    pub r_e: f64,
    /// n0 = Σ w(|r_j|).
    pub n0: f64,
    /// λ0 = Σ |r_j|² w(|r_j|) / Σ w(|r_j|) (eq 5) [m²].
    pub lambda0: f64,
}

impl LatticeReference {
    /// Sums over the square (D = 2) or cubic (D = 3) lattice of spacing `l0`.
    pub fn on_lattice<const D: usize>(l0: f64, r_e: f64) -> Self {
        let reach = (r_e / l0).ceil() as i64 + 1;
        let side = (2 * reach + 1) as usize;
        let (mut n0, mut second_moment) = (0.0, 0.0);
        for cell in 0..side.pow(D as u32) {
            let mut rest = cell;
            let mut r2 = 0.0;
            for _ in 0..D {
                let offset = (rest % side) as i64 - reach;
                rest /= side;
                r2 += (offset as f64 * l0).powi(2);
            }
            let weight = w(r2.sqrt(), r_e);
            n0 += weight;
            second_moment += r2 * weight;
        }
        Self { r_e, n0, lambda0: second_moment / n0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact sums by hand: 2D, r_e = 2.1 l0 reaches the 4 axis neighbours at l0 (w = 1.1), the 4
    /// diagonals at √2 l0 (w = 2.1/√2 − 1) and the 4 axis neighbours at 2 l0 (w = 0.05).
    #[test]
    fn n0_and_lambda0_match_hand_sums_in_2d() {
        let l0 = 0.01;
        let reference = LatticeReference::on_lattice::<2>(l0, 2.1 * l0);
        let w1 = 1.1;
        let w2 = 2.1 / 2f64.sqrt() - 1.0;
        let w3 = 2.1 / 2.0 - 1.0;
        let n0 = 4.0 * (w1 + w2 + w3);
        let lambda0 = 4.0 * (w1 * l0 * l0 + w2 * 2.0 * l0 * l0 + w3 * 4.0 * l0 * l0) / n0;
        assert!((reference.n0 - n0).abs() < 1e-12 * n0, "{} vs {n0}", reference.n0);
        assert!((reference.lambda0 - lambda0).abs() < 1e-12 * lambda0);
    }

    /// In 3D, r_e = 2.1 l0 adds the 8 corners at √3 l0 and the 12 edges at √2 l0.
    #[test]
    fn n0_matches_hand_sum_in_3d() {
        let l0 = 1.0;
        let reference = LatticeReference::on_lattice::<3>(l0, 2.1);
        let n0 = 6.0 * 1.1 + 12.0 * (2.1 / 2f64.sqrt() - 1.0) + 8.0 * (2.1 / 3f64.sqrt() - 1.0)
            + 6.0 * 0.05;
        assert!((reference.n0 - n0).abs() < 1e-12 * n0, "{} vs {n0}", reference.n0);
    }

    #[test]
    fn kernel_is_zero_outside_and_at_the_radius() {
        assert_eq!(w(0.0, 1.0), 0.0);
        assert_eq!(w(1.0, 1.0), 0.0);
        assert_eq!(w(2.0, 1.0), 0.0);
        assert_eq!(w(0.5, 1.0), 1.0);
    }
}
