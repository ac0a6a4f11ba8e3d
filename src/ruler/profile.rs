//! Sub-pixel models of one scan line: an edge (blurred step) and a bar (a
//! dark graduation mark), fitted by Gauss–Newton to the pixel values.
//!
//! Both models are symmetric about their position (the edge odd, the bar
//! even), so a blur that differs from the model's — the pixel box, a defocus
//! disk — leaves the position unbiased up to the sampling phase; that is why
//! the position comes from a model of both sides rather than a threshold.
//! The blur and the bar's half-width are nuisance parameters, estimated per
//! feature and then held fixed on every scan line, which leaves three
//! unknowns (level, contrast, position) per line.

use crate::stats::median;
use std::sync::OnceLock;

use nalgebra::{SMatrix, SVector};

/// A per-line fit stops after a position step smaller than this (px).
const STOP_PX: f64 = 5e-3;

/// The Φ table covers ±this many σ: beyond, Φ is 0 or 1 to within 1e-15.
const TABLE_HALF_RANGE: f64 = 8.0;

/// Table nodes per σ: linear interpolation is then good to 2e-6 in Φ.
const TABLE_STEPS_PER_UNIT: f64 = 128.0;

/// Fewest samples a scan line's fit accepts: more than the unknowns of any
/// fit (five in the shape fit), so that the residuals have a spread.
pub(crate) const MIN_SAMPLES: usize = 6;

/// Gauss–Newton steps before a per-line fit gives up: from a coarse
/// position it converges in about five, warm-started in two or three.
const MAX_ITERATIONS: usize = 12;

/// A Gauss–Newton step moves the position by at most this (px): a wild
/// step on a nearly flat stretch cannot jump off the feature.
const MAX_STEP_PX: f64 = 2.0;

/// Without a neighbour's levels, they are first guessed from the window's
/// outer 1/END_PARTS on each side, which lie on the flat levels.
const END_PARTS: usize = 4;

/// A shape estimate is the median of at least this many lines' shape fits.
const MIN_SHAPE_FITS: usize = 3;

/// Starting Levenberg–Marquardt damping of the shape fit: nearly
/// Gauss–Newton, since the held fit before it put the position close.
const LM_LAMBDA_START: f64 = 1e-3;

/// The damping falls by this factor after an accepted step: back towards
/// Gauss–Newton's fast convergence.
const LM_LAMBDA_DOWN: f64 = 0.3;

/// The damping rises by this factor after a rejected step: a few
/// rejections reach short gradient-descent steps.
const LM_LAMBDA_UP: f64 = 10.0;

/// Floor of the damping: a later rejection can still raise it to matter
/// within a few steps.
const LM_LAMBDA_MIN: f64 = 1e-9;

/// Past this damping the steps no longer lower the cost: the fit failed.
const LM_LAMBDA_MAX: f64 = 1e6;

/// Levenberg–Marquardt steps of a shape fit before it gives up.
const LM_MAX_ITERATIONS: usize = 30;

/// The shape fit has converged after a position step below this (px) and
/// a blur step below this fraction of the blur: the shape is then good to
/// about 1e-5 (unit test below), and it only tunes the model.
const LM_STOP: f64 = 1e-3;

/// Floor of the blur σ during the shape fit (px): keeps 1/s finite for a
/// sharp edge (the pixel box alone is σ ≈ 0.29 px).
const MIN_BLUR_PX: f64 = 0.05;

/// Floor of the bar half-width during the shape fit (px): a bar narrower
/// than a pixel is no graduation mark.
const MIN_HALF_WIDTH_PX: f64 = 0.5;

fn erfc_precise(x: f64) -> f64 {
    // Complementary error function with relative error < 1.2e-7 (Chebyshev
    // fit, Numerical Recipes §6.2); only used to fill the table.
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// `(Φ(xᵢ), Φ(xᵢ₊₁) − Φ(xᵢ))` at the nodes xᵢ of a symmetric grid: one
/// load gives the segment's value and slope.
fn table() -> &'static [[f64; 2]] {
    static TABLE: OnceLock<Vec<[f64; 2]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = (2.0 * TABLE_HALF_RANGE * TABLE_STEPS_PER_UNIT) as usize + 1;
        let cdf: Vec<f64> = (0..n)
            .map(|i| {
                let x = -TABLE_HALF_RANGE + i as f64 / TABLE_STEPS_PER_UNIT;
                0.5 * erfc_precise(-x / std::f64::consts::SQRT_2)
            })
            .collect();
        (0..n)
            .map(|i| [cdf[i], cdf.get(i + 1).map_or(0.0, |next| next - cdf[i])])
            .collect()
    })
}

/// Standard normal CDF Φ(x) by linear interpolation of a table with 1/128
/// spacing (error below 2e-6), and its exact derivative — the slope of the
/// segment, within 2e-3 of the density φ. Value and derivative must agree
/// exactly, or Gauss–Newton would settle where the model's true gradient is
/// not zero. The nodes are symmetric about 0, so the interpolant is exactly
/// as symmetric as Φ and the symmetric models keep their positions unbiased.
#[inline(always)]
pub fn normal_cdf_pdf(x: f64) -> (f64, f64) {
    lookup(table(), x)
}

/// [`normal_cdf_pdf`] on a table already at hand (the hot loops fetch it
/// once per fit, not once per sample).
#[inline(always)]
fn lookup(t: &[[f64; 2]], x: f64) -> (f64, f64) {
    if x <= -TABLE_HALF_RANGE {
        return (0.0, 0.0);
    }
    if x >= TABLE_HALF_RANGE {
        return (1.0, 0.0);
    }
    let pos = (x + TABLE_HALF_RANGE) * TABLE_STEPS_PER_UNIT;
    let i = (pos as usize).min(t.len() - 2);
    let [v, d] = t[i];
    (v + (pos - i as f64) * d, d * TABLE_STEPS_PER_UNIT)
}

/// The samples of one scan line: positions of the pixel centres along the
/// scan axis (px) and their values (DN).
#[derive(Clone, Debug, Default)]
pub struct ScanLine {
    /// Pixel-centre positions (px).
    pub x: Vec<f64>,
    /// Values (DN).
    pub y: Vec<f64>,
    /// Per sample: from an odd image row, the second field of an
    /// interlaced frame. Empty for samples at their pixels' centres
    /// (x = j + ½ of row j), whose row is ⌊x⌋.
    pub odd: Vec<bool>,
}

/// A fitted position on one scan line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanFit {
    /// Position along the scan axis (px).
    pub position_px: f64,
    /// Its standard deviation from the fit (px).
    pub sigma_px: f64,
    /// Fitted contrast (DN): ruler minus dark level.
    pub contrast_dn: f64,
    /// Fitted level (DN): the dark side for an edge, the ruler for a bar.
    pub level_dn: f64,
    /// RMS of the residuals (DN).
    pub residual_rms_dn: f64,
    /// Fitted (or held) illumination trend g (per px along the scan).
    pub trend_per_px: f64,
}

/// Which model. Both are multiplied by a linear illumination trend
/// `1 + g·(x − c)`, fitted with the other unknowns: for the bar it matters,
/// since the trend is odd about the bar centre like the position itself,
/// and an illumination gradient would otherwise pull the centre towards the
/// brighter side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    /// `a + b·Φ((x − c)/s)`: rises from `a` to `a + b` through c.
    Edge {
        /// Blur along the scan axis (px).
        s: f64,
    },
    /// `a − b·[Φ((x − c + h)/s) − Φ((x − c − h)/s)]`: a dark bar of
    /// half-width h centred at c.
    Bar {
        /// Blur along the scan axis (px).
        s: f64,
        /// Half-width along the scan axis (px).
        h: f64,
    },
}

impl Model {
    /// Value and gradient with respect to (a, b, c, g) at x. The profile is
    /// multiplied by `1 + g·(x − c)`: an illumination gradient along the
    /// scan, which scales the reflectance (levels and contrast alike).
    #[cfg(test)]
    fn eval(&self, x: f64, a: f64, b: f64, c: f64, g: f64) -> (f64, [f64; 4]) {
        Prepared::new(*self).eval(x - c, a, b, g)
    }
}

/// A model ready for the hot loops: 1/s precomputed, the Φ table at hand.
struct Prepared {
    tab: &'static [[f64; 2]],
    inv_s: f64,
    h: f64,
    bar: bool,
}

impl Prepared {
    fn new(model: Model) -> Self {
        let (s, h, bar) = match model {
            Model::Edge { s } => (s, 0.0, false),
            Model::Bar { s, h } => (s, h, true),
        };
        Prepared {
            tab: table(),
            inv_s: 1.0 / s,
            h,
            bar,
        }
    }

    /// The unit profile u at t = x − c and its derivative with respect to
    /// c: the model is `a + b·u` (edge u = Φ(t/s); bar
    /// u = −[Φ((t + h)/s) − Φ((t − h)/s)]).
    #[inline(always)]
    fn unit(&self, t: f64) -> (f64, f64) {
        if self.bar {
            let (c1, p1) = lookup(self.tab, (t + self.h) * self.inv_s);
            let (c2, p2) = lookup(self.tab, (t - self.h) * self.inv_s);
            (c2 - c1, (p1 - p2) * self.inv_s)
        } else {
            let (cdf, pdf) = lookup(self.tab, t * self.inv_s);
            (cdf, -pdf * self.inv_s)
        }
    }

    /// Value and gradient with respect to (a, b, c, g) at t = x − c, with
    /// the illumination trend.
    #[inline(always)]
    fn eval(&self, t: f64, a: f64, b: f64, g: f64) -> (f64, [f64; 4]) {
        let (u, du) = self.unit(t);
        let base = a + b * u;
        let light = 1.0 + g * t;
        (
            base * light,
            [light, u * light, b * du * light - base * g, base * t],
        )
    }
}

/// Fits (a, b, c) of `model` to `line`, and the illumination trend g when
/// `with_trend` (otherwise g = 0), starting at position `c0` (and at level and contrast
/// `start`, when known from a neighbouring line). Returns `None` when the
/// fit does not converge or the data do not look like the model (contrast
/// of the wrong sign, position outside the data).
pub fn fit(
    line: &ScanLine,
    model: Model,
    c0: f64,
    start: Option<(f64, f64)>,
    with_trend: bool,
) -> Option<ScanFit> {
    let n = line.x.len();
    if n < MIN_SAMPLES {
        return None;
    }
    let (mut a, mut b) = match start {
        Some(ab) => ab,
        None => {
            // Levels from the ends of the window.
            let q = (n / END_PARTS).max(1);
            let lo: f64 = line.y[..q].iter().sum::<f64>() / q as f64;
            let hi: f64 = line.y[n - q..].iter().sum::<f64>() / q as f64;
            match model {
                Model::Edge { .. } => (lo, hi - lo),
                Model::Bar { .. } => {
                    let ruler = 0.5 * (lo + hi);
                    let dark = line.y.iter().copied().fold(f64::MAX, f64::min);
                    (ruler, ruler - dark)
                }
            }
        }
    };
    let pm = Prepared::new(model);
    if !with_trend {
        return fit_held(line, &pm, a, b, c0);
    }
    let mut c = c0;
    let mut g = 0.0;
    let (xmin, xmax) = (line.x[0], line.x[n - 1]);
    let mut converged = false;
    let mut jtj = SMatrix::<f64, 4, 4>::zeros();
    let mut ss = 0.0;
    for _ in 0..MAX_ITERATIONS {
        // Normal equations of the four unknowns, upper triangle accumulated
        // by hand (the hot loop of the whole measurement).
        let mut m = [0.0; 10];
        let mut v = [0.0; 4];
        ss = 0.0;
        for (&x, &y) in line.x.iter().zip(&line.y) {
            let (f, d) = pm.eval(x - c, a, b, g);
            let r = y - f;
            ss += r * r;
            m[0] += d[0] * d[0];
            m[1] += d[0] * d[1];
            m[2] += d[0] * d[2];
            m[3] += d[0] * d[3];
            m[4] += d[1] * d[1];
            m[5] += d[1] * d[2];
            m[6] += d[1] * d[3];
            m[7] += d[2] * d[2];
            m[8] += d[2] * d[3];
            m[9] += d[3] * d[3];
            v[0] += d[0] * r;
            v[1] += d[1] * r;
            v[2] += d[2] * r;
            v[3] += d[3] * r;
        }
        jtj = SMatrix::<f64, 4, 4>::new(
            m[0], m[1], m[2], m[3], m[1], m[4], m[5], m[6], m[2], m[5], m[7], m[8], m[3], m[6],
            m[8], m[9],
        );
        let step = jtj.cholesky()?.solve(&SVector::<f64, 4>::from(v));
        a += step[0];
        b += step[1];
        g += step[3];
        if advance(&mut c, step[2], xmin, xmax)? {
            converged = true;
            break;
        }
    }
    let cov_cc = jtj.try_inverse()?[(2, 2)];
    finish(converged, [a, b, c, g], ss, n, 4, cov_cc)
}

/// Moves the position by the Gauss–Newton step `dc` (clamped to
/// ±[`MAX_STEP_PX`]): `None` when it leaves the data, `Some(true)` when the
/// fit has converged.
/// Gauss–Newton converges quadratically here: after a step below STOP_PX
/// the remaining error is of order STOP_PX² (≈1e-5 px), far below the
/// noise and the 0.003 px bias budget.
#[inline]
fn advance(c: &mut f64, dc: f64, xmin: f64, xmax: f64) -> Option<bool> {
    *c += dc.clamp(-MAX_STEP_PX, MAX_STEP_PX);
    if !(c.is_finite() && *c > xmin && *c < xmax) {
        return None;
    }
    Some(dc.abs() < STOP_PX)
}

/// The result of a converged fit of `unknowns` parameters with (a, b, c, g)
/// = `p`, residual sum of squares `ss` over `n` samples and (JᵀJ)⁻¹ at the
/// position `cov_cc`.
fn finish(
    converged: bool,
    p: [f64; 4],
    ss: f64,
    n: usize,
    unknowns: usize,
    cov_cc: f64,
) -> Option<ScanFit> {
    let [a, b, c, g] = p;
    if !converged || b <= 0.0 {
        return None;
    }
    let var = ss / (n - unknowns) as f64;
    Some(ScanFit {
        position_px: c,
        sigma_px: (var * cov_cc).max(0.0).sqrt(),
        contrast_dn: b,
        level_dn: a,
        residual_rms_dn: (ss / n as f64).sqrt(),
        trend_per_px: g,
    })
}

/// [`fit`] without the illumination trend: three unknowns (a, b, c),
/// the 3×3 normal equations solved in closed form. This is the edge's fit
/// on every scan line, the hottest loop of the measurement.
fn fit_held(line: &ScanLine, pm: &Prepared, a0: f64, b0: f64, c0: f64) -> Option<ScanFit> {
    let n = line.x.len();
    let (mut a, mut b, mut c) = (a0, b0, c0);
    let (xmin, xmax) = (line.x[0], line.x[n - 1]);
    let mut m = [0.0; 6];
    let mut ss = 0.0;
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        // d(model)/d(a, b, c) = (1, u, b·u'): the sums of 1 and of r need
        // no per-sample product.
        m = [n as f64, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut v = [0.0; 3];
        ss = 0.0;
        for (&x, &y) in line.x.iter().zip(&line.y) {
            let (u, du) = pm.unit(x - c);
            let dc = b * du;
            let r = y - (a + b * u);
            ss += r * r;
            m[1] += u;
            m[2] += dc;
            m[3] += u * u;
            m[4] += u * dc;
            m[5] += dc * dc;
            v[0] += r;
            v[1] += u * r;
            v[2] += dc * r;
        }
        let step = solve3(&m, &v)?;
        a += step[0];
        b += step[1];
        if advance(&mut c, step[2], xmin, xmax)? {
            converged = true;
            break;
        }
    }
    // (JᵀJ)⁻¹ at (c, c): the cofactor of m_cc over the determinant.
    let cov_cc = (m[0] * m[3] - m[1] * m[1]) / det3(&m);
    finish(converged, [a, b, c, 0.0], ss, n, 3, cov_cc)
}

/// Determinant of the symmetric 3×3 matrix stored as its upper triangle
/// `[m00, m01, m02, m11, m12, m22]`.
#[inline]
fn det3(m: &[f64; 6]) -> f64 {
    m[0] * (m[3] * m[5] - m[4] * m[4]) - m[1] * (m[1] * m[5] - m[4] * m[2])
        + m[2] * (m[1] * m[4] - m[3] * m[2])
}

/// Solves the symmetric positive definite 3×3 system (upper triangle as in
/// [`det3`]) by Cramer's rule; `None` when it is singular or not positive
/// definite.
#[inline]
fn solve3(m: &[f64; 6], v: &[f64; 3]) -> Option<[f64; 3]> {
    let det = det3(m);
    // Positive definite: leading minors positive.
    if !(m[0] > 0.0 && m[0] * m[3] - m[1] * m[1] > 0.0 && det > 0.0) {
        return None;
    }
    let c00 = m[3] * m[5] - m[4] * m[4];
    let c01 = m[2] * m[4] - m[1] * m[5];
    let c02 = m[1] * m[4] - m[2] * m[3];
    let c11 = m[0] * m[5] - m[2] * m[2];
    let c12 = m[1] * m[2] - m[0] * m[4];
    let c22 = m[0] * m[3] - m[1] * m[1];
    Some([
        (c00 * v[0] + c01 * v[1] + c02 * v[2]) / det,
        (c01 * v[0] + c11 * v[1] + c12 * v[2]) / det,
        (c02 * v[0] + c12 * v[1] + c22 * v[2]) / det,
    ])
}

/// The two fields' positions on one scan line that samples both (an image
/// column of an interlaced frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldStep {
    /// Odd-row position minus even-row position (px along the scan).
    pub shift_px: f64,
    /// Its standard deviation (px).
    pub sigma_px: f64,
}

/// Fewest samples of each field a field step accepts: with the levels
/// shared, a few samples of a field fix its position.
const MIN_FIELD_SAMPLES: usize = 3;

/// The odd rows' position minus the even rows' on `line` (px): one
/// Gauss–Newton step from the converged fit `f` of `model` (with the
/// illumination trend when `with_trend`, as it was fitted) with one more
/// unknown δ, the odd rows' samples at the fitted position + δ/2 and the
/// even rows' at − δ/2. The levels, the trend and the midpoint move with
/// δ, so δ is what the data say beyond them; its σ is from the residuals
/// after the step. `None` with too few samples of a field, or when the
/// system is singular.
pub fn field_step(
    line: &ScanLine,
    model: Model,
    f: &ScanFit,
    with_trend: bool,
) -> Option<FieldStep> {
    let n = line.x.len();
    let unknowns = if with_trend { 5 } else { 4 };
    let odd_at = |k: usize| {
        line.odd
            .get(k)
            .copied()
            .unwrap_or_else(|| (line.x[k] as usize) % 2 == 1)
    };
    let n_odd = (0..n).filter(|&k| odd_at(k)).count();
    if !(line.odd.is_empty() || line.odd.len() == n)
        || n <= unknowns + 1
        || n_odd < MIN_FIELD_SAMPLES
        || n - n_odd < MIN_FIELD_SAMPLES
    {
        return None;
    }
    let pm = Prepared::new(model);
    let (a, b, c, g) = (f.level_dn, f.contrast_dn, f.position_px, f.trend_per_px);
    // JᵀJ's upper triangle and Jᵀr of (a, b, c, g, δ), by hand: one pass
    // over the samples per line.
    let mut m = [0.0; 15];
    let mut v = [0.0; 5];
    let mut ss = 0.0;
    for (k, (&x, &y)) in line.x.iter().zip(&line.y).enumerate() {
        let odd = odd_at(k);
        let (value, d) = pm.eval(x - c, a, b, g);
        let r = y - value;
        // d(model)/dδ: half the position's derivative, of either sign.
        let half = if odd { 0.5 } else { -0.5 };
        let trend = if with_trend { d[3] } else { 0.0 };
        let j = [d[0], d[1], d[2], trend, half * d[2]];
        let mut e = 0;
        for p in 0..5 {
            v[p] += j[p] * r;
            for q in p..5 {
                m[e] += j[p] * j[q];
                e += 1;
            }
        }
        ss += r * r;
    }
    let mut jtj = SMatrix::<f64, 5, 5>::zeros();
    let mut e = 0;
    for p in 0..5 {
        for q in p..5 {
            jtj[(p, q)] = m[e];
            jtj[(q, p)] = m[e];
            e += 1;
        }
    }
    let jtr = SVector::<f64, 5>::from(v);
    if !with_trend {
        // The trend is held at its value: no unknown there.
        jtj[(3, 3)] = 1.0;
    }
    let chol = jtj.cholesky()?;
    let step = chol.solve(&jtr);
    let var = (ss - jtr.dot(&step)).max(0.0) / (n - unknowns) as f64;
    // (JᵀJ)⁻¹ at (δ, δ): δ is the last unknown, so 1/L₄₄².
    let l44 = chol.l_dirty()[(4, 4)];
    let cov = 1.0 / (l44 * l44);
    (step[4].is_finite() && cov > 0.0).then(|| FieldStep {
        shift_px: step[4],
        sigma_px: (var * cov).sqrt(),
    })
}

/// Estimates the blur (and for a bar the half-width) of a feature along the
/// scan axis: a full fit of (a, b, c, s[, h]) on each line, medians over the
/// lines. `guess` supplies the starting model; returns the refined model.
pub fn estimate_shape(lines: &[(ScanLine, f64)], guess: Model) -> Option<Model> {
    let mut s_all = Vec::new();
    let mut h_all = Vec::new();
    for (line, c0) in lines {
        if let Some((s, h)) = fit_shape(line, guess, *c0) {
            s_all.push(s);
            h_all.push(h);
        }
    }
    if s_all.len() < MIN_SHAPE_FITS {
        return None;
    }
    let s = median(&mut s_all);
    Some(match guess {
        Model::Edge { .. } => Model::Edge { s },
        Model::Bar { .. } => Model::Bar {
            s,
            h: median(&mut h_all),
        },
    })
}

/// Full fit with the shape parameters free: returns (s, h) (h = 0 for an
/// edge), by damped Gauss–Newton (Levenberg–Marquardt) on 4 or 5 unknowns.
fn fit_shape(line: &ScanLine, guess: Model, c0: f64) -> Option<(f64, f64)> {
    let first = fit(line, guess, c0, None, false)?;
    let is_bar = matches!(guess, Model::Bar { .. });
    let (s0, h0) = match guess {
        Model::Edge { s } => (s, 0.0),
        Model::Bar { s, h } => (s, h),
    };
    let mut p = [first.level_dn, first.contrast_dn, first.position_px, s0, h0];
    let eval = |p: &[f64; 5], x: f64| -> (f64, [f64; 5]) {
        let [a, b, c, s, h] = *p;
        if is_bar {
            let (z1, z2) = ((x - c + h) / s, (x - c - h) / s);
            let (c1, p1) = normal_cdf_pdf(z1);
            let (c2, p2) = normal_cdf_pdf(z2);
            (
                a - b * (c1 - c2),
                [
                    1.0,
                    -(c1 - c2),
                    b * (p1 - p2) / s,
                    b * (p1 * z1 - p2 * z2) / s,
                    -b * (p1 + p2) / s,
                ],
            )
        } else {
            let z = (x - c) / s;
            let (cdf, pdf) = normal_cdf_pdf(z);
            (a + b * cdf, [1.0, cdf, -b * pdf / s, -b * pdf * z / s, 0.0])
        }
    };
    // Cost, JᵀJ and Jᵀr at p in one pass: a trial that is accepted already
    // carries the normal equations of the next step.
    let normal = |p: &[f64; 5]| {
        let mut jtj = SMatrix::<f64, 5, 5>::zeros();
        let mut jtr = SVector::<f64, 5>::zeros();
        let mut cost = 0.0;
        for (&x, &y) in line.x.iter().zip(&line.y) {
            let (f, g) = eval(p, x);
            let g = SVector::<f64, 5>::from(g);
            jtj += g * g.transpose();
            jtr += g * (y - f);
            cost += (y - f) * (y - f);
        }
        if !is_bar {
            jtj[(4, 4)] = 1.0;
        }
        (cost, jtj, jtr)
    };
    let (mut current, mut jtj, mut jtr) = normal(&p);
    let mut lambda = LM_LAMBDA_START;
    for _ in 0..LM_MAX_ITERATIONS {
        let mut damped = jtj;
        for k in 0..5 {
            damped[(k, k)] *= 1.0 + lambda;
        }
        let step = damped.cholesky()?.solve(&jtr);
        let mut trial = p;
        for k in 0..5 {
            trial[k] += step[k];
        }
        trial[3] = trial[3].max(MIN_BLUR_PX);
        trial[4] = if is_bar {
            trial[4].max(MIN_HALF_WIDTH_PX)
        } else {
            0.0
        };
        let (c, jtj_t, jtr_t) = normal(&trial);
        if c <= current {
            let small = step[2].abs() < LM_STOP && step[3].abs() < LM_STOP * p[3];
            p = trial;
            (current, jtj, jtr) = (c, jtj_t, jtr_t);
            lambda = (lambda * LM_LAMBDA_DOWN).max(LM_LAMBDA_MIN);
            if small {
                return (p[3].is_finite() && p[1] > 0.0).then_some((p[3], p[4]));
            }
        } else {
            lambda *= LM_LAMBDA_UP;
            if lambda > LM_LAMBDA_MAX {
                break;
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_the_normal_distribution() {
        // Reference values of Φ.
        for (x, want) in [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_543),
            (-1.96, 0.024_997_895_148_220_4),
            (2.5, 0.993_790_334_674_224),
            (0.3, 0.617_911_422_188_953),
        ] {
            let (c, _) = normal_cdf_pdf(x);
            assert!((c - want).abs() < 2e-6, "Φ({x}) = {c}, want {want}");
            let (m, _) = normal_cdf_pdf(-x);
            assert!((c + m - 1.0).abs() < 1e-7, "symmetry at {x}");
        }
        let (_, p) = normal_cdf_pdf(0.7);
        let want = (-0.245f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
        assert!((p - want).abs() < 2e-3);
    }

    fn sampled(model: Model, c: f64, a: f64, b: f64) -> ScanLine {
        let x: Vec<f64> = (0..30).map(|i| i as f64 + 0.5).collect();
        let y = x.iter().map(|&x| model.eval(x, a, b, c, 0.0).0).collect();
        ScanLine {
            x,
            y,
            odd: Vec::new(),
        }
    }

    /// `model` sampled at x = j + ½ (j = 0..30), the odd rows' samples
    /// from it at `c + δ/2`, the even rows' at `c − δ/2`.
    fn two_fields(model: Model, c: f64, delta: f64, g: f64) -> ScanLine {
        let x: Vec<f64> = (0..30).map(|j| j as f64 + 0.5).collect();
        let odd: Vec<bool> = (0..30).map(|j| j % 2 == 1).collect();
        let y = x
            .iter()
            .zip(&odd)
            .map(|(&x, &o)| {
                let at = if o { c + 0.5 * delta } else { c - 0.5 * delta };
                model.eval(x, 150.0, 100.0, at, g).0
            })
            .collect();
        ScanLine { x, y, odd }
    }

    #[test]
    fn field_step_finds_the_fields_positions() {
        // One Gauss–Newton step from δ = 0, with the levels and the
        // midpoint free: its error is of second order in δ (measured 3e-5
        // px at δ = 0.03 px); bound 1e-4 px.
        let edge = Model::Edge { s: 1.2 };
        let bar = Model::Bar { s: 1.1, h: 5.5 };
        for (model, trend, g) in [(edge, false, 0.0), (bar, true, 0.004)] {
            for delta in [0.03, -0.03, 0.0] {
                let line = two_fields(model, 14.63, delta, g);
                let f = fit(&line, model, 14.0, None, trend).unwrap();
                let step = field_step(&line, model, &f, trend).unwrap();
                assert!(
                    (step.shift_px - delta).abs() < 1e-4,
                    "{model:?}: {} for {delta}",
                    step.shift_px
                );
            }
        }
        // Samples from one field only (a row) say nothing about the other.
        let mut row = two_fields(edge, 14.63, 0.0, 0.0);
        row.odd.iter_mut().for_each(|o| *o = false);
        let f = fit(&row, edge, 14.0, None, false).unwrap();
        assert_eq!(field_step(&row, edge, &f, false), None);
    }

    #[test]
    fn noise_free_models_are_recovered() {
        let edge = Model::Edge { s: 1.2 };
        let f = fit(&sampled(edge, 14.37, 40.0, 120.0), edge, 14.0, None, false).unwrap();
        // The fit stops after a step below STOP_PX, leaving an error of
        // order STOP_PX² (bound: 1e-4 px).
        assert!(
            (f.position_px - 14.37).abs() < 1e-4,
            "{}",
            f.position_px - 14.37
        );
        let bar = Model::Bar { s: 1.1, h: 5.5 };
        let f = fit(&sampled(bar, 15.81, 160.0, 120.0), bar, 15.0, None, true).unwrap();
        assert!(
            (f.position_px - 15.81).abs() < 1e-4,
            "{}",
            f.position_px - 15.81
        );
        let lines: Vec<(ScanLine, f64)> = (0..5)
            .map(|_| (sampled(bar, 15.81, 160.0, 120.0), 15.0))
            .collect();
        match estimate_shape(&lines, Model::Bar { s: 1.5, h: 5.0 }).unwrap() {
            Model::Bar { s, h } => {
                // LM stops after steps below 1e-3 (relative): the shape is
                // then good to ~1e-5, bound 1e-4.
                assert!((s - 1.1).abs() < 1e-4 && (h - 5.5).abs() < 1e-4, "{s} {h}")
            }
            other => panic!("{other:?}"),
        }
    }
}
