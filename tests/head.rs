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
    // 24 DH unknowns and 10 of the head.
    assert_eq!(p["unknowns"], 24);
    assert_eq!(h["unknowns"], 34);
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
            "laser_x",
            "laser_y",
            "laser_zero",
            "magnification"
        ]
    );
    // The head's described values: the manifest's camera point (0, 0, 200
    // mm), its lasers' mean spot (0, 25 mm), a magnification factor of 1.
    let nominal = |name: &str| {
        params.iter().find(|p| p["name"] == name).unwrap()["nominal"]
            .as_f64()
            .unwrap()
    };
    assert!((nominal("camera_z") - 0.2).abs() < 1e-12);
    assert!((nominal("laser_y") - 0.025).abs() < 1e-12);
    assert!((nominal("magnification") - 1.0).abs() < 1e-12);
    assert_eq!(params[24]["unit"], "m");
    assert_eq!(params[27]["unit"], "rad");
    assert_eq!(params[33]["unit"], "1");
    // The image's turn and the lasers' zero are never seen, and the
    // summary says why in words; the head's point is not excited by a
    // design whose lines keep their orientation.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("image_rotation — head: the frames measure in the ruler's own axes"),
        "{stdout}"
    );
    assert!(
        stdout.contains("laser_zero — head: it adds the same to every height of a line"),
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
        stderr.contains("`camera_w` is not a head unknown") && stderr.contains("laser_zero"),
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
    for never in ["image_rotation", "laser_zero", "magnification"] {
        assert!(stdout.contains(&format!("\n  {never}\n")), "{stdout}");
    }
}
