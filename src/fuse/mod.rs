//! Fusion: per step k → k+1 of a line, the measured move of the head in the
//! base frame from the two frames and the two laser readings, the move the
//! nominal model computes from the logged axis angles, and their
//! difference — the relative position error — with its uncertainty.
//!
//! Along the ruler the move is `N·pitch` plus the shift of the centre mark
//! (N from the commanded step), across it the shift of the edge, both in
//! the ruler's own axes as each frame measures them (so the camera's yaw
//! on the flange need not be known precisely) and scaled by the
//! magnification measured over the campaign; z is the change of the mean
//! laser height. The ruler's axes in the base frame come from the nominal
//! camera orientation, snapped to the line's base axis (the grid plate
//! aligns the edges with the base axes). Everything is expressed in the
//! plate's axes: the base axes for a level plate, rotated about the line's
//! axis for an inclined one (the frames measure in its plane, the lasers
//! along its normal).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::campaign::laser::{Heights, LaserError, heights};
use crate::campaign::trends::Trend;
use crate::campaign::{Axis, Head, LineData};
use crate::identify::relative::{Series, SeriesFrame, SeriesRow, base_axes};
use crate::identify::series::FreeMark;
use crate::identify::{RelativeRow, RelativeStep};
use crate::optics::{Camera, RulerSpec};
use crate::robot::{Component, Robot};
use crate::ruler::{FrameError, FrameMeasurement};

mod exclusion;
mod graduations;
mod magnification;

pub use exclusion::{Exclusion, ViewProblem};
pub use graduations::Graduations;
use graduations::{FrameMark, frame_marks};
pub use magnification::{Magnification, campaign_magnification, median_magnification};

/// One step of one line.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StepRecord {
    /// Line name.
    pub line: String,
    /// Step number k (frames k → k+1).
    pub step: usize,
    /// The two frames.
    pub frames: [String; 2],
    /// Measured move x, y (camera point) and z (laser point) in the
    /// plate's axes (the base axes for a level plate) (µm); `None` where
    /// not measured.
    pub measured_um: [Option<f64>; 3],
    /// Move the nominal model computes from the logged axis angles (µm).
    pub computed_um: [f64; 3],
    /// Relative position error, measured − computed (µm).
    pub error_um: [Option<f64>; 3],
    /// 1σ of the measured move (µm).
    pub sigma_um: [Option<f64>; 3],
    /// The part of `measured_um`'s x and y read off the images (µm): what
    /// scales with the magnification.
    #[serde(default)]
    pub image_um: [Option<f64>; 2],
    /// Graduations passed (N).
    pub graduations: Option<i64>,
    /// Why the step (or a component) is not used; empty when all is used.
    pub excluded: Vec<Exclusion>,
    /// Axis angles before and after (rad).
    #[serde(skip)]
    pub q_rad: [Vec<f64>; 2],
    /// The plate's axes in the base frame (columns x, y, z).
    #[serde(skip, default = "base_axes")]
    pub axes: Matrix3<f64>,
}

impl StepRecord {
    /// Whether any component was measured.
    pub fn used(&self) -> bool {
        self.error_um.iter().any(|e| e.is_some())
    }
}

/// Fusion settings of a campaign.
#[derive(Clone, Debug)]
pub struct FuseSetup<'a> {
    /// Nominal robot.
    pub robot: &'a Robot,
    /// Camera (nominal magnification).
    pub camera: &'a Camera,
    /// Ruler.
    pub ruler: &'a RulerSpec,
    /// The head.
    pub head: &'a Head,
    /// Measured magnification of the lens (campaign median).
    pub magnification: f64,
    /// Leave each line's ruler yaw on the plate (a turn of the camera's
    /// readings) and flat slope (a straight-line drift in z) free, as well
    /// as its offsets.
    pub free_trends: bool,
    /// Which of them, where `free_trends`: every line's (empty) or the
    /// named.
    pub trends: crate::campaign::trends::TrendSelection,
    /// The rule's graduations: its grade and certificate.
    pub graduations: Graduations<'a>,
}

/// The frame's centre intersection relative to the image centre, in the
/// frame's own ruler axes: (along t, along n), object µm, and their 1σ.
fn ruler_coords(
    m: &FrameMeasurement,
    camera: &Camera,
    scale: f64,
) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let [fw, fh] = camera.field_um();
    let d = [
        m.intersection_um[0] - fw / 2.0,
        m.intersection_um[1] - fh / 2.0,
    ];
    let t = m.along_um;
    let n = [-t[1], t[0]];
    let c = m.covariance_um2;
    let var =
        |e: [f64; 2]| e[0] * e[0] * c[0][0] + 2.0 * e[0] * e[1] * c[0][1] + e[1] * e[1] * c[1][1];
    (
        [
            scale * (d[0] * t[0] + d[1] * t[1]),
            scale * (d[0] * n[0] + d[1] * n[1]),
        ],
        [
            scale * var(t).max(0.0).sqrt(),
            scale * var(n).max(0.0).sqrt(),
        ],
        t,
    )
}

/// Snaps a direction in the plate's plane (plate coordinates) to the
/// nearest of ±x, ±y; `None` when it is more than `max_deg` from all of
/// them.
fn snap(v: &Vector3<f64>, max_deg: f64) -> Option<Vector3<f64>> {
    let h = Vector3::new(v.x, v.y, 0.0);
    let n = h.norm();
    if n < 1e-9 {
        return None;
    }
    let h = h / n;
    let best = [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y()]
        .into_iter()
        .max_by(|a, b| a.dot(&h).total_cmp(&b.dot(&h)))?;
    (best.dot(&h) >= max_deg.to_radians().cos()).then_some(best)
}

/// What one frame gives the fusion: its centre intersection relative to the
/// image centre in its own ruler axes (along t, along n; object µm) with
/// their 1σ, and those axes in plate coordinates, snapped to the plate's
/// x or y — or why the frame cannot be placed on the plate.
struct FrameView {
    c: [f64; 2],
    s: [f64; 2],
    axes: Result<(Vector3<f64>, Vector3<f64>), ViewProblem>,
}

/// Largest angle between the commanded optical axis and the declared
/// plate's normal (deg). The camera sees where its axis meets the plate;
/// only a square view puts that point under the camera point whatever the
/// height. An oblique one moves it by height × tan(angle): over the 130 µm
/// a camera point drifts in height along a long line, 0.01° keeps that
/// under 0.03 µm (1° would give 2.3 µm). Commanded poses are square to
/// 1e-10°; this catches a plate declared at another tilt than the poses
/// were taught on. The fixture's actual angle is not measured. The small
/// tilt the robot's own errors give a square pose is in the model (the
/// lean, `identify::head::lean`).
pub const MAX_VIEW_ANGLE_DEG: f64 = 0.01;

fn frame_view(
    setup: &FuseSetup<'_>,
    plate: &Matrix3<f64>,
    m: &FrameMeasurement,
    q: &[f64],
) -> Option<FrameView> {
    let scale = setup.camera.magnification / setup.magnification;
    let (c, s, t) = ruler_coords(m, setup.camera, scale);
    // The frame's ruler axes in plate coordinates, nominally.
    let r = plate.tr_mul(&setup.robot.flange(q).ok()?.r);
    let square = (-(r * Vector3::z()).z).clamp(-1.0, 1.0).acos().to_degrees();
    if square > MAX_VIEW_ANGLE_DEG {
        return Some(FrameView {
            c,
            s,
            axes: Err(ViewProblem::OffSquare { angle_deg: square }),
        });
    }
    let (u_p, v_p) = (
        r * Vector3::from(setup.head.camera_u_axis),
        r * Vector3::from(setup.head.camera_v_axis),
    );
    let axes = match (
        snap(&(u_p * t[0] + v_p * t[1]), 10.0),
        snap(&(u_p * (-t[1]) + v_p * t[0]), 10.0),
    ) {
        (Some(t_p), Some(n_p)) => Ok((t_p, n_p)),
        _ => Err(ViewProblem::NotAlongPlateAxes),
    };
    Some(FrameView { c, s, axes })
}

/// Cosine of the angle between the tool axis (the laser beams) and the
/// plate's normal, nominally: an oblique beam reads the height over it.
fn beam_cos(setup: &FuseSetup<'_>, plate: &Matrix3<f64>, q: &[f64]) -> Option<f64> {
    let z = setup.robot.flange(q).ok()?.r * Vector3::z();
    let c = -z.dot(&plate.column(2));
    (c > 0.5).then_some(c)
}

/// The laser point's height over the flat along the plate's normal (mm):
/// the mean reading from the middle of the sensors' ranges, times the
/// beams' cosine.
fn normal_height_mm(head: &Head, h: &Heights, cos: Option<f64>) -> Option<f64> {
    let n = head.lasers.len().max(1) as f64;
    let mid: f64 = head.lasers.iter().map(|l| l.mid_mm()).sum::<f64>() / n;
    Some((h.mean_mm? - mid) * cos?)
}

/// Each laser's height over the flat along the plate's normal (mm), as
/// [`normal_height_mm`] for one sensor: `None` for one out of range.
fn laser_heights_mm(head: &Head, h: &Heights, cos: Option<f64>) -> Vec<Option<f64>> {
    (head.lasers.iter().zip(&h.heights_mm))
        .map(|(l, v)| Some((v.as_ref()? - l.mid_mm()) * cos?))
        .collect()
}

/// 1σ of the mean of the head's laser heights (mm).
fn laser_mean_sigma_mm(head: &Head) -> f64 {
    let s: f64 = head.lasers.iter().map(|l| l.sigma_mm().powi(2)).sum();
    s.sqrt() / head.lasers.len().max(1) as f64
}

/// Fuses one line: the steps (for steps.csv and people) and the frames'
/// series (for the identification), from one pass over the frames.
/// `frames[k]` is frame k's measurement or why it failed.
pub fn fuse(
    setup: &FuseSetup<'_>,
    line: &LineData,
    frames: &[Result<&FrameMeasurement, &FrameError>],
) -> (Vec<StepRecord>, Vec<Series>) {
    // Loading guarantees one row per frame; a caller that builds a line by
    // hand gets the common part, never a panic.
    let count = frames
        .len()
        .min(line.frames.len())
        .min(line.controller.len())
        .min(line.lasers.len());
    let q: Vec<Vec<f64>> = line.controller[..count].iter().map(|r| r.q_rad()).collect();
    let plate = line.spec.plate_axes();
    let views: Vec<Result<Option<FrameView>, &FrameError>> = frames[..count]
        .iter()
        .zip(&q)
        .map(|(f, q)| f.map(|m| frame_view(setup, &plate, m, q)))
        .collect();
    let heights: Vec<Result<Heights, LaserError>> = line.lasers[..count]
        .iter()
        .map(|l| heights(&setup.head.lasers, &l.volts))
        .collect();
    // Heights along the plate's normal (mm): what the z rows measure.
    let cos: Vec<Option<f64>> = q.iter().map(|q| beam_cos(setup, &plate, q)).collect();
    let z_mm: Vec<Option<f64>> = (heights.iter().zip(&cos))
        .map(|(h, cos)| normal_height_mm(setup.head, h.as_ref().ok()?, *cos))
        .collect();
    let laser_mm: Vec<Vec<Option<f64>>> = (heights.iter().zip(&cos))
        .map(|(h, cos)| match h {
            Ok(h) => laser_heights_mm(setup.head, h, *cos),
            Err(_) => Vec::new(),
        })
        .collect();
    let marks = frame_marks(setup, line, &plate, &q, &views);
    let steps = fuse_steps(setup, line, (&plate, &marks), &q, &views, (&heights, &z_mm));
    let frames = FrameInputs {
        q: &q,
        views: &views,
        marks: &marks,
        laser_mm: &laser_mm,
        step_sign: line.spec.step_mm.signum(),
    };
    let series = line_series(
        setup,
        (&line.spec.name, line.spec.axis, &plate),
        &frames,
        &steps,
    );
    (steps, series)
}

/// The steps k → k+1 of a line from its frames' views and heights.
fn fuse_steps(
    setup: &FuseSetup<'_>,
    line: &LineData,
    (plate, marks): (&Matrix3<f64>, &[Option<FrameMark>]),
    q: &[Vec<f64>],
    views: &[Result<Option<FrameView>, &FrameError>],
    (heights, z_mm): (&[Result<Heights, LaserError>], &[Option<f64>]),
) -> Vec<StepRecord> {
    let robot = setup.robot;
    let cam_pt = setup.head.camera_point_m();
    let las_pt = setup.head.laser_point_m();
    let pitch_um = setup.ruler.pitch_mm * 1000.0;
    let laser_sigma_um = 1e3 * laser_mean_sigma_mm(setup.head);
    let name_of = |k: usize| crate::ruler::batch::frame_name(&line.frames[k]);
    let mut out = Vec::new();
    for k in 0..q.len().saturating_sub(1) {
        let (qa, qb) = (&q[k], &q[k + 1]);
        let mut rec = StepRecord {
            line: line.spec.name.clone(),
            step: k,
            frames: [name_of(k), name_of(k + 1)],
            measured_um: [None; 3],
            computed_um: [0.0; 3],
            error_um: [None; 3],
            sigma_um: [None; 3],
            image_um: [None; 2],
            graduations: None,
            excluded: Vec::new(),
            q_rad: [qa.clone(), qb.clone()],
            axes: *plate,
        };
        let (fa, fb, pa, pb) = match (
            robot.point(qa, &cam_pt),
            robot.point(qb, &cam_pt),
            robot.point(qa, &las_pt),
            robot.point(qb, &las_pt),
        ) {
            (Ok(a), Ok(b), Ok(c), Ok(d)) => (a, b, c, d),
            _ => {
                rec.excluded.push(Exclusion::AxisAnglesUnusable);
                out.push(rec);
                continue;
            }
        };
        let dc = plate.tr_mul(&(fb - fa)) * 1e6;
        let dl = plate.tr_mul(&(pb - pa)) * 1e6;
        rec.computed_um = [dc.x, dc.y, dl.z];
        // x and y from the two frames.
        match (&views[k], &views[k + 1]) {
            (Ok(Some(va)), Ok(Some(vb))) => {
                let (ca, sa, cb, sb) = (va.c, va.s, vb.c, vb.s);
                match (&va.axes, &vb.axes) {
                    (Ok((t_b, n_b)), Ok(_)) if t_b.dot(&line.spec.axis.unit()).abs() > 0.5 => {
                        let commanded = dc.dot(t_b);
                        let g = -(cb[0] - ca[0]);
                        let n = ((commanded - g) / pitch_um).round();
                        let along = n * pitch_um + g;
                        if (along - commanded).abs() > 0.25 * pitch_um {
                            rec.excluded.push(Exclusion::AmbiguousAlong {
                                off_um: along - commanded,
                                commanded_um: commanded,
                            });
                        } else {
                            let across = -(cb[1] - ca[1]);
                            // The two graduations' own places on the rule.
                            let (ga, gb) = (
                                setup.graduations.along(marks[k]),
                                setup.graduations.along(marks[k + 1]),
                            );
                            let along = along + gb.0 - ga.0;
                            let moved = t_b * along + n_b * across;
                            let image = t_b * g + n_b * across;
                            rec.image_um = [Some(image.x), Some(image.y)];
                            let s_along = sa[0].hypot(sb[0]).hypot(ga.1.hypot(gb.1));
                            let s_across = sa[1].hypot(sb[1]);
                            // Component sigmas: the ruler axes are plate axes.
                            let sx = if t_b.x.abs() > 0.5 { s_along } else { s_across };
                            let sy = if t_b.y.abs() > 0.5 { s_along } else { s_across };
                            rec.graduations = Some(n as i64);
                            rec.measured_um[0] = Some(moved.x);
                            rec.measured_um[1] = Some(moved.y);
                            rec.sigma_um[0] = Some(sx);
                            rec.sigma_um[1] = Some(sy);
                        }
                    }
                    (Err(problem), _) => rec.excluded.push(Exclusion::FrameView {
                        frame: rec.frames[0].clone(),
                        problem: *problem,
                    }),
                    (_, Err(problem)) => rec.excluded.push(Exclusion::FrameView {
                        frame: rec.frames[1].clone(),
                        problem: *problem,
                    }),
                    _ => rec.excluded.push(Exclusion::RulerAcrossLine {
                        frame: rec.frames[0].clone(),
                        axis: line.spec.axis,
                    }),
                }
            }
            (Err(e), _) => rec.excluded.push(Exclusion::FrameFailed {
                frame: rec.frames[0].clone(),
                error: (*e).clone(),
            }),
            (_, Err(e)) => rec.excluded.push(Exclusion::FrameFailed {
                frame: rec.frames[1].clone(),
                error: (*e).clone(),
            }),
            // The logged axis angles were refused above already.
            _ => rec.excluded.push(Exclusion::AxisAnglesUnusable),
        }
        // z from the lasers.
        match (&heights[k], &heights[k + 1]) {
            (Ok(ha), Ok(hb)) => match (z_mm[k], z_mm[k + 1]) {
                (Some(a), Some(b)) => {
                    rec.measured_um[2] = Some(1e3 * (b - a));
                    rec.sigma_um[2] = Some(laser_sigma_um * std::f64::consts::SQRT_2);
                }
                _ if ha.flags.is_empty() && hb.flags.is_empty() => {
                    rec.excluded.push(Exclusion::BeamsOblique)
                }
                _ => {
                    for f in ha.flags.iter().chain(&hb.flags) {
                        rec.excluded.push(Exclusion::LaserFlag { flag: f.clone() });
                    }
                }
            },
            (Err(e), _) | (_, Err(e)) => rec.excluded.push(Exclusion::LaserReading {
                error: e.to_string(),
            }),
        }
        for (c, component) in Component::POSITION.into_iter().enumerate() {
            // A component whose value or σ is not usable is dropped, with
            // the reason, rather than stopping the identification.
            let usable = matches!((rec.measured_um[c], rec.sigma_um[c]), (Some(m), Some(s)) if m.is_finite() && s.is_finite() && s > 0.0);
            if rec.measured_um[c].is_some() && !usable {
                rec.excluded.push(Exclusion::ComponentUnusable {
                    component,
                    measured_um: rec.measured_um[c],
                    sigma_um: rec.sigma_um[c],
                });
                rec.measured_um[c] = None;
                rec.sigma_um[c] = None;
            }
            rec.error_um[c] = rec.measured_um[c].map(|m| m - rec.computed_um[c]);
        }
        out.push(rec);
    }
    out
}

/// The identification's steps from the fused records: rows x, y of the
/// point the camera images (point 0) and z of the laser point (point 1) in
/// the plate's axes, in m. `focus(line)`: the joint values where that
/// line's ruler was focused (its first frame).
pub fn relative_steps(
    records: &[StepRecord],
    focus: impl Fn(&str) -> Option<Vec<f64>>,
) -> Vec<RelativeStep> {
    records
        .iter()
        .filter(|r| r.used())
        .map(|r| RelativeStep {
            focus_q_rad: focus(&r.line),
            q_from_rad: r.q_rad[0].clone(),
            q_to_rad: r.q_rad[1].clone(),
            rows: [Component::X, Component::Y, Component::Z]
                .iter()
                .enumerate()
                .filter_map(|(c, comp)| {
                    Some(RelativeRow {
                        point: if c < 2 { 0 } else { 1 },
                        component: *comp,
                        measured_m: r.measured_um[c]? * 1e-6,
                        sigma_m: r.sigma_um[c]? * 1e-6,
                        image_m: r.image_um.get(c).copied().flatten().unwrap_or(0.0) * 1e-6,
                    })
                })
                .collect(),
            axes: r.axes,
        })
        .collect()
}

/// Per frame of a line what its series need: the axis angles, the view,
/// the centre graduation and the height.
struct FrameInputs<'a, 'e> {
    q: &'a [Vec<f64>],
    views: &'a [Result<Option<FrameView>, &'e FrameError>],
    marks: &'a [Option<FrameMark>],
    /// Per frame each laser's height ([`laser_heights_mm`]).
    laser_mm: &'a [Vec<Option<f64>>],
    /// The direction of the line's motion, and of growing graduation
    /// numbers, along its axis (±1).
    step_sign: f64,
}

/// The identification's series of one line: the frames' positions in the
/// base frame, each up to an offset (where the ruler and the flat lie).
/// x and y of the camera point come from the image, graduations counted
/// along the chain of fused steps: a step whose image part was not used
/// ends a series and the next frame starts another. z is one series of
/// every laser's heights (head up, heights up), a row per laser in range:
/// each laser's own offset, one slope of the flat for all.
fn line_series(
    setup: &FuseSetup<'_>,
    (name, axis, plate): (&str, Axis, &Matrix3<f64>),
    frames: &FrameInputs<'_, '_>,
    steps: &[StepRecord],
) -> Vec<Series> {
    let (q, views, step_sign) = (frames.q, frames.views, frames.step_sign);
    let pitch_um = setup.ruler.pitch_mm * 1000.0;
    // The line's axis among the plate's: what the drift runs along.
    let along_axis = axis.component();
    let free = |t| setup.free_trends && setup.trends.frees(name, t);
    let (across, z_trends): (Vec<Component>, Vec<Component>) = (
        free(Trend::Yaw)
            .then_some(axis.across())
            .into_iter()
            .collect(),
        free(Trend::Slope)
            .then_some(Component::Z)
            .into_iter()
            .collect(),
    );
    let mut out = Vec::new();
    let mut current: Vec<SeriesFrame> = Vec::new();
    let mut j: i64 = 0;
    let close = |current: &mut Vec<SeriesFrame>, out: &mut Vec<Series>| {
        if current.len() >= 2 {
            out.push(Series {
                frames: std::mem::take(current),
                axes: *plate,
                trends: across.clone(),
                along: along_axis,
                focus_q_rad: q.first().cloned(),
            });
        } else {
            current.clear();
        }
    };
    for (k, view) in views.iter().enumerate() {
        let (c, s, (t_b, n_b)) = match view {
            Ok(Some(FrameView {
                c,
                s,
                axes: Ok(axes),
            })) => (*c, *s, *axes),
            _ => {
                close(&mut current, &mut out);
                continue;
            }
        };
        // Linked to the previous frame by a fused step?
        let linked = k > 0
            && !current.is_empty()
            && steps
                .get(k - 1)
                .filter(|r| r.step == k - 1)
                .and_then(|r| r.graduations)
                .map(|g| j += g)
                .is_some();
        if !linked {
            close(&mut current, &mut out);
            j = 0;
        }
        let (shift, s_mark) = setup.graduations.along(frames.marks[k]);
        let along = j as f64 * pitch_um - c[0] + shift;
        let across = -c[1];
        let p = (t_b * along + n_b * across) * 1e-6;
        // The image's share: what the magnification scales.
        let image = (t_b * -c[0] + n_b * across) * 1e-6;
        // An uncertified graduation's error is an unknown of its own
        // (shared with every frame that reads it), not noise.
        let free = setup.graduations.free(frames.marks[k]);
        let s_along = if free.is_some() {
            s[0]
        } else {
            s[0].hypot(s_mark)
        };
        let (sx, sy) = if t_b.x.abs() > 0.5 {
            (s_along, s[1])
        } else {
            (s[1], s_along)
        };
        current.push(SeriesFrame {
            q_rad: q[k].clone(),
            rows: vec![
                SeriesRow {
                    point: 0,
                    component: Component::X,
                    measured_m: p.x,
                    sigma_m: sx * 1e-6,
                    image_m: image.x,
                },
                SeriesRow {
                    point: 0,
                    component: Component::Y,
                    measured_m: p.y,
                    sigma_m: sy * 1e-6,
                    image_m: image.y,
                },
            ],
            mark: free.map(|mark| FreeMark {
                mark,
                sign: step_sign,
            }),
        });
    }
    close(&mut current, &mut out);
    // z: each laser's height, every frame it is in range.
    let sigma_m: Vec<f64> = (setup.head.lasers.iter())
        .map(|l| 1e-3 * l.sigma_mm())
        .collect();
    let z: Vec<SeriesFrame> = (frames.laser_mm.iter().enumerate())
        .filter_map(|(k, heights)| {
            let rows: Vec<SeriesRow> = (heights.iter().zip(&sigma_m).enumerate())
                .filter_map(|(l, (h, s))| {
                    Some(SeriesRow {
                        point: crate::identify::head::laser_point(l),
                        component: Component::Z,
                        measured_m: (*h)? * 1e-3,
                        sigma_m: *s,
                        image_m: 0.0,
                    })
                })
                .collect();
            (!rows.is_empty()).then(|| SeriesFrame {
                q_rad: q[k].clone(),
                rows,
                mark: None,
            })
        })
        .collect();
    if z.len() >= 2 && sigma_m.iter().all(|s| *s > 0.0) {
        out.push(Series {
            frames: z,
            axes: *plate,
            trends: z_trends,
            along: along_axis,
            focus_q_rad: q.first().cloned(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{LineDesign, default_head, line_joints};

    #[test]
    fn oblique_beams_read_the_normal_height_times_the_cosine() {
        // A pose square to a plate inclined 20° about x: its beams are 20°
        // off the base vertical and square to the plate.
        let robot = crate::robot::preset::kr15_2();
        let head = default_head();
        let (camera, ruler) = (Camera::default(), RulerSpec::default());
        let setup = FuseSetup {
            robot: &robot,
            camera: &camera,
            ruler: &ruler,
            head: &head,
            magnification: 2.0,
            free_trends: false,
            trends: Default::default(),
            graduations: Graduations {
                sigma_um: 0.0,
                certificate: None,
            },
        };
        let line = LineDesign {
            name: "t".into(),
            axis: Axis::X,
            start_m: [0.9, 0.0, 0.3],
            steps: 0,
            step_mm: 10.0,
            yaw_deg: 30.0,
            wrist_flipped: false,
            yaw_swing_deg: 0.0,
            tilt_deg: 20.0,
            height_swing_mm: 0.0,
        };
        let q = &line_joints(&robot, &line).unwrap()[0];
        let level = Matrix3::identity();
        let c = beam_cos(&setup, &level, q).unwrap();
        assert!((c - 20f64.to_radians().cos()).abs() < 1e-9, "{c}");
        let square = beam_cos(&setup, &line.plate_axes(), q).unwrap();
        assert!((square - 1.0).abs() < 1e-12, "{square}");
        // Readings 0.3 mm above the middle of both ranges (2 and 2.5 mm):
        // the height along the normal is 0.3 mm · cos 20°.
        let h = Heights {
            heights_mm: vec![Some(2.3), Some(2.8)],
            mean_mm: Some(2.55),
            tilt_rad: None,
            flags: Vec::new(),
        };
        let z = normal_height_mm(&head, &h, Some(c)).unwrap();
        assert!((z - 0.3 * c).abs() < 1e-12, "{z}");
        // Beams more than 60° off the normal give no height: a plate at
        // −60° is 80° from these beams.
        let steep = crate::robot::frame::rot_x(-60f64.to_radians());
        assert!(beam_cos(&setup, &steep, q).is_none());
    }
}
