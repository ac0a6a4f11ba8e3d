//! Robust weighted total-least-squares lines in µm, and their intersection
//! with propagated uncertainty.

use serde::{Deserialize, Serialize};

/// A point on a line feature (µm) with the standard deviation of its
/// position perpendicular to the line (µm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinePoint {
    /// Position (µm).
    pub p_um: [f64; 2],
    /// Perpendicular standard deviation (µm).
    pub sigma_um: f64,
}

/// A fitted line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Weighted centroid of the points used (µm): the line passes through it.
    pub point_um: [f64; 2],
    /// Unit direction (µm frame).
    pub direction: [f64; 2],
    /// Direction angle (deg, from +x towards +y, i.e. clockwise on screen).
    pub angle_deg: f64,
    /// Standard deviation of the line's offset at `point_um` (µm).
    pub sigma_offset_um: f64,
    /// Standard deviation of the direction (rad).
    pub sigma_angle_rad: f64,
    /// Points with non-zero weight.
    pub points_used: usize,
    /// Points rejected by the robust weights.
    pub points_rejected: usize,
    /// RMS perpendicular residual of the points used (µm).
    pub residual_rms_um: f64,
    /// Per input point: used (true) or rejected.
    #[serde(skip)]
    pub used: Vec<bool>,
}

impl LineFit {
    /// Unit normal (direction rotated by +90°).
    pub fn normal(&self) -> [f64; 2] {
        [-self.direction[1], self.direction[0]]
    }

    /// Signed distance of `p` from the line (µm), positive along the normal.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let n = self.normal();
        n[0] * (p[0] - self.point_um[0]) + n[1] * (p[1] - self.point_um[1])
    }
}

/// Tukey biweight tuning constant (95 % efficiency at the normal).
const TUKEY_C: f64 = 4.685;

/// Reweighting rounds at most: they stop as soon as no weight changes, so
/// this only bounds the time of weights that keep trading places.
const IRLS_ITERATIONS: usize = 8;

/// Floor of the residual scale, in units of the points' own σ: a line
/// whose points scatter less than their σ says does not make the Tukey
/// cut tighter than the fits' own precision.
const MIN_SCALE: f64 = 1.0;

/// A weight that moves by less than this counts as unchanged: far below
/// any effect on the line.
const WEIGHT_TOL: f64 = 1e-6;

/// Fits a line to `points` with iteratively reweighted total least squares
/// (weights `1/σ²` times Tukey's biweight of the normalised residual; the
/// residual scale from the MAD, never below the points' own σ). The
/// direction's sign follows `hint`. `None` with fewer than 3 usable points.
pub fn fit_line(points: &[LinePoint], hint: [f64; 2]) -> Option<LineFit> {
    let n = points.len();
    if n < 3
        || points
            .iter()
            .any(|p| !(p.sigma_um > 0.0 && p.sigma_um.is_finite()))
    {
        return None;
    }
    let mut robust = vec![1.0; n];
    let mut line = weighted_tls(points, &robust, hint)?;
    for _ in 0..IRLS_ITERATIONS {
        let z: Vec<f64> = points
            .iter()
            .map(|p| line.distance(p.p_um) / p.sigma_um)
            .collect();
        let mut abs: Vec<f64> = z.iter().map(|x| x.abs()).collect();
        let mad = crate::stats::median(&mut abs) * crate::stats::MAD_TO_SIGMA;
        let scale = mad.max(MIN_SCALE);
        let mut changed = false;
        for (w, zi) in robust.iter_mut().zip(&z) {
            let u = zi / (TUKEY_C * scale);
            let nw = if u.abs() < 1.0 {
                (1.0 - u * u).powi(2)
            } else {
                0.0
            };
            if (nw - *w).abs() > WEIGHT_TOL {
                changed = true;
            }
            *w = nw;
        }
        line = weighted_tls(points, &robust, hint)?;
        if !changed {
            break;
        }
    }
    Some(line)
}

/// One weighted total-least-squares line through `points` (weights `1/σ²`
/// times `robust`), directed along `hint`; `None` with fewer than 3 points
/// of non-zero weight or no spread along the line.
pub(super) fn weighted_tls(
    points: &[LinePoint],
    robust: &[f64],
    hint: [f64; 2],
) -> Option<LineFit> {
    let w: Vec<f64> = points
        .iter()
        .zip(robust)
        .map(|(p, r)| r / (p.sigma_um * p.sigma_um))
        .collect();
    let sw: f64 = w.iter().sum();
    let used = robust.iter().filter(|&&r| r > 0.0).count();
    if used < 3 || sw <= 0.0 {
        return None;
    }
    let cx = points
        .iter()
        .zip(&w)
        .map(|(p, w)| w * p.p_um[0])
        .sum::<f64>()
        / sw;
    let cy = points
        .iter()
        .zip(&w)
        .map(|(p, w)| w * p.p_um[1])
        .sum::<f64>()
        / sw;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, w) in points.iter().zip(&w) {
        let (dx, dy) = (p.p_um[0] - cx, p.p_um[1] - cy);
        sxx += w * dx * dx;
        sxy += w * dx * dy;
        syy += w * dy * dy;
    }
    // Direction of largest spread: angle of the principal axis.
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut d = [phi.cos(), phi.sin()];
    if d[0] * hint[0] + d[1] * hint[1] < 0.0 {
        d = [-d[0], -d[1]];
    }
    let nrm = [-d[1], d[0]];
    let (mut chi2, mut along2, mut res2, mut wsum_used) = (0.0, 0.0, 0.0, 0.0f64);
    for ((p, w), r) in points.iter().zip(&w).zip(robust) {
        let (dx, dy) = (p.p_um[0] - cx, p.p_um[1] - cy);
        let dist = nrm[0] * dx + nrm[1] * dy;
        let along = d[0] * dx + d[1] * dy;
        chi2 += w * dist * dist;
        along2 += w * along * along;
        if *r > 0.0 {
            res2 += dist * dist;
            wsum_used += 1.0;
        }
    }
    if along2 <= 0.0 {
        return None;
    }
    // A-posteriori variance factor: the scatter actually seen.
    let eff: f64 = robust.iter().sum();
    let factor = if eff > 2.5 { chi2 / (eff - 2.0) } else { 1.0 };
    Some(LineFit {
        point_um: [cx, cy],
        direction: d,
        angle_deg: d[1].atan2(d[0]).to_degrees(),
        sigma_offset_um: (factor / sw).sqrt(),
        sigma_angle_rad: (factor / along2).sqrt(),
        points_used: used,
        points_rejected: points.len() - used,
        residual_rms_um: (res2 / wsum_used.max(1.0)).sqrt(),
        used: robust.iter().map(|&r| r > 0.0).collect(),
    })
}

/// Refits lines known to be parallel (graduation marks, ruled by one
/// engine) with one common direction: weighted total least squares on the
/// pooled within-line scatter, each line through its own weighted centroid,
/// keeping each fit's robust rejections. The common direction is determined
/// by all lines together, so the offset of each line far from its centroid
/// (at the ruler edge) is better determined than from its own points.
pub fn refit_parallel(groups: &[(&[LinePoint], &LineFit)]) -> Option<Vec<LineFit>> {
    if groups.len() < 2 {
        return None;
    }
    let hint = groups[0].1.direction;
    let mut stats = Vec::with_capacity(groups.len());
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (pts, fit) in groups {
        if pts.len() != fit.used.len() {
            return None;
        }
        let w: Vec<f64> = pts
            .iter()
            .zip(&fit.used)
            .map(|(p, &u)| {
                if u {
                    1.0 / (p.sigma_um * p.sigma_um)
                } else {
                    0.0
                }
            })
            .collect();
        let sw: f64 = w.iter().sum();
        if sw <= 0.0 {
            return None;
        }
        let cx = pts.iter().zip(&w).map(|(p, w)| w * p.p_um[0]).sum::<f64>() / sw;
        let cy = pts.iter().zip(&w).map(|(p, w)| w * p.p_um[1]).sum::<f64>() / sw;
        for (p, w) in pts.iter().zip(&w) {
            let (dx, dy) = (p.p_um[0] - cx, p.p_um[1] - cy);
            sxx += w * dx * dx;
            sxy += w * dx * dy;
            syy += w * dy * dy;
        }
        stats.push((w, sw, [cx, cy]));
    }
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut d = [phi.cos(), phi.sin()];
    if d[0] * hint[0] + d[1] * hint[1] < 0.0 {
        d = [-d[0], -d[1]];
    }
    let nrm = [-d[1], d[0]];
    let (mut chi2, mut along2, mut eff) = (0.0, 0.0, 0.0);
    let mut per_line = Vec::with_capacity(groups.len());
    for ((pts, fit), (w, _, c)) in groups.iter().zip(&stats) {
        let (mut res2, mut n_used) = (0.0, 0.0f64);
        for ((p, w), &u) in pts.iter().zip(w).zip(&fit.used) {
            let (dx, dy) = (p.p_um[0] - c[0], p.p_um[1] - c[1]);
            let dist = nrm[0] * dx + nrm[1] * dy;
            chi2 += w * dist * dist;
            along2 += w * (d[0] * dx + d[1] * dy).powi(2);
            if u {
                res2 += dist * dist;
                n_used += 1.0;
                eff += 1.0;
            }
        }
        per_line.push((res2 / n_used.max(1.0)).sqrt());
    }
    if along2 <= 0.0 {
        return None;
    }
    // One direction plus one offset per line.
    let dof = eff - 1.0 - groups.len() as f64;
    let factor = if dof > 0.5 { chi2 / dof } else { 1.0 };
    Some(
        groups
            .iter()
            .zip(&stats)
            .zip(per_line)
            .map(|(((_, fit), (_, sw, c)), rms)| LineFit {
                point_um: *c,
                direction: d,
                angle_deg: d[1].atan2(d[0]).to_degrees(),
                sigma_offset_um: (factor / sw).sqrt(),
                sigma_angle_rad: (factor / along2).sqrt(),
                points_used: fit.points_used,
                points_rejected: fit.points_rejected,
                residual_rms_um: rms,
                used: fit.used.clone(),
            })
            .collect(),
    )
}

/// Intersection of two lines given by point and direction; `None` when
/// they are (nearly) parallel.
pub(crate) fn cross_point(
    pa: [f64; 2],
    da: [f64; 2],
    pb: [f64; 2],
    db: [f64; 2],
) -> Option<[f64; 2]> {
    let det = da[0] * (-db[1]) - da[1] * (-db[0]);
    if det.abs() < 1e-9 {
        return None;
    }
    let (rx, ry) = (pb[0] - pa[0], pb[1] - pa[1]);
    let ta = (rx * (-db[1]) - ry * (-db[0])) / det;
    Some([pa[0] + ta * da[0], pa[1] + ta * da[1]])
}

/// Intersection of two fitted lines (µm) and its 2×2 covariance (µm²),
/// propagated from each line's offset and angle (independent at the
/// centroid) by central differences of the exact intersection.
pub fn intersect(a: &LineFit, b: &LineFit) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let p = cross_point(a.point_um, a.direction, b.point_um, b.direction)?;
    // Perturbations: offset along the normal, rotation about the centroid.
    let moved = |l: &LineFit, dn: f64, dt: f64| -> ([f64; 2], [f64; 2]) {
        let n = l.normal();
        let (c, s) = (dt.cos(), dt.sin());
        let d = [
            c * l.direction[0] - s * l.direction[1],
            s * l.direction[0] + c * l.direction[1],
        ];
        ([l.point_um[0] + dn * n[0], l.point_um[1] + dn * n[1]], d)
    };
    let sig = [
        a.sigma_offset_um,
        a.sigma_angle_rad,
        b.sigma_offset_um,
        b.sigma_angle_rad,
    ];
    let mut cov = [[0.0; 2]; 2];
    for (k, s) in sig.iter().enumerate() {
        if *s <= 0.0 {
            continue;
        }
        let h = *s;
        let eval = |e: f64| -> Option<[f64; 2]> {
            let (pa, da) = moved(
                a,
                if k == 0 { e } else { 0.0 },
                if k == 1 { e } else { 0.0 },
            );
            let (pb, db) = moved(
                b,
                if k == 2 { e } else { 0.0 },
                if k == 3 { e } else { 0.0 },
            );
            cross_point(pa, da, pb, db)
        };
        let (pp, pm) = (eval(h)?, eval(-h)?);
        // Derivative times σ.
        let g = [(pp[0] - pm[0]) / 2.0, (pp[1] - pm[1]) / 2.0];
        for i in 0..2 {
            for j in 0..2 {
                cov[i][j] += g[i] * g[j];
            }
        }
    }
    Some((p, cov))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_points_give_the_exact_line_and_outliers_are_rejected() {
        let mut pts: Vec<LinePoint> = (0..50)
            .map(|i| {
                let t = i as f64 * 10.0;
                LinePoint {
                    p_um: [100.0 + t * 0.8, 50.0 + t * 0.6],
                    sigma_um: 0.1,
                }
            })
            .collect();
        pts[7].p_um[1] += 30.0; // dust
        let l = fit_line(&pts, [1.0, 0.0]).unwrap();
        assert!((l.direction[0] - 0.8).abs() < 1e-12 && (l.direction[1] - 0.6).abs() < 1e-12);
        assert_eq!(l.points_rejected, 1);
        assert!(!l.used[7]);
        assert!(l.distance([100.0, 50.0]).abs() < 1e-9);
    }

    #[test]
    fn intersection_of_perpendicular_lines() {
        let mk = |p: [f64; 2], d: [f64; 2], so: f64| LineFit {
            point_um: p,
            direction: d,
            angle_deg: 0.0,
            sigma_offset_um: so,
            sigma_angle_rad: 0.0,
            points_used: 10,
            points_rejected: 0,
            residual_rms_um: 0.0,
            used: vec![],
        };
        let a = mk([0.0, 5.0], [1.0, 0.0], 0.3);
        let b = mk([2.0, 0.0], [0.0, 1.0], 0.4);
        let (p, cov) = intersect(&a, &b).unwrap();
        assert!((p[0] - 2.0).abs() < 1e-12 && (p[1] - 5.0).abs() < 1e-12);
        // Offsets move the point along each line's normal.
        assert!((cov[1][1].sqrt() - 0.3).abs() < 1e-9);
        assert!((cov[0][0].sqrt() - 0.4).abs() < 1e-9);
    }
}
