//! Synthetic camera frames of the ruled straight edge, with their truth.
//!
//! Honest frames: the scene (a bright ruler, dark graduation marks starting
//! at its edge, a darker background) is reduced to a fine grid of F×F cells
//! per pixel by **exact area coverage** (polygon clipping), blurred there by
//! the PSF (Gaussian, or a defocus disk), box-integrated to pixels, lit with
//! an illumination gradient, given shot and read noise from a seeded RNG and
//! rounded to 8 bits. Nothing here is shared with the measurement in
//! `crate::ruler`: it must find the lines on its own.
//!
//! Geometry in object µm (see `crate::optics`): the edge passes through the
//! true intersection `p0` with direction `t = (cos θ, sin θ)`; the ruler lies
//! on the side `n = (−sin θ, cos θ)`. Mark k is centred at `p0 + k·pitch·t`
//! (k = 0 is the centre mark), `mark_width` wide, from the edge to depth
//! `mark_length(index0 + k)`. A camera that looks at the plate obliquely
//! sees it foreshortened ([`Foreshortening`]): a unit step along the ruler
//! images to `α·t`, one into it to `β·(cos s·n + sin s·t)`, and the marks
//! become parallelograms (orthographic: the affine image of the plate).
//! An interlaced frame ([`Interlace`]) is two such drawings, one per field
//! of rows. The drawing itself is in the `draw` module.
//!
//! A camera with lens distortion (`Camera::distortion`) gives a distorted
//! image: each fine cell of the image sees the scene at the undistorted
//! point of its centre, through the local affine map of the undistortion
//! (`synth::lens`, with the approximation's bound). The truth stays in
//! object (ideal) coordinates.

use image::GrayImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::draw::{Canvas, Fine, Plate};
use super::lens::Lens;
use super::stains::{Scratch, Speck};
use crate::optics::{Camera, RulerSpec};

/// Point-spread function of the lens, in the object plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Psf {
    /// Gaussian with standard deviation `sigma_um`.
    Gaussian {
        /// σ (µm).
        sigma_um: f64,
    },
    /// Uniform disk (defocus) of radius `radius_um`.
    Disk {
        /// Radius (µm).
        radius_um: f64,
    },
}

/// The affine image of the ruler's plane in an oblique view (orthographic
/// projection): the scale along the ruler `α`, the scale into it `β` and
/// the skew `s` of the marks' direction from the edge normal. A square
/// view is `α = β = 1`, `s = 0`; a view tilted by τ about the ruler's
/// direction is `β = cos τ`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Foreshortening {
    /// α: image length per object length along the ruler.
    pub along_scale: f64,
    /// β: image length per object length into the ruler.
    pub into_scale: f64,
    /// s: angle of the marks from the edge normal, towards t (deg).
    pub skew_deg: f64,
}

impl Default for Foreshortening {
    fn default() -> Self {
        Foreshortening {
            along_scale: 1.0,
            into_scale: 1.0,
            skew_deg: 0.0,
        }
    }
}

/// Everything that defines one synthetic frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RulerScene {
    /// True intersection of the centre mark's centre line with the edge (px).
    pub intersection_px: [f64; 2],
    /// Direction of the edge in the object plane (deg, from +x towards +y).
    pub angle_deg: f64,
    /// Graduation number of the centre mark (sets the mark lengths).
    pub centre_index: i64,
    /// Background (beyond the edge) level (DN).
    pub background_dn: f64,
    /// Ruler level (DN).
    pub ruler_dn: f64,
    /// Mark level (DN).
    pub mark_dn: f64,
    /// Point-spread function.
    pub psf: Psf,
    /// Relative illumination change per mm along x and y (e.g. 0.05).
    pub gradient_per_mm: [f64; 2],
    /// Read noise (DN).
    pub read_noise_dn: f64,
    /// Electrons per DN for shot noise (0: no shot noise).
    pub electrons_per_dn: f64,
    /// Noise seed.
    pub seed: u64,
    /// Fine cells per pixel side (≥ 4 gives ≥ 16 per pixel).
    pub supersample: usize,
    /// How the plate is foreshortened (square view by default).
    #[serde(default)]
    pub foreshortening: Foreshortening,
    /// Marks drawn with only a fraction of their contrast (vignetting, a
    /// worn ruler); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faded_marks: Vec<FadedMark>,
    /// Marks not drawn at all, by their offset `k` from the centre mark (a
    /// ruler defect); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_marks: Vec<i64>,
    /// Specks of dust on the ruler and the plate; none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub specks: Vec<Speck>,
    /// Scratches on the ruler and the plate; none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scratches: Vec<Scratch>,
    /// Specular glints (light reflected by the polished steel into the
    /// lens); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub glints: Vec<Glint>,
    /// Interlaced exposure: the odd rows exposed at another instant than
    /// the even rows; none (progressive) by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interlace: Option<Interlace>,
    /// Marks displaced from their nominal place along the ruler (the
    /// rule's graduation errors, relative to the centre mark's); none by
    /// default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mark_offsets: Vec<MarkOffset>,
}

/// A mark `k` (offset from the centre mark) that stands `along_um` from
/// its nominal place `k·pitch` along the scene's edge direction t, on the
/// ruler (object µm before foreshortening): a graduation error relative to
/// the centre mark's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarkOffset {
    /// The mark's offset from the centre mark (marks).
    pub k: i64,
    /// Its displacement along t on the ruler (µm).
    pub along_um: f64,
}

/// A specular glint: a bright spot imaged through the lens, added to the
/// scene's light after the illumination gradient (a reflection of the lamp
/// is not lit by it) and before the noise; the 8-bit rounding clips it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Glint {
    /// Its centre (px).
    pub at_px: [f64; 2],
    /// Its Gaussian σ in the image, the PSF included (px).
    pub sigma_px: f64,
    /// Its peak above the scene (DN; far above full scale for a glint
    /// that saturates).
    pub peak_dn: f64,
}

impl Glint {
    /// Its light at pixel centre (u, v) (DN).
    pub(super) fn at(&self, u: f64, v: f64) -> f64 {
        let r2 = (u - self.at_px[0]).powi(2) + (v - self.at_px[1]).powi(2);
        self.peak_dn * (-0.5 * r2 / (self.sigma_px * self.sigma_px)).exp()
    }
}

/// A frame from an interlaced (CCIR) camera whose two fields are exposed
/// 20 ms apart: field 1 is the even rows (j = 0, 2, …, counted from 0 at
/// the top), field 2 the odd rows. The odd rows see the whole scene
/// rigidly shifted by `field_offset_px` against the even rows (the head
/// moved between the fields); the noise stays independent per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interlace {
    /// Odd field minus even field: the scene's shift (px, along u and v).
    pub field_offset_px: [f64; 2],
}

/// A mark drawn with a fraction of its contrast.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FadedMark {
    /// Offset from the scene's centre mark in graduations.
    pub k: i64,
    /// Its contrast against the ruler as a fraction of the full contrast
    /// (1: as drawn normally, 0: not drawn).
    pub contrast: f64,
}

impl RulerScene {
    /// A clean default: centre of the image, edge along x, σ = 1 px blur,
    /// contrast 120 DN, paper noise levels.
    pub fn centred(camera: &Camera) -> Self {
        RulerScene {
            intersection_px: [
                camera.size_px[0] as f64 / 2.0,
                camera.size_px[1] as f64 / 2.0,
            ],
            angle_deg: 0.0,
            centre_index: 1,
            background_dn: 40.0,
            ruler_dn: 160.0,
            mark_dn: 40.0,
            psf: Psf::Gaussian {
                sigma_um: camera.pixel_um()[0],
            },
            gradient_per_mm: [0.0, 0.0],
            read_noise_dn: 2.0,
            electrons_per_dn: 20.0,
            seed: 0,
            supersample: 4,
            foreshortening: Foreshortening::default(),
            faded_marks: Vec::new(),
            missing_marks: Vec::new(),
            specks: Vec::new(),
            scratches: Vec::new(),
            glints: Vec::new(),
            interlace: None,
            mark_offsets: Vec::new(),
        }
    }

    /// Fraction of the full contrast with which mark `k` is drawn.
    pub(super) fn mark_contrast(&self, k: i64) -> f64 {
        if self.missing_marks.contains(&k) {
            return 0.0;
        }
        self.faded_marks
            .iter()
            .find(|f| f.k == k)
            .map_or(1.0, |f| f.contrast)
    }
}

impl RulerScene {
    /// The graduation whose centre line meets the edge nearest the foot of
    /// the image centre on the edge (mark k meets it at `p0 + k·α·pitch·t`).
    pub fn nearest(&self, camera: &Camera, ruler: &RulerSpec) -> NearestMark {
        let theta = self.angle_deg.to_radians();
        let t = [theta.cos(), theta.sin()];
        let pitch_um = ruler.pitch_mm * 1000.0 * self.foreshortening.along_scale;
        let p0 = camera.to_um(self.intersection_px[0], self.intersection_px[1]);
        let [fw, fh] = camera.field_um();
        let s_centre = t[0] * (fw / 2.0 - p0[0]) + t[1] * (fh / 2.0 - p0[1]);
        let k = (s_centre / pitch_um).round();
        let p = [p0[0] + k * pitch_um * t[0], p0[1] + k * pitch_um * t[1]];
        NearestMark {
            k: k as i64,
            intersection_px: camera.to_px(p[0], p[1]),
            intersection_um: p,
            from_centre_um: k * pitch_um - s_centre,
        }
    }

    /// Places the edge so that the mark nearest the foot of the image
    /// centre on the edge (this scene's centre mark, `from_centre_um` along
    /// the edge from that foot) runs into the image border after `stub_px`
    /// px: the image centre lies beyond the edge, on the background, and the
    /// mark is cut to a stub. Square views only (the mark runs along the
    /// edge normal). Fails when the edge would have to pass beyond the
    /// image centre.
    pub fn cut_centre_mark(
        &mut self,
        camera: &Camera,
        stub_px: f64,
        from_centre_um: f64,
    ) -> Result<(), SceneError> {
        let theta = self.angle_deg.to_radians();
        let (t, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
        let [pw, ph] = camera.pixel_um();
        let [fw, fh] = camera.field_um();
        let c = [fw / 2.0, fh / 2.0];
        let q = [c[0] + from_centre_um * t[0], c[1] + from_centre_um * t[1]];
        // Distance from q along n to the border: the nearer of the two
        // borders the ray heads for (one per axis it moves along).
        let room = [(q[0], n[0], fw), (q[1], n[1], fh)]
            .into_iter()
            .filter(|&(_, dir, _)| dir.abs() > 1e-12)
            .map(|(at, dir, size)| (if dir > 0.0 { size - at } else { -at }) / dir)
            .fold(f64::INFINITY, f64::min);
        let stub_um = stub_px / (n[0] / pw).hypot(n[1] / ph);
        let d = room - stub_um;
        if !(d > 0.0 && stub_px >= 0.0) {
            return Err(SceneError(format!(
                "a stub of {stub_px} px would put the edge beyond the image centre"
            )));
        }
        let p0 = [q[0] + d * n[0], q[1] + d * n[1]];
        self.intersection_px = camera.to_px(p0[0], p0[1]);
        Ok(())
    }
}

/// A true line: a point on it and its unit direction, in px and in µm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueLine {
    /// A point on the line (px).
    pub point_px: [f64; 2],
    /// The point in µm.
    pub point_um: [f64; 2],
    /// Unit direction in µm coordinates.
    pub direction_um: [f64; 2],
}

/// One visible graduation mark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueMark {
    /// Offset from the centre mark in graduations.
    pub k: i64,
    /// Graduation number.
    pub index: i64,
    /// Intersection of its centre line with the edge (px).
    pub intersection_px: [f64; 2],
    /// Length into the ruler (mm).
    pub length_mm: f64,
}

/// The graduation nearest the foot of the image centre on the edge.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NearestMark {
    /// Offset from the scene's centre mark in graduations.
    pub k: i64,
    /// Intersection of its centre line with the edge (px); it may lie
    /// outside the image.
    pub intersection_px: [f64; 2],
    /// The same in µm.
    pub intersection_um: [f64; 2],
    /// Its foot minus the image centre's foot, along the edge (µm).
    pub from_centre_um: f64,
}

/// What a frame truly shows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RulerTruth {
    /// The centre intersection (px).
    pub intersection_px: [f64; 2],
    /// The centre intersection (µm).
    pub intersection_um: [f64; 2],
    /// The edge line.
    pub edge: TrueLine,
    /// The centre mark's centre line.
    pub centre_mark: TrueLine,
    /// Marks whose edge intersection lies in the image.
    pub marks: Vec<TrueMark>,
    /// The graduation whose centre line meets the edge nearest the foot of
    /// the image centre on the edge: the one a measurement must report.
    #[serde(default)]
    pub nearest: NearestMark,
    /// An interlaced frame's field offset, odd field minus even field (px);
    /// none for a progressive frame. The intersection, the lines, the marks
    /// and `nearest` above are then those of the midpoint between the two
    /// fields' instants: the mean of the two fields' positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field_offset_px: Option<[f64; 2]>,
    /// The scene.
    pub scene: RulerScene,
}

/// A scene that cannot be rendered.
#[derive(Debug, thiserror::Error)]
#[error("synthetic scene: {0}")]
pub struct SceneError(pub String);

impl RulerScene {
    fn validate(&self) -> Result<(), SceneError> {
        let finite = [
            self.intersection_px[0],
            self.intersection_px[1],
            self.angle_deg,
            self.background_dn,
            self.ruler_dn,
            self.mark_dn,
            self.gradient_per_mm[0],
            self.gradient_per_mm[1],
        ];
        let offset = self.interlace.map_or([0.0; 2], |i| i.field_offset_px);
        if finite.iter().chain(&offset).any(|x| !x.is_finite()) {
            return Err(SceneError("every number must be finite".into()));
        }
        let blur = match self.psf {
            Psf::Gaussian { sigma_um } => sigma_um,
            Psf::Disk { radius_um } => radius_um,
        };
        if !(blur.is_finite() && blur > 0.0 && blur < 200.0) {
            return Err(SceneError(format!("blur {blur} µm must be in (0, 200)")));
        }
        if !(self.read_noise_dn >= 0.0 && self.electrons_per_dn >= 0.0) {
            return Err(SceneError("noise parameters must be non-negative".into()));
        }
        let f = self.foreshortening;
        if !((0.5..=1.5).contains(&f.along_scale)
            && (0.5..=1.5).contains(&f.into_scale)
            && f.skew_deg.abs() < 30.0)
        {
            return Err(SceneError(format!(
                "foreshortening α {} and β {} must be in [0.5, 1.5], the skew {}° within ±30°",
                f.along_scale, f.into_scale, f.skew_deg
            )));
        }
        if self
            .glints
            .iter()
            .any(|g| !(g.sigma_px > 0.0 && g.sigma_px.is_finite() && g.peak_dn.is_finite()))
        {
            return Err(SceneError(
                "a glint's σ must be positive and its peak finite".into(),
            ));
        }
        if !(1..=16).contains(&self.supersample) {
            return Err(SceneError(format!(
                "supersample {} must be 1..=16",
                self.supersample
            )));
        }
        Ok(())
    }
}

/// Renders one frame and its truth.
///
/// An interlaced scene ([`Interlace`]) is drawn twice: the even rows from
/// the scene as given, the odd rows from it shifted by the field offset;
/// its truth is the midpoint between the two fields.
pub fn render(
    camera: &Camera,
    ruler: &RulerSpec,
    scene: &RulerScene,
) -> Result<(GrayImage, RulerTruth), SceneError> {
    scene.validate()?;
    camera.check().map_err(SceneError)?;
    ruler.check().map_err(SceneError)?;
    let fine = Fine::new(camera, scene);
    let lens = match &camera.distortion {
        Some(d) => Some(Lens::new(d, camera.pixel_um(), &fine.geometry())?),
        None => None,
    };
    let canvas = Canvas {
        camera,
        ruler,
        scene,
        plate: Plate::new(ruler, scene),
        fine,
        lens,
    };
    let [w_px, h_px] = [camera.size_px[0] as usize, camera.size_px[1] as usize];
    let at = scene.intersection_px;
    let p0 = camera.to_um(at[0], at[1]);
    let mut expected = vec![0.0; w_px * h_px];
    let offset = scene.interlace.map(|i| i.field_offset_px);
    match offset {
        None => canvas.expose(&canvas.draw(p0)?, None, &mut expected),
        Some(d) => {
            let odd = camera.to_um(at[0] + d[0], at[1] + d[1]);
            for (parity, p) in [(0, p0), (1, odd)] {
                canvas.expose(&canvas.draw(p)?, Some(parity), &mut expected);
            }
        }
    }
    let img = canvas.add_noise(&expected);

    // The truth at the midpoint between the fields' instants.
    let d = offset.unwrap_or([0.0; 2]);
    let mut mid = scene.clone();
    mid.intersection_px = [at[0] + 0.5 * d[0], at[1] + 0.5 * d[1]];
    let pm = camera.to_um(mid.intersection_px[0], mid.intersection_px[1]);
    let plate = &canvas.plate;
    let line = |p: [f64; 2], d: [f64; 2]| TrueLine {
        point_px: camera.to_px(p[0], p[1]),
        point_um: p,
        direction_um: d,
    };
    let truth = RulerTruth {
        intersection_px: mid.intersection_px,
        intersection_um: pm,
        edge: line(pm, plate.t),
        centre_mark: line(pm, [plate.b[0] / plate.beta, plate.b[1] / plate.beta]),
        marks: canvas.true_marks(pm),
        nearest: mid.nearest(camera, ruler),
        field_offset_px: offset,
        scene: scene.clone(),
    };
    Ok((img, truth))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interlaced_frames_are_two_progressive_fields() {
        // The even rows are the scene as given, the odd rows the scene
        // shifted by the field offset, pixel for pixel (the noise is drawn
        // in the same order); the truth is the midpoint.
        let camera = Camera::default();
        let ruler = RulerSpec::default();
        let mut scene = RulerScene::centred(&camera);
        scene.angle_deg = 23.0;
        scene.seed = 5;
        let d = [0.31, -0.17];
        let mut shifted = scene.clone();
        shifted.intersection_px = [
            scene.intersection_px[0] + d[0],
            scene.intersection_px[1] + d[1],
        ];
        let mut interlaced = scene.clone();
        interlaced.interlace = Some(Interlace { field_offset_px: d });
        let (even, _) = render(&camera, &ruler, &scene).unwrap();
        let (odd, _) = render(&camera, &ruler, &shifted).unwrap();
        let (both, truth) = render(&camera, &ruler, &interlaced).unwrap();
        for (j, row) in both.rows().enumerate() {
            let field = if j % 2 == 0 { &even } else { &odd };
            assert!(row.eq(field.rows().nth(j).unwrap()), "row {j}");
        }
        let mid = [0, 1].map(|k| scene.intersection_px[k] + 0.5 * d[k]);
        // The same arithmetic as the renderer's (exact), and the line's
        // point through µm and back (to rounding).
        let close = |a: [f64; 2], b: [f64; 2], tol: f64| (0..2).all(|k| (a[k] - b[k]).abs() <= tol);
        assert!(close(truth.intersection_px, mid, 0.0));
        assert!(truth.field_offset_px.is_some_and(|t| close(t, d, 0.0)));
        assert!(close(truth.edge.point_px, mid, 1e-9));
        // A progressive scene's truth says nothing of fields, in JSON too.
        let (_, plain) = render(&camera, &ruler, &scene).unwrap();
        assert_eq!(plain.field_offset_px, None);
        let json = serde_json::to_string(&plain).unwrap();
        assert!(!json.contains("field_offset") && !json.contains("interlace"));
    }
}

/// Ranges from which [`random_scene`] draws a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneRanges {
    /// Gaussian blur σ (px of the horizontal pitch), or the defocus disk
    /// radius when `disk`.
    pub blur_px: [f64; 2],
    /// Ruler minus background (DN).
    pub contrast_dn: [f64; 2],
    /// Edge angle (deg).
    pub angle_deg: [f64; 2],
    /// Largest offset of the intersection from the image centre (px).
    pub offset_px: f64,
    /// Background level (DN).
    pub background_dn: f64,
    /// Read noise (DN).
    pub read_noise_dn: f64,
    /// Electrons per DN (shot noise; 0 for none).
    pub electrons_per_dn: f64,
    /// Illumination gradient magnitude (relative per mm), random direction.
    pub gradient_per_mm: f64,
    /// The PSF's kind: Gaussian, or a defocus disk.
    pub psf: PsfKind,
}

/// The kind of point-spread function a random scene draws (its size from
/// [`SceneRanges::blur_px`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PsfKind {
    /// Gaussian of σ `blur_px`: a focused lens.
    #[default]
    Gaussian,
    /// Uniform disk of radius `blur_px`: defocus.
    Disk,
}

impl Default for SceneRanges {
    /// The regression set of the ruler issue: σ 0.8–1.5 px, contrast
    /// 80–160 DN, read noise 2 DN plus shot noise, any angle.
    fn default() -> Self {
        SceneRanges {
            blur_px: [0.8, 1.5],
            contrast_dn: [80.0, 160.0],
            angle_deg: [0.0, 360.0],
            offset_px: 40.0,
            background_dn: 40.0,
            read_noise_dn: 2.0,
            electrons_per_dn: 20.0,
            gradient_per_mm: 0.03,
            psf: PsfKind::Gaussian,
        }
    }
}

/// A scene drawn from `ranges` with a seeded RNG: random angle, sub-pixel
/// position, blur, contrast, centre-mark number and illumination gradient.
pub fn random_scene(camera: &Camera, ranges: &SceneRanges, seed: u64) -> RulerScene {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x05ee_d0f5_ca1e);
    let uniform = |rng: &mut ChaCha8Rng, r: [f64; 2]| {
        if r[1] > r[0] {
            rng.random_range(r[0]..r[1])
        } else {
            r[0]
        }
    };
    let blur_um = uniform(&mut rng, ranges.blur_px) * camera.pixel_um()[0];
    let contrast = uniform(&mut rng, ranges.contrast_dn);
    let o = ranges.offset_px.max(0.0);
    let centre = [
        camera.size_px[0] as f64 / 2.0,
        camera.size_px[1] as f64 / 2.0,
    ];
    let g_dir: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    RulerScene {
        intersection_px: [
            centre[0]
                + if o > 0.0 {
                    rng.random_range(-o..o)
                } else {
                    0.0
                },
            centre[1]
                + if o > 0.0 {
                    rng.random_range(-o..o)
                } else {
                    0.0
                },
        ],
        angle_deg: uniform(&mut rng, ranges.angle_deg),
        centre_index: rng.random_range(0..10),
        background_dn: ranges.background_dn,
        ruler_dn: ranges.background_dn + contrast,
        mark_dn: ranges.background_dn,
        psf: match ranges.psf {
            PsfKind::Disk => Psf::Disk { radius_um: blur_um },
            PsfKind::Gaussian => Psf::Gaussian { sigma_um: blur_um },
        },
        gradient_per_mm: [
            ranges.gradient_per_mm * g_dir.cos(),
            ranges.gradient_per_mm * g_dir.sin(),
        ],
        read_noise_dn: ranges.read_noise_dn,
        electrons_per_dn: ranges.electrons_per_dn,
        seed,
        supersample: 4,
        foreshortening: Foreshortening::default(),
        faded_marks: Vec::new(),
        missing_marks: Vec::new(),
        specks: Vec::new(),
        scratches: Vec::new(),
        glints: Vec::new(),
        interlace: None,
        mark_offsets: Vec::new(),
    }
}
