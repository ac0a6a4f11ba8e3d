//! The artifact regression set: every artifact of a real camera and ruler
//! (`straightedge::synth::artifacts`) on seeded regression frames, in one
//! table (docs/MEASUREMENT.md): per artifact the frames measured and
//! rejected, the wrong-mark count (must be 0), the RMS and largest error
//! and RMS(error/σ) per axis.
//!
//! Run with `--nocapture` to print the table as Markdown.

use std::collections::BTreeMap;

use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::measure;
use straightedge::synth::artifacts::{self, Artifact};
use straightedge::synth::ruler::render;

mod common;
use common::{stats, variant};

/// Frames per artifact.
const FRAMES: u64 = 30;

/// First seed: apart from the other tests' sets.
const FIRST_SEED: u64 = 90_000;

/// Bounds every artifact's measured frames must meet: RMS(error/σ) per axis
/// (issue 11's honesty bar) and RMS error (px, its clipping bar).
const MAX_RMS_Z: f64 = 1.5;
const MAX_RMS_PX: f64 = 0.02;

/// The clean row keeps the regression set's bar (px RMS per axis).
const CLEAN_RMS_PX: f64 = 0.01;

/// One artifact's row.
#[derive(Default)]
struct Row {
    err: [Vec<f64>; 2],
    z: [Vec<f64>; 2],
    rejected: BTreeMap<String, usize>,
    wrong: Vec<String>,
}

fn row(artifact: Artifact) -> Row {
    let (base, ruler) = (Camera::default(), RulerSpec::default());
    let pitch_px = ruler.pitch_mm * 1000.0 / base.pixel_um()[0];
    let results: Vec<_> = (FIRST_SEED..FIRST_SEED + FRAMES)
        .into_par_iter()
        .map(|seed| {
            // A distorting lens is known to the measurement (camera file).
            let camera = artifacts::camera(artifact, &base, seed);
            let s = artifacts::scene(&camera, &ruler, artifact, seed);
            let (img, truth) = render(&camera, &ruler, &s).unwrap();
            let img = artifacts::recorded(artifact, img, seed).unwrap();
            (seed, truth, measure(&img, &camera, &ruler))
        })
        .collect();
    let mut r = Row::default();
    for (seed, truth, m) in results {
        match m {
            Err(e) => *r.rejected.entry(variant(&e)).or_insert(0) += 1,
            Ok(m) => {
                let near = truth.nearest.intersection_px;
                let e = [0, 1].map(|i| m.intersection_px[i] - near[i]);
                // Nearer another graduation than the truth's nearest.
                if e[0].hypot(e[1]) > 0.5 * pitch_px * 0.9 || m.centre.k != 0 {
                    r.wrong.push(format!("seed {seed}: {e:?}"));
                    continue;
                }
                for (i, ei) in e.into_iter().enumerate() {
                    r.err[i].push(ei);
                    r.z[i].push(ei / m.sigma_px[i]);
                }
            }
        }
    }
    r
}

#[test]
fn every_artifact_in_one_table() {
    let mut table = vec![
        "| artifact | measured | rejected (by error) | wrong mark | RMS u / v (px) | max u / v (px) | RMS(error/σ) u / v |".to_string(),
        "|---|---|---|---|---|---|---|".to_string(),
    ];
    let mut failures = Vec::new();
    for artifact in Artifact::ALL {
        let r = row(artifact);
        let n = r.err[0].len();
        let rejected: usize = r.rejected.values().sum();
        let by = r
            .rejected
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ");
        let (eu, ev, zu, zv) = if n > 0 {
            (
                stats(&r.err[0]),
                stats(&r.err[1]),
                stats(&r.z[0]),
                stats(&r.z[1]),
            )
        } else {
            let empty = stats(&[0.0]);
            (stats(&[0.0]), stats(&[0.0]), stats(&[0.0]), empty)
        };
        table.push(format!(
            "| {artifact:?} | {n} | {rejected}{} | {} | {:.4} / {:.4} | {:.4} / {:.4} | {:.2} / {:.2} |",
            if by.is_empty() { String::new() } else { format!(" ({by})") },
            r.wrong.len(),
            eu.rms,
            ev.rms,
            eu.max,
            ev.max,
            zu.rms,
            zv.rms
        ));
        if !r.wrong.is_empty() {
            failures.push(format!("{artifact:?}: wrong marks {:?}", r.wrong));
        }
        if n >= 10 && (zu.rms > MAX_RMS_Z || zv.rms > MAX_RMS_Z) {
            failures.push(format!(
                "{artifact:?}: RMS(error/σ) {:.2} / {:.2}",
                zu.rms, zv.rms
            ));
        }
        if n > 0 && (eu.rms > MAX_RMS_PX || ev.rms > MAX_RMS_PX) {
            failures.push(format!(
                "{artifact:?}: RMS {:.4} / {:.4} px",
                eu.rms, ev.rms
            ));
        }
        if artifact == Artifact::Clean
            && (rejected > 0 || eu.rms > CLEAN_RMS_PX || ev.rms > CLEAN_RMS_PX)
        {
            failures.push(format!(
                "{artifact:?}: {rejected} rejected, RMS {:.4} / {:.4} px",
                eu.rms, ev.rms
            ));
        }
        if !artifact.attacks_centre_mark()
            && artifact != Artifact::OverExposed
            && n < FRAMES as usize * 9 / 10
        {
            failures.push(format!(
                "{artifact:?}: only {n} of {FRAMES} measured ({by})"
            ));
        }
    }
    println!("{}", table.join("\n"));
    assert!(failures.is_empty(), "{failures:#?}");
}
