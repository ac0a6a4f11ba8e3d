//! Debug overlays: what the measurement used and found, drawn on the frame.
//!
//! Green: edge points used; red: points rejected by the robust fit; cyan:
//! the edge line; yellow: the centre mark's line and points; orange: the
//! other marks; magenta: the intersection. The residual RMS and the result
//! are written in the corner.

use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_hollow_circle_mut, draw_line_segment_mut};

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
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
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
    let [fw, fh] = camera.field_um();
    let reach = (fw * fw + fh * fh).sqrt();
    let a = [
        l.point_um[0] - reach * l.direction[0],
        l.point_um[1] - reach * l.direction[1],
    ];
    let b = [
        l.point_um[0] + reach * l.direction[0],
        l.point_um[1] + reach * l.direction[1],
    ];
    let (pa, pb) = (camera.to_px(a[0], a[1]), camera.to_px(b[0], b[1]));
    ((pa[0] as f32, pa[1] as f32), (pb[0] as f32, pb[1] as f32))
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
    for (p, used) in m.edge_points_px.iter().zip(&m.edge.used) {
        let (x, y) = pt(*p);
        draw_cross_mut(&mut img, if *used { GREEN } else { RED }, x, y);
    }
    for mk in &m.marks {
        if mk.k != 0 {
            let (a, b) = line_ends(&mk.line, camera);
            draw_line_segment_mut(&mut img, a, b, ORANGE);
            let (x, y) = pt(mk.intersection_px);
            draw_hollow_circle_mut(&mut img, (x, y), 6, ORANGE);
        }
    }
    for (p, used) in m.centre_points_px.iter().zip(&m.centre.line.used) {
        let (x, y) = pt(*p);
        draw_cross_mut(&mut img, if *used { YELLOW } else { RED }, x, y);
    }
    let (a, b) = line_ends(&m.edge, camera);
    draw_line_segment_mut(&mut img, a, b, CYAN);
    let (a, b) = line_ends(&m.centre.line, camera);
    draw_line_segment_mut(&mut img, a, b, YELLOW);
    let (x, y) = pt(m.intersection_px);
    draw_hollow_circle_mut(&mut img, (x, y), 10, MAGENTA);
    draw_hollow_circle_mut(&mut img, (x, y), 11, MAGENTA);
    // Label the centre mark at its far end.
    let far = m.centre.line.point_um;
    let [lx, ly] = camera.to_px(far[0], far[1]);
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

/// The overlay of a frame that could not be measured: the frame and why.
pub fn failure_overlay(frame: Option<&GrayImage>, error: &FrameError, camera: &Camera) -> RgbImage {
    let mut img = match frame {
        Some(f) => grey_to_rgb(f),
        None => RgbImage::new(camera.size_px[0], camera.size_px[1]),
    };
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
