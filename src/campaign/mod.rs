//! A measurement campaign: the manifest (TOML) that names the robot, the
//! camera, the ruler, the measurement head and the lines, and loading every
//! file it names with errors that say which file, which line and what.
//!
//! Paths in the manifest are relative to the manifest's folder. The
//! readers of the files it names live beside it: [`laser`] (voltages to
//! heights), [`controller`] (the controller's log) and [`table`] (the CSV
//! reader both share).

pub mod certificate;
pub mod controller;
pub mod laser;
pub mod table;
pub mod trends;

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::campaign::controller::{ControllerError, ControllerRow, read_controller_csv};
use crate::campaign::laser::{LaserError, LaserRow, LaserSpec, read_laser_table};
use crate::optics::{Camera, OpticsError, RulerSpec};
use crate::robot::file::load_robot;
use crate::robot::frame::{rot_x, rot_y};
use crate::robot::{Component, Robot, RobotError, preset};
use crate::ruler::batch::{frame_name, list_frames};

/// The measurement head on the flange: where each sensor measures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Head {
    /// Where the camera's optical axis meets the ruler plane, in the flange
    /// frame {6} (mm): the point whose x/y the frames measure.
    #[serde(deserialize_with = "crate::io::exact")]
    pub camera_point_mm: [f64; 3],
    /// The image's u axis (to the right) in the flange frame (unit vector).
    #[serde(deserialize_with = "crate::io::exact")]
    pub camera_u_axis: [f64; 3],
    /// The image's v axis (down) in the flange frame (unit vector).
    #[serde(deserialize_with = "crate::io::exact")]
    pub camera_v_axis: [f64; 3],
    /// The optical axis' flange x and y components (mrad): the axis is
    /// normalize([x·1e-3, y·1e-3, 1]) in the flange frame, tilted off the
    /// tool axis as `run --hold-robot --free head` measures it (0, 0: along
    /// the flange's z, the default). The image axes above stay the image's
    /// directions as seen along the flange's z.
    #[serde(
        default,
        skip_serializing_if = "is_zero_pair",
        deserialize_with = "crate::io::exact"
    )]
    pub optical_axis_mrad: [f64; 2],
    /// The laser sensors (two: their mean gives z, their difference tilt).
    pub lasers: Vec<LaserSpec>,
}

fn is_zero_pair(v: &[f64; 2]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

impl Head {
    /// The optical axis' tilt (rad), [`Head::optical_axis_mrad`].
    pub fn optical_axis_rad(&self) -> [f64; 2] {
        self.optical_axis_mrad.map(|a| a * 1e-3)
    }

    /// The camera point in the flange frame (m).
    pub fn camera_point_m(&self) -> Vector3<f64> {
        Vector3::from(self.camera_point_mm) * 1e-3
    }

    /// The mean of the laser spots in the flange frame (m): the point whose
    /// z the mean laser height measures.
    pub fn laser_point_m(&self) -> Vector3<f64> {
        let n = self.lasers.len().max(1) as f64;
        self.lasers
            .iter()
            .fold(Vector3::zeros(), |a, l| a + Vector3::from(l.position_mm))
            * (1e-3 / n)
    }

    /// Checks the head; the message names the field.
    pub fn check(&self) -> Result<(), String> {
        let unit = |v: &[f64; 3], name: &str| -> Result<(), String> {
            let n = Vector3::from(*v).norm();
            if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
                return Err(format!("head.{name}: {v:?} is not a unit vector"));
            }
            Ok(())
        };
        // A head within 2 m of the flange.
        if !self
            .camera_point_mm
            .iter()
            .all(|x| (-2000.0..=2000.0).contains(x))
        {
            return Err(format!(
                "head.camera_point_mm: {:?} must be finite and within ±2000 mm",
                self.camera_point_mm
            ));
        }
        unit(&self.camera_u_axis, "camera_u_axis")?;
        unit(&self.camera_v_axis, "camera_v_axis")?;
        let dot = Vector3::from(self.camera_u_axis).dot(&Vector3::from(self.camera_v_axis));
        if dot.abs() > 1e-6 {
            return Err("head: camera_u_axis and camera_v_axis are not perpendicular".into());
        }
        // The image axes are seen along the flange's z (the tool axis,
        // along which the lasers read too): the fusion and the synthesis
        // assume it. A tilt of the optical axis off it is
        // `optical_axis_mrad`, which only the camera's lean uses.
        let axis = Vector3::from(self.camera_u_axis).cross(&Vector3::from(self.camera_v_axis));
        if axis.x.hypot(axis.y) > 1e-6 {
            return Err(format!(
                "head: camera_u_axis × camera_v_axis = {:?} must be the flange's ±z (the optical axis along the tool axis)",
                [axis.x, axis.y, axis.z]
            ));
        }
        if !self
            .optical_axis_mrad
            .iter()
            .all(|a| a.is_finite() && a.abs() <= 100.0)
        {
            return Err(format!(
                "head.optical_axis_mrad: {:?} must be finite and within ±100 mrad",
                self.optical_axis_mrad
            ));
        }
        if self.lasers.len() != 2 {
            return Err(format!(
                "head.lasers: {} sensors given, the head has two",
                self.lasers.len()
            ));
        }
        for (i, l) in self.lasers.iter().enumerate() {
            l.check().map_err(|e| format!("head.lasers[{i}]: {e}"))?;
        }
        Ok(())
    }
}

/// The base axis a line runs along.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Base x.
    X,
    /// Base y.
    Y,
}

impl Axis {
    /// Unit vector of the axis in the base frame.
    pub fn unit(self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
        }
    }

    /// The axis as a measurement component (plate x or y).
    pub fn component(self) -> Component {
        match self {
            Axis::X => Component::X,
            Axis::Y => Component::Y,
        }
    }

    /// The in-plane component across a ruler along the axis.
    pub fn across(self) -> Component {
        match self {
            Axis::X => Component::Y,
            Axis::Y => Component::X,
        }
    }

    /// Rotation by `angle_rad` about the axis (right hand).
    pub fn rotation(self, angle_rad: f64) -> Matrix3<f64> {
        match self {
            Axis::X => rot_x(angle_rad),
            Axis::Y => rot_y(angle_rad),
        }
    }
}

/// One line of the campaign: a ruler along a base axis, stepped along.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// Name used in reports.
    pub name: String,
    /// The base axis the ruler (and the motion) runs along.
    pub axis: Axis,
    /// Nominal step between frames (mm), signed along the axis.
    pub step_mm: f64,
    /// Inclination of the ruler's plate about the line's axis (deg, right
    /// hand about +axis; 0: level). An edge on an inclined fixture (sine
    /// plate, angle block) with the camera square to it: the frames then
    /// measure along and across the edge in the inclined plane and the
    /// lasers along its normal — the plate's axes, the base axes rotated
    /// by this angle. The commanded poses must look square at the plate so
    /// declared; the fixture's actual angle is not measured. An inclined
    /// edge turns the tool axis, but every pose along one edge shares it,
    /// so it adds no direction the level edges lack (see docs/CAMPAIGN.md).
    #[serde(default, skip_serializing_if = "crate::optics::is_zero")]
    pub tilt_deg: f64,
    /// Folder of the frames, in file-name order.
    pub frames: PathBuf,
    /// Laser CSV (one row per frame).
    pub lasers: PathBuf,
    /// Controller log CSV (one row per frame).
    pub controller: PathBuf,
    /// The number on the rule of the graduation the first frame takes as
    /// its centre mark, the rule's numbers growing with the line's motion
    /// (0 when absent): what places the line's frames on the rule's
    /// certificate.
    #[serde(default, skip_serializing_if = "is_zero_i64")]
    pub first_mark: i64,
}

fn is_zero_i64(v: &i64) -> bool {
    *v == 0
}

impl LineSpec {
    /// The plate's axes in the base frame (columns: plate x, y, z): the
    /// base axes rotated by the tilt about the line's axis.
    pub fn plate_axes(&self) -> Matrix3<f64> {
        self.axis.rotation(self.tilt_deg.to_radians())
    }
}

/// The manifest file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Robot file (TOML), or the name of a built-in robot (`kr15-2`). Its
    /// per-joint gain and offset map the controller's axis angles A1..A6 to
    /// DH joint angles.
    pub robot: String,
    /// Camera file; the paper's camera when absent.
    #[serde(default)]
    pub camera: Option<PathBuf>,
    /// Ruler file; the paper's ruler when absent.
    #[serde(default)]
    pub ruler: Option<PathBuf>,
    /// The rule's calibration certificate (CSV, see
    /// [`certificate`]); without one the along-ruler readings carry the
    /// ruler's `graduation_sigma_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ruler_certificate: Option<PathBuf>,
    /// The measurement head.
    pub head: Head,
    /// The lines.
    #[serde(rename = "line")]
    pub lines: Vec<LineSpec>,
}

/// What went wrong loading a campaign.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The manifest cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The manifest is not valid TOML for a manifest.
    #[error("{path}: {problem}")]
    Manifest {
        /// The file.
        path: PathBuf,
        /// What is wrong (with the line, from the TOML parser).
        problem: String,
    },
    /// The robot file.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The camera or ruler file.
    #[error(transparent)]
    Optics(#[from] OpticsError),
    /// A laser CSV.
    #[error(transparent)]
    Laser(#[from] LaserError),
    /// A controller CSV.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The ruler's certificate.
    #[error("ruler certificate {0}")]
    Certificate(#[from] table::CsvError),
    /// Files of one line that do not agree with each other.
    #[error("line `{line}`: {problem}")]
    Inconsistent {
        /// The line's name.
        line: String,
        /// What disagrees.
        problem: String,
    },
}

/// One line with everything loaded except the frames' pixels.
#[derive(Clone, Debug)]
pub struct LineData {
    /// The line as the manifest gives it (paths resolved).
    pub spec: LineSpec,
    /// The frames, in the controller log's order (the robot's sequence),
    /// matched by name.
    pub frames: Vec<PathBuf>,
    /// Laser rows, in frame order.
    pub lasers: Vec<LaserRow>,
    /// Columns of the laser file besides `frame` and the voltages (a
    /// timestamp, say): read past, named in the run's summary.
    pub ignored_laser_columns: Vec<String>,
    /// Controller rows, in frame order.
    pub controller: Vec<ControllerRow>,
}

/// A loaded campaign.
#[derive(Clone, Debug)]
pub struct Campaign {
    /// The manifest file.
    pub path: PathBuf,
    /// The manifest.
    pub manifest: Manifest,
    /// The nominal robot.
    pub robot: Robot,
    /// The camera.
    pub camera: Camera,
    /// The ruler.
    pub ruler: RulerSpec,
    /// The rule's certificate, when the manifest names one.
    pub certificate: Option<certificate::Certificate>,
    /// The lines.
    pub lines: Vec<LineData>,
}

impl Campaign {
    /// The joint values (rad) of line `name`'s first frame, where its ruler
    /// was focused; `None` for a line it does not have or one without log
    /// rows.
    pub fn focus_q_rad(&self, name: &str) -> Option<Vec<f64>> {
        let line = self.lines.iter().find(|l| l.spec.name == name)?;
        line.controller.first().map(|r| r.q_rad())
    }

    /// The camera and ruler files the manifest names (`None`: the
    /// defaults), resolved from the manifest's folder.
    pub fn setup_files(&self) -> [Option<PathBuf>; 2] {
        let dir = self.path.parent().unwrap_or(Path::new("."));
        [&self.manifest.camera, &self.manifest.ruler].map(|p| p.as_ref().map(|p| dir.join(p)))
    }

    /// Every file and folder the campaign reads: the manifest, the robot
    /// file (unless built in), the camera and ruler files, and per line the
    /// frames folder, the laser file and the controller log.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let dir = self.path.parent().unwrap_or(Path::new("."));
        let mut v = vec![self.path.clone()];
        if preset::by_name(&self.manifest.robot).is_none() {
            v.push(dir.join(&self.manifest.robot));
        }
        v.extend(self.setup_files().into_iter().flatten());
        v.extend(
            self.manifest
                .ruler_certificate
                .as_ref()
                .map(|p| dir.join(p)),
        );
        for l in &self.lines {
            v.extend([
                l.spec.frames.clone(),
                l.spec.lasers.clone(),
                l.spec.controller.clone(),
            ]);
        }
        v
    }
}

/// Reads and checks a manifest without loading the files it names.
pub fn read_manifest(path: &Path) -> Result<Manifest, CampaignError> {
    let text = std::fs::read_to_string(path).map_err(|source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |problem: String| CampaignError::Manifest {
        path: path.to_path_buf(),
        problem,
    };
    let m: Manifest = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
    m.head.check().map_err(bad)?;
    if m.lines.is_empty() {
        return Err(bad("no [[line]] given".into()));
    }
    for (i, l) in m.lines.iter().enumerate() {
        check_line_name(&l.name)
            .map_err(|why| bad(format!("line[{i}] name {:?}: {why}", l.name)))?;
        if let Some(j) = m.lines[..i].iter().position(|o| o.name == l.name) {
            return Err(bad(format!(
                "line[{i}] name {:?}: line[{j}] has the same name (names must be unique: they name \
                 the line's outputs)",
                l.name
            )));
        }
        // Beyond 2 m a step leaves any robot's reach.
        if !((-2000.0..=2000.0).contains(&l.step_mm) && l.step_mm != 0.0) {
            return Err(bad(format!(
                "line[{i}] `{}`: step_mm {} must be a non-zero number within ±2000",
                l.name, l.step_mm
            )));
        }
        // Beyond 45° the camera would look at the plate more from the side
        // than from above; the fusion snaps the ruler to the plate's axes.
        if !(l.tilt_deg.is_finite() && l.tilt_deg.abs() <= 45.0) {
            return Err(bad(format!(
                "line[{i}] `{}`: tilt_deg {} must be a number within ±45",
                l.name, l.tilt_deg
            )));
        }
    }
    Ok(m)
}

/// Longest line name (characters).
pub const MAX_LINE_NAME: usize = 64;

/// A line's name names its output files (overlays, plots), so it must be
/// a plain file name: non-empty, at most [`MAX_LINE_NAME`] characters of
/// `A–Z a–z 0–9 _ . -`, and not `.` or `..` — never a path.
pub fn check_line_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("must not be empty".into());
    }
    if name.chars().count() > MAX_LINE_NAME {
        return Err(format!("longer than {MAX_LINE_NAME} characters"));
    }
    if name == "." || name == ".." {
        return Err("must not be `.` or `..`".into());
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')))
    {
        return Err(format!(
            "{c:?} is not allowed (only A–Z, a–z, 0–9, `_`, `.` and `-`: the name becomes file names)"
        ));
    }
    Ok(())
}

/// The robot a manifest names: a built-in name or a file relative to `dir`.
pub fn load_manifest_robot(m: &Manifest, dir: &Path) -> Result<Robot, CampaignError> {
    let (robot, path) = match preset::by_name(&m.robot) {
        Some(r) => (r, PathBuf::from(&m.robot)),
        None => {
            let path = dir.join(&m.robot);
            (load_robot(&path)?, path)
        }
    };
    // The controller logs A1…A6 and the head is on the sixth flange.
    if robot.joints.len() != 6 {
        return Err(CampaignError::Manifest {
            path,
            problem: format!(
                "the robot has {} joints; a campaign needs a 6-axis robot (the controller logs A1…A6)",
                robot.joints.len()
            ),
        });
    }
    Ok(robot)
}

/// Loads a campaign: the manifest, the robot, camera and ruler, and per
/// line the frame list, the laser rows and the controller rows, checking
/// that they describe the same frames.
pub fn load(path: &Path) -> Result<Campaign, CampaignError> {
    let manifest = read_manifest(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let robot = load_manifest_robot(&manifest, dir)?;
    let (camera, ruler) = crate::optics::load_setup(
        manifest.camera.as_ref().map(|p| dir.join(p)).as_deref(),
        manifest.ruler.as_ref().map(|p| dir.join(p)).as_deref(),
    )?;
    let certificate = manifest
        .ruler_certificate
        .as_ref()
        .map(|p| certificate::read_certificate(&dir.join(p)))
        .transpose()?;
    let mut lines = Vec::new();
    for l in &manifest.lines {
        let mut spec = l.clone();
        spec.frames = dir.join(&l.frames);
        spec.lasers = dir.join(&l.lasers);
        spec.controller = dir.join(&l.controller);
        let inconsistent = |problem: String| CampaignError::Inconsistent {
            line: l.name.clone(),
            problem,
        };
        let frames =
            list_frames(&spec.frames).map_err(|e| inconsistent(format!("frames folder {e}")))?;
        let laser_table = read_laser_table(&spec.lasers, manifest.head.lasers.len())?;
        let (lasers, ignored_laser_columns) = (laser_table.rows, laser_table.ignored_columns);
        let controller = read_controller_csv(&spec.controller)?;
        if frames.len() != lasers.len() || frames.len() != controller.len() {
            return Err(inconsistent(format!(
                "{} frames in {}, {} rows in {}, {} rows in {}: one row per frame expected",
                frames.len(),
                spec.frames.display(),
                lasers.len(),
                spec.lasers.display(),
                controller.len(),
                spec.controller.display()
            )));
        }
        // Rows name their frame: the log's order is the robot's sequence.
        let (frames, lasers) =
            order_by_log(&spec, frames, lasers, &controller).map_err(inconsistent)?;
        check_step(&spec, &controller, ruler.pitch_mm).map_err(inconsistent)?;
        if frames.len() < 2 {
            return Err(inconsistent(
                "fewer than two frames: no step to measure".into(),
            ));
        }
        lines.push(LineData {
            spec,
            frames,
            lasers,
            ignored_laser_columns,
            controller,
        });
    }
    Ok(Campaign {
        path: path.to_path_buf(),
        manifest,
        robot,
        camera,
        ruler,
        certificate,
        lines,
    })
}

/// The line's `step_mm` against the controller's logged moves: the median
/// move of the TCP along the line's axis from row to row must agree with
/// it in sign and size within a ruler pitch (a step of the wrong sign or
/// size would fit the graduations to the wrong marks).
fn check_step(spec: &LineSpec, log: &[ControllerRow], pitch_mm: f64) -> Result<(), String> {
    let k = match spec.axis {
        Axis::X => 0,
        Axis::Y => 1,
    };
    let mut moves: Vec<f64> = log
        .windows(2)
        .map(|w| w[1].xyz_mm[k] - w[0].xyz_mm[k])
        .filter(|d| d.is_finite())
        .collect();
    if moves.is_empty() {
        return Ok(());
    }
    let n = moves.len();
    let logged = crate::stats::median(&mut moves);
    if (logged - spec.step_mm).abs() > pitch_mm || logged.signum() != spec.step_mm.signum() {
        return Err(format!(
            "step_mm is {} but the controller log {} moves the TCP by {logged:.3} mm along {:?} per row \
             (median of {n} moves): they must agree within a ruler pitch ({pitch_mm} mm)",
            spec.step_mm,
            spec.controller.display(),
            spec.axis
        ));
    }
    Ok(())
}

/// Frames and laser rows in the order of the controller log, matched by the
/// frame name every row carries (the folder's and the laser file's own
/// order do not matter). Counts are equal when this is called. A name the
/// log repeats, or that the folder or the laser file lacks, is an error
/// naming the file and line.
fn order_by_log(
    spec: &LineSpec,
    frames: Vec<PathBuf>,
    lasers: Vec<LaserRow>,
    controller: &[ControllerRow],
) -> Result<(Vec<PathBuf>, Vec<LaserRow>), String> {
    use std::collections::HashMap;
    // A taken entry (None) is a frame the log already named.
    let mut by_name: HashMap<String, Option<PathBuf>> = frames
        .into_iter()
        .map(|f| (frame_name(&f), Some(f)))
        .collect();
    let mut laser_rows: HashMap<String, LaserRow> = HashMap::new();
    for r in lasers {
        if let Some(first) = laser_rows.get(&r.frame) {
            return Err(format!(
                "{} line {}: frame `{}` already read on line {}",
                spec.lasers.display(),
                r.line,
                r.frame,
                first.line
            ));
        }
        laser_rows.insert(r.frame.clone(), r);
    }
    let mut ordered = (Vec::new(), Vec::new());
    for row in controller {
        let at = |what: &str| {
            format!(
                "{} line {}: frame `{}` {what}",
                spec.controller.display(),
                row.line,
                row.frame
            )
        };
        let frame = match by_name.get_mut(&row.frame) {
            Some(slot) => slot.take().ok_or_else(|| at("is logged twice"))?,
            None => return Err(at(&format!("is not in {}", spec.frames.display()))),
        };
        let laser = laser_rows
            .remove(&row.frame)
            .ok_or_else(|| at(&format!("has no row in {}", spec.lasers.display())))?;
        ordered.0.push(frame);
        ordered.1.push(laser);
    }
    Ok(ordered)
}

/// The head's measured points (m): the camera point (x, y rows), the
/// lasers' mean spot (the steps' z rows) and each laser's spot (the
/// series' z rows), in that order
/// ([`crate::identify::head::laser_point`]); given in the flange frame,
/// returned in the robot's last DH frame {n}, where the identification's
/// frames work.
pub fn default_points(robot: &Robot, head: &Head) -> Vec<Vector3<f64>> {
    let spots = (head.lasers.iter()).map(|l| Vector3::from(l.position_m()));
    [head.camera_point_m(), head.laser_point_m()]
        .into_iter()
        .chain(spots)
        .map(|p| robot.in_last_frame(&p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_must_agree_with_the_log_in_size_and_sign() {
        let spec = |step_mm| LineSpec {
            name: "y1".into(),
            axis: Axis::Y,
            step_mm,
            tilt_deg: 0.0,
            frames: "f".into(),
            lasers: "l.csv".into(),
            controller: "c.csv".into(),
            first_mark: 0,
        };
        // The log moves the TCP by +0.3 mm along y a row.
        let log: Vec<ControllerRow> = (0..4)
            .map(|i| ControllerRow {
                line: i + 2,
                frame: format!("f{i}.png"),
                axes_deg: [0.0; 6],
                xyz_mm: [500.0, 0.3 * i as f64, 800.0],
                abc_deg: [0.0; 3],
            })
            .collect();
        assert!(check_step(&spec(0.3), &log, 1.0).is_ok());
        assert!(check_step(&spec(1.2), &log, 1.0).is_ok(), "within a pitch");
        // Within a pitch in size, but the wrong way: refused.
        let e = check_step(&spec(-0.3), &log, 1.0).unwrap_err();
        assert!(
            e.contains("step_mm is -0.3") && e.contains("0.300 mm along Y"),
            "{e}"
        );
        assert!(
            check_step(&spec(1.5), &log, 1.0).is_err(),
            "more than a pitch"
        );
    }

    #[test]
    fn a_head_holds_its_optical_axis_tilt_and_writes_it_only_when_tilted() {
        let text = |tilt: &str| {
            format!(
                "camera_point_mm = [0.0, 0.0, 200.0]\ncamera_u_axis = [1.0, 0.0, 0.0]\n\
                 camera_v_axis = [0.0, 1.0, 0.0]\n{tilt}\n\
                 [[lasers]]\nname = \"L1\"\nmodel = \"M5L/10\"\noffset_mm = 1.0\n\
                 range_mm = [1.0, 3.0]\nposition_mm = [-30.0, 25.0, 200.0]\n\
                 [[lasers]]\nname = \"L2\"\nmodel = \"M52L/2\"\noffset_mm = 0.0\n\
                 range_mm = [0.0, 5.0]\nposition_mm = [30.0, 25.0, 200.0]\n"
            )
        };
        let tilted: Head = toml::from_str(&text("optical_axis_mrad = [1.5, -0.5]")).unwrap();
        assert!(tilted.check().is_ok());
        let rad = tilted.optical_axis_rad();
        assert!((rad[0] - 1.5e-3).abs() < 1e-15 && (rad[1] + 0.5e-3).abs() < 1e-15);
        let back: Head = toml::from_str(&toml::to_string(&tilted).unwrap()).unwrap();
        assert_eq!(back, tilted);
        // Absent: along the flange's z, and not written.
        let plain: Head = toml::from_str(&text("")).unwrap();
        assert!(is_zero_pair(&plain.optical_axis_mrad));
        assert!(!toml::to_string(&plain).unwrap().contains("optical_axis"));
        // Three values, or a tilt past 100 mrad, are refused.
        assert!(toml::from_str::<Head>(&text("optical_axis_mrad = [1.0, 2.0, 3.0]")).is_err());
        let far: Head = toml::from_str(&text("optical_axis_mrad = [150.0, 0.0]")).unwrap();
        let e = far.check().unwrap_err();
        assert!(e.contains("head.optical_axis_mrad"), "{e}");
    }
}
