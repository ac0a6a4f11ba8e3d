//! Synthetic campaigns: a KR-15/2 with assigned DH errors steps along ruled
//! straight edges; every frame is rendered from the actual camera pose
//! relative to the ruler, the lasers read the actual heights with noise,
//! and the controller logs what its nominal model computes. The head that
//! carries the camera and the lasers may differ from the manifest's
//! ([`crate::synth::head`]).
//!
//! Commanded poses come from the design (`LIN_REL` steps at constant tool
//! orientation); the joint values from nominal inverse kinematics, each
//! started from the previous one; the actual poses from forward kinematics
//! of the robot with the errors at those joint values.

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::campaign::controller::{ControllerRow, row_from_pose, write_controller_csv};
use crate::campaign::laser::volts_for_height;
use crate::campaign::{Head, LineSpec, Manifest};
use crate::design::{Design, LineDesign, default_head, line_joints};
use crate::io::write_atomic;
use crate::optics::{Camera, RulerSpec};
use crate::robot::frame::Frame;
use crate::robot::{ParamSet, Robot};
use crate::synth::graduations::{GraduationErrors, MarkTruth};
use crate::synth::head::{ActualHead, CameraAxes, HeadErrors, imaged_point};
use crate::synth::ruler::{Psf, RulerScene, render};
pub use crate::synth::truth::{CampaignTruth, LineTruth, TrueStep};

/// The robot with `errors` (in the order of `set`) added.
pub fn actual_robot(nominal: &Robot, set: &ParamSet, errors: &[f64]) -> Option<Robot> {
    nominal.perturbed(set, errors).ok()
}

/// What the camera of an actual pose sees: the ruler graduation nearest
/// the image centre, where its foot on the edge appears (px) and the
/// scene's edge angle.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// The graduation's number on the ruler (along the ruler's direction).
    pub graduation: i64,
    /// Its foot in the image (px).
    pub intersection_px: [f64; 2],
    /// Edge direction in the image, with the ruler on its +90° side (deg).
    pub angle_deg: f64,
    /// Height of the camera point above the ruler's plane, along its
    /// normal (m): defocus.
    pub defocus_m: f64,
    /// How the plate is foreshortened in this view.
    pub foreshortening: crate::synth::ruler::Foreshortening,
}

/// A ruler placed on the plate: graduation 0's foot `origin_m`, numbers
/// growing along `along`, the ruler body on the side `into`.
#[derive(Clone, Copy, Debug)]
pub struct RulerPlacement {
    /// Foot of graduation 0 (base, m).
    pub origin_m: Vector3<f64>,
    /// Direction of growing graduation numbers (base, unit, in the plane).
    pub along: Vector3<f64>,
    /// Direction into the ruler (base, unit, in the plane).
    pub into: Vector3<f64>,
    /// Normal of the ruler's plane, away from the plate (base, unit).
    pub normal: Vector3<f64>,
    /// Pitch (m).
    pub pitch_m: f64,
    /// The rule's graduation errors (none for a perfect rule).
    pub errors: GraduationErrors,
}

impl RulerPlacement {
    /// What the camera at `pose` (actual camera point and flange rotation)
    /// with `axes` (flange frame) sees, for a camera of `camera` (true
    /// magnification): the ruler around the point where its optical axis
    /// meets the ruler's plane, projected along the axis onto the image's
    /// u and v (which are perpendicular to it, so the camera point itself
    /// may stand for that point in the projection). `None` when the axis
    /// runs along the plane.
    pub fn view(&self, pose: &Frame, axes: &CameraAxes, camera: &Camera) -> Option<View> {
        let u = pose.r * axes.u_f;
        let v = pose.r * axes.v_f;
        let rel = pose.p - self.origin_m;
        let seen = imaged_point(
            &pose.p,
            &(pose.r * axes.axis_f),
            &self.origin_m,
            &self.normal,
        )?;
        let j = ((seen - self.origin_m).dot(&self.along) / self.pitch_m).round() as i64;
        let foot =
            self.origin_m + self.along * (j as f64 * self.pitch_m + 1e-6 * self.errors.error_um(j));
        let d = foot - pose.p;
        let [pw, ph] = camera.pixel_um();
        let [fw, fh] = camera.field_um();
        let x_um = fw / 2.0 + 1e6 * u.dot(&d);
        let y_um = fh / 2.0 + 1e6 * v.dot(&d);
        // Scene convention: the ruler on the +90° side of the edge
        // direction t, n = (−t_y, t_x). t is the image of the ruler's
        // direction (either way); the image of a step into the ruler, b,
        // has a positive n part.
        let a_img = [u.dot(&self.along), v.dot(&self.along)];
        let b_img = [u.dot(&self.into), v.dot(&self.into)];
        let alpha = a_img[0].hypot(a_img[1]);
        let mut t = [a_img[0] / alpha, a_img[1] / alpha];
        if -t[1] * b_img[0] + t[0] * b_img[1] < 0.0 {
            t = [-t[0], -t[1]];
        }
        let n = [-t[1], t[0]];
        let (bn, bt) = (
            n[0] * b_img[0] + n[1] * b_img[1],
            t[0] * b_img[0] + t[1] * b_img[1],
        );
        Some(View {
            graduation: j,
            intersection_px: [x_um / pw, y_um / ph],
            angle_deg: t[1].atan2(t[0]).to_degrees(),
            defocus_m: rel.dot(&self.normal),
            foreshortening: crate::synth::ruler::Foreshortening {
                along_scale: alpha,
                into_scale: bn.hypot(bt),
                skew_deg: bt.atan2(bn).to_degrees(),
            },
        })
    }

    /// The scene's mark number for graduation `j` seen in a view whose
    /// edge direction is `angle_deg`: the scene numbers marks along its t,
    /// which is the ruler's direction or its opposite.
    pub fn scene_index(&self, j: i64, pose: &Frame, axes: &CameraAxes, angle_deg: f64) -> i64 {
        self.scene_sign(pose, axes, angle_deg) * j
    }

    /// +1 when the scene's t (edge direction `angle_deg`) runs along
    /// growing graduation numbers, −1 when against them.
    pub fn scene_sign(&self, pose: &Frame, axes: &CameraAxes, angle_deg: f64) -> i64 {
        let u = pose.r * axes.u_f;
        let v = pose.r * axes.v_f;
        let a = [u.dot(&self.along), v.dot(&self.along)];
        let t = [angle_deg.to_radians().cos(), angle_deg.to_radians().sin()];
        if a[0] * t[0] + a[1] * t[1] >= 0.0 {
            1
        } else {
            -1
        }
    }
}

/// Options of a synthetic campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SynthOptions {
    /// The DH errors of the actual robot, in the order of the 24 geometric
    /// parameters (rad, m); the paper's Table 3 "assigned" by default.
    pub errors: Vec<f64>,
    /// The lens's true magnification (the nominal is 2.0): the measurement
    /// must find it from the mark spacing.
    pub true_magnification: f64,
    /// Edge blur at focus (σ, px).
    pub blur_px: f64,
    /// Defocus blur: σ grows by this many µm per µm of height error.
    pub defocus_um_per_um: f64,
    /// Fine cells per pixel side in the renderer (exact area coverage).
    pub supersample: usize,
    /// Seed of every random number.
    pub seed: u64,
    /// Each ruler's yaw on its plate (µrad, about the plate's normal; the
    /// sign alternates from line to line): the grid plate aligns the edges
    /// only so well. 0 by default.
    #[serde(default)]
    pub ruler_yaw_urad: f64,
    /// Each flat's slope along its line (µrad; the sign alternates, opposite
    /// to the ruler's). 0 by default.
    #[serde(default)]
    pub flat_slope_urad: f64,
    /// The nominal robot (the KR-15/2 when absent); its tool point is set
    /// to the head's camera point.
    #[serde(default)]
    pub robot: Option<crate::robot::Robot>,
    /// How the head that takes the frames and readings differs from the
    /// manifest's (the built-in head); none by default. The controller
    /// knows nothing of it.
    #[serde(default)]
    pub head_errors: HeadErrors,
    /// 1σ of the rule's graduation errors (µm; 0, a perfect rule, by
    /// default; a DIN 865 rule's ±10 µm is 5.8 µm).
    #[serde(default)]
    pub graduation_um: f64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            errors: crate::synth::paper::ASSIGNED.to_vec(),
            true_magnification: 2.006,
            blur_px: 1.0,
            defocus_um_per_um: 0.06,
            supersample: 2,
            seed: 1,
            ruler_yaw_urad: 0.0,
            flat_slope_urad: 0.0,
            robot: None,
            head_errors: HeadErrors::default(),
            graduation_um: 0.0,
        }
    }
}

/// Why a synthetic campaign could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A line cannot be reached.
    #[error("line `{line}`: {source}")]
    Ik {
        /// Line name.
        line: String,
        /// The failure.
        source: crate::design::catalogue::LineError,
    },
    /// A frame could not be rendered.
    #[error("line `{line}` frame {frame}: {problem}")]
    Render {
        /// Line name.
        line: String,
        /// Frame number.
        frame: usize,
        /// What went wrong.
        problem: String,
    },
    /// Wrong options.
    #[error("synthetic campaign: {0}")]
    Options(String),
    /// Output could not be written.
    #[error(transparent)]
    Write(#[from] crate::io::WriteError),
}

/// Writes a synthetic campaign into `out`: `manifest.toml`, `robot.toml`,
/// `actual_robot.toml` (the truth), per line `<line>/frames/*.png`,
/// `<line>/lasers.csv`, `<line>/controller.csv`, and `truth.json`. Returns
/// the truth.
pub fn synthesize(
    out: &std::path::Path,
    design: &Design,
    options: &SynthOptions,
) -> Result<CampaignTruth, SynthError> {
    let cell = Cell::new(options)?;
    // One stream for every laser reading, in line and frame order.
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0xca3a_16e5);
    let mut truth = CampaignTruth {
        design: design.clone(),
        parameters: cell.set.names(),
        errors: options.errors.clone(),
        true_magnification: options.true_magnification,
        steps: Vec::new(),
        max_defocus_um: 0.0,
        head_errors: options.head_errors.clone(),
        actual_head: Some(cell.actual_head.head.clone()),
        ruler_yaw_urad: options.ruler_yaw_urad,
        flat_slope_urad: options.flat_slope_urad,
        lines: Vec::new(),
        graduation_um: options.graduation_um,
        graduations: Vec::new(),
    };
    let mut lines = Vec::with_capacity(design.lines.len());
    for (li, line) in design.lines.iter().enumerate() {
        let ctx = LineContext {
            cell: &cell,
            line,
            index: li,
            options,
        };
        lines.push(ctx.synthesize(out, &mut rng, &mut truth)?);
    }
    truth.graduations.sort_by_key(|m| m.mark);
    truth.graduations.dedup_by_key(|m| m.mark);
    write_manifest(out, &cell, design, options, lines)?;
    let json = serde_json::to_string_pretty(&truth).map_err(options_error)?;
    write_atomic(&out.join("truth.json"), json.as_bytes())?;
    Ok(truth)
}

/// Any failure of the setup (non-finite robot, bad options) as
/// [`SynthError::Options`].
fn options_error(e: impl std::fmt::Display) -> SynthError {
    SynthError::Options(e.to_string())
}

/// The cell every line is synthesised in: the nominal and the actual
/// robot, the manifest's and the actual head, the ruler and the true
/// camera.
struct Cell {
    nominal: Robot,
    actual: Robot,
    set: ParamSet,
    head: Head,
    actual_head: ActualHead,
    ruler: RulerSpec,
    camera: Camera,
    /// The manifest head's camera point and mean laser point (flange
    /// frame, m).
    cam_pt: Vector3<f64>,
    las_pt: Vector3<f64>,
    /// The actual head's camera point and mean laser spot (flange frame, m).
    actual_cam_pt: Vector3<f64>,
    actual_las_pt: Vector3<f64>,
}

impl Cell {
    fn new(options: &SynthOptions) -> Result<Cell, SynthError> {
        let head = default_head();
        let mut nominal = options
            .robot
            .clone()
            .unwrap_or_else(crate::robot::preset::kr15_2);
        // The lines are planned for the camera point as the TCP.
        nominal.tool_m = head.camera_point_m().into();
        let set = ParamSet::geometric(&nominal);
        if options.errors.len() != set.len() {
            return Err(SynthError::Options(format!(
                "{} errors given for {} parameters",
                options.errors.len(),
                set.len()
            )));
        }
        let actual = actual_robot(&nominal, &set, &options.errors)
            .ok_or_else(|| SynthError::Options("errors make the robot non-finite".into()))?;
        let actual_head =
            ActualHead::new(&head, &options.head_errors).map_err(SynthError::Options)?;
        if head.lasers.len() != 2 {
            return Err(SynthError::Options("the head needs two lasers".into()));
        }
        Ok(Cell {
            cam_pt: head.camera_point_m(),
            las_pt: head.laser_point_m(),
            actual_cam_pt: actual_head.head.camera_point_m(),
            actual_las_pt: actual_head.head.laser_point_m(),
            nominal,
            actual,
            set,
            head,
            actual_head,
            ruler: RulerSpec::default(),
            camera: Camera {
                magnification: options.true_magnification,
                ..Camera::default()
            },
        })
    }
}

/// One line of the design being synthesised.
struct LineContext<'a> {
    cell: &'a Cell,
    line: &'a LineDesign,
    /// Its place in the design (the ruler's yaw alternates with it).
    index: usize,
    options: &'a SynthOptions,
}

/// A line's ruler and flat as the engineer laid them.
struct Laid {
    /// The plate's axes (columns x, y, z, base frame).
    plate: Matrix3<f64>,
    ruler: RulerPlacement,
    /// A point of the flat under the lasers and its normal (base, m).
    flat_m: Vector3<f64>,
    flat_normal: Vector3<f64>,
    /// The ruler's yaw and the flat's slope applied (µrad).
    truth: LineTruth,
}

/// What a step's truth needs of one frame (base, m; readings mm).
struct FramePoints {
    /// The manifest head's camera and mean laser points on the actual
    /// robot, then on the nominal model.
    points: [Vector3<f64>; 4],
    /// The point the actual camera images, on the actual robot.
    imaged: Vector3<f64>,
    /// The noise-free mean laser reading of the actual and of the
    /// manifest's head, on the actual robot.
    reading_mm: [f64; 2],
}

/// What one frame records, and the points its step's truth needs.
struct FrameRecord {
    scene: RulerScene,
    /// The centre graduation's number on the rule.
    mark: i64,
    volts: [f64; 2],
    log: ControllerRow,
    points: FramePoints,
    defocus_um: f64,
}

impl LineContext<'_> {
    /// Lays the ruler, steps the robot along the line, renders its frames
    /// and writes its files; adds its steps to `truth`.
    fn synthesize(
        &self,
        out: &std::path::Path,
        rng: &mut ChaCha8Rng,
        truth: &mut CampaignTruth,
    ) -> Result<LineSpec, SynthError> {
        let line = self.line;
        // What `run` accepts (see `campaign::read_manifest`).
        if !(line.tilt_deg.is_finite() && line.tilt_deg.abs() <= 45.0) {
            return Err(SynthError::Options(format!(
                "line `{}`: tilt_deg {} must be a number within ±45",
                line.name, line.tilt_deg
            )));
        }
        let qs = line_joints(&self.cell.nominal, line).map_err(|source| SynthError::Ik {
            line: line.name.clone(),
            source,
        })?;
        let dir = out.join(&line.name);
        let frames_dir = dir.join("frames");
        crate::io::create_dir_all(&frames_dir)?;
        let laid = self.lay(&qs[0])?;
        truth.lines.push(laid.truth.clone());
        let mut scenes = Vec::with_capacity(qs.len());
        let mut laser_csv = String::from("frame,v1,v2\n");
        let mut log = Vec::with_capacity(qs.len());
        let mut prev: Option<FramePoints> = None;
        for (k, q) in qs.iter().enumerate() {
            let name = format!("frame_{k:04}.png");
            let f = self.frame(&laid, &name, k, q, rng)?;
            truth.max_defocus_um = truth.max_defocus_um.max(f.defocus_um);
            laser_csv.push_str(&format!("{name},{:.7},{:.7}\n", f.volts[0], f.volts[1]));
            log.push(f.log);
            let errors = &laid.ruler.errors;
            if errors.sigma_um > 0.0 {
                truth.graduations.push(MarkTruth {
                    mark: f.mark,
                    error_um: errors.error_um(f.mark),
                });
            }
            if let Some(p) = &prev {
                truth
                    .steps
                    .push(self.true_step(&laid.plate, k - 1, p, &f.points));
            }
            prev = Some(f.points);
            scenes.push((name, f.scene));
        }
        self.render(&frames_dir, &scenes)?;
        write_atomic(&dir.join("lasers.csv"), laser_csv.as_bytes())?;
        write_atomic(
            &dir.join("controller.csv"),
            write_controller_csv(&log).as_bytes(),
        )?;
        Ok(LineSpec {
            name: line.name.clone(),
            axis: line.axis,
            step_mm: line.step_mm,
            tilt_deg: line.tilt_deg,
            frames: format!("{}/frames", line.name).into(),
            lasers: format!("{}/lasers.csv", line.name).into(),
            controller: format!("{}/controller.csv", line.name).into(),
            first_mark: 0,
        })
    }

    /// The engineer lays the ruler so that its edge passes just beside the
    /// point the first frame's camera images (joints `q0`; the plane
    /// passes through the actual camera point, so that is the point),
    /// graduations growing with the motion, the body on the +90° side
    /// (about the plate's normal); and focuses there. The flat under the
    /// lasers is the plate's plane through the first frame's actual mean
    /// laser spot, sloping along the line.
    fn lay(&self, q0: &[f64]) -> Result<Laid, SynthError> {
        let (line, options, actual) = (self.line, self.options, &self.cell.actual);
        let plate = line.plate_axes();
        let normal = plate.column(2).into_owned();
        let axis = line.axis.unit();
        let sign = if self.index.is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        let yaw = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(normal),
            sign * options.ruler_yaw_urad * 1e-6,
        );
        let along = yaw * axis * line.step_mm.signum();
        let into = normal.cross(&along);
        let flat_normal = (normal - axis * (-sign * options.flat_slope_urad * 1e-6)).normalize();
        let cam0 = actual
            .point(q0, &self.cell.actual_cam_pt)
            .map_err(options_error)?;
        Ok(Laid {
            plate,
            ruler: RulerPlacement {
                // Edge 60 µm from the camera point, graduation 0 0.2 mm behind.
                origin_m: cam0 - into * 60e-6 - along * 0.2e-3,
                along,
                into,
                normal,
                pitch_m: self.cell.ruler.pitch_mm * 1e-3,
                // One rule, laid for every line with graduation 0 under
                // its first frame.
                errors: GraduationErrors {
                    sigma_um: options.graduation_um,
                    seed: options.seed,
                },
            },
            flat_m: actual
                .point(q0, &self.cell.actual_las_pt)
                .map_err(options_error)?,
            flat_normal,
            // `+ 0.0`: a zero option is 0, not −0.
            truth: LineTruth {
                line: line.name.clone(),
                ruler_yaw_urad: sign * options.ruler_yaw_urad + 0.0,
                flat_slope_urad: -sign * options.flat_slope_urad + 0.0,
            },
        })
    }

    /// Frame `k` at joints `q`: the scene the actual camera sees, the
    /// lasers' voltages (noise from `rng`), the controller's log row.
    fn frame(
        &self,
        laid: &Laid,
        name: &str,
        k: usize,
        q: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<FrameRecord, SynthError> {
        let (cell, options) = (self.cell, self.options);
        // The camera: the actual head's camera point and axes on the
        // flange (the robot's own tool point need not be the camera's).
        let flange = cell.actual.flange(q).map_err(options_error)?;
        let pose = Frame {
            r: flange.r,
            p: flange.point(&cell.actual_cam_pt),
        };
        let axes = &cell.actual_head.axes;
        let npose = cell.nominal.tool_pose(q).map_err(options_error)?;
        let parallel = || SynthError::Render {
            line: self.line.name.clone(),
            frame: k,
            problem: "the optical axis runs along the ruler's plane".into(),
        };
        let view = laid
            .ruler
            .view(&pose, axes, &cell.camera)
            .ok_or_else(parallel)?;
        let defocus_um = options.defocus_um_per_um * view.defocus_m.abs() * 1e6;
        let sigma_um = (options.blur_px * cell.camera.pixel_um()[0]).hypot(defocus_um);
        let mut scene = RulerScene::centred(&cell.camera);
        scene.intersection_px = view.intersection_px;
        scene.angle_deg = view.angle_deg;
        let sign = laid.ruler.scene_sign(&pose, axes, view.angle_deg);
        scene.centre_index = sign * view.graduation;
        // Every mark the field can hold, each graduation with its error.
        scene.mark_offsets = laid.ruler.errors.scene_offsets(view.graduation, sign, 8);
        scene.psf = Psf::Gaussian { sigma_um };
        scene.ruler_dn = 150.0;
        scene.gradient_per_mm = [0.01, -0.005];
        scene.seed = options.seed.wrapping_mul(1_000_003) ^ ((self.index as u64) << 20) ^ k as u64;
        scene.supersample = options.supersample;
        scene.foreshortening = view.foreshortening;
        let (volts, reading_mm) = self.lasers(laid, &flange, rng)?;
        let cam = flange.point(&cell.cam_pt);
        let (ruler, r) = (&laid.ruler, &flange.r);
        let imaged = imaged_point(&pose.p, &(r * axes.axis_f), &ruler.origin_m, &ruler.normal)
            .ok_or_else(parallel)?;
        Ok(FrameRecord {
            scene,
            mark: view.graduation,
            volts,
            log: row_from_pose(name, q, &npose),
            points: FramePoints {
                points: [
                    cam,
                    flange.point(&cell.las_pt),
                    cell.nominal.point(q, &cell.cam_pt).map_err(options_error)?,
                    cell.nominal.point(q, &cell.las_pt).map_err(options_error)?,
                ],
                imaged,
                reading_mm,
            },
            defocus_um: view.defocus_m.abs() * 1e6,
        })
    }

    /// The lasers' voltages with the actual flange at `flange`: the
    /// distance to the flat grows as the head rises; read along the beams
    /// (the tool axis) at the actual spots, so an oblique view reads the
    /// height over the cosine of its tilt, plus each sensor's zero offset
    /// and noise from `rng`. Also the noise-free mean reading (mm) of the
    /// actual head and of the manifest's.
    fn lasers(
        &self,
        laid: &Laid,
        flange: &Frame,
        rng: &mut ChaCha8Rng,
    ) -> Result<([f64; 2], [f64; 2]), SynthError> {
        let cell = self.cell;
        let beam_cos = -(flange.r * Vector3::z()).dot(&laid.ruler.normal);
        let height = |position_mm: [f64; 3]| {
            let spot = flange.point(&(Vector3::from(position_mm) * 1e-3));
            1e3 * (spot - laid.flat_m).dot(&laid.flat_normal) / beam_cos
        };
        let mut volts = [0.0; 2];
        let mut reading_mm = [0.0; 2];
        let actual = cell.actual_head.head.lasers.iter();
        for ((v, l), (l_actual, zero)) in volts
            .iter_mut()
            .zip(&cell.head.lasers)
            .zip(actual.zip(&cell.actual_head.zero_mm))
        {
            let mid = l.mid_mm();
            let noise = Normal::new(0.0, l.sigma_mm()).map_err(options_error)?;
            let h = mid + height(l_actual.position_mm) + zero;
            reading_mm[0] += h / 2.0;
            reading_mm[1] += (mid + height(l.position_mm)) / 2.0;
            *v = volts_for_height(l, h + noise.sample(rng));
        }
        Ok((volts, reading_mm))
    }

    /// The truth of step `step` from the frames before (`a`) and after
    /// (`b`), in the plate's axes (see [`TrueStep::error_um`]).
    fn true_step(
        &self,
        plate: &Matrix3<f64>,
        step: usize,
        a: &FramePoints,
        b: &FramePoints,
    ) -> TrueStep {
        let (pa, pb) = (&a.points, &b.points);
        // The point the actual camera images, against the manifest camera
        // point on the nominal model.
        let (ia, ib) = (&a.imaged, &b.imaged);
        let ec = plate.tr_mul(&((ib - ia) - (pb[2] - pa[2])));
        let el = plate.tr_mul(&((pb[1] - pa[1]) - (pb[3] - pa[3])));
        let (ra, rb) = (a.reading_mm, b.reading_mm);
        let ez_um = 1e3 * ((rb[0] - ra[0]) - (rb[1] - ra[1]));
        TrueStep {
            line: self.line.name.clone(),
            step,
            error_um: [ec.x * 1e6, ec.y * 1e6, el.z * 1e6 + ez_um],
        }
    }

    /// Renders the scenes in parallel into `frames_dir`.
    fn render(
        &self,
        frames_dir: &std::path::Path,
        scenes: &[(String, RulerScene)],
    ) -> Result<(), SynthError> {
        let render_error = |frame: usize, e: &dyn std::fmt::Display| SynthError::Render {
            line: self.line.name.clone(),
            frame,
            problem: e.to_string(),
        };
        scenes
            .par_iter()
            .enumerate()
            .try_for_each(|(k, (name, scene))| {
                let (img, _) = render(&self.cell.camera, &self.cell.ruler, scene)
                    .map_err(|e| render_error(k, &e))?;
                let mut png = Vec::new();
                img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                    .map_err(|e| render_error(k, &e))?;
                write_atomic(&frames_dir.join(name), &png)?;
                Ok(())
            })
    }
}

/// Writes `robot.toml` (the nominal robot), `actual_robot.toml` (the
/// truth: the nominal with the assigned errors) and `manifest.toml`.
fn write_manifest(
    out: &std::path::Path,
    cell: &Cell,
    design: &Design,
    options: &SynthOptions,
    lines: Vec<LineSpec>,
) -> Result<(), SynthError> {
    let seed = options.seed;
    // A rule with graduation errors states its grade in its own file.
    let ruler = if options.graduation_um > 0.0 {
        let spec = RulerSpec {
            graduation_sigma_um: options.graduation_um,
            ..cell.ruler.clone()
        };
        let text = toml::to_string(&spec).map_err(options_error)?;
        write_atomic(&out.join("ruler.toml"), text.as_bytes())?;
        Some("ruler.toml".into())
    } else {
        None
    };
    write_atomic(
        &out.join("robot.toml"),
        crate::robot::file::robot_to_toml(&cell.nominal).as_bytes(),
    )?;
    let actual = format!(
        "# The truth of the synthetic campaign (seed {seed}): robot.toml with the assigned errors.\n{}",
        crate::robot::file::robot_to_toml(&cell.actual)
    );
    write_atomic(&out.join("actual_robot.toml"), actual.as_bytes())?;
    let manifest = Manifest {
        robot: "robot.toml".into(),
        camera: None,
        ruler,
        ruler_certificate: None,
        head: cell.head.clone(),
        lines,
    };
    let manifest = format!(
        "# Synthetic campaign `{}` (seed {}). Paths are relative to this file.\n{}",
        design.name,
        seed,
        toml::to_string(&manifest).map_err(options_error)?
    );
    write_atomic(&out.join("manifest.toml"), manifest.as_bytes())?;
    Ok(())
}
