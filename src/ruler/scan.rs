//! Scan lines across a straight feature (the edge or a mark): which image
//! columns (or rows) cross it, their samples in a window, and the
//! warm-started per-line fits whose positions become the feature's line
//! points.

use serde::{Deserialize, Serialize};

use super::frame::{FULL_SCALE_DN, Frame};
use super::line::LinePoint;
use super::profile::{FieldStep, MIN_SAMPLES, Model, ScanFit, ScanLine, field_step};
use crate::optics::{Distortion, NotConverged};

/// Floor of |cos| (scan axis against the feature's normal) when a window is
/// stretched along the scan: a guard only, since the scan runs along the
/// axis most across the feature, so |cos| ≥ 1/√2 and the floor never binds.
pub(super) const MIN_SCAN_COS: f64 = 0.3;

/// Starting blur σ of the shape estimate (px across the feature): about a
/// focused lens plus the pixel box; the estimate refines it.
pub(super) const BLUR_GUESS_PX: f64 = 1.5;

/// Reach of a shape-estimate window beyond the feature's sides (px across
/// it): before the blur is known, room for a blurred transition and flat
/// level on each side.
pub(super) const SHAPE_REACH_PX: f64 = 8.0;

/// The shape is estimated on about this many lines spread along the
/// feature: enough for a stable median of the full fits, few enough to keep
/// those five-unknown fits off the per-line budget.
const SHAPE_LINES: usize = 8;

/// A fit window reaches this many blur σ beyond the feature's sides: Φ is
/// within 3e-5 of its limits there, so the window holds the whole
/// transition.
const FIT_REACH_BLURS: f64 = 4.0;

/// Flat level added to the reach of a fit window (px): samples that fix
/// the levels a and b independently of the blur.
const FIT_REACH_PAD_PX: f64 = 3.0;

/// Shortest reach of a fit window (px): a sharp feature still gets a few
/// samples of level on each side.
pub(super) const MIN_FIT_REACH_PX: f64 = 5.0;

/// A warm start follows the previous line's shift from the coarse position
/// by at most this (px, the fit's own step limit): one bad neighbour does
/// not lead the next fit astray.
const MAX_START_SHIFT_PX: f64 = 2.0;

/// Every this-many-th fitted column also gives the fields' positions
/// (`profile::field_step`, an extra pass over its samples): on every
/// second one the field estimate adds 6.4 % to a progressive frame's
/// instructions (docs/PERFORMANCE.md, 10 % allowed), and the offset's σ is
/// still about 0.007 px (tests/ruler_interlace.rs).
const FIELD_STEP_STRIDE: usize = 2;

/// A line fit must find at least this fraction of the frame's contrast:
/// dust, a scratch or a mark's end gives a weak or partial profile.
const MIN_CONTRAST_FRACTION: f64 = 0.3;

/// Reach of a fit window beyond the feature's sides for blur `s` (px).
pub(super) fn fit_reach(s: f64) -> f64 {
    FIT_REACH_BLURS * s + FIT_REACH_PAD_PX
}

/// A window with more than this fraction of its samples clipped is
/// dropped: the level is within about a noise σ of full scale, where the
/// clipped noise biases it (steel 1.5 σ below full scale clips 7 % of its
/// samples; a window of 30 passes this fraction on 6 % of the lines).
const MAX_CLIPPED_SAMPLE_FRACTION: f64 = 0.15;

/// Scan axis: along image columns (v varies) or rows (u varies).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum ScanAxis {
    Columns,
    Rows,
}

/// The frame, its pixel size (µm) and the lens distortion, if any: the
/// fitted positions are undistorted before they become line points.
pub(super) struct Scan<'a> {
    pub img: &'a Frame,
    pub pw: f64,
    pub ph: f64,
    pub distortion: Option<&'a Distortion>,
    /// The interlaced frame's field offset taken out of the samples (µm,
    /// odd rows minus even rows; zero for none): every sample is moved to
    /// the midpoint between the fields, the odd rows' by −½ of it, the even
    /// rows' by +½.
    pub field_offset_um: [f64; 2],
}

impl Scan<'_> {
    /// Pixel size along the scan axis (µm) and the unit vector of the axis.
    fn axis(&self, axis: ScanAxis) -> (f64, [f64; 2]) {
        match axis {
            ScanAxis::Columns => (self.ph, [0.0, 1.0]),
            ScanAxis::Rows => (self.pw, [1.0, 0.0]),
        }
    }

    /// Number of lines across the image along `axis` (columns or rows).
    fn lines(&self, axis: ScanAxis) -> usize {
        match axis {
            ScanAxis::Columns => self.img.width() as usize,
            ScanAxis::Rows => self.img.height() as usize,
        }
    }

    /// The samples of line `i` between scan positions [a, b] (px).
    fn take(&self, axis: ScanAxis, i: usize, a: f64, b: f64, out: &mut ScanLine) -> Window {
        out.x.clear();
        out.y.clear();
        let len = match axis {
            ScanAxis::Columns => self.img.height(),
            ScanAxis::Rows => self.img.width(),
        } as f64;
        if a < 0.0 || b > len {
            return Window::Outside;
        }
        let j0 = (a - 0.5).ceil().max(0.0) as usize;
        let j1 = ((b - 0.5).floor() as usize).min(len as usize - 1);
        let raw = self.img.dn();
        let w = self.img.width() as usize;
        let mut clipped = 0;
        for j in j0..=j1 {
            let k = match axis {
                ScanAxis::Columns => j * w + i,
                ScanAxis::Rows => i * w + j,
            };
            // Near an over-exposed block the levels are unknown.
            if self.img.guarded(k) {
                return Window::Clipped;
            }
            clipped += usize::from(raw[k] >= FULL_SCALE_DN);
            out.x.push(j as f64 + 0.5);
            out.y.push(f64::from(raw[k]));
        }
        // Many clipped samples: the level itself is near full scale, where
        // the clipped noise biases it.
        if clipped as f64 > MAX_CLIPPED_SAMPLE_FRACTION * out.x.len() as f64 {
            Window::Clipped
        } else if out.x.len() >= MIN_SAMPLES {
            Window::Taken
        } else {
            Window::Outside
        }
    }

    /// The image point (µm) of position `c` (px) on line `i`.
    fn point_um(&self, axis: ScanAxis, i: usize, c: f64) -> [f64; 2] {
        match axis {
            ScanAxis::Columns => [(i as f64 + 0.5) * self.pw, c * self.ph],
            ScanAxis::Rows => [c * self.pw, (i as f64 + 0.5) * self.ph],
        }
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
        // Along the scan lines: no single crossing.
        if d[k].abs() < 1e-9 {
            return None;
        }
        let t = (fixed - p[k]) / d[k];
        Some((p[o] + t * d[o]) / size[o])
    }
}

/// Whether a scan line's window could be taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Window {
    /// Samples taken.
    Taken,
    /// Not enough of it inside the image.
    Outside,
    /// It holds clipped pixels (or pixels near one).
    Clipped,
}

/// The axis most across a feature with unit normal `n` (µm).
fn across(n: [f64; 2]) -> ScanAxis {
    if n[1].abs() >= n[0].abs() {
        ScanAxis::Columns
    } else {
        ScanAxis::Rows
    }
}

/// A scan-line fit's position as the image shows it (distorted), with its
/// σ along the scan: what a lens calibration undistorts anew for every
/// trial distortion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImagePoint {
    /// Position in the image (px, as seen: distorted).
    pub p_px: [f64; 2],
    /// 1σ of the position along the scan (px).
    pub sigma_px: f64,
    /// Unit scan axis in the image: `[0, 1]` down a column, `[1, 0]` along
    /// a row.
    pub axis: [f64; 2],
}

impl ImagePoint {
    /// The line point (ideal µm) of this image point through the lens
    /// `d`, for pixels of `px_um` and a feature of unit normal `normal_um`:
    /// undistorted, and its σ across the feature scaled by the
    /// undistortion's local Jacobian (how far the ideal point moves across
    /// the feature per px along the scan).
    pub fn undistorted(
        &self,
        d: &Distortion,
        px_um: [f64; 2],
        normal_um: [f64; 2],
    ) -> Result<LinePoint, NotConverged> {
        let (q, j) = d.undistort_jacobian_px(self.p_px)?;
        let e = self.axis;
        let moved_um = [
            (j[0][0] * e[0] + j[0][1] * e[1]) * px_um[0],
            (j[1][0] * e[0] + j[1][1] * e[1]) * px_um[1],
        ];
        let n = normal_um;
        Ok(LinePoint {
            p_um: [q[0] * px_um[0], q[1] * px_um[1]],
            sigma_um: self.sigma_px * (n[0] * moved_um[0] + n[1] * moved_um[1]).abs(),
        })
    }
}

/// Points fitted on the scan lines: in µm (ideal, undistorted) with their
/// σ (for the line fit), in image px (for the overlay), as the image shows
/// them with their σ along the scan, and per point what it says about the
/// fields of an interlaced frame.
#[derive(Default)]
pub(super) struct Points {
    pub um: Vec<LinePoint>,
    pub px: Vec<[f64; 2]>,
    pub image: Vec<ImagePoint>,
    /// The first point whose undistortion did not converge (then dropped).
    pub fault: Option<NotConverged>,
    /// Lines tried, and of those lost to clipped pixels.
    pub tried: usize,
    pub clipped: usize,
    /// Per point: its scan line is an odd image row (row scans: a whole
    /// line is one field).
    pub odd: Vec<bool>,
    /// Per point: the odd rows' position minus the even rows' on its scan
    /// line (column scans, whose lines sample both fields).
    pub steps: Vec<Option<FieldStep>>,
}

impl Points {
    /// Fraction of the lines tried that were lost to clipping.
    pub fn clipped_fraction(&self) -> f64 {
        self.clipped as f64 / self.tried.max(1) as f64
    }

    /// An error naming the point whose undistortion failed, if one did.
    pub fn check(&self) -> Result<(), super::FrameError> {
        match &self.fault {
            Some(e) => Err(super::FrameError::Internal(e.to_string())),
            None => Ok(()),
        }
    }
}

/// Limits of one feature's per-line fits.
pub(super) struct LineFits {
    /// Half-width of each line's window (px along the scan).
    pub half: f64,
    /// Fit every `stride`-th candidate line.
    pub stride: usize,
    /// The frame's contrast (DN): a fit must find a fraction of it.
    pub contrast_dn: f64,
    /// Farthest a fit may end from its window's centre (px).
    pub max_move_px: f64,
    /// The model the lines are fitted with: the fields' positions on a
    /// column are estimated with it.
    pub model: Model,
    /// Whether the fits include the illumination trend.
    pub trend: bool,
}

/// The scan lines across one straight feature.
pub(super) struct Across<'a> {
    scan: &'a Scan<'a>,
    pub axis: ScanAxis,
    /// The feature's unit normal (µm).
    pub normal: [f64; 2],
    /// The normal's component along the scan axis (signed).
    pub dot: f64,
    /// Where the field offset taken out ([`Scan::field_offset_um`]) moves
    /// the feature's crossing on a scan line (px along the scan).
    field_shift_px: f64,
    /// Pixel size along the scan axis (µm).
    pub pix: f64,
    /// |cos| of the angle between the scan axis and the feature's normal.
    pub cos: f64,
    /// |sin| of that angle: the scan axis's component along the feature.
    sin: f64,
    /// Negate the samples: the feature's normal points towards lower scan
    /// coordinates and the model must rise along the scan.
    negate: bool,
}

impl<'a> Across<'a> {
    /// The lines most across a feature with unit `normal` and direction
    /// `along` (µm); `rising`: negate the samples where the normal points
    /// towards lower scan coordinates (an edge model rises along the scan).
    pub fn new(scan: &'a Scan<'a>, normal: [f64; 2], along: [f64; 2], rising: bool) -> Self {
        let axis = across(normal);
        let (pix, e) = scan.axis(axis);
        let dot = normal[0] * e[0] + normal[1] * e[1];
        let d = scan.field_offset_um;
        let moved = normal[0] * d[0] + normal[1] * d[1];
        Across {
            scan,
            axis,
            normal,
            dot,
            // Zero without a field offset; |dot| ≥ 1/√2 (`across`).
            field_shift_px: if moved == 0.0 {
                0.0
            } else {
                moved / (dot * pix)
            },
            pix,
            cos: dot.abs(),
            sin: (along[0] * e[0] + along[1] * e[1]).abs(),
            negate: rising && dot < 0.0,
        }
    }

    /// `px` across the feature, as a length along the scan axis (px).
    pub fn stretched(&self, px: f64) -> f64 {
        px / self.cos.max(MIN_SCAN_COS)
    }

    /// How far along the feature a window of half-width `half` (px along
    /// the scan) reaches (µm).
    pub fn reach_along(&self, half: f64) -> f64 {
        half * self.pix * self.sin
    }

    /// The lines that cross the line through `p` with direction `d` (µm) at
    /// a point `keep` accepts: index and scan position (px).
    pub fn candidates(
        &self,
        p: [f64; 2],
        d: [f64; 2],
        keep: impl Fn([f64; 2]) -> bool,
    ) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        for i in 0..self.scan.lines(self.axis) {
            let Some(c) = self.scan.crossing(self.axis, i, p, d) else {
                continue;
            };
            if keep(self.scan.point_um(self.axis, i, c)) {
                out.push((i, c));
            }
        }
        out
    }

    /// The samples of line `i` within `half` of `centre` (px), negated
    /// where the feature falls along the scan, and moved to the midpoint
    /// between the fields when a field offset is taken out (a column's
    /// samples then marked with their field).
    pub fn window(&self, i: usize, centre: f64, half: f64, out: &mut ScanLine) -> Window {
        // A row is one field: its window is taken where the row's samples
        // will lie symmetric about `centre` once moved.
        let row_move = match self.axis {
            ScanAxis::Rows => self.field_move_px(i % 2 == 1),
            ScanAxis::Columns => 0.0,
        };
        let (a, b) = (centre - half - row_move, centre + half - row_move);
        let got = self.scan.take(self.axis, i, a, b, out);
        if got != Window::Taken {
            return got;
        }
        if self.negate {
            out.y.iter_mut().for_each(|y| *y = -*y);
        }
        out.odd.clear();
        match self.axis {
            // Sample k of a column lies in row ⌊x⌋ before it is moved: its
            // field is only kept when the samples are moved.
            ScanAxis::Columns if self.field_shift_px != 0.0 => {
                out.odd.extend(out.x.iter().map(|&x| (x as usize) % 2 == 1));
                for (x, &odd) in out.x.iter_mut().zip(&out.odd) {
                    *x += self.field_move_px(odd);
                }
            }
            ScanAxis::Rows if row_move != 0.0 => out.x.iter_mut().for_each(|x| *x += row_move),
            _ => {}
        }
        Window::Taken
    }

    /// How far a sample of the odd or even field moves to the midpoint
    /// between the fields (px along the scan).
    fn field_move_px(&self, odd: bool) -> f64 {
        if odd {
            -0.5 * self.field_shift_px
        } else {
            0.5 * self.field_shift_px
        }
    }

    /// Windows of half-width `half` on about [`SHAPE_LINES`] candidates
    /// spread along the feature, with their coarse positions, for the
    /// shape estimate.
    pub fn shape_lines(&self, candidates: &[(usize, f64)], half: f64) -> Vec<(ScanLine, f64)> {
        let mut line = ScanLine::default();
        let mut out = Vec::new();
        let step = (candidates.len() / SHAPE_LINES).max(1);
        for &(i, c) in candidates.iter().step_by(step) {
            if self.window(i, c, half, &mut line) == Window::Taken {
                out.push((line.clone(), c));
            }
        }
        out
    }

    /// Fits the candidate lines in turn with `fit_one(i, samples, centre,
    /// start)`; each starts where the previous accepted fit ended, relative
    /// to the coarse line: two or three Gauss–Newton steps instead of five.
    /// Keeps the fits with enough contrast that stayed near their window's
    /// centre.
    pub fn fit_lines(
        &self,
        candidates: &[(usize, f64)],
        limits: &LineFits,
        mut fit_one: impl FnMut(usize, &mut ScanLine, f64, Option<(f64, f64)>) -> Option<ScanFit>,
    ) -> Points {
        let mut points = Points::default();
        let mut line = ScanLine::default();
        let mut prev: Option<(f64, ScanFit)> = None;
        for &(i, coarse_c) in candidates.iter().step_by(limits.stride) {
            let c = prev.map_or(coarse_c, |(pc, f)| {
                coarse_c + (f.position_px - pc).clamp(-MAX_START_SHIFT_PX, MAX_START_SHIFT_PX)
            });
            match self.window(i, c, limits.half, &mut line) {
                Window::Taken => points.tried += 1,
                Window::Outside => continue,
                Window::Clipped => {
                    points.tried += 1;
                    points.clipped += 1;
                    continue;
                }
            }
            let start = prev.map(|(_, f)| (f.level_dn, f.contrast_dn));
            if let Some(f) = fit_one(i, &mut line, c, start)
                && f.contrast_dn > MIN_CONTRAST_FRACTION * limits.contrast_dn
                && (f.position_px - c).abs() < limits.max_move_px
            {
                prev = Some((coarse_c, f));
                if !self.record(i, &f, &mut points) {
                    continue;
                }
                // A column samples both fields: their positions on it.
                let step =
                    self.axis == ScanAxis::Columns && points.steps.len() % FIELD_STEP_STRIDE == 0;
                points.steps.push(
                    step.then(|| field_step(&line, limits.model, &f, limits.trend))
                        .flatten(),
                );
                points.odd.push(self.axis == ScanAxis::Rows && i % 2 == 1);
            }
        }
        points
    }

    /// Keeps the fitted position of line `i` as a line point (µm, with its
    /// perpendicular σ: the scan-axis σ times the µm per px across the
    /// feature), undistorted when the lens distorts, and as a pixel point
    /// of the image for the overlay.
    /// Returns whether it was kept (not when its undistortion failed).
    fn record(&self, i: usize, f: &ScanFit, points: &mut Points) -> bool {
        let p = self.scan.point_um(self.axis, i, f.position_px);
        let seen = [p[0] / self.scan.pw, p[1] / self.scan.ph];
        let image = ImagePoint {
            p_px: seen,
            sigma_px: f.sigma_px,
            axis: self.scan.axis(self.axis).1,
        };
        let point = match self.scan.distortion {
            None => LinePoint {
                p_um: p,
                sigma_um: f.sigma_px * (self.pix * self.cos),
            },
            Some(d) => match image.undistorted(d, [self.scan.pw, self.scan.ph], self.normal) {
                Ok(q) => q,
                Err(e) => {
                    points.fault.get_or_insert(e);
                    return false;
                }
            },
        };
        points.um.push(point);
        points.px.push(seen);
        points.image.push(image);
        true
    }
}
