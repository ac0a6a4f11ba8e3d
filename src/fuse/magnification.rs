//! The campaign's magnification, measured from the frames' mark spacing:
//! a robust median with its standard error.

use serde::{Deserialize, Serialize};

use crate::ruler::FrameMeasurement;
use crate::stats;

/// The campaign's magnification: the median over the frames that measured
/// one, and its 1σ (`None` when none did). The σ is the median's standard
/// error, 1.2533·s/√n with s the frames' robust spread (1.4826·MAD), so a
/// few odd frames do not inflate it; unknown (`None`) from fewer than three
/// frames or when most frames agree exactly (no spread to go by).
pub fn campaign_magnification(frames: &[&FrameMeasurement]) -> Option<Magnification> {
    median_magnification(frames.iter().filter_map(|f| f.magnification).collect())
}

/// [`campaign_magnification`] of the frames' values (non-finite ones
/// skipped).
pub fn median_magnification(values: Vec<f64>) -> Option<Magnification> {
    let mut m: Vec<f64> = values.into_iter().filter(|m| m.is_finite()).collect();
    if m.is_empty() {
        return None;
    }
    let med = stats::median(&mut m);
    let spread = stats::mad_sigma(&m, med);
    Some(Magnification {
        value: med,
        sigma: (m.len() >= 3 && spread > 0.0)
            .then(|| stats::MEDIAN_EFFICIENCY * spread / (m.len() as f64).sqrt()),
        frames: m.len(),
    })
}

/// The campaign's measured magnification.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Magnification {
    /// Median over the frames.
    pub value: f64,
    /// Its 1σ (standard error of the median), when the frames tell.
    pub sigma: Option<f64>,
    /// Frames that measured one.
    pub frames: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_magnification_is_the_median_with_its_standard_error() {
        // Five frames: median 2.0, absolute deviations 0, 1, 1, 2, 2 (×1e-3)
        // → MAD 1e-3; σ = 1.2533·1.4826·1e-3/√5. An odd frame moves the
        // median, not the spread estimate's order.
        let m = median_magnification(vec![2.001, 1.999, 2.0, 2.002, 1.998, f64::NAN]).unwrap();
        assert_eq!(m.frames, 5);
        assert!((m.value - 2.0).abs() < 1e-15);
        let expect = 1.2533 * 1.4826 * 1e-3 / 5f64.sqrt();
        assert!((m.sigma.unwrap() - expect).abs() < 1e-15);
        let odd = median_magnification(vec![2.001, 1.999, 2.0, 2.002, 2.5]).unwrap();
        assert!((odd.value - 2.001).abs() < 1e-15 && odd.sigma.unwrap() < 2.0 * expect);
        // Two frames, or frames that agree exactly: σ unknown, not zero.
        assert!(
            median_magnification(vec![2.0, 2.001])
                .unwrap()
                .sigma
                .is_none()
        );
        assert!(median_magnification(vec![2.0; 4]).unwrap().sigma.is_none());
        assert!(median_magnification(vec![f64::NAN]).is_none());
    }
}
