//! Identification from relative moves: how far points on the robot really
//! moved between two configurations, against how far the model says.
//!
//! A relative measurement cannot see anything that moves both poses alike
//! (constant offsets of the base, for one), so its rows are differences:
//! `Δx = measured − (p(q_to) − p(q_from))` and `J = J(q_to) − J(q_from)`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::head::{CameraColumns, HeadDelta, HeadParam, camera_lean_columns, head_columns};
use super::qr::{TriangularFactor, fold_in_parts};
use super::solve::RankRule;
use crate::robot::jacobian::position_columns;
use crate::robot::model::Kinematics;
use crate::robot::{Component, Frames, ParamSet, Robot};

pub use super::series::{ChiSquare, Series, SeriesFrame, SeriesProblem, SeriesRow};

/// One measured component of one point's move.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelativeRow {
    /// Which point of the problem (index into `points_m`).
    pub point: usize,
    /// The component measured: x, y or z of the measurement axes (the
    /// base axes unless the step or series says otherwise).
    pub component: Component,
    /// The measured move along it (m).
    pub measured_m: f64,
    /// Its standard deviation (m); the row is weighted by `1/σ`.
    pub sigma_m: f64,
    /// The part of `measured_m` read off the image (m): what scales with
    /// the magnification (0 for the lasers' rows).
    #[serde(default)]
    pub image_m: f64,
}

/// One step: two configurations and what was measured of the move.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelativeStep {
    /// Controller joint values ψ before the move (rad).
    pub q_from_rad: Vec<f64>,
    /// Controller joint values ψ after the move (rad).
    pub q_to_rad: Vec<f64>,
    /// The measured components.
    pub rows: Vec<RelativeRow>,
    /// Measurement axes: column i is the base-frame direction of the rows'
    /// component i (identity: base x, y, z; a ruler on an inclined plate
    /// measures along the plate's axes).
    #[serde(default = "base_axes")]
    pub axes: Matrix3<f64>,
    /// Joint values ψ (rad) where the ruler the camera reads was focused
    /// (its line's first frame): the camera images where its optical axis
    /// meets that plane, `h` from its camera point ([`super::head::lean`]).
    /// `None`: the rows measure the points themselves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus_q_rad: Option<Vec<f64>>,
}

/// The base frame's own axes (the default measurement axes).
pub fn base_axes() -> Matrix3<f64> {
    Matrix3::identity()
}

/// What a relative or series problem corrects and where it measures: the
/// nominal model, the parameters identified and the head's points.
#[derive(Clone, Debug)]
pub struct HeadModel<'a> {
    /// The model being corrected (nominal parameters).
    pub nominal: &'a Robot,
    /// The parameters identified, in column order.
    pub set: &'a ParamSet,
    /// The measured points in the flange frame {n} (m): e.g. where the
    /// camera's optical axis meets the ruler, and each laser's spot.
    pub points_m: Vec<Vector3<f64>>,
    /// The head's unknowns identified beside `set`, whose columns follow
    /// its (see [`super::head`]: point 0 is the camera point, point 1 the
    /// lasers' mean spot, point 2 + k laser k's). Empty: the head as
    /// described.
    pub head: Vec<HeadParam>,
    /// The optical axis' described flange x, y components (rad), which the
    /// head's `axis_x/y` unknowns correct ([`crate::campaign::Head::optical_axis_mrad`]).
    pub axis_rad: [f64; 2],
}

impl HeadModel<'_> {
    /// Unknowns: the robot's, then the head's.
    pub fn unknowns(&self) -> usize {
        self.set.len() + self.head.len()
    }

    /// The robot at nominal + `delta` (in the order of `set`, then the
    /// head's unknowns, which do not change the robot).
    pub fn robot_at(&self, delta: &[f64]) -> Result<Robot, IdentifyError> {
        if delta.len() != self.unknowns() {
            return Err(IdentifyError::UnknownCount {
                expected: self.unknowns(),
                got: delta.len(),
            });
        }
        Ok(self.nominal.perturbed(self.set, &delta[..self.set.len()])?)
    }

    /// The head's lasers: one per point after the camera point and the
    /// lasers' mean spot (at least 1: a problem of two points has the mean
    /// spot only).
    pub fn lasers(&self) -> usize {
        self.points_m.len().saturating_sub(2).max(1)
    }

    /// The head's unknowns' values in `delta` (its tail).
    pub(crate) fn head_at(&self, delta: &[f64]) -> HeadDelta {
        let mut d = HeadDelta::new(&self.head, delta.get(self.set.len()..).unwrap_or(&[]))
            .with_lasers(self.lasers());
        for (a, n) in d.axis_rad.iter_mut().zip(self.axis_rad) {
            *a += n;
        }
        d.on_flange(self.nominal.flange.frame().r)
    }

    /// [`Self::robot_at`] for a problem of `rows` rows: none is an error.
    pub(super) fn robot_for_rows(
        &self,
        rows: usize,
        delta: &[f64],
    ) -> Result<Robot, IdentifyError> {
        if rows == 0 {
            return Err(IdentifyError::BadRows);
        }
        self.robot_at(delta)
    }
}

/// A relative-move identification problem.
#[derive(Clone, Debug)]
pub struct RelativeProblem<'a> {
    /// The model, its unknowns and the measured points.
    pub model: HeadModel<'a>,
    /// The steps.
    pub steps: &'a [RelativeStep],
}

/// One step's two flange frames and what the head's terms need of them.
struct StepFrames<'a> {
    step: &'a RelativeStep,
    /// The head's points, moved by the head's unknowns (flange, m).
    points: &'a [Vector3<f64>],
    fa: &'a Frames,
    fb: &'a Frames,
    ra: &'a nalgebra::Matrix3<f64>,
    rb: &'a nalgebra::Matrix3<f64>,
    /// The flange's rotation where the ruler was focused.
    rf: &'a nalgebra::Matrix3<f64>,
    /// The camera point's height over the focus along the plate's normal
    /// (m) at the step's first and second frame; zero for rows that
    /// measure the point itself.
    h_m: [f64; 2],
}

impl<'a> StepFrames<'a> {
    /// `ff`: the frames where the ruler was focused (`None`: no ruler).
    fn new(
        step: &'a RelativeStep,
        points: &'a [Vector3<f64>],
        (fa, fb): (&'a Frames, &'a Frames),
        ff: Option<&'a Frames>,
    ) -> StepFrames<'a> {
        let flange = |f: &'a Frames| f.frames.last().map_or(&IDENTITY, |f| &f.r);
        let height = |f: &Frames| match (f.frames.last(), points.first()) {
            (Some(f), Some(c)) => step.axes.tr_mul(&f.point(c)).z,
            _ => 0.0,
        };
        let h_m = ff.map_or([0.0; 2], |ff| {
            let focus = height(ff);
            [height(fa) - focus, height(fb) - focus]
        });
        StepFrames {
            step,
            points,
            fa,
            fb,
            ra: flange(fa),
            rb: flange(fb),
            rf: ff.map_or(&IDENTITY, flange),
            h_m,
        }
    }

    /// The move row `r` is predicted to read (m).
    fn predicted(&self, head: &HeadDelta, r: &RelativeRow) -> f64 {
        let p = &self.points[r.point];
        let (a, b) = (self.fa.frames.last(), self.fb.frames.last());
        let d = match (a, b) {
            (Some(a), Some(b)) => self.step.axes.tr_mul(&(b.point(p) - a.point(p))),
            _ => Vector3::zeros(),
        };
        let axes = &self.step.axes;
        d[r.component.index()]
            + head.extra(
                (r.point, r.component, r.image_m),
                self.rb,
                axes,
                self.h_m[1],
            )
            - head.extra((r.point, r.component, 0.0), self.ra, axes, self.h_m[0])
    }
}

/// The frames of step `s` (number `index`) into `fa`, `fb` and, when it
/// names where its ruler was focused, `ff`: whether it does.
fn step_frames(
    kin: &Kinematics<'_>,
    s: &RelativeStep,
    index: usize,
    (fa, fb, ff): (&mut Frames, &mut Frames, &mut Frames),
) -> Result<bool, IdentifyError> {
    let frames = |q: &[f64], f: &mut Frames| {
        kin.frames_into(q, f)
            .map_err(|source| IdentifyError::Measurement { index, source })
    };
    frames(&s.q_from_rad, fa)?;
    frames(&s.q_to_rad, fb)?;
    match &s.focus_q_rad {
        Some(q) => frames(q, ff).map(|()| true),
        None => Ok(false),
    }
}

static IDENTITY: nalgebra::Matrix3<f64> =
    nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);

/// Typical size of an angle error a calibration looks for (rad): 1 mrad.
pub const TYPICAL_ANGLE_RAD: f64 = 1e-3;

/// Typical size of a length error a calibration looks for (m): 0.1 mm.
pub const TYPICAL_LENGTH_M: f64 = 1e-4;

/// The noise rule's threshold: a direction counts as determined when the
/// measurements fix it to this fraction of a typical error (1σ).
pub const NOISE_FRACTION: f64 = 0.1;

/// Largest σ (in typical errors) of a direction [`EVIDENCE_RULE`] keeps on
/// its signal.
pub const WEAK_FRACTION: f64 = 1.0;

/// Least signal (in σ of the direction) that keeps a weak direction.
pub const MIN_SIGNAL_Z: f64 = 3.0;

/// Largest estimate (in typical errors) along a weak direction that keeps
/// it: 10 mrad / 1 mm, beyond any robot's errors.
pub const MAX_WEAK_VALUE: f64 = 10.0;

/// Relative cut of the structural (exact-arithmetic) rank on unit-norm
/// columns: the paper's tolerance.
pub const STRUCTURAL_CUT: f64 = 1e-6;

/// The size of the errors a calibration looks for: [`TYPICAL_ANGLE_RAD`]
/// for an angle, [`TYPICAL_LENGTH_M`] for a length. Columns are scaled by
/// it, so that a direction's coefficient is in units of typical errors
/// whatever mix of angles and lengths it is — which makes the noise of a
/// direction comparable with what it is meant to find (unit-norm columns
/// do not: a direction along d2 + d3 looks well conditioned there and
/// moves the parameters by metres on noise).
pub fn typical_errors(set: &ParamSet) -> Vec<f64> {
    set.ids()
        .iter()
        .map(|id| {
            if id.kind.is_length() {
                TYPICAL_LENGTH_M
            } else {
                TYPICAL_ANGLE_RAD
            }
        })
        .collect()
}

/// The typical errors in words, e.g. "1 mrad / 0.1 mm".
pub fn typical_errors_text() -> String {
    format!(
        "{} mrad / {} mm",
        short(TYPICAL_ANGLE_RAD * 1e3),
        short(TYPICAL_LENGTH_M * 1e3)
    )
}

/// `x` without the round-off of a unit conversion (12 significant digits).
fn short(x: f64) -> f64 {
    (x * 1e12).round() / 1e12
}

/// The noise rule in words, e.g. "fixed to 0.1 of a typical error (1 mrad /
/// 0.1 mm)".
pub fn noise_rule_text() -> String {
    format!(
        "fixed to {NOISE_FRACTION} of a typical error ({})",
        typical_errors_text()
    )
}

/// The default truncation: keep the directions that the measurements fix
/// to [`NOISE_FRACTION`] of a typical error (1σ; rows are weighted by their
/// σ). Weaker directions would carry noise into the parameters — and,
/// through the nonlinearity, into the next iteration.
pub const NOISE_RULE: RankRule = RankRule::Noise {
    sigma: 1.0,
    max_std: NOISE_FRACTION,
};

/// The identification's truncation: [`NOISE_RULE`], and past its cut the
/// directions, up to [`WEAK_FRACTION`] of a typical error, along which the
/// estimate is at least [`MIN_SIGNAL_Z`] σ (and at most [`MAX_WEAK_VALUE`]
/// typical errors): where the errors carry a signal
/// the data see, it is fitted rather than left in the residuals. `observe`
/// judges designs, which have no estimate, by [`NOISE_RULE`].
pub const EVIDENCE_RULE: RankRule = RankRule::Evidence {
    sigma: 1.0,
    max_std: NOISE_FRACTION,
    weak_std: WEAK_FRACTION,
    min_z: MIN_SIGNAL_Z,
    max_value: MAX_WEAK_VALUE,
};

/// Every row must name a point of the problem and a position component,
/// with a finite value and a positive σ; `index`: their step or series.
pub(super) fn check_rows(
    index: usize,
    points: usize,
    rows: &[RelativeRow],
) -> Result<(), IdentifyError> {
    for r in rows {
        if r.point >= points || !r.component.is_position() {
            return Err(IdentifyError::BadRows);
        }
        if !(r.sigma_m.is_finite() && r.sigma_m > 0.0) {
            return Err(IdentifyError::BadRowSigma {
                index,
                sigma_m: r.sigma_m,
            });
        }
        if !r.measured_m.is_finite() {
            return Err(IdentifyError::NonFiniteRow { index });
        }
    }
    Ok(())
}

/// Steps per parallel part (fixed, for reproducible results).
pub(super) const PARTS: usize = 8;

impl RelativeProblem<'_> {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.steps.iter().map(|s| s.rows.len()).sum()
    }

    fn check(&self) -> Result<(), IdentifyError> {
        for (index, s) in self.steps.iter().enumerate() {
            check_rows(index, self.model.points_m.len(), &s.rows)?;
        }
        Ok(())
    }

    /// The robot at nominal + `delta`.
    pub fn robot_at(&self, delta: &[f64]) -> Result<Robot, IdentifyError> {
        self.model.robot_at(delta)
    }

    /// The moves `robot` predicts for every row, in step order (m), with
    /// the head as described.
    pub fn predicted(&self, robot: &Robot) -> Result<Vec<f64>, IdentifyError> {
        self.predicted_with(robot, &self.model.head_at(&[]))
    }

    /// The moves predicted for every row at nominal + `delta` (robot and
    /// head unknowns), in step order (m).
    pub fn predicted_at(&self, delta: &[f64]) -> Result<Vec<f64>, IdentifyError> {
        let robot = self.model.robot_at(delta)?;
        self.predicted_with(&robot, &self.model.head_at(delta))
    }

    fn predicted_with(&self, robot: &Robot, head: &HeadDelta) -> Result<Vec<f64>, IdentifyError> {
        self.check()?;
        let kin = robot.kinematics();
        let (mut fa, mut fb, mut ff) = (Frames::default(), Frames::default(), Frames::default());
        let pts = self.points(head);
        let mut out = Vec::with_capacity(self.rows());
        for (index, s) in self.steps.iter().enumerate() {
            let focused = step_frames(&kin, s, index, (&mut fa, &mut fb, &mut ff))?;
            let step = StepFrames::new(s, &pts, (&fa, &fb), focused.then_some(&ff));
            out.extend(s.rows.iter().map(|r| step.predicted(head, r)));
        }
        Ok(out)
    }

    /// The head's points with the head's unknowns applied (flange, m).
    fn points(&self, head: &HeadDelta) -> Vec<Vector3<f64>> {
        self.model
            .points_m
            .iter()
            .enumerate()
            .map(|(i, p)| head.point(i, p))
            .collect()
    }

    /// Weighted rows of `steps` (first index `first`) into `block`, column
    /// by column, Δx last.
    fn block(
        &self,
        (robot, head): (&Robot, &HeadDelta),
        steps: &[RelativeStep],
        first: usize,
        block: &mut Vec<f64>,
    ) -> Result<usize, IdentifyError> {
        let kin = robot.kinematics();
        let set = self.model.set;
        let n = set.len();
        let m = self.model.unknowns();
        let k: usize = steps.iter().map(|s| s.rows.len()).sum();
        block.clear();
        block.resize(k * (m + 1), 0.0);
        let (mut fa, mut fb, mut ff) = (Frames::default(), Frames::default(), Frames::default());
        let pts = self.points(head);
        let (mut hb, mut ha) = (vec![0.0; m - n], vec![0.0; m - n]);
        let mut row0 = 0;
        for (si, s) in steps.iter().enumerate() {
            let focused = step_frames(&kin, s, first + si, (&mut fa, &mut fb, &mut ff))?;
            let focus = focused.then_some(&ff);
            let step = StepFrames::new(s, &pts, (&fa, &fb), focus);
            let [h_a, h_b] = step.h_m;
            let (va, vb) = (
                head.optical_axis(step.ra, &s.axes),
                head.optical_axis(step.rb, &s.axes),
            );
            for (ri, r) in s.rows.iter().enumerate() {
                block[m * k + row0 + ri] = (r.measured_m - step.predicted(head, r)) / r.sigma_m;
                // The head's columns: the move's, the image part counted
                // once, at the step's second frame.
                let row = (r.point, r.component, r.image_m);
                let params = &self.model.head;
                head_columns(params, (head, row), step.rb, &s.axes, h_b, &mut hb);
                let row = (r.point, r.component, 0.0);
                head_columns(params, (head, row), step.ra, &s.axes, h_a, &mut ha);
                if r.point == 0 && focus.is_some() {
                    let c = r.component.index();
                    let (rf, axes) = (step.rf, &s.axes);
                    camera_lean_columns(params, (&vb, c), (step.rb, axes, h_b), rf, &mut hb);
                    camera_lean_columns(params, (&va, c), (step.ra, axes, h_a), rf, &mut ha);
                }
                for j in 0..m - n {
                    block[(n + j) * k + row0 + ri] = (hb[j] - ha[j]) / r.sigma_m;
                }
            }
            for (pi, p) in pts.iter().enumerate() {
                if !s.rows.iter().any(|r| r.point == pi) {
                    continue;
                }
                let mut put = |col: usize, v: Vector3<f64>| {
                    for (ri, r) in s.rows.iter().enumerate() {
                        if r.point == pi {
                            block[col * k + row0 + ri] += v[r.component.index()] / r.sigma_m;
                        }
                    }
                };
                if let (0, Some(ff)) = (pi, focus) {
                    // The point imaged: the camera point's columns and the
                    // lean's, at both frames over the same focus.
                    let at = |f: &Frames| CameraColumns::new(robot, f, p, set, &s.axes);
                    let dz: Vec<f64> = at(ff).cols.iter().map(|v| v.z).collect();
                    let b = at(&fb).with_lean(&vb, h_b, &dz);
                    let a = at(&fa).with_lean(&va, h_a, &dz);
                    for (col, (b, a)) in b.iter().zip(&a).enumerate() {
                        put(col, b - a);
                    }
                    continue;
                }
                for (frames, sign) in [(&fb, 1.0), (&fa, -1.0)] {
                    position_columns(robot, frames, p, set, |col, v: Vector3<f64>| {
                        put(col, sign * s.axes.tr_mul(&v));
                    });
                }
            }
            row0 += s.rows.len();
        }
        Ok(k)
    }

    /// The folded factor of `[J | Δx]` at nominal + `delta`, rows weighted
    /// by `1/σ`.
    pub fn factor(&self, delta: &[f64]) -> Result<TriangularFactor, IdentifyError> {
        self.check()?;
        let robot = self.model.robot_for_rows(self.rows(), delta)?;
        let head = self.model.head_at(delta);
        fold_in_parts(
            self.model.unknowns(),
            self.steps,
            PARTS,
            64,
            |steps, first, block| self.block((&robot, &head), steps, first, block),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::preset::kr15_2;

    #[test]
    fn rows_are_differences_of_finite_differences() {
        // J(q_to) − J(q_from) against central differences of the predicted
        // move in every parameter: rows of the point itself, and rows of
        // the point a camera there images on a ruler focused elsewhere.
        // Each with the flange {n}, and with a flange turned and moved in
        // {n} (the optical axis is the flange's z, the point given in the
        // flange).
        for focus in [None, Some(vec![0.15, -0.95, 0.45, 0.15, 0.85, 0.4])] {
            for flange in [None, Some([0.3, -0.2, 0.25])] {
                let mut robot = kr15_2();
                if let Some(zyx_rad) = flange {
                    robot.flange = crate::robot::Base {
                        xyz_m: [0.01, 0.0, 0.03],
                        zyx_rad,
                    };
                }
                check_step(&robot, focus.clone());
            }
        }
    }

    fn check_step(robot: &Robot, focus: Option<Vec<f64>>) {
        let set = ParamSet::geometric(robot);
        let steps = vec![RelativeStep {
            q_from_rad: vec![0.1, -1.0, 0.5, 0.2, 0.8, 0.3],
            q_to_rad: vec![0.2, -0.9, 0.4, 0.1, 0.9, 0.5],
            rows: [Component::X, Component::Y, Component::Z]
                .iter()
                .map(|&c| RelativeRow {
                    point: 0,
                    component: c,
                    measured_m: 0.0,
                    sigma_m: 1.0,
                    image_m: 1e-4 * (1.0 + c.index() as f64),
                })
                .collect(),
            // Measurement axes of an inclined plate: rows are components
            // along its axes.
            axes: crate::robot::frame::rot_x(0.3) * crate::robot::frame::rot_y(-0.2),
            focus_q_rad: focus.clone(),
        }];
        let problem = RelativeProblem {
            model: HeadModel {
                nominal: robot,
                set: &set,
                points_m: vec![robot.in_last_frame(&Vector3::new(0.01, -0.02, 0.2))],
                // Every head unknown beside the robot's.
                head: HeadParam::all(1),
                axis_rad: [0.0; 2],
            },
            steps: &steps,
        };
        let mut block = Vec::new();
        let k = problem
            .block((robot, &problem.model.head_at(&[])), &steps, 0, &mut block)
            .unwrap();
        assert_eq!(k, 3);
        let h = 1e-6;
        let m = problem.model.unknowns();
        for col in 0..m {
            let mut d = vec![0.0; m];
            d[col] = h;
            let plus = problem.predicted_at(&d).unwrap();
            d[col] = -h;
            let minus = problem.predicted_at(&d).unwrap();
            for r in 0..3 {
                let fd = (plus[r] - minus[r]) / (2.0 * h);
                let an = block[col * k + r];
                assert!(
                    (fd - an).abs() < 1e-7 * (1.0 + fd.abs()),
                    "focus {focus:?} column {col} row {r}: {an} vs {fd}"
                );
            }
        }
        // The predicted move is the move of the point, or of where the
        // flange's z through it meets the plane through the focus's point
        // (normal: the plate's z), solved here as a ray's intersection.
        let pred = problem.predicted(robot).unwrap();
        let p = Vector3::new(0.01, -0.02, 0.2);
        let axes = steps[0].axes;
        let normal = axes.column(2).into_owned();
        let seen = |q: &[f64]| {
            let x = robot.point(q, &p).unwrap();
            let Some(qf) = &focus else { return x };
            let o = robot.point(qf, &p).unwrap();
            let a = robot.flange(q).unwrap().r * Vector3::z();
            x - (x - o).dot(&normal) / a.dot(&normal) * a
        };
        let mv = seen(&steps[0].q_to_rad) - seen(&steps[0].q_from_rad);
        for (r, p) in pred.iter().enumerate() {
            let expect = axes.column(r).dot(&mv);
            assert!(
                (p - expect).abs() < 1e-15,
                "focus {focus:?} row {r}: {p} vs {expect}"
            );
        }
        // Δx = measured − predicted.
        for r in 0..3 {
            assert!((block[m * k + r] + pred[r]).abs() < 1e-15);
        }
    }
}
