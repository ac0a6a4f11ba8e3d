//! Campaign designs: the catalogue of built-in designs ([`catalogue`]) and
//! judging a design before anything is measured ([`judge`]): what it can
//! identify, against what any edges the head can measure allow.

pub mod catalogue;
pub mod describe;
pub mod judge;
pub mod krl;
pub mod plan;
pub mod rows;

pub use catalogue::{
    Design, DesignName, LineDesign, default_head, design_joints, down, head_design, line_joints,
    paper_design, rich_design, short_design,
};
pub use judge::{ObserveError, ObserveOptions, ObserveReport, Rows, from_design, from_manifest};
