//! The renderer's drawing: the plate's image by exact area coverage on the
//! fine grid (each cell clipped against the shapes' half-planes), the PSF,
//! the box integration to pixels, the illumination and the noise.

use image::GrayImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::blur::{Grid, disk_blur, gaussian_blur};
use super::lens::{self, Lens};
use super::ruler::{Psf, RulerScene, SceneError, TrueMark};
use super::stains::{self, GridFrame};
use crate::optics::{Camera, RulerSpec};

/// A half-plane `a·x + b·y ≥ c` in µm.
#[derive(Clone, Copy, Debug)]
pub(super) struct HalfPlane {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

/// Area of the axis-aligned cell `[x0, x0+w] × [y0, y0+h]` inside the convex
/// intersection of `planes`, by clipping the cell polygon.
pub(super) fn coverage(x0: f64, y0: f64, w: f64, h: f64, planes: &[HalfPlane]) -> f64 {
    let (cx, cy) = (x0 + 0.5 * w, y0 + 0.5 * h);
    let mut partial: [Option<HalfPlane>; 4] = [None; 4];
    let mut np = 0;
    for p in planes {
        let d = p.a * cx + p.b * cy - p.c;
        let r = 0.5 * (p.a.abs() * w + p.b.abs() * h);
        if d <= -r {
            return 0.0;
        }
        if d < r {
            partial[np] = Some(*p);
            np += 1;
        }
    }
    if np == 0 {
        return 1.0;
    }
    let mut poly: Vec<[f64; 2]> = vec![[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]];
    for p in partial.iter().take(np).flatten() {
        let mut out = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            let da = p.a * a[0] + p.b * a[1] - p.c;
            let db = p.a * b[0] + p.b * b[1] - p.c;
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        poly = out;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    let mut area2 = 0.0;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        area2 += a[0] * b[1] - b[0] * a[1];
    }
    (0.5 * area2.abs() / (w * h)).clamp(0.0, 1.0)
}

/// The plate's image in the object plane (µm): the edge's direction and
/// normal, the marks' pitch, half-width and direction into the ruler, and
/// the dual of the edge direction that places the marks' sides.
pub(super) struct Plate {
    pub(super) t: [f64; 2],
    n: [f64; 2],
    pitch: f64,
    half_w: f64,
    alpha: f64,
    pub(super) beta: f64,
    pub(super) b: [f64; 2],
    a_dual: [f64; 2],
    /// Per mark k its displacement along t in the image (µm).
    offsets: Vec<(i64, f64)>,
}

impl Plate {
    pub(super) fn new(ruler: &RulerSpec, scene: &RulerScene) -> Self {
        let theta = scene.angle_deg.to_radians();
        let t = [theta.cos(), theta.sin()];
        let n = [-theta.sin(), theta.cos()];
        let fs = scene.foreshortening;
        let (alpha, beta, skew) = (fs.along_scale, fs.into_scale, fs.skew_deg.to_radians());
        // Image pitch along t; the marks' direction into the ruler, scaled (the
        // image of a unit object step into the ruler).
        let pitch = ruler.pitch_mm * 1000.0 * alpha;
        let half_w = 0.5 * ruler.mark_width_mm * 1000.0;
        let b = [
            beta * (skew.cos() * n[0] + skew.sin() * t[0]),
            beta * (skew.cos() * n[1] + skew.sin() * t[1]),
        ];
        // Dual of t for the marks' sides: a*·(α t) = 1, a*·b = 0.
        let a_dual = [
            (t[0] - skew.tan() * n[0]) / alpha,
            (t[1] - skew.tan() * n[1]) / alpha,
        ];
        Plate {
            t,
            n,
            pitch,
            half_w,
            alpha,
            beta,
            b,
            a_dual,
            offsets: scene
                .mark_offsets
                .iter()
                .map(|o| (o.k, o.along_um * alpha))
                .collect(),
        }
    }

    /// Where mark k's centre line meets the edge through `p0` (µm).
    fn foot(&self, p0: [f64; 2], k: i64) -> [f64; 2] {
        let shift = self.offsets.iter().find(|o| o.0 == k).map_or(0.0, |o| o.1);
        let s = k as f64 * self.pitch + shift;
        [p0[0] + s * self.t[0], p0[1] + s * self.t[1]]
    }
}

/// The fine grid's cells (µm) and its margin of cells around the image.
pub(super) struct Fine {
    f: usize,
    cw: f64,
    ch: f64,
    mx: usize,
    my: usize,
    nx: usize,
    ny: usize,
    x_origin: f64,
    y_origin: f64,
}

impl Fine {
    pub(super) fn new(camera: &Camera, scene: &RulerScene) -> Self {
        let f = scene.supersample;
        let [pw, ph] = camera.pixel_um();
        let (cw, ch) = (pw / f as f64, ph / f as f64);
        let [w_px, h_px] = [camera.size_px[0] as usize, camera.size_px[1] as usize];
        // Margin of fine cells around the image so the PSF sees the scene
        // beyond the border.
        let reach_um = match scene.psf {
            Psf::Gaussian { sigma_um } => 4.0 * sigma_um,
            Psf::Disk { radius_um } => radius_um,
        };
        let mx = (reach_um / cw).ceil() as usize + 1;
        let my = (reach_um / ch).ceil() as usize + 1;
        Fine {
            f,
            cw,
            ch,
            mx,
            my,
            nx: w_px * f + 2 * mx,
            ny: h_px * f + 2 * my,
            x_origin: -(mx as f64) * cw,
            y_origin: -(my as f64) * ch,
        }
    }

    /// The grid's geometry for the lens.
    pub(super) fn geometry(&self) -> lens::Fine {
        lens::Fine {
            x_origin: self.x_origin,
            y_origin: self.y_origin,
            cw: self.cw,
            ch: self.ch,
            nx: self.nx,
            ny: self.ny,
        }
    }
}

/// What one frame is drawn from.
pub(super) struct Canvas<'a> {
    pub(super) camera: &'a Camera,
    pub(super) ruler: &'a RulerSpec,
    pub(super) scene: &'a RulerScene,
    pub(super) plate: Plate,
    pub(super) fine: Fine,
    /// The camera's lens distortion, if any.
    pub(super) lens: Option<Lens<'a>>,
}

impl Canvas<'_> {
    /// Marks drawn on either side of the centre mark: enough to cover the
    /// field's diagonal.
    fn kmax(&self) -> i64 {
        let field = self.camera.field_um();
        let diag = (field[0].powi(2) + field[1].powi(2)).sqrt();
        (diag / self.plate.pitch).ceil() as i64 + 1
    }

    /// The ruler half-plane n·(p − p0) ≥ 0 of the edge through `p0` (µm).
    fn ruler_plane(&self, p0: [f64; 2]) -> HalfPlane {
        let n = self.plate.n;
        HalfPlane {
            a: n[0],
            b: n[1],
            c: n[0] * p0[0] + n[1] * p0[1],
        }
    }

    /// The scene with the edge through `p0` (µm) on the fine grid by exact
    /// area coverage (through the lens, if any), with the stains, blurred
    /// by the PSF.
    pub(super) fn draw(&self, p0: [f64; 2]) -> Result<Grid, SceneError> {
        let Fine {
            nx,
            ny,
            cw,
            ch,
            x_origin,
            y_origin,
            ..
        } = self.fine;
        let ruler_plane = self.ruler_plane(p0);
        let (bg, rl) = (self.scene.background_dn, self.scene.ruler_dn);
        let mut grid = Grid {
            nx,
            ny,
            data: vec![0.0; nx * ny],
        };
        match &self.lens {
            Some(l) => l.fill_ruler(&mut grid, &self.fine.geometry(), ruler_plane, [bg, rl])?,
            None => fill_ruler(&mut grid, &self.fine, ruler_plane, [bg, rl]),
        }
        let kmax = self.kmax();
        for k in -kmax..=kmax {
            self.draw_mark(p0, k, &mut grid)?;
        }
        let at = GridFrame {
            origin_um: [x_origin, y_origin],
            cell_um: [cw, ch],
        };
        stains::draw(
            &mut grid,
            &at,
            self.camera,
            &self.scene.specks,
            &self.scene.scratches,
        );
        match self.scene.psf {
            Psf::Gaussian { sigma_um } => gaussian_blur(&mut grid, sigma_um / cw, sigma_um / ch),
            Psf::Disk { radius_um } => disk_blur(&mut grid, radius_um / cw, radius_um / ch),
        }
        Ok(grid)
    }

    /// Subtracts mark k of the ruler whose edge passes through `p0` (µm),
    /// looping over the mark's bounding box only.
    fn draw_mark(&self, p0: [f64; 2], k: i64, grid: &mut Grid) -> Result<(), SceneError> {
        let (plate, fine) = (&self.plate, &self.fine);
        let (n, b, a_dual, half_w) = (plate.n, plate.b, plate.a_dual, plate.half_w);
        let depth_dn = (self.scene.ruler_dn - self.scene.mark_dn) * self.scene.mark_contrast(k);
        let len = self.ruler.mark_length_of(self.scene.centre_index + k) * 1000.0;
        let c = plate.foot(p0, k);
        let ac = a_dual[0] * c[0] + a_dual[1] * c[1];
        let planes = [
            HalfPlane {
                a: a_dual[0],
                b: a_dual[1],
                c: ac - half_w,
            },
            HalfPlane {
                a: -a_dual[0],
                b: -a_dual[1],
                c: -ac - half_w,
            },
            self.ruler_plane(p0),
            HalfPlane {
                a: -n[0],
                b: -n[1],
                c: -(n[0] * c[0] + n[1] * c[1]) - len * (n[0] * b[0] + n[1] * b[1]),
            },
        ];
        let t = plate.t;
        let w = [half_w * plate.alpha * t[0], half_w * plate.alpha * t[1]];
        let corners = [
            [c[0] - w[0], c[1] - w[1]],
            [c[0] + w[0], c[1] + w[1]],
            [c[0] - w[0] + len * b[0], c[1] - w[1] + len * b[1]],
            [c[0] + w[0] + len * b[0], c[1] + w[1] + len * b[1]],
        ];
        let (xmin, xmax) = corners
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
        let (ymin, ymax) = corners
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
        let bbox_um = [xmin, xmax, ymin, ymax];
        match &self.lens {
            Some(l) => l.add_mark(grid, &fine.geometry(), &planes, bbox_um, depth_dn)?,
            None => add_mark(grid, fine, &planes, bbox_um, depth_dn),
        }
        Ok(())
    }

    /// The marks whose centre lines meet the edge through `p0` (µm) inside
    /// the image.
    pub(super) fn true_marks(&self, p0: [f64; 2]) -> Vec<TrueMark> {
        let [w_px, h_px] = self.camera.size_px.map(f64::from);
        let kmax = self.kmax();
        (-kmax..=kmax)
            .filter_map(|k| {
                let c = self.plate.foot(p0, k);
                let [u, v] = self.camera.to_px(c[0], c[1]);
                let index = self.scene.centre_index + k;
                (u >= 0.0 && v >= 0.0 && u < w_px && v < h_px).then(|| TrueMark {
                    k,
                    index,
                    intersection_px: [u, v],
                    length_mm: self.ruler.mark_length_of(index) * 1000.0 / 1000.0,
                })
            })
            .collect()
    }

    /// Box-integrates the fine `grid` to pixels and lights them, into
    /// `expected` (DN, row-major): every row, or only those of `parity`
    /// (0: even rows, 1: odd rows) for one field of an interlaced frame.
    pub(super) fn expose(&self, grid: &Grid, parity: Option<usize>, expected: &mut [f64]) {
        let camera = self.camera;
        let Fine { f, mx, my, nx, .. } = self.fine;
        let [w_px, h_px] = [camera.size_px[0] as usize, camera.size_px[1] as usize];
        let centre = camera.to_um(w_px as f64 / 2.0, h_px as f64 / 2.0);
        let inv = 1.0 / (f * f) as f64;
        let g = self.scene.gradient_per_mm;
        for v in (0..h_px).filter(|v| parity.is_none_or(|p| v % 2 == p)) {
            for u in 0..w_px {
                let mut sum = 0.0;
                for jj in 0..f {
                    let row = (my + v * f + jj) * nx + mx + u * f;
                    sum += grid.data[row..row + f]
                        .iter()
                        .map(|&x| x as f64)
                        .sum::<f64>();
                }
                let [x, y] = camera.to_um(u as f64 + 0.5, v as f64 + 0.5);
                let light = 1.0 + g[0] * (x - centre[0]) / 1000.0 + g[1] * (y - centre[1]) / 1000.0;
                let (uc, vc) = (u as f64 + 0.5, v as f64 + 0.5);
                let glints: f64 = self.scene.glints.iter().map(|g| g.at(uc, vc)).sum();
                expected[v * w_px + u] = sum * inv * light + glints;
            }
        }
    }

    /// Shot and read noise on the `expected` pixel values (DN, row-major)
    /// from the scene's seeded RNG, one pixel after the other, rounded to
    /// 8 bits.
    pub(super) fn add_noise(&self, expected: &[f64]) -> GrayImage {
        let scene = self.scene;
        let [w, h] = self.camera.size_px;
        let mut rng = ChaCha8Rng::seed_from_u64(scene.seed);
        let mut img = GrayImage::new(w, h);
        for (px, &value) in img.pixels_mut().zip(expected) {
            let mut dn = value;
            if scene.electrons_per_dn > 0.0 {
                let e = dn.max(0.0) * scene.electrons_per_dn;
                dn += e.sqrt() * gauss(&mut rng) / scene.electrons_per_dn;
            }
            dn += scene.read_noise_dn * gauss(&mut rng);
            *px = image::Luma([dn.round().clamp(0.0, 255.0) as u8]);
        }
        img
    }
}

/// Fills the fine grid with the ruler half-plane `plane` (µm):
/// `levels_dn = [background, ruler]`. Cells wholly on one side need no
/// clipping: the signed distance of their centres is linear along a row.
fn fill_ruler(grid: &mut Grid, fine: &Fine, plane: HalfPlane, levels_dn: [f64; 2]) {
    let [bg, rl] = levels_dn;
    let Fine {
        x_origin,
        y_origin,
        cw,
        ch,
        nx,
        ny,
        ..
    } = *fine;
    let reach = 0.5 * (plane.a.abs() * cw + plane.b.abs() * ch);
    for j in 0..ny {
        let y0 = y_origin + j as f64 * ch;
        let d0 = plane.a * (x_origin + 0.5 * cw) + plane.b * (y0 + 0.5 * ch) - plane.c;
        let row = &mut grid.data[j * nx..(j + 1) * nx];
        for (i, cell) in row.iter_mut().enumerate() {
            let d = d0 + i as f64 * plane.a * cw;
            let c = if d >= reach {
                1.0
            } else if d <= -reach {
                0.0
            } else {
                coverage(
                    x_origin + i as f64 * cw,
                    y0,
                    cw,
                    ch,
                    std::slice::from_ref(&plane),
                )
            };
            *cell = (bg + (rl - bg) * c) as f32;
        }
    }
}

/// Darkens the fine grid by `depth_dn` where the mark bounded by `planes`
/// (µm) lies, over its bounding box `[xmin, xmax, ymin, ymax]` (µm) only.
fn add_mark(
    grid: &mut Grid,
    fine: &Fine,
    planes: &[HalfPlane; 4],
    bbox_um: [f64; 4],
    depth_dn: f64,
) {
    let Fine {
        x_origin,
        y_origin,
        cw,
        ch,
        nx,
        ny,
        ..
    } = *fine;
    let [xmin, xmax, ymin, ymax] = bbox_um;
    let i0 = (((xmin - x_origin) / cw).floor().max(0.0) as usize).min(nx);
    let i1 = (((xmax - x_origin) / cw).ceil().max(0.0) as usize).min(nx);
    let j0 = (((ymin - y_origin) / ch).floor().max(0.0) as usize).min(ny);
    let j1 = (((ymax - y_origin) / ch).ceil().max(0.0) as usize).min(ny);
    for j in j0..j1 {
        let y0 = y_origin + j as f64 * ch;
        for i in i0..i1 {
            let x0 = x_origin + i as f64 * cw;
            let cov = coverage(x0, y0, cw, ch, planes);
            if cov > 0.0 {
                grid.data[j * nx + i] -= (depth_dn * cov) as f32;
            }
        }
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let x: f64 = StandardNormal.sample(rng);
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_of_a_half_plane_is_exact() {
        // Line x + y ≥ 1 over the unit cell: the triangle above it has area 1/2.
        let p = HalfPlane {
            a: 1.0,
            b: 1.0,
            c: 1.0,
        };
        assert!((coverage(0.0, 0.0, 1.0, 1.0, &[p]) - 0.5).abs() < 1e-15);
        // x ≥ 0.25: three quarters.
        let p = HalfPlane {
            a: 1.0,
            b: 0.0,
            c: 0.25,
        };
        assert!((coverage(0.0, 0.0, 1.0, 1.0, &[p]) - 0.75).abs() < 1e-15);
        // A band 0.25 ≤ x ≤ 0.5 in a 2 × 1 cell: 0.25/2.
        let q = HalfPlane {
            a: -1.0,
            b: 0.0,
            c: -0.5,
        };
        assert!((coverage(0.0, 0.0, 2.0, 1.0, &[p, q]) - 0.125).abs() < 1e-15);
    }
}
