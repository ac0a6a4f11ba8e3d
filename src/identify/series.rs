//! Identification from series of frames: each line's frames measured
//! against one unknown offset per point and component (where its ruler and
//! flat lie), the offsets (and, where free, the drifts) eliminated.

use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::drift::Removed;
use super::head::{CameraColumns, HeadDelta, camera_lean_columns, head_columns};
use super::marks::{Elimination, MarkEstimate, eliminate};
use super::qr::{TriangularFactor, fold_in_parts};
use super::relative::{HeadModel, PARTS, RelativeRow, base_axes, check_rows};
use crate::robot::jacobian::position_columns;
use crate::robot::{Component, Frames, Robot};

/// One measured component of a point's position in one frame (up to an
/// offset shared by the frames of its series): the same fields as a
/// relative row, `measured_m` being the coordinate rather than a move.
pub type SeriesRow = RelativeRow;

/// One frame of a series: the configuration and what was measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeriesFrame {
    /// Controller joint values ψ (rad).
    pub q_rad: Vec<f64>,
    /// The measured components.
    pub rows: Vec<SeriesRow>,
    /// The uncertified graduation the frame's along row was read from,
    /// whose error is an unknown shared by every frame that reads it;
    /// `None` for a perfect or certified graduation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mark: Option<FreeMark>,
}

/// A graduation whose error is unknown, as one frame reads it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeMark {
    /// Its number on the rule.
    pub mark: i64,
    /// The direction of growing numbers along the series' `along`
    /// component (+1 or −1): the row reads the position less this times
    /// the graduation's error.
    pub sign: f64,
}

/// Frames whose coordinates are measured against one unknown offset per
/// (point, component): a line of the campaign, whose ruler and flat stand
/// wherever they were laid. Every frame's error is its own; the steps'
/// errors are not (two steps share a frame), which is why the
/// identification uses the frames, with the offsets eliminated, rather than
/// the steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// The frames.
    pub frames: Vec<SeriesFrame>,
    /// Measurement axes of the rows' components (as for a step).
    #[serde(default = "base_axes")]
    pub axes: Matrix3<f64>,
    /// Components whose drift along the line is free too, eliminated with
    /// the offset: across the ruler its yaw on the plate — a turn of the
    /// camera's rows (across −ψ·along, along +ψ·across, regressed on the
    /// rows' measured places) — in z the flat's slope along the line, a
    /// straight line. Neither is known to the microradian. Empty: offsets
    /// only.
    #[serde(default)]
    pub trends: Vec<Component>,
    /// The measurement axis the line runs along: the drift's regressor is
    /// each row's own point along it, from the nominal model.
    #[serde(default = "along_x")]
    pub along: Component,
    /// Joint values ψ (rad) where the ruler was focused (its line's first
    /// frame), from which the camera's lean grows
    /// ([`super::head::lean`]); `None`: at the series' first frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus_q_rad: Option<Vec<f64>>,
}

fn along_x() -> Component {
    Component::X
}

/// An identification from series of frames: per series and component the
/// rows are `(y_k − ȳ) − (p_k − p̄)` and `J_k − J̄`, weighted by `1/σ_k`,
/// the means weighted by `1/σ²` — least squares with the offset solved
/// for, exactly.
#[derive(Clone, Debug)]
pub struct SeriesProblem<'a> {
    /// The model, its unknowns and the measured points.
    pub model: HeadModel<'a>,
    /// The series.
    pub series: &'a [Series],
}

/// One (point, component) group of a series, with its weighted means
/// eliminated: rows of `[J | Δx]` (unweighted) and their σ.
pub(super) struct Group {
    pub(super) component: Component,
    /// The series it belongs to.
    series: usize,
    jac: Vec<Vec<f64>>,
    dx: Vec<f64>,
    sigma: Vec<f64>,
    along: Vec<f64>,
    /// Unknowns eliminated from the group: its offset, and its drift when
    /// one was removed.
    eliminated: usize,
    /// The drift removed, counted on this group (the ruler's turn on the
    /// across group of the camera's).
    pub(super) drift: Option<Removed>,
}

/// The frames' weighted residuals, summed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChiSquare {
    /// Σ (residual / σ)² over the rows (dimensionless).
    pub chi2: f64,
    /// Rows that entered it.
    pub rows: usize,
    /// Per-line unknowns eliminated before it (offsets, drifts).
    pub eliminated: usize,
    /// `chi2` of the x, y and z rows.
    pub chi2_xyz: [f64; 3],
    /// `rows` of x, y and z.
    pub rows_xyz: [usize; 3],
    /// `eliminated` of x, y and z.
    pub eliminated_xyz: [usize; 3],
}

/// Where a series' ruler was focused.
struct Focus {
    /// The camera point's height there (m, rows' axes).
    height_m: f64,
    /// That height's columns for the robot's unknowns.
    dz: Vec<f64>,
    /// The flange's rotation there.
    r: Matrix3<f64>,
}

impl Focus {
    /// At the camera point `camera`, the flange turned by `r`.
    fn at(camera: &CameraColumns, r: &Matrix3<f64>) -> Focus {
        Focus {
            height_m: camera.height_m,
            dz: camera.cols.iter().map(|v| v.z).collect(),
            r: *r,
        }
    }
}

/// The group of rows `key` (point, component) of series `series` in
/// `raw`, a new one if there is none yet.
fn group_for(
    raw: &mut Vec<((usize, usize), Group)>,
    key: (usize, usize),
    component: Component,
    series: usize,
) -> &mut Group {
    let i = match raw.iter().position(|(k, _)| *k == key) {
        Some(i) => i,
        None => {
            raw.push((
                key,
                Group {
                    component,
                    series,
                    jac: Vec::new(),
                    dx: Vec::new(),
                    sigma: Vec::new(),
                    along: Vec::new(),
                    eliminated: 1,
                    drift: None,
                },
            ));
            raw.len() - 1
        }
    };
    &mut raw[i].1
}

/// Group `g` with its weighted offset eliminated from its `width` columns
/// and Δx; `None` when a single frame is left, which its offset takes.
/// (Drifts are removed afterwards, over the groups they drift together:
/// [`remove_joint_drift`].)
fn without_offset(mut g: Group, width: usize) -> Option<Group> {
    if g.dx.len() < 2 {
        return None;
    }
    let w: Vec<f64> = g.sigma.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    let mean_dx = g.dx.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / sw;
    for x in &mut g.dx {
        *x -= mean_dx;
    }
    for col in 0..width {
        let mean = g.jac.iter().zip(&w).map(|(r, w)| r[col] * w).sum::<f64>() / sw;
        for r in &mut g.jac {
            r[col] -= mean;
        }
    }
    Some(g)
}

/// What a yawed ruler adds to frame `f`'s camera row of `component`, per
/// unit of yaw: the along row reads +ψ·across, the across row −ψ·along, at
/// the frame's measured places (the regressor stays put).
fn turn_regressor(
    f: &SeriesFrame,
    component: Component,
    (along, across): (Component, Component),
) -> f64 {
    let measured = |c: Component| {
        (f.rows.iter())
            .find(|q| q.point == 0 && q.component == c)
            .map_or(0.0, |q| q.measured_m)
    };
    if component == along {
        measured(across)
    } else {
        -measured(along)
    }
}

/// The `raw` groups with their offsets eliminated, and their drifts where
/// `trends` frees them, in their order. A drift is one coefficient over
/// the groups it drifts together: the camera's (point 0) turned together
/// when the ruler's yaw (`across` the drift's component) is free, and the
/// lasers' heights on one flat sloping together.
fn without_offsets(
    raw: Vec<((usize, usize), Group)>,
    trends: &[Component],
    across: Option<Component>,
    width: usize,
) -> Vec<Group> {
    let mut out = Vec::new();
    // ((camera's?, drift's component), the groups of `out` it drifts
    // together).
    let mut joint: Vec<((bool, Component), Vec<usize>)> = Vec::new();
    for ((pi, _), g) in raw {
        // A drift of one group alone is that group's own straight line.
        let key = match (pi, across) {
            (0, Some(a)) => Some((true, a)),
            _ => trends
                .contains(&g.component)
                .then_some((pi == 0, g.component)),
        };
        let Some(g) = without_offset(g, width) else {
            continue;
        };
        if let Some(key) = key {
            match joint.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push(out.len()),
                None => joint.push((key, vec![out.len()])),
            }
        }
        out.push(g);
    }
    // Groups whose offsets and joint drift would leave no row free say
    // nothing: left out, as a lone group is with too few rows.
    let mut dropped = Vec::new();
    for ((_, c), idx) in joint {
        let rows: usize = idx.iter().map(|&i| out[i].dx.len()).sum();
        if rows < idx.len() + 2 {
            dropped.extend(idx);
            continue;
        }
        // Out and back in their places (`idx` is increasing).
        let mut together: Vec<Group> = idx.iter().rev().map(|&i| out.remove(i)).collect();
        together.reverse();
        remove_joint_drift(&mut together, c);
        for (&i, g) in idx.iter().zip(together) {
            out.insert(i, g);
        }
    }
    dropped.sort_unstable();
    for i in dropped.into_iter().rev() {
        out.remove(i);
    }
    out
}

/// Removes from groups (means already removed) their joint weighted
/// least-squares drift: one coefficient over every row against the rows'
/// regressors (`Group::along`, centred per group, as the offsets were).
/// Counted as eliminated on the first group of component `on`.
fn remove_joint_drift(groups: &mut [Group], on: Component) {
    let centred: Vec<(Vec<f64>, Vec<f64>)> = groups
        .iter()
        .map(|g| {
            let w: Vec<f64> = g.sigma.iter().map(|s| 1.0 / (s * s)).collect();
            let sw: f64 = w.iter().sum();
            let mean = g.along.iter().zip(&w).map(|(t, w)| t * w).sum::<f64>() / sw;
            (g.along.iter().map(|a| a - mean).collect(), w)
        })
        .collect();
    let stt: f64 = (centred.iter())
        .map(|(t, w)| t.iter().zip(w).map(|(t, w)| w * t * t).sum::<f64>())
        .sum();
    let spread = (centred.iter().flat_map(|(t, _)| t)).fold(0.0f64, |m, t| m.max(t.abs()));
    if !(stt > 0.0 && spread > 1e-9) {
        return;
    }
    let slope = |x: &dyn Fn(&Group, usize) -> f64| -> f64 {
        (groups.iter().zip(&centred))
            .map(|(g, (t, w))| (0..g.dx.len()).map(|k| w[k] * t[k] * x(g, k)).sum::<f64>())
            .sum::<f64>()
            / stt
    };
    let b = slope(&|g, k| g.dx[k]);
    let n = groups
        .first()
        .and_then(|g| g.jac.first())
        .map_or(0, |r| r.len());
    let bs: Vec<f64> = (0..n).map(|col| slope(&|g, k| g.jac[k][col])).collect();
    for (g, (t, _)) in groups.iter_mut().zip(&centred) {
        for (k, tk) in t.iter().enumerate() {
            g.dx[k] -= b * tk;
            for (col, bc) in bs.iter().enumerate() {
                g.jac[k][col] -= bc * tk;
            }
        }
    }
    let drift = Removed {
        value: b,
        slopes: bs,
        information: stt,
    };
    let i = (groups.iter().position(|g| g.component == on)).unwrap_or(0);
    if let Some(g) = groups.get_mut(i) {
        g.eliminated += 1;
        g.drift = Some(drift);
    }
}

impl SeriesProblem<'_> {
    pub(super) fn check(&self) -> Result<(), IdentifyError> {
        for (index, s) in self.series.iter().enumerate() {
            for f in &s.frames {
                check_rows(index, self.model.points_m.len(), &f.rows)?;
            }
        }
        Ok(())
    }

    /// The robot at nominal + `delta`.
    pub fn robot_at(&self, delta: &[f64]) -> Result<Robot, IdentifyError> {
        self.model.robot_at(delta)
    }

    /// The uncertified graduations the series read, by number: the
    /// columns beyond the model's unknowns.
    pub fn free_marks(&self) -> Vec<i64> {
        let mut v: Vec<i64> = (self.series.iter())
            .flat_map(|s| s.frames.iter().filter_map(|f| Some(f.mark?.mark)))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Every series' groups for `robot`, offsets (and drifts) eliminated,
    /// then the shared graduations (see [`super::marks`]); the model's
    /// columns only.
    pub(super) fn all_groups(
        &self,
        (robot, head): (&Robot, &HeadDelta),
    ) -> Result<(Vec<Vec<Group>>, Elimination), IdentifyError> {
        let marks = self.free_marks();
        let mut all = (0..self.series.len())
            .map(|i| self.groups((robot, head), i, &marks))
            .collect::<Result<Vec<_>, _>>()?;
        let m = self.model.unknowns();
        if marks.is_empty() {
            return Ok((all, Elimination::default()));
        }
        // The rows that read a graduation, weighted.
        let mut at: Vec<(usize, usize, usize)> = Vec::new();
        for (i, groups) in all.iter().enumerate() {
            for (j, g) in groups.iter().enumerate() {
                for (r, jr) in g.jac.iter().enumerate() {
                    if jr[m..].iter().any(|v| *v != 0.0) {
                        at.push((i, j, r));
                    }
                }
            }
        }
        let (ng, rows) = (marks.len(), at.len());
        let mut gm = DMatrix::zeros(rows, ng);
        let mut am = DMatrix::zeros(rows, m + 1);
        let mut components = Vec::with_capacity(rows);
        let mut series = Vec::with_capacity(rows);
        for (k, &(i, j, r)) in at.iter().enumerate() {
            let g = &all[i][j];
            let w = 1.0 / g.sigma[r];
            for c in 0..ng {
                gm[(k, c)] = g.jac[r][m + c] * w;
            }
            for c in 0..m {
                am[(k, c)] = g.jac[r][c] * w;
            }
            am[(k, m)] = g.dx[r] * w;
            components.push(g.component.index());
            series.push(g.series);
        }
        let el = eliminate(&gm, &mut am, &components, &series, &marks);
        for (k, &(i, j, r)) in at.iter().enumerate() {
            let g = &mut all[i][j];
            let s = g.sigma[r];
            for c in 0..m {
                g.jac[r][c] = am[(k, c)] * s;
            }
            g.dx[r] = am[(k, m)] * s;
        }
        for g in all.iter_mut().flatten() {
            for jr in &mut g.jac {
                jr.truncate(m);
            }
        }
        Ok((all, el))
    }

    /// The graduations' estimates at nominal + `delta`, relative to their
    /// best straight line (empty without uncertified graduations).
    pub fn mark_estimates(&self, delta: &[f64]) -> Result<Vec<MarkEstimate>, IdentifyError> {
        self.check()?;
        let robot = self.model.robot_at(delta)?;
        let head = self.model.head_at(delta);
        let mut estimates = self.all_groups((&robot, &head))?.1.estimates;
        super::marks::relative_to_line(&mut estimates);
        Ok(estimates)
    }

    /// The groups of series `index` for `robot`, offsets eliminated; their
    /// rows' columns are the model's unknowns, then one per graduation of
    /// `marks`.
    pub(super) fn groups(
        &self,
        (robot, head): (&Robot, &HeadDelta),
        index: usize,
        marks: &[i64],
    ) -> Result<Vec<Group>, IdentifyError> {
        let s = &self.series[index];
        let kin = robot.kinematics();
        let dof = robot.dof();
        let n = self.model.set.len();
        let m = self.model.unknowns();
        let width = m + marks.len();
        let points: Vec<Vector3<f64>> = (self.model.points_m.iter().enumerate())
            .map(|(i, p)| head.point(i, p))
            .collect();
        // The series' first frame, where the ruler was focused: the lean
        // grows from there.
        let mut focus: Option<Focus> = None;
        // Whether the series has camera rows: the lean's columns are built
        // for all its frames, the focus's included, or for none.
        let camera_rows = s.frames.iter().any(|f| f.rows.iter().any(|r| r.point == 0));
        // A free drift across the ruler is its yaw: a turn of the camera's
        // readings, eliminated over its along and across rows together.
        let across = if s.along == Component::X {
            Component::Y
        } else {
            Component::X
        };
        let yawed = s.trends.contains(&across);
        let mut frames = Frames::default();
        // The drift's regressor comes from the nominal model, so that it
        // does not move with the parameters being solved for.
        let nominal_kin = self.model.nominal.kinematics();
        let mut nominal = Frames::default();
        // (point, component) → raw rows (J, y − p, σ).
        let mut raw: Vec<((usize, usize), Group)> = Vec::new();
        for f in &s.frames {
            kin.frames_into(&f.q_rad, &mut frames)
                .map_err(|source| IdentifyError::Measurement { index, source })?;
            if !s.trends.is_empty() {
                nominal_kin
                    .frames_into(&f.q_rad, &mut nominal)
                    .map_err(|source| IdentifyError::Measurement { index, source })?;
            }
            let flange = &frames.frames[dof];
            let camera_columns = |frames: &Frames| match points.first() {
                Some(c) if camera_rows => {
                    CameraColumns::new(robot, frames, c, self.model.set, &s.axes)
                }
                _ => CameraColumns::default(),
            };
            let camera = camera_columns(&frames);
            if focus.is_none() {
                focus = Some(match &s.focus_q_rad {
                    Some(q) => {
                        let mut at = Frames::default();
                        kin.frames_into(q, &mut at)
                            .map_err(|source| IdentifyError::Measurement { index, source })?;
                        Focus::at(&camera_columns(&at), &at.frames[dof].r)
                    }
                    None => Focus::at(&camera, &flange.r),
                });
            }
            let Some(focus) = &focus else { continue };
            let h_m = camera.height_m - focus.height_m;
            let axis = head.optical_axis(&flange.r, &s.axes);
            for (pi, p) in points.iter().enumerate() {
                if !f.rows.iter().any(|r| r.point == pi) {
                    continue;
                }
                let pos = s.axes.tr_mul(&flange.point(p));
                let along = if s.trends.is_empty() {
                    0.0
                } else {
                    // The described point: the regressor stays put.
                    let p = &self.model.points_m[pi];
                    s.axes.tr_mul(&nominal.frames[dof].point(p))[s.along.index()]
                };
                let cols = if pi == 0 {
                    camera.with_lean(&axis, h_m, &focus.dz)
                } else {
                    let mut cols = vec![Vector3::zeros(); n];
                    position_columns(robot, &frames, p, self.model.set, |col, v: Vector3<f64>| {
                        cols[col] = s.axes.tr_mul(&v);
                    });
                    cols
                };
                for r in f.rows.iter().filter(|r| r.point == pi) {
                    let c = r.component.index();
                    let key = (pi, c);
                    let g = group_for(&mut raw, key, r.component, index);
                    let mut jr: Vec<f64> = cols.iter().map(|v| v[c]).collect();
                    jr.resize(width, 0.0);
                    let row = (pi, r.component, r.image_m);
                    let frame = (&flange.r, &s.axes, h_m);
                    head_columns(
                        &self.model.head,
                        (head, row),
                        frame.0,
                        frame.1,
                        h_m,
                        &mut jr[n..m],
                    );
                    if pi == 0 {
                        camera_lean_columns(
                            &self.model.head,
                            (&axis, c),
                            frame,
                            &focus.r,
                            &mut jr[n..m],
                        );
                    }
                    // The along row reads the position less the error of
                    // its graduation.
                    if let Some(fm) = f.mark.filter(|_| pi == 0 && r.component == s.along)
                        && let Ok(col) = marks.binary_search(&fm.mark)
                    {
                        jr[m + col] = -fm.sign;
                    }
                    g.jac.push(jr);
                    g.dx.push(r.measured_m - pos[c] - head.extra(row, &flange.r, &s.axes, h_m));
                    g.sigma.push(r.sigma_m);
                    g.along.push(if pi == 0 && yawed {
                        turn_regressor(f, r.component, (s.along, across))
                    } else {
                        along
                    });
                }
            }
        }
        Ok(without_offsets(
            raw,
            &s.trends,
            yawed.then_some(across),
            width,
        ))
    }

    /// Rows after eliminating the offsets.
    pub fn rows(&self) -> usize {
        self.series
            .iter()
            .map(|s| s.frames.iter().map(|f| f.rows.len()).sum::<usize>())
            .sum()
    }

    /// The folded factor of `[J | Δx]` at nominal + `delta` (the robot's
    /// unknowns, then the head's).
    pub fn factor(&self, delta: &[f64]) -> Result<TriangularFactor, IdentifyError> {
        self.check()?;
        let robot = self.model.robot_for_rows(self.rows(), delta)?;
        let head = self.model.head_at(delta);
        let m = self.model.unknowns();
        let indices: Vec<usize> = (0..self.series.len()).collect();
        // Shared graduations tie the series together: their rows are made
        // first; without them each part makes its own series' rows.
        let all = if self.free_marks().is_empty() {
            None
        } else {
            Some(self.all_groups((&robot, &head))?.0)
        };
        fold_in_parts(m, &indices, PARTS, 1, |idx, _, block| {
            let own;
            let groups = match &all {
                Some(all) => &all[idx[0]],
                None => {
                    own = self.groups((&robot, &head), idx[0], &[])?;
                    &own
                }
            };
            let k: usize = groups.iter().map(|g| g.dx.len()).sum();
            block.clear();
            block.resize(k * (m + 1), 0.0);
            let mut row = 0;
            for g in groups {
                for ((jr, dx), s) in g.jac.iter().zip(&g.dx).zip(&g.sigma) {
                    for (col, v) in jr.iter().enumerate() {
                        block[col * k + row] = v / s;
                    }
                    block[m * k + row] = dx / s;
                    row += 1;
                }
            }
            Ok(k)
        })
    }

    /// The weighted residuals' χ² for `robot` (the head as described)
    /// after eliminating the offsets (and drifts where free), with the rows
    /// and the unknowns eliminated: `χ²/(rows − eliminated − rank)` is 1
    /// on average when the rows' σ are right and the model fits.
    pub fn chi_square(&self, robot: &Robot) -> Result<ChiSquare, IdentifyError> {
        self.chi_square_with(robot, &self.model.head_at(&[]))
    }

    /// [`Self::chi_square`] at nominal + `delta` (robot and head unknowns).
    pub fn chi_square_at(&self, delta: &[f64]) -> Result<ChiSquare, IdentifyError> {
        self.chi_square_with(&self.model.robot_at(delta)?, &self.model.head_at(delta))
    }

    fn chi_square_with(&self, robot: &Robot, head: &HeadDelta) -> Result<ChiSquare, IdentifyError> {
        self.check()?;
        let mut c = ChiSquare::default();
        let (all, el) = self.all_groups((robot, head))?;
        c.eliminated += el.rank;
        for (k, r) in el.rank_xyz.iter().enumerate() {
            c.eliminated_xyz[k] += r;
        }
        for groups in all {
            for g in groups {
                let k = g.component.index();
                let chi2 =
                    g.dx.iter()
                        .zip(&g.sigma)
                        .map(|(x, s)| (x / s).powi(2))
                        .sum::<f64>();
                c.chi2 += chi2;
                c.chi2_xyz[k] += chi2;
                c.rows += g.dx.len();
                c.rows_xyz[k] += g.dx.len();
                c.eliminated += g.eliminated;
                c.eliminated_xyz[k] += g.eliminated;
            }
        }
        Ok(c)
    }

    /// Residuals of every row after eliminating the offsets, for `robot`
    /// (the head as described; m, unweighted), by series then (point,
    /// component) group, with the component of each.
    pub fn residuals(&self, robot: &Robot) -> Result<Vec<(Component, f64)>, IdentifyError> {
        self.residuals_with(robot, &self.model.head_at(&[]))
    }

    /// [`Self::residuals`] at nominal + `delta` (robot and head unknowns).
    pub fn residuals_at(&self, delta: &[f64]) -> Result<Vec<(Component, f64)>, IdentifyError> {
        self.residuals_with(&self.model.robot_at(delta)?, &self.model.head_at(delta))
    }

    fn residuals_with(
        &self,
        robot: &Robot,
        head: &HeadDelta,
    ) -> Result<Vec<(Component, f64)>, IdentifyError> {
        self.check()?;
        let mut out = Vec::new();
        for groups in self.all_groups((robot, head))?.0 {
            for g in groups {
                out.extend(g.dx.iter().map(|x| (g.component, *x)));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
