//! Plans: the KRL program written for the built-in paper plan, read back
//! with a small grammar of its own, and design lines refused for each
//! reason a controller would refuse them.

mod common;

use std::path::Path;

use common::{assert_ok, straightedge};
use straightedge::campaign::Axis;
use straightedge::design::plan::load_plan;
use straightedge::design::{LineDesign, line_joints};
use straightedge::robot::config::{Clearance, check_path, configuration};
use straightedge::robot::preset::kr15_2;

fn testdata(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("testdata")
        .join(p)
}

/// `straightedge plan PLAN --out <a fresh folder>`, which must succeed:
/// the folder.
fn plan_into_temp(plan: &Path) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = straightedge()
        .arg("plan")
        .arg(plan)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_ok(&out);
    dir
}

/// `{X 1.0,Y 2.0,…}` → the numbers by key.
fn aggregate(text: &str) -> std::collections::HashMap<String, f64> {
    let inner = text.trim().trim_start_matches('{').trim_end_matches('}');
    inner
        .split(',')
        .map(|kv| {
            let (k, v) = kv.trim().split_once(' ').unwrap();
            (k.to_string(), v.trim().parse::<f64>().unwrap())
        })
        .collect()
}

#[test]
fn the_paper_plans_krl_has_one_step_one_wait_and_one_log_per_frame() {
    let plan_file = testdata("plans/paper.toml");
    let dir = plan_into_temp(&plan_file);
    let plan = load_plan(&plan_file, None).unwrap();
    let src = std::fs::read_to_string(dir.path().join("paper.src")).unwrap();
    let dat = std::fs::read_to_string(dir.path().join("paper.dat")).unwrap();
    // The main program's statements, comments and blank lines dropped.
    let body: Vec<&str> = src
        .lines()
        .map(str::trim)
        .skip_while(|l| !l.starts_with("DEF PAPER("))
        .skip(1)
        .take_while(|l| *l != "END")
        .filter(|l| !l.is_empty() && !l.starts_with(';'))
        .collect();
    let mut it = body.iter().peekable();
    // Set-up first: tool, base, speed, exact stops.
    for prefix in ["BAS(", "$TOOL =", "$BASE =", "$VEL.CP =", "$APO.CDIS ="] {
        assert!(it.next().unwrap().starts_with(prefix), "{prefix}");
    }
    let (mut waits, mut logs) = (0, 0);
    for line in &plan.design.lines {
        let start = format!("PTP SE_{}_START", line.name.to_uppercase());
        assert_eq!(*it.next().unwrap(), start);
        assert_eq!(
            *it.next().unwrap(),
            format!("SE_OPEN(\"{}_controller.csv\")", line.name)
        );
        for k in 0..=line.steps {
            if k > 0 {
                let s = it.next().unwrap();
                let rel = s
                    .strip_prefix("LIN_REL ")
                    .and_then(|r| r.strip_suffix(" #BASE"))
                    .unwrap_or_else(|| panic!("{s}"));
                let v = aggregate(rel);
                // The plan's step along the line's axis, nothing else.
                let want = match line.axis {
                    Axis::X => [line.step_mm, 0.0, 0.0],
                    Axis::Y => [0.0, line.step_mm, 0.0],
                };
                for (key, w) in ["X", "Y", "Z"].iter().zip(want) {
                    assert!((v[*key] - w).abs() < 1e-9, "{s}");
                }
                assert!(v["A"].abs() < 1e-9 && v["B"].abs() < 1e-9 && v["C"].abs() < 1e-9);
            }
            assert!(it.next().unwrap().starts_with("PULSE($OUT[SE_TRIGGER]"));
            assert_eq!(*it.next().unwrap(), "WAIT FOR $IN[SE_FRAME_DONE]");
            waits += 1;
            assert_eq!(*it.next().unwrap(), format!("SE_LOG({k})"));
            logs += 1;
        }
        assert_eq!(*it.next().unwrap(), "SE_CLOSE( )");
    }
    assert!(it.next().is_none(), "nothing after the last line");
    let frames: usize = plan.design.lines.iter().map(|l| l.steps + 1).sum();
    assert_eq!((waits, logs, frames), (315, 315, 315));
    // The log rows are the controller-log format `run` reads.
    assert!(src.contains("\"frame,A1,A2,A3,A4,A5,A6,X,Y,Z,A,B,C\""));
    // Each line's start axes put the camera point at the plan's start, the
    // tool pointing down (to the 6 decimals of a degree written).
    let robot = kr15_2();
    for line in &plan.design.lines {
        let var = format!("DECL E6AXIS SE_{}_START=", line.name.to_uppercase());
        let decl = dat
            .lines()
            .find_map(|l| l.trim().strip_prefix(&var))
            .unwrap();
        let v = aggregate(decl);
        let q: Vec<f64> = (1..=6).map(|i| v[&format!("A{i}")].to_radians()).collect();
        assert!(robot.out_of_range(&q).is_empty());
        let pose = robot.tool_pose(&q).unwrap();
        let start = nalgebra::Vector3::from(line.start_m);
        assert!(
            (pose.p - start).norm() < 1e-6,
            "{}: {:?}",
            line.name,
            pose.p
        );
        assert!((pose.r.column(2) + nalgebra::Vector3::z()).norm() < 1e-6);
    }
    // The manifest skeleton names the logs the program writes.
    let manifest: toml::Table = std::fs::read_to_string(dir.path().join("manifest.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let lines = manifest["line"].as_array().unwrap();
    assert_eq!(lines.len(), 5);
    for (m, l) in lines.iter().zip(&plan.design.lines) {
        assert_eq!(
            m["controller"].as_str().unwrap(),
            format!("{}_controller.csv", l.name)
        );
    }
}

#[test]
fn per_line_margins_are_the_least_over_the_line() {
    // The paper's y1: the per-axis limit margins and the wrist margin,
    // recomputed here from the axis values (the wrist's as |A5| — on the
    // KR-15/2 axes 4 and 6 are in line at A5 = 0).
    let robot = kr15_2();
    let design = straightedge::design::paper_design();
    let qs = line_joints(&robot, &design.lines[0]).unwrap();
    let c = check_path(&robot, &qs, &Clearance::default()).unwrap();
    for (i, j) in robot.joints.iter().enumerate() {
        let [lo, hi] = j.range_rad.unwrap();
        let least = qs
            .iter()
            .map(|q| (q[i] - lo).min(hi - q[i]).to_degrees())
            .fold(f64::INFINITY, f64::min);
        assert!(
            (c.limits_deg[i].unwrap() - least).abs() < 1e-9,
            "A{}",
            i + 1
        );
    }
    let wrist = qs
        .iter()
        .map(|q| q[4].to_degrees().abs())
        .fold(f64::INFINITY, f64::min);
    assert!(
        (c.least.wrist_deg - wrist).abs() < 1e-6,
        "{} vs {wrist}",
        c.least.wrist_deg
    );
    assert!(c.problems.is_empty());
}

fn line(axis: Axis, start_m: [f64; 3], steps: usize) -> LineDesign {
    LineDesign {
        name: "t".into(),
        axis,
        start_m,
        steps,
        step_mm: 10.0,
        yaw_deg: 0.0,
        wrist_flipped: false,
        yaw_swing_deg: 0.0,
        tilt_deg: 0.0,
        height_swing_mm: 0.0,
    }
}

#[test]
fn lines_a_controller_would_refuse_are_refused_with_step_and_reason() {
    let robot = kr15_2();
    // Through the wrist singularity: the paper's own x2 (the forearm plumb
    // over the plate).
    let e = line_joints(&robot, &line(Axis::X, [0.75, 0.0, 0.3], 50)).unwrap_err();
    assert!(
        e.reason.contains("wrist") && e.reason.contains("singularity"),
        "{e}"
    );
    // Across A1 = 0: a y line from y = −0.2 to +0.2 changes Turn.
    let e = line_joints(&robot, &line(Axis::Y, [1.0, -0.2, 0.45], 40)).unwrap_err();
    assert!(e.reason.contains("A1 changes sign"), "{e}");
    assert!((15..=25).contains(&e.step), "{e}");
    // Out of an axis range mid-line: A1 limited to 10°…185°, the paper's
    // y1 (A1 from 41° down to 2°) leaves it.
    let mut narrow = robot.clone();
    narrow.joints[0].range_rad = Some([10.0f64.to_radians(), 185.0f64.to_radians()]);
    let e = line_joints(&narrow, &line(Axis::Y, [0.95, -0.825, 0.4], 80)).unwrap_err();
    assert!(
        e.reason.contains("A1") && e.reason.contains("outside its range"),
        "{e}"
    );
    assert!(e.step > 0, "{e}");
    // The elbow stretched: the forearm (a₃ = 0.155 m across, d₄ = 0.6 m
    // along) in line with the lower arm at A3 = ±atan(a₃/d₄) from KUKA's
    // zero; one sign is it. Poses there are refused at their step.
    let deg = |v: [f64; 6]| v.map(f64::to_radians).to_vec();
    let stretched = (0.155f64 / 0.6).atan().to_degrees();
    let elbow = [stretched, -stretched]
        .iter()
        .map(|a3| deg([10.0, -60.0, *a3, 10.0, 40.0, 10.0]))
        .find(|q| configuration(&robot, q).unwrap().1.elbow_deg < 1e-6)
        .expect("one sign stretches the arm");
    let path = vec![deg([10.0, -60.0, 40.0, 10.0, 40.0, 10.0]), elbow];
    let c = check_path(&robot, &path, &Clearance::default()).unwrap();
    assert!(
        c.problems
            .iter()
            .any(|(step, why)| *step == 1 && why.contains("elbow")),
        "{:?}",
        c.problems
    );
    // The wrist centre over axis 1: the lower arm up (A2 = −90°) and the
    // forearm turned back until the wrist centre's distance from the axis,
    // |0.3 + 0.65·cos(…) …|, is least (by the model's own frame origins).
    let radial = |q: &[f64]| {
        let w = robot.frames(q).unwrap().frames[4].p;
        w.x.hypot(w.y)
    };
    let over_axis = (0..=2840)
        .map(|i| deg([0.0, -90.0, -130.0 + 0.1 * i as f64, 0.0, 40.0, 0.0]))
        .min_by(|a, b| radial(a).total_cmp(&radial(b)))
        .unwrap();
    assert!(radial(&over_axis) < 0.001, "{}", radial(&over_axis));
    let c = check_path(&robot, &[over_axis], &Clearance::default()).unwrap();
    assert!(
        c.problems
            .iter()
            .any(|(_, why)| why.contains("from axis 1")),
        "{:?}",
        c.problems
    );
    // A plan that cannot be executed exits 1 and lists the line; one that
    // is not a plan exits 2, naming the file and the line.
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("bad.toml");
    let run_plan = |text: &str| {
        std::fs::write(&plan, text).unwrap();
        let out = straightedge()
            .arg("plan")
            .arg(&plan)
            .arg("--out")
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run_plan(
        "robot = \"kr15-2\"\n[[line]]\nname = \"x2\"\naxis = \"x\"\nstart_mm = [750.0, 0.0]\nheight_mm = 300.0\nsteps = 50\nstep_mm = 10.0\n",
    );
    assert_eq!(code, Some(1));
    assert!(
        err.contains("line `x2`") && err.contains("singularity"),
        "{err}"
    );
    assert!(!dir.path().join("o").exists(), "nothing written");
    let (code, err) = run_plan("robot = \"kr15-2\"\n[[line]]\nname = \"x2\"\nwhat = 1\n");
    assert_eq!(code, Some(2));
    assert!(err.contains("bad.toml") && err.contains("line"), "{err}");
}

#[test]
fn the_head_plan_is_the_built_in_head_design_and_its_krl_raises_every_other_pair_of_frames() {
    use straightedge::design::catalogue::line_poses;
    use straightedge::design::head_design;
    let plan_file = testdata("plans/head.toml");
    let plan = load_plan(&plan_file, None).unwrap();
    let built_in = head_design();
    assert_eq!(plan.design.lines.len(), built_in.lines.len());
    for (a, b) in plan.design.lines.iter().zip(&built_in.lines) {
        // The plan's mm against the design's m.
        for k in 0..3 {
            assert!((a.start_m[k] - b.start_m[k]).abs() < 1e-12, "{}", a.name);
        }
        let mut a = a.clone();
        a.start_m = b.start_m;
        assert_eq!(&a, b);
    }
    let dir = plan_into_temp(&plan_file);
    let src = std::fs::read_to_string(dir.path().join("head.src")).unwrap();
    // Each line's LIN_RELs, summed from its start, reach its commanded
    // poses: the steps along the axis, the rises and falls, the turns.
    let mut rels = src.lines().map(str::trim).filter_map(|l| {
        l.strip_prefix("LIN_REL ")
            .and_then(|r| r.strip_suffix(" #BASE"))
    });
    for line in &plan.design.lines {
        let poses = line_poses(line);
        let mut at = poses[0].p * 1e3;
        let mut yaw_deg = 0.0;
        for (k, pose) in poses.iter().enumerate().skip(1) {
            let v = aggregate(rels.next().unwrap());
            at += nalgebra::Vector3::new(v["X"], v["Y"], v["Z"]);
            yaw_deg += v["A"];
            assert!((at - pose.p * 1e3).norm() < 1e-9, "{} step {k}", line.name);
            // Frames 2 and 3 of every four 0.2 mm up.
            let up = (pose.p.z - poses[0].p.z) * 1e3;
            let raised = (k / 2) % 2 == 1;
            assert!((up - if raised { 0.2 } else { 0.0 }).abs() < 1e-9);
            // The yaw alternates: −20° then back.
            let want = if k % 2 == 1 { -20.0 } else { 0.0 };
            assert!((yaw_deg - want).abs() < 1e-9, "{} step {k}", line.name);
        }
    }
    assert!(rels.next().is_none());
    // The comment says what the line does.
    assert!(src.contains("raised 0.200 mm"), "{src}");
}
