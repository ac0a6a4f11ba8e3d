//! The run's files: frames.csv and steps.csv once the steps are fused
//! (written even when nothing can be identified from them), then
//! identified.json and calibrated_robot.toml. Each is written atomically.

use std::path::Path;

use super::identification::Identification;
use crate::campaign::Campaign;
use crate::fuse::StepRecord;
use crate::io::{WriteError, write_atomic};
use crate::ruler::batch::{FrameResult, results_csv};

/// Writes `frames.csv` and `steps.csv` into `out`.
pub(super) fn write_measurements(
    out: &Path,
    frames: &[FrameResult],
    steps: &[StepRecord],
) -> Result<(), WriteError> {
    write_atomic(&out.join("frames.csv"), results_csv(frames).as_bytes())?;
    write_atomic(&out.join("steps.csv"), steps_csv(steps).as_bytes())
}

/// Writes `identified.json` and `calibrated_robot.toml` into `out`.
pub(super) fn write_identification(
    campaign: &Campaign,
    out: &Path,
    id: &Identification,
) -> Result<(), WriteError> {
    let json_path = out.join("identified.json");
    let json = serde_json::to_string_pretty(&id.identified).map_err(|e| WriteError {
        path: json_path.clone(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&json_path, json.as_bytes())?;
    // The robot file with the identified errors applied: the estimate moves
    // only along the directions the campaign determines, so the rest of the
    // model stays nominal.
    let header = format!(
        "# {}: nominal + the errors identified from {} ({} of {} directions determined; see identified.json)\n",
        campaign.robot.name,
        campaign.path.display(),
        id.identified.identifiability.rank,
        id.identified.parameters.len()
    );
    write_atomic(
        &out.join("calibrated_robot.toml"),
        (header + &crate::robot::file::robot_to_toml(&id.calibrated)).as_bytes(),
    )
}

/// steps.csv: per step and component the measured and computed move, the
/// error and its σ (µm), and why anything was not used.
pub fn steps_csv(steps: &[StepRecord]) -> String {
    let mut s = String::from(
        "line,step,frame_from,frame_to,graduations,measured_x_um,measured_y_um,measured_z_um,computed_x_um,computed_y_um,computed_z_um,error_x_um,error_y_um,error_z_um,sigma_x_um,sigma_y_um,sigma_z_um,excluded\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
    for r in steps {
        let excluded: Vec<String> = r.excluded.iter().map(ToString::to_string).collect();
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{},{},{},{},{},{},\"{}\"\n",
            r.line,
            r.step,
            r.frames[0],
            r.frames[1],
            r.graduations.map_or(String::new(), |n| n.to_string()),
            opt(r.measured_um[0]),
            opt(r.measured_um[1]),
            opt(r.measured_um[2]),
            r.computed_um[0],
            r.computed_um[1],
            r.computed_um[2],
            opt(r.error_um[0]),
            opt(r.error_um[1]),
            opt(r.error_um[2]),
            opt(r.sigma_um[0]),
            opt(r.sigma_um[1]),
            opt(r.sigma_um[2]),
            excluded.join("; ").replace('"', "'")
        ));
    }
    s
}
