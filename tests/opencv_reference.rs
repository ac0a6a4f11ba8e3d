//! Ours against the usual way (OpenCV Canny + fitLine) on the same frames,
//! in one run; and this crate's undistortion against OpenCV's
//! `undistortPoints`. Built with `--features opencv`.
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

#[test]
fn undistortion_agrees_with_opencv_undistort_points() {
    use opencv::calib3d::undistort_points;
    use opencv::core::{Mat, Point2d, Vector};
    use straightedge::optics::Distortion;
    let camera = Camera::default();
    let [w, h] = [camera.size_px[0] as f64, camera.size_px[1] as f64];
    // Radial about the centre (1 px at the corners), and every term with
    // the principal point off centre and another focal length.
    let radial = Distortion::centred(camera.size_px, camera.cell_um, -2.1e-3);
    let full = Distortion {
        focal_px: [1400.0, 1450.0],
        centre_px: [380.2, 286.7],
        k1: -0.03,
        k2: 0.04,
        p1: 1e-4,
        p2: -1e-4,
        k3: -0.07,
    };
    for d in [radial, full] {
        let [fx, fy] = d.focal_px;
        let [cx, cy] = d.centre_px;
        let k = Mat::from_slice_2d(&[[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]).unwrap();
        let opencv_order = [d.k1, d.k2, d.p1, d.p2, d.k3];
        let coefficients = Mat::from_slice(&opencv_order).unwrap();
        // A grid over the field, in this crate's pixels (centres at
        // i + 0.5), given to OpenCV in its own (centres at i).
        let ours: Vec<[f64; 2]> = (0..=24)
            .flat_map(|i| (0..=18).map(move |j| [w * i as f64 / 24.0, h * j as f64 / 18.0]))
            .collect();
        let src: Vector<Point2d> = ours
            .iter()
            .map(|p| Point2d::new(p[0] - 0.5, p[1] - 0.5))
            .collect();
        let mut dst = Vector::<Point2d>::new();
        // P = K: the ideal points in pixels of the same camera matrix.
        undistort_points(&src, &mut dst, &k, &coefficients, &Mat::default(), &k).unwrap();
        let mut worst = 0.0f64;
        for (p, q) in ours.iter().zip(dst.iter()) {
            let u = d.undistort_px(*p).unwrap();
            worst = worst.max((u[0] - 0.5 - q.x).hypot(u[1] - 0.5 - q.y));
        }
        eprintln!(
            "undistortion against OpenCV's undistortPoints: worst {worst:.1e} px over {} points",
            ours.len()
        );
        assert!(worst <= 1e-4, "{worst}");
    }
}
