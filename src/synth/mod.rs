//! Synthetic data: the paper's simulated experiment (Section 8), and noisy
//! variants of it.

pub mod paper;
