//! The whole job on a campaign: measure every frame, fuse the steps,
//! identify the DH errors from the relative moves, and write frames.csv,
//! steps.csv and identified.json (each atomically).

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::campaign::Campaign;
use crate::fuse::{FuseSetup, StepRecord, campaign_magnification, fuse, relative_steps};
use crate::identify::relative::{NOISE_RULE, SeriesProblem, typical_errors};
use crate::identify::{
    ColumnScaling, Identifiability, IdentifyError, IterateOptions, IterateReport, RankRule,
    RelativeProblem, RelativeStep, identifiability, iterate,
};
use crate::io::{WriteError, create_dir, write_atomic};
use crate::robot::{ParamSet, Robot};
use crate::ruler::batch::{BatchOptions, FrameResult, Outcome, measure_frames, results_csv};
use crate::stats::rms3;

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The identification failed.
    #[error("identification: {0}")]
    Identify(#[from] IdentifyError),
    /// Nothing left to identify from.
    #[error("no usable steps: {0}")]
    NoSteps(String),
}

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
}

/// The run's summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSummary {
    /// Frames measured.
    pub frames_measured: usize,
    /// Frames that failed, with why.
    pub frames_failed: Vec<(String, String)>,
    /// Steps used.
    pub steps_used: usize,
    /// Steps (or components) not used, with why.
    pub steps_excluded: Vec<(String, usize, String)>,
    /// Magnification measured over the campaign (the nominal one when no
    /// frame measured it: `magnification_measured` false).
    pub magnification: f64,
    /// Whether `magnification` was measured.
    pub magnification_measured: bool,
    /// 1σ of the measured magnification (the median's standard error over
    /// the frames; `None` when not measured or the frames do not tell).
    #[serde(default)]
    pub magnification_sigma: Option<f64>,
    /// Frames whose mark spacing gave the magnification.
    #[serde(default)]
    pub magnification_frames: usize,
    /// Whether each line's drift across the ruler and in z was left free.
    #[serde(default)]
    pub free_trends: bool,
    /// Rows of the identification.
    pub rows: usize,
    /// Rank reached.
    pub rank: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Why the iteration stopped.
    pub termination: String,
    /// Iterations.
    pub iterations: usize,
    /// RMS of the relative errors x, y, z before calibration (µm).
    pub rms_before_um: [f64; 3],
    /// RMS of measured − calibrated prediction, x, y, z (µm).
    pub rms_after_um: [f64; 3],
    /// With free drifts: RMS of the frames' residuals after calibration,
    /// each line's offsets and drift removed, x, y, z (µm).
    #[serde(default)]
    pub rms_after_frames_um: Option<[f64; 3]>,
    /// Named combinations the campaign cannot see.
    pub not_identifiable: Vec<String>,
    /// Per line: does the controller log agree with nominal forward
    /// kinematics of its axis angles?
    pub log_checks: Vec<String>,
    /// Wall time of the stages (s): frames (decode + measure), fusion,
    /// identification (with the report).
    pub stage_seconds: [f64; 3],
}

/// Everything a run produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Per frame.
    pub frames: Vec<FrameResult>,
    /// Per step.
    pub steps: Vec<StepRecord>,
    /// The frames' series the identification used.
    pub series: Vec<crate::identify::relative::Series>,
    /// The identification.
    pub identified: Identified,
    /// The calibrated robot (nominal + identified errors).
    pub calibrated: Robot,
    /// The summary.
    pub summary: RunSummary,
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Overlays into `<out>/overlays` when set.
    pub overlays: bool,
    /// Progress bar.
    pub progress: bool,
    /// Rank rule of the identification, on columns scaled by
    /// [`typical_errors`].
    pub rank_rule: RankRule,
    /// Leave each line's drift across the ruler and in z free (the ruler's
    /// yaw on the plate, the flat's slope): see [`FuseSetup::free_trends`].
    pub free_trends: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            overlays: false,
            progress: false,
            rank_rule: NOISE_RULE,
            free_trends: false,
        }
    }
}

/// The iteration settings of a campaign identification.
pub fn iterate_options(rule: &RankRule, set: &ParamSet) -> IterateOptions {
    IterateOptions {
        rank_rule: rule.clone(),
        scaling: ColumnScaling::Given(typical_errors(set)),
        fit_tolerance: 0.0,
        step_tolerance: 1e-11,
        max_iterations: 10,
        divergence_factor: 1e3,
    }
}

/// The two measured points of the head: the camera point (x, y) and the
/// laser point (z), flange frame (m).
pub fn head_points(c: &Campaign) -> Vec<Vector3<f64>> {
    crate::campaign::default_points(&c.manifest.head)
}

/// Residuals measured − predicted by `robot` per step, x, y, z (µm).
pub fn residuals_um(
    robot: &Robot,
    set: &ParamSet,
    points: &[Vector3<f64>],
    steps: &[RelativeStep],
) -> Result<Vec<[Option<f64>; 3]>, IdentifyError> {
    let problem = RelativeProblem {
        nominal: robot,
        set,
        points_m: points.to_vec(),
        steps,
    };
    let pred = problem.predicted(robot)?;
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

/// Runs the whole job and writes the outputs into `out`.
pub fn run(campaign: &Campaign, out: &Path, options: &RunOptions) -> Result<RunResult, RunError> {
    create_dir(out)?;

    let t0 = std::time::Instant::now();
    let mut all_frames = Vec::new();
    // Each line's frames in `all_frames`.
    let mut per_line = Vec::new();
    for line in &campaign.lines {
        // Overlays per line: frame names repeat from line to line.
        let batch = BatchOptions {
            overlays: options
                .overlays
                .then(|| out.join("overlays").join(&line.spec.name)),
            progress: options.progress,
        };
        if let Some(dir) = &batch.overlays {
            create_dir(dir)?;
        }
        let results = measure_frames(&line.frames, &campaign.camera, &campaign.ruler, &batch)?;
        per_line.push(all_frames.len()..all_frames.len() + results.len());
        // In the campaign's frame list a frame is named with its line.
        all_frames.extend(results.into_iter().map(|mut r| {
            r.frame = format!("{}/{}", line.spec.name, r.frame);
            r
        }));
    }
    let t_frames = t0.elapsed().as_secs_f64();
    let ok: Vec<_> = all_frames
        .iter()
        .filter_map(|f| match &f.outcome {
            Outcome::Ok { measurement } => Some(measurement.as_ref()),
            Outcome::Failed { .. } => None,
        })
        .collect();
    // The lens's magnification from every frame's mark spacing; without any
    // (no frame saw two marks) the nominal one, said in the summary.
    let measured_magnification =
        campaign_magnification(&ok).filter(|m| m.value.is_finite() && m.value > 0.0);
    let magnification = measured_magnification.map_or(campaign.camera.magnification, |m| m.value);
    let setup = FuseSetup {
        robot: &campaign.robot,
        camera: &campaign.camera,
        ruler: &campaign.ruler,
        head: &campaign.manifest.head,
        magnification,
        free_trends: options.free_trends,
    };
    let mut steps = Vec::new();
    let mut series = Vec::new();
    for (line, range) in campaign.lines.iter().zip(&per_line) {
        let results = &all_frames[range.clone()];
        let frames: Vec<_> = results
            .iter()
            .map(|r| match &r.outcome {
                Outcome::Ok { measurement } => Ok(measurement.as_ref()),
                Outcome::Failed { error } => Err(error),
            })
            .collect();
        let (line_steps, line_series) = fuse(&setup, line, &frames);
        series.extend(line_series);
        steps.extend(line_steps);
    }
    let t_fuse = t0.elapsed().as_secs_f64() - t_frames;
    write_atomic(&out.join("frames.csv"), results_csv(&all_frames).as_bytes())?;
    write_atomic(&out.join("steps.csv"), steps_csv(&steps).as_bytes())?;
    let rel = relative_steps(&steps);
    if rel.is_empty() {
        return Err(RunError::NoSteps(format!(
            "{} steps, none measured",
            steps.len()
        )));
    }
    let set = ParamSet::geometric(&campaign.robot);
    let points = head_points(campaign);
    // The frames, not the steps: two steps share a frame, so their errors
    // are correlated; each frame's are its own.
    let problem = SeriesProblem {
        nominal: &campaign.robot,
        set: &set,
        points_m: points.clone(),
        series: &series,
    };
    let iopts = iterate_options(&options.rank_rule, &set);
    let report = iterate(&vec![0.0; set.len()], |d| problem.factor(d), &iopts)?;
    let factor = problem.factor(&report.estimate)?;
    let names = set.names();
    let ident = identifiability(
        &factor,
        &names,
        &options.rank_rule,
        &iopts.scaling,
        Some(1.0),
    )?;
    let calibrated = problem.robot_at(&report.estimate)?;
    let nominal_values = campaign.robot.values(&set).map_err(IdentifyError::from)?;
    let parameters = names
        .iter()
        .enumerate()
        .map(|(i, name)| IdentifiedParameter {
            name: name.clone(),
            nominal: nominal_values[i],
            error: report.estimate[i],
            sigma: ident.per_parameter[i].std,
            identifiability: ident.per_parameter[i].identifiability,
            identifiable: ident.per_parameter[i].identifiable,
        })
        .collect();
    let t_identify = t0.elapsed().as_secs_f64() - t_frames - t_fuse;
    let before = rms3(steps.iter().filter(|s| s.used()).map(|s| s.error_um));
    let after = rms3(residuals_um(&calibrated, &set, &points, &rel)?.into_iter());
    // With each line's drift free the steps keep the ruler's yaw and the
    // flat's slope, which the robot model does not carry: the frames'
    // residuals with each line's offsets and drift removed say how well it
    // fits.
    let after_free = if options.free_trends {
        let res = problem.residuals(&calibrated)?;
        Some(rms3(res.into_iter().map(|(c, x)| {
            let mut v = [None; 3];
            v[c.index()] = Some(x * 1e6);
            v
        })))
    } else {
        None
    };
    let summary = RunSummary {
        frames_measured: ok.len(),
        frames_failed: all_frames
            .iter()
            .filter_map(|f| match &f.outcome {
                Outcome::Failed { error } => Some((f.frame.clone(), error.to_string())),
                Outcome::Ok { .. } => None,
            })
            .collect(),
        steps_used: rel.len(),
        steps_excluded: steps
            .iter()
            .flat_map(|s| {
                s.excluded
                    .iter()
                    .map(|e| (s.line.clone(), s.step, e.to_string()))
            })
            .collect(),
        magnification,
        magnification_measured: measured_magnification.is_some(),
        magnification_sigma: measured_magnification.and_then(|m| m.sigma),
        magnification_frames: measured_magnification.map_or(0, |m| m.frames),
        free_trends: options.free_trends,
        rows: factor.rows(),
        rank: ident.rank,
        unknowns: set.len(),
        termination: report.termination.describe().to_string(),
        iterations: report.iterations.len(),
        rms_before_um: before,
        rms_after_um: after,
        rms_after_frames_um: after_free,
        not_identifiable: ident.null_space.iter().map(|c| c.text.clone()).collect(),
        log_checks: campaign
            .lines
            .iter()
            .map(|l| {
                let verdict = match crate::campaign::controller::check_log(
                    &campaign.robot,
                    &l.controller,
                    0.01,
                    0.001,
                ) {
                    Ok(c) => c.message,
                    Err(e) => e.to_string(),
                };
                format!("{}: {verdict}", l.spec.name)
            })
            .collect(),
        stage_seconds: [t_frames, t_fuse, t_identify],
    };
    let identified = Identified {
        parameters,
        identifiability: ident,
        iteration: report,
    };
    let json = serde_json::to_string_pretty(&identified).map_err(|e| WriteError {
        path: out.join("identified.json"),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&out.join("identified.json"), json.as_bytes())?;
    // The robot file with the identified errors applied: the estimate moves
    // only along the directions the campaign determines, so the rest of the
    // model stays nominal.
    let header = format!(
        "# {}: nominal + the errors identified from {} ({} of {} directions determined; see identified.json)\n",
        campaign.robot.name,
        campaign.path.display(),
        identified.identifiability.rank,
        identified.parameters.len()
    );
    write_atomic(
        &out.join("calibrated_robot.toml"),
        (header + &crate::robot::file::robot_to_toml(&calibrated)).as_bytes(),
    )?;
    Ok(RunResult {
        frames: all_frames,
        steps,
        series,
        identified,
        calibrated,
        summary,
    })
}

/// steps.csv: per step and component the measured and computed move, the
/// error and its σ (µm), and why anything was not used.
pub fn steps_csv(steps: &[StepRecord]) -> String {
    let mut s = String::from(
        "line,step,frame_from,frame_to,graduations,measured_x_um,measured_y_um,measured_z_um,computed_x_um,computed_y_um,computed_z_um,error_x_um,error_y_um,error_z_um,sigma_x_um,sigma_y_um,sigma_z_um,excluded\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
    for r in steps {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{},{},{},{},{},{},\"{}\"\n",
            r.line,
            r.step,
            r.frames[0],
            r.frames[1],
            r.graduations.map_or(String::new(), |n| n.to_string()),
            opt(r.measured_um[0]),
            opt(r.measured_um[1]),
            opt(r.measured_um[2]),
            r.computed_um[0],
            r.computed_um[1],
            r.computed_um[2],
            opt(r.error_um[0]),
            opt(r.error_um[1]),
            opt(r.error_um[2]),
            opt(r.sigma_um[0]),
            opt(r.sigma_um[1]),
            opt(r.sigma_um[2]),
            r.excluded
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; ")
                .replace('"', "'")
        ));
    }
    s
}

/// `± σ (1σ)` of the magnification, or that it is unknown.
pub fn magnification_sigma_text(sigma: Option<f64>) -> String {
    match sigma {
        Some(s) => format!("± {s:.5} (1σ)"),
        None => "(σ unknown: too few frames, or no spread among them)".into(),
    }
}

/// The summary for people.
pub fn summary_text(s: &RunSummary) -> String {
    let mut t = String::new();
    t.push_str(&format!(
        "frames: {} measured, {} failed\n",
        s.frames_measured,
        s.frames_failed.len()
    ));
    for (f, e) in &s.frames_failed {
        t.push_str(&format!("  failed {f}: {e}\n"));
    }
    t.push_str(&format!(
        "steps: {} used; {} exclusions\n",
        s.steps_used,
        s.steps_excluded.len()
    ));
    for (l, k, e) in s.steps_excluded.iter().take(10) {
        t.push_str(&format!("  {l} step {k}: {e}\n"));
    }
    for c in &s.log_checks {
        t.push_str(&format!("controller log {c}\n"));
    }
    if s.magnification_measured {
        t.push_str(&format!(
            "magnification measured: {:.5} {} ({} frames)\n",
            s.magnification,
            magnification_sigma_text(s.magnification_sigma),
            s.magnification_frames
        ));
    } else {
        t.push_str(&format!(
            "magnification NOT measured (no frame saw two marks): nominal {:.5} used\n",
            s.magnification
        ));
    }
    t.push_str(&format!(
        "time: frames {:.2} s, fusion {:.3} s, identification {:.3} s\n",
        s.stage_seconds[0], s.stage_seconds[1], s.stage_seconds[2]
    ));
    t.push_str(&format!(
        "identification: {} rows, rank {} of {} unknowns, {} iterations ({}){}\n",
        s.rows,
        s.rank,
        s.unknowns,
        s.iterations,
        s.termination,
        if s.free_trends {
            "; each line's offsets and its drift across the ruler and in z free"
        } else {
            "; each line's offsets free"
        }
    ));
    t.push_str(&format!(
        "relative error RMS x/y/z: before {:.3} / {:.3} / {:.3} µm, after {:.3} / {:.3} / {:.3} µm\n",
        s.rms_before_um[0],
        s.rms_before_um[1],
        s.rms_before_um[2],
        s.rms_after_um[0],
        s.rms_after_um[1],
        s.rms_after_um[2]
    ));
    if let Some(f) = s.rms_after_frames_um {
        t.push_str(&format!(
            "the steps keep each line's drift (ruler yaw, flat slope); per frame with each line's offsets and drift removed, after: {:.3} / {:.3} / {:.3} µm\n",
            f[0], f[1], f[2]
        ));
    }
    t.push_str(&format!(
        "not identifiable from this campaign ({} combinations):\n",
        s.not_identifiable.len()
    ));
    for c in &s.not_identifiable {
        t.push_str(&format!("  {c}\n"));
    }
    t
}
