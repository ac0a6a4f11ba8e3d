//! A rule whose graduations stand off their nominal places (DIN 865:
//! ±10 µm, 1σ 5.8 µm): `synth campaign --graduation-um` draws them, `run`
//! identifies the uncertified ones with the robot from the lines that read
//! the same marks, or takes a certificate's corrections.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{assert_ok, straightedge};

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// `synth campaign --design short --seed 2 --graduation-um 5.8` in `d/c`.
fn synth(d: &Path) {
    synth_with(d, &[]);
}

/// [`synth`] with `extra` options.
fn synth_with(d: &Path, extra: &[&str]) {
    assert_ok(
        &straightedge()
            .current_dir(d)
            .args(["-q", "synth", "campaign", "--out", "c", "--seed", "2"])
            .args(["--design", "short", "--graduation-um", "5.8"])
            .args(extra)
            .output()
            .unwrap(),
    );
}

/// `run MANIFEST --out r --json r.json` in `d`, which must pass; its
/// standard output.
fn run_ok(d: &Path, manifest: &str) -> String {
    let out = straightedge()
        .current_dir(d)
        .args(["run", manifest, "--out", "r", "--json", "r.json"])
        .output()
        .unwrap();
    assert_ok(&out);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The manifest without line `held`.
fn without_line(manifest: &str, held: &str) -> String {
    let mut parts = manifest.split("[[line]]");
    let mut train = parts.next().unwrap().to_string();
    for p in parts.filter(|p| !p.contains(&format!("name = \"{held}\""))) {
        train.push_str("[[line]]");
        train.push_str(p);
    }
    train
}

/// truth.json's graduation errors by number (µm).
fn truth_marks(d: &Path) -> HashMap<i64, f64> {
    let t = json(&d.join("c/truth.json"));
    assert!((f(&t["graduation_um"]) - 5.8).abs() < 1e-12);
    t["graduations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["mark"].as_i64().unwrap(), f(&m["error_um"])))
        .collect()
}

/// RMS about the least-squares straight line of `(x, y)`, computed here.
fn rms_about_line(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    let b = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum::<f64>() / sxx;
    (p.iter()
        .map(|q| (q.1 - my - b * (q.0 - mx)).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

#[test]
fn uncertified_graduations_are_identified_with_the_robot_and_a_held_out_line_is_predicted() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d);
    let truth = truth_marks(d);
    // The marks are what they should be: 17 graduations, every 10th, the
    // spread of a 5.8 µm rule (17 draws: within a factor 2).
    assert_eq!(truth.len(), 17);
    let rms = (truth.values().map(|e| e * e).sum::<f64>() / 17.0).sqrt();
    assert!((2.9..11.6).contains(&rms), "{rms}");
    assert!(
        std::fs::read_to_string(d.join("c/ruler.toml"))
            .unwrap()
            .contains("graduation_sigma_um = 5.8")
    );
    let manifest = std::fs::read_to_string(d.join("c/manifest.toml")).unwrap();
    std::fs::write(d.join("c/train.toml"), without_line(&manifest, "x2")).unwrap();
    let stdout = run_ok(d, "c/train.toml");
    assert!(stdout.contains("graduations: 17 uncertified"), "{stdout}");
    let html = std::fs::read_to_string(d.join("r/report/index.html")).unwrap();
    assert!(html.contains("<th>graduations</th><td>17 uncertified"));
    let s = json(&d.join("r.json"));
    assert_eq!(s["verdict"]["passed"], true, "{}", s["verdict"]);
    assert_eq!(s["graduations"]["shared"], 17);
    // Every graduation read by the four lines: estimate − truth is a
    // straight line over the numbers (the rule's offset and length, which
    // the lines' offsets and the robot's lengths take) plus ≤ 0.5 µm RMS.
    let id = json(&d.join("r/identified.json"));
    let est = id["graduations"].as_array().unwrap();
    assert_eq!(est.len(), 17);
    let diff: Vec<(f64, f64)> = est
        .iter()
        .map(|m| {
            let mark = m["mark"].as_i64().unwrap();
            assert!(m["series"].as_u64().unwrap() >= 2);
            (mark as f64, f(&m["error_um"]) - truth[&mark])
        })
        .collect();
    let left = rms_about_line(&diff);
    assert!(left <= 0.5, "graduations recovered to {left} µm RMS");
    // The held-out line, predicted with the calibrated robot within twice
    // the noise steps.csv states (along the ruler: the frames' and the two
    // graduations' σ) along. Across and in z each line's yaw and slope are
    // free, so the campaign cannot see a turn of every move about the
    // vertical (phi1 among it) or a tilt along the line: the held-out
    // steps keep one constant error there (the same 10 mm step turned),
    // and about it they are within twice the noise.
    assert_ok(
        &straightedge()
            .current_dir(d)
            .args(["validate", "r/calibrated_robot.toml", "c/manifest.toml"])
            .args(["--lines", "x2", "--out", "v", "--json", "v.json"])
            .output()
            .unwrap(),
    );
    let v = json(&d.join("v.json"));
    let mut rows = csv::Reader::from_path(d.join("v/steps.csv")).unwrap();
    let headers = rows.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let records: Vec<csv::StringRecord> = rows.records().map(Result::unwrap).collect();
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        let i = col(&format!("sigma_{c}_um"));
        let ms: f64 = records
            .iter()
            .map(|r| r[i].parse::<f64>().unwrap().powi(2))
            .sum::<f64>()
            / records.len() as f64;
        let rms = if k > 0 {
            let e: Vec<f64> = v["per_step"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| f(&p["calibrated_um"][k]))
                .collect();
            let mean = e.iter().sum::<f64>() / e.len() as f64;
            (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (e.len() - 1) as f64).sqrt()
        } else {
            f(&v["rms_calibrated_um"][k])
        };
        assert!(
            rms <= 2.0 * ms.sqrt(),
            "{c}: {rms} µm against noise {} µm",
            ms.sqrt()
        );
    }
    // The frames, each line's offsets, yaw and slope removed (what the
    // errors-after gate judges): within twice their noise on every axis.
    let fr = &v["frames"];
    for k in 0..3 {
        let (cal, noise) = (f(&fr["calibrated_um"][k]), f(&fr["noise_um"][k]));
        assert!(
            cal <= 2.0 * noise,
            "frames, axis {k}: {cal} µm against {noise} µm"
        );
    }
    // Along x2 the noise is the graduations' (8.2 µm a step), across and
    // in z the frames' and the lasers'.
    let sx = records[0][col("sigma_x_um")].parse::<f64>().unwrap();
    assert!((sx - 5.8 * 2f64.sqrt()).abs() < 0.01, "{sx}");
}

#[test]
fn with_uncertified_graduations_each_lines_yaw_and_slope_are_reported_within_3_sigma() {
    // Graduations 5.8 µm off, rulers 100 µrad off their axes, flats
    // sloping 100 µrad: the graduations are estimated jointly with the
    // yaws (both are read from the along rows), and each line's yaw and
    // slope, alone and less its plate's mean, is within 3σ of the laid
    // one, the graduations' share in the σ.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_with(d, &["--ruler-yaw-urad", "100", "--flat-slope-urad", "100"]);
    let stdout = run_ok(d, "c/manifest.toml");
    assert!(
        stdout.contains("graduations: 17 uncertified") && stdout.contains("y1 ruler yaw "),
        "{stdout}"
    );
    let s = json(&d.join("r.json"));
    assert_eq!(s["verdict"]["passed"], true, "{}", s["verdict"]);
    let cell: Vec<straightedge::pipeline::cell::LineDrift> =
        serde_json::from_value(s["cell"].clone()).unwrap();
    let truth: straightedge::synth::campaign::CampaignTruth =
        serde_json::from_value(json(&d.join("c/truth.json"))).unwrap();
    let c = straightedge::campaign::load(&d.join("c/manifest.toml")).unwrap();
    common::cell::check_cell(&cell, (&truth, &c.lines));
    // The graduations' share of the σ's, from the run's own series at its
    // estimate: every ruler yaw carries some of the graduations' noise
    // (the along rows read +ψ·across) and no flat slope does (the lasers
    // read no graduation). The share is small: the yaw is read from the
    // across rows (−ψ·along, over the whole line), where no graduation
    // is, while across varies by microns only along a line.
    let result = straightedge::pipeline::run(
        &c,
        &d.join("lib"),
        &straightedge::pipeline::RunOptions::default(),
    )
    .unwrap();
    let set = straightedge::robot::ParamSet::geometric(&c.robot);
    let problem = straightedge::identify::relative::SeriesProblem {
        model: straightedge::identify::HeadModel {
            nominal: &c.robot,
            set: &set,
            points_m: straightedge::pipeline::head_points(&c),
            head: Vec::new(),
            axis_rad: c.manifest.head.optical_axis_rad(),
        },
        series: &result.series,
    };
    let fits = problem
        .drifts(&result.identified.iteration.estimate)
        .unwrap();
    assert_eq!(fits.len(), 10);
    for f in &fits {
        let marks = f.mark_noise.iter().map(|v| v * v).sum::<f64>().sqrt();
        if f.component == straightedge::robot::Component::Z {
            assert!(f.mark_noise.is_empty());
        } else {
            assert!(
                marks > 0.0 && marks < 0.01 * f.noise_sd,
                "series {}: graduations {marks:e} rad against the frames' {:e}",
                f.series,
                f.noise_sd
            );
        }
    }
    // What freeing the cell cost, in words: among it φ1, the turn about
    // the vertical the rulers' common yaw reads like, which the run then
    // does not determine alone; the summary and the report say it.
    let cost: Vec<String> = serde_json::from_value(s["cell_cost"].clone()).unwrap();
    let phi1 = cost
        .iter()
        .find(|c| c.starts_with("0.9") && (c.contains("·phi1 ") || c.ends_with("·phi1")))
        .unwrap_or_else(|| panic!("{cost:?}"));
    let id = json(&d.join("r/identified.json"));
    let alone = |name: &str| {
        (id["parameters"].as_array().unwrap().iter())
            .any(|p| p["name"] == name && p["identifiable"] == true)
    };
    assert!(!alone("phi1"));
    let line = format!(
        "freeing each line's ruler yaw and flat slope costs {} direction",
        cost.len()
    );
    assert!(
        stdout.contains(&line) && stdout.contains(phi1.as_str()),
        "{stdout}"
    );
    let html = std::fs::read_to_string(d.join("r/report/index.html")).unwrap();
    assert!(html.contains(&line) && html.contains(&format!("<li>{phi1}</li>")));
}

#[test]
fn a_rule_taken_as_perfect_fails_the_chi2_gate_and_a_certificate_makes_it_pass() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d);
    let truth = truth_marks(d);
    // The same frames with the rule declared perfect: the graduations'
    // errors are 200 times the frames' σ and the gate says so.
    let ruler = std::fs::read_to_string(d.join("c/ruler.toml")).unwrap();
    std::fs::write(
        d.join("c/ruler.toml"),
        ruler.replace("graduation_sigma_um = 5.8\n", ""),
    )
    .unwrap();
    let out = straightedge()
        .current_dir(d)
        .args(["run", "c/manifest.toml", "--out", "perfect"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("gate failed") && stderr.contains("chi2"),
        "{stderr}"
    );
    assert!(!d.join("perfect/calibrated_robot.toml").exists());
    // A certificate of every graduation the frames read, good to 0.3 µm
    // (its corrections off the truth by ±0.2 µm, alternating), on the
    // perfect-looking rule: its corrections carry the readings.
    let mut cert = String::from("mark,correction_um,sigma_um\n");
    let mut marks: Vec<_> = truth.iter().collect();
    marks.sort_by_key(|m| *m.0);
    for (i, (mark, e)) in marks.iter().enumerate() {
        let off = if i % 2 == 0 { 0.2 } else { -0.2 };
        cert.push_str(&format!("{mark},{:.4},0.3\n", *e + off));
    }
    std::fs::write(d.join("c/cert.csv"), cert).unwrap();
    let manifest = std::fs::read_to_string(d.join("c/manifest.toml")).unwrap();
    let with_cert = manifest.replacen("robot = ", "ruler_certificate = \"cert.csv\"\nrobot = ", 1);
    std::fs::write(d.join("c/manifest.toml"), &with_cert).unwrap();
    let out = straightedge()
        .current_dir(d)
        .args([
            "run",
            "c/manifest.toml",
            "--out",
            "cert",
            "--json",
            "cert.json",
        ])
        .output()
        .unwrap();
    assert_ok(&out);
    let s = json(&d.join("cert.json"));
    assert_eq!(s["verdict"]["passed"], true, "{}", s["verdict"]);
    assert!(s["graduations"].is_null());
    // A certificate with a mark twice: refused, naming the file and line.
    std::fs::write(
        d.join("c/cert.csv"),
        "mark,correction_um,sigma_um\n0,1,0.3\n0,2,0.3\n",
    )
    .unwrap();
    let out = straightedge()
        .current_dir(d)
        .args(["run", "c/manifest.toml", "--out", "bad"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("cert.csv") && stderr.contains("line 3") && stderr.contains("twice"),
        "{stderr}"
    );
}

#[test]
fn lines_laid_on_other_graduations_share_none_and_the_rank_gate_knows_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d);
    // The same frames, each line declared on its own stretch of the rule
    // (graduations 1000, 2000, …): no graduation is read by two lines, so
    // every along reading is taken whole by its graduation's unknown.
    let manifest = std::fs::read_to_string(d.join("c/manifest.toml")).unwrap();
    let mut parts = manifest.split("[[line]]\n");
    let mut spread = parts.next().unwrap().to_string();
    for (i, p) in parts.enumerate() {
        spread.push_str(&format!("[[line]]\nfirst_mark = {}\n{p}", 1000 * (i + 1)));
    }
    std::fs::write(d.join("c/manifest.toml"), spread).unwrap();
    let out = straightedge()
        .current_dir(d)
        .args(["run", "c/manifest.toml", "--out", "r", "--json", "r.json"])
        .output()
        .unwrap();
    let s = json(&d.join("r.json"));
    assert_eq!(s["graduations"]["shared"], 0, "{}", s["graduations"]);
    // Three x lines of 11 graduations (0 … 100 from their first) and two
    // y lines of 17 (0 … 160), now all different ones.
    assert_eq!(s["graduations"]["marks"], 3 * 11 + 2 * 17);
    // The rank gate predicts from the same placement: the along rows add
    // nothing, and the run still passes every gate.
    assert_ok(&out);
    assert_eq!(s["verdict"]["passed"], true, "{}", s["verdict"]);
    let rank = s["rank"].as_u64().unwrap();
    let gate = s["verdict"]["gates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["name"] == "rank")
        .unwrap()
        .clone();
    assert!(rank <= 8, "{rank}");
    assert_eq!(gate["passed"], true, "{gate}");
}
