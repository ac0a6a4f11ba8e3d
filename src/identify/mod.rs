//! Parameter identification: streaming QR, truncated-SVD least squares
//! (Eqs 65–67), the iteration of Section 8, and the identifiability report
//! that answers §8.1's "how do we know which of the parameters have been
//! accurately identified?".

pub mod drift;
pub mod head;
pub mod held;
pub mod identifiability;
pub mod iterate;
pub mod marks;
pub mod points;
pub mod qr;
pub mod relative;
pub mod series;
pub mod solve;

pub use identifiability::{
    Combination, DETERMINED_ALONE, Identifiability, Observability, ParameterReport,
    identifiability, identifiability_at, lost_directions,
};
pub use iterate::{IterateOptions, IterateReport, Iteration, Termination, iterate};
pub use points::{PointMeasurement, PointProblem};
pub use qr::TriangularFactor;
pub use relative::{HeadModel, RelativeProblem, RelativeRow, RelativeStep};
pub use solve::{ColumnScaling, LinearSolution, RankRule, solve, solve_at};

use crate::robot::RobotError;

/// Errors of the identification.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// Nothing to identify.
    #[error("no parameters selected for identification")]
    NoUnknowns,
    /// The system contains NaN or infinity.
    #[error("the identification system contains NaN or infinite values")]
    NonFinite,
    /// A measurement row is NaN or infinite.
    #[error("measurement {index}: non-finite position error")]
    NonFiniteRow {
        /// 0-based measurement index.
        index: usize,
    },
    /// A measurement that the model cannot evaluate.
    #[error("measurement {index}: {source}")]
    Measurement {
        /// 0-based measurement index.
        index: usize,
        /// Why.
        source: RobotError,
    },
    /// A per-measurement standard deviation that is not positive and finite.
    #[error("measurement {index}: sigma must be positive and finite, got {sigma_m}")]
    BadRowSigma {
        /// 0-based measurement index.
        index: usize,
        /// The value given (m).
        sigma_m: f64,
    },
    /// A model error outside any one measurement.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// Column scale of the wrong length.
    #[error("column scaling has {got} entries for {expected} parameters")]
    ScaleLength {
        /// Parameters.
        expected: usize,
        /// Scale entries.
        got: usize,
    },
    /// A column scale that is not positive and finite.
    #[error("column scales must be positive and finite")]
    BadScale,
    /// Rows that this problem cannot provide.
    #[error("point problems measure position rows (x, y, z) only, at least one")]
    BadRows,
    /// A row standard deviation that is not positive and finite.
    #[error("measurement sigma must be positive and finite, got {0}")]
    BadSigma(f64),
    /// A block of rows whose size does not match the system.
    #[error("block of {got} values where {expected} were expected")]
    BlockShape {
        /// Expected size.
        expected: usize,
        /// Given size.
        got: usize,
    },
    /// A rank rule with a meaningless parameter.
    #[error("rank rule {0}")]
    BadRankRule(String),
    /// The SVD did not produce its vectors.
    #[error("the singular value decomposition failed")]
    SvdFailed,
    /// An iteration budget of zero.
    #[error("max_iterations must be at least 1")]
    NoIterations,
    /// An unknown vector of the wrong length.
    #[error("{got} values for {expected} unknowns")]
    UnknownCount {
        /// Unknowns.
        expected: usize,
        /// Values.
        got: usize,
    },
    /// Names that do not match the unknowns.
    #[error("{got} parameter names for {expected} unknowns")]
    NameCount {
        /// Unknowns.
        expected: usize,
        /// Names.
        got: usize,
    },
    /// Two judgments compared that are not of the same parameters.
    #[error("the two judgments compared are of different parameters")]
    OtherParameters,
}
