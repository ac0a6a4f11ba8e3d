//! Coarse detection of the ruler edge and the graduation marks at any
//! angle: grey levels from the histogram, the edge normal from the
//! asymmetry of the gradient-orientation histogram, the edge offset from a
//! projection histogram, the marks from a profile along the edge.

use super::frame::Frame;
use crate::optics::{Camera, RulerSpec};

/// Grey levels of a frame.
#[derive(Clone, Copy, Debug)]
pub struct Levels {
    /// Median of the dark class (background and marks) (DN).
    pub dark_dn: f64,
    /// Median of the bright class (ruler) (DN).
    pub bright_dn: f64,
    /// Fraction of pixels at 255.
    pub saturated: f64,
    /// 1st and 99th percentiles (DN).
    pub p1_p99: [f64; 2],
}

/// The histogram is taken on every this-many-th row: over 100 000 pixels,
/// plenty for the statistics; whole rows, so that a pattern of alternating
/// columns is not mistaken for a blank frame.
const LEVEL_ROW_STEP: usize = 4;

/// Percentiles of the grey-level range ([`Levels::p1_p99`]): the spread
/// without the few hot or dead pixels and specks at the extremes.
const RANGE_PERCENTILES: [f64; 2] = [0.01, 0.99];

/// Otsu's two-class split of the histogram and the class medians, from
/// every fourth row (`LEVEL_ROW_STEP`).
pub fn levels(img: &Frame) -> Levels {
    // Four partial histograms: neighbouring pixels mostly share a bin, and
    // one histogram would make every increment wait for the previous one.
    let mut parts = [[0u64; 256]; 4];
    let w = img.width() as usize;
    // Bin b holds [b, b + 1) DN; full scale (255) has its own bin. The
    // cast saturates to 0..=255 (NaN to 0) and truncates: one instruction
    // pair instead of a clamp in floats.
    let bin = |v: f32| usize::from(v as u8);
    for row in img.dn().chunks(w.max(1)).step_by(LEVEL_ROW_STEP) {
        let mut quads = row.chunks_exact(4);
        for q in &mut quads {
            parts[0][bin(q[0])] += 1;
            parts[1][bin(q[1])] += 1;
            parts[2][bin(q[2])] += 1;
            parts[3][bin(q[3])] += 1;
        }
        for p in quads.remainder() {
            parts[0][bin(*p)] += 1;
        }
    }
    let mut hist = [0u64; 256];
    for (i, h) in hist.iter_mut().enumerate() {
        *h = parts.iter().map(|p| p[i]).sum();
    }
    let total: u64 = hist.iter().sum();
    let total_f = total.max(1) as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &h)| i as f64 * h as f64)
        .sum();
    let (mut w0, mut sum0, mut best, mut thr) = (0.0, 0.0, -1.0, 0usize);
    for (t, &h) in hist.iter().enumerate() {
        w0 += h as f64;
        sum0 += t as f64 * h as f64;
        let w1 = total_f - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1).powi(2);
        if between > best {
            best = between;
            thr = t;
        }
    }
    let percentile = |lo: usize, hi: usize, q: f64| -> f64 {
        let n: u64 = hist[lo..=hi].iter().sum();
        let target = (q * n as f64).ceil().max(1.0) as u64;
        let mut acc = 0;
        for (i, &h) in hist[lo..=hi].iter().enumerate() {
            acc += h;
            if acc >= target {
                return (lo + i) as f64;
            }
        }
        hi as f64
    };
    Levels {
        dark_dn: percentile(0, thr, 0.5),
        bright_dn: percentile((thr + 1).min(255), 255, 0.5),
        saturated: hist[255] as f64 / total_f,
        p1_p99: [
            percentile(0, 255, RANGE_PERCENTILES[0]),
            percentile(0, 255, RANGE_PERCENTILES[1]),
        ],
    }
}

/// Bilinear sample at image point (u, v) in px (pixel centres at +0.5);
/// `None` outside the image.
pub fn sample(img: &Frame, u: f64, v: f64) -> Option<f64> {
    let (x, y) = (u - 0.5, v - 0.5);
    if !(x >= 0.0 && y >= 0.0) {
        return None;
    }
    let (i, j) = (x as u32, y as u32);
    if i + 1 >= img.width() || j + 1 >= img.height() {
        return None;
    }
    let (fx, fy) = (x - i as f64, y - j as f64);
    let (w, raw) = (img.width(), img.dn());
    let p = |a: u32, b: u32| f64::from(raw[(b * w + a) as usize]);
    Some(
        (1.0 - fy) * ((1.0 - fx) * p(i, j) + fx * p(i + 1, j))
            + fy * ((1.0 - fx) * p(i, j + 1) + fx * p(i + 1, j + 1)),
    )
}

/// The coarse edge: unit normal towards the ruler and offset, in µm.
#[derive(Clone, Copy, Debug)]
pub struct CoarseEdge {
    /// Unit normal pointing into the ruler.
    pub normal: [f64; 2],
    /// `normal · p = offset_um` on the edge.
    pub offset_um: f64,
    /// Gradient weight supporting it, as a fraction of what an edge across
    /// the whole view would give.
    pub support: f64,
    /// Fraction of all gradient weight along the normal that lies on this
    /// edge (the rest: mark ends, dust; for noise almost all of it).
    pub concentration: f64,
}

impl CoarseEdge {
    /// Unit direction along the edge, the ruler on its +90° side.
    pub(crate) fn along(&self) -> [f64; 2] {
        [self.normal[1], -self.normal[0]]
    }

    /// The edge's point nearest the origin (µm).
    pub(crate) fn base(&self) -> [f64; 2] {
        [
            self.offset_um * self.normal[0],
            self.offset_um * self.normal[1],
        ]
    }
}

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

/// A strong gradient of the lattice: position (µm), unit direction and
/// magnitude (DN/µm).
struct Gradient {
    p: [f64; 2],
    g: [f64; 2],
    m: f64,
}

/// A gradient along the edge normal: its offset `n·p` (µm), magnitude and
/// position (µm).
type Offset = (f64, f64, [f64; 2]);

/// Finds the edge: the dominant gradient direction whose opposite is weak
/// (mark sides come in opposite pairs, the edge does not), then the offset
/// with the most gradient along it.
pub fn edge(img: &Frame, camera: &Camera, lv: &Levels) -> Option<CoarseEdge> {
    let contrast = lv.bright_dn - lv.dark_dn;
    let [pw, ph] = camera.pixel_um();
    let grads = lattice_gradients(img, camera, contrast);
    if grads.len() < MIN_GRADIENTS {
        return None;
    }
    let n = edge_normal(&grads)?;
    let offs = along_normal(&grads, n);
    if offs.is_empty() {
        return None;
    }
    let (centre, peak_w) = offset_peak(&offs);
    let (n, offset_um) = principal_line(&offs, centre, n);
    // What a full-length step would give: its gradient integrates to the
    // contrast across the edge, sampled once per GRID × GRID px.
    let [fw, fh] = camera.field_um();
    let length = edge_length_in_view(n, offset_um, fw, fh);
    let expected = contrast * length / ((GRID * GRID) as f64 * pw * ph);
    Some(CoarseEdge {
        normal: n,
        offset_um,
        support: if expected > 0.0 {
            peak_w / expected
        } else {
            0.0
        },
        concentration: peak_w / offs.iter().map(|o| o.1).sum::<f64>().max(f64::MIN_POSITIVE),
    })
}

/// 3×3 Sobel gradients on a sparse lattice, those above the
/// threshold. One sample per GRID × GRID cell at a hashed offset within the
/// cell (a jittered grid): a plain grid misses an edge parallel to the
/// pixel rows or columns that falls between its lines, and any regular
/// pattern misses lines along one of its own directions.
fn lattice_gradients(img: &Frame, camera: &Camera, contrast: f64) -> Vec<Gradient> {
    let [pw, ph] = camera.pixel_um();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let raw = img.dn();
    let mut grads = Vec::new();
    let thr = GRADIENT_FRACTION * contrast;
    let (sx, sy) = (1.0 / (8.0 * pw), 1.0 / (8.0 * ph));
    // The test |g|·pw > thr on squares, so that the flat ruler and
    // background (almost every sample) cost one branch and no root; thr2 is
    // positive so that a zero gradient never passes.
    let (kx, ky) = ((sx * pw).powi(2), (sy * pw).powi(2));
    let thr2 = (thr * thr).max(1e-9);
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
            let (ix, iy) = (f64::from(ix), f64::from(iy));
            let m2 = ix * ix * kx + iy * iy * ky;
            if m2 > thr2 {
                let (gx, gy) = (ix * sx, iy * sy);
                let m2 = gx * gx + gy * gy;
                let m = m2.sqrt();
                grads.push(Gradient {
                    p: [(u as f64 + 0.5) * pw, (v as f64 + 0.5) * ph],
                    g: [gx / m, gy / m],
                    m,
                });
            }
        }
    }
    grads
}

/// The edge normal: the orientation whose gradient weight minus that of
/// the opposite orientation is largest, refined as the mean direction of
/// the gradients near it.
fn edge_normal(grads: &[Gradient]) -> Option<[f64; 2]> {
    const BINS: usize = ORIENTATION_BINS;
    const H: usize = ORIENTATION_SMOOTH_BINS;
    let mut hist = vec![0.0; BINS];
    for Gradient { g, m, .. } in grads {
        let a = g[1].atan2(g[0]).to_degrees().rem_euclid(360.0);
        hist[(a as usize) % BINS] += m;
    }
    let smooth = |i: usize| -> f64 {
        (0..2 * H + 1)
            .map(|k| hist[(i + BINS + k - H) % BINS])
            .sum()
    };
    let (best, _) = (0..BINS)
        .map(|i| (i, smooth(i) - smooth((i + BINS / 2) % BINS)))
        .fold((0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
    let a0 = (best as f64 + 0.5).to_radians();
    let (c0, s0) = (a0.cos(), a0.sin());
    let cone = REFINE_CONE_DEG.to_radians().cos();
    let (mut sx, mut sy) = (0.0, 0.0);
    for Gradient { g, m, .. } in grads {
        if g[0] * c0 + g[1] * s0 > cone {
            sx += m * g[0];
            sy += m * g[1];
        }
    }
    let norm = (sx * sx + sy * sy).sqrt();
    if norm == 0.0 {
        return None;
    }
    Some([sx / norm, sy / norm])
}

/// The gradients along the normal `n`, with their offsets `n·p`.
fn along_normal(grads: &[Gradient], n: [f64; 2]) -> Vec<Offset> {
    grads
        .iter()
        .filter(|gr| gr.g[0] * n[0] + gr.g[1] * n[1] > ALONG_NORMAL_COS)
        .map(|gr| (n[0] * gr.p[0] + n[1] * gr.p[1], gr.m, gr.p))
        .collect()
}

/// The offset (µm) with the most gradient weight, and that weight: the
/// peak of a smoothed histogram of the offsets (non-empty).
fn offset_peak(offs: &[Offset]) -> (f64, f64) {
    const H: usize = OFFSET_SMOOTH_BINS;
    // (A perfectly sharp edge may give one offset only: hi = lo is fine.)
    let (lo, hi) = offs
        .iter()
        .fold((f64::MAX, f64::MIN), |a, o| (a.0.min(o.0), a.1.max(o.0)));
    let bins = ((hi - lo) / OFFSET_BIN_UM) as usize + 1;
    let mut oh = vec![0.0; bins];
    for (o, m, _) in offs {
        oh[(((o - lo) / OFFSET_BIN_UM) as usize).min(bins - 1)] += m;
    }
    let sm = |i: usize| -> f64 {
        (i.saturating_sub(H)..(i + H + 1).min(bins))
            .map(|k| oh[k])
            .sum()
    };
    let (peak, peak_w) = (0..bins)
        .map(|i| (i, sm(i)))
        .fold((0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
    (lo + (peak as f64 + 0.5) * OFFSET_BIN_UM, peak_w)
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

/// A coarse mark: along-edge coordinate of its centre and its width (µm).
#[derive(Clone, Copy, Debug)]
pub struct CoarseMark {
    /// `t·p` of the mark centre on the edge (µm).
    pub s_um: f64,
    /// Width found (µm).
    pub width_um: f64,
}

/// Depths into the ruler (µm) between which the profile along the edge is
/// averaged: clear of the edge's blur, and inside every mark (each at least
/// 0.5 mm long).
const PROFILE_DEPTHS_UM: [f64; 2] = [150.0, 400.0];

/// Depths averaged, evenly spaced over [`PROFILE_DEPTHS_UM`]: dust on one
/// of them does not make a mark.
const PROFILE_DEPTH_COUNT: usize = 4;

/// A profile sample needs at least this many of its depths inside the
/// image, or it is unknown (and no mark run may end on it).
const MIN_PROFILE_DEPTHS: usize = 2;

/// A dark run is a mark when its width is within this range of the nominal
/// mark width (fractions): wide enough for a slanted, blurred mark cut at
/// mid-level, narrow enough to reject specks of dust and dark stretches
/// several marks wide.
const MARK_WIDTH_RANGE: [f64; 2] = [0.4, 2.5];

/// Depths beyond the edge (µm, on the background) between which the
/// background's profile is averaged: the mirror of [`PROFILE_DEPTHS_UM`],
/// clear of the edge's blur.
const BACKGROUND_DEPTHS_UM: [f64; 2] = [-150.0, -400.0];

/// The mark level is this quantile of the profile inside the ruler: the
/// marks cover about a tenth of it (0.1 mm in every 1 mm), their flat dark
/// cores more than 2 % even when only two are in view.
const MARK_LEVEL_QUANTILE: f64 = 0.02;

/// Least steel-minus-mark contrast (DN) for dark runs to be looked for:
/// half the least contrast the measurement is made for (40 DN), ten times
/// the read noise; below it the "marks" are the profile's noise and the
/// illumination's trend.
const MIN_MARK_CONTRAST_DN: f64 = 20.0;

/// A profile along the coarse edge at a few depths: sample `i` lies
/// `s0_um + i·step_um` along the edge; `None` where too few of its depths
/// are inside the image.
pub struct EdgeProfile {
    /// Along-edge coordinate `t·p` of the first sample (µm).
    pub s0_um: f64,
    /// Spacing of the samples (µm).
    pub step_um: f64,
    /// Mean over the depths (DN).
    pub values: Vec<Option<f64>>,
}

impl EdgeProfile {
    /// The profile along the edge `e`, each sample the mean of the image at
    /// [`PROFILE_DEPTH_COUNT`] depths evenly spread over `depths_um`
    /// (µm along the normal into the ruler; negative: beyond the edge).
    pub fn along(img: &Frame, camera: &Camera, e: &CoarseEdge, depths_um: [f64; 2]) -> Self {
        let (n, t) = (e.normal, e.along());
        let [pw, ph] = camera.pixel_um();
        let [fw, fh] = camera.field_um();
        let step = pw.min(ph);
        let diag = (fw * fw + fh * fh).sqrt();
        let base = e.base();
        let s_centre = t[0] * fw / 2.0 + t[1] * fh / 2.0;
        let count = (2.0 * diag / step) as usize;
        let [near, far] = depths_um;
        let depths: Vec<f64> = (0..PROFILE_DEPTH_COUNT)
            .map(|k| near + (far - near) / (PROFILE_DEPTH_COUNT - 1) as f64 * k as f64)
            .collect();
        let s0 = s_centre - diag;
        let values = (0..count)
            .map(|i| {
                let s = s0 + i as f64 * step;
                let (mut sum, mut k) = (0.0, 0);
                for d in &depths {
                    let x = base[0] + s * t[0] + d * n[0];
                    let y = base[1] + s * t[1] + d * n[1];
                    if let Some(val) = sample(img, x / pw, y / ph) {
                        sum += val;
                        k += 1;
                    }
                }
                (k >= MIN_PROFILE_DEPTHS).then(|| sum / k as f64)
            })
            .collect();
        EdgeProfile {
            s0_um: s0,
            step_um: step,
            values,
        }
    }

    /// The profile inside the ruler, at depths 0.15–0.40 mm
    /// ([`PROFILE_DEPTHS_UM`]): across every mark, clear of the edge.
    pub fn inside(img: &Frame, camera: &Camera, e: &CoarseEdge) -> Self {
        Self::along(img, camera, e, PROFILE_DEPTHS_UM)
    }

    /// The `q`-quantiles of the known samples (the sample of rank
    /// ⌊q·n⌋), collected once and selected, not sorted; `None` without
    /// any sample.
    fn quantiles<const N: usize>(&self, qs: [f64; N]) -> Option<[f64; N]> {
        let mut v: Vec<f64> = self.values.iter().flatten().copied().collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        Some(qs.map(|q| {
            let i = ((q * n as f64) as usize).min(n - 1);
            *v.select_nth_unstable_by(i, f64::total_cmp).1
        }))
    }
}

/// Grey levels measured along the ruler itself, not over the frame: the
/// marks may be darker than the background beside the ruler, as dark, or
/// brighter.
#[derive(Clone, Copy, Debug)]
pub struct RulerLevels {
    /// The steel: the median of the profile inside the ruler (DN).
    pub steel_dn: f64,
    /// The marks' dark cores: a low quantile of that profile (DN).
    pub mark_dn: f64,
    /// The background beside the ruler: the median of the profile beyond
    /// the edge, or the frame's dark level when none of it is in view (DN).
    pub background_dn: f64,
}

impl RulerLevels {
    /// Steel minus mark (DN): the marks' contrast.
    pub fn mark_contrast(&self) -> f64 {
        self.steel_dn - self.mark_dn
    }

    /// Steel minus background (DN): the edge's contrast.
    pub fn edge_contrast(&self) -> f64 {
        self.steel_dn - self.background_dn
    }

    /// Half-way between the marks and the steel (DN): where a mark's dark
    /// run begins and ends.
    pub fn mark_mid(&self) -> f64 {
        0.5 * (self.steel_dn + self.mark_dn)
    }
}

/// The levels along the ruler from the profile `inside` it (the steel and
/// the marks) and the profile beyond the edge (the background); the frame's
/// levels `lv` where a profile has no sample.
pub fn ruler_levels(
    img: &Frame,
    camera: &Camera,
    e: &CoarseEdge,
    inside: &EdgeProfile,
    lv: &Levels,
) -> RulerLevels {
    let beyond = EdgeProfile::along(img, camera, e, BACKGROUND_DEPTHS_UM);
    let [steel_dn, mark_dn] = inside
        .quantiles([0.5, MARK_LEVEL_QUANTILE])
        .unwrap_or([lv.bright_dn, lv.dark_dn]);
    RulerLevels {
        steel_dn,
        mark_dn,
        background_dn: beyond.quantiles([0.5]).map_or(lv.dark_dn, |[b]| b),
    }
}

/// Finds the marks on the profile along the edge inside the ruler (at depths
/// 0.15–0.40 mm, `PROFILE_DEPTHS_UM`): dark runs of about the mark width
/// below the mid-level between the steel and the marks; none when the
/// marks' contrast is below [`MIN_MARK_CONTRAST_DN`].
pub fn marks(ruler: &RulerSpec, profile: &EdgeProfile, rl: &RulerLevels) -> Vec<CoarseMark> {
    if rl.mark_contrast() < MIN_MARK_CONTRAST_DN {
        return Vec::new();
    }
    let mid = rl.mark_mid();
    let (s0, step, prof) = (profile.s0_um, profile.step_um, &profile.values);
    let width = ruler.mark_width_mm * 1000.0;
    let mut out = Vec::new();
    let mut i = 0;
    while i < prof.len() {
        // A dark run bounded by bright samples on both sides.
        if matches!(prof[i], Some(v) if v < mid)
            && i > 0
            && matches!(prof[i - 1], Some(v) if v >= mid)
        {
            let start = i;
            while i < prof.len() && matches!(prof[i], Some(v) if v < mid) {
                i += 1;
            }
            if i < prof.len() && prof[i].is_some() {
                let wd = (i - start) as f64 * step;
                let [narrow, wide] = MARK_WIDTH_RANGE;
                if wd > narrow * width && wd < wide * width {
                    out.push(CoarseMark {
                        s_um: s0 + (start as f64 + i as f64 - 1.0) * 0.5 * step,
                        width_um: wd,
                    });
                }
            }
        } else {
            i += 1;
        }
    }
    out
}
