//! The graduation marks to sub-pixel: each coarse mark's visible length,
//! the scan lines across it between the edge and its end fitted with the
//! symmetric bar model, its robust centre line and that line's
//! intersection with the edge; then all mark lines refitted with one common
//! direction.

use super::coarse::{self, CoarseEdge, CoarseMark};
use super::fields::{FieldEvidence, evidence};
use super::identity::{self, Graduations};
use super::line::{self, LineFit, LinePoint, fit_line, intersect};
use super::profile::{Model, estimate_shape, fit};
use super::scan::{
    Across, BLUR_GUESS_PX, LineFits, MIN_FIT_REACH_PX, Points, SHAPE_REACH_PX, Scan, Window,
    fit_reach,
};
use super::{
    CLEARANCE_BLURS, ClippedFeature, FrameError, MARK_CLEARANCE_UM, MAX_CLIPPED_FRACTION,
    MarkMeasurement, too_many_rejected,
};
use crate::optics::NotConverged;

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

/// The length walk steps over bright gaps up to this long (µm): a glint
/// or a speck of dust on a mark (a saturating glint of σ 2.5 px is bright
/// for about 56 µm across); the steel past a mark's end is bright for
/// hundreds of µm.
const LENGTH_GAP_UM: f64 = 64.0;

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

/// A centre graduation whose target lies within this distance (µm) of the
/// midpoint between two graduations is chosen on both marks' sub-pixel
/// feet: the coarse feet are good to a few µm.
const AMBIGUOUS_UM: f64 = 15.0;

/// A mark dark to within this distance (µm) of the image border is cut by
/// it: the length walk samples bilinearly and stops a pixel or two short of
/// the border (4.3 µm per pixel, plus its fine step).
const STUB_SLACK_UM: f64 = 15.0;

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
    /// The marks' contrast against the steel (DN).
    contrast: f64,
    /// Half-way between the marks and the steel (DN).
    mid_dn: f64,
    /// The foot of the image centre on the fitted edge (µm).
    centre_foot: [f64; 2],
    /// Clearance along a mark from the edge and from its end (µm): the
    /// fixed one, or [`CLEARANCE_BLURS`] edge blurs when that is more.
    clearance_um: f64,
}

impl<'a> MarkScene<'a> {
    /// The marks' frame from the fitted `edge` of blur σ `blur_um`, turned
    /// like the coarse edge `ce` (the ruler on the +90° side of `t`).
    pub fn new(
        scan: &'a Scan<'a>,
        (edge, blur_um): (&'a LineFit, f64),
        ce: &CoarseEdge,
        width_um: f64,
        rl: &coarse::RulerLevels,
    ) -> Self {
        let mut scene = MarkScene {
            scan,
            edge,
            n: turned_like(edge.normal(), ce.normal),
            t: turned_like(edge.direction, ce.along()),
            width_um,
            contrast: rl.mark_contrast(),
            mid_dn: rl.mark_mid(),
            centre_foot: [0.0; 2],
            clearance_um: MARK_CLEARANCE_UM.max(CLEARANCE_BLURS * blur_um),
        };
        let [fw, fh] = scene.field_um();
        scene.centre_foot = scene.onto_edge([fw / 2.0, fh / 2.0]);
        scene
    }

    /// The image's extent `[w, h]` (µm).
    fn field_um(&self) -> [f64; 2] {
        let img = self.scan.img;
        [
            img.width() as f64 * self.scan.pw,
            img.height() as f64 * self.scan.ph,
        ]
    }

    /// The foot of `p` (µm) on the fitted edge.
    fn onto_edge(&self, p: [f64; 2]) -> [f64; 2] {
        let d = self.edge.distance(p);
        let ne = self.edge.normal();
        [p[0] - d * ne[0], p[1] - d * ne[1]]
    }

    /// Along-edge coordinate of `p` (µm) from the image centre's foot.
    fn along(&self, p: [f64; 2]) -> f64 {
        let c = self.centre_foot;
        self.t[0] * (p[0] - c[0]) + self.t[1] * (p[1] - c[1])
    }

    /// The point of the fitted edge `s_um` along it from the image centre's
    /// foot.
    fn at(&self, s_um: f64) -> [f64; 2] {
        let c = self.centre_foot;
        [c[0] + s_um * self.t[0], c[1] + s_um * self.t[1]]
    }

    /// Length (µm) from `foot` into the ruler, along the marks, to the
    /// image border.
    fn room_um(&self, foot: [f64; 2]) -> f64 {
        let exit = |p: f64, n: f64, size: f64| {
            if n > 0.0 {
                (size - p) / n
            } else if n < 0.0 {
                -p / n
            } else {
                f64::INFINITY
            }
        };
        let [fw, fh] = self.field_um();
        exit(foot[0], self.n[0], fw)
            .min(exit(foot[1], self.n[1], fh))
            .max(0.0)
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

/// Why a mark could not be measured.
#[derive(Clone, Copy, Debug, thiserror::Error)]
pub(super) enum MarkFault {
    /// Dark for only this length from the edge (µm).
    #[error("dark for only {0:.0} µm from the edge")]
    Short(f64),
    /// Only this span of scan lines between the clearances (µm).
    #[error("only {0:.0} µm of it between the clearances")]
    Span(f64),
    /// Only this many lines fitted.
    #[error("only {0} scan lines across it fitted")]
    Points(usize),
    /// No robust line through its points, or one that rejected too many.
    #[error("its points give no line")]
    Line,
    /// This fraction of its scan lines held clipped pixels.
    #[error("{:.0} % of its scan lines clipped", 100.0 * .0)]
    Clipped(f64),
    /// A point's undistortion did not converge (a defect, never expected
    /// in a field the camera check accepted).
    #[error("{0}")]
    Undistort(NotConverged),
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
    /// Fraction of its scan lines lost to clipped pixels.
    pub clipped_fraction: f64,
    /// What the mark says about the fields of an interlaced frame.
    pub field: Option<FieldEvidence>,
}

/// Measures the coarse marks, the centre mark first, numbered from it: the
/// centre mark is the graduation whose centre line meets the edge nearest
/// the foot of the image centre on the edge, predicted from the grid of
/// the marks detected (`pitch_um` apart nominally) — measured where it was
/// detected, else where it is predicted. If it cannot be measured the frame
/// fails with the reason: a neighbour would silently shift the measurement
/// by a pitch. Also returns the graduations' spacing along the edge (µm).
pub(super) fn measure_marks(
    scene: &MarkScene<'_>,
    ce: &CoarseEdge,
    coarse_marks: &[CoarseMark],
    pitch_um: f64,
) -> Result<(Vec<FittedMark>, f64), FrameError> {
    let (base, t) = (ce.base(), ce.along());
    // A coarse mark's foot: its point on the coarse edge, moved onto the
    // fitted edge. (Its coarse along-edge coordinate must not be reused
    // with the fitted direction: a small angle between the two, times the
    // distance from the origin, would shift it by tens of µm.)
    let feet: Vec<[f64; 2]> = coarse_marks
        .iter()
        .map(|m| scene.onto_edge([base[0] + m.s_um * t[0], base[1] + m.s_um * t[1]]))
        .collect();
    let s: Vec<f64> = feet.iter().map(|&f| scene.along(f)).collect();
    let grid = identity::graduations(&s, pitch_um)
        .ok_or_else(|| FrameError::NoMarks("no coarse marks".into()))?;
    let foot_of = |k: i64| -> [f64; 2] {
        match grid.numbers.iter().position(|&n| n == Some(k)) {
            Some(i) => feet[i],
            None => scene.at(grid.target_um + k as f64 * grid.spacing_um),
        }
    };
    let (centre, k0, other) = choose_centre(scene, &grid, &foot_of)?;
    // The others with the centre mark's shape — one ruler, one lens.
    let shape = centre.model;
    let mut marks = vec![centre];
    marks.extend(other);
    for (i, number) in grid.numbers.iter().enumerate() {
        let Some(k) = *number else { continue };
        if marks.iter().any(|m| m.mark.k == k - k0) {
            continue;
        }
        match measure_mark(scene, feet[i], OTHER_MARK_STRIDE, Some(shape)) {
            Ok(mut m) => {
                m.mark.k = k - k0;
                marks.push(m);
            }
            Err(MarkFault::Undistort(e)) => return Err(FrameError::Internal(e.to_string())),
            Err(_) => {}
        }
    }
    Ok((marks, grid.spacing_um))
}

/// The centre mark (on every line, with its own blur and width), its
/// number on the `grid` and, when the target lies within [`AMBIGUOUS_UM`] of
/// the midpoint between two graduations, the other one fitted alike: then
/// the one whose sub-pixel foot is nearer the image centre's is the centre
/// mark. `foot_of(k)` is where graduation k meets the edge.
fn choose_centre(
    scene: &MarkScene<'_>,
    grid: &Graduations,
    foot_of: &dyn Fn(i64) -> [f64; 2],
) -> Result<(FittedMark, i64, Option<FittedMark>), FrameError> {
    let first = measure_mark(scene, foot_of(0), CENTRE_MARK_STRIDE, None);
    if grid.target_um.abs() < 0.5 * grid.spacing_um - AMBIGUOUS_UM {
        let m = first.map_err(|f| centre_error(scene, foot_of(0), f))?;
        return Ok((m, 0, None));
    }
    let k1 = if grid.target_um > 0.0 { -1 } else { 1 };
    let shape = first.as_ref().ok().map(|m| m.model);
    let second = measure_mark(scene, foot_of(k1), CENTRE_MARK_STRIDE, shape);
    let along = |m: &Result<FittedMark, MarkFault>, predicted: f64| {
        m.as_ref()
            .map_or(predicted, |m| scene.along(m.mark.intersection_um))
    };
    let s0 = along(&first, grid.target_um);
    let s1 = along(&second, grid.target_um + k1 as f64 * grid.spacing_um);
    let (centre, k0, other, k_other) = if s0.abs() <= s1.abs() {
        (first, 0, second, k1)
    } else {
        (second, k1, first, 0)
    };
    let centre = centre.map_err(|f| centre_error(scene, foot_of(k0), f))?;
    let other = other.ok().map(|mut m| {
        m.mark.k = k_other - k0;
        m
    });
    Ok((centre, k0, other))
}

/// The frame's error when the centre graduation, meeting the edge at
/// `foot` (µm), could not be measured: outside the field, a stub cut by
/// the border, not there (faded, missing, occluded) or not fitted.
fn centre_error(scene: &MarkScene<'_>, foot: [f64; 2], fault: MarkFault) -> FrameError {
    if let MarkFault::Undistort(e) = fault {
        return FrameError::Internal(e.to_string());
    }
    let (pw, ph) = (scene.scan.pw, scene.scan.ph);
    let foot_px = [foot[0] / pw, foot[1] / ph];
    let [fw, fh] = scene.field_um();
    if !((0.0..=fw).contains(&foot[0]) && (0.0..=fh).contains(&foot[1])) {
        return FrameError::CentreMarkOutside { foot_px };
    }
    let room = scene.room_um(foot);
    let dark_um = match fault {
        MarkFault::Short(l) => l,
        _ => mark_length(scene, foot),
    };
    // The walk looks for dark from LENGTH_START_UM on: a stub shorter than
    // that reaches the border unseen.
    let reaches_border = dark_um.max(LENGTH_START_UM) + STUB_SLACK_UM >= room;
    match fault {
        MarkFault::Short(_) | MarkFault::Span(_) | MarkFault::Points(_) if reaches_border => {
            FrameError::CentreMarkStub {
                foot_px,
                length_um: room,
            }
        }
        MarkFault::Short(_) => FrameError::CentreMarkNotFound { foot_px, dark_um },
        MarkFault::Clipped(fraction) => FrameError::Clipped {
            feature: ClippedFeature::CentreMark,
            fraction,
        },
        _ => FrameError::CentreMarkUnfit {
            foot_px,
            reason: fault.to_string(),
        },
    }
}

/// The sanity check along the edge: the centre mark's foot lies within half
/// the graduations' `spacing_um` of the image centre's foot.
pub(super) fn check_centre(
    scene: &MarkScene<'_>,
    centre: &MarkMeasurement,
    spacing_um: f64,
) -> Result<(), FrameError> {
    let offset_um = scene.along(centre.intersection_um);
    if offset_um.abs() <= 0.5 * spacing_um {
        Ok(())
    } else {
        Err(FrameError::CentreMarkOffCentre {
            offset_um,
            spacing_um,
        })
    }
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
) -> Result<FittedMark, MarkFault> {
    let length = mark_length(scene, foot);
    if length < MIN_MARK_LENGTH_UM {
        return Err(MarkFault::Short(length));
    }
    let (n, t) = (scene.n, scene.t);
    let across = Across::new(scene.scan, t, n, false);
    let h_px = 0.5 * scene.width_um / (across.pix * across.cos);
    // The lines whose windows of half-width `half` (px) stay clear of the
    // edge and the mark's end: a tilted window reaches `foot_d` along the
    // mark on either side of its centre.
    let lines = |half: f64| {
        let foot_d = across.reach_along(half);
        let (d_lo, d_hi) = (
            scene.clearance_um + foot_d,
            length - scene.clearance_um - foot_d,
        );
        if d_hi - d_lo < MIN_MARK_SPAN_UM {
            return Err(MarkFault::Span(d_hi - d_lo));
        }
        Ok(across.candidates(foot, n, |p| {
            // Signed: the line also crosses the background beyond the edge.
            let depth = n[0] * (p[0] - foot[0]) + n[1] * (p[1] - foot[1]);
            depth >= d_lo && depth <= d_hi
        }))
    };
    let model = match shape {
        Some(m) => m,
        None => {
            let half = h_px + across.stretched(SHAPE_REACH_PX);
            let guess = Model::Bar {
                s: across.stretched(BLUR_GUESS_PX),
                h: h_px,
            };
            estimate_shape(&across.shape_lines(&lines(half)?, half), guess).unwrap_or(guess)
        }
    };
    let Model::Bar { s, h } = model else {
        return Err(MarkFault::Line);
    };
    let half = h + fit_reach(s).max(MIN_FIT_REACH_PX);
    let candidates = lines(half)?;
    let limits = LineFits {
        half,
        stride,
        contrast_dn: scene.contrast,
        max_move_px: MAX_MARK_MOVE_HALF_WIDTHS * h,
        model,
        trend: true,
    };
    let points = fit_bars(&across, &candidates, &limits, model);
    let (fit, p) = mark_line(scene, &points, stride)?;
    let clipped_fraction = points.clipped_fraction();
    Ok(FittedMark {
        field: evidence(&across, &points, &fit),
        mark: MarkMeasurement {
            k: 0,
            intersection_um: p,
            intersection_px: [p[0] / scene.scan.pw, p[1] / scene.scan.ph],
            line: fit,
            length_um: length,
            width_um: 2.0 * h * across.pix * across.cos,
            samples: points.image,
        },
        clipped_fraction,
        points_px: points.px,
        points: points.um,
        model,
    })
}

/// Visible length of the mark from `foot` (µm): a walk along its centre
/// line in strides until it brightens or leaves the image, then in fine
/// steps past the last dark sample, stepping over bright gaps of up to
/// [`LENGTH_GAP_UM`]; 0 when it is not dark within that gap of the start.
fn mark_length(scene: &MarkScene<'_>, foot: [f64; 2]) -> f64 {
    let (n, scan) = (scene.n, scene.scan);
    let dark_at = |d: f64| {
        let p = [foot[0] + d * n[0], foot[1] + d * n[1]];
        matches!(coarse::sample(scan.img, p[0] / scan.pw, p[1] / scan.ph), Some(v) if v < scene.mid_dn)
    };
    let mut length: f64 = 0.0;
    let mut d = LENGTH_START_UM;
    // Bright for more than a glint's width: past the mark's end.
    while d <= LENGTH_MAX_UM && d - length.max(LENGTH_START_UM) <= LENGTH_GAP_UM {
        if dark_at(d) {
            length = d;
        }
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
            && across.window(i, f.position_px, limits.half, line) == Window::Taken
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
/// ruler) and its intersection with the edge (µm); fails on too few points
/// for the `stride`, too many rejected, or no intersection.
fn mark_line(
    scene: &MarkScene<'_>,
    points: &Points,
    stride: usize,
) -> Result<(LineFit, [f64; 2]), MarkFault> {
    if points.clipped_fraction() > MAX_CLIPPED_FRACTION {
        return Err(MarkFault::Clipped(points.clipped_fraction()));
    }
    if let Some(e) = points.fault {
        return Err(MarkFault::Undistort(e));
    }
    if points.um.len() < MIN_MARK_POINTS / stride {
        return Err(MarkFault::Points(points.um.len()));
    }
    let fit = fit_line(&points.um, scene.n).ok_or(MarkFault::Line)?;
    if too_many_rejected(&fit) {
        return Err(MarkFault::Line);
    }
    let (p, _) = intersect(&fit, scene.edge).ok_or(MarkFault::Line)?;
    Ok((fit, p))
}
