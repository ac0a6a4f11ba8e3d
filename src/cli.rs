//! The command line's arguments (clap derive): part of the `straightedge`
//! binary, not of the library. Every subcommand's help ends with an
//! example.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use straightedge::design::{DesignName, Rows};
use straightedge::optics::{Camera, Distortion, RulerSpec, check_setup};
use straightedge::synth::campaign::SynthOptions;
use straightedge::synth::frame_set::FrameSetOptions;
use straightedge::synth::head::{HeadErrors, MAX_ANGLE_ERROR_MRAD, MAX_LENGTH_ERROR_UM};
use straightedge::synth::ruler::PsfKind;
use straightedge::synth::ruler::SceneRanges;

/// Kinematic calibration of six-axis robots from a ruled straight edge.
#[derive(Parser)]
#[command(version, about, long_about = None)]
pub struct Cli {
    /// Print nothing but errors (results are still written; the exit code
    /// still tells how it went).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// The whole job on an embedded default: synthesise the paper's
    /// campaign (315 frames), measure it, identify, print the summary.
    #[command(
        after_help = "Examples:\n  straightedge demo\n  straightedge demo --out /tmp/demo --design paper"
    )]
    Demo(DemoArgs),
    /// Run a campaign: measure the frames, fuse the steps, identify.
    #[command(
        after_help = "Example:\n  straightedge run campaign/manifest.toml --out results/\n\n\
        Writes frames.csv, steps.csv, identified.json and the report into DIR,\n\
        and calibrated_robot.toml only when the run passes its quality gates\n\
        (controller log, convergence, steps kept, camera rows, rank, χ², errors\n\
        after); --force writes calibrated_robot.UNVERIFIED.toml instead. DIR\n\
        belongs to the run: it is locked, and replaced as a whole at the end,\n\
        so it must be new, empty or an earlier run's. Exit status: 0 all frames\n\
        measured and every gate passed, 1 a gate failed, some frames failed (the\n\
        rest still used) or the magnification disagrees with the camera's, 2 a\n\
        manifest, file or DIR that cannot be used."
    )]
    Run(RunArgs),
    /// Check a calibration on a campaign (or lines held out of the
    /// identification): ISO 9283 distance accuracy and repeatability,
    /// nominal against calibrated.
    #[command(
        after_help = "Examples:\n  straightedge validate results/calibrated_robot.toml campaign/manifest.toml --out validation/\n  straightedge validate results/calibrated_robot.toml campaign/manifest.toml --lines x2 --out v/\n\n\
        Measures the campaign's frames, fuses them with the manifest's (nominal)\n\
        robot — the controller's model, so the views are checked as commanded —\n\
        and predicts every step with the nominal and the calibrated model.\n\
        Writes validation.json, frames.csv, steps.csv and report/validation.html\n\
        into DIR. Exit status: 0 every gate passed, 1 a gate failed, 2 a file or\n\
        DIR that cannot be used."
    )]
    Validate(ValidateArgs),
    /// Identifiability of a campaign design before measuring (no frames).
    #[command(
        after_help = "Examples:\n  straightedge observe --design paper\n  straightedge observe --design paper --rows along\n  straightedge observe --design rich --graduation-um 5.8\n  straightedge observe --manifest campaign/manifest.toml"
    )]
    Observe(ObserveArgs),
    /// Simulated experiments.
    Simulate {
        /// Which experiment.
        #[command(subcommand)]
        what: Simulate,
    },
    /// Synthetic data with their truth.
    Synth {
        /// What to synthesise.
        #[command(subcommand)]
        what: Synth,
    },
    /// Measure every frame of a folder: centre mark ∩ ruler edge, in µm.
    #[command(
        after_help = "Example:\n  straightedge measure frames/ --out results.csv --overlays overlays/\n\n\
        Exit status: 0 all frames measured, 1 some failed (the others are still\n\
        written), 2 usage error or unreadable folder/camera/ruler file."
    )]
    Measure(MeasureArgs),
    /// The camera: its lens calibrated from ruler frames.
    Camera {
        /// What to do.
        #[command(subcommand)]
        what: CameraCommand,
    },
    /// Plan a campaign for the user's own cell: solve and check every pose,
    /// judge what it identifies, write a KUKA program and a manifest.
    #[command(
        after_help = "Example:\n  straightedge plan my-cell.toml --out program/\n\n\
        Writes <name>.src and <name>.dat (KRL: PTP to each line's start, LIN_REL\n\
        steps, a camera trigger, a wait and a log row of $AXIS_ACT and $POS_ACT per\n\
        frame), manifest.toml (the campaign `run` will read) and plan.txt (what\n\
        observe says). Exit status: 0 planned, 1 a line cannot be executed (every\n\
        such line listed with its step and reason; nothing written), 2 a plan that\n\
        cannot be read. The format is in docs/FORMATS.md."
    )]
    Plan(PlanArgs),
    /// Apply a calibration: corrected targets for a controller that moves
    /// with its nominal model (CSV of poses or axis values, or a KRL pair).
    #[command(
        after_help = "Examples:\n  straightedge compensate results/calibrated_robot.toml --nominal kr15-2 --targets targets.csv --out corrected.csv\n  straightedge compensate results/calibrated_robot.toml --nominal robot.toml --targets prog/weld.src --out corrected/weld.src\n\n\
        For each target T: the axis values q at which the calibrated robot reaches\n\
        T in T's configuration (Status and Turn), written as the nominal pose of q\n\
        (or, for axis targets, as q). Exit status: 0 every target corrected, 1 some\n\
        refused (each listed on stderr with its line and reason; the others\n\
        written), 2 robots, targets or an output that cannot be used. The formats\n\
        are in docs/FORMATS.md, the rules in docs/APPLYING.md."
    )]
    Compensate(crate::compensate_cli::CompensateArgs),
    /// Robot models: URDF in and out, forward and inverse kinematics in the
    /// controller's axis values.
    Robot {
        /// What to do.
        #[command(subcommand)]
        what: RobotCommand,
    },
}

/// `plan`.
#[derive(Args)]
pub struct PlanArgs {
    /// The plan (TOML).
    pub plan: PathBuf,
    /// Folder for the program, the manifest and the report.
    #[arg(long)]
    pub out: PathBuf,
    /// The robot (built-in name, robot file or URDF) instead of the plan's.
    #[arg(long)]
    pub robot: Option<String>,
}

/// `robot …`. ROBOT is a built-in name (kr15-2, kr15-2-table1), a robot
/// file (.toml) or a URDF (.urdf).
#[derive(Subcommand)]
pub enum RobotCommand {
    /// Convert a URDF's serial chain into a robot file, exactly.
    #[command(
        after_help = "Example:\n  straightedge robot import kr16_2.urdf --out kr16-2.toml\n\n\
        The chain runs from the root link (or --base) to tool0, flange or the one\n\
        deepest leaf (or --tip). DH where consecutive axes meet or are skew,\n\
        NPA-DH where they are parallel; each URDF axis' sign becomes the joint's\n\
        gain, its limits the axis range, the fixed joints to the tip the flange."
    )]
    Import {
        /// The URDF file.
        file: PathBuf,
        /// The robot file to write.
        #[arg(long)]
        out: PathBuf,
        /// Base link (default: the root).
        #[arg(long)]
        base: Option<String>,
        /// Flange link (default: tool0, flange or the one deepest leaf).
        #[arg(long)]
        tip: Option<String>,
    },
    /// Write a (calibrated) robot as URDF.
    #[command(
        after_help = "Example:\n  straightedge robot export results/calibrated_robot.toml --out robot.urdf"
    )]
    Export {
        /// The robot.
        robot: String,
        /// The URDF file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// The flange pose for axis values (deg).
    #[command(
        after_help = "Example:\n  straightedge robot fk kr15-2 --axes 0,-90,90,0,0,0\n  straightedge robot fk kr15-2 --axes 0,-90,90,0,0,0 --json"
    )]
    Fk {
        /// The robot.
        robot: String,
        /// Axis values A1,…,An (deg).
        #[arg(long, allow_hyphen_values = true)]
        axes: String,
        /// Print JSON (`{"flange": [[4×4 row-major, m]], …}`).
        #[arg(long)]
        json: bool,
    },
    /// Axis values for a flange pose X,Y,Z (mm), A,B,C (deg).
    #[command(
        after_help = "Example:\n  straightedge robot ik kr15-2 --pose 1040,0,1480,0,90,0 --config S=2\n\n\
        --config takes KUKA's Status and optionally Turn: S=2, S=2,T=35 or S=B010.\n\
        Without it, the solution within the axis ranges nearest their middles."
    )]
    Ik {
        /// The robot.
        robot: String,
        /// Flange pose X,Y,Z,A,B,C (mm and deg).
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
        /// Configuration: S=…[,T=…].
        #[arg(long)]
        config: Option<String>,
        /// Print JSON (`{"axes": [deg…], …}`).
        #[arg(long)]
        json: bool,
    },
}

/// `camera …`.
#[derive(Subcommand)]
pub enum CameraCommand {
    /// Estimate the lens's radial distortion k1 (and the magnification)
    /// from a folder of ruler frames alone: a straight edge and equally
    /// spaced marks seen at many places and angles in the field.
    #[command(
        after_help = "Example:\n  straightedge camera calibrate frames/ --out camera.toml\n\n\
        Writes the base camera (--camera, or the default one) with a [distortion]\n\
        table. Frames that cannot be measured are reported and skipped. Exit\n\
        status: 0 calibrated from every frame, 1 calibrated with some frames\n\
        skipped, or not calibrated (too few frames, k1 not determined), 2 usage\n\
        error or unreadable folder/camera/ruler file."
    )]
    Calibrate(CalibrateArgs),
}

/// `camera calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    /// Folder of PNG/TIFF/PGM/BMP ruler frames (8-bit grey).
    pub dir: PathBuf,
    /// The camera file to write (TOML).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Base camera file (TOML): its sensor, magnification and, if it has
    /// one, its distortion table's camera matrix; default: Pulnix TM-6CN
    /// behind a 2× lens.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Ruler file (TOML); default: 1 mm pitch, 0.1 mm marks.
    #[arg(long, value_name = "FILE")]
    pub ruler: Option<PathBuf>,
    /// Also write the calibration (k1, σ, magnification, skipped frames) as
    /// JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// `demo`.
#[derive(Args)]
pub struct DemoArgs {
    /// Output folder (campaign and results).
    #[arg(long, value_name = "DIR", default_value = "straightedge-demo")]
    pub out: PathBuf,
    /// Built-in design.
    #[arg(long, value_enum, default_value_t = DesignName::Paper)]
    pub design: DesignName,
    /// Also write the summary as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// `run`.
#[derive(Args)]
pub struct RunArgs {
    /// The campaign manifest (TOML).
    pub manifest: PathBuf,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write the overlays into DIR/overlays.
    #[arg(long)]
    pub overlays: bool,
    /// Fix each line's ruler yaw on the plate and flat slope at zero (a
    /// ruler aligned with its base axis and a level flat, both known to
    /// ~1 µrad): only each line's offsets are eliminated. By default the
    /// yaw and slope are free too.
    #[arg(long)]
    pub fixed_trends: bool,
    /// Each line's ruler yaw and flat slope free: the default.
    #[arg(long, hide = true, conflicts_with = "fixed_trends")]
    pub free_trends: bool,
    /// Identify beside the robot: `head` (camera point, optical axis,
    /// image rotation, each laser's spot and zero, magnification), `cell`
    /// (each line's ruler yaw and flat slope, free by default), only some
    /// of those (`yaw` or `slope` on every line, `LINE.yaw`, `LINE.slope`:
    /// the others fixed), or head unknowns by name (camera_x, axis_y,
    /// laser2_zero, ...), comma-separated.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub free: Vec<String>,
    /// Hold the robot at the manifest's model and identify only what
    /// `--free` names (the head procedure: turns about A6 measure the head
    /// on the flange, not the robot). Writes calibrated_head.toml, no
    /// calibrated robot.
    #[arg(long, requires = "free")]
    pub hold_robot: bool,
    /// Also write the summary as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Exit 0 even when the measured magnification is more than 5 % from
    /// the camera's nominal one (it is still reported).
    #[arg(long)]
    pub accept_magnification: bool,
    /// Gauss-Newton steps the identification may take; a run that has not
    /// converged by then fails the convergence gate.
    #[arg(long, value_name = "N", default_value_t = straightedge::pipeline::MAX_ITERATIONS, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub max_iterations: usize,
    /// The quality gates.
    #[command(flatten)]
    pub gates: GateArgs,
}

/// `validate`.
#[derive(Args)]
pub struct ValidateArgs {
    /// The calibrated robot (robot file, URDF or built-in name).
    pub calibrated: String,
    /// The campaign manifest (TOML) to validate on.
    pub manifest: PathBuf,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Only these lines (comma-separated), e.g. those held out of the
    /// identification.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub lines: Vec<String>,
    /// Fix each line's ruler yaw and flat slope at zero, as `run
    /// --fixed-trends`: the errors-after gate then judges the steps. By
    /// default they are free and it judges the frames, each line's
    /// offsets, yaw and slope removed (the steps keep the line's own yaw).
    #[arg(long)]
    pub fixed_trends: bool,
    /// Each line's ruler yaw and flat slope free: the default.
    #[arg(long, hide = true, conflicts_with = "fixed_trends")]
    pub free_trends: bool,
    /// Also write the validation as JSON here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Least share of each line's steps that must be used (%).
    #[arg(long, value_name = "PERCENT", default_value_t = 80.0, value_parser = percent)]
    pub min_kept: f64,
}

/// The quality gates' settings, shared by `run` and `validate`.
#[derive(Args, Clone, Debug, Default)]
pub struct GateArgs {
    /// Least rank the identification must reach (default: what `observe`
    /// predicts for the campaign's logged poses, minus one).
    #[arg(long, value_name = "N")]
    pub min_rank: Option<usize>,
    /// Least share of each line's steps that must be used (%).
    #[arg(long, value_name = "PERCENT", default_value_t = 80.0, value_parser = percent)]
    pub min_kept: f64,
    /// Write the calibrated robot even when a gate failed, as
    /// calibrated_robot.UNVERIFIED.toml with the failed gates in its
    /// header (the exit status is still 1).
    #[arg(long)]
    pub force: bool,
}

/// `observe`.
#[derive(Args)]
pub struct ObserveArgs {
    /// Built-in design.
    #[arg(long, value_enum, default_value_t = DesignName::Paper)]
    pub design: DesignName,
    /// Take the poses from a campaign's controller logs instead.
    #[arg(long, value_name = "FILE", conflicts_with = "plan")]
    pub manifest: Option<PathBuf>,
    /// Judge a plan (TOML) for the user's own cell instead.
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// With --plan: the robot (built-in name, robot file or URDF) instead
    /// of the plan's.
    #[arg(long, requires = "plan")]
    pub robot: Option<String>,
    /// 1σ of the ruler's graduation positions (µm): 0 for a ruler read
    /// with its calibration certificate; DIN 865 allows ±10 µm. Nonzero,
    /// each graduation's error is an unknown shared by the frames that
    /// read it, as `run` takes an uncertified rule.
    #[arg(long, default_value_t = 0.0, value_name = "UM", value_parser = non_negative)]
    pub graduation_um: f64,
    /// Which measurements count: all (x, y from the frames, z from the
    /// lasers, as `run` uses them), camera (no lasers), along (only the
    /// move along each ruler).
    #[arg(long, value_enum, default_value_t = Rows::All)]
    pub rows: Rows,
    /// Judge with each line's ruler yaw and flat slope fixed at zero, as
    /// `run --fixed-trends` (by default they are free, as in `run`).
    #[arg(long)]
    pub fixed_trends: bool,
    /// Each line's ruler yaw and flat slope free: the default.
    #[arg(long, hide = true, conflicts_with = "fixed_trends")]
    pub free_trends: bool,
    /// Judge the head's (and the cell's) unknowns beside the robot's, as
    /// `run --free`: `head`, `cell`, `yaw`, `slope`, `LINE.yaw`,
    /// `LINE.slope`, or head unknowns by name.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub free: Vec<String>,
    /// Judge with the robot held at its model, as `run --hold-robot`:
    /// only what `--free` names.
    #[arg(long, requires = "free")]
    pub hold_robot: bool,
    /// Also write the report as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// `measure`.
#[derive(Args)]
pub struct MeasureArgs {
    /// Folder of frames: PNG, TIFF, BMP, PGM or JPEG; 8- or 16-bit grey, RGB or RGBA.
    pub dir: PathBuf,
    /// CSV of the results, one row per frame.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Also write everything as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write a debug overlay PNG per frame into this folder.
    #[arg(long, value_name = "DIR")]
    pub overlays: Option<PathBuf>,
    /// Camera file (TOML); default: Pulnix TM-6CN behind a 2× lens.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Ruler file (TOML); default: 1 mm pitch, 0.1 mm marks.
    #[arg(long, value_name = "FILE")]
    pub ruler: Option<PathBuf>,
    /// Exit 0 even when the measured magnification is more than 5 % from
    /// the camera's nominal one (it is still reported).
    #[arg(long)]
    pub accept_magnification: bool,
}

/// `simulate …`.
#[derive(Subcommand)]
pub enum Simulate {
    /// The paper's experiment (Section 8, Tables 1–3), and what lies beyond.
    #[command(after_help = "Example:\n  straightedge simulate paper --json paper.json")]
    Paper {
        /// Also write the full result as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
}

/// `synth …`.
#[derive(Subcommand)]
pub enum Synth {
    /// A synthetic campaign: frames, lasers, controller logs, manifest,
    /// truth.json, for a KR-15/2 with the paper's assigned DH errors.
    #[command(
        after_help = "Examples:\n  straightedge synth campaign --out campaign/ --seed 1 --design paper\n  \
        straightedge synth campaign --out bent/ --design short --head-error-um 100 --head-error-mrad 1"
    )]
    Campaign(SynthCampaignArgs),
    /// Synthetic ruler frames (PNG) and their truth (truth.json).
    #[command(
        after_help = "Examples:\n  straightedge synth ruler --out frames/ --count 20 --seed 1 --blur-px 0.8,1.5\n  \
        straightedge synth ruler --out lens/ --count 48 --offset-px 200 --k1 -0.0017"
    )]
    Ruler(SynthRulerArgs),
}

/// `synth campaign`.
#[derive(Args)]
pub struct SynthCampaignArgs {
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seed of every random number.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Built-in design.
    #[arg(long, value_enum, default_value_t = DesignName::Paper)]
    pub design: DesignName,
    /// The head as built differs from the manifest's in every length by
    /// ±U µm: camera point x, y, z, each laser spot's x, y, each laser's
    /// zero. The signs come from the seed, from a stream of their own:
    /// the laser noise and the frames' noise are those of the same seed
    /// without head errors. 0: the exact head.
    #[arg(long, value_name = "U", default_value_t = 0.0, value_parser = head_length)]
    pub head_error_um: f64,
    /// The head as built differs in every angle by ±R mrad: the optical
    /// axis' x and y components on the flange, the image's rotation about
    /// it. Signs as for --head-error-um.
    #[arg(long, value_name = "R", default_value_t = 0.0, value_parser = head_angle)]
    pub head_error_mrad: f64,
    /// Each ruler's yaw on its plate (µrad, about the plate's normal; the
    /// sign alternates from line to line).
    #[arg(long, value_name = "Y", default_value_t = 0.0, allow_hyphen_values = true, value_parser = microradians)]
    pub ruler_yaw_urad: f64,
    /// Each flat's slope along its line (µrad; the sign alternates,
    /// opposite to the ruler's).
    #[arg(long, value_name = "S", default_value_t = 0.0, allow_hyphen_values = true, value_parser = microradians)]
    pub flat_slope_urad: f64,
    /// The rule's graduations stand off their nominal places by errors
    /// of 1σ = G µm (one rule for every line; a DIN 865 rule's ±10 µm is
    /// 5.8 µm), written to truth.json; the manifest's ruler states the
    /// grade. 0: a perfect rule.
    #[arg(long, value_name = "G", default_value_t = 0.0, value_parser = graduation_sigma)]
    pub graduation_um: f64,
}

impl SynthCampaignArgs {
    /// The campaign asked for.
    pub fn options(&self) -> SynthOptions {
        let lasers = straightedge::design::default_head().lasers.len();
        let (u, r) = (self.head_error_um, self.head_error_mrad);
        SynthOptions {
            seed: self.seed,
            ruler_yaw_urad: self.ruler_yaw_urad,
            flat_slope_urad: self.flat_slope_urad,
            graduation_um: self.graduation_um,
            head_errors: if u == 0.0 && r == 0.0 {
                HeadErrors::default()
            } else {
                HeadErrors::seeded(self.seed, lasers, u, r)
            },
            ..Default::default()
        }
    }
}

/// A magnitude 0 … `max`.
fn magnitude(s: &str, max: f64, unit: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=max).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` must be a number 0 … {max} {unit}")),
    }
}

fn head_length(s: &str) -> Result<f64, String> {
    magnitude(s, MAX_LENGTH_ERROR_UM, "µm")
}

fn head_angle(s: &str) -> Result<f64, String> {
    magnitude(s, MAX_ANGLE_ERROR_MRAD, "mrad")
}

fn graduation_sigma(s: &str) -> Result<f64, String> {
    magnitude(s, 100.0, "µm")
}

/// A ruler's yaw or a flat's slope: within ±0.1 rad.
fn microradians(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (-1e5..=1e5).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` must be a number within ±100000 µrad")),
    }
}

/// `synth ruler`.
#[derive(Args)]
pub struct SynthRulerArgs {
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = 10)]
    pub count: usize,
    /// Seed of the random scene parameters and noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Blur range MIN,MAX (px): Gaussian σ, or disk radius with --psf disk.
    #[arg(long, value_name = "MIN,MAX", default_value = "0.8,1.5", value_parser = range)]
    pub blur_px: [f64; 2],
    /// Contrast range MIN,MAX (DN), ruler minus background.
    #[arg(long, value_name = "MIN,MAX", default_value = "80,160", value_parser = range)]
    pub contrast: [f64; 2],
    /// Edge angle range MIN,MAX (deg).
    #[arg(long, value_name = "MIN,MAX", default_value = "0,360", value_parser = range)]
    pub angle: [f64; 2],
    /// Point-spread function: gaussian, or disk (defocus).
    #[arg(long, value_enum, default_value_t = PsfKind::Gaussian)]
    pub psf: PsfKind,
    /// Read noise (DN).
    #[arg(long, default_value_t = 2.0)]
    pub read_noise: f64,
    /// Electrons per DN for shot noise (0: none).
    #[arg(long, default_value_t = 20.0)]
    pub electrons_per_dn: f64,
    /// Illumination gradient (relative change per mm).
    #[arg(long, default_value_t = 0.03)]
    pub gradient: f64,
    /// Graduation pitch (mm).
    #[arg(long, default_value_t = 1.0)]
    pub pitch_mm: f64,
    /// Mark width (mm).
    #[arg(long, default_value_t = 0.10)]
    pub mark_width_mm: f64,
    /// Largest offset of the intersection from the image centre along u
    /// and v (px).
    #[arg(long, default_value_t = 40.0, value_name = "PX", value_parser = non_negative)]
    pub offset_px: f64,
    /// Render through a lens of radial distortion k1 about the image
    /// centre (OpenCV's model with fx the sensor's half-diagonal in px; the
    /// camera in truth.json carries the table); none by default.
    #[arg(long, value_name = "K1", allow_hyphen_values = true)]
    pub k1: Option<f64>,
}

impl SynthRulerArgs {
    /// The frame set asked for; a camera or ruler the measurement would
    /// refuse (`--pitch-mm 0`) is an error naming the option.
    pub fn options(&self) -> Result<FrameSetOptions, String> {
        let options = FrameSetOptions {
            count: self.count,
            seed: self.seed,
            ranges: SceneRanges {
                blur_px: self.blur_px,
                contrast_dn: self.contrast,
                angle_deg: self.angle,
                read_noise_dn: self.read_noise,
                electrons_per_dn: self.electrons_per_dn,
                gradient_per_mm: self.gradient,
                psf: self.psf,
                offset_px: self.offset_px,
                ..SceneRanges::default()
            },
            camera: self.camera(),
            ruler: RulerSpec {
                pitch_mm: self.pitch_mm,
                mark_width_mm: self.mark_width_mm,
                ..RulerSpec::default()
            },
        };
        options
            .ruler
            .check()
            .and_then(|()| check_setup(&options.camera, &options.ruler))
            .map_err(|e| format!("--pitch-mm / --mark-width-mm: {e}"))?;
        Ok(options)
    }

    /// The camera the frames are rendered with.
    pub fn camera(&self) -> Camera {
        let camera = Camera::default();
        Camera {
            distortion: self
                .k1
                .map(|k1| Distortion::centred(camera.size_px, camera.cell_um, k1)),
            ..camera
        }
    }
}

/// `MIN,MAX` (or one value for both) of finite numbers.
fn range(s: &str) -> Result<[f64; 2], String> {
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t.parse().map_err(|_| format!("`{t}` is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{t}` is not finite"))
        }
    };
    match s.split(',').map(str::trim).collect::<Vec<_>>().as_slice() {
        [a] => Ok([num(a)?, num(a)?]),
        [a, b] => Ok([num(a)?, num(b)?]),
        _ => Err(format!("expected MIN,MAX, got `{s}`")),
    }
}

/// A finite number ≥ 0.
fn percent(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=100.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` must be a percentage 0 … 100")),
    }
}

fn non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}` must be a number ≥ 0")),
    }
}
