//! End to end on a seeded synthetic campaign (the paper's five lines,
//! shortened): frames → fused relative errors → identification, against
//! the campaign's truth.

mod common;

use straightedge::campaign::{self, CampaignError};
use straightedge::design::{ObserveOptions, from_design, short_design};
use straightedge::fuse::{Exclusion, ViewProblem};
use straightedge::pipeline::{RunOptions, residuals_um, run, summary_text};
use straightedge::synth::campaign::{SynthOptions, synthesize};

/// The run's options with each line's ruler yaw and flat slope fixed
/// (`--fixed-trends`): only the offsets eliminated.
fn fixed_trends() -> RunOptions {
    RunOptions {
        free_trends: false,
        ..Default::default()
    }
}

/// `observe`'s options to match [`fixed_trends`].
fn observe_fixed() -> ObserveOptions {
    ObserveOptions {
        free_trends: false,
        ..Default::default()
    }
}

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

/// The identified errors against the truth on each direction the campaign
/// determines, in σ of that direction (coefficients in the solve's
/// scaling). Returns the rank and the normalised differences.
fn direction_errors(
    c: &campaign::Campaign,
    r: &straightedge::pipeline::RunResult,
    truth_errors: &[f64],
) -> (usize, Vec<f64>) {
    let (rank, z, _) = direction_errors_with_cut(c, r, truth_errors);
    (rank, z)
}

/// [`direction_errors`], and how many of the directions (the first) are
/// within the noise cut.
fn direction_errors_with_cut(
    c: &campaign::Campaign,
    r: &straightedge::pipeline::RunResult,
    truth_errors: &[f64],
) -> (usize, Vec<f64>, usize) {
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let problem = straightedge::identify::relative::SeriesProblem {
        model: straightedge::identify::relative::HeadModel {
            nominal: &c.robot,
            set: &set,
            points_m: straightedge::pipeline::head_points(c),
            head: Vec::new(),
            axis_rad: [0.0; 2],
        },
        series: &r.series,
    };
    let estimate = &r.identified.iteration.estimate;
    let f = problem.factor(estimate).unwrap();
    let opts = straightedge::pipeline::iterate_options(&RunOptions::default().rank_rule, &set);
    let sol =
        straightedge::identify::solve_at(&f, &opts.rank_rule, &opts.scaling, estimate).unwrap();
    assert_eq!(sol.rank, r.summary.rank);
    let z: Vec<f64> = (0..sol.rank)
        .map(|k| {
            let v = sol.v.column(k);
            let coef =
                |x: &[f64]| -> f64 { (0..x.len()).map(|j| v[j] * x[j] / sol.scale[j]).sum() };
            (coef(estimate) - coef(truth_errors)) * sol.singular_values[k]
        })
        .collect();
    // The kept directions come first, those within the noise cut (σ ≤ 0.1
    // typical error, rows weighted) before the weak ones.
    let strong = sol.singular_values[..sol.rank]
        .iter()
        .take_while(|s| 1.0 / **s <= straightedge::identify::relative::NOISE_FRACTION)
        .count();
    (sol.rank, z, strong)
}

/// The identification of `r`'s own series with the noise taken out: each
/// row less its residual at the truth (after the offsets, yaws and slopes
/// are eliminated, so the truth then fits every row to round-off),
/// identified from nominal as the run did. Its estimate shares
/// the run's null-space components to first order, so the run's estimate
/// differs from it by the noise alone even where the model's curvature
/// moves the determined directions with the errors the campaign cannot
/// see (those are 1 mm / 1 mrad in the paper's assigned errors, and the
/// strongest directions have σ of nanometres).
fn noise_free_estimate(
    c: &campaign::Campaign,
    r: &straightedge::pipeline::RunResult,
    truth_errors: &[f64],
) -> Vec<f64> {
    use straightedge::identify::relative::{HeadModel, SeriesProblem};
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let points = straightedge::pipeline::head_points(c);
    let model = || HeadModel {
        nominal: &c.robot,
        set: &set,
        points_m: points.clone(),
        head: Vec::new(),
        axis_rad: [0.0; 2],
    };
    // A ruler's yaw is regressed on the rows' measured places, so the
    // elimination moves a little with the rows: repeat until the truth
    // fits every row to round-off (twice or three times).
    let mut series = r.series.clone();
    for _ in 0..5 {
        let noise = SeriesProblem {
            model: model(),
            series: &series,
        }
        .residuals_at(truth_errors)
        .unwrap();
        if noise.iter().all(|(_, e)| e.abs() < 1e-13) {
            break;
        }
        subtract_by_group(&mut series, &noise, points.len());
    }
    let clean = SeriesProblem {
        model: model(),
        series: &series,
    };
    let left = clean.residuals_at(truth_errors).unwrap();
    let worst = left.iter().map(|(_, e)| e.abs()).fold(0.0, f64::max);
    assert!(worst < 1e-13, "noise left: {worst:e} m");
    let opts = straightedge::pipeline::iterate_options(&RunOptions::default().rank_rule, &set);
    let report =
        straightedge::identify::iterate(&vec![0.0; set.len()], |d| clean.factor(d), &opts).unwrap();
    assert!(report.termination.converged());
    report.estimate
}

/// Each row of `series` less its residual in `residuals`, which come by
/// series, then by (point, component) group in the order each group first
/// appears, frame by frame (as `SeriesProblem::residuals` gives them).
fn subtract_by_group(
    series: &mut [straightedge::identify::relative::Series],
    residuals: &[(straightedge::robot::Component, f64)],
    points: usize,
) {
    let mut next = residuals.iter();
    for s in series.iter_mut() {
        let mut order: Vec<((usize, usize), usize, usize)> = Vec::new();
        let mut keys: Vec<(usize, usize)> = Vec::new();
        for (fi, f) in s.frames.iter().enumerate() {
            for p in 0..points {
                for (ri, row) in f.rows.iter().enumerate().filter(|(_, r)| r.point == p) {
                    let key = (p, row.component.index());
                    if !keys.contains(&key) {
                        keys.push(key);
                    }
                    order.push((key, fi, ri));
                }
            }
        }
        order.sort_by_key(|(k, _, _)| keys.iter().position(|x| x == k));
        for (_, fi, ri) in order {
            let (component, e) = next.next().unwrap();
            let row = &mut s.frames[fi].rows[ri];
            assert_eq!(*component, row.component);
            row.measured_m -= e;
        }
    }
    assert!(next.next().is_none());
}

/// [`direction_errors`] against the noise-free estimate of the same series
/// ([`noise_free_estimate`]) on the directions the data fix to 0.1 of a
/// typical error, each within 3σ; returns their number and the sum of
/// squares (a χ² of as many degrees of freedom): the σ's are honest. The
/// weak directions the evidence rule keeps on their signal are chosen by
/// the data themselves (|z| ≥ 3, the noisy estimate's here, the truth's in
/// the reference), so no 3σ test applies to them.
fn identified_against_noise_free(
    c: &campaign::Campaign,
    r: &straightedge::pipeline::RunResult,
    truth_errors: &[f64],
) -> (usize, f64) {
    let reference = noise_free_estimate(c, r, truth_errors);
    let (_, z, strong) = direction_errors_with_cut(c, r, &reference);
    for (k, zk) in z[..strong].iter().enumerate() {
        assert!(
            zk.abs() <= 3.0,
            "direction {k}: identified − noise-free = {zk:.2}σ"
        );
    }
    (strong, z[..strong].iter().map(|z| z * z).sum())
}

/// RMS per component (µm) of `robot`'s residuals on the frames of
/// `series`, each line's offsets, yaw and slope eliminated as the run
/// eliminates them.
fn frame_rms_um(
    c: &campaign::Campaign,
    series: &[straightedge::identify::relative::Series],
    robot: &straightedge::robot::Robot,
) -> [f64; 3] {
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let problem = straightedge::identify::relative::SeriesProblem {
        model: straightedge::identify::relative::HeadModel {
            nominal: &c.robot,
            set: &set,
            points_m: straightedge::pipeline::head_points(c),
            head: Vec::new(),
            axis_rad: [0.0; 2],
        },
        series,
    };
    component_rms_um(&problem.residuals(robot).unwrap())
}

/// RMS per component (µm) of residuals (m) tagged with their component.
fn component_rms_um(res: &[(straightedge::robot::Component, f64)]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let v: Vec<f64> = res
            .iter()
            .filter(|(c, _)| c.index() == k)
            .map(|(_, e)| e * 1e6)
            .collect();
        rms(&v)
    })
}

/// [`direction_errors`], each within 3σ; returns the rank and the sum of
/// squares (a χ² of rank degrees of freedom).
fn identified_against_truth(
    c: &campaign::Campaign,
    r: &straightedge::pipeline::RunResult,
    truth_errors: &[f64],
) -> (usize, f64) {
    let (rank, z) = direction_errors(c, r, truth_errors);
    for (k, zk) in z.iter().enumerate() {
        assert!(
            zk.abs() <= 3.0,
            "direction {k}: identified − truth = {zk:.2}σ"
        );
    }
    (rank, z.iter().map(|z| z * z).sum())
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
    // The library's run writes the report too, and says where and how long.
    assert_eq!(r.report, out.join("report/index.html"));
    assert!(r.report.is_file());
    assert!(r.summary.times.report_s > 0.0 && r.summary.times.measure_s > 0.0);
    // The summary reads back from its JSON (to the last digit serde_json
    // keeps: compared as text).
    let json = serde_json::to_string(&r.summary).unwrap();
    let back: straightedge::pipeline::RunSummary = serde_json::from_str(&json).unwrap();
    assert_eq!(summary_text(&back), summary_text(&r.summary));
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
    // And its σ holds the truth (3σ).
    let (dm, sm) = (
        r.summary.magnification - truth.true_magnification,
        r.summary.magnification_sigma.unwrap(),
    );
    eprintln!("magnification − truth {dm:.2e}, σ {sm:.2e}");
    assert!(sm > 0.0 && dm.abs() <= 3.0 * sm, "{dm:e} vs σ {sm:e}");
    assert_eq!(r.summary.magnification_frames, 67);
    eprintln!(
        "rank {} of {}, {}; RMS before {:?} µm, after {:?} µm",
        r.summary.rank,
        r.summary.unknowns,
        r.summary.termination.describe(),
        r.summary.rms_before_um,
        r.summary.rms_after_um
    );
    assert!(r.identified.iteration.termination.converged());
    // The rank reported (decided again at the estimate) is the one the
    // last step was fitted with.
    assert_eq!(r.identified.iteration.last.rank, r.summary.rank);
    // Each line's yaw and slope are free (the default): against the same
    // campaign identified noise-free, on the directions at the noise.
    assert!(r.summary.free_trends);
    let (rank, chi2) = identified_against_noise_free(&c, &r, &truth.errors);
    // What `observe` predicts for the short design from its poses alone:
    // at least its rank at the typical noise (the run's rows carry their
    // own, smaller σ), at most its rank in exact arithmetic.
    let predicted = from_design(&short_design(), &Default::default()).unwrap();
    assert!(
        (predicted.rank..=predicted.structural_rank).contains(&rank),
        "{rank} vs {} / {}",
        predicted.rank,
        predicted.structural_rank
    );
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    // The calibrated robot file reads back and predicts the measured moves
    // as the identification's own model does.
    let back = straightedge::robot::file::load_robot(&out.join("calibrated_robot.toml")).unwrap();
    let steps = straightedge::fuse::relative_steps(&r.steps, |l| c.focus_q_rad(l));
    let points = straightedge::pipeline::head_points(&c);
    let res = residuals_um(&back, &set, (&points, [0.0; 2]), &steps).unwrap();
    // The per-line errors the report plots are the calibrated model's
    // residuals of the used steps, line by line.
    let own = residuals_um(&r.calibrated, &set, (&points, [0.0; 2]), &steps).unwrap();
    let plotted: Vec<_> = r.line_errors.iter().flat_map(|l| &l.steps).collect();
    assert_eq!(r.line_errors.len(), c.lines.len());
    assert_eq!(plotted.len(), own.len());
    for (p, o) in plotted.iter().zip(&own) {
        assert_eq!(p.after_um, *o, "step {}", p.step);
    }
    // The file predicts the steps as the run's model does (to the file's
    // digits).
    for (a, b) in res.iter().zip(&own) {
        for k in 0..3 {
            if let (Some(a), Some(b)) = (a[k], b[k]) {
                assert!((a - b).abs() < 1e-6, "{a} vs {b} µm");
            }
        }
    }
    // The frames, each line's offsets, yaw and slope removed: the
    // calibrated file fits them as well as the actual robot does (whose
    // residuals are the frames' noise alone), to 10 %.
    let actual = c.robot.perturbed(&set, &truth.errors).unwrap();
    let (fit, noise) = (
        frame_rms_um(&c, &r.series, &back),
        frame_rms_um(&c, &r.series, &actual),
    );
    eprintln!("frames after calibration {fit:.4?} µm, the actual robot's {noise:.4?} µm");
    for k in 0..3 {
        assert!(fit[k] <= 1.1 * noise[k], "{fit:?} vs {noise:?}");
    }
    let dof = rank as f64;
    let (lo, hi) = (chi2_quantile(dof, -3.09), chi2_quantile(dof, 3.09));
    eprintln!(
        "identifiable directions: {rank}, χ² of identified − truth {chi2:.1} (99.8 % band {lo:.1}–{hi:.1})"
    );
    assert!(
        chi2 >= lo && chi2 <= hi,
        "χ² {chi2:.1} outside {lo:.1}–{hi:.1}"
    );
}

/// The short design (seed 7) identified from four lines with `options`,
/// and its fifth (x2) measured alone: the truth, the held-out campaign, the
/// identification and the held-out line's run.
fn held_out_runs(
    dir: &std::path::Path,
    options: &RunOptions,
) -> (
    straightedge::synth::campaign::CampaignTruth,
    campaign::Campaign,
    straightedge::pipeline::RunResult,
    straightedge::pipeline::RunResult,
) {
    let truth = synthesize(
        dir,
        &short_design(),
        &SynthOptions {
            seed: 7,
            ..Default::default()
        },
    )
    .unwrap();
    let mut c = campaign::load(&dir.join("manifest.toml")).unwrap();
    let held = c.lines.remove(3);
    assert_eq!(held.spec.name, "x2");
    let r = run(&c, &dir.join("results"), options).unwrap();
    let mut all = campaign::load(&dir.join("manifest.toml")).unwrap();
    all.lines = vec![held];
    let r_held = run(&all, &dir.join("held"), options).unwrap();
    (truth, all, r, r_held)
}

#[test]
fn held_out_line_is_predicted_by_the_calibration() {
    // Identify from four lines, each line's yaw and slope free (the
    // default); predict the fifth's motion and compare with the actual
    // robot's, up to the line's own offsets, yaw and slope (which no robot
    // model carries), against the frames' noise: the actual robot's own
    // residuals on those frames.
    let dir = tempfile::tempdir().unwrap();
    let (truth, all, r, r_held) = held_out_runs(dir.path(), &RunOptions::default());
    let set = straightedge::robot::ParamSet::geometric(&all.robot);
    let actual = all.robot.perturbed(&set, &truth.errors).unwrap();
    let pred = model_vs_actual_um(&all, &r_held.series, &r.calibrated, &actual);
    let nominal = model_vs_actual_um(&all, &r_held.series, &all.robot, &actual);
    // The metric itself: the actual robot against itself is 0.
    let own = model_vs_actual_um(&all, &r_held.series, &actual, &actual);
    assert!(own.iter().all(|e| e.abs() < 1e-12), "{own:?}");
    let fit = frame_rms_um(&all, &r_held.series, &r.calibrated);
    let noise = frame_rms_um(&all, &r_held.series, &actual);
    eprintln!(
        "held-out line x2, free trends: nominal vs actual {nominal:.4?} µm, calibrated vs actual {pred:.4?} µm, calibrated vs frames {fit:.4?} µm, frames' noise {noise:.4?} µm"
    );
    for k in 0..3 {
        assert!(pred[k] <= 2.0 * noise[k], "{pred:?} vs {noise:?}");
        assert!(fit[k] <= 2.0 * noise[k], "{fit:?} vs {noise:?}");
    }
    // The nominal model is far off along the line: the calibration did
    // something.
    assert!(nominal[0] > 20.0 * noise[0], "{nominal:?} vs {noise:?}");
}

#[test]
fn held_out_line_is_predicted_by_the_calibration_with_fixed_trends() {
    // Identify from four lines, offsets only; predict the fifth's moves
    // and compare with the truth of the campaign, not with the
    // measurement.
    let dir = tempfile::tempdir().unwrap();
    let (truth, all, r, r_held) = held_out_runs(dir.path(), &fixed_trends());
    let name = "x2";
    let steps = straightedge::fuse::relative_steps(&r_held.steps, |l| all.focus_q_rad(l));
    let set = straightedge::robot::ParamSet::geometric(&all.robot);
    let points = straightedge::pipeline::head_points(&all);
    // measured − predicted, nominal and calibrated (µm).
    let before = residuals_um(&all.robot, &set, (&points, [0.0; 2]), &steps).unwrap();
    let after = residuals_um(&r.calibrated, &set, (&points, [0.0; 2]), &steps).unwrap();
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

/// A campaign of one line of the short design with `steps` steps, in a
/// temporary folder.
fn one_short_line(steps: usize) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let mut d = short_design();
    d.lines.truncate(1);
    d.lines[0].steps = steps;
    synthesize(dir.path(), &d, &SynthOptions::default()).unwrap();
    dir
}

/// Renames the frames of line `y1` by `rename` and rewrites both CSV files
/// with the new names; the laser rows are written in reverse order.
fn rename_frames(dir: &std::path::Path, rename: impl Fn(&str) -> String) {
    let line = dir.join("y1");
    for entry in std::fs::read_dir(line.join("frames")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        std::fs::rename(&path, line.join("frames").join(rename(&name))).unwrap();
    }
    for (file, reverse) in [("controller.csv", false), ("lasers.csv", true)] {
        let text = std::fs::read_to_string(line.join(file)).unwrap();
        let mut rows = text.lines();
        let header = rows.next().unwrap().to_string();
        let mut body: Vec<String> = rows
            .map(|r| {
                let (frame, rest) = r.split_once(',').unwrap();
                format!("{},{rest}", rename(frame))
            })
            .collect();
        if reverse {
            body.reverse();
        }
        std::fs::write(line.join(file), format!("{header}\n{}\n", body.join("\n"))).unwrap();
    }
}

#[test]
fn rows_are_matched_to_frames_by_name_in_the_logs_order() {
    // The same line twice: as synthesised, and with its frames renamed so
    // that the folder's natural order runs backwards against the log
    // (frame_0000 → f_13, …, frame_0003 → f_10) and the laser rows reversed.
    let plain = one_short_line(3);
    let renamed = one_short_line(3);
    let new_name = |name: &str| {
        let k: usize = name[6..10].parse().unwrap();
        format!("f_{}.png", 13 - k)
    };
    rename_frames(renamed.path(), new_name);
    let a = campaign::load(&plain.path().join("manifest.toml")).unwrap();
    let b = campaign::load(&renamed.path().join("manifest.toml")).unwrap();
    let names = |c: &campaign::Campaign| -> Vec<String> {
        c.lines[0]
            .frames
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(&b), ["f_13.png", "f_12.png", "f_11.png", "f_10.png"]);
    for (k, (la, lb)) in a.lines[0].lasers.iter().zip(&b.lines[0].lasers).enumerate() {
        assert_eq!(lb.frame, names(&b)[k]);
        assert_eq!(la.volts, lb.volts, "laser row of frame {k}");
    }
    // And the run measures the same steps.
    let ra = run(&a, &plain.path().join("out"), &RunOptions::default()).unwrap();
    let rb = run(&b, &renamed.path().join("out"), &RunOptions::default()).unwrap();
    let y1 = |r: &straightedge::pipeline::RunResult| -> Vec<[Option<f64>; 3]> {
        r.steps
            .iter()
            .filter(|s| s.line == "y1")
            .map(|s| s.error_um)
            .collect()
    };
    assert_eq!(y1(&ra).len(), 3);
    for (ea, eb) in y1(&ra).iter().zip(y1(&rb)) {
        for c in 0..3 {
            let (x, y) = (ea[c].unwrap(), eb[c].unwrap());
            assert!((x - y).abs() < 1e-9, "{x} vs {y} µm");
        }
    }
    // A log row naming a frame the folder lacks, and a frame logged twice.
    let log = renamed.path().join("y1/controller.csv");
    let text = std::fs::read_to_string(&log).unwrap();
    std::fs::write(&log, text.replace("f_12.png", "f_99.png")).unwrap();
    let e = campaign::load(&renamed.path().join("manifest.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, CampaignError::Inconsistent { .. }), "{msg}");
    assert!(
        msg.contains("controller.csv line 3") && msg.contains("`f_99.png` is not in"),
        "{msg}"
    );
    std::fs::write(&log, text.replace("f_12.png", "f_13.png")).unwrap();
    let msg = campaign::load(&renamed.path().join("manifest.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("line 3") && msg.contains("`f_13.png` is logged twice"),
        "{msg}"
    );
}

#[test]
fn extra_laser_columns_are_read_past_and_named_once() {
    let plain = one_short_line(3);
    let stamped = one_short_line(3);
    // A timestamp column first, as a data logger writes it.
    let lasers = stamped.path().join("y1/lasers.csv");
    let text = std::fs::read_to_string(&lasers).unwrap();
    let with_time: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("timestamp,{l}")
            } else {
                format!("2026-12-15T10:00:{i:02},{l}")
            }
        })
        .collect();
    std::fs::write(&lasers, with_time.join("\n") + "\n").unwrap();
    let a = campaign::load(&plain.path().join("manifest.toml")).unwrap();
    let b = campaign::load(&stamped.path().join("manifest.toml")).unwrap();
    assert_eq!(b.lines[0].ignored_laser_columns, ["timestamp"]);
    assert!(a.lines[0].ignored_laser_columns.is_empty());
    for (la, lb) in a.lines[0].lasers.iter().zip(&b.lines[0].lasers) {
        assert_eq!(la.volts, lb.volts);
    }
    let r = run(&b, &stamped.path().join("out"), &RunOptions::default()).unwrap();
    assert_eq!(r.summary.ignored_laser_columns.len(), 1);
    assert_eq!(r.summary.ignored_laser_columns[0].column, "timestamp");
    assert_eq!(r.summary.ignored_laser_columns[0].lines, ["y1"]);
    let text = summary_text(&r.summary);
    assert_eq!(
        text.matches("column `timestamp` ignored (lines y1)")
            .count(),
        1,
        "{text}"
    );
}

#[test]
fn counts_that_disagree_name_the_files() {
    let dir = one_short_line(3);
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
    let dir = one_short_line(5);
    std::fs::write(dir.path().join("y1/frames/frame_0002.png"), b"not a png").unwrap();
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    assert_eq!(r.summary.frames_failed.len(), 1);
    assert_eq!(r.summary.frames_failed[0].frame, "y1/frame_0002.png");
    let json = serde_json::to_string(&r.summary).unwrap();
    let back: straightedge::pipeline::RunSummary = serde_json::from_str(&json).unwrap();
    assert_eq!(back.frames_failed, r.summary.frames_failed);
    assert_eq!(back.steps_excluded, r.summary.steps_excluded);
    for s in &r.steps {
        let touches = s.step == 1 || s.step == 2;
        assert_eq!(s.error_um[0].is_none(), touches, "step {}", s.step);
        assert!(s.error_um[2].is_some(), "z still measured by the lasers");
        if touches {
            assert!(
                s.excluded.iter().any(|e| matches!(
                    e,
                    Exclusion::FrameFailed { frame, .. } if frame == "frame_0002.png"
                )),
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
    use straightedge::design::judge::{ObserveOptions, Rows};
    let opts = |graduation_sigma_um, rows| ObserveOptions {
        graduation_sigma_um,
        rows,
        free_trends: false,
        ..Default::default()
    };
    use straightedge::design::{paper_design, rich_design};
    let paper = from_design(&paper_design(), &opts(0.0, Rows::All)).unwrap();
    let rich = from_design(&rich_design(), &opts(0.0, Rows::All)).unwrap();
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
    // The paper's campaign, executed in one configuration, determines 12
    // combinations at the noise (docs/CAMPAIGN.md), 12 in exact
    // arithmetic: the paper's "only about ten", less than its head could.
    // (With the lasers' mean height alone, 11 at the noise: each laser's
    // own height sees the flange's tilt across the head, alpha1 + alpha5.)
    assert_eq!((paper.rank, paper.structural_rank), (12, 12));
    assert!(paper.rank < paper.reachable_rank[0]);
    // Read only along the rulers (the scale readings): 8 with certified
    // graduations, 8 exact, and with DIN 865 graduations identified with
    // the robot 7: the five lines read the same graduations, so their
    // differences see what the graduations' errors would hide; the rule's
    // length is the one direction lost (it reads like the robot's lengths).
    let along = from_design(&paper_design(), &opts(0.0, Rows::Along)).unwrap();
    assert_eq!((along.rank, along.structural_rank), (8, 8));
    let din = from_design(&paper_design(), &opts(5.8, Rows::Along)).unwrap();
    assert_eq!(din.rank, 7);
    // The richer design reaches what this head can reach on any edges,
    // level or inclined.
    assert_eq!(rich.rank, rich.reachable_rank[0]);
    assert_eq!(rich.structural_rank, rich.reachable_rank[1]);
    assert_eq!(rich.reachable_rank, rich.level_rank);
    assert_eq!(rich.rank, 20);
    // Parallel axes 2 and 3: d2 − d3 is never seen, by name; nor are the
    // flange's offsets along and about the tool axis.
    for names in [&["d2", "d3"][..], &["d6"], &["phi6"]] {
        assert!(
            rich.null_space
                .iter()
                .any(|c| names.iter().all(|n| c.contains(n))),
            "{names:?} in {:?}",
            rich.null_space
        );
    }
    // Two fixed points compared between any two poses would see 22.
    assert_eq!((rich.max_rank, rich.structural_max_rank), (22, 22));
    // With each line's drift across the ruler and in z free (ruler yaw,
    // flat slope): the paper's design drops to 10, the rich one to 19,
    // which is what any edges allow then.
    let free = |d| {
        from_design(
            d,
            &ObserveOptions {
                free_trends: true,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (paper_free, rich_free) = (free(&paper_design()), free(&rich_design()));
    eprintln!(
        "trends free: paper {} / {}, rich {} / {}, edges level {:?}, inclined {:?}",
        paper_free.rank,
        paper_free.structural_rank,
        rich_free.rank,
        rich_free.structural_rank,
        rich_free.level_rank,
        rich_free.reachable_rank
    );
    assert_eq!((paper_free.rank, paper_free.structural_rank), (10, 11));
    assert_eq!(rich_free.rank, 19);
    assert_eq!(rich_free.level_rank, [19, 19]);
    assert_eq!(rich_free.reachable_rank, [19, 19]);
}

#[test]
fn d6_and_phi6_do_not_move_what_the_head_measures_along_one_edge() {
    // The reason no design with this head reaches the 22 of arbitrary pose
    // pairs, by finite differences: along one edge (camera square to the
    // plate, any yaw, either wrist, level or inclined) a change of d6 or
    // φ6 moves x, y of the camera point and the plate-normal height of the
    // laser point by the same amount in every pose, so no relative move
    // sees it; a change of d5 does not.
    use straightedge::campaign::Axis;
    use straightedge::design::{LineDesign, default_head, line_joints};
    use straightedge::robot::{ParamSet, preset};
    let robot = preset::kr15_2();
    let set = ParamSet::geometric(&robot);
    let names = set.names();
    let head = default_head();
    let (cam, las) = (head.camera_point_m(), head.laser_point_m());
    for (axis, tilt_deg) in [
        (Axis::X, 0.0),
        (Axis::Y, 0.0),
        (Axis::X, 15.0),
        (Axis::Y, -12.0),
    ] {
        let mut qs = Vec::new();
        for (k, yaw) in [0.0, 70.0, 160.0, 250.0].iter().enumerate() {
            let mut start = [1.0, -0.45, 0.4];
            start[if axis == Axis::X { 0 } else { 1 }] += 0.05 * k as f64;
            let pose = LineDesign {
                name: "edge".into(),
                axis,
                start_m: start,
                steps: 0,
                step_mm: 10.0,
                yaw_deg: *yaw,
                wrist_flipped: k % 2 == 1,
                yaw_swing_deg: 0.0,
                tilt_deg,
                height_swing_mm: 0.0,
            };
            qs.extend(line_joints(&robot, &pose).unwrap());
        }
        let plate = axis.rotation(f64::to_radians(tilt_deg));
        let measured = |r: &straightedge::robot::Robot, q: &[f64]| {
            let c = plate.tr_mul(&r.point(q, &cam).unwrap());
            let l = plate.tr_mul(&r.point(q, &las).unwrap());
            [c.x, c.y, l.z]
        };
        for (name, hidden) in [("d6", true), ("phi6", true), ("d5", false)] {
            let col = names.iter().position(|n| n == name).unwrap();
            let mut delta = vec![0.0; set.len()];
            delta[col] = 1e-4;
            let moved = robot.perturbed(&set, &delta).unwrap();
            // The change each pose sees, relative to the first pose's.
            let change = |q: &[f64]| {
                let (a, b) = (measured(&moved, q), measured(&robot, q));
                [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
            };
            let c0 = change(&qs[0]);
            let spread = qs
                .iter()
                .map(|q| {
                    let c = change(q);
                    (0..3).map(|i| (c[i] - c0[i]).abs()).fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            eprintln!(
                "{axis:?} {tilt_deg}°: {name} += 0.1 mm/mrad changes relative moves by {spread:.2e} m"
            );
            if hidden {
                assert!(spread < 1e-12, "{name}: {spread:e} m");
            } else {
                assert!(spread > 1e-6, "{name}: {spread:e} m");
            }
        }
    }
}

#[test]
fn inclined_plates_measure_like_level_ones() {
    // Edges on fixtures inclined about their own axis, the camera square to
    // them: frames measure in the inclined plane, the lasers along its
    // normal, and the steps agree with the truth as on a level plate.
    use straightedge::campaign::Axis;
    use straightedge::design::{Design, LineDesign};
    let line = |name: &str, axis, start_m, tilt_deg, yaw_deg| LineDesign {
        name: name.into(),
        axis,
        start_m,
        steps: 6,
        step_mm: 10.0,
        yaw_deg,
        wrist_flipped: false,
        yaw_swing_deg: 5.0,
        tilt_deg,
        height_swing_mm: 0.0,
    };
    let design = Design {
        name: "inclined".into(),
        lines: vec![
            line("x15", Axis::X, [0.9, -0.45, 0.4], 15.0, 90.0),
            line("y12", Axis::Y, [1.0, -0.5, 0.35], -12.0, 0.0),
        ],
    };
    let dir = tempfile::tempdir().unwrap();
    let truth = synthesize(dir.path(), &design, &SynthOptions::default()).unwrap();
    let manifest = std::fs::read_to_string(dir.path().join("manifest.toml")).unwrap();
    assert!(manifest.contains("tilt_deg = 15.0"), "{manifest}");
    // Offsets only: the plates' axes are the question here, and the
    // truth itself is then the reference.
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let r = run(&c, &dir.path().join("results"), &fixed_trends()).unwrap();
    assert!(
        r.summary.frames_failed.is_empty(),
        "{:?}",
        r.summary.frames_failed
    );
    let mut d = [Vec::new(), Vec::new(), Vec::new()];
    for s in &r.steps {
        assert!(s.excluded.is_empty(), "{:?}", s.excluded);
        let t = truth
            .steps
            .iter()
            .find(|t| t.line == s.line && t.step == s.step)
            .unwrap();
        for (c, dc) in d.iter_mut().enumerate() {
            dc.push(s.error_um[c].unwrap() - t.error_um[c]);
        }
    }
    let (rx, ry, rz) = (rms(&d[0]), rms(&d[1]), rms(&d[2]));
    let laser = laser_step_sigma_um(&c.manifest.head);
    eprintln!(
        "inclined plates, per-step error vs truth (µm RMS): x {rx:.4}, y {ry:.4}, z {rz:.3} (laser {laser:.3})"
    );
    // A level plate gives 0.028 / 0.019 µm: the same noise here.
    assert!(rx <= 0.05 && ry <= 0.05, "x/y ≤ 0.05 µm RMS");
    assert!(rz <= 2.0 * laser, "z within 2× the laser noise");
    // Mixing up plate and base axes would show: the true errors in base
    // axes, computed here from the assigned errors, differ from those in
    // the plate's axes by several times the bound.
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let actual = c.robot.perturbed(&set, &truth.errors).unwrap();
    let head_points = straightedge::pipeline::head_points(&c);
    let mut mix = Vec::new();
    for s in &r.steps {
        let t = truth
            .steps
            .iter()
            .find(|t| t.line == s.line && t.step == s.step)
            .unwrap();
        let point = |robot: &straightedge::robot::Robot, q: &[f64]| {
            robot.point(q, &head_points[0]).unwrap()
        };
        let mv = |robot: &straightedge::robot::Robot| {
            point(robot, &s.q_rad[1]) - point(robot, &s.q_rad[0])
        };
        // The actual camera images where its axis (the flange's z) meets
        // the ruler's plane, laid through its camera point at the line's
        // first frame, square to the plate's normal.
        let focus = point(&actual, &c.focus_q_rad(&s.line).unwrap());
        let normal = s.axes.column(2).into_owned();
        let seen = |q: &[f64]| {
            let x = point(&actual, q);
            let a = actual.flange(q).unwrap().r * nalgebra::Vector3::z();
            x - (x - focus).dot(&normal) / a.dot(&normal) * a
        };
        let base_seen = (seen(&s.q_rad[1]) - seen(&s.q_rad[0]) - mv(&c.robot)) * 1e6;
        let base = (mv(&actual) - mv(&c.robot)) * 1e6;
        mix.push(base.y - t.error_um[1]);
        // The plate-axes truth is the base one rotated (an independent
        // check of the synthesis's truth).
        let plate = s.axes.tr_mul(&base_seen);
        assert!((plate.x - t.error_um[0]).abs() < 1e-6 && (plate.y - t.error_um[1]).abs() < 1e-6);
    }
    let mixed = rms(&mix);
    eprintln!("base-axes y against plate-axes y: {mixed:.3} µm RMS");
    assert!(mixed > 5.0 * 0.05, "{mixed}");
    // The identification in plate axes: within 3σ of the truth on what it
    // determines, and the calibrated model predicts the moves to the noise.
    let (rank, chi2) = identified_against_truth(&c, &r, &truth.errors);
    eprintln!("inclined plates: rank {rank}, χ² {chi2:.1}");
    // Against what `observe` predicts from the design's poses alone: at
    // least its rank at the typical noise (the run's rows carry their own,
    // smaller σ), at most its rank in exact arithmetic.
    let predicted = from_design(&design, &observe_fixed()).unwrap();
    assert!(
        (predicted.rank..=predicted.structural_rank).contains(&rank),
        "{rank} vs {} / {}",
        predicted.rank,
        predicted.structural_rank
    );
    let steps = straightedge::fuse::relative_steps(&r.steps, |l| c.focus_q_rad(l));
    let res = residuals_um(&r.calibrated, &set, (&head_points, [0.0; 2]), &steps).unwrap();
    for (comp, noise) in [(0, rx.max(0.02)), (1, ry.max(0.02)), (2, laser)] {
        let v: Vec<f64> = res.iter().filter_map(|x| x[comp]).collect();
        let after = rms(&v);
        eprintln!("inclined plates, after calibration, component {comp}: {after:.4} µm RMS");
        assert!(
            after <= 2.0 * noise,
            "component {comp}: {after} µm (noise {noise})"
        );
    }
}

#[test]
fn oblique_views_and_bad_tilts_are_refused_with_the_reason() {
    let dir = one_short_line(3);
    let m = std::fs::read_to_string(dir.path().join("manifest.toml")).unwrap();
    // A level line said to lie on a 3° fixture: the camera would look at
    // that plate 3° off square, where the height moves the point it sees.
    std::fs::write(
        dir.path().join("oblique.toml"),
        m.replace("step_mm = 10.0", "step_mm = 10.0\ntilt_deg = 3.0"),
    )
    .unwrap();
    let c = campaign::load(&dir.path().join("oblique.toml")).unwrap();
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    for s in &r.steps {
        assert!(s.error_um[0].is_none() && s.error_um[1].is_none());
        assert!(
            s.excluded.iter().any(|e| matches!(
                e,
                Exclusion::FrameView {
                    problem: ViewProblem::OffSquare { angle_deg },
                    ..
                } if (angle_deg - 3.0).abs() < 5e-4
            )),
            "{:?}",
            s.excluded
        );
    }
    // A tilt beyond what a fixture does, named with its line.
    std::fs::write(
        dir.path().join("steep.toml"),
        m.replace("step_mm = 10.0", "step_mm = 10.0\ntilt_deg = 60.0"),
    )
    .unwrap();
    let msg = campaign::load(&dir.path().join("steep.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("steep.toml") && msg.contains("line[0]") && msg.contains("tilt_deg 60"),
        "{msg}"
    );
}

/// RMS (µm) per component of what `model` predicts against what the
/// actual robot does, on the frames of `series` after eliminating what they
/// leave free (each line's offsets, and yaw and slope where free):
/// `model`'s residuals less the actual robot's on the same rows. The
/// elimination is linear in the rows for regressors fixed by the measured
/// places, so the noise cancels exactly and the actual robot scores 0: how
/// well a model reproduces the real motion, not the measurements.
fn model_vs_actual_um(
    c: &campaign::Campaign,
    series: &[straightedge::identify::relative::Series],
    model: &straightedge::robot::Robot,
    actual: &straightedge::robot::Robot,
) -> [f64; 3] {
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let problem = straightedge::identify::relative::SeriesProblem {
        model: straightedge::identify::relative::HeadModel {
            nominal: &c.robot,
            set: &set,
            points_m: straightedge::pipeline::head_points(c),
            head: Vec::new(),
            axis_rad: [0.0; 2],
        },
        series,
    };
    let (m, a) = (
        problem.residuals(model).unwrap(),
        problem.residuals(actual).unwrap(),
    );
    assert_eq!(m.len(), a.len());
    let d: Vec<_> = m
        .iter()
        .zip(&a)
        .map(|((cm, em), (ca, ea))| {
            assert_eq!(cm, ca);
            (*cm, em - ea)
        })
        .collect();
    component_rms_um(&d)
}

/// The short design synthesised in `dir` with every ruler yawed and every
/// flat sloped 100 µrad (signs alternating by line): the campaign and its
/// truth.
fn misaligned_short(
    dir: &std::path::Path,
) -> (
    campaign::Campaign,
    straightedge::synth::campaign::CampaignTruth,
) {
    let truth = synthesize(
        dir,
        &short_design(),
        &SynthOptions {
            ruler_yaw_urad: 100.0,
            flat_slope_urad: 100.0,
            ..Default::default()
        },
    )
    .unwrap();
    (campaign::load(&dir.join("manifest.toml")).unwrap(), truth)
}

#[test]
fn a_yawed_ruler_and_a_sloped_flat_need_free_trends() {
    // Rulers 100 µrad off their base axis and flats sloping 100 µrad along
    // their lines (signs alternating): 1 µm per 10 mm step across the ruler
    // and in z, which offsets alone take for robot errors. With each line's
    // drift free the calibrated model follows the actual robot to the
    // noise; with offsets only it follows the misalignment.
    let dir = tempfile::tempdir().unwrap();
    let (c, truth) = misaligned_short(dir.path());
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let actual = c.robot.perturbed(&set, &truth.errors).unwrap();
    let laser = laser_step_sigma_um(&c.manifest.head) / 2f64.sqrt();
    let fixed = run(&c, &dir.path().join("fixed"), &fixed_trends()).unwrap();
    let free = run(&c, &dir.path().join("free"), &RunOptions::default()).unwrap();
    // Both models measured the same way: against the actual robot's motion
    // along each line up to the line's offsets and drift (what a line with
    // a free drift cannot tell from the ruler's yaw or the flat's slope).
    let e_free = model_vs_actual_um(&c, &free.series, &free.calibrated, &actual);
    let e_fixed = model_vs_actual_um(&c, &free.series, &fixed.calibrated, &actual);
    let e_nominal = model_vs_actual_um(&c, &free.series, &c.robot, &actual);
    eprintln!(
        "model vs the actual robot, offsets and drift removed (µm RMS x/y/z): nominal {e_nominal:.3?}, offsets-only calibration {e_fixed:.3?} (rank {}), drift-free calibration {e_free:.3?} (rank {})",
        fixed.summary.rank, free.summary.rank
    );
    // Within 3× of what docs/CAMPAIGN.md states (0.010 / 0.008 in x, y),
    // and in z below a frame's laser noise.
    assert!(e_free[0] <= 0.03 && e_free[1] <= 0.03, "{e_free:?}");
    assert!(e_free[2] <= laser, "{e_free:?} (a frame's laser σ {laser})");
    // The offsets-only calibration took the misalignment for robot errors
    // (1.45 / 0.31 / 0.70 µm documented): across the plate (x, y together)
    // at least 20× worse, and worse in z.
    let xy = |e: &[f64; 3]| e[0].hypot(e[1]);
    assert!(
        xy(&e_fixed) > 20.0 * xy(&e_free) && xy(&e_fixed) > 0.2,
        "{e_fixed:?}"
    );
    assert!(e_fixed[2] > e_free[2], "{e_fixed:?}");
    // The ranks at the run's rule: 10 and 8 (with offsets only, part of
    // the yaw taken for robot errors). Each laser's height is a row of its
    // own, so the free run also sees the flange's tilt across the head,
    // which the lasers' mean height alone (7) did not.
    assert_eq!((fixed.summary.rank, free.summary.rank), (10, 8));
    // The price: up to offsets only, the drift-free model misses the robot
    // errors that move a line's points linearly along it.
    // With the yaw and slope free the model's curvature moves the
    // strongest directions by more than their σ (docs/CAMPAIGN.md): each
    // within 3σ of the same campaign identified noise-free, their χ² in
    // its 99.8 % band (the σ's honest with the yaw and slope free).
    let (rank, chi2) = identified_against_noise_free(&c, &free, &truth.errors);
    let (lo, hi) = (
        chi2_quantile(rank as f64, -3.09),
        chi2_quantile(rank as f64, 3.09),
    );
    eprintln!(
        "drift free: {rank} directions, χ² against the noise-free estimate {chi2:.1} ({lo:.1}–{hi:.1})"
    );
    assert!(
        chi2 >= lo && chi2 <= hi,
        "χ² {chi2:.1} outside {lo:.1}–{hi:.1}"
    );
    let e_price = model_vs_actual_um(&c, &fixed.series, &free.calibrated, &actual);
    eprintln!("drift-free calibration vs the actual robot, offsets only removed: {e_price:.2?} µm");
    assert!(e_price[0].max(e_price[1]) > 1.0, "{e_price:?}");
    // The run says so too: the frames' residuals with the drift removed.
    assert!(fixed.summary.rms_after_frames_um.is_none());
    let f = free.summary.rms_after_frames_um.unwrap();
    assert!(f[0] <= 0.06 && f[1] <= 0.06 && f[2] <= 2.0 * laser, "{f:?}");
}

#[test]
fn a_move_half_a_pitch_off_the_log_is_rejected_as_ambiguous() {
    // Frame 2's logged A1 turned by 0.0327°: the computed move puts the
    // camera point about 0.5 mm (half a pitch) from where the frames see
    // it, so N·pitch + fine part cannot be told from its neighbour: both
    // steps touching frame 2 are rejected along the ruler, saying why; the
    // others are used.
    let dir = one_short_line(4);
    let log = dir.path().join("y1/controller.csv");
    let text = std::fs::read_to_string(&log).unwrap();
    let edited: Vec<String> = text
        .lines()
        .map(|l| {
            if !l.starts_with("frame_0002.png") {
                return l.to_string();
            }
            let mut f: Vec<String> = l.split(',').map(String::from).collect();
            let a1: f64 = f[1].parse().unwrap();
            f[1] = format!("{:.9}", a1 + 0.0327);
            f.join(",")
        })
        .collect();
    std::fs::write(&log, edited.join("\n") + "\n").unwrap();
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    for s in &r.steps {
        let touches = s.step == 1 || s.step == 2;
        let ambiguous = s
            .excluded
            .iter()
            .any(|e| matches!(e, Exclusion::AmbiguousAlong { .. }));
        assert_eq!(ambiguous, touches, "step {}: {:?}", s.step, s.excluded);
        assert_eq!(s.error_um[1].is_none(), touches, "step {}", s.step);
    }
}

#[test]
fn a_kr16_plan_from_urdf_identifies_within_3_sigma_end_to_end() {
    // Table 3's assigned errors at half size: at full size one determined
    // direction comes out 4.6σ from the truth's projection, growing with
    // the square of the errors' size (the model's curvature: the errors'
    // large components in directions the campaign cannot see), as
    // docs/CAMPAIGN.md records; at half size every direction is within 3σ.
    const SCALE: f64 = 0.5;
    // The KR 16-2 imported from ROS-Industrial's URDF, a plan of five short
    // lines for it: its design synthesised (the paper's assigned errors on
    // the imported model's 24 parameters), measured and identified; every
    // determined direction within 3σ of the truth, the rank what `observe`
    // predicts for the plan (at least at the noise, at most exact).
    let plan_file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/plans/kr16_2.toml");
    let plan = straightedge::design::plan::load_plan(&plan_file, None).unwrap();
    assert_eq!(plan.robot.name, "kuka_kr16_2");
    let dir = tempfile::tempdir().unwrap();
    let truth = synthesize(
        dir.path(),
        &plan.design,
        &SynthOptions {
            robot: Some(plan.robot.clone()),
            errors: straightedge::synth::paper::ASSIGNED
                .iter()
                .map(|e| e * SCALE)
                .collect(),
            ..Default::default()
        },
    )
    .unwrap();
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    assert_eq!(c.robot.name, "kuka_kr16_2");
    let r = run(&c, &dir.path().join("results"), &RunOptions::default()).unwrap();
    assert!(
        r.summary.frames_failed.is_empty(),
        "{:?}",
        r.summary.frames_failed
    );
    let (rank, chi2) = identified_against_truth(&c, &r, &truth.errors);
    let predicted = straightedge::design::judge::from_plan(&plan, &Default::default()).unwrap();
    eprintln!(
        "KR 16-2 plan: rank {rank} (observe: {} / {}), χ² {chi2:.1}",
        predicted.rank, predicted.structural_rank
    );
    assert!((predicted.rank..=predicted.structural_rank).contains(&rank));
    assert!(rank >= 6, "{rank}");
}

#[test]
fn the_paper_design_on_a_misaligned_plate_passes_by_default() {
    // The paper's five lines (800 mm along y) on rulers 200 µrad off their
    // axes and flats sloping 100 µrad (signs alternating), what a ruler
    // laid against a fence and a levelled plate give. With each line's yaw
    // and slope free (the default) every gate passes, the frames' χ² in
    // its band, and the run reports each line's yaw and slope within 3σ
    // of the ones laid. With offsets only (`--fixed-trends`) the
    // misalignment is 2–5 µm a step against 0.03 µm of noise: the χ² gate
    // fails and no calibrated robot is written.
    use straightedge::design::paper_design;
    let dir = tempfile::tempdir().unwrap();
    let truth = synthesize(
        dir.path(),
        &paper_design(),
        &SynthOptions {
            seed: 1,
            ruler_yaw_urad: 200.0,
            flat_slope_urad: 100.0,
            ..Default::default()
        },
    )
    .unwrap();
    let c = campaign::load(&dir.path().join("manifest.toml")).unwrap();
    let free = run(&c, &dir.path().join("free"), &RunOptions::default()).unwrap();
    let gates: Vec<String> = free.summary.verdict.failed_lines();
    assert!(free.summary.verdict.passed, "{gates:?}");
    assert_eq!(
        free.summary.calibrated_file.as_deref(),
        Some("calibrated_robot.toml")
    );
    // The calibrated model against the actual motion along each line, up
    // to its offsets, yaw and slope: within 2× the frames' noise (the
    // actual robot's residuals on the same frames; 0.14 / 0.17 / 0.08 of
    // it here).
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let actual = c.robot.perturbed(&set, &truth.errors).unwrap();
    let pred = model_vs_actual_um(&c, &free.series, &free.calibrated, &actual);
    let noise = frame_rms_um(&c, &free.series, &actual);
    eprintln!(
        "paper, yawed plate: model vs actual motion {pred:.4?} µm, frames' noise {noise:.4?} µm"
    );
    for k in 0..3 {
        assert!(pred[k] <= 2.0 * noise[k], "{pred:?} vs {noise:?}");
    }
    common::cell::check_cell(&free.summary.cell, (&truth, &c.lines));
    let text = summary_text(&free.summary);
    assert!(text.contains("y1 ruler yaw "), "{text}");
    let fixed = run(&c, &dir.path().join("fixed"), &fixed_trends()).unwrap();
    assert!(fixed.summary.cell.is_empty());
    assert!(!fixed.summary.verdict.passed);
    let failed: Vec<&str> = fixed
        .summary
        .verdict
        .failed()
        .map(|g| g.name.as_str())
        .collect();
    eprintln!("offsets only: {:?}", fixed.summary.verdict.failed_lines());
    assert!(failed.contains(&"chi2"), "{failed:?}");
    assert_eq!(fixed.summary.calibrated_file, None);
    assert!(!dir.path().join("fixed/calibrated_robot.toml").exists());
}

#[test]
fn a_yaw_or_a_slope_freed_by_name_is_free_alone() {
    // Rulers yawed and flats sloped 100 µrad (short design): freeing the
    // yaws alone by name leaves the slopes in z, and the χ² gate fails on
    // the z rows alone; freeing both kinds by name is the default's model
    // (same rank, passes); a line the campaign lacks is refused, naming
    // the lines it has.
    use straightedge::campaign::trends::{TrendName, TrendSelection};
    let dir = tempfile::tempdir().unwrap();
    let (c, _) = misaligned_short(dir.path());
    let only = |names: &[&str]| RunOptions {
        trends: TrendSelection {
            only: names.iter().map(|n| TrendName::parse(n).unwrap()).collect(),
        },
        ..Default::default()
    };
    // The chi2 gate's per-component figures: "x / y / z rows a / b / c".
    let chi2_xyz = |r: &straightedge::pipeline::RunResult| -> Vec<f64> {
        let g = (r.summary.verdict.gates.iter())
            .find(|g| g.name == "chi2")
            .unwrap();
        let tail = g.found.split("x / y / z rows ").nth(1).unwrap();
        (tail.trim_end_matches(')').split(" / "))
            .map(|v| v.parse().unwrap())
            .collect()
    };
    let yaws = run(&c, &dir.path().join("yaws"), &only(&["yaw"])).unwrap();
    assert!(!yaws.summary.verdict.passed);
    let k = chi2_xyz(&yaws);
    assert!(k[2] > 10.0 && k[0] < 2.0 && k[1] < 2.0, "{k:?}");
    assert_eq!(
        yaws.summary.trends_free.as_deref(),
        Some("every line's ruler yaw")
    );
    let both = run(&c, &dir.path().join("both"), &only(&["yaw", "slope"])).unwrap();
    let default = run(&c, &dir.path().join("default"), &RunOptions::default()).unwrap();
    assert!(both.summary.verdict.passed && default.summary.verdict.passed);
    assert_eq!(both.summary.rank, default.summary.rank);
    assert_eq!(chi2_xyz(&both), chi2_xyz(&default));
    // One line's yaw alone: only its series turn.
    let y1 = run(&c, &dir.path().join("only-y1"), &only(&["y1.yaw"])).unwrap();
    let turned: Vec<bool> = (y1.series.iter())
        .map(|s| s.trends.contains(&straightedge::robot::Component::X))
        .collect();
    assert_eq!(turned.iter().filter(|t| **t).count(), 1, "{turned:?}");
    assert!(
        y1.series
            .iter()
            .all(|s| !s.trends.contains(&straightedge::robot::Component::Z))
    );
    let e = run(&c, &dir.path().join("bad"), &only(&["q9.slope"])).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("q9.slope") && e.contains("y1, y2, x1, x2, x3"),
        "{e}"
    );
}
