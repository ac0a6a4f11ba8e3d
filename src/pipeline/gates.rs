//! The run's quality gates: the checks a calibration must pass before
//! `calibrated_robot.toml` is written. Each gate that can tell its input
//! or its output is wrong says so with the figure it found and the one it
//! needed; the verdict lists them all, failed ones first.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF as _};

use super::fusion::Fused;
use super::identification::{Evaluation, Identification};
use super::summary::{LineLogCheck, LogVerdict};
use crate::campaign::Campaign;
use crate::identify::relative::ChiSquare;
use crate::robot::Component;

/// Probability outside the χ² band on either side (the band holds 99.8 %
/// of the runs whose rows' σ are right and whose model fits).
pub const CHI2_TAIL: f64 = 0.001;

/// Least share of each line's steps that must be used, by default.
pub const MIN_KEPT_FRACTION: f64 = 0.8;

/// Settings of the gates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GateOptions {
    /// Least rank; `None`: what `observe` predicts for the campaign's
    /// logged poses, minus one.
    pub min_rank: Option<usize>,
    /// Least share of each line's steps used (0..1).
    pub min_kept_fraction: f64,
}

impl Default for GateOptions {
    fn default() -> Self {
        GateOptions {
            min_rank: None,
            min_kept_fraction: MIN_KEPT_FRACTION,
        }
    }
}

/// One gate's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gate {
    /// Short name (`controller log`, `convergence`, `steps kept`, `camera
    /// rows`, `rank`, `chi2`, `errors after`).
    pub name: String,
    /// Whether it passed.
    pub passed: bool,
    /// What was found, in words with its figure.
    pub found: String,
    /// What passing needs.
    pub required: String,
}

/// Every gate, and whether all passed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// True when every gate passed.
    pub passed: bool,
    /// The gates, in the order they are checked.
    pub gates: Vec<Gate>,
}

impl Verdict {
    /// The failed gates.
    pub fn failed(&self) -> impl Iterator<Item = &Gate> {
        self.gates.iter().filter(|g| !g.passed)
    }

    /// One line per failed gate: `name: found (required)`.
    pub fn failed_lines(&self) -> Vec<String> {
        self.failed()
            .map(|g| format!("{}: {} (required: {})", g.name, g.found, g.required))
            .collect()
    }
}

/// The χ² band `[lo, hi]` per degree of freedom for `dof` (each tail
/// [`CHI2_TAIL`]); `None` for no degrees of freedom.
pub fn chi2_band(dof: usize) -> Option<[f64; 2]> {
    let d = ChiSquared::new(dof as f64).ok()?;
    let n = dof as f64;
    Some([
        d.inverse_cdf(CHI2_TAIL) / n,
        d.inverse_cdf(1.0 - CHI2_TAIL) / n,
    ])
}

/// What the gates look at.
pub(super) struct GateInputs<'a> {
    pub campaign: &'a Campaign,
    pub fused: &'a Fused,
    pub identification: &'a Identification,
    pub evaluation: &'a Evaluation,
    pub log_checks: &'a [LineLogCheck],
    /// The rank `observe` predicts for the logged poses, or why it could
    /// not be predicted.
    pub predicted_rank: Result<usize, String>,
}

fn gate(name: &str, passed: bool, found: String, required: impl Into<String>) -> Gate {
    Gate {
        name: name.into(),
        passed,
        found,
        required: required.into(),
    }
}

/// Checks every gate.
pub(super) fn check(i: &GateInputs<'_>, options: &GateOptions) -> Verdict {
    let id = &i.identification.identified;
    let gates = vec![
        log_gate(i.log_checks),
        gate(
            "convergence",
            id.iteration.termination.converged(),
            format!(
                "{} after {} iteration{}",
                id.iteration.termination.describe(),
                id.iteration.iterations.len(),
                if id.iteration.iterations.len() == 1 {
                    ""
                } else {
                    "s"
                }
            ),
            "the iteration converged",
        ),
        kept_gate(i.campaign, i.fused, options.min_kept_fraction),
        camera_gate(i.fused),
        rank_gate(id.identifiability.rank, &i.predicted_rank, options.min_rank),
        chi2_gate(&i.evaluation.chi_square, id.identifiability.rank),
        // With each line's drift free the steps keep the drift the model
        // does not carry: compare the frames' residuals, drift removed.
        match (
            i.evaluation.rms_before_frames_um,
            i.evaluation.rms_after_frames_um,
        ) {
            (Some(b), Some(a)) => after_gate(
                b,
                a,
                noise_allowance(i.evaluation),
                " (frames, each line's offsets and drift removed)",
            ),
            _ => after_gate(
                i.evaluation.rms_before_um,
                i.evaluation.rms_after_um,
                noise_allowance(i.evaluation),
                "",
            ),
        },
    ];
    Verdict {
        passed: gates.iter().all(|g| g.passed),
        gates,
    }
}

pub(super) fn log_gate(checks: &[LineLogCheck]) -> Gate {
    let bad: Vec<String> = checks
        .iter()
        .filter_map(|c| match &c.verdict {
            LogVerdict::Checked(l) if l.consistent => None,
            v => Some(format!("{}: {v}", c.line)),
        })
        .collect();
    let worst = checks
        .iter()
        .filter_map(|c| match &c.verdict {
            LogVerdict::Checked(l) => Some((l.max_position_mm, l.max_rotation_deg)),
            LogVerdict::NotChecked { .. } => None,
        })
        .fold((0.0_f64, 0.0_f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    let found = if bad.is_empty() {
        format!(
            "{} of {} lines agree, worst {:.1e} mm / {:.1e}°",
            checks.len(),
            checks.len(),
            worst.0,
            worst.1
        )
    } else {
        format!(
            "{} of {} lines do not: {}",
            bad.len(),
            checks.len(),
            bad.join("; ")
        )
    };
    gate(
        "controller log",
        bad.is_empty() && !checks.is_empty(),
        found,
        "every line's logged TCP pose agrees with the model's forward kinematics of its axis values",
    )
}

pub(super) fn kept_gate(campaign: &Campaign, fused: &Fused, min: f64) -> Gate {
    let mut short = Vec::new();
    let mut least: Option<(String, usize, usize)> = None;
    for l in &campaign.lines {
        let name = &l.spec.name;
        let steps: Vec<_> = fused.steps.iter().filter(|s| &s.line == name).collect();
        // Kept: every component used (the lasers alone do not keep a
        // step whose frame failed).
        let used = steps
            .iter()
            .filter(|s| s.error_um.iter().all(Option::is_some))
            .count();
        let total = steps.len();
        let share = if total == 0 {
            0.0
        } else {
            used as f64 / total as f64
        };
        if least
            .as_ref()
            .is_none_or(|(_, u, t)| share < *u as f64 / (*t).max(1) as f64)
        {
            least = Some((name.clone(), used, total));
        }
        if share < min {
            short.push(format!("{name} {used} of {total}"));
        }
    }
    let found = match (&least, short.is_empty()) {
        (Some((n, u, t)), true) => format!("least: {n} kept {u} of {t} steps"),
        (_, false) => format!("too few steps kept: {}", short.join(", ")),
        (None, true) => "no lines".into(),
    };
    gate(
        "steps kept",
        short.is_empty() && least.is_some(),
        found,
        format!("each line keeps at least {:.0} % of its steps", 100.0 * min),
    )
}

pub(super) fn camera_gate(fused: &Fused) -> Gate {
    let camera = fused
        .series
        .iter()
        .flat_map(|s| &s.frames)
        .flat_map(|f| &f.rows)
        .filter(|r| r.component != Component::Z)
        .count();
    gate(
        "camera rows",
        camera > 0,
        format!("{camera} rows from the frames"),
        "rows from the camera frames (x, y), not the lasers alone",
    )
}

fn rank_gate(rank: usize, predicted: &Result<usize, String>, min: Option<usize>) -> Gate {
    let (need, why) = match (min, predicted) {
        (Some(m), _) => (Some(m), format!("rank ≥ {m} (--min-rank)")),
        (None, Ok(p)) => (
            Some(p.saturating_sub(1)),
            format!(
                "rank ≥ {} (observe predicts {p} for these poses; one less allowed)",
                p.saturating_sub(1)
            ),
        ),
        (None, Err(e)) => (
            None,
            format!("a predicted rank (observe could not predict one: {e}; give --min-rank)"),
        ),
    };
    gate(
        "rank",
        need.is_some_and(|n| rank >= n),
        format!("rank {rank}"),
        why,
    )
}

pub(super) fn chi2_gate(c: &ChiSquare, rank: usize) -> Gate {
    let dof = c.rows.saturating_sub(c.eliminated + rank);
    let required = "χ²/ν inside its 99.8 % band (the frames' σ right and the model fitting)";
    match chi2_band(dof) {
        Some([lo, hi]) => {
            let per = c.chi2 / dof as f64;
            gate(
                "chi2",
                per.is_finite() && per >= lo && per <= hi,
                format!(
                    "χ²/ν = {per:.3} over ν = {dof} (band {lo:.3} … {hi:.3}; x / y / z rows {})",
                    per_component(c)
                ),
                required,
            )
        }
        None => gate(
            "chi2",
            false,
            format!(
                "no degrees of freedom ({} rows, {} per-line unknowns, rank {rank})",
                c.rows, c.eliminated
            ),
            required,
        ),
    }
}

/// χ² per row of x, y, z after their eliminated unknowns (the rank is not
/// split among them).
fn per_component(c: &ChiSquare) -> String {
    (0..3)
        .map(|k| {
            let n = c.rows_xyz[k].saturating_sub(c.eliminated_xyz[k]);
            if n == 0 {
                "—".to_string()
            } else {
                format!("{:.2}", c.chi2_xyz[k] / n as f64)
            }
        })
        .collect::<Vec<_>>()
        .join(" / ")
}

/// Per axis, how much the mean square may grow by noise alone (µm²): three
/// standard deviations of the mean square of `n` rows of pure noise,
/// `3·√(2/n)·σ̄²`. An axis already at the noise can come out a little worse
/// after a fit that improves the others; more than this is the model
/// making it worse. `None` for an axis without rows.
fn noise_allowance(e: &Evaluation) -> [Option<f64>; 3] {
    std::array::from_fn(|k| allowance_um2(e.noise_rows[k], e.noise_ms_um2[k]))
}

/// `3·√(2/n)·σ̄²` for `rows` rows of mean square σ `ms_um2` (µm²); `None`
/// without rows.
pub(super) fn allowance_um2(rows: usize, ms_um2: f64) -> Option<f64> {
    (rows > 0).then(|| 3.0 * (2.0 / rows as f64).sqrt() * ms_um2)
}

/// "Errors after": per axis with rows (`allowance_um2` not `None`), the
/// mean square after at most the one before plus the allowance.
pub(super) fn after_gate(
    before: [f64; 3],
    after: [f64; 3],
    allowance_um2: [Option<f64>; 3],
    what: &str,
) -> Gate {
    let worse: Vec<String> = (0..3)
        .filter(|&k| allowance_um2[k].is_some_and(|a| after[k].powi(2) > before[k].powi(2) + a))
        .map(|k| {
            format!(
                "{} {:.3} → {:.3} µm",
                ["x", "y", "z"][k],
                before[k],
                after[k]
            )
        })
        .collect();
    let figure = |v: &[f64; 3]| {
        (0..3)
            .map(|k| match allowance_um2[k] {
                Some(_) => format!("{:.3}", v[k]),
                None => "—".into(),
            })
            .collect::<Vec<_>>()
            .join(" / ")
    };
    gate(
        "errors after",
        worse.is_empty() && allowance_um2.iter().any(Option::is_some),
        if worse.is_empty() {
            format!(
                "RMS x/y/z {} → {} µm{what}",
                figure(&before),
                figure(&after)
            )
        } else {
            format!("worse after calibration{what}: {}", worse.join(", "))
        },
        "the relative errors' RMS after calibration not worse than before on any axis (beyond what noise alone does: mean square + 3·√(2/n)·σ̄²)",
    )
}

/// The gates of a run: the rank `observe` predicts for the campaign's
/// logged poses (unless `--min-rank` is given), then every gate.
pub(super) fn judge_run(
    campaign: &Campaign,
    (fused, identification, evaluation): (&Fused, &Identification, &Evaluation),
    log_checks: &[LineLogCheck],
    options: &super::RunOptions,
) -> Verdict {
    let predicted_rank = match options.gates.min_rank {
        Some(m) => Ok(m + 1),
        None => {
            let o = crate::design::ObserveOptions {
                // The rule's uncertified graduations are unknowns in the
                // prediction as in the run (placed on the campaign's rule).
                graduation_sigma_um: campaign.ruler.graduation_sigma_um,
                rows: crate::design::Rows::All,
                free_trends: options.free_trends,
                trends: options.trends.clone(),
                laser_sigma_um: Vec::new(),
                head: options.head.clone(),
                hold_robot: options.hold_robot,
                axis_rad: [0.0; 2],
            };
            crate::design::judge::predicted_rank(campaign, &o).map_err(|e| e.to_string())
        }
    };
    check(
        &GateInputs {
            campaign,
            fused,
            identification,
            evaluation,
            log_checks,
            predicted_rank,
        },
        &options.gates,
    )
}

/// The verdict as text for people: a first line, then every gate.
pub fn verdict_text(v: &Verdict) -> String {
    let failed = v.failed().count();
    let mut t = if v.passed {
        format!("VERDICT: PASSED — all {} gates\n", v.gates.len())
    } else {
        format!(
            "VERDICT: FAILED — {failed} of {} gates failed; no calibrated robot written\n",
            v.gates.len()
        )
    };
    for g in v.failed().chain(v.gates.iter().filter(|g| g.passed)) {
        t.push_str(&format!(
            "  [{}] {}: {}\n",
            if g.passed { "pass" } else { "FAIL" },
            g.name,
            g.found
        ));
        if !g.passed {
            t.push_str(&format!("         required: {}\n", g.required));
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_matches_published_quantiles() {
        // χ² quantiles from the NIST/SEMATECH e-Handbook's table (upper
        // and lower critical values), divided by ν.
        for (dof, lo, hi) in [(10, 1.479, 29.588), (100, 61.918, 149.449)] {
            let [l, h] = chi2_band(dof).unwrap();
            let n = dof as f64;
            assert!((l * n - lo).abs() < 2e-3, "{dof}: {}", l * n);
            assert!((h * n - hi).abs() < 2e-3, "{dof}: {}", h * n);
        }
        assert!(chi2_band(0).is_none());
    }
}
