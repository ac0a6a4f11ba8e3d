//! The `robot` and `plan` subcommands of the binary: argument handling
//! around `straightedge::robot::tools`, `urdf`, `axes` and
//! `straightedge::design::plan`, `krl`.

use std::process::ExitCode;

use anyhow::Context as _;

use crate::cli::{PlanArgs, RobotCommand};
use straightedge::design::judge::{ObserveOptions, from_plan, refusal_text, report_text};
use straightedge::design::krl;
use straightedge::design::plan::{load_plan, manifest_skeleton, solve_plan};
use straightedge::io::write_atomic;
use straightedge::robot::config::ConfigSpec;
use straightedge::robot::tools::{fk, ik, load_any, parse_list, pose_from_xyzabc, xyzabc};
use straightedge::robot::{axes, file, urdf};

/// Runs one `robot` subcommand; bad arguments and unusable robots are
/// usage errors (exit 2).
pub fn run(what: &RobotCommand, usage: fn(String) -> anyhow::Error) -> anyhow::Result<ExitCode> {
    let load = |r: &str| load_any(r).map_err(|e| usage(e.to_string()));
    match what {
        RobotCommand::Import {
            file: path,
            out,
            base,
            tip,
        } => {
            let chain = urdf::load_chain(path, base.as_deref(), tip.as_deref())
                .map_err(|e| usage(e.to_string()))?;
            let robot = axes::robot_from_chain(&chain).map_err(|e| usage(e.to_string()))?;
            let header = format!(
                "# Converted from {} (chain {} → {}); joint values are the URDF's.\n",
                path.display(),
                chain.base_link,
                chain.tip_link
            );
            write_atomic(out, (header + &file::robot_to_toml(&robot)).as_bytes())?;
            let forms: Vec<&str> = robot.joints.iter().map(|j| j.form.name()).collect();
            println!(
                "wrote {}: {} joints ({})",
                out.display(),
                robot.dof(),
                forms.join(", ")
            );
        }
        RobotCommand::Export { robot, out } => {
            let r = load(robot)?;
            let text = urdf::robot_to_urdf(&r).map_err(|e| usage(e.to_string()))?;
            write_atomic(out, text.as_bytes())?;
            println!("wrote {}", out.display());
        }
        RobotCommand::Fk { robot, axes, json } => {
            let r = load(robot)?;
            let a = parse_list(axes, r.dof(), "--axes").map_err(usage)?;
            let report = fk(&r, &a).map_err(|e| usage(e.to_string()))?;
            if *json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                let [x, y, z, aa, b, c] = report.xyzabc;
                println!("flange X {x:.3} Y {y:.3} Z {z:.3} mm, A {aa:.4} B {b:.4} C {c:.4} deg");
                if let (Some(cfg), Some(m)) = (report.config, report.margins) {
                    println!("configuration {cfg}");
                    println!(
                        "margins: wrist {:.2}°, elbow {:.2}°, wrist centre {:.1} mm from axis 1{}",
                        m.wrist_deg,
                        m.elbow_deg,
                        m.shoulder_mm,
                        m.limit
                            .map(|(i, d)| format!(", A{i} {d:.2}° from its limit"))
                            .unwrap_or_default()
                    );
                }
                for i in &report.out_of_range {
                    println!("A{i} is outside its range");
                }
            }
        }
        RobotCommand::Ik {
            robot,
            pose,
            config,
            json,
        } => {
            let r = load(robot)?;
            let v = parse_list(pose, 6, "--pose").map_err(usage)?;
            let spec = config
                .as_deref()
                .map(ConfigSpec::parse)
                .transpose()
                .map_err(usage)?;
            let target = pose_from_xyzabc(&[v[0], v[1], v[2], v[3], v[4], v[5]]);
            let q = ik(&r, &target, spec).context("robot ik")?;
            let deg: Vec<f64> = q.iter().map(|a| a.to_degrees()).collect();
            let report = fk(&r, &deg)?;
            if *json {
                let out = serde_json::json!({
                    "axes": deg,
                    "config": report.config,
                    "margins": report.margins,
                    "xyzabc": xyzabc(&r.flange(&q)?),
                });
                println!("{}", serde_json::to_string_pretty(&out)?);
            } else {
                let list: Vec<String> = deg.iter().map(|a| format!("{a:.6}")).collect();
                println!("axes {}", list.join(", "));
                if let Some(cfg) = report.config {
                    println!("configuration {cfg}");
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `plan`: solve and check, judge, write the program and the manifest.
pub fn plan(a: &PlanArgs, usage: fn(String) -> anyhow::Error) -> anyhow::Result<ExitCode> {
    let plan = load_plan(&a.plan, a.robot.as_deref()).map_err(|e| usage(e.to_string()))?;
    let joints = match solve_plan(&plan) {
        Ok(j) => j,
        Err(refused) => {
            eprintln!("{}", refusal_text(&plan, &refused));
            eprintln!(
                "error: {} of {} lines cannot be executed; nothing written",
                refused.len(),
                plan.design.lines.len()
            );
            return Ok(ExitCode::FAILURE);
        }
    };
    let report = from_plan(&plan, &ObserveOptions::default())?;
    let text = report_text(&report);
    let starts: Vec<Vec<f64>> = joints.iter().map(|l| l[0].clone()).collect();
    let (src, dat) = krl::program(&plan, &starts);
    let name = krl::program_name(&plan).to_ascii_lowercase();
    straightedge::io::create_dir_all(&a.out)?;
    // A robot that is not built in goes with the campaign, as planned.
    let mut for_manifest = plan.clone();
    let robot_file = straightedge::robot::preset::by_name(&plan.robot_ref).is_none();
    if robot_file {
        for_manifest.robot_ref = "robot.toml".into();
        write_atomic(
            &a.out.join("robot.toml"),
            file::robot_to_toml(&plan.robot).as_bytes(),
        )?;
    }
    let manifest = manifest_skeleton(&for_manifest).map_err(anyhow::Error::msg)?;
    for (file, body) in [
        (format!("{name}.src"), src),
        (format!("{name}.dat"), dat),
        ("manifest.toml".to_string(), manifest),
        ("plan.txt".to_string(), text.clone()),
    ] {
        // (robot.toml, when written, is already in place.)
        write_atomic(&a.out.join(&file), body.as_bytes())?;
    }
    print!("{text}");
    println!(
        "wrote {name}.src, {name}.dat, manifest.toml and plan.txt to {}",
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `observe --plan`: a plan that cannot be read is a usage error, a line
/// that cannot be executed fails the job.
pub fn observe_plan(
    path: &std::path::Path,
    robot: Option<&str>,
    options: &ObserveOptions,
    usage: fn(String) -> anyhow::Error,
) -> anyhow::Result<straightedge::design::ObserveReport> {
    let plan = load_plan(path, robot).map_err(|e| usage(e.to_string()))?;
    from_plan(&plan, options).map_err(|e| match e {
        straightedge::design::ObserveError::Free(_) => usage(e.to_string()),
        e => e.into(),
    })
}
