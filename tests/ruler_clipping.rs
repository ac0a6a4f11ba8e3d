//! Over-exposure and specular glints: clipped pixels are kept out of the
//! fits, so the intersection stays accurate and its σ honest; a frame whose
//! edge or centre mark is mostly clipped fails with `FrameError::Clipped`.
//!
//! Two seeded sets on the regression scenes (tests/ruler_accuracy.rs),
//! `Artifact::Glints` and `Artifact::OverExposed` (see
//! `straightedge::synth::artifacts`).

use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::{FrameError, FrameMeasurement, measure};
use straightedge::synth::artifacts::{self, Artifact};
use straightedge::synth::ruler::{RulerScene, RulerTruth, render};

mod common;
use common::stats;

/// Frames per set.
const FRAMES: u64 = 80;

/// The bounds: RMS(error/σ) per axis, and RMS error (px).
const MAX_RMS_Z: f64 = 1.5;
const MAX_RMS_PX: f64 = 0.02;

type Outcome = (
    RulerScene,
    RulerTruth,
    Result<FrameMeasurement, FrameError>,
    f64,
);

fn run(set: Artifact, seed0: u64) -> Vec<Outcome> {
    let (camera, ruler) = (Camera::default(), RulerSpec::default());
    (0..FRAMES)
        .into_par_iter()
        .map(|i| {
            let s = artifacts::scene(&camera, &ruler, set, seed0 + i);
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
    for (set, seed0) in [(Artifact::Glints, 70_000), (Artifact::OverExposed, 71_000)] {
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
