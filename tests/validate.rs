//! `validate`: a calibration predicted against measurements it was not
//! identified from, with ISO 9283 distance accuracy and repeatability.

mod common;

use std::path::Path;

use common::straightedge;

fn ok(out: &std::process::Output) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// steps.csv's rows as maps of column → text.
fn steps(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let headers = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            headers
                .iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// c/train.toml: c/manifest.toml without the line `name`.
fn hold_out(d: &Path, name: &str) {
    let manifest = std::fs::read_to_string(d.join("c/manifest.toml")).unwrap();
    let mut parts = manifest.split("[[line]]");
    let mut train = parts.next().unwrap().to_string();
    for p in parts.filter(|p| !p.contains(&format!("name = \"{name}\""))) {
        train.push_str("[[line]]");
        train.push_str(p);
    }
    std::fs::write(d.join("c/train.toml"), train).unwrap();
}

#[test]
fn a_line_held_out_is_predicted_at_the_noise() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&straightedge()
        .current_dir(d)
        .args([
            "-q", "synth", "campaign", "--out", "c", "--seed", "2", "--design", "short",
        ])
        .output()
        .unwrap());
    // Identify from every line but x2, offsets only (an aligned ruler and
    // a level flat: the steps are then the robot's motion; with the yaw
    // free see the next test).
    hold_out(d, "x2");
    ok(&straightedge()
        .current_dir(d)
        .args(["-q", "run", "c/train.toml", "--out", "r", "--fixed-trends"])
        .output()
        .unwrap());
    let out = straightedge()
        .current_dir(d)
        .args(["validate", "r/calibrated_robot.toml", "c/manifest.toml"])
        .args(["--fixed-trends"])
        .args(["--lines", "x2", "--out", "v", "--json", "v.json"])
        .output()
        .unwrap();
    ok(&out);
    let v = json(&d.join("v.json"));
    assert_eq!(v["lines"].as_array().unwrap().len(), 1);
    assert_eq!(v["lines"][0]["line"], "x2");
    // The noise from steps.csv's own σ, and the calibrated residuals
    // within twice it on every axis.
    let rows = steps(&d.join("v/steps.csv"));
    assert_eq!(rows.len(), 10);
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        let sig: Vec<f64> = rows
            .iter()
            .map(|r| r[&format!("sigma_{c}_um")].parse::<f64>().unwrap())
            .collect();
        let noise = (sig.iter().map(|s| s * s).sum::<f64>() / sig.len() as f64).sqrt();
        let rms = f(&v["rms_calibrated_um"][k]);
        assert!(rms <= 2.0 * noise, "{c}: {rms} µm against noise {noise} µm");
        // The nominal model's residual is steps.csv's error column.
        let e: Vec<f64> = rows
            .iter()
            .map(|r| r[&format!("error_{c}_um")].parse::<f64>().unwrap())
            .collect();
        let rms_nominal = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        assert!(
            (f(&v["rms_nominal_um"][k]) - rms_nominal).abs() < 1e-3,
            "{c}"
        );
        // ISO 9283 AD of x2 for the nominal model: the mean error.
        let ad = e.iter().sum::<f64>() / e.len() as f64;
        assert!(
            (f(&v["lines"][0]["nominal"]["ad_um"][k]) - ad).abs() < 1e-3,
            "{c}"
        );
    }
    let (ad, rd) = (&v["distance_accuracy_um"], &v["distance_repeatability_um"]);
    assert!(f(&ad["nominal"]) >= 10.0 * f(&ad["calibrated"]), "{ad}");
    assert!(f(&rd["nominal"]) > 0.0 && f(&rd["calibrated"]) > 0.0);
    assert_eq!(v["verdict"]["passed"], true);
    let html = std::fs::read_to_string(d.join("v/report/validation.html")).unwrap();
    assert!(html.contains("class=\"verdict pass\""));
    assert!(d.join("v/report/plots/validation.svg").is_file());
    assert!(d.join("v/validation.json").is_file());
    // A line the campaign does not have: a usage error naming it.
    let out = straightedge()
        .current_dir(d)
        .args(["validate", "r/calibrated_robot.toml", "c/manifest.toml"])
        .args(["--lines", "x9", "--out", "v2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no line `x9`"));
}

#[test]
fn a_line_held_out_of_a_yawed_plate_is_judged_on_its_frames() {
    // Rulers 100 µrad off their axis, flats sloping 100 µrad: a held-out
    // line's steps carry its own yaw (1 µm across per 10 mm), which no
    // robot model predicts. With the yaw and slope free the gate judges
    // the frames, each line's offsets, yaw and slope removed.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&straightedge()
        .current_dir(d)
        .args(["-q", "synth", "campaign", "--out", "c", "--seed", "2"])
        .args(["--design", "short", "--ruler-yaw-urad", "100"])
        .args(["--flat-slope-urad", "100"])
        .output()
        .unwrap());
    hold_out(d, "x2");
    ok(&straightedge()
        .current_dir(d)
        .args(["-q", "run", "c/train.toml", "--out", "r"])
        .output()
        .unwrap());
    let validate = |extra: &[&str], out: &str| {
        straightedge()
            .current_dir(d)
            .args([
                "-q",
                "validate",
                "r/calibrated_robot.toml",
                "c/manifest.toml",
            ])
            .args([
                "--lines",
                "x2",
                "--out",
                out,
                "--json",
                &format!("{out}.json"),
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    ok(&validate(&[], "v"));
    let v = json(&d.join("v.json"));
    assert_eq!(v["verdict"]["passed"], true, "{}", v["verdict"]);
    let fr = &v["frames"];
    // The frames' noise across and along x2 from frames.csv's own σ (px,
    // at each frame's µm per px): the two camera rows, in either order.
    let frames = steps(&d.join("v/frames.csv"));
    let px_rms = |col: &str| {
        let ms = frames
            .iter()
            .map(|r| {
                let um_per_px =
                    r["x_um"].parse::<f64>().unwrap() / r["u_px"].parse::<f64>().unwrap();
                (r[col].parse::<f64>().unwrap() * um_per_px).powi(2)
            })
            .sum::<f64>()
            / frames.len() as f64;
        ms.sqrt()
    };
    let (su, sv) = (px_rms("sigma_u_px"), px_rms("sigma_v_px"));
    let (nx, ny) = (f(&fr["noise_um"][0]), f(&fr["noise_um"][1]));
    let close = |a: f64, b: f64| (a - b).abs() <= 0.1 * b;
    assert!(
        (close(nx, su) && close(ny, sv)) || (close(nx, sv) && close(ny, su)),
        "noise {nx} / {ny} µm against frames.csv {su} / {sv} µm"
    );
    // The calibrated model within twice the frames' noise on every axis;
    // the nominal one far off along the line.
    for k in 0..3 {
        let (cal, noise) = (f(&fr["calibrated_um"][k]), f(&fr["noise_um"][k]));
        assert!(cal <= 2.0 * noise, "axis {k}: {cal} µm against {noise} µm");
    }
    assert!(
        f(&fr["nominal_um"][0]) > 100.0 * f(&fr["noise_um"][0]),
        "{fr}"
    );
    // The steps keep x2's yaw: across, 100 µrad of each step's length,
    // hundreds of times the frames' noise.
    let rows = steps(&d.join("v/steps.csv"));
    let along: Vec<f64> = rows
        .iter()
        .map(|r| r["measured_x_um"].parse::<f64>().unwrap())
        .collect();
    let yaw_um =
        100e-6 * along.iter().map(|x| x * x).sum::<f64>().sqrt() / (along.len() as f64).sqrt();
    let across = f(&v["rms_calibrated_um"][1]);
    assert!(
        across >= 0.5 * yaw_um && across > 100.0 * ny,
        "{across} µm, yaw {yaw_um} µm"
    );
    // With offsets only the same line fails: the yaw and slope are taken
    // for robot errors the calibration does not have.
    let out = validate(&["--fixed-trends"], "v2");
    assert_eq!(out.status.code(), Some(1));
    let v2 = json(&d.join("v2.json"));
    assert_eq!(v2["verdict"]["passed"], false);
    assert!(v2.get("frames").is_none());
}

#[test]
fn the_actual_robot_predicts_every_step_to_its_measurement_error() {
    // With the synthetic truth as the "calibrated" model, measured −
    // predicted is each step's measurement error alone: steps.csv's error
    // (measured − nominal) minus the true error from truth.json.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&straightedge()
        .current_dir(d)
        .args([
            "-q", "synth", "campaign", "--out", "c", "--seed", "1", "--design", "short",
        ])
        .output()
        .unwrap());
    ok(&straightedge()
        .current_dir(d)
        .args([
            "-q",
            "validate",
            "c/actual_robot.toml",
            "c/manifest.toml",
            "--out",
            "v",
        ])
        .output()
        .unwrap());
    let v = json(&d.join("v/validation.json"));
    let truth = json(&d.join("c/truth.json"));
    let rows = steps(&d.join("v/steps.csv"));
    let per_step = v["per_step"].as_array().unwrap();
    assert_eq!(per_step.len(), 62);
    for s in per_step {
        let (line, step) = (s["line"].as_str().unwrap(), s["step"].as_u64().unwrap());
        let t = truth["steps"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["line"] == line && t["step"].as_u64() == Some(step))
            .unwrap();
        let r = rows
            .iter()
            .find(|r| r["line"] == line && r["step"] == step.to_string())
            .unwrap();
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            let measured_error: f64 = r[&format!("error_{c}_um")].parse().unwrap();
            let expected = measured_error - f(&t["error_um"][k]);
            let got = f(&s["calibrated_um"][k]);
            // steps.csv rounds to 1e-4 µm.
            assert!(
                (got - expected).abs() < 2e-4,
                "{line} {step} {c}: {got} vs {expected}"
            );
        }
    }
}
