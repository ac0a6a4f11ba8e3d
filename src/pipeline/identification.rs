//! Stages 4 and 5: the DH errors identified from the frames' series, and
//! the calibrated model judged against the measurements once, for the
//! summary and the report.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::cell::LineDrift;
use super::fusion::Fused;
use super::{RunError, RunOptions};
use crate::campaign::Campaign;
use crate::fuse::StepRecord;
use crate::identify::head::HeadParam;
use crate::identify::marks::MarkEstimate;
use crate::identify::relative::{ChiSquare, HeadModel, Series, SeriesProblem, typical_errors};
use crate::identify::{
    ColumnScaling, Identifiability, IdentifyError, IterateOptions, IterateReport, RankRule,
    RelativeProblem, RelativeStep, identifiability_at, iterate,
};
use crate::robot::{Component, ParamSet, Robot};
use crate::stats::rms3;

/// One identified parameter.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IdentifiedParameter {
    /// Name.
    pub name: String,
    /// Nominal value (rad or m).
    pub nominal: f64,
    /// Identified error (rad or m).
    pub error: f64,
    /// 1σ of the estimate (rad or m).
    pub sigma: f64,
    /// Identifiability 0..1.
    pub identifiability: f64,
    /// Determined alone.
    pub identifiable: bool,
    /// The unit of `nominal`, `error` and `sigma`: `m`, `rad`, or `1` (a
    /// gain, or the magnification's factor).
    #[serde(default)]
    pub unit: String,
}

/// Everything `identified.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Identified {
    /// Per parameter.
    pub parameters: Vec<IdentifiedParameter>,
    /// The identification's report (rank, combinations, O1–O5, σ).
    pub identifiability: Identifiability,
    /// The iteration.
    pub iteration: IterateReport,
    /// The rule's uncertified graduations, identified with the robot from
    /// the frames that read them, relative to their best straight line (a
    /// constant and the rule's length are not determined); empty for a
    /// perfect or certified rule.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub graduations: Vec<MarkEstimate>,
    /// Each line's ruler yaw and flat slope where they were free, at the
    /// estimate, uncertified graduations estimated with them (empty with
    /// them fixed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cell: Vec<LineDrift>,
    /// With the yaws and slopes free: the directions the same frames
    /// determine at the noise with them fixed and not with them free, in
    /// words — what freeing the cell cost (empty with them fixed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cell_cost: Vec<String>,
    /// Lines whose yaw or slope is not reported: combinations of
    /// uncertified graduations the frames do not determine read like it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cell_left_out: Vec<String>,
}

/// The iteration settings of a campaign identification.
/// At most [`MAX_ITERATIONS`](super::MAX_ITERATIONS) steps.
pub fn iterate_options(rule: &RankRule, set: &ParamSet) -> IterateOptions {
    IterateOptions {
        rank_rule: rule.clone(),
        scaling: ColumnScaling::Given(typical_errors(set)),
        fit_tolerance: 0.0,
        step_tolerance: 1e-11,
        max_iterations: super::MAX_ITERATIONS,
        divergence_factor: 1e3,
    }
}

/// The measured points of the head ([`crate::campaign::default_points`]):
/// the camera point (x, y), the lasers' mean spot (the steps' z) and each
/// laser's spot (the series' z), in the robot's last DH frame (m).
pub fn head_points(c: &Campaign) -> Vec<Vector3<f64>> {
    crate::campaign::default_points(&c.robot, &c.manifest.head)
}

/// Residuals measured − predicted by `robot` per step, x, y, z (µm), for
/// the head's `points` and its optical axis' tilt `axis_rad`
/// ([`crate::campaign::Head::optical_axis_rad`]).
pub fn residuals_um(
    robot: &Robot,
    set: &ParamSet,
    (points, axis_rad): (&[Vector3<f64>], [f64; 2]),
    steps: &[RelativeStep],
) -> Result<Vec<[Option<f64>; 3]>, IdentifyError> {
    let model = HeadModel {
        nominal: robot,
        set,
        points_m: points.to_vec(),
        head: Vec::new(),
        axis_rad,
    };
    residuals_at_um(&model, &vec![0.0; set.len()], steps)
}

/// Residuals measured − predicted per step at nominal + `delta` (the
/// robot's unknowns, then the head's), x, y, z (µm).
pub fn residuals_at_um(
    model: &HeadModel<'_>,
    delta: &[f64],
    steps: &[RelativeStep],
) -> Result<Vec<[Option<f64>; 3]>, IdentifyError> {
    let problem = RelativeProblem {
        model: model.clone(),
        steps,
    };
    let pred = problem.predicted_at(delta)?;
    let mut out = Vec::new();
    let mut i = 0;
    for s in steps {
        let mut r = [None; 3];
        for row in &s.rows {
            r[row.component.index()] = Some(1e6 * (row.measured_m - pred[i]));
            i += 1;
        }
        out.push(r);
    }
    Ok(out)
}

/// The identification of a campaign.
pub(super) struct Identification {
    /// What identified.json holds.
    pub identified: Identified,
    /// Nominal + identified errors.
    pub calibrated: Robot,
    /// The parameters identified (the geometric set).
    pub set: ParamSet,
    /// The head's measured points (m, flange frame).
    pub points: Vec<Vector3<f64>>,
    /// Rows of the identification.
    pub rows: usize,
    /// The head's unknowns identified beside the robot's (their columns
    /// follow `set`'s).
    pub head: Vec<HeadParam>,
    /// The manifest's optical axis tilt (rad), the head unknowns' nominal.
    pub axis_rad: [f64; 2],
}

impl Identification {
    /// The model the identification corrected: the nominal robot, its
    /// parameters, the head's points and unknowns.
    pub fn model<'a>(&'a self, nominal: &'a Robot) -> HeadModel<'a> {
        HeadModel {
            nominal,
            set: &self.set,
            points_m: self.points.clone(),
            head: self.head.clone(),
            axis_rad: self.axis_rad,
        }
    }

    /// The estimate: the robot's errors, then the head's.
    pub fn estimate(&self) -> &[f64] {
        &self.identified.iteration.estimate
    }
}

/// Why nothing could be identified: the campaign and one reason (the
/// rest are in steps.csv).
fn no_steps(campaign: &Campaign, fused: &Fused) -> RunError {
    let example = fused
        .steps
        .iter()
        .find_map(|s| {
            s.excluded
                .first()
                .map(|e| format!("; e.g. {} step {}: {e}", s.line, s.step))
        })
        .unwrap_or_default();
    RunError::NoSteps(format!(
        "{}: {} steps, none measured{example} (steps.csv gives every step's reason)",
        campaign.path.display(),
        fused.steps.len()
    ))
}

/// Identifies the geometric DH errors from the frames' series (offsets,
/// and drifts where free, eliminated per line).
pub(super) fn identify(
    campaign: &Campaign,
    fused: &Fused,
    options: &RunOptions,
) -> Result<Identification, RunError> {
    if fused.relative.is_empty() {
        return Err(no_steps(campaign, fused));
    }
    let set = ParamSet::geometric_unless_held(&campaign.robot, options.hold_robot);
    let points = head_points(campaign);
    // The frames, not the steps: two steps share a frame, so their errors
    // are correlated; each frame's are its own.
    let problem = SeriesProblem {
        model: HeadModel {
            nominal: &campaign.robot,
            set: &set,
            points_m: points.clone(),
            head: options.head.clone(),
            axis_rad: campaign.manifest.head.optical_axis_rad(),
        },
        series: &fused.series,
    };
    let mut scaling = typical_errors(&set);
    scaling.extend(options.head.iter().map(|p| p.typical()));
    let iopts = IterateOptions {
        max_iterations: options.max_iterations,
        scaling: ColumnScaling::Given(scaling),
        ..iterate_options(&options.rank_rule, &set)
    };
    let unknowns = problem.model.unknowns();
    let report = iterate(&vec![0.0; unknowns], |d| problem.factor(d), &iopts)?;
    let factor = problem.factor(&report.estimate)?;
    let mut names = set.names();
    names.extend(options.head.iter().map(|p| p.name().to_string()));
    let ident = identifiability_at(
        &factor,
        &names,
        &options.rank_rule,
        &iopts.scaling,
        Some(1.0),
        &report.estimate,
    )?;
    let calibrated = problem.robot_at(&report.estimate)?;
    let (cell, cell_left_out) = super::cell::at_estimate(
        (&problem, &factor),
        (&options.rank_rule, &iopts.scaling),
        &report.estimate,
        &fused.series_lines,
    )?;
    let cell_cost = super::cell::cost(
        (&problem, &factor),
        (&names, &iopts.scaling),
        &report.estimate,
    )?;
    let parameters = identified_parameters(
        campaign,
        (&set, &options.head, &points),
        (&names, &report.estimate),
        &ident,
    )?;
    Ok(Identification {
        identified: Identified {
            parameters,
            identifiability: ident,
            graduations: problem.mark_estimates(&report.estimate)?,
            cell,
            cell_cost,
            cell_left_out,
            iteration: report,
        },
        calibrated,
        rows: factor.rows(),
        set,
        points,
        head: options.head.clone(),
        axis_rad: campaign.manifest.head.optical_axis_rad(),
    })
}

/// Every unknown's name, described value, identified error, σ,
/// identifiability and unit.
fn identified_parameters(
    campaign: &Campaign,
    (set, head, points): (&ParamSet, &[HeadParam], &[Vector3<f64>]),
    (names, estimate): (&[String], &[f64]),
    ident: &Identifiability,
) -> Result<Vec<IdentifiedParameter>, IdentifyError> {
    let mut nominal_values = campaign.robot.values(set)?;
    let tilt = campaign.manifest.head.optical_axis_rad();
    nominal_values.extend(head.iter().map(|p| head_nominal(*p, points, tilt)));
    Ok(names
        .iter()
        .zip(nominal_values.iter().zip(estimate))
        .zip(&ident.per_parameter)
        .zip(units(set, head))
        .map(
            |(((name, (nominal, error)), p), unit)| IdentifiedParameter {
                name: name.clone(),
                nominal: *nominal,
                error: *error,
                sigma: p.std,
                identifiability: p.identifiability,
                identifiable: p.identifiable,
                unit: unit.into(),
            },
        )
        .collect())
}

/// The unit of every unknown, the robot's then the head's: `m`, `rad` or
/// `1`.
fn units(set: &ParamSet, head: &[HeadParam]) -> Vec<&'static str> {
    let robot = set.ids().iter().map(|id| {
        if id.kind.is_length() {
            "m"
        } else if id.kind == crate::robot::ParamKind::Gain {
            "1"
        } else {
            "rad"
        }
    });
    let head = head.iter().map(|p| match p.unit() {
        crate::identify::head::HeadUnit::Length => "m",
        crate::identify::head::HeadUnit::Angle => "rad",
        crate::identify::head::HeadUnit::Ratio => "1",
    });
    robot.chain(head).collect()
}

/// The described value of a head unknown (m, rad; the magnification's
/// factor on the measured one, 1), with the manifest's optical axis tilt
/// `tilt` (rad).
fn head_nominal(p: HeadParam, points: &[Vector3<f64>], tilt: [f64; 2]) -> f64 {
    let at = |i: usize| points.get(i).copied().unwrap_or_default();
    let laser = |k: u8| at(crate::identify::head::laser_point(usize::from(k)));
    match p {
        HeadParam::CameraX => at(0).x,
        HeadParam::CameraY => at(0).y,
        HeadParam::CameraZ => at(0).z,
        HeadParam::LaserX(k) => laser(k).x,
        HeadParam::LaserY(k) => laser(k).y,
        HeadParam::Magnification => 1.0,
        HeadParam::AxisX => tilt[0],
        HeadParam::AxisY => tilt[1],
        HeadParam::ImageRotation | HeadParam::LaserZero(_) => 0.0,
    }
}

/// One used step's relative errors (µm), x, y, z; `None` where the
/// component was not used.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StepErrors {
    /// Step number k (frames k → k+1).
    pub step: usize,
    /// Measured − nominal model's move (µm).
    pub before_um: [Option<f64>; 3],
    /// Measured − calibrated model's move (µm).
    pub after_um: [Option<f64>; 3],
}

/// One line's used steps, before and after calibration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LineErrors {
    /// Line name.
    pub line: String,
    /// Its used steps, in step order.
    pub steps: Vec<StepErrors>,
}

/// The calibrated model against the measurements.
pub(super) struct Evaluation {
    /// RMS of measured − nominal per step, x, y, z (µm).
    pub rms_before_um: [f64; 3],
    /// RMS of measured − calibrated per step, x, y, z (µm).
    pub rms_after_um: [f64; 3],
    /// With free drifts: RMS of the frames' residuals, each line's
    /// offsets and drift removed, x, y, z (µm).
    pub rms_after_frames_um: Option<[f64; 3]>,
    /// The same for the nominal model.
    pub rms_before_frames_um: Option<[f64; 3]>,
    /// Per campaign line, in its order.
    pub lines: Vec<LineErrors>,
    /// The frames' weighted residuals for the calibrated model.
    pub chi_square: ChiSquare,
    /// Mean square of the rows' σ per axis (µm²) of the steps (or, with
    /// drift free, the frames) that the RMS before and after compare.
    pub noise_ms_um2: [f64; 3],
    /// The rows behind `noise_ms_um2`.
    pub noise_rows: [usize; 3],
}

/// The noise's mean square per axis (µm²) and its rows, of what the
/// before/after comparison uses: the steps, or the frames with drift free.
fn noise_ms(fused: &Fused, used: &[&StepRecord], free_trends: bool) -> ([f64; 3], [usize; 3]) {
    if free_trends {
        return frames_noise_ms(&fused.series);
    }
    let mut noise = ([0.0; 3], [0usize; 3]);
    for s in used {
        for (k, sig) in s.sigma_um.iter().enumerate() {
            if let (Some(sig), Some(_)) = (sig, s.error_um[k]) {
                noise.0[k] += sig * sig;
                noise.1[k] += 1;
            }
        }
    }
    for k in 0..3 {
        noise.0[k] /= noise.1[k].max(1) as f64;
    }
    noise
}

/// The frames' rows' mean square σ per axis (µm²) and their count.
pub(super) fn frames_noise_ms(series: &[Series]) -> ([f64; 3], [usize; 3]) {
    let mut noise = ([0.0; 3], [0usize; 3]);
    for r in series.iter().flat_map(|s| &s.frames).flat_map(|f| &f.rows) {
        noise.0[r.component.index()] += (r.sigma_m * 1e6).powi(2);
        noise.1[r.component.index()] += 1;
    }
    for k in 0..3 {
        noise.0[k] /= noise.1[k].max(1) as f64;
    }
    noise
}

/// RMS per axis (µm) of residuals (m) tagged with their component.
pub(super) fn component_rms_um(residuals: Vec<(Component, f64)>) -> [f64; 3] {
    rms3(residuals.into_iter().map(|(c, x)| {
        let mut v = [None; 3];
        v[c.index()] = Some(x * 1e6);
        v
    }))
}

/// The residuals of every used step before and after calibration, per
/// line and as RMS.
pub(super) fn evaluate(
    campaign: &Campaign,
    fused: &Fused,
    id: &Identification,
    free_trends: bool,
) -> Result<Evaluation, RunError> {
    // With the robot held the lasers' heights are not used (the
    // identification has the camera's rows only): before as after.
    let held: Vec<StepRecord> = fused
        .steps
        .iter()
        .filter(|s| s.used())
        .map(|s| {
            let mut s = s.clone();
            if id.set.is_empty() {
                s.error_um[2] = None;
            }
            s
        })
        .collect();
    let used: Vec<&StepRecord> = held.iter().collect();
    // One residual per used step, in the same order (relative_steps keeps
    // the used steps in order).
    let model = id.model(&campaign.robot);
    let after = residuals_at_um(&model, id.estimate(), &fused.relative)?;
    let lines = campaign
        .lines
        .iter()
        .map(|l| LineErrors {
            line: l.spec.name.clone(),
            steps: used
                .iter()
                .zip(&after)
                .filter(|(s, _)| s.line == l.spec.name)
                .map(|(s, a)| StepErrors {
                    step: s.step,
                    before_um: s.error_um,
                    after_um: *a,
                })
                .collect(),
        })
        .collect();
    // With each line's drift free the steps keep the ruler's yaw and the
    // flat's slope, which the robot model does not carry: the frames'
    // residuals with each line's offsets and drift removed say how well it
    // fits.
    let problem = SeriesProblem {
        model,
        series: &fused.series,
    };
    let chi_square = problem.chi_square_at(id.estimate())?;
    let frames_rms = |delta: &[f64]| -> Result<[f64; 3], IdentifyError> {
        Ok(component_rms_um(problem.residuals_at(delta)?))
    };
    let noise = noise_ms(fused, &used, free_trends);
    let (rms_before_frames_um, rms_after_frames_um) = if free_trends {
        (
            Some(frames_rms(&vec![0.0; id.estimate().len()])?),
            Some(frames_rms(id.estimate())?),
        )
    } else {
        (None, None)
    };
    Ok(Evaluation {
        rms_before_um: rms3(used.iter().map(|s| s.error_um)),
        rms_after_um: rms3(after.into_iter()),
        rms_before_frames_um,
        rms_after_frames_um,
        lines,
        chi_square,
        noise_ms_um2: noise.0,
        noise_rows: noise.1,
    })
}
