//! Which of the head's measurements a design is judged with, and the
//! rows a step or a frame of a design gives: x, y of the camera point, z
//! of each laser's spot, with the noise `observe` takes for them.

use serde::{Deserialize, Serialize};

use crate::campaign::Axis;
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

/// The components whose drift along a line along `axis` is free.
pub(super) fn trends(free: bool, axis: Axis) -> Vec<Component> {
    if free {
        vec![axis.across(), Component::Z]
    } else {
        Vec::new()
    }
}

/// σ of a step's x, y (two frame fits) and z (two laser pairs) (m).
const SIGMA_XY_M: f64 = 0.04e-6;
const SIGMA_Z_M: f64 = 0.8e-6;

/// A step's z rows for a head of `points` points: each laser's
/// (`crate::identify::head::laser_point`), each reading √n times the
/// noise of the lasers' mean; the mean spot's (point 1) for a head given
/// as two points. (point, σ (m)).
fn laser_rows(points: usize) -> Vec<(usize, f64)> {
    match points.saturating_sub(2) {
        0 => vec![(points.saturating_sub(1), SIGMA_Z_M)],
        n => (0..n)
            .map(|k| {
                (
                    crate::identify::head::laser_point(k),
                    SIGMA_Z_M * (n as f64).sqrt(),
                )
            })
            .collect(),
    }
}

/// A step's rows: x, y of the camera point, z of each laser's spot
/// (σ's a step's; a frame's are 1/√2 of them).
pub(super) fn rows_for(points: usize, rows: Rows, axis: Axis) -> Vec<RelativeRow> {
    [(0, Component::X, SIGMA_XY_M), (0, Component::Y, SIGMA_XY_M)]
        .into_iter()
        .chain((laser_rows(points).into_iter()).map(|(p, s)| (p, Component::Z, s)))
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
pub(super) fn frame_rows(points: usize, rows: Rows, axis: Axis) -> Vec<RelativeRow> {
    let mut out = rows_for(points, rows, axis);
    for r in &mut out {
        r.sigma_m /= std::f64::consts::SQRT_2;
    }
    out
}
