//! Each line's free drifts — its ruler's yaw on the plate, its flat's
//! slope along the line — as values: the identification eliminates them
//! with the offsets ([`super::series`]); here they are recovered at an
//! estimate, with what they change by per unknown, so that their σ can
//! carry the robot's uncertainty as well as the frames' noise.

use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::series::SeriesProblem;
use crate::robot::Component;

/// A drift as one group's rows show it, in the rows' own convention.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Removed {
    /// The weighted least-squares coefficient of the rows' Δx on the
    /// regressor, offsets free.
    pub value: f64,
    /// The same regression of each Jacobian column.
    pub slopes: Vec<f64>,
    /// `Σ w·t²` over the centred regressors (w = 1/σ²): the coefficient's
    /// noise variance is its inverse.
    pub information: f64,
}

/// One series' free drift at nominal + δ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriftFit {
    /// The series, by index.
    pub series: usize,
    /// Whose drift: the camera's across component for the ruler's turn
    /// (the along row reads +ψ·across, the across row −ψ·along; rad), `Z`
    /// for the laser point's slope (m of Δz per m along the line).
    pub component: Component,
    /// The drift the frames show with the model at δ (rad).
    pub value: f64,
    /// Its change per unit of each of the model's unknowns (per parameter
    /// unit): to first order the drift at δ + Δ is `value + columns·Δ`.
    pub columns: Vec<f64>,
    /// Its 1σ from the frames' noise with the model held (rad).
    pub noise_sd: f64,
}

impl SeriesProblem<'_> {
    /// Every series' free drifts at nominal + `delta`, in series order.
    /// Empty where graduations are free too: their errors would have to be
    /// eliminated from the drifts first, which is not done.
    pub fn drifts(&self, delta: &[f64]) -> Result<Vec<DriftFit>, IdentifyError> {
        self.check()?;
        if !self.free_marks().is_empty() {
            return Ok(Vec::new());
        }
        let robot = self.model.robot_at(delta)?;
        let head = self.model.head_at(delta);
        let mut out = Vec::new();
        for index in 0..self.series.len() {
            for g in self.groups((&robot, &head), index, &[])? {
                let Some(d) = g.drift else { continue };
                out.push(DriftFit {
                    series: index,
                    component: g.component,
                    value: d.value,
                    // Δx = y − p(δ): Δx's drift falls as p's rises.
                    columns: d.slopes.iter().map(|s| -s).collect(),
                    noise_sd: 1.0 / d.information.sqrt(),
                });
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::identify::head::HeadParam;
    use crate::identify::relative::HeadModel;
    use crate::identify::series::{Series, SeriesFrame, SeriesRow};
    use crate::robot::ParamSet;
    use crate::robot::frame::rot_x;
    use crate::robot::preset::kr15_2;

    #[test]
    fn drifts_are_the_synthesised_ones_and_move_with_the_unknowns_as_finite_differences() {
        // A line along the x of a tilted plate: the camera's frames with
        // its ruler turned by ψ, the laser's over a flat rising `slope`
        // per metre, synthesised here from the robot's points.
        let robot = kr15_2();
        let set = ParamSet::geometric(&robot);
        let (psi, slope) = (150e-6, -40e-6);
        let qs: Vec<Vec<f64>> = (0..6)
            .map(|k| {
                let t = k as f64 * 0.08;
                vec![0.1 + t, -1.0 + 0.4 * t, 0.5 - t, 0.2 * t, 0.8 + t, 0.3 - t]
            })
            .collect();
        let points = vec![Vector3::new(0.0, 0.0, 0.2), Vector3::new(0.0, 0.025, 0.2)];
        let axes = rot_x(0.2);
        let sigma = [2e-8, 3e-8, 4e-7];
        // The camera images where the flange's z through its point meets
        // the plane through the first frame's point (normal: plate z);
        // the laser point as it is; both in the plate's axes.
        let normal = axes.column(2).into_owned();
        let focus = robot.point(&qs[0], &points[0]).unwrap();
        let camera = |q: &[f64]| {
            let x = robot.point(q, &points[0]).unwrap();
            let a = robot.flange(q).unwrap().r * Vector3::z();
            let t = -(x - focus).dot(&normal) / a.dot(&normal);
            axes.tr_mul(&(x + t * a))
        };
        let laser = |q: &[f64]| axes.tr_mul(&robot.point(q, &points[1]).unwrap());
        let row = |point, component, measured_m, sigma_m| SeriesRow {
            point,
            component,
            measured_m,
            sigma_m,
            image_m: 0.0,
        };
        // Measured (a, b) = the place with offsets (x', y') and the turn
        // of the measured places: a = x' + ψ·b, b = y' − ψ·a.
        let turned = |q: &[f64]| {
            let p = camera(q);
            let (x, y) = (p.x + 3e-4, p.y - 2e-4);
            let d = 1.0 + psi * psi;
            vec![
                row(0, Component::X, (x + psi * y) / d, sigma[0]),
                row(0, Component::Y, (y - psi * x) / d, sigma[1]),
            ]
        };
        let risen = |q: &[f64]| {
            let p = laser(q);
            vec![row(1, Component::Z, p.z + 1e-3 + slope * p.x, sigma[2])]
        };
        let series_of = |rows: &dyn Fn(&[f64]) -> Vec<SeriesRow>, trend| Series {
            frames: (qs.iter())
                .map(|q| SeriesFrame {
                    q_rad: q.clone(),
                    rows: rows(q),
                    mark: None,
                })
                .collect(),
            axes,
            trends: vec![trend],
            along: Component::X,
            focus_q_rad: None,
        };
        let series = vec![
            series_of(&turned, Component::Y),
            series_of(&risen, Component::Z),
        ];
        let problem = SeriesProblem {
            model: HeadModel {
                nominal: &robot,
                set: &set,
                points_m: points.clone(),
                head: HeadParam::ALL.to_vec(),
                axis_rad: [0.0; 2],
            },
            series: &series,
        };
        let m = problem.model.unknowns();
        let fits = problem.drifts(&vec![0.0; m]).unwrap();
        assert_eq!(fits.len(), 2);
        assert_eq!((fits[0].series, fits[0].component), (0, Component::Y));
        assert_eq!((fits[1].series, fits[1].component), (1, Component::Z));
        assert!(
            (fits[0].value - psi).abs() < 1e-12,
            "turn {}",
            fits[0].value
        );
        assert!(
            (fits[1].value - slope).abs() < 1e-12,
            "slope {}",
            fits[1].value
        );
        // The slope's noise: 1/√Σ((t − t̄)/σ)² over the laser's places
        // along plate x.
        let t: Vec<f64> = qs.iter().map(|q| laser(q).x).collect();
        let mean = t.iter().sum::<f64>() / t.len() as f64;
        let info: f64 = t.iter().map(|t| ((t - mean) / sigma[2]).powi(2)).sum();
        assert!((fits[1].noise_sd * info.sqrt() - 1.0).abs() < 1e-9);
        // Columns against central differences.
        let h = 1e-6;
        let value = |d: &[f64], i: usize| problem.drifts(d).unwrap()[i].value;
        for (i, fit) in fits.iter().enumerate() {
            let size = fit.columns.iter().fold(0.0f64, |a, c| a.max(c.abs()));
            assert!(size > 0.0);
            for col in 0..m {
                let mut d = vec![0.0; m];
                d[col] = h;
                let plus = value(&d, i);
                d[col] = -h;
                let fd = (plus - value(&d, i)) / (2.0 * h);
                assert!(
                    (fd - fit.columns[col]).abs() < 1e-6 * size,
                    "series {i} column {col}: {} vs {fd}",
                    fit.columns[col]
                );
            }
        }
    }
}
