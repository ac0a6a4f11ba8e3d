//! The rule's graduations in the along-ruler readings: which graduation
//! each frame took as its centre mark, its certified correction where the
//! rule has a certificate, and the uncertainty the reading carries — the
//! certificate's σ, or the rule's grade where no certificate lists it.
//!
//! A frame's graduation number is counted from the line's `first_mark`
//! (the first frame's centre mark) with the nominal model's move along the
//! line: the model is good to far better than the half pitch the rounding
//! allows, and the count holds across failed frames, where the chain of
//! steps breaks.

use nalgebra::{Matrix3, Vector3};

use super::{FrameView, FuseSetup};
use crate::campaign::LineData;
use crate::campaign::certificate::Certificate;

/// What the along readings know of the rule's graduations.
#[derive(Clone, Copy, Debug)]
pub struct Graduations<'a> {
    /// 1σ of an uncertified graduation's position (µm): the rule's grade.
    pub sigma_um: f64,
    /// The rule's certificate, if any.
    pub certificate: Option<&'a Certificate>,
}

/// A frame's centre graduation: its number on the rule and whether the
/// frame's ruler axis t runs along growing numbers (+1) or against (−1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct FrameMark {
    pub(super) mark: i64,
    pub(super) sign: i64,
}

impl Graduations<'_> {
    /// The correction to a frame's along-t coordinate (µm, added) and the
    /// 1σ it carries (µm): a certified mark's correction and σ, an
    /// uncertified (or unplaced) one's 0 and the rule's grade.
    pub(super) fn along(&self, mark: Option<FrameMark>) -> (f64, f64) {
        match mark.and_then(|m| Some((m, self.certificate?.mark(m.mark)?))) {
            Some((m, c)) => (m.sign as f64 * c.correction_um, c.sigma_um),
            None => (0.0, self.sigma_um),
        }
    }
}

impl Graduations<'_> {
    /// The graduation whose error the identification takes as an unknown:
    /// a placed one the certificate does not list, on a rule of nonzero
    /// grade.
    pub(super) fn free(&self, mark: Option<FrameMark>) -> Option<i64> {
        let m = mark?.mark;
        let certified = self.certificate.and_then(|c| c.mark(m)).is_some();
        (self.sigma_um > 0.0 && !certified).then_some(m)
    }
}

/// Each frame's centre graduation (`None` where the frame gives no
/// along reading or the model cannot place it).
pub(super) fn frame_marks(
    setup: &FuseSetup<'_>,
    line: &LineData,
    plate: &Matrix3<f64>,
    q: &[Vec<f64>],
    views: &[Result<Option<FrameView>, &crate::ruler::FrameError>],
) -> Vec<Option<FrameMark>> {
    let pitch_um = setup.ruler.pitch_mm * 1000.0;
    let cam_pt = setup.head.camera_point_m();
    let motion = line.spec.axis.unit() * line.spec.step_mm.signum();
    let point = |q: &[f64]| setup.robot.point(q, &cam_pt).ok();
    // The mark's place along the motion, relative to the camera point
    // (µm): the camera sits at mark − c along t.
    let offset = |v: &FrameView| -> Option<(f64, i64)> {
        let (t_b, _) = v.axes.as_ref().ok()?;
        let sign = if t_b.dot(&motion) >= 0.0 { 1 } else { -1 };
        Some((sign as f64 * v.c[0], sign))
    };
    let view = |k: usize| views.get(k)?.as_ref().ok()?.as_ref();
    let Some(p0) = q.first().and_then(|q| point(q)) else {
        return vec![None; views.len()];
    };
    // The first frame's centre mark is `first_mark` by definition; when
    // that frame gave no reading, its mark is taken under the camera.
    let c0 = view(0).and_then(offset).map_or(0.0, |o| o.0);
    (0..views.len())
        .map(|k| {
            let (c, sign) = view(k).and_then(offset)?;
            let p: Vector3<f64> = point(q.get(k)?)?;
            let s_um = 1e6 * (plate.tr_mul(&(p - p0))).dot(&motion);
            let counted = ((s_um + c - c0) / pitch_um).round();
            counted.is_finite().then(|| FrameMark {
                mark: line.spec.first_mark + counted as i64,
                sign,
            })
        })
        .collect()
}
