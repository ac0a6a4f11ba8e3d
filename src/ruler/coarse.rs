//! Coarse detection at any angle: grey levels from the histogram, the
//! profile along a candidate edge, the levels along the ruler and the
//! graduation marks on that profile. The candidate edges themselves come
//! from [`super::search`].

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
    let (w, h) = (img.width() as usize, img.height() as usize);
    // Compared in floats: a coordinate far outside (a camera of absurd
    // pixel size) must not wrap when cast (NaN fails every test too).
    if !(x >= 0.0 && y >= 0.0 && x < w as f64 - 1.0 && y < h as f64 - 1.0) {
        return None;
    }
    let (i, j) = (x as usize, y as usize);
    let (fx, fy) = (x - i as f64, y - j as f64);
    // The 2 × 2 neighbourhood in one slice: one bounds check.
    let k = j * w + i;
    let q = img.dn().get(k..k + w + 2)?;
    let p = |o: usize| f64::from(q[o]);
    Some((1.0 - fy) * ((1.0 - fx) * p(0) + fx * p(1)) + fy * ((1.0 - fx) * p(w) + fx * p(w + 1)))
}

/// The coarse edge: unit normal towards the ruler and offset, in µm. The
/// ruler lies on the normal's side whether it is brighter than the
/// background beside it or darker.
#[derive(Clone, Copy, Debug)]
pub struct CoarseEdge {
    /// Unit normal pointing into the ruler (a candidate line's normal points
    /// up its gradient until the search orients it).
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
#[derive(Debug)]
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
/// the marks) and the profile `beyond` the edge, at the same depths on the
/// other side (the background); the frame's levels `lv` where a profile
/// has no sample.
pub fn ruler_levels(inside: &EdgeProfile, beyond: &EdgeProfile, lv: &Levels) -> RulerLevels {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_far_outside_or_nan_is_none_and_inside_is_bilinear() {
        let img = image::GrayImage::from_fn(20, 10, |x, y| image::Luma([(10 * x + y) as u8]));
        let f = Frame::from_gray8(&img);
        // Before: 4.3e9 px cast to u32 saturated, `i + 1` wrapped to 0 and
        // the index ran out of bounds (a panic).
        for (u, v) in [
            (4.3e9, 5.0),
            (5.0, 4.3e9),
            (1e300, 1e300),
            (f64::NAN, 5.0),
            (-1e300, 5.0),
            (19.6, 5.0),
        ] {
            assert!(sample(&f, u, v).is_none(), "({u}, {v})");
        }
        // Pixel centres at +0.5: half-way between (3, 4) and (4, 4) and a
        // quarter of the way to row 5: 10·3.5 + 4.25.
        let got = sample(&f, 4.0, 4.75).unwrap();
        approx::assert_abs_diff_eq!(got, 39.25, epsilon = 1e-12);
    }
}
