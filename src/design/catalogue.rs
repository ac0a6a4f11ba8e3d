//! The catalogue of campaign designs: the lines a robot steps along, the
//! head that measures them, and the nominal joint values that execute them.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::campaign::laser::{LaserModel, LaserSpec};
use crate::campaign::{Axis, Head};
use crate::robot::Robot;
use crate::robot::config::{Clearance, ConfigSpec, check_path};
use crate::robot::frame::{Frame, rot_x, rot_z};
use crate::robot::ik::solve_pose;
use crate::robot::tools::ik_all;
/// One line of a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineDesign {
    /// Name (also the line's folder).
    pub name: String,
    /// Base axis of the ruler and the motion.
    pub axis: Axis,
    /// Camera point at the first frame (base frame, m).
    pub start_m: [f64; 3],
    /// Steps (frames − 1).
    pub steps: usize,
    /// Step along the axis (mm, signed).
    pub step_mm: f64,
    /// Tool yaw about the vertical (deg); 0: flange x along base x.
    pub yaw_deg: f64,
    /// Start the inverse kinematics in the flipped wrist (A5 < 0).
    pub wrist_flipped: bool,
    /// Yaw swing (deg): frame k is yawed by `yaw_deg ± yaw_swing_deg`,
    /// alternating, about the optical axis (the camera point stays over the
    /// edge; the frame measures the ruler at any angle). 0: constant
    /// orientation, as in the paper.
    #[serde(default)]
    pub yaw_swing_deg: f64,
    /// Inclination of the ruler's plate about the line's axis (deg, right
    /// hand): the ruler on an inclined fixture, the camera square to it
    /// (the tool tilted by as much). 0: level, as in the paper.
    #[serde(default)]
    pub tilt_deg: f64,
    /// Height swing (mm): frames 2 and 3 of every four are raised by this
    /// (frames 0, 1 at the line's height), so that turns at two heights
    /// show the optical axis' tilt, with the yaw swing's alternation
    /// crossing the height's. 0: one height, as in the paper. Level plates
    /// only.
    #[serde(default)]
    pub height_swing_mm: f64,
}

impl LineDesign {
    /// How far frame `k` is raised above the line's height (mm).
    pub fn raise_mm(&self, k: usize) -> f64 {
        if (k / 2) % 2 == 1 {
            self.height_swing_mm
        } else {
            0.0
        }
    }

    /// The plate's axes in the base frame (columns x, y, z).
    pub fn plate_axes(&self) -> Matrix3<f64> {
        self.axis.rotation(self.tilt_deg.to_radians())
    }
}

/// A campaign design: the lines, in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Name (`paper`, `rich`).
    pub name: String,
    /// The lines.
    pub lines: Vec<LineDesign>,
}

/// The built-in designs: [`paper_design`], [`rich_design`],
/// [`short_design`] (the variants' docs are the command line's help).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DesignName {
    /// The paper's five lines: 2 × 80 steps in y, 3 × 50 in x, one tool
    /// orientation.
    Paper,
    /// 12 lines at four yaws, three heights and both wrists, frames yawed
    /// ±10°.
    Rich,
    /// The paper's lines, shortened to 2 × 16 and 3 × 10 steps.
    Short,
    /// The head procedure: 12 short lines of turns about A6 (±10°) at two
    /// heights 0.2 mm apart, at the rich design's starts, for `run
    /// --hold-robot --free head`.
    Head,
    /// The rich design and the head procedure's lines together, for one
    /// run of robot and head (`run --free head`).
    RichHead,
}

impl DesignName {
    /// The design.
    pub fn design(self) -> Design {
        match self {
            DesignName::Paper => paper_design(),
            DesignName::Rich => rich_design(),
            DesignName::Short => short_design(),
            DesignName::Head => head_design(),
            DesignName::RichHead => rich_head_design(),
        }
    }
}

/// The paper's campaign: two lines in y (80 steps of 10 mm), three in x
/// (50 steps), tool pointing down at one orientation and one height, the
/// edges on the 25 mm grid plate, executed in one configuration.
///
/// The paper's own placement (y lines at x = 0.875, 1.125 from y = −0.4;
/// x lines from x = 0.75 at y = −0.25, 0, 0.25; camera at z = 0.3) cannot
/// be: its y lines cross A1 = 0 (a Turn change on every y line), and the
/// forearm hangs plumb over the plate (x2 passes through A5 = 0, the wrist
/// singularity). The plate is moved as a whole by [`PAPER_SHIFT_M`]: the
/// least move on a 25 mm grid that keeps the paper's tool orientation
/// (yaw 0, wrist not flipped), runs all five lines in one configuration
/// (Status 2, Turn 34) and keeps at least 10° (twice the clearance) from
/// the wrist singularity and 5° from every axis limit. Found by searching
/// the grid (±0.15 m in x and z, y to either side); the least move at the
/// clearance alone, (0, ±0.425, 0.05) m, keeps only 5.6° at the wrist and
/// 2.9° from A3's limit.
pub fn paper_design() -> Design {
    let [dx, dy, dz] = PAPER_SHIFT_M;
    let mut lines = Vec::new();
    for (i, x) in [0.875, 1.125].iter().enumerate() {
        lines.push(LineDesign {
            name: format!("y{}", i + 1),
            axis: Axis::Y,
            start_m: [x + dx, -0.4 + dy, 0.3 + dz],
            steps: 80,
            step_mm: 10.0,
            yaw_deg: 0.0,
            wrist_flipped: false,
            yaw_swing_deg: 0.0,
            tilt_deg: 0.0,
            height_swing_mm: 0.0,
        });
    }
    for (i, y) in [-0.25, 0.0, 0.25].iter().enumerate() {
        lines.push(LineDesign {
            name: format!("x{}", i + 1),
            axis: Axis::X,
            start_m: [0.75 + dx, y + dy, 0.3 + dz],
            steps: 50,
            step_mm: 10.0,
            yaw_deg: 0.0,
            wrist_flipped: false,
            yaw_swing_deg: 0.0,
            tilt_deg: 0.0,
            height_swing_mm: 0.0,
        });
    }
    Design {
        name: "paper".into(),
        lines,
    }
}

/// How far [`paper_design`] moves the paper's plate (m): to the robot's
/// right (−y, so no y line crosses A1 = 0), forward and up (the forearm
/// off the plumb line).
pub const PAPER_SHIFT_M: [f64; 3] = [0.075, -0.425, 0.1];

/// A richer design the KR-15/2 executes with the same straight edges: lines
/// at four tool yaws, three heights (edges on gauge blocks) and both wrist
/// configurations, each frame yawed ±10° about the optical axis (the frame
/// measures the ruler at any angle; the laser spots swing 4 mm across the
/// flat), 25 mm steps.
///
/// Each line is placed where it keeps one configuration (Status and Turn:
/// no y line crosses A1 = 0), at least 10° from the wrist singularity and
/// 5° from every axis limit: the nearest such start to the line's first
/// placement on a 50 mm grid (found by search; the first placement crossed
/// A5 = 0 on 4 of 12 lines and ran one at A4 = 360°). Tool-down x lines at
/// the lowest height run through the forearm's plumb position unless
/// short: those two have 16 steps.
pub fn rich_design() -> Design {
    // (axis, start (m), steps, yaw (deg), wrist flipped), heights 0.15,
    // 0.3, 0.45 m in groups of four.
    let table: [(Axis, [f64; 3], usize, f64, bool); 12] = [
        (Axis::Y, [1.1, -0.625, 0.15], 24, 0.0, false),
        (Axis::X, [1.0, -0.45, 0.15], 16, 90.0, true),
        (Axis::Y, [1.1, -0.8, 0.15], 24, 180.0, false),
        (Axis::X, [1.0, -0.6, 0.15], 16, 270.0, true),
        (Axis::X, [0.9, -0.3, 0.3], 24, 0.0, true),
        (Axis::Y, [0.95, -0.625, 0.3], 24, 90.0, false),
        (Axis::X, [0.9, -0.3, 0.3], 24, 180.0, true),
        (Axis::Y, [0.95, -0.625, 0.3], 24, 270.0, false),
        (Axis::Y, [1.0, -0.625, 0.45], 24, 0.0, false),
        (Axis::X, [0.8, -0.1, 0.45], 24, 90.0, true),
        (Axis::Y, [0.95, -0.75, 0.45], 24, 180.0, false),
        (Axis::X, [0.8, 0.1, 0.45], 24, 270.0, true),
    ];
    let lines = table
        .iter()
        .enumerate()
        .map(
            |(k, &(axis, start_m, steps, yaw_deg, wrist_flipped))| LineDesign {
                name: format!("r{:02}", k + 1),
                axis,
                start_m,
                steps,
                step_mm: 25.0,
                yaw_deg,
                wrist_flipped,
                yaw_swing_deg: 10.0,
                tilt_deg: 0.0,
                height_swing_mm: 0.0,
            },
        )
        .collect();
    Design {
        name: "rich".into(),
        lines,
    }
}

/// The paper's five lines, shortened (for tests and the quick demo): 2 × 16
/// steps in y, 3 × 10 in x.
pub fn short_design() -> Design {
    let mut d = paper_design();
    for l in &mut d.lines {
        l.steps = if l.axis == Axis::Y { 16 } else { 10 };
    }
    d.name = "short".into();
    d
}

/// The head procedure: turns about A6 at two heights that measure the
/// head on the flange with the robot held at its model (`run --hold-robot
/// --free head`). Twelve lines at the [`rich_design`]'s starts (its four
/// yaws, three heights and both wrists: the same executable
/// configurations and clearances), each [`HEAD_STEPS`] steps of
/// [`HEAD_STEP_MM`] with every frame turned ±10° about the optical axis
/// and frames 2 and 3 of every four raised by [`HEAD_HEIGHT_SWING_MM`].
///
/// A turn by ±θ moves the imaged point by 2·sin θ times its offset from
/// the A6 axis, across both image axes as the yaws go round: the camera
/// point's x and y on the flange. Raised by Δh, the imaged point moves
/// Δh times the optical axis' tilt off the camera point, and the turns at
/// that height show the tilt by as much. The steps along the ruler are
/// short because the robot's moves are not trusted with it held: with the
/// paper's errors 1 mm steps left 1 µm residuals (χ²/ν 559) and 0.1 mm
/// steps 0.1 µm (χ²/ν 9); at 0.01 mm they are below the noise. Each
/// height's frames are a series of their own ([`crate::identify::held`]),
/// so the rise's own error, 1e-3 of it, goes into that series' offsets.
/// The rise is held to 0.2 mm by the depth of field: at 0.3 and 0.5 mm
/// the synthetic defocus blur (0.06 µm per µm) left χ²/ν 1.36 and 2.7.
/// A swing of ±20° is not executable here: A6 would change sign on h05
/// (a Turn change).
pub fn head_design() -> Design {
    let rich = rich_design();
    let lines = rich
        .lines
        .iter()
        .enumerate()
        .map(|(k, l)| LineDesign {
            name: format!("h{:02}", k + 1),
            steps: HEAD_STEPS,
            step_mm: HEAD_STEP_MM,
            height_swing_mm: HEAD_HEIGHT_SWING_MM,
            ..l.clone()
        })
        .collect();
    Design {
        name: "head".into(),
        lines,
    }
}

/// [`rich_design`]'s lines, then [`head_design`]'s: robot and head in one
/// campaign.
pub fn rich_head_design() -> Design {
    let mut lines = rich_design().lines;
    lines.extend(head_design().lines);
    Design {
        name: "rich-head".into(),
        lines,
    }
}

/// Steps per line of [`head_design`].
pub const HEAD_STEPS: usize = 15;

/// Height swing of [`head_design`]'s lines (mm): the camera's axis meets
/// the ruler `Δh·tilt` from where it would at the focus, 0.2 µm for
/// 1 mrad here.
pub const HEAD_HEIGHT_SWING_MM: f64 = 0.2;

/// Step of [`head_design`]'s lines (mm).
pub const HEAD_STEP_MM: f64 = 0.01;

/// The head of the synthetic campaigns: camera point 0.2 m along z₆ (the
/// paper's EE point), image u along x₆ and v along y₆, two lasers 30 mm to
/// either side of the camera on x₆, their spots on the flat beside the
/// ruler.
pub fn default_head() -> Head {
    let laser = |name: &str, model: LaserModel, x: f64, offset: f64, range: [f64; 2]| LaserSpec {
        name: name.into(),
        model,
        mm_per_v: None,
        offset_mm: offset,
        range_mm: range,
        position_mm: [x, 25.0, 200.0],
        noise_mm: None,
    };
    Head {
        camera_point_mm: [0.0, 0.0, 200.0],
        camera_u_axis: [1.0, 0.0, 0.0],
        camera_v_axis: [0.0, 1.0, 0.0],
        optical_axis_mrad: [0.0; 2],
        lasers: vec![
            laser("L1", LaserModel::M5L10, -30.0, 1.0, [1.0, 3.0]),
            laser("L2", LaserModel::M52L2, 30.0, 0.0, [0.0, 5.0]),
        ],
    }
}

/// Flange orientation with the tool pointing down and yawed by `yaw` (rad):
/// z₆ along −z, x₆ at `yaw` from base x.
pub fn down(yaw_rad: f64) -> Matrix3<f64> {
    rot_z(yaw_rad) * rot_x(std::f64::consts::PI)
}

/// Why a design line cannot be executed: the step (0 = the start) and
/// the reason, in words.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("step {step}: {reason}")]
pub struct LineError {
    /// Step (frame) number, 0 for the line's start.
    pub step: usize,
    /// Why.
    pub reason: String,
}

/// The Status a line starts in: basic area, elbow up, the wrist flipped
/// or not.
pub fn line_status(line: &LineDesign) -> u8 {
    2 | (u8::from(line.wrist_flipped) << 2)
}

/// The commanded tool (camera) poses of one line, frame by frame.
pub fn line_poses(line: &LineDesign) -> Vec<Frame> {
    let plate = line.plate_axes();
    let start = Vector3::from(line.start_m);
    let dir = match line.axis {
        Axis::X => Vector3::x(),
        Axis::Y => Vector3::y(),
    };
    (0..=line.steps)
        .map(|k| {
            let swing = if k % 2 == 0 { 1.0 } else { -1.0 } * line.yaw_swing_deg;
            Frame {
                r: plate * down((line.yaw_deg + swing).to_radians()),
                p: start
                    + dir * (line.step_mm * 1e-3 * k as f64)
                    + Vector3::z() * (line.raise_mm(k) * 1e-3),
            }
        })
        .collect()
}

/// Most start solutions tried for one line.
const STARTS_TRIED: usize = 8;

/// Nominal axis values for the commanded camera poses of one line, as the
/// controller would execute them: the start by inverse kinematics in the
/// line's Status (basic, elbow up, wrist as the line asks), inside the axis
/// ranges, then each step from the last (a `LIN_REL` keeps the
/// configuration). Of the start's solutions (A4 and A6 a turn apart, …) the
/// first whose whole line keeps one configuration (Status and Turn), stays
/// in the ranges and keeps `clearance` from the singularities; otherwise
/// the reason, with the step, for the nearest one.
pub fn line_joints_with(
    robot: &Robot,
    line: &LineDesign,
    clearance: &Clearance,
) -> Result<Vec<Vec<f64>>, LineError> {
    let poses = line_poses(line);
    let spec = ConfigSpec {
        status: line_status(line),
        turn: None,
    };
    let at = |step: usize, e: &dyn std::fmt::Display| LineError {
        step,
        reason: e.to_string(),
    };
    // The nearest start first; all of them only when its line fails.
    let quick = ik_all(robot, &poses[0], Some(spec), Some(1)).map_err(|e| at(0, &e))?;
    let mut first_problem = None;
    let tried = quick[0].clone();
    let first_pose = poses[0];
    let rest = move || {
        ik_all(robot, &first_pose, Some(spec), None)
            .unwrap_or_default()
            .into_iter()
            // The quick start's line already failed: not again.
            .filter(move |q| q.iter().zip(&tried).any(|(a, b)| (a - b).abs() > 1e-6))
            .take(STARTS_TRIED)
    };
    'starts: for start in quick
        .into_iter()
        .chain(std::iter::once_with(rest).flatten())
    {
        let mut q = start;
        let mut out = Vec::with_capacity(poses.len());
        out.push(q.clone());
        for (k, target) in poses.iter().enumerate().skip(1) {
            match solve_pose(robot, target, &q) {
                Ok(next) => q = next,
                Err(e) => {
                    first_problem.get_or_insert_with(|| at(k, &e));
                    continue 'starts;
                }
            }
            out.push(q.clone());
        }
        let check = check_path(robot, &out, clearance).map_err(|e| at(0, &e))?;
        // Starts in one Status differ by whole turns, with the same
        // geometry: too near a singularity, no other start is better.
        let m = &check.least;
        let singular = m.wrist_deg < clearance.wrist_deg
            || m.elbow_deg < clearance.elbow_deg
            || m.shoulder_mm < clearance.shoulder_mm;
        match check.problems.into_iter().next() {
            None => return Ok(out),
            Some((step, reason)) => {
                let e = first_problem.get_or_insert(LineError { step, reason });
                if singular {
                    return Err(e.clone());
                }
            }
        }
    }
    Err(first_problem.unwrap_or_else(|| at(0, &"no start solution")))
}

/// [`line_joints_with`] at the default clearance (5° at the wrist and the
/// elbow, 100 mm from axis 1).
pub fn line_joints(robot: &Robot, line: &LineDesign) -> Result<Vec<Vec<f64>>, LineError> {
    line_joints_with(robot, line, &Clearance::default())
}

/// Maps a design to the relative steps `observe` needs: per step, the joint
/// values before and after (nominal IK), no measurements.
pub fn design_joints(
    robot: &Robot,
    design: &Design,
) -> Result<Vec<Vec<Vec<f64>>>, (String, LineError)> {
    design
        .lines
        .iter()
        .map(|l| line_joints(robot, l).map_err(|e| (l.name.clone(), e)))
        .collect()
}
