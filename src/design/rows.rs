//! Which of the head's measurements a design is judged with, and the
//! rows a step or a frame of a design gives: x, y of the camera point, z
//! of each laser's spot, with the noise `observe` takes for them.

use serde::{Deserialize, Serialize};

use crate::campaign::Axis;
use crate::campaign::trends::{Trend, TrendSelection};
use crate::identify::relative::RelativeRow;
use crate::robot::Component;

/// Which of the head's measurements a design is judged with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Rows {
    /// x, y of the camera point and z of each laser: what `run` uses.
    #[default]
    All,
    /// x, y of the camera point only (no lasers).
    Camera,
    /// Only the move along each ruler (a scale reading).
    Along,
}

impl Rows {
    /// Whether component `c` of a line along `axis` is measured.
    pub(super) fn keep(self, axis: Axis, c: Component) -> bool {
        match self {
            Rows::All => true,
            Rows::Camera => c != Component::Z,
            Rows::Along => c == axis.component(),
        }
    }

    /// For people.
    pub fn describe(self) -> &'static str {
        match self {
            Rows::All => "x, y of the camera point, z of each laser",
            Rows::Camera => "x, y of the camera point only, no lasers",
            Rows::Along => "the move along each ruler only",
        }
    }
}

/// The components whose drift along a line along `axis` is free, where
/// `free`: those `sel` frees on line `line` (the yaw: across the ruler;
/// the slope: z); a random edge (`line` `None`) has the kinds `sel` frees
/// on any line.
pub(super) fn trends(
    (free, sel): (bool, &TrendSelection),
    line: Option<&str>,
    axis: Axis,
) -> Vec<Component> {
    let frees = |t: Trend| match line {
        Some(l) => sel.frees(l, t),
        None => sel.frees_any(t),
    };
    let mut out = Vec::new();
    if free && frees(Trend::Yaw) {
        out.push(axis.across());
    }
    if free && frees(Trend::Slope) {
        out.push(Component::Z);
    }
    out
}

/// σ of a step's x, y (two frame fits) and of a laser's reading where the
/// head gives none (m).
const SIGMA_XY_M: f64 = 0.04e-6;
const SIGMA_Z_M: f64 = 0.8e-6;

/// A step's z rows for a head of `points` points: each laser's
/// (`crate::identify::head::laser_point`), at √2 times its reading's
/// `laser_sigma_um` (0.8 µm where none is given); the mean spot's (point
/// 1) for a head given as two points. (point, σ (m)).
fn laser_rows(points: usize, laser_sigma_um: &[f64]) -> Vec<(usize, f64)> {
    match points.saturating_sub(2) {
        0 => vec![(points.saturating_sub(1), SIGMA_Z_M)],
        n => (0..n)
            .map(|k| {
                let frame_m = laser_sigma_um.get(k).map_or(SIGMA_Z_M, |s| s * 1e-6);
                (
                    crate::identify::head::laser_point(k),
                    frame_m * std::f64::consts::SQRT_2,
                )
            })
            .collect(),
    }
}

/// A step's rows for a head of `points` points whose lasers read to
/// `laser_sigma_um` (1σ per reading, µm): x, y of the camera point, z of
/// each laser's spot (σ's a step's; a frame's are 1/√2 of them).
pub(super) fn rows_for(
    (points, laser_sigma_um): (usize, &[f64]),
    rows: Rows,
    axis: Axis,
) -> Vec<RelativeRow> {
    [(0, Component::X, SIGMA_XY_M), (0, Component::Y, SIGMA_XY_M)]
        .into_iter()
        .chain((laser_rows(points, laser_sigma_um).into_iter()).map(|(p, s)| (p, Component::Z, s)))
        .filter(|r| rows.keep(axis, r.1))
        .map(|(point, component, sigma_m)| RelativeRow {
            image_m: 0.0,
            point,
            component,
            measured_m: 0.0,
            sigma_m,
        })
        .collect()
}

/// A frame's rows: [`rows_for`] with a frame's σ's.
pub(super) fn frame_rows(head: (usize, &[f64]), rows: Rows, axis: Axis) -> Vec<RelativeRow> {
    let mut out = rows_for(head, rows, axis);
    for r in &mut out {
        r.sigma_m /= std::f64::consts::SQRT_2;
    }
    out
}
