//! A rule's graduation errors: each mark stands off its nominal place
//! `i·pitch` along the rule by its own error, drawn once per rule (the
//! same rule is laid for every line) from a seeded normal distribution.
//! A DIN 865 rule's graduations are good to ±10 µm (1σ ≈ 5.8 µm for a
//! uniform spread); 0 draws a perfect rule.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::ruler::MarkOffset;

/// The rule's graduation errors: mark `i`'s error is a function of the
/// seed and `i` alone, so every line, frame and neighbour mark that sees
/// graduation `i` sees the same error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraduationErrors {
    /// 1σ of the marks' errors along the rule (µm).
    pub sigma_um: f64,
    /// Seed of the rule.
    pub seed: u64,
}

/// One mark's error as the truth records it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarkTruth {
    /// The graduation's number on the rule (0 under the first frame of
    /// each line, growing with the line's motion).
    pub mark: i64,
    /// Its actual position minus `mark·pitch`, along growing numbers (µm).
    pub error_um: f64,
}

impl GraduationErrors {
    /// Mark `i`'s error along growing numbers (µm).
    pub fn error_um(&self, i: i64) -> f64 {
        if self.sigma_um <= 0.0 {
            return 0.0;
        }
        // One small stream per mark: the error does not depend on which
        // marks were drawn before it.
        let mut rng =
            ChaCha8Rng::seed_from_u64(self.seed ^ 0x6772_6164 ^ (i as u64).rotate_left(24));
        Normal::new(0.0, self.sigma_um).map_or(0.0, |n| n.sample(&mut rng))
    }

    /// The scene's mark offsets around centre graduation `j` for marks
    /// `-reach..=reach`, the scene numbering marks along `sign`·(growing
    /// numbers): scene mark k is graduation `j + sign·k`, displaced along
    /// the scene's t by `sign·(e(j + sign·k) − e(j))` relative to the
    /// centre mark (whose own error moves the whole view).
    pub fn scene_offsets(&self, j: i64, sign: i64, reach: i64) -> Vec<MarkOffset> {
        if self.sigma_um <= 0.0 {
            return Vec::new();
        }
        let centre = self.error_um(j);
        (-reach..=reach)
            .filter(|&k| k != 0)
            .map(|k| MarkOffset {
                k,
                along_um: sign as f64 * (self.error_um(j + sign * k) - centre),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mark_has_one_error_and_the_spread_is_the_sigma() {
        let g = GraduationErrors {
            sigma_um: 5.8,
            seed: 3,
        };
        approx::assert_abs_diff_eq!(g.error_um(17), g.error_um(17), epsilon = 0.0);
        let e: Vec<f64> = (0..4000).map(|i| g.error_um(i)).collect();
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let sd = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (e.len() - 1) as f64).sqrt();
        // 4000 draws: the mean within 4σ/√n, the σ within 5 %.
        assert!(mean.abs() < 4.0 * 5.8 / 4000f64.sqrt(), "{mean}");
        assert!((sd / 5.8 - 1.0).abs() < 0.05, "{sd}");
        // Neighbours are independent: the lag-1 correlation is small.
        let c: f64 = e
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / ((e.len() - 1) as f64 * sd * sd);
        assert!(c.abs() < 0.06, "{c}");
        let perfect = GraduationErrors {
            sigma_um: 0.0,
            seed: 3,
        };
        assert!(perfect.scene_offsets(5, 1, 4).is_empty());
    }

    #[test]
    fn scene_offsets_are_relative_to_the_centre_and_follow_the_numbering() {
        let g = GraduationErrors {
            sigma_um: 5.8,
            seed: 9,
        };
        let up = g.scene_offsets(10, 1, 2);
        let down = g.scene_offsets(10, -1, 2);
        assert_eq!(up.len(), 4);
        // Scene mark +1 numbered against the rule is graduation 9, seen
        // along −(growing numbers).
        let at = |v: &[MarkOffset], k: i64| v.iter().find(|o| o.k == k).unwrap().along_um;
        approx::assert_abs_diff_eq!(at(&up, 1), g.error_um(11) - g.error_um(10), epsilon = 1e-12);
        approx::assert_abs_diff_eq!(
            at(&down, 1),
            -(g.error_um(9) - g.error_um(10)),
            epsilon = 1e-12
        );
    }
}
