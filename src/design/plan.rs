//! Plans for the user's own cell: a robot (built-in, robot file or URDF),
//! the head, the plate and the lines to step along, read from TOML
//! (docs/FORMATS.md). A plan becomes a [`Design`] whose every pose is
//! solved and checked as the controller would run it
//! ([`super::catalogue::line_joints_with`]), and a KUKA program
//! ([`super::krl`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::catalogue::{Design, LineDesign, LineError, default_head, line_joints_with};
use crate::campaign::{Axis, Head, LineSpec, Manifest};
use crate::robot::Robot;
use crate::robot::config::Clearance;

/// Why a plan cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The file cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The plan.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a plan (TOML error with its line, or a bad value).
    #[error("{path}: {problem}")]
    Invalid {
        /// The plan.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The plan's robot cannot be loaded.
    #[error("{path}: robot: {source}")]
    Robot {
        /// The plan.
        path: PathBuf,
        /// Why.
        source: crate::robot::RobotError,
    },
}

/// The wrist configuration a line starts in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Wrist {
    /// A5 positive on a KUKA (Status bit 2 clear).
    #[default]
    Normal,
    /// A5 negative (Status bit 2 set).
    Flipped,
}

/// The plate the rulers lie on: line starts are given on it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateSpec {
    /// The plate's origin in the robot's base frame (mm): line starts are
    /// offsets from it, heights above it.
    #[serde(default)]
    pub origin_mm: [f64; 3],
}

/// One line of a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanLine {
    /// Name: the line's folder and file names.
    pub name: String,
    /// Base axis of the ruler and the steps.
    pub axis: Axis,
    /// Camera point at the first frame, on the plate (x, y from its origin,
    /// mm).
    pub start_mm: [f64; 2],
    /// Camera point above the plate's origin (mm): a ruler on gauge blocks.
    #[serde(default)]
    pub height_mm: f64,
    /// Steps (frames − 1).
    pub steps: usize,
    /// Step along the axis (mm, signed).
    pub step_mm: f64,
    /// Tool yaw about the vertical (deg); 0: flange x along base x.
    #[serde(default)]
    pub yaw_deg: f64,
    /// The wrist configuration.
    #[serde(default)]
    pub wrist: Wrist,
    /// Frames alternately yawed by ± this about the optical axis (deg).
    #[serde(default)]
    pub yaw_swing_deg: f64,
    /// The plate's inclination about the line's axis (deg).
    #[serde(default)]
    pub tilt_deg: f64,
    /// Frames 2 and 3 of every four raised by this (mm): turns at two
    /// heights, for the optical axis' tilt (level plates only).
    #[serde(default)]
    pub height_swing_mm: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    name: Option<String>,
    robot: String,
    #[serde(default)]
    plate: PlateSpec,
    clearance: Option<Clearance>,
    head: Option<Head>,
    line: Vec<PlanLine>,
}

/// A plan, resolved: the robot loaded, the lines placed in the base frame.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The plan's file (or a name for a built-in plan).
    pub path: PathBuf,
    /// Name (the program's and the design's).
    pub name: String,
    /// How the plan names its robot (a built-in name or a path as given).
    pub robot_ref: String,
    /// The robot.
    pub robot: Robot,
    /// The head on its flange.
    pub head: Head,
    /// The lines, in the base frame.
    pub design: Design,
    /// The clearance every pose keeps from the singularities.
    pub clearance: Clearance,
}

/// Most lines and steps a plan may have (a day at the robot).
const MAX_LINES: usize = 200;
const MAX_STEPS: usize = 10_000;

fn invalid(path: &Path, problem: impl Into<String>) -> PlanError {
    PlanError::Invalid {
        path: path.to_path_buf(),
        problem: problem.into(),
    }
}

/// Reads a plan; a relative robot path is taken from the plan's folder.
/// `robot_override` (a built-in name or a path) replaces the plan's robot.
pub fn load_plan(path: &Path, robot_override: Option<&str>) -> Result<Plan, PlanError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlanError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: PlanFile = toml::from_str(&text).map_err(|e| {
        let line = crate::robot::file::line_of(&text, e.span());
        invalid(path, format!("not a plan: {}{line}", e.message().trim()))
    })?;
    // The plan's robot path is relative to the plan, an override to the
    // current folder.
    let (robot_ref, robot) = match robot_override {
        Some(r) => (r.to_string(), crate::robot::tools::load_any(r)),
        None => (file.robot.clone(), resolve_robot(path, &file.robot)),
    };
    let robot = robot.map_err(|source| PlanError::Robot {
        path: path.to_path_buf(),
        source,
    })?;
    let mut robot = robot;
    let head = file.head.clone().unwrap_or_else(default_head);
    // The camera point is the TCP the lines are planned for.
    robot.tool_m = head.camera_point_m().into();
    head.check()
        .map_err(|e| invalid(path, format!("head: {e}")))?;
    let clearance = file.clearance.unwrap_or_default();
    let c = &clearance;
    let within = |v: f64, hi: f64| v.is_finite() && (0.0..=hi).contains(&v);
    if !(within(c.wrist_deg, 45.0) && within(c.elbow_deg, 45.0) && within(c.shoulder_mm, 1000.0)) {
        return Err(invalid(
            path,
            "clearance: wrist_deg and elbow_deg must lie within 0–45, shoulder_mm within 0–1000",
        ));
    }
    let design = design_of(path, &file)?;
    Ok(Plan {
        path: path.to_path_buf(),
        name: file.name.unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        }),
        robot_ref,
        robot,
        head,
        design,
        clearance,
    })
}

/// A built-in name as it is, a path relative to the plan's folder.
fn resolve_robot(plan: &Path, r: &str) -> Result<Robot, crate::robot::RobotError> {
    if crate::robot::preset::by_name(r).is_some() {
        return crate::robot::tools::load_any(r);
    }
    let p = Path::new(r);
    let p = if p.is_relative() {
        plan.parent().unwrap_or(Path::new(".")).join(p)
    } else {
        p.to_path_buf()
    };
    crate::robot::tools::load_any(&p.to_string_lossy())
}

fn design_of(path: &Path, file: &PlanFile) -> Result<Design, PlanError> {
    if file.line.is_empty() || file.line.len() > MAX_LINES {
        return Err(invalid(
            path,
            format!("line: between 1 and {MAX_LINES} [[line]] tables"),
        ));
    }
    let o = file.plate.origin_mm;
    if o.iter().any(|v| !v.is_finite() || v.abs() > 5000.0) {
        return Err(invalid(
            path,
            "plate.origin_mm: must be finite and within ±5000 mm",
        ));
    }
    let mut lines = Vec::with_capacity(file.line.len());
    for (i, l) in file.line.iter().enumerate() {
        let at = |field: &str, why: &str| {
            invalid(
                path,
                format!("line[{}] `{}`: {field}: {why}", i + 1, l.name),
            )
        };
        let safe = !l.name.is_empty()
            && l.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !safe {
            return Err(at(
                "name",
                "letters, digits, _ and - only (it names folders and KRL variables)",
            ));
        }
        if file.line[..i]
            .iter()
            .any(|m| m.name.eq_ignore_ascii_case(&l.name))
        {
            return Err(at("name", "used by an earlier line"));
        }
        if l.steps == 0 || l.steps > MAX_STEPS {
            return Err(at("steps", &format!("must lie within 1–{MAX_STEPS}")));
        }
        let finite = |v: f64, lim: f64| v.is_finite() && v.abs() <= lim;
        if !finite(l.step_mm, 1000.0) || l.step_mm == 0.0 {
            return Err(at("step_mm", "must be non-zero and within ±1000"));
        }
        if !l.start_mm.iter().all(|v| finite(*v, 5000.0)) || !finite(l.height_mm, 2000.0) {
            return Err(at(
                "start_mm / height_mm",
                "must be finite and within ±5000 / ±2000 mm",
            ));
        }
        if !finite(l.yaw_deg, 720.0) || !finite(l.yaw_swing_deg, 45.0) || !finite(l.tilt_deg, 45.0)
        {
            return Err(at(
                "yaw_deg / yaw_swing_deg / tilt_deg",
                "must lie within ±720 / ±45 / ±45",
            ));
        }
        if l.tilt_deg != 0.0 && l.yaw_swing_deg != 0.0 {
            return Err(at(
                "yaw_swing_deg",
                "a yaw swing on an inclined plate turns about the plate's normal, which a LIN_REL in base coordinates cannot express: use one or the other",
            ));
        }
        if !finite(l.height_swing_mm, 5.0) {
            return Err(at("height_swing_mm", "must lie within ±5 mm"));
        }
        if l.tilt_deg != 0.0 && l.height_swing_mm != 0.0 {
            return Err(at(
                "height_swing_mm",
                "a height swing on an inclined plate would leave the plate's plane: use one or the other",
            ));
        }
        lines.push(LineDesign {
            name: l.name.clone(),
            axis: l.axis,
            start_m: [
                (o[0] + l.start_mm[0]) * 1e-3,
                (o[1] + l.start_mm[1]) * 1e-3,
                (o[2] + l.height_mm) * 1e-3,
            ],
            steps: l.steps,
            step_mm: l.step_mm,
            yaw_deg: l.yaw_deg,
            wrist_flipped: l.wrist == Wrist::Flipped,
            yaw_swing_deg: l.yaw_swing_deg,
            tilt_deg: l.tilt_deg,
            height_swing_mm: l.height_swing_mm,
        });
    }
    Ok(Design {
        name: file.name.clone().unwrap_or_else(|| "plan".into()),
        lines,
    })
}

/// The plan text of a design on the KR-15/2 with the default head: what
/// `plan` needs to reproduce a built-in design.
pub fn plan_toml(design: &Design) -> String {
    let mut s = format!(
        "# The built-in `{}` design as a plan.\nname = \"{}\"\nrobot = \"kr15-2\"\n",
        design.name, design.name
    );
    for l in &design.lines {
        let axis = match l.axis {
            Axis::X => "x",
            Axis::Y => "y",
        };
        s.push_str(&format!(
            "\n[[line]]\nname = \"{}\"\naxis = \"{axis}\"\nstart_mm = [{:?}, {:?}]\nheight_mm = {:?}\nsteps = {}\nstep_mm = {:?}\nyaw_deg = {:?}\nwrist = \"{}\"\nyaw_swing_deg = {:?}\ntilt_deg = {:?}\nheight_swing_mm = {:?}\n",
            l.name,
            l.start_m[0] * 1e3,
            l.start_m[1] * 1e3,
            l.start_m[2] * 1e3,
            l.steps,
            l.step_mm,
            l.yaw_deg,
            if l.wrist_flipped { "flipped" } else { "normal" },
            l.yaw_swing_deg,
            l.tilt_deg,
            l.height_swing_mm
        ));
    }
    s
}

/// A line that cannot be executed: its name and why.
pub type Refusal = (String, LineError);

/// Every line's axis values (rad), solved and checked at the plan's
/// clearance; otherwise every line that cannot be executed, with its step
/// and reason.
pub fn solve_plan(plan: &Plan) -> Result<Vec<Vec<Vec<f64>>>, Vec<Refusal>> {
    let mut out = Vec::with_capacity(plan.design.lines.len());
    let mut refused = Vec::new();
    for l in &plan.design.lines {
        match line_joints_with(&plan.robot, l, &plan.clearance) {
            Ok(q) => out.push(q),
            Err(e) => refused.push((l.name.clone(), e)),
        }
    }
    if refused.is_empty() {
        Ok(out)
    } else {
        Err(refused)
    }
}

/// The campaign manifest `run` will read once the frames and logs are in:
/// the plan's robot and head, one line per plan line, the expected file
/// names.
pub fn manifest_skeleton(plan: &Plan) -> Result<String, String> {
    let lines = plan
        .design
        .lines
        .iter()
        .map(|l| LineSpec {
            name: l.name.clone(),
            axis: l.axis,
            step_mm: l.step_mm,
            tilt_deg: l.tilt_deg,
            frames: PathBuf::from(format!("{}/frames", l.name)),
            lasers: PathBuf::from(format!("{}/lasers.csv", l.name)),
            controller: PathBuf::from(format!("{}_controller.csv", l.name)),
            first_mark: 0,
        })
        .collect();
    let manifest = Manifest {
        robot: plan.robot_ref.clone(),
        camera: None,
        ruler: None,
        ruler_certificate: None,
        head: plan.head.clone(),
        lines,
    };
    let text = toml::to_string(&manifest).map_err(|e| e.to_string())?;
    Ok(format!(
        "# Campaign of plan `{}`. Paths are relative to this file: put each line's\n\
         # camera frames (frame_0000.png, … in the order taken) in <line>/frames,\n\
         # its laser readings in <line>/lasers.csv (frame,v1,v2) and the\n\
         # controller's <line>_controller.csv (written by the program) here.\n\
         # The robot is a built-in one or robot.toml, the model planned with.\n{text}",
        plan.name
    ))
}
