//! Synthetic campaigns: a KR-15/2 with assigned DH errors steps along ruled
//! straight edges; every frame is rendered from the actual camera pose
//! relative to the ruler, the lasers read the actual heights with noise,
//! and the controller logs what its nominal model computes.
//!
//! Commanded poses come from the design (`LIN_REL` steps at constant tool
//! orientation); the joint values from nominal inverse kinematics, each
//! started from the previous one; the actual poses from forward kinematics
//! of the robot with the errors at those joint values.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::design::{Design, default_head, line_joints};
use crate::optics::Camera;
use crate::robot::frame::Frame;
use crate::robot::ik::IkError;
use crate::robot::{ParamSet, Robot};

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
}

impl RulerPlacement {
    /// What the camera at `pose` (actual camera point and flange rotation)
    /// with image axes `u_f`, `v_f` (flange frame) sees, for a camera of
    /// `camera` (true magnification).
    pub fn view(
        &self,
        pose: &Frame,
        u_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
        camera: &Camera,
    ) -> View {
        let u = pose.r * u_f;
        let v = pose.r * v_f;
        let rel = pose.p - self.origin_m;
        let j = (rel.dot(&self.along) / self.pitch_m).round() as i64;
        let foot = self.origin_m + self.along * (j as f64 * self.pitch_m);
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
        View {
            graduation: j,
            intersection_px: [x_um / pw, y_um / ph],
            angle_deg: t[1].atan2(t[0]).to_degrees(),
            defocus_m: rel.dot(&self.normal),
            foreshortening: crate::synth::ruler::Foreshortening {
                along_scale: alpha,
                into_scale: bn.hypot(bt),
                skew_deg: bt.atan2(bn).to_degrees(),
            },
        }
    }

    /// The scene's mark number for graduation `j` seen in a view whose
    /// edge direction is `angle_deg`: the scene numbers marks along its t,
    /// which is the ruler's direction or its opposite.
    pub fn scene_index(
        &self,
        j: i64,
        pose: &Frame,
        u_f: &Vector3<f64>,
        v_f: &Vector3<f64>,
        angle_deg: f64,
    ) -> i64 {
        let u = pose.r * u_f;
        let v = pose.r * v_f;
        let a = [u.dot(&self.along), v.dot(&self.along)];
        let t = [angle_deg.to_radians().cos(), angle_deg.to_radians().sin()];
        if a[0] * t[0] + a[1] * t[1] >= 0.0 {
            j
        } else {
            -j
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
        }
    }
}

/// The truth of one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueStep {
    /// Line name.
    pub line: String,
    /// Step number k (frames k → k+1).
    pub step: usize,
    /// Actual minus nominal move: x, y of the camera point, z of the laser
    /// point, in the plate's axes (µm).
    pub error_um: [f64; 3],
}

/// What `truth.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignTruth {
    /// The design.
    pub design: Design,
    /// Parameter names, in the order of `errors`.
    pub parameters: Vec<String>,
    /// The assigned errors (rad, m).
    pub errors: Vec<f64>,
    /// The lens's true magnification.
    pub true_magnification: f64,
    /// Per step.
    pub steps: Vec<TrueStep>,
    /// Largest height error of the camera point against the ruler plane
    /// (µm): the defocus the frames carry.
    pub max_defocus_um: f64,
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
        source: IkError,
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
/// per line `<line>/frames/*.png`, `<line>/lasers.csv`,
/// `<line>/controller.csv`, and `truth.json`. Returns the truth.
pub fn synthesize(
    out: &std::path::Path,
    design: &Design,
    options: &SynthOptions,
) -> Result<CampaignTruth, SynthError> {
    use crate::campaign::controller::{row_from_pose, write_controller_csv};
    use crate::campaign::laser::volts_for_height;
    use crate::io::write_atomic;
    use crate::optics::RulerSpec;
    use crate::synth::ruler::{Psf, RulerScene, render};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use rayon::prelude::*;

    let nominal = crate::robot::preset::kr15_2();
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
    let head = default_head();
    let ruler = RulerSpec::default();
    let true_camera = Camera {
        magnification: options.true_magnification,
        ..Camera::default()
    };
    let u_f = Vector3::from(head.camera_u_axis);
    let v_f = Vector3::from(head.camera_v_axis);
    let cam_pt = head.camera_point_m();
    let las_pt = head.laser_point_m();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(options.seed ^ 0xca3a_16e5);
    let mut truth_steps = Vec::new();
    let mut max_defocus: f64 = 0.0;
    let mut manifest_lines = Vec::new();
    for (li, line) in design.lines.iter().enumerate() {
        // What `run` accepts (see `campaign::read_manifest`).
        if !(line.tilt_deg.is_finite() && line.tilt_deg.abs() <= 45.0) {
            return Err(SynthError::Options(format!(
                "line `{}`: tilt_deg {} must be a number within ±45",
                line.name, line.tilt_deg
            )));
        }
        let qs = line_joints(&nominal, line).map_err(|source| SynthError::Ik {
            line: line.name.clone(),
            source,
        })?;
        let dir = out.join(&line.name);
        let frames_dir = dir.join("frames");
        std::fs::create_dir_all(&frames_dir).map_err(|source| crate::io::WriteError {
            path: frames_dir.clone(),
            source,
        })?;
        // The engineer lays the ruler so that its edge passes just beside
        // the first frame's camera point, graduations growing with the
        // motion, the body on the +90° side (about the plate's normal); and
        // focuses there.
        let plate = line.plate_axes();
        let normal = plate.column(2).into_owned();
        let axis = line.axis.unit();
        let sign = if li % 2 == 0 { 1.0 } else { -1.0 };
        let yaw = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(normal),
            sign * options.ruler_yaw_urad * 1e-6,
        );
        let along = yaw * axis * line.step_mm.signum();
        let into = normal.cross(&along);
        // The flat under the lasers sloping along the line.
        let flat_normal = (normal - axis * (-sign * options.flat_slope_urad * 1e-6)).normalize();
        let cam0 = actual
            .point(&qs[0], &cam_pt)
            .map_err(|e| SynthError::Options(e.to_string()))?;
        let placement = RulerPlacement {
            // Edge 60 µm from the camera point, graduation 0 0.2 mm behind.
            origin_m: cam0 - into * 60e-6 - along * 0.2e-3,
            along,
            into,
            normal,
            pitch_m: ruler.pitch_mm * 1e-3,
        };
        // The flat under the lasers: the plate's plane through the first
        // frame's mean laser spot.
        let flat = actual
            .point(&qs[0], &las_pt)
            .map_err(|e| SynthError::Options(e.to_string()))?;
        let mut scenes = Vec::new();
        let mut laser_csv = String::from("frame,v1,v2\n");
        let mut log = Vec::new();
        // Actual and nominal camera and laser points of the previous frame.
        let mut prev: Option<[Vector3<f64>; 4]> = None;
        for (k, q) in qs.iter().enumerate() {
            let name = format!("frame_{k:04}.png");
            // The camera: the head's camera point with the flange's axes
            // (the robot's own tool point need not be the camera's).
            let flange = actual
                .flange(q)
                .map_err(|e| SynthError::Options(e.to_string()))?;
            let pose = Frame {
                r: flange.r,
                p: flange.point(&cam_pt),
            };
            let npose = nominal
                .tool_pose(q)
                .map_err(|e| SynthError::Options(e.to_string()))?;
            let view = placement.view(&pose, &u_f, &v_f, &true_camera);
            max_defocus = max_defocus.max(view.defocus_m.abs() * 1e6);
            let defocus_um = options.defocus_um_per_um * view.defocus_m.abs() * 1e6;
            let sigma_um = (options.blur_px * true_camera.pixel_um()[0]).hypot(defocus_um);
            let mut scene = RulerScene::centred(&true_camera);
            scene.intersection_px = view.intersection_px;
            scene.angle_deg = view.angle_deg;
            scene.centre_index =
                placement.scene_index(view.graduation, &pose, &u_f, &v_f, view.angle_deg);
            scene.psf = Psf::Gaussian { sigma_um };
            scene.ruler_dn = 150.0;
            scene.gradient_per_mm = [0.01, -0.005];
            scene.seed = options.seed.wrapping_mul(1_000_003) ^ ((li as u64) << 20) ^ k as u64;
            scene.supersample = options.supersample;
            scene.foreshortening = view.foreshortening;
            scenes.push((name.clone(), scene));
            // Lasers: the distance to the flat grows as the head rises;
            // read along the beams (the tool axis), so an oblique view
            // reads the height over the cosine of its tilt.
            let beam_cos = -(flange.r * Vector3::z()).dot(&normal);
            let mut volts = Vec::new();
            for l in &head.lasers {
                let spot = actual
                    .point(q, &Vector3::from(l.position_m()))
                    .map_err(|e| SynthError::Options(e.to_string()))?;
                let mid = 0.5 * (l.range_mm[0] + l.range_mm[1]);
                let noise = Normal::new(0.0, l.sigma_mm())
                    .map_err(|e| SynthError::Options(e.to_string()))?;
                let h =
                    mid + 1e3 * (spot - flat).dot(&flat_normal) / beam_cos + noise.sample(&mut rng);
                volts.push(volts_for_height(l, h));
            }
            laser_csv.push_str(&format!("{name},{:.7},{:.7}\n", volts[0], volts[1]));
            log.push(row_from_pose(&name, q, &npose));
            // The truth of the step just made.
            let a_c = pose.p;
            let a_l = actual
                .point(q, &las_pt)
                .map_err(|e| SynthError::Options(e.to_string()))?;
            let n_c = nominal
                .point(q, &cam_pt)
                .map_err(|e| SynthError::Options(e.to_string()))?;
            let n_l = nominal
                .point(q, &las_pt)
                .map_err(|e| SynthError::Options(e.to_string()))?;
            if let Some([pa_c, pa_l, pn_c, pn_l]) = prev {
                let ec = plate.tr_mul(&((a_c - pa_c) - (n_c - pn_c)));
                let el = plate.tr_mul(&((a_l - pa_l) - (n_l - pn_l)));
                truth_steps.push(TrueStep {
                    line: line.name.clone(),
                    step: k - 1,
                    error_um: [ec.x * 1e6, ec.y * 1e6, el.z * 1e6],
                });
            }
            prev = Some([a_c, a_l, n_c, n_l]);
        }
        let ruler_ref = &ruler;
        let cam_ref = &true_camera;
        scenes
            .par_iter()
            .enumerate()
            .map(|(k, (name, scene))| {
                let (img, _) =
                    render(cam_ref, ruler_ref, scene).map_err(|e| SynthError::Render {
                        line: line.name.clone(),
                        frame: k,
                        problem: e.to_string(),
                    })?;
                let mut png = Vec::new();
                img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                    .map_err(|e| SynthError::Render {
                        line: line.name.clone(),
                        frame: k,
                        problem: e.to_string(),
                    })?;
                write_atomic(&frames_dir.join(name), &png)?;
                Ok(())
            })
            .collect::<Result<Vec<()>, SynthError>>()?;
        write_atomic(&dir.join("lasers.csv"), laser_csv.as_bytes())?;
        write_atomic(
            &dir.join("controller.csv"),
            write_controller_csv(&log).as_bytes(),
        )?;
        manifest_lines.push(crate::campaign::LineSpec {
            name: line.name.clone(),
            axis: line.axis,
            step_mm: line.step_mm,
            tilt_deg: line.tilt_deg,
            frames: format!("{}/frames", line.name).into(),
            lasers: format!("{}/lasers.csv", line.name).into(),
            controller: format!("{}/controller.csv", line.name).into(),
        });
    }
    write_atomic(
        &out.join("robot.toml"),
        crate::robot::file::robot_to_toml(&nominal).as_bytes(),
    )?;
    let manifest = crate::campaign::Manifest {
        robot: "robot.toml".into(),
        camera: None,
        ruler: None,
        head,
        lines: manifest_lines,
    };
    let manifest = format!(
        "# Synthetic campaign `{}` (seed {}). Paths are relative to this file.\n{}",
        design.name,
        options.seed,
        toml::to_string(&manifest).map_err(|e| SynthError::Options(e.to_string()))?
    );
    write_atomic(&out.join("manifest.toml"), manifest.as_bytes())?;
    let truth = CampaignTruth {
        design: design.clone(),
        parameters: set.names(),
        errors: options.errors.clone(),
        true_magnification: options.true_magnification,
        steps: truth_steps,
        max_defocus_um: max_defocus,
    };
    let json =
        serde_json::to_string_pretty(&truth).map_err(|e| SynthError::Options(e.to_string()))?;
    write_atomic(&out.join("truth.json"), json.as_bytes())?;
    Ok(truth)
}
