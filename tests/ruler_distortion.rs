//! Lens distortion: frames rendered through a distorting lens (the corners
//! moved 0.5–1 px) measured with the coefficients known and without them,
//! against the renderer's truth (object coordinates); and the model's
//! inverse and Jacobian against the forward model and finite differences.

use rayon::prelude::*;

use straightedge::optics::{Camera, Distortion, RulerSpec};
use straightedge::ruler::measure;
use straightedge::synth::ruler::{RulerScene, SceneRanges, random_scene, render};

mod common;
use common::stats;

/// How far the distortion `d` moves the image's farthest corner (px), by
/// the forward model.
fn corner_shift(d: &Distortion, camera: &Camera) -> f64 {
    let [w, h] = [camera.size_px[0] as f64, camera.size_px[1] as f64];
    [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
        .into_iter()
        .map(|c| {
            let s = d.distort_px(c);
            (s[0] - c[0]).hypot(s[1] - c[1])
        })
        .fold(0.0, f64::max)
}

/// The distortion of frame `k`: the corners moved by `shift_px`, barrel or
/// pincushion; every third frame with all of OpenCV's terms and the
/// principal point off centre, the others radial about the centre. The
/// model is linear in its coefficients at fixed (fx, fy, cx, cy), so
/// scaling them scales the shift.
fn distortion(camera: &Camera, k: u64, shift_px: f64) -> Distortion {
    let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    let mut d = Distortion::centred(camera.size_px, camera.cell_um, 1.0);
    if k.is_multiple_of(3) {
        d.centre_px = [d.centre_px[0] + 14.3, d.centre_px[1] - 9.1];
        d.k2 = 0.4;
        d.k3 = -0.2;
        d.p1 = 0.02;
        d.p2 = -0.015;
    }
    let unit = corner_shift(&d, camera);
    let s = sign * shift_px / unit;
    d.k1 *= s;
    d.k2 *= s;
    d.k3 *= s;
    d.p1 *= s;
    d.p2 *= s;
    d
}

/// A frame anywhere in the field: the regression set's blur, contrast,
/// noise and gradient at any angle, the edge up to 0.9 mm from the image
/// centre on either side, the centre mark within 0.45 pitch of the image
/// centre's foot on the edge (so it is the graduation to report) and wholly
/// in view. Scenes that do not fit are drawn again.
fn field_scene(camera: &Camera, ruler: &RulerSpec, seed: u64) -> RulerScene {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xd15_7041);
    let [fw, fh] = camera.field_um();
    let margin_um = 15.0 * camera.pixel_um()[0];
    loop {
        let mut s = random_scene(camera, &SceneRanges::default(), seed);
        let theta = s.angle_deg.to_radians();
        let (t, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
        let e: f64 = rng.random_range(-900.0..900.0);
        let along: f64 = rng.random_range(-0.45..0.45) * ruler.pitch_mm * 1000.0;
        let p0 = [
            0.5 * fw + e * n[0] + along * t[0],
            0.5 * fh + e * n[1] + along * t[1],
        ];
        let len = ruler.mark_length_of(s.centre_index) * 1000.0;
        let end = [p0[0] + len * n[0], p0[1] + len * n[1]];
        let inside = |p: [f64; 2]| {
            (margin_um..fw - margin_um).contains(&p[0])
                && (margin_um..fh - margin_um).contains(&p[1])
        };
        if inside(p0) && inside(end) {
            s.intersection_px = camera.to_px(p0[0], p0[1]);
            return s;
        }
    }
}

/// One frame's intersection errors (px): through the lens measured with
/// its coefficients and without them, and the same scene without a lens;
/// the magnifications measured through the lens with and without.
struct Frame {
    known: [f64; 2],
    unknown: [f64; 2],
    no_lens: [f64; 2],
    magnification: [Option<f64>; 2],
}

#[test]
fn distorted_frames_measure_to_a_hundredth_of_a_pixel_with_the_coefficients() {
    let ruler = RulerSpec::default();
    let plain = Camera::default();
    let frames: Vec<_> = (0..120u64)
        .into_par_iter()
        .map(|k| {
            let shift = 0.5 + 0.5 * ((k * 37) % 100) as f64 / 99.0;
            let camera = Camera {
                distortion: Some(distortion(&plain, k, shift)),
                ..Camera::default()
            };
            let scene = field_scene(&plain, &ruler, 5000 + k);
            let (img, truth) = render(&camera, &ruler, &scene).unwrap();
            let known = measure(&img, &camera, &ruler)
                .unwrap_or_else(|e| panic!("frame {k}, known distortion: {e}"));
            let unknown = measure(&img, &plain, &ruler)
                .unwrap_or_else(|e| panic!("frame {k}, no distortion: {e}"));
            let t = truth.nearest.intersection_px;
            let err = |p: [f64; 2]| [p[0] - t[0], p[1] - t[1]];
            // The same scene through a lens without distortion: what the
            // measurement gives these places and angles anyway.
            let (img, truth) = render(&plain, &ruler, &scene).unwrap();
            let reference =
                measure(&img, &plain, &ruler).unwrap_or_else(|e| panic!("frame {k}, no lens: {e}"));
            let r = truth.nearest.intersection_px;
            Frame {
                known: err(known.intersection_px),
                unknown: err(unknown.intersection_px),
                no_lens: [
                    reference.intersection_px[0] - r[0],
                    reference.intersection_px[1] - r[1],
                ],
                magnification: [known.magnification, unknown.magnification],
            }
        })
        .collect();
    let pick = |f: fn(&Frame) -> f64| -> Vec<f64> { frames.iter().map(f).collect() };
    let (ku, kv) = (stats(&pick(|r| r.known[0])), stats(&pick(|r| r.known[1])));
    let (uu, uv) = (
        stats(&pick(|r| r.unknown[0])),
        stats(&pick(|r| r.unknown[1])),
    );
    let (nu, nv) = (
        stats(&pick(|r| r.no_lens[0])),
        stats(&pick(|r| r.no_lens[1])),
    );
    eprintln!(
        "the same scenes without a lens: u rms {:.4} max {:.4}, v rms {:.4} max {:.4} px",
        nu.rms, nu.max, nv.rms, nv.max
    );
    let mag_err = |i: usize| {
        frames
            .iter()
            .filter_map(|r| r.magnification[i])
            .fold(0.0f64, |w, m| w.max((m / 2.0 - 1.0).abs()))
    };
    eprintln!(
        "{} frames, corners moved 0.5–1 px: with the coefficients u rms {:.4} max {:.4}, v rms {:.4} max {:.4} px, \
         magnification worst {:.1e}; without: u rms {:.4} max {:.4}, v rms {:.4} max {:.4} px, magnification worst {:.1e}",
        frames.len(),
        ku.rms,
        ku.max,
        kv.rms,
        kv.max,
        mag_err(0),
        uu.rms,
        uu.max,
        uv.rms,
        uv.max,
        mag_err(1)
    );
    assert!(ku.rms <= 0.01 && kv.rms <= 0.01, "≤ 0.01 px RMS per axis");
    // Without the coefficients the error is the lens's shift at the
    // intersection: clearly worse, so the correction is what gives (a).
    assert!(
        uu.rms.hypot(uv.rms) > 3.0 * ku.rms.hypot(kv.rms),
        "without the coefficients the frames are clearly worse"
    );
}

#[test]
fn noise_free_frames_through_the_lens_measure_like_frames_without_it() {
    // The same scenes without noise, rendered through a lens that moves
    // the corners by 1 px and without one, each measured with its camera:
    // the lens may change the result only by what the resampling of the
    // scene on other pixels changes, and the scan windows, placed along
    // straight lines while the features are curved in the image, must
    // still hold them (as many scan lines fitted and kept).
    let ruler = RulerSpec::default();
    let plain = Camera::default();
    let rows: Vec<_> = (0..16u64)
        .into_par_iter()
        .map(|k| {
            let mut scene = field_scene(&plain, &ruler, 6000 + k);
            scene.read_noise_dn = 0.0;
            scene.electrons_per_dn = 0.0;
            let lens = Camera {
                distortion: Some(distortion(&plain, k, 1.0)),
                ..Camera::default()
            };
            let result = |camera: &Camera| {
                let (img, truth) = render(camera, &ruler, &scene).unwrap();
                let m = measure(&img, camera, &ruler).unwrap();
                let t = truth.nearest.intersection_px;
                (
                    [m.intersection_px[0] - t[0], m.intersection_px[1] - t[1]],
                    [m.edge.points_used, m.centre.line.points_used],
                )
            };
            (result(&plain), result(&lens))
        })
        .collect();
    let (mut diff, mut fewest) = (Vec::new(), 1.0f64);
    for ((e0, n0), (e1, n1)) in &rows {
        diff.extend([e1[0] - e0[0], e1[1] - e0[1]]);
        for i in 0..2 {
            fewest = fewest.min(n1[i] as f64 / n0[i] as f64);
        }
    }
    let d = stats(&diff);
    eprintln!(
        "noise-free, through the lens against without: difference rms {:.4} max {:.4} px, \
         fewest lines kept {:.1} % of those without",
        d.rms,
        d.max,
        100.0 * fewest
    );
    // Noise-free 8-bit frames still carry the rounding (errors up to
    // ~0.005 px either way): the lens moves the pixel grid under the scene
    // and with it the rounding, so the results differ by about that much,
    // not more.
    assert!(
        d.rms <= 0.002,
        "the lens changes a noise-free result by ≤ 0.002 px RMS"
    );
    assert!(fewest >= 0.97, "the windows still hold the features");
}

#[test]
fn undistortion_inverts_the_model_and_its_jacobian_is_the_derivative() {
    let camera = Camera::default();
    for k in 0..6u64 {
        let d = distortion(&camera, k, 1.0);
        camera_with(&d);
        let [w, h] = [camera.size_px[0] as f64, camera.size_px[1] as f64];
        let mut worst = [0.0f64; 2];
        // A grid over the field and a little beyond its border.
        for i in 0..=40 {
            for j in 0..=40 {
                let p = [
                    -10.0 + (w + 20.0) * i as f64 / 40.0,
                    -10.0 + (h + 20.0) * j as f64 / 40.0,
                ];
                let (q, jac) = d.undistort_jacobian_px(p).unwrap();
                let back = d.distort_px(q);
                worst[0] = worst[0].max((back[0] - p[0]).hypot(back[1] - p[1]));
                // ∂ideal/∂image by central differences of the inverse
                // (step 0.01 px: truncation ~1e-12, round-off ~1e-11).
                let hstep = 0.01;
                for c in 0..2 {
                    let (mut a, mut b) = (p, p);
                    a[c] += hstep;
                    b[c] -= hstep;
                    let (qa, qb) = (d.undistort_px(a).unwrap(), d.undistort_px(b).unwrap());
                    for r in 0..2 {
                        let fd = (qa[r] - qb[r]) / (2.0 * hstep);
                        worst[1] = worst[1].max((fd - jac[r][c]).abs());
                    }
                }
            }
        }
        eprintln!(
            "distortion {k}: round trip worst {:.1e} px, Jacobian against differences worst {:.1e}",
            worst[0], worst[1]
        );
        assert!(worst[0] <= 1e-9, "distort ∘ undistort within 1e-9 px");
        assert!(worst[1] <= 1e-8, "Jacobian within 1e-8 px/px");
    }
}

/// The camera with distortion `d` passes the camera check.
fn camera_with(d: &Distortion) {
    let camera = Camera {
        distortion: Some(d.clone()),
        ..Camera::default()
    };
    camera.check().unwrap();
}

#[test]
fn the_overlay_draws_the_lines_where_the_image_shows_them() {
    use image::Rgb;
    use straightedge::ruler::overlay::overlay;
    // A strong barrel (the corners 8 px in) and the edge near the top: at
    // its ends the straight edge of the object is seen about 2.5 px lower.
    let ruler = RulerSpec::default();
    let plain = Camera::default();
    let camera = Camera {
        distortion: Some(distortion(&plain, 1, 8.0)),
        ..Camera::default()
    };
    let mut scene = RulerScene::centred(&camera);
    scene.angle_deg = 1.0;
    scene.intersection_px = [376.3, 100.2];
    let (frame, truth) = render(&camera, &ruler, &scene).unwrap();
    let m = measure(&frame, &camera, &ruler).unwrap();
    let img = overlay(&frame, &m, &camera);
    let cyan = Rgb([40, 220, 255]);
    let near = |p: [f64; 2], r: i64| {
        let (cx, cy) = (p[0].round() as i64, p[1].round() as i64);
        (-r..=r).any(|dy| {
            (-r..=r).any(|dx| {
                let (x, y) = (cx + dx, cy + dy);
                x >= 0 && y >= 0 && *img.get_pixel(x as u32, y as u32) == cyan
            })
        })
    };
    for u in [12.0, 740.0] {
        // The true edge at ideal column u, and where the image shows it.
        let t = truth.edge.direction_um;
        let p = truth.edge.point_px;
        let [pw, ph] = camera.pixel_um();
        let ideal = [u, p[1] + (u - p[0]) * (t[1] / t[0]) * pw / ph];
        let image = camera.distort_px(ideal);
        assert!((image[1] - ideal[1]).abs() > 2.0, "{ideal:?} {image:?}");
        assert!(near(image, 1), "edge drawn at {image:?}");
        assert!(!near(ideal, 1), "not at the ideal {ideal:?}");
    }
}
