//! A folder of synthetic ruler frames with their truth: seeded random
//! scenes rendered in parallel, written as PNG, and `truth.json` listing
//! every frame's scene and true intersection.

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;

use crate::io::{WriteError, create_dir_all, write_atomic};
use crate::optics::{Camera, RulerSpec};
use crate::synth::ruler::{RulerTruth, SceneError, SceneRanges, random_scene, render};

/// What to synthesise.
#[derive(Clone, Debug, Default)]
pub struct FrameSetOptions {
    /// Number of frames.
    pub count: usize,
    /// Seed of the random scene parameters and noise; frame k uses its own
    /// seed derived from it, so frames do not depend on the thread count.
    pub seed: u64,
    /// Ranges of the random scenes.
    pub ranges: SceneRanges,
    /// The camera.
    pub camera: Camera,
    /// The ruler.
    pub ruler: RulerSpec,
}

/// A frame set that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FrameSetError {
    /// A scene that cannot be rendered (ranges out of bounds).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A file or folder that cannot be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// PNG encoding failed.
    #[error("{frame}: cannot encode PNG: {source}")]
    Encode {
        /// Frame file name.
        frame: String,
        /// The encoder's error.
        source: image::ImageError,
    },
    /// The truth could not be serialised.
    #[error("truth.json: {0}")]
    Json(#[from] serde_json::Error),
}

/// One frame's entry in `truth.json`: its file name and truth.
#[derive(Serialize)]
struct FrameTruth {
    #[serde(flatten)]
    truth: RulerTruth,
    frame: String,
}

/// The seed of frame `k` of a set seeded with `seed`.
pub fn frame_seed(seed: u64, k: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(k as u64)
}

/// File name of frame `k`.
pub fn frame_name(k: usize) -> String {
    format!("frame_{k:05}.png")
}

/// Writes `options.count` frames `frame_00000.png`, … and `truth.json`
/// into `out` (created). Every file is written atomically.
pub fn write_frame_set(out: &Path, options: &FrameSetOptions) -> Result<(), FrameSetError> {
    create_dir_all(out)?;
    let truths = (0..options.count)
        .into_par_iter()
        .map(|k| {
            let scene = random_scene(
                &options.camera,
                &options.ranges,
                frame_seed(options.seed, k),
            );
            let (img, truth) = render(&options.camera, &options.ruler, &scene)?;
            let frame = frame_name(k);
            let mut bytes = Vec::new();
            img.write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .map_err(|source| FrameSetError::Encode {
                frame: frame.clone(),
                source,
            })?;
            write_atomic(&out.join(&frame), &bytes)?;
            Ok(FrameTruth { truth, frame })
        })
        .collect::<Result<Vec<_>, FrameSetError>>()?;
    let doc = serde_json::json!({
        "camera": options.camera,
        "ruler": options.ruler,
        "frames": truths,
    });
    write_atomic(
        &out.join("truth.json"),
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    Ok(())
}
