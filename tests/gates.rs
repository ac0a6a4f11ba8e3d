//! The quality gates of `run` and the list of what to trust: a run whose
//! input is wrong writes no calibrated robot and says why everywhere; a
//! good run says what passed; the determined combinations are determined.

mod common;

use common::{straightedge, synth_short as synth};
use straightedge::identify::{
    ColumnScaling, DETERMINED_ALONE, RankRule, TriangularFactor, identifiability,
};

fn run(dir: &std::path::Path, to: &str, extra: &[&str]) -> std::process::Output {
    straightedge()
        .current_dir(dir)
        .args(["run", "c/manifest.toml", "--out", to, "--json"])
        .arg(format!("{to}.json"))
        .args(extra)
        .output()
        .unwrap()
}

fn summary(dir: &std::path::Path, to: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{to}.json"))).unwrap()).unwrap()
}

fn failed_gates(s: &serde_json::Value) -> Vec<String> {
    s["verdict"]["gates"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|g| g["passed"] == false)
        .map(|g| g["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_log_in_another_axis_convention_writes_no_calibrated_robot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "2");
    // The good run first: every gate passes, the verdict is green and
    // first on the page, the file says what its values are.
    let out = run(d, "good", &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = summary(d, "good");
    assert_eq!(s["verdict"]["passed"], true);
    assert_eq!(s["verdict"]["gates"].as_array().unwrap().len(), 7);
    let toml = std::fs::read_to_string(d.join("good/calibrated_robot.toml")).unwrap();
    assert!(toml.contains("minimum-norm solution"), "{toml}");
    assert!(toml.contains("only the determined combinations carry"));
    let html = std::fs::read_to_string(d.join("good/report/index.html")).unwrap();
    let verdict = html.find("class=\"verdict pass\"").expect("green verdict");
    assert!(verdict < html.find("<h2>Summary</h2>").unwrap());
    assert!(html.contains("Determined only in combination"));
    // The parameter table's nominal column carries its unit.
    let a2 = html.find("<tr><td>a2</td><td>").expect("a2's row");
    assert!(
        html[a2..a2 + 60].contains(" mm</td>"),
        "{}",
        &html[a2..a2 + 60]
    );
    // The Table 1 model (ψ = θ) against a log in KUKA's conventions: every
    // view is off square, the run stops before identifying, says why and
    // writes nothing calibrated.
    let nominal = straightedge::robot::file::load_robot(&d.join("c/robot.toml")).unwrap();
    let mut r = straightedge::robot::preset::kr15_2_table1();
    r.tool_m = nominal.tool_m;
    let write_robot = |r: &straightedge::robot::Robot| {
        std::fs::write(
            d.join("c/robot.toml"),
            straightedge::robot::file::robot_to_toml(r),
        )
        .unwrap();
    };
    write_robot(&r);
    let out = run(d, "table1", &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!d.join("table1/calibrated_robot.toml").exists());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("off square"), "{stderr}");
    assert!(d.join("table1/failed.txt").is_file());
    // A robot file 2 mm off the controller's a2: the views stay square, the
    // identification even absorbs it, but the log disagrees with the model,
    // so nothing calibrated is written.
    let mut r = nominal.clone();
    r.joints[1].a_m += 0.002;
    write_robot(&r);
    let out = run(d, "bad", &[]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        d.join("bad.json").is_file(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!d.join("bad/calibrated_robot.toml").exists());
    assert!(!d.join("bad/calibrated_robot.UNVERIFIED.toml").exists());
    let s = summary(d, "bad");
    assert_eq!(s["verdict"]["passed"], false);
    let failed = failed_gates(&s);
    assert!(failed.contains(&"controller log".to_string()), "{failed:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    for name in &failed {
        assert!(
            stderr.contains(&format!("gate failed: c/manifest.toml: {name}:")),
            "{stderr}"
        );
        assert!(stdout.contains(&format!("[FAIL] {name}:")), "{stdout}");
    }
    assert!(stdout.contains("NOT calibrated_robot.toml"));
    let html = std::fs::read_to_string(d.join("bad/report/index.html")).unwrap();
    let verdict = html.find("class=\"verdict fail\"").expect("red verdict");
    assert!(verdict < html.find("<h2>Summary</h2>").unwrap());
    // --force: written under another name, the failed gates in its header,
    // and still exit 1.
    let out = run(d, "forced", &["--force"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!d.join("forced/calibrated_robot.toml").exists());
    let text = std::fs::read_to_string(d.join("forced/calibrated_robot.UNVERIFIED.toml")).unwrap();
    assert!(text.starts_with("# UNVERIFIED"));
    assert!(text.contains("#   controller log: "), "{text}");
    // The header is comments only: the file still loads as a robot.
    straightedge::robot::file::load_robot(&d.join("forced/calibrated_robot.UNVERIFIED.toml"))
        .unwrap();
}

#[test]
fn rank_and_steps_kept_gates_follow_their_options() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "2");
    // 30 of 24 unknowns cannot be reached.
    let out = run(d, "r", &["--min-rank", "30"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(failed_gates(&summary(d, "r")), ["rank"]);
    // Four frames of x1 spoilt: its 10 steps keep 5 (frames 2..6 gone →
    // steps 1..5 lose a frame), below 80 %, and the run says which line.
    for k in 2..6 {
        std::fs::write(d.join(format!("c/x1/frames/frame_{k:04}.png")), b"garbage").unwrap();
    }
    let out = run(d, "k", &[]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(d, "k");
    assert_eq!(failed_gates(&s), ["steps kept"]);
    let kept = gate(&s, "steps kept");
    assert!(
        kept["found"].as_str().unwrap().contains("x1 5 of 10"),
        "{kept}"
    );
    // 50 % allowed: it passes.
    let out = run(d, "k50", &["--min-kept", "50"]);
    assert_eq!(out.status.code(), Some(1), "the spoilt frames still fail");
    assert!(failed_gates(&summary(d, "k50")).is_empty());
    assert!(d.join("k50/calibrated_robot.toml").is_file());
}

/// Overwrites with garbage every frame `k` of every line for which
/// `spoil(k)` holds.
fn spoil_frames(d: &std::path::Path, spoil: impl Fn(usize) -> bool) {
    for line in ["y1", "y2", "x1", "x2", "x3"] {
        for e in std::fs::read_dir(d.join("c").join(line).join("frames")).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_stem().unwrap().to_str().unwrap().to_string();
            let k: usize = name.trim_start_matches("frame_").parse().unwrap();
            if spoil(k) {
                std::fs::write(&p, b"garbage").unwrap();
            }
        }
    }
}

#[test]
fn every_frame_failed_writes_no_calibrated_robot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "2");
    spoil_frames(d, |_| true);
    let out = run(d, "r", &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!d.join("r/calibrated_robot.toml").exists());
    assert!(!d.join("r/calibrated_robot.UNVERIFIED.toml").exists());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no frame was measured"), "{stderr}");
}

/// The gate named `name` of a summary.
fn gate(s: &serde_json::Value, name: &str) -> serde_json::Value {
    s["verdict"]["gates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["name"] == name)
        .unwrap_or_else(|| panic!("no gate {name}: {s}"))
        .clone()
}

/// The χ²/ν of x, y, z rows from the χ² gate's text ("x / y / z rows a / b / c)").
fn chi2_xyz(g: &serde_json::Value) -> [f64; 3] {
    let found = g["found"].as_str().unwrap();
    let tail = &found[found.find("x / y / z rows ").expect("per component") + 15..];
    let v: Vec<f64> = tail
        .trim_end_matches(')')
        .split(" / ")
        .map(|t| t.parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

/// Edits the campaign's manifest, as text.
fn edit_manifest(d: &std::path::Path, edit: impl Fn(String) -> String) {
    let p = d.join("c/manifest.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let edited = edit(text.clone());
    assert_ne!(edited, text, "the edit changed nothing");
    std::fs::write(p, edited).unwrap();
}

#[test]
fn convergence_chi2_and_errors_after_gates_fail_on_their_cases() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "2");
    let honest = run(d, "honest", &[]);
    assert_eq!(honest.status.code(), Some(0));
    let honest = chi2_xyz(&gate(&summary(d, "honest"), "chi2"));
    // One Gauss-Newton step only: the convergence gate fails, names the
    // limit, and nothing calibrated is written.
    let out = run(d, "one", &["--max-iterations", "1"]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(d, "one");
    assert!(failed_gates(&s).contains(&"convergence".to_string()));
    let g = gate(&s, "convergence");
    assert!(
        g["found"]
            .as_str()
            .unwrap()
            .contains("iteration limit reached after 1 iteration"),
        "{g}"
    );
    assert!(!d.join("one/calibrated_robot.toml").exists());
    // The lasers said to be twice as good as they are (σ halved): the z
    // rows' χ² grows 4-fold (a little less, as the fit now leans on them),
    // outside the band; the camera's rows hardly move.
    edit_manifest(d, |t| {
        t.replace(
            "model = \"M5L/10\"\n",
            "model = \"M5L/10\"\nnoise_mm = 0.00025\n",
        )
        .replace(
            "model = \"M52L/2\"\n",
            "model = \"M52L/2\"\nnoise_mm = 0.0005\n",
        )
    });
    let out = run(d, "sigma", &[]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(d, "sigma");
    assert_eq!(failed_gates(&s), ["chi2"]);
    let claimed = chi2_xyz(&gate(&s, "chi2"));
    eprintln!("lasers' σ halved: χ²/ν x/y/z {honest:.3?} → {claimed:.3?}");
    let ratio = claimed[2] / honest[2];
    assert!(
        (3.0..=4.05).contains(&ratio),
        "z χ² {honest:?} → {claimed:?}"
    );
    for k in 0..2 {
        assert!(
            (claimed[k] / honest[k] - 1.0).abs() < 0.15,
            "{honest:?} → {claimed:?}"
        );
    }
    assert!(!d.join("sigma/calibrated_robot.toml").exists());
    // The head described with its image's u axis the wrong way round (a
    // camera mounted mirrored): x is measured with the wrong sign, the fit
    // trades z for it, and z comes out worse than before calibration.
    edit_manifest(d, |t| {
        t.replace("noise_mm = 0.00025\n", "")
            .replace("noise_mm = 0.0005\n", "")
            .replace(
                "camera_u_axis = [1.0, 0.0, 0.0]",
                "camera_u_axis = [-1.0, 0.0, 0.0]",
            )
    });
    // With each line's yaw and slope free (the default) the frames' fit
    // improves on nominal, but no model fits them: χ² fails, and nothing is
    // written.
    let out = run(d, "mirrored-free", &[]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(d, "mirrored-free");
    let failed = failed_gates(&s);
    assert!(failed.contains(&"chi2".to_string()), "{failed:?}");
    assert!(!d.join("mirrored-free/calibrated_robot.toml").exists());
    // With them fixed the steps are compared, and z gets worse.
    let out = run(d, "mirrored", &["--fixed-trends"]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(d, "mirrored");
    let failed = failed_gates(&s);
    assert!(failed.contains(&"errors after".to_string()), "{failed:?}");
    let g = gate(&s, "errors after");
    let found = g["found"].as_str().unwrap();
    assert!(found.starts_with("worse after calibration: z "), "{g}");
    // The figures on the gate are the summary's own RMS before and after.
    let (before, after) = (&s["rms_before_um"], &s["rms_after_um"]);
    assert!(
        after[2].as_f64().unwrap() > before[2].as_f64().unwrap(),
        "{before} {after}"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("gate failed: c/manifest.toml: errors after: worse"),
        "{stderr}"
    );
    assert!(!d.join("mirrored/calibrated_robot.toml").exists());
}

#[test]
fn laser_rows_alone_fail_the_camera_gate() {
    // Every second frame spoilt: every step (a pair of neighbouring frames)
    // loses its camera rows, while every frame's laser readings stay.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "2");
    spoil_frames(d, |k| k.is_multiple_of(2));
    let out = run(d, "r", &[]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(d, "r");
    let failed = failed_gates(&s);
    assert!(failed.contains(&"camera rows".to_string()), "{failed:?}");
    assert_eq!(
        gate(&s, "camera rows")["found"],
        "0 rows from the frames",
        "{s}"
    );
    // Without camera rows there is nothing to compare across the ruler.
    let after = gate(&s, "errors after");
    assert!(
        after["found"]
            .as_str()
            .unwrap()
            .starts_with("RMS x/y/z — / — / "),
        "{after}"
    );
    assert!(!d.join("r/calibrated_robot.toml").exists());
    assert!(!d.join("r/calibrated_robot.UNVERIFIED.toml").exists());
}

/// A factor of the rows `a` (each of `n` unknowns then the right-hand
/// side).
fn factor(rows: &[Vec<f64>]) -> TriangularFactor {
    let n = rows[0].len() - 1;
    let k = rows.len();
    let mut f = TriangularFactor::new(n);
    let mut block = vec![0.0; k * (n + 1)];
    for (r, row) in rows.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            block[c * k + r] = *v;
        }
    }
    f.fold_columns(&mut block, k).unwrap();
    f
}

#[test]
fn combinations_are_determined_and_parameters_alone_above_the_threshold() {
    // Unknowns p, q, r, s: p seen alone; q and r only as their sum (two
    // parallel columns); s never. Rows weighted (σ = 1).
    let rows: Vec<Vec<f64>> = (0..40)
        .map(|i| {
            let t = f64::from(i) * 0.1;
            vec![1.0 + t, t.sin(), t.sin(), 0.0, 0.3 * t]
        })
        .collect();
    let names: Vec<String> = ["p", "q", "r", "s"].iter().map(|s| s.to_string()).collect();
    let f = factor(&rows);
    let id = identifiability(
        &f,
        &names,
        &RankRule::Relative(1e-9),
        &ColumnScaling::Given(vec![1.0; 4]),
        Some(1.0),
    )
    .unwrap();
    assert_eq!(id.rank, 2);
    let alone: Vec<&str> = id.identified_names();
    assert_eq!(alone, ["p"]);
    for p in &id.per_parameter {
        assert_eq!(
            p.identifiable,
            p.identifiability >= DETERMINED_ALONE,
            "{}",
            p.name
        );
    }
    // One determined combination, q + r (unit norm), and its σ: the rows
    // hold q + r with p, so compute Var(q + r)/2 from the 2-column problem
    // [p, u = (q + r)] by hand: (AᵀA)⁻¹.
    assert_eq!(id.determined_combinations.len(), 1);
    let c = &id.determined_combinations[0];
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (c.coefficients[1].abs() - h).abs() < 1e-9
            && (c.coefficients[1] - c.coefficients[2]).abs() < 1e-9
    );
    assert!(c.coefficients[0].abs() < 1e-9 && c.coefficients[3].abs() < 1e-9);
    let (mut a11, mut a12, mut a22) = (0.0, 0.0, 0.0);
    for r in &rows {
        a11 += r[0] * r[0];
        a12 += r[0] * r[1];
        a22 += r[1] * r[1];
    }
    // value = (q + r)/√2 = u/√2 with u the column's coefficient sum: the
    // column of u is r[1], so Var(u) = [(AᵀA)⁻¹]₂₂ and Var(value) = Var(u)/2
    // where u multiplies r[1] = the column of q (= the column of r): the
    // model holds q·r1 + r·r1 = (q + r)·r1.
    let var_u = a11 / (a11 * a22 - a12 * a12);
    let expected = (var_u / 2.0).sqrt();
    let got = c.std.unwrap();
    assert!(
        (got - expected).abs() < 1e-9 * expected.max(1.0),
        "{got} vs {expected}"
    );
    // s is never seen, and q − r is not determined.
    assert_eq!(id.null_space.len(), 2);
}
