//! What a frame's measurement found on its way, kept so that a failed
//! frame's overlay can show it: the edge (coarse, then fitted) and the marks
//! detected with their graduation numbers.

use super::coarse::{CoarseEdge, CoarseMark};
use super::identity;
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

/// The stages' results so far. Kept cheap, since every frame records
/// them: the marks are numbered only when asked for (by a failure overlay).
#[derive(Clone, Debug, Default)]
pub struct Findings {
    /// The coarse edge: a point on it and its direction (µm).
    pub coarse_edge_um: Option<([f64; 2], [f64; 2])>,
    /// The fitted edge, once measured: a point on it and its direction (µm).
    pub edge: Option<([f64; 2], [f64; 2])>,
    /// The coarse marks' along-edge coordinates from the coarse edge's base
    /// (µm).
    mark_s_um: Vec<f64>,
    /// The image centre's along-edge coordinate (µm).
    centre_s_um: f64,
    /// The graduations' nominal pitch (µm).
    pitch_um: f64,
}

impl Findings {
    /// Records the coarse edge.
    pub(super) fn coarse_edge(&mut self, ce: &CoarseEdge) {
        self.coarse_edge_um = Some((ce.base(), ce.along()));
    }

    /// Records the coarse marks on the coarse edge `ce`.
    pub(super) fn coarse_marks(
        &mut self,
        ce: &CoarseEdge,
        marks: &[CoarseMark],
        camera: &Camera,
        pitch_um: f64,
    ) {
        let (base, t) = (ce.base(), ce.along());
        let [fw, fh] = camera.field_um();
        self.centre_s_um = t[0] * (0.5 * fw - base[0]) + t[1] * (0.5 * fh - base[1]);
        self.mark_s_um = marks.iter().map(|m| m.s_um).collect();
        self.pitch_um = pitch_um;
    }

    /// The marks detected, numbered on their grid from the graduation
    /// nearest the image centre's foot on the coarse edge.
    pub fn marks(&self) -> Vec<FoundMark> {
        let Some((base, t)) = self.coarse_edge_um else {
            return Vec::new();
        };
        let s: Vec<f64> = self
            .mark_s_um
            .iter()
            .map(|m| m - self.centre_s_um)
            .collect();
        let numbers = identity::graduations(&s, self.pitch_um)
            .map_or_else(|| vec![None; s.len()], |g| g.numbers);
        self.mark_s_um
            .iter()
            .zip(numbers)
            .map(|(&m, k)| FoundMark {
                foot_um: [base[0] + m * t[0], base[1] + m * t[1]],
                k,
            })
            .collect()
    }
}
