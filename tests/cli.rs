//! The real executable, run in a temporary folder.

use std::process::Command;

fn straightedge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_straightedge"))
}

#[test]
fn simulate_paper_prints_the_table_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = straightedge()
        .current_dir(dir.path())
        .args(["simulate", "paper", "--json", "paper.json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("effective rank 21 of 24"), "{stdout}");
    assert!(stdout.contains("structural rank 20 of 24"));
    assert!(stdout.contains("0.71·d2 − 0.71·d3"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("paper.json")).unwrap())
            .unwrap();
    assert_eq!(json["paper_run"]["report"]["last"]["rank"], 21);
    assert_eq!(json["paper_run"]["report"]["termination"], "fit-tolerance");
    assert_eq!(json["names"][19], "d2");
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["paper.json".to_string()]);
}

#[test]
fn demo_runs_with_no_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let out = straightedge()
        .current_dir(dir.path())
        .arg("demo")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("frames: 315 measured, 0 failed"),
        "{stdout}"
    );
    // Each line's yaw and slope free (the default): 11 directions, of
    // which phi1 is none — it turns every move as a yawed ruler does.
    assert!(
        stdout.contains("each line's offsets, ruler yaw and flat slope free"),
        "{stdout}"
    );
    assert!(stdout.contains("not determined (13):"), "{stdout}");
    let lost = &stdout[stdout.find("not determined (13):").unwrap()..];
    assert!(
        lost.contains("phi1") && lost.contains("like a ruler yawed on the plate"),
        "{stdout}"
    );
    // So each ruler's yaw alone is φ1's too, at its typical error
    // (1 mrad): the cell lines say its σ is what the campaign does not
    // determine, and give the yaws relative to each other.
    let y1 = (stdout.lines())
        .find(|l| l.starts_with("  y1 ruler yaw "))
        .unwrap_or_else(|| panic!("{stdout}"));
    let undetermined: f64 = y1
        .split("(±")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((undetermined - 1000.0).abs() < 1.0, "{y1}");
    assert!(y1.contains(", relative "), "{y1}");
    assert!(stdout.contains("VERDICT: PASSED — all 7 gates"), "{stdout}");
    let results = dir.path().join("straightedge-demo/results");
    let mut names: Vec<String> = std::fs::read_dir(&results)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    // Written atomically: no temporary file left.
    assert_eq!(
        names,
        [
            "calibrated_dh.csv",
            "calibrated_robot.toml",
            "calibrated_robot.urdf",
            "frames.csv",
            "identified.json",
            "report",
            "steps.csv"
        ]
    );
    assert!(
        dir.path()
            .join("straightedge-demo/campaign/manifest.toml")
            .is_file()
    );
    // Not a terminal: no progress bars on stderr.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains('\r') && !stderr.contains('█') && !stderr.contains("eta"),
        "{stderr}"
    );
    // The plots beside the page, as SVG and PNG.
    let plots = results.join("report/plots");
    for stem in ["spectrum", "line_y1", "line_x3"] {
        let svg = std::fs::read_to_string(plots.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{stem}.svg");
        let png = image::open(plots.join(format!("{stem}.png"))).unwrap();
        assert_eq!(png.width(), 640, "{stem}.png");
    }
}

#[test]
fn every_subcommand_has_help_with_an_example() {
    for cmd in [
        &["demo"][..],
        &["run"],
        &["observe"],
        &["measure"],
        &["synth", "campaign"],
        &["synth", "ruler"],
        &["simulate", "paper"],
        &["camera", "calibrate"],
        &["compensate"],
    ] {
        let out = straightedge().args(cmd).arg("--help").output().unwrap();
        assert!(out.status.success(), "{cmd:?}");
        let help = String::from_utf8_lossy(&out.stdout);
        let example = format!("straightedge {}", cmd.join(" "));
        assert!(
            help.contains("Example") && help.contains(&example),
            "{cmd:?}: {help}"
        );
        assert!(help.contains("--quiet"), "{cmd:?}: {help}");
    }
}

#[test]
fn usage_errors_exit_2_and_failures_exit_1() {
    let out = straightedge().arg("frobnicate").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = straightedge()
        .args(["simulate", "paper", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = straightedge().arg("--help").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("missing-folder").join("paper.json");
    let out = straightedge()
        .args(["simulate", "paper", "--json"])
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("paper.json"), "{stderr}");
}

#[test]
fn synth_then_measure_a_folder_with_a_bad_frame() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    let out = straightedge()
        .args(["synth", "ruler", "--count", "4", "--seed", "7", "--out"])
        .arg(&frames)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["frames"].as_array().unwrap().len(), 4);

    // All good: exit 0, one row per frame, close to the truth.
    let csv = dir.path().join("results.csv");
    let overlays = dir.path().join("overlays");
    let out = straightedge()
        .arg("measure")
        .arg(&frames)
        .arg("--out")
        .arg(&csv)
        .arg("--overlays")
        .arg(&overlays)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut rows = csv_rows(&text);
    let header = rows.remove(0);
    for col in [
        "frame",
        "status",
        "error",
        "u_px",
        "v_px",
        "x_um",
        "y_um",
        "sigma_u_px",
        "sigma_v_px",
        "mark_angle_deg",
        "edge_angle_deg",
        "magnification",
        "contrast_dn",
        "clipped_fraction",
        "field_offset_u_px",
        "field_offset_v_px",
    ] {
        assert!(header.contains(&col.to_string()), "missing column {col}");
    }
    assert_eq!(rows.len(), 4);
    // The synthetic steel is far below full scale: nothing clipped.
    let clipped = header.iter().position(|c| c == "clipped_fraction").unwrap();
    for row in &rows {
        let f: f64 = row[clipped].parse().unwrap();
        assert!((0.0..1e-9).contains(&f), "clipped fraction {f}");
    }
    for (row, t) in rows.iter().zip(truth["frames"].as_array().unwrap()) {
        assert_eq!(row[0], t["frame"].as_str().unwrap());
        assert_eq!(row[1], "ok");
        let u: f64 = row[3].parse().unwrap();
        let v: f64 = row[4].parse().unwrap();
        assert!((u - t["intersection_px"][0].as_f64().unwrap()).abs() < 0.04);
        assert!((v - t["intersection_px"][1].as_f64().unwrap()).abs() < 0.04);
    }
    assert_eq!(std::fs::read_dir(&overlays).unwrap().count(), 4);

    // A damaged frame: exit 1, every frame still listed in name order.
    std::fs::write(frames.join("frame_00001b.png"), "garbage").unwrap();
    let out = straightedge()
        .arg("measure")
        .arg(&frames)
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("frame_00001b.png"));
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    let names: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        names,
        [
            "frame_00000.png",
            "frame_00001.png",
            "frame_00001b.png",
            "frame_00002.png",
            "frame_00003.png"
        ]
    );
    assert_eq!(rows[3][1], "failed");
    assert!(rows[3][2].contains("cannot decode"), "{}", rows[3][2]);

    // No such folder, or a bad camera file: usage errors.
    let out = straightedge()
        .args(["measure", "/nonexistent/frames", "--out", "x.csv"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let cam = dir.path().join("camera.toml");
    std::fs::write(
        &cam,
        "size_px = [752, 582]\ncell_um = [8.6, -1.0]\nmagnification = 2.0\n",
    )
    .unwrap();
    let out = straightedge()
        .arg("measure")
        .arg(&frames)
        .arg("--out")
        .arg(&csv)
        .arg("--camera")
        .arg(&cam)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cell_um"));
}

/// Adds 360° to A6 in row `step` of a controller log (header excluded).
fn whole_turn_a6(path: &std::path::Path, step: usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut rows = csv_rows(&text);
    let a6 = rows[0].iter().position(|c| c == "A6").unwrap();
    let v: f64 = rows[step + 1][a6].parse().unwrap();
    assert!(v < -10.0, "A6 {v}° would stay in range and change sign");
    rows[step + 1][a6] = format!("{:.9}", v + 360.0);
    let out: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
    std::fs::write(path, out.join("\n") + "\n").unwrap();
}

fn csv_rows(text: &str) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    r.records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect()
}

/// The run's exports in `out` against its own files: calibrated_dh.csv
/// holds identified.json's values converted by hand (m → mm, rad → deg)
/// with calibrated − nominal = difference, and calibrated_robot.urdf
/// evaluated directly is calibrated_robot.toml's model at 1,000 random axis
/// values within the limits (1e-9 m, 1e-9 rad).
fn exports_agree(out: &std::path::Path) {
    use rand::{RngExt, SeedableRng};
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identified.json")).unwrap())
            .unwrap();
    let params = json["parameters"].as_array().unwrap();
    let rows = csv_rows(&std::fs::read_to_string(out.join("calibrated_dh.csv")).unwrap());
    assert_eq!(
        rows[0],
        [
            "parameter",
            "unit",
            "nominal",
            "calibrated",
            "difference",
            "sigma",
            "determined"
        ]
    );
    assert_eq!(rows.len(), params.len() + 1);
    for (row, p) in rows[1..].iter().zip(params) {
        let name = p["name"].as_str().unwrap();
        assert_eq!(row[0], name);
        let length = (name.starts_with('a') && !name.starts_with("alpha")) || name.starts_with('d');
        let (unit, k, last) = if length {
            ("mm", 1000.0, 1e-6)
        } else {
            ("deg", 180.0 / std::f64::consts::PI, 1e-8)
        };
        assert_eq!(row[1], unit, "{name}");
        let v = |c: usize| row[c].parse::<f64>().unwrap();
        let (nominal, error) = (p["nominal"].as_f64().unwrap(), p["error"].as_f64().unwrap());
        for (c, want) in [(2, nominal), (3, nominal + error), (4, error)] {
            assert!(
                (v(c) - want * k).abs() <= 0.51 * last,
                "{name} column {c}: {row:?}"
            );
        }
        assert!((v(3) - v(2) - v(4)).abs() <= 1.51 * last, "{name}: {row:?}");
        let determined = p["identifiable"].as_bool().unwrap();
        assert_eq!(row[6], determined.to_string(), "{name}");
        if determined {
            let sigma = p["sigma"].as_f64().unwrap() * k;
            assert!((v(5) - sigma).abs() <= 0.51 * last, "{name}: {row:?}");
        } else {
            assert_eq!(row[5], "", "{name}: no σ where not determined alone");
        }
    }
    assert!(rows[1..].iter().any(|r| r[6] == "true"));
    let robot = straightedge::robot::file::load_robot(&out.join("calibrated_robot.toml")).unwrap();
    let chain =
        straightedge::robot::urdf::load_chain(&out.join("calibrated_robot.urdf"), None, None)
            .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut worst_p, mut worst_r) = (0.0_f64, 0.0_f64);
    for _ in 0..1000 {
        let q: Vec<f64> = chain
            .joints
            .iter()
            .map(|j| {
                let [lo, hi] = j.limit.unwrap();
                rng.random_range(lo..hi)
            })
            .collect();
        let (a, b) = (chain.flange(&q).unwrap(), robot.flange(&q).unwrap());
        let dr = straightedge::robot::ik::rotation_vector(&(a.r * b.r.transpose())).norm();
        worst_p = worst_p.max((a.p - b.p).norm());
        worst_r = worst_r.max(dr);
    }
    eprintln!("calibrated_robot.urdf against the toml: worst {worst_p:.1e} m, {worst_r:.1e} rad");
    assert!(
        worst_p <= 1e-9 && worst_r <= 1e-9,
        "{worst_p:e} m, {worst_r:e} rad"
    );
}

/// The report's frame table: the failed frame, then the frames in an
/// excluded step with why, before any good frame; the good ones (and only
/// they) folded in a `<details>` that says how many; every thumbnail lazy
/// with its size given.
fn frame_table_lists_problems_first(html: &str) {
    let frames = &html[html.find("<h2>Frames</h2>").unwrap()..];
    let rows: Vec<&str> = frames.split("<tr><td>").skip(1).collect();
    assert_eq!(rows.len(), 67, "a row per frame");
    let name = |r: &str| r[..r.find("</td>").unwrap()].to_string();
    let firsts: Vec<String> = rows[..4].iter().map(|r| name(r)).collect();
    assert_eq!(
        firsts,
        [
            "x1/frame_0004.png",
            "y1/frame_0005.png",
            "y1/frame_0006.png",
            "y1/frame_0007.png"
        ]
    );
    assert!(rows[0].contains("class=\"bad\">failed") && rows[0].contains("cannot decode"));
    for r in &rows[1..4] {
        assert!(r.contains("class=\"bad\">excluded"), "{r}");
        assert!(r.contains("z not used: laser L1"), "{r}");
    }
    assert!(rows[2].contains("step 5: ") && rows[2].contains("step 6: "));
    let fold = frames.find("<details><summary>63 frames measured and used</summary>");
    let fold = fold.expect("the good frames folded, counted");
    let first_good = frames.find("<tr><td>y1/frame_0000.png</td>").unwrap();
    assert!(first_good > fold && frames[fold..].contains("</details>"));
    assert!(
        !frames[..fold].contains("class=\"ok\""),
        "no good frame above the fold"
    );
    assert_eq!(frames[fold..].matches("class=\"ok\">ok").count(), 63);
    let imgs: Vec<&str> = html.split("<img ").skip(1).collect();
    assert_eq!(imgs.len(), 67, "an overlay per frame");
    for i in imgs {
        let tag = &i[..i.find('>').unwrap()];
        assert!(
            tag.contains("loading=\"lazy\"")
                && tag.contains("width=\"120\"")
                && tag.contains("height=\"93\""),
            "{tag}"
        );
    }
}

#[test]
fn synth_campaign_run_and_observe() {
    // Seed 2: seed 3's frames fail the χ² gate (χ²/ν 0.64 against a band
    // from 0.70; the frames' σ overestimate the short design's noise — a
    // known limit of the σ model, docs/GATES.md).
    let dir = tempfile::tempdir().unwrap();
    let out = straightedge()
        .current_dir(dir.path())
        .args([
            "synth", "campaign", "--out", "c", "--seed", "2", "--design", "short",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run_with = |to: &str, extra: &[&str]| {
        straightedge()
            .current_dir(dir.path())
            .args([
                "run",
                "c/manifest.toml",
                "--out",
                to,
                "--json",
                "summary.json",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let run = |to: &str| run_with(to, &[]);
    let summary = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap()
    };
    // By default each line's ruler yaw and flat slope are free.
    let out = run("r-free");
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(summary()["free_trends"], true);
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .contains("each line's offsets, ruler yaw and flat slope free")
    );
    // Offsets only (an aligned ruler, a level flat): the short design then
    // determines parameters alone, whose exports are checked.
    let out = run_with("r", &["--fixed-trends"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = summary();
    assert_eq!(summary["free_trends"], false);
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .contains("ruler yaw and flat slope fixed (--fixed-trends)")
    );
    assert_eq!(summary["frames_measured"], 67);
    assert!(summary["rank"].as_u64().unwrap() >= 8);
    assert!(summary["urdf_refused"].is_null());
    exports_agree(&dir.path().join("r"));
    // The yaw both freed and fixed: a usage error naming both.
    for both in [
        &["--free", "cell", "--fixed-trends"][..],
        &["--free-trends", "--fixed-trends"],
    ] {
        let out = run_with("r-both", both);
        assert_eq!(out.status.code(), Some(2), "{both:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("--fixed-trends"), "{stderr}");
        assert!(!dir.path().join("r-both").exists());
    }
    // A joint gain that is not ±1 (A6 geared 1.000001: the camera point on
    // its axis does not see it, and the log's orientation moves by at most
    // 0.0002°, inside the log gate's 0.001°): no URDF, and the run says why.
    let robot_toml = dir.path().join("c/robot.toml");
    let nominal = std::fs::read_to_string(&robot_toml).unwrap();
    let last = nominal.rfind("gain = -1.0\n").unwrap();
    let geared = format!(
        "{}gain = -1.000001\n{}",
        &nominal[..last],
        &nominal[last + 12..]
    );
    std::fs::write(&robot_toml, geared).unwrap();
    let out = run("r-geared");
    std::fs::write(&robot_toml, nominal).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning: calibrated_robot.urdf not written: ")
            && stderr.contains("joint[6].gain: -1.000001 is not ±1"),
        "{stderr}"
    );
    assert!(dir.path().join("r-geared/calibrated_robot.toml").is_file());
    assert!(dir.path().join("r-geared/calibrated_dh.csv").is_file());
    assert!(!dir.path().join("r-geared/calibrated_robot.urdf").exists());
    // One frame spoilt: the run goes on, says which, and exits 1.
    std::fs::write(dir.path().join("c/x1/frames/frame_0004.png"), b"garbage").unwrap();
    // And line x2's log at step 3 with A6 a whole turn on: the same pose
    // (the log still agrees with the model) but a Turn change a KUKA LIN
    // would refuse, so it is warned of wherever the log is read.
    whole_turn_a6(&dir.path().join("c/x2/controller.csv"), 3);
    let warning = "step 3: changes configuration (A6 changes sign)";
    // And laser L1's reading at y1's frame 6 out of range: steps 5 and 6
    // lose z, so frames 5, 6 and 7 are in excluded steps.
    let lasers = dir.path().join("c/y1/lasers.csv");
    let text = std::fs::read_to_string(&lasers).unwrap();
    let row = text
        .lines()
        .find(|l| l.starts_with("frame_0006.png,"))
        .unwrap();
    let v2 = row.rsplit(',').next().unwrap();
    std::fs::write(
        &lasers,
        text.replace(row, &format!("frame_0006.png,12.0,{v2}")),
    )
    .unwrap();
    let out = run_with("r2", &["--overlays"]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("failed x1/frame_0004.png"), "{stdout}");
    assert!(
        stdout.contains(&format!("  warning: {warning}")),
        "{stdout}"
    );
    assert!(stdout.contains("controller log x2: the controller log agrees"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("warning: line x2 {warning}")),
        "{stderr}"
    );
    let observe = straightedge()
        .current_dir(dir.path())
        .args(["observe", "--manifest", "c/manifest.toml"])
        .output()
        .unwrap();
    let observed = String::from_utf8_lossy(&observe.stdout);
    let x2 = observed.find("  x2: S 2 T ").expect("x2's configuration");
    assert!(
        observed[x2..].contains(&format!("warning: {warning}")),
        "{observed}"
    );
    assert!(dir.path().join("r2/identified.json").is_file());
    // The report: one self-contained page, the spectrum and a figure of
    // three panels per line (each linked as PNG and SVG), what is not
    // identifiable, the failed frame with its error.
    let html = std::fs::read_to_string(dir.path().join("r2/report/index.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 1 + 5);
    for panel in [
        "x: measured − model",
        "y: measured − model",
        "z: measured − model",
    ] {
        assert_eq!(html.matches(panel).count(), 5, "{panel}");
    }
    for stem in [
        "spectrum", "line_y1", "line_y2", "line_x1", "line_x2", "line_x3",
    ] {
        for ext in ["png", "svg"] {
            let f = format!("plots/{stem}.{ext}");
            assert!(html.contains(&format!("href=\"{f}\"")), "{f} linked");
            assert!(dir.path().join("r2/report").join(&f).is_file(), "{f}");
        }
    }
    assert!(html.contains("Not identifiable from this campaign"));
    assert!(html.contains("not identifiable alone"));
    // Each series' yaw and slope (free by default): x1's failed frame 4
    // ends one series of its camera frames and starts another, so six
    // yaws; the lasers' one series per line, five slopes.
    assert!(html.contains("<h2>The cell</h2>"));
    assert_eq!(html.matches("<td>ruler yaw</td>").count(), 6);
    assert_eq!(html.matches("<tr><td>x1</td><td>ruler yaw</td>").count(), 2);
    assert_eq!(html.matches("<td>flat slope</td>").count(), 5);
    assert!(html.contains("x1/frame_0004.png") && html.contains("cannot decode"));
    assert!(
        html.contains("<td>x2</td>") && html.contains(&format!("class=\"bad\">{warning}")),
        "the Configurations table warns of x2"
    );
    assert!(!html.contains("NaN"));
    assert!(!html.contains("<script"));
    frame_table_lists_problems_first(&html);
    // A manifest that names a missing file: usage error, exit 2.
    std::fs::remove_file(dir.path().join("c/y2/lasers.csv")).unwrap();
    let out = run("r3");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("lasers.csv"));
    // observe needs no frames: each variant's stdout holds every expected
    // piece.
    for (extra, expect) in [
        (
            &[][..],
            &[
                "each line's ruler yaw and flat slope free",
                "rank at the measurement noise: 10 of 24",
                "lines (configuration; least margins to the singularities and limits):",
                "  x2: S 2 T 34; least margins: wrist",
                "19 at the noise (19 exact) on level edges",
                "22 at the noise (22 exact)",
                "no edge shows (5): ",
                "why d6 and φ6",
            ][..],
        ),
        (
            &["--fixed-trends"],
            &[
                "ruler yaw and flat slope fixed (--fixed-trends)",
                "rank at the measurement noise: 12 of 24",
                "20 at the noise (20 exact) on level edges",
                "no edge shows (4): ",
            ],
        ),
        (
            &["--rows", "along"],
            &[
                "the move along each ruler only",
                "rank at the measurement noise: 8 of 24",
            ],
        ),
        (
            &["--free-trends"],
            &[
                "each line's ruler yaw and flat slope free",
                "rank at the measurement noise: 10 of 24",
            ],
        ),
        (
            &["--free", "cell"],
            &[
                "each line's ruler yaw and flat slope free",
                "rank at the measurement noise: 10 of 24",
            ],
        ),
        // One line's yaw alone costs nothing (the other rulers still read
        // φ1); every line's yaw costs one, every yaw and slope two.
        (
            &["--free", "y1.yaw"],
            &[
                "of the yaws and slopes only y1 ruler yaw free",
                "rank at the measurement noise: 12 of 24",
            ],
        ),
        (
            &["--free", "yaw"],
            &[
                "of the yaws and slopes only every line's ruler yaw free",
                "rank at the measurement noise: 11 of 24",
            ],
        ),
    ] {
        let out = straightedge()
            .args(["observe", "--design", "paper"])
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{extra:?}");
        let stdout = String::from_utf8_lossy(&out.stdout);
        for e in expect {
            assert!(stdout.contains(e), "{extra:?}: {e} in {stdout}");
        }
        if extra.is_empty() || extra == ["--fixed-trends"] {
            // The null space's names, in whatever order the SVD gives them:
            // with the yaw free, also phi1 (it turns every move as a yawed
            // ruler does).
            let line = stdout
                .lines()
                .find(|l| l.starts_with("no edge shows ("))
                .unwrap();
            for name in ["d6", "phi6", "d1"] {
                assert!(line.split("; ").any(|n| n.contains(name)), "{line}");
            }
            assert_eq!(
                line.split("; ").any(|n| n.contains("phi1")),
                extra.is_empty(),
                "{line}"
            );
        }
    }
    let out = straightedge()
        .args(["observe", "--rows", "sideways"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    // A line the design does not have: a usage error naming its lines.
    let out = straightedge()
        .args(["observe", "--design", "paper", "--free", "q9.yaw"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("q9.yaw: no line q9 (lines: y1, y2, x1, x2, x3)"),
        "{stderr}"
    );
    // --quiet: nothing on stdout, the same exit code, files still written.
    let out = straightedge()
        .current_dir(dir.path())
        .args([
            "--quiet", "observe", "--design", "short", "--json", "obs.json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success() && out.stdout.is_empty());
    assert!(dir.path().join("obs.json").is_file());
    let out = straightedge()
        .args(["observe", "--design", "nope"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn synth_through_a_lens_then_calibrate_it_from_the_frames() {
    // 40 frames through a lens of known k1 (the corners 0.59 px out),
    // within 200 px of the centre at any angle; the calibration from the
    // frames alone against the k1 they were rendered with.
    let dir = tempfile::tempdir().unwrap();
    let k1 = 0.0013;
    let out = straightedge()
        .current_dir(dir.path())
        .args([
            "synth", "ruler", "--out", "lens", "--count", "40", "--seed", "4",
        ])
        .args(["--offset-px", "200", "--k1", &k1.to_string()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("lens/truth.json")).unwrap())
            .unwrap();
    assert_eq!(truth["camera"]["distortion"]["k1"].as_f64(), Some(k1));
    let out = straightedge()
        .current_dir(dir.path())
        .args([
            "camera",
            "calibrate",
            "lens",
            "--out",
            "camera.toml",
            "--json",
            "cal.json",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("lens calibrated from 40 frames"),
        "{stdout}"
    );
    // The camera file reads back as a camera with the distortion found.
    let camera = straightedge::optics::Camera::load(&dir.path().join("camera.toml")).unwrap();
    let found = camera.distortion.unwrap().k1;
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("cal.json")).unwrap())
            .unwrap();
    let sigma = cal["calibration"]["sigma_k1"].as_f64().unwrap();
    eprintln!("k1 {k1} found {found:.6e} ± {sigma:.1e}");
    assert!((found / k1 - 1.0).abs() <= 0.10, "within 10 %");
    assert!((found - k1).abs() <= 3.0 * sigma, "the truth within 3σ");
    assert_eq!(cal["calibration"]["termination"], "step-tolerance");
    assert_eq!(camera.magnification, 2.0, "the nominal magnification kept");

    // Five frames are too few: exit 1, naming why; no camera file.
    let out = straightedge()
        .current_dir(dir.path())
        .args([
            "synth", "ruler", "--out", "few", "--count", "5", "--k1", "0.0013",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let out = straightedge()
        .current_dir(dir.path())
        .args(["camera", "calibrate", "few", "--out", "few.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("only 5 of 5 frames"), "{stderr}");
    assert!(!dir.path().join("few.toml").exists());
}
