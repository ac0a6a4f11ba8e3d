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
//!
//! A camera with lens distortion (`Camera::distortion`) gives a distorted
//! image: each fine cell of the image sees the scene at the undistorted
//! point of its centre, through the local affine map of the undistortion
//! (`synth::lens`, with the approximation's bound). The truth stays in
//! object (ideal) coordinates.

use image::GrayImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::blur::{Grid, disk_blur, gaussian_blur};
use super::lens::{Fine, Lens};
use super::stains::{self, GridFrame, Scratch, Speck};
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
    fn at(&self, u: f64, v: f64) -> f64 {
        let r2 = (u - self.at_px[0]).powi(2) + (v - self.at_px[1]).powi(2);
        self.peak_dn * (-0.5 * r2 / (self.sigma_px * self.sigma_px)).exp()
    }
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
        }
    }

    /// Fraction of the full contrast with which mark `k` is drawn.
    fn mark_contrast(&self, k: i64) -> f64 {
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
    /// The scene.
    pub scene: RulerScene,
}

/// A half-plane `a·x + b·y ≥ c` in µm.
#[derive(Clone, Copy, Debug)]
pub(super) struct HalfPlane {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

/// Area of the axis-aligned cell `[x0, x0+w] × [y0, y0+h]` inside the convex
/// intersection of `planes`, by clipping the cell polygon.
pub(super) fn coverage(x0: f64, y0: f64, w: f64, h: f64, planes: &[HalfPlane]) -> f64 {
    let (cx, cy) = (x0 + 0.5 * w, y0 + 0.5 * h);
    let mut partial: [Option<HalfPlane>; 4] = [None; 4];
    let mut np = 0;
    for p in planes {
        let d = p.a * cx + p.b * cy - p.c;
        let r = 0.5 * (p.a.abs() * w + p.b.abs() * h);
        if d <= -r {
            return 0.0;
        }
        if d < r {
            partial[np] = Some(*p);
            np += 1;
        }
    }
    if np == 0 {
        return 1.0;
    }
    let mut poly: Vec<[f64; 2]> = vec![[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]];
    for p in partial.iter().take(np).flatten() {
        let mut out = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            let da = p.a * a[0] + p.b * a[1] - p.c;
            let db = p.a * b[0] + p.b * b[1] - p.c;
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        poly = out;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    let mut area2 = 0.0;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        area2 += a[0] * b[1] - b[0] * a[1];
    }
    (0.5 * area2.abs() / (w * h)).clamp(0.0, 1.0)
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
        if finite.iter().any(|x| !x.is_finite()) {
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
pub fn render(
    camera: &Camera,
    ruler: &RulerSpec,
    scene: &RulerScene,
) -> Result<(GrayImage, RulerTruth), SceneError> {
    scene.validate()?;
    camera.check().map_err(SceneError)?;
    ruler.check().map_err(SceneError)?;
    let f = scene.supersample;
    let [pw, ph] = camera.pixel_um();
    let (cw, ch) = (pw / f as f64, ph / f as f64);
    let [w_px, h_px] = [camera.size_px[0] as usize, camera.size_px[1] as usize];
    let theta = scene.angle_deg.to_radians();
    let t = [theta.cos(), theta.sin()];
    let n = [-theta.sin(), theta.cos()];
    let p0 = camera.to_um(scene.intersection_px[0], scene.intersection_px[1]);
    let fs = scene.foreshortening;
    let (alpha, beta, skew) = (fs.along_scale, fs.into_scale, fs.skew_deg.to_radians());
    // Image pitch along t; the marks' direction into the ruler, scaled (the
    // image of a unit object step into the ruler).
    let pitch = ruler.pitch_mm * 1000.0 * alpha;
    let half_w = 0.5 * ruler.mark_width_mm * 1000.0;
    let b = [
        beta * (skew.cos() * n[0] + skew.sin() * t[0]),
        beta * (skew.cos() * n[1] + skew.sin() * t[1]),
    ];
    // Dual of t for the marks' sides: a*·(α t) = 1, a*·b = 0.
    let a_dual = [
        (t[0] - skew.tan() * n[0]) / alpha,
        (t[1] - skew.tan() * n[1]) / alpha,
    ];

    // Margin of fine cells around the image so the PSF sees the scene
    // beyond the border.
    let reach_um = match scene.psf {
        Psf::Gaussian { sigma_um } => 4.0 * sigma_um,
        Psf::Disk { radius_um } => radius_um,
    };
    let mx = (reach_um / cw).ceil() as usize + 1;
    let my = (reach_um / ch).ceil() as usize + 1;
    let nx = w_px * f + 2 * mx;
    let ny = h_px * f + 2 * my;
    let x_origin = -(mx as f64) * cw;
    let y_origin = -(my as f64) * ch;

    // The ruler half-plane n·(p − p0) ≥ 0.
    let ruler_plane = HalfPlane {
        a: n[0],
        b: n[1],
        c: n[0] * p0[0] + n[1] * p0[1],
    };
    let (bg, rl, mk) = (scene.background_dn, scene.ruler_dn, scene.mark_dn);
    let mut grid = Grid {
        nx,
        ny,
        data: vec![0.0; nx * ny],
    };
    let fine = Fine {
        x_origin,
        y_origin,
        cw,
        ch,
        nx,
        ny,
    };
    let lens = match &camera.distortion {
        Some(d) => Some(Lens::new(d, [pw, ph], &fine)?),
        None => None,
    };
    match &lens {
        Some(l) => l.fill_ruler(&mut grid, &fine, ruler_plane, [bg, rl])?,
        None => fill_ruler(&mut grid, &fine, ruler_plane, [bg, rl]),
    }
    // Marks: loop over each mark's bounding box only.
    let diag = (camera.field_um()[0].powi(2) + camera.field_um()[1].powi(2)).sqrt();
    let kmax = (diag / pitch).ceil() as i64 + 1;
    let mut marks = Vec::new();
    for k in -kmax..=kmax {
        let depth_dn = (rl - mk) * scene.mark_contrast(k);
        let index = scene.centre_index + k;
        let len = ruler.mark_length_of(index) * 1000.0;
        let c = [
            p0[0] + k as f64 * pitch * t[0],
            p0[1] + k as f64 * pitch * t[1],
        ];
        let ac = a_dual[0] * c[0] + a_dual[1] * c[1];
        let planes = [
            HalfPlane {
                a: a_dual[0],
                b: a_dual[1],
                c: ac - half_w,
            },
            HalfPlane {
                a: -a_dual[0],
                b: -a_dual[1],
                c: -ac - half_w,
            },
            ruler_plane,
            HalfPlane {
                a: -n[0],
                b: -n[1],
                c: -(n[0] * c[0] + n[1] * c[1]) - len * (n[0] * b[0] + n[1] * b[1]),
            },
        ];
        let w = [half_w * alpha * t[0], half_w * alpha * t[1]];
        let corners = [
            [c[0] - w[0], c[1] - w[1]],
            [c[0] + w[0], c[1] + w[1]],
            [c[0] - w[0] + len * b[0], c[1] - w[1] + len * b[1]],
            [c[0] + w[0] + len * b[0], c[1] + w[1] + len * b[1]],
        ];
        let (xmin, xmax) = corners
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
        let (ymin, ymax) = corners
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
        let bbox_um = [xmin, xmax, ymin, ymax];
        match &lens {
            Some(l) => l.add_mark(&mut grid, &fine, &planes, bbox_um, depth_dn)?,
            None => add_mark(&mut grid, &fine, &planes, bbox_um, depth_dn),
        }
        let [u, v] = camera.to_px(c[0], c[1]);
        if u >= 0.0 && v >= 0.0 && u < w_px as f64 && v < h_px as f64 {
            marks.push(TrueMark {
                k,
                index,
                intersection_px: [u, v],
                length_mm: len / 1000.0,
            });
        }
    }

    let at = GridFrame {
        origin_um: [x_origin, y_origin],
        cell_um: [cw, ch],
    };
    stains::draw(&mut grid, &at, camera, &scene.specks, &scene.scratches);

    match scene.psf {
        Psf::Gaussian { sigma_um } => gaussian_blur(&mut grid, sigma_um / cw, sigma_um / ch),
        Psf::Disk { radius_um } => disk_blur(&mut grid, radius_um / cw, radius_um / ch),
    }

    // Box-integrate to pixels, light, add noise, round.
    let mut rng = ChaCha8Rng::seed_from_u64(scene.seed);
    let centre = camera.to_um(w_px as f64 / 2.0, h_px as f64 / 2.0);
    let mut img = GrayImage::new(w_px as u32, h_px as u32);
    let inv = 1.0 / (f * f) as f64;
    for v in 0..h_px {
        for u in 0..w_px {
            let mut sum = 0.0;
            for jj in 0..f {
                let row = (my + v * f + jj) * nx + mx + u * f;
                sum += grid.data[row..row + f]
                    .iter()
                    .map(|&x| x as f64)
                    .sum::<f64>();
            }
            let [x, y] = camera.to_um(u as f64 + 0.5, v as f64 + 0.5);
            let light = 1.0
                + scene.gradient_per_mm[0] * (x - centre[0]) / 1000.0
                + scene.gradient_per_mm[1] * (y - centre[1]) / 1000.0;
            let mut dn: f64 = sum * inv * light;
            for g in &scene.glints {
                dn += g.at(u as f64 + 0.5, v as f64 + 0.5);
            }
            if scene.electrons_per_dn > 0.0 {
                let e = dn.max(0.0) * scene.electrons_per_dn;
                dn += e.sqrt() * gauss(&mut rng) / scene.electrons_per_dn;
            }
            dn += scene.read_noise_dn * gauss(&mut rng);
            img.put_pixel(
                u as u32,
                v as u32,
                image::Luma([dn.round().clamp(0.0, 255.0) as u8]),
            );
        }
    }

    let line = |p: [f64; 2], d: [f64; 2]| TrueLine {
        point_px: camera.to_px(p[0], p[1]),
        point_um: p,
        direction_um: d,
    };
    let truth = RulerTruth {
        intersection_px: scene.intersection_px,
        intersection_um: p0,
        edge: line(p0, t),
        centre_mark: line(p0, [b[0] / beta, b[1] / beta]),
        marks,
        nearest: scene.nearest(camera, ruler),
        scene: scene.clone(),
    };
    Ok((img, truth))
}

/// Fills the fine grid with the ruler half-plane `plane` (µm):
/// `levels_dn = [background, ruler]`. Cells wholly on one side need no
/// clipping: the signed distance of their centres is linear along a row.
fn fill_ruler(grid: &mut Grid, fine: &Fine, plane: HalfPlane, levels_dn: [f64; 2]) {
    let [bg, rl] = levels_dn;
    let Fine {
        x_origin,
        y_origin,
        cw,
        ch,
        nx,
        ny,
    } = *fine;
    let reach = 0.5 * (plane.a.abs() * cw + plane.b.abs() * ch);
    for j in 0..ny {
        let y0 = y_origin + j as f64 * ch;
        let d0 = plane.a * (x_origin + 0.5 * cw) + plane.b * (y0 + 0.5 * ch) - plane.c;
        let row = &mut grid.data[j * nx..(j + 1) * nx];
        for (i, cell) in row.iter_mut().enumerate() {
            let d = d0 + i as f64 * plane.a * cw;
            let c = if d >= reach {
                1.0
            } else if d <= -reach {
                0.0
            } else {
                coverage(
                    x_origin + i as f64 * cw,
                    y0,
                    cw,
                    ch,
                    std::slice::from_ref(&plane),
                )
            };
            *cell = (bg + (rl - bg) * c) as f32;
        }
    }
}

/// Darkens the fine grid by `depth_dn` where the mark bounded by `planes`
/// (µm) lies, over its bounding box `[xmin, xmax, ymin, ymax]` (µm) only.
fn add_mark(
    grid: &mut Grid,
    fine: &Fine,
    planes: &[HalfPlane; 4],
    bbox_um: [f64; 4],
    depth_dn: f64,
) {
    let Fine {
        x_origin,
        y_origin,
        cw,
        ch,
        nx,
        ny,
    } = *fine;
    let [xmin, xmax, ymin, ymax] = bbox_um;
    let i0 = (((xmin - x_origin) / cw).floor().max(0.0) as usize).min(nx);
    let i1 = (((xmax - x_origin) / cw).ceil().max(0.0) as usize).min(nx);
    let j0 = (((ymin - y_origin) / ch).floor().max(0.0) as usize).min(ny);
    let j1 = (((ymax - y_origin) / ch).ceil().max(0.0) as usize).min(ny);
    for j in j0..j1 {
        let y0 = y_origin + j as f64 * ch;
        for i in i0..i1 {
            let x0 = x_origin + i as f64 * cw;
            let cov = coverage(x0, y0, cw, ch, planes);
            if cov > 0.0 {
                grid.data[j * nx + i] -= (depth_dn * cov) as f32;
            }
        }
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let x: f64 = StandardNormal.sample(rng);
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_of_a_half_plane_is_exact() {
        // Line x + y ≥ 1 over the unit cell: the triangle above it has area 1/2.
        let p = HalfPlane {
            a: 1.0,
            b: 1.0,
            c: 1.0,
        };
        assert!((coverage(0.0, 0.0, 1.0, 1.0, &[p]) - 0.5).abs() < 1e-15);
        // x ≥ 0.25: three quarters.
        let p = HalfPlane {
            a: 1.0,
            b: 0.0,
            c: 0.25,
        };
        assert!((coverage(0.0, 0.0, 1.0, 1.0, &[p]) - 0.75).abs() < 1e-15);
        // A band 0.25 ≤ x ≤ 0.5 in a 2 × 1 cell: 0.25/2.
        let q = HalfPlane {
            a: -1.0,
            b: 0.0,
            c: -0.5,
        };
        assert!((coverage(0.0, 0.0, 2.0, 1.0, &[p, q]) - 0.125).abs() < 1e-15);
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
    }
}
