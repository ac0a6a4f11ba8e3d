//! Ours against the usual way (OpenCV Canny + fitLine) on the same frames,
//! in one run. Built with `--features opencv`.
#![cfg(feature = "opencv")]

use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::measure;
use straightedge::ruler::reference::measure_reference;
use straightedge::synth::ruler::{SceneRanges, random_scene, render};

/// Intersection error (px) of ours and of the reference, when measured.
type Errors = (Option<[f64; 2]>, Option<[f64; 2]>);

#[test]
fn ours_is_more_accurate_than_canny_and_fitline() {
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    let results: Vec<Errors> = (0..60u64)
        .into_par_iter()
        .map(|s| {
            let (img, truth) = render(
                &camera,
                &ruler,
                &random_scene(&camera, &SceneRanges::default(), s),
            )
            .unwrap();
            let t = truth.intersection_px;
            let err = |p: [f64; 2]| [p[0] - t[0], p[1] - t[1]];
            (
                measure(&img, &camera, &ruler)
                    .ok()
                    .map(|m| err(m.intersection_px)),
                measure_reference(&img, &camera, &ruler).ok().map(err),
            )
        })
        .collect();
    let rms = |e: &[[f64; 2]]| {
        let n = e.len().max(1) as f64;
        [
            (e.iter().map(|x| x[0] * x[0]).sum::<f64>() / n).sqrt(),
            (e.iter().map(|x| x[1] * x[1]).sum::<f64>() / n).sqrt(),
        ]
    };
    let ours: Vec<[f64; 2]> = results.iter().filter_map(|r| r.0).collect();
    let theirs: Vec<[f64; 2]> = results.iter().filter_map(|r| r.1).collect();
    let (ro, rt) = (rms(&ours), rms(&theirs));
    eprintln!(
        "ours: {}/60 frames, RMS u {:.4} v {:.4} px; OpenCV Canny + fitLine: {}/60 frames, RMS u {:.4} v {:.4} px",
        ours.len(),
        ro[0],
        ro[1],
        theirs.len(),
        rt[0],
        rt[1]
    );
    assert_eq!(ours.len(), 60);
    assert!(
        theirs.len() >= 54,
        "the reference should work on most frames"
    );
    assert!(rt[0] < 0.5 && rt[1] < 0.5, "the reference is sane");
    assert!(ro[0] < rt[0] && ro[1] < rt[1], "ours beats the usual way");
}
