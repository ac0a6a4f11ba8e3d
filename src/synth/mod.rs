//! Synthetic data: the paper's simulated experiment (Section 8) and its
//! noisy variants, and camera frames of the ruler with their truth.

pub mod campaign;
pub mod paper;
pub mod ruler;
