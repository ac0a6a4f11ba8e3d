//! A distorting lens in the renderer: each fine cell of the *image* sees
//! the scene around the ideal (undistorted, object) point of its centre,
//! through the local affine map of the undistortion, so the frame is an
//! honest distorted image of the scene while the truth stays in object
//! coordinates.
//!
//! Approximation: the undistortion is linearised over each fine cell (a
//! quarter pixel): the cell's preimage in the object plane is taken as the
//! parallelogram of the local Jacobian at its centre instead of its
//! slightly curved true shape, and the exact area coverage of that
//! parallelogram is computed (the half-planes mapped into the cell's own
//! frame). A straight boundary then lies off its true curved preimage by at
//! most ½·|∂²u|·ρ² within the cell, ρ its half-diagonal (0.18 px) and ∂²u
//! the undistortion's second derivative. For a radial distortion that
//! moves the corners by δ at radius R, |∂²u| ≤ 6δ/R²: 1 px at 470 px gives
//! 2.7e-5 /px and an error below 5e-7 px, far below the 0.001 px a
//! synthetic frame must be true to. The lens's brightness change with the
//! local area scale (|det J| − 1 ≲ 1 %) is not drawn: the illumination
//! gradient already varies the brightness more.

use super::blur::Grid;
use super::draw::{HalfPlane, coverage};
use super::ruler::SceneError;
use crate::optics::{Distortion, Mat2};

/// Points per side of the grid on which the lens's largest shift is
/// sampled: with the sample spacing times the largest Jacobian deviation
/// added, the bound holds between the samples too.
const SHIFT_SAMPLES: usize = 17;

/// The fine grid's geometry in image µm.
#[derive(Clone, Copy)]
pub(super) struct Fine {
    /// Left edge of the first column of cells (µm).
    pub x_origin: f64,
    /// Top edge of the first row of cells (µm).
    pub y_origin: f64,
    /// Cell width (µm).
    pub cw: f64,
    /// Cell height (µm).
    pub ch: f64,
    /// Cells across.
    pub nx: usize,
    /// Cells down.
    pub ny: usize,
}

impl Fine {
    /// Centre of cell (i, j) in image µm.
    fn centre(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.x_origin + (i as f64 + 0.5) * self.cw,
            self.y_origin + (j as f64 + 0.5) * self.ch,
        ]
    }

    /// Cell index range covering `[lo, hi]` (µm) along x or y.
    fn span(&self, lo: f64, hi: f64, along_x: bool) -> (usize, usize) {
        let (o, s, n) = if along_x {
            (self.x_origin, self.cw, self.nx)
        } else {
            (self.y_origin, self.ch, self.ny)
        };
        let a = (((lo - o) / s).floor().max(0.0) as usize).min(n);
        let b = (((hi - o) / s).ceil().max(0.0) as usize).min(n);
        (a, b)
    }
}

/// The lens between the scene and the fine grid.
pub(super) struct Lens<'a> {
    d: &'a Distortion,
    /// Pixel size `[w, h]` (µm).
    px_um: [f64; 2],
    /// Bound on |ideal − image| over the fine grid (µm): cells farther
    /// than this plus their reach from a boundary are wholly on one side.
    pad_um: f64,
}

impl<'a> Lens<'a> {
    /// The lens `d` for pixels of `px_um` over the fine grid `fine`.
    pub fn new(d: &'a Distortion, px_um: [f64; 2], fine: &Fine) -> Result<Self, SceneError> {
        let mut lens = Lens {
            d,
            px_um,
            pad_um: 0.0,
        };
        let w = fine.nx as f64 * fine.cw;
        let h = fine.ny as f64 * fine.ch;
        let n = (SHIFT_SAMPLES - 1) as f64;
        let (mut shift, mut bend) = (0.0f64, 0.0f64);
        for i in 0..SHIFT_SAMPLES {
            for j in 0..SHIFT_SAMPLES {
                let q = [
                    fine.x_origin + w * i as f64 / n,
                    fine.y_origin + h * j as f64 / n,
                ];
                let (g, jac) = lens.ideal(q)?;
                shift = shift.max((g[0] - q[0]).hypot(g[1] - q[1]));
                let dev = (jac[0][0] - 1.0).abs()
                    + jac[0][1].abs()
                    + jac[1][0].abs()
                    + (jac[1][1] - 1.0).abs();
                bend = bend.max(dev);
            }
        }
        // Between samples the shift changes by at most the spacing times
        // the Jacobian's deviation from I; twice that for safety.
        lens.pad_um = shift + 2.0 * bend * (w / n).hypot(h / n);
        Ok(lens)
    }

    /// The ideal point (µm) that image point `q_um` shows, and the
    /// undistortion's Jacobian there (µm per µm).
    fn ideal(&self, q_um: [f64; 2]) -> Result<([f64; 2], Mat2), SceneError> {
        let [pw, ph] = self.px_um;
        let (p, j) = self
            .d
            .undistort_jacobian_px([q_um[0] / pw, q_um[1] / ph])
            .map_err(|e| SceneError(e.to_string()))?;
        Ok((
            [p[0] * pw, p[1] * ph],
            [[j[0][0], j[0][1] * pw / ph], [j[1][0] * ph / pw, j[1][1]]],
        ))
    }

    /// The fraction of the fine cell centred at `c_um` (image µm) whose
    /// preimage lies inside all `planes` (object µm).
    fn cover(&self, c_um: [f64; 2], fine: &Fine, planes: &[HalfPlane]) -> Result<f64, SceneError> {
        let (g, j) = self.ideal(c_um)?;
        // a·(g + J·(q − c)) ≥ c₀  ⇔  (Jᵀa)·q ≥ c₀ − a·g + (Jᵀa)·c.
        let mut local = [HalfPlane {
            a: 0.0,
            b: 0.0,
            c: 0.0,
        }; 4];
        for (l, p) in local.iter_mut().zip(planes) {
            let a = p.a * j[0][0] + p.b * j[1][0];
            let b = p.a * j[0][1] + p.b * j[1][1];
            *l = HalfPlane {
                a,
                b,
                c: p.c - (p.a * g[0] + p.b * g[1]) + a * c_um[0] + b * c_um[1],
            };
        }
        let n = planes.len().min(4);
        Ok(coverage(
            c_um[0] - 0.5 * fine.cw,
            c_um[1] - 0.5 * fine.ch,
            fine.cw,
            fine.ch,
            &local[..n],
        ))
    }

    /// How far outside `p` (beyond its cells' reach and the lens's shift)
    /// the image point `c_um` must lie to be wholly outside it.
    fn margin(&self, p: &HalfPlane, fine: &Fine) -> f64 {
        0.5 * (p.a.abs() * fine.cw + p.b.abs() * fine.ch) + p.a.hypot(p.b) * self.pad_um
    }

    /// Fills the grid with the ruler half-plane `plane` (object µm):
    /// `ruler_dn` inside, `background_dn` outside.
    pub fn fill_ruler(
        &self,
        grid: &mut Grid,
        fine: &Fine,
        plane: HalfPlane,
        levels_dn: [f64; 2],
    ) -> Result<(), SceneError> {
        let [bg, rl] = levels_dn;
        let reach = self.margin(&plane, fine);
        for j in 0..fine.ny {
            for i in 0..fine.nx {
                let c_um = fine.centre(i, j);
                let d = plane.a * c_um[0] + plane.b * c_um[1] - plane.c;
                let c = if d >= reach {
                    1.0
                } else if d <= -reach {
                    0.0
                } else {
                    self.cover(c_um, fine, std::slice::from_ref(&plane))?
                };
                grid.data[j * fine.nx + i] = (bg + (rl - bg) * c) as f32;
            }
        }
        Ok(())
    }

    /// Darkens the grid by `depth_dn` where the mark bounded by `planes`
    /// (object µm) lies, within its bounding box `[xmin, xmax, ymin, ymax]`
    /// (object µm) widened by the lens's shift.
    pub fn add_mark(
        &self,
        grid: &mut Grid,
        fine: &Fine,
        planes: &[HalfPlane; 4],
        bbox_um: [f64; 4],
        depth_dn: f64,
    ) -> Result<(), SceneError> {
        let pad = self.pad_um + fine.cw.max(fine.ch);
        let (i0, i1) = fine.span(bbox_um[0] - pad, bbox_um[1] + pad, true);
        let (j0, j1) = fine.span(bbox_um[2] - pad, bbox_um[3] + pad, false);
        let margins = planes.map(|p| self.margin(&p, fine));
        for j in j0..j1 {
            for i in i0..i1 {
                let c_um = fine.centre(i, j);
                let outside = planes
                    .iter()
                    .zip(&margins)
                    .any(|(p, m)| p.a * c_um[0] + p.b * c_um[1] - p.c <= -m);
                if outside {
                    continue;
                }
                let cov = self.cover(c_um, fine, planes)?;
                if cov > 0.0 {
                    grid.data[j * fine.nx + i] -= (depth_dn * cov) as f32;
                }
            }
        }
        Ok(())
    }
}
