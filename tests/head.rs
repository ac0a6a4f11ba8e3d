//! The measuring head's geometry as unknowns beside the robot's: `run
//! --free head` and `observe --free head` name every head unknown and say
//! which the campaign determines and why the others are not.

mod common;

use common::{assert_ok, straightedge, synth_short as synth};

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn free_head_names_every_head_unknown_and_says_why_one_is_not_seen() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "2");
    let run = |to: &str, extra: &[&str]| {
        straightedge()
            .current_dir(d)
            .args(["run", "c/manifest.toml", "--out", to, "--json"])
            .arg(format!("{to}.json"))
            .args(extra)
            .output()
            .unwrap()
    };
    let plain = run("plain", &[]);
    assert_eq!(plain.status.code(), Some(0));
    let out = run("head", &["--free", "head"]);
    assert_ok(&out);
    let (p, h) = (json(&d.join("plain.json")), json(&d.join("head.json")));
    // 24 DH unknowns and 13 of the head (three per laser).
    assert_eq!(p["unknowns"], 24);
    assert_eq!(h["unknowns"], 37);
    let identified = json(&d.join("head/identified.json"));
    let params = identified["parameters"].as_array().unwrap();
    let names: Vec<&str> = params.iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(
        &names[24..],
        [
            "camera_x",
            "camera_y",
            "camera_z",
            "axis_x",
            "axis_y",
            "image_rotation",
            "laser1_x",
            "laser1_y",
            "laser1_zero",
            "laser2_x",
            "laser2_y",
            "laser2_zero",
            "magnification"
        ]
    );
    // The head's described values: the manifest's camera point (0, 0, 200
    // mm), its lasers' spots (∓30, 25 mm), a magnification factor of 1.
    let nominal = |name: &str| {
        params.iter().find(|p| p["name"] == name).unwrap()["nominal"]
            .as_f64()
            .unwrap()
    };
    assert!((nominal("camera_z") - 0.2).abs() < 1e-12);
    assert!((nominal("laser1_x") + 0.03).abs() < 1e-12);
    assert!((nominal("laser2_x") - 0.03).abs() < 1e-12);
    assert!((nominal("laser2_y") - 0.025).abs() < 1e-12);
    assert!((nominal("magnification") - 1.0).abs() < 1e-12);
    assert_eq!(params[24]["unit"], "m");
    assert_eq!(params[27]["unit"], "rad");
    assert_eq!(params[36]["unit"], "1");
    // The image's turn and the lasers' zero are never seen, and the
    // summary says why in words; the head's point is not excited by a
    // design whose lines keep their orientation.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("image_rotation — head: the frames measure in the ruler's own axes"),
        "{stdout}"
    );
    assert!(
        stdout.contains("laser2_zero — head: it adds the same to every height its laser reads"),
        "{stdout}"
    );
    assert!(
        stdout.contains("the head keeps its orientation along each line"),
        "{stdout}"
    );
    // The head adds nothing this design determines: the robot's rank and
    // its relative errors after are those of the plain run.
    assert_eq!(h["rank"], p["rank"]);
    for k in 0..3 {
        let (a, b) = (
            h["rms_after_um"][k].as_f64().unwrap(),
            p["rms_after_um"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-3 * b.max(1e-3), "{a} vs {b}");
    }
    // Only the robot goes into the DH table.
    let dh = std::fs::read_to_string(d.join("head/calibrated_dh.csv")).unwrap();
    assert_eq!(dh.lines().count(), 25, "{dh}");
    // A name that is not one: a usage error naming it and the choices.
    let bad = run("bad", &["--free", "camera_w"]);
    assert_eq!(bad.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.contains("`camera_w` is not a head unknown") && stderr.contains("laser2_zero"),
        "{stderr}"
    );
}

#[test]
fn observe_says_which_head_unknowns_a_design_confounds_with_the_robot() {
    // The rich design's yaw swings see the camera point's offset across the
    // flange, but only together with the last link's: a6 moves the flange
    // frame along its x exactly as camera_x moves the camera point, and the
    // lasers, square to the flat, see neither.
    let out = straightedge()
        .args(["observe", "--design", "rich", "--free", "head"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("0.71·a6 − 0.71·camera_x"), "{stdout}");
    for never in [
        "image_rotation",
        "laser1_zero",
        "laser2_zero",
        "magnification",
    ] {
        assert!(stdout.contains(&format!("\n  {never}\n")), "{stdout}");
    }
}

#[test]
fn observe_says_in_words_what_freeing_the_cell_costs() {
    // The short design judged with each line's ruler yaw and flat slope
    // free (the default) and fixed: the directions freeing them costs are
    // as many as the two ranks differ by, and among them is φ1, the turn
    // about the vertical that every ruler's common yaw reads like.
    use straightedge::design::{ObserveOptions, from_design, short_design};
    let free = from_design(&short_design(), &ObserveOptions::default()).unwrap();
    let fixed = from_design(
        &short_design(),
        &ObserveOptions {
            free_trends: false,
            ..ObserveOptions::default()
        },
    )
    .unwrap();
    assert!(free.free_trends && fixed.cell_cost.is_empty());
    assert!(fixed.rank > free.rank, "{} vs {}", fixed.rank, free.rank);
    assert_eq!(
        free.cell_cost.len(),
        fixed.rank - free.rank,
        "{:?}",
        free.cell_cost
    );
    assert!(
        free.cell_cost
            .iter()
            .any(|c| c.starts_with("0.9") && (c.contains("·phi1 ") || c.ends_with("·phi1"))),
        "{:?}",
        free.cell_cost
    );
    let out = straightedge()
        .args(["observe", "--design", "short"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = format!(
        "freeing each line's ruler yaw and flat slope costs {} directions the lines determine with them fixed",
        free.cell_cost.len()
    );
    assert!(stdout.contains(&line), "{stdout}");
    assert!(
        stdout.contains(&format!("\n  {}\n", free.cell_cost[0])),
        "{stdout}"
    );
}

/// `synth campaign --design rich --seed 1 --out OUT` with `extra` options.
fn synth_rich(dir: &std::path::Path, out: &str, extra: &[&str]) {
    let o = straightedge()
        .current_dir(dir)
        .args([
            "synth", "campaign", "--design", "rich", "--seed", "1", "--out", out,
        ])
        .args(extra)
        .output()
        .unwrap();
    assert_ok(&o);
}

#[test]
fn a_perturbed_head_fails_the_gates_unless_freed_and_is_then_recovered() {
    // The same robot and seed twice, the second with every head quantity
    // 100 µm / 1 mrad off the manifest's. Differences of the two
    // identifications cancel what the minimum-norm solution and the
    // model's curvature do to both alike; what is left is the head's
    // errors as the campaign sees them, against truth.json.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_rich(d, "exact", &[]);
    synth_rich(
        d,
        "off",
        &["--head-error-um", "100", "--head-error-mrad", "1"],
    );
    let run = |campaign: &str, to: &str, extra: &[&str]| {
        straightedge()
            .current_dir(d)
            .args(["run", &format!("{campaign}/manifest.toml"), "--out", to])
            .args(["--json", &format!("{to}.json")])
            .args(extra)
            .output()
            .unwrap()
    };
    // Without the head freed the frames' χ² is far outside its band: no
    // calibrated robot.
    let plain = run("off", "plain", &[]);
    assert_eq!(plain.status.code(), Some(1));
    let s = json(&d.join("plain.json"));
    let chi2 = s["verdict"]["gates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["name"] == "chi2")
        .unwrap()
        .clone();
    assert_eq!(chi2["passed"], false, "{chi2}");
    assert!(!d.join("plain/calibrated_robot.toml").exists());
    // Freed, both pass.
    for (campaign, to) in [("exact", "e"), ("off", "o")] {
        let out = run(campaign, to, &["--free", "head"]);
        assert_ok(&out);
        assert_eq!(
            json(&d.join(format!("{to}.json")))["verdict"]["passed"],
            true
        );
    }
    let (e, o) = (
        json(&d.join("e/identified.json")),
        json(&d.join("o/identified.json")),
    );
    let truth = json(&d.join("off/truth.json"))["head_errors"].clone();
    let params = o["parameters"].as_array().unwrap();
    let names: Vec<&str> = params.iter().map(|p| p["name"].as_str().unwrap()).collect();
    let value = |id: &serde_json::Value, name: &str| {
        let p = &id["parameters"][names.iter().position(|n| *n == name).unwrap()];
        (p["error"].as_f64().unwrap(), p["sigma"].as_f64().unwrap())
    };
    // The true head errors as unknowns (m, rad): every other unknown the
    // same in both campaigns.
    let cam = |k: usize| truth["camera_point_um"][k].as_f64().unwrap() * 1e-6;
    let axis = |k: usize| truth["optical_axis_mrad"][k].as_f64().unwrap() * 1e-3;
    let mut true_change = vec![0.0; names.len()];
    for (name, v) in [
        ("camera_x", cam(0)),
        ("camera_y", cam(1)),
        ("camera_z", cam(2)),
        ("axis_x", axis(0)),
        ("axis_y", axis(1)),
    ] {
        true_change[names.iter().position(|n| *n == name).unwrap()] = v;
    }
    // The optical axis' tilt about the flange's y is determined alone:
    // its change is the truth's, within 3σ of a difference. About x it
    // is not: the flange's own tilt leans the view as the head's does,
    // and alpha6 tilts it about x while camera_y keeps the camera point
    // in place, so only a combination of axis_y with camera_y is
    // determined (checked with the others below).
    let combos = o["identifiability"]["determined_combinations"]
        .as_array()
        .unwrap();
    assert!(
        combos
            .iter()
            .any(|c| c["text"].as_str().unwrap().contains("axis_y")),
        "{combos:?}"
    );
    {
        let name = "axis_x";
        let ((a, sa), (b, sb)) = (value(&o, name), value(&e, name));
        let t = true_change[names.iter().position(|n| *n == name).unwrap()];
        eprintln!(
            "{name}: changed by {:.6} mrad, truth {:.6}, σ {:.6}",
            (a - b) * 1e3,
            t * 1e3,
            sa.hypot(sb) * 1e3
        );
        assert!(
            ((a - b) - t).abs() <= 3.0 * sa.hypot(sb),
            "{name}: {a} − {b} against {t} (σ {sa}, {sb})"
        );
    }
    // Each combination with the head's camera point (a6 with camera_x,
    // alpha6 with camera_y, axis_y with camera_y): its change is the
    // truth's change along it.
    let typical = |n: &str| match n {
        "axis_x" | "axis_y" | "image_rotation" => 1e-3,
        "magnification" => 1e-4,
        n if n.starts_with("camera") || n.starts_with("laser") => 1e-4,
        n if n.starts_with("phi") || n.starts_with("alpha") => 1e-3,
        _ => 1e-4,
    };
    let along = |c: &serde_json::Value, x: &dyn Fn(usize) -> f64| -> f64 {
        let k = c["coefficients"].as_array().unwrap();
        (0..names.len())
            .map(|j| k[j].as_f64().unwrap() * x(j) / typical(names[j]))
            .sum()
    };
    let mut head_combos = 0;
    for c in combos {
        let text = c["text"].as_str().unwrap();
        if !text.contains("camera") {
            continue;
        }
        head_combos += 1;
        let est = |id: &serde_json::Value| {
            let p = id["parameters"].as_array().unwrap().clone();
            move |j: usize| p[j]["error"].as_f64().unwrap()
        };
        let (eo, ee) = (est(&o), est(&e));
        let change = along(c, &|j| eo(j)) - along(c, &|j| ee(j));
        let t = along(c, &|j| true_change[j]);
        let sigma = c["std"].as_f64().unwrap() * 2f64.sqrt();
        eprintln!("{text}: changed by {change:.6}, truth {t:.6}, σ {sigma:.2e} (typical errors)");
        // Not within 3σ on the two with the robot: measured 3.1e-4 and
        // 3.0e-4 of a typical error off (31 and 30 nm; 4–7σ; the one with
        // axis_y is within 3σ), as the two campaigns are linearised at
        // points a typical error apart. 1e-3 of a typical error (0.1 µm)
        // allowed, about 2e-3 of the change.
        assert!(
            (change - t).abs() <= (3.0 * sigma).max(1e-3 * t.abs().max(1.0)),
            "{text}: changed by {change}, truth {t} (σ {sigma})"
        );
    }
    assert_eq!(head_combos, 3, "{combos:?}");
    // The head goes beside the robot: the manifest's [head] with the
    // identified camera point, and the robot file says to use the two
    // together.
    let robot = std::fs::read_to_string(d.join("o/calibrated_robot.toml")).unwrap();
    assert!(
        robot.contains("use it with calibrated_head.toml"),
        "{robot}"
    );
    let head: toml::Value =
        toml::from_str(&std::fs::read_to_string(d.join("o/calibrated_head.toml")).unwrap())
            .unwrap();
    let manifest: toml::Value =
        toml::from_str(&std::fs::read_to_string(d.join("off/manifest.toml")).unwrap()).unwrap();
    for (k, name) in ["camera_x", "camera_y", "camera_z"].into_iter().enumerate() {
        let at = |v: &toml::Value| v["head"]["camera_point_mm"][k].as_float().unwrap();
        let (error_m, _) = value(&o, name);
        assert!(
            (at(&head) - at(&manifest) - error_m * 1e3).abs() < 1e-9,
            "{name}"
        );
    }
    assert_eq!(head["head"]["lasers"].as_array().unwrap().len(), 2);
    assert!(!d.join("plain/calibrated_head.toml").exists());
    // A folder holding the head file is a run's own: a second run into it
    // replaces it.
    assert_ok(&run("off", "o", &["--free", "head"]));
}

#[test]
fn each_lasers_own_height_sees_a_tilt_the_lasers_mean_cannot() {
    // The paper's design with offsets only (--fixed-trends), judged here
    // without the series code: the rows' Jacobian by central differences
    // of the robot's points, each line's offset per (point, component)
    // removed by centring, rows weighted by 1/σ (a frame's x, y 0.04/√2
    // µm; a laser's height its sensor's noise, the two lasers' mean half
    // their root sum of squares), columns
    // in typical errors (1 mrad / 0.1 mm). A direction counts where its σ
    // is at most 0.1 of a typical error: a singular value ≥ 10, observe's
    // noise rule. The two spots 60 mm apart across the flange read its
    // tilt across the head; their mean cannot.
    use nalgebra::{DMatrix, Vector3};
    use straightedge::design::{
        ObserveOptions, default_head, from_design, line_joints, paper_design,
    };
    use straightedge::identify::relative::typical_errors;
    use straightedge::robot::ParamSet;
    let robot = straightedge::robot::preset::kr15_2();
    let set = ParamSet::geometric(&robot);
    let typical = typical_errors(&set);
    let head = default_head();
    let camera = head.camera_point_m();
    let spots: Vec<Vector3<f64>> = (head.lasers.iter())
        .map(|l| Vector3::from(l.position_mm) * 1e-3)
        .collect();
    let design = paper_design();
    let sigma_xy = 0.04e-6 / 2f64.sqrt();
    let rank = |per_laser: bool| -> usize {
        // Per pose: camera x, y and the heights, in the plate's axes.
        let reading = |r: &straightedge::robot::Robot, q: &[f64], a: &nalgebra::Matrix3<f64>| {
            let c = a.tr_mul(&r.point(q, &camera).unwrap());
            let z: Vec<f64> = spots
                .iter()
                .map(|s| a.tr_mul(&r.point(q, s).unwrap()).z)
                .collect();
            let mut v = vec![c.x, c.y];
            if per_laser {
                v.extend(z);
            } else {
                v.push(z.iter().sum::<f64>() / z.len() as f64);
            }
            v
        };
        let laser: Vec<f64> = head.lasers.iter().map(|l| l.sigma_mm() * 1e-3).collect();
        let mut sigma = vec![sigma_xy, sigma_xy];
        if per_laser {
            sigma.extend(&laser);
        } else {
            sigma.push(laser.iter().map(|s| s * s).sum::<f64>().sqrt() / laser.len() as f64);
        }
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for line in &design.lines {
            let a = line.plate_axes();
            let qs = line_joints(&robot, line).unwrap();
            // cols[j][pose][row]: the reading's derivative in typical errors.
            let h = 1e-3;
            let cols: Vec<Vec<Vec<f64>>> = (0..set.len())
                .map(|j| {
                    let at = |s: f64| {
                        let mut d = vec![0.0; set.len()];
                        d[j] = s * h * typical[j];
                        robot.perturbed(&set, &d).unwrap()
                    };
                    let (plus, minus) = (at(1.0), at(-1.0));
                    (qs.iter())
                        .map(|q| {
                            let (p, m) = (reading(&plus, q, &a), reading(&minus, q, &a));
                            p.iter().zip(&m).map(|(p, m)| (p - m) / (2.0 * h)).collect()
                        })
                        .collect()
                })
                .collect();
            for (k, s) in sigma.iter().enumerate() {
                let mean: Vec<f64> = (cols.iter())
                    .map(|c| c.iter().map(|v| v[k]).sum::<f64>() / qs.len() as f64)
                    .collect();
                rows.extend((0..qs.len()).map(|pose| {
                    (cols.iter().zip(&mean))
                        .map(|(c, m)| (c[pose][k] - m) / s)
                        .collect::<Vec<f64>>()
                }));
            }
        }
        let m = DMatrix::from_fn(rows.len(), set.len(), |i, j| rows[i][j]);
        m.singular_values().iter().filter(|s| **s >= 10.0).count()
    };
    let (mean, own) = (rank(false), rank(true));
    assert_eq!((mean, own), (11, 12));
    // observe, through the series code, finds the same.
    let fixed = ObserveOptions {
        free_trends: false,
        ..Default::default()
    };
    assert_eq!(from_design(&paper_design(), &fixed).unwrap().rank, own);
}
