//! `synth campaign` with a head, a ruler and a flat that are not what the
//! manifest says: the truth records them, its step errors are what `run`
//! measures, and the effects are the ones the geometry predicts.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{assert_ok, straightedge};
use nalgebra::{Matrix3, Vector3};
use straightedge::campaign::controller::read_controller_csv;
use straightedge::campaign::laser::read_laser_table;
use straightedge::pipeline::{RunOptions, run};
use straightedge::synth::campaign::{CampaignTruth, SynthOptions, synthesize};
use straightedge::synth::head::HeadErrors;

fn synth(d: &Path, out: &str, extra: &[&str]) {
    let o = straightedge()
        .current_dir(d)
        .args([
            "-q", "synth", "campaign", "--design", "short", "--seed", "2",
        ])
        .args(["--out", out])
        .args(extra)
        .output()
        .unwrap();
    assert_ok(&o);
}

fn run_cli(d: &Path, campaign: &str, out: &str) -> std::process::Output {
    straightedge()
        .current_dir(d)
        .args([
            "-q",
            "run",
            &format!("{campaign}/manifest.toml"),
            "--out",
            out,
        ])
        .output()
        .unwrap()
}

fn truth(path: &Path) -> CampaignTruth {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// steps.csv's rows keyed by (line, step), as maps of column → text.
fn steps(path: &Path) -> HashMap<(String, usize), HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let headers = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let row: HashMap<String, String> = headers
                .iter()
                .zip(rec.unwrap().iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect();
            ((row["line"].clone(), row["step"].parse().unwrap()), row)
        })
        .collect()
}

fn num(row: &HashMap<String, String>, column: &str) -> Option<f64> {
    row[column].parse().ok()
}

const XYZ: [&str; 3] = ["x", "y", "z"];

/// Measured minus true step error over its σ, largest per component.
fn worst_sigmas(
    t: &CampaignTruth,
    rows: &HashMap<(String, usize), HashMap<String, String>>,
) -> [f64; 3] {
    let mut worst = [0.0f64; 3];
    for s in &t.steps {
        let row = &rows[&(s.line.clone(), s.step)];
        for (i, (c, w)) in XYZ.iter().zip(&mut worst).enumerate() {
            if let (Some(m), Some(sigma)) = (
                num(row, &format!("error_{c}_um")),
                num(row, &format!("sigma_{c}_um")),
            ) {
                *w = w.max((m - s.error_um[i]).abs() / sigma);
            }
        }
    }
    worst
}

/// Where the line through `p` along `d` meets the level plane through `o`.
fn on_plane(p: Vector3<f64>, d: Vector3<f64>, o: &Vector3<f64>) -> Vector3<f64> {
    p + d * (-(p.z - o.z) / d.z)
}

#[test]
fn a_head_off_the_manifest_is_in_the_truth_and_the_measurement_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(d, "c0", &[]);
    synth(
        d,
        "c",
        &["--head-error-um", "100", "--head-error-mrad", "1"],
    );
    for (c, r) in [("c0", "r0"), ("c", "r")] {
        assert_ok(&run_cli(d, c, r));
    }
    let (t0, t) = (
        truth(&d.join("c0/truth.json")),
        truth(&d.join("c/truth.json")),
    );
    // The manifest describes the nominal head either way.
    let head = straightedge::campaign::read_manifest(&d.join("c/manifest.toml"))
        .unwrap()
        .head;
    assert_eq!(head, straightedge::design::default_head());

    // Every error has the magnitude asked for; both signs occur.
    let e = &t.head_errors;
    let lengths: Vec<f64> = (e.camera_point_um.iter())
        .chain(e.laser_spot_um.iter().flatten())
        .chain(&e.laser_zero_um)
        .copied()
        .collect();
    assert_eq!(lengths.len(), 3 + 2 * 2 + 2);
    assert!(lengths.iter().all(|v| v.abs() == 100.0), "{e:?}");
    assert!(lengths.iter().any(|v| *v > 0.0) && lengths.iter().any(|v| *v < 0.0));
    let [ax, ay] = e.optical_axis_mrad.map(|v| v * 1e-3);
    let rho = e.image_rotation_mrad * 1e-3;
    assert!([ax, ay, rho].iter().all(|v| v.abs() == 1e-3), "{e:?}");
    assert_eq!(t0.head_errors, Default::default());
    assert_eq!(t0.actual_head.as_ref(), Some(&head));

    // The actual head is the manifest's plus the errors.
    let a = t.actual_head.clone().unwrap();
    for i in 0..3 {
        let expected = head.camera_point_mm[i] + e.camera_point_um[i] * 1e-3;
        assert!((a.camera_point_mm[i] - expected).abs() < 1e-12);
    }
    for (k, (la, l)) in a.lasers.iter().zip(&head.lasers).enumerate() {
        for i in 0..2 {
            let expected = l.position_mm[i] + e.laser_spot_um[k][i] * 1e-3;
            assert!((la.position_mm[i] - expected).abs() < 1e-12);
        }
        assert_eq!(la.position_mm[2], l.position_mm[2]);
        // It reads h + zero with the manifest's offset: its own is lower.
        assert!((la.offset_mm - (l.offset_mm - e.laser_zero_um[k] * 1e-3)).abs() < 1e-12);
    }
    // Image axes: turned by the smallest rotation taking z to the axis a,
    // R = I + [k]× + [k]×²/(1 + a_z), k = z × a, then by ρ about a.
    let axis = Vector3::new(ax, ay, 1.0).normalize();
    let kx = Vector3::z().cross(&axis).cross_matrix();
    let r = Matrix3::identity() + kx + kx * kx / (1.0 + axis.z);
    for (got, nominal) in [
        (a.camera_u_axis, head.camera_u_axis),
        (a.camera_v_axis, head.camera_v_axis),
    ] {
        let w = r * Vector3::from(nominal);
        let expected = w * rho.cos() + axis.cross(&w) * rho.sin();
        assert!((Vector3::from(got) - expected).norm() < 1e-12, "{got:?}");
    }

    // The truth is what the measurement sees with the actual head.
    let (rows0, rows) = (
        steps(&d.join("r0/steps.csv")),
        steps(&d.join("r/steps.csv")),
    );
    let worst = worst_sigmas(&t, &rows);
    assert!(worst.iter().all(|w| *w <= 5.0), "{worst:?} σ");
    assert_eq!(rows.len(), t.steps.len());

    // What the head errors change, by hand from the actual robot's flange
    // at the logged axis angles: x, y move with the points the cameras
    // image (the ruler's level plane through the first frame's camera
    // point of each), z with the mean spot, along the plate's normal.
    let robot = straightedge::robot::file::load_robot(&d.join("c/actual_robot.toml")).unwrap();
    let c_nom = Vector3::from(head.camera_point_mm) * 1e-3;
    let c_act = Vector3::from(a.camera_point_mm) * 1e-3;
    let mean = |h: &straightedge::campaign::Head| h.laser_point_m();
    let (m_nom, m_act) = (mean(&head), mean(&a));
    let mut largest = 0.0f64;
    for line in &t.design.lines {
        assert_eq!(line.tilt_deg, 0.0, "the hand geometry wants level plates");
        let log = read_controller_csv(&d.join(format!("c/{}/controller.csv", line.name))).unwrap();
        let flanges: Vec<_> = log
            .iter()
            .map(|row| robot.flange(&row.q_rad()).unwrap())
            .collect();
        // Each campaign lays its ruler through its own camera point.
        let (o, o_nom) = (flanges[0].point(&c_act), flanges[0].point(&c_nom));
        let seen: Vec<[Vector3<f64>; 2]> = flanges
            .iter()
            .map(|f| {
                [
                    on_plane(f.point(&c_act), f.r * axis, &o),
                    on_plane(f.point(&c_nom), f.r * Vector3::z(), &o_nom),
                ]
            })
            .collect();
        let spots: Vec<f64> = flanges
            .iter()
            .map(|f| (f.point(&m_act) - f.point(&m_nom)).z / -(f.r * Vector3::z()).z)
            .collect();
        for k in 0..flanges.len() - 1 {
            let step = |t: &CampaignTruth| {
                t.steps
                    .iter()
                    .find(|s| s.line == line.name && s.step == k)
                    .unwrap()
                    .error_um
            };
            let (e0, e1) = (step(&t0), step(&t));
            let moved = ((seen[k + 1][0] - seen[k][0]) - (seen[k + 1][1] - seen[k][1])) * 1e6;
            let z = (spots[k + 1] - spots[k]) * 1e6;
            let change = [e1[0] - e0[0], e1[1] - e0[1], e1[2] - e0[2]];
            assert!(
                (change[0] - moved.x).abs() < 1e-5,
                "{} {k}: {change:?} vs {moved}",
                line.name
            );
            assert!(
                (change[1] - moved.y).abs() < 1e-5,
                "{} {k}: {change:?} vs {moved}",
                line.name
            );
            // The zero offsets cancel in a move; the spots enter only
            // through the flange's tilt change, ~0 at constant orientation.
            assert!(
                (change[2] - z).abs() < 1e-6 && change[2].abs() < 1e-4,
                "{change:?}"
            );
            largest = largest.max(moved.x.abs()).max(moved.y.abs());
        }
    }
    // The 1 mrad tilt times the height change of a step: some nm.
    assert!(largest > 1e-3 && largest < 0.05, "{largest} µm");

    // Every reading is the same reading plus its sensor's zero (the noise
    // is the same stream; the spots' offsets on the level flat move a
    // reading by at most tilt × 0.1 mm ≈ 0.1 µm), and so the measured z
    // moves are unchanged.
    for line in &t.design.lines {
        let read = |c: &str| {
            read_laser_table(&d.join(format!("{c}/{}/lasers.csv", line.name)), 2)
                .unwrap()
                .rows
        };
        for (r0, r1) in read("c0").iter().zip(read("c")) {
            for (i, l) in head.lasers.iter().enumerate() {
                let mm_per_v = l.model.mm_per_v().unwrap();
                let shift_um = (r1.volts[i] - r0.volts[i]) * mm_per_v * 1e3;
                assert!((shift_um - e.laser_zero_um[i]).abs() < 1.0, "{shift_um}");
            }
        }
    }
    for (key, row) in &rows {
        let (z0, z1) = (num(&rows0[key], "measured_z_um"), num(row, "measured_z_um"));
        assert!((z1.unwrap() - z0.unwrap()).abs() < 1e-3, "{key:?}");
    }
}

#[test]
fn a_yawed_ruler_and_a_sloping_flat_are_in_the_truth_and_the_measurement() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth(
        d,
        "c",
        &["--ruler-yaw-urad", "100", "--flat-slope-urad", "200"],
    );
    // The identification refuses the misaligned lines (χ²); steps.csv is
    // written all the same.
    let out = run_cli(d, "c", "r");
    assert!(matches!(out.status.code(), Some(0 | 1)), "{out:?}");
    let t = truth(&d.join("c/truth.json"));
    assert_eq!((t.ruler_yaw_urad, t.flat_slope_urad), (100.0, 200.0));
    assert_eq!(t.lines.len(), t.design.lines.len());
    let rows = steps(&d.join("r/steps.csv"));
    for (i, (laid, line)) in t.lines.iter().zip(&t.design.lines).enumerate() {
        assert_eq!(laid.line, line.name);
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        assert_eq!(laid.ruler_yaw_urad, 100.0 * sign);
        assert_eq!(laid.flat_slope_urad, -200.0 * sign);
        // The ruler yawed by β measures the step d in axes turned by β:
        // it reads R(−β)·d, which adds (β·d_y, −β·d_x) to the truth.
        let beta = laid.ruler_yaw_urad * 1e-6;
        let step_um = line.step_mm * 1e3;
        let along = straightedge::campaign::Axis::unit(line.axis) * step_um;
        let expected = [beta * along.y, -beta * along.x];
        // A flat rising by γ along the axis comes γ·d closer to the lasers.
        let closer_um = laid.flat_slope_urad * 1e-6 * step_um;
        let mut z = Vec::new();
        for s in t.steps.iter().filter(|s| s.line == line.name) {
            let row = &rows[&(s.line.clone(), s.step)];
            for c in 0..2 {
                let m = num(row, &format!("error_{}_um", XYZ[c])).unwrap();
                let sigma = num(row, &format!("sigma_{}_um", XYZ[c])).unwrap();
                let off = m - s.error_um[c] - expected[c];
                assert!(
                    off.abs() <= 5.0 * sigma,
                    "{} {}: {off} µm",
                    line.name,
                    s.step
                );
            }
            z.push(num(row, "error_z_um").unwrap() - s.error_um[2]);
        }
        // z: the line's mean (the frames' noise, ~0.1 µm, mostly cancels).
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        assert!((mean + closer_um).abs() < 0.5, "{}: {mean} µm", line.name);
        assert!((closer_um.abs() - 2.0).abs() < 1e-12, "{closer_um}");
    }
}

#[test]
fn on_a_line_that_swings_in_yaw_the_head_errors_move_the_truth_as_the_flange_turns() {
    // The rich design's first line: frames yawed ±10° about the optical
    // axis. A camera point off by δ on the flange then moves by the
    // flange's turn, (R_b − R_a)·δ: 2·sin 10°·|δ| a step.
    let mut design = straightedge::design::rich_design();
    design.lines.truncate(1);
    let dir = tempfile::tempdir().unwrap();
    let errors = HeadErrors::seeded(2, 2, 100.0, 1.0);
    let make = |name: &str, head_errors: &HeadErrors| {
        let out = dir.path().join(name);
        let options = SynthOptions {
            seed: 2,
            head_errors: head_errors.clone(),
            ..Default::default()
        };
        let t = synthesize(&out, &design, &options).unwrap();
        let c = straightedge::campaign::load(&out.join("manifest.toml")).unwrap();
        let r = run(
            &c,
            &dir.path().join(format!("{name}_r")),
            &RunOptions::default(),
        )
        .unwrap();
        (t, r.steps, c.lines[0].controller.clone())
    };
    let (t0, _, _) = make("c0", &HeadErrors::default());
    let (t, measured, log) = make("c", &errors);
    let delta = Vector3::from(errors.camera_point_um);
    let mut largest = 0.0f64;
    for (k, s) in t.steps.iter().enumerate() {
        // The logged (nominal) orientations: the actual differ by a
        // fraction of a mrad, and the tilted axis adds 1 mrad × the height
        // (tens of µm): 0.01 µm here, against 35 µm.
        let (ra, rb) = (log[k].pose().r, log[k + 1].pose().r);
        let expected = (rb - ra) * delta;
        for c in 0..2 {
            let change = s.error_um[c] - t0.steps[k].error_um[c];
            assert!(
                (change - expected[c]).abs() < 0.05,
                "{k}: {change} vs {}",
                expected[c]
            );
            largest = largest.max(change.abs());
        }
        // And the measurement sees it: measured minus truth at the noise.
        let m = &measured[k];
        for (c, name) in XYZ.iter().enumerate() {
            let (e, sigma) = (m.error_um[c].unwrap(), m.sigma_um[c].unwrap());
            let off = e - s.error_um[c];
            assert!(off.abs() <= 5.0 * sigma, "{k} {name}: {off} µm");
        }
    }
    let swing = 2.0 * 10f64.to_radians().sin();
    assert!(largest > 0.6 * swing * 100.0, "{largest} µm");
}
