//! Measurement of one camera frame of the ruled straight edge: the centre
//! graduation mark's centre line intersected with the ruler edge, in µm,
//! with its uncertainty; the other marks; the magnification from their
//! spacing; quality figures.
//!
//! Coarse then fine ([`measure`], step by step as in docs/MEASUREMENT.md):
//! [`search`] finds the edge at any angle, and the ruler's side of it by
//! its marks ([`coarse`]: the levels, the profile and the marks); then
//! every image column (or row) that crosses a feature (the `scan` module)
//! is fitted with a sub-pixel model ([`profile`]) — an edge model for the
//! edge (the `edge` module), a symmetric bar model for a mark (the `mark`
//! module) — and the points, converted to µm, are fitted with robust total
//! least squares (the `line` module); the centre mark's line meets the edge's.

pub mod batch;
pub mod calibrate;
pub mod coarse;
mod edge;
mod fields;
pub mod findings;
pub mod frame;
mod identity;
pub mod line;
mod mark;
pub mod overlay;
pub mod profile;
#[cfg(feature = "opencv")]
pub mod reference;
mod scan;
pub mod search;

use image::GrayImage;
use serde::{Deserialize, Serialize};

pub use findings::Findings;
pub use frame::Frame;

use crate::optics::{Camera, RulerSpec};
use fields::FieldOffset;
use line::{LineFit, intersect};
use mark::MarkScene;
pub use scan::ImagePoint;
use scan::Scan;

/// Why a frame could not be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize, Deserialize)]
pub enum FrameError {
    /// A folder entry named like a frame that is no file to read: a
    /// folder, a FIFO, a broken or looping link.
    #[error("not a readable frame file: {0}")]
    NotAFile(String),
    /// Two frames whose names (or overlay names) read alike: the second
    /// would overwrite the first's row or overlay.
    #[error("name clash: {0}")]
    NameClash(String),
    /// Not an image, or a damaged one.
    #[error("cannot decode image: {0}")]
    Decode(String),
    /// A pixel format or sample values that cannot be read as grey levels.
    #[error("unsupported pixel format: {0}")]
    PixelFormat(String),
    /// Not the camera's size.
    #[error("image is {got:?} px, the camera gives {expected:?}")]
    WrongSize {
        /// Camera size.
        expected: [u32; 2],
        /// Image size.
        got: [u32; 2],
    },
    /// No contrast at all.
    #[error("blank frame: grey levels span only {0} DN")]
    Blank(f64),
    /// Mostly at full scale.
    #[error("saturated frame: {0:.0} % of pixels at 255")]
    Saturated(f64),
    /// No ruler edge found.
    #[error("no ruler edge found: {0}")]
    NoEdge(String),
    /// No graduation marks found.
    #[error("no graduation marks found: {0}")]
    NoMarks(String),
    /// The camera or ruler description cannot be used.
    #[error("bad camera or ruler description: {0}")]
    Setup(String),
    /// The centre graduation — the one meeting the edge nearest the foot of
    /// the image centre on it — meets the edge outside the image.
    #[error("the centre graduation meets the edge at ({:.0}, {:.0}) px, outside the field", foot_px[0], foot_px[1])]
    CentreMarkOutside {
        /// Where it meets the edge, predicted from the other marks (px).
        foot_px: [f64; 2],
    },
    /// The centre graduation is cut by the image border to a stub too short
    /// to measure.
    #[error(
        "the centre graduation at ({:.0}, {:.0}) px is cut by the image border to a stub of {length_um:.0} µm, \
         too short to measure",
        foot_px[0], foot_px[1]
    )]
    CentreMarkStub {
        /// Where it meets the edge (px).
        foot_px: [f64; 2],
        /// Its length inside the image (µm).
        length_um: f64,
    },
    /// Where the centre graduation should meet the edge there is no dark
    /// mark of full length: it is faded, missing or occluded.
    #[error(
        "no mark where the centre graduation should meet the edge at ({:.0}, {:.0}) px (dark for {dark_um:.0} µm): \
         faded, missing or occluded",
        foot_px[0], foot_px[1]
    )]
    CentreMarkNotFound {
        /// Where it should meet the edge, predicted from the other marks (px).
        foot_px: [f64; 2],
        /// How far it is dark from the edge (µm).
        dark_um: f64,
    },
    /// The centre graduation was found but its line could not be fitted.
    #[error("the centre graduation at ({:.0}, {:.0}) px could not be fitted: {reason}", foot_px[0], foot_px[1])]
    CentreMarkUnfit {
        /// Where it meets the edge (px).
        foot_px: [f64; 2],
        /// Why.
        reason: String,
    },
    /// Sanity check along the edge: the centre mark measured does not meet
    /// the edge within half a spacing of the image centre's foot.
    #[error(
        "the centre mark meets the edge {offset_um:.1} µm from the image centre's foot, more than half \
         the graduations' spacing of {spacing_um:.1} µm"
    )]
    CentreMarkOffCentre {
        /// Its foot minus the image centre's foot, along the edge (µm).
        offset_um: f64,
        /// The graduations' spacing along the edge (µm).
        spacing_um: f64,
    },
    /// Most of the edge's or the centre mark's scan lines hold clipped
    /// pixels (over-exposure, glints): too little of it is left to measure.
    #[error(
        "the {feature} is clipped: {:.0} % of its scan lines hold pixels at full scale (or within {} px of one)",
        100.0 * fraction, frame::CLIP_GUARD_PX
    )]
    Clipped {
        /// Which feature.
        feature: ClippedFeature,
        /// Fraction of its scan lines lost.
        fraction: f64,
    },
    /// A defect of this program met on this frame (reported, not hidden,
    /// and the batch goes on).
    #[error("internal error while measuring: {0}")]
    Internal(String),
}

impl FrameError {
    /// Where the centre graduation meets the edge (px), when the error is
    /// about it.
    pub fn centre_foot_px(&self) -> Option<[f64; 2]> {
        match self {
            FrameError::CentreMarkOutside { foot_px }
            | FrameError::CentreMarkStub { foot_px, .. }
            | FrameError::CentreMarkNotFound { foot_px, .. }
            | FrameError::CentreMarkUnfit { foot_px, .. } => Some(*foot_px),
            _ => None,
        }
    }
}

/// A feature a frame's result needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClippedFeature {
    /// The ruler edge.
    Edge,
    /// The centre graduation mark.
    CentreMark,
}

impl std::fmt::Display for ClippedFeature {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ClippedFeature::Edge => "ruler edge",
            ClippedFeature::CentreMark => "centre mark",
        })
    }
}

/// One graduation mark measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MarkMeasurement {
    /// Graduations from the centre mark (negative: towards −t).
    pub k: i64,
    /// Intersection of its centre line with the edge (µm).
    pub intersection_um: [f64; 2],
    /// The same in ideal (undistorted) px.
    pub intersection_px: [f64; 2],
    /// Its centre line.
    pub line: LineFit,
    /// Length of the mark seen from the edge (µm).
    pub length_um: f64,
    /// Fitted width (µm).
    pub width_um: f64,
    /// Its scan-line fits as the image shows them (`line.used` says which
    /// the line kept).
    #[serde(skip)]
    pub samples: Vec<ImagePoint>,
}

/// Everything measured in one frame.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameMeasurement {
    /// The edge line.
    pub edge: LineFit,
    /// Edge points (image px, as seen) used in the fit; `edge.used` says
    /// which survived.
    #[serde(skip)]
    pub edge_points_px: Vec<[f64; 2]>,
    /// The edge's scan-line fits as the image shows them, with their σ.
    #[serde(skip)]
    pub edge_samples: Vec<ImagePoint>,
    /// The centre mark: the graduation whose centre line meets the edge
    /// nearest the foot of the image centre on the edge.
    pub centre: MarkMeasurement,
    /// Centre-mark points (image px, as seen).
    #[serde(skip)]
    pub centre_points_px: Vec<[f64; 2]>,
    /// All marks measured, ordered by k (includes the centre mark, k = 0).
    pub marks: Vec<MarkMeasurement>,
    /// Intersection of the centre mark with the edge (µm).
    pub intersection_um: [f64; 2],
    /// The same in ideal px: undistorted when the camera has a distortion
    /// (µm = ideal px × pixel size); the image shows it at
    /// [`Camera::distort_px`] of it.
    pub intersection_px: [f64; 2],
    /// Covariance of the intersection (µm²).
    pub covariance_um2: [[f64; 2]; 2],
    /// 1σ of the intersection along u and v (ideal px).
    pub sigma_px: [f64; 2],
    /// Magnification from the mark spacing and the known pitch (None with
    /// fewer than two marks).
    pub magnification: Option<f64>,
    /// Mean mark spacing seen (µm, nominal scale).
    pub spacing_um: Option<f64>,
    /// The period of the dark marks along the edge (µm, nominal scale),
    /// found without the ruler's pitch (`None` with fewer than three marks
    /// on one grid): over a batch it checks the pitch and the
    /// magnification, which the graduations' grid (fitted with the pitch)
    /// cannot — a pitch twice the real one puts every other mark on the
    /// grid (see [`gap_magnification`]).
    #[serde(default)]
    pub mark_period_um: Option<f64>,
    /// Ruler minus background (DN), measured beside the edge: negative where
    /// the background is brighter than the steel.
    pub contrast_dn: f64,
    /// Edge blur (σ of the fitted edge model, µm).
    pub blur_um: f64,
    /// Unit direction of the edge (µm coordinates) along which the marks'
    /// numbers `k` grow; the ruler lies on its +90° side.
    pub along_um: [f64; 2],
    /// Fraction of the edge's and the centre mark's scan lines left out
    /// because they hold clipped pixels (at full scale, or within
    /// [`frame::CLIP_GUARD_PX`] of one).
    #[serde(default)]
    pub clipped_fraction: f64,
    /// Field offset of an interlaced frame: where the odd rows (field 2)
    /// see the ruler minus where the even rows (field 1) see it, along u
    /// and v (px); about zero for a progressive frame, NaN when it could
    /// not be estimated (null in JSON). The intersection is the midpoint
    /// between the fields.
    pub field_offset_px: [f64; 2],
    /// 1σ of the field offset along u and v (px); NaN with it.
    pub field_offset_sigma_px: [f64; 2],
    /// Whether the field offset was taken out of the fits (significant
    /// beyond 5σ, or given); otherwise the fields were fitted as one.
    pub field_offset_corrected: bool,
}

/// Below this spread of grey levels (DN, 1st to 99th percentile) a frame is
/// blank: even a faint ruler gives several times more.
const BLANK_RANGE_DN: f64 = 16.0;

/// The intersection's σ along the edge never falls below this (px, added
/// in quadrature): the sampling phase common to the lines of one short
/// mark, and the 8-bit rounding along lines near the pixel grid, leave
/// errors the per-line residuals do not see. Measured without a floor on
/// 800 frames of seven sets (regression, 200 DN contrast, edges within 1°
/// of either pixel axis, 80° and 100° at 1–2 px blur), mean (error/σ)²
/// along the edge is 1.11; with this floor 0.99 (docs/MEASUREMENT.md,
/// "The σ floor").
pub const SIGMA_FLOOR_PX: f64 = 0.0023;

/// Across the edge the unseen part grows with the blur: this fraction of
/// the edge's fitted blur σ is added in quadrature. Without it mean
/// (error/σ)² across the edge is 1.4–1.7 at 1–3 px blur and 2.1 at 4.8 px,
/// with it 0.89–1.04 pooled per kind of set (one set of 40 frames at 3 px
/// and 10° reads 0.40: some blurred views are overstated); the fraction
/// that brings each set to 1 is 0.0012–0.0017 (docs/MEASUREMENT.md, "The
/// σ floor").
pub const ACROSS_FLOOR_PER_BLUR: f64 = 0.0015;

/// A feature with more than this fraction of its scan lines clipped fails:
/// the rest no longer spans it evenly.
const MAX_CLIPPED_FRACTION: f64 = 0.5;

/// Above this fraction of pixels at 255 a frame is saturated: the ruler's
/// level is clipped, and with it the models' contrast.
const SATURATED_FRACTION: f64 = 0.5;

/// Clearance (µm) kept from a mark's sides along the edge, and from the
/// edge and the mark's end along a mark: the corners where the two
/// features' profiles overlap fit neither model.
const MARK_CLEARANCE_UM: f64 = 25.0;

/// Under heavy blur the clearance grows to this many blur σ of the edge
/// (µm): a blurred edge or mark end modulates a mark's contrast across a
/// tilted scan window, which the bar model reads as a shift growing towards
/// the edge that tilts the mark's line, and a blurred mark's side darkens
/// the edge's window on one side. With the fixed clearance alone, a 20 µm
/// blur moved the intersection 0.02 px along the edge at 10° off the pixel
/// axes; at 2 blurs 0.004 px remained, at 2.5 none was measurable
/// (docs/MEASUREMENT.md, "Heavy blur").
const CLEARANCE_BLURS: f64 = 2.5;

/// A robust line fails when it rejected more than `MAX_REJECTED_PER_KEPT.0`
/// points per `MAX_REJECTED_PER_KEPT.1` kept (29 % of all): then the points
/// are not one line with some dust on it, but something else.
const MAX_REJECTED_PER_KEPT: (usize, usize) = (2, 5);

/// Whether `fit` rejected too many of its points to be trusted.
fn too_many_rejected(fit: &LineFit) -> bool {
    let (rejected, kept) = MAX_REJECTED_PER_KEPT;
    fit.points_rejected * kept > fit.points_used * rejected
}

/// Measures one frame. The field offset of an interlaced frame is
/// estimated and reported on every frame, and taken out of the fits when
/// it is significant (docs/MEASUREMENT.md, step 9).
///
/// # Example
///
/// Render a synthetic frame with its truth (edge at 30°, the intersection
/// off the pixel grid), measure it, and compare: the regression set's
/// worst error is 0.026 px, so 0.05 px is a safe bound.
///
/// ```
/// use straightedge::optics::{Camera, RulerSpec};
/// use straightedge::ruler::measure;
/// use straightedge::synth::ruler::{RulerScene, render};
///
/// let (camera, ruler) = (Camera::default(), RulerSpec::default());
/// let mut scene = RulerScene::centred(&camera);
/// scene.angle_deg = 30.0;
/// scene.intersection_px = [371.37, 296.81];
/// let (img, truth) = render(&camera, &ruler, &scene)?;
/// let m = measure(&img, &camera, &ruler)?;
/// let err = [0, 1].map(|i| m.intersection_px[i] - truth.intersection_px[i]);
/// assert!(err[0].hypot(err[1]) < 0.05, "{err:?}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn measure(
    img: &GrayImage,
    camera: &Camera,
    ruler: &RulerSpec,
) -> Result<FrameMeasurement, FrameError> {
    measure_frame(&Frame::from_gray8(img), camera, ruler)
}

/// Measures one frame of any format (see [`frame`]).
pub fn measure_frame(
    img: &Frame,
    camera: &Camera,
    ruler: &RulerSpec,
) -> Result<FrameMeasurement, FrameError> {
    measure_traced(img, camera, ruler, &mut Findings::default())
}

/// Measures one frame, recording in `found` what each stage found: on a
/// failure, what was found before it (for the failure overlay).
pub fn measure_traced(
    img: &Frame,
    camera: &Camera,
    ruler: &RulerSpec,
    found: &mut Findings,
) -> Result<FrameMeasurement, FrameError> {
    measure_fields(img, camera, ruler, None, found)
}

/// Measures one frame of an interlaced camera whose field offset is known
/// (`field_offset_px`: odd rows minus even rows, px; from another
/// measurement of the same motion, say): it is taken out of the fits
/// without estimating it first. The offset reported is the one given plus
/// what the frame still shows, with the σ of the latter (NaN when the
/// frame shows nothing).
pub fn measure_with_field_offset(
    img: &Frame,
    camera: &Camera,
    ruler: &RulerSpec,
    field_offset_px: [f64; 2],
) -> Result<FrameMeasurement, FrameError> {
    if !field_offset_px.iter().all(|x| x.is_finite()) {
        return Err(FrameError::Setup(format!(
            "field offset {field_offset_px:?} px must be finite"
        )));
    }
    let mut found = Findings::default();
    measure_fields(img, camera, ruler, Some(field_offset_px), &mut found)
}

/// [`measure_traced`], with the field offset (px) taken out when it is
/// `known`; otherwise it is estimated on every frame, and taken out of the
/// fits (which are then repeated) when it is significant.
fn measure_fields(
    img: &Frame,
    camera: &Camera,
    ruler: &RulerSpec,
    known: Option<[f64; 2]>,
    found: &mut Findings,
) -> Result<FrameMeasurement, FrameError> {
    check_frame(img, camera, ruler)?;
    let lv = frame_levels(img)?;
    let pitch = ruler.pitch_mm * 1000.0;
    // The edge and the ruler's side of it, with the levels along the ruler:
    // the background beside it may be darker than the marks, as dark,
    // between the marks and the steel, or brighter than the steel.
    let search::Found {
        edge: ce,
        levels: rl,
        marks: coarse_marks,
        ..
    } = match search::find(img, camera, ruler, &lv) {
        Ok(f) => f,
        Err(search::Missing::Edge(why)) => return Err(FrameError::NoEdge(why)),
        Err(search::Missing::Marks(ce, why)) => {
            found.coarse_edge(&ce);
            return Err(FrameError::NoMarks(why));
        }
    };
    found.coarse_edge(&ce);
    found.coarse_marks(&ce, &coarse_marks, camera, pitch);
    let [pw, ph] = camera.pixel_um();
    let coarse = Coarse {
        camera,
        ruler,
        ce: &ce,
        rl: &rl,
        marks: &coarse_marks,
    };
    let scan = Scan {
        img,
        pw,
        ph,
        distortion: camera.distortion.as_ref(),
        field_offset_um: [0.0; 2],
    };
    // The offset taken out: the one known, or the one the frame shows when
    // it is significant.
    let out = match known {
        Some(d) => FieldOffset {
            offset_um: [d[0] * pw, d[1] * ph],
            cov_um2: [[f64::NAN; 2]; 2],
        },
        None => {
            let (m, field) = fine(&scan, &coarse, found)?;
            match field.filter(FieldOffset::significant) {
                Some(f) => f,
                None => return Ok(with_field(m, field, camera)),
            }
        }
    };
    let corrected = Scan {
        field_offset_um: out.offset_um,
        ..scan
    };
    let (mut m, residual) = fine(&corrected, &coarse, found)?;
    m.field_offset_corrected = true;
    // What is left after the correction is the error of what was taken out.
    Ok(with_field(
        m,
        Some(residual.map_or(out, |r| out.plus(&r))),
        camera,
    ))
}

/// `m` with the field offset `field` (NaN when none) in px.
fn with_field(
    mut m: FrameMeasurement,
    field: Option<FieldOffset>,
    camera: &Camera,
) -> FrameMeasurement {
    let [pw, ph] = camera.pixel_um();
    if let Some(f) = field {
        let c = f.cov_um2;
        m.field_offset_px = [f.offset_um[0] / pw, f.offset_um[1] / ph];
        m.field_offset_sigma_px = [c[0][0].sqrt() / pw, c[1][1].sqrt() / ph];
    }
    m
}

/// What the coarse steps found.
struct Coarse<'a> {
    camera: &'a Camera,
    ruler: &'a RulerSpec,
    ce: &'a coarse::CoarseEdge,
    rl: &'a coarse::RulerLevels,
    marks: &'a [coarse::CoarseMark],
}

/// The sub-pixel steps on `scan`: edge, marks, the centre mark's
/// intersection, the magnification; and what the features say about the
/// fields of an interlaced frame (the offset left in `scan`'s samples).
/// The fitted edge goes into `found`.
fn fine(
    scan: &Scan<'_>,
    coarse: &Coarse<'_>,
    found: &mut Findings,
) -> Result<(FrameMeasurement, Option<FieldOffset>), FrameError> {
    let Coarse {
        camera,
        ruler,
        ce,
        rl,
        marks: coarse_marks,
    } = *coarse;
    let (pw, ph) = (scan.pw, scan.ph);
    let contrast = rl.edge_contrast();
    let width_um = ruler.mark_width_mm * 1000.0;
    let edge = edge::measure_edge(scan, ce, coarse_marks, width_um, contrast)?;
    found.edge = Some((edge.line.point_um, edge.line.direction));
    let scene = MarkScene::new(scan, (&edge.line, edge.blur_um), ce, width_um, rl);
    let pitch = ruler.pitch_mm * 1000.0;
    let (mut marks, grid_spacing_um) = mark::measure_marks(&scene, ce, coarse_marks, pitch)?;
    mark::refit_parallel(&mut marks, &edge.line, scan);
    let evidence: Vec<_> = std::iter::once(edge.field)
        .chain(marks.iter().map(|m| m.field))
        .flatten()
        .collect();
    // The centre mark was measured first.
    let centre = marks.remove(0);
    mark::check_centre(&scene, &centre.mark, grid_spacing_um)?;
    let (p, mut cov) = intersect(&centre.mark.line, &edge.line)
        .ok_or_else(|| FrameError::NoMarks("centre mark parallel to the edge".into()))?;
    add_floor(&mut cov, edge.line.direction, [pw, ph], edge.blur_um);
    let mut all: Vec<MarkMeasurement> = std::iter::once(centre.mark.clone())
        .chain(marks.into_iter().map(|m| m.mark))
        .collect();
    all.sort_by_key(|m| m.k);
    let along_um = scene.t;
    let (magnification, spacing_um) = magnification(&all, along_um, camera, pitch);
    let clipped_fraction = 0.5 * (edge.clipped_fraction + centre.clipped_fraction);
    let m = FrameMeasurement {
        edge: edge.line,
        edge_points_px: edge.points_px,
        edge_samples: edge.samples,
        centre: centre.mark,
        centre_points_px: centre.points_px,
        marks: all,
        intersection_um: p,
        intersection_px: camera.to_px(p[0], p[1]),
        covariance_um2: cov,
        sigma_px: [cov[0][0].sqrt() / pw, cov[1][1].sqrt() / ph],
        magnification,
        spacing_um,
        mark_period_um: mark_period(coarse_marks, width_um),
        contrast_dn: contrast,
        blur_um: edge.blur_um,
        along_um,
        clipped_fraction,
        field_offset_px: [f64::NAN; 2],
        field_offset_sigma_px: [f64::NAN; 2],
        field_offset_corrected: false,
    };
    Ok((m, fields::combine(&evidence)))
}

/// Most coarse marks a frame's period is sought among: beyond it the frame
/// is noise more than marks.
const MAX_PERIOD_MARKS: usize = 40;

/// The marks' period along the edge (µm), found without the ruler's pitch:
/// of the gaps between neighbouring coarse marks (of more than three mark
/// widths: not one mark seen twice), the one whose grid holds the most
/// marks, at least three (ties: the longer, as a speck beside a mark makes
/// short gaps), refined by least squares over the marks on it. `None` with
/// fewer than three marks on any grid.
fn mark_period(marks: &[coarse::CoarseMark], width_um: f64) -> Option<f64> {
    if marks.len() > MAX_PERIOD_MARKS {
        return None;
    }
    let mut s: Vec<f64> = marks.iter().map(|m| m.s_um).collect();
    s.sort_by(f64::total_cmp);
    // (marks on the grid, the candidate gap, the refined period)
    let mut best: Option<(usize, f64, f64)> = None;
    for p in s
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|&g| g > 3.0 * width_um)
    {
        for &r in &s {
            // Marks on the grid of period p through r, by number.
            let on: Vec<(f64, f64)> = s
                .iter()
                .map(|&x| ((x - r) / p, x))
                .filter(|(q, _)| (q - q.round()).abs() < 0.1)
                .map(|(q, x)| (q.round(), x))
                .collect();
            let n = on.len();
            let better = match best {
                None => true,
                Some((m, bp, _)) => n > m || (n == m && p > bp),
            };
            if n < 3 || !better {
                continue;
            }
            let nf = n as f64;
            let (mk, ms) = on
                .iter()
                .fold((0.0, 0.0), |(a, b), (k, x)| (a + k / nf, b + x / nf));
            let sxy: f64 = on.iter().map(|(k, x)| (k - mk) * (x - ms)).sum();
            let sxx: f64 = on.iter().map(|(k, _)| (k - mk).powi(2)).sum();
            // Marks on one number (closer than the tolerance) give no period.
            if sxx > 0.0 {
                best = Some((n, p, sxy / sxx));
            }
        }
    }
    best.map(|(_, _, period)| period)
}

/// The magnification the frames' mark periods give with the ruler's pitch:
/// the median over the frames of `nominal · period / pitch`. `None` when no
/// frame saw three marks on one grid.
pub fn gap_magnification<'a>(
    frames: impl IntoIterator<Item = &'a FrameMeasurement>,
    camera: &Camera,
    ruler: &RulerSpec,
) -> Option<f64> {
    let mut m: Vec<f64> = frames
        .into_iter()
        .filter_map(|f| f.mark_period_um)
        .map(|g| camera.magnification * g / (ruler.pitch_mm * 1000.0))
        .filter(|m| m.is_finite())
        .collect();
    (!m.is_empty()).then(|| crate::stats::median(&mut m))
}

/// Checks the descriptions and the frame's size.
fn check_frame(img: &Frame, camera: &Camera, ruler: &RulerSpec) -> Result<(), FrameError> {
    camera.check().map_err(FrameError::Setup)?;
    ruler.check().map_err(FrameError::Setup)?;
    crate::optics::check_setup(camera, ruler).map_err(FrameError::Setup)?;
    let got = [img.width(), img.height()];
    if got != camera.size_px {
        return Err(FrameError::WrongSize {
            expected: camera.size_px,
            got,
        });
    }
    Ok(())
}

/// The grey levels, refusing saturated and blank frames.
fn frame_levels(img: &Frame) -> Result<coarse::Levels, FrameError> {
    let lv = coarse::levels(img);
    let range = lv.p1_p99[1] - lv.p1_p99[0];
    if lv.saturated > SATURATED_FRACTION {
        return Err(FrameError::Saturated(100.0 * lv.saturated));
    }
    if range < BLANK_RANGE_DN {
        return Err(FrameError::Blank(range));
    }
    Ok(lv)
}

/// Adds the floors to an intersection's covariance `cov` (µm²): along the
/// edge of unit direction `t` (µm) [`SIGMA_FLOOR_PX`] at the pixel pitch
/// `pitch_um` along it, across it [`ACROSS_FLOOR_PER_BLUR`] of the edge's
/// blur σ `blur_um`.
fn add_floor(cov: &mut [[f64; 2]; 2], t: [f64; 2], pitch_um: [f64; 2], blur_um: f64) {
    let n = [-t[1], t[0]];
    let along_um = SIGMA_FLOOR_PX * (t[0] * pitch_um[0]).hypot(t[1] * pitch_um[1]);
    let across_um = ACROSS_FLOOR_PER_BLUR * blur_um;
    for (d, f_um) in [(t, along_um), (n, across_um)] {
        for (i, row) in cov.iter_mut().enumerate() {
            for (j, c) in row.iter_mut().enumerate() {
                *c += f_um * f_um * d[i] * d[j];
            }
        }
    }
}

/// Least-squares spacing of the marks' edge intersections against their
/// numbers, and the magnification it implies.
fn magnification(
    marks: &[MarkMeasurement],
    t: [f64; 2],
    camera: &Camera,
    pitch_um: f64,
) -> (Option<f64>, Option<f64>) {
    let ks: Vec<f64> = marks.iter().map(|m| m.k as f64).collect();
    if marks.len() < 2 || ks.iter().all(|&k| (k - ks[0]).abs() < 0.5) {
        return (None, None);
    }
    let ss: Vec<f64> = marks
        .iter()
        .map(|m| m.intersection_um[0] * t[0] + m.intersection_um[1] * t[1])
        .collect();
    let nk = ks.len() as f64;
    let (mk, ms) = (ks.iter().sum::<f64>() / nk, ss.iter().sum::<f64>() / nk);
    let sxy: f64 = ks.iter().zip(&ss).map(|(k, s)| (k - mk) * (s - ms)).sum();
    let sxx: f64 = ks.iter().map(|k| (k - mk).powi(2)).sum();
    let spacing = sxy / sxx;
    (
        Some(camera.magnification * spacing / pitch_um),
        Some(spacing),
    )
}
