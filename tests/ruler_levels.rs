//! Every order of the three grey levels: marks darker than the steel are
//! measured whether the background beside the ruler is darker than the
//! marks, about as dark, or between the marks and the steel.
//!
//! Range, honestly stated: steel 120–250 DN; marks anywhere from 10 DN (`FLOOR_DN`) up to
//! `MIN_MARK_CONTRAST_DN` (40 DN) below the steel; the background anywhere
//! from 10 DN up to `MIN_EDGE_CONTRAST_DN` (80 DN) below the steel. The edge
//! is the steel/background boundary: its contrast is steel − background,
//! and the coarse edge search does not yet find every edge of less than
//! 80 DN beside marks much darker than the background.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::measure;
use straightedge::synth::ruler::{RulerScene, SceneRanges, random_scene, render};

mod common;
use common::{BoundRatio, centre_mark_offset, edge_offset, stats};

/// Frames per level order.
const FRAMES_PER_ORDER: u64 = 100;

/// Steel levels drawn (DN).
const STEEL_DN: [f64; 2] = [120.0, 250.0];

/// Least contrast of the marks against the steel (DN).
const MIN_MARK_CONTRAST_DN: f64 = 40.0;

/// Least contrast of the edge, steel minus background (DN): below it the
/// coarse edge search fails on some frames whose marks are much darker
/// than the background (their sides and ends outweigh the edge).
const MIN_EDGE_CONTRAST_DN: f64 = 80.0;

/// Largest difference between background and marks in the `Equal` order (DN).
const EQUAL_WITHIN_DN: f64 = 5.0;

/// Darkest level drawn (DN): a camera's black level, five noise σ above
/// 0, so that the 8-bit rounding does not clip the noise (a level at 0
/// clips half of it and biases the edge by several times its bound).
const FLOOR_DN: f64 = 10.0;

/// The accuracy bounds apply where both contrasts reach this (DN).
const ACCURATE_CONTRAST_DN: f64 = 80.0;

/// The contrast bins (DN) in which the Cramér–Rao ratios are checked.
const CONTRAST_BINS: [f64; 5] = [40.0, 80.0, 120.0, 160.0, 260.0];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    /// Background darker than the marks.
    Darker,
    /// Background within a few DN of the marks (the renderer's default).
    Equal,
    /// Background between the marks and the steel.
    Between,
}

const ORDERS: [Order; 3] = [Order::Darker, Order::Equal, Order::Between];

/// The regression set's scene (blur, noise, gradient, angle, phase) with
/// levels of the given order drawn from a seeded RNG.
fn scene(camera: &Camera, order: Order, seed: u64) -> RulerScene {
    let mut s = random_scene(camera, &SceneRanges::default(), seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x001e_7e15);
    let steel = rng.random_range(STEEL_DN[0]..STEEL_DN[1]);
    let edge_top = steel - MIN_EDGE_CONTRAST_DN;
    let (mark, background) = match order {
        Order::Darker => {
            let mark = rng.random_range(FLOOR_DN + 1.0..steel - MIN_MARK_CONTRAST_DN);
            (mark, rng.random_range(FLOOR_DN..mark.min(edge_top)))
        }
        Order::Equal => {
            let mark = rng.random_range(FLOOR_DN..edge_top - EQUAL_WITHIN_DN);
            let d = rng.random_range(-EQUAL_WITHIN_DN..EQUAL_WITHIN_DN);
            (mark, (mark + d).max(FLOOR_DN))
        }
        Order::Between => {
            let mark = rng.random_range(FLOOR_DN..edge_top - 1.0);
            (mark, rng.random_range(mark..edge_top))
        }
    };
    s.ruler_dn = steel;
    s.mark_dn = mark;
    s.background_dn = background;
    s
}

#[test]
fn every_level_order_is_measured() {
    let camera = Camera::default();
    let ruler = RulerSpec::default();
    let scenes: Vec<(Order, RulerScene)> = ORDERS
        .iter()
        .enumerate()
        .flat_map(|(k, &o)| {
            let camera = &camera;
            (0..FRAMES_PER_ORDER).map(move |i| (o, scene(camera, o, 50_000 + 1000 * k as u64 + i)))
        })
        .collect();
    let results: Vec<_> = scenes
        .par_iter()
        .map(|(o, s)| {
            let (img, truth) = render(&camera, &ruler, s).unwrap();
            (*o, truth, measure(&img, &camera, &ruler))
        })
        .collect();
    let mut failures = 0;
    for (o, t, r) in &results {
        if let Err(e) = r {
            let s = &t.scene;
            eprintln!(
                "{o:?} seed {}: steel {:.0} mark {:.0} background {:.0}: {e}",
                s.seed, s.ruler_dn, s.mark_dn, s.background_dn
            );
            failures += 1;
        }
    }
    let ok: Vec<_> = results
        .iter()
        .filter_map(|(o, t, r)| r.as_ref().ok().map(|m| (*o, t, m)))
        .collect();
    for order in ORDERS {
        let frames: Vec<_> = ok.iter().filter(|(o, _, _)| *o == order).collect();
        let eu: Vec<f64> = frames
            .iter()
            .map(|(_, t, m)| m.intersection_px[0] - t.intersection_px[0])
            .collect();
        let ev: Vec<f64> = frames
            .iter()
            .map(|(_, t, m)| m.intersection_px[1] - t.intersection_px[1])
            .collect();
        let (su, sv) = (stats(&eu), stats(&ev));
        eprintln!(
            "{order:?}: {} of {FRAMES_PER_ORDER} measured; u rms {:.4} max {:.4}, v rms {:.4} max {:.4} px",
            frames.len(),
            su.rms,
            su.max,
            sv.rms,
            sv.max
        );
    }
    assert_eq!(failures, 0, "every frame measured");

    // Accuracy where both contrasts reach ACCURATE_CONTRAST_DN.
    let contrasts = |t: &straightedge::synth::ruler::RulerTruth| {
        let s = &t.scene;
        (s.ruler_dn - s.mark_dn, s.ruler_dn - s.background_dn)
    };
    let (mut eu, mut ev) = (Vec::new(), Vec::new());
    for (_, t, m) in &ok {
        let (cm, ce) = contrasts(t);
        if cm >= ACCURATE_CONTRAST_DN && ce >= ACCURATE_CONTRAST_DN {
            eu.push(m.intersection_px[0] - t.intersection_px[0]);
            ev.push(m.intersection_px[1] - t.intersection_px[1]);
        }
    }
    let (su, sv) = (stats(&eu), stats(&ev));
    eprintln!(
        "both contrasts ≥ {ACCURATE_CONTRAST_DN} DN, {} frames: u bias {:+.4} rms {:.4} max {:.4}; v bias {:+.4} rms {:.4} max {:.4} px",
        eu.len(),
        su.bias,
        su.rms,
        su.max,
        sv.bias,
        sv.rms,
        sv.max
    );
    assert!(su.rms <= 0.01 && sv.rms <= 0.01, "RMS per axis ≤ 0.01 px");
    assert!(su.max <= 0.04 && sv.max <= 0.04, "max ≤ 0.04 px");

    // Line offsets against the bound, per bin of each line's own contrast.
    let bins = CONTRAST_BINS.len() - 1;
    let (mut edge, mut mark) = (
        vec![BoundRatio::default(); bins],
        vec![BoundRatio::default(); bins],
    );
    let bin = |c: f64| CONTRAST_BINS.windows(2).position(|w| c >= w[0] && c < w[1]);
    for (_, t, m) in &ok {
        let (cm, ce) = contrasts(t);
        if let Some(b) = bin(ce) {
            edge[b].add(edge_offset(t, m, &camera));
        }
        if let Some(b) = bin(cm) {
            mark[b].add(centre_mark_offset(t, m, &camera));
        }
    }
    for b in 0..bins {
        let (lo, hi) = (CONTRAST_BINS[b], CONTRAST_BINS[b + 1]);
        eprintln!(
            "contrast {lo:.0}–{hi:.0} DN: edge {:.2} ({} frames), centre mark {:.2} ({} frames) × the bound",
            edge[b].ratio(),
            edge[b].frames,
            mark[b].ratio(),
            mark[b].frames
        );
    }
    for b in 0..bins {
        if edge[b].frames > 0 {
            assert!(edge[b].ratio() <= 1.5, "edge, bin {b}");
        }
        if mark[b].frames > 0 {
            assert!(mark[b].ratio() <= 1.5, "centre mark, bin {b}");
        }
    }
}
