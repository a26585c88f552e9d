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
        let (mut n0, mut second_moment) = (0.0, 0.0);
        for r2 in lattice_offsets::<D>(l0, r_e) {
            let weight = w(r2.sqrt(), r_e);
            n0 += weight;
            second_moment += r2 * weight;
        }
        Self { r_e, n0, lambda0: second_moment / n0 }
    }
}

/// The Laplacian's pair kernel (`method.laplacian`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LaplacianKernel {
    /// Eq 4: w(r), normalised by λ0.
    #[default]
    Standard,
    /// HL, the higher-order Laplacian of Khayyer & Gotoh (2010, Appl. Ocean Res. 32, 124–131;
    /// 3D: 2012, Appl. Ocean Res. 37): the divergence of the kernel's gradient,
    /// ∂²w/∂r² + (d − 3)/r ∂w/∂r, which for w = r_e/r − 1 is (5 − d) r_e/r³. Printed with the
    /// factor 1/n0, a continuum normalisation: on the square lattice at r_e = 2.1 l0 it returns
    /// about 2.1 ∇²φ for φ = |x|². Here it is normalised on the lattice, as eq 4 is by λ0, so
    /// that it is exact for a quadratic field on the lattice: scale 2d / Σⱼ |r_j|² (r_e/|r_j|³).
    HigherOrder,
}

/// The pair coefficient aᵢⱼ of the Laplacian ⟨∇²φ⟩ᵢ = Σⱼ aᵢⱼ (φⱼ − φᵢ): the kernel's profile times
/// its lattice normalisation, which makes it exact for φ = |x|² on the lattice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaplacianWeight {
    pub kernel: LaplacianKernel,
    pub r_e: f64,
    /// 2d / Σ_lattice |r|² f(|r|).
    scale: f64,
}

impl LaplacianWeight {
    /// Eq 4 at the radius of `reference`: (2d/(λ0 n0)) w(r).
    pub fn standard<const D: usize>(reference: &LatticeReference) -> Self {
        Self { kernel: LaplacianKernel::Standard, r_e: reference.r_e, scale: 2.0 * D as f64 / (reference.lambda0 * reference.n0) }
    }

    /// `kernel` at the radius of `reference`, normalised on the lattice of spacing `l0`.
    pub fn on_lattice<const D: usize>(kernel: LaplacianKernel, l0: f64, reference: &LatticeReference) -> Self {
        match kernel {
            LaplacianKernel::Standard => Self::standard::<D>(reference),
            LaplacianKernel::HigherOrder => {
                let r_e = reference.r_e;
                let profile = |r: f64| if r > 0.0 && r < r_e { r_e / (r * r * r) } else { 0.0 };
                let second_moment: f64 = lattice_offsets::<D>(l0, r_e).map(|r2| r2 * profile(r2.sqrt())).sum();
                Self { kernel, r_e, scale: 2.0 * D as f64 / second_moment }
            }
        }
    }

    /// aᵢⱼ at distance r.
    #[inline]
    pub fn of(&self, r: f64) -> f64 {
        match self.kernel {
            LaplacianKernel::Standard => self.scale * w(r, self.r_e),
            LaplacianKernel::HigherOrder => {
                if r > 0.0 && r < self.r_e {
                    self.scale * (self.r_e / (r * r * r))
                } else {
                    0.0
                }
            }
        }
    }
}

/// |r|² of every site of the square or cubic lattice of spacing `l0` within reach of `r_e`
/// around one site (itself included, at 0).
fn lattice_offsets<const D: usize>(l0: f64, r_e: f64) -> impl Iterator<Item = f64> {
    let reach = (r_e / l0).ceil() as i64 + 1;
    let side = (2 * reach + 1) as usize;
    (0..side.pow(D as u32)).map(move |cell| {
        let mut rest = cell;
        let mut r2 = 0.0;
        for _ in 0..D {
            let offset = (rest % side) as i64 - reach;
            rest /= side;
            r2 += (offset as f64 * l0).powi(2);
        }
        r2
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round-off of a lattice sum of a few hundred terms of order one.
    const LATTICE_SUM: f64 = 1e-11;

    /// The offset vectors of the lattice sites within r_e around one site (itself excluded).
    fn offsets<const D: usize>(l0: f64, r_e: f64) -> Vec<[f64; D]> {
        let reach = (r_e / l0).ceil() as i64;
        let side = (2 * reach + 1) as usize;
        (0..side.pow(D as u32))
            .map(|cell| {
                let mut rest = cell;
                std::array::from_fn(|_| {
                    let offset = (rest % side) as i64 - reach;
                    rest /= side;
                    offset as f64 * l0
                })
            })
            .filter(|r: &[f64; D]| {
                let r2: f64 = r.iter().map(|x| x * x).sum();
                r2 > 0.0 && r2 < r_e * r_e
            })
            .collect()
    }

    /// ⟨∇²φ⟩ at a lattice site of φ = Σ_k (k + 1) x_k² + x_0 x_1, whose Laplacian is
    /// Σ_k 2(k + 1): 6 in 2D, 12 in 3D.
    fn laplacian_of_quadratic<const D: usize>(a: &LaplacianWeight, l0: f64) -> f64 {
        let phi = |r: &[f64; D]| (0..D).map(|k| (k + 1) as f64 * r[k] * r[k]).sum::<f64>() + r[0] * r[1];
        offsets::<D>(l0, a.r_e).iter().map(|r| a.of(r.iter().map(|x| x * x).sum::<f64>().sqrt()) * phi(r)).sum()
    }

    /// Both kernels, in 2D and in 3D (where HL's profile is (5 − d) r_e/r³ with another
    /// constant, which the lattice normalisation absorbs), are exact on the lattice for any
    /// quadratic field, not only |x|² that fixes their scale: the lattice's symmetry gives the
    /// same second moment along every axis and none across. HL as printed (1/n0) is not exact:
    /// the factor the normalisation corrects, printed.
    fn laplacians_are_exact_for_quadratic_fields<const D: usize>() {
        let l0 = 0.1;
        let expected: f64 = (0..D).map(|k| 2.0 * (k + 1) as f64).sum();
        for radius in [2.1, 3.1] {
            let reference = LatticeReference::on_lattice::<D>(l0, radius * l0);
            for kernel in [LaplacianKernel::Standard, LaplacianKernel::HigherOrder] {
                let a = LaplacianWeight::on_lattice::<D>(kernel, l0, &reference);
                let laplacian = laplacian_of_quadratic::<D>(&a, l0);
                assert!((laplacian - expected).abs() < LATTICE_SUM * expected, "{D}D, r_e = {radius} l0, {kernel:?}: {laplacian}, expected {expected}");
            }
            let printed: f64 = offsets::<D>(l0, reference.r_e)
                .iter()
                .map(|r| {
                    let r2: f64 = r.iter().map(|x| x * x).sum();
                    (5.0 - D as f64) * reference.r_e / (reference.n0 * r2.powf(1.5)) * r2
                })
                .sum();
            println!("{D}D, HL with the printed 1/n0 at r_e = {radius} l0: ∇²|x|² = {printed:.3} instead of {}", 2 * D);
            assert!((printed - 2.0 * D as f64).abs() > 0.1 * D as f64, "the printed normalisation differs: {printed}");
        }
    }

    #[test]
    fn laplacians_are_exact_for_quadratic_fields_on_the_lattice_in_2d() {
        laplacians_are_exact_for_quadratic_fields::<2>();
    }

    #[test]
    fn laplacians_are_exact_for_quadratic_fields_on_the_lattice_in_3d() {
        laplacians_are_exact_for_quadratic_fields::<3>();
    }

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
