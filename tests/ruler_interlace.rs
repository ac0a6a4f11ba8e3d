//! Interlaced frames: a CCIR camera exposes the even rows (field 1) and the
//! odd rows (field 2) 20 ms apart, and a vibrating head shows the ruler
//! shifted between them. The regression set's scenes (random angle over the
//! full turn, position, blur, contrast, gradient, noise) with the odd rows
//! shifted by 0.1–0.5 px in a random direction; the truth is the midpoint
//! between the fields and the shift the renderer drew.

use std::sync::OnceLock;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::batch::{FrameResult, Outcome, results_csv};
use straightedge::ruler::{Frame, FrameMeasurement, measure, measure_with_field_offset};
use straightedge::synth::ruler::{
    Interlace, RulerScene, RulerTruth, SceneRanges, random_scene, render,
};

mod common;
use common::{errors, stats};

/// Frames of each set (interlaced, and the same scenes progressive).
const FRAMES: u64 = 120;

/// Magnitudes of the field offset drawn (px).
const OFFSET_PX: [f64; 2] = [0.1, 0.5];

/// Honest σ (the issue): RMS(error / σ) at most this per axis.
const MAX_NORMALISED_RMS: f64 = 1.5;

/// Accuracy (the issue): RMS error per axis at most this (px), or this
/// factor times the same scenes' progressive figure.
const MAX_RMS_PX: f64 = 0.01;
const MAX_RMS_FACTOR: f64 = 1.5;

/// The field offset is within this many of its own σ of the truth...
const OFFSET_WITHIN_SIGMAS: f64 = 4.0;

/// ...in at least this fraction of the frames, per axis (a normal
/// distribution has 99.994 % within 4σ).
const OFFSET_WITHIN_FRACTION: f64 = 0.99;

/// The regression set's scene `seed` with a field offset of random
/// direction and a magnitude within [`OFFSET_PX`].
fn interlaced(camera: &Camera, seed: u64) -> RulerScene {
    let mut s = random_scene(camera, &SceneRanges::default(), 5000 + seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x1a7e_71ace);
    let r = rng.random_range(OFFSET_PX[0]..OFFSET_PX[1]);
    let phi = rng.random_range(0.0..std::f64::consts::TAU);
    s.interlace = Some(Interlace {
        field_offset_px: [r * phi.cos(), r * phi.sin()],
    });
    s
}

fn run(scenes: &[RulerScene]) -> Vec<(RulerTruth, FrameMeasurement)> {
    common::measure_all(scenes)
}

/// The interlaced set, measured once for all tests.
fn interlaced_set() -> &'static [(RulerTruth, FrameMeasurement)] {
    static SET: OnceLock<Vec<(RulerTruth, FrameMeasurement)>> = OnceLock::new();
    SET.get_or_init(|| {
        let camera = Camera::default();
        let scenes: Vec<RulerScene> = (0..FRAMES).map(|s| interlaced(&camera, s)).collect();
        run(&scenes)
    })
}

/// The same scenes without interlace.
fn progressive_set() -> &'static [(RulerTruth, FrameMeasurement)] {
    static SET: OnceLock<Vec<(RulerTruth, FrameMeasurement)>> = OnceLock::new();
    SET.get_or_init(|| {
        let camera = Camera::default();
        let scenes: Vec<RulerScene> = (0..FRAMES)
            .map(|s| RulerScene {
                interlace: None,
                ..interlaced(&camera, s)
            })
            .collect();
        run(&scenes)
    })
}

/// RMS of error / σ of the intersection along u and v.
fn normalised(results: &[(RulerTruth, FrameMeasurement)]) -> [f64; 2] {
    let (eu, ev) = errors(results);
    [(0, eu), (1, ev)].map(|(k, e)| {
        let z: Vec<f64> = e
            .iter()
            .zip(results)
            .map(|(e, (_, m))| e / m.sigma_px[k])
            .collect();
        stats(&z).rms
    })
}

/// Per axis: the field offset's errors against `truth` (px) and the same
/// in units of the reported σ.
fn offset_errors(
    results: &[(RulerTruth, FrameMeasurement)],
    truth: impl Fn(&RulerTruth) -> [f64; 2],
) -> [(Vec<f64>, Vec<f64>); 2] {
    [0, 1].map(|k| {
        results
            .iter()
            .map(|(t, m)| {
                let e = m.field_offset_px[k] - truth(t)[k];
                (e, e / m.field_offset_sigma_px[k])
            })
            .unzip()
    })
}

/// Fraction of `z` within [`OFFSET_WITHIN_SIGMAS`].
fn within(z: &[f64]) -> f64 {
    z.iter().filter(|z| z.abs() <= OFFSET_WITHIN_SIGMAS).count() as f64 / z.len() as f64
}

#[test]
fn interlaced_frames_measure_the_midpoint_with_an_honest_sigma() {
    let (results, plain) = (interlaced_set(), progressive_set());
    let (eu, ev) = errors(results);
    let (su, sv) = (stats(&eu), stats(&ev));
    let (pu, pv) = errors(plain);
    let (pu, pv) = (stats(&pu), stats(&pv));
    let [zu, zv] = normalised(results);
    eprintln!(
        "interlaced (px): u bias {:+.4} rms {:.4} max {:.4}, v bias {:+.4} rms {:.4} max {:.4}; RMS(error/σ) u {zu:.2} v {zv:.2}",
        su.bias, su.rms, su.max, sv.bias, sv.rms, sv.max
    );
    eprintln!(
        "same scenes progressive (px): u rms {:.4} max {:.4}, v rms {:.4} max {:.4}",
        pu.rms, pu.max, pv.rms, pv.max
    );
    let mean_sigma = |set: &[(RulerTruth, FrameMeasurement)], k: usize| {
        set.iter().map(|(_, m)| m.sigma_px[k]).sum::<f64>() / set.len() as f64
    };
    let [pz_u, pz_v] = normalised(plain);
    eprintln!(
        "mean σ (px): interlaced {:.4} / {:.4}, progressive {:.4} / {:.4}; progressive RMS(error/σ) {pz_u:.2} / {pz_v:.2}",
        mean_sigma(results, 0),
        mean_sigma(results, 1),
        mean_sigma(plain, 0),
        mean_sigma(plain, 1)
    );
    assert!(zu <= MAX_NORMALISED_RMS && zv <= MAX_NORMALISED_RMS);
    assert!(su.rms <= MAX_RMS_PX && sv.rms <= MAX_RMS_PX);
    assert!(su.rms <= MAX_RMS_FACTOR * pu.rms && sv.rms <= MAX_RMS_FACTOR * pv.rms);
    assert!(results.iter().all(|(_, m)| m.field_offset_corrected));
}

#[test]
fn the_field_offset_is_measured_within_its_sigma() {
    let results = interlaced_set();
    let truth = |t: &RulerTruth| t.field_offset_px.unwrap();
    for (k, (e, z)) in offset_errors(results, truth).iter().enumerate() {
        let (s, sz) = (stats(e), stats(z));
        let sigma = results
            .iter()
            .map(|(_, m)| m.field_offset_sigma_px[k])
            .sum::<f64>()
            / results.len() as f64;
        eprintln!(
            "field offset {}: error bias {:+.4} rms {:.4} max {:.4} px, mean σ {sigma:.4} px; error/σ rms {:.2} max {:.2}, within 4σ {:.1} %",
            ["u", "v"][k],
            s.bias,
            s.rms,
            s.max,
            sz.rms,
            sz.max,
            100.0 * within(z)
        );
        assert!(within(z) >= OFFSET_WITHIN_FRACTION);
        assert!(sz.rms <= MAX_NORMALISED_RMS);
    }
}

#[test]
fn progressive_frames_show_no_field_offset() {
    let results = progressive_set();
    for (k, (_, z)) in offset_errors(results, |_| [0.0; 2]).iter().enumerate() {
        let sz = stats(z);
        eprintln!(
            "progressive field offset {} / σ: bias {:+.2} rms {:.2} max {:.2}",
            ["u", "v"][k],
            sz.bias,
            sz.rms,
            sz.max
        );
        assert!(within(z) >= OFFSET_WITHIN_FRACTION);
        assert!(sz.rms <= MAX_NORMALISED_RMS);
    }
    // Significant beyond 5σ: a progressive frame is measured as before.
    assert!(results.iter().all(|(_, m)| !m.field_offset_corrected));
}

#[test]
fn the_correction_s_own_error_is_negligible_in_sigma() {
    // The intersection moves little with the offset taken out: measured by
    // finite differences, taking out the estimate plus its σ along u, then
    // along v. A shift of a tenth of the intersection's σ adds 1 % to its
    // variance, which the reported σ may leave out.
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    let moves: Vec<[f64; 2]> = (0..30)
        .into_par_iter()
        .flat_map_iter(|seed| {
            let (img, _) = render(&camera, &ruler, &interlaced(&camera, seed)).unwrap();
            let m = measure(&img, &camera, &ruler).unwrap();
            let (d, s) = (m.field_offset_px, m.field_offset_sigma_px);
            [[d[0] + s[0], d[1]], [d[0], d[1] + s[1]]].map(|moved| {
                let n = measure_with_field_offset(&Frame::from_gray8(&img), &camera, &ruler, moved)
                    .unwrap();
                [0, 1].map(|k| (n.intersection_px[k] - m.intersection_px[k]) / m.sigma_px[k])
            })
        })
        .collect();
    let (mu, mv): (Vec<f64>, Vec<f64>) = moves.iter().map(|m| (m[0], m[1])).unzip();
    let (su, sv) = (stats(&mu), stats(&mv));
    eprintln!(
        "intersection moved by the offset's σ, in its own σ: u rms {:.3} max {:.3}, v rms {:.3} max {:.3}",
        su.rms, su.max, sv.rms, sv.max
    );
    assert!(su.rms <= 0.1 && sv.rms <= 0.1);
}

#[test]
fn a_known_field_offset_is_taken_out_as_given() {
    // The true offset given: the frame shows only what is left of it.
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    for seed in 0..6 {
        let (img, truth) = render(&camera, &ruler, &interlaced(&camera, seed)).unwrap();
        let d = truth.field_offset_px.unwrap();
        let m = measure_with_field_offset(&Frame::from_gray8(&img), &camera, &ruler, d).unwrap();
        assert!(m.field_offset_corrected);
        for (k, dk) in d.into_iter().enumerate() {
            let z = (m.intersection_px[k] - truth.intersection_px[k]) / m.sigma_px[k];
            let zf = (m.field_offset_px[k] - dk) / m.field_offset_sigma_px[k];
            assert!(
                z.abs() <= OFFSET_WITHIN_SIGMAS && zf.abs() <= OFFSET_WITHIN_SIGMAS,
                "{z} {zf}"
            );
        }
    }
    let (img, _) = render(&camera, &ruler, &interlaced(&camera, 0)).unwrap();
    assert!(
        measure_with_field_offset(&Frame::from_gray8(&img), &camera, &ruler, [f64::NAN, 0.0])
            .is_err()
    );
}

#[test]
fn an_offset_that_could_not_be_estimated_is_empty_in_the_csv() {
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    let (img, _) = render(&camera, &ruler, &interlaced(&camera, 1)).unwrap();
    let mut m = measure(&img, &camera, &ruler).unwrap();
    let measured = results_csv(&[FrameResult {
        frame: "a.png".into(),
        outcome: Outcome::Ok {
            measurement: Box::new(m.clone()),
        },
    }]);
    m.field_offset_px = [f64::NAN; 2];
    m.field_offset_sigma_px = [f64::NAN; 2];
    m.field_offset_corrected = false;
    let unknown = results_csv(&[FrameResult {
        frame: "b.png".into(),
        outcome: Outcome::Ok {
            measurement: Box::new(m),
        },
    }]);
    let rows = |text: &str| -> Vec<Vec<String>> {
        text.lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let (a, b) = (rows(&measured), rows(&unknown));
    let col = |name: &str| a[0].iter().position(|c| c == name).unwrap();
    for name in [
        "field_offset_u_px",
        "field_offset_v_px",
        "sigma_field_offset_u_px",
        "sigma_field_offset_v_px",
    ] {
        assert!(a[1][col(name)].parse::<f64>().is_ok(), "{name}");
        assert_eq!(b[1][col(name)], "", "{name}");
    }
    assert_eq!(a[1][col("field_offset_corrected")], "true");
    assert_eq!(b[1][col("field_offset_corrected")], "false");
}
