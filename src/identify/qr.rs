//! Streaming Householder QR of a tall least-squares system `J·x ≈ b`.
//!
//! Rows are folded in blocks into an upper-triangular factor of the
//! augmented matrix `[J | b]`, so a system of any height is reduced to an
//! `(n+1)×(n+1)` triangle without ever forming `JᵀJ` (which would square the
//! condition number) and without holding all of `J` in memory. Factors of
//! separate blocks merge, which is how the rows are spread over threads.
//!
//! After folding, with `R` the leading n×n triangle, `c` the first n entries
//! of the last column and `ρ` its last entry: `J = Q·R`, `Qᵀb = c`, and
//! `‖b − J·x‖² = ‖c − R·x‖² + ρ²` for every x.

use super::IdentifyError;

/// Dot product with independent partial sums: a single running sum is a
/// serial chain of additions that the compiler may not reorder, and this
/// loop is where the fold spends its time.
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[4]) + (acc[1] + acc[5]) + (acc[2] + acc[6]) + (acc[3] + acc[7]) + tail
}

/// Upper-triangular factor of `[J | b]` for `n` unknowns.
#[derive(Clone, Debug)]
pub struct TriangularFactor {
    n: usize,
    /// Column-major (n+1)×(n+1); only the upper triangle is meaningful.
    r: Vec<f64>,
    rows: usize,
}

impl TriangularFactor {
    /// An empty factor for `n` unknowns.
    pub fn new(n: usize) -> Self {
        TriangularFactor {
            n,
            r: vec![0.0; (n + 1) * (n + 1)],
            rows: 0,
        }
    }

    /// Number of unknowns.
    pub fn unknowns(&self) -> usize {
        self.n
    }

    /// Number of rows folded so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Entry (i, j) of the augmented triangle, `i, j ≤ n`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.r[j * (self.n + 1) + i]
    }

    /// Folds `k` rows given column by column: `block[c*k + i]` is row i,
    /// column c, for the n columns of J followed by the right-hand side.
    /// `block.len()` must be `k·(n+1)`; the block is used as scratch.
    ///
    /// One Householder reflection per column acts only on the triangle's
    /// diagonal row and the new rows, since the triangle is already zero
    /// below its diagonal.
    pub fn fold_columns(&mut self, block: &mut [f64], k: usize) -> Result<(), IdentifyError> {
        let m = self.n + 1;
        if block.len() != k * m {
            return Err(IdentifyError::BlockShape {
                expected: k * m,
                got: block.len(),
            });
        }
        if k == 0 {
            return Ok(());
        }
        for j in 0..m {
            let (head, tail) = block.split_at_mut((j + 1) * k);
            let vj = &mut head[j * k..];
            let rjj = self.r[j * m + j];
            let sigma = dot(vj, vj);
            if sigma == 0.0 {
                continue;
            }
            let norm = (rjj * rjj + sigma).sqrt();
            // Reflect (rjj, vj) onto (beta, 0) with beta of opposite sign to
            // rjj, so that v0 = rjj − beta does not cancel.
            let beta = if rjj > 0.0 { -norm } else { norm };
            let v0 = rjj - beta;
            // H = I − τ·v·vᵀ with v scaled to (1, vj/v0): τ = (beta − rjj)/beta.
            let tau = (beta - rjj) / beta;
            let inv_v0 = 1.0 / v0;
            for x in vj.iter_mut() {
                *x *= inv_v0;
            }
            self.r[j * m + j] = beta;
            for c in (j + 1)..m {
                let col = &mut tail[(c - j - 1) * k..(c - j) * k];
                let rjc = self.r[c * m + j];
                let s = tau * (rjc + dot(vj, col));
                self.r[c * m + j] = rjc - s;
                for (x, v) in col.iter_mut().zip(vj.iter()) {
                    *x -= s * v;
                }
            }
        }
        self.rows += k;
        Ok(())
    }

    /// Merges another factor of the same system (rows folded elsewhere).
    pub fn merge(&mut self, other: &TriangularFactor) -> Result<(), IdentifyError> {
        let m = self.n + 1;
        if other.n != self.n {
            return Err(IdentifyError::BlockShape {
                expected: self.n,
                got: other.n,
            });
        }
        let mut block = other.r.clone();
        // Only the upper triangle of `other` is data; clear the rest.
        for c in 0..m {
            for i in (c + 1)..m {
                block[c * m + i] = 0.0;
            }
        }
        let rows = self.rows;
        self.fold_columns(&mut block, m)?;
        self.rows = rows + other.rows;
        Ok(())
    }

    /// The leading n×n triangle R as a dense matrix.
    pub fn r_matrix(&self) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_fn(
            self.n,
            self.n,
            |i, j| if i <= j { self.get(i, j) } else { 0.0 },
        )
    }

    /// `Qᵀb` restricted to the first n entries.
    pub fn qtb(&self) -> nalgebra::DVector<f64> {
        nalgebra::DVector::from_fn(self.n, |i, _| self.get(i, self.n))
    }

    /// `‖b − J·x̂‖` of the full-rank least-squares solution: the part of b
    /// no combination of the columns can explain.
    pub fn residual_floor(&self) -> f64 {
        self.get(self.n, self.n).abs()
    }

    /// `‖b‖`.
    pub fn rhs_norm(&self) -> f64 {
        (0..=self.n)
            .map(|i| self.get(i, self.n).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// Folds the rows of `items` in `parts` fixed parallel parts of blocks of
/// `chunk` items and merges the parts in order, so that the result does not
/// depend on the number of threads or on scheduling. `block(items, first,
/// buf)` writes the weighted rows of `items` (the first being item `first`)
/// into `buf`, column by column with Δx last, and returns their number.
pub(crate) fn fold_in_parts<T, F>(
    n: usize,
    items: &[T],
    parts: usize,
    chunk: usize,
    block: F,
) -> Result<TriangularFactor, IdentifyError>
where
    T: Sync,
    F: Fn(&[T], usize, &mut Vec<f64>) -> Result<usize, IdentifyError> + Sync,
{
    use rayon::prelude::*;
    let part = items.len().div_ceil(parts.max(1)).max(1);
    let chunk = chunk.max(1);
    let factors = items
        .par_chunks(part)
        .enumerate()
        .map(|(p, items)| {
            let mut factor = TriangularFactor::new(n);
            let mut buf = Vec::new();
            for (c, rows) in items.chunks(chunk).enumerate() {
                let k = block(rows, p * part + c * chunk, &mut buf)?;
                factor.fold_columns(&mut buf, k)?;
            }
            Ok(factor)
        })
        .collect::<Result<Vec<_>, IdentifyError>>()?;
    let mut total = TriangularFactor::new(n);
    for f in &factors {
        total.merge(f)?;
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn folded_factor_reproduces_the_normal_matrix_and_residual() {
        let (rows, n) = (203, 7);
        let mut seed = 42;
        let j = DMatrix::from_fn(rows, n, |_, _| lcg(&mut seed));
        let b = DVector::from_fn(rows, |_, _| lcg(&mut seed));
        let mut f = TriangularFactor::new(n);
        // Uneven blocks, then a merge, to exercise every path.
        let mut a = TriangularFactor::new(n);
        for (start, len) in [(0usize, 50usize), (50, 1), (51, 80)] {
            let mut blk = Vec::new();
            for c in 0..n {
                blk.extend((start..start + len).map(|i| j[(i, c)]));
            }
            blk.extend((start..start + len).map(|i| b[i]));
            a.fold_columns(&mut blk, len).unwrap();
        }
        let mut blk = Vec::new();
        for c in 0..n {
            blk.extend((131..rows).map(|i| j[(i, c)]));
        }
        blk.extend((131..rows).map(|i| b[i]));
        f.fold_columns(&mut blk, rows - 131).unwrap();
        f.merge(&a).unwrap();
        assert_eq!(f.rows(), rows);
        let r = f.r_matrix();
        // RᵀR = JᵀJ and Rᵀc = Jᵀb (Q orthogonal).
        let err = (r.transpose() * &r - j.transpose() * &j).abs().max();
        assert!(err < 1e-12, "RᵀR vs JᵀJ: {err}");
        let err = (r.transpose() * f.qtb() - j.transpose() * &b).abs().max();
        assert!(err < 1e-12, "Rᵀc vs Jᵀb: {err}");
        // Residual floor equals the least-squares residual from an SVD solve.
        let x = j.clone().svd(true, true).solve(&b, 1e-14).unwrap();
        let res = (&j * x - &b).norm();
        assert!((f.residual_floor() - res).abs() < 1e-12);
        assert!((f.rhs_norm() - b.norm()).abs() < 1e-12);
        // Wrong shapes are errors.
        assert!(f.fold_columns(&mut [0.0; 5], 1).is_err());
        assert!(f.merge(&TriangularFactor::new(3)).is_err());
    }
}
