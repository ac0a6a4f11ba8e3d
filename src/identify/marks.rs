//! The rule's uncertified graduations as unknowns shared by every series
//! that reads them: one error per graduation, eliminated from the along
//! rows by projecting the rows onto the complement of the graduations'
//! columns (the Frisch–Waugh step, exact for linear nuisance unknowns),
//! and estimated afterwards from the residuals.
//!
//! A graduation read in one series only is taken whole by its unknown
//! (its reading says nothing more than the series' offset would allow);
//! one read by several series — passes at other heights, yaws or wrists —
//! is determined by their differences. A constant common to all
//! graduations is the series' offsets', and a rule longer by a few ppm
//! reads like a robot whose lengths are: the estimates are given relative
//! to their best straight line over the graduation numbers
//! ([`relative_to_line`]), which is what the frames determine.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A graduation's estimated error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarkEstimate {
    /// Its number on the rule.
    pub mark: i64,
    /// Actual position minus `mark × pitch` along growing numbers (µm),
    /// relative to the best straight line through all the estimates (see
    /// the module's documentation).
    pub error_um: f64,
    /// 1σ from the rows' σ, the robot's and head's unknowns held at their
    /// estimate (µm).
    pub sigma_um: f64,
    /// Series that read it.
    pub series: usize,
}

/// What eliminating the graduations did.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Elimination {
    /// Rank of the graduations' columns: the unknowns they took.
    pub rank: usize,
    /// Of `rank`, the part of each component x, y, z (by the component
    /// most of each graduation's rows are in).
    pub rank_xyz: [usize; 3],
    /// The estimates, by graduation.
    pub estimates: Vec<MarkEstimate>,
    /// The graduations' errors as the rows' columns give them (marks ×
    /// columns of `a`, m per unit of each column; the last: from Δx): the
    /// minimum-norm least-squares solution `g⁺·a`, before the projection.
    pub solution: DMatrix<f64>,
    /// `V·S⁻¹` over the determined directions (marks × rank, m): the
    /// estimates' covariance from the rows' σ is `spread·spreadᵀ`.
    pub spread: DMatrix<f64>,
}

/// Relative singular value below which a combination of graduations
/// counts as not determined.
const RANK_CUT: f64 = 1e-9;

/// Projects the weighted rows `a` (R × c, the last column Δx/σ) onto the
/// complement of the weighted graduation columns `g` (R × marks), in
/// place; `components[r]` is row r's component (0, 1, 2) and `series[r]`
/// its series. Returns the rank taken and the graduations' estimates from
/// Δx (`marks[j]` names column j).
pub(crate) fn eliminate(
    g: &DMatrix<f64>,
    a: &mut DMatrix<f64>,
    components: &[usize],
    series: &[usize],
    marks: &[i64],
) -> Elimination {
    if g.ncols() == 0 || g.nrows() == 0 {
        return Elimination::default();
    }
    let svd = g.clone().svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u.as_ref(), svd.v_t.as_ref()) else {
        return Elimination::default();
    };
    let s = &svd.singular_values;
    let top = s.iter().fold(0.0f64, |m, &x| m.max(x));
    let kept: Vec<usize> = (0..s.len()).filter(|&i| s[i] > RANK_CUT * top).collect();
    let ur = DMatrix::from_fn(g.nrows(), kept.len(), |r, k| u[(r, kept[k])]);
    let spread = DMatrix::from_fn(g.ncols(), kept.len(), |j, k| v_t[(kept[k], j)] / s[kept[k]]);
    // Estimates from every column before it is projected: g⁺·a, the last
    // from Δx.
    let solution = &spread * (ur.transpose() * &*a);
    let coef: DVector<f64> = ur.transpose() * a.column(a.ncols() - 1);
    // A graduation whose column is nothing once the offsets are out (every
    // row of its series reads it) is not estimated.
    let estimates = (0..g.ncols())
        .filter(|&j| g.column(j).iter().any(|v| *v != 0.0))
        .map(|j| {
            let (mut e, mut var) = (0.0, 0.0);
            for (k, &i) in kept.iter().enumerate() {
                let vji = v_t[(i, j)];
                e += vji * coef[k] / s[i];
                var += (vji / s[i]).powi(2);
            }
            let mut seen: Vec<usize> = (0..g.nrows())
                .filter(|&r| g[(r, j)] != 0.0)
                .map(|r| series[r])
                .collect();
            seen.sort_unstable();
            seen.dedup();
            MarkEstimate {
                mark: marks[j],
                error_um: 1e6 * e,
                sigma_um: 1e6 * var.sqrt(),
                series: seen.len(),
            }
        })
        .collect();
    let proj = &ur * (ur.transpose() * &*a);
    *a -= proj;
    // The rank's share of each component, by the graduations' rows.
    let mut cols_xyz = [0usize; 3];
    for j in 0..g.ncols() {
        let mut count = [0usize; 3];
        for r in 0..g.nrows() {
            if g[(r, j)] != 0.0 {
                count[components[r].min(2)] += 1;
            }
        }
        let c = (0..3).max_by_key(|&c| count[c]).unwrap_or(0);
        cols_xyz[c] += 1;
    }
    let rank = kept.len();
    let mut rank_xyz = cols_xyz.map(|n| n * rank / g.ncols());
    let short = rank - rank_xyz.iter().sum::<usize>();
    if let Some(c) = (0..3).max_by_key(|&c| cols_xyz[c]) {
        rank_xyz[c] += short;
    }
    Elimination {
        rank,
        rank_xyz,
        estimates,
        solution,
        spread,
    }
}

/// Removes from the estimates their least-squares straight line over the
/// graduation numbers (weighted by 1/σ²; only the mean when they are
/// fewer than three or all at one number).
pub fn relative_to_line(estimates: &mut [MarkEstimate]) {
    let w: Vec<f64> = (estimates.iter())
        .map(|e| {
            if e.sigma_um > 0.0 {
                e.sigma_um.powi(-2)
            } else {
                1.0
            }
        })
        .collect();
    let sw: f64 = w.iter().sum();
    if estimates.is_empty() || !sw.is_finite() || sw <= 0.0 {
        return;
    }
    let mean = |f: &dyn Fn(&MarkEstimate) -> f64| -> f64 {
        estimates.iter().zip(&w).map(|(e, w)| w * f(e)).sum::<f64>() / sw
    };
    let (m0, e0) = (mean(&|e| e.mark as f64), mean(&|e| e.error_um));
    let sxx = mean(&|e| (e.mark as f64 - m0).powi(2));
    let slope = if estimates.len() >= 3 && sxx > 0.0 {
        mean(&|e| (e.mark as f64 - m0) * (e.error_um - e0)) / sxx
    } else {
        0.0
    };
    for e in estimates.iter_mut() {
        e.error_um -= e0 + slope * (e.mark as f64 - m0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_through_the_estimates_is_removed() {
        let mut v: Vec<MarkEstimate> = [(0, 1.0), (10, 3.5), (20, 5.0), (30, 7.5)]
            .into_iter()
            .map(|(mark, error_um)| MarkEstimate {
                mark,
                error_um,
                sigma_um: 1.0,
                series: 2,
            })
            .collect();
        relative_to_line(&mut v);
        // The line through them: 1.1 + 0.21·mark (least squares by hand).
        let expect = [-0.1, 0.3, -0.3, 0.1];
        for (e, x) in v.iter().zip(expect) {
            approx::assert_abs_diff_eq!(e.error_um, x, epsilon = 1e-12);
        }
    }

    #[test]
    fn shared_graduations_are_recovered_and_taken_out_of_the_rows() {
        // Two series read graduations 0..4; each series' offset already
        // removed (rows and columns centred per series). The rows carry
        // the graduations' errors e plus a robot column x = 0.5·row index;
        // after the projection the rows are orthogonal to the columns.
        let e = [3.0, -1.0, 2.0, 0.5, -4.5];
        let n = 5;
        let mean_e = e.iter().sum::<f64>() / n as f64;
        let mut g = DMatrix::zeros(2 * n, n);
        let mut a = DMatrix::zeros(2 * n, 2);
        for s in 0..2 {
            for (j, ej) in e.iter().enumerate() {
                let r = s * n + j;
                for k in 0..n {
                    g[(r, k)] = f64::from(u8::from(k == j)) - 1.0 / n as f64;
                }
                a[(r, 0)] = 0.5 * r as f64;
                a[(r, 1)] = 1e-6 * (ej - mean_e);
            }
        }
        let comps = vec![0; 2 * n];
        let series: Vec<usize> = (0..2 * n).map(|r| r / n).collect();
        let a0 = a.clone();
        let el = eliminate(&g, &mut a, &comps, &series, &[0, 1, 2, 3, 4]);
        // The constant is the offsets': rank 4, the estimates mean-free.
        assert_eq!(el.rank, 4);
        assert_eq!(el.rank_xyz, [4, 0, 0]);
        for (est, ej) in el.estimates.iter().zip(&e) {
            approx::assert_abs_diff_eq!(est.error_um, ej - mean_e, epsilon = 1e-9);
            assert_eq!(est.series, 2);
            // Two readings of unit weight, the constant removed: σ² = (1 − 1/n)/2.
            approx::assert_abs_diff_eq!(
                est.sigma_um,
                1e6 * ((1.0 - 1.0 / n as f64) / 2.0).sqrt(),
                epsilon = 1e-6
            );
        }
        // The solution's Δx column is the estimates (in m), the spread's
        // rows their σ; the robot column's solution is g⁺ of it, found
        // again here by least squares on the normal equations with the
        // common part (the offsets') pinned: errors relative to mark 0.
        for (j, (est, ej)) in el.estimates.iter().zip(&e).enumerate() {
            approx::assert_abs_diff_eq!(el.solution[(j, 1)], 1e-6 * (ej - mean_e), epsilon = 1e-15);
            let sd = el.spread.row(j).norm();
            approx::assert_abs_diff_eq!(1e6 * sd, est.sigma_um, epsilon = 1e-9);
        }
        let col = a0.column(0).into_owned();
        let pinned = g.columns(1, n - 1).into_owned();
        let fit =
            (pinned.transpose() * &pinned).try_inverse().unwrap() * (pinned.transpose() * &col);
        for j in 1..n {
            let rel = el.solution[(j, 0)] - el.solution[(0, 0)];
            approx::assert_abs_diff_eq!(rel, fit[j - 1], epsilon = 1e-9);
        }
        // The Δx column is taken whole; what is left of the robot column
        // is orthogonal to every graduation column.
        assert!(a.column(1).norm() < 1e-15);
        let left = g.transpose() * a.column(0);
        assert!(left.norm() < 1e-9, "{left}");
    }
}
