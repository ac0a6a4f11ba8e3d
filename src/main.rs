//! The `straightedge` command: a thin layer over the library.
//!
//! Exit codes: 0 success; 1 the job ran but some items failed (all others
//! are still written) or the job failed; 2 usage errors and inputs that
//! stop the job before it starts (missing folder, bad camera file).

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

use straightedge::io::write_atomic;
use straightedge::optics::{Camera, RulerSpec};
use straightedge::pipeline;
use straightedge::report::paper::experiment_text;
use straightedge::ruler::batch::{BatchOptions, Outcome, list_frames, measure_frames, results_csv};
use straightedge::synth::campaign as campaign_synth;
use straightedge::synth::paper;
use straightedge::synth::ruler::{SceneRanges, random_scene, render};

/// Kinematic calibration of six-axis robots from a ruled straight edge.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    /// Print nothing but errors (results are still written; the exit code
    /// still tells how it went).
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// Set once from `--quiet`.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// `print!` unless `--quiet`.
macro_rules! say {
    ($($t:tt)*) => {
        if !quiet() {
            print!($($t)*);
        }
    };
}

/// `println!` unless `--quiet`.
macro_rules! sayln {
    ($($t:tt)*) => {
        if !quiet() {
            println!($($t)*);
        }
    };
}

#[derive(Subcommand)]
enum Command {
    /// The whole job on an embedded default: synthesise the paper's
    /// campaign (315 frames), measure it, identify, print the summary.
    #[command(
        after_help = "Examples:\n  straightedge demo\n  straightedge demo --out /tmp/demo --design paper"
    )]
    Demo {
        /// Output folder (campaign and results).
        #[arg(long, value_name = "DIR", default_value = "straightedge-demo")]
        out: PathBuf,
        /// Built-in design: paper (default), short, rich.
        #[arg(long, default_value = "paper")]
        design: String,
        /// Also write the summary as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Run a campaign: measure the frames, fuse the steps, identify.
    #[command(
        after_help = "Example:\n  straightedge run campaign/manifest.toml --out results/\n\n\
        Writes frames.csv, steps.csv, identified.json, calibrated_robot.toml into\n\
        DIR. Exit status: 0 all frames measured, 1 some frames failed (the rest\n\
        still used), 2 a manifest or file that cannot be used."
    )]
    Run {
        /// The campaign manifest (TOML).
        manifest: PathBuf,
        /// Output folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Write the overlays into DIR/overlays.
        #[arg(long)]
        overlays: bool,
        /// Leave each line's drift across the ruler (its yaw on the plate)
        /// and in z (the flat's slope) free, as well as its offsets.
        #[arg(long)]
        free_trends: bool,
        /// Also write the summary as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Identifiability of a campaign design before measuring (no frames).
    #[command(
        after_help = "Examples:\n  straightedge observe --design paper\n  straightedge observe --design paper --rows along\n  straightedge observe --design rich --graduation-um 5.8\n  straightedge observe --manifest campaign/manifest.toml"
    )]
    Observe {
        /// Built-in design: paper, rich, short.
        #[arg(long, default_value = "paper")]
        design: String,
        /// Take the poses from a campaign's controller logs instead.
        #[arg(long, value_name = "FILE")]
        manifest: Option<PathBuf>,
        /// 1σ of the ruler's graduation positions (µm): 0 for a ruler read
        /// with its calibration certificate; DIN 865 allows ±10 µm.
        #[arg(long, default_value_t = 0.0, value_name = "UM")]
        graduation_um: f64,
        /// Which measurements count: all (x, y from the frames, z from the
        /// lasers, as `run` uses them), camera (no lasers), along (only
        /// the move along each ruler).
        #[arg(long, default_value = "all", value_parser = ["all", "camera", "along"])]
        rows: String,
        /// Judge with each line's drift across the ruler and in z free, as
        /// `run --free-trends`.
        #[arg(long)]
        free_trends: bool,
        /// Also write the report as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Simulated experiments.
    Simulate {
        #[command(subcommand)]
        what: Simulate,
    },
    /// Synthetic data with their truth.
    Synth {
        #[command(subcommand)]
        what: Synth,
    },
    /// Measure every frame of a folder: centre mark ∩ ruler edge, in µm.
    #[command(
        after_help = "Example:\n  straightedge measure frames/ --out results.csv --overlays overlays/\n\n\
        Exit status: 0 all frames measured, 1 some failed (the others are still\n\
        written), 2 usage error or unreadable folder/camera/ruler file."
    )]
    Measure {
        /// Folder of PNG/TIFF/PGM/BMP frames (8-bit grey).
        dir: PathBuf,
        /// CSV of the results, one row per frame.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Also write everything as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Write a debug overlay PNG per frame into this folder.
        #[arg(long, value_name = "DIR")]
        overlays: Option<PathBuf>,
        /// Camera file (TOML); default: Pulnix TM-6CN behind a 2× lens.
        #[arg(long, value_name = "FILE")]
        camera: Option<PathBuf>,
        /// Ruler file (TOML); default: 1 mm pitch, 0.1 mm marks.
        #[arg(long, value_name = "FILE")]
        ruler: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum Simulate {
    /// The paper's experiment (Section 8, Tables 1–3), and what lies beyond.
    #[command(after_help = "Example:\n  straightedge simulate paper --json paper.json")]
    Paper {
        /// Also write the full result as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum Synth {
    /// A synthetic campaign: frames, lasers, controller logs, manifest,
    /// truth.json, for a KR-15/2 with the paper's assigned DH errors.
    #[command(
        after_help = "Example:\n  straightedge synth campaign --out campaign/ --seed 1 --design paper"
    )]
    Campaign {
        /// Output folder (created).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Seed of every random number.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Built-in design: paper, rich, short.
        #[arg(long, default_value = "paper")]
        design: String,
    },
    /// Synthetic ruler frames (PNG) and their truth (truth.json).
    #[command(
        after_help = "Example:\n  straightedge synth ruler --out frames/ --count 20 --seed 1 --blur-px 0.8,1.5"
    )]
    Ruler {
        /// Output folder (created).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Number of frames.
        #[arg(long, default_value_t = 10)]
        count: usize,
        /// Seed of the random scene parameters and noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Blur range MIN,MAX (px): Gaussian σ, or disk radius with --psf disk.
        #[arg(long, value_name = "MIN,MAX", default_value = "0.8,1.5")]
        blur_px: String,
        /// Contrast range MIN,MAX (DN), ruler minus background.
        #[arg(long, value_name = "MIN,MAX", default_value = "80,160")]
        contrast: String,
        /// Edge angle range MIN,MAX (deg).
        #[arg(long, value_name = "MIN,MAX", default_value = "0,360")]
        angle: String,
        /// Point-spread function: gaussian or disk (defocus).
        #[arg(long, default_value = "gaussian")]
        psf: String,
        /// Read noise (DN).
        #[arg(long, default_value_t = 2.0)]
        read_noise: f64,
        /// Electrons per DN for shot noise (0: none).
        #[arg(long, default_value_t = 20.0)]
        electrons_per_dn: f64,
        /// Illumination gradient (relative change per mm).
        #[arg(long, default_value_t = 0.03)]
        gradient: f64,
        /// Graduation pitch (mm).
        #[arg(long, default_value_t = 1.0)]
        pitch_mm: f64,
        /// Mark width (mm).
        #[arg(long, default_value_t = 0.10)]
        mark_width_mm: f64,
    },
}

/// An error that means "the command could not start": exit 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct UsageError(String);

fn range(s: &str, what: &str) -> anyhow::Result<[f64; 2]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let num = |t: &str| -> anyhow::Result<f64> {
        let v: f64 = t
            .parse()
            .map_err(|_| UsageError(format!("--{what}: `{t}` is not a number")))?;
        if !v.is_finite() {
            return Err(UsageError(format!("--{what}: `{t}` is not finite")).into());
        }
        Ok(v)
    };
    match parts.as_slice() {
        [a] => Ok([num(a)?, num(a)?]),
        [a, b] => Ok([num(a)?, num(b)?]),
        _ => Err(UsageError(format!("--{what}: expected MIN,MAX, got `{s}`")).into()),
    }
}

fn simulate_paper(json: Option<PathBuf>) -> anyhow::Result<ExitCode> {
    let experiment = paper::run_experiment().context("the paper experiment failed")?;
    say!("{}", experiment_text(&experiment));
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&experiment)?;
        write_atomic(&path, text.as_bytes())?;
        sayln!("\nwrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn synth_ruler(
    out: &Path,
    count: usize,
    seed: u64,
    ranges: SceneRanges,
    ruler: RulerSpec,
) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let camera = Camera::default();
    let mut truths = Vec::with_capacity(count);
    use rayon::prelude::*;
    let frames: Vec<anyhow::Result<serde_json::Value>> = (0..count)
        .into_par_iter()
        .map(|k| {
            let scene = random_scene(
                &camera,
                &ranges,
                seed.wrapping_mul(1_000_003).wrapping_add(k as u64),
            );
            let (img, truth) = render(&camera, &ruler, &scene)?;
            let name = format!("frame_{k:05}.png");
            let mut bytes = Vec::new();
            img.write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )?;
            write_atomic(&out.join(&name), &bytes)?;
            let mut v = serde_json::to_value(&truth)?;
            v["frame"] = serde_json::Value::String(name);
            Ok(v)
        })
        .collect();
    for f in frames {
        truths.push(f?);
    }
    let doc = serde_json::json!({ "camera": camera, "ruler": ruler, "frames": truths });
    write_atomic(
        &out.join("truth.json"),
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    sayln!("wrote {count} frames and truth.json to {}", out.display());
    Ok(ExitCode::SUCCESS)
}

fn measure_dir(
    dir: &Path,
    out: &Path,
    json: Option<&Path>,
    overlays: Option<&Path>,
    camera: Option<&Path>,
    ruler: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let camera = match camera {
        Some(p) => Camera::load(p).map_err(|e| UsageError(e.to_string()))?,
        None => Camera::default(),
    };
    let ruler = match ruler {
        Some(p) => RulerSpec::load(p).map_err(|e| UsageError(e.to_string()))?,
        None => RulerSpec::default(),
    };
    let frames = list_frames(dir).map_err(|e| UsageError(e.to_string()))?;
    if frames.is_empty() {
        return Err(UsageError(format!("{}: no PNG/TIFF/PGM/BMP frames", dir.display())).into());
    }
    if let Some(o) = overlays {
        std::fs::create_dir_all(o).with_context(|| format!("cannot create {}", o.display()))?;
    }
    let options = BatchOptions {
        overlays: overlays.map(Path::to_path_buf),
        progress: !quiet() && std::io::stderr().is_terminal(),
    };
    let results = measure_frames(&frames, &camera, &ruler, &options)?;
    write_atomic(out, results_csv(&results).as_bytes())?;
    if let Some(j) = json {
        write_atomic(j, serde_json::to_string_pretty(&results)?.as_bytes())?;
    }
    let failed: Vec<_> = results
        .iter()
        .filter_map(|r| match &r.outcome {
            Outcome::Failed { error } => Some((r.frame.as_str(), error)),
            Outcome::Ok { .. } => None,
        })
        .collect();
    sayln!(
        "{} frames: {} measured, {} failed; wrote {}",
        results.len(),
        results.len() - failed.len(),
        failed.len(),
        out.display()
    );
    for (frame, error) in &failed {
        eprintln!("failed: {frame}: {error}");
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn design(name: &str) -> anyhow::Result<straightedge::design::Design> {
    straightedge::design::design_by_name(name).ok_or_else(|| {
        UsageError(format!(
            "--design: `{name}` (expected one of {})",
            straightedge::design::DESIGNS.join(", ")
        ))
        .into()
    })
}

fn synth_campaign(out: &Path, seed: u64, name: &str) -> anyhow::Result<()> {
    let d = design(name)?;
    let t0 = std::time::Instant::now();
    let options = campaign_synth::SynthOptions {
        seed,
        ..Default::default()
    };
    let truth = campaign_synth::synthesize(out, &d, &options)?;
    sayln!(
        "wrote campaign `{}` to {}: {} lines, {} steps (largest defocus {:.0} µm) in {:.2} s",
        d.name,
        out.display(),
        d.lines.len(),
        truth.steps.len(),
        truth.max_defocus_um,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run_campaign(
    manifest: &Path,
    out: &Path,
    (overlays, free_trends): (bool, bool),
    json: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let c = straightedge::campaign::load(manifest).map_err(|e| UsageError(e.to_string()))?;
    let options = pipeline::RunOptions {
        overlays,
        free_trends,
        progress: !quiet() && std::io::stderr().is_terminal(),
        ..Default::default()
    };
    let result = pipeline::run(&c, out, &options)?;
    let (report, report_s) = (&result.report, result.summary.times.report_s);
    say!("{}", pipeline::summary_text(&result.summary));
    sayln!(
        "wrote frames.csv, steps.csv, identified.json, calibrated_robot.toml and {} (with its plots, {report_s:.2} s) to {}",
        report.strip_prefix(out).unwrap_or(report).display(),
        out.display()
    );
    if let Some(j) = json {
        write_atomic(j, serde_json::to_string_pretty(&result.summary)?.as_bytes())?;
    }
    Ok(if result.summary.frames_failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn demo(out: &Path, name: &str, json: Option<&Path>) -> anyhow::Result<ExitCode> {
    let campaign_dir = out.join("campaign");
    synth_campaign(&campaign_dir, 1, name)?;
    run_campaign(
        &campaign_dir.join("manifest.toml"),
        &out.join("results"),
        (false, false),
        json,
    )
}

fn observe(
    name: &str,
    manifest: Option<&Path>,
    (graduation_um, rows, free_trends): (f64, &str, bool),
    json: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    if !(graduation_um.is_finite() && graduation_um >= 0.0) {
        return Err(UsageError(format!("--graduation-um: {graduation_um} must be ≥ 0")).into());
    }
    let options = straightedge::design::judge::ObserveOptions {
        graduation_sigma_um: graduation_um,
        rows: rows.parse().map_err(UsageError)?,
        free_trends,
    };
    let report = match manifest {
        Some(m) => straightedge::design::judge::from_manifest(m, &options)
            .map_err(|e| UsageError(e.to_string()))?,
        None => straightedge::design::judge::from_design(&design(name)?, &options)?,
    };
    say!("{}", straightedge::design::judge::report_text(&report));
    if let Some(j) = json {
        write_atomic(j, serde_json::to_string_pretty(&report)?.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    match cli.command {
        Command::Demo { out, design, json } => demo(&out, &design, json.as_deref()),
        Command::Run {
            manifest,
            out,
            overlays,
            free_trends,
            json,
        } => run_campaign(&manifest, &out, (overlays, free_trends), json.as_deref()),
        Command::Observe {
            design,
            manifest,
            graduation_um,
            rows,
            free_trends,
            json,
        } => observe(
            &design,
            manifest.as_deref(),
            (graduation_um, &rows, free_trends),
            json.as_deref(),
        ),
        Command::Synth {
            what: Synth::Campaign { out, seed, design },
        } => synth_campaign(&out, seed, &design).map(|_| ExitCode::SUCCESS),
        Command::Simulate {
            what: Simulate::Paper { json },
        } => simulate_paper(json),
        Command::Synth {
            what:
                Synth::Ruler {
                    out,
                    count,
                    seed,
                    blur_px,
                    contrast,
                    angle,
                    psf,
                    read_noise,
                    electrons_per_dn,
                    gradient,
                    pitch_mm,
                    mark_width_mm,
                },
        } => {
            let disk = match psf.as_str() {
                "gaussian" => false,
                "disk" => true,
                other => {
                    return Err(UsageError(format!(
                        "--psf: `{other}` (expected gaussian or disk)"
                    ))
                    .into());
                }
            };
            let ranges = SceneRanges {
                blur_px: range(&blur_px, "blur-px")?,
                contrast_dn: range(&contrast, "contrast")?,
                angle_deg: range(&angle, "angle")?,
                read_noise_dn: read_noise,
                electrons_per_dn,
                gradient_per_mm: gradient,
                disk,
                ..SceneRanges::default()
            };
            let ruler = RulerSpec {
                pitch_mm,
                mark_width_mm,
                ..RulerSpec::default()
            };
            synth_ruler(&out, count, seed, ranges, ruler)
        }
        Command::Measure {
            dir,
            out,
            json,
            overlays,
            camera,
            ruler,
        } => measure_dir(
            &dir,
            &out,
            json.as_deref(),
            overlays.as_deref(),
            camera.as_deref(),
            ruler.as_deref(),
        ),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
