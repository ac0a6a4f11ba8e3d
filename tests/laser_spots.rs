//! Where the lasers' spots sit on the flange: why no move of the held robot
//! measures them, computed here without the series code.
//!
//! A square head never tilts its beams against the flat, so the spots'
//! offsets move no height (`observe --free head` says so on every design).
//! The move that tilts the beams and that the held robot can trust is a
//! turn of one axis: A5, whose turn by θ raises a spot by θ times its
//! offset from the camera point across the A5 axis (the camera point
//! stays on the axes' common line, so it only moves sideways, 0.34 m·θ).
//! That sideways move carries both spots over the flat, so the flat's
//! tilt reads as a spot offset: 0.34 m per radian of tilt, whatever θ.

mod common;

use nalgebra::{DMatrix, DVector, Vector3};
use straightedge::design::{default_head, head_design, line_joints};
use straightedge::robot::{ParamSet, Robot};

/// The spots' σ (m) from the lasers' heights of the head procedure's
/// twelve lines with every frame's axis `axis` (from 0: 3 is A4, 4 A5)
/// turned ±`swing_rad` (alternating, no A6 turns, no rises), each laser
/// its own offset per line and, with `free_slope`, the flat's tilt per
/// line for both lasers (its slope along the line, as `run` frees it, and
/// across it, which a real flat has where turns carry the spots across the
/// line); and the
/// spots' shift (m) that fits the heights of the paper's DH errors (the
/// robot held at its model), with its misfit's χ²/ν at the lasers' noise.
fn spots(axis: usize, swing_rad: f64, free_slope: bool) -> ([f64; 4], [f64; 4], f64) {
    let robot = straightedge::robot::preset::kr15_2();
    let set = ParamSet::geometric(&robot);
    let actual = robot
        .perturbed(&set, &straightedge::synth::paper::ASSIGNED)
        .unwrap();
    let head = default_head();
    let camera = head.camera_point_m();
    let spots: Vec<Vector3<f64>> = (head.lasers.iter())
        .map(|l| Vector3::from(l.position_mm) * 1e-3)
        .collect();
    let sigma: Vec<f64> = head.lasers.iter().map(|l| l.sigma_mm() * 1e-3).collect();
    let design = head_design();
    let per_line = 2 + 2 * usize::from(free_slope);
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
                if free_slope {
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
    let cov = (m.transpose() * &m).try_inverse().unwrap();
    let x = m.clone().svd(true, true).solve(&b, 1e-12).unwrap();
    let chi2 = (&b - &m * &x).norm_squared() / (m.nrows() - n) as f64;
    let sigma_m = [0, 1, 2, 3].map(|i| cov[(i, i)].sqrt());
    let shift_m = [0, 1, 2, 3].map(|i| x[i]);
    eprintln!(
        "A{} ±{swing_rad} rad, the flat's tilt {}: σ {:.1?} µm, shift by the DH errors {:.1?} µm, misfit χ²/ν {chi2:.3}",
        axis + 1,
        if free_slope { "free" } else { "known" },
        sigma_m.map(|s| s * 1e6),
        shift_m.map(|s| s * 1e6)
    );
    (sigma_m, shift_m, chi2)
}

#[test]
fn turns_of_the_held_robot_measure_the_spots_only_on_a_flat_of_known_tilt_and_then_about_the_actual_wrist()
 {
    // The swing the field allows: the camera point moves up to 1 mm
    // either way of the line's (0.34 m·θ), the ruler's edge staying in the
    // image.
    let typical_m = 1e-4;
    let (free, _, free_misfit) = spots(4, 3e-3, true);
    // With the flat's tilt free on every line no spot is determined at all
    // (σ beyond a hundred typical errors: the turn raises the spots by
    // θ·(s − c) and carries them 0.34 m·θ over the flat, two columns of
    // the same shape in every line); the tilt takes the DH errors' heights
    // too. A4's turn, whose lever is as long and which yaws the tool a
    // little as well, leaves each σ above four typical errors.
    assert!(free.iter().all(|s| *s > 100.0 * typical_m), "{free:?}");
    assert!(free_misfit < 0.05, "{free_misfit}");
    let (a4, _, _) = spots(3, 3e-3, true);
    assert!(a4.iter().all(|s| *s > 4.0 * typical_m), "{a4:?}");
    // On a flat of known tilt the spots are determined, laser 1's
    // (M5L/10, 0.5 µm) to under 20 µm, laser 2's (M52L/2, 1.0 µm) to under
    // 40 µm…
    let (known, shift, misfit) = spots(4, 3e-3, false);
    assert!(known.iter().all(|s| *s < 0.4 * typical_m), "{known:?}");
    assert!(known[0].max(known[1]) < 0.2 * typical_m, "{known:?}");
    // …but about the actual A5 axis: the paper's DH errors shift them by
    // more than twice their σ, and leave a misfit of the lasers' own
    // noise that no spot takes (a held run's χ² doubles).
    let worst = (shift.iter().zip(&known))
        .map(|(x, s)| x.abs() / s)
        .fold(0.0, f64::max);
    assert!(worst > 2.0, "{shift:?} against {known:?}");
    assert!(misfit > 0.5, "{misfit}");
}

#[test]
fn the_lasers_spots_and_zeros_100_um_off_leave_the_rich_campaign_at_the_noise() {
    // What the spots' and zeros' errors cost a DH campaign that takes the
    // manifest's head: its square views turn the spots only about the
    // optical axis (the ±10° yaw swing), so a spot δs off moves a height
    // only by the flat's tilt against that axis (≤ 2 mrad here: the
    // robot's errors) times the turn's move of it, 2·sin 10°·|δs|; the
    // zeros cancel in every move.
    use straightedge::campaign;
    use straightedge::pipeline::{RunOptions, run};
    use straightedge::synth::campaign::{SynthOptions, synthesize};
    use straightedge::synth::head::HeadErrors;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // (truth.json's heights are the lasers' mean: the spots' errors are
    // chosen so that its spot moves too, by 100 µm.)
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
    let spot = (spot_um[0][0] + spot_um[1][0]).hypot(spot_um[0][1] + spot_um[1][1]) / 2.0;
    let bound_um = 2.0 * 10f64.to_radians().sin() * spot * 2e-3;
    let worst_um = (truth.steps.iter().zip(&exact.steps))
        .map(|(a, b)| (a.error_um[2] - b.error_um[2]).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "the spots' and zeros' errors move a step's mean height by {worst_um:.4} µm (bound {bound_um:.4})"
    );
    // They do move it (the synthesis reads at the actual spots), within
    // the bound.
    assert!(
        worst_um > 0.1 * bound_um && worst_um <= bound_um,
        "{worst_um} against {bound_um}"
    );
    // The campaign on the manifest's head, r05 held out: every gate
    // passes and the held-out line is predicted within twice its noise.
    let all = campaign::load(&d.join("off/manifest.toml")).unwrap();
    let mut eleven = all.clone();
    eleven.lines.retain(|l| l.spec.name != "r05");
    let calibrated = run(&eleven, &d.join("run"), &RunOptions::default()).unwrap();
    assert!(
        calibrated.summary.verdict.passed,
        "{:?}",
        calibrated.summary.verdict.failed_lines()
    );
    common::held_out_at_noise(&all, &calibrated.calibrated, "r05", &d.join("validate"));
}
