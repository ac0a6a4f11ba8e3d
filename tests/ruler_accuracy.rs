//! Accuracy of the frame measurement on honest synthetic frames (exact area
//! coverage, PSF on a 4×4 fine grid, shot and read noise, 8-bit rounding),
//! against the renderer's truth and bounds computed here.

use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::{FrameMeasurement, measure};
use straightedge::synth::ruler::{
    PsfKind, RulerScene, RulerTruth, SceneRanges, random_scene, render,
};

mod common;
use common::{BoundRatio, centre_mark_offset, edge_offset, errors, stats};

fn run(scenes: &[RulerScene]) -> Vec<(RulerTruth, FrameMeasurement)> {
    common::measure_all(scenes)
}

/// The intersection errors along the true edge (the centre mark line's
/// error) and across it (the edge line's), in µm.
fn along_across(results: &[(RulerTruth, FrameMeasurement)]) -> (Vec<f64>, Vec<f64>) {
    results
        .iter()
        .map(|(t, m)| {
            let d = t.edge.direction_um;
            let e = [
                m.intersection_um[0] - t.intersection_um[0],
                m.intersection_um[1] - t.intersection_um[1],
            ];
            (d[0] * e[0] + d[1] * e[1], -d[1] * e[0] + d[0] * e[1])
        })
        .unzip()
}

#[test]
fn heavy_blur_near_the_pixel_axes_has_no_bias() {
    // A defocused view (Gaussian σ 4.8 px, 20.6 µm: about the rich
    // design's worst) with the edge 9–11° off the rows and the columns, where a
    // tilted scan window reaches furthest along a mark for its width: a
    // mark fitted close to the blurred edge read 0.020 px along the edge
    // here, of opposite sign on the two axes.
    // At 44–46° the along spread is large (0.05 px) and only the across
    // bias is bounded: the blurred marks' sides moved the edge 0.0057 px
    // there.
    let camera = Camera::default();
    for (angles, first, along_bounded) in [
        ([9.0, 11.0], 5000, true),
        ([79.0, 81.0], 6000, true),
        ([44.0, 46.0], 7000, false),
    ] {
        let ranges = SceneRanges {
            blur_px: [4.8, 4.8],
            angle_deg: angles,
            offset_px: 20.0,
            gradient_per_mm: 0.01,
            ..SceneRanges::default()
        };
        let scenes: Vec<RulerScene> = (0..60)
            .map(|k| random_scene(&camera, &ranges, first + k))
            .collect();
        // At 45° a frame may fail (the edge's lines at that slant and
        // blur); the others must be unbiased.
        let each = common::measure_each(&scenes);
        let failed: Vec<String> = (each.iter().zip(&scenes))
            .filter_map(|(r, s)| r.as_ref().err().map(|e| format!("seed {}: {e}", s.seed)))
            .collect();
        assert!(
            failed.is_empty() || (!along_bounded && failed.len() <= 3),
            "{failed:?}"
        );
        let measured: Vec<_> = each.into_iter().flatten().collect();
        let (along, across) = along_across(&measured);
        let (sa, sc) = (stats(&along), stats(&across));
        // The standard error of the mean.
        let se = |s: &common::Stats| s.spread / (along.len() as f64).sqrt();
        eprintln!(
            "blur 4.8 px at {angles:?}°, {} failed: along bias {:+.4} ± {:.4} µm, across {:+.4} ± {:.4} µm",
            failed.len(),
            sa.bias,
            se(&sa),
            sc.bias,
            se(&sc)
        );
        // Along 0.008 px (0.034 µm), across 0.0035 px (0.015 µm): about
        // three standard errors of the mean of 60 each, and under half the
        // biases the fixed clearance gave.
        assert!(
            !along_bounded || sa.bias.abs() <= 0.034,
            "along {}",
            sa.bias
        );
        assert!(sc.bias.abs() <= 0.015, "across {}", sc.bias);
    }
}

#[test]
fn regression_set_of_240_frames() {
    let camera = Camera::default();
    let scenes: Vec<RulerScene> = (0..240)
        .map(|s| random_scene(&camera, &SceneRanges::default(), s))
        .collect();
    let results = run(&scenes);
    let (eu, ev) = errors(&results);
    // Also along the edge (the mark line's error) and across it (the
    // edge line's), in µm.
    let (along, across) = along_across(&results);
    let (sa, sc) = (stats(&along), stats(&across));
    eprintln!(
        "along the edge (µm): bias {:+.4} spread {:.4}; across: bias {:+.4} spread {:.4}",
        sa.bias, sa.spread, sc.bias, sc.spread
    );
    let (su, sv) = (stats(&eu), stats(&ev));
    eprintln!(
        "intersection error (px): u bias {:+.4} spread {:.4} rms {:.4} max {:.4}; v bias {:+.4} spread {:.4} rms {:.4} max {:.4}",
        su.bias, su.spread, su.rms, su.max, sv.bias, sv.spread, sv.rms, sv.max
    );
    assert!(su.rms <= 0.01 && sv.rms <= 0.01, "RMS per axis ≤ 0.01 px");
    assert!(su.max <= 0.04 && sv.max <= 0.04, "max ≤ 0.04 px");

    // Line offsets against the bound, computed per frame from the scene.
    let (mut edge, mut mark) = (BoundRatio::default(), BoundRatio::default());
    let mut mags = Vec::new();
    for (t, m) in &results {
        edge.add(edge_offset(t, m, &camera));
        mark.add(centre_mark_offset(t, m, &camera));
        // The bound is per line used: a fit that used few lines would get a
        // loose bound, so check that the lines that are there are used.
        let s = &t.scene;
        assert!(m.centre.line.points_used >= 40, "seed {}", s.seed);
        assert!(m.edge.points_used >= 150, "seed {}", s.seed);
        if let Some(mag) = m.magnification {
            mags.push(mag);
        }
    }
    let (edge_ratio, mark_ratio) = (edge.ratio(), mark.ratio());
    eprintln!(
        "line offset RMS / Cramér–Rao bound: edge {edge_ratio:.2}, centre mark {mark_ratio:.2}"
    );
    assert!(edge_ratio <= 1.5 && mark_ratio <= 1.5);
    // Magnification: the truth is the nominal 2.0 here.
    assert!(mags.len() >= 200);
    let worst = mags
        .iter()
        .fold(0.0f64, |w, m| w.max((m / 2.0 - 1.0).abs()));
    eprintln!("magnification: worst relative error {:.2e}", worst);
    assert!(worst <= 5e-4, "within 0.05 %");
}

#[test]
fn noise_free_phase_sweep_has_no_bias() {
    let camera = Camera::default();
    let mut scenes = Vec::new();
    for (angle, axis) in [(3.0, 0usize), (3.0, 1), (-28.0, 0), (62.0, 1)] {
        for k in 0..40 {
            let mut s = RulerScene::centred(&camera);
            s.angle_deg = angle;
            s.read_noise_dn = 0.0;
            s.electrons_per_dn = 0.0;
            s.intersection_px[axis] += k as f64 / 40.0;
            s.seed = k;
            scenes.push(s);
        }
    }
    let results = run(&scenes);
    let (eu, ev) = errors(&results);
    let (su, sv) = (stats(&eu), stats(&ev));
    eprintln!(
        "phase sweep (px): u bias {:+.5} max {:.5}; v bias {:+.5} max {:.5}",
        su.bias, su.max, sv.bias, sv.max
    );
    assert!(
        su.max <= 0.003 && sv.max <= 0.003,
        "bias ≤ 0.003 px at every phase"
    );
}

/// Least-squares fit of `a0 + Σₖ₌₁³ (aₖ cos 2πkφ + bₖ sin 2πkφ)` to errors
/// at phases φ (px): the smooth, periodic part of the error, i.e. the bias.
fn harmonic_bias(phases: &[f64], errors: &[f64]) -> f64 {
    let basis = |phi: f64| -> Vec<f64> {
        let mut b = vec![1.0];
        for k in 1..=3 {
            let w = 2.0 * std::f64::consts::PI * k as f64 * phi;
            b.push(w.cos());
            b.push(w.sin());
        }
        b
    };
    let a = nalgebra::DMatrix::from_fn(phases.len(), 7, |i, j| basis(phases[i])[j]);
    let y = nalgebra::DVector::from_column_slice(errors);
    let coef = a.clone().svd(true, true).solve(&y, 1e-12).unwrap();
    (0..400)
        .map(|i| {
            let b = basis(i as f64 / 400.0);
            b.iter()
                .zip(coef.iter())
                .map(|(x, c)| x * c)
                .sum::<f64>()
                .abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn phase_bias_at_axis_aligned_and_diagonal_angles() {
    // Lines parallel to the pixel grid sample one phase on every row, so
    // noise-free 8-bit frames carry the same rounding error on every line
    // (up to 0.011 px at 0°: information rounding has removed, not a bias
    // of the estimator). The bias is the expectation: measured here with
    // 0.6 DN of read noise to dither the rounding, 3 seeds per phase, and
    // the periodic part of the error against phase fitted with three
    // harmonics.
    let camera = Camera::default();
    let mut scenes = Vec::new();
    let mut phases = Vec::new();
    for (angle, axis) in [(0.0, 1usize), (90.0, 0), (45.0, 0)] {
        for k in 0..40 {
            for seed in 0..3 {
                let mut s = RulerScene::centred(&camera);
                s.angle_deg = angle;
                s.read_noise_dn = 0.6;
                s.electrons_per_dn = 0.0;
                s.intersection_px[axis] += k as f64 / 40.0;
                s.seed = 7000 + 100 * k + seed;
                scenes.push(s);
                phases.push(k as f64 / 40.0);
            }
        }
    }
    let results = run(&scenes);
    let (eu, ev) = errors(&results);
    for (i, angle) in [0.0, 90.0, 45.0].iter().enumerate() {
        let r = i * 120..(i + 1) * 120;
        let (bu, bv) = (
            harmonic_bias(&phases[r.clone()], &eu[r.clone()]),
            harmonic_bias(&phases[r.clone()], &ev[r]),
        );
        eprintln!("angle {angle}°: largest bias over the phase: u {bu:.4} px, v {bv:.4} px");
        assert!(bu <= 0.003 && bv <= 0.003, "bias ≤ 0.003 px at {angle}°");
    }
}

#[test]
fn defocus_disk_psf() {
    // A blur the measurement does not model: uniform disks of 1.6–3 px.
    let camera = Camera::default();
    let ranges = SceneRanges {
        blur_px: [1.6, 3.0],
        psf: PsfKind::Disk,
        ..SceneRanges::default()
    };
    let scenes: Vec<RulerScene> = (0..30)
        .map(|s| random_scene(&camera, &ranges, 1000 + s))
        .collect();
    let (eu, ev) = errors(&run(&scenes));
    let (su, sv) = (stats(&eu), stats(&ev));
    eprintln!(
        "defocus disk (px): u bias {:+.4} spread {:.4} rms {:.4}; v bias {:+.4} spread {:.4} rms {:.4}",
        su.bias, su.spread, su.rms, sv.bias, sv.spread, sv.rms
    );
    assert!(su.rms <= 0.02 && sv.rms <= 0.02);
}

#[test]
fn displacement_between_two_frames() {
    let camera = Camera::default();
    let mut scenes = Vec::new();
    let mut shifts = Vec::new();
    for k in 0..30u64 {
        let a = random_scene(&camera, &SceneRanges::default(), 2000 + k);
        let mut b = a.clone();
        // The same ruler moved by a known sub-pixel amount, fresh noise.
        let shift = [
            ((k * 37) % 100) as f64 / 23.0 - 2.1,
            ((k * 53) % 100) as f64 / 31.0 - 1.6,
        ];
        b.intersection_px = [
            a.intersection_px[0] + shift[0],
            a.intersection_px[1] + shift[1],
        ];
        b.seed = a.seed + 10_000;
        scenes.push(a);
        scenes.push(b);
        shifts.push(shift);
    }
    let results = run(&scenes);
    let (mut du, mut dv) = (Vec::new(), Vec::new());
    for (pair, shift) in results.chunks(2).zip(&shifts) {
        let (ma, mb) = (&pair[0].1, &pair[1].1);
        du.push(mb.intersection_px[0] - ma.intersection_px[0] - shift[0]);
        dv.push(mb.intersection_px[1] - ma.intersection_px[1] - shift[1]);
    }
    let (su, sv) = (stats(&du), stats(&dv));
    eprintln!(
        "displacement error (px): u rms {:.4}, v rms {:.4}",
        su.rms, sv.rms
    );
    assert!(su.rms <= 0.02 && sv.rms <= 0.02);
}

#[test]
fn magnification_is_measured_not_assumed() {
    // Frames made through a 2.03× lens, measured with the nominal 2.0×.
    let nominal = Camera::default();
    let actual = Camera {
        magnification: 2.03,
        ..Camera::default()
    };
    let ruler = RulerSpec::default();
    let mags: Vec<f64> = (0..12u64)
        .into_par_iter()
        .map(|k| {
            let s = random_scene(&actual, &SceneRanges::default(), 3000 + k);
            let (img, _) = render(&actual, &ruler, &s).unwrap();
            measure(&img, &nominal, &ruler)
                .unwrap()
                .magnification
                .unwrap()
        })
        .collect();
    for m in &mags {
        assert!((m / 2.03 - 1.0).abs() <= 5e-4, "measured {m}");
    }
}

#[test]
fn foreshortened_views_measure_like_square_ones() {
    // An oblique view images the plate affinely: across the ruler by β
    // (the cosine of the tilt about its direction), the marks skewed by s,
    // along it by α. Edge and mark lines stay lines and their intersection
    // is still the image of the mark's foot; the mark spacing scales by α.
    // (The measurement looks for marks square to the edge: skewed by 8°
    // they still measure within 0.015 px, at 15° the centre mark is not
    // found. A square view skews them by ~1e-4 rad.)
    use straightedge::synth::ruler::Foreshortening;
    let camera = Camera::default();
    let mut scenes = Vec::new();
    for (k, (alpha, beta, skew)) in [
        (1.0, 0.996, 0.0),
        (1.0, 0.9, 0.0),
        (1.0, 0.996, 0.5),
        (1.0, 0.97, 5.0),
        (0.95, 1.0, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        for (j, angle) in [0.0, 30.0, 93.0].into_iter().enumerate() {
            let mut s = RulerScene::centred(&camera);
            s.angle_deg = angle;
            s.intersection_px[0] += 13.3;
            s.intersection_px[1] -= 7.7;
            s.seed = (10 * k + j) as u64;
            s.foreshortening = Foreshortening {
                along_scale: alpha,
                into_scale: beta,
                skew_deg: skew,
            };
            scenes.push(s);
        }
    }
    for ((t, m), s) in run(&scenes).iter().zip(&scenes) {
        let e = [
            m.intersection_px[0] - t.intersection_px[0],
            m.intersection_px[1] - t.intersection_px[1],
        ];
        let f = s.foreshortening;
        let mag = m.magnification.unwrap();
        eprintln!(
            "α {} β {} s {}° at {}°: error {:.4} {:.4} px, magnification {mag:.5}",
            f.along_scale, f.into_scale, f.skew_deg, s.angle_deg, e[0], e[1]
        );
        // Within half the square regression set's bound on the worst
        // frame (0.04 px).
        assert!(e[0].abs() <= 0.02 && e[1].abs() <= 0.02, "{e:?}");
        let expect = camera.magnification * f.along_scale;
        assert!((mag - expect).abs() <= 2e-4 * expect, "{mag} vs {expect}");
    }
}
