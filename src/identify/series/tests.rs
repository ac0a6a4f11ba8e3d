//! Tests of the series' elimination: offsets, drifts and the ruler's
//! turn against direct fits, and the factor against finite differences.

use super::*;
use crate::robot::ParamSet;
use crate::robot::preset::kr15_2;

#[test]
fn a_turn_is_removed_jointly_from_along_and_across_rows() {
    // Two groups (along, across) of 6 rows each: offsets a, c, a turn ψ
    // reading +ψ·t on the along rows and −ψ·s on the across rows, plus
    // a column each, weights unequal. After the offsets and the turn
    // are removed, Δx and the columns are their residuals of a direct
    // weighted least-squares fit of [1_along, 1_across, regressor]
    // (nalgebra's SVD), computed here.
    let t = [0.3, -1.2, 2.0, 0.7, -0.4, 1.1];
    let sx = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    let sig = [1.0, 2.0, 0.5, 1.5, 1.0, 0.8];
    let psi = 0.01;
    let build = |component, reg: &[f64], off: f64, col: &[f64]| Group {
        component,
        series: 0,
        jac: col.iter().map(|c| vec![*c]).collect(),
        dx: reg
            .iter()
            .zip(col)
            .map(|(r, c)| off + psi * r + 0.1 * c)
            .collect(),
        sigma: sig.to_vec(),
        along: reg.to_vec(),
        eliminated: 1,
        drift: None,
    };
    let neg: Vec<f64> = sx.iter().map(|v| -v).collect();
    let col_a = [0.5, -0.1, 0.2, 0.9, -0.3, 0.4];
    let col_c = [-0.2, 0.6, 0.1, -0.7, 0.3, 0.8];
    let mut groups: Vec<Group> = [
        build(Component::X, &t, 2.0, &col_a),
        build(Component::Y, &neg, -1.0, &col_c),
    ]
    .into_iter()
    .filter_map(|g| without_offset(g, 1))
    .collect();
    remove_joint_drift(&mut groups, Component::Y);
    // The direct fit, rows weighted by 1/σ.
    let rows = 12;
    let a = DMatrix::from_fn(rows, 3, |i, j| {
        let (g, k) = (i / 6, i % 6);
        let reg = if g == 0 { t[k] } else { neg[k] };
        let v = match j {
            0 => f64::from(u8::from(g == 0)),
            1 => f64::from(u8::from(g == 1)),
            _ => reg,
        };
        v / sig[k]
    });
    let fit = |y: &[f64]| {
        let b = nalgebra::DVector::from_fn(rows, |i, _| y[i] / sig[i % 6]);
        let x = a.clone().svd(true, true).solve(&b, 1e-12).unwrap();
        let r = (b - &a * &x)
            .iter()
            .zip(0..)
            .map(|(r, i)| r * sig[i % 6])
            .collect::<Vec<f64>>();
        (r, x[2])
    };
    let dx: Vec<f64> = (0..rows)
        .map(|i| build_dx(i, &t, &neg, psi, &col_a, &col_c))
        .collect();
    let col: Vec<f64> = (0..rows)
        .map(|i| if i < 6 { col_a[i] } else { col_c[i - 6] })
        .collect();
    let ((rdx, turn_dx), (rcol, turn_col)) = (fit(&dx), fit(&col));
    for i in 0..rows {
        let g = &groups[i / 6];
        assert!(
            (g.dx[i % 6] - rdx[i]).abs() < 1e-12,
            "row {i}: {} vs {}",
            g.dx[i % 6],
            rdx[i]
        );
        assert!((g.jac[i % 6][0] - rcol[i]).abs() < 1e-12, "row {i}");
    }
    // The turn counts once, on the across group, which keeps its
    // coefficients: the direct fit's (ψ + 0.1·the column's), and its
    // information Σ(t − t̄)²/σ² over both groups.
    assert_eq!((groups[0].eliminated, groups[1].eliminated), (1, 2));
    assert!(groups[0].drift.is_none());
    let drift = groups[1].drift.as_ref().unwrap();
    assert!((drift.value - turn_dx).abs() < 1e-12);
    assert!((drift.slopes[0] - turn_col).abs() < 1e-12);
    let centred = |r: &[f64]| {
        let w: Vec<f64> = sig.iter().map(|s| s.powi(-2)).collect();
        let mean = r.iter().zip(&w).map(|(r, w)| r * w).sum::<f64>() / w.iter().sum::<f64>();
        r.iter()
            .zip(&w)
            .map(|(r, w)| w * (r - mean).powi(2))
            .sum::<f64>()
    };
    assert!((drift.information - centred(&t) - centred(&neg)).abs() < 1e-9);
}

/// Row `i` of the turn test's Δx.
fn build_dx(i: usize, t: &[f64], neg: &[f64], psi: f64, ca: &[f64], cc: &[f64]) -> f64 {
    if i < 6 {
        2.0 + psi * t[i] + 0.1 * ca[i]
    } else {
        -1.0 + psi * neg[i - 6] + 0.1 * cc[i - 6]
    }
}

#[test]
fn series_in_rotated_axes_match_finite_differences() {
    // Frames of an inclined plate: rows along its axes, offsets (and,
    // the second time, the y and z drift along the line) eliminated.
    // Residuals against the points' positions computed here, and the
    // factor's normal matrix against central differences of the
    // residuals.
    use crate::robot::frame::{rot_x, rot_y};
    let robot = kr15_2();
    let set = ParamSet::geometric(&robot);
    let axes = rot_x(0.26) * rot_y(-0.1);
    let qs: Vec<Vec<f64>> = (0..5)
        .map(|k| {
            let t = k as f64 * 0.1;
            vec![0.1 + t, -1.0 + 0.5 * t, 0.5 - t, 0.2 * t, 0.8 + t, 0.3 - t]
        })
        .collect();
    // The camera point and the lasers' mean spot alone (the steps'
    // points), then with each laser's spot, read one row per laser.
    let mean = vec![Vector3::new(0.0, 0.0, 0.2), Vector3::new(0.0, 0.025, 0.2)];
    let mut per_laser = mean.clone();
    per_laser.extend([
        Vector3::new(-0.03, 0.025, 0.2),
        Vector3::new(0.03, 0.02, 0.2),
    ]);
    // Image parts that differ from frame to frame, so that the
    // magnification's column is not a constant.
    let row = |point, component, k: usize| SeriesRow {
        point,
        component,
        measured_m: 0.0,
        sigma_m: 1.0,
        image_m: if point == 0 {
            1e-4 * (k as f64 - 1.5) * (1.0 + component.index() as f64)
        } else {
            0.0
        },
    };
    for (points, lasers) in [(&mean, vec![1]), (&per_laser, vec![2, 3])] {
        for trends in [vec![], vec![Component::Y, Component::Z]] {
            let series = vec![Series {
                frames: qs
                    .iter()
                    .enumerate()
                    .map(|(k, q)| SeriesFrame {
                        q_rad: q.clone(),
                        rows: [row(0, Component::X, k), row(0, Component::Y, k)]
                            .into_iter()
                            .chain(lasers.iter().map(|&p| row(p, Component::Z, k)))
                            .collect(),
                        mark: None,
                    })
                    .collect(),
                axes,
                trends: trends.clone(),
                along: Component::X,
                // Focused at the first frame, or at a pose of its own.
                focus_q_rad: (!trends.is_empty()).then(|| qs[2].clone()),
            }];
            check_series(&robot, &set, points, &series, &qs);
        }
    }
}

/// Residuals of `series` (all rows measured 0, σ 1) against −(p − fit),
/// the fit a mean or a line in the row's own point's plate x computed
/// here, and the factor's normal matrix against finite differences.
fn check_series(
    robot: &Robot,
    set: &ParamSet,
    points: &[Vector3<f64>],
    series: &[Series],
    qs: &[Vec<f64>],
) {
    let problem = SeriesProblem {
        model: HeadModel {
            nominal: robot,
            set,
            points_m: points.to_vec(),
            // Every head unknown beside the robot's.
            head: crate::identify::head::HeadParam::all(points.len().saturating_sub(2).max(1)),
            axis_rad: [0.0; 2],
        },
        series,
    };
    let axes = series[0].axes;
    let res = problem.residuals(robot).unwrap();
    // The camera images where the flange's z through its point meets
    // the plane focused at the first frame (normal: the plate's z),
    // solved here as a ray's intersection with that plane.
    let normal = axes.column(2).into_owned();
    let focus_q = series[0].focus_q_rad.as_deref().unwrap_or(&qs[0]);
    let focus = robot.point(focus_q, &points[0]).unwrap();
    let plate = |q: &[f64], p: usize| {
        let x = robot.point(q, &points[p]).unwrap();
        if p > 0 {
            return axes.tr_mul(&x);
        }
        let a = robot.flange(q).unwrap().r * Vector3::z();
        let t = -(x - focus).dot(&normal) / a.dot(&normal);
        axes.tr_mul(&(x + t * a))
    };
    // Per (point, component) group, as the rows come: the values and the
    // drift's regressor (the described point itself).
    let mut keys: Vec<(usize, Component)> = Vec::new();
    for r in &series[0].frames[0].rows {
        keys.push((r.point, r.component));
    }
    let centred = |v: &[f64]| -> Vec<f64> {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| x - m).collect()
    };
    let groups: Vec<(usize, Component, Vec<f64>, Vec<f64>)> = (keys.iter())
        .map(|&(p, comp)| {
            let v: Vec<f64> = qs.iter().map(|q| plate(q, p)[comp.index()]).collect();
            let along: Vec<f64> = (qs.iter())
                .map(|q| axes.tr_mul(&robot.point(q, &points[p]).unwrap())[0])
                .collect();
            (p, comp, centred(&v), centred(&along))
        })
        .collect();
    // The camera's free drift is the ruler's turn, whose regressors are
    // the measured places: all 0 here, so nothing is removed
    // (remove_joint_drift has its own test); the lasers' heights keep one
    // slope of the flat over all of them.
    let sloped = |p: usize, comp: Component| series[0].trends.contains(&comp) && p > 0;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (p, comp, v, a) in &groups {
        if sloped(*p, *comp) {
            sxy += v.iter().zip(a).map(|(v, a)| v * a).sum::<f64>();
            sxx += a.iter().map(|a| a * a).sum::<f64>();
        }
    }
    let mut expect = Vec::new();
    for (p, comp, v, a) in &groups {
        let slope = if sloped(*p, *comp) { sxy / sxx } else { 0.0 };
        expect.extend(v.iter().zip(a).map(|(x, a)| -(x - slope * a)));
    }
    assert_eq!(res.len(), expect.len());
    for (r, e) in res.iter().zip(&expect) {
        assert!((r.1 - e).abs() < 1e-13, "{} vs {e}", r.1);
    }
    // Normal matrix: RᵀR against JᵀJ from central differences.
    let n = set.len();
    let h = 1e-6;
    let m = problem.model.unknowns();
    let mut jac = nalgebra::DMatrix::<f64>::zeros(res.len(), m);
    for col in 0..m {
        let mut d = vec![0.0; m];
        d[col] = h;
        let plus = problem.residuals_at(&d).unwrap();
        d[col] = -h;
        let minus = problem.residuals_at(&d).unwrap();
        for r in 0..res.len() {
            jac[(r, col)] = (plus[r].1 - minus[r].1) / (2.0 * h);
        }
    }
    let fd = jac.transpose() * &jac;
    let rm = problem.factor(&vec![0.0; m]).unwrap().r_matrix();
    let r = rm.view((0, 0), (m, m));
    let normal = r.transpose() * r;
    // Entry by entry against the columns' own sizes (the head's columns
    // are orders of magnitude apart from the robot's), above the finite
    // differences' round-off (1e-11 on a column that is zero).
    let scale = fd.abs().max();
    let mut diff = 0.0f64;
    for i in 0..m {
        for j in 0..m {
            let size = (fd[(i, i)] * fd[(j, j)]).sqrt() + 1e-3 * scale;
            diff = diff.max((normal[(i, j)] - fd[(i, j)]).abs() / size);
        }
    }
    assert!(
        diff < 1e-6,
        "normal matrices differ by {diff:e} of the entries' sizes"
    );
    // Every head column but the image's rotation and the lasers' zero
    // (a constant, taken by the offset) is seen.
    for (j, p) in problem.model.head.iter().enumerate() {
        let seen = fd[(n + j, n + j)] > 1e-18 * scale;
        assert_eq!(seen, p.never_seen().is_none(), "{}", p.name());
    }
}

#[test]
fn the_turn_regressor_is_the_central_difference_of_a_turned_rulers_reading() {
    // A point at (x, y) in a ruler's axes, the ruler turned by ψ about its
    // normal: it reads (x·cos ψ + y·sin ψ, −x·sin ψ + y·cos ψ). The yaw's
    // regressor on each camera row, taken at the row's measured places, must
    // be the derivative of that reading, by central differences, at any
    // ψ a real plate has (a few mrad) and for rulers along either axis.
    let (x, y) = (0.0123, -0.0045);
    let read = |psi: f64| {
        (
            x * psi.cos() + y * psi.sin(),
            -x * psi.sin() + y * psi.cos(),
        )
    };
    let h = 1e-5;
    for psi in [0.0, 2e-3, -5e-3] {
        let (a, b) = read(psi);
        let frame = SeriesFrame {
            q_rad: Vec::new(),
            rows: [(Component::X, a), (Component::Y, b)]
                .map(|(component, measured_m)| SeriesRow {
                    point: 0,
                    component,
                    measured_m,
                    sigma_m: 1e-8,
                    image_m: 0.0,
                })
                .to_vec(),
            mark: None,
        };
        let (pa, pb) = (read(psi + h), read(psi - h));
        let fd = [(pa.0 - pb.0) / (2.0 * h), (pa.1 - pb.1) / (2.0 * h)];
        // Along x (across y): the along row reads +ψ·across, the across
        // row −ψ·along.
        let along_x = [
            turn_regressor(&frame, Component::X, (Component::X, Component::Y)),
            turn_regressor(&frame, Component::Y, (Component::X, Component::Y)),
        ];
        for k in 0..2 {
            assert!(
                (along_x[k] - fd[k]).abs() < 1e-9 * x.abs().max(y.abs()),
                "ψ {psi}, row {k}: {} vs {}",
                along_x[k],
                fd[k]
            );
        }
        // Along y the roles swap, and so does the sense of the turn the
        // rows' coefficient reads (the cell's sign convention: −θ on a
        // line along plate y).
        let along_y = [
            turn_regressor(&frame, Component::Y, (Component::Y, Component::X)),
            turn_regressor(&frame, Component::X, (Component::Y, Component::X)),
        ];
        assert!((along_y[0] + fd[1]).abs() < 1e-9 * x.abs().max(y.abs()));
        assert!((along_y[1] + fd[0]).abs() < 1e-9 * x.abs().max(y.abs()));
    }
}
