//! `run` and `demo`: a campaign through the pipeline, its summary, its
//! gates' verdict and the exit status.

use std::process::ExitCode;

use straightedge::io::folder::{FolderError, check_not_inside, check_outputs};
use straightedge::pipeline;
use straightedge::pipeline::gates::GateOptions;

use crate::cli::{DemoArgs, GateArgs, RunArgs, ValidateArgs};
use crate::{exit_code, progress, synth_campaign, usage, write_json};

pub(crate) fn run_campaign(a: &RunArgs) -> anyhow::Result<ExitCode> {
    let (head, cell, trends) = pipeline::parse_free(&a.free).map_err(usage)?;
    pipeline::check_hold(a.hold_robot, &head).map_err(usage)?;
    let c = straightedge::campaign::load(&a.manifest).map_err(usage)?;
    if let Some(j) = &a.json {
        check_outputs(&[j], &c.inputs())
            .and_then(|()| check_not_inside(j, &a.out))
            .map_err(usage)?;
    }
    let options = pipeline::RunOptions {
        overlays: a.overlays,
        free_trends: pipeline::free_trends(a.fixed_trends, cell).map_err(usage)?,
        trends,
        head,
        hold_robot: a.hold_robot,
        progress: progress(),
        gates: gate_options(&a.gates),
        force: a.gates.force,
        max_iterations: a.max_iterations,
        ..Default::default()
    };
    // The folder is the run's: a folder in use, holding other files or the
    // inputs is a usage error (exit 2).
    let result = pipeline::run(&c, &a.out, &options).map_err(|e| match e {
        pipeline::RunError::Folder(f) if !matches!(f, FolderError::Commit { .. }) => usage(f),
        e @ pipeline::RunError::Free { .. } => usage(e),
        e => e.into(),
    })?;
    let (report, report_s) = (&result.report, result.summary.times.report_s);
    let s = &result.summary;
    say!("{}", pipeline::summary_text(s));
    let calibrated = match (&s.calibrated_file, s.verdict.passed) {
        (Some(f), _) if a.hold_robot => format!("{f} (the head; the robot held at its model), "),
        (None, _) if a.hold_robot => format!(
            "NOT {} (a gate failed; --force writes {}), ",
            pipeline::HEAD_FILE,
            pipeline::HEAD_UNVERIFIED_FILE
        ),
        (Some(f), true) => {
            format!("{f} (and its exports calibrated_dh.csv, calibrated_robot.urdf), ")
        }
        (Some(f), false) => format!("{f}, "),
        (None, _) => format!(
            "NOT {} (a gate failed; --force writes {}), ",
            pipeline::CALIBRATED_FILE,
            pipeline::UNVERIFIED_FILE
        ),
    };
    say!(
        "wrote frames.csv, steps.csv, identified.json, {calibrated}and {} (with its plots, {report_s:.2} s) to {}\n",
        report.strip_prefix(&a.out).unwrap_or(report).display(),
        a.out.display()
    );
    write_json(a.json.as_deref(), s)?;
    // Failures and warnings on stderr as well, where `--quiet` keeps them.
    eprint!("{}", pipeline::problems_text(s));
    let bad_magnification = s.magnification_warning.is_some() && !a.accept_magnification;
    Ok(exit_code(
        s.frames_failed.len() + usize::from(bad_magnification) + usize::from(!s.verdict.passed),
    ))
}

/// The gates' settings from the command line.
pub(crate) fn gate_options(a: &GateArgs) -> pipeline::gates::GateOptions {
    pipeline::gates::GateOptions {
        min_rank: a.min_rank,
        min_kept_fraction: a.min_kept / 100.0,
    }
}

pub(crate) fn demo(a: &DemoArgs) -> anyhow::Result<ExitCode> {
    let campaign_dir = a.out.join("campaign");
    let options = straightedge::synth::campaign::SynthOptions {
        seed: 1,
        ..Default::default()
    };
    synth_campaign(&campaign_dir, &options, a.design)?;
    run_campaign(&RunArgs {
        manifest: campaign_dir.join("manifest.toml"),
        out: a.out.join("results"),
        overlays: false,
        fixed_trends: false,
        free_trends: false,
        free: Vec::new(),
        hold_robot: false,
        json: a.json.clone(),
        accept_magnification: false,
        max_iterations: pipeline::MAX_ITERATIONS,
        gates: GateArgs {
            min_kept: 100.0 * pipeline::gates::MIN_KEPT_FRACTION,
            ..Default::default()
        },
    })
}

/// `validate`: a calibration predicted against a campaign's measurements.
pub(crate) fn validate(a: &ValidateArgs) -> anyhow::Result<ExitCode> {
    let c = straightedge::campaign::load(&a.manifest).map_err(usage)?;
    let calibrated = straightedge::robot::tools::load_any(&a.calibrated)
        .map_err(|e| usage(format!("{}: {e}", a.calibrated)))?;
    if let Some(j) = &a.json {
        check_outputs(&[j], &c.inputs())
            .and_then(|()| check_not_inside(j, &a.out))
            .map_err(usage)?;
    }
    let options = pipeline::RunOptions {
        progress: progress(),
        free_trends: !a.fixed_trends,
        gates: GateOptions {
            min_rank: None,
            min_kept_fraction: a.min_kept / 100.0,
        },
        ..Default::default()
    };
    use pipeline::validate::ValidateError;
    let v =
        pipeline::validate::validate(&c, &calibrated, &a.lines, &a.out, &options).map_err(|e| {
            match e {
                ValidateError::Run(pipeline::RunError::Folder(f))
                    if !matches!(f, FolderError::Commit { .. }) =>
                {
                    usage(f)
                }
                e @ (ValidateError::NoSuchLine { .. } | ValidateError::Robot(_)) => usage(e),
                e => e.into(),
            }
        })?;
    say!("{}", pipeline::validate::validation_text(&v));
    say!(
        "wrote validation.json, frames.csv, steps.csv and report/validation.html to {}\n",
        a.out.display()
    );
    write_json(a.json.as_deref(), &v)?;
    for line in v.verdict.failed_lines() {
        eprintln!("gate failed: {}: {line}", v.manifest);
    }
    Ok(exit_code(usize::from(!v.verdict.passed)))
}
