//! The catalogue of campaign designs: the lines a robot steps along, the
//! head that measures them, and the nominal joint values that execute them.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::campaign::laser::{LaserModel, LaserSpec};
use crate::campaign::{Axis, Head};
use crate::robot::Robot;
use crate::robot::frame::{Frame, rot_x, rot_z};
use crate::robot::ik::{IkError, solve_pose};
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
}

impl LineDesign {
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
}

impl DesignName {
    /// The design.
    pub fn design(self) -> Design {
        match self {
            DesignName::Paper => paper_design(),
            DesignName::Rich => rich_design(),
            DesignName::Short => short_design(),
        }
    }
}

/// The paper's campaign: two lines in y (80 steps of 10 mm), three in x
/// (50 steps), tool pointing down at one orientation and one height, the
/// edges on the 25 mm grid plate.
pub fn paper_design() -> Design {
    let mut lines = Vec::new();
    for (i, x) in [0.875, 1.125].iter().enumerate() {
        lines.push(LineDesign {
            name: format!("y{}", i + 1),
            axis: Axis::Y,
            start_m: [*x, -0.4, 0.3],
            steps: 80,
            step_mm: 10.0,
            yaw_deg: 0.0,
            wrist_flipped: false,
            yaw_swing_deg: 0.0,
            tilt_deg: 0.0,
        });
    }
    for (i, y) in [-0.25, 0.0, 0.25].iter().enumerate() {
        lines.push(LineDesign {
            name: format!("x{}", i + 1),
            axis: Axis::X,
            start_m: [0.75, *y, 0.3],
            steps: 50,
            step_mm: 10.0,
            yaw_deg: 0.0,
            wrist_flipped: false,
            yaw_swing_deg: 0.0,
            tilt_deg: 0.0,
        });
    }
    Design {
        name: "paper".into(),
        lines,
    }
}

/// A richer design the KR-15/2 reaches with the same straight edges: lines
/// at four tool yaws, three heights (edges on gauge blocks) and both wrist
/// configurations, each frame yawed ±10° about the optical axis (the frame
/// measures the ruler at any angle; the laser spots swing 4 mm across the
/// flat), 25 mm steps to keep the frame count.
pub fn rich_design() -> Design {
    let mut lines = Vec::new();
    let yaws = [0.0, 90.0, 180.0, 270.0];
    let heights = [0.15, 0.3, 0.45];
    let mut k = 0;
    for (hi, z) in heights.iter().enumerate() {
        for (yi, yaw) in yaws.iter().enumerate() {
            let flipped = (hi + yi) % 2 == 1;
            let (axis, start) = if (hi + yi) % 2 == 0 {
                (Axis::Y, [0.8 + 0.1 * hi as f64, -0.3, *z])
            } else {
                (Axis::X, [0.7, -0.2 + 0.1 * yi as f64, *z])
            };
            k += 1;
            lines.push(LineDesign {
                name: format!("r{k:02}"),
                axis,
                start_m: start,
                steps: 24,
                step_mm: 25.0,
                yaw_deg: *yaw,
                wrist_flipped: flipped,
                yaw_swing_deg: 10.0,
                tilt_deg: 0.0,
            });
        }
    }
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

/// Joint values near which the arm reaches a pose above the plate with the
/// tool down: elbow up, wrist normal or flipped.
fn reference_q(flipped: bool) -> Vec<f64> {
    let d = std::f64::consts::PI / 180.0;
    if flipped {
        vec![0.0, -60.0 * d, 60.0 * d, 180.0 * d, 30.0 * d, 180.0 * d]
    } else {
        vec![0.0, -60.0 * d, 60.0 * d, 0.0, -30.0 * d, 0.0]
    }
}

/// Nominal joint values for the commanded camera poses of one line, by
/// inverse kinematics: first along a path from a reference configuration
/// to the start (so the chosen wrist configuration is kept), then from each
/// step to the next.
pub fn line_joints(robot: &Robot, line: &LineDesign) -> Result<Vec<Vec<f64>>, IkError> {
    let plate = line.plate_axes();
    let r = plate * down(line.yaw_deg.to_radians());
    let start = Vector3::from(line.start_m);
    let mut q = reference_q(line.wrist_flipped);
    let from = robot.tool_pose(&q).map_err(|_| IkError::NonFinite)?;
    // Continuation from the reference pose to the start pose.
    let w = crate::robot::ik::rotation_vector(&(r * from.r.transpose()));
    for i in 1..=40 {
        let f = i as f64 / 40.0;
        let rot = nalgebra::Rotation3::from_scaled_axis(w * f).into_inner() * from.r;
        let target = Frame {
            r: rot,
            p: from.p + (start - from.p) * f,
        };
        q = solve_pose(robot, &target, &q)?;
    }
    let dir = match line.axis {
        Axis::X => Vector3::x(),
        Axis::Y => Vector3::y(),
    };
    let mut out = Vec::with_capacity(line.steps + 1);
    for k in 0..=line.steps {
        let swing = if k % 2 == 0 { 1.0 } else { -1.0 } * line.yaw_swing_deg;
        let target = Frame {
            r: plate * down((line.yaw_deg + swing).to_radians()),
            p: start + dir * (line.step_mm * 1e-3 * k as f64),
        };
        q = solve_pose(robot, &target, &q)?;
        out.push(q.clone());
    }
    Ok(out)
}

/// Maps a design to the relative steps `observe` needs: per step, the joint
/// values before and after (nominal IK), no measurements.
pub fn design_joints(robot: &Robot, design: &Design) -> Result<Vec<Vec<Vec<f64>>>, IkError> {
    design.lines.iter().map(|l| line_joints(robot, l)).collect()
}
