//! Identifiability of the parameters, computed from the SVD of the
//! identification Jacobian — never assumed.
//!
//! * numerical rank (under the rank rule) and the singular values;
//! * the null space as named combinations (`0.71·d2 − 0.71·d3`), brought to
//!   reduced row-echelon form so that each combination has a pivot
//!   parameter of its own and reads as simply as the null space allows;
//! * the identifiable combinations `vₖ` with their standard deviations
//!   `σ/sₖ`;
//! * per parameter: identifiability = diagonal of the row-space projector
//!   `V_r·V_rᵀ` (1: determined, 0: invisible to the measurements), and the
//!   standard deviation of its estimate from `σ·V_r·S_r⁻¹`;
//! * observability indices O1–O5 on unit-norm columns.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::qr::TriangularFactor;
use super::solve::{ColumnScaling, RankRule, solve_at};

/// Least identifiability (the share of a parameter's direction that lies
/// among the determined directions) for a parameter to count as determined
/// alone; below it the parameter is determined only in combination with
/// others. A combination counts as determined when the same share of it
/// is.
pub const DETERMINED_ALONE: f64 = 0.999;

/// A linear combination of parameters.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Combination {
    /// Every coefficient, in parameter order.
    pub coefficients: Vec<f64>,
    /// `(parameter, coefficient)`, coefficients of magnitude ≥ 0.005 only.
    pub terms: Vec<(String, f64)>,
    /// The combination in words, e.g. `0.71·d2 − 0.71·d3`.
    pub text: String,
    /// The singular value of the direction (0 for the reduced null basis).
    pub singular_value: f64,
    /// Standard deviation of the combination's value, for identifiable
    /// directions (parameter units, in the solve's scaling).
    pub std: Option<f64>,
}

impl Combination {
    /// `coefficients` on `names`, with its words.
    fn new(
        names: &[String],
        coefficients: Vec<f64>,
        singular_value: f64,
        std: Option<f64>,
    ) -> Combination {
        let terms = terms_of(names, coefficients.iter().copied());
        Combination {
            coefficients,
            text: combination_text(&terms),
            terms,
            singular_value,
            std,
        }
    }
}

/// One parameter's line in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ParameterReport {
    /// Name, e.g. `d2`.
    pub name: String,
    /// Diagonal of the row-space projector, 0..1.
    pub identifiability: f64,
    /// Whether the parameter is determined alone (identifiability ≥
    /// [`DETERMINED_ALONE`]).
    pub identifiable: bool,
    /// Standard deviation of its estimate (parameter units) from
    /// `σ·V_r·S_r⁻¹`. For a parameter that is not identifiable this is the
    /// spread of the minimum-norm estimate only, not a bound on its error.
    pub std: f64,
}

/// Observability indices (Borm & Menq; Driels & Pathre; Nahvi & Hollerbach)
/// on unit-norm columns, over the `L` largest singular values (L = the
/// report's rank) of `m` rows.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Observability {
    /// `(s₁⋯s_L)^(1/L)/√m`.
    pub o1: f64,
    /// `s_L/s₁` (inverse condition number).
    pub o2: f64,
    /// `s_L` (minimum singular value).
    pub o3: f64,
    /// `s_L²/s₁` (noise amplification index).
    pub o4: f64,
    /// `1/Σ(1/sᵢ)`.
    pub o5: f64,
    /// `L`: directions the indices are taken over.
    pub directions: usize,
}

impl Observability {
    /// Indices of the first `l` of the descending singular values `s` of a
    /// system of `m` rows.
    pub fn from_singular_values(s: &[f64], l: usize, m: usize) -> Self {
        let l = l.min(s.len());
        if l == 0 || s[0] <= 0.0 {
            return Observability {
                o1: 0.0,
                o2: 0.0,
                o3: 0.0,
                o4: 0.0,
                o5: 0.0,
                directions: l,
            };
        }
        let s = &s[..l];
        let (s1, sl) = (s[0], s[l - 1]);
        let log_mean = s.iter().map(|x| x.ln()).sum::<f64>() / l as f64;
        Observability {
            o1: log_mean.exp() / (m.max(1) as f64).sqrt(),
            o2: sl / s1,
            o3: sl,
            o4: sl * sl / s1,
            o5: 1.0 / s.iter().map(|x| 1.0 / x).sum::<f64>(),
            directions: l,
        }
    }
}

/// The identifiability report of one linearised system.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Identifiability {
    /// Parameter names, in column order.
    pub parameters: Vec<String>,
    /// Singular values (solve's scaling): the `rank` kept first, then the
    /// others, each group descending (one descending run unless
    /// [`RankRule::Evidence`] kept a weak direction).
    pub singular_values: Vec<f64>,
    /// Numerical rank under the rule.
    pub rank: usize,
    /// The rule that decided it.
    pub rank_rule: RankRule,
    /// Rows of the system.
    pub rows: usize,
    /// Standard deviation of one row used for the σ's: given, or estimated
    /// from the residual as `‖r‖/√(m − rank)`.
    pub sigma_row: f64,
    /// Whether `sigma_row` was estimated from the residual.
    pub sigma_estimated: bool,
    /// Directions the measurements determine, with their σ.
    pub identifiable: Vec<Combination>,
    /// Directions they cannot see (reduced basis of the null space).
    pub null_space: Vec<Combination>,
    /// What they determine besides the parameters determined alone: a
    /// readable basis of the determined directions among the other
    /// parameters, coefficients on the parameters in the solve's scaling
    /// (typical errors with [`ColumnScaling::Given`]), unit norm, each with
    /// the σ of its value in those units.
    #[serde(default)]
    pub determined_combinations: Vec<Combination>,
    /// Per-parameter lines.
    pub per_parameter: Vec<ParameterReport>,
    /// O1–O5 on unit-norm columns over the kept directions.
    pub observability: Observability,
    /// O1–O5 over all parameters (zero when the system is rank deficient).
    pub observability_all: Observability,
}

impl Identifiability {
    /// Parameters that are determined alone.
    pub fn identified_names(&self) -> Vec<&str> {
        self.per_parameter
            .iter()
            .filter(|p| p.identifiable)
            .map(|p| p.name.as_str())
            .collect()
    }
}

/// Formats `Σ cⱼ·nameⱼ` with two decimals, e.g. `0.71·d2 − 0.71·d3`.
pub fn combination_text(terms: &[(String, f64)]) -> String {
    let mut s = String::new();
    for (i, (name, c)) in terms.iter().enumerate() {
        let mag = format!("{:.2}", c.abs());
        match (i, *c < 0.0) {
            (0, true) => s.push('−'),
            (0, false) => {}
            (_, true) => s.push_str(" − "),
            (_, false) => s.push_str(" + "),
        }
        if mag == "1.00" {
            s.push_str(name);
        } else {
            s.push_str(&format!("{mag}·{name}"));
        }
    }
    if s.is_empty() { "0".to_string() } else { s }
}

fn terms_of(names: &[String], v: impl Iterator<Item = f64>) -> Vec<(String, f64)> {
    names
        .iter()
        .zip(v)
        .filter(|(_, c)| c.abs() >= 0.005)
        .map(|(n, c)| (n.clone(), c))
        .collect()
}

/// Reduced row-echelon form of the rows of `basis` (each row a null vector)
/// with complete pivoting; rows are then normalised to unit length with a
/// positive pivot.
fn readable_basis(mut b: DMatrix<f64>) -> DMatrix<f64> {
    let (k, n) = b.shape();
    // Pivots below this are round-off of the rows' own scale.
    let tiny = 1e-9 * b.abs().max();
    // Complete pivoting: each row's pivot is the largest entry left, so a
    // row never reads as its tail alone (with the pivot rounded away in
    // the text) when the null space is not sparse.
    let mut used = vec![false; n];
    for row in 0..k {
        let mut best = (row, usize::MAX, 0.0);
        for r in row..k {
            for (c, &u) in used.iter().enumerate() {
                let x = b[(r, c)].abs();
                // Near-ties go to the earlier parameter: `0.71·d2 − 0.71·d3`
                // rather than its negative.
                if !u && x > best.2 * (1.0 + 1e-6) {
                    best = (r, c, x);
                }
            }
        }
        let (piv, col, val) = best;
        if col == usize::MAX || val <= tiny {
            break;
        }
        used[col] = true;
        b.swap_rows(row, piv);
        let p = b[(row, col)];
        for c in 0..n {
            b[(row, c)] /= p;
        }
        for r in 0..k {
            if r != row {
                let f = b[(r, col)];
                if f != 0.0 {
                    for c in 0..n {
                        b[(r, c)] -= f * b[(row, c)];
                    }
                }
            }
        }
    }
    for r in 0..k {
        let norm = b.row(r).norm();
        if norm > 0.0 {
            for c in 0..n {
                b[(r, c)] /= norm;
            }
        }
    }
    b
}

/// The determined directions among the parameters not determined alone:
/// the eigenvectors of the row-space projector restricted to them with
/// eigenvalue ≥ [`DETERMINED_ALONE`], in a readable basis. `v`: the right
/// singular vectors (solve's scaling), `s` the singular values, `r` the
/// rank, `sigma` one row's σ.
fn determined_combinations(
    v: &DMatrix<f64>,
    s: &[f64],
    r: usize,
    sigma: f64,
    names: &[String],
    per_parameter: &[ParameterReport],
) -> Vec<Combination> {
    let n = names.len();
    let others: Vec<usize> = (0..n).filter(|&j| !per_parameter[j].identifiable).collect();
    if r == 0 || others.is_empty() {
        return Vec::new();
    }
    let m = DMatrix::from_fn(others.len(), r, |i, k| v[(others[i], k)]);
    let eig = (&m * m.transpose()).symmetric_eigen();
    let kept: Vec<usize> = (0..others.len())
        .filter(|&i| eig.eigenvalues[i] >= DETERMINED_ALONE)
        .collect();
    if kept.is_empty() {
        return Vec::new();
    }
    let b = DMatrix::from_fn(kept.len(), others.len(), |row, i| {
        eig.eigenvectors[(i, kept[row])]
    });
    let b = readable_basis(b);
    (0..kept.len())
        .map(|row| {
            let mut coefficients = vec![0.0; n];
            for (i, &j) in others.iter().enumerate() {
                coefficients[j] = b[(row, i)];
            }
            // Var(cᵀz) = σ²·Σ_k (cᵀv_k / s_k)² over the kept directions.
            let var: f64 = (0..r)
                .map(|k| {
                    let dot: f64 = (0..n).map(|j| coefficients[j] * v[(j, k)]).sum();
                    (dot / s[k]).powi(2)
                })
                .sum();
            Combination::new(names, coefficients, 0.0, Some(sigma * var.sqrt()))
        })
        .collect()
}

/// Orthonormal rows spanning the rows of `b` (none for an empty `b`).
fn orthonormal_rows(b: &DMatrix<f64>) -> DMatrix<f64> {
    if b.nrows() == 0 {
        return DMatrix::zeros(0, b.ncols());
    }
    let svd = b.clone().svd(false, true);
    let Some(v_t) = svd.v_t else {
        return DMatrix::zeros(0, b.ncols());
    };
    let top = svd.singular_values.iter().fold(0.0f64, |m, &x| m.max(x));
    let kept: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] > 1e-9 * top)
        .collect();
    DMatrix::from_fn(kept.len(), b.ncols(), |r, c| v_t[(kept[r], c)])
}

/// Share of a direction that must leave the determined directions for it
/// to count as lost.
const LOST: f64 = 0.5;

/// What freeing more unknowns cost: the directions among the same
/// parameters that `fixed` determines and `free` does not — directions of
/// `free`'s null space whose part outside `fixed`'s is more than half
/// ([`LOST`], in squared norm) — as a readable basis in the null spaces'
/// units. Both must be judged with the same parameters (else
/// [`IdentifyError::OtherParameters`]) and the same given column scales (the
/// callers' typical errors: the null spaces are compared in them).
pub fn lost_directions(
    fixed: &Identifiability,
    free: &Identifiability,
) -> Result<Vec<Combination>, IdentifyError> {
    let n = free.parameters.len();
    if fixed.parameters != free.parameters {
        return Err(IdentifyError::OtherParameters);
    }
    let rows = |c: &[Combination]| DMatrix::from_fn(c.len(), n, |r, j| c[r].coefficients[j]);
    let (nf, nx) = (
        orthonormal_rows(&rows(&free.null_space)),
        orthonormal_rows(&rows(&fixed.null_space)),
    );
    if nf.nrows() == 0 {
        return Ok(Vec::new());
    }
    // The free null space with the fixed one projected out: its left
    // singular vectors u give the free null directions nfᵀ·u, whose part
    // outside the fixed null space is the singular value.
    let outside = &nf - (&nf * nx.transpose()) * &nx;
    let svd = outside.svd(true, false);
    let Some(u) = svd.u else {
        return Err(IdentifyError::SvdFailed);
    };
    let lost: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i].powi(2) > LOST)
        .collect();
    if lost.is_empty() {
        return Ok(Vec::new());
    }
    let directions =
        nf.transpose() * DMatrix::from_fn(u.nrows(), lost.len(), |r, k| u[(r, lost[k])]);
    Ok(unseen(directions.transpose(), &free.parameters))
}

/// The rows of `b` (directions no measurement fixes) as combinations, in
/// a readable basis.
fn unseen(b: DMatrix<f64>, names: &[String]) -> Vec<Combination> {
    let b = readable_basis(b);
    (0..b.nrows())
        .map(|row| Combination::new(names, b.row(row).iter().copied().collect(), 0.0, None))
        .collect()
}

/// The report for a folded system `[J | Δx]`. `sigma_row`: standard
/// deviation of one row (1 when rows were weighted by their σ); `None`
/// estimates it from the residual.
pub fn identifiability(
    factor: &TriangularFactor,
    names: &[String],
    rule: &RankRule,
    scaling: &ColumnScaling,
    sigma_row: Option<f64>,
) -> Result<Identifiability, IdentifyError> {
    let at = vec![0.0; factor.unknowns()];
    identifiability_at(factor, names, rule, scaling, sigma_row, &at)
}

/// [`identifiability`] of a system linearised at nominal + `at`
/// (parameter units: the estimate, for [`RankRule::Evidence`]).
pub fn identifiability_at(
    factor: &TriangularFactor,
    names: &[String],
    rule: &RankRule,
    scaling: &ColumnScaling,
    sigma_row: Option<f64>,
    at: &[f64],
) -> Result<Identifiability, IdentifyError> {
    let n = factor.unknowns();
    if names.len() != n {
        return Err(IdentifyError::NameCount {
            expected: n,
            got: names.len(),
        });
    }
    if let Some(s) = sigma_row
        && !(s.is_finite() && s > 0.0)
    {
        return Err(IdentifyError::BadSigma(s));
    }
    let sol = solve_at(factor, rule, scaling, at)?;
    let r = sol.rank;
    let dof = factor.rows().saturating_sub(r).max(1);
    let (sigma, estimated) = match sigma_row {
        Some(s) => (s, false),
        None => (sol.fit_residual / (dof as f64).sqrt(), true),
    };
    let s = &sol.singular_values;
    let v = &sol.v;
    let scale = &sol.scale;

    let identifiable = (0..r)
        .map(|k| {
            // Value of the combination = Σ (V_jk/scale_j)·ρ_j.
            let coefficients: Vec<f64> = (0..n).map(|j| v[(j, k)] / scale[j]).collect();
            Combination::new(names, coefficients, s[k], Some(sigma / s[k]))
        })
        .collect();

    let null_space = if r < n {
        // Null directions in parameter units (C·v_k); with given column
        // scales (typical errors) in those units, the metric in which the
        // directions were judged — in radians and metres a direction of
        // milliradians and tenths of millimetres would read as lengths only.
        let given = matches!(scaling, ColumnScaling::Given(_));
        let b = DMatrix::from_fn(n - r, n, |row, j| {
            v[(j, r + row)] * if given { 1.0 } else { scale[j] }
        });
        unseen(b, names)
    } else {
        Vec::new()
    };

    let per_parameter: Vec<ParameterReport> = (0..n)
        .map(|j| {
            let proj: f64 = (0..r).map(|k| v[(j, k)].powi(2)).sum();
            let var: f64 = (0..r).map(|k| (scale[j] * v[(j, k)] / s[k]).powi(2)).sum();
            ParameterReport {
                name: names[j].clone(),
                identifiability: proj,
                identifiable: proj >= DETERMINED_ALONE,
                std: sigma * var.sqrt(),
            }
        })
        .collect();

    let determined_combinations = determined_combinations(v, s, r, sigma, names, &per_parameter);
    // Unit-norm columns give an estimate's signal no meaning in the
    // Evidence rule's units: the indices take the rule's cut alone, over
    // the unit-norm spectrum in descending order.
    let unit = solve_at(factor, &rule.on_values(), &ColumnScaling::UnitNorm, at)?;
    let observability =
        Observability::from_singular_values(&unit.singular_values, unit.rank, factor.rows());
    let observability_all =
        Observability::from_singular_values(&unit.singular_values, n, factor.rows());
    Ok(Identifiability {
        parameters: names.to_vec(),
        singular_values: s.clone(),
        rank: r,
        rank_rule: rule.clone(),
        rows: factor.rows(),
        sigma_row: sigma,
        sigma_estimated: estimated,
        identifiable,
        null_space,
        determined_combinations,
        per_parameter,
        observability,
        observability_all,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The identifiability of rows `rows` (on parameters a, b, …; unit
    /// σ; N ≤ 4).
    fn judged<const N: usize>(rows: &[[f64; N]]) -> Identifiability {
        let k = rows.len();
        let mut block = vec![0.0; k * (N + 1)];
        for (i, r) in rows.iter().enumerate() {
            for c in 0..N {
                block[c * k + i] = r[c];
            }
        }
        let mut f = TriangularFactor::new(N);
        f.fold_columns(&mut block, k).unwrap();
        let names: Vec<String> = ["a", "b", "c", "d"][..N]
            .iter()
            .map(|n| n.to_string())
            .collect();
        identifiability(
            &f,
            &names,
            &RankRule::Relative(1e-6),
            &ColumnScaling::Given(vec![1.0; N]),
            Some(1.0),
        )
        .unwrap()
    }

    #[test]
    fn what_freeing_costs_is_the_free_null_space_outside_the_fixed_one() {
        // With the nuisance fixed every parameter is seen; freed, only
        // a − b and c are: a + b is lost.
        let fixed = judged(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let free = judged(&[[1.0, -1.0, 0.0], [0.0, 0.0, 1.0]]);
        let lost = lost_directions(&fixed, &free).unwrap();
        assert_eq!(lost.len(), 1);
        assert_eq!(lost[0].text, "0.71·a + 0.71·b");
        // A system that already could not see a + b loses nothing more.
        let blind = judged(&[[1.0, -1.0, 0.0], [0.0, 0.0, 2.0], [0.0, 0.0, 1.0]]);
        assert!(lost_directions(&blind, &free).unwrap().is_empty());
        // Nor does a system from itself; other parameters are refused.
        assert!(lost_directions(&fixed, &fixed).unwrap().is_empty());
        let mut other = free.clone();
        other.parameters[0] = "x".into();
        assert!(lost_directions(&fixed, &other).is_err());
    }

    #[test]
    fn what_freeing_costs_is_found_in_skewed_and_unnested_null_spaces() {
        // Four parameters. Fixed sees all but a − d; freed, it sees only
        // c: its null space (a, b, d) is given by skewed readable rows.
        // Lost: the part of span(a, b, d) outside a − d, i.e. b and
        // a + d — two directions, found whatever basis the rows are in.
        let fixed = judged(&[
            [1.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]);
        let free = judged(&[[0.0, 0.0, 1.0, 0.0]]);
        let lost = lost_directions(&fixed, &free).unwrap();
        assert_eq!(
            lost.len(),
            2,
            "{:?}",
            lost.iter().map(|c| &c.text).collect::<Vec<_>>()
        );
        // Each lost direction is in free's null space (no c) and
        // orthogonal to fixed's null direction (a − d)/√2.
        for c in &lost {
            let v = &c.coefficients;
            assert!(v[2].abs() < 1e-9, "{}", c.text);
            assert!((v[0] - v[3]).abs() < 1e-9, "{}", c.text);
        }
        // Not nested: fixed blind to 2a + b, free blind to a alone, of
        // which only 1/5 (squared) is outside 2a + b: not lost. Blind to
        // a and b freed, a − 2b is outside 2a + b wholly and is lost.
        let fixed = judged(&[
            [1.0, -2.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]);
        let only_a = judged(&[
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]);
        assert!(lost_directions(&fixed, &only_a).unwrap().is_empty());
        let a_and_b = judged(&[[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]);
        let lost = lost_directions(&fixed, &a_and_b).unwrap();
        assert_eq!(lost.len(), 1);
        assert_eq!(lost[0].text, "−0.45·a + 0.89·b");
    }
}
