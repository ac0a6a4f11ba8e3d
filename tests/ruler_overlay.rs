//! The debug overlay shows what the measurement used, where it is.

use image::Rgb;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::overlay::{failure_overlay, overlay};
use straightedge::ruler::{Findings, Frame, FrameError, measure, measure_traced};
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
    let img = failure_overlay(None, &FrameError::Blank(3.0), &camera, &Findings::default());
    assert_eq!(img.dimensions(), (752, 582));
    assert!((6..60).any(|x| (6..14).any(|y| *img.get_pixel(x, y) == Rgb([255, 40, 40]))));
}

/// A point `d_um` along the true edge from the true intersection (px).
fn on_edge(truth: &straightedge::synth::ruler::RulerTruth, camera: &Camera, d_um: f64) -> [f64; 2] {
    let t = truth.edge.direction_um;
    camera.to_px(
        truth.intersection_um[0] + d_um * t[0],
        truth.intersection_um[1] + d_um * t[1],
    )
}

#[test]
fn a_failed_frame_shows_what_was_found_and_the_missing_centre_mark() {
    let (camera, ruler) = (Camera::default(), RulerSpec::default());
    let mut scene = RulerScene::centred(&camera);
    scene.angle_deg = 8.0;
    scene.missing_marks = vec![0];
    let (frame, truth) = render(&camera, &ruler, &scene).unwrap();
    let mut found = Findings::default();
    let e = measure_traced(&Frame::from_gray8(&frame), &camera, &ruler, &mut found).unwrap_err();
    assert!(matches!(e, FrameError::CentreMarkNotFound { .. }), "{e}");
    let img = failure_overlay(Some(&frame), &e, &camera, &found);
    // The fitted edge in cyan along the true edge, away from the marks.
    let cyan = Rgb([40, 220, 255]);
    let p = on_edge(&truth, &camera, 500.0);
    assert!(near(&img, p[0], p[1], 1, cyan));
    // The neighbours detected, circled in orange (radius 6) at their true
    // feet, and numbered +1 / −1 below.
    let orange = Rgb([255, 140, 0]);
    for m in truth.marks.iter().filter(|m| m.k.abs() == 1) {
        let [u, v] = m.intersection_px;
        assert!(near(&img, u + 6.0, v, 1, orange), "mark {}", m.k);
        assert!((0..24).any(|dx| (10..18).any(|dy| near(
            &img,
            u - 8.0 + dx as f64,
            v + dy as f64,
            0,
            orange
        ))));
    }
    // The missing centre graduation: a red circle (radius 12) where it
    // should meet the edge.
    let red = Rgb([255, 40, 40]);
    let [u, v] = truth.intersection_px;
    assert!(near(&img, u - 12.0, v, 1, red) && near(&img, u, v + 12.0, 1, red));
}

#[test]
fn a_frame_without_marks_shows_its_coarse_edge() {
    let (camera, ruler) = (Camera::default(), RulerSpec::default());
    let mut scene = RulerScene::centred(&camera);
    scene.angle_deg = -20.0;
    scene.mark_dn = scene.ruler_dn;
    let (frame, truth) = render(&camera, &ruler, &scene).unwrap();
    let mut found = Findings::default();
    let e = measure_traced(&Frame::from_gray8(&frame), &camera, &ruler, &mut found).unwrap_err();
    assert!(matches!(e, FrameError::NoMarks(_)), "{e}");
    assert!(found.marks().is_empty() && found.edge.is_none());
    let img = failure_overlay(Some(&frame), &e, &camera, &found);
    // Dashes of the coarse edge in blue along the true edge: 12 px drawn
    // in every 24, so some of the points 40 µm apart lie on one.
    let blue = Rgb([60, 120, 255]);
    let hits = (0..40)
        .filter(|i| {
            let p = on_edge(&truth, &camera, -800.0 + 40.0 * *i as f64);
            near(&img, p[0], p[1], 2, blue)
        })
        .count();
    assert!(hits >= 10, "{hits} of 40 points on a dash");
}
