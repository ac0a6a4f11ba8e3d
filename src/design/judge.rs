//! Identifiability of a campaign design before anything is measured: the
//! relative-move Jacobian of the design's poses (nominal inverse
//! kinematics, or a campaign's logged axis angles), its rank, and the
//! combinations of DH parameters it cannot see — against the rank that
//! relative position moves of the same head points allow at all, computed
//! from random pose pairs.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::campaign::{Axis, CampaignError, default_points, load};
use crate::design::catalogue::{Design, default_head};
use crate::design::plan::{Plan, solve_plan};
pub use crate::design::rows::Rows;
use crate::design::rows::{frame_rows, rows_for, trends};
use crate::identify::relative::{
    HeadModel, NOISE_RULE, STRUCTURAL_CUT, Series, SeriesFrame, SeriesProblem, base_axes,
    typical_errors,
};
use crate::identify::{
    ColumnScaling, IdentifyError, Observability, RankRule, RelativeProblem, RelativeStep,
    identifiability,
};
use crate::robot::config::{Clearance, PathCheck, check_path};
use crate::robot::{ParamSet, Robot, preset};

pub use super::describe::{refusal_text, report_text};

/// Largest inclination of a fixture the head is assumed to work on (deg).
pub const MAX_TILT_DEG: f64 = 20.0;

/// Random pose pairs that stand for "any two poses": far more rows than
/// unknowns, so their rank is the rank relative moves allow.
pub const RANDOM_PAIRS: usize = 2000;

/// Random edges that stand for "any edges the head can measure".
pub const RANDOM_EDGES: usize = 30;

/// Random poses along each random edge (place, yaw, wrist).
pub const POSES_PER_EDGE: usize = 8;

/// The report of `straightedge observe`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ObserveReport {
    /// What was analysed.
    pub design: String,
    /// Steps (pose pairs).
    pub steps: usize,
    /// 1σ of the graduations' positions assumed along the ruler (µm).
    pub graduation_sigma_um: f64,
    /// Rows (x, y of the camera point and z of each laser per step).
    pub rows: usize,
    /// Which measurements the design is judged with.
    #[serde(default)]
    pub measured: Rows,
    /// Whether each line's ruler yaw and flat slope were left free.
    #[serde(default)]
    pub free_trends: bool,
    /// Where only some were (`--free y1.yaw,slope`), which, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trends_free: Option<String>,
    /// The robot held at its model (`--hold-robot`): only the head's
    /// unknowns judged.
    #[serde(default)]
    pub robot_held: bool,
    /// Unknowns (the 24 DH parameters).
    pub unknowns: usize,
    /// Rank of the design with the noise a real campaign has: directions
    /// fixed to [`NOISE_FRACTION`](crate::identify::relative::NOISE_FRACTION) of a typical error by rows of σ
    /// 0.04 µm (x, y from the frames) and 0.8 µm (z from the lasers).
    pub rank: usize,
    /// The same for random pose pairs of the same points: what relative
    /// position moves can reach at that noise.
    pub max_rank: usize,
    /// Structural rank of the design (relative cut [`STRUCTURAL_CUT`], unit-norm
    /// columns: exact arithmetic).
    pub structural_rank: usize,
    /// Structural rank of random pose pairs: what relative position moves
    /// of these points can ever see.
    pub structural_max_rank: usize,
    /// Rank at the noise and structural of random edges this head can
    /// measure, level or on fixtures inclined up to ±20° (the camera square
    /// to the plate; any place, height, yaw, wrist), poses compared along
    /// their own edge: what a design with these straight edges can reach.
    pub reachable_rank: [usize; 2],
    /// The same with level edges only (the tool pointing straight down, as
    /// in the paper).
    #[serde(default)]
    pub level_rank: [usize; 2],
    /// What no edge shows at the noise (the reachable set's null space).
    #[serde(default)]
    pub reachable_null_space: Vec<String>,
    /// Whether the camera point lies on the tool axis (flange z).
    #[serde(default)]
    pub camera_on_axis: bool,
    /// Parameters the design determines alone.
    pub identified: Vec<String>,
    /// What it cannot see, by name.
    pub null_space: Vec<String>,
    /// With each line's ruler yaw and flat slope free: the directions the
    /// same lines determine at the noise with them fixed and not with them
    /// free — what freeing the cell costs, confounded with the lines' yaws
    /// and slopes (empty with them fixed).
    #[serde(default)]
    pub cell_cost: Vec<String>,
    /// O1–O5 over the kept directions.
    pub observability: Observability,
    /// Singular values of the design (typical-error columns, rows in σ),
    /// descending.
    pub singular_values: Vec<f64>,
    /// Per line: its configuration, least margins to the singularities and
    /// limits, and (for measured logs) what a controller would refuse.
    #[serde(default)]
    pub lines: Vec<LineConfig>,
}

/// One line's configuration check.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LineConfig {
    /// Line name.
    pub name: String,
    /// Configuration, least margins and problems.
    pub check: PathCheck,
}

/// The configuration checks of named lines of axis values.
fn line_configs<'a>(
    robot: &Robot,
    lines: impl Iterator<Item = (&'a str, &'a [Vec<f64>])>,
) -> Vec<LineConfig> {
    lines
        .filter_map(|(name, qs)| {
            let check = check_path(robot, qs, &Clearance::default()).ok()?;
            Some(LineConfig {
                name: name.to_string(),
                check,
            })
        })
        .collect()
}

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    /// The design cannot be reached.
    #[error("{0}")]
    Ik(String),
    /// The campaign cannot be loaded.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// The identification failed.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// A head unknown the head does not have, or a line the design
    /// does not have.
    #[error("--free: {0}")]
    Free(String),
}

/// `options` for `head`: its unknowns fitted to the head's lasers
/// ([`crate::identify::head::for_head`]), the lasers' noise its sensors'
/// where none is given, its optical axis' tilt, its named lines checked
/// against `lines`.
fn for_head(
    options: &ObserveOptions,
    head: &crate::campaign::Head,
    lines: &[DesignLine],
) -> Result<ObserveOptions, ObserveError> {
    let lasers = head.lasers.len().max(1);
    let names: Vec<&str> = lines.iter().map(|l| l.3.as_str()).collect();
    options.trends.check(&names).map_err(ObserveError::Free)?;
    let laser_sigma_um = if options.laser_sigma_um.is_empty() {
        head.lasers.iter().map(|l| l.sigma_mm() * 1e3).collect()
    } else {
        options.laser_sigma_um.clone()
    };
    Ok(ObserveOptions {
        laser_sigma_um,
        axis_rad: head.optical_axis_rad(),
        head: crate::identify::head::for_head(&options.head, lasers).map_err(ObserveError::Free)?,
        ..options.clone()
    })
}

/// How `observe` judges a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObserveOptions {
    /// 1σ of the ruler's graduation positions (µm): 0 for a ruler read with
    /// its calibration certificate. Nonzero, each graduation's error is an
    /// unknown shared by the frames that read it, as `run` takes an
    /// uncertified rule (graduations of 1 mm pitch, 0 under each line's
    /// first frame).
    pub graduation_sigma_um: f64,
    /// Which of the head's measurements count.
    pub rows: Rows,
    /// Each line's ruler yaw on the plate and flat slope free too, as
    /// `run` takes them by default.
    pub free_trends: bool,
    /// Which lines' yaw and slope, where `free_trends`, as `run --free
    /// y1.yaw,slope` (empty: every line's).
    #[serde(default)]
    pub trends: crate::campaign::trends::TrendSelection,
    /// Each laser's 1σ per reading (µm); empty: the head's sensors' own
    /// (filled in from the design's or the campaign's head).
    #[serde(default)]
    pub laser_sigma_um: Vec<f64>,
    /// The head's unknowns judged beside the robot's, as `run --free`
    /// (the frames' image parts are not known before a campaign, so the
    /// magnification's column is zero here).
    #[serde(default)]
    pub head: Vec<crate::identify::head::HeadParam>,
    /// The robot held at its model: only the head's (and the cell's)
    /// unknowns are judged, as `run --hold-robot`.
    #[serde(default)]
    pub hold_robot: bool,
    /// The judged head's optical-axis tilt (rad, flange x and y
    /// components), with which the lean of its views is computed: always
    /// the design's or the campaign's head's, which replaces any value
    /// given here (public only so that the options can be written as a
    /// struct literal).
    #[serde(skip)]
    pub axis_rad: [f64; 2],
}

impl Default for ObserveOptions {
    /// A certified rule, every row, each line's yaw and slope free (as
    /// `run` by default), no head unknowns.
    fn default() -> Self {
        ObserveOptions {
            graduation_sigma_um: 0.0,
            rows: Rows::default(),
            free_trends: true,
            trends: Default::default(),
            laser_sigma_um: Vec::new(),
            head: Vec::new(),
            hold_robot: false,
            axis_rad: [0.0; 2],
        }
    }
}

/// Rank and report of independent pose pairs for the two head points.
fn analyse(
    robot: &Robot,
    points: &[Vector3<f64>],
    steps: &[RelativeStep],
) -> Result<Judged, IdentifyError> {
    let set = ParamSet::geometric(robot);
    let problem = RelativeProblem {
        model: HeadModel {
            nominal: robot,
            set: &set,
            points_m: points.to_vec(),
            head: Vec::new(),
            axis_rad: [0.0; 2],
        },
        steps,
    };
    judge(&problem.factor(&vec![0.0; set.len()])?, &set, &[])
}

/// One line of a design: its axis, its plate's axes (base frame), the
/// joint values of its frames and its name.
type DesignLine = (Axis, Matrix3<f64>, Vec<Vec<f64>>, String);

/// Rank and report of lines of frames (each its own offsets), as `run`
/// identifies them: consecutive steps share a frame.
fn analyse_lines(
    robot: &Robot,
    points: &[Vector3<f64>],
    lines: &[DesignLine],
    options: &ObserveOptions,
) -> Result<Judged, IdentifyError> {
    analyse_lines_on(robot, points, lines, options, &MarkRule::default())
}

/// How each line's frames are placed on the rule: the pitch, per line its
/// first graduation and the direction of growing numbers along its axis
/// (empty: 0, and the line's motion), and the certificate (its marks are
/// not unknowns).
#[derive(Default)]
struct MarkRule<'a> {
    pitch_mm: Option<f64>,
    first_marks: Vec<i64>,
    signs: Vec<f64>,
    certificate: Option<&'a crate::campaign::certificate::Certificate>,
}

/// [`analyse_lines`] with the frames placed on the rule by `rule`.
fn analyse_lines_on(
    robot: &Robot,
    points: &[Vector3<f64>],
    lines: &[DesignLine],
    options: &ObserveOptions,
    rule: &MarkRule<'_>,
) -> Result<Judged, IdentifyError> {
    let rows = options.rows;
    // An uncertified rule's graduations are unknowns of their own, as
    // `run` takes them.
    let free_marks = options.graduation_sigma_um > 0.0;
    let series: Vec<Series> = lines
        .iter()
        .enumerate()
        .map(|(i, (axis, plate, qs, name))| {
            let marks = if free_marks {
                design_marks(robot, &points[0], (*axis, plate), qs, (rule, i))
            } else {
                vec![None; qs.len()]
            };
            let frame = frame_rows((points.len(), &options.laser_sigma_um), rows, *axis);
            Series {
                frames: qs
                    .iter()
                    .zip(marks)
                    .map(|(q, mark)| SeriesFrame {
                        q_rad: q.clone(),
                        rows: frame.clone(),
                        mark,
                    })
                    .collect(),
                axes: *plate,
                trends: trends((options.free_trends, &options.trends), Some(name), *axis),
                along: axis.component(),
                // The line's focus, which a series per height keeps.
                focus_q_rad: options.hold_robot.then(|| qs.first().cloned()).flatten(),
            }
        })
        .collect();
    if options.hold_robot {
        let (held, _) = crate::identify::held::held_series(robot, &points[0], series);
        return analyse_series(robot, points, &held, options);
    }
    analyse_series(robot, points, &series, options)
}

/// The uncertified graduation each frame of line `line` reads: counted
/// with the nominal model along the line's axis in the direction of
/// growing numbers from the line's first graduation (by default 1 mm
/// apart, 0 under the first frame, numbers growing with the motion).
fn design_marks(
    robot: &Robot,
    camera: &Vector3<f64>,
    (axis, plate): (Axis, &Matrix3<f64>),
    qs: &[Vec<f64>],
    (rule, line): (&MarkRule<'_>, usize),
) -> Vec<Option<crate::identify::series::FreeMark>> {
    let along = |q: &Vec<f64>| -> Option<f64> {
        Some(
            plate
                .tr_mul(&robot.point(q, camera).ok()?)
                .dot(&axis.unit()),
        )
    };
    let first = qs.first().and_then(along);
    let last = qs.last().and_then(along);
    let sign = rule
        .signs
        .get(line)
        .copied()
        .unwrap_or(match (first, last) {
            (Some(a), Some(b)) if b < a => -1.0,
            _ => 1.0,
        });
    let first_mark = rule.first_marks.get(line).copied().unwrap_or(0);
    let pitch_m = rule
        .pitch_mm
        .unwrap_or(crate::optics::RulerSpec::default().pitch_mm)
        * 1e-3;
    let certified = |m: i64| rule.certificate.and_then(|c| c.mark(m)).is_some();
    qs.iter()
        .map(|q| {
            let s = sign * (along(q)? - first?);
            let mark = first_mark.checked_add((s / pitch_m).round() as i64)?;
            (!certified(mark)).then_some(crate::identify::series::FreeMark { mark, sign })
        })
        .collect()
}

/// A design's report at the measurement noise and in exact arithmetic.
type Judged = (
    crate::identify::Identifiability,
    crate::identify::Identifiability,
);

/// Both judgments of one factor: at the noise (typical-error columns,
/// the noise rule) and in exact arithmetic (unit-norm columns, cut 1e-6).
fn judge(
    f: &crate::identify::TriangularFactor,
    set: &ParamSet,
    head: &[crate::identify::head::HeadParam],
) -> Result<Judged, IdentifyError> {
    let mut names = set.names();
    names.extend(head.iter().map(|p| p.name().to_string()));
    let mut typical = typical_errors(set);
    typical.extend(head.iter().map(|p| p.typical()));
    Ok((
        identifiability(
            f,
            &names,
            &NOISE_RULE,
            &ColumnScaling::Given(typical),
            Some(1.0),
        )?,
        identifiability(
            f,
            &names,
            &RankRule::Relative(STRUCTURAL_CUT),
            &ColumnScaling::UnitNorm,
            Some(1.0),
        )?,
    ))
}

/// The rank relative moves of `points` allow: [`RANDOM_PAIRS`] random pose pairs over
/// the joint ranges (seeded).
pub fn max_rank(robot: &Robot, points: &[Vector3<f64>]) -> Result<usize, IdentifyError> {
    Ok(random_pairs(robot, points, &ObserveOptions::default())?
        .1
        .rank)
}

/// Random pose pairs; with `Rows::Along` every other pair reads x, the
/// others y.
fn random_pairs(
    robot: &Robot,
    points: &[Vector3<f64>],
    options: &ObserveOptions,
) -> Result<Judged, IdentifyError> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0b5e_47e5);
    let mut q = || -> Vec<f64> {
        (0..robot.dof())
            .map(|_| rng.random_range(-2.5..2.5))
            .collect()
    };
    let steps: Vec<RelativeStep> = (0..RANDOM_PAIRS)
        .map(|i| RelativeStep {
            q_from_rad: q(),
            q_to_rad: q(),
            rows: rows_for(
                (points.len(), &options.laser_sigma_um),
                options.rows,
                if i % 2 == 0 { Axis::X } else { Axis::Y },
            ),
            axes: base_axes(),
            focus_q_rad: None,
        })
        .collect();
    analyse(robot, points, &steps)
}

/// Random lines the head can measure: [`RANDOM_EDGES`] straight edges, each along x or y
/// at a random place and height on the plate, inclined by up to
/// `max_tilt_deg` about its own axis (0: level), and [`POSES_PER_EDGE`] random poses along
/// each (camera square to the plate, any yaw, either wrist): one series per
/// edge, its offsets (and free trends) eliminated as `run` does — a move is
/// measured on one edge; a move between two edges would need their
/// offsets, which nothing measures. Rows in the edge's plate axes.
fn reachable_series(
    robot: &Robot,
    points: &[Vector3<f64>],
    max_tilt_deg: f64,
    options: &ObserveOptions,
) -> Result<Vec<Series>, ObserveError> {
    use crate::design::catalogue::{LineDesign, line_joints};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0ea_c4ab);
    let mut out = Vec::new();
    let mut tried = 0;
    for _ in 0..200 {
        // Enough edges, or so few reachable that more tries will not help.
        if out.len() >= RANDOM_EDGES || (tried >= 60 && out.len() < 3) {
            break;
        }
        tried += 1;
        let axis = if rng.random_range(0.0..1.0) < 0.5 {
            Axis::X
        } else {
            Axis::Y
        };
        let tilt_deg = if max_tilt_deg > 0.0 {
            rng.random_range(-max_tilt_deg..=max_tilt_deg)
        } else {
            0.0
        };
        let start = [
            rng.random_range(0.6..1.2),
            rng.random_range(-0.4..0.4),
            rng.random_range(0.0..0.45),
        ];
        let mut frames = Vec::new();
        for _ in 0..POSES_PER_EDGE {
            // A place along the edge (the inclined plate rises across the
            // edge, so the edge itself stays level).
            let along = rng.random_range(-0.2..0.2);
            let mut p = start;
            p[if axis == Axis::X { 0 } else { 1 }] += along;
            let pose = LineDesign {
                name: "random".into(),
                axis,
                start_m: p,
                steps: 0,
                step_mm: 10.0,
                yaw_deg: rng.random_range(0.0..360.0),
                wrist_flipped: rng.random_range(0.0..1.0) < 0.5,
                yaw_swing_deg: 0.0,
                tilt_deg,
                height_swing_mm: 0.0,
            };
            // Poses out of reach are skipped: the design space is what the
            // arm reaches.
            if let Ok(q) = line_joints(robot, &pose) {
                let rows = frame_rows((points.len(), &options.laser_sigma_um), options.rows, axis);
                frames.extend(q.into_iter().map(|q| SeriesFrame {
                    q_rad: q,
                    rows: rows.clone(),
                    mark: None,
                }));
            }
        }
        if frames.len() < 2 {
            continue;
        }
        out.push(Series {
            frames,
            axes: axis.rotation(tilt_deg.to_radians()),
            trends: trends((options.free_trends, &options.trends), None, axis),
            along: axis.component(),
            focus_q_rad: None,
        });
    }
    if out.len() < 10 {
        return Err(ObserveError::Ik(format!(
            "only {} of {tried} random edges over the plate are reachable (axis ranges, configuration, clearance)",
            out.len()
        )));
    }
    Ok(out)
}

/// Rank and report of series of frames.
/// `series` with every row's measured value the nominal model's place of
/// its point, in the series' axes (m).
fn at_nominal_places(
    robot: &Robot,
    points: &[Vector3<f64>],
    series: &[Series],
) -> Result<Vec<Series>, IdentifyError> {
    let kin = robot.kinematics();
    let mut frames = crate::robot::Frames::default();
    let mut out = series.to_vec();
    let mut index = 0;
    for s in &mut out {
        for f in &mut s.frames {
            kin.frames_into(&f.q_rad, &mut frames)
                .map_err(|source| IdentifyError::Measurement { index, source })?;
            index += 1;
            let Some(flange) = frames.frames.last() else {
                continue;
            };
            for r in &mut f.rows {
                if let Some(p) = points.get(r.point) {
                    r.measured_m = s.axes.tr_mul(&flange.point(p))[r.component.index()];
                }
            }
        }
    }
    Ok(out)
}

fn analyse_series(
    robot: &Robot,
    points: &[Vector3<f64>],
    series: &[Series],
    options: &ObserveOptions,
) -> Result<Judged, IdentifyError> {
    let head = &options.head;
    let set = ParamSet::geometric_unless_held(robot, options.hold_robot);
    // A design has no measurements: its rows read the nominal places, for
    // the free drift's turn regresses on the places measured.
    let series = &at_nominal_places(robot, points, series)?;
    let problem = SeriesProblem {
        model: HeadModel {
            nominal: robot,
            set: &set,
            points_m: points.to_vec(),
            head: head.to_vec(),
            axis_rad: options.axis_rad,
        },
        series,
    };
    let unknowns = problem.model.unknowns();
    judge(&problem.factor(&vec![0.0; unknowns])?, &set, head)
}

fn report(
    name: &str,
    robot: &Robot,
    points: &[Vector3<f64>],
    lines: &[DesignLine],
    options: &ObserveOptions,
) -> Result<ObserveReport, ObserveError> {
    let rows = options.rows;
    let (id, exact) = analyse_lines(robot, points, lines, options)?;
    let (random, random_exact) = random_pairs(robot, points, options)?;
    let judge_reach = |max_tilt_deg: f64| -> Result<Judged, ObserveError> {
        let mut reach = reachable_series(robot, points, max_tilt_deg, options)?;
        if options.hold_robot {
            reach = crate::identify::held::held_series(robot, &points[0], reach).0;
        }
        Ok(analyse_series(robot, points, &reach, options)?)
    };
    let (reach, reach_exact) = judge_reach(MAX_TILT_DEG)?;
    let reachable_rank = [reach.rank, reach_exact.rank];
    let (level, level_exact) = judge_reach(0.0)?;
    let level_rank = [level.rank, level_exact.rank];
    let cell_cost = if options.free_trends {
        let fixed = ObserveOptions {
            free_trends: false,
            ..options.clone()
        };
        let (fixed, _) = analyse_lines(robot, points, lines, &fixed)?;
        (crate::identify::lost_directions(&fixed, &id)?.into_iter())
            .map(|c| c.text)
            .collect()
    } else {
        Vec::new()
    };
    Ok(ObserveReport {
        design: name.to_string(),
        measured: rows,
        steps: lines.iter().map(|l| l.2.len().saturating_sub(1)).sum(),
        graduation_sigma_um: options.graduation_sigma_um,
        free_trends: options.free_trends,
        trends_free: options.trends.text(),
        robot_held: options.hold_robot,
        rows: id.rows,
        unknowns: id.parameters.len(),
        rank: id.rank,
        max_rank: random.rank,
        structural_rank: exact.rank,
        structural_max_rank: random_exact.rank,
        reachable_rank,
        level_rank,
        reachable_null_space: reach.null_space.iter().map(|c| c.text.clone()).collect(),
        camera_on_axis: points.first().is_some_and(|p| p.x.hypot(p.y) < 1e-9),
        identified: id
            .identified_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        null_space: id.null_space.iter().map(|c| c.text.clone()).collect(),
        cell_cost,
        observability: id.observability,
        singular_values: id.singular_values.clone(),
        lines: Vec::new(),
    })
}

/// A built-in design on the KR-15/2 with the synthetic campaigns' head;
/// `graduation_sigma_um`: 1σ of the ruler's graduation positions (0 for a
/// ruler read with its calibration certificate); `rows`: which of the
/// head's measurements count.
///
/// # Example
///
/// The paper's lines (shortened) with every measurement: rows come from the
/// design's poses alone, no frame is needed. Relative moves never see a
/// constant offset of the whole chain, so some of the 24 DH parameters stay
/// hidden, and what the design sees can never exceed what random pose
/// pairs of the same points see:
///
/// ```
/// use straightedge::design::{ObserveOptions, from_design, short_design};
///
/// let report = from_design(&short_design(), &ObserveOptions::default())?;
/// assert_eq!(report.unknowns, 24);
/// assert!(report.rank > 0 && report.rank <= report.structural_rank);
/// assert!(report.structural_rank <= report.structural_max_rank);
/// assert!(report.structural_max_rank < 24);
/// # Ok::<(), straightedge::design::ObserveError>(())
/// ```
pub fn from_design(
    design: &Design,
    options: &ObserveOptions,
) -> Result<ObserveReport, ObserveError> {
    let plan = Plan {
        path: design.name.clone().into(),
        name: design.name.clone(),
        robot_ref: "kr15-2".into(),
        robot: preset::kr15_2(),
        head: default_head(),
        design: design.clone(),
        clearance: Clearance::default(),
    };
    from_plan(&plan, options)
}

/// A plan on its own robot and head: every line solved and checked at
/// its clearance (refused lines are the error), then judged like a
/// built-in design.
pub fn from_plan(plan: &Plan, options: &ObserveOptions) -> Result<ObserveReport, ObserveError> {
    let points = default_points(&plan.robot, &plan.head);
    let qs = solve_plan(plan).map_err(|refused| ObserveError::Ik(refusal_text(plan, &refused)))?;
    let design = &plan.design;
    let lines: Vec<DesignLine> = design
        .lines
        .iter()
        .zip(qs)
        .map(|(l, q)| (l.axis, l.plate_axes(), q, l.name.clone()))
        .collect();
    let options = &for_head(options, &plan.head, &lines)?;
    let mut r = report(&design.name, &plan.robot, &points, &lines, options)?;
    r.lines = line_configs(
        &plan.robot,
        design
            .lines
            .iter()
            .zip(&lines)
            .map(|(l, d)| (l.name.as_str(), d.2.as_slice())),
    );
    Ok(r)
}

/// A campaign's own poses, from its controller logs (frames not needed).
pub fn from_manifest(path: &Path, options: &ObserveOptions) -> Result<ObserveReport, ObserveError> {
    let c = load(path)?;
    let points = default_points(&c.robot, &c.manifest.head);
    let lines = campaign_lines(&c);
    let options = &for_head(options, &c.manifest.head, &lines)?;
    // The manifest's robot and poses are the cause of anything that fails.
    let mut r = report(
        &path.display().to_string(),
        &c.robot,
        &points,
        &lines,
        options,
    )
    .map_err(|e| match e {
        ObserveError::Ik(why) => ObserveError::Ik(format!(
            "{}: {why} (robot {})",
            path.display(),
            c.manifest.robot
        )),
        ObserveError::Identify(i) => ObserveError::Ik(format!("{}: {i}", path.display())),
        e => e,
    })?;
    r.lines = line_configs(
        &c.robot,
        c.lines
            .iter()
            .zip(&lines)
            .map(|(l, d)| (l.spec.name.as_str(), d.2.as_slice())),
    );
    Ok(r)
}

/// A campaign's lines as the judge takes them: axis, plate axes, the
/// logged axis values (rad) and the name.
fn campaign_lines(c: &crate::campaign::Campaign) -> Vec<DesignLine> {
    c.lines
        .iter()
        .map(|l| {
            (
                l.spec.axis,
                l.spec.plate_axes(),
                l.controller.iter().map(|r| r.q_rad()).collect(),
                l.spec.name.clone(),
            )
        })
        .collect()
}

/// The rank at the noise `observe --manifest` predicts for a loaded
/// campaign's logged poses (the figure `run`'s rank gate starts from).
pub fn predicted_rank(
    c: &crate::campaign::Campaign,
    options: &ObserveOptions,
) -> Result<usize, ObserveError> {
    let points = default_points(&c.robot, &c.manifest.head);
    let lines = campaign_lines(c);
    let options = &for_head(options, &c.manifest.head, &lines)?;
    // The frames on the campaign's own rule, as `run` places them.
    let rule = MarkRule {
        pitch_mm: Some(c.ruler.pitch_mm),
        first_marks: c.lines.iter().map(|l| l.spec.first_mark).collect(),
        signs: c.lines.iter().map(|l| l.spec.step_mm.signum()).collect(),
        certificate: c.certificate.as_ref(),
    };
    Ok(analyse_lines_on(&c.robot, &points, &lines, options, &rule)?
        .0
        .rank)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_judged_heads_own_tilt_leans_its_views() {
        // Whatever the options carry, the head's tilt (mrad → rad) is the
        // one its views lean with.
        let mut head = default_head();
        head.optical_axis_mrad = [1.5, -2.0];
        let given = ObserveOptions {
            axis_rad: [9.0; 2],
            ..Default::default()
        };
        let o = for_head(&given, &head, &[]).unwrap();
        approx::assert_abs_diff_eq!(o.axis_rad[0], 1.5e-3, epsilon = 1e-15);
        approx::assert_abs_diff_eq!(o.axis_rad[1], -2.0e-3, epsilon = 1e-15);
    }
}
