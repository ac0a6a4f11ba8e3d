//! The robot held at its model while the head is identified (`run
//! --hold-robot`, `observe --hold-robot`): which rows and series carry the
//! head and not the robot.
//!
//! With the robot held its moves are not trusted: the actual robot differs
//! from the model by about 1 mrad in orientation (the paper's errors), so a
//! move of Δ lands about 1e-3·Δ off the model's prediction. A rise of Δh
//! moves the camera point sideways by that much (0.5 µm for 0.5 mm), just
//! as a 1 mrad tilt of the optical axis leans the view. Its turns about A6
//! are trusted: a point on the flange turns about the actual A6 axis by the
//! logged angle, whatever the links before it. So:
//!
//! - **A series per line and height.** Each line's frames at one height of
//!   the camera point form a series of their own, with their own offsets:
//!   each height's turns give the imaged point's offset from the A6 axis
//!   there, and two heights the optical axis' tilt from their difference
//!   (the lean still grows from the line's focus).
//! - **The camera's rows only.** An A6 axis tilted by the robot's error ε
//!   carries the lasers' mean spot, off the axis (25 mm on the synthetic
//!   head), up and down through each turn by 2·sin θ·25 mm·ε (±5 µm
//!   measured over ±10° turns with the paper's errors, six times the
//!   lasers' noise), while no head unknown moves a height in such a turn.
//!   The zeros need an absolute height; the spots a tilt, and the turns of
//!   A4 or A5 that tilt the flange carry the spots over a flat of unknown
//!   tilt that then reads as their common offset (`tests/laser_spots.rs`).

use nalgebra::Vector3;

use super::relative::Series;
use crate::robot::{Frames, Robot};

/// Frames of one series whose camera points stand within this of each
/// other along the plate's normal (m) are at one height.
pub const SAME_HEIGHT_M: f64 = 50e-6;

/// One series of [`held_series`]: the series it came from and its camera
/// point's height over that series' first frame's (m, along the plate's
/// normal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldPart {
    /// Index of the series it came from.
    pub from: usize,
    /// Height over the first frame's (m).
    pub height_m: f64,
}

/// `series` as the held robot's identification takes them: the camera's
/// rows only (point 0, no drift in z), each series split into one per
/// height of its camera point (the model `robot`'s, `camera` in its last
/// DH frame {n} as the identification's points are; heights
/// [`SAME_HEIGHT_M`] apart or more), in order of first appearance.
/// Returns them and, for each, where it came from. A frame whose point
/// cannot be computed stays with the series' first height.
pub fn held_series(
    robot: &Robot,
    camera: &Vector3<f64>,
    series: Vec<Series>,
) -> (Vec<Series>, Vec<HeldPart>) {
    let kin = robot.kinematics();
    let mut frames = Frames::default();
    let dof = robot.dof();
    let mut height = |q: &[f64], normal: &Vector3<f64>| -> Option<f64> {
        kin.frames_into(q, &mut frames).ok()?;
        Some(frames.frames.get(dof)?.point(camera).dot(normal))
    };
    let mut out = Vec::new();
    let mut from = Vec::new();
    for (i, mut s) in series.into_iter().enumerate() {
        s.trends.retain(|c| *c != crate::robot::Component::Z);
        let normal = s.axes.column(2).into_owned();
        let mut heights: Vec<f64> = Vec::new();
        let mut parts: Vec<Series> = Vec::new();
        for mut f in std::mem::take(&mut s.frames) {
            f.rows.retain(|r| r.point == 0);
            let h = height(&f.q_rad, &normal)
                .unwrap_or_else(|| heights.first().copied().unwrap_or(0.0));
            let k = match heights.iter().position(|x| (x - h).abs() < SAME_HEIGHT_M) {
                Some(k) => k,
                None => {
                    heights.push(h);
                    parts.push(Series {
                        frames: Vec::new(),
                        ..s.clone()
                    });
                    heights.len() - 1
                }
            };
            parts[k].frames.push(f);
        }
        let first = heights.first().copied().unwrap_or(0.0);
        from.extend(heights.iter().map(|h| HeldPart {
            from: i,
            height_m: h - first,
        }));
        out.extend(parts);
    }
    (out, from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::series::{SeriesFrame, SeriesRow};
    use crate::robot::Component;
    use crate::robot::preset::kr15_2;

    #[test]
    fn frames_split_by_height_and_keep_only_the_camera_rows() {
        // Six frames of one line: the robot's A2 and A3 moved so that the
        // camera point rises, frames 2, 3 and 5 above the others. The
        // heights are computed here from the robot's own points.
        let robot = kr15_2();
        let camera = Vector3::new(0.0, 0.0, 0.2);
        let base = [0.1, -1.2, 1.4, 0.0, 1.2, 0.3];
        let raised = |up: bool| {
            let mut q = base.to_vec();
            if up {
                q[1] += 2e-3;
            }
            q
        };
        let row = |point, component| SeriesRow {
            image_m: 0.0,
            point,
            component,
            measured_m: 0.0,
            sigma_m: 1e-8,
        };
        let ups = [false, false, true, true, false, true];
        let frames: Vec<SeriesFrame> = ups
            .iter()
            .map(|&up| SeriesFrame {
                q_rad: raised(up),
                rows: vec![
                    row(0, Component::X),
                    row(0, Component::Y),
                    row(1, Component::Z),
                ],
                mark: None,
            })
            .collect();
        let h = |up: bool| robot.point(&raised(up), &camera).unwrap().z;
        // The rise is well beyond the clustering width.
        assert!((h(true) - h(false)).abs() > 4.0 * SAME_HEIGHT_M);
        let series = Series {
            frames,
            axes: nalgebra::Matrix3::identity(),
            trends: vec![Component::X, Component::Z],
            along: Component::Y,
            focus_q_rad: None,
        };
        let (held, parts) = held_series(&robot, &camera, vec![series.clone(), series]);
        let from: Vec<usize> = parts.iter().map(|p| p.from).collect();
        assert_eq!(from, vec![0, 0, 1, 1]);
        for (p, want) in parts.iter().zip([0.0, h(true) - h(false)].repeat(2)) {
            assert!((p.height_m - want).abs() < 1e-12, "{p:?}");
        }
        let sizes: Vec<usize> = held.iter().map(|s| s.frames.len()).collect();
        assert_eq!(sizes, vec![3, 3, 3, 3]);
        for s in &held {
            assert_eq!(s.trends, vec![Component::X]);
            let z0 = robot.point(&s.frames[0].q_rad, &camera).unwrap().z;
            for f in &s.frames {
                assert!(f.rows.iter().all(|r| r.point == 0));
                assert_eq!(f.rows.len(), 2);
                let z = robot.point(&f.q_rad, &camera).unwrap().z;
                assert!((z - z0).abs() < 1e-12);
            }
        }
    }
}
