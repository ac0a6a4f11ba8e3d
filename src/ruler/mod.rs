//! Measurement of one camera frame of the ruled straight edge: the centre
//! graduation mark's centre line intersected with the ruler edge, in µm,
//! with its uncertainty; the other marks; the magnification from their
//! spacing; quality figures.
//!
//! Coarse then fine: [`coarse`] finds the edge and the marks at any angle;
//! then every image column (or row) that crosses a feature is fitted with
//! a sub-pixel model ([`profile`]) — an edge model for the edge, a
//! symmetric bar model for a mark — and the points, converted to µm, are
//! fitted with robust total least squares (the `line` module).

pub mod batch;
pub mod coarse;
pub mod line;
pub mod overlay;
pub mod profile;
#[cfg(feature = "opencv")]
pub mod reference;

use image::GrayImage;
use serde::{Deserialize, Serialize};

use crate::optics::{Camera, RulerSpec};
use line::{LineFit, LinePoint, fit_line, intersect};
use profile::{Model, ScanFit, ScanLine, estimate_shape, fit};

/// Why a frame could not be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize, Deserialize)]
pub enum FrameError {
    /// Not an image, or a damaged one.
    #[error("cannot decode image: {0}")]
    Decode(String),
    /// Not 8-bit grey.
    #[error("unsupported pixel format {0} (expected 8-bit greyscale)")]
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
    /// A defect of this program met on this frame (reported, not hidden,
    /// and the batch goes on).
    #[error("internal error while measuring: {0}")]
    Internal(String),
}

/// One graduation mark measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MarkMeasurement {
    /// Graduations from the centre mark (negative: towards −t).
    pub k: i64,
    /// Intersection of its centre line with the edge (µm).
    pub intersection_um: [f64; 2],
    /// The same in px.
    pub intersection_px: [f64; 2],
    /// Its centre line.
    pub line: LineFit,
    /// Length of the mark seen from the edge (µm).
    pub length_um: f64,
    /// Fitted width (µm).
    pub width_um: f64,
}

/// Everything measured in one frame.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameMeasurement {
    /// The edge line.
    pub edge: LineFit,
    /// Edge points (px) used in the fit; `edge.used` says which survived.
    #[serde(skip)]
    pub edge_points_px: Vec<[f64; 2]>,
    /// The centre mark (nearest the image centre).
    pub centre: MarkMeasurement,
    /// Centre-mark points (px).
    #[serde(skip)]
    pub centre_points_px: Vec<[f64; 2]>,
    /// All marks measured, ordered by k (includes the centre mark, k = 0).
    pub marks: Vec<MarkMeasurement>,
    /// Intersection of the centre mark with the edge (µm).
    pub intersection_um: [f64; 2],
    /// The same in px.
    pub intersection_px: [f64; 2],
    /// Covariance of the intersection (µm²).
    pub covariance_um2: [[f64; 2]; 2],
    /// 1σ of the intersection along u and v (px).
    pub sigma_px: [f64; 2],
    /// Magnification from the mark spacing and the known pitch (None with
    /// fewer than two marks).
    pub magnification: Option<f64>,
    /// Mean mark spacing seen (µm, nominal scale).
    pub spacing_um: Option<f64>,
    /// Ruler minus background (DN).
    pub contrast_dn: f64,
    /// Edge blur (σ of the fitted edge model, µm).
    pub blur_um: f64,
    /// Unit direction of the edge (µm coordinates) along which the marks'
    /// numbers `k` grow; the ruler lies on its +90° side.
    pub along_um: [f64; 2],
}

/// Scan axis: along image columns (v varies) or rows (u varies).
#[derive(Clone, Copy, Debug, PartialEq)]
enum ScanAxis {
    Columns,
    Rows,
}

struct Scan<'a> {
    img: &'a GrayImage,
    pw: f64,
    ph: f64,
}

impl Scan<'_> {
    /// Pixel size along the scan axis (µm) and the unit vector of the axis.
    fn axis(&self, axis: ScanAxis) -> (f64, [f64; 2]) {
        match axis {
            ScanAxis::Columns => (self.ph, [0.0, 1.0]),
            ScanAxis::Rows => (self.pw, [1.0, 0.0]),
        }
    }

    /// Lines across the image along `axis`: index (column or row) and the
    /// coordinate of its centre (px).
    fn lines(&self, axis: ScanAxis) -> usize {
        match axis {
            ScanAxis::Columns => self.img.width() as usize,
            ScanAxis::Rows => self.img.height() as usize,
        }
    }

    /// The samples of line `i` between scan positions [a, b] (px).
    fn take(&self, axis: ScanAxis, i: usize, a: f64, b: f64, out: &mut ScanLine) -> bool {
        out.x.clear();
        out.y.clear();
        let len = match axis {
            ScanAxis::Columns => self.img.height(),
            ScanAxis::Rows => self.img.width(),
        } as f64;
        if a < 0.0 || b > len {
            return false;
        }
        let j0 = (a - 0.5).ceil().max(0.0) as usize;
        let j1 = ((b - 0.5).floor() as usize).min(len as usize - 1);
        let raw = self.img.as_raw();
        let w = self.img.width() as usize;
        for j in j0..=j1 {
            let v = match axis {
                ScanAxis::Columns => raw[j * w + i],
                ScanAxis::Rows => raw[i * w + j],
            };
            out.x.push(j as f64 + 0.5);
            out.y.push(v as f64);
        }
        out.x.len() >= 6
    }

    /// The image point (µm) of position `c` (px) on line `i`.
    fn point_um(&self, axis: ScanAxis, i: usize, c: f64) -> [f64; 2] {
        match axis {
            ScanAxis::Columns => [(i as f64 + 0.5) * self.pw, c * self.ph],
            ScanAxis::Rows => [c * self.pw, (i as f64 + 0.5) * self.ph],
        }
    }

    /// Keeps the fitted position of line `i` as a line point (µm, with its
    /// perpendicular σ: the scan-axis σ times `um_per_px_across`) and as a
    /// pixel point for the overlay.
    fn record(
        &self,
        axis: ScanAxis,
        i: usize,
        f: &ScanFit,
        um_per_px_across: f64,
        pts: &mut Vec<LinePoint>,
        pts_px: &mut Vec<[f64; 2]>,
    ) {
        let p = self.point_um(axis, i, f.position_px);
        pts.push(LinePoint {
            p_um: p,
            sigma_um: f.sigma_px * um_per_px_across,
        });
        pts_px.push([p[0] / self.pw, p[1] / self.ph]);
    }

    /// Where line `i` crosses the line through `p` (µm) with direction `d`:
    /// the scan position (px), if it does.
    fn crossing(&self, axis: ScanAxis, i: usize, p: [f64; 2], d: [f64; 2]) -> Option<f64> {
        let (k, o) = match axis {
            ScanAxis::Columns => (0, 1),
            ScanAxis::Rows => (1, 0),
        };
        let size = [self.pw, self.ph];
        let fixed = (i as f64 + 0.5) * size[k];
        if d[k].abs() < 1e-9 {
            return None;
        }
        let t = (fixed - p[k]) / d[k];
        Some((p[o] + t * d[o]) / size[o])
    }
}

/// The axis most across a feature with unit normal `n` (µm).
fn across(n: [f64; 2]) -> ScanAxis {
    if n[1].abs() >= n[0].abs() {
        ScanAxis::Columns
    } else {
        ScanAxis::Rows
    }
}

/// Measures one frame.
pub fn measure(
    img: &GrayImage,
    camera: &Camera,
    ruler: &RulerSpec,
) -> Result<FrameMeasurement, FrameError> {
    camera.check().map_err(FrameError::Setup)?;
    ruler.check().map_err(FrameError::Setup)?;
    let got = [img.width(), img.height()];
    if got != camera.size_px {
        return Err(FrameError::WrongSize {
            expected: camera.size_px,
            got,
        });
    }
    let lv = coarse::levels(img);
    let range = lv.p1_p99[1] - lv.p1_p99[0];
    if lv.saturated > 0.5 {
        return Err(FrameError::Saturated(100.0 * lv.saturated));
    }
    if range < 16.0 {
        return Err(FrameError::Blank(range));
    }
    let contrast = lv.bright_dn - lv.dark_dn;
    let ce = coarse::edge(img, camera, &lv)
        .ok_or_else(|| FrameError::NoEdge("no strong gradients".into()))?;
    // A real edge carries at least ~16 % of the gradient along its normal
    // (the rest: mark ends); in noise the best line carries about 1 %.
    if ce.concentration < 0.05 || ce.support < 0.05 {
        return Err(FrameError::NoEdge(format!(
            "no straight boundary: the best line carries {:.1} % of the gradient along its normal and {:.0} % of \
             what an edge across the view would",
            100.0 * ce.concentration,
            100.0 * ce.support
        )));
    }
    let coarse_marks = coarse::marks(img, camera, ruler, &ce, &lv);
    if coarse_marks.is_empty() {
        return Err(FrameError::NoMarks(
            "no dark bars of the mark width along the edge".into(),
        ));
    }
    let [pw, ph] = camera.pixel_um();
    let scan = Scan { img, pw, ph };
    let n = ce.normal;
    let t = [n[1], -n[0]]; // along the edge, the ruler on its +90° side
    let width_um = ruler.mark_width_mm * 1000.0;

    // --- Edge ---
    let axis = across(n);
    let (pix, e) = scan.axis(axis);
    let cos = (n[0] * e[0] + n[1] * e[1]).abs();
    // The edge model rises along the scan; where the ruler lies towards
    // lower coordinates the samples are negated (the position is unchanged).
    let falling = n[0] * e[0] + n[1] * e[1] < 0.0;
    let sin_t = (t[0] * e[0] + t[1] * e[1]).abs();
    let base = [ce.offset_um * n[0], ce.offset_um * n[1]];
    // Window: ±8 px across the edge, stretched along the scan axis.
    let half = 8.0 / cos.max(0.3);
    let foot = half * pix * sin_t;
    let near_mark = |p: [f64; 2]| {
        let s = t[0] * p[0] + t[1] * p[1];
        coarse_marks
            .iter()
            .any(|m| (s - m.s_um).abs() < 0.5 * width_um + 25.0 + foot)
    };
    let mut candidates: Vec<(usize, f64)> = Vec::new();
    for i in 0..scan.lines(axis) {
        let Some(c) = scan.crossing(axis, i, base, t) else {
            continue;
        };
        if near_mark(scan.point_um(axis, i, c)) {
            continue;
        }
        candidates.push((i, c));
    }
    let mut line = ScanLine::default();
    let mut shape_lines = Vec::new();
    for &(i, c) in candidates.iter().step_by((candidates.len() / 8).max(1)) {
        if scan.take(axis, i, c - half, c + half, &mut line) {
            if falling {
                line.y.iter_mut().for_each(|y| *y = -*y);
            }
            shape_lines.push((line.clone(), c));
        }
    }
    let guess = Model::Edge {
        s: 1.5 / cos.max(0.3),
    };
    // The blur only tunes the model (the position stays unbiased for any
    // symmetric model), so a failed estimate falls back to the guess; a
    // profile that is no edge at all fails the per-line fits below.
    let edge_model = estimate_shape(&shape_lines, guess).unwrap_or(guess);
    let s_edge = match edge_model {
        Model::Edge { s } => s,
        _ => 1.0,
    };
    let half = (4.0 * s_edge + 3.0).clamp(5.0, 14.0 / cos.max(0.3));
    let mut pts = Vec::new();
    let mut pts_px = Vec::new();
    // Each fit starts where the previous line's fit ended, relative to the
    // coarse line: two or three Gauss–Newton steps instead of five.
    let mut prev: Option<(f64, ScanFit)> = None;
    for &(i, coarse_c) in &candidates {
        let c = prev.map_or(coarse_c, |(pc, f)| {
            coarse_c + (f.position_px - pc).clamp(-2.0, 2.0)
        });
        if !scan.take(axis, i, c - half, c + half, &mut line) {
            continue;
        }
        if falling {
            line.y.iter_mut().for_each(|y| *y = -*y);
        }
        let start = prev.map(|(_, f)| (f.level_dn, f.contrast_dn));
        // No illumination trend for the edge: a trend is even about an edge
        // where the position is odd, so it cannot bias it, while fitting it
        // would cost precision.
        if let Some(f) = fit(&line, edge_model, c, start, false)
            && f.contrast_dn > 0.3 * contrast
            && (f.position_px - c).abs() < 3.0
        {
            prev = Some((coarse_c, f));
            scan.record(axis, i, &f, pix * cos, &mut pts, &mut pts_px);
        }
    }
    if pts.len() < 20 {
        return Err(FrameError::NoEdge(format!(
            "only {} scan lines fit an edge",
            pts.len()
        )));
    }
    let edge = fit_line(&pts, t).ok_or_else(|| FrameError::NoEdge("line fit failed".into()))?;
    if edge.points_rejected * 5 > edge.points_used * 2 {
        return Err(FrameError::NoEdge(format!(
            "the edge points do not lie on a line ({} of {} rejected)",
            edge.points_rejected,
            edge.points_rejected + edge.points_used
        )));
    }
    let blur_um = s_edge * pix * cos;

    // --- Marks ---
    let n_e = edge.normal();
    // The edge normal from the fit, pointing into the ruler like the coarse one.
    let n_in = if n_e[0] * n[0] + n_e[1] * n[1] >= 0.0 {
        n_e
    } else {
        [-n_e[0], -n_e[1]]
    };
    // The fitted direction, turned like the coarse one: marks are numbered
    // along it and the ruler lies on its +90° side.
    let t_e = if edge.direction[0] * t[0] + edge.direction[1] * t[1] >= 0.0 {
        edge.direction
    } else {
        [-edge.direction[0], -edge.direction[1]]
    };
    // The centre mark: the coarse mark whose foot is nearest the image
    // centre. If it cannot be fitted the frame fails: another mark would
    // silently shift the measurement by a pitch.
    let [fw, fh] = camera.field_um();
    // A coarse mark's foot: its point on the coarse edge, moved onto the
    // fitted edge. (Its coarse along-edge coordinate must not be reused
    // with the fitted direction: a small angle between the two, times the
    // distance from the origin, would shift it by tens of µm.)
    let foot_of = |s_um: f64| -> [f64; 2] {
        let q = [base[0] + s_um * t[0], base[1] + s_um * t[1]];
        let d = edge.distance(q);
        let ne = edge.normal();
        [q[0] - d * ne[0], q[1] - d * ne[1]]
    };
    let centre_i = coarse_marks
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let f = foot_of(m.s_um);
            (i, (f[0] - fw / 2.0).powi(2) + (f[1] - fh / 2.0).powi(2))
        })
        .fold((0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a })
        .0;
    let pitch = ruler.pitch_mm * 1000.0;
    let mut marks: Vec<(MarkMeasurement, Vec<[f64; 2]>)> = Vec::new();
    let mut mark_points: Vec<Vec<LinePoint>> = Vec::new();
    // The centre mark first, on every line and with its own blur and width;
    // the others on every third line with the centre mark's shape — one
    // ruler, one lens.
    let mut order: Vec<usize> = (0..coarse_marks.len()).collect();
    order.sort_by_key(|&i| i != centre_i);
    let mut shape = None;
    for i in order {
        let cm = &coarse_marks[i];
        let stride = if i == centre_i { 1 } else { 3 };
        let fitted = measure_mark(
            &scan,
            foot_of(cm.s_um),
            n_in,
            t_e,
            width_um,
            contrast,
            &lv,
            &edge,
            stride,
            shape,
        );
        match fitted {
            Some((mut m, pts_px_m, pts, model)) => {
                m.k = ((cm.s_um - coarse_marks[centre_i].s_um) / pitch).round() as i64;
                if i == centre_i {
                    shape = Some(model);
                }
                marks.push((m, pts_px_m));
                mark_points.push(pts);
            }
            None if i == centre_i => {
                return Err(FrameError::NoMarks(
                    "the centre mark could not be fitted".into(),
                ));
            }
            None => {}
        }
    }
    // The marks are ruled parallel: one common direction for all of them.
    let groups: Vec<(&[LinePoint], &LineFit)> = mark_points
        .iter()
        .zip(&marks)
        .map(|(p, (m, _))| (p.as_slice(), &m.line))
        .collect();
    if let Some(lines) = line::refit_parallel(&groups) {
        for ((m, _), l) in marks.iter_mut().zip(lines) {
            if let Some((p, _)) = intersect(&l, &edge) {
                m.intersection_um = p;
                m.intersection_px = [p[0] / pw, p[1] / ph];
                m.line = l;
            }
        }
    }
    // The centre mark was measured first.
    let (centre, centre_points_px) = marks[0].clone();
    let (p, cov) = intersect(&centre.line, &edge)
        .ok_or_else(|| FrameError::NoMarks("centre mark parallel to the edge".into()))?;
    marks.sort_by_key(|(m, _)| m.k);
    let (magnification, spacing_um) = magnification(&marks, t_e, camera, pitch);
    Ok(FrameMeasurement {
        edge,
        edge_points_px: pts_px,
        centre,
        centre_points_px,
        marks: marks.into_iter().map(|(m, _)| m).collect(),
        intersection_um: p,
        intersection_px: camera.to_px(p[0], p[1]),
        covariance_um2: cov,
        sigma_px: [cov[0][0].sqrt() / pw, cov[1][1].sqrt() / ph],
        magnification,
        spacing_um,
        contrast_dn: contrast,
        blur_um,
        along_um: t_e,
    })
}

/// Least-squares spacing of the marks' edge intersections against their
/// numbers, and the magnification it implies.
fn magnification(
    marks: &[(MarkMeasurement, Vec<[f64; 2]>)],
    t: [f64; 2],
    camera: &Camera,
    pitch_um: f64,
) -> (Option<f64>, Option<f64>) {
    let ks: Vec<f64> = marks.iter().map(|(m, _)| m.k as f64).collect();
    if marks.len() < 2 || ks.iter().all(|&k| (k - ks[0]).abs() < 0.5) {
        return (None, None);
    }
    let ss: Vec<f64> = marks
        .iter()
        .map(|(m, _)| m.intersection_um[0] * t[0] + m.intersection_um[1] * t[1])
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

/// A mark fitted alone: its measurement, its points in px (for the overlay)
/// and in µm (for the joint fit), and the shape model used.
type FittedMark = (MarkMeasurement, Vec<[f64; 2]>, Vec<LinePoint>, Model);

/// Fits one mark whose centre meets the edge near `foot` (µm), running into
/// the ruler along `n`.
#[allow(clippy::too_many_arguments)]
fn measure_mark(
    scan: &Scan<'_>,
    foot: [f64; 2],
    n: [f64; 2],
    t: [f64; 2],
    width_um: f64,
    contrast: f64,
    lv: &coarse::Levels,
    edge: &LineFit,
    stride: usize,
    shape: Option<Model>,
) -> Option<FittedMark> {
    let (pw, ph) = (scan.pw, scan.ph);
    let mid = 0.5 * (lv.dark_dn + lv.bright_dn);
    // Visible length: walk along the centre line in 8 µm strides until it
    // brightens or leaves the image, then in 2 µm steps past the last dark
    // sample.
    let dark_at = |d: f64| {
        let p = [foot[0] + d * n[0], foot[1] + d * n[1]];
        matches!(coarse::sample(scan.img, p[0] / pw, p[1] / ph), Some(v) if v < mid)
    };
    let mut length = 0.0;
    let mut d = 30.0;
    while d <= 3000.0 && dark_at(d) {
        length = d;
        d += 8.0;
    }
    if length > 0.0 {
        let mut d = length + 2.0;
        while d < length + 8.0 && dark_at(d) {
            d += 2.0;
        }
        length = d - 2.0;
    }
    if length < 120.0 {
        return None;
    }
    let axis = across(t);
    let (pix, e) = scan.axis(axis);
    let cos = (t[0] * e[0] + t[1] * e[1]).abs();
    let sin_n = (n[0] * e[0] + n[1] * e[1]).abs();
    let h_px = 0.5 * width_um / (pix * cos);
    let margin = 8.0 / cos.max(0.3);
    let half = h_px + margin;
    let foot_d = half * pix * sin_n;
    let (d_lo, d_hi) = (25.0 + foot_d, length - 25.0 - foot_d);
    if d_hi - d_lo < 60.0 {
        return None;
    }
    let mut candidates = Vec::new();
    for i in 0..scan.lines(axis) {
        let Some(c) = scan.crossing(axis, i, foot, n) else {
            continue;
        };
        let p = scan.point_um(axis, i, c);
        // Signed: the line also crosses the background beyond the edge.
        let depth = n[0] * (p[0] - foot[0]) + n[1] * (p[1] - foot[1]);
        if depth >= d_lo && depth <= d_hi {
            candidates.push((i, c));
        }
    }
    let mut line = ScanLine::default();
    let model = match shape {
        Some(m) => m,
        None => {
            let mut shape_lines = Vec::new();
            for &(i, c) in candidates.iter().step_by((candidates.len() / 8).max(1)) {
                if scan.take(axis, i, c - half, c + half, &mut line) {
                    shape_lines.push((line.clone(), c));
                }
            }
            let guess = Model::Bar {
                s: 1.5 / cos.max(0.3),
                h: h_px,
            };
            estimate_shape(&shape_lines, guess).unwrap_or(guess)
        }
    };
    let (s, h) = match model {
        Model::Bar { s, h } => (s, h),
        _ => return None,
    };
    let half = h + (4.0 * s + 3.0).max(5.0);
    // The illumination trend across the mark is fitted on every line: it is
    // odd about the centre like the position, so an unmodelled gradient
    // would pull the centre towards the brighter side (and a trend shared
    // by all lines would make their errors common).
    let mut pts = Vec::new();
    let mut pts_px = Vec::new();
    let mut prev: Option<(f64, ScanFit)> = None;
    for &(i, coarse_c) in candidates.iter().step_by(stride) {
        let c = prev.map_or(coarse_c, |(pc, f)| {
            coarse_c + (f.position_px - pc).clamp(-2.0, 2.0)
        });
        if !scan.take(axis, i, c - half, c + half, &mut line) {
            continue;
        }
        let start = prev.map(|(_, f)| (f.level_dn, f.contrast_dn));
        let mut result = fit(&line, model, c, start, true);
        // The window must be centred on the bar for the symmetric model to
        // be unbiased: when the fit moved away from the window's centre
        // (the first line, starting from the coarse position), fit again in
        // a window centred on the result.
        if let Some(f) = result
            && (f.position_px - c).abs() > 0.25
            && (f.position_px - c).abs() < 0.5 * h
            && scan.take(
                axis,
                i,
                f.position_px - half,
                f.position_px + half,
                &mut line,
            )
        {
            result = fit(
                &line,
                model,
                f.position_px,
                Some((f.level_dn, f.contrast_dn)),
                true,
            );
        }
        if let Some(f) = result
            && f.contrast_dn > 0.3 * contrast
            && (f.position_px - c).abs() < 0.5 * h
        {
            prev = Some((coarse_c, f));
            scan.record(axis, i, &f, pix * cos, &mut pts, &mut pts_px);
        }
    }
    if pts.len() < 15 / stride {
        return None;
    }
    let fit = fit_line(&pts, n)?;
    if fit.points_rejected * 5 > fit.points_used * 2 {
        return None;
    }
    let (p, _) = intersect(&fit, edge)?;
    Some((
        MarkMeasurement {
            k: 0,
            intersection_um: p,
            intersection_px: [p[0] / pw, p[1] / ph],
            line: fit,
            length_um: length,
            width_um: 2.0 * h * pix * cos,
        },
        pts_px,
        pts,
        model,
    ))
}
