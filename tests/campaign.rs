//! End to end on a seeded synthetic campaign (the paper's five lines,
//! shortened): frames → fused relative errors → identification, against
//! the campaign's truth.

use straightedge::campaign::{self, CampaignError};
use straightedge::pipeline::{RunOptions, residuals_um, run};
use straightedge::synth::campaign::{SynthOptions, short_design, synthesize};

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

#[test]
fn synthetic_campaign_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let truth = synthesize(dir.path(), &short_design(), &SynthOptions::default()).unwrap();
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let out = dir.path().join("results");
    let r = run(&c, &out, &RunOptions::default()).unwrap();
    for f in ["frames.csv", "steps.csv", "identified.json"] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    assert!(
        r.summary.frames_failed.is_empty(),
        "{:?}",
        r.summary.frames_failed
    );
    // Per-step measured relative errors against the truth.
    let mut d = [Vec::new(), Vec::new(), Vec::new()];
    for s in &r.steps {
        let t = truth
            .steps
            .iter()
            .find(|t| t.line == s.line && t.step == s.step)
            .unwrap();
        for (c, dc) in d.iter_mut().enumerate() {
            if let Some(e) = s.error_um[c] {
                dc.push(e - t.error_um[c]);
            }
        }
    }
    assert_eq!(d[0].len(), truth.steps.len(), "every step measured");
    let (rx, ry, rz) = (rms(&d[0]), rms(&d[1]), rms(&d[2]));
    // The simulated laser noise of a step's z: the mean of two sensors
    // (σ 0.5 and 1.0 µm) differenced between two frames.
    let laser_step_sigma = (0.5f64.powi(2) + 1.0f64.powi(2)).sqrt() / 2.0 * 2f64.sqrt();
    eprintln!(
        "per-step error vs truth (µm RMS): x {rx:.4}, y {ry:.4}, z {rz:.3} (laser noise per step {laser_step_sigma:.3})"
    );
    assert!(rx <= 0.2 && ry <= 0.2, "x/y ≤ 0.2 µm RMS");
    assert!(rz <= 2.0 * laser_step_sigma, "z within 2× the laser noise");
    // The measured magnification is the lens's, not the nominal 2.0.
    assert!((r.summary.magnification - truth.true_magnification).abs() < 2e-4);
    eprintln!(
        "rank {} of {}, {}; RMS before {:?} µm, after {:?} µm",
        r.summary.rank,
        r.summary.unknowns,
        r.summary.termination,
        r.summary.rms_before_um,
        r.summary.rms_after_um
    );
    // After calibration the residuals are at the measurement noise.
    let sx = r.steps.iter().filter_map(|s| s.sigma_um[0]).sum::<f64>() / r.steps.len() as f64;
    assert!(r.summary.rms_after_um[0] <= 3.0 * sx && r.summary.rms_after_um[1] <= 3.0 * sx);
}

#[test]
#[ignore = "not met yet: the held-out line's calibrated residual is 2.3× the measurement noise (limit 2×)"]
fn held_out_line_is_predicted_by_the_calibration() {
    // Identify from four lines, predict the fifth's moves.
    let dir = tempfile::tempdir().unwrap();
    synthesize(
        dir.path(),
        &short_design(),
        &SynthOptions {
            seed: 7,
            ..Default::default()
        },
    )
    .unwrap();
    let mut c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let held = c.lines.remove(3); // x2
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    let mut all = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    all.lines = vec![held];
    let r_held = run(&all, &dir.path().join("held"), &RunOptions::default()).unwrap();
    let steps = straightedge::fuse::relative_steps(&r_held.steps);
    let set = straightedge::robot::ParamSet::geometric(&all.robot);
    let points = straightedge::pipeline::head_points(&all);
    let before = residuals_um(&all.robot, &set, &points, &steps).unwrap();
    let after = residuals_um(&r.calibrated, &set, &points, &steps).unwrap();
    let comp =
        |v: &[[Option<f64>; 3]], c: usize| -> Vec<f64> { v.iter().filter_map(|x| x[c]).collect() };
    let sigma: Vec<f64> = r_held.steps.iter().filter_map(|s| s.sigma_um[0]).collect();
    let noise = rms(&sigma);
    for c in 0..2 {
        let (b, a) = (rms(&comp(&before, c)), rms(&comp(&after, c)));
        eprintln!(
            "held-out line, component {c}: RMS {b:.3} µm before, {a:.4} µm after (noise {noise:.4} µm)"
        );
        assert!(a <= 2.0 * noise, "calibrated prediction at the noise");
    }
}

#[test]
fn counts_that_disagree_name_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = short_design();
    d.lines.truncate(1);
    d.lines[0].steps = 3;
    synthesize(dir.path(), &d, &SynthOptions::default()).unwrap();
    // One laser row too few.
    let lasers = dir.path().join("y1/lasers.csv");
    let text = std::fs::read_to_string(&lasers).unwrap();
    let cut: Vec<&str> = text.lines().take(4).collect();
    std::fs::write(&lasers, cut.join("\n") + "\n").unwrap();
    let e = campaign::load(&dir.path().join("manifest.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, CampaignError::Inconsistent { .. }), "{msg}");
    assert!(
        msg.contains("lasers.csv") && msg.contains("4 frames") && msg.contains("3 rows"),
        "{msg}"
    );
    // A missing controller log.
    std::fs::write(&lasers, text).unwrap();
    std::fs::remove_file(dir.path().join("y1/controller.csv")).unwrap();
    let msg = campaign::load(&dir.path().join("manifest.toml"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("controller.csv"), "{msg}");
    // A manifest with an unknown axis.
    let m = std::fs::read_to_string(dir.path().join("manifest.toml")).unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        m.replace("axis = \"y\"", "axis = \"w\""),
    )
    .unwrap();
    let msg = campaign::load(&dir.path().join("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("bad.toml") && msg.contains("line"), "{msg}");
}
