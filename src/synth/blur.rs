//! The lens's point-spread function on the renderer's fine grid: a
//! separable Gaussian, or a uniform defocus disk with area-fraction weights.

/// The fine grid. f32 is ample (values of a few hundred DN, sums of a few
/// hundred taps) and halves the memory traffic of the convolutions.
pub(super) struct Grid {
    /// Cells across.
    pub nx: usize,
    /// Cells down.
    pub ny: usize,
    /// Row-major values (DN).
    pub data: Vec<f32>,
}

/// Separable Gaussian on the fine grid (σ in cells along x and y).
pub(super) fn gaussian_blur(g: &mut Grid, sx: f64, sy: f64) {
    let kernel = |s: f64| -> Vec<f32> {
        let r = (4.0 * s).ceil() as isize;
        let k: Vec<f64> = (-r..=r)
            .map(|i| (-0.5 * (i as f64 / s).powi(2)).exp())
            .collect();
        let total: f64 = k.iter().sum();
        k.into_iter().map(|x| (x / total) as f32).collect()
    };
    let (kx, ky) = (kernel(sx), kernel(sy));
    convolve_rows(g, &kx);
    convolve_cols(g, &ky);
}

/// Row pass. Outputs within `r` of the ends, which only the margin uses,
/// are left unblurred; the margin is wider than the kernel, so no output
/// that reaches a pixel depends on them.
fn convolve_rows(g: &mut Grid, k: &[f32]) {
    let r = k.len() / 2;
    if g.nx <= 2 * r {
        return;
    }
    let mut out = g.data.clone();
    let m = g.nx - 2 * r;
    for j in 0..g.ny {
        let row = &g.data[j * g.nx..(j + 1) * g.nx];
        let o = &mut out[j * g.nx + r..j * g.nx + r + m];
        o.fill(0.0);
        // Written as one axpy per tap so that it vectorises over the row.
        for (q, w) in k.iter().enumerate() {
            for (a, b) in o.iter_mut().zip(&row[q..q + m]) {
                *a += w * b;
            }
        }
    }
    g.data = out;
}

/// Column pass, clamped at the grid's top and bottom.
fn convolve_cols(g: &mut Grid, k: &[f32]) {
    let r = k.len() / 2;
    let mut out = vec![0.0f32; g.data.len()];
    for j in 0..g.ny {
        let o = &mut out[j * g.nx..(j + 1) * g.nx];
        for (q, w) in k.iter().enumerate() {
            let jj = (j + q).saturating_sub(r).min(g.ny - 1);
            let src = &g.data[jj * g.nx..(jj + 1) * g.nx];
            for (a, b) in o.iter_mut().zip(src) {
                *a += w * b;
            }
        }
    }
    g.data = out;
}

/// Uniform elliptic disk (radii in cells along x and y) on the fine grid.
/// Weights are the cells' area fractions inside the disk (point-symmetric,
/// so edges and bars keep their positions); each kernel row is a run of
/// full cells, summed from a prefix sum, plus its partial end cells.
pub(super) fn disk_blur(g: &mut Grid, rx: f64, ry: f64) {
    let (ix, iy) = (rx.ceil() as isize, ry.ceil() as isize);
    let sub = 8;
    let inside = |i: isize, j: isize| -> f64 {
        let mut c = 0usize;
        for a in 0..sub {
            for b in 0..sub {
                let x = i as f64 + (a as f64 + 0.5) / sub as f64 - 0.5;
                let y = j as f64 + (b as f64 + 0.5) / sub as f64 - 0.5;
                if (x / rx).powi(2) + (y / ry).powi(2) <= 1.0 {
                    c += 1;
                }
            }
        }
        c as f64 / (sub * sub) as f64
    };
    // Per kernel row: full run [-full, full] and partial cells beyond.
    let mut rows = Vec::new();
    let mut total = 0.0;
    for j in -iy..=iy {
        let weights: Vec<f64> = (-ix..=ix).map(|i| inside(i, j)).collect();
        let full = (0..=ix)
            .take_while(|&i| weights[(i + ix) as usize] >= 1.0)
            .last();
        let partial: Vec<(isize, f64)> = (-ix..=ix)
            .filter(|&i| full.is_none_or(|f| i.abs() > f))
            .map(|i| (i, weights[(i + ix) as usize]))
            .filter(|&(_, w)| w > 0.0)
            .collect();
        total += weights.iter().sum::<f64>();
        rows.push((j, full, partial));
    }
    if total <= 0.0 {
        // A disk smaller than a fine cell: no blur at this resolution.
        return;
    }
    let (nx, ny) = (g.nx, g.ny);
    // Prefix sums per row, with clamped borders.
    let mut prefix = vec![0.0f64; (nx + 1) * ny];
    for j in 0..ny {
        for i in 0..nx {
            prefix[j * (nx + 1) + i + 1] = prefix[j * (nx + 1) + i] + g.data[j * nx + i] as f64;
        }
    }
    let at = |j: usize, i: isize| -> f64 {
        g.data[j * nx + i.clamp(0, nx as isize - 1) as usize] as f64
    };
    let mut out = vec![0.0f32; g.data.len()];
    for j in 0..ny {
        for i in 0..nx {
            let mut s = 0.0;
            for (dj, full, partial) in &rows {
                let jj = (j as isize + dj).clamp(0, ny as isize - 1) as usize;
                if let Some(f) = full {
                    let a = i as isize - f;
                    let b = i as isize + f;
                    if a >= 0 && b < nx as isize {
                        s += prefix[jj * (nx + 1) + b as usize + 1]
                            - prefix[jj * (nx + 1) + a as usize];
                    } else {
                        s += (a..=b).map(|q| at(jj, q)).sum::<f64>();
                    }
                }
                for (di, w) in partial {
                    s += w * at(jj, i as isize + di);
                }
            }
            out[j * nx + i] = (s / total) as f32;
        }
    }
    g.data = out;
}
