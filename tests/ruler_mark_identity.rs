//! The reported centre mark is the graduation whose centre line meets the
//! edge nearest the foot of the image centre on the edge — never a
//! neighbour: frames whose nearest graduation is cut by the border to a
//! stub, faded to a third of its contrast or missing either report exactly
//! that graduation or fail with a typed error.

use std::collections::BTreeMap;

use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::{FrameError, FrameMeasurement, measure};
use straightedge::synth::artifacts::{Artifact as Case, scene};
use straightedge::synth::ruler::{RulerTruth, render};

mod common;
use common::variant;

/// A reported intersection within this distance of the truth's nearest
/// graduation (px) is that graduation, measured as well as the regression
/// set (worst 0.026 px there; a short stub's line is less certain).
const SAME_MARK_PX: f64 = 0.05;

/// Frames per case.
const FRAMES: u64 = 50;

/// How one frame came out.
enum Outcome {
    Passed,
    Failed(String),
    Wrong(String),
}

fn outcome(
    truth: &RulerTruth,
    r: &Result<FrameMeasurement, FrameError>,
    ruler: &RulerSpec,
) -> Outcome {
    let m = match r {
        Err(e) => return Outcome::Failed(variant(e)),
        Ok(m) => m,
    };
    let near = &truth.nearest;
    let err = [0, 1].map(|i| m.intersection_px[i] - near.intersection_px[i]);
    if err[0].hypot(err[1]) > SAME_MARK_PX || m.centre.k != 0 {
        return Outcome::Wrong(format!(
            "{err:?} from the nearest graduation, k {}",
            m.centre.k
        ));
    }
    // Every mark's number agrees with where it meets the edge.
    let pitch = ruler.pitch_mm * 1000.0;
    let t = truth.edge.direction_um;
    for mk in &m.marks {
        let s = (mk.intersection_um[0] - near.intersection_um[0]) * m.along_um[0]
            + (mk.intersection_um[1] - near.intersection_um[1]) * m.along_um[1];
        if (s - mk.k as f64 * pitch).abs() > 0.1 * pitch
            || (t[0] * m.along_um[0] + t[1] * m.along_um[1]).abs() < 0.99
        {
            return Outcome::Wrong(format!("mark k {} lies {s:.0} µm along the edge", mk.k));
        }
    }
    Outcome::Passed
}

/// Passed, failed with a typed error (by variant) and wrong, over the case.
fn run(case: Case, first_seed: u64) -> (usize, BTreeMap<String, usize>, Vec<String>) {
    let (camera, ruler) = (Camera::default(), RulerSpec::default());
    let outcomes: Vec<(u64, Outcome)> = (first_seed..first_seed + FRAMES)
        .into_par_iter()
        .map(|seed| {
            let s = scene(&camera, &ruler, case, seed);
            let (img, truth) = render(&camera, &ruler, &s).unwrap();
            let r = measure(&img, &camera, &ruler);
            (seed, outcome(&truth, &r, &ruler))
        })
        .collect();
    let (mut passed, mut failed, mut wrong) = (0, BTreeMap::new(), Vec::new());
    for (seed, o) in outcomes {
        match o {
            Outcome::Passed => passed += 1,
            Outcome::Failed(v) => *failed.entry(v).or_insert(0) += 1,
            Outcome::Wrong(w) => wrong.push(format!("seed {seed}: {w}")),
        }
    }
    let n_failed: usize = failed.values().sum();
    println!(
        "{case:?}: {FRAMES} frames, {passed} passed, {n_failed} failed typed {failed:?}, {} wrong",
        wrong.len()
    );
    (passed, failed, wrong)
}

#[test]
fn centre_mark_is_the_nearest_graduation_or_the_frame_fails() {
    let cases = [
        (Case::CentreStub, 10_000),
        (Case::CentreFaded, 20_000),
        (Case::CentreMissing, 30_000),
        (Case::FadedBetweenNeighbours, 40_000),
        (Case::MissingBetweenNeighbours, 50_000),
        (Case::AnyPhase, 60_000),
    ];
    for (case, seed) in cases {
        let (passed, failed, wrong) = run(case, seed);
        assert!(wrong.is_empty(), "{case:?}: wrong marks {wrong:?}");
        let centre_mark_errors = [
            "CentreMarkOutside",
            "CentreMarkStub",
            "CentreMarkNotFound",
            "CentreMarkUnfit",
            "CentreMarkOffCentre",
        ];
        match case {
            Case::AnyPhase => assert_eq!(passed as u64, FRAMES, "{failed:?}"),
            Case::CentreStub => {}
            _ => assert!(
                failed
                    .keys()
                    .all(|v| centre_mark_errors.contains(&v.as_str())),
                "{case:?}: {failed:?}"
            ),
        }
    }
}
