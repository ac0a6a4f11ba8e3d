//! Each line's free drifts — its ruler's yaw on the plate, its flat's
//! slope along the line — as values: the identification eliminates them
//! with the offsets ([`super::series`]); here they are recovered at an
//! estimate, with what they change by per unknown, so that their σ can
//! carry the robot's uncertainty as well as the frames' noise.

use serde::{Deserialize, Serialize};

use nalgebra::DVector;

use super::IdentifyError;
use super::marks::Elimination;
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
    /// for the flat's slope under the lasers, one for all of a line's
    /// (m of Δz per m along the line).
    pub component: Component,
    /// The drift the frames show with the model at δ (rad), the
    /// uncertified graduations at their estimate.
    pub value: f64,
    /// Its change per unit of each of the model's unknowns (per parameter
    /// unit), the graduations estimated again: to first order the drift at
    /// δ + Δ is `value + columns·Δ`.
    pub columns: Vec<f64>,
    /// Its 1σ from its own rows' noise, the model and the graduations held
    /// (rad).
    pub noise_sd: f64,
    /// What the graduations' estimates add to its noise, as a vector over
    /// their determined directions (rad; empty without uncertified
    /// graduations): the variance is `|mark_noise|²`, and two drifts'
    /// covariance through the marks they share is the dot product of
    /// theirs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mark_noise: Vec<f64>,
}

/// Relative size of a drift's dependence on graduation combinations the
/// frames do not determine above which the drift is not reported: those
/// combinations read like the drift itself.
const CONFOUNDED: f64 = 1e-6;

impl SeriesProblem<'_> {
    /// Every series' free drifts at nominal + `delta`, in series order
    /// (see [`Self::drifts_and_left_out`]).
    pub fn drifts(&self, delta: &[f64]) -> Result<Vec<DriftFit>, IdentifyError> {
        Ok(self.drifts_and_left_out(delta)?.0)
    }

    /// Every series' free drifts at nominal + `delta`, in series order,
    /// and the series whose drift was left out. With uncertified
    /// graduations the drift is the one left once their errors are
    /// estimated (from the same rows, jointly with every series): its
    /// value, columns and noise carry theirs. A drift that a combination
    /// of graduations the frames do not determine would change is left
    /// out (not met on a line whose frames move along it): its series is
    /// in the second list.
    pub fn drifts_and_left_out(
        &self,
        delta: &[f64],
    ) -> Result<(Vec<DriftFit>, Vec<usize>), IdentifyError> {
        self.check()?;
        let robot = self.model.robot_at(delta)?;
        let head = self.model.head_at(delta);
        let (all, el) = self.all_groups((&robot, &head))?;
        let m = self.model.unknowns();
        let (mut out, mut left_out) = (Vec::new(), Vec::new());
        for (index, groups) in all.into_iter().enumerate() {
            for g in groups {
                let Some(d) = g.drift else { continue };
                match with_marks(&d, &el, m) {
                    Some(fit) => out.push(DriftFit {
                        series: index,
                        component: g.component,
                        ..fit
                    }),
                    None => left_out.push(index),
                }
            }
        }
        Ok((out, left_out))
    }
}

/// A drift `d` removed from rows whose first `m` columns are the model's
/// and the rest the graduations' that `el` eliminated: its value and
/// columns with the graduations at their estimate, its noise; `None`
/// where the graduations the frames do not determine would move it.
fn with_marks(d: &Removed, el: &Elimination, m: usize) -> Option<DriftFit> {
    // Δx = y − p(δ): Δx's drift falls as p's rises.
    let mut fit = DriftFit {
        series: 0,
        component: Component::X,
        value: d.value,
        columns: d.slopes[..m.min(d.slopes.len())]
            .iter()
            .map(|s| -s)
            .collect(),
        noise_sd: 1.0 / d.information.sqrt(),
        mark_noise: Vec::new(),
    };
    let s_g = &d.slopes[m.min(d.slopes.len())..];
    if s_g.iter().all(|s| *s == 0.0) {
        return Some(fit);
    }
    // Graduations move it but were not estimated: nothing to correct by.
    if s_g.len() != el.solution.nrows() || el.solution.ncols() != m + 1 {
        return None;
    }
    // The rows' drift is the true one plus s_g·e: with ê = the estimates
    // (from Δx, and per model column as they move with δ), the drift is
    // value − s_g·ê, and ê's covariance spread·spreadᵀ adds to its noise
    // (the drift's own estimate is uncorrelated with ê: ê is solved from
    // rows with the drift already projected out).
    let sg = DVector::from_column_slice(s_g);
    let along = el.solution.tr_mul(&sg);
    let last = along.len() - 1;
    fit.value -= along[last];
    for (c, a) in fit.columns.iter_mut().zip(along.iter()) {
        *c += a;
    }
    let noise = el.spread.tr_mul(&sg);
    // The part of s_g the determined directions do not span: spread's
    // columns are those (orthogonal) directions, each over its singular
    // value.
    let mut unseen = sg.clone();
    for v in el.spread.column_iter() {
        let v = v.normalize();
        unseen -= &v * v.dot(&sg);
    }
    if unseen.norm() > CONFOUNDED * sg.norm() {
        return None;
    }
    fit.mark_noise = noise.iter().copied().collect();
    Some(fit)
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, Matrix3, Vector3};

    use super::*;
    use crate::identify::head::HeadParam;
    use crate::identify::relative::HeadModel;
    use crate::identify::series::{FreeMark, Series, SeriesFrame, SeriesRow};
    use crate::robot::ParamSet;
    use crate::robot::frame::rot_x;
    use crate::robot::preset::kr15_2;

    /// Each fit's columns against central differences of its value in
    /// every unknown of `problem` (step 1e-6 in parameter units), to 1e-6
    /// of its largest column.
    fn columns_are_central_differences(problem: &SeriesProblem<'_>, fits: &[DriftFit]) {
        let m = problem.model.unknowns();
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
                head: HeadParam::all(1),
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
        columns_are_central_differences(&problem, &fits);
    }

    #[test]
    fn with_shared_graduations_a_yaw_is_the_joint_least_squares_one() {
        // Two series read graduations 0..5, one per frame, each along its
        // ruler turned by its own ψ: the along row reads x' + ψ·across −
        // sign·e. The series' poses differ (the algebra is what is tested,
        // not a plan). The yaws, their σ's and their covariance must be
        // those of one dense least squares over both series' offsets,
        // yaws and the graduations (one pinned: their common part is the
        // offsets'), computed here; the columns central differences.
        let robot = kr15_2();
        let set = ParamSet::geometric(&robot);
        let base: Vec<Vec<f64>> = (0..6)
            .map(|k| {
                let t = k as f64 * 0.08;
                vec![0.1 + t, -1.0 + 0.4 * t, 0.5 - t, 0.2 * t, 0.8 + t, 0.3 - t]
            })
            .collect();
        let other: Vec<Vec<f64>> = (base.iter().rev())
            .map(|q| {
                let mut q = q.clone();
                q[0] += 0.05;
                q[3] += 0.3;
                q[5] -= 0.4;
                q
            })
            .collect();
        let point = Vector3::new(0.01, 0.0, 0.2);
        let e = [3e-6, -1e-6, 2e-6, 0.5e-6, -4.5e-6, 1e-6];
        let sigma = [2e-8, 3e-8];
        let focus = |q: &[f64]| robot.point(q, &point).unwrap();
        let camera = |q: &[f64], at: &Vector3<f64>| {
            let x = robot.point(q, &point).unwrap();
            let a = robot.flange(q).unwrap().r * Vector3::z();
            x + (-(x - at).z / a.z) * a
        };
        let row = |component, measured_m, sigma_m| SeriesRow {
            point: 0,
            component,
            measured_m,
            sigma_m,
            image_m: 0.0,
        };
        // (psi, sign, offsets) per series; frame k reads graduation k.
        let laid = [(150e-6, 1.0, [3e-4, -2e-4]), (-80e-6, -1.0, [-1e-4, 5e-4])];
        let poses = [&base, &other];
        let series: Vec<Series> = (0..2)
            .map(|i| {
                let (psi, sign, off) = laid[i];
                let at = focus(&poses[i][0]);
                Series {
                    frames: (poses[i].iter().enumerate())
                        .map(|(k, q)| {
                            let p = camera(q, &at);
                            let (x, y) = (p.x + off[0], p.y + off[1]);
                            let a = (x + psi * y - sign * e[k]) / (1.0 + psi * psi);
                            SeriesFrame {
                                q_rad: q.clone(),
                                rows: vec![
                                    row(Component::X, a, sigma[0]),
                                    row(Component::Y, y - psi * a, sigma[1]),
                                ],
                                mark: Some(FreeMark {
                                    mark: k as i64,
                                    sign,
                                }),
                            }
                        })
                        .collect(),
                    axes: Matrix3::identity(),
                    trends: vec![Component::Y],
                    along: Component::X,
                    focus_q_rad: None,
                }
            })
            .collect();
        let problem = SeriesProblem {
            model: HeadModel {
                nominal: &robot,
                set: &set,
                points_m: vec![point],
                head: Vec::new(),
                axis_rad: [0.0; 2],
            },
            series: &series,
        };
        let m = problem.model.unknowns();
        let fits = problem.drifts(&vec![0.0; m]).unwrap();
        assert_eq!(fits.len(), 2);
        for (fit, (psi, ..)) in fits.iter().zip(laid) {
            assert!((fit.value - psi).abs() < 1e-10, "{} vs {psi}", fit.value);
            assert!(!fit.mark_noise.is_empty());
        }
        // The dense problem: columns offsets (4), yaws (2), graduations
        // 1..5; rows weighted by 1/σ.
        let mut x = DMatrix::<f64>::zeros(24, 11);
        for (i, s) in series.iter().enumerate() {
            let sign = laid[i].1;
            for (k, f) in s.frames.iter().enumerate() {
                let (a, b) = (f.rows[0].measured_m, f.rows[1].measured_m);
                let r = 12 * i + 2 * k;
                x[(r, 2 * i)] = 1.0 / sigma[0];
                x[(r, 4 + i)] = b / sigma[0];
                if k > 0 {
                    x[(r, 5 + k)] = -sign / sigma[0];
                }
                x[(r + 1, 2 * i + 1)] = 1.0 / sigma[1];
                x[(r + 1, 4 + i)] = -a / sigma[1];
            }
        }
        let cov = (x.transpose() * &x).try_inverse().unwrap();
        let var =
            |f: &DriftFit| f.noise_sd.powi(2) + f.mark_noise.iter().map(|v| v * v).sum::<f64>();
        for (i, f) in fits.iter().enumerate() {
            let dense = cov[(4 + i, 4 + i)];
            assert!((var(f) / dense - 1.0).abs() < 1e-6, "{} vs {dense}", var(f));
            // The graduations' part is a real share of it.
            assert!(f.mark_noise.iter().map(|v| v * v).sum::<f64>() > 1e-3 * dense);
        }
        let shared: f64 = (fits[0].mark_noise.iter())
            .zip(&fits[1].mark_noise)
            .map(|(a, b)| a * b)
            .sum();
        let dense = cov[(4, 5)];
        assert!(
            (shared - dense).abs() < 1e-6 * (cov[(4, 4)] * cov[(5, 5)]).sqrt(),
            "{shared} vs {dense}"
        );
        // Columns against central differences, the graduations estimated
        // again at each δ.
        columns_are_central_differences(&problem, &fits);
    }

    #[test]
    fn a_drift_the_graduations_read_like_is_left_out() {
        // One series whose frames all read the same place along the
        // ruler but another across, each a graduation of its own (the
        // algebra, not a plan): the along rows' turn regressor is the
        // across place, which the graduations' errors can take whole, and
        // the across rows say nothing of the turn (their regressor, the
        // along place, is one constant). The yaw is not reported.
        let robot = kr15_2();
        let set = ParamSet::geometric(&robot);
        let row = |component, measured_m| SeriesRow {
            point: 0,
            component,
            measured_m,
            sigma_m: 2e-8,
            image_m: 0.0,
        };
        let series = vec![Series {
            frames: (0..6)
                .map(|k| SeriesFrame {
                    q_rad: vec![0.1 + 0.01 * k as f64, -1.0, 0.5, 0.0, 0.8, 0.3],
                    rows: vec![row(Component::X, 0.01), row(Component::Y, 1e-3 * k as f64)],
                    mark: Some(FreeMark { mark: k, sign: 1.0 }),
                })
                .collect(),
            axes: Matrix3::identity(),
            trends: vec![Component::Y],
            along: Component::X,
            focus_q_rad: None,
        }];
        let problem = SeriesProblem {
            model: HeadModel {
                nominal: &robot,
                set: &set,
                points_m: vec![Vector3::new(0.0, 0.0, 0.2)],
                head: Vec::new(),
                axis_rad: [0.0; 2],
            },
            series: &series,
        };
        let m = problem.model.unknowns();
        let (fits, left_out) = problem.drifts_and_left_out(&vec![0.0; m]).unwrap();
        assert!(fits.is_empty(), "{fits:?}");
        assert_eq!(left_out, vec![0]);
        // The same frames with a certified rule: the yaw is reported.
        let mut certified = series.clone();
        for f in &mut certified[0].frames {
            f.mark = None;
        }
        let problem = SeriesProblem {
            series: &certified,
            ..problem
        };
        let (fits, left_out) = problem.drifts_and_left_out(&vec![0.0; m]).unwrap();
        assert_eq!((fits.len(), left_out.len()), (1, 0));
    }
}
