//! Iterated identification: linearise, solve by truncated SVD, update,
//! repeat (Section 8), with a report of every step and why it stopped.

use serde::{Deserialize, Serialize};

use super::IdentifyError;
use super::qr::TriangularFactor;
use super::solve::{ColumnScaling, LinearSolution, RankRule, solve_at};

/// Options of the iteration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IterateOptions {
    /// Which singular directions are kept.
    pub rank_rule: RankRule,
    /// Column scaling of the unknowns.
    pub scaling: ColumnScaling,
    /// Stop when `‖J·Δρ − Δx‖ ≤ fit_tolerance` (the paper: 1e-8, in the
    /// rows' units).
    pub fit_tolerance: f64,
    /// Stop when the step's norm is at most this (parameter units).
    pub step_tolerance: f64,
    /// Give up after this many steps.
    pub max_iterations: usize,
    /// Report divergence when `‖Δx‖` grows beyond this factor of its
    /// starting value.
    pub divergence_factor: f64,
}

impl Default for IterateOptions {
    fn default() -> Self {
        IterateOptions {
            rank_rule: RankRule::default(),
            scaling: ColumnScaling::None,
            fit_tolerance: 1e-8,
            step_tolerance: 1e-14,
            max_iterations: 20,
            divergence_factor: 1e3,
        }
    }
}

/// Why the iteration stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Termination {
    /// `‖J·Δρ − Δx‖` fell to the fit tolerance: converged.
    FitTolerance,
    /// The step became negligible: converged as far as the data allow,
    /// although the linear fit did not reach the tolerance.
    StepTolerance,
    /// The iteration budget ran out.
    MaxIterations,
    /// `‖Δx‖` grew by more than the divergence factor.
    Diverged,
}

impl Termination {
    /// Whether this counts as convergence.
    pub fn converged(self) -> bool {
        matches!(self, Termination::FitTolerance | Termination::StepTolerance)
    }

    /// A short description for people.
    pub fn describe(self) -> &'static str {
        match self {
            Termination::FitTolerance => "converged: ‖JΔρ − Δx‖ reached the tolerance",
            Termination::StepTolerance => "converged: the step became negligible",
            Termination::MaxIterations => "stopped: iteration limit reached",
            Termination::Diverged => "stopped: the residual grew (diverging)",
        }
    }
}

/// One linearise–solve–update step.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Iteration {
    /// 1-based.
    pub iteration: usize,
    /// `‖Δx‖` at the start of the step.
    pub rhs_norm: f64,
    /// `‖J·Δρ − Δx‖` of the step.
    pub fit_residual: f64,
    /// `‖Δρ‖`.
    pub step_norm: f64,
    /// Directions kept.
    pub rank: usize,
    /// Singular values, the kept first (as [`LinearSolution`]'s).
    pub singular_values: Vec<f64>,
    /// The estimate after the step (before it, when the step was refused
    /// as diverging).
    pub estimate: Vec<f64>,
}

/// The outcome of an iterated identification.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IterateReport {
    /// Final estimate of the unknowns.
    pub estimate: Vec<f64>,
    /// Why it stopped.
    pub termination: Termination,
    /// Every step.
    pub iterations: Vec<Iteration>,
    /// The last step's solution (singular values, vectors, rank).
    pub last: LinearSolution,
    /// `‖Δx‖` at the final estimate (one more evaluation).
    pub final_rhs_norm: f64,
    /// Rows at the final evaluation.
    pub rows: usize,
}

/// Runs the iteration from `start`. `linearize(ρ)` returns the folded
/// factor of `[J(ρ) | Δx(ρ)]`, with `Δx = measured − computed(ρ)`.
pub fn iterate<F>(
    start: &[f64],
    mut linearize: F,
    options: &IterateOptions,
) -> Result<IterateReport, IdentifyError>
where
    F: FnMut(&[f64]) -> Result<TriangularFactor, IdentifyError>,
{
    if options.max_iterations == 0 {
        return Err(IdentifyError::NoIterations);
    }
    options.rank_rule.validate()?;
    let mut rho = start.to_vec();
    let mut iterations = Vec::new();
    let mut first_rhs = None;
    let mut termination = Termination::MaxIterations;
    let mut last = None;
    for it in 1..=options.max_iterations {
        let factor = linearize(&rho)?;
        let sol = solve_at(&factor, &options.rank_rule, &options.scaling, &rho)?;
        let first = *first_rhs.get_or_insert(sol.rhs_norm);
        if !sol.rhs_norm.is_finite()
            || sol.rhs_norm > options.divergence_factor * first.max(f64::MIN_POSITIVE)
        {
            iterations.push(record(it, &sol, &rho));
            termination = Termination::Diverged;
            last = Some(sol);
            break;
        }
        for (r, d) in rho.iter_mut().zip(&sol.delta) {
            *r += d;
        }
        let rec = record(it, &sol, &rho);
        let (fit, step) = (rec.fit_residual, rec.step_norm);
        iterations.push(rec);
        last = Some(sol);
        if fit <= options.fit_tolerance {
            termination = Termination::FitTolerance;
            break;
        }
        if step <= options.step_tolerance {
            termination = Termination::StepTolerance;
            break;
        }
    }
    let last = last.ok_or(IdentifyError::NoIterations)?;
    let final_factor = linearize(&rho)?;
    Ok(IterateReport {
        estimate: rho,
        termination,
        iterations,
        last,
        final_rhs_norm: final_factor.rhs_norm(),
        rows: final_factor.rows(),
    })
}

fn record(iteration: usize, sol: &LinearSolution, estimate: &[f64]) -> Iteration {
    Iteration {
        iteration,
        rhs_norm: sol.rhs_norm,
        fit_residual: sol.fit_residual,
        step_norm: sol.delta.iter().map(|x| x * x).sum::<f64>().sqrt(),
        rank: sol.rank,
        singular_values: sol.singular_values.clone(),
        estimate: estimate.to_vec(),
    }
}
