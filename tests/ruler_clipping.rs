//! Over-exposure and specular glints: clipped pixels are kept out of the
//! fits, so the intersection stays accurate and its σ honest; a frame whose
//! edge or centre mark is mostly clipped fails with `FrameError::Clipped`.
//!
//! Two seeded sets on the regression scenes (tests/ruler_accuracy.rs):
//! glints — 4 to 10 Gaussian spots of σ 0.8–2.5 px and 80–1500 DN, half of
//! them on the steel within 40 px of the edge or of the centre mark, most
//! saturating — and over-exposure — steel 230–300 DN under a 10 %/mm
//! illumination gradient, so that part of the steel is clipped in most
//! frames and most of it in some.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::{FrameError, FrameMeasurement, measure};
use straightedge::synth::ruler::{
    Glint, RulerScene, RulerTruth, SceneRanges, random_scene, render,
};

mod common;
use common::stats;

/// Frames per set.
const FRAMES: u64 = 80;

/// The bounds: RMS(error/σ) per axis, and RMS error (px).
const MAX_RMS_Z: f64 = 1.5;
const MAX_RMS_PX: f64 = 0.02;

#[derive(Clone, Copy, Debug)]
enum Set {
    Glints,
    OverExposed,
}

fn scene(camera: &Camera, set: Set, seed: u64) -> RulerScene {
    let mut s = random_scene(camera, &SceneRanges::default(), seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0061_1175);
    match set {
        Set::Glints => {
            let theta = s.angle_deg.to_radians();
            let (t, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
            let [pw, ph] = camera.pixel_um();
            // n and t in px per µm step: the pixels are not square.
            let (tn, nn) = ([t[0] / pw, t[1] / ph], [n[0] / pw, n[1] / ph]);
            let p0 = s.intersection_px;
            for k in 0..rng.random_range(4..=10) {
                let at_px = if k % 2 == 0 {
                    // On the steel near the edge or beside the centre mark.
                    let along = rng.random_range(-250.0..250.0);
                    let depth = rng.random_range(20.0..170.0);
                    [
                        p0[0] + along * tn[0] + depth * nn[0],
                        p0[1] + along * tn[1] + depth * nn[1],
                    ]
                } else {
                    [
                        rng.random_range(0.0..camera.size_px[0] as f64),
                        rng.random_range(0.0..camera.size_px[1] as f64),
                    ]
                };
                s.glints.push(Glint {
                    at_px,
                    sigma_px: rng.random_range(0.8..2.5),
                    peak_dn: rng.random_range(80.0..1500.0),
                });
            }
        }
        Set::OverExposed => {
            s.ruler_dn = rng.random_range(230.0..300.0);
            let g: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            s.gradient_per_mm = [0.1 * g.cos(), 0.1 * g.sin()];
        }
    }
    s
}

type Outcome = (
    RulerScene,
    RulerTruth,
    Result<FrameMeasurement, FrameError>,
    f64,
);

fn run(set: Set, seed0: u64) -> Vec<Outcome> {
    let (camera, ruler) = (Camera::default(), RulerSpec::default());
    (0..FRAMES)
        .into_par_iter()
        .map(|i| {
            let s = scene(&camera, set, seed0 + i);
            let (img, truth) = render(&camera, &ruler, &s).unwrap();
            let clipped = img.pixels().filter(|p| p.0[0] == 255).count() as f64
                / (img.width() * img.height()) as f64;
            (s, truth, measure(&img, &camera, &ruler), clipped)
        })
        .collect()
}

#[test]
fn glints_and_over_exposure_keep_sigma_honest() {
    let mut z = [Vec::new(), Vec::new()];
    let mut e = [Vec::new(), Vec::new()];
    let mut with_clipping = 0;
    for (set, seed0) in [(Set::Glints, 70_000), (Set::OverExposed, 71_000)] {
        let (mut ok, mut refused) = (0, 0);
        for (s, truth, m, clipped) in run(set, seed0) {
            match m {
                Ok(m) => {
                    ok += 1;
                    if m.clipped_fraction > 0.0 {
                        with_clipping += 1;
                    }
                    for i in 0..2 {
                        let err = m.intersection_px[i] - truth.intersection_px[i];
                        e[i].push(err);
                        z[i].push(err / m.sigma_px[i]);
                    }
                }
                Err(FrameError::Clipped { fraction, .. }) => {
                    refused += 1;
                    assert!(fraction > 0.5 && clipped > 0.0, "seed {}", s.seed);
                }
                // Most of the frame at full scale: refused before any fit.
                Err(FrameError::Saturated(percent)) => {
                    refused += 1;
                    assert!(percent > 50.0 && clipped > 0.5, "seed {}", s.seed);
                }
                Err(other) => panic!("{set:?} seed {}: {other}", s.seed),
            }
        }
        println!("{set:?}: {ok} measured, {refused} refused as clipped");
    }
    let (zu, zv) = (stats(&z[0]), stats(&z[1]));
    let (eu, ev) = (stats(&e[0]), stats(&e[1]));
    println!(
        "{} frames ({} with lines dropped for clipping): error u rms {:.4} max {:.4}, v rms {:.4} max {:.4} px; \
         error/σ rms u {:.2} v {:.2}",
        e[0].len(),
        with_clipping,
        eu.rms,
        eu.max,
        ev.rms,
        ev.max,
        zu.rms,
        zv.rms
    );
    assert!(e[0].len() >= 100, "only {} frames measured", e[0].len());
    assert!(
        with_clipping >= 50,
        "only {with_clipping} frames met clipping"
    );
    assert!(zu.rms <= MAX_RMS_Z && zv.rms <= MAX_RMS_Z);
    assert!(eu.rms <= MAX_RMS_PX && ev.rms <= MAX_RMS_PX);
}

#[test]
fn fully_over_exposed_steel_is_refused_as_clipped() {
    let camera = Camera::default();
    let mut s = RulerScene::centred(&camera);
    s.ruler_dn = 320.0;
    s.angle_deg = 8.0;
    let (img, _) = render(&camera, &RulerSpec::default(), &s).unwrap();
    match measure(&img, &camera, &RulerSpec::default()) {
        Err(FrameError::Clipped { fraction, .. }) => assert!(fraction > 0.5),
        other => panic!("expected a clipped frame, got {other:?}"),
    }
}
