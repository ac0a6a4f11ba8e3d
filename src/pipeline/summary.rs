//! The run's summary: typed figures for files and callers, and its text
//! for people ([`summary_text`]).

use serde::{Deserialize, Serialize};

use super::fusion::Fused;
use super::identification::{Evaluation, Identification};
use super::measure::{MagnificationUsed, Measured};
use crate::campaign::Campaign;
use crate::campaign::controller::{LogCheck, check_log};
use crate::fuse::Exclusion;
use crate::identify::Termination;
use crate::robot::config::{Clearance, PathCheck, check_path};
use crate::ruler::FrameError;
use crate::ruler::batch::Outcome;

/// Tolerances of the controller-log check: logged against computed TCP
/// position (mm) and orientation (deg).
const LOG_TOLERANCE_MM: f64 = 0.01;
const LOG_TOLERANCE_DEG: f64 = 0.001;

/// A frame that could not be measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailedFrame {
    /// `<line>/<file>`.
    pub frame: String,
    /// Why.
    pub error: FrameError,
}

/// One reason a step (or a component of it) is not used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExcludedStep {
    /// Line name.
    pub line: String,
    /// Step number k (frames k → k+1).
    pub step: usize,
    /// Why.
    pub exclusion: Exclusion,
}

/// What the check of a line's controller log found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LogVerdict {
    /// Compared with nominal forward kinematics (agreeing or not: see
    /// [`LogCheck::consistent`]).
    Checked(LogCheck),
    /// The log could not be compared.
    NotChecked {
        /// The controller module's error message.
        error: String,
    },
}

impl std::fmt::Display for LogVerdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LogVerdict::Checked(c) => f.write_str(&c.message),
            LogVerdict::NotChecked { error } => f.write_str(error),
        }
    }
}

/// One line's controller log against nominal forward kinematics of its
/// axis angles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineLogCheck {
    /// Line name.
    pub line: String,
    /// What the check found.
    pub verdict: LogVerdict,
    /// The logged axis values' configuration and least margins to the
    /// singularities and limits, with what a controller would refuse
    /// (warnings: the line was measured, so it ran).
    #[serde(default)]
    pub configuration: Option<PathCheck>,
}

/// Wall time of the run's stages (s).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Frames: decode and measure (s).
    pub measure_s: f64,
    /// The magnification and the fusion of the steps (s).
    pub fuse_s: f64,
    /// The identification and its residuals (s).
    pub identify_s: f64,
    /// frames.csv, steps.csv, identified.json, calibrated_robot.toml and
    /// its exports (s).
    pub write_s: f64,
    /// The HTML report with its plots (s).
    pub report_s: f64,
}

/// The run's summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSummary {
    /// The campaign's manifest, as given.
    #[serde(default)]
    pub manifest: String,
    /// Frames measured.
    pub frames_measured: usize,
    /// Frames that failed, with why.
    pub frames_failed: Vec<FailedFrame>,
    /// Steps used (any component).
    pub steps_used: usize,
    /// Every reason a step or a component was not used.
    pub steps_excluded: Vec<ExcludedStep>,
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
    /// Set when the measured magnification is more than
    /// [`MAGNIFICATION_TOLERANCE`](crate::optics::MAGNIFICATION_TOLERANCE)
    /// from the camera's nominal one (a wrong ruler pitch, say).
    #[serde(default)]
    pub magnification_warning: Option<String>,
    /// Whether each line's ruler yaw and flat slope were left free.
    #[serde(default)]
    pub free_trends: bool,
    /// Where only some were (`--free y1.yaw,slope`), which, in words
    /// ([`crate::campaign::trends::TrendSelection::text`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trends_free: Option<String>,
    /// Whether the robot was held at the manifest's model (`--hold-robot`):
    /// only the head was identified, from the camera's rows, a series per
    /// line and height.
    #[serde(default)]
    pub robot_held: bool,
    /// The rule's uncertified graduations identified with the robot: how
    /// many, how many of them more than one series read, and their RMS
    /// about their best line (µm); `None` for a perfect or certified rule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graduations: Option<GraduationSummary>,
    /// Each line's ruler yaw and flat slope where they were free.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cell: Vec<super::cell::LineDrift>,
    /// What freeing them cost, in words (see
    /// [`Identified::cell_cost`](super::identification::Identified::cell_cost)).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cell_cost: Vec<String>,
    /// Lines whose yaw or slope was left out (see
    /// [`Identified::cell_left_out`](super::identification::Identified::cell_left_out)).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cell_left_out: Vec<String>,
    /// Rows of the identification.
    pub rows: usize,
    /// Rank reached.
    pub rank: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Why the iteration stopped.
    pub termination: Termination,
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
    pub log_checks: Vec<LineLogCheck>,
    /// Columns of the laser files that were read past (a timestamp, say),
    /// each named once with the lines whose files carry it.
    pub ignored_laser_columns: Vec<IgnoredColumn>,
    /// The quality gates.
    #[serde(default)]
    pub verdict: super::gates::Verdict,
    /// Which parameters and combinations the campaign determines.
    #[serde(default)]
    pub trust: super::trust::Trust,
    /// The calibrated robot's file in the output folder, when one was
    /// written: `calibrated_robot.toml` when the gates passed,
    /// `calibrated_robot.UNVERIFIED.toml` when forced past them.
    #[serde(default)]
    pub calibrated_file: Option<String>,
    /// Why `calibrated_robot.urdf` was not written (a joint gain other than
    /// ±1, which URDF cannot express); `None` when it was.
    #[serde(default)]
    pub urdf_refused: Option<String>,
    /// Wall time of the stages.
    pub times: StageTimes,
}

/// What the stages produced, for the summary.
pub(super) struct StageOutputs<'a> {
    /// The campaign run.
    pub campaign: &'a Campaign,
    /// Stage 1.
    pub measured: &'a Measured,
    /// Stage 2.
    pub magnification: &'a MagnificationUsed,
    /// Stage 3.
    pub fused: &'a Fused,
    /// Stage 4.
    pub identification: &'a Identification,
    /// Stage 5.
    pub evaluation: &'a Evaluation,
    /// Whether each line's drift was free.
    pub free_trends: bool,
    /// Which, where only some were.
    pub trends_free: Option<String>,
}

/// The summary of the stages' outputs (times still zero: the caller
/// fills them in as the stages finish).
pub(super) fn summarise(o: &StageOutputs<'_>) -> RunSummary {
    let id = &o.identification.identified;
    let m = o.magnification.measured;
    RunSummary {
        manifest: o.campaign.path.display().to_string(),
        frames_measured: o.measured.measurements().len(),
        frames_failed: o
            .measured
            .frames
            .iter()
            .filter_map(|f| match &f.outcome {
                Outcome::Failed { error } => Some(FailedFrame {
                    frame: f.frame.clone(),
                    error: error.clone(),
                }),
                Outcome::Ok { .. } => None,
            })
            .collect(),
        steps_used: o.fused.relative.len(),
        steps_excluded: o
            .fused
            .steps
            .iter()
            .flat_map(|s| {
                s.excluded.iter().map(|e| ExcludedStep {
                    line: s.line.clone(),
                    step: s.step,
                    exclusion: e.clone(),
                })
            })
            .collect(),
        magnification: o.magnification.value,
        magnification_measured: m.is_some(),
        magnification_sigma: m.and_then(|m| m.sigma),
        magnification_frames: m.map_or(0, |m| m.frames),
        // From the marks' period, which does not assume the pitch.
        magnification_warning: crate::ruler::batch::magnification_problem(
            &o.measured.frames,
            (&o.campaign.camera, &o.campaign.ruler),
            o.campaign.setup_files().each_ref().map(|p| p.as_deref()),
        )
        .map(|w| format!("{}: {w}", o.campaign.path.display())),
        free_trends: o.free_trends,
        trends_free: o.trends_free.clone(),
        robot_held: o.identification.set.is_empty(),
        graduations: GraduationSummary::of(&id.graduations),
        cell: id.cell.clone(),
        cell_cost: id.cell_cost.clone(),
        cell_left_out: id.cell_left_out.clone(),
        rows: o.identification.rows,
        rank: id.identifiability.rank,
        unknowns: o.identification.set.len() + o.identification.head.len(),
        termination: id.iteration.termination,
        iterations: id.iteration.iterations.len(),
        rms_before_um: o.evaluation.rms_before_um,
        rms_after_um: o.evaluation.rms_after_um,
        rms_after_frames_um: o.evaluation.rms_after_frames_um,
        not_identifiable: id
            .identifiability
            .null_space
            .iter()
            .map(|c| c.text.clone())
            .collect(),
        log_checks: check_logs(o.campaign),
        ignored_laser_columns: ignored_laser_columns(o.campaign),
        verdict: super::gates::Verdict::default(),
        trust: super::trust::trust(o.identification, &o.campaign.robot),
        calibrated_file: None,
        urdf_refused: None,
        times: StageTimes::default(),
    }
}

/// A column of the laser files that was ignored, and the lines whose files
/// carry it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IgnoredColumn {
    /// The column's name as the header gives it.
    pub column: String,
    /// The lines.
    pub lines: Vec<String>,
}

/// Every ignored laser column once, in order of first appearance.
fn ignored_laser_columns(campaign: &Campaign) -> Vec<IgnoredColumn> {
    let mut out: Vec<IgnoredColumn> = Vec::new();
    for l in &campaign.lines {
        for c in &l.ignored_laser_columns {
            match out.iter_mut().find(|i| &i.column == c) {
                Some(i) => i.lines.push(l.spec.name.clone()),
                None => out.push(IgnoredColumn {
                    column: c.clone(),
                    lines: vec![l.spec.name.clone()],
                }),
            }
        }
    }
    out
}

/// Every line's controller log against nominal forward kinematics.
pub(super) fn check_logs(campaign: &Campaign) -> Vec<LineLogCheck> {
    campaign
        .lines
        .iter()
        .map(|l| LineLogCheck {
            configuration: check_path(
                &campaign.robot,
                &l.controller.iter().map(|r| r.q_rad()).collect::<Vec<_>>(),
                &Clearance::default(),
            )
            .ok(),
            line: l.spec.name.clone(),
            verdict: match check_log(
                &campaign.robot,
                &l.controller,
                LOG_TOLERANCE_MM,
                LOG_TOLERANCE_DEG,
            ) {
                Ok(c) => LogVerdict::Checked(c),
                Err(e) => LogVerdict::NotChecked {
                    error: e.to_string(),
                },
            },
        })
        .collect()
}

/// The magnification with its σ, both with the decimals that show σ to
/// two significant digits (at least 5): `2.0060012 ± 0.0000023 (1σ)`; or
/// that σ is unknown.
pub fn magnification_sigma_text(value: f64, sigma: Option<f64>) -> String {
    match sigma {
        Some(s) if s.is_finite() && s > 0.0 => {
            let decimals = ((2.0 - s.log10().ceil()).max(5.0) as usize).min(12);
            format!("{value:.decimals$} ± {s:.decimals$} (1σ)")
        }
        Some(0.0) => format!("{value:.5} ± 0 (1σ: the frames agree exactly)"),
        _ => format!("{value:.5} (σ unknown: too few frames, or no spread among them)"),
    }
}

/// The summary for people.
pub fn summary_text(s: &RunSummary) -> String {
    let mut t = inputs_text(s);
    t.push_str(&identification_text(s));
    t.push_str(&super::gates::verdict_text(&s.verdict));
    t
}

/// What went wrong, for stderr: each failed frame, and how many steps were
/// excluded (empty when nothing did).
pub fn problems_text(s: &RunSummary) -> String {
    let mut t = String::new();
    for line in s.verdict.failed_lines() {
        t.push_str(&format!("gate failed: {}: {line}\n", s.manifest));
    }
    for f in &s.frames_failed {
        t.push_str(&format!("failed: {}: {}\n", f.frame, f.error));
    }
    if let Some(w) = &s.magnification_warning {
        t.push_str(&format!("warning: {w}\n"));
    }
    for c in &s.log_checks {
        for (step, why) in c.configuration.iter().flat_map(|p| &p.problems) {
            t.push_str(&format!("warning: line {} step {step}: {why}\n", c.line));
        }
    }
    let excluded = s.steps_excluded.len();
    if excluded > 0 {
        t.push_str(&format!(
            "warning: {excluded} steps excluded from the identification (listed in the summary and steps.csv)\n"
        ));
    }
    if let Some(why) = &s.urdf_refused {
        t.push_str(&format!(
            "warning: calibrated_robot.urdf not written: {why}\n"
        ));
    }
    t
}

/// Frames, steps, controller logs, magnification and times.
fn inputs_text(s: &RunSummary) -> String {
    let mut t = format!(
        "frames: {} measured, {} failed\n",
        s.frames_measured,
        s.frames_failed.len()
    );
    for f in &s.frames_failed {
        t.push_str(&format!("  failed {}: {}\n", f.frame, f.error));
    }
    t.push_str(&format!(
        "steps: {} used; {} exclusions\n",
        s.steps_used,
        s.steps_excluded.len()
    ));
    for e in s.steps_excluded.iter().take(10) {
        t.push_str(&format!("  {} step {}: {}\n", e.line, e.step, e.exclusion));
    }
    for c in &s.log_checks {
        t.push_str(&format!("controller log {}: {}\n", c.line, c.verdict));
        if let Some(p) = &c.configuration {
            t.push_str(&format!("  configuration {}\n", p.summary()));
            for (step, why) in &p.problems {
                t.push_str(&format!("  warning: step {step}: {why}\n"));
            }
        }
    }
    for c in &s.ignored_laser_columns {
        t.push_str(&format!(
            "laser files: column `{}` ignored (lines {})\n",
            c.column,
            c.lines.join(", ")
        ));
    }
    if s.magnification_measured {
        t.push_str(&format!(
            "magnification measured: {} ({} frames)\n",
            magnification_sigma_text(s.magnification, s.magnification_sigma),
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
        s.times.measure_s, s.times.fuse_s, s.times.identify_s
    ));
    t
}

impl RunSummary {
    /// `x / y / z` of an RMS (µm) to three decimals; z as `—` when the
    /// robot was held, whose run uses no height.
    pub fn xyz_text(&self, v: [f64; 3]) -> String {
        let z = if self.robot_held {
            "—".to_string()
        } else {
            format!("{:.3}", v[2])
        };
        format!("{:.3} / {:.3} / {z}", v[0], v[1])
    }
}

/// The identification: rank, RMS before and after, what it cannot see.
fn identification_text(s: &RunSummary) -> String {
    let mut t = format!(
        "identification: {} rows, rank {} of {} unknowns, {} iterations ({}){}\n",
        s.rows,
        s.rank,
        s.unknowns,
        s.iterations,
        s.termination.describe(),
        match (s.free_trends, &s.trends_free) {
            (true, None) => "; each line's offsets, ruler yaw and flat slope free".to_string(),
            (true, Some(only)) =>
                format!("; each line's offsets free, and of the yaws and slopes only {only}"),
            (false, _) =>
                "; each line's offsets free, ruler yaw and flat slope fixed (--fixed-trends)"
                    .to_string(),
        }
    );
    if s.robot_held {
        t.push_str(
            "robot held at the manifest's model (--hold-robot): the head alone, from the camera's rows, \
             each line's frames at each height a series of their own (the robot's moves untrusted, its turns about A6 trusted)\n",
        );
    }
    let (b, a) = (s.rms_before_um, s.rms_after_um);
    let steps = if s.rms_after_frames_um.is_some() {
        "relative error RMS x/y/z of the steps (each line's ruler yaw and flat slope still in them)"
    } else {
        "relative error RMS x/y/z"
    };
    t.push_str(&format!(
        "{steps}: before {} µm, after {} µm\n",
        s.xyz_text(b),
        s.xyz_text(a)
    ));
    if let Some(f) = s.rms_after_frames_um {
        t.push_str(&format!(
            "per frame with each line's offsets, yaw and slope removed, after: {} µm\n",
            s.xyz_text(f)
        ));
    }
    if let Some(g) = &s.graduations {
        t.push_str(&format!(
            "graduations: {} uncertified, identified with the robot ({} read by more than one series; RMS {:.2} µm about their best line: the rule's offset and length are not told from the lines' offsets and the robot's lengths)\n",
            g.marks, g.shared, g.rms_um
        ));
    }
    t.push_str(&super::cell::cell_text(&s.cell, &s.cell_left_out));
    if s.free_trends && !s.cell.is_empty() {
        t.push_str(&crate::design::describe::cell_cost_text(&s.cell_cost));
    }
    t.push_str(&super::trust::trust_text(&s.trust));
    t
}

/// What the summary says of the identified graduations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraduationSummary {
    /// Uncertified graduations read.
    pub marks: usize,
    /// Of them, read by more than one series (the rest are taken whole by
    /// their own unknown).
    pub shared: usize,
    /// RMS of the shared ones' estimates about their best line (µm).
    pub rms_um: f64,
}

impl GraduationSummary {
    fn of(estimates: &[crate::identify::marks::MarkEstimate]) -> Option<Self> {
        if estimates.is_empty() {
            return None;
        }
        let shared: Vec<f64> = (estimates.iter())
            .filter(|e| e.series > 1)
            .map(|e| e.error_um)
            .collect();
        let rms_um = if shared.is_empty() {
            0.0
        } else {
            (shared.iter().map(|e| e * e).sum::<f64>() / shared.len() as f64).sqrt()
        };
        Some(GraduationSummary {
            marks: estimates.len(),
            shared: shared.len(),
            rms_um,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::magnification_sigma_text;

    #[test]
    fn the_magnification_is_printed_with_digits_that_show_its_sigma() {
        // σ 2.3e-6 needs 7 decimals to show two significant digits; the
        // value gets the same.
        assert_eq!(
            magnification_sigma_text(2.006_001_2, Some(2.3e-6)),
            "2.0060012 ± 0.0000023 (1σ)"
        );
        // A σ that 5 decimals show keeps 5.
        assert_eq!(
            magnification_sigma_text(2.006, Some(4.2e-4)),
            "2.00600 ± 0.00042 (1σ)"
        );
        assert!(magnification_sigma_text(2.0, None).contains("σ unknown"));
    }
}
