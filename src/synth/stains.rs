//! Dust and scratches on the ruler and the plate: convex spots and thin
//! strips that scale the scene's light where they lie, drawn on the
//! renderer's fine grid by exact area coverage before the lens blurs it.

use serde::{Deserialize, Serialize};

use super::blur::Grid;
use super::draw::{HalfPlane, coverage};
use crate::optics::Camera;

/// Sides of the polygon that stands for a round speck: its area is within
/// 2.6 % of the disk's, far below what its random size spans.
const SPECK_SIDES: usize = 12;

/// A speck of dust: a disk that passes a fraction of the light.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Speck {
    /// Centre (px).
    pub at_px: [f64; 2],
    /// Radius (px).
    pub radius_px: f64,
    /// Light passed (0: opaque, 1: clean).
    pub transmission: f64,
}

/// A scratch: a thin straight strip that scatters the light away (darker)
/// or into the lens (brighter).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scratch {
    /// One end (px).
    pub from_px: [f64; 2],
    /// The other end (px).
    pub to_px: [f64; 2],
    /// Width (px).
    pub width_px: f64,
    /// Light scale inside it (below 1 darker, above 1 brighter).
    pub gain: f64,
}

/// Where the fine grid lies: the object point of cell (0, 0)'s corner and
/// the cell size (µm).
pub(super) struct GridFrame {
    pub origin_um: [f64; 2],
    pub cell_um: [f64; 2],
}

/// Scales the fine grid's light by `gain` inside each convex polygon (µm
/// corners, counter-clockwise or clockwise).
fn scale_inside(grid: &mut Grid, at: &GridFrame, corners: &[[f64; 2]], gain: f64) {
    let n = corners.len();
    if n < 3 {
        return;
    }
    // Inward half-planes from the corners' winding.
    let area2: f64 = (0..n)
        .map(|i| {
            let (a, b) = (corners[i], corners[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    let sign = if area2 >= 0.0 { 1.0 } else { -1.0 };
    let planes: Vec<HalfPlane> = (0..n)
        .map(|i| {
            let (a, b) = (corners[i], corners[(i + 1) % n]);
            let nrm = [-(b[1] - a[1]) * sign, (b[0] - a[0]) * sign];
            HalfPlane {
                a: nrm[0],
                b: nrm[1],
                c: nrm[0] * a[0] + nrm[1] * a[1],
            }
        })
        .collect();
    let [cw, ch] = at.cell_um;
    let (lo, hi) = corners
        .iter()
        .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        });
    let cell = |v: f64, o: f64, s: f64, max: usize| (((v - o) / s).max(0.0) as usize).min(max);
    let (i0, i1) = (
        cell(lo[0], at.origin_um[0], cw, grid.nx),
        cell(hi[0], at.origin_um[0], cw, grid.nx.saturating_sub(1)) + 1,
    );
    let (j0, j1) = (
        cell(lo[1], at.origin_um[1], ch, grid.ny),
        cell(hi[1], at.origin_um[1], ch, grid.ny.saturating_sub(1)) + 1,
    );
    for j in j0..j1.min(grid.ny) {
        let y0 = at.origin_um[1] + j as f64 * ch;
        for i in i0..i1.min(grid.nx) {
            let x0 = at.origin_um[0] + i as f64 * cw;
            let cov = coverage(x0, y0, cw, ch, &planes);
            if cov > 0.0 {
                grid.data[j * grid.nx + i] *= (1.0 + (gain - 1.0) * cov) as f32;
            }
        }
    }
}

/// Draws the specks and scratches on the fine grid.
pub(super) fn draw(
    grid: &mut Grid,
    at: &GridFrame,
    camera: &Camera,
    specks: &[Speck],
    scratches: &[Scratch],
) {
    let [pw, ph] = camera.pixel_um();
    for s in specks {
        let c = camera.to_um(s.at_px[0], s.at_px[1]);
        let corners: Vec<[f64; 2]> = (0..SPECK_SIDES)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / SPECK_SIDES as f64;
                [
                    c[0] + s.radius_px * pw * a.cos(),
                    c[1] + s.radius_px * ph * a.sin(),
                ]
            })
            .collect();
        scale_inside(grid, at, &corners, s.transmission);
    }
    for s in scratches {
        let (a, b) = (
            camera.to_um(s.from_px[0], s.from_px[1]),
            camera.to_um(s.to_px[0], s.to_px[1]),
        );
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        if len <= 0.0 {
            continue;
        }
        let half = 0.5 * s.width_px * pw.min(ph);
        let nrm = [-d[1] / len * half, d[0] / len * half];
        let corners = [
            [a[0] + nrm[0], a[1] + nrm[1]],
            [b[0] + nrm[0], b[1] + nrm[1]],
            [b[0] - nrm[0], b[1] - nrm[1]],
            [a[0] - nrm[0], a[1] - nrm[1]],
        ];
        scale_inside(grid, at, &corners, s.gain);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_opaque_square_darkens_exactly_its_area() {
        let mut grid = Grid {
            nx: 10,
            ny: 10,
            data: vec![100.0; 100],
        };
        let at = GridFrame {
            origin_um: [0.0, 0.0],
            cell_um: [1.0, 1.0],
        };
        // A 2.5 × 2 square from (2.25, 3): 5 µm² of light removed.
        let sq = [[2.25, 3.0], [4.75, 3.0], [4.75, 5.0], [2.25, 5.0]];
        scale_inside(&mut grid, &at, &sq, 0.0);
        let removed: f32 = grid.data.iter().map(|v| 100.0 - v).sum();
        assert!((removed - 500.0).abs() < 1e-3, "{removed}");
        // Clockwise corners give the same.
        let mut g2 = Grid {
            nx: 10,
            ny: 10,
            data: vec![100.0; 100],
        };
        let cw: Vec<[f64; 2]> = sq.iter().rev().copied().collect();
        scale_inside(&mut g2, &at, &cw, 0.0);
        assert_eq!(grid.data, g2.data);
    }
}
