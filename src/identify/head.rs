//! The measuring head's own geometry as unknowns beside the robot's: the
//! camera point, the optical axis' tilt, the image's rotation, the lasers'
//! mean spot and zero, and the magnification.
//!
//! Rows name their point: point 0 is the camera point (x, y rows from the
//! frames), point 1 the lasers' mean spot (z rows). How each unknown moves
//! a row, with the flange's rotation `R` and the row's measurement axes
//! `A` (plate axes, base frame):
//!
//! - `camera_x/y/z` (m, flange frame): the camera point moves by `R·e`,
//!   read as `Aᵀ·R·e`.
//! - `axis_x/y` (rad): the optical axis' flange x and y components. The
//!   camera images where its axis meets the ruler, so with the camera point
//!   `h` above the ruler's plane the imaged point moves by `h·R·e`; `h` is
//!   the camera point's height over its height at the series' (or step's)
//!   first frame, where the ruler was focused.
//! - `image_rotation` (rad, about the optical axis): the frames measure in
//!   the ruler's own axes, found in the image, so a turned image reads the
//!   same: its column is zero, and it is reported as not determined.
//! - `laser_x/y` (m, flange frame): the lasers' mean spot moves by `R·e`.
//! - `laser_zero` (m): the lasers' mean zero, added to every z reading.
//! - `magnification` (relative): the true magnification over the measured
//!   one, minus 1. The image part of a reading (`RelativeRow::image_m`)
//!   scales with it.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::robot::Component;

/// One unknown of the head.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadParam {
    /// Camera point x in the flange frame (m).
    CameraX,
    /// Camera point y (m).
    CameraY,
    /// Camera point z (m).
    CameraZ,
    /// Optical axis' flange x component (rad).
    AxisX,
    /// Optical axis' flange y component (rad).
    AxisY,
    /// The image's rotation about the optical axis (rad).
    ImageRotation,
    /// The lasers' mean spot x in the flange frame (m).
    LaserX,
    /// The lasers' mean spot y (m).
    LaserY,
    /// The lasers' mean zero offset (m).
    LaserZero,
    /// The magnification's relative error (dimensionless).
    Magnification,
}

/// What a head unknown is measured in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadUnit {
    /// Metres.
    Length,
    /// Radians.
    Angle,
    /// Dimensionless (relative).
    Ratio,
}

impl HeadParam {
    /// Every head unknown, in column order.
    pub const ALL: [HeadParam; 10] = [
        HeadParam::CameraX,
        HeadParam::CameraY,
        HeadParam::CameraZ,
        HeadParam::AxisX,
        HeadParam::AxisY,
        HeadParam::ImageRotation,
        HeadParam::LaserX,
        HeadParam::LaserY,
        HeadParam::LaserZero,
        HeadParam::Magnification,
    ];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            HeadParam::CameraX => "camera_x",
            HeadParam::CameraY => "camera_y",
            HeadParam::CameraZ => "camera_z",
            HeadParam::AxisX => "axis_x",
            HeadParam::AxisY => "axis_y",
            HeadParam::ImageRotation => "image_rotation",
            HeadParam::LaserX => "laser_x",
            HeadParam::LaserY => "laser_y",
            HeadParam::LaserZero => "laser_zero",
            HeadParam::Magnification => "magnification",
        }
    }

    /// The unknown of that name.
    pub fn parse(name: &str) -> Option<HeadParam> {
        HeadParam::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Its unit.
    pub fn unit(self) -> HeadUnit {
        match self {
            HeadParam::CameraX
            | HeadParam::CameraY
            | HeadParam::CameraZ
            | HeadParam::LaserX
            | HeadParam::LaserY
            | HeadParam::LaserZero => HeadUnit::Length,
            HeadParam::AxisX | HeadParam::AxisY | HeadParam::ImageRotation => HeadUnit::Angle,
            HeadParam::Magnification => HeadUnit::Ratio,
        }
    }

    /// The size of the error a calibration looks for: 0.1 mm, 1 mrad, and
    /// 100 ppm of magnification (the frames measure it from the
    /// graduations to about 1 ppm).
    pub fn typical(self) -> f64 {
        match self.unit() {
            HeadUnit::Length => super::relative::TYPICAL_LENGTH_M,
            HeadUnit::Angle => super::relative::TYPICAL_ANGLE_RAD,
            HeadUnit::Ratio => TYPICAL_MAGNIFICATION,
        }
    }

    /// Why the measurements cannot see it at all, when that follows from
    /// the model (its column is zero or a constant in every line).
    pub fn never_seen(self) -> Option<&'static str> {
        match self {
            HeadParam::ImageRotation => Some(
                "the frames measure in the ruler's own axes, found in each image, so a turned image reads the same",
            ),
            HeadParam::LaserZero => Some(
                "it adds the same to every height of a line, which the line's offset takes; a gauge block of known height would show it",
            ),
            _ => None,
        }
    }
}

/// Typical relative error of the magnification a calibration looks for.
pub const TYPICAL_MAGNIFICATION: f64 = 1e-4;

/// The head unknowns' current values, from the tail of an unknown vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct HeadDelta {
    /// Camera point shift (flange frame, m).
    pub camera_m: Vector3<f64>,
    /// Optical axis' flange x, y components (rad).
    pub axis_rad: [f64; 2],
    /// Lasers' mean spot shift (flange frame, m; z unused).
    pub laser_m: Vector3<f64>,
    /// Lasers' mean zero (m).
    pub laser_zero_m: f64,
    /// Relative magnification error.
    pub magnification: f64,
}

impl HeadDelta {
    /// The values `delta` of the unknowns `params`, in their order.
    pub fn new(params: &[HeadParam], delta: &[f64]) -> HeadDelta {
        let mut d = HeadDelta::default();
        for (p, v) in params.iter().zip(delta) {
            match p {
                HeadParam::CameraX => d.camera_m.x = *v,
                HeadParam::CameraY => d.camera_m.y = *v,
                HeadParam::CameraZ => d.camera_m.z = *v,
                HeadParam::AxisX => d.axis_rad[0] = *v,
                HeadParam::AxisY => d.axis_rad[1] = *v,
                HeadParam::ImageRotation => {}
                HeadParam::LaserX => d.laser_m.x = *v,
                HeadParam::LaserY => d.laser_m.y = *v,
                HeadParam::LaserZero => d.laser_zero_m = *v,
                HeadParam::Magnification => d.magnification = *v,
            }
        }
        d
    }

    /// Where point `point` of the head is, given its nominal place (flange
    /// frame, m).
    pub fn point(&self, point: usize, nominal_m: &Vector3<f64>) -> Vector3<f64> {
        match point {
            0 => nominal_m + self.camera_m,
            1 => nominal_m + self.laser_m,
            _ => *nominal_m,
        }
    }

    /// What the head adds to a row's predicted value beyond its point's
    /// position: the tilted axis' shift (`h_m` the camera point's height
    /// over the reference), the lasers' zero, the magnification's share of
    /// the image part. `r`: the flange's rotation; `axes`: the rows'
    /// measurement axes.
    pub fn extra(
        &self,
        row: (usize, Component, f64),
        r: &Matrix3<f64>,
        axes: &Matrix3<f64>,
        h_m: f64,
    ) -> f64 {
        let (point, component, image_m) = row;
        let c = component.index();
        match point {
            0 => {
                let tilt =
                    axes.tr_mul(&(r * Vector3::new(self.axis_rad[0], self.axis_rad[1], 0.0)));
                h_m * tilt[c] + self.magnification * image_m
            }
            1 if component == Component::Z => self.laser_zero_m,
            _ => 0.0,
        }
    }
}

/// The columns of the head unknowns `params` for one row (its point,
/// component and image part), written into `out` (one per unknown).
pub(crate) fn head_columns(
    params: &[HeadParam],
    row: (usize, Component, f64),
    r: &Matrix3<f64>,
    axes: &Matrix3<f64>,
    h_m: f64,
    out: &mut [f64],
) {
    let (point, component, image_m) = row;
    let c = component.index();
    let along = |e: Vector3<f64>| axes.tr_mul(&(r * e))[c];
    for (o, p) in out.iter_mut().zip(params) {
        *o = match (point, p) {
            (0, HeadParam::CameraX) | (1, HeadParam::LaserX) => along(Vector3::x()),
            (0, HeadParam::CameraY) | (1, HeadParam::LaserY) => along(Vector3::y()),
            (0, HeadParam::CameraZ) => along(Vector3::z()),
            (0, HeadParam::AxisX) => h_m * along(Vector3::x()),
            (0, HeadParam::AxisY) => h_m * along(Vector3::y()),
            (0, HeadParam::Magnification) => image_m,
            (1, HeadParam::LaserZero) if component == Component::Z => 1.0,
            _ => 0.0,
        };
    }
}

/// A selection of head unknowns from names: `head` for all of them, or
/// their names; the message names what is not one.
pub fn parse_head(items: &[&str]) -> Result<Vec<HeadParam>, String> {
    let mut out: Vec<HeadParam> = Vec::new();
    for item in items {
        let add: Vec<HeadParam> = if *item == "head" {
            HeadParam::ALL.to_vec()
        } else {
            vec![HeadParam::parse(item).ok_or_else(|| {
                format!(
                    "`{item}` is not a head unknown (head, {})",
                    HeadParam::ALL.map(|p| p.name()).join(", ")
                )
            })?]
        };
        for p in add {
            if !out.contains(&p) {
                out.push(p);
            }
        }
    }
    // Column order is the fixed one, whatever the order given.
    out.sort_by_key(|p| HeadParam::ALL.iter().position(|q| q == p));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::frame::{rot_x, rot_z};

    #[test]
    fn names_round_trip_and_parse_groups() {
        for p in HeadParam::ALL {
            assert_eq!(HeadParam::parse(p.name()), Some(p));
        }
        assert_eq!(parse_head(&["head"]).unwrap(), HeadParam::ALL.to_vec());
        assert_eq!(
            parse_head(&["axis_y", "camera_x", "axis_y"]).unwrap(),
            vec![HeadParam::CameraX, HeadParam::AxisY]
        );
        let e = parse_head(&["camera_w"]).unwrap_err();
        assert!(e.contains("camera_w") && e.contains("laser_zero"), "{e}");
    }

    #[test]
    fn columns_are_the_derivatives_of_the_shifts() {
        // The extra term and the shifted point, differenced in each unknown,
        // against the columns.
        let r = rot_z(0.4) * rot_x(3.1);
        let axes = rot_x(0.2);
        let nominal = [Vector3::new(0.0, 0.0, 0.2), Vector3::new(0.0, 0.025, 0.2)];
        let h_m = 3e-4;
        let image_m = -2.5e-4;
        let value = |params: &[HeadParam], delta: &[f64], point: usize, c: Component| {
            let d = HeadDelta::new(params, delta);
            axes.tr_mul(&(r * d.point(point, &nominal[point])))[c.index()]
                + d.extra((point, c, image_m), &r, &axes, h_m)
        };
        let params = HeadParam::ALL;
        let mut col = vec![0.0; params.len()];
        for point in 0..2 {
            for c in Component::POSITION {
                head_columns(&params, (point, c, image_m), &r, &axes, h_m, &mut col);
                for j in 0..params.len() {
                    let step = 1e-6;
                    let mut plus = vec![0.0; params.len()];
                    plus[j] = step;
                    let mut minus = plus.clone();
                    minus[j] = -step;
                    let fd = (value(&params, &plus, point, c) - value(&params, &minus, point, c))
                        / (2.0 * step);
                    assert!(
                        (fd - col[j]).abs() < 1e-9,
                        "{} point {point} {c:?}: {} vs {fd}",
                        params[j].name(),
                        col[j]
                    );
                }
            }
        }
        // The image's rotation never moves a row.
        head_columns(
            &[HeadParam::ImageRotation],
            (0, Component::X, image_m),
            &r,
            &axes,
            h_m,
            &mut col[..1],
        );
        assert_eq!(col[0].to_bits(), 0f64.to_bits());
    }
}
