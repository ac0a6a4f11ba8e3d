//! The measuring head's own geometry as unknowns beside the robot's: the
//! camera point, the optical axis' tilt, the image's rotation, each
//! laser's spot and zero, and the magnification.
//!
//! Rows name their point: point 0 is the camera point (x, y rows from the
//! frames), point 1 the lasers' mean spot (the steps' z rows), point 2 + k
//! laser k's spot (the series' z rows, one per laser: [`laser_point`]).
//! How each unknown moves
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
//! - `laserK_x/y` (m, flange frame; K from 1): laser K's spot moves by
//!   `R·e`, the lasers' mean spot by `R·e/n` for a head of n lasers.
//! - `laserK_zero` (m): laser K's zero, added to every z reading of it
//!   (`1/n` of it to the mean's).
//! - `magnification` (relative): the true magnification over the measured
//!   one, minus 1. The image part of a reading (`RelativeRow::image_m`)
//!   scales with it.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::robot::jacobian::pose_columns;
use crate::robot::{Component, Frames, ParamSet, Robot};

/// One unknown of the head.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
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
    /// Laser k's (from 0) spot x in the flange frame (m).
    LaserX(u8),
    /// Laser k's spot y (m).
    LaserY(u8),
    /// Laser k's zero offset (m).
    LaserZero(u8),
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
    /// Every head unknown of a head of `lasers` lasers (at most
    /// [`MAX_LASERS`]), in column order: the camera's, each laser's spot
    /// and zero, the magnification.
    pub fn all(lasers: usize) -> Vec<HeadParam> {
        let mut v = vec![
            HeadParam::CameraX,
            HeadParam::CameraY,
            HeadParam::CameraZ,
            HeadParam::AxisX,
            HeadParam::AxisY,
            HeadParam::ImageRotation,
        ];
        for k in 0..lasers.min(MAX_LASERS) as u8 {
            v.extend([
                HeadParam::LaserX(k),
                HeadParam::LaserY(k),
                HeadParam::LaserZero(k),
            ]);
        }
        v.push(HeadParam::Magnification);
        v
    }

    /// The name used in files and on the command line (`laser1_x` for
    /// the first laser's spot x).
    pub fn name(self) -> &'static str {
        let laser = |k: u8, i: usize| LASER_NAMES.get(usize::from(k)).map_or("laser?", |n| n[i]);
        match self {
            HeadParam::CameraX => "camera_x",
            HeadParam::CameraY => "camera_y",
            HeadParam::CameraZ => "camera_z",
            HeadParam::AxisX => "axis_x",
            HeadParam::AxisY => "axis_y",
            HeadParam::ImageRotation => "image_rotation",
            HeadParam::LaserX(k) => laser(k, 0),
            HeadParam::LaserY(k) => laser(k, 1),
            HeadParam::LaserZero(k) => laser(k, 2),
            HeadParam::Magnification => "magnification",
        }
    }

    /// The unknown of that name.
    pub fn parse(name: &str) -> Option<HeadParam> {
        HeadParam::all(MAX_LASERS)
            .into_iter()
            .find(|p| p.name() == name)
    }

    /// The laser it belongs to (from 0), if it is a laser's.
    pub fn laser(self) -> Option<usize> {
        match self {
            HeadParam::LaserX(k) | HeadParam::LaserY(k) | HeadParam::LaserZero(k) => {
                Some(usize::from(k))
            }
            _ => None,
        }
    }

    /// Its unit.
    pub fn unit(self) -> HeadUnit {
        match self {
            HeadParam::CameraX
            | HeadParam::CameraY
            | HeadParam::CameraZ
            | HeadParam::LaserX(_)
            | HeadParam::LaserY(_)
            | HeadParam::LaserZero(_) => HeadUnit::Length,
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
            HeadParam::LaserZero(_) => Some(
                "it adds the same to every height its laser reads along a line, which that laser's offset takes; only an absolute height shows it (the reading with its spot on a surface at a known distance from the camera's focus): a gauge block of known height shows the laser's scale, not its zero, which drops out of the difference",
            ),
            _ => None,
        }
    }
}

impl From<HeadParam> for String {
    fn from(p: HeadParam) -> String {
        p.name().to_string()
    }
}

impl TryFrom<String> for HeadParam {
    type Error = String;
    fn try_from(name: String) -> Result<HeadParam, String> {
        HeadParam::parse(&name).ok_or_else(|| format!("`{name}` is not a head unknown"))
    }
}

/// Typical relative error of the magnification a calibration looks for.
pub const TYPICAL_MAGNIFICATION: f64 = 1e-4;

/// The most lasers a head may carry: the two a manifest's head has
/// ([`crate::campaign::Head::check`]).
pub const MAX_LASERS: usize = 2;

/// The laser unknowns' names, per laser: spot x, spot y, zero.
const LASER_NAMES: [[&str; 3]; MAX_LASERS] = [
    ["laser1_x", "laser1_y", "laser1_zero"],
    ["laser2_x", "laser2_y", "laser2_zero"],
];

/// The point (index into the problem's points) of laser `k`'s spot (from
/// 0): after the camera point and the lasers' mean spot.
pub fn laser_point(k: usize) -> usize {
    2 + k
}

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
    /// The head's lasers, whose mean spot point 1 is (at least 1).
    pub lasers: usize,
    /// Each laser's spot shift (flange frame, m; z unused).
    pub laser_m: [Vector3<f64>; MAX_LASERS],
    /// Each laser's zero (m).
    pub laser_zero_m: [f64; MAX_LASERS],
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
            lasers: 1,
            laser_m: [Vector3::zeros(); MAX_LASERS],
            laser_zero_m: [0.0; MAX_LASERS],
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
                // A laser the head cannot have moves nothing (parsing
                // gives none; wrapping it onto another would be wrong).
                HeadParam::LaserX(k) => {
                    if let Some(s) = d.laser_m.get_mut(usize::from(*k)) {
                        s.x = *v;
                    }
                }
                HeadParam::LaserY(k) => {
                    if let Some(s) = d.laser_m.get_mut(usize::from(*k)) {
                        s.y = *v;
                    }
                }
                HeadParam::LaserZero(k) => {
                    if let Some(z) = d.laser_zero_m.get_mut(usize::from(*k)) {
                        *z = *v;
                    }
                }
                HeadParam::Magnification => d.magnification = *v,
            }
        }
        d
    }

    /// The same values on a head of `lasers` lasers (at least 1, at most
    /// [`MAX_LASERS`]): the mean spot is theirs.
    pub fn with_lasers(self, lasers: usize) -> HeadDelta {
        HeadDelta {
            lasers: lasers.clamp(1, MAX_LASERS),
            ..self
        }
    }

    /// The lasers' mean spot shift (flange frame, m) and mean zero (m).
    fn mean_laser(&self) -> (Vector3<f64>, f64) {
        let n = self.lasers.clamp(1, MAX_LASERS);
        let spot: Vector3<f64> = self.laser_m[..n].iter().sum();
        let zero: f64 = self.laser_zero_m[..n].iter().sum();
        (spot / n as f64, zero / n as f64)
    }

    /// Where point `point` of the head is, given its nominal place (flange
    /// frame, m). Points from 2 on are the lasers' spots
    /// ([`laser_point`]): a problem holds no other points.
    pub fn point(&self, point: usize, nominal_m: &Vector3<f64>) -> Vector3<f64> {
        match point {
            0 => nominal_m + self.camera_m,
            1 => nominal_m + self.mean_laser().0,
            k => nominal_m + self.laser_m.get(k - 2).copied().unwrap_or_default(),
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
            1 if component == Component::Z => self.mean_laser().1,
            k if component == Component::Z => self.laser_zero_m.get(k - 2).copied().unwrap_or(0.0),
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
    // A laser's share of the row: all of its own spot's, 1/n of the mean's.
    let n = head.lasers.clamp(1, MAX_LASERS);
    let share = |k: usize| match point {
        1 if k < n => 1.0 / n as f64,
        p if p >= 2 && p - 2 == k => 1.0,
        _ => 0.0,
    };
    for (o, p) in out.iter_mut().zip(params) {
        *o = match (point, p) {
            (0, HeadParam::CameraX) => along(Vector3::x()),
            (0, HeadParam::CameraY) => along(Vector3::y()),
            (0, HeadParam::CameraZ) => along(Vector3::z()),
            (0, HeadParam::AxisX) => tilted(Vector3::x()),
            (0, HeadParam::AxisY) => tilted(Vector3::y()),
            (0, HeadParam::Magnification) => image_m,
            (_, HeadParam::LaserX(k)) => share(usize::from(*k)) * along(Vector3::x()),
            (_, HeadParam::LaserY(k)) => share(usize::from(*k)) * along(Vector3::y()),
            (_, HeadParam::LaserZero(k)) if component == Component::Z => share(usize::from(*k)),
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

/// A selection of head unknowns from names: `head` for all of them (the
/// lasers' for [`MAX_LASERS`] lasers, which [`for_head`] fits to the
/// head), or their names; the message names what is not one.
pub fn parse_head(items: &[&str]) -> Result<Vec<HeadParam>, String> {
    let all = HeadParam::all(MAX_LASERS);
    let mut out: Vec<HeadParam> = Vec::new();
    for item in items {
        let add: Vec<HeadParam> = if *item == "head" {
            all.clone()
        } else {
            vec![HeadParam::parse(item).ok_or_else(|| {
                // The lasers' mean spot's old names, now per laser.
                let per_laser = (item.strip_prefix("laser_"))
                    .map(|w| format!(" (now per laser: laser1_{w}, laser2_{w})"))
                    .unwrap_or_default();
                let names: Vec<&str> = all.iter().map(|p| p.name()).collect();
                format!(
                    "`{item}` is not a head unknown{per_laser} (head, {})",
                    names.join(", ")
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
    out.sort_by_key(|p| all.iter().position(|q| q == p));
    Ok(out)
}

/// The selection `params` ([`parse_head`]) for a head of `lasers` lasers:
/// where every laser's unknowns were asked for (`head`), those of lasers
/// the head does not have are dropped; a laser named that the head does
/// not have is an error naming it.
pub fn for_head(params: &[HeadParam], lasers: usize) -> Result<Vec<HeadParam>, String> {
    let every = (HeadParam::all(MAX_LASERS).iter())
        .filter(|p| p.laser().is_some())
        .all(|p| params.contains(p));
    if !every
        && let Some(p) = params
            .iter()
            .find(|p| p.laser().is_some_and(|k| k >= lasers))
    {
        return Err(format!(
            "{}: the head has {lasers} laser{}",
            p.name(),
            if lasers == 1 { "" } else { "s" }
        ));
    }
    Ok((params.iter())
        .filter(|p| p.laser().is_none_or(|k| k < lasers))
        .copied()
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::frame::{rot_x, rot_z};

    #[test]
    fn names_round_trip_and_parse_groups() {
        let all = HeadParam::all(MAX_LASERS);
        assert_eq!(all.len(), 7 + 3 * MAX_LASERS);
        for p in &all {
            assert_eq!(HeadParam::parse(p.name()), Some(*p));
            let json = serde_json::to_string(p).unwrap();
            assert_eq!(json, format!("\"{}\"", p.name()));
            assert_eq!(serde_json::from_str::<HeadParam>(&json).unwrap(), *p);
        }
        assert_eq!(HeadParam::LaserZero(1).name(), "laser2_zero");
        assert_eq!(parse_head(&["head"]).unwrap(), all);
        assert_eq!(
            parse_head(&["laser2_y", "axis_y", "camera_x", "axis_y"]).unwrap(),
            vec![HeadParam::CameraX, HeadParam::AxisY, HeadParam::LaserY(1)]
        );
        let e = parse_head(&["camera_w"]).unwrap_err();
        assert!(e.contains("camera_w") && e.contains("laser2_zero"), "{e}");
        let e = parse_head(&["laser_zero"]).unwrap_err();
        assert!(e.contains("now per laser: laser1_zero, laser2_zero"), "{e}");
        // `head` fits the head's lasers; a laser it lacks, named, is refused.
        assert_eq!(for_head(&all, 1).unwrap(), HeadParam::all(1));
        let second = parse_head(&["camera_x", "laser2_zero"]).unwrap();
        let e = for_head(&second, 1).unwrap_err();
        assert!(e.contains("laser2_zero") && e.contains("1 laser"), "{e}");
        assert_eq!(for_head(&second, 2).unwrap(), second);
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
        // Camera point, the lasers' mean spot, the two lasers' spots.
        let nominal = [
            Vector3::new(0.0, 0.0, 0.2),
            Vector3::new(0.0, 0.025, 0.2),
            Vector3::new(-0.03, 0.025, 0.2),
            Vector3::new(0.03, 0.025, 0.2),
        ];
        let h_m = 3e-4;
        let image_m = -2.5e-4;
        let value = |params: &[HeadParam], delta: &[f64], point: usize, c: Component| {
            let d = HeadDelta::new(params, delta).with_lasers(2);
            axes.tr_mul(&(r * d.point(point, &nominal[point])))[c.index()]
                + d.extra((point, c, image_m), &r, &axes, h_m)
        };
        let params = HeadParam::all(2);
        let mut col = vec![0.0; params.len()];
        // Columns at a head already off: the lean's derivative is not
        // constant.
        let at: Vec<f64> = (params.iter().enumerate())
            .map(|(j, p)| (0.3 + 0.1 * j as f64) * p.typical())
            .collect();
        let head = HeadDelta::new(&params, &at).with_lasers(2);
        // The mean spot is the two spots' mean.
        let mean = (head.point(2, &nominal[2]) + head.point(3, &nominal[3])) / 2.0;
        assert!((head.point(1, &nominal[1]) - mean).norm() < 1e-15);
        for point in 0..nominal.len() {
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
