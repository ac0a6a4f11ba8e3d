//! Why a step, or one component of it, is not used: typed, with the
//! sentence steps.csv and the summary show as its `Display`.

use serde::{Deserialize, Serialize};

use super::MAX_VIEW_ANGLE_DEG;
use crate::campaign::Axis;
use crate::robot::Component;
use crate::ruler::FrameError;

/// Why a step, or one component of it, is not used. `Display` gives the
/// sentence steps.csv and the summary show.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Exclusion {
    /// The logged axis angles give no pose in the nominal model.
    AxisAnglesUnusable,
    /// One of the step's frames was not measured.
    FrameFailed {
        /// The frame's file name.
        frame: String,
        /// Why the measurement failed.
        error: FrameError,
    },
    /// One of the step's frames was measured but cannot be placed on the
    /// plate.
    FrameView {
        /// The frame's file name.
        frame: String,
        /// What is wrong with the view.
        problem: ViewProblem,
    },
    /// The ruler seen in the step's first frame runs across the line.
    RulerAcrossLine {
        /// The first frame's file name.
        frame: String,
        /// The plate axis the line runs along.
        axis: Axis,
    },
    /// Graduations counted plus the fine part land more than a quarter
    /// pitch from the commanded move along the ruler, so N is not certain.
    AmbiguousAlong {
        /// Measured minus commanded move along the ruler (µm).
        off_um: f64,
        /// The commanded move along the ruler (µm).
        commanded_um: f64,
    },
    /// z: the laser beams are more than 60° off the plate's normal.
    BeamsOblique,
    /// z: a laser reading was flagged (out of range, not finite, ...).
    LaserFlag {
        /// The flag, as the laser module words it.
        flag: String,
    },
    /// z: the laser readings could not be converted.
    LaserReading {
        /// The laser module's error message.
        error: String,
    },
    /// A component was measured but its value or σ is not usable.
    ComponentUnusable {
        /// x, y or z.
        component: Component,
        /// The measured move (µm).
        measured_um: Option<f64>,
        /// Its 1σ (µm).
        sigma_um: Option<f64>,
    },
}

impl std::fmt::Display for Exclusion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Exclusion::AxisAnglesUnusable => write!(f, "the logged axis angles are not usable"),
            Exclusion::FrameFailed { frame, error } => write!(f, "frame {frame} failed: {error}"),
            Exclusion::FrameView { frame, problem } => write!(f, "frame {frame}: {problem}"),
            Exclusion::RulerAcrossLine { frame, axis } => write!(
                f,
                "the ruler seen in frame {frame} does not run along the plate's {axis:?}"
            ),
            Exclusion::AmbiguousAlong {
                off_um,
                commanded_um,
            } => write!(
                f,
                "the fine part of the move along the ruler is ambiguous: {off_um:.1} µm from the commanded {commanded_um:.1} µm"
            ),
            Exclusion::BeamsOblique => write!(
                f,
                "z not used: the laser beams are more than 60° off the plate's normal"
            ),
            Exclusion::LaserFlag { flag } => write!(f, "z not used: {flag}"),
            Exclusion::LaserReading { error } => write!(f, "z not used: {error}"),
            Exclusion::ComponentUnusable {
                component,
                measured_um,
                sigma_um,
            } => write!(
                f,
                "{} not used: measured {measured_um:?} µm with σ {sigma_um:?} µm",
                component_name(*component)
            ),
        }
    }
}

/// A component's name as the tables write it.
fn component_name(c: Component) -> &'static str {
    match c {
        Component::X => "x",
        Component::Y => "y",
        Component::Z => "z",
        Component::Rx => "rx",
        Component::Ry => "ry",
        Component::Rz => "rz",
    }
}

/// Why a measured frame cannot be placed on the plate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ViewProblem {
    /// The commanded optical axis is more than [`MAX_VIEW_ANGLE_DEG`] off
    /// the declared plate's normal.
    OffSquare {
        /// Angle between the optical axis and the plate's normal (deg).
        angle_deg: f64,
    },
    /// The ruler seen runs along neither the plate's x nor its y (more
    /// than 10° from both).
    NotAlongPlateAxes,
}

impl std::fmt::Display for ViewProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ViewProblem::OffSquare { angle_deg } => write!(
                f,
                "the camera looks at the plate {angle_deg:.3}° off square (at most {MAX_VIEW_ANGLE_DEG}°)"
            ),
            ViewProblem::NotAlongPlateAxes => {
                write!(f, "the ruler seen does not run along the plate's x or y")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exclusions_read_as_steps_csv_writes_them() {
        let cases = [
            (
                Exclusion::AxisAnglesUnusable,
                "the logged axis angles are not usable",
            ),
            (
                Exclusion::FrameFailed {
                    frame: "f.png".into(),
                    error: FrameError::Decode("bad".into()),
                },
                "frame f.png failed: cannot decode image: bad",
            ),
            (
                Exclusion::FrameView {
                    frame: "f.png".into(),
                    problem: ViewProblem::OffSquare { angle_deg: 3.0 },
                },
                "frame f.png: the camera looks at the plate 3.000° off square (at most 0.01°)",
            ),
            (
                Exclusion::FrameView {
                    frame: "f.png".into(),
                    problem: ViewProblem::NotAlongPlateAxes,
                },
                "frame f.png: the ruler seen does not run along the plate's x or y",
            ),
            (
                Exclusion::RulerAcrossLine {
                    frame: "f.png".into(),
                    axis: Axis::Y,
                },
                "the ruler seen in frame f.png does not run along the plate's Y",
            ),
            (
                Exclusion::AmbiguousAlong {
                    off_um: 512.34,
                    commanded_um: 10_000.0,
                },
                "the fine part of the move along the ruler is ambiguous: 512.3 µm from the commanded 10000.0 µm",
            ),
            (
                Exclusion::BeamsOblique,
                "z not used: the laser beams are more than 60° off the plate's normal",
            ),
            (
                Exclusion::LaserFlag {
                    flag: "laser L2: 11.3 mm outside its range 0–10 mm".into(),
                },
                "z not used: laser L2: 11.3 mm outside its range 0–10 mm",
            ),
            (
                Exclusion::ComponentUnusable {
                    component: Component::Y,
                    measured_um: Some(1.5),
                    sigma_um: None,
                },
                "y not used: measured Some(1.5) µm with σ None µm",
            ),
        ];
        for (e, text) in cases {
            assert_eq!(e.to_string(), text);
            // Serialized with its kind, and read back the same.
            let json = serde_json::to_string(&e).unwrap();
            assert!(json.starts_with("{\"kind\":"), "{json}");
            assert_eq!(serde_json::from_str::<Exclusion>(&json).unwrap(), e);
        }
    }
}
