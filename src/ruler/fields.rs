//! The two fields of an interlaced frame: a CCIR camera exposes the even
//! rows (field 1) and the odd rows (field 2) 20 ms apart, so a vibrating
//! head shows the ruler shifted between them. Each feature says how far its
//! odd field lies from its even field along its normal; the edge and the
//! marks, nearly perpendicular, together give the 2-D offset.
//!
//! Along a row scan a whole line is one field: the points of odd rows and
//! even rows lie on two parallel lines, and the offset between them is
//! fitted with the line. Along a column scan the samples alternate field by
//! field: each line gives the odd rows' position minus the even rows'
//! (`profile::field_step`), and the feature's shift is their weighted mean.

use nalgebra::{SMatrix, SVector};

use super::line::LineFit;
use super::scan::{Across, Points, ScanAxis};

/// A feature's shift between the fields needs at least this many points of
/// each field (row scans) or this many per-line estimates (column scans):
/// fewer give no honest scatter (and Student's t no finite variance
/// below three degrees of freedom).
const MIN_FIELD_POINTS: usize = 5;

/// The features' normals must span the plane: some two of them must be at
/// least this far from parallel (|sin| of their angle; the edge's and the
/// marks' are near-perpendicular, |sin| ≈ 1).
const MIN_SPAN_SIN: f64 = 0.5;

/// The field offset is taken out of the fits when its squared Mahalanobis
/// distance from zero exceeds this (5σ): a progressive frame is then
/// corrected with odds of 4e-6 (1e-4 if its σ were 20 % low), so its
/// results stay as they were, while the offsets that matter, 0.1 px and
/// more, lie beyond 10σ.
pub(super) const SIGNIFICANT_CHI2: f64 = 25.0;

/// What one feature says about the fields: its odd field minus its even
/// field along `normal_um`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FieldEvidence {
    /// The feature's unit normal (µm frame).
    pub normal_um: [f64; 2],
    /// Odd field minus even field along the normal (µm).
    pub shift_um: f64,
    /// Its standard deviation (µm).
    pub sigma_um: f64,
}

/// The 2-D field offset of a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FieldOffset {
    /// Odd field minus even field (µm).
    pub offset_um: [f64; 2],
    /// Its covariance (µm²).
    pub cov_um2: [[f64; 2]; 2],
}

impl FieldOffset {
    /// Squared Mahalanobis distance of the offset from zero.
    pub fn chi2(&self) -> f64 {
        let [[a, b], [_, d]] = self.cov_um2;
        let det = a * d - b * b;
        let [x, y] = self.offset_um;
        (d * x * x - 2.0 * b * x * y + a * y * y) / det
    }

    /// Whether the offset is significant ([`SIGNIFICANT_CHI2`]).
    pub fn significant(&self) -> bool {
        self.chi2() > SIGNIFICANT_CHI2
    }

    /// This offset plus `residual`, one measured after the other was taken
    /// out: the residual's covariance is the sum's.
    pub fn plus(&self, residual: &FieldOffset) -> FieldOffset {
        let (a, r) = (self.offset_um, residual.offset_um);
        FieldOffset {
            offset_um: [a[0] + r[0], a[1] + r[1]],
            cov_um2: residual.cov_um2,
        }
    }
}

/// What the fitted `points` of a feature scanned by `across`, and their
/// robust `line`, say about the fields; `None` with too few points of a
/// field.
pub(super) fn evidence(
    across: &Across<'_>,
    points: &Points,
    line: &LineFit,
) -> Option<FieldEvidence> {
    if points.um.len() != line.used.len() {
        return None;
    }
    match across.axis {
        ScanAxis::Rows => row_evidence(points, line),
        ScanAxis::Columns => column_evidence(across, points, line),
    }
}

/// Row scans: the offset between the odd rows' and the even rows' points,
/// fitted by least squares on the residuals from the line together with a
/// change of the line's offset and angle, with its σ from the residuals.
/// The points are weighted alike, as the column steps are.
fn row_evidence(points: &Points, line: &LineFit) -> Option<FieldEvidence> {
    let d = line.direction;
    let c = line.point_um;
    // Normal equations of (offset, angle, shift): columns 1, s (along the
    // line) and z = ±½ by field; r the residual from the line.
    let mut ata = SMatrix::<f64, 3, 3>::zeros();
    let mut atr = SVector::<f64, 3>::zeros();
    let mut rr = 0.0;
    let (mut odd, mut even) = (0, 0);
    for ((p, &used), &is_odd) in points.um.iter().zip(&line.used).zip(&points.odd) {
        if !used {
            continue;
        }
        if is_odd {
            odd += 1;
        } else {
            even += 1;
        }
        let s = d[0] * (p.p_um[0] - c[0]) + d[1] * (p.p_um[1] - c[1]);
        let z = if is_odd { 0.5 } else { -0.5 };
        let r = line.distance(p.p_um);
        let col = SVector::<f64, 3>::new(1.0, s, z);
        ata += col * col.transpose();
        atr += r * col;
        rr += r * r;
    }
    if odd < MIN_FIELD_POINTS || even < MIN_FIELD_POINTS {
        return None;
    }
    let chol = ata.cholesky()?;
    let x = chol.solve(&atr);
    let dof = (odd + even) as f64 - 3.0;
    let var = (rr - atr.dot(&x)).max(0.0) / dof;
    let cov = chol.inverse()[(2, 2)];
    Some(FieldEvidence {
        normal_um: line.normal(),
        shift_um: x[2],
        sigma_um: (student(dof) * var * cov).sqrt(),
    })
}

/// Column scans: the mean of the per-line field steps of the points the
/// line used, converted from px along the scan to µm along the feature's
/// normal, with its σ from their scatter. The steps are weighted alike:
/// they share the feature's contrast and noise, and each line's own σ,
/// from some 15 residuals, would make noisy weights that the scatter
/// does not account for (measured: σ 15 % low).
fn column_evidence(across: &Across<'_>, points: &Points, line: &LineFit) -> Option<FieldEvidence> {
    let steps: Vec<f64> = points
        .steps
        .iter()
        .zip(&line.used)
        .filter_map(|(s, &used)| s.filter(|_| used))
        .map(|s| s.shift_px)
        .collect();
    if steps.len() < MIN_FIELD_POINTS {
        return None;
    }
    let n = steps.len() as f64;
    let mean = steps.iter().sum::<f64>() / n;
    let var = steps.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // A crossing moved by δ px along the scan is the feature moved by
    // δ·pix·(n·e) along its normal.
    let to_um = across.pix * across.dot;
    Some(FieldEvidence {
        normal_um: across.normal,
        shift_um: mean * to_um,
        sigma_um: (student(n - 1.0) * var / n).sqrt() * to_um.abs(),
    })
}

/// Variance of Student's t with `dof` degrees of freedom: a σ whose scale
/// was estimated from the scatter of few values is that much wider.
fn student(dof: f64) -> f64 {
    dof / (dof - 2.0)
}

/// The 2-D offset from every feature's shift along its normal, by weighted
/// least squares; `None` when the normals do not span the plane (no edge
/// or no mark said anything). Evidence without a finite σ is left out.
pub(super) fn combine(evidence: &[FieldEvidence]) -> Option<FieldOffset> {
    let usable: Vec<&FieldEvidence> = evidence
        .iter()
        .filter(|e| e.sigma_um > 0.0 && e.sigma_um.is_finite() && e.shift_um.is_finite())
        .collect();
    let (mut a, mut v) = ([[0.0; 2]; 2], [0.0; 2]);
    for e in &usable {
        let w = 1.0 / (e.sigma_um * e.sigma_um);
        let n = e.normal_um;
        for i in 0..2 {
            for j in 0..2 {
                a[i][j] += w * n[i] * n[j];
            }
            v[i] += w * n[i] * e.shift_um;
        }
    }
    // Some normal far from parallel to the first one: the two span the
    // plane.
    let first = usable.first()?.normal_um;
    let span = usable
        .iter()
        .map(|e| (first[0] * e.normal_um[1] - first[1] * e.normal_um[0]).abs())
        .fold(0.0, f64::max);
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if !(span >= MIN_SPAN_SIN && det > 0.0) {
        return None;
    }
    let cov = [
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ];
    Some(FieldOffset {
        offset_um: [
            cov[0][0] * v[0] + cov[0][1] * v[1],
            cov[1][0] * v[0] + cov[1][1] * v[1],
        ],
        cov_um2: cov,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perpendicular_features_give_the_offset_and_one_family_gives_none() {
        // An edge along x (normal +y) and a mark along y (normal +x), the
        // odd field moved by (0.8, −1.2) µm.
        let edge = FieldEvidence {
            normal_um: [0.0, 1.0],
            shift_um: -1.2,
            sigma_um: 0.02,
        };
        let mark = FieldEvidence {
            normal_um: [1.0, 0.0],
            shift_um: 0.8,
            sigma_um: 0.05,
        };
        let f = combine(&[edge, mark]).unwrap();
        assert!((f.offset_um[0] - 0.8).abs() < 1e-12 && (f.offset_um[1] + 1.2).abs() < 1e-12);
        assert!((f.cov_um2[0][0].sqrt() - 0.05).abs() < 1e-12);
        assert!((f.cov_um2[1][1].sqrt() - 0.02).abs() < 1e-12);
        assert!(f.significant());
        // Two marks, no edge: the normals do not span the plane.
        assert_eq!(combine(&[mark, mark]), None);
        assert_eq!(combine(&[]), None);
    }

    #[test]
    fn significance_is_the_mahalanobis_distance() {
        let f = FieldOffset {
            offset_um: [0.3, 0.0],
            cov_um2: [[0.01, 0.0], [0.0, 0.04]],
        };
        // (0.3 / 0.1)² = 9: 3σ is not significant, 6σ is.
        assert!((f.chi2() - 9.0).abs() < 1e-12);
        assert!(!f.significant());
        let g = FieldOffset {
            offset_um: [0.0, 1.2],
            ..f
        };
        assert!((g.chi2() - 36.0).abs() < 1e-12);
        assert!(g.significant());
    }
}
