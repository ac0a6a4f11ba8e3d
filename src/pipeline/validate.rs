//! Validation of a calibration on a campaign it was not identified from
//! (or on lines held out of the identification): measure the frames, fuse
//! them with the controller's (nominal) model — the commanded poses, so a
//! calibrated model's small orientation change cannot refuse a step — and
//! predict every measured move with the nominal and the calibrated model.
//!
//! ISO 9283 (1998, §7.3) figures per line, the line's steps taken as the
//! repeated cycles of its one commanded distance (the same move, at
//! neighbouring places): for the steps' distance errors `e_j = D_j − D_c,j`
//! (attained = measured move, commanded = the model's move), per axis x,
//! y, z and for the distance `|D|`, distance accuracy `AD = mean e_j` and
//! distance repeatability `RD = 3·s(e_j)` (sample standard deviation).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::gates::{self, Gate, Verdict};
use super::{RunError, RunOptions, fusion, identification, measure, summary};
use crate::campaign::Campaign;
use crate::identify::relative::{HeadModel, SeriesProblem};
use crate::io::folder::OutputFolder;
use crate::io::write_atomic;
use crate::robot::{ParamSet, Robot};
use crate::stats::rms3;

/// What `validate` writes into its folder.
pub const VALIDATION_ENTRIES: &[&str] = &["validation.json", "frames.csv", "steps.csv", "report"];

/// ISO 9283 distance figures of one set of steps for one model (µm): x,
/// y, z and the distance `|D|`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DistanceFigures {
    /// Distance accuracy `AD` x, y, z, |D| (µm).
    pub ad_um: [f64; 4],
    /// Distance repeatability `RD = 3·s` x, y, z, |D| (µm).
    pub rd_um: [f64; 4],
}

impl DistanceFigures {
    /// `‖(AD_x, AD_y, AD_z)‖` (µm).
    pub fn ad_norm_um(&self) -> f64 {
        norm3(&self.ad_um)
    }

    /// `‖(RD_x, RD_y, RD_z)‖` (µm).
    pub fn rd_norm_um(&self) -> f64 {
        norm3(&self.rd_um)
    }
}

fn norm3(v: &[f64; 4]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// One line's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineValidation {
    /// Line name.
    pub line: String,
    /// Steps with x, y and z measured.
    pub steps: usize,
    /// Predicted by the nominal model.
    pub nominal: DistanceFigures,
    /// Predicted by the calibrated model.
    pub calibrated: DistanceFigures,
}

/// A figure for both models.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelPair {
    /// With the nominal model.
    pub nominal: f64,
    /// With the calibrated model.
    pub calibrated: f64,
}

/// With each line's ruler yaw and flat slope free (the run's default): how
/// well each model fits the frames, each line's offsets, yaw and slope
/// removed. The steps' errors keep the held-out line's own yaw and slope,
/// which no robot model carries, so the gate judges these.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameFit {
    /// Rows per axis x, y, z.
    pub rows: [usize; 3],
    /// RMS of the nominal model's residuals x, y, z (µm).
    pub nominal_um: [f64; 3],
    /// RMS of the calibrated model's residuals x, y, z (µm).
    pub calibrated_um: [f64; 3],
    /// RMS of the rows' σ x, y, z (µm): the measurement noise.
    pub noise_um: [f64; 3],
}

/// One step's errors, measured − predicted, x, y, z, |D| (µm).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidatedStep {
    /// Line name.
    pub line: String,
    /// Step number k (frames k → k+1).
    pub step: usize,
    /// Against the nominal model (µm).
    pub nominal_um: [f64; 4],
    /// Against the calibrated model (µm).
    pub calibrated_um: [f64; 4],
}

/// Everything `validation.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// The campaign's manifest.
    pub manifest: String,
    /// The lines validated.
    pub lines: Vec<LineValidation>,
    /// Steps validated (x, y and z measured).
    pub steps: usize,
    /// `AD` over all steps: the step-weighted RMS of the lines'
    /// `‖(AD_x, AD_y, AD_z)‖` (µm).
    pub distance_accuracy_um: ModelPair,
    /// `RD` over all steps: the step-weighted RMS of the lines'
    /// `‖(RD_x, RD_y, RD_z)‖` (µm).
    pub distance_repeatability_um: ModelPair,
    /// RMS of measured − predicted per step x, y, z (µm).
    pub rms_nominal_um: [f64; 3],
    /// The same with the calibrated model (µm).
    pub rms_calibrated_um: [f64; 3],
    /// RMS of the steps' own σ x, y, z (µm): the measurement noise.
    pub noise_um: [f64; 3],
    /// The frames' fit, with each line's yaw and slope free (`None` with
    /// them fixed: the steps' figures are then the fit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<FrameFit>,
    /// Per step.
    pub per_step: Vec<ValidatedStep>,
    /// The gates.
    pub verdict: Verdict,
}

/// Why validation could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// A line asked for is not in the campaign.
    #[error("{manifest}: no line `{line}` (lines: {known})")]
    NoSuchLine {
        /// The manifest.
        manifest: PathBuf,
        /// The line asked for.
        line: String,
        /// The campaign's lines.
        known: String,
    },
    /// The calibrated robot does not fit the campaign's robot.
    #[error("{0}")]
    Robot(String),
    /// The run's machinery failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

/// The campaign restricted to `lines` (all when empty).
fn restricted(c: &Campaign, lines: &[String]) -> Result<Campaign, ValidateError> {
    let mut c = c.clone();
    if lines.is_empty() {
        return Ok(c);
    }
    let known: Vec<String> = c.lines.iter().map(|l| l.spec.name.clone()).collect();
    for l in lines {
        if !known.contains(l) {
            return Err(ValidateError::NoSuchLine {
                manifest: c.path.clone(),
                line: l.clone(),
                known: known.join(", "),
            });
        }
    }
    c.lines.retain(|l| lines.contains(&l.spec.name));
    Ok(c)
}

/// ISO 9283 figures of the errors `e` (rows x, y, z, |D|).
fn figures(e: &[[f64; 4]]) -> DistanceFigures {
    let n = e.len() as f64;
    let mut f = DistanceFigures::default();
    if e.is_empty() {
        return f;
    }
    for k in 0..4 {
        let mean = e.iter().map(|r| r[k]).sum::<f64>() / n;
        let var = if e.len() > 1 {
            e.iter().map(|r| (r[k] - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        f.ad_um[k] = mean;
        f.rd_um[k] = 3.0 * var.sqrt();
    }
    f
}

/// Measures `campaign` (its `lines`, all when empty) into `out` and
/// predicts it with the nominal and the `calibrated` model.
pub fn validate(
    campaign: &Campaign,
    calibrated: &Robot,
    lines: &[String],
    out: &Path,
    options: &RunOptions,
) -> Result<Validation, ValidateError> {
    if calibrated.dof() != campaign.robot.dof() {
        return Err(ValidateError::Robot(format!(
            "the calibrated robot has {} axes, the campaign's {}",
            calibrated.dof(),
            campaign.robot.dof()
        )));
    }
    let c = restricted(campaign, lines)?;
    let folder = OutputFolder::claim(
        out,
        (VALIDATION_ENTRIES, super::NESTED_OUTPUTS),
        &c.inputs(),
    )
    .map_err(RunError::from)?;
    let dir = folder.staging();
    crate::io::create_dir_all(dir).map_err(RunError::from)?;
    let measured = measure::measure_lines(&c, dir, options).map_err(RunError::from)?;
    let magnification = measure::magnification(&c, &measured);
    let fused = fusion::fuse_lines(
        &c,
        &measured,
        &magnification,
        (options.free_trends, false),
        &options.trends,
    );
    super::outputs::write_measurements(dir, &measured.frames, &fused.steps)
        .map_err(RunError::from)?;
    let v = predict(&c, calibrated, &fused, options)?;
    let json = serde_json::to_string_pretty(&v).map_err(|e| {
        RunError::from(crate::io::WriteError {
            path: dir.join("validation.json"),
            source: std::io::Error::other(e),
        })
    })?;
    write_atomic(&dir.join("validation.json"), json.as_bytes()).map_err(RunError::from)?;
    crate::report::validation::write_validation_report(&c, &v, dir).map_err(RunError::from)?;
    folder.commit().map_err(RunError::from)?;
    Ok(v)
}

/// Per used step with x, y and z: measured − predicted by each model (x,
/// y, z, |D|, µm), and the steps' σ² (µm²).
fn step_errors(
    fused: &fusion::Fused,
    after: &[[Option<f64>; 3]],
) -> (Vec<ValidatedStep>, Vec<[f64; 3]>) {
    let used: Vec<_> = fused.steps.iter().filter(|s| s.used()).collect();
    let mut per_step = Vec::new();
    let mut noise = Vec::new();
    for (s, a) in used.iter().zip(after) {
        let (Some(m), Some(b), Some(cal)) = (
            s.measured_um.iter().copied().collect::<Option<Vec<f64>>>(),
            s.error_um.iter().copied().collect::<Option<Vec<f64>>>(),
            a.iter().copied().collect::<Option<Vec<f64>>>(),
        ) else {
            continue;
        };
        // |D| attained − |D| commanded for each model's commanded move.
        let norm = |v: &[f64]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let pred_nom: Vec<f64> = (0..3).map(|k| m[k] - b[k]).collect();
        let pred_cal: Vec<f64> = (0..3).map(|k| m[k] - cal[k]).collect();
        per_step.push(ValidatedStep {
            line: s.line.clone(),
            step: s.step,
            nominal_um: [b[0], b[1], b[2], norm(&m) - norm(&pred_nom)],
            calibrated_um: [cal[0], cal[1], cal[2], norm(&m) - norm(&pred_cal)],
        });
        noise.push(s.sigma_um.map(|x| x.unwrap_or(f64::NAN).powi(2)));
    }
    (per_step, noise)
}

/// Each step's residuals with the calibrated robot (µm), on the manifest's
/// head and its optical axis' tilt.
fn after_um(
    c: &Campaign,
    calibrated: &Robot,
    (set, points): (&ParamSet, &[nalgebra::Vector3<f64>]),
    fused: &fusion::Fused,
) -> Result<Vec<[Option<f64>; 3]>, RunError> {
    let tilt = c.manifest.head.optical_axis_rad();
    Ok(identification::residuals_um(
        calibrated,
        set,
        (points, tilt),
        &fused.relative,
    )?)
}

/// The predictions, the ISO 9283 figures and the gates.
fn predict(
    c: &Campaign,
    calibrated: &Robot,
    fused: &fusion::Fused,
    options: &RunOptions,
) -> Result<Validation, ValidateError> {
    let set = ParamSet::geometric(&c.robot);
    let points = identification::head_points(c);
    let after = after_um(c, calibrated, (&set, &points), fused)?;
    let (per_step, noise) = step_errors(fused, &after);
    let lines: Vec<LineValidation> = c
        .lines
        .iter()
        .map(|l| {
            let of = |f: fn(&ValidatedStep) -> [f64; 4]| -> Vec<[f64; 4]> {
                per_step
                    .iter()
                    .filter(|s| s.line == l.spec.name)
                    .map(f)
                    .collect()
            };
            let nominal = of(|s| s.nominal_um);
            LineValidation {
                line: l.spec.name.clone(),
                steps: nominal.len(),
                nominal: figures(&nominal),
                calibrated: figures(&of(|s| s.calibrated_um)),
            }
        })
        .collect();
    let pooled = |f: fn(&LineValidation) -> f64| -> f64 {
        let n: usize = lines.iter().map(|l| l.steps).sum();
        let ss: f64 = lines.iter().map(|l| l.steps as f64 * f(l).powi(2)).sum();
        (ss / n.max(1) as f64).sqrt()
    };
    let rms = |f: fn(&ValidatedStep) -> [f64; 4]| {
        rms3(per_step.iter().map(|s| {
            let e = f(s);
            [Some(e[0]), Some(e[1]), Some(e[2])]
        }))
    };
    let noise_um: [f64; 3] = std::array::from_fn(|k| {
        (noise.iter().map(|n| n[k]).sum::<f64>() / noise.len().max(1) as f64).sqrt()
    });
    let mut v = Validation {
        manifest: c.path.display().to_string(),
        steps: per_step.len(),
        distance_accuracy_um: ModelPair {
            nominal: pooled(|l| l.nominal.ad_norm_um()),
            calibrated: pooled(|l| l.calibrated.ad_norm_um()),
        },
        distance_repeatability_um: ModelPair {
            nominal: pooled(|l| l.nominal.rd_norm_um()),
            calibrated: pooled(|l| l.calibrated.rd_norm_um()),
        },
        rms_nominal_um: rms(|s| s.nominal_um),
        rms_calibrated_um: rms(|s| s.calibrated_um),
        noise_um,
        lines,
        frames: None,
        per_step,
        verdict: Verdict::default(),
    };
    let problem = SeriesProblem {
        model: HeadModel {
            nominal: &c.robot,
            set: &set,
            points_m: points,
            head: Vec::new(),
            axis_rad: c.manifest.head.optical_axis_rad(),
        },
        series: &fused.series,
    };
    if options.free_trends {
        v.frames = Some(frame_fit(&problem, calibrated, &fused.series)?);
    }
    v.verdict = validation_gates(c, calibrated, fused, &problem, &v, options)?;
    Ok(v)
}

/// [`FrameFit`] of the nominal and the `calibrated` model.
fn frame_fit(
    problem: &SeriesProblem,
    calibrated: &Robot,
    series: &[crate::identify::relative::Series],
) -> Result<FrameFit, ValidateError> {
    let rms = |robot: &Robot| -> Result<[f64; 3], ValidateError> {
        Ok(identification::component_rms_um(
            problem.residuals(robot).map_err(RunError::from)?,
        ))
    };
    let (ms, rows) = identification::frames_noise_ms(series);
    Ok(FrameFit {
        rows,
        nominal_um: rms(problem.model.nominal)?,
        calibrated_um: rms(calibrated)?,
        noise_um: ms.map(f64::sqrt),
    })
}

/// The run's gates that apply to a prediction: the controller log, steps
/// kept, camera rows, the frames' χ² for the calibrated model (no unknowns
/// solved but each line's offsets, and yaw and slope where free), and the
/// errors not worse than nominal (the steps', or with yaw and slope free
/// the frames').
fn validation_gates(
    c: &Campaign,
    calibrated: &Robot,
    fused: &fusion::Fused,
    problem: &SeriesProblem,
    v: &Validation,
    options: &RunOptions,
) -> Result<Verdict, ValidateError> {
    let chi = problem.chi_square(calibrated).map_err(RunError::from)?;
    let (rows, noise, before, after, what) = match &v.frames {
        Some(f) => (
            f.rows,
            f.noise_um,
            f.nominal_um,
            f.calibrated_um,
            " (the frames, each line's offsets, yaw and slope removed; calibrated against nominal)",
        ),
        None => (
            [v.steps; 3],
            v.noise_um,
            v.rms_nominal_um,
            v.rms_calibrated_um,
            " (calibrated against nominal)",
        ),
    };
    let list: Vec<Gate> = vec![
        gates::log_gate(&summary::check_logs(c)),
        gates::kept_gate(c, fused, options.gates.min_kept_fraction),
        gates::camera_gate(fused),
        gates::chi2_gate(&chi, 0),
        gates::after_gate(
            before,
            after,
            std::array::from_fn(|k| gates::allowance_um2(rows[k], noise[k] * noise[k])),
            what,
        ),
    ];
    Ok(Verdict {
        passed: list.iter().all(|g| g.passed),
        gates: list,
    })
}

/// The validation as text for people.
pub fn validation_text(v: &Validation) -> String {
    let mut t = format!(
        "validated {} steps of {} lines ({})\n",
        v.steps,
        v.lines.len(),
        v.manifest
    );
    t.push_str("ISO 9283 distance accuracy AD / repeatability RD per line, ‖x, y, z‖ (µm), nominal → calibrated:\n");
    for l in &v.lines {
        t.push_str(&format!(
            "  {}: {} steps; AD {:.3} → {:.3}; RD {:.3} → {:.3}; |D|: AD {:+.3} → {:+.3}\n",
            l.line,
            l.steps,
            l.nominal.ad_norm_um(),
            l.calibrated.ad_norm_um(),
            l.nominal.rd_norm_um(),
            l.calibrated.rd_norm_um(),
            l.nominal.ad_um[3],
            l.calibrated.ad_um[3]
        ));
    }
    let (a, r) = (v.distance_accuracy_um, v.distance_repeatability_um);
    t.push_str(&format!(
        "overall: AD {:.3} → {:.3} µm ({:.1}× better), RD {:.3} → {:.3} µm\n",
        a.nominal,
        a.calibrated,
        a.nominal / a.calibrated,
        r.nominal,
        r.calibrated
    ));
    let (n, c, s) = (v.rms_nominal_um, v.rms_calibrated_um, v.noise_um);
    t.push_str(&format!(
        "RMS measured − predicted x/y/z: nominal {:.3} / {:.3} / {:.3} µm, calibrated {:.3} / {:.3} / {:.3} µm (the steps' noise {:.3} / {:.3} / {:.3} µm)\n",
        n[0], n[1], n[2], c[0], c[1], c[2], s[0], s[1], s[2]
    ));
    if let Some(f) = &v.frames {
        let (n, c, s) = (f.nominal_um, f.calibrated_um, f.noise_um);
        t.push_str(&format!(
            "RMS of the frames, each line's offsets, ruler yaw and flat slope removed, x/y/z: nominal {:.3} / {:.3} / {:.3} µm, calibrated {:.3} / {:.3} / {:.3} µm (the frames' noise {:.3} / {:.3} / {:.3} µm; the steps above keep each line's own yaw and slope)\n",
            n[0], n[1], n[2], c[0], c[1], c[2], s[0], s[1], s[2]
        ));
    }
    t.push_str(&gates::verdict_text(&v.verdict).replace(
        "no calibrated robot written",
        "the calibration is not confirmed",
    ));
    t
}
