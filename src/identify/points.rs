//! Identification from measured positions of a point on the robot: rows
//! `Δx = measured − FK(ρ)` and their Jacobian, folded in parallel.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::qr::{TriangularFactor, fold_in_parts};
use crate::robot::jacobian::position_columns;
use crate::robot::model::Kinematics;
use crate::robot::{Component, Frames, ParamSet, Robot};

/// One measured configuration: joint values and where the point really was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointMeasurement {
    /// Controller joint values ψ (rad).
    pub q_rad: Vec<f64>,
    /// Measured world position of the point (m).
    pub measured_m: [f64; 3],
    /// Standard deviation of each measured coordinate (m), overriding the
    /// problem's `sigma_m` for this measurement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<[f64; 3]>,
}

/// A point-position identification problem.
///
/// # Example
///
/// The tool point of a KR-15/2 whose a₂ is 0.5 mm long and α₃ 1 mrad off,
/// measured exactly at 99 of the paper's 100 poses; the identified model must
/// then predict the actual robot at a pose it never saw:
///
/// ```
/// use straightedge::identify::{IterateOptions, PointMeasurement, PointProblem, iterate};
/// use straightedge::robot::{ParamId, ParamSet, preset};
///
/// let nominal = preset::kr15_2();
/// let set = ParamSet::geometric(&nominal);
/// let mut errors = vec![0.0; set.len()];
/// for (name, error) in [("a2", 0.5e-3), ("alpha3", 1e-3)] {
///     let id = ParamId::parse(name)?;
///     errors[set.index_of(id).ok_or(name)?] = error;
/// }
/// let actual = nominal.perturbed(&set, &errors)?;
/// // The paper's poses (Table 2): all but the last measured, that one held out.
/// let poses = straightedge::synth::paper::poses();
/// let measurements = poses[..poses.len() - 1]
///     .iter()
///     .map(|q| {
///         let p = actual.tool_point(q)?;
///         Ok(PointMeasurement { q_rad: q.clone(), measured_m: [p.x, p.y, p.z], sigma_m: None })
///     })
///     .collect::<Result<Vec<_>, straightedge::robot::RobotError>>()?;
/// let problem = PointProblem::tool_point(&nominal, &set, &measurements, 1.0);
/// let report = iterate(&errors.iter().map(|_| 0.0).collect::<Vec<_>>(),
///     |d| problem.factor(d), &IterateOptions::default())?;
/// assert!(report.termination.converged());
/// let calibrated = problem.robot_at(&report.estimate)?;
/// let held_out = poses.last().ok_or("no poses")?;
/// let miss = calibrated.tool_point(held_out)? - actual.tool_point(held_out)?;
/// assert!(miss.norm() < 1e-9, "{miss}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct PointProblem<'a> {
    /// The model being corrected (nominal parameters).
    pub nominal: &'a Robot,
    /// The parameters identified, in column order.
    pub set: &'a ParamSet,
    /// The measured point in the last frame (m).
    pub point_m: Vector3<f64>,
    /// Which position components are measured (x, y and/or z).
    pub rows: Vec<Component>,
    /// Standard deviation of one measured coordinate (m), unless a
    /// measurement gives its own; rows are weighted by `1/σ`. Use 1.0 for
    /// unweighted rows in metres.
    pub sigma_m: f64,
    /// The measurements.
    pub measurements: &'a [PointMeasurement],
}

/// The robot a factor is computed at, with its kinematics and the rows'
/// default weight (1/σ, 1/m).
struct Linearization<'r> {
    kin: Kinematics<'r>,
    robot: &'r Robot,
    weight: f64,
}

/// Poses per folded block: large enough to amortise the fold, small enough
/// for the block to stay in cache.
const CHUNK: usize = 96;
/// Parallel parts of the rows (fixed, for reproducible results).
const PARTS: usize = 8;

impl<'a> PointProblem<'a> {
    /// Writes the weighted rows of `chunk` (measurements `first..`) into
    /// `block`, column by column, with Δx last; `frames` is scratch.
    fn block(
        &self,
        at: &Linearization<'_>,
        chunk: &[PointMeasurement],
        first: usize,
        frames: &mut Frames,
        block: &mut Vec<f64>,
    ) -> Result<(), IdentifyError> {
        let (kin, robot, w) = (&at.kin, at.robot, at.weight);
        let n = self.set.len();
        let k = chunk.len() * self.rows.len();
        block.clear();
        block.resize(k * (n + 1), 0.0);
        for (pi, m) in chunk.iter().enumerate() {
            let index = first + pi;
            kin.frames_into(&m.q_rad, frames)
                .map_err(|source| IdentifyError::Measurement { index, source })?;
            let p = frames.frames[robot.dof()].point(&self.point_m);
            let mut weights = [w; 3];
            if let Some(sigma) = m.sigma_m {
                for (wc, s) in weights.iter_mut().zip(sigma) {
                    if !(s.is_finite() && s > 0.0) {
                        return Err(IdentifyError::BadRowSigma { index, sigma_m: s });
                    }
                    *wc = 1.0 / s;
                }
            }
            for (ri, c) in self.rows.iter().enumerate() {
                let row = pi * self.rows.len() + ri;
                let dx = m.measured_m[c.index()] - p[c.index()];
                if !dx.is_finite() {
                    return Err(IdentifyError::NonFiniteRow { index });
                }
                block[n * k + row] = weights[c.index()] * dx;
            }
            position_columns(robot, frames, &self.point_m, self.set, |col, v| {
                for (ri, c) in self.rows.iter().enumerate() {
                    block[col * k + pi * self.rows.len() + ri] = weights[c.index()] * v[c.index()];
                }
            });
        }
        Ok(())
    }

    /// The usual problem: x, y and z of the robot's own tool point, every
    /// coordinate with standard deviation `sigma_m` (m) unless a
    /// measurement gives its own.
    pub fn tool_point(
        nominal: &'a Robot,
        set: &'a ParamSet,
        measurements: &'a [PointMeasurement],
        sigma_m: f64,
    ) -> Self {
        PointProblem {
            nominal,
            set,
            point_m: nominal.tool(),
            rows: Component::POSITION.to_vec(),
            sigma_m,
            measurements,
        }
    }

    /// The robot at nominal + `delta`.
    pub fn robot_at(&self, delta: &[f64]) -> Result<Robot, IdentifyError> {
        Ok(self.nominal.perturbed(self.set, delta)?)
    }

    /// The folded factor of `[J | Δx]` at nominal + `delta`.
    pub fn factor(&self, delta: &[f64]) -> Result<TriangularFactor, IdentifyError> {
        if self.rows.is_empty() || self.rows.iter().any(|c| !c.is_position()) {
            return Err(IdentifyError::BadRows);
        }
        if !(self.sigma_m.is_finite() && self.sigma_m > 0.0) {
            return Err(IdentifyError::BadSigma(self.sigma_m));
        }
        let robot = self.robot_at(delta)?;
        let at = Linearization {
            kin: robot.kinematics(),
            robot: &robot,
            weight: 1.0 / self.sigma_m,
        };
        let n = self.set.len();
        // A fixed partition, folded in order and merged in order: the
        // result does not depend on the number of threads.
        fold_in_parts(n, self.measurements, PARTS, CHUNK, |chunk, first, block| {
            let mut frames = Frames::default();
            self.block(&at, chunk, first, &mut frames, block)?;
            Ok(chunk.len() * self.rows.len())
        })
    }
}
