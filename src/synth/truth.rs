//! What a synthetic campaign's `truth.json` holds ([`CampaignTruth`]):
//! the design, the robot's and the head's errors, how each line's ruler
//! and flat were laid, and per step the error a perfect measurement reads.

use serde::{Deserialize, Serialize};

use crate::campaign::Head;
use crate::design::Design;
use crate::synth::graduations::MarkTruth;
use crate::synth::head::HeadErrors;

/// The truth of one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueStep {
    /// Line name.
    pub line: String,
    /// Step number k (frames k → k+1).
    pub step: usize,
    /// What a perfect measurement with the actual head reads minus what
    /// the nominal model predicts for the manifest's head, in the plate's
    /// axes (µm):
    ///
    /// * x, y: the move of the point the actual camera images on the
    ///   actual robot (where its optical axis through its camera point
    ///   meets the ruler's plane) minus the nominal model's move of the
    ///   manifest's camera point at the same joints. The two points differ
    ///   by the camera's height over the focused plane times its axis' tilt
    ///   (the head's and the flange's own): up to 0.4 µm along a line of
    ///   the rich design;
    /// * z: the actual minus the nominal move of the manifest's mean laser
    ///   spot along the plate's normal, plus what the head errors change in
    ///   the actual mean laser reading (noise-free, at the actual spots,
    ///   with the zero offsets, which cancel in a move) against the
    ///   manifest's lasers' (equal to the move within 1e-4 µm on a level
    ///   flat without head errors).
    ///
    /// The nominal model's own lean is nil here: its poses are square to
    /// the plate and its lines level. Neither holds a ruler's yaw or
    /// a flat's slope ([`CampaignTruth::lines`]).
    pub error_um: [f64; 3],
}

/// How one line's ruler and flat were laid: the signed values applied
/// (the options' magnitudes, signs alternating by line).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineTruth {
    /// Line name.
    pub line: String,
    /// The ruler's yaw on its plate, right hand about the plate's normal
    /// (µrad).
    pub ruler_yaw_urad: f64,
    /// The flat's rise per unit of travel along the line's base axis (µrad).
    pub flat_slope_urad: f64,
}

/// What `truth.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignTruth {
    /// The design.
    pub design: Design,
    /// Parameter names, in the order of `errors`.
    pub parameters: Vec<String>,
    /// The assigned errors (rad, m).
    pub errors: Vec<f64>,
    /// The lens's true magnification.
    pub true_magnification: f64,
    /// Per step.
    pub steps: Vec<TrueStep>,
    /// Largest height error of the camera point against the ruler plane
    /// (µm): the defocus the frames carry.
    pub max_defocus_um: f64,
    /// How the head differed from the manifest's.
    #[serde(default)]
    pub head_errors: HeadErrors,
    /// The head as built, in the manifest's format (`None` in files from
    /// before it was recorded).
    #[serde(default)]
    pub actual_head: Option<Head>,
    /// The option: each ruler's yaw on its plate (µrad, sign alternating).
    #[serde(default)]
    pub ruler_yaw_urad: f64,
    /// The option: each flat's slope along its line (µrad, sign
    /// alternating, opposite to the ruler's).
    #[serde(default)]
    pub flat_slope_urad: f64,
    /// Per line, the yaw and slope applied.
    #[serde(default)]
    pub lines: Vec<LineTruth>,
    /// The option: 1σ of the rule's graduation errors (µm).
    #[serde(default, skip_serializing_if = "crate::optics::is_zero")]
    pub graduation_um: f64,
    /// The error of every graduation a frame took as its centre mark (one
    /// rule for every line), by number; empty for a perfect rule.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub graduations: Vec<MarkTruth>,
}
