//! Camera and ruler descriptions, and the conversion from pixels to µm in
//! the ruler (object) plane.
//!
//! Pixel (i, j) covers `[i, i+1) × [j, j+1)`: u to the right (columns), v
//! down (rows); its centre is `(i + 0.5, j + 0.5)`. Object coordinates are
//! `x_um = u_px · pixel_w_um`, `y_um = v_px · pixel_h_um` with the same
//! origin (the image's top-left corner) and axes. Pixels are not square
//! (8.6 × 8.3 µm cells), so every line fit is done in µm.
//!
//! A camera may carry lens distortion ([`Distortion`], OpenCV's model): then
//! the pixels converted to µm are *ideal* (undistorted) pixels; only the
//! image itself is distorted.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod distortion;
pub use distortion::{Distortion, Mat2, NotConverged, UNDISTORT_TOL_PX, inverse};

/// Errors of camera and ruler files.
#[derive(Debug, thiserror::Error)]
pub enum OpticsError {
    /// The file cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field.
        problem: String,
    },
}

/// The camera: sensor and lens.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Sensor size `[width, height]` (px).
    #[serde(deserialize_with = "crate::io::exact")]
    pub size_px: [u32; 2],
    /// Cell size `[horizontal, vertical]` on the sensor (µm).
    #[serde(deserialize_with = "crate::io::exact")]
    pub cell_um: [f64; 2],
    /// Nominal lens magnification (image size / object size).
    pub magnification: f64,
    /// Significant bits per sample in 16-bit frames (8–16): their full
    /// scale is `2^bit_depth − 1`, the saturation level. `None`: the file's
    /// own depth. 8-bit frames' full scale is 255 whatever this says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bit_depth: Option<u8>,
    /// Lens distortion (the `[distortion]` table); none by default, and
    /// then the image's pixels are the ideal ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion: Option<Distortion>,
}

impl Default for Camera {
    /// The paper's Pulnix TM-6CN behind a Rodenstock 2× macro lens.
    fn default() -> Self {
        Camera {
            size_px: [752, 582],
            cell_um: [8.6, 8.3],
            magnification: 2.0,
            bit_depth: None,
            distortion: None,
        }
    }
}

impl Camera {
    /// Object-plane size of one pixel `[w, h]` (µm): 4.30 × 4.15 µm for the
    /// paper's camera.
    pub fn pixel_um(&self) -> [f64; 2] {
        [
            self.cell_um[0] / self.magnification,
            self.cell_um[1] / self.magnification,
        ]
    }

    /// Ideal (undistorted) image point (px) to object point (µm).
    pub fn to_um(&self, u_px: f64, v_px: f64) -> [f64; 2] {
        let [w, h] = self.pixel_um();
        [u_px * w, v_px * h]
    }

    /// Object point (µm) to ideal (undistorted) image point (px).
    pub fn to_px(&self, x_um: f64, y_um: f64) -> [f64; 2] {
        let [w, h] = self.pixel_um();
        [x_um / w, y_um / h]
    }

    /// Field of view `[w, h]` (µm).
    pub fn field_um(&self) -> [f64; 2] {
        let [w, h] = self.pixel_um();
        [self.size_px[0] as f64 * w, self.size_px[1] as f64 * h]
    }

    /// Checks the description; the message names the field.
    pub fn check(&self) -> Result<(), String> {
        problem_only(self.validate(Path::new("camera")))
    }

    fn validate(&self, path: &Path) -> Result<(), OpticsError> {
        let bad = |problem: String| OpticsError::Invalid {
            path: path.to_path_buf(),
            problem,
        };
        if self.size_px.iter().any(|&s| s < 16) {
            return Err(bad(format!(
                "size_px: {:?} is too small (at least 16 × 16)",
                self.size_px
            )));
        }
        let pixels = u64::from(self.size_px[0]) * u64::from(self.size_px[1]);
        if self.size_px.iter().any(|&s| s > MAX_SIDE_PX) || pixels > MAX_PIXELS {
            return Err(bad(format!(
                "size_px: {:?} is too large (at most {MAX_SIDE_PX} px a side and {} Mpx)",
                self.size_px,
                MAX_PIXELS >> 20
            )));
        }
        let [lo, hi] = CELL_UM_RANGE;
        if self.cell_um.iter().any(|c| !(lo..=hi).contains(c)) {
            return Err(bad(format!(
                "cell_um: {:?} must be within {lo}–{hi} µm",
                self.cell_um
            )));
        }
        let [lo, hi] = MAGNIFICATION_RANGE;
        if !(lo..=hi).contains(&self.magnification) {
            return Err(bad(format!(
                "magnification: {} must be within {lo}–{hi}",
                self.magnification
            )));
        }
        if let Some(b) = self.bit_depth
            && !(8..=16).contains(&b)
        {
            return Err(bad(format!("bit_depth: {b} must be 8 to 16")));
        }
        if let Some(d) = &self.distortion {
            d.check(self.size_px)
                .map_err(|p| bad(format!("distortion.{p}")))?;
        }
        Ok(())
    }

    /// Where the image shows the ideal point `ideal_px` (px): itself
    /// without distortion.
    pub fn distort_px(&self, ideal_px: [f64; 2]) -> [f64; 2] {
        match &self.distortion {
            Some(d) => d.distort_px(ideal_px),
            None => ideal_px,
        }
    }

    /// Reads a camera file (TOML: `size_px`, `cell_um`, `magnification`,
    /// optional `bit_depth`, optionally a `[distortion]` table).
    pub fn load(path: &Path) -> Result<Camera, OpticsError> {
        let cam: Camera = load_toml(path)?;
        cam.validate(path)?;
        Ok(cam)
    }
}

/// The ruled straight edge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RulerSpec {
    /// Graduation pitch (mm).
    pub pitch_mm: f64,
    /// Width of a graduation mark (mm).
    pub mark_width_mm: f64,
    /// Length of an ordinary mark from the edge into the ruler (mm).
    #[serde(default = "default_mark_length")]
    pub mark_length_mm: f64,
    /// Length of every fifth mark (mm).
    #[serde(default = "default_mark_length_5")]
    pub mark_length_5_mm: f64,
    /// Length of every tenth mark (mm).
    #[serde(default = "default_mark_length_10")]
    pub mark_length_10_mm: f64,
    /// 1σ of the graduations' positions along the rule (µm): the rule's
    /// grade, what every along-ruler reading carries unless a certificate
    /// corrects it (a DIN 865 rule's ±10 µm is 5.8 µm). 0, a perfect rule,
    /// when absent.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub graduation_sigma_um: f64,
}

/// For `skip_serializing_if`: an exact zero, the default of an optional
/// quantity, is left out of the file.
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn default_mark_length() -> f64 {
    0.5
}
fn default_mark_length_5() -> f64 {
    0.75
}
fn default_mark_length_10() -> f64 {
    1.0
}

impl Default for RulerSpec {
    /// A DIN 865 steel rule with 1 mm graduations, 0.1 mm wide.
    fn default() -> Self {
        RulerSpec {
            pitch_mm: 1.0,
            mark_width_mm: 0.10,
            mark_length_mm: default_mark_length(),
            mark_length_5_mm: default_mark_length_5(),
            mark_length_10_mm: default_mark_length_10(),
            graduation_sigma_um: 0.0,
        }
    }
}

impl RulerSpec {
    /// Length of mark number `k` (mm): longer every 5 and 10.
    pub fn mark_length_of(&self, k: i64) -> f64 {
        if k.rem_euclid(10) == 0 {
            self.mark_length_10_mm
        } else if k.rem_euclid(5) == 0 {
            self.mark_length_5_mm
        } else {
            self.mark_length_mm
        }
    }

    /// Checks the description; the message names the field.
    pub fn check(&self) -> Result<(), String> {
        problem_only(self.validate(Path::new("ruler")))
    }

    fn validate(&self, path: &Path) -> Result<(), OpticsError> {
        let bad = |problem: String| OpticsError::Invalid {
            path: path.to_path_buf(),
            problem,
        };
        for (name, v) in [
            ("pitch_mm", self.pitch_mm),
            ("mark_width_mm", self.mark_width_mm),
            ("mark_length_mm", self.mark_length_mm),
            ("mark_length_5_mm", self.mark_length_5_mm),
            ("mark_length_10_mm", self.mark_length_10_mm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(format!("{name}: {v} must be positive")));
            }
        }
        let [lo, hi] = PITCH_MM_RANGE;
        if !(lo..=hi).contains(&self.pitch_mm) {
            return Err(bad(format!(
                "pitch_mm: {} must be within {lo}–{hi} mm",
                self.pitch_mm
            )));
        }
        for (name, v) in [
            ("mark_length_mm", self.mark_length_mm),
            ("mark_length_5_mm", self.mark_length_5_mm),
            ("mark_length_10_mm", self.mark_length_10_mm),
        ] {
            if v > MAX_MARK_LENGTH_MM {
                return Err(bad(format!(
                    "{name}: {v} must be at most {MAX_MARK_LENGTH_MM} mm"
                )));
            }
        }
        if self.mark_width_mm >= 0.5 * self.pitch_mm {
            return Err(bad(format!(
                "mark_width_mm: {} must be less than half the pitch ({} mm)",
                self.mark_width_mm, self.pitch_mm
            )));
        }
        let g = self.graduation_sigma_um;
        if !(g.is_finite() && (0.0..=0.1e3 * self.pitch_mm).contains(&g)) {
            return Err(bad(format!(
                "graduation_sigma_um: {g} must be 0 … {} µm (a tenth of the pitch)",
                0.1e3 * self.pitch_mm
            )));
        }
        Ok(())
    }

    /// Reads a ruler file (TOML: `pitch_mm`, `mark_width_mm`, optional mark
    /// lengths).
    pub fn load(path: &Path) -> Result<RulerSpec, OpticsError> {
        let r: RulerSpec = load_toml(path)?;
        r.validate(path)?;
        Ok(r)
    }
}

/// Largest image side (px) a camera file may give.
pub const MAX_SIDE_PX: u32 = 16_384;

/// Largest image a camera file may give (px): 64 Mpx, 256 MB as a frame
/// of f32 levels.
pub const MAX_PIXELS: u64 = 64 << 20;

/// Sensor cell sizes a camera file may give (µm): every sensor made.
pub const CELL_UM_RANGE: [f64; 2] = [0.5, 50.0];

/// Magnifications a camera file may give: macro and telecentric lenses
/// between a wide view and a microscope.
pub const MAGNIFICATION_RANGE: [f64; 2] = [0.01, 100.0];

/// Graduation pitches a ruler file may give (mm).
pub const PITCH_MM_RANGE: [f64; 2] = [0.01, 100.0];

/// Longest mark a ruler file may give (mm).
pub const MAX_MARK_LENGTH_MM: f64 = 1000.0;

/// A mark must be at least this wide in the image (px) for the bar model
/// to measure it: this also bounds the number of pitches in view (and
/// every allocation sized by it) to a quarter of the image's side.
pub const MIN_MARK_WIDTH_PX: f64 = 2.0;

/// How far the magnification measured from the mark spacing may be from
/// the camera's nominal one (fraction) before a run or batch warns: a
/// lens is made within a few per cent; a wrong `pitch_mm` is off by 2×.
pub const MAGNIFICATION_TOLERANCE: f64 = 0.05;

/// The warning for a measured magnification more than
/// [`MAGNIFICATION_TOLERANCE`] from the nominal one, or `None`.
/// `camera` and `ruler` name the files the two came from (`None`: the
/// defaults).
pub fn magnification_warning(
    measured: f64,
    nominal: f64,
    camera: Option<&Path>,
    ruler: Option<&Path>,
) -> Option<String> {
    let off = measured / nominal - 1.0;
    let name = |p: Option<&Path>, what: &str| {
        p.map_or(format!("the default {what}"), |p| p.display().to_string())
    };
    (off.abs() > MAGNIFICATION_TOLERANCE || !off.is_finite()).then(|| {
        format!(
            "the magnification measured from the marks, {measured:.4}, is {:+.1} % from the camera's nominal {nominal}: \
             check pitch_mm in {} and magnification in {} (more than {:.0} % apart)",
            100.0 * off,
            name(ruler, "ruler"),
            name(camera, "camera"),
            100.0 * MAGNIFICATION_TOLERANCE
        )
    })
}

/// Checks that `camera` sees the marks of `ruler` at least
/// [`MIN_MARK_WIDTH_PX`] wide; the message names the ruler's
/// `mark_width_mm` and the camera's pixel size.
pub fn check_setup(camera: &Camera, ruler: &RulerSpec) -> Result<(), String> {
    let pixel_um = camera.pixel_um()[0].max(camera.pixel_um()[1]);
    let width_px = ruler.mark_width_mm * 1000.0 / pixel_um;
    if width_px.is_nan() || width_px < MIN_MARK_WIDTH_PX {
        return Err(format!(
            "mark_width_mm: {} mm is {width_px:.3} px in this camera (pixel {pixel_um:.4} µm in the \
             ruler plane); at least {MIN_MARK_WIDTH_PX} px are needed",
            ruler.mark_width_mm
        ));
    }
    Ok(())
}

/// Loads the camera and ruler files (the paper's where `None`) and checks
/// them together ([`check_setup`]); an error names the file and field.
pub fn load_setup(
    camera: Option<&Path>,
    ruler: Option<&Path>,
) -> Result<(Camera, RulerSpec), OpticsError> {
    let cam = camera.map_or(Ok(Camera::default()), Camera::load)?;
    let rul = ruler.map_or(Ok(RulerSpec::default()), RulerSpec::load)?;
    check_setup(&cam, &rul).map_err(|problem| OpticsError::Invalid {
        path: ruler.map_or_else(|| PathBuf::from("the default ruler"), Path::to_path_buf),
        problem,
    })?;
    Ok((cam, rul))
}

/// A validation result without the (placeholder) path.
fn problem_only(r: Result<(), OpticsError>) -> Result<(), String> {
    r.map_err(|e| match e {
        OpticsError::Invalid { problem, .. } => problem,
        other => other.to_string(),
    })
}

fn load_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, OpticsError> {
    let text = std::fs::read_to_string(path).map_err(|source| OpticsError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| OpticsError::Invalid {
        path: path.to_path_buf(),
        problem: located(&text, &e),
    })
}

/// A TOML error with the line it is on, quoted (so the field is named):
/// `line 2 (cell_um = [8.6, 8.3, 99.0]): invalid length 3, expected 2 values`.
fn located(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim();
    match e.span() {
        Some(span) => {
            let start = span.start.min(text.len());
            let line_no = text[..start].matches('\n').count() + 1;
            let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
            format!("line {line_no} ({line}): {msg}")
        }
        None => msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_camera_pixel_is_4_30_by_4_15_um() {
        let [w, h] = Camera::default().pixel_um();
        assert!((w - 4.30).abs() < 1e-12 && (h - 4.15).abs() < 1e-12);
        let [fw, fh] = Camera::default().field_um();
        assert!((fw - 3233.6).abs() < 1e-9 && (fh - 2415.3).abs() < 1e-9);
        let [x, y] = Camera::default().to_um(10.0, 20.0);
        let [u, v] = Camera::default().to_px(x, y);
        assert!((u - 10.0).abs() < 1e-12 && (v - 20.0).abs() < 1e-12);
    }

    #[test]
    fn camera_files_with_and_without_a_distortion_table() {
        let plain = "size_px = [752, 582]\ncell_um = [8.6, 8.3]\nmagnification = 2.0\n";
        let cam: Camera = toml::from_str(plain).unwrap();
        assert_eq!(cam, Camera::default());
        // Without a table the file is written as before.
        assert_eq!(toml::to_string(&cam).unwrap(), plain);
        let with = format!(
            "{plain}\n[distortion]\nfocal_px = [1400.0, 1450.0]\ncentre_px = [375.5, 290.5]\nk1 = -0.03\n"
        );
        let cam: Camera = toml::from_str(&with).unwrap();
        cam.validate(Path::new("camera.toml")).unwrap();
        let d = cam.distortion.clone().unwrap();
        assert_eq!((d.k1, d.k2, d.p1, d.p2, d.k3), (-0.03, 0.0, 0.0, 0.0, 0.0));
        let back: Camera = toml::from_str(&toml::to_string(&cam).unwrap()).unwrap();
        assert_eq!(back, cam);
        // Errors name the file and the field.
        let bad: Camera = toml::from_str(&with.replace("k1 = -0.03", "k1 = nan")).unwrap();
        let e = bad
            .validate(Path::new("camera.toml"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "camera.toml: distortion.k1: NaN is not a finite number");
        let folded: Camera = toml::from_str(&with.replace("k1 = -0.03", "k1 = -5.0")).unwrap();
        let e = folded
            .validate(Path::new("camera.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("camera.toml: distortion.k1: the radial map"),
            "{e}"
        );
        assert!(toml::from_str::<Camera>(&format!("{with}k4 = 0.1\n")).is_err());
    }

    #[test]
    fn long_marks_every_5_and_10() {
        let r = RulerSpec::default();
        assert!((r.mark_length_of(3) - 0.5).abs() < 1e-15);
        assert!((r.mark_length_of(-5) - 0.75).abs() < 1e-15);
        assert!((r.mark_length_of(20) - 1.0).abs() < 1e-15);
    }
}
