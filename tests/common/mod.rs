//! What the accuracy tests share: error statistics and the Cramér–Rao
//! bound of a fitted line's offset, computed per frame from its scene.

#![allow(dead_code)]

pub mod cell;

use straightedge::optics::Camera;
use straightedge::ruler::line::LineFit;
use straightedge::ruler::{FrameError, FrameMeasurement};
use straightedge::synth::ruler::{Psf, RulerScene, RulerTruth, TrueLine};

/// Bias, spread, RMS and largest magnitude of a set of errors.
pub struct Stats {
    pub bias: f64,
    pub spread: f64,
    pub rms: f64,
    pub max: f64,
}

pub fn stats(e: &[f64]) -> Stats {
    let n = e.len() as f64;
    let bias = e.iter().sum::<f64>() / n;
    let spread = (e.iter().map(|x| (x - bias).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    Stats {
        bias,
        spread,
        rms: (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        max: e.iter().fold(0.0f64, |m, x| m.max(x.abs())),
    }
}

/// Intersection errors (px) along u and v.
pub fn errors(results: &[(RulerTruth, FrameMeasurement)]) -> (Vec<f64>, Vec<f64>) {
    results
        .iter()
        .map(|(t, m)| {
            (
                m.intersection_px[0] - t.intersection_px[0],
                m.intersection_px[1] - t.intersection_px[1],
            )
        })
        .unzip()
}

/// Per-row localisation bound of a blurred step (px): (σn/A)·√(2√π·σe),
/// σe = √(σb² + 1/12), times √cos for a scan line at angle to the normal.
pub fn row_bound(sigma_n: f64, contrast: f64, blur_px: f64, cos: f64) -> f64 {
    let se = (blur_px * blur_px + 1.0 / 12.0).sqrt();
    sigma_n / contrast * (2.0 * std::f64::consts::PI.sqrt() * se).sqrt() * cos.sqrt()
}

/// A fitted line's offset error against the truth and its bound², summed
/// over frames: the ratio is the RMS error over the RMS bound.
#[derive(Clone, Copy, Default)]
pub struct BoundRatio {
    pub err2: f64,
    pub bound2: f64,
    pub frames: usize,
}

impl BoundRatio {
    pub fn add(&mut self, (err, bound): (f64, f64)) {
        self.err2 += err * err;
        self.bound2 += bound * bound;
        self.frames += 1;
    }

    pub fn ratio(&self) -> f64 {
        (self.err2 / self.bound2).sqrt()
    }
}

/// Noise σ (DN) of the scene at grey level `dn`: read noise and shot noise.
fn sigma_n(s: &RulerScene, dn: f64) -> f64 {
    (s.read_noise_dn.powi(2) + dn / s.electrons_per_dn).sqrt()
}

/// Gaussian blur σ of the scene (px); the bound assumes a Gaussian PSF.
fn blur_px(s: &RulerScene, camera: &Camera) -> f64 {
    match s.psf {
        Psf::Gaussian { sigma_um } => sigma_um / camera.pixel_um()[0],
        Psf::Disk { .. } => panic!("the bound is for a Gaussian PSF"),
    }
}

/// Perpendicular offset (px) of the fitted line at its centroid from the
/// true line, and the |cos| of the scan across it.
fn offset(fit: &LineFit, truth: &TrueLine, camera: &Camera) -> (f64, f64) {
    let [pw, ph] = camera.pixel_um();
    let px = 0.5 * (pw + ph);
    let d = truth.direction_um;
    let n = [-d[1], d[0]];
    let q = fit.point_um;
    let off = (n[0] * (q[0] - truth.point_um[0]) + n[1] * (q[1] - truth.point_um[1])) / px;
    (off, n[0].abs().max(n[1].abs()))
}

/// The edge line's offset error (px) and its bound: a step of steel minus
/// background, one per scan line used.
pub fn edge_offset(t: &RulerTruth, m: &FrameMeasurement, camera: &Camera) -> (f64, f64) {
    let s = &t.scene;
    let (off, cos) = offset(&m.edge, &t.edge, camera);
    let contrast = (s.ruler_dn - s.background_dn).abs();
    let sn = sigma_n(s, 0.5 * (s.ruler_dn + s.background_dn));
    let bound =
        row_bound(sn, contrast, blur_px(s, camera), cos) / (m.edge.points_used as f64).sqrt();
    (off, bound)
}

/// The centre mark line's offset error (px) and its bound: two steps of
/// steel minus mark per scan line used.
pub fn centre_mark_offset(t: &RulerTruth, m: &FrameMeasurement, camera: &Camera) -> (f64, f64) {
    let s = &t.scene;
    let (off, cos) = offset(&m.centre.line, &t.centre_mark, camera);
    let contrast = s.ruler_dn - s.mark_dn;
    let sn = sigma_n(s, s.mark_dn + 0.5 * contrast);
    let lines = m.centre.line.points_used as f64;
    let bound = row_bound(sn, contrast, blur_px(s, camera), cos) / (2.0 * lines).sqrt();
    (off, bound)
}

/// Name of an error's variant.
pub fn variant(e: &FrameError) -> String {
    format!("{e:?}")
        .split([' ', '(', '{'])
        .next()
        .unwrap_or("")
        .to_string()
}

/// Renders and measures every scene with the paper's camera and ruler, in
/// parallel; a frame that fails panics with its seed.
pub fn measure_all(scenes: &[RulerScene]) -> Vec<(RulerTruth, FrameMeasurement)> {
    measure_each(scenes)
        .into_iter()
        .zip(scenes)
        .map(|(r, s)| r.unwrap_or_else(|e| panic!("seed {}: {e}", s.seed)))
        .collect()
}

/// Renders and measures every scene with the paper's camera and ruler, in
/// parallel: each frame's truth and measurement, or why it failed.
pub fn measure_each(
    scenes: &[RulerScene],
) -> Vec<Result<(RulerTruth, FrameMeasurement), FrameError>> {
    use rayon::prelude::*;
    use straightedge::optics::RulerSpec;
    use straightedge::ruler::measure;
    use straightedge::synth::ruler::render;
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    scenes
        .par_iter()
        .map(|s| {
            let (img, truth) = render(&camera, &ruler, s).unwrap();
            measure(&img, &camera, &ruler).map(|m| (truth, m))
        })
        .collect()
}

/// The real executable, for the tests that run it.
pub fn straightedge() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_straightedge"))
}

/// Asserts that a finished command exited 0, showing its stderr if not.
pub fn assert_ok(out: &std::process::Output) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// CRC-32 (IEEE), as PNG chunks carry it.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// `synth campaign --design short --seed SEED --out c` in `dir`.
pub fn synth_short(dir: &std::path::Path, seed: &str) {
    let out = straightedge()
        .current_dir(dir)
        .args([
            "synth", "campaign", "--out", "c", "--seed", seed, "--design", "short",
        ])
        .output()
        .unwrap();
    assert_ok(&out);
}

/// `validate` of `robot` on line `line` of `all`, into `out`: the frames,
/// each line's offsets, yaw and slope removed, within 2× their noise on
/// every axis.
pub fn held_out_at_noise(
    all: &straightedge::campaign::Campaign,
    robot: &straightedge::robot::Robot,
    line: &str,
    out: &std::path::Path,
) {
    let v = straightedge::pipeline::validate::validate(
        all,
        robot,
        &[line.to_string()],
        out,
        &straightedge::pipeline::RunOptions::default(),
    )
    .unwrap();
    let frames = v.frames.as_ref().unwrap();
    eprintln!(
        "held-out {line}: calibrated {:.4?} µm, the frames' noise {:.4?} µm",
        frames.calibrated_um, frames.noise_um
    );
    for k in 0..3 {
        assert!(
            frames.calibrated_um[k] <= 2.0 * frames.noise_um[k],
            "{frames:?}"
        );
    }
}
