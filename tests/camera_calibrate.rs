//! The lens calibration from ruler frames alone: frames rendered through a
//! lens of known k1, at many places and angles, measured with a camera
//! that knows nothing of it; k1 and the magnification estimated against
//! the lens they were rendered with. Degenerate sets are refused.

use rayon::prelude::*;

use straightedge::optics::{Camera, Distortion, RulerSpec};
use straightedge::ruler::calibrate::{CalibrationError, calibrate};
use straightedge::ruler::{FrameMeasurement, measure};
use straightedge::synth::ruler::{RulerScene, SceneRanges, random_scene, render};

/// A frame with the regression set's blur, contrast, noise and gradient at
/// any angle, its edge `across_um` from the image centre (drawn in the
/// range given) and the centre mark within half a pitch along it, wholly
/// in view.
fn scene(camera: &Camera, ruler: &RulerSpec, seed: u64, across_um: [f64; 2]) -> RulerScene {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xca11_b4a7e);
    let [fw, fh] = camera.field_um();
    let margin_um = 15.0 * camera.pixel_um()[0];
    loop {
        let mut s = random_scene(camera, &SceneRanges::default(), seed);
        s.angle_deg = rng.random_range(0.0..360.0);
        let theta = s.angle_deg.to_radians();
        let (t, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
        let e = if across_um[1] > across_um[0] {
            rng.random_range(across_um[0]..across_um[1])
        } else {
            across_um[0]
        };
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

/// The frames of the default ruler rendered through `lens` and measured
/// with `camera`.
fn measured(
    lens: &Camera,
    camera: &Camera,
    scenes: &[RulerScene],
) -> Vec<(String, FrameMeasurement)> {
    measured_with(lens, camera, &RulerSpec::default(), scenes)
}

/// The frames of `ruler` rendered through `lens` and measured with
/// `camera` (those that could be).
fn measured_with(
    lens: &Camera,
    camera: &Camera,
    ruler: &RulerSpec,
    scenes: &[RulerScene],
) -> Vec<(String, FrameMeasurement)> {
    scenes
        .par_iter()
        .filter_map(|s| {
            let (img, _) = render(lens, ruler, s).unwrap();
            measure(&img, camera, ruler)
                .ok()
                .map(|m| (format!("seed {}", s.seed), m))
        })
        .collect()
}

/// The radial lens about the centre whose k1 moves the farthest corner by
/// `shift_px` (the model is linear in k1).
fn lens(shift_px: f64) -> Camera {
    let camera = Camera::default();
    let unit = Distortion::centred(camera.size_px, camera.cell_um, 1.0);
    let c = [0.0, 0.0];
    let s = unit.distort_px(c);
    let per_k1 = (s[0] - c[0]).hypot(s[1] - c[1]);
    Camera {
        distortion: Some(Distortion::centred(
            camera.size_px,
            camera.cell_um,
            shift_px / per_k1,
        )),
        ..camera
    }
}

#[test]
fn k1_and_the_magnification_from_48_frames_at_many_places() {
    let ruler = RulerSpec::default();
    let plain = Camera::default();
    let through = lens(-0.8);
    let k1 = through.distortion.as_ref().unwrap().k1;
    let scenes: Vec<RulerScene> = (0..48)
        .map(|k| scene(&plain, &ruler, 7000 + k, [-1000.0, 1000.0]))
        .collect();
    let frames = measured(&through, &plain, &scenes);
    assert_eq!(frames.len(), 48, "every frame measured");
    let c = calibrate(&frames, &plain, &ruler).unwrap();
    eprintln!(
        "true k1 {k1:.6e}; estimated {:.6e} ± {:.1e} ({:+.2} %, {:.2} σ), corner shift {:+.4} ± {:.4} px; \
         magnification {:.6} ± {:.6}; {} iterations, {}, χ²/dof {:.2}",
        c.k1,
        c.sigma_k1,
        100.0 * (c.k1 / k1 - 1.0),
        (c.k1 - k1) / c.sigma_k1,
        c.corner_shift_px,
        c.sigma_corner_shift_px,
        c.magnification.unwrap(),
        c.sigma_magnification.unwrap(),
        c.iterations,
        c.termination.name(),
        c.chi2_per_dof
    );
    assert!(
        (c.k1 / k1 - 1.0).abs() <= 0.10,
        "within 10 % of the true k1"
    );
    assert!((c.k1 - k1).abs() <= 3.0 * c.sigma_k1, "the truth within 3σ");
    let (m, sm) = (c.magnification.unwrap(), c.sigma_magnification.unwrap());
    assert!(
        (m - 2.0).abs() <= 3.0 * sm,
        "the true magnification within 3σ"
    );

    // Too few frames: refused, naming the count.
    match calibrate(&frames[..6], &plain, &ruler) {
        Err(CalibrationError::TooFewFrames {
            usable: 6, needed, ..
        }) => assert!(needed > 6),
        other => panic!("expected too few frames, got {other:?}"),
    }
}

#[test]
fn frames_whose_lines_all_pass_near_the_centre_do_not_determine_k1() {
    // A ruler of 4 mm pitch, one mark in view, its edge through the image
    // centre and the mark within 0.1 mm of it: both lines are radial, and
    // a radial line stays straight under any radial distortion.
    let ruler = RulerSpec {
        pitch_mm: 4.0,
        ..RulerSpec::default()
    };
    let plain = Camera::default();
    let through = lens(-0.8);
    let scenes: Vec<RulerScene> = (0..12)
        .map(|k| {
            let mut s = scene(&plain, &ruler, 8000 + k, [0.0, 0.0]);
            let theta = s.angle_deg.to_radians();
            let along = 100.0 * (k as f64 / 5.5 - 1.0);
            let c = plain.field_um();
            s.intersection_px = plain.to_px(
                0.5 * c[0] + along * theta.cos(),
                0.5 * c[1] + along * theta.sin(),
            );
            s
        })
        .collect();
    let frames = measured_with(&through, &plain, &ruler, &scenes);
    assert_eq!(frames.len(), 12, "every frame measured");
    match calibrate(&frames, &plain, &ruler) {
        Err(CalibrationError::NotDetermined { sigma_px, limit_px }) => {
            eprintln!(
                "lines through the centre: corner shift σ {sigma_px:.3} px (limit {limit_px} px)"
            );
            assert!(sigma_px > 4.0 * limit_px, "far from determined");
        }
        other => panic!("expected not determined, got {other:?}"),
    }
}
