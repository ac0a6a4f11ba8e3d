//! The head procedure (`--design head`, `run --hold-robot --free head`):
//! turns about A6 at two heights measure the camera point and the optical
//! axis' tilt on the flange with the robot held at its model, and the head
//! so measured lets a DH campaign on the same perturbed head pass its
//! gates and predict a held-out line at the noise.

mod common;

use common::{assert_ok, held_out_at_noise, straightedge};
use straightedge::campaign;
use straightedge::design::head_design;
use straightedge::identify::head::HeadParam;
use straightedge::pipeline::{RunOptions, run};
use straightedge::synth::campaign::{SynthOptions, synthesize};
use straightedge::synth::head::HeadErrors;

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every head quantity 100 µm / 1 mrad off the manifest's (signs from seed
/// 1), as `synth campaign --head-error-um 100 --head-error-mrad 1`.
fn perturbed() -> HeadErrors {
    HeadErrors::seeded(1, 2, 100.0, 1.0)
}

/// The χ² gate's finding in `verdict`, in words.
fn chi2(verdict: &straightedge::pipeline::gates::Verdict) -> &str {
    let gate = verdict.gates.iter().find(|g| g.name == "chi2");
    gate.map_or("no χ² gate", |g| g.found.as_str())
}

/// The identified error and σ of head unknown `name` in identified.json.
fn identified(id: &serde_json::Value, name: &str) -> (f64, f64, bool) {
    let p = id["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("{name} not identified"));
    (
        p["error"].as_f64().unwrap(),
        p["sigma"].as_f64().unwrap(),
        p["identifiable"].as_bool().unwrap(),
    )
}

#[test]
fn the_head_procedure_recovers_the_camera_point_and_the_axis_tilt_on_an_exact_robot() {
    // A robot exactly its model, so that the head's truth is truth.json's
    // errors themselves (with the paper's DH errors the procedure measures
    // the head about the actual A6 axis: the next test).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let truth = synthesize(
        &d.join("c"),
        &head_design(),
        &SynthOptions {
            errors: vec![0.0; 24],
            head_errors: perturbed(),
            ..Default::default()
        },
    )
    .unwrap();
    let out = straightedge()
        .current_dir(d)
        .args(["run", "c/manifest.toml", "--out", "held", "--hold-robot"])
        .args(["--free", "head", "--json", "held.json"])
        .output()
        .unwrap();
    assert_ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("robot held at the manifest's model"),
        "{text}"
    );
    // No height enters a held run: its z RMS is a dash, not a zero.
    let after = (text.lines())
        .find(|l| l.starts_with("per frame with each line's offsets"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(after.ends_with(" / — µm"), "{after}");
    assert_eq!(json(&d.join("held.json"))["verdict"]["passed"], true);
    // The head alone: no robot file beside it.
    assert!(d.join("held/calibrated_head.toml").exists());
    assert!(!d.join("held/calibrated_robot.toml").exists());
    assert!(!d.join("held/calibrated_dh.csv").exists());
    let id = json(&d.join("held/identified.json"));
    // Exactly these four are determined; every other head unknown is
    // reported as not, and no robot parameter is an unknown.
    let names: Vec<&str> = id["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), HeadParam::all(2).len(), "{names:?}");
    let e = &truth.head_errors;
    let want = [
        ("camera_x", e.camera_point_um[0] * 1e-6),
        ("camera_y", e.camera_point_um[1] * 1e-6),
        ("axis_x", e.optical_axis_mrad[0] * 1e-3),
        ("axis_y", e.optical_axis_mrad[1] * 1e-3),
    ];
    for name in &names {
        let (_, _, determined) = identified(&id, name);
        assert_eq!(
            determined,
            want.iter().any(|(n, _)| n == name),
            "{name} determined: {determined}"
        );
    }
    for (name, t) in want {
        let (v, s, _) = identified(&id, name);
        eprintln!("{name}: {v:.4e} ± {s:.1e}, truth {t:.4e}");
        assert!((v - t).abs() <= 3.0 * s, "{name}: {v} ± {s} against {t}");
    }
    // The σ's: the camera point to a few hundredths of a micrometre, the
    // tilt to a fifth of a milliradian.
    assert!(identified(&id, "camera_x").1 < 0.05e-6);
    assert!(identified(&id, "axis_x").1 < 0.2e-3);
    // The file holds them as a manifest's head: the camera point and the
    // tilt moved by the identified errors.
    let head: toml::Value =
        toml::from_str(&std::fs::read_to_string(d.join("held/calibrated_head.toml")).unwrap())
            .unwrap();
    let tilt = head["head"]["optical_axis_mrad"].as_array().unwrap();
    for (k, name) in ["axis_x", "axis_y"].into_iter().enumerate() {
        let (v, _, _) = identified(&id, name);
        assert!(
            (tilt[k].as_float().unwrap() - v * 1e3).abs() < 1e-9,
            "{name}"
        );
    }
    let point = head["head"]["camera_point_mm"].as_array().unwrap();
    let described = [0.0, 0.0, 200.0];
    for (k, name) in ["camera_x", "camera_y", "camera_z"].into_iter().enumerate() {
        let (v, _, _) = identified(&id, name);
        let at = point[k].as_float().unwrap();
        assert!((at - described[k] - v * 1e3).abs() < 1e-9, "{name}");
    }
}

/// The manifest at `from` with its `[head]` replaced by `head`'s and only
/// the lines `keep` accepts, written to `to` beside it.
fn with_head(
    from: &std::path::Path,
    head: &std::path::Path,
    to: &std::path::Path,
    keep: &dyn Fn(&str) -> bool,
) {
    let mut m: toml::Value = toml::from_str(&std::fs::read_to_string(from).unwrap()).unwrap();
    let h: toml::Value = toml::from_str(&std::fs::read_to_string(head).unwrap()).unwrap();
    m["head"] = h["head"].clone();
    let lines = m["line"].as_array_mut().unwrap();
    lines.retain(|l| keep(l["name"].as_str().unwrap()));
    std::fs::write(to, toml::to_string(&m).unwrap()).unwrap();
}

#[test]
fn the_procedures_head_lets_the_rich_campaign_pass_and_predict_a_held_out_line() {
    // The paper's DH errors and every head quantity 100 µm / 1 mrad off:
    // the head procedure, then the rich design with line r05 held out.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let options = SynthOptions {
        head_errors: perturbed(),
        ..Default::default()
    };
    synthesize(&d.join("head"), &head_design(), &options).unwrap();
    let truth = synthesize(
        &d.join("rich"),
        &straightedge::design::rich_design(),
        &options,
    )
    .unwrap();
    let held = run(
        &campaign::load(&d.join("head/manifest.toml")).unwrap(),
        &d.join("held"),
        &RunOptions {
            hold_robot: true,
            head: HeadParam::all(2),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        held.summary.verdict.passed,
        "{:?}",
        held.summary.verdict.failed_lines()
    );
    // What it measured is the camera point about the actual A6 axis: the
    // head's error and the last link's, a6 along flange x and the tilt
    // α6 of the 200 mm tool about it (first order; the robot's other
    // errors turn it by about 1 mrad, 0.2 µm of 0.16 mm).
    let id = json(&d.join("held/identified.json"));
    let err = |name: &str| {
        let i = truth.parameters.iter().position(|p| p == name).unwrap();
        truth.errors[i]
    };
    let e = &truth.head_errors;
    let tool_m = 0.2;
    for (name, t) in [
        ("camera_x", e.camera_point_um[0] * 1e-6 + err("a6")),
        (
            "camera_y",
            e.camera_point_um[1] * 1e-6 - tool_m * err("alpha6"),
        ),
    ] {
        let (v, s, _) = identified(&id, name);
        eprintln!("{name}: {v:.4e} ± {s:.1e}, head and last link {t:.4e}");
        assert!((v - t).abs() <= 3.0 * s + 0.3e-6, "{name}: {v} against {t}");
    }
    let rich = d.join("rich");
    let head_file = d.join("held/calibrated_head.toml");
    with_head(
        &rich.join("manifest.toml"),
        &head_file,
        &rich.join("measured_head.toml"),
        &|_| true,
    );
    with_head(
        &rich.join("manifest.toml"),
        &head_file,
        &rich.join("eleven.toml"),
        &|n| n != "r05",
    );
    // Without the head measured the eleven lines fail the χ² gate: the
    // camera point's offset the DH errors take (a6, α6), the axis' tilt
    // they cannot.
    let mut plain = campaign::load(&rich.join("manifest.toml")).unwrap();
    plain.lines.retain(|l| l.spec.name != "r05");
    let bare = run(&plain, &d.join("bare"), &RunOptions::default()).unwrap();
    let failed: Vec<&str> = bare
        .summary
        .verdict
        .failed()
        .map(|g| g.name.as_str())
        .collect();
    assert!(failed.contains(&"chi2"), "{failed:?}");
    eprintln!("the manifest's head: {}", chi2(&bare.summary.verdict));
    // With it they pass, and the held-out line is predicted at the noise.
    let eleven = campaign::load(&rich.join("eleven.toml")).unwrap();
    let calibrated = run(&eleven, &d.join("eleven"), &RunOptions::default()).unwrap();
    assert!(
        calibrated.summary.verdict.passed,
        "{:?}",
        calibrated.summary.verdict.failed_lines()
    );
    eprintln!(
        "the procedure's head: {}",
        chi2(&calibrated.summary.verdict)
    );
    let all = campaign::load(&rich.join("measured_head.toml")).unwrap();
    held_out_at_noise(&all, &calibrated.calibrated, "r05", &d.join("validate"));
    // The rich campaign sees the axis' tilt too (its lines' camera heights
    // drift by up to 0.36 mm): freed there, its change from the
    // procedure's is within 3σ of the two.
    let rich_free = run(
        &all,
        &d.join("free"),
        &RunOptions {
            head: vec![HeadParam::AxisX, HeadParam::AxisY],
            ..Default::default()
        },
    )
    .unwrap();
    assert!(rich_free.summary.verdict.passed);
    let free = json(&d.join("free/identified.json"));
    for name in ["axis_x", "axis_y"] {
        let (change, s_rich, determined) = identified(&free, name);
        let (_, s_head, _) = identified(&id, name);
        eprintln!(
            "{name}: the rich campaign moves it by {:.3} ± {:.3} mrad (procedure ± {:.3})",
            change * 1e3,
            s_rich * 1e3,
            s_head * 1e3
        );
        assert!(determined, "{name}");
        assert!(change.abs() <= 3.0 * s_rich.hypot(s_head), "{name}");
    }
}

#[test]
fn hold_robot_needs_a_head_unknown_and_observe_judges_the_procedure_as_run_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Nothing left to identify: a usage error naming what to give, before
    // any manifest is read.
    for args in [
        &[
            "run",
            "none.toml",
            "--out",
            "o",
            "--hold-robot",
            "--free",
            "cell",
        ][..],
        &[
            "observe",
            "--design",
            "head",
            "--hold-robot",
            "--free",
            "cell",
        ][..],
    ] {
        let out = straightedge().current_dir(d).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--hold-robot leaves only the head"), "{err}");
    }
    // observe on the built-in procedure with the robot held: the camera
    // point determined at the noise, and rank 4 in exact arithmetic, the
    // count of what `run` determines (the tilt's σ, 0.1 mrad, is at the
    // noise rule's cut of 0.1 of a typical error).
    let out = straightedge()
        .current_dir(d)
        .args([
            "observe",
            "--design",
            "head",
            "--hold-robot",
            "--free",
            "head",
        ])
        .args(["--json", "o.json"])
        .output()
        .unwrap();
    assert_ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("determined alone: camera_x, camera_y"),
        "{text}"
    );
    assert!(text.contains("exact arithmetic (cut 1e-6): 4"), "{text}");
    // Its rows are the camera's (12 lines of 16 frames, x and y), and the
    // robot's random pose pairs are not its concern.
    assert!(
        text.contains("384 rows (x, y of the camera point; no heights, the robot held"),
        "{text}"
    );
    assert!(text.contains("any orientation): not judged"), "{text}");
    // The JSON report says the robot was held: the head's 13 unknowns
    // (three per laser).
    let report = json(&d.join("o.json"));
    assert_eq!(report["robot_held"], true);
    assert_eq!(report["unknowns"], 13);
}

#[test]
fn robot_and_head_in_one_run_pass_with_the_head_freed_and_fail_without() {
    // The rich design and the head procedure's lines in one campaign
    // (`--design rich-head`), the paper's DH errors, every head quantity
    // 100 µm / 1 mrad off; line r05 held out.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let truth = synthesize(
        &d.join("c"),
        &straightedge::design::catalogue::rich_head_design(),
        &SynthOptions {
            head_errors: perturbed(),
            ..Default::default()
        },
    )
    .unwrap();
    let mut c = campaign::load(&d.join("c/manifest.toml")).unwrap();
    c.lines.retain(|l| l.spec.name != "r05");
    // The robot alone: the χ² gate fails, nothing is written.
    let robot_only = run(&c, &d.join("robot"), &RunOptions::default()).unwrap();
    let failed: Vec<&str> = (robot_only.summary.verdict.failed())
        .map(|g| g.name.as_str())
        .collect();
    assert!(failed.contains(&"chi2"), "{failed:?}");
    eprintln!("robot only: {}", chi2(&robot_only.summary.verdict));
    assert_eq!(robot_only.summary.calibrated_file, None);
    // Robot and head: every gate passes (χ² in its 99.8 % band).
    let both = run(
        &c,
        &d.join("both"),
        &RunOptions {
            head: HeadParam::all(2),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        both.summary.verdict.passed,
        "{:?}",
        both.summary.verdict.failed_lines()
    );
    eprintln!("robot and head: {}", chi2(&both.summary.verdict));
    // Each unknown determined alone is the truth's within 3σ: the DH
    // parameters and the optical axis' tilt about the flange's y, which
    // the procedure's rises see beside the robot (the camera point's x, y
    // stay in combination with a6, alpha6: no turn about A6 tells them
    // apart).
    let id = json(&d.join("both/identified.json"));
    let mut alone = Vec::new();
    for p in id["parameters"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        if !p["identifiable"].as_bool().unwrap() {
            continue;
        }
        let t = match truth.parameters.iter().position(|n| n == name) {
            Some(i) => truth.errors[i],
            None if name == "axis_x" => truth.head_errors.optical_axis_mrad[0] * 1e-3,
            None => panic!("{name} determined alone"),
        };
        let (v, s, _) = identified(&id, name);
        assert!((v - t).abs() <= 3.0 * s, "{name}: {v} ± {s} against {t}");
        alone.push(name.to_string());
    }
    eprintln!("determined alone, each within 3σ: {alone:?}");
    assert!(alone.len() >= 16, "{alone:?}");
    for n in ["camera_x", "camera_y", "a6", "alpha6"] {
        assert!(!alone.iter().any(|a| a == n), "{n} alone");
    }
    // The robot's part: its directions alone and those shared with the
    // head add up to what observe gives the same lines with the head known.
    let mut known = straightedge::design::catalogue::rich_head_design();
    known.lines.retain(|l| l.name != "r05");
    let known = straightedge::design::from_design(&known, &Default::default()).unwrap();
    let [robot, head, shared] = both.summary.trust.robot_head.unwrap();
    eprintln!(
        "directions: robot {robot}, head {head}, together {shared}; with the head known {}",
        known.rank
    );
    assert_eq!(robot + shared, known.rank);
    assert_eq!(shared, 2, "a6 with camera_x, alpha6 with camera_y");
    assert!(head >= 1);
    // The held-out line on the identified robot and head.
    let rich = d.join("c");
    with_head(
        &rich.join("manifest.toml"),
        &d.join("both/calibrated_head.toml"),
        &rich.join("identified_head.toml"),
        &|_| true,
    );
    let all = campaign::load(&rich.join("identified_head.toml")).unwrap();
    held_out_at_noise(&all, &both.calibrated, "r05", &d.join("validate"));
}
