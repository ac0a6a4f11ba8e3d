//! The cell as the frames show it: where a run frees each line's ruler
//! yaw and flat slope (the default), their values at the estimate, with
//! σ's that carry the identified parameters' uncertainty as well as the
//! frames' noise, and how much of each the data leave undetermined.

use serde::{Deserialize, Serialize};

use crate::identify::drift::DriftFit;
use crate::identify::relative::NOISE_RULE;
use crate::identify::relative::{Series, SeriesProblem};
use crate::identify::{
    ColumnScaling, IdentifyError, LinearSolution, RankRule, TriangularFactor, identifiability_at,
    lost_directions, solve_at,
};
use crate::robot::Component;

/// What a line's free drift is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellQuantity {
    /// The ruler's yaw on its plate, right hand about the plate's normal.
    RulerYaw,
    /// The flat's rise per unit of travel along the line's axis.
    FlatSlope,
}

impl CellQuantity {
    /// For people.
    pub fn describe(self) -> &'static str {
        match self {
            CellQuantity::RulerYaw => "ruler yaw",
            CellQuantity::FlatSlope => "flat slope",
        }
    }
}

/// A value with its uncertainty (µrad).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriftEstimate {
    /// The value (µrad).
    pub value_urad: f64,
    /// 1σ (µrad): the frames' noise, the identified parameters'
    /// uncertainty through the determined directions, and the directions
    /// the campaign does not determine at their typical errors (each
    /// parameter's prior 1σ, as the identification's column scales take
    /// them).
    pub sigma_urad: f64,
    /// The last part alone (µrad): how far the value moves, 1σ, with what
    /// the campaign does not determine.
    pub undetermined_urad: f64,
}

impl DriftEstimate {
    /// Whether the measurements determine it: what the campaign does not
    /// determine is at most the measured part of its σ.
    pub fn determined(&self) -> bool {
        2.0 * self.undetermined_urad.powi(2) <= self.sigma_urad.powi(2)
    }

    /// `value ± σ` for people, and, where it is not determined, the
    /// undetermined part as `(±u undetermined)`.
    pub fn texts(&self) -> (String, Option<String>) {
        let value = format!("{:.2} ± {:.2}", self.value_urad, self.sigma_urad);
        let undetermined =
            (!self.determined()).then(|| format!("(±{:.2} undetermined)", self.undetermined_urad));
        (value, undetermined)
    }
}

/// One line's ruler yaw or flat slope (one per series: a line whose
/// frames break into several series has several yaws).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LineDrift {
    /// The line.
    pub line: String,
    /// What it is.
    pub quantity: CellQuantity,
    /// Its value.
    pub estimate: DriftEstimate,
    /// Its value less the mean of its kind over the lines along the same
    /// axis of a plate laid the same way; `None` for a line alone. The
    /// common part is what a turn or tilt of the robot's base also makes
    /// (the rulers' common yaw is joint 1's offset φ1's, seen only through
    /// the turn of the image's axes: tens of µrad), the differences the
    /// frames measure directly.
    pub relative: Option<DriftEstimate>,
}

/// A drift as a physical quantity: the sign that turns the rows'
/// coefficient into it. The across row reads −ψ·along, so a ruler turned
/// by θ about the plate's normal n reads ψ = θ·((n × e_along)·e_across):
/// +θ on a line along plate x, −θ along plate y. The laser rows are the
/// head's height above the flat, which falls as the flat rises.
fn physical(fit: &DriftFit, along: Component) -> Option<(CellQuantity, f64)> {
    match (fit.component, along) {
        (Component::Z, _) => Some((CellQuantity::FlatSlope, -1.0)),
        (Component::Y, Component::X) => Some((CellQuantity::RulerYaw, 1.0)),
        (Component::X, Component::Y) => Some((CellQuantity::RulerYaw, -1.0)),
        _ => None,
    }
}

/// One series' drift as its physical quantity, in radians.
struct Entry<'a> {
    line: String,
    quantity: CellQuantity,
    /// The series, for its plate and axis.
    series: &'a Series,
    value: f64,
    noise_sd: f64,
    /// The graduations' part of its noise ([`DriftFit::mark_noise`]).
    mark_noise: Vec<f64>,
    columns: Vec<f64>,
}

impl Entry<'_> {
    /// Of one kind with `other`: the same quantity along the same axis of
    /// a plate laid the same way.
    fn kin(&self, other: &Entry<'_>) -> bool {
        self.quantity == other.quantity
            && self.series.along == other.series.along
            && (self.series.axes - other.series.axes).abs().max() < 1e-9
    }
}

/// `Σ wₖ·driftₖ` with its uncertainty through `sol` (rows of unit σ).
fn combined(terms: &[(f64, &Entry<'_>)], sol: &LinearSolution) -> DriftEstimate {
    let n = terms.first().map_or(0, |(_, e)| e.columns.len());
    let columns: Vec<f64> = (0..n)
        .map(|j| terms.iter().map(|(w, e)| w * e.columns[j]).sum())
        .collect();
    // The rows' noise is each drift's own; the graduations' is shared by
    // the drifts that read them, so it adds as one vector.
    let own2: f64 = terms.iter().map(|(w, e)| (w * e.noise_sd).powi(2)).sum();
    let k = terms
        .iter()
        .map(|(_, e)| e.mark_noise.len())
        .max()
        .unwrap_or(0);
    let marks2: f64 = (0..k)
        .map(|i| {
            (terms.iter())
                .map(|(w, e)| w * e.mark_noise.get(i).copied().unwrap_or(0.0))
                .sum::<f64>()
                .powi(2)
        })
        .sum();
    let noise2 = own2 + marks2;
    let undetermined = sol.unkept_norm(&columns);
    let sigma2 = noise2 + sol.kept_variance(&columns) + undetermined.powi(2);
    DriftEstimate {
        value_urad: 1e6 * terms.iter().map(|(w, e)| w * e.value).sum::<f64>(),
        sigma_urad: 1e6 * sigma2.sqrt(),
        undetermined_urad: 1e6 * undetermined,
    }
}

/// Every series' drift at `estimate` as its line's yaw or slope (`lines`
/// naming each series), σ's through the directions `rule` keeps in
/// `factor`, the problem's factor there; and the lines whose drift was
/// left out (graduations the frames do not determine read like it).
pub(super) fn at_estimate(
    (problem, factor): (&SeriesProblem<'_>, &TriangularFactor),
    (rule, scaling): (&RankRule, &ColumnScaling),
    estimate: &[f64],
    lines: &[String],
) -> Result<(Vec<LineDrift>, Vec<String>), IdentifyError> {
    let sol = solve_at(factor, rule, scaling, estimate)?;
    let (fits, left_out) = problem.drifts_and_left_out(estimate)?;
    let mut names: Vec<String> = (left_out.iter())
        .filter_map(|&i| lines.get(i).cloned())
        .collect();
    names.dedup();
    Ok((line_drifts(&fits, (problem.series, lines), &sol), names))
}

/// What freeing the lines' yaws and slopes costs `problem` at
/// `estimate`: the directions its series determine at the noise
/// ([`NOISE_RULE`], the same for both) with the drifts fixed and not with
/// them free (`factor`, the problem's factor there), in words; `names`
/// the unknowns', `scaling` their columns'. Empty where no drift is free.
pub(super) fn cost(
    (problem, factor): (&SeriesProblem<'_>, &TriangularFactor),
    (names, scaling): (&[String], &ColumnScaling),
    estimate: &[f64],
) -> Result<Vec<String>, IdentifyError> {
    if problem.series.iter().all(|s| s.trends.is_empty()) {
        return Ok(Vec::new());
    }
    let fixed: Vec<Series> = (problem.series.iter())
        .map(|s| Series {
            trends: Vec::new(),
            ..s.clone()
        })
        .collect();
    let fixed = SeriesProblem {
        model: problem.model.clone(),
        series: &fixed,
    };
    let judge = |f: &TriangularFactor| {
        identifiability_at(f, names, &NOISE_RULE, scaling, Some(1.0), estimate)
    };
    let lost = lost_directions(&judge(&fixed.factor(estimate)?)?, &judge(factor)?)?;
    Ok(lost.into_iter().map(|c| c.text).collect())
}

/// Every series' drift as its line's yaw or slope: `fits` at the
/// estimate, `lines` naming each series, `sol` the solution at the
/// estimate whose kept directions carry the parameters' uncertainty.
fn line_drifts(
    fits: &[DriftFit],
    (series, lines): (&[Series], &[String]),
    sol: &LinearSolution,
) -> Vec<LineDrift> {
    let entries: Vec<Entry<'_>> = fits
        .iter()
        .filter_map(|f| {
            let s = series.get(f.series)?;
            let (quantity, sign) = physical(f, s.along)?;
            Some(Entry {
                line: lines.get(f.series).cloned().unwrap_or_default(),
                quantity,
                series: s,
                value: sign * f.value,
                noise_sd: f.noise_sd,
                mark_noise: f.mark_noise.iter().map(|c| sign * c).collect(),
                columns: f.columns.iter().map(|c| sign * c).collect(),
            })
        })
        .collect();
    (entries.iter().enumerate())
        .map(|(i, e)| {
            let kind: Vec<(usize, &Entry<'_>)> = (entries.iter().enumerate())
                .filter(|(_, k)| e.kin(k))
                .collect();
            let n = kind.len() as f64;
            // Its own weight 1 − 1/n, the others' −1/n.
            let relative: Vec<(f64, &Entry<'_>)> = (kind.iter())
                .map(|&(k, x)| (if k == i { 1.0 } else { 0.0 } - 1.0 / n, x))
                .collect();
            LineDrift {
                line: e.line.clone(),
                quantity: e.quantity,
                estimate: combined(&[(1.0, e)], sol),
                relative: (kind.len() > 1).then(|| combined(&relative, sol)),
            }
        })
        .collect()
}

/// What the run says of lines whose drift it left out, if any.
pub fn left_out_text(lines: &[String]) -> Option<String> {
    (!lines.is_empty()).then(|| {
        format!(
            "not reported for {}: combinations of the graduations that the frames do not determine read like its ruler yaw or flat slope",
            lines.join(", ")
        )
    })
}

/// The summary's lines on the cell: each line's yaw and slope, alone and
/// less the mean of its plate's lines along its axis, with σ's that say
/// how much of them is what the campaign does not determine.
pub fn cell_text(drifts: &[LineDrift], left_out: &[String]) -> String {
    let mut t = left_out_text(left_out)
        .map(|w| format!("cell: {w}\n"))
        .unwrap_or_default();
    if drifts.is_empty() {
        return t;
    }
    t.push_str(
        "cell, µrad ± 1σ (ruler yaw: right hand about the plate's normal; flat slope: rise along the line's axis; relative: less the mean of its plate's lines along its axis; undetermined: the part of σ from what the campaign does not determine, at the parameters' typical errors):\n",
    );
    let part = |e: &DriftEstimate| match e.texts() {
        (value, Some(undetermined)) => format!("{value} {undetermined}"),
        (value, None) => value,
    };
    for d in drifts {
        let relative =
            (d.relative.as_ref()).map_or(String::new(), |r| format!(", relative {}", part(r)));
        t.push_str(&format!(
            "  {} {} {}{relative}\n",
            d.line,
            d.quantity.describe(),
            part(&d.estimate)
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, Matrix3};

    use super::*;

    /// A series of no frames: only its plate and axis matter here.
    fn series(along: Component, axes: Matrix3<f64>, trend: Component) -> Series {
        Series {
            frames: Vec::new(),
            axes,
            trends: vec![trend],
            along,
            focus_q_rad: None,
        }
    }

    fn fit(series: usize, component: Component, value: f64, columns: [f64; 2]) -> DriftFit {
        DriftFit {
            series,
            component,
            value,
            columns: columns.to_vec(),
            noise_sd: 1e-7 * (1.0 + series as f64),
            mark_noise: Vec::new(),
        }
    }

    #[test]
    fn signs_kinds_and_sigmas_follow_the_geometry_and_the_kept_directions() {
        // Two unknowns: the first determined with singular value 2 (σ 1/2
        // in its unit; column scale 1), the second not at all (typical
        // error 1e-3).
        let sol = LinearSolution {
            delta: vec![0.0; 2],
            singular_values: vec![2.0, 0.0],
            rank: 1,
            v: DMatrix::identity(2, 2),
            scale: vec![1.0, 1e-3],
            coefficients: vec![0.0; 2],
            fit_residual: 0.0,
            rhs_norm: 0.0,
            rows: 10,
        };
        let level = Matrix3::identity();
        let tilted = crate::robot::frame::rot_x(0.3);
        let all = [
            series(Component::X, level, Component::Y),
            series(Component::X, level, Component::Y),
            series(Component::Y, level, Component::X),
            series(Component::X, tilted, Component::Y),
            series(Component::X, level, Component::Z),
        ];
        let lines: Vec<String> = ["a", "b", "c", "d", "a"].map(String::from).to_vec();
        let fits = [
            fit(0, Component::Y, 100e-6, [1e-6, 0.0]),
            fit(1, Component::Y, 40e-6, [3e-6, 2e-3]),
            fit(2, Component::X, 70e-6, [0.0, 0.0]),
            fit(3, Component::Y, 5e-6, [0.0, 0.0]),
            fit(4, Component::Z, 30e-6, [0.0, 1e-3]),
        ];
        let out = line_drifts(&fits, (&all, &lines), &sol);
        assert_eq!(out.len(), 5);
        let urad = 1e6;
        // Yaw is +ψ along plate x, −ψ along plate y; the slope is −the
        // height's drift (the head's height above a rising flat falls).
        let quantities = [
            CellQuantity::RulerYaw,
            CellQuantity::RulerYaw,
            CellQuantity::RulerYaw,
            CellQuantity::RulerYaw,
            CellQuantity::FlatSlope,
        ];
        let values = [100.0, 40.0, -70.0, 5.0, -30.0];
        for (k, d) in out.iter().enumerate() {
            assert_eq!(
                (d.line.as_str(), d.quantity),
                (lines[k].as_str(), quantities[k])
            );
            assert!((d.estimate.value_urad - values[k]).abs() < 1e-9, "{k}");
        }
        // σ² = noise² + (c₁/2)² + (1e-3·c₂)², the last part undetermined.
        let sigma = |noise: f64, c: [f64; 2]| {
            urad * (noise * noise + (c[0] / 2.0).powi(2) + (1e-3 * c[1]).powi(2)).sqrt()
        };
        let a = &out[0].estimate;
        assert!((a.sigma_urad - sigma(1e-7, [1e-6, 0.0])).abs() < 1e-12);
        assert!(a.undetermined_urad.abs() < 1e-12 && a.determined());
        let b = &out[1].estimate;
        assert!((b.sigma_urad - sigma(2e-7, [3e-6, 2e-3])).abs() < 1e-12);
        assert!((b.undetermined_urad - urad * 2e-6).abs() < 1e-12);
        assert!(!b.determined(), "{b:?}");
        // Only a and b are kin (level plate, along x): each less their
        // mean, weights ±1/2, noises independent.
        let rel = out[0].relative.unwrap();
        assert!((rel.value_urad - 30.0).abs() < 1e-9);
        let half = [0.5 * (1e-6 - 3e-6), 0.5 * (0.0 - 2e-3)];
        let noise = 0.5 * (1e-7f64.powi(2) + 2e-7f64.powi(2)).sqrt();
        assert!((rel.sigma_urad - sigma(noise, half)).abs() < 1e-12);
        assert!((out[1].relative.unwrap().value_urad + 30.0).abs() < 1e-9);
        // Alone on its axis, its plate or its kind: no relative value.
        for d in &out[2..] {
            assert!(d.relative.is_none(), "{}", d.line);
        }
        // Undetermined slope: 1e-3 per unit times its typical error.
        assert!((out[4].estimate.undetermined_urad - 1.0).abs() < 1e-12);
    }
}
