//! Stage 3: each line's frames and laser readings fused into steps (for
//! steps.csv and people) and frames' series (for the identification).

use super::measure::{MagnificationUsed, Measured};
use crate::campaign::Campaign;
use crate::fuse::{FuseSetup, StepRecord, fuse, relative_steps};
use crate::identify::RelativeStep;
use crate::identify::relative::Series;
use crate::ruler::batch::Outcome;

/// The fused campaign.
pub(super) struct Fused {
    /// Every line's steps, in line order.
    pub steps: Vec<StepRecord>,
    /// The frames' series the identification uses.
    pub series: Vec<Series>,
    /// The line each series belongs to, by name.
    pub series_lines: Vec<String>,
    /// The used steps as the identification's relative steps, in the
    /// order of `steps`.
    pub relative: Vec<RelativeStep>,
}

/// Fuses every line at the campaign's magnification. With the robot held
/// (`camera_only`) the series and relative steps keep the camera's rows
/// only (steps.csv keeps every measurement), a series per line and height:
/// see [`crate::identify::held`].
pub(super) fn fuse_lines(
    campaign: &Campaign,
    measured: &Measured,
    magnification: &MagnificationUsed,
    (free_trends, camera_only): (bool, bool),
    trends: &crate::campaign::trends::TrendSelection,
) -> Fused {
    let setup = FuseSetup {
        robot: &campaign.robot,
        camera: &campaign.camera,
        ruler: &campaign.ruler,
        head: &campaign.manifest.head,
        magnification: magnification.value,
        free_trends,
        trends: trends.clone(),
        graduations: crate::fuse::Graduations {
            sigma_um: campaign.ruler.graduation_sigma_um,
            certificate: campaign.certificate.as_ref(),
        },
    };
    let mut steps = Vec::new();
    let mut series = Vec::new();
    let mut series_lines = Vec::new();
    for (line, range) in campaign.lines.iter().zip(&measured.per_line) {
        let frames: Vec<_> = measured.frames[range.clone()]
            .iter()
            .map(|r| match &r.outcome {
                Outcome::Ok { measurement } => Ok(measurement.as_ref()),
                Outcome::Failed { error } => Err(error),
            })
            .collect();
        let (line_steps, line_series) = fuse(&setup, line, &frames);
        series_lines.extend(std::iter::repeat_n(
            line.spec.name.clone(),
            line_series.len(),
        ));
        series.extend(line_series);
        steps.extend(line_steps);
    }
    // Each line's ruler was focused at its first frame.
    let mut relative = relative_steps(&steps, |name| campaign.focus_q_rad(name));
    if camera_only {
        for s in &mut relative {
            s.rows.retain(|r| r.point == 0);
        }
        let points = crate::campaign::default_points(&campaign.robot, &campaign.manifest.head);
        let (held, parts) = crate::identify::held::held_series(&campaign.robot, &points[0], series);
        series = held;
        // A raised part is named by its height: `h01 +0.200 mm`.
        series_lines = (parts.iter())
            .map(|p| {
                let line = series_lines.get(p.from).cloned().unwrap_or_default();
                if p.height_m.abs() < crate::identify::held::SAME_HEIGHT_M {
                    line
                } else {
                    format!("{line} {:+.3} mm", p.height_m * 1e3)
                }
            })
            .collect();
    }
    Fused {
        steps,
        series,
        series_lines,
        relative,
    }
}
