//! End to end on a seeded synthetic campaign (the paper's five lines,
//! shortened): frames → fused relative errors → identification, against
//! the campaign's truth.

use straightedge::campaign::{self, CampaignError};
use straightedge::pipeline::{RunOptions, residuals_um, run};
use straightedge::synth::campaign::{SynthOptions, short_design, synthesize};

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// χ² quantile for `k` degrees of freedom at the normal quantile `z`
/// (Wilson–Hilferty).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
}

/// Simulated noise of a step's z: the mean of the two lasers, differenced.
fn laser_step_sigma_um(head: &straightedge::campaign::Head) -> f64 {
    let s: f64 = head.lasers.iter().map(|l| l.sigma_mm().powi(2)).sum();
    1e3 * s.sqrt() / head.lasers.len() as f64 * 2f64.sqrt()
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
    for dc in &d {
        assert_eq!(
            dc.len(),
            truth.steps.len(),
            "every step measured in x, y and z"
        );
    }
    let (rx, ry, rz) = (rms(&d[0]), rms(&d[1]), rms(&d[2]));
    let laser = laser_step_sigma_um(&c.manifest.head);
    eprintln!(
        "per-step error vs truth (µm RMS): x {rx:.4}, y {ry:.4}, z {rz:.3} (laser noise per step {laser:.3})"
    );
    assert!(rx <= 0.2 && ry <= 0.2, "x/y ≤ 0.2 µm RMS");
    assert!(rz <= 2.0 * laser, "z within 2× the laser noise");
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
    assert!(r.identified.iteration.termination.converged());
    // The identified errors against the truth, on the directions the
    // campaign determines: coefficients in the solve's scaling, each within
    // 3σ of the truth's, and the sum of squares a χ² of that many degrees
    // of freedom (a σ that is off by √2 either way fails this).
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let problem = straightedge::identify::relative::SeriesProblem {
        nominal: &c.robot,
        set: &set,
        points_m: straightedge::pipeline::head_points(&c),
        series: &r.series,
    };
    let estimate = &r.identified.iteration.estimate;
    let f = problem.factor(estimate).unwrap();
    let opts = straightedge::pipeline::iterate_options(
        &straightedge::identify::relative::NOISE_RULE,
        &set,
    );
    let sol = straightedge::identify::solve(&f, &opts.rank_rule, &opts.scaling).unwrap();
    assert_eq!(sol.rank, r.summary.rank);
    assert!(sol.rank >= 10, "about ten directions or more: {}", sol.rank);
    let mut chi2 = 0.0;
    for k in 0..sol.rank {
        let v = sol.v.column(k);
        let coef = |x: &[f64]| -> f64 { (0..x.len()).map(|j| v[j] * x[j] / sol.scale[j]).sum() };
        let (ce, ct) = (coef(estimate), coef(&truth.errors));
        let sigma = 1.0 / sol.singular_values[k];
        chi2 += ((ce - ct) / sigma).powi(2);
        assert!(
            (ce - ct).abs() <= 3.0 * sigma,
            "direction {k}: identified {ce:.5}, truth {ct:.5}, σ {sigma:.5}"
        );
    }
    // The calibrated robot file reads back and predicts the measured moves
    // as the identification's own model does.
    let back = straightedge::robot::file::load_robot(&out.join("calibrated_robot.toml")).unwrap();
    let steps = straightedge::fuse::relative_steps(&r.steps);
    let points = straightedge::pipeline::head_points(&c);
    let res = residuals_um(&back, &set, &points, &steps).unwrap();
    for (c, limit) in [
        (0, 3.0 * rx.max(0.02)),
        (1, 3.0 * ry.max(0.02)),
        (2, 2.0 * laser),
    ] {
        let v: Vec<f64> = res.iter().filter_map(|x| x[c]).collect();
        let after = rms(&v);
        assert!(
            after <= limit,
            "component {c}: {after} µm after calibration (limit {limit})"
        );
    }
    let dof = sol.rank as f64;
    let (lo, hi) = (chi2_quantile(dof, -3.09), chi2_quantile(dof, 3.09));
    eprintln!(
        "identifiable directions: {}, χ² of identified − truth {chi2:.1} (99.8 % band {lo:.1}–{hi:.1})",
        sol.rank
    );
    assert!(
        chi2 >= lo && chi2 <= hi,
        "χ² {chi2:.1} outside {lo:.1}–{hi:.1}"
    );
}

#[test]
fn held_out_line_is_predicted_by_the_calibration() {
    // Identify from four lines; predict the fifth's moves and compare with
    // the truth of the campaign, not with the measurement.
    let dir = tempfile::tempdir().unwrap();
    let truth = synthesize(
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
    let name = held.spec.name.clone();
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    let mut all = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    all.lines = vec![held];
    let r_held = run(&all, &dir.path().join("held"), &RunOptions::default()).unwrap();
    let steps = straightedge::fuse::relative_steps(&r_held.steps);
    let set = straightedge::robot::ParamSet::geometric(&all.robot);
    let points = straightedge::pipeline::head_points(&all);
    // measured − predicted, nominal and calibrated (µm).
    let before = residuals_um(&all.robot, &set, &points, &steps).unwrap();
    let after = residuals_um(&r.calibrated, &set, &points, &steps).unwrap();
    let true_err: Vec<[f64; 3]> = r_held
        .steps
        .iter()
        .filter(|s| s.used())
        .map(|s| {
            truth
                .steps
                .iter()
                .find(|t| t.line == name && t.step == s.step)
                .unwrap()
                .error_um
        })
        .collect();
    for c in 0..3 {
        let mut noise = Vec::new(); // measured − true
        let mut pred = Vec::new(); // calibrated prediction − true
        let mut b = Vec::new();
        let mut a = Vec::new();
        for (k, t) in true_err.iter().enumerate() {
            if let (Some(bk), Some(ak)) = (before[k][c], after[k][c]) {
                // measured − nominal = bk; calibrated prediction − nominal
                // = bk − ak.
                noise.push(bk - t[c]);
                pred.push(bk - ak - t[c]);
                b.push(bk);
                a.push(ak);
            }
        }
        let (nb, na, np, nn) = (rms(&b), rms(&a), rms(&pred), rms(&noise));
        eprintln!(
            "held-out line, {}: RMS {nb:.3} µm before, {na:.4} µm after; prediction vs truth {np:.4} µm; measurement noise {nn:.4} µm",
            ["x", "y", "z"][c]
        );
        assert!(na <= 2.0 * nn, "calibrated residual ≤ 2× the noise");
        assert!(
            np <= 2.0 * nn,
            "calibrated prediction ≤ 2× the noise from the truth"
        );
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

#[test]
fn a_failed_frame_excludes_its_steps_and_is_listed() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = short_design();
    d.lines.truncate(1);
    d.lines[0].steps = 5;
    synthesize(dir.path(), &d, &SynthOptions::default()).unwrap();
    std::fs::write(dir.path().join("y1/frames/frame_0002.png"), b"not a png").unwrap();
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    assert_eq!(r.summary.frames_failed.len(), 1);
    assert_eq!(r.summary.frames_failed[0].0, "y1/frame_0002.png");
    for s in &r.steps {
        let touches = s.step == 1 || s.step == 2;
        assert_eq!(s.error_um[0].is_none(), touches, "step {}", s.step);
        assert!(s.error_um[2].is_some(), "z still measured by the lasers");
        if touches {
            assert!(
                s.excluded.iter().any(|e| e.contains("frame_0002.png")),
                "{:?}",
                s.excluded
            );
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("results/steps.csv")).unwrap();
    assert!(csv.contains("frame frame_0002.png failed"));
}

#[test]
fn observe_the_paper_design_against_a_richer_one() {
    use straightedge::observe::from_design;
    use straightedge::synth::campaign::{paper_design, rich_design};
    let paper = from_design(&paper_design(), 0.0).unwrap();
    let rich = from_design(&rich_design(), 0.0).unwrap();
    eprintln!(
        "paper: {} at the noise, {} exact; rich: {} / {}; head-reachable pairs {:?}; any pairs {} / {}",
        paper.rank,
        paper.structural_rank,
        rich.rank,
        rich.structural_rank,
        rich.reachable_rank,
        rich.max_rank,
        rich.structural_max_rank
    );
    // The paper's campaign determines 15 combinations at the noise (docs/
    // CAMPAIGN.md), 18 in exact arithmetic: less than its poses' head could.
    assert_eq!((paper.rank, paper.structural_rank), (15, 18));
    assert!(paper.rank < paper.reachable_rank[0]);
    // The richer design reaches what any pose pairs of this head reach.
    assert_eq!(rich.rank, rich.reachable_rank[0]);
    assert_eq!(rich.structural_rank, rich.reachable_rank[1]);
    // Parallel axes 2 and 3: d2 − d3 is never seen, by name.
    assert!(
        rich.null_space
            .iter()
            .any(|c| c.contains("d2") && c.contains("d3"))
    );
    assert_eq!((rich.max_rank, rich.structural_max_rank), (22, 22));
}
