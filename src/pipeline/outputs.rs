//! The run's files: frames.csv and steps.csv once the steps are fused
//! (written even when nothing can be identified from them), then
//! identified.json and calibrated_robot.toml, and the calibrated model's
//! exports calibrated_dh.csv and calibrated_robot.urdf. Each is written
//! atomically.

use std::path::Path;

use super::gates::Verdict;
use super::identification::{Identification, IdentifiedParameter};
use super::{CALIBRATED_FILE, UNVERIFIED_FILE};
use crate::campaign::Campaign;
use crate::fuse::StepRecord;
use crate::io::{WriteError, write_atomic};
use crate::robot::{ParamId, ParamKind, RobotError};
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

/// Writes `identified.json` into `out`, and the calibrated robot when the
/// gates passed (`calibrated_robot.toml`) or when forced past them
/// (`calibrated_robot.UNVERIFIED.toml`, the failed gates in its header).
/// Returns the calibrated robot's file name when one was written.
pub(super) fn write_identification(
    campaign: &Campaign,
    out: &Path,
    id: &Identification,
    verdict: &Verdict,
    force: bool,
) -> Result<Option<String>, WriteError> {
    let json_path = out.join("identified.json");
    let json = serde_json::to_string_pretty(&id.identified).map_err(|e| WriteError {
        path: json_path.clone(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&json_path, json.as_bytes())?;
    if id.set.is_empty() {
        return write_held_head(campaign, out, id, verdict, force);
    }
    let name = match (verdict.passed, force) {
        (true, _) => CALIBRATED_FILE,
        (false, true) => UNVERIFIED_FILE,
        (false, false) => return Ok(None),
    };
    let mut header = String::new();
    if !verdict.passed {
        header.push_str(&unverified(verdict, "Do not use it to compensate a robot."));
    }
    header.push_str(&calibrated_header(campaign, id));
    if !id.head.is_empty() {
        let head_file = if verdict.passed {
            HEAD_FILE
        } else {
            HEAD_UNVERIFIED_FILE
        };
        header.push_str(&format!(
            "# Identified together with the head: use it with {head_file}, not with the\n\
             # manifest's head (the head's and the robot's unknowns are partly seen only together).\n"
        ));
        write_head(campaign, &out.join(head_file), id, verdict)?;
    }
    write_atomic(
        &out.join(name),
        (header + &crate::robot::file::robot_to_toml(&id.calibrated)).as_bytes(),
    )?;
    Ok(Some(name.to_string()))
}

/// The header of a file written past failed gates: what it is, `advice`,
/// and every failed gate.
fn unverified(verdict: &Verdict, advice: &str) -> String {
    let mut h = format!(
        "# UNVERIFIED: this run FAILED its quality gates and was written only because\n\
         # --force was given. {advice} Failed gates:\n"
    );
    for line in verdict.failed_lines() {
        h.push_str(&format!("#   {line}\n"));
    }
    h
}

/// With the robot held (`run --hold-robot`): the head alone, as
/// [`HEAD_FILE`] when the gates passed or [`HEAD_UNVERIFIED_FILE`] when
/// forced past them (the failed gates in its header); no robot file, the
/// robot being the manifest's.
fn write_held_head(
    campaign: &Campaign,
    out: &Path,
    id: &Identification,
    verdict: &Verdict,
    force: bool,
) -> Result<Option<String>, WriteError> {
    let name = match (verdict.passed, force) {
        (true, _) => HEAD_FILE,
        (false, true) => HEAD_UNVERIFIED_FILE,
        (false, false) => return Ok(None),
    };
    write_head(campaign, &out.join(name), id, verdict)?;
    Ok(Some(name.to_string()))
}

/// Writes [`calibrated_head_toml`] to `path`, atomically.
fn write_head(
    campaign: &Campaign,
    path: &Path,
    id: &Identification,
    verdict: &Verdict,
) -> Result<(), WriteError> {
    let text = calibrated_head_toml(campaign, id, verdict).map_err(|e| WriteError {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(path, text.as_bytes())
}

/// The head identified with the robot (`run --free head`), beside the
/// calibrated robot file; with the robot held (`--hold-robot`), alone.
pub const HEAD_FILE: &str = "calibrated_head.toml";

/// [`HEAD_FILE`] of a run that failed a gate, written only with `--force`.
pub const HEAD_UNVERIFIED_FILE: &str = "calibrated_head.UNVERIFIED.toml";

/// The manifest's `[head]` with the identified head's camera point, optical
/// axis' tilt, lasers' spots and zeros; the magnification, which a
/// manifest's head cannot hold, in the header comment.
fn calibrated_head_toml(
    campaign: &Campaign,
    id: &Identification,
    verdict: &Verdict,
) -> Result<String, toml::ser::Error> {
    let d = id.model(&campaign.robot).head_at(id.estimate());
    let mut head = campaign.manifest.head.clone();
    for (k, v) in head.camera_point_mm.iter_mut().enumerate() {
        *v += d.camera_m[k] * 1e3;
    }
    // The manifest's tilt and the identified change of it, together.
    head.optical_axis_mrad = d.axis_rad.map(|a| a * 1e3);
    for ((l, spot), zero) in head.lasers.iter_mut().zip(&d.laser_m).zip(&d.laser_zero_m) {
        l.position_mm[0] += spot.x * 1e3;
        l.position_mm[1] += spot.y * 1e3;
        // The sensor reads the height plus its zero: take it off.
        l.offset_mm -= zero * 1e3;
    }
    let held = id.set.is_empty();
    let mut h = String::new();
    if !verdict.passed && held {
        h.push_str(&unverified(verdict, "Do not use it."));
    } else if !verdict.passed {
        h.push_str(
            "# UNVERIFIED: this run FAILED its quality gates (see calibrated_robot.UNVERIFIED.toml).\n",
        );
    }
    let with = if held {
        format!("on {} held at its model", campaign.robot.name)
    } else {
        format!("with {}", campaign.robot.name)
    };
    h.push_str(&format!(
        "# The measuring head identified {with} from {} (minimum-norm, like the\n\
         # robot's values: only the determined combinations carry information; see identified.json).\n\
         # Not expressible as a manifest's head, identified as:\n\
         #   magnification: the measured one × (1 {:+.2} ppm)\n",
        campaign.path.display(),
        d.magnification * 1e6,
    ));
    if held {
        h.push_str("# Determined:\n");
        for line in super::trust::trust(id, &campaign.robot).header_lines() {
            h.push_str(&format!("#   {line}\n"));
        }
        h.push_str(
            "# The rest is the minimum-norm solution's: the manifest's, moved only along the determined directions.\n",
        );
    }
    h.push_str("[head]\n");
    let body = toml::to_string(&head)?;
    // Lasers as [[head.lasers]] under [head].
    h.push_str(&body.replace("[[lasers]]", "[[head.lasers]]"));
    Ok(h)
}

/// What the calibrated robot file's values are, for its header comment.
fn calibrated_header(campaign: &Campaign, id: &Identification) -> String {
    let ident = &id.identified.identifiability;
    let mut h = format!(
        "# {}: nominal + the errors identified from {} ({} of {} directions determined; see identified.json)\n\
         # The values are the minimum-norm solution: each parameter moves only along the\n\
         # directions the campaign determines, and only the determined combinations carry\n\
         # information; the rest stays nominal. Determined:\n",
        campaign.robot.name,
        campaign.path.display(),
        ident.rank,
        id.identified.parameters.len()
    );
    for line in super::trust::trust(id, &campaign.robot).header_lines() {
        h.push_str(&format!("#   {line}\n"));
    }
    h
}

/// What [`write_exports`] could not write.
#[derive(Debug, Default)]
pub(super) struct Exports {
    /// Why `calibrated_robot.urdf` was not written (a joint gain other
    /// than ±1, which URDF cannot express); `None` when it was.
    pub urdf_refused: Option<String>,
}

/// Writes the calibrated model's exports into `out`: `calibrated_dh.csv`
/// (always) and `calibrated_robot.urdf` (unless the model has a joint gain
/// other than ±1: then the returned [`Exports`] says why). Called right
/// after calibrated_robot.toml is written, the same model.
pub(super) fn write_exports(
    campaign: &Campaign,
    out: &Path,
    id: &Identification,
) -> Result<Exports, WriteError> {
    let csv_path = out.join("calibrated_dh.csv");
    // The robot's parameters only: the head's are not the robot's.
    let robot: Vec<IdentifiedParameter> = id.identified.parameters[..id.set.len()].to_vec();
    let csv = dh_csv(&robot).map_err(|e| WriteError {
        path: csv_path.clone(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&csv_path, csv.as_bytes())?;
    match crate::robot::urdf::robot_to_urdf(&id.calibrated) {
        Ok(urdf) => {
            // The model's origin after the XML declaration (a comment may
            // not hold `--`).
            let origin = format!(
                "<!-- Calibrated: nominal + the errors identified from {} ({} of {} directions determined; see identified.json). -->\n",
                campaign.path.display().to_string().replace("--", "- -"),
                id.identified.identifiability.rank,
                id.identified.parameters.len()
            );
            let text = match urdf.split_once('\n') {
                Some((declaration, rest)) => format!("{declaration}\n{origin}{rest}"),
                None => urdf,
            };
            write_atomic(&out.join("calibrated_robot.urdf"), text.as_bytes())?;
            Ok(Exports::default())
        }
        Err(e) => Ok(Exports {
            urdf_refused: Some(e.to_string()),
        }),
    }
}

/// The unit a parameter of `kind` is given in for people, and the factor
/// from its SI value: mm for lengths, deg for angles, 1 for gains.
fn display_unit(kind: ParamKind) -> (&'static str, f64, usize) {
    if kind.is_length() {
        ("mm", 1e3, 6)
    } else if kind == ParamKind::Gain {
        ("1", 1.0, 9)
    } else {
        ("deg", 180.0 / std::f64::consts::PI, 8)
    }
}

/// `v` to `digits` decimals, without the sign of a value that rounds to 0.
fn fixed(v: f64, digits: usize) -> String {
    let t = format!("{v:.digits$}");
    match t.strip_prefix('-') {
        Some(u) if u.bytes().all(|b| b == b'0' || b == b'.') => u.to_string(),
        _ => t,
    }
}

/// calibrated_dh.csv: one row per identified parameter, in identified.json's
/// order, `parameter,unit,nominal,calibrated,difference,sigma,determined`:
/// the values in `unit` (mm for lengths to 1 nm, deg for angles to 1e-8°,
/// 1 for gains), calibrated = nominal + difference (the identified error),
/// σ its 1σ where the parameter is determined alone (`determined` true)
/// and empty otherwise. Fails only on a parameter name that is not one.
pub fn dh_csv(parameters: &[IdentifiedParameter]) -> Result<String, RobotError> {
    let mut s = String::from("parameter,unit,nominal,calibrated,difference,sigma,determined\n");
    for p in parameters {
        let (unit, k, digits) = display_unit(ParamId::parse(&p.name)?.kind);
        let sigma = if p.identifiable {
            fixed(p.sigma * k, digits)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{},{unit},{},{},{},{sigma},{}\n",
            p.name,
            fixed(p.nominal * k, digits),
            fixed((p.nominal + p.error) * k, digits),
            fixed(p.error * k, digits),
            p.identifiable
        ));
    }
    Ok(s)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn parameter(name: &str, nominal: f64, error: f64, identifiable: bool) -> IdentifiedParameter {
        IdentifiedParameter {
            name: name.into(),
            nominal,
            error,
            sigma: 2e-6,
            identifiability: if identifiable { 1.0 } else { 0.5 },
            identifiable,
            unit: String::new(),
        }
    }

    #[test]
    fn the_dh_table_is_in_mm_and_degrees_without_negative_zeros() {
        let csv = dh_csv(&[
            parameter("a2", 0.65, 5e-5, true),
            parameter("alpha1", std::f64::consts::FRAC_PI_2, -1e-4, false),
            parameter("d6", 0.14, -1e-13, false),
        ])
        .unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(
            rows,
            [
                "parameter,unit,nominal,calibrated,difference,sigma,determined",
                "a2,mm,650.000000,650.050000,0.050000,0.002000,true",
                "alpha1,deg,90.00000000,89.99427042,-0.00572958,,false",
                "d6,mm,140.000000,140.000000,0.000000,,false",
            ]
        );
        assert!(dh_csv(&[parameter("gamma2", 0.0, 0.0, true)]).is_err());
    }
}
