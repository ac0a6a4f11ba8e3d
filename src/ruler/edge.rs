//! The ruler edge to sub-pixel: every scan line across the coarse edge,
//! away from the marks, fitted with the blurred-step model, and the points
//! fitted with a robust line.

use super::coarse::{CoarseEdge, CoarseMark};
use super::fields::{FieldEvidence, evidence};
use super::line::{LineFit, fit_line};
use super::profile::{Model, estimate_shape, fit};
use super::scan::{
    Across, BLUR_GUESS_PX, ImagePoint, LineFits, MIN_FIT_REACH_PX, Points, SHAPE_REACH_PX, Scan,
    fit_reach,
};
use super::{
    CLEARANCE_BLURS, ClippedFeature, FrameError, MARK_CLEARANCE_UM, MAX_CLIPPED_FRACTION,
    too_many_rejected,
};

/// Widest reach of an edge fit window across the edge (px): it bounds the
/// window of a badly defocused edge, whose flat levels would otherwise take
/// in the illumination gradient the edge model does not fit.
const MAX_EDGE_REACH_PX: f64 = 14.0;

/// Farthest an edge fit may end from where it started (px): beyond it the
/// fit has locked onto something else (a mark's end, dust).
const MAX_EDGE_MOVE_PX: f64 = 3.0;

/// Fewest scan lines that must fit an edge: a real edge crosses hundreds;
/// fewer means it is mostly hidden, or no edge at all.
const MIN_EDGE_POINTS: usize = 20;

/// The edge measured.
pub(super) struct MeasuredEdge {
    /// Its line (µm).
    pub line: LineFit,
    /// The points (image px) the line was fitted to.
    pub points_px: Vec<[f64; 2]>,
    /// The same as the image shows them, with their σ along the scan.
    pub samples: Vec<ImagePoint>,
    /// The blur σ of the fitted edge model (µm).
    pub blur_um: f64,
    /// Fraction of its scan lines lost to clipped pixels.
    pub clipped_fraction: f64,
    /// What the edge says about the fields of an interlaced frame.
    pub field: Option<FieldEvidence>,
}

/// Measures the edge near the coarse edge `ce`, skipping the scan lines
/// near the coarse marks (`width_um` wide) and the fits with less than a
/// fraction of the edge's `contrast` (steel − background, DN; negative
/// where the background is the brighter).
pub(super) fn measure_edge(
    scan: &Scan<'_>,
    ce: &CoarseEdge,
    coarse_marks: &[CoarseMark],
    width_um: f64,
    contrast: f64,
) -> Result<MeasuredEdge, FrameError> {
    let t = ce.along();
    // The edge model rises along the scan towards the brighter side (the
    // ruler, or a brighter background); where that side lies towards lower
    // coordinates the samples are negated (the position is unchanged).
    let n = if contrast < 0.0 {
        [-ce.normal[0], -ce.normal[1]]
    } else {
        ce.normal
    };
    let across = Across::new(scan, n, t, true);
    let lines = |clearance_um: f64, half: f64| {
        edge_lines(
            &across,
            ce,
            coarse_marks,
            0.5 * width_um + clearance_um,
            half,
        )
    };
    let shape_half = across.stretched(SHAPE_REACH_PX);
    let (model, s_edge) = edge_shape(&across, &lines(MARK_CLEARANCE_UM, shape_half))?;
    let blur_um = s_edge * across.pix * across.cos;
    let half = fit_reach(s_edge).clamp(MIN_FIT_REACH_PX, across.stretched(MAX_EDGE_REACH_PX));
    let candidates = lines(MARK_CLEARANCE_UM.max(CLEARANCE_BLURS * blur_um), half);
    let limits = LineFits {
        half,
        stride: 1,
        contrast_dn: contrast.abs(),
        max_move_px: MAX_EDGE_MOVE_PX,
        model,
        trend: false,
    };
    // No illumination trend for the edge: a trend is even about an edge
    // where the position is odd, so it cannot bias it, while fitting it
    // would cost precision.
    let points = across.fit_lines(&candidates, &limits, |_, line, c, start| {
        fit(line, model, c, start, false)
    });
    let clipped_fraction = points.clipped_fraction();
    if clipped_fraction > MAX_CLIPPED_FRACTION {
        return Err(FrameError::Clipped {
            feature: ClippedFeature::Edge,
            fraction: clipped_fraction,
        });
    }
    points.check()?;
    let line = edge_line(&points, t)?;
    Ok(MeasuredEdge {
        field: evidence(&across, &points, &line),
        line,
        points_px: points.px,
        samples: points.image,
        blur_um,
        clipped_fraction,
    })
}

/// The scan lines across the coarse edge whose windows of half-width
/// `half` (px along the scan) stay `clear_um` from every coarse mark's
/// centre line along the edge: index and coarse position (px).
fn edge_lines(
    across: &Across<'_>,
    ce: &CoarseEdge,
    coarse_marks: &[CoarseMark],
    clear_um: f64,
    half: f64,
) -> Vec<(usize, f64)> {
    let t = ce.along();
    let foot = across.reach_along(half);
    let near_mark = |p: [f64; 2]| {
        let s = t[0] * p[0] + t[1] * p[1];
        coarse_marks
            .iter()
            .any(|m| (s - m.s_um).abs() < clear_um + foot)
    };
    across.candidates(ce.base(), t, |p| !near_mark(p))
}

/// The edge model with its blur estimated once on a few lines, and that
/// blur (px along the scan).
fn edge_shape(
    across: &Across<'_>,
    candidates: &[(usize, f64)],
) -> Result<(Model, f64), FrameError> {
    let shape_lines = across.shape_lines(candidates, across.stretched(SHAPE_REACH_PX));
    let guess = Model::Edge {
        s: across.stretched(BLUR_GUESS_PX),
    };
    // The blur only tunes the model (the position stays unbiased for any
    // symmetric model), so a failed estimate falls back to the guess; a
    // profile that is no edge at all fails the per-line fits.
    let model = estimate_shape(&shape_lines, guess).unwrap_or(guess);
    match model {
        Model::Edge { s } => Ok((model, s)),
        Model::Bar { .. } => Err(FrameError::Internal(
            "the edge's shape estimate returned a bar".into(),
        )),
    }
}

/// The robust line through the edge points, directed along `t`; it fails
/// on too few points or too many rejected.
fn edge_line(points: &Points, t: [f64; 2]) -> Result<LineFit, FrameError> {
    if points.um.len() < MIN_EDGE_POINTS {
        return Err(FrameError::NoEdge(format!(
            "only {} scan lines fit an edge",
            points.um.len()
        )));
    }
    let edge =
        fit_line(&points.um, t).ok_or_else(|| FrameError::NoEdge("line fit failed".into()))?;
    if too_many_rejected(&edge) {
        return Err(FrameError::NoEdge(format!(
            "the edge points do not lie on a line ({} of {} rejected)",
            edge.points_rejected,
            edge.points_rejected + edge.points_used
        )));
    }
    Ok(edge)
}
