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
//!   camera images where its axis meets the ruler: with the camera point
//!   `h` above the ruler's plane and the axis `v = Aᵀ·R·(axis_x, axis_y, 1)`,
//!   at `−h·v/v_z` from the camera point ([`lean`]); `h` is the camera
//!   point's height over its height where the ruler was focused (the
//!   line's first frame: `Series::focus_q_rad`, else the series' first
//!   frame; a step without `RelativeStep::focus_q_rad` measures its points
//!   themselves, with no lean). The flange's own tilt leans the
//!   axis too (a defocused, tilted view of the rich design reads up to
//!   0.4 µm along a line from it), so the lean is taken whole, with the
//!   robot's columns of it where the series are built.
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

use crate::robot::jacobian::pose_columns;
use crate::robot::{Component, Frames, ParamSet, Robot};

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
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HeadDelta {
    /// The controller's flange in the last DH frame {n} (rotation): the
    /// optical axis and its tilt are the flange's, the head's points are
    /// given in {n} (identity when the flange is {n}).
    pub flange_r: Matrix3<f64>,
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

impl Default for HeadDelta {
    /// The head as described, on a flange that is {n}.
    fn default() -> Self {
        HeadDelta {
            flange_r: Matrix3::identity(),
            camera_m: Vector3::zeros(),
            axis_rad: [0.0; 2],
            laser_m: Vector3::zeros(),
            laser_zero_m: 0.0,
            magnification: 0.0,
        }
    }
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

    /// The same values on a flange turned by `flange_r` in {n}.
    pub fn on_flange(self, flange_r: Matrix3<f64>) -> HeadDelta {
        HeadDelta { flange_r, ..self }
    }

    /// A flange-frame direction `e` turned into the rows' axes: `Aᵀ·R·F·e`
    /// for {n}'s rotation `r`, the flange's `F` and the rows' axes `axes`.
    fn flange_dir(&self, r: &Matrix3<f64>, axes: &Matrix3<f64>, e: Vector3<f64>) -> Vector3<f64> {
        axes.tr_mul(&(r * (self.flange_r * e)))
    }

    /// The optical axis in the rows' axes, not normalised:
    /// `Aᵀ·R·F·(axis_x, axis_y, 1)` for {n}'s rotation `r`, the flange's
    /// `F` and the rows' axes `axes`.
    pub fn optical_axis(&self, r: &Matrix3<f64>, axes: &Matrix3<f64>) -> Vector3<f64> {
        let a = Vector3::new(self.axis_rad[0], self.axis_rad[1], 1.0);
        self.flange_dir(r, axes, a)
    }

    /// What the head adds to a row's predicted value beyond its point's
    /// position: the axis' lean from the camera point to the point imaged
    /// (`h_m` the camera point's height over the reference), the lasers'
    /// zero, the magnification's share of the image part. `r`: the
    /// flange's rotation; `axes`: the rows' measurement axes.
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
            0 => lean(&self.optical_axis(r, axes), h_m)[c] + self.magnification * image_m,
            1 if component == Component::Z => self.laser_zero_m,
            _ => 0.0,
        }
    }
}

/// An optical axis this close to the ruler's plane (|v_z| of a unit-ish
/// `v`) images nothing: no frame sees the ruler edge-on, and the lean is
/// taken as zero rather than divided by it.
const EDGE_ON: f64 = 1e-6;

/// Where a camera `h_m` (m) above the plane it was focused on images,
/// from its camera point along its optical axis `v` (rows' axes, z the
/// plane's normal): `−h·v/v_z` (m; its x and y are read).
pub(crate) fn lean(v: &Vector3<f64>, h_m: f64) -> Vector3<f64> {
    if v.z.abs() < EDGE_ON {
        return Vector3::zeros();
    }
    -h_m / v.z * v
}

/// The change of [`lean`] when the height changes by `dh` (m) and the
/// axis by `dv` (first order).
pub(crate) fn lean_change(v: &Vector3<f64>, h_m: f64, dh: f64, dv: &Vector3<f64>) -> Vector3<f64> {
    if v.z.abs() < EDGE_ON {
        return Vector3::zeros();
    }
    -(dh * v + h_m * dv) / v.z + (h_m * dv.z / (v.z * v.z)) * v
}

/// The columns of the head unknowns `params` for one row (its point,
/// component and image part) of a head as `head`, written into `out` (one
/// per unknown).
pub(crate) fn head_columns(
    params: &[HeadParam],
    (head, row): (&HeadDelta, (usize, Component, f64)),
    r: &Matrix3<f64>,
    axes: &Matrix3<f64>,
    h_m: f64,
    out: &mut [f64],
) {
    let (point, component, image_m) = row;
    let c = component.index();
    let turned = |e: Vector3<f64>| axes.tr_mul(&(r * e));
    let along = |e: Vector3<f64>| turned(e)[c];
    let v = head.optical_axis(r, axes);
    let tilted = |e: Vector3<f64>| lean_change(&v, h_m, 0.0, &head.flange_dir(r, axes, e))[c];
    for (o, p) in out.iter_mut().zip(params) {
        *o = match (point, p) {
            (0, HeadParam::CameraX) | (1, HeadParam::LaserX) => along(Vector3::x()),
            (0, HeadParam::CameraY) | (1, HeadParam::LaserY) => along(Vector3::y()),
            (0, HeadParam::CameraZ) => along(Vector3::z()),
            (0, HeadParam::AxisX) => tilted(Vector3::x()),
            (0, HeadParam::AxisY) => tilted(Vector3::y()),
            (0, HeadParam::Magnification) => image_m,
            (1, HeadParam::LaserZero) if component == Component::Z => 1.0,
            _ => 0.0,
        };
    }
}

/// What the camera point's unknowns add to a camera row's columns `out`
/// through the lean: moving the point on the flange (rotation `r` here,
/// `r0` at the focus) changes its height over the focus. `axis`: the
/// optical axis (rows' axes `axes`); `c`: the row's component; `h_m`: the
/// height over the focus.
pub(crate) fn camera_lean_columns(
    params: &[HeadParam],
    (axis, c): (&Vector3<f64>, usize),
    (r, axes, h_m): (&Matrix3<f64>, &Matrix3<f64>, f64),
    r0: &Matrix3<f64>,
    out: &mut [f64],
) {
    let rise = |e: Vector3<f64>| axes.tr_mul(&(r * e)).z - axes.tr_mul(&(r0 * e)).z;
    for (o, p) in out.iter_mut().zip(params) {
        let e = match p {
            HeadParam::CameraX => Vector3::x(),
            HeadParam::CameraY => Vector3::y(),
            HeadParam::CameraZ => Vector3::z(),
            _ => continue,
        };
        *o += lean_change(axis, h_m, rise(e), &Vector3::zeros())[c];
    }
}

/// The camera point at one frame: its height (m, rows' axes) and, per
/// robot unknown, its move and the flange's turn (rows' axes).
#[derive(Default)]
pub(crate) struct CameraColumns {
    pub height_m: f64,
    pub cols: Vec<Vector3<f64>>,
    turns: Vec<Vector3<f64>>,
}

impl CameraColumns {
    pub fn new(
        robot: &Robot,
        frames: &Frames,
        c: &Vector3<f64>,
        set: &ParamSet,
        axes: &Matrix3<f64>,
    ) -> CameraColumns {
        let mut cols = vec![Vector3::zeros(); set.len()];
        let mut turns = cols.clone();
        pose_columns(robot, frames, c, set, |k, dp, w| {
            cols[k] = axes.tr_mul(&dp);
            turns[k] = axes.tr_mul(&w);
        });
        let height_m = axes.tr_mul(&frames.frames[robot.dof()].point(c)).z;
        CameraColumns {
            height_m,
            cols,
            turns,
        }
    }

    /// The columns of the point imaged: the camera point's, plus the lean's
    /// change as the unknown moves the height over the focus (whose columns
    /// are `focus_dz`) and turns the optical axis `axis` (rows' axes), `h_m`
    /// above the focus.
    pub fn with_lean(&self, axis: &Vector3<f64>, h_m: f64, focus_dz: &[f64]) -> Vec<Vector3<f64>> {
        (self.cols.iter().zip(&self.turns).enumerate())
            .map(|(k, (col, turn))| {
                let dz0 = focus_dz.get(k).copied().unwrap_or(0.0);
                col + lean_change(axis, h_m, col.z - dz0, &turn.cross(axis))
            })
            .collect()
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
    fn lean_is_where_the_axis_meets_the_plane() {
        // A camera point 0.3 mm above a plane through the origin with
        // normal z, looking down a tilted axis: the ray's intersection
        // with the plane, solved here from the ray's parameter.
        let h = 3e-4;
        let c = Vector3::new(0.01, -0.02, h);
        let v = Vector3::new(2e-3, -1e-3, -1.0);
        let t = -c.z / v.z;
        let hit = c + t * v;
        let l = lean(&v, h);
        assert!((c + l - hit).norm() < 1e-15, "{:?} vs {:?}", c + l, hit);
        // Its change against a central difference in the height and axis.
        let (dh, dv) = (1e-5, Vector3::new(3e-4, 2e-4, 5e-4));
        let fd =
            (lean(&(v + 1e-3 * dv), h + 1e-3 * dh) - lean(&(v - 1e-3 * dv), h - 1e-3 * dh)) / 2e-3;
        let d = lean_change(&v, h, dh, &dv);
        assert!((fd - d).norm() < 1e-14, "{d:?} vs {fd:?}");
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
        // Columns at a head already off: the lean's derivative is not
        // constant.
        let at: Vec<f64> = params.iter().map(|p| 0.3 * p.typical()).collect();
        let head = HeadDelta::new(&params, &at);
        for point in 0..2 {
            for c in Component::POSITION {
                head_columns(
                    &params,
                    (&head, (point, c, image_m)),
                    &r,
                    &axes,
                    h_m,
                    &mut col,
                );
                for j in 0..params.len() {
                    let step = 1e-6;
                    let (mut plus, mut minus) = (at.clone(), at.clone());
                    plus[j] += step;
                    minus[j] -= step;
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
            (&head, (0, Component::X, image_m)),
            &r,
            &axes,
            h_m,
            &mut col[..1],
        );
        assert_eq!(col[0].to_bits(), 0f64.to_bits());
    }
}
