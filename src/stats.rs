//! Small robust statistics shared by the stages: median, the MAD scaled to
//! a Gaussian σ, RMS.

/// MAD of Gaussian data × this = its σ (1/Φ⁻¹(3/4)).
pub const MAD_TO_SIGMA: f64 = 1.4826;

/// Standard error of the median of n Gaussian samples × √n / σ (√(π/2)).
pub const MEDIAN_EFFICIENCY: f64 = 1.2533;

/// Median (reorders the slice); NaN for an empty slice. NaN-free input
/// expected.
pub fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    // Selection, not a sort: this runs in every robust reweighting.
    let (lower, &mut hi, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        hi
    } else {
        let lo = lower.iter().copied().fold(f64::MIN, f64::max);
        0.5 * (lo + hi)
    }
}

/// Robust σ about `centre`: 1.4826 × the median absolute deviation; NaN for
/// no values.
pub fn mad_sigma(values: &[f64], centre: f64) -> f64 {
    let mut dev: Vec<f64> = values.iter().map(|x| (x - centre).abs()).collect();
    MAD_TO_SIGMA * median(&mut dev)
}

/// Root mean square; 0 for no values.
pub fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in values {
        s += x * x;
        n += 1;
    }
    if n > 0 { (s / n as f64).sqrt() } else { 0.0 }
}

/// RMS per component where present (0 for a component with no values).
pub fn rms3(values: impl Iterator<Item = [Option<f64>; 3]>) -> [f64; 3] {
    let mut s = [0.0; 3];
    let mut n = [0usize; 3];
    for v in values {
        for c in 0..3 {
            if let Some(x) = v[c] {
                s[c] += x * x;
                n[c] += 1;
            }
        }
    }
    [0, 1, 2].map(|c| {
        if n[c] > 0 {
            (s[c] / n[c] as f64).sqrt()
        } else {
            0.0
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn median_odd_even_empty() {
        assert_abs_diff_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0, epsilon = 0.0);
        assert_abs_diff_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5, epsilon = 0.0);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn mad_and_rms_of_known_sets() {
        // |x − 2| = 2, 1, 0, 1, 7 → median 1.
        let v = [0.0, 1.0, 2.0, 3.0, 9.0];
        assert_abs_diff_eq!(mad_sigma(&v, 2.0), MAD_TO_SIGMA, epsilon = 1e-15);
        assert_abs_diff_eq!(rms([3.0, 4.0]), (12.5f64).sqrt(), epsilon = 1e-15);
        assert_abs_diff_eq!(rms(std::iter::empty()), 0.0, epsilon = 0.0);
        let r = rms3([[Some(3.0), None, Some(1.0)], [Some(4.0), None, Some(1.0)]].into_iter());
        assert_abs_diff_eq!(r[0], (12.5f64).sqrt(), epsilon = 1e-15);
        assert_abs_diff_eq!(r[1], 0.0, epsilon = 0.0);
        assert_abs_diff_eq!(r[2], 1.0, epsilon = 1e-15);
    }
}
