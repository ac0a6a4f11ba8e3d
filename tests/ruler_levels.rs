//! Every order of the three grey levels: marks darker than the steel are
//! measured whether the background beside the ruler is darker than the
//! marks, about as dark, between the marks and the steel, or brighter
//! than the steel.
//!
//! Range, honestly stated (`synth::artifacts::draw_levels`): steel
//! 120–250 DN; marks anywhere from 10 DN up to 40 DN below the steel; the
//! background anywhere from 10 DN up to 40 DN below the steel, or from
//! 40 DN above it up to 250 DN. The edge is the steel/background boundary:
//! its contrast is |steel − background|, at least 40 DN like the marks'.

use rayon::prelude::*;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::measure;
use straightedge::synth::artifacts::{LevelOrder as Order, draw_levels};
use straightedge::synth::ruler::{RulerScene, SceneRanges, random_scene, render};

mod common;
use common::{BoundRatio, centre_mark_offset, edge_offset, stats};

/// Frames per level order (four orders: 400 frames).
const FRAMES_PER_ORDER: u64 = 100;

/// The accuracy bounds apply where both contrasts reach this (DN).
const ACCURATE_CONTRAST_DN: f64 = 80.0;

/// The contrast bins (DN) in which the Cramér–Rao ratios are checked.
const CONTRAST_BINS: [f64; 5] = [40.0, 80.0, 120.0, 160.0, 260.0];

const ORDERS: [Order; 4] = [Order::Darker, Order::Equal, Order::Between, Order::Brighter];

/// The regression set's scene (blur, noise, gradient, angle, phase) with
/// levels of the given order.
fn scene(camera: &Camera, order: Order, seed: u64) -> RulerScene {
    let mut s = random_scene(camera, &SceneRanges::default(), seed);
    draw_levels(order, &mut s);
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
        (s.ruler_dn - s.mark_dn, (s.ruler_dn - s.background_dn).abs())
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
