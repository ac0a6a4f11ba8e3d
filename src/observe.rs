//! Identifiability of a campaign design before anything is measured: the
//! relative-move Jacobian of the design's poses (nominal inverse
//! kinematics, or a campaign's logged axis angles), its rank, and the
//! combinations of DH parameters it cannot see — against the rank that
//! relative position moves of the same head points allow at all, computed
//! from random pose pairs.

use std::path::Path;

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::campaign::{CampaignError, default_points, load};
use crate::identify::{
    ColumnScaling, IdentifyError, Observability, RankRule, RelativeProblem, RelativeRow,
    RelativeStep, identifiability,
};
use crate::robot::{Component, ParamSet, Robot, preset};
use crate::synth::campaign::{Design, default_head, design_joints};

/// Relative cut of the rank (unit-norm columns).
pub const CUT: f64 = 1e-6;

/// The report of `straightedge observe`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ObserveReport {
    /// What was analysed.
    pub design: String,
    /// Steps (pose pairs).
    pub steps: usize,
    /// Rows (x, y of the camera point and z of the laser point per step).
    pub rows: usize,
    /// Unknowns (the 24 DH parameters).
    pub unknowns: usize,
    /// Rank of the design.
    pub rank: usize,
    /// Rank that relative moves of the same points reach at all (random
    /// pose pairs).
    pub max_rank: usize,
    /// Parameters the design determines alone.
    pub identified: Vec<String>,
    /// What it cannot see, by name.
    pub null_space: Vec<String>,
    /// O1–O5 over the kept directions.
    pub observability: Observability,
    /// Rank at the relative cuts 1e-6, 1e-4, 1e-3 of the design, and of
    /// the random pose pairs: how many directions survive the noise a real
    /// campaign has (the run's default cut is 1e-3).
    pub rank_at_cuts: Vec<(f64, usize, usize)>,
    /// Singular values of the design (unit-norm columns), descending.
    pub singular_values: Vec<f64>,
}

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    /// The design cannot be reached.
    #[error("{0}")]
    Ik(String),
    /// The campaign cannot be loaded.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// The identification failed.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
}

fn rows_for(points: usize) -> Vec<RelativeRow> {
    let mut rows = Vec::new();
    for (point, c) in [
        (0, Component::X),
        (0, Component::Y),
        (points - 1, Component::Z),
    ] {
        rows.push(RelativeRow {
            point,
            component: c,
            measured_m: 0.0,
            sigma_m: 1e-6,
        });
    }
    rows
}

/// Rank and report of `steps` for the two head points.
fn analyse(
    robot: &Robot,
    points: &[Vector3<f64>],
    steps: &[RelativeStep],
) -> Result<crate::identify::Identifiability, IdentifyError> {
    let set = ParamSet::geometric(robot);
    let problem = RelativeProblem {
        nominal: robot,
        set: &set,
        points_m: points.to_vec(),
        steps,
    };
    let f = problem.factor(&vec![0.0; set.len()])?;
    identifiability(
        &f,
        &set.names(),
        &RankRule::Relative(CUT),
        &ColumnScaling::UnitNorm,
        Some(1.0),
    )
}

/// The rank relative moves of `points` allow: 2 000 random pose pairs over
/// the joint ranges (seeded).
pub fn max_rank(robot: &Robot, points: &[Vector3<f64>]) -> Result<usize, IdentifyError> {
    Ok(random_pairs(robot, points)?.rank)
}

fn random_pairs(
    robot: &Robot,
    points: &[Vector3<f64>],
) -> Result<crate::identify::Identifiability, IdentifyError> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0b5e_47e5);
    let mut q = || -> Vec<f64> {
        (0..robot.dof())
            .map(|_| rng.random_range(-2.5..2.5))
            .collect()
    };
    let steps: Vec<RelativeStep> = (0..2000)
        .map(|_| RelativeStep {
            q_from_rad: q(),
            q_to_rad: q(),
            rows: rows_for(points.len()),
        })
        .collect();
    analyse(robot, points, &steps)
}

fn rank_at(s: &[f64], cut: f64) -> usize {
    let s1 = s.first().copied().unwrap_or(0.0);
    s.iter().filter(|&&x| x > cut * s1).count()
}

fn report(
    name: &str,
    robot: &Robot,
    points: &[Vector3<f64>],
    steps: &[RelativeStep],
) -> Result<ObserveReport, IdentifyError> {
    let id = analyse(robot, points, steps)?;
    let random = random_pairs(robot, points)?;
    let rank_at_cuts = [1e-6, 1e-4, 1e-3]
        .iter()
        .map(|&c| {
            (
                c,
                rank_at(&id.singular_values, c),
                rank_at(&random.singular_values, c),
            )
        })
        .collect();
    Ok(ObserveReport {
        design: name.to_string(),
        steps: steps.len(),
        rows: id.rows,
        unknowns: id.parameters.len(),
        rank: id.rank,
        max_rank: random.rank,
        identified: id
            .identified_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        null_space: id.null_space.iter().map(|c| c.text.clone()).collect(),
        observability: id.observability,
        rank_at_cuts,
        singular_values: id.singular_values.clone(),
    })
}

/// A built-in design on the KR-15/2 with the synthetic campaigns' head.
pub fn from_design(design: &Design) -> Result<ObserveReport, ObserveError> {
    let robot = preset::kr15_2();
    let head = default_head();
    let points = vec![head.camera_point_m(), head.laser_point_m()];
    let lines = design_joints(&robot, design).map_err(|e| ObserveError::Ik(e.to_string()))?;
    let mut steps = Vec::new();
    for qs in &lines {
        for w in qs.windows(2) {
            steps.push(RelativeStep {
                q_from_rad: w[0].clone(),
                q_to_rad: w[1].clone(),
                rows: rows_for(points.len()),
            });
        }
    }
    Ok(report(&design.name, &robot, &points, &steps)?)
}

/// A campaign's own poses, from its controller logs (frames not needed).
pub fn from_manifest(path: &Path) -> Result<ObserveReport, ObserveError> {
    let c = load(path)?;
    let points = default_points(&c.manifest.head);
    let mut steps = Vec::new();
    for l in &c.lines {
        for w in l.controller.windows(2) {
            steps.push(RelativeStep {
                q_from_rad: w[0].q_rad(),
                q_to_rad: w[1].q_rad(),
                rows: rows_for(points.len()),
            });
        }
    }
    Ok(report(
        &path.display().to_string(),
        &c.robot,
        &points,
        &steps,
    )?)
}

/// The report for people.
pub fn report_text(r: &ObserveReport) -> String {
    let mut t = format!(
        "design {}: {} steps, {} rows (x, y of the camera point, z of the laser point)\n\
         rank {} of {} DH parameters (cut {CUT:e} on unit-norm columns); relative position moves of these points allow at most {} (random pose pairs)\n",
        r.design, r.steps, r.rows, r.rank, r.unknowns, r.max_rank
    );
    for (c, d, m) in &r.rank_at_cuts {
        t.push_str(&format!(
            "  at cut {c:e}: design rank {d}, random pose pairs {m}\n"
        ));
    }
    t.push_str(&format!(
        "determined alone: {}\n",
        if r.identified.is_empty() {
            "none".to_string()
        } else {
            r.identified.join(", ")
        }
    ));
    t.push_str(&format!(
        "not identifiable ({} combinations):\n",
        r.null_space.len()
    ));
    for c in &r.null_space {
        t.push_str(&format!("  {c}\n"));
    }
    t
}
