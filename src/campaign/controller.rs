//! The KUKA controller's log: per camera frame the axis angles A1–A6 (deg)
//! and the pose the controller computes for its TCP, X, Y, Z (mm) and A, B,
//! C (deg, ZYX Euler `R = Rz(A)·Ry(B)·Rx(C)`).
//!
//! [`check_log`] compares the log with the nominal forward kinematics of a
//! robot file: when they disagree, the robot file is not the controller's
//! model and the axis values cannot be used as the joint values ψ as they
//! are.

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::campaign::table;
use crate::robot::frame::{Frame, rot_zyx, skew_vector};
use crate::robot::{Robot, RobotError};

/// Errors of controller logs.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The CSV file cannot be used (file, line, column and what).
    #[error(transparent)]
    Csv(#[from] crate::campaign::table::CsvError),
    /// Forward kinematics refused a row's axis values.
    #[error("line {line}: {source}")]
    Robot {
        /// 1-based line of the row in its file.
        line: usize,
        /// Why.
        source: RobotError,
    },
    /// A tolerance that is not a positive number.
    #[error("tolerance {name} = {value} must be positive")]
    Tolerance {
        /// `tol_mm` or `tol_deg`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// The numeric columns of a log, in the order of [`ControllerRow`]'s fields.
pub const COLUMNS: [&str; 12] = [
    "A1", "A2", "A3", "A4", "A5", "A6", "X", "Y", "Z", "A", "B", "C",
];

/// One row of the controller log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerRow {
    /// 1-based line in the CSV file (0 for rows not read from a file).
    pub line: usize,
    /// Frame label, matching the camera frame.
    pub frame: String,
    /// Axis angles A1..A6 (deg): the controller's joint values ψ.
    pub axes_deg: [f64; 6],
    /// TCP position X, Y, Z (mm).
    pub xyz_mm: [f64; 3],
    /// TCP orientation A, B, C (deg): `R = Rz(A)·Ry(B)·Rx(C)`.
    pub abc_deg: [f64; 3],
}

impl ControllerRow {
    /// The axis angles (rad): the joint values ψ, which the robot file's
    /// per-joint gain and offset map to DH angles (`Joint::theta`).
    pub fn q_rad(&self) -> Vec<f64> {
        self.axes_deg.iter().map(|a| a.to_radians()).collect()
    }

    /// The logged TCP pose (m): `[Rz(A)·Ry(B)·Rx(C), (X, Y, Z)/1000]`.
    pub fn pose(&self) -> Frame {
        let [a, b, c] = self.abc_deg.map(f64::to_radians);
        Frame {
            r: rot_zyx(a, b, c),
            p: Vector3::from(self.xyz_mm) * 1e-3,
        }
    }
}

/// Reads a controller log: header `frame,A1,…,A6,X,Y,Z,A,B,C` (any order,
/// no other columns), axes and A, B, C in degrees, X, Y, Z in mm.
pub fn read_controller_csv(path: &Path) -> Result<Vec<ControllerRow>, ControllerError> {
    let unknown = |c: &str| {
        let axis =
            c.len() > 1 && c.starts_with(['A', 'a']) && c[1..].bytes().all(|b| b.is_ascii_digit());
        Some(if axis {
            format!("unknown axis column `{c}` (the log has axes A1–A6)")
        } else {
            format!("unknown column `{c}` (expected frame, A1–A6, X, Y, Z, A, B, C)")
        })
    };
    let rows = table::read(path, &COLUMNS, &unknown)?;
    Ok(rows
        .rows
        .into_iter()
        .map(|r| {
            let v = &r.values;
            ControllerRow {
                line: r.line,
                frame: r.frame,
                axes_deg: [v[0], v[1], v[2], v[3], v[4], v[5]],
                xyz_mm: [v[6], v[7], v[8]],
                abc_deg: [v[9], v[10], v[11]],
            }
        })
        .collect())
}

/// The CSV text of a log, header first; nine decimals for degrees and mm,
/// so that reading it back gives the rows to 1e-9.
pub fn write_controller_csv(rows: &[ControllerRow]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(std::iter::once("frame").chain(COLUMNS));
    for r in rows {
        let numbers = r.axes_deg.iter().chain(&r.xyz_mm).chain(&r.abc_deg);
        let record: Vec<String> = std::iter::once(r.frame.clone())
            .chain(numbers.map(|v| format!("{v:.9}")))
            .collect();
        let _ = w.write_record(&record);
    }
    // Writing to memory cannot fail.
    w.into_inner()
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default()
}

/// A log row for axis values `q_rad` (rad) and the TCP pose `tool_pose`
/// (world ← tool, m), as the controller would write it.
///
/// `q_rad` must hold six values; otherwise every axis is NaN, which the
/// reader and [`check_log`] reject, rather than a row of the wrong axes.
pub fn row_from_pose(frame: &str, q_rad: &[f64], tool_pose: &Frame) -> ControllerRow {
    let axes_deg = match q_rad {
        [a1, a2, a3, a4, a5, a6] => [*a1, *a2, *a3, *a4, *a5, *a6].map(f64::to_degrees),
        _ => [f64::NAN; 6],
    };
    let p = tool_pose.p * 1e3;
    ControllerRow {
        line: 0,
        frame: frame.to_string(),
        axes_deg,
        xyz_mm: [p.x, p.y, p.z],
        abc_deg: tool_pose.zyx_angles().map(f64::to_degrees),
    }
}

/// How well a log agrees with the nominal forward kinematics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogCheck {
    /// Rows compared.
    pub rows: usize,
    /// Largest distance between logged and computed TCP positions (mm).
    pub max_position_mm: f64,
    /// Largest angle between logged and computed TCP orientations (deg).
    pub max_rotation_deg: f64,
    /// Line of the row furthest outside the tolerances (relative to each).
    pub worst_line: Option<usize>,
    /// Whether every row is within both tolerances.
    pub consistent: bool,
    /// One sentence for people.
    pub message: String,
}

/// Compares each row's logged TCP pose with `robot.tool_pose` of its axis
/// values: position difference (mm) and the rotation angle of
/// `R_fkᵀ·R_log` (deg), against `tol_mm` (mm) and `tol_deg` (deg).
pub fn check_log(
    robot: &Robot,
    rows: &[ControllerRow],
    tol_mm: f64,
    tol_deg: f64,
) -> Result<LogCheck, ControllerError> {
    for (name, value) in [("tol_mm", tol_mm), ("tol_deg", tol_deg)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ControllerError::Tolerance { name, value });
        }
    }
    let mut max_position_mm = 0.0_f64;
    let mut max_rotation_deg = 0.0_f64;
    let mut worst: Option<(f64, usize, f64, f64)> = None;
    for row in rows {
        let fk = robot
            .tool_pose(&row.q_rad())
            .map_err(|source| ControllerError::Robot {
                line: row.line,
                source,
            })?;
        let log = row.pose();
        let dp_mm = (fk.p - log.p).norm() * 1e3;
        let dr_deg = rotation_angle(&(fk.r.transpose() * log.r)).to_degrees();
        max_position_mm = max_position_mm.max(dp_mm);
        max_rotation_deg = max_rotation_deg.max(dr_deg);
        let score = (dp_mm / tol_mm).max(dr_deg / tol_deg);
        if worst.is_none_or(|(s, ..)| score > s) {
            worst = Some((score, row.line, dp_mm, dr_deg));
        }
    }
    let consistent = !rows.is_empty() && max_position_mm <= tol_mm && max_rotation_deg <= tol_deg;
    let tol = format!("tolerance {} mm / {}°", sig(tol_mm), sig(tol_deg));
    let message = match worst {
        None => "the controller log has no rows to check".to_string(),
        Some(_) if consistent => format!(
            "the controller log agrees with nominal forward kinematics to {} mm / {}° \
             over {} rows ({tol})",
            sig(max_position_mm),
            sig(max_rotation_deg),
            rows.len()
        ),
        Some((_, line, dp, dr)) => format!(
            "the controller log disagrees with nominal forward kinematics: line {line} \
             differs by {} mm / {}° ({tol}) — the robot file is not the controller's \
             model (axis signs/offsets? tool? base?)",
            sig(dp),
            sig(dr)
        ),
    };
    Ok(LogCheck {
        rows: rows.len(),
        max_position_mm,
        max_rotation_deg,
        worst_line: worst.map(|w| w.1),
        consistent,
        message,
    })
}

/// Rotation angle (rad) of a rotation matrix; from both its skew part and
/// its trace, which keeps small angles accurate.
fn rotation_angle(r: &nalgebra::Matrix3<f64>) -> f64 {
    let s = skew_vector(r).norm();
    let c = 0.5 * (r.trace() - 1.0);
    s.atan2(c)
}

/// A number for messages with at least two significant digits.
fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-6 {
        return format!("{v:.1e}");
    }
    let decimals = (1 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_keeps_two_digits() {
        assert_eq!(sig(3.2), "3.2");
        assert_eq!(sig(0.0004), "0.0004");
        assert_eq!(sig(0.00001), "0.00001");
        assert_eq!(sig(17.26), "17");
        assert_eq!(sig(1234.6), "1235");
        assert_eq!(sig(2.5e-10), "2.5e-10");
        assert_eq!(sig(0.0), "0");
    }

    #[test]
    fn rotation_angle_of_known_rotations() {
        for t in [1e-9, 1e-4, 0.3, 3.0] {
            let r = rot_zyx(0.0, t, 0.0);
            assert!((rotation_angle(&r) - t).abs() < 1e-14, "{t}");
        }
    }

    #[test]
    fn abc_follow_rz_ry_rx() {
        let row = ControllerRow {
            line: 0,
            frame: "f".into(),
            axes_deg: [0.0; 6],
            xyz_mm: [1.0, 2.0, 3.0],
            abc_deg: [30.0, -20.0, 10.0],
        };
        let back = row_from_pose("f", &[0.0; 6], &row.pose());
        for (a, b) in back.abc_deg.iter().zip(&row.abc_deg) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!((back.xyz_mm[2] - 3.0).abs() < 1e-12);
        assert!(row_from_pose("f", &[0.0; 5], &row.pose()).axes_deg[0].is_nan());
    }
}
