//! What a frame's measurement found on its way, kept so that a failed
//! frame's overlay can show it: the edge (coarse, then fitted) and the marks
//! detected with their graduation numbers.

use super::coarse::{CoarseEdge, CoarseMark};
use super::identity;
use super::line::LineFit;
use crate::optics::Camera;

/// A mark detected on the coarse profile along the edge.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundMark {
    /// Where it meets the coarse edge (µm).
    pub foot_um: [f64; 2],
    /// Its graduation number counted from the centre graduation; `None`
    /// off the grid of the others (a dark speck, no graduation).
    pub k: Option<i64>,
}

/// The stages' results so far.
#[derive(Clone, Debug, Default)]
pub struct Findings {
    /// The coarse edge: a point on it and its direction (µm).
    pub coarse_edge_um: Option<([f64; 2], [f64; 2])>,
    /// The fitted edge, once measured.
    pub edge: Option<LineFit>,
    /// The marks detected.
    pub marks: Vec<FoundMark>,
}

impl Findings {
    /// Records the coarse edge.
    pub(super) fn coarse_edge(&mut self, ce: &CoarseEdge) {
        self.coarse_edge_um = Some((ce.base(), ce.along()));
    }

    /// Records the coarse marks, numbered on their grid from the
    /// graduation nearest the image centre's foot on the coarse edge.
    pub(super) fn coarse_marks(
        &mut self,
        ce: &CoarseEdge,
        marks: &[CoarseMark],
        camera: &Camera,
        pitch_um: f64,
    ) {
        let (base, t) = (ce.base(), ce.along());
        let [fw, fh] = camera.field_um();
        let s_centre = t[0] * (0.5 * fw - base[0]) + t[1] * (0.5 * fh - base[1]);
        let s: Vec<f64> = marks.iter().map(|m| m.s_um - s_centre).collect();
        let numbers = identity::graduations(&s, pitch_um)
            .map_or_else(|| vec![None; marks.len()], |g| g.numbers);
        self.marks = marks
            .iter()
            .zip(numbers)
            .map(|(m, k)| FoundMark {
                foot_um: [base[0] + m.s_um * t[0], base[1] + m.s_um * t[1]],
                k,
            })
            .collect();
    }
}
