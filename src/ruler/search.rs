//! The coarse search for the ruler: candidate lines from a lattice of
//! gradients, each tried as the ruler's edge by looking for the marks on
//! either side of it.
//!
//! The edge is the one long straight step in the view, but not always the
//! strongest: marks much darker than a background near the steel's level
//! outweigh it. So every gradient votes at most a few times the detection
//! threshold (a vote counts length, not contrast), a few directions are
//! tried, and a line is the edge only when one side of it holds marks and
//! the other does not. The side with the marks is the ruler, whether the
//! background beside it is darker than the steel or brighter.

use super::coarse::{
    CoarseEdge, CoarseMark, EdgeProfile, Levels, RulerLevels, marks, ruler_levels,
};
use super::frame::Frame;
use crate::optics::{Camera, RulerSpec};

/// Spacing of the coarse gradient lattice (px): one sample per GRID² px,
/// some 12 000 samples in a 752 × 582 frame, while an edge across the view
/// still crosses over a hundred cells.
const GRID: usize = 6;

/// Gradient magnitude (DN per pixel) a lattice sample needs, as a fraction
/// of the contrast: a blurred edge's peak gradient, A/(σ√2π), is twice
/// that even at σ = 2.5 px, while flat ruler and background, noise
/// included, stay far below.
const GRADIENT_FRACTION: f64 = 0.08;

/// Fewest strong lattice gradients for an edge search: fewer is a blank or
/// nearly blank frame.
const MIN_GRADIENTS: usize = 20;

/// Bins of the gradient-orientation histogram: 1° each.
const ORIENTATION_BINS: usize = 360;

/// The orientation histogram is smoothed over ±this many bins (±3°): the
/// gradients of one blurred, noisy edge scatter by a few degrees.
const ORIENTATION_SMOOTH_BINS: usize = 3;

/// The edge normal is refined as the mean direction of the gradients within
/// this angle of the histogram's peak (deg): the peak's own spread.
const REFINE_CONE_DEG: f64 = 8.0;

/// Gradients whose direction is within acos(0.97) ≈ 14° of the normal
/// count towards the edge offset: the refined normal is good to a degree
/// or two, a mark's end is 90° off.
const ALONG_NORMAL_COS: f64 = 0.97;

/// Bin width of the offset histogram (µm): about half a pixel.
const OFFSET_BIN_UM: f64 = 2.0;

/// The offset histogram is smoothed over ±this many bins (±4 µm): the
/// jittered lattice samples a blurred edge within a pixel or two of it.
const OFFSET_SMOOTH_BINS: usize = 2;

/// Samples within this distance of the offset peak (µm) are on the edge
/// and give its line: about two pixels, where the lattice meets a blurred
/// edge's gradient.
const ON_EDGE_UM: f64 = 8.0;

/// Fewest samples on the edge for their principal axis to replace the
/// gradients' mean direction.
const MIN_LINE_SAMPLES: usize = 5;

/// The samples on the edge must spread along their principal axis with this
/// many times the variance across it to count as a line (a 10:1 ratio of
/// extents): a blob of samples gives no direction.
const MIN_ELONGATION: f64 = 100.0;

/// The least contrast the measurement is made for (DN): the detection
/// threshold never exceeds [`GRADIENT_FRACTION`] of it.
const DESIGN_CONTRAST_DN: f64 = 40.0;

/// A lattice gradient is strong above this many times the σ of the
/// lattice's gradient components: noise passes once in 3000 samples
/// (a Rayleigh tail, e^(−8)).
const NOISE_SIGMAS: f64 = 4.0;

/// A lattice gradient votes at most this many times the detection
/// threshold: a blurred edge of the least contrast peaks at about three
/// times it, so a weak edge votes by its length while the sides and ends
/// of much darker marks no longer outvote it.
const VOTE_CAP: f64 = 3.0;

/// Directions tried as the edge's normal: the strongest peaks of the
/// signed orientation histogram (the two sides of very dark marks may take
/// two of them).
const MAX_DIRECTIONS: usize = 4;

/// Peaks of the orientation histogram closer than this (deg) are one
/// direction.
const PEAK_SEPARATION_DEG: usize = 20;

/// The sweeps of a candidate's normal: half-width and step (deg) and the
/// offset histogram's bin (µm). ±8° in steps of 1° on 8 µm bins (a line
/// 0.5° off spreads over ±17 µm across the view, about the smoothed
/// peak's window), then ±1° in steps of 0.25° on the 2 µm bins.
const SWEEPS: [(f64, f64, f64); 2] = [(8.0, 1.0, 8.0), (1.0, 0.25, OFFSET_BIN_UM)];

/// Refinement passes of a candidate line after the sweeps: offsets along
/// the normal, their peak, the line through the samples at the peak, its
/// normal for the next pass.
const REFINE_PASSES: usize = 2;

/// Least |steel − background| (DN) for a line to be the ruler's edge: half
/// the least contrast the measurement is made for (40 DN).
const MIN_EDGE_STEP_DN: f64 = 20.0;

/// Least fraction of the capped votes along its normal that the coarse
/// edge must carry: a real edge carries at least ~16 % (the rest: mark
/// ends), the best line in noise about 1 %.
pub const MIN_EDGE_CONCENTRATION: f64 = 0.05;

/// Least gradient weight of the coarse edge, as a fraction of what an edge
/// of its own contrast across the whole view would give: the same margin
/// as the concentration.
pub const MIN_EDGE_SUPPORT: f64 = 0.05;

/// A strong gradient of the lattice: position (µm), unit direction,
/// magnitude and capped vote (DN/µm).
struct Gradient {
    p: [f64; 2],
    g: [f64; 2],
    m: f64,
    w: f64,
}

/// A gradient along the edge normal: its offset `n·p` (µm), vote and
/// position (µm).
type Offset = (f64, f64, [f64; 2]);

/// What the search found: the edge (its normal into the ruler), the levels
/// along it and the marks on the profile inside the ruler.
pub struct Found {
    /// The coarse edge.
    pub edge: CoarseEdge,
    /// Steel, marks and background along it.
    pub levels: RulerLevels,
    /// The marks along it.
    pub marks: Vec<CoarseMark>,
}

/// Why no edge was accepted.
pub enum Missing {
    /// No line stood out from the gradients: the message says why.
    Edge(String),
    /// Straight boundaries, but none with marks on one side: the best line.
    Marks(CoarseEdge, String),
}

/// Finds the ruler: the first candidate line that is a straight boundary
/// with marks on one side only.
pub fn find(
    img: &Frame,
    camera: &Camera,
    ruler: &RulerSpec,
    lv: &Levels,
) -> Result<Found, Missing> {
    let contrast = lv.bright_dn - lv.dark_dn;
    let grads = lattice_gradients(img, camera, contrast);
    if grads.len() < MIN_GRADIENTS {
        return Err(Missing::Edge("no strong gradients".into()));
    }
    // The directions in the histogram's order, each swept and tried as
    // it comes: the first is the edge on almost every frame, and a line
    // that is not the edge (a mark's side, the line through equal marks'
    // ends) has no side with marks and the other without.
    let mut tried: Vec<CoarseEdge> = Vec::new();
    let mut boundary: Option<(CoarseEdge, String)> = None;
    let mut best_line: Option<(f64, CoarseEdge)> = None;
    for n in directions(&grads) {
        let Some(c) = candidate(&grads, n, camera) else {
            continue;
        };
        // The same line found from two directions is tried once.
        let same = |e: &CoarseEdge| {
            let f = &c.edge;
            e.normal[0] * f.normal[0] + e.normal[1] * f.normal[1] > ALONG_NORMAL_COS
                && (e.offset_um - f.offset_um).abs() < ON_EDGE_UM
        };
        if tried.iter().any(same) {
            continue;
        }
        tried.push(c.edge);
        let mut ce = c.edge;
        ce.support = c.support(contrast);
        if best_line.is_none_or(|b| c.score > b.0) {
            best_line = Some((c.score, ce));
        }
        if ce.concentration < MIN_EDGE_CONCENTRATION {
            continue;
        }
        match orient(img, camera, ruler, lv, &c) {
            Ok(found) => return Ok(found),
            Err(why) => {
                boundary.get_or_insert((ce, why));
            }
        }
    }
    match (boundary, best_line) {
        (Some((ce, why)), _) => Err(Missing::Marks(ce, why)),
        (None, Some((_, ce))) => Err(Missing::Edge(format!(
            "no straight boundary: the best line carries {:.1} % of the gradient along its normal",
            100.0 * ce.concentration,
        ))),
        (None, None) => Err(Missing::Edge("no line along the strong gradients".into())),
    }
}

/// The ruler's side of the candidate line `c`: the side whose profile
/// holds marks, the other holding none; the edge turned to point into it,
/// with the levels and marks found there, and its support for the step
/// between the steel and the background. Otherwise why not.
fn orient(
    img: &Frame,
    camera: &Camera,
    ruler: &RulerSpec,
    lv: &Levels,
    c: &Candidate,
) -> Result<Found, String> {
    let ce = &c.edge;
    let flipped = CoarseEdge {
        normal: [-ce.normal[0], -ce.normal[1]],
        offset_um: -ce.offset_um,
        ..*ce
    };
    let plus = EdgeProfile::inside(img, camera, ce);
    let minus = EdgeProfile::inside(img, camera, &flipped);
    let side = |edge: &CoarseEdge, inside: &EdgeProfile, beyond: &EdgeProfile| {
        let levels = ruler_levels(inside, beyond, lv);
        let marks = marks(ruler, inside, &levels);
        Found {
            edge: *edge,
            levels,
            marks,
        }
    };
    let a = side(ce, &plus, &minus);
    let b = side(&flipped, &minus, &plus);
    let found = match (a.marks.is_empty(), b.marks.is_empty()) {
        (false, true) => a,
        (true, false) => b,
        (true, true) => return Err("no dark bars of the mark width along the edge".into()),
        (false, false) => {
            return Err(format!(
                "dark bars of the mark width on both sides of the best line ({} and {}): no ruler edge",
                a.marks.len(),
                b.marks.len()
            ));
        }
    };
    let step = found.levels.edge_contrast();
    if step.abs() < MIN_EDGE_STEP_DN {
        return Err(format!(
            "the steel and the background beside the marks differ by {step:.0} DN, less than \
             {MIN_EDGE_STEP_DN:.0} DN: no edge"
        ));
    }
    let support = c.support(step);
    if support < MIN_EDGE_SUPPORT {
        return Err(format!(
            "the line beside the marks carries {:.0} % of the gradient an edge of {:.0} DN across \
             the view would: no straight boundary",
            100.0 * support,
            step.abs()
        ));
    }
    Ok(Found {
        edge: CoarseEdge {
            support,
            ..found.edge
        },
        ..found
    })
}

/// 3×3 Sobel gradients on a sparse lattice, those above the threshold,
/// with their capped votes. One sample per GRID × GRID cell at a hashed
/// offset within the cell (a jittered grid): a plain grid misses an edge
/// parallel to the pixel rows or columns that falls between its lines, and
/// any regular pattern misses lines along one of its own directions.
///
/// The threshold is the smaller of [`GRADIENT_FRACTION`] of the frame's
/// contrast and of the least contrast measured ([`DESIGN_CONTRAST_DN`]),
/// raised to [`NOISE_SIGMAS`] times the lattice's own noise: the frame's
/// contrast may be that of marks far darker than a faint edge.
fn lattice_gradients(img: &Frame, camera: &Camera, contrast: f64) -> Vec<Gradient> {
    let [pw, ph] = camera.pixel_um();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let raw = img.dn();
    // Sobel sums (8 × DN/px) at every lattice point.
    let mut sums: Vec<(usize, usize, f32, f32)> = Vec::new();
    for j in 0..h.saturating_sub(4) / GRID + 1 {
        for i in 0..w.saturating_sub(4) / GRID + 1 {
            let hash = (i as u32).wrapping_mul(0x9e37_79b1) ^ (j as u32).wrapping_mul(0x85eb_ca77);
            let hash = hash ^ (hash >> 15);
            let (u, v) = (
                2 + GRID * i + (hash as usize % GRID),
                2 + GRID * j + ((hash >> 8) as usize % GRID),
            );
            if u + 2 >= w || v + 2 >= h {
                continue;
            }
            // The 3×3 neighbourhood in one slice: one bounds check, and the
            // offsets below are provably inside it.
            let k = (v - 1) * w + u - 1;
            let Some(win) = raw.get(k..k + 2 * w + 3) else {
                continue;
            };
            let p = |o: usize| win[o];
            let (a0, a1, a2) = (p(0), p(1), p(2));
            let (b0, b2) = (p(w), p(w + 2));
            let (c0, c1, c2) = (p(2 * w), p(2 * w + 1), p(2 * w + 2));
            let ix = a2 + 2.0 * b2 + c2 - a0 - 2.0 * b0 - c0;
            let iy = c0 + 2.0 * c1 + c2 - a0 - 2.0 * a1 - a2;
            sums.push((u, v, ix, iy));
        }
    }
    let thr = (GRADIENT_FRACTION * contrast.min(DESIGN_CONTRAST_DN))
        .max(NOISE_SIGMAS * lattice_noise(&sums));
    let (sx, sy) = (1.0 / (8.0 * pw), 1.0 / (8.0 * ph));
    // The test |g|·pw > thr on squares, so that the flat ruler and
    // background (almost every sample) cost one branch and no root; thr2 is
    // positive so that a zero gradient never passes.
    let (kx, ky) = ((sx * pw).powi(2), (sy * pw).powi(2));
    let thr2 = (thr * thr).max(1e-9);
    let cap = VOTE_CAP * thr / pw;
    let mut grads = Vec::new();
    for (u, v, ix, iy) in sums {
        let (ix, iy) = (f64::from(ix), f64::from(iy));
        if ix * ix * kx + iy * iy * ky > thr2 {
            let (gx, gy) = (ix * sx, iy * sy);
            let m = (gx * gx + gy * gy).sqrt();
            grads.push(Gradient {
                p: [(u as f64 + 0.5) * pw, (v as f64 + 0.5) * ph],
                g: [gx / m, gy / m],
                m,
                w: m.min(cap),
            });
        }
    }
    grads
}

/// The σ of one component of the lattice's gradient in flat regions
/// (DN/px), from the median of the components' magnitudes (a Gaussian's
/// median |x| is 0.6745 σ): the features cover far less than half of
/// the lattice.
fn lattice_noise(sums: &[(usize, usize, f32, f32)]) -> f64 {
    let mut mags: Vec<f32> = sums.iter().flat_map(|s| [s.2.abs(), s.3.abs()]).collect();
    if mags.is_empty() {
        return 0.0;
    }
    let mid = mags.len() / 2;
    let median = *mags.select_nth_unstable_by(mid, f32::total_cmp).1;
    f64::from(median) / 8.0 / 0.6745
}

/// The directions tried as the edge normal: the peaks of the orientation
/// whose vote minus that of the opposite orientation is largest (mark
/// sides come in opposite pairs and cancel, the edge does not), strongest
/// first, each refined as the mean direction of the gradients near it.
fn directions(grads: &[Gradient]) -> Vec<[f64; 2]> {
    const BINS: usize = ORIENTATION_BINS;
    const H: usize = ORIENTATION_SMOOTH_BINS;
    let mut hist = vec![0.0; BINS];
    for Gradient { g, w, .. } in grads {
        let a = g[1].atan2(g[0]).to_degrees().rem_euclid(360.0);
        hist[(a as usize) % BINS] += w;
    }
    let smooth = |i: usize| -> f64 {
        (0..2 * H + 1)
            .map(|k| hist[(i + BINS + k - H) % BINS])
            .sum()
    };
    let signed: Vec<f64> = (0..BINS)
        .map(|i| smooth(i) - smooth((i + BINS / 2) % BINS))
        .collect();
    let mut order: Vec<usize> = (0..BINS).filter(|&i| signed[i] > 0.0).collect();
    order.sort_by(|&a, &b| signed[b].total_cmp(&signed[a]));
    let mut peaks: Vec<usize> = Vec::new();
    for i in order {
        let apart = |p: &usize| {
            let d = i.abs_diff(*p);
            d.min(BINS - d) >= PEAK_SEPARATION_DEG
        };
        if peaks.iter().all(apart) {
            peaks.push(i);
            if peaks.len() == MAX_DIRECTIONS {
                break;
            }
        }
    }
    let cone = REFINE_CONE_DEG.to_radians().cos();
    peaks
        .into_iter()
        .filter_map(|best| {
            let a0 = (best as f64 + 0.5).to_radians();
            let (c0, s0) = (a0.cos(), a0.sin());
            let (mut sx, mut sy) = (0.0, 0.0);
            for Gradient { g, w, .. } in grads {
                if g[0] * c0 + g[1] * s0 > cone {
                    sx += w * g[0];
                    sy += w * g[1];
                }
            }
            let norm = (sx * sx + sy * sy).sqrt();
            (norm > 0.0).then(|| [sx / norm, sy / norm])
        })
        .collect()
}

/// A candidate line and what it weighs.
#[derive(Clone, Copy)]
struct Candidate {
    /// The line, its support not yet known.
    edge: CoarseEdge,
    /// The capped votes at its offset.
    score: f64,
    /// The gradients' magnitudes there (DN/µm summed).
    weight: f64,
    /// What an edge of 1 DN along its length in view would give.
    weight_per_dn: f64,
}

impl Candidate {
    /// Its support for an edge of `contrast` (DN).
    fn support(&self, contrast: f64) -> f64 {
        let expected = contrast.abs() * self.weight_per_dn;
        if expected > 0.0 {
            self.weight / expected
        } else {
            0.0
        }
    }
}

/// The candidate line along the normal `n` after [`REFINE_PASSES`], its
/// concentration from the capped votes (a weak edge beside dark marks
/// carries little of the gradient magnitude, but much of the length).
fn candidate(grads: &[Gradient], n: [f64; 2], camera: &Camera) -> Option<Candidate> {
    // The normal to a degree or two: the angle whose offsets pile up most.
    let [coarse, fine] = SWEEPS;
    let (n, _) = sweep(grads, n, coarse)?;
    let (mut n, mut score) = sweep(grads, n, fine)?;
    let (mut offset_um, mut offs, mut hist) = (0.0, Vec::new(), Vec::new());
    for _ in 0..REFINE_PASSES {
        along_normal(grads, n, &mut offs);
        if offs.is_empty() {
            return None;
        }
        let (centre, peak) = offset_peak(&offs, OFFSET_BIN_UM, &mut hist);
        (n, offset_um) = principal_line(&offs, centre, n);
        score = peak;
    }
    // The window of the offset histogram's smoothed peak.
    let window = (OFFSET_SMOOTH_BINS as f64 + 0.5) * OFFSET_BIN_UM;
    let (mut weight, mut votes, mut all_votes) = (0.0, 0.0, 0.0);
    for gr in grads {
        if gr.g[0] * n[0] + gr.g[1] * n[1] > ALONG_NORMAL_COS {
            all_votes += gr.w;
            if (n[0] * gr.p[0] + n[1] * gr.p[1] - offset_um).abs() < window {
                weight += gr.m;
                votes += gr.w;
            }
        }
    }
    // A full-length step's gradient integrates to its contrast across the
    // edge, sampled once per GRID × GRID px.
    let [pw, ph] = camera.pixel_um();
    let [fw, fh] = camera.field_um();
    let length = edge_length_in_view(n, offset_um, fw, fh);
    Some(Candidate {
        edge: CoarseEdge {
            normal: n,
            offset_um,
            support: 0.0,
            concentration: votes / all_votes.max(f64::MIN_POSITIVE),
        },
        score,
        weight,
        weight_per_dn: length / ((GRID * GRID) as f64 * pw * ph),
    })
}

/// The normal within `half_deg` of `n`, in steps of `step_deg`, whose
/// offset histogram has the highest peak of capped votes, and that peak:
/// the mean gradient direction of a faint edge is a few degrees off (its
/// gradients' directions scatter by some 5° at 40 DN), and a line a few
/// degrees off spreads over tens of µm of offset across the view.
fn sweep(
    grads: &[Gradient],
    n: [f64; 2],
    (half_deg, step_deg, bin_um): (f64, f64, f64),
) -> Option<([f64; 2], f64)> {
    let a0 = n[1].atan2(n[0]);
    let steps = (half_deg / step_deg).round() as i32;
    let mut best: Option<([f64; 2], f64)> = None;
    // Gradients outside the widest cone are never along any swept normal.
    let reach = (half_deg.to_radians() + ALONG_NORMAL_COS.acos()).cos();
    let near: Vec<&Gradient> = grads
        .iter()
        .filter(|gr| gr.g[0] * n[0] + gr.g[1] * n[1] > reach)
        .collect();
    let (mut offs, mut hist) = (Vec::new(), Vec::new());
    for k in -steps..=steps {
        let a = a0 + (f64::from(k) * step_deg).to_radians();
        let m = [a.cos(), a.sin()];
        along_normal(near.iter().copied(), m, &mut offs);
        if offs.is_empty() {
            continue;
        }
        let (_, peak) = offset_peak(&offs, bin_um, &mut hist);
        if best.is_none_or(|b| peak > b.1) {
            best = Some((m, peak));
        }
    }
    best
}

/// The gradients along the normal `n`, with their offsets `n·p` and
/// votes, into `out` (a buffer kept between calls).
#[inline]
fn along_normal<'a>(
    grads: impl IntoIterator<Item = &'a Gradient>,
    n: [f64; 2],
    out: &mut Vec<Offset>,
) {
    out.clear();
    out.extend(
        grads
            .into_iter()
            .filter(|gr| gr.g[0] * n[0] + gr.g[1] * n[1] > ALONG_NORMAL_COS)
            .map(|gr| (n[0] * gr.p[0] + n[1] * gr.p[1], gr.w, gr.p)),
    );
}

/// The offset (µm) with the most gradient weight, and that weight: the
/// peak of a smoothed histogram of the offsets (non-empty) on bins of
/// `bin_um`, built in `hist` (a buffer kept between calls).
fn offset_peak(offs: &[Offset], bin_um: f64, hist: &mut Vec<f64>) -> (f64, f64) {
    const H: usize = OFFSET_SMOOTH_BINS;
    // (A perfectly sharp edge may give one offset only: hi = lo is fine.)
    let (lo, hi) = offs
        .iter()
        .fold((f64::MAX, f64::MIN), |a, o| (a.0.min(o.0), a.1.max(o.0)));
    let bins = ((hi - lo) / bin_um) as usize + 1;
    hist.clear();
    hist.resize(bins, 0.0);
    for (o, m, _) in offs {
        hist[(((o - lo) / bin_um) as usize).min(bins - 1)] += m;
    }
    // The sum over bins i − H ..= i + H, kept as the window slides.
    let mut sum: f64 = hist[..(H + 1).min(bins)].iter().sum();
    let (mut peak, mut peak_w) = (0, sum);
    for i in 1..bins {
        if i + H < bins {
            sum += hist[i + H];
        }
        if i > H {
            sum -= hist[i - H - 1];
        }
        if sum > peak_w {
            (peak, peak_w) = (i, sum);
        }
    }
    (lo + (peak as f64 + 0.5) * bin_um, peak_w)
}

/// The line through the samples on the edge (within [`ON_EDGE_UM`] of the
/// offset `centre`), weighted by gradient: unit normal (turned like `n`)
/// and offset (µm). Their positions span the view, so its direction is
/// good to a small fraction of a degree, where the mean gradient
/// orientation `n` is good to about one degree; `n` stays when the samples
/// do not spread along a line.
fn principal_line(offs: &[Offset], centre: f64, n: [f64; 2]) -> ([f64; 2], f64) {
    let on_edge: Vec<([f64; 2], f64)> = offs
        .iter()
        .filter(|(o, _, _)| (o - centre).abs() < ON_EDGE_UM)
        .map(|&(_, m, p)| (p, m))
        .collect();
    let sw: f64 = on_edge.iter().map(|e| e.1).sum();
    let mean = on_edge.iter().fold([0.0; 2], |a, (p, m)| {
        [a[0] + m * p[0] / sw, a[1] + m * p[1] / sw]
    });
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, m) in &on_edge {
        let (dx, dy) = (p[0] - mean[0], p[1] - mean[1]);
        sxx += m * dx * dx;
        sxy += m * dx * dy;
        syy += m * dy * dy;
    }
    // Principal axis of the scatter: the edge direction; its normal, turned
    // like the gradient, replaces n when the samples are spread along a line.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let spread_ok = {
        let (l1, l2) = (
            0.5 * (sxx + syy) + (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt(),
            0.5 * (sxx + syy) - (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt(),
        );
        on_edge.len() >= MIN_LINE_SAMPLES && l1 > MIN_ELONGATION * l2.max(0.0) && l1 > 0.0
    };
    let n = if spread_ok {
        let m = [-theta.sin(), theta.cos()];
        if m[0] * n[0] + m[1] * n[1] >= 0.0 {
            m
        } else {
            [-m[0], -m[1]]
        }
    } else {
        n
    };
    (n, n[0] * mean[0] + n[1] * mean[1])
}

/// Length of the line `n·p = o` inside the rectangle `[0, w] × [0, h]` (µm).
pub fn edge_length_in_view(n: [f64; 2], o: f64, w: f64, h: f64) -> f64 {
    let t = [-n[1], n[0]];
    let p0 = [o * n[0], o * n[1]];
    let (mut lo, mut hi) = (f64::MIN, f64::MAX);
    for (pc, tc, size) in [(p0[0], t[0], w), (p0[1], t[1], h)] {
        if tc.abs() < 1e-12 {
            if pc < 0.0 || pc > size {
                return 0.0;
            }
        } else {
            let (a, b) = ((0.0 - pc) / tc, (size - pc) / tc);
            lo = lo.max(a.min(b));
            hi = hi.min(a.max(b));
        }
    }
    (hi - lo).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn offset_peak_matches_the_smoothed_histogram_summed_bin_by_bin() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let normal = Normal::new(0.0, 40.0).unwrap();
        let offs: Vec<Offset> = (0..500)
            .map(|k| (normal.sample(&mut rng), 1.0 + (k % 7) as f64, [0.0; 2]))
            .collect();
        for bin in [2.0, 8.0] {
            let (centre, peak) = offset_peak(&offs, bin, &mut Vec::new());
            // The same histogram, each bin's window summed afresh.
            let lo = offs.iter().map(|o| o.0).fold(f64::MAX, f64::min);
            let hi = offs.iter().map(|o| o.0).fold(f64::MIN, f64::max);
            let bins = ((hi - lo) / bin) as usize + 1;
            let mut h = vec![0.0; bins];
            for o in &offs {
                h[(((o.0 - lo) / bin) as usize).min(bins - 1)] += o.1;
            }
            let best = (0..bins)
                .map(|i| {
                    let w: f64 = h[i.saturating_sub(OFFSET_SMOOTH_BINS)
                        ..(i + OFFSET_SMOOTH_BINS + 1).min(bins)]
                        .iter()
                        .sum();
                    (i, w)
                })
                .fold((0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
            approx::assert_abs_diff_eq!(peak, best.1, epsilon = 1e-9);
            approx::assert_abs_diff_eq!(centre, lo + (best.0 as f64 + 0.5) * bin, epsilon = 1e-12);
        }
    }

    #[test]
    fn lattice_noise_is_the_sobel_components_sigma() {
        // White noise of σ: a Sobel sum has variance 12σ², so each gradient
        // component (sum / 8) has σ·√12/8.
        let sigma_dn = 3.0;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let noise = Normal::new(0.0, sigma_dn).unwrap();
        let (w, h) = (600, 480);
        let img: Vec<f64> = (0..w * h).map(|_| 100.0 + noise.sample(&mut rng)).collect();
        let p = |u: usize, v: usize| img[v * w + u];
        let mut sums = Vec::new();
        for v in (1..h - 1).step_by(6) {
            for u in (1..w - 1).step_by(6) {
                let ix = p(u + 1, v - 1) + 2.0 * p(u + 1, v) + p(u + 1, v + 1)
                    - p(u - 1, v - 1)
                    - 2.0 * p(u - 1, v)
                    - p(u - 1, v + 1);
                let iy = p(u - 1, v + 1) + 2.0 * p(u, v + 1) + p(u + 1, v + 1)
                    - p(u - 1, v - 1)
                    - 2.0 * p(u, v - 1)
                    - p(u + 1, v - 1);
                sums.push((u, v, ix as f32, iy as f32));
            }
        }
        let expected = sigma_dn * 12f64.sqrt() / 8.0;
        // Some 5 300 components in the median (every third lattice point):
        // its relative σ is 1.6 %, so 6 % is 3.7σ.
        let got = lattice_noise(&sums);
        assert!((got / expected - 1.0).abs() < 0.06, "{got} vs {expected}");
    }
}
