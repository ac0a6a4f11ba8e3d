//! Reports for people and files: text tables, JSON, atomic writes.

pub mod html;
pub mod paper;
pub mod plots;

pub use crate::io::{WriteError, write_atomic};
