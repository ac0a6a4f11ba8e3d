//! Truncated-SVD least squares (Eqs 65–67) on a folded QR factor.
//!
//! The tall system is first reduced by QR ([`TriangularFactor`]); the SVD
//! is then taken of the small triangle R, whose singular values and right
//! singular vectors are those of J. Reciprocals `1/sⱼ` of the directions
//! the rank rule rejects are set to zero, as the paper prescribes.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::qr::TriangularFactor;

/// How many singular directions are kept.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "rule", content = "value")]
pub enum RankRule {
    /// Keep `sⱼ > tol·s_max` (the paper: tol = 1e-6).
    Relative(f64),
    /// Keep `sⱼ > tol`.
    Absolute(f64),
    /// Cut at the widest gap of the spectrum: the largest ratio
    /// `sⱼ/sⱼ₊₁` among singular values above `floor·s_max`, if that ratio
    /// is at least `min_ratio`; otherwise keep all above the floor.
    Gap {
        /// Relative floor below which values count as zero.
        floor: f64,
        /// Smallest ratio that counts as a gap.
        min_ratio: f64,
    },
    /// Keep a direction only if the data determine it: its standard
    /// deviation `σ/sⱼ` (in scaled units) is at most `max_std`. `sigma` is
    /// the standard deviation of one (weighted) row.
    Noise {
        /// Row noise standard deviation (units of the rows; 1 if weighted).
        sigma: f64,
        /// Largest acceptable standard deviation of a direction's
        /// coefficient (scaled parameter units).
        max_std: f64,
    },
    /// [`RankRule::Noise`], and past its cut, up to `weak_std`, the
    /// directions along which the estimate stands out of its own noise by
    /// at least `min_z` σ. A truncated direction that the errors carry a
    /// signal in stays in the residuals otherwise — a truncated SVD's bias,
    /// which the lasers' z rows read when each line's yaw and slope are
    /// free. The kept weak directions come after the others in
    /// [`LinearSolution`] (its first `rank` directions are the kept ones).
    /// On singular values alone ([`RankRule::rank`]: a design judged before
    /// measuring) it is [`RankRule::Noise`]. Weak directions whose
    /// singular values (nearly) coincide are each judged on the basis the
    /// SVD happens to give them.
    Evidence {
        /// Row noise standard deviation (units of the rows; 1 if weighted).
        sigma: f64,
        /// Largest standard deviation of a direction kept on its σ alone
        /// (scaled parameter units).
        max_std: f64,
        /// Largest standard deviation of a direction kept on its signal.
        weak_std: f64,
        /// Least signal, in σ of the direction, that keeps a weak one.
        min_z: f64,
        /// Largest estimate along a weak direction that keeps it (scaled
        /// parameter units): beyond it the signal is not an error a robot
        /// has but a model error (a mirrored camera, a wrong robot file),
        /// which the gates are there to catch, not the weak directions to
        /// absorb.
        max_value: f64,
    },
    /// Keep exactly this many (clamped to the number of unknowns). For
    /// experiments: it divides by whatever is there.
    Fixed(usize),
}

impl Default for RankRule {
    fn default() -> Self {
        RankRule::Relative(super::relative::STRUCTURAL_CUT)
    }
}

impl RankRule {
    /// Checks the rule's parameters.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        let valid = match *self {
            RankRule::Relative(t) | RankRule::Absolute(t) => ok(t),
            RankRule::Gap { floor, min_ratio } => {
                ok(floor) && min_ratio.is_finite() && min_ratio >= 1.0
            }
            RankRule::Noise { sigma, max_std } => ok(sigma) && max_std.is_finite() && max_std > 0.0,
            RankRule::Evidence {
                sigma,
                max_std,
                weak_std,
                min_z,
                max_value,
            } => {
                ok(sigma)
                    && max_std.is_finite()
                    && max_std > 0.0
                    && weak_std.is_finite()
                    && weak_std >= max_std
                    && min_z.is_finite()
                    && min_z > 0.0
                    && max_value.is_finite()
                    && max_value > 0.0
            }
            RankRule::Fixed(_) => true,
        };
        if valid {
            Ok(())
        } else {
            Err(IdentifyError::BadRankRule(format!(
                "{self:?} has a negative or non-finite parameter (or weak_std below max_std)"
            )))
        }
    }

    /// The number of directions kept for singular values `s` (descending),
    /// on the values alone (for [`RankRule::Evidence`] its noise cut, with
    /// no weak direction). Never more than the strictly positive, finite
    /// values: no rule divides by zero.
    pub fn rank(&self, s: &[f64]) -> usize {
        let smax = s.first().copied().unwrap_or(0.0);
        if !(smax.is_finite() && smax > 0.0) {
            return 0;
        }
        let positive = s.iter().take_while(|&&x| x.is_finite() && x > 0.0).count();
        self.rank_unclamped(s, smax).min(positive)
    }

    /// The rule on singular values alone: [`RankRule::Evidence`] as its
    /// [`RankRule::Noise`] cut, every other rule itself (for indices whose
    /// scaling gives the estimate's signal no meaning, as unit-norm
    /// columns).
    pub fn on_values(&self) -> RankRule {
        match *self {
            RankRule::Evidence { sigma, max_std, .. } => RankRule::Noise { sigma, max_std },
            ref other => other.clone(),
        }
    }

    /// Which directions are kept, for singular values `s` (descending)
    /// and the estimate's coefficient along each in σ of that direction
    /// (`z[j]`, for [`RankRule::Evidence`]; missing entries count as no
    /// signal). Every rule but [`RankRule::Evidence`] keeps a prefix.
    pub fn kept(&self, s: &[f64], z: &[f64]) -> Vec<bool> {
        let rank = self.rank(s);
        let mut kept: Vec<bool> = (0..s.len()).map(|j| j < rank).collect();
        if let RankRule::Evidence {
            sigma,
            weak_std,
            min_z,
            max_value,
            ..
        } = *self
        {
            for (j, k) in kept.iter_mut().enumerate().skip(rank) {
                let (x, std) = (s[j], sigma / s[j]);
                *k = x.is_finite()
                    && x > 0.0
                    && std <= weak_std
                    && z.get(j)
                        .is_some_and(|z| z.abs() >= min_z && z.abs() * std <= max_value);
            }
        }
        kept
    }

    fn rank_unclamped(&self, s: &[f64], smax: f64) -> usize {
        match *self {
            RankRule::Relative(tol) => s.iter().take_while(|&&x| x > tol * smax).count(),
            RankRule::Absolute(tol) => s.iter().take_while(|&&x| x > tol).count(),
            RankRule::Noise { sigma, max_std } | RankRule::Evidence { sigma, max_std, .. } => s
                .iter()
                .take_while(|&&x| x > 0.0 && sigma / x <= max_std)
                .count(),
            RankRule::Fixed(k) => k.min(s.len()),
            RankRule::Gap { floor, min_ratio } => {
                let above = s.iter().take_while(|&&x| x > floor * smax).count();
                let mut best = (0usize, 0.0f64);
                for j in 0..above.saturating_sub(1) {
                    let ratio = s[j] / s[j + 1];
                    if ratio > best.1 {
                        best = (j + 1, ratio);
                    }
                }
                if best.1 >= min_ratio { best.0 } else { above }
            }
        }
    }
}

/// Columns below this fraction of the largest column norm count as zero
/// when scaling to unit norm.
pub const NEGLIGIBLE_COLUMN: f64 = 1e-10;

/// Column scaling of the unknowns before the SVD.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ColumnScaling {
    /// Solve in the parameters' own units (the paper).
    #[default]
    None,
    /// Scale every column to unit norm; columns below
    /// [`NEGLIGIBLE_COLUMN`] of the largest stay negligible.
    UnitNorm,
    /// Parameter k is `scale[k]` times the solved unknown.
    Given(Vec<f64>),
}

/// The truncated-SVD solution of one linearised system.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LinearSolution {
    /// The step Δρ in parameter units.
    pub delta: Vec<f64>,
    /// Singular values of the (weighted, scaled) Jacobian: the `rank` kept
    /// first, then the others, each group descending (one descending run
    /// unless [`RankRule::Evidence`] kept a weak direction).
    pub singular_values: Vec<f64>,
    /// Directions kept: the first `rank`.
    pub rank: usize,
    /// Right singular vectors as columns, in the scaled unknowns, ordered as
    /// `singular_values`.
    pub v: DMatrix<f64>,
    /// Column scale: parameter k = `scale[k]` × scaled unknown k.
    pub scale: Vec<f64>,
    /// `uⱼ·b`: the data's coordinate along each left singular direction.
    pub coefficients: Vec<f64>,
    /// `‖J·Δρ − Δx‖` of this step (weighted).
    pub fit_residual: f64,
    /// `‖Δx‖` (weighted).
    pub rhs_norm: f64,
    /// Rows of the system.
    pub rows: usize,
}

impl LinearSolution {
    /// The variance of `g·Δρ` (`g` per parameter unit) over the kept
    /// directions, for rows weighted to unit σ: `Σₖ (g·(scale∘vₖ)/sₖ)²`.
    pub fn kept_variance(&self, g: &[f64]) -> f64 {
        (0..self.rank)
            .map(|k| (self.scaled_dot(g, k) / self.singular_values[k]).powi(2))
            .sum()
    }

    /// How far `g·ρ` moves per unit step (one typical error with given
    /// scales) along the directions not kept: `‖(I − V_r·V_rᵀ)(scale∘g)‖`.
    /// Zero when the kept directions determine it.
    pub fn unkept_norm(&self, g: &[f64]) -> f64 {
        // The remainder itself, not a difference of squares: that would
        // leave √(round-off) of a determined quantity.
        let mut rest =
            DVector::from_iterator(g.len(), g.iter().zip(&self.scale).map(|(g, s)| g * s));
        for k in 0..self.rank {
            rest -= self.v.column(k) * self.scaled_dot(g, k);
        }
        rest.norm()
    }

    /// `(scale∘g)·vₖ`.
    fn scaled_dot(&self, g: &[f64], k: usize) -> f64 {
        (g.iter().zip(&self.scale).enumerate())
            .map(|(j, (g, s))| g * s * self.v[(j, k)])
            .sum()
    }
}

/// Solves `J·Δρ ≈ Δx` given the folded factor of `[J | Δx]`, linearised
/// at the nominal parameters.
pub fn solve(
    factor: &TriangularFactor,
    rule: &RankRule,
    scaling: &ColumnScaling,
) -> Result<LinearSolution, IdentifyError> {
    solve_at(factor, rule, scaling, &vec![0.0; factor.unknowns()])
}

/// [`solve`] for a factor linearised at nominal + `at` (parameter units):
/// [`RankRule::Evidence`] weighs each direction's signal in the estimate
/// after the step, `at + Δρ`.
pub fn solve_at(
    factor: &TriangularFactor,
    rule: &RankRule,
    scaling: &ColumnScaling,
    at: &[f64],
) -> Result<LinearSolution, IdentifyError> {
    let n = factor.unknowns();
    if n == 0 {
        return Err(IdentifyError::NoUnknowns);
    }
    if at.len() != n {
        return Err(IdentifyError::UnknownCount {
            expected: n,
            got: at.len(),
        });
    }
    rule.validate()?;
    let mut r = factor.r_matrix();
    if r.iter().any(|x| !x.is_finite()) || !factor.rhs_norm().is_finite() {
        return Err(IdentifyError::NonFinite);
    }
    let scale: Vec<f64> = match scaling {
        ColumnScaling::None => vec![1.0; n],
        ColumnScaling::UnitNorm => {
            let norms: Vec<f64> = (0..n).map(|j| r.column(j).norm()).collect();
            let max = norms.iter().copied().fold(0.0, f64::max);
            // A column that is zero up to rounding (φ6 with the tool on axis
            // 6) must stay zero: scaling it to unit norm would invent a
            // direction out of round-off.
            norms
                .iter()
                .map(|&norm| {
                    if norm > NEGLIGIBLE_COLUMN * max {
                        1.0 / norm
                    } else if max > 0.0 {
                        1.0 / max
                    } else {
                        1.0
                    }
                })
                .collect()
        }
        ColumnScaling::Given(s) => {
            if s.len() != n {
                return Err(IdentifyError::ScaleLength {
                    expected: n,
                    got: s.len(),
                });
            }
            if s.iter().any(|x| !x.is_finite() || *x <= 0.0) {
                return Err(IdentifyError::BadScale);
            }
            s.clone()
        }
    };
    for (j, s) in scale.iter().enumerate() {
        r.column_mut(j).scale_mut(*s);
    }
    let c = factor.qtb();
    let svd = r.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(IdentifyError::SvdFailed);
    };
    // nalgebra does not promise an order: sort descending.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let s: Vec<f64> = order.iter().map(|&k| svd.singular_values[k]).collect();
    let v = DMatrix::from_fn(n, n, |i, j| vt[(order[j], i)]);
    let coefficients: Vec<f64> = order.iter().map(|&k| u.column(k).dot(&c)).collect();
    let (s, v, coefficients, rank) = keep(rule, (s, v, coefficients), at, &scale);
    let mut scaled = DVector::zeros(n);
    for j in 0..rank {
        scaled += v.column(j) * (coefficients[j] / s[j]);
    }
    let dropped: f64 = coefficients[rank..].iter().map(|x| x * x).sum();
    let fit_residual = (dropped + factor.residual_floor().powi(2)).sqrt();
    Ok(LinearSolution {
        delta: scaled.iter().zip(&scale).map(|(x, s)| x * s).collect(),
        singular_values: s,
        rank,
        v,
        scale,
        coefficients,
        fit_residual,
        rhs_norm: factor.rhs_norm(),
        rows: factor.rows(),
    })
}

/// The directions `rule` keeps, first (each group in descending order):
/// singular values, right vectors and coefficients reordered, with the
/// number kept.
fn keep(
    rule: &RankRule,
    (s, v, coefficients): (Vec<f64>, DMatrix<f64>, Vec<f64>),
    at: &[f64],
    scale: &[f64],
) -> (Vec<f64>, DMatrix<f64>, Vec<f64>, usize) {
    let n = s.len();
    // The estimate after a full step along each direction, in its σ:
    // (s_j·v_jᵀ·at_scaled + u_jᵀ·b) / σ_row.
    let z: Vec<f64> = match *rule {
        RankRule::Evidence { sigma, .. } if sigma > 0.0 => (0..n)
            .map(|j| {
                let along: f64 = (0..n).map(|i| v[(i, j)] * at[i] / scale[i]).sum();
                (s[j] * along + coefficients[j]) / sigma
            })
            .collect(),
        _ => Vec::new(),
    };
    let kept = rule.kept(&s, &z);
    let order: Vec<usize> = (0..n)
        .filter(|&j| kept[j])
        .chain((0..n).filter(|&j| !kept[j]))
        .collect();
    let rank = kept.iter().filter(|k| **k).count();
    (
        order.iter().map(|&j| s[j]).collect(),
        DMatrix::from_fn(n, n, |i, j| v[(i, order[j])]),
        order.iter().map(|&j| coefficients[j]).collect(),
        rank,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn propagated_variance_and_unkept_share_match_direct_linear_algebra() {
        // J (4×3) with columns scaled by given scales; once of full rank,
        // the variance of g·Δρ is gᵀ(JᵀJ)⁻¹g (nalgebra's inverse); once
        // with its third column a copy of the first (rank 2), g along the
        // null direction (1, 0, −1) is not determined at all and g = e₂
        // is determined exactly.
        let rows = [
            [1.0, 0.2, -0.3],
            [0.5, -1.0, 0.4],
            [-0.2, 0.7, 1.1],
            [0.9, 0.1, 0.6],
        ];
        let factor_of = |copy: bool| {
            let mut f = TriangularFactor::new(3);
            let mut block = vec![0.0; 4 * 4];
            for (i, r) in rows.iter().enumerate() {
                for c in 0..3 {
                    block[c * 4 + i] = if copy && c == 2 { r[0] } else { r[c] };
                }
                block[3 * 4 + i] = 0.1 * i as f64;
            }
            f.fold_columns(&mut block, 4).unwrap();
            f
        };
        let scaling = ColumnScaling::Given(vec![2.0, 0.5, 3.0]);
        let full = solve(&factor_of(false), &RankRule::Relative(1e-9), &scaling).unwrap();
        assert_eq!(full.rank, 3);
        let j = DMatrix::from_fn(4, 3, |i, c| rows[i][c]);
        let c = (j.transpose() * &j).try_inverse().unwrap();
        let g = nalgebra::DVector::from_vec(vec![0.3, -1.2, 0.8]);
        let expect = (g.transpose() * &c * &g)[(0, 0)];
        let got = full.kept_variance(g.as_slice());
        assert!((got - expect).abs() < 1e-12 * expect, "{got} vs {expect}");
        assert!(full.unkept_norm(g.as_slice()) < 1e-12);
        let deficient = solve(&factor_of(true), &RankRule::Relative(1e-9), &scaling).unwrap();
        assert_eq!(deficient.rank, 2);
        // The null direction: J·u = c₀·(2u₀ + 3u₂) + … in the scaled
        // unknowns, so (3, 0, −2)/√13 there; g with scale∘g along it.
        let null = [3.0 / 13f64.sqrt(), 0.0, -2.0 / 13f64.sqrt()];
        let g_null = [null[0] / 2.0, 0.0, null[2] / 3.0];
        assert!((deficient.unkept_norm(&g_null) - 1.0).abs() < 1e-12);
        // ρ₁ is determined: its variance is the reduced problem's, whose
        // unknowns are ρ₀ + ρ₂ and ρ₁ on the columns c₀, c₁.
        assert!(deficient.unkept_norm(&[0.0, 1.0, 0.0]) < 1e-12);
        let a = j.columns(0, 2).into_owned();
        let reduced = (a.transpose() * &a).try_inverse().unwrap()[(1, 1)];
        let got = deficient.kept_variance(&[0.0, 1.0, 0.0]);
        assert!(
            (got - reduced).abs() < 1e-12 * reduced,
            "{got} vs {reduced}"
        );
    }

    #[test]
    fn rank_rules() {
        let s = [10.0, 5.0, 1.0, 1e-3, 1e-14];
        assert_eq!(RankRule::Relative(1e-6).rank(&s), 4);
        assert_eq!(RankRule::Absolute(0.5).rank(&s), 3);
        assert_eq!(RankRule::Fixed(9).rank(&s), 5);
        assert_eq!(
            RankRule::Gap {
                floor: 1e-12,
                min_ratio: 100.0
            }
            .rank(&s),
            3
        );
        assert_eq!(
            RankRule::Noise {
                sigma: 1e-2,
                max_std: 1.0
            }
            .rank(&s),
            3
        );
    }
}
