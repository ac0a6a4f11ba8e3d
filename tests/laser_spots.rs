//! Where the lasers' spots sit on the flange: why no move of the held robot
//! measures their mean, and why no campaign needs it, computed here
//! without the series code.
//!
//! A square head never tilts its beams against the flat, so the spots'
//! offsets move no height (`observe --free head` says so on every design).
//! The move that tilts the beams and that the held robot can trust is a
//! turn of one axis: A5, whose turn by θ raises a spot by θ times its
//! offset from the camera point across the A5 axis (the camera point
//! stays on the axes' common line, so it only moves sideways, 0.34 m·θ).
//! That sideways move carries both spots over the flat, so the flat's
//! tilt reads as an offset of both: 0.34 m per radian of tilt, whatever θ;
//! their difference stays measured.

mod common;

use nalgebra::{DMatrix, DVector, Vector3};
use straightedge::design::{default_head, head_design, line_joints};
use straightedge::robot::{ParamSet, Robot};

/// The spots' combinations judged, as weights on (laser1_x, laser1_y,
/// laser2_x, laser2_y) in the flange frame: each spot, their mean, their
/// difference.
const COMBOS: [(&str, [f64; 4]); 8] = [
    ("laser1_x", [1.0, 0.0, 0.0, 0.0]),
    ("laser1_y", [0.0, 1.0, 0.0, 0.0]),
    ("laser2_x", [0.0, 0.0, 1.0, 0.0]),
    ("laser2_y", [0.0, 0.0, 0.0, 1.0]),
    ("mean_x", [0.5, 0.0, 0.5, 0.0]),
    ("mean_y", [0.0, 0.5, 0.0, 0.5]),
    ("difference_x", [1.0, 0.0, -1.0, 0.0]),
    ("difference_y", [0.0, 1.0, 0.0, -1.0]),
];

/// What the lasers' heights say of the spots.
struct Judged {
    /// Per combination of [`COMBOS`], its σ (m).
    sigma_m: [f64; 8],
    /// Per combination, the shift (m) that fits the heights of the robot's
    /// DH errors, the robot held at its model.
    shift_m: [f64; 8],
    /// The misfit those heights leave, χ²/ν at the lasers' noise.
    misfit: f64,
}

/// The lasers' heights of the head procedure's twelve lines with every
/// frame's axis `axis` (from 0: 3 is A4, 4 A5) turned ±`swing_rad`
/// (alternating, no A6 turns, no rises), each laser its own offset per
/// line and, with `free_tilt`, the flat's tilt per line for both lasers
/// (its slope along the line, as `run` frees it, and across it, which a
/// real flat has where turns carry the spots across the line); the actual
/// robot has the paper's DH errors times `dh_scale`. σ's from the whole
/// covariance (the SVD's, no direction cut).
fn spots(axis: usize, swing_rad: f64, free_tilt: bool, dh_scale: f64) -> Judged {
    let robot = straightedge::robot::preset::kr15_2();
    let set = ParamSet::geometric(&robot);
    let errors = straightedge::synth::paper::ASSIGNED.map(|e| e * dh_scale);
    let actual = robot.perturbed(&set, &errors).unwrap();
    let head = default_head();
    let camera = head.camera_point_m();
    let spots: Vec<Vector3<f64>> = (head.lasers.iter())
        .map(|l| Vector3::from(l.position_mm) * 1e-3)
        .collect();
    let sigma: Vec<f64> = head.lasers.iter().map(|l| l.sigma_mm() * 1e-3).collect();
    let design = head_design();
    let per_line = 2 + 2 * usize::from(free_tilt);
    let n = 4 + design.lines.len() * per_line;
    let (mut rows, mut misfit) = (Vec::new(), Vec::new());
    let height = |r: &Robot, q: &[f64], a: &nalgebra::Matrix3<f64>, p: &Vector3<f64>| {
        a.tr_mul(&r.point(q, p).unwrap())
    };
    for (li, design_line) in design.lines.iter().enumerate() {
        let mut line = design_line.clone();
        line.yaw_swing_deg = 0.0;
        line.height_swing_mm = 0.0;
        let a = line.plate_axes();
        let qs = line_joints(&robot, &line).unwrap();
        let start = height(&robot, &qs[0], &a, &camera);
        for (k, q) in qs.iter().enumerate() {
            let mut q = q.clone();
            q[axis] += if k % 2 == 0 { swing_rad } else { -swing_rad };
            for (l, s) in spots.iter().enumerate() {
                let mut row = vec![0.0; n];
                // The spot's columns by central differences of its height.
                let h = 1e-4;
                for c in 0..2 {
                    let mut e = Vector3::zeros();
                    e[c] = h;
                    let up = height(&robot, &q, &a, &(s + e)).z;
                    let down = height(&robot, &q, &a, &(s - e)).z;
                    row[2 * l + c] = (up - down) / (2.0 * h) / sigma[l];
                }
                row[4 + li * per_line + l] = 1.0 / sigma[l];
                let nominal = height(&robot, &q, &a, s);
                if free_tilt {
                    for c in 0..2 {
                        row[4 + li * per_line + 2 + c] = (nominal[c] - start[c]) / sigma[l];
                    }
                }
                rows.push(row);
                misfit.push((height(&actual, &q, &a, s).z - nominal.z) / sigma[l]);
            }
        }
    }
    let m = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
    let b = DVector::from_vec(misfit);
    let svd = m.clone().svd(true, true);
    let (u, v_t) = (svd.u.as_ref().unwrap(), svd.v_t.as_ref().unwrap());
    // Each direction i: its weight in a combination over its singular value.
    let scaled = |c: &[f64; 4], i: usize| {
        (0..4).map(|j| v_t[(i, j)] * c[j]).sum::<f64>() / svd.singular_values[i]
    };
    let ub = u.tr_mul(&b);
    let x = v_t.tr_mul(&DVector::from_fn(n, |i, _| ub[i] / svd.singular_values[i]));
    let chi2 = (&b - &m * &x).norm_squared() / (m.nrows() - n) as f64;
    let sigma_m = COMBOS.map(|(_, c)| (0..n).map(|i| scaled(&c, i).powi(2)).sum::<f64>().sqrt());
    let shift_m = COMBOS.map(|(_, c)| (0..4).map(|j| c[j] * x[j]).sum::<f64>());
    eprintln!(
        "A{} ±{swing_rad} rad, the flat's tilt {}, DH errors ×{dh_scale:.3}: misfit χ²/ν {chi2:.3}",
        axis + 1,
        if free_tilt { "free" } else { "known" },
    );
    for ((name, _), (s, x)) in COMBOS.iter().zip(sigma_m.iter().zip(&shift_m)) {
        eprintln!("  {name}: σ {:.1} µm, shift {:+.1} µm", s * 1e6, x * 1e6);
    }
    Judged {
        sigma_m,
        shift_m,
        misfit: chi2,
    }
}

#[test]
fn turns_of_the_held_robot_measure_the_spots_mean_only_on_a_flat_of_known_tilt() {
    // The swing the field allows: the camera point moves up to 1 mm
    // either way of the line's (0.34 m·θ), the ruler's edge staying in the
    // image.
    let typical_m = 1e-4;
    let (mean, difference) = ([4, 5], [6, 7]);
    let free = spots(4, 3e-3, true, 1.0);
    // With the flat's tilt free on every line the spots' mean is not
    // determined at all (σ beyond a hundred typical errors: the turn
    // raises the spots by θ·(s − c) and carries them 0.34 m·θ over the
    // flat, two columns of the same shape in every line)…
    assert!(mean.iter().all(|&i| free.sigma_m[i] > 100.0 * typical_m));
    // …their difference is (the tilt moves both spots alike), and the DH
    // errors, which tilt both alike too, hardly shift it.
    for i in difference {
        assert!(free.sigma_m[i] < 0.5 * typical_m, "{}", free.sigma_m[i]);
        assert!(
            free.shift_m[i].abs() < free.sigma_m[i],
            "{}",
            free.shift_m[i]
        );
    }
    // The tilt takes the DH errors' heights.
    assert!(free.misfit < 0.05, "{}", free.misfit);
    // A4's turn, whose lever is about as long and which yaws the tool a
    // little as well, leaves the mean's σ above four typical errors.
    let a4 = spots(3, 3e-3, true, 1.0);
    assert!(mean.iter().all(|&i| a4.sigma_m[i] > 4.0 * typical_m));
    // On a flat of known tilt each spot is determined, laser 1's
    // (M5L/10, 0.5 µm) to under 20 µm, laser 2's (M52L/2, 1.0 µm) to under
    // 40 µm…
    let known = spots(4, 3e-3, false, 1.0);
    assert!((0..4).all(|i| known.sigma_m[i] < 0.4 * typical_m));
    assert!(known.sigma_m[0].max(known.sigma_m[1]) < 0.2 * typical_m);
    // …but against the flange's actual tilt, which the held model does
    // not know: the paper's DH errors tilt the turn's sideways move
    // against the flat, shifting the mean by more than twice its σ and
    // leaving a misfit near the lasers' noise (a held run's χ² doubles).
    let worst = mean
        .iter()
        .map(|&i| known.shift_m[i].abs() / known.sigma_m[i])
        .fold(0.0, f64::max);
    assert!(worst > 2.0, "{worst}");
    assert!(known.misfit > 0.8, "{}", known.misfit);
    // The shift is the model's: thirty times smaller errors (a calibrated
    // robot's, about 30 µrad) leave it inside the σ's.
    let calibrated = spots(4, 3e-3, false, 1.0 / 30.0);
    for i in 0..4 {
        assert!(calibrated.shift_m[i].abs() < calibrated.sigma_m[i], "{i}");
    }
}

#[test]
fn the_lasers_spots_and_zeros_100_um_off_leave_the_rich_campaign_at_the_noise() {
    // What the spots' and zeros' errors cost a DH campaign that takes the
    // manifest's head: its square views turn the spots only about the
    // tool axis (the ±10° yaw swing), so a spot δs off moves a height only
    // by the tool axis' tilt τ against the plate's normal (the robot's
    // errors) times the turn's move of it: 2·sin 10°·τ·|δs|. The zeros
    // cancel in every move.
    use straightedge::campaign;
    use straightedge::pipeline::{RunOptions, run};
    use straightedge::synth::campaign::{SynthOptions, synthesize};
    use straightedge::synth::head::HeadErrors;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let spot_um = [[100.0, -100.0], [100.0, 100.0]];
    let off = SynthOptions {
        head_errors: HeadErrors {
            laser_spot_um: spot_um.to_vec(),
            laser_zero_um: vec![100.0, -100.0],
            ..Default::default()
        },
        ..Default::default()
    };
    let rich = straightedge::design::rich_design();
    let truth = synthesize(&d.join("off"), &rich, &off).unwrap();
    let exact = synthesize(&d.join("exact"), &rich, &SynthOptions::default()).unwrap();
    // The same without the synthesis: per laser and step, the move of its
    // actual spot against the manifest's on the actual robot, along the
    // plate's normal; and the tool axis' largest tilt against it.
    let robot = straightedge::robot::preset::kr15_2();
    let set = ParamSet::geometric(&robot);
    let actual = robot
        .perturbed(&set, &straightedge::synth::paper::ASSIGNED)
        .unwrap();
    let spots: Vec<Vector3<f64>> = (default_head().lasers.iter())
        .map(|l| Vector3::from(l.position_mm) * 1e-3)
        .collect();
    let shifts: Vec<Vector3<f64>> = (spot_um.iter())
        .map(|s| Vector3::new(s[0], s[1], 0.0) * 1e-6)
        .collect();
    let (mut moves, mut tilt_rad) = (Vec::new(), 0.0f64);
    for line in &rich.lines {
        let normal = line.plate_axes().column(2).into_owned();
        let qs = line_joints(&robot, line).unwrap();
        let off_spot = |q: &[f64]| -> Vec<f64> {
            (spots.iter().zip(&shifts))
                .map(|(s, e)| {
                    (actual.point(q, &(s + e)).unwrap() - actual.point(q, s).unwrap()).dot(&normal)
                })
                .collect()
        };
        for q in &qs {
            let axis = actual.flange(q).unwrap().r * Vector3::z();
            tilt_rad = tilt_rad.max((-axis.dot(&normal)).clamp(-1.0, 1.0).acos());
        }
        for w in qs.windows(2) {
            let (a, b) = (off_spot(&w[0]), off_spot(&w[1]));
            moves.push([b[0] - a[0], b[1] - a[1]]);
        }
    }
    assert_eq!(moves.len(), truth.steps.len());
    let turn = 2.0 * 10f64.to_radians().sin();
    for (k, e) in shifts.iter().enumerate() {
        let worst = moves.iter().map(|m| m[k].abs()).fold(0.0, f64::max);
        let bound = turn * tilt_rad * e.norm();
        eprintln!(
            "laser {}: a step's height moved by up to {:.4} µm; 2·sin 10°·τ·|δs| = {:.4} µm (τ = {:.2} mrad)",
            k + 1,
            worst * 1e6,
            bound * 1e6,
            tilt_rad * 1e3
        );
        assert!(
            worst > 0.5 * bound && worst <= bound,
            "{worst} against {bound}"
        );
    }
    // truth.json's heights (the lasers' mean) moved by as much: the
    // synthesis reads at the actual spots, the zeros cancel.
    for ((a, b), m) in truth.steps.iter().zip(&exact.steps).zip(&moves) {
        let mean_um = 0.5 * (m[0] + m[1]) * 1e6;
        assert!(
            ((a.error_um[2] - b.error_um[2]) - mean_um).abs() < 1e-3,
            "{} step {}",
            a.line,
            a.step
        );
    }
    // The campaign on the manifest's head, r05 held out: every gate passes,
    // the held-out line is predicted within twice its noise, and the robot
    // comes out as from the exact head's campaign (the same frames and
    // noise) within half of each σ (measured: phi5 and a5 a third, the
    // others up to 0.15).
    let identified = |campaign_dir: &str| {
        let all = campaign::load(&d.join(campaign_dir).join("manifest.toml")).unwrap();
        let mut eleven = all.clone();
        eleven.lines.retain(|l| l.spec.name != "r05");
        let out = d.join(format!("{campaign_dir}-run"));
        let calibrated = run(&eleven, &out, &RunOptions::default()).unwrap();
        assert!(
            calibrated.summary.verdict.passed,
            "{:?}",
            calibrated.summary.verdict.failed_lines()
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("identified.json")).unwrap())
                .unwrap();
        (all, calibrated, json)
    };
    let (all, calibrated, id_off) = identified("off");
    common::held_out_at_noise(&all, &calibrated.calibrated, "r05", &d.join("validate"));
    let (_, _, id_exact) = identified("exact");
    let (p_off, p_exact) = (
        id_off["parameters"].as_array().unwrap(),
        id_exact["parameters"].as_array().unwrap(),
    );
    for (a, b) in p_off.iter().zip(p_exact) {
        assert_eq!(a["name"], b["name"]);
        if a["identifiable"] == true {
            let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
            let change = (f(a, "error") - f(b, "error")).abs();
            eprintln!("{}: moved by {:.3}σ", a["name"], change / f(b, "sigma"));
            assert!(change < 0.5 * f(b, "sigma"), "{}: {change}", a["name"]);
        }
    }
}
