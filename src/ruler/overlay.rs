//! Debug overlays: what the measurement used and found, drawn on the frame.
//!
//! Green: edge points used; red: points rejected by the robust fit; cyan:
//! the edge line; yellow: the centre mark's line and points; orange: the
//! other marks; magenta: the intersection. The residual RMS and the result
//! are written in the corner.
//!
//! A failed frame's overlay draws what was found before the failure: the
//! edge (cyan when fitted, dashed blue when only coarse), the marks detected
//! with their graduation numbers from the centre graduation (orange; `?` off
//! the grid), and the centre graduation that could not be measured (a red
//! circle where it meets the edge) — then the error in red and white.
//! are written in the corner. Everything is drawn where the image shows it:
//! with lens distortion, the measured lines and points (ideal, undistorted)
//! are mapped back through the forward model, so a fitted line is drawn as
//! the curve the straight feature makes in the image.

use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_hollow_circle_mut, draw_line_segment_mut};

use super::findings::Findings;
use super::line::LineFit;
use super::{FrameError, FrameMeasurement};
use crate::optics::Camera;

const GREEN: Rgb<u8> = Rgb([40, 220, 60]);
const RED: Rgb<u8> = Rgb([255, 40, 40]);
const CYAN: Rgb<u8> = Rgb([40, 220, 255]);
const YELLOW: Rgb<u8> = Rgb([255, 230, 0]);
const ORANGE: Rgb<u8> = Rgb([255, 140, 0]);
const MAGENTA: Rgb<u8> = Rgb([255, 0, 255]);
const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLUE: Rgb<u8> = Rgb([60, 120, 255]);

/// Dashes of a coarse line (px): drawn, then skipped.
const DASH_PX: f32 = 12.0;

/// A line seen through a distorting lens is drawn as this many straight
/// pieces across the field: the bow of a curve moving the corners by a few
/// px is then a few thousandths of a px per piece.
const CURVE_PIECES: usize = 64;

/// Draws `text` with the 8×8 bitmap font at (x, y), scaled by `scale`, on a
/// dark box so it reads on any background.
pub fn draw_text(img: &mut RgbImage, x: i32, y: i32, scale: i32, color: Rgb<u8>, text: &str) {
    use font8x8::UnicodeFonts;
    let (w, h) = (img.width() as i32, img.height() as i32);
    let width = 8 * scale * text.chars().count() as i32;
    for yy in (y - 2).max(0)..(y + 8 * scale + 2).min(h) {
        for xx in (x - 2).max(0)..(x + width + 2).min(w) {
            let p = img.get_pixel_mut(xx as u32, yy as u32);
            *p = Rgb([p[0] / 4, p[1] / 4, p[2] / 4]);
        }
    }
    for (k, ch) in text.chars().enumerate() {
        // µ, °, ² and the like are in the Latin-1 supplement.
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::LATIN_FONTS.get(ch))
            .or_else(|| font8x8::BASIC_FONTS.get('?'));
        let Some(rows) = glyph else { continue };
        for (r, bits) in rows.iter().enumerate() {
            for c in 0..8 {
                if bits & (1 << c) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = x + (k as i32 * 8 + c) * scale + dx;
                        let py = y + r as i32 * scale + dy;
                        if px >= 0 && py >= 0 && px < w && py < h {
                            img.put_pixel(px as u32, py as u32, color);
                        }
                    }
                }
            }
        }
    }
}

/// The line across the whole image (px end points).
fn line_ends(l: &LineFit, camera: &Camera) -> ((f32, f32), (f32, f32)) {
    segment(l.point_um, l.direction, camera)
}

/// The ends (px) of the line through `p` with direction `d` (µm) across
/// the whole view.
fn segment(p: [f64; 2], d: [f64; 2], camera: &Camera) -> ((f32, f32), (f32, f32)) {
    let [fw, fh] = camera.field_um();
    let reach = (fw * fw + fh * fh).sqrt();
    let a = [p[0] - reach * d[0], p[1] - reach * d[1]];
    let b = [p[0] + reach * d[0], p[1] + reach * d[1]];
    let (pa, pb) = (camera.to_px(a[0], a[1]), camera.to_px(b[0], b[1]));
    ((pa[0] as f32, pa[1] as f32), (pb[0] as f32, pb[1] as f32))
}

/// The part of line `l` (µm) inside the field, as ideal px end points.
fn inside_field(l: &LineFit, camera: &Camera) -> Option<([f64; 2], [f64; 2])> {
    let [pw, ph] = camera.pixel_um();
    let p = [l.point_um[0] / pw, l.point_um[1] / ph];
    let d = [l.direction[0] / pw, l.direction[1] / ph];
    let size = [camera.size_px[0] as f64, camera.size_px[1] as f64];
    // Liang–Barsky: the parameter range inside 0 ≤ p + t·d ≤ size.
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..2 {
        if d[k].abs() < 1e-12 {
            if !(0.0..=size[k]).contains(&p[k]) {
                return None;
            }
            continue;
        }
        let (a, b) = ((0.0 - p[k]) / d[k], (size[k] - p[k]) / d[k]);
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    }
    (lo < hi).then(|| {
        (
            [p[0] + lo * d[0], p[1] + lo * d[1]],
            [p[0] + hi * d[0], p[1] + hi * d[1]],
        )
    })
}

/// Draws line `l` (µm) across the image: straight without distortion, else
/// the curve it makes in the image, inside the field (the model means
/// nothing far beyond it).
fn draw_line(img: &mut RgbImage, l: &LineFit, camera: &Camera, color: Rgb<u8>) {
    if camera.distortion.is_none() {
        let (a, b) = line_ends(l, camera);
        draw_line_segment_mut(img, a, b, color);
        return;
    }
    let Some((a, b)) = inside_field(l, camera) else {
        return;
    };
    let at = |k: usize| {
        let s = k as f64 / CURVE_PIECES as f64;
        let q = camera.distort_px([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
        (q[0] as f32, q[1] as f32)
    };
    for k in 0..CURVE_PIECES {
        draw_line_segment_mut(img, at(k), at(k + 1), color);
    }
}

fn grey_to_rgb(frame: &GrayImage) -> RgbImage {
    RgbImage::from_fn(frame.width(), frame.height(), |x, y| {
        let v = frame.get_pixel(x, y)[0];
        Rgb([v, v, v])
    })
}

/// The overlay of a measured frame.
pub fn overlay(frame: &GrayImage, m: &FrameMeasurement, camera: &Camera) -> RgbImage {
    let mut img = grey_to_rgb(frame);
    let pt = |p: [f64; 2]| (p[0].round() as i32, p[1].round() as i32);
    // Measured positions are ideal px; the image shows them here.
    let seen = |p: [f64; 2]| pt(camera.distort_px(p));
    for (p, used) in m.edge_points_px.iter().zip(&m.edge.used) {
        let (x, y) = pt(*p);
        draw_cross_mut(&mut img, if *used { GREEN } else { RED }, x, y);
    }
    for mk in &m.marks {
        if mk.k != 0 {
            draw_line(&mut img, &mk.line, camera, ORANGE);
            let (x, y) = seen(mk.intersection_px);
            draw_hollow_circle_mut(&mut img, (x, y), 6, ORANGE);
        }
    }
    for (p, used) in m.centre_points_px.iter().zip(&m.centre.line.used) {
        let (x, y) = pt(*p);
        draw_cross_mut(&mut img, if *used { YELLOW } else { RED }, x, y);
    }
    draw_line(&mut img, &m.edge, camera, CYAN);
    draw_line(&mut img, &m.centre.line, camera, YELLOW);
    let (x, y) = seen(m.intersection_px);
    draw_hollow_circle_mut(&mut img, (x, y), 10, MAGENTA);
    draw_hollow_circle_mut(&mut img, (x, y), 11, MAGENTA);
    // Label the centre mark at its far end.
    let far = m.centre.line.point_um;
    let [lx, ly] = camera.distort_px(camera.to_px(far[0], far[1]));
    draw_text(&mut img, lx as i32 + 12, ly as i32, 2, YELLOW, "centre");
    let lines = [
        format!(
            "u {:.3} v {:.3} px",
            m.intersection_px[0], m.intersection_px[1]
        ),
        format!(
            "sigma {:.4} {:.4} px  mag {}",
            m.sigma_px[0],
            m.sigma_px[1],
            m.magnification
                .map_or("-".to_string(), |g| format!("{g:.5}"))
        ),
        format!(
            "edge rms {:.3} um ({} used, {} rej)",
            m.edge.residual_rms_um, m.edge.points_used, m.edge.points_rejected
        ),
        format!(
            "mark rms {:.3} um ({} used, {} rej)",
            m.centre.line.residual_rms_um, m.centre.line.points_used, m.centre.line.points_rejected
        ),
    ];
    for (i, t) in lines.iter().enumerate() {
        draw_text(&mut img, 6, 6 + 14 * i as i32, 1, WHITE, t);
    }
    img
}

/// The overlay of a frame that could not be measured: the frame, what the
/// measurement found before it failed (`found`), and why.
pub fn failure_overlay(
    frame: Option<&GrayImage>,
    error: &FrameError,
    camera: &Camera,
    found: &Findings,
) -> RgbImage {
    let mut img = match frame {
        Some(f) => grey_to_rgb(f),
        None => RgbImage::new(camera.size_px[0], camera.size_px[1]),
    };
    draw_findings(&mut img, found, camera);
    if let Some(foot) = error.centre_foot_px() {
        let (x, y) = (foot[0].round() as i32, foot[1].round() as i32);
        draw_hollow_circle_mut(&mut img, (x, y), 12, RED);
        draw_hollow_circle_mut(&mut img, (x, y), 13, RED);
        draw_text(&mut img, x + 16, y - 4, 1, RED, "centre?");
    }
    draw_text(&mut img, 6, 6, 1, RED, "FAILED");
    let msg = error.to_string();
    // Wrap at 80 columns.
    let chars: Vec<char> = msg.chars().collect();
    for (i, chunk) in chars.chunks(80).enumerate() {
        let s: String = chunk.iter().collect();
        draw_text(&mut img, 6, 20 + 12 * i as i32, 1, WHITE, &s);
    }
    img
}

/// The edge and the detected marks, numbered.
fn draw_findings(img: &mut RgbImage, found: &Findings, camera: &Camera) {
    if let Some((p, d)) = found.edge {
        let (a, b) = segment(p, d, camera);
        draw_line_segment_mut(img, a, b, CYAN);
    } else if let Some((p, d)) = found.coarse_edge_um {
        let ((ax, ay), (bx, by)) = segment(p, d, camera);
        let len = (bx - ax).hypot(by - ay);
        let dashes = (len / (2.0 * DASH_PX)) as usize;
        for k in 0..dashes {
            let f0 = 2.0 * DASH_PX * k as f32 / len;
            let f1 = f0 + DASH_PX / len;
            let at = |f: f32| (ax + f * (bx - ax), ay + f * (by - ay));
            draw_line_segment_mut(img, at(f0), at(f1), BLUE);
        }
    }
    for m in &found.marks() {
        let [u, v] = camera.to_px(m.foot_um[0], m.foot_um[1]);
        let (x, y) = (u.round() as i32, v.round() as i32);
        draw_hollow_circle_mut(img, (x, y), 6, ORANGE);
        let label = m.k.map_or("?".to_string(), |k| format!("{k:+}"));
        draw_text(img, x - 8, y + 10, 1, ORANGE, &label);
    }
}
