//! The `straightedge` command: parses the arguments ([`cli`]) and calls the
//! library; nothing is computed here.
//!
//! Exit codes: 0 success; 1 the job ran but some items failed (all others
//! are still written) or the job failed; 2 usage errors and inputs that
//! stop the job before it starts (missing folder, bad camera file).

mod cli;
mod compensate_cli;
mod robot_cli;

use std::io::IsTerminal as _;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser as _;

use cli::{
    CalibrateArgs, CameraCommand, Cli, Command, MeasureArgs, ObserveArgs, Simulate, Synth,
    SynthRulerArgs,
};
use straightedge::design::{DesignName, judge};
use straightedge::io::{create_dir_all, write_atomic};
use straightedge::report::paper::experiment_text;
use straightedge::ruler::batch::{
    BatchInputs, BatchOptions, batch_inputs, failures, magnification_problem, measure_frames,
    results_csv,
};
use straightedge::ruler::calibrate::calibrate_frames;
use straightedge::synth::campaign::{SynthOptions, synthesize};
use straightedge::synth::frame_set::write_frame_set;
use straightedge::synth::paper;

/// Set once from `--quiet`.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// Progress bars only for a person at a terminal.
fn progress() -> bool {
    !quiet() && std::io::stderr().is_terminal()
}

/// `print!` unless `--quiet`.
macro_rules! say {
    ($($t:tt)*) => {
        if !crate::quiet() {
            straightedge::io::say(&format!($($t)*));
        }
    };
}

mod run_cli;

/// An error that means "the command could not start": exit 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct UsageError(String);

/// Maps a library error that stops a job before it starts to exit 2.
fn usage(e: impl std::fmt::Display) -> anyhow::Error {
    UsageError(e.to_string()).into()
}

/// Writes `value` as pretty JSON to `path` when one was asked for.
fn write_json(path: Option<&Path>, value: &impl serde::Serialize) -> anyhow::Result<()> {
    if let Some(p) = path {
        write_atomic(p, serde_json::to_string_pretty(value)?.as_bytes())?;
    }
    Ok(())
}

/// 0 when nothing failed, 1 otherwise.
fn exit_code(failures: usize) -> ExitCode {
    ExitCode::from(u8::from(failures > 0))
}

fn simulate_paper(json: Option<&Path>) -> anyhow::Result<ExitCode> {
    let experiment = paper::run_experiment().context("the paper experiment failed")?;
    say!("{}", experiment_text(&experiment));
    write_json(json, &experiment)?;
    if let Some(path) = json {
        say!("\nwrote {}\n", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn synth_ruler(a: &SynthRulerArgs) -> anyhow::Result<ExitCode> {
    // A ruler or camera the measurement would refuse is a usage error.
    let options = a.options().map_err(usage)?;
    write_frame_set(&a.out, &options)?;
    say!(
        "wrote {} frames and truth.json to {}\n",
        a.count,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The frames of `dir`, the camera and the ruler; exit 2 when unusable.
fn inputs(
    dir: &Path,
    camera: Option<&Path>,
    ruler: Option<&Path>,
    outputs: &[Option<&Path>],
) -> anyhow::Result<BatchInputs> {
    let outputs: Vec<&Path> = outputs.iter().flatten().copied().collect();
    batch_inputs(dir, camera, ruler, &outputs).map_err(usage)
}

fn measure_dir(a: &MeasureArgs) -> anyhow::Result<ExitCode> {
    let outputs = [
        Some(a.out.as_path()),
        a.overlays.as_deref(),
        a.json.as_deref(),
    ];
    let (frames, camera, ruler) =
        inputs(&a.dir, a.camera.as_deref(), a.ruler.as_deref(), &outputs)?;
    if let Some(o) = &a.overlays {
        create_dir_all(o)?;
    }
    let options = BatchOptions {
        overlays: a.overlays.clone(),
        progress: progress(),
    };
    let batch = measure_frames(&frames, &camera, &ruler, &options);
    let results = &batch.results;
    write_atomic(&a.out, results_csv(results).as_bytes())?;
    write_json(a.json.as_deref(), results)?;
    let failed = failures(results);
    let files = [a.camera.as_deref(), a.ruler.as_deref()];
    let warning = magnification_problem(results, (&camera, &ruler), files)
        .map(|w| format!("{}: {w}", a.dir.display()));
    say!(
        "{} frames: {} measured, {} failed; wrote {}\n",
        results.len(),
        results.len() - failed.len(),
        failed.len(),
        a.out.display()
    );
    // On stderr, where `--quiet` keeps them.
    eprint!("{}", batch.problems_text(warning.as_deref()));
    let bad_magnification = warning.is_some() && !a.accept_magnification;
    Ok(exit_code(
        failed.len() + batch.overlay_errors.len() + usize::from(bad_magnification),
    ))
}

fn camera_calibrate(a: &CalibrateArgs) -> anyhow::Result<ExitCode> {
    let outputs = [Some(a.out.as_path()), a.json.as_deref()];
    let (frames, camera, ruler) =
        inputs(&a.dir, a.camera.as_deref(), a.ruler.as_deref(), &outputs)?;
    let run = calibrate_frames(&frames, &camera, &ruler)?;
    for s in &run.skipped {
        eprintln!("skipped: {}: {}", s.frame, s.error);
    }
    write_atomic(&a.out, run.camera_toml()?.as_bytes())?;
    write_json(a.json.as_deref(), &run)?;
    say!("{}wrote {}\n", run.summary_text(), a.out.display());
    Ok(exit_code(run.skipped.len()))
}

fn synth_campaign(
    out: &Path,
    options: &SynthOptions,
    name: DesignName,
) -> anyhow::Result<ExitCode> {
    let d = name.design();
    let t0 = std::time::Instant::now();
    let truth = synthesize(out, &d, options)?;
    say!(
        "wrote campaign `{}` to {}: {} lines, {} steps (largest defocus {:.0} µm) in {:.2} s\n",
        d.name,
        out.display(),
        d.lines.len(),
        truth.steps.len(),
        truth.max_defocus_um,
        t0.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn observe(a: &ObserveArgs) -> anyhow::Result<ExitCode> {
    let (head, cell, trends) = straightedge::pipeline::parse_free(&a.free).map_err(usage)?;
    straightedge::pipeline::check_hold(a.hold_robot, &head).map_err(usage)?;
    let options = judge::ObserveOptions {
        graduation_sigma_um: a.graduation_um,
        rows: a.rows,
        free_trends: straightedge::pipeline::free_trends(a.fixed_trends, cell).map_err(usage)?,
        trends,
        laser_sigma_um: Vec::new(),
        head,
        hold_robot: a.hold_robot,
        axis_rad: [0.0; 2],
    };
    let report = match (&a.manifest, &a.plan) {
        (Some(m), _) => judge::from_manifest(m, &options).map_err(usage)?,
        (None, Some(p)) => robot_cli::observe_plan(p, a.robot.as_deref(), &options, usage)?,
        (None, None) => judge::from_design(&a.design.design(), &options).map_err(|e| match e {
            judge::ObserveError::Free(_) => usage(e),
            e => e.into(),
        })?,
    };
    say!("{}", judge::report_text(&report));
    write_json(a.json.as_deref(), &report)?;
    Ok(ExitCode::SUCCESS)
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    match cli.command {
        Command::Demo(a) => run_cli::demo(&a),
        Command::Run(a) => run_cli::run_campaign(&a),
        Command::Validate(a) => run_cli::validate(&a),
        Command::Observe(a) => observe(&a),
        Command::Simulate {
            what: Simulate::Paper { json },
        } => simulate_paper(json.as_deref()),
        Command::Synth {
            what: Synth::Campaign(a),
        } => synth_campaign(&a.out, &a.options(), a.design),
        Command::Synth {
            what: Synth::Ruler(a),
        } => synth_ruler(&a),
        Command::Measure(a) => measure_dir(&a),
        Command::Camera {
            what: CameraCommand::Calibrate(a),
        } => camera_calibrate(&a),
        Command::Robot { what } => robot_cli::run(&what, |e| UsageError(e).into()),
        Command::Plan(a) => robot_cli::plan(&a, |e| UsageError(e).into()),
        Command::Compensate(a) => compensate_cli::run(&a, |e| UsageError(e).into()),
    }
}

fn main() -> ExitCode {
    // A defect's panic is one line, never a backtrace (`panics`).
    std::panic::set_hook(Box::new(straightedge::panics::report));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", straightedge::io::one_line(e.as_ref()));
            if e.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
