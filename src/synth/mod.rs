//! Synthetic data with their truth: the paper's simulated experiment
//! (Section 8) and its noisy variants ([`paper`]), camera frames of the
//! ruler ([`ruler`], one frame; [`frame_set`], a folder of them) and whole
//! synthetic campaigns ([`campaign`]), whose head may differ from the
//! manifest's ([`head`]).

pub mod artifacts;
mod blur;
pub mod campaign;
mod draw;
pub mod frame_set;
pub mod graduations;
pub mod head;
mod lens;
pub mod paper;
pub mod ruler;
pub mod stains;
pub mod truth;
