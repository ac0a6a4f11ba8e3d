//! The whole job on a campaign, as [`run`] calls its stages (one file
//! each):
//!
//! 1. measure every line's frames (`measure.rs`);
//! 2. the lens's magnification from the frames' mark spacing (`measure.rs`);
//! 3. fuse each line into steps and frames' series (`fusion.rs`);
//! 4. identify the DH errors from the series, and
//! 5. compute the calibrated model's residuals once, for the summary and
//!    the report (`identification.rs`);
//! 6. write frames.csv and steps.csv (after stage 3, so they exist even
//!    when nothing can be identified), identified.json and
//!    calibrated_robot.toml with its exports calibrated_dh.csv and
//!    calibrated_robot.urdf, each atomically (`outputs.rs`);
//! 7. summarise (`summary.rs`);
//! 8. write `report/index.html` with its plots.
//!
//! The output folder belongs to the run ([`crate::io::folder`]): it is
//! locked, every file is written into a staging folder, and the staging
//! folder replaces the output folder in one swap at the end. A run that
//! fails after its measurements are written still swaps them in, with
//! `failed.txt` giving the reason and without any identification file; a
//! run that fails before, or is killed, leaves the folder as it was.
//!
//! Module order: the stages use only the modules before this one in the
//! crate's order, and the report comes after it. The one call forward is
//! stage 8, into [`crate::report::html::write_report`], which formats this
//! module's results and computes nothing itself (no kinematics, no
//! residuals): the data it shows are in [`RunResult`].

pub mod cell;
mod fusion;
pub mod gates;
mod identification;
mod measure;
mod outputs;
pub use outputs::{HEAD_FILE, HEAD_UNVERIFIED_FILE};
mod summary;
pub mod trust;
pub mod validate;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use identification::{
    Identified, IdentifiedParameter, LineErrors, StepErrors, head_points, iterate_options,
    residuals_at_um, residuals_um,
};
pub use outputs::{dh_csv, steps_csv};
pub use summary::{
    ExcludedStep, FailedFrame, IgnoredColumn, LineLogCheck, LogVerdict, RunSummary, StageTimes,
    magnification_sigma_text, problems_text, summary_text,
};

use crate::campaign::Campaign;
use crate::campaign::trends::{TrendName, TrendSelection};
use crate::fuse::StepRecord;
use crate::identify::relative::{EVIDENCE_RULE, Series};
use crate::identify::{IdentifyError, RankRule};
use crate::io::folder::{FolderError, OutputFolder};
use crate::io::{WriteError, create_dir_all, write_atomic};
use crate::report::html::{ReportError, write_report};
use crate::robot::Robot;
use crate::ruler::batch::FrameResult;

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The output folder cannot be used (in use, holds other files, an
    /// input, or is not writable).
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// Output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The identification failed.
    #[error("identification: {0}")]
    Identify(#[from] IdentifyError),
    /// The identification of a campaign failed.
    #[error("{}: identification: {source}", manifest.display())]
    Identification {
        /// The campaign's manifest.
        manifest: PathBuf,
        /// Why.
        source: IdentifyError,
    },
    /// Nothing left to identify from.
    #[error("no usable steps: {0}")]
    NoSteps(String),
    /// The report could not be made (every other output is written).
    #[error(transparent)]
    Report(#[from] ReportError),
    /// A head unknown the campaign's head does not have.
    #[error("{}: --free: {why}", manifest.display())]
    Free {
        /// The campaign's manifest.
        manifest: PathBuf,
        /// Which unknown, and the head's lasers.
        why: String,
    },
}

/// Everything a run produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Per frame, named `<line>/<file>`.
    pub frames: Vec<FrameResult>,
    /// `overlays[i]` is `frames[i]`'s overlay, relative to the output
    /// folder (`/` separated), when there is one.
    pub overlays: Vec<Option<String>>,
    /// Per step.
    pub steps: Vec<StepRecord>,
    /// The frames' series the identification used.
    pub series: Vec<Series>,
    /// The identification.
    pub identified: Identified,
    /// The calibrated robot (nominal + identified errors).
    pub calibrated: Robot,
    /// Per campaign line, its used steps' errors before and after
    /// calibration (what the report plots).
    pub line_errors: Vec<LineErrors>,
    /// The summary.
    pub summary: RunSummary,
    /// The report page, `<out>/report/index.html`.
    pub report: PathBuf,
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Overlays into `<out>/overlays` when set.
    pub overlays: bool,
    /// Progress bar.
    pub progress: bool,
    /// Rank rule of the identification, on columns scaled by
    /// [`typical_errors`](crate::identify::relative::typical_errors).
    pub rank_rule: RankRule,
    /// Leave each line's drift across the ruler and in z free (the ruler's
    /// yaw on the plate, the flat's slope; the default): see
    /// [`FuseSetup::free_trends`](crate::fuse::FuseSetup::free_trends).
    pub free_trends: bool,
    /// Which lines' yaw and slope, where `free_trends`: every line's
    /// (empty), or those `--free` names (`y1.yaw`, `slope`).
    pub trends: crate::campaign::trends::TrendSelection,
    /// The quality gates' settings.
    pub gates: gates::GateOptions,
    /// Write the calibrated robot even when a gate failed, as
    /// [`UNVERIFIED_FILE`] with the failed gates in its header.
    pub force: bool,
    /// Gauss-Newton steps the identification may take before it gives up
    /// (the convergence gate then fails).
    pub max_iterations: usize,
    /// The head's unknowns identified beside the robot's (none: the head as
    /// the manifest describes it).
    pub head: Vec<crate::identify::head::HeadParam>,
    /// The robot held at the manifest's model: only the head's unknowns
    /// are identified (`run --hold-robot`), and no calibrated robot is
    /// written.
    pub hold_robot: bool,
}

/// What `--free` frees beside the robot's parameters: `head` (every head
/// unknown), `cell` (each line's ruler yaw and flat slope, as
/// [`RunOptions::free_trends`]), `yaw`, `slope`, `LINE.yaw`, `LINE.slope`
/// (only those drifts free, [`RunOptions::trends`]) or head unknowns by
/// name. Returns the head's unknowns, whether the cell's are named (as a
/// whole or in part) and which drifts; the message names what is not one
/// of them.
pub fn parse_free(
    items: &[String],
) -> Result<(Vec<crate::identify::head::HeadParam>, bool, TrendSelection), String> {
    let mut cell = false;
    let mut trends = TrendSelection::default();
    let mut head: Vec<&str> = Vec::new();
    for i in items {
        if i == "cell" {
            cell = true;
        } else if let Some(t) = TrendName::parse(i) {
            trends.only.push(t);
        } else {
            head.push(i);
        }
    }
    // `cell` frees every line's: a name beside it adds nothing.
    if cell {
        trends.only.clear();
    }
    crate::identify::head::parse_head(&head)
        .map(|h| (h, cell || !trends.only.is_empty(), trends))
        .map_err(|e| format!("--free: {e}, cell, yaw, slope, or LINE.yaw, LINE.slope"))
}

/// Checks `--hold-robot` against what `--free` names: a held robot leaves
/// only the head's unknowns to identify, so at least one must be named.
pub fn check_hold(
    hold_robot: bool,
    head: &[crate::identify::head::HeadParam],
) -> Result<(), String> {
    if hold_robot && head.is_empty() {
        return Err("--hold-robot leaves only the head to identify: give --free head or head unknowns by name (camera_x, axis_y, ...)".into());
    }
    Ok(())
}

/// Whether each line's ruler yaw and flat slope are free: by default,
/// unless `fixed` (`--fixed-trends`); `--free cell` with `--fixed-trends`
/// asks for both and is refused with the reason.
pub fn free_trends(fixed: bool, cell: bool) -> Result<bool, String> {
    if fixed && cell {
        return Err("--free cell (or a yaw or slope) frees the lines' ruler yaw and flat slope, which --fixed-trends fixes: give one or the other".into());
    }
    Ok(!fixed)
}

/// Steps the identification takes at most by default: a campaign whose
/// errors are within the linearisation converges in 3 to 5.
pub const MAX_ITERATIONS: usize = 10;

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            overlays: false,
            progress: false,
            rank_rule: EVIDENCE_RULE,
            free_trends: true,
            trends: Default::default(),
            gates: gates::GateOptions::default(),
            force: false,
            max_iterations: MAX_ITERATIONS,
            head: Vec::new(),
            hold_robot: false,
        }
    }
}

/// Why a run failed after writing its measurements (in the output folder
/// instead of any identification file).
pub const FAILED_FILE: &str = "failed.txt";

/// The calibrated robot of a run that passed its gates.
pub const CALIBRATED_FILE: &str = "calibrated_robot.toml";

/// The calibrated robot of a run that failed a gate, written only with
/// [`RunOptions::force`].
pub const UNVERIFIED_FILE: &str = "calibrated_robot.UNVERIFIED.toml";

/// The entries a run writes into its output folder; a folder holding any
/// other is not taken (the run replaces the folder as a whole).
pub const OUTPUT_ENTRIES: &[&str] = &[
    "frames.csv",
    "steps.csv",
    "identified.json",
    CALIBRATED_FILE,
    UNVERIFIED_FILE,
    outputs::HEAD_FILE,
    outputs::HEAD_UNVERIFIED_FILE,
    "calibrated_dh.csv",
    "calibrated_robot.urdf",
    "report",
    "overlays",
    FAILED_FILE,
];

/// What the folders among [`OUTPUT_ENTRIES`] hold: the report's page and
/// plots, the overlays.
pub const NESTED_OUTPUTS: &[&str] = &[".html", ".svg", ".png"];

/// Wall time between successive calls (s).
struct Lap(Instant);

impl Lap {
    fn start() -> Lap {
        Lap(Instant::now())
    }

    /// Seconds since the previous lap (or the start).
    fn next(&mut self) -> f64 {
        let now = Instant::now();
        let s = (now - self.0).as_secs_f64();
        self.0 = now;
        s
    }
}

/// Runs the whole job and writes the outputs into `out`: frames.csv,
/// steps.csv, identified.json, calibrated_robot.toml, calibrated_dh.csv,
/// calibrated_robot.urdf (unless the model's gains are not ±1:
/// [`RunSummary::urdf_refused`] says so) and `report/index.html` with its
/// plots.
///
/// ```
/// use straightedge::{campaign, design, pipeline, synth};
///
/// // The short design with one step a line, to keep the example quick.
/// let mut d = design::short_design();
/// for line in &mut d.lines {
///     line.steps = 1;
/// }
/// let dir = tempfile::tempdir()?;
/// let options = synth::campaign::SynthOptions {
///     seed: 1,
///     ..Default::default()
/// };
/// synth::campaign::synthesize(&dir.path().join("campaign"), &d, &options)?;
/// let c = campaign::load(&dir.path().join("campaign/manifest.toml"))?;
/// let out = dir.path().join("results");
/// let r = pipeline::run(&c, &out, &pipeline::RunOptions::default())?;
/// assert_eq!(r.report, out.join("report/index.html"));
/// assert!(r.report.is_file());
/// assert!(r.summary.frames_failed.is_empty());
/// assert!(r.summary.rank > 0 && r.summary.rank < r.summary.unknowns);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn run(campaign: &Campaign, out: &Path, options: &RunOptions) -> Result<RunResult, RunError> {
    let lasers = campaign.manifest.head.lasers.len();
    let options = &RunOptions {
        head: crate::identify::head::for_head(&options.head, lasers).map_err(|why| {
            RunError::Free {
                manifest: campaign.path.clone(),
                why,
            }
        })?,
        ..options.clone()
    };
    let lines: Vec<&str> = campaign
        .lines
        .iter()
        .map(|l| l.spec.name.as_str())
        .collect();
    options.trends.check(&lines).map_err(|why| RunError::Free {
        manifest: campaign.path.clone(),
        why,
    })?;
    let folder = OutputFolder::claim(out, (OUTPUT_ENTRIES, NESTED_OUTPUTS), &campaign.inputs())?;
    let mut measurements_written = false;
    let staged = stages(
        campaign,
        folder.staging(),
        options,
        &mut measurements_written,
    )
    // An identification error names the campaign it came from.
    .map_err(|e| match e {
        RunError::Identify(source) => RunError::Identification {
            manifest: campaign.path.clone(),
            source,
        },
        e => e,
    });
    match staged {
        Ok(mut result) => {
            folder.commit()?;
            result.report = crate::report::html::index_path(out);
            Ok(result)
        }
        // The measurements explain the failure: they replace the earlier
        // result, with the reason beside them.
        // A disk that cannot be written gets nothing swapped in.
        Err(e)
            if measurements_written
                && !matches!(
                    e,
                    RunError::Write(_) | RunError::Report(ReportError::Write(_))
                ) =>
        {
            let what = match e {
                // Identified and written; only the page is missing.
                RunError::Report(_) => {
                    "This run identified the robot (identified.json, calibrated_robot.toml) \
                     but could not draw its report"
                }
                _ => {
                    "This run failed after measuring; frames.csv and steps.csv are its \
                     measurements, and it identified nothing"
                }
            };
            let text = format!("{what}.\n{}\n", crate::io::one_line(&e));
            write_atomic(&folder.staging().join(FAILED_FILE), text.as_bytes())?;
            folder.commit()?;
            Err(e)
        }
        // Nothing of this run replaces what the folder held.
        Err(e) => Err(e),
    }
}

/// Stages 4 and 5: the identification, its evaluation, and the summary
/// with the quality gates' verdict.
fn identify_and_judge(
    campaign: &Campaign,
    (measured, magnification, fused): (
        &measure::Measured,
        &measure::MagnificationUsed,
        &fusion::Fused,
    ),
    options: &RunOptions,
) -> Result<
    (
        identification::Identification,
        identification::Evaluation,
        summary::RunSummary,
    ),
    RunError,
> {
    let identification = identification::identify(campaign, fused, options)?;
    let evaluation =
        identification::evaluate(campaign, fused, &identification, options.free_trends)?;
    let mut summary = summary::summarise(&summary::StageOutputs {
        campaign,
        measured,
        magnification,
        fused,
        identification: &identification,
        evaluation: &evaluation,
        free_trends: options.free_trends,
        trends_free: options.trends.text(),
    });
    summary.verdict = gates::judge_run(
        campaign,
        (fused, &identification, &evaluation),
        &summary.log_checks,
        options,
    );
    Ok((identification, evaluation, summary))
}

/// The stages, writing into `out` (the staging folder).
fn stages(
    campaign: &Campaign,
    out: &Path,
    options: &RunOptions,
    measurements_written: &mut bool,
) -> Result<RunResult, RunError> {
    create_dir_all(out)?;
    let mut lap = Lap::start();
    let mut times = StageTimes::default();
    let measured = measure::measure_lines(campaign, out, options)?;
    times.measure_s = lap.next();
    let magnification = measure::magnification(campaign, &measured);
    let fused = fusion::fuse_lines(
        campaign,
        &measured,
        &magnification,
        (options.free_trends, options.hold_robot),
        &options.trends,
    );
    times.fuse_s = lap.next();
    outputs::write_measurements(out, &measured.frames, &fused.steps)?;
    *measurements_written = true;
    // The laser heights alone would still give z steps, but a calibration
    // without a single frame measured is no calibration of this method.
    if measured.measurements().is_empty() {
        return Err(RunError::NoSteps(format!(
            "{}: no frame was measured (frames.csv lists why each failed)",
            campaign.path.display()
        )));
    }
    times.write_s = lap.next();
    let (identification, evaluation, mut summary) =
        identify_and_judge(campaign, (&measured, &magnification, &fused), options)?;
    times.identify_s = lap.next();
    summary.calibrated_file = outputs::write_identification(
        campaign,
        out,
        &identification,
        &summary.verdict,
        options.force,
    )?;
    // The exports go with the verified file only.
    if summary.calibrated_file.as_deref() == Some(CALIBRATED_FILE) {
        summary.urdf_refused = outputs::write_exports(campaign, out, &identification)?.urdf_refused;
    }
    times.write_s += lap.next();
    summary.times = times;
    let mut result = RunResult {
        frames: measured.frames,
        overlays: measured.overlays,
        steps: fused.steps,
        series: fused.series,
        identified: identification.identified,
        calibrated: identification.calibrated,
        line_errors: evaluation.lines,
        summary,
        report: crate::report::html::index_path(out),
    };
    // Only the report from here on: the summary is not a stage.
    lap.next();
    result.report = write_report(campaign, &result, out)?;
    result.summary.times.report_s = lap.next();
    Ok(result)
}
