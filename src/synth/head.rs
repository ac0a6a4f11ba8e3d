//! The measuring head as built against the head the manifest describes: a
//! synthetic campaign may render its frames and read its lasers from a
//! head whose camera point, optical axis, image rotation, laser spots and
//! laser zeros differ from the manifest's ([`HeadErrors`]), so that the
//! measurement meets a head it does not know exactly.
//!
//! The camera sees the point where its optical axis, through the camera
//! point, meets the ruler's plane ([`imaged_point`]); its image axes are
//! the manifest's turned with the optical axis and then about it
//! ([`CameraAxes`]).

use nalgebra::{Rotation3, Unit, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::campaign::Head;

/// Largest length error accepted (µm): beyond 10 mm it is another head.
pub const MAX_LENGTH_ERROR_UM: f64 = 10_000.0;

/// Largest angle error accepted (mrad).
pub const MAX_ANGLE_ERROR_MRAD: f64 = 100.0;

/// How the actual head differs from the manifest's; all zero by default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadErrors {
    /// Actual minus nominal camera point, flange frame {6} (µm).
    pub camera_point_um: [f64; 3],
    /// The actual optical axis' x and y components in the flange frame
    /// (mrad): the axis is normalize([x·1e-3, y·1e-3, 1]) where the
    /// manifest's is the flange's +z.
    pub optical_axis_mrad: [f64; 2],
    /// The image's u and v axes turned by this angle about the actual
    /// optical axis, right hand (mrad).
    pub image_rotation_mrad: f64,
    /// Per laser, its spot's x and y offset in the flange frame (µm); empty:
    /// none.
    pub laser_spot_um: Vec<[f64; 2]>,
    /// Per laser, an offset added to every reading (µm): the sensor reads
    /// h + zero where the manifest's description gives h. Empty: none.
    pub laser_zero_um: Vec<f64>,
}

impl HeadErrors {
    /// Every length error (camera point x, y, z; each laser's spot x, y;
    /// each laser's zero) ±`length_um` and every angle error (optical
    /// axis x, y; image rotation) ±`angle_mrad`, for a head of `lasers`
    /// lasers. The signs come from their own random stream seeded by
    /// `seed`, drawn in this order: camera point x, y, z; optical axis x, y;
    /// image rotation; per laser spot x, y; per laser zero. A sign is drawn
    /// for every entry whatever the magnitudes, and no other random number
    /// of the campaign comes from this stream.
    pub fn seeded(seed: u64, lasers: usize, length_um: f64, angle_mrad: f64) -> HeadErrors {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4ead_e220_5167_0b5e);
        let mut signed = |m: f64| {
            if rng.random_bool(0.5) && m != 0.0 {
                -m
            } else {
                m
            }
        };
        let camera_point_um = [(); 3].map(|()| signed(length_um));
        let optical_axis_mrad = [(); 2].map(|()| signed(angle_mrad));
        let image_rotation_mrad = signed(angle_mrad);
        let laser_spot_um = (0..lasers)
            .map(|_| [(); 2].map(|()| signed(length_um)))
            .collect();
        let laser_zero_um = (0..lasers).map(|_| signed(length_um)).collect();
        HeadErrors {
            camera_point_um,
            optical_axis_mrad,
            image_rotation_mrad,
            laser_spot_um,
            laser_zero_um,
        }
    }

    /// Checks the errors for a head of `lasers` lasers; the message names
    /// the field.
    pub fn check(&self, lasers: usize) -> Result<(), String> {
        let within = |v: f64, max: f64| v.is_finite() && v.abs() <= max;
        let lengths = [
            ("camera_point_um", self.camera_point_um.to_vec()),
            ("laser_spot_um", self.laser_spot_um.concat()),
            ("laser_zero_um", self.laser_zero_um.clone()),
        ];
        for (name, v) in lengths {
            if !v.iter().all(|&x| within(x, MAX_LENGTH_ERROR_UM)) {
                return Err(format!(
                    "head_errors.{name}: every entry must be a number within ±{MAX_LENGTH_ERROR_UM} µm"
                ));
            }
        }
        let angles = self
            .optical_axis_mrad
            .iter()
            .chain([&self.image_rotation_mrad]);
        if !angles.into_iter().all(|&a| within(a, MAX_ANGLE_ERROR_MRAD)) {
            return Err(format!(
                "head_errors: optical_axis_mrad and image_rotation_mrad must be numbers within ±{MAX_ANGLE_ERROR_MRAD} mrad"
            ));
        }
        for (name, n) in [
            ("laser_spot_um", self.laser_spot_um.len()),
            ("laser_zero_um", self.laser_zero_um.len()),
        ] {
            if n != 0 && n != lasers {
                return Err(format!(
                    "head_errors.{name}: {n} entries for a head of {lasers} lasers (give one per laser, or none)"
                ));
            }
        }
        Ok(())
    }
}

/// A camera's axes in the flange frame (unit vectors): image u (right),
/// image v (down) and the optical axis, which both are perpendicular to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraAxes {
    /// The image's u axis.
    pub u_f: Vector3<f64>,
    /// The image's v axis.
    pub v_f: Vector3<f64>,
    /// The optical axis (its sign does not matter: the camera sees where
    /// the axis' line meets the ruler's plane).
    pub axis_f: Vector3<f64>,
}

impl CameraAxes {
    /// The axes a head describes: its u and v, the optical axis the
    /// flange's +z (as [`Head::check`] requires).
    pub fn of_head(head: &Head) -> CameraAxes {
        CameraAxes {
            u_f: Vector3::from(head.camera_u_axis),
            v_f: Vector3::from(head.camera_v_axis),
            axis_f: Vector3::z(),
        }
    }

    /// The axes with the optical axis at normalize([ax, ay, 1]) (`ax`,
    /// `ay` in rad): u and v turned with it by the smallest rotation that
    /// takes +z to it, then by `rotation_rad` about it (right hand).
    /// `None` when the numbers are not finite.
    pub fn tilted(&self, [ax, ay]: [f64; 2], rotation_rad: f64) -> Option<CameraAxes> {
        let axis = Vector3::new(ax, ay, 1.0).try_normalize(0.0)?;
        if !(axis.iter().all(|v| v.is_finite()) && rotation_rad.is_finite()) {
            return None;
        }
        let turn = Rotation3::from_axis_angle(&Unit::new_unchecked(axis), rotation_rad)
            * Rotation3::rotation_between(&Vector3::z(), &axis)?;
        Some(CameraAxes {
            u_f: turn * self.u_f,
            v_f: turn * self.v_f,
            axis_f: axis,
        })
    }
}

/// Where the line through `point_m` along `dir` meets the plane through
/// `origin_m` with normal `normal` (m, any common frame); `None` when the
/// line runs along the plane.
pub fn imaged_point(
    point_m: &Vector3<f64>,
    dir: &Vector3<f64>,
    origin_m: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let across = dir.dot(normal);
    if across.abs() < 1e-9 * dir.norm() * normal.norm() || !across.is_finite() {
        return None;
    }
    let s = -(point_m - origin_m).dot(normal) / across;
    Some(point_m + dir * s)
}

/// The head as built: the manifest's with the errors.
#[derive(Clone, Debug, PartialEq)]
pub struct ActualHead {
    /// The actual head in the manifest's format: camera point and laser
    /// spots moved, the image axes tilted and turned, each laser's
    /// `offset_mm` the manifest's minus its zero offset (the volts the
    /// manifest's description reads as h + zero are, for this one, the
    /// true h). Its image axes need not pass [`Head::check`], which wants
    /// the optical axis along the flange's z.
    pub head: Head,
    /// The actual camera's axes (flange frame).
    pub axes: CameraAxes,
    /// Per laser, the zero offset added to its reading (mm).
    pub zero_mm: Vec<f64>,
}

impl ActualHead {
    /// The manifest's head `nominal` with `errors`; the message names what
    /// is wrong. With no errors it is `nominal` exactly.
    pub fn new(nominal: &Head, errors: &HeadErrors) -> Result<ActualHead, String> {
        errors.check(nominal.lasers.len())?;
        let nominal_axes = CameraAxes::of_head(nominal);
        // The manifest's own tilt, if it states one, and the error on it.
        let tilt_mrad = [0, 1].map(|k| nominal.optical_axis_mrad[k] + errors.optical_axis_mrad[k]);
        let angles = [tilt_mrad[0], tilt_mrad[1], errors.image_rotation_mrad];
        let axes = if angles.iter().all(|a| *a == 0.0) {
            nominal_axes
        } else {
            nominal_axes
                .tilted(
                    tilt_mrad.map(|a| a * 1e-3),
                    errors.image_rotation_mrad * 1e-3,
                )
                .ok_or("head_errors: the optical axis is not a direction")?
        };
        let mut head = nominal.clone();
        for (c, e) in head.camera_point_mm.iter_mut().zip(errors.camera_point_um) {
            *c += e * 1e-3;
        }
        head.camera_u_axis = axes.u_f.into();
        head.camera_v_axis = axes.v_f.into();
        // The tilted axes carry the tilt, the manifest's and the error.
        head.optical_axis_mrad = [0.0; 2];
        for (l, s) in head.lasers.iter_mut().zip(&errors.laser_spot_um) {
            l.position_mm[0] += s[0] * 1e-3;
            l.position_mm[1] += s[1] * 1e-3;
        }
        let zero_mm: Vec<f64> = (0..nominal.lasers.len())
            .map(|i| errors.laser_zero_um.get(i).map_or(0.0, |z| z * 1e-3))
            .collect();
        for (l, z) in head.lasers.iter_mut().zip(&zero_mm) {
            l.offset_mm -= z;
        }
        Ok(ActualHead {
            head,
            axes,
            zero_mm,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::Camera;
    use crate::robot::frame::Frame;
    use crate::synth::campaign::RulerPlacement;
    use nalgebra::{Matrix3, Vector3};

    /// The flange looking down: z₆ along base −z, x₆ along base x.
    fn down() -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
    }

    #[test]
    fn a_tilted_axis_images_the_point_it_meets_the_plane_at() {
        // Camera point h above the plane z = 0.4 m, the flange looking
        // down; the axis (ax, ay, 1) in the flange is (ax, −ay, −1) in the
        // base: it meets the plane h·ax further along x and h·ay back in y.
        let (h, ax, ay) = (0.031, 2e-3, -0.7e-3);
        let p = Vector3::new(0.9, -0.6, 0.4 + h);
        let axes = CameraAxes::of_head(&crate::design::default_head())
            .tilted([ax, ay], 0.0)
            .unwrap();
        let seen = imaged_point(
            &p,
            &(down() * axes.axis_f),
            &Vector3::new(0.3, 0.2, 0.4),
            &Vector3::z(),
        )
        .unwrap();
        let expected = Vector3::new(0.9 + h * ax, -0.6 - h * ay, 0.4);
        assert!((seen - expected).norm() < 1e-15, "{seen} vs {expected}");
        // An axis along the plane sees nothing.
        assert!(imaged_point(&p, &Vector3::x(), &Vector3::zeros(), &Vector3::z()).is_none());
    }

    #[test]
    fn the_image_axes_turn_with_the_axis_by_the_smallest_rotation() {
        // R = I + [k]× + [k]×²/(1 + c), k = z × a, c = z·a: the rotation
        // about z × a taking z to a.
        let (ax, ay, rho) = (3e-3, 1e-3, 2e-3);
        let nominal = CameraAxes::of_head(&crate::design::default_head());
        let t = nominal.tilted([ax, ay], rho).unwrap();
        let a = Vector3::new(ax, ay, 1.0) / (ax * ax + ay * ay + 1.0).sqrt();
        let k = Vector3::z().cross(&a);
        let kx = k.cross_matrix();
        let r = Matrix3::identity() + kx + kx * kx / (1.0 + a.z);
        let (u0, v0) = (r * Vector3::x(), r * Vector3::y());
        // Then turned by ρ about a: u = cos ρ u0 + sin ρ (a × u0).
        let u = u0 * rho.cos() + a.cross(&u0) * rho.sin();
        let v = v0 * rho.cos() + a.cross(&v0) * rho.sin();
        assert!((t.axis_f - a).norm() < 1e-15);
        // nalgebra's rotation from its angle rounds to ~1e-14.

        assert!((t.u_f - u).norm() < 1e-12, "{} vs {u}", t.u_f);
        assert!((t.v_f - v).norm() < 1e-12, "{} vs {v}", t.v_f);
    }

    #[test]
    fn an_image_rotation_turns_the_image_but_not_the_ruler_coordinates() {
        // A ruler along base y in the plane z = 0, body towards −x; the
        // camera point 40 µm above the plane, the flange looking down.
        let ruler = RulerPlacement {
            origin_m: Vector3::new(0.95, -0.8, 0.0),
            along: Vector3::y(),
            into: -Vector3::x(),
            normal: Vector3::z(),
            pitch_m: 1e-3,
            errors: crate::synth::graduations::GraduationErrors {
                sigma_um: 0.0,
                seed: 0,
            },
        };
        let pose = Frame {
            r: down(),
            p: Vector3::new(0.95 + 70e-6, -0.8 + 3.3e-3, 40e-6),
        };
        let camera = Camera::default();
        let nominal = CameraAxes::of_head(&crate::design::default_head());
        let tilt = [1.5e-3, -0.5e-3];
        let rho = 4e-3;
        let v0 = ruler
            .view(&pose, &nominal.tilted(tilt, 0.0).unwrap(), &camera)
            .unwrap();
        let v1 = ruler
            .view(&pose, &nominal.tilted(tilt, rho).unwrap(), &camera)
            .unwrap();
        // The imaged point: 40 µm × tilt from under the camera point.
        let seen = Vector3::new(
            0.95 + 70e-6 + 40e-6 * tilt[0],
            -0.8 + 3.3e-3 - 40e-6 * tilt[1],
            0.0,
        );
        // Its distance to the edge (x = 0.95, µm) and along the ruler from
        // graduation 3's foot, by hand.
        let (to_edge_um, along_um) = ((seen.x - 0.95) * 1e6, (seen.y - (-0.8 + 3e-3)) * 1e6);
        let [pw, ph] = camera.pixel_um();
        let [fw, fh] = camera.field_um();
        // The foot relative to the image centre, in the frame's own ruler
        // axes (t along the edge's image, n = (−t_y, t_x) towards the body).
        let ruler_coords = |v: &View| {
            let d = [
                v.intersection_px[0] * pw - fw / 2.0,
                v.intersection_px[1] * ph - fh / 2.0,
            ];
            let t = [
                v.angle_deg.to_radians().cos(),
                v.angle_deg.to_radians().sin(),
            ];
            (d[0] * t[0] + d[1] * t[1], -d[0] * t[1] + d[1] * t[0], d)
        };
        // Seen from above with v along −y, the body (−x) is on the +90°
        // side of t = −y: the foot is `along_um` ahead on t and `to_edge_um`
        // towards the body (n = −x), up to the tilted view's
        // foreshortening (tilt² ≈ 3e-6 of 300 µm).
        let (t0, n0, _) = ruler_coords(&v0);
        let (t1, n1, _) = ruler_coords(&v1);
        assert!((t0 - along_um).abs() < 1e-3, "{t0} vs {along_um}");
        assert!((n0 - to_edge_um).abs() < 1e-3, "{n0} vs {to_edge_um}");
        // The rotation leaves them as they were.
        assert_eq!([v0.graduation, v1.graduation], [3, 3]);
        assert!(
            (t1 - t0).abs() < 1e-9 && (n1 - n0).abs() < 1e-9,
            "{t1} {n1}"
        );
        // In the image the foot turns by −ρ about the centre (the axes
        // turned by +ρ), and so does the edge's direction.
        let (_, _, d0) = ruler_coords(&v0);
        let (_, _, d1) = ruler_coords(&v1);
        let turn = (d0[0] * d1[1] - d0[1] * d1[0]).atan2(d0[0] * d1[0] + d0[1] * d1[1]);
        assert!((turn + rho).abs() < 1e-9, "{turn}");
        assert!(((v1.angle_deg - v0.angle_deg).to_radians() + rho).abs() < 1e-9);
        assert!((v0.defocus_m - 40e-6).abs() < 1e-15);
        assert!((v1.defocus_m - v0.defocus_m).abs() < 1e-18);
    }

    use crate::synth::campaign::View;

    #[test]
    fn seeded_errors_have_the_magnitudes_and_signs_from_their_own_stream() {
        let e = HeadErrors::seeded(2, 2, 100.0, 1.0);
        let lengths: Vec<f64> = e
            .camera_point_um
            .iter()
            .chain(e.laser_spot_um.iter().flatten())
            .chain(&e.laser_zero_um)
            .copied()
            .collect();
        assert_eq!(lengths.len(), 3 + 4 + 2);
        assert!(lengths.iter().all(|v| (v.abs() - 100.0).abs() < 1e-12));
        let angles = [
            e.optical_axis_mrad[0],
            e.optical_axis_mrad[1],
            e.image_rotation_mrad,
        ];
        assert!(angles.iter().all(|v| (v.abs() - 1.0).abs() < 1e-12));
        // Both signs occur, the same seed gives the same signs, and zero
        // magnitudes are zeros (not −0).
        assert!(lengths.iter().any(|v| *v < 0.0) && lengths.iter().any(|v| *v > 0.0));
        assert_eq!(e, HeadErrors::seeded(2, 2, 100.0, 1.0));
        let z = HeadErrors::seeded(2, 2, 0.0, 0.0);
        assert!(z.camera_point_um.iter().all(|v| v.to_bits() == 0));
        assert!(e.check(2).is_ok());
        assert!(e.check(3).unwrap_err().contains("laser_spot_um"));
        let mut far = e.clone();
        far.optical_axis_mrad[1] = f64::NAN;
        assert!(far.check(2).is_err());
    }

    #[test]
    fn the_actual_head_is_the_manifest_head_with_the_errors() {
        let nominal = crate::design::default_head();
        assert_eq!(
            ActualHead::new(&nominal, &HeadErrors::default())
                .unwrap()
                .head,
            nominal
        );
        let e = HeadErrors {
            camera_point_um: [10.0, -20.0, 30.0],
            laser_spot_um: vec![[1.0, 2.0], [-3.0, 4.0]],
            laser_zero_um: vec![5.0, -6.0],
            ..HeadErrors::default()
        };
        let a = ActualHead::new(&nominal, &e).unwrap().head;
        let near = |a: [f64; 3], b: [f64; 3]| (Vector3::from(a) - Vector3::from(b)).norm() < 1e-12;
        assert!(near(a.camera_point_mm, [0.01, -0.02, 200.03]));
        assert!(near(a.lasers[0].position_mm, [-29.999, 25.002, 200.0]));
        assert!(near(a.lasers[1].position_mm, [29.997, 25.004, 200.0]));
        // L1 reads 5 µm high: its true offset is 5 µm lower.
        assert!((a.lasers[0].offset_mm - (1.0 - 0.005)).abs() < 1e-15);
        assert!((a.lasers[1].offset_mm - 0.006).abs() < 1e-15);
        // No angle errors: the manifest's axes, exactly.
        let bits = |h: &Head| [h.camera_u_axis, h.camera_v_axis].map(|v| v.map(f64::to_bits));
        assert_eq!(bits(&a), bits(&nominal));
    }
}
