//! The graduation marks to sub-pixel: each coarse mark's visible length,
//! the scan lines across it between the edge and its end fitted with the
//! symmetric bar model, its robust centre line and that line's
//! intersection with the edge; then all mark lines refitted with one common
//! direction.

use super::coarse::{self, CoarseEdge, CoarseMark};
use super::line::{self, LineFit, LinePoint, fit_line, intersect};
use super::profile::{Model, estimate_shape, fit};
use super::scan::{
    Across, BLUR_GUESS_PX, LineFits, MIN_FIT_REACH_PX, Points, SHAPE_REACH_PX, Scan, fit_reach,
};
use super::{FrameError, MARK_CLEARANCE_UM, MarkMeasurement, too_many_rejected};

/// The centre mark, which gives the frame's result, is fitted on every
/// scan line.
const CENTRE_MARK_STRIDE: usize = 1;

/// The marks other than the centre mark are fitted on every third scan
/// line: they only share the direction and give the spacing, and a third
/// of the lines does that at a third of the cost.
const OTHER_MARK_STRIDE: usize = 3;

/// Fewest fitted lines for the centre mark (divided by the stride for the
/// others): 15 lines span about 60 µm, the shortest mark span accepted.
const MIN_MARK_POINTS: usize = 15;

/// The length walk starts this far into the ruler (µm): past the edge's
/// blur, where a mark is dark for sure.
const LENGTH_START_UM: f64 = 30.0;

/// Stride of the length walk (µm): coarse, since the shortest mark is
/// 500 µm, and refined below.
const LENGTH_STRIDE_UM: f64 = 8.0;

/// Fine step past the last dark sample of the walk (µm): about half a
/// pixel.
const LENGTH_STEP_UM: f64 = 2.0;

/// The length walk stops here (µm): beyond the longest mark (1 mm) and the
/// field's diagonal; the image border usually stops it first.
const LENGTH_MAX_UM: f64 = 3000.0;

/// A mark seen shorter than this (µm, from the edge) is cut by the border
/// or is no mark: too short to give a line.
const MIN_MARK_LENGTH_UM: f64 = 120.0;

/// Shortest span of scan lines across a mark (µm along it) between the
/// clearances and the windows' reach: about 15 lines of 4.15 µm.
const MIN_MARK_SPAN_UM: f64 = 60.0;

/// A mark fit that ends farther than this from its window's centre (px) is
/// fitted again in a window centred on the result: the symmetric model is
/// unbiased only in a symmetric window.
const RECENTRE_PX: f64 = 0.25;

/// Farthest a mark fit may end from its window's centre, in bar half-widths:
/// beyond it the window no longer holds both sides of the mark.
const MAX_MARK_MOVE_HALF_WIDTHS: f64 = 0.5;

/// What every mark's measurement shares.
pub(super) struct MarkScene<'a> {
    scan: &'a Scan<'a>,
    /// The fitted edge (µm).
    edge: &'a LineFit,
    /// The fitted edge's unit normal into the ruler (µm): the marks run
    /// along it.
    n: [f64; 2],
    /// The fitted edge's unit direction along which the marks' numbers
    /// grow (µm).
    pub t: [f64; 2],
    /// Nominal mark width (µm).
    width_um: f64,
    /// The frame's contrast (DN).
    contrast: f64,
    /// Half-way between the dark and the bright level (DN).
    mid_dn: f64,
}

impl<'a> MarkScene<'a> {
    /// The marks' frame from the fitted `edge`, turned like the coarse edge
    /// `ce` (the ruler on the +90° side of `t`).
    pub fn new(
        scan: &'a Scan<'a>,
        edge: &'a LineFit,
        ce: &CoarseEdge,
        width_um: f64,
        contrast: f64,
        lv: &coarse::Levels,
    ) -> Self {
        MarkScene {
            scan,
            edge,
            n: turned_like(edge.normal(), ce.normal),
            t: turned_like(edge.direction, ce.along()),
            width_um,
            contrast,
            mid_dn: 0.5 * (lv.dark_dn + lv.bright_dn),
        }
    }
}

/// `v` or `−v`, whichever points along `like`.
fn turned_like(v: [f64; 2], like: [f64; 2]) -> [f64; 2] {
    if v[0] * like[0] + v[1] * like[1] >= 0.0 {
        v
    } else {
        [-v[0], -v[1]]
    }
}

/// A mark fitted alone.
pub(super) struct FittedMark {
    /// Its measurement.
    pub mark: MarkMeasurement,
    /// Its points (px), for the overlay.
    pub points_px: Vec<[f64; 2]>,
    /// Its points (µm), for the joint fit.
    points: Vec<LinePoint>,
    /// The bar model used.
    model: Model,
}

/// Measures the coarse marks, the centre mark first (the one whose foot is
/// nearest the centre of a view `field_um` wide, µm) and numbered from it
/// by the pitch (µm). If the centre mark cannot be fitted the frame fails:
/// another mark would silently shift the measurement by a pitch.
pub(super) fn measure_marks(
    scene: &MarkScene<'_>,
    ce: &CoarseEdge,
    coarse_marks: &[CoarseMark],
    field_um: [f64; 2],
    pitch_um: f64,
) -> Result<Vec<FittedMark>, FrameError> {
    let (base, t) = (ce.base(), ce.along());
    let edge = scene.edge;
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
    let [fw, fh] = field_um;
    let centre_i = coarse_marks
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let f = foot_of(m.s_um);
            (i, (f[0] - fw / 2.0).powi(2) + (f[1] - fh / 2.0).powi(2))
        })
        .fold((0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a })
        .0;
    let centre_s = coarse_marks
        .get(centre_i)
        .ok_or_else(|| FrameError::NoMarks("no coarse marks".into()))?
        .s_um;
    let number = |m: &CoarseMark| ((m.s_um - centre_s) / pitch_um).round() as i64;
    // The centre mark on every line and with its own blur and width; the
    // others with the centre mark's shape — one ruler, one lens.
    let mut centre = measure_mark(scene, foot_of(centre_s), CENTRE_MARK_STRIDE, None)
        .ok_or_else(|| FrameError::NoMarks("the centre mark could not be fitted".into()))?;
    centre.mark.k = number(&coarse_marks[centre_i]);
    let shape = centre.model;
    let mut marks = vec![centre];
    for (i, cm) in coarse_marks.iter().enumerate() {
        if i == centre_i {
            continue;
        }
        if let Some(mut m) = measure_mark(scene, foot_of(cm.s_um), OTHER_MARK_STRIDE, Some(shape)) {
            m.mark.k = number(cm);
            marks.push(m);
        }
    }
    Ok(marks)
}

/// The marks are ruled parallel: refits all their lines with one common
/// direction and moves each intersection with the edge accordingly.
pub(super) fn refit_parallel(marks: &mut [FittedMark], edge: &LineFit, scan: &Scan<'_>) {
    let groups: Vec<(&[LinePoint], &LineFit)> = marks
        .iter()
        .map(|m| (m.points.as_slice(), &m.mark.line))
        .collect();
    let Some(lines) = line::refit_parallel(&groups) else {
        return;
    };
    for (m, l) in marks.iter_mut().zip(lines) {
        if let Some((p, _)) = intersect(&l, edge) {
            m.mark.intersection_um = p;
            m.mark.intersection_px = [p[0] / scan.pw, p[1] / scan.ph];
            m.mark.line = l;
        }
    }
}

/// Fits one mark whose centre meets the edge near `foot` (µm), on every
/// `stride`-th scan line, with the bar model `shape` or one estimated on
/// this mark.
fn measure_mark(
    scene: &MarkScene<'_>,
    foot: [f64; 2],
    stride: usize,
    shape: Option<Model>,
) -> Option<FittedMark> {
    let length = mark_length(scene, foot);
    if length < MIN_MARK_LENGTH_UM {
        return None;
    }
    let (n, t) = (scene.n, scene.t);
    let across = Across::new(scene.scan, t, n, false);
    let h_px = 0.5 * scene.width_um / (across.pix * across.cos);
    let half = h_px + across.stretched(SHAPE_REACH_PX);
    let foot_d = across.reach_along(half);
    let (d_lo, d_hi) = (
        MARK_CLEARANCE_UM + foot_d,
        length - MARK_CLEARANCE_UM - foot_d,
    );
    if d_hi - d_lo < MIN_MARK_SPAN_UM {
        return None;
    }
    let candidates = across.candidates(foot, n, |p| {
        // Signed: the line also crosses the background beyond the edge.
        let depth = n[0] * (p[0] - foot[0]) + n[1] * (p[1] - foot[1]);
        depth >= d_lo && depth <= d_hi
    });
    let model = match shape {
        Some(m) => m,
        None => {
            let guess = Model::Bar {
                s: across.stretched(BLUR_GUESS_PX),
                h: h_px,
            };
            estimate_shape(&across.shape_lines(&candidates, half), guess).unwrap_or(guess)
        }
    };
    let Model::Bar { s, h } = model else {
        return None;
    };
    let limits = LineFits {
        half: h + fit_reach(s).max(MIN_FIT_REACH_PX),
        stride,
        contrast_dn: scene.contrast,
        max_move_px: MAX_MARK_MOVE_HALF_WIDTHS * h,
    };
    let points = fit_bars(&across, &candidates, &limits, model);
    let (fit, p) = mark_line(scene, &points, stride)?;
    Some(FittedMark {
        mark: MarkMeasurement {
            k: 0,
            intersection_um: p,
            intersection_px: [p[0] / scene.scan.pw, p[1] / scene.scan.ph],
            line: fit,
            length_um: length,
            width_um: 2.0 * h * across.pix * across.cos,
        },
        points_px: points.px,
        points: points.um,
        model,
    })
}

/// Visible length of the mark from `foot` (µm): a walk along its centre
/// line in strides until it brightens or leaves the image, then in fine
/// steps past the last dark sample; 0 when it is not dark at the start.
fn mark_length(scene: &MarkScene<'_>, foot: [f64; 2]) -> f64 {
    let (n, scan) = (scene.n, scene.scan);
    let dark_at = |d: f64| {
        let p = [foot[0] + d * n[0], foot[1] + d * n[1]];
        matches!(coarse::sample(scan.img, p[0] / scan.pw, p[1] / scan.ph), Some(v) if v < scene.mid_dn)
    };
    let mut length = 0.0;
    let mut d = LENGTH_START_UM;
    while d <= LENGTH_MAX_UM && dark_at(d) {
        length = d;
        d += LENGTH_STRIDE_UM;
    }
    if length > 0.0 {
        let mut d = length + LENGTH_STEP_UM;
        while d < length + LENGTH_STRIDE_UM && dark_at(d) {
            d += LENGTH_STEP_UM;
        }
        length = d - LENGTH_STEP_UM;
    }
    length
}

/// Fits the bar `model` on the candidate lines across a mark. The
/// illumination trend across the mark is fitted on every line: it is odd
/// about the centre like the position, so an unmodelled gradient would pull
/// the centre towards the brighter side (and a trend shared by all lines
/// would make their errors common).
fn fit_bars(
    across: &Across<'_>,
    candidates: &[(usize, f64)],
    limits: &LineFits,
    model: Model,
) -> Points {
    across.fit_lines(candidates, limits, |i, line, c, start| {
        let mut result = fit(line, model, c, start, true);
        // The window must be centred on the bar for the symmetric model to
        // be unbiased: when the fit moved away from the window's centre
        // (the first line, starting from the coarse position), fit again in
        // a window centred on the result.
        if let Some(f) = result
            && (f.position_px - c).abs() > RECENTRE_PX
            && (f.position_px - c).abs() < limits.max_move_px
            && across.window(i, f.position_px, limits.half, line)
        {
            result = fit(
                line,
                model,
                f.position_px,
                Some((f.level_dn, f.contrast_dn)),
                true,
            );
        }
        result
    })
}

/// The robust centre line through a mark's points (directed into the
/// ruler) and its intersection with the edge (µm); `None` on too few
/// points for the `stride`, too many rejected, or no intersection.
fn mark_line(scene: &MarkScene<'_>, points: &Points, stride: usize) -> Option<(LineFit, [f64; 2])> {
    if points.um.len() < MIN_MARK_POINTS / stride {
        return None;
    }
    let fit = fit_line(&points.um, scene.n)?;
    if too_many_rejected(&fit) {
        return None;
    }
    let (p, _) = intersect(&fit, scene.edge)?;
    Some((fit, p))
}
