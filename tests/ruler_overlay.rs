//! The debug overlay shows what the measurement used, where it is.

use image::Rgb;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::overlay::{failure_overlay, overlay};
use straightedge::ruler::{FrameError, measure};
use straightedge::synth::ruler::{RulerScene, render};

fn near(img: &image::RgbImage, x: f64, y: f64, r: i64, want: Rgb<u8>) -> bool {
    let (cx, cy) = (x.round() as i64, y.round() as i64);
    (-r..=r).any(|dy| {
        (-r..=r).any(|dx| {
            let (px, py) = (cx + dx, cy + dy);
            px >= 0
                && py >= 0
                && px < img.width() as i64
                && py < img.height() as i64
                && *img.get_pixel(px as u32, py as u32) == want
        })
    })
}

#[test]
fn overlay_marks_points_lines_and_the_intersection() {
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    let mut scene = RulerScene::centred(&camera);
    scene.angle_deg = 8.0;
    let (frame, truth) = render(&camera, &ruler, &scene).unwrap();
    let m = measure(&frame, &camera, &ruler).unwrap();
    let img = overlay(&frame, &m, &camera);
    assert_eq!(img.dimensions(), frame.dimensions());
    let magenta = Rgb([255, 0, 255]);
    // The intersection circle (radius 10) around the true intersection.
    let [u, v] = truth.intersection_px;
    assert!(near(&img, u + 10.0, v, 1, magenta) && near(&img, u, v - 10.0, 1, magenta));
    // Edge points used, in green, on the true edge away from the marks.
    let green = Rgb([40, 220, 60]);
    let t = truth.edge.direction_um;
    let p = camera.to_px(
        truth.intersection_um[0] + 500.0 * t[0],
        truth.intersection_um[1] + 500.0 * t[1],
    );
    assert!(near(&img, p[0], p[1], 3, green));
    // Centre-mark points in yellow, along the true mark line inside the ruler.
    let yellow = Rgb([255, 230, 0]);
    let n = truth.centre_mark.direction_um;
    let q = camera.to_px(
        truth.intersection_um[0] + 250.0 * n[0],
        truth.intersection_um[1] + 250.0 * n[1],
    );
    assert!(near(&img, q[0], q[1], 3, yellow));
    // Text in the corner (white glyph pixels in the first text line).
    let white = Rgb([255, 255, 255]);
    assert!((6..200).any(|x| (6..14).any(|y| *img.get_pixel(x, y) == white)));
    // Elsewhere the frame itself is untouched.
    let g = frame.get_pixel(700, 560)[0];
    assert_eq!(*img.get_pixel(700, 560), Rgb([g, g, g]));
}

#[test]
fn failed_frames_get_an_overlay_with_the_reason() {
    let camera = Camera::default();
    let img = failure_overlay(None, &FrameError::Blank(3.0), &camera);
    assert_eq!(img.dimensions(), (752, 582));
    assert!((6..60).any(|x| (6..14).any(|y| *img.get_pixel(x, y) == Rgb([255, 40, 40]))));
}
