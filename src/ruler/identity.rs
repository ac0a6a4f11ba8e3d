//! Which graduation is the centre mark: the one whose centre line meets the
//! edge nearest the foot of the image centre on the edge. It is found from
//! the geometry of the marks that were detected — they lie on a grid of the
//! pitch along the edge — and never as simply the nearest mark detected: when
//! the nearest graduation is a stub, faded or missing, a neighbour would
//! shift the result by a pitch.

/// Farthest a detected mark may lie from the grid through the others
/// (fraction of the pitch) and still count as a graduation: coarse positions
/// are good to a few µm, a dark speck of the mark's width falls anywhere.
const GRID_TOLERANCE: f64 = 0.1;

/// The spacing fitted to the detected marks replaces the nominal pitch only
/// within this fraction of it: the lens's magnification is known to 2 %, an
/// oblique view foreshortens by a few per cent more.
const MAX_SPACING_DEVIATION: f64 = 0.2;

/// The graduations along the edge, from the detected marks.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Graduations {
    /// Along-edge coordinate of the graduation nearest the image centre's
    /// foot, from that foot (µm): within half a spacing of 0.
    pub target_um: f64,
    /// Spacing of the graduations along the edge (µm).
    pub spacing_um: f64,
    /// Per detected mark, its graduation number counted from the target;
    /// `None` for a mark off the grid (no graduation).
    pub numbers: Vec<Option<i64>>,
}

/// The graduations through the detected marks at along-edge coordinates
/// `s_um` (from the image centre's foot), nominally `pitch_um` apart: the
/// largest set of marks on one grid (ties: the one through the mark nearest
/// the centre), its spacing and phase by least squares. `None` without
/// marks.
pub(super) fn graduations(s_um: &[f64], pitch_um: f64) -> Option<Graduations> {
    let off_grid = |x: f64| (x - (x / pitch_um).round() * pitch_um).abs();
    let on_grid_of = |r: f64| -> Vec<usize> {
        (0..s_um.len())
            .filter(|&i| off_grid(s_um[i] - r) < GRID_TOLERANCE * pitch_um)
            .collect()
    };
    let reference = s_um
        .iter()
        .map(|&r| (r, on_grid_of(r).len()))
        .fold(None, |best: Option<(f64, usize)>, (r, n)| match best {
            Some((b, m)) if m > n || (m == n && b.abs() <= r.abs()) => Some((b, m)),
            _ => Some((r, n)),
        })?
        .0;
    let inliers = on_grid_of(reference);
    let ks: Vec<f64> = inliers
        .iter()
        .map(|&i| ((s_um[i] - reference) / pitch_um).round())
        .collect();
    let ss: Vec<f64> = inliers.iter().map(|&i| s_um[i]).collect();
    let (phase, spacing) = grid_fit(&ks, &ss, pitch_um);
    let target_k = (-phase / spacing).round();
    let numbers = (0..s_um.len())
        .map(|i| {
            inliers
                .iter()
                .position(|&j| j == i)
                .map(|p| (ks[p] - target_k) as i64)
        })
        .collect();
    Some(Graduations {
        target_um: phase + target_k * spacing,
        spacing_um: spacing,
        numbers,
    })
}

/// Least-squares `s = phase + spacing·k` through the marks (`ks`, `ss`
/// non-empty); the nominal `pitch_um` as the spacing with a single
/// graduation or an implausible fit.
fn grid_fit(ks: &[f64], ss: &[f64], pitch_um: f64) -> (f64, f64) {
    let n = ks.len() as f64;
    let (mk, ms) = (ks.iter().sum::<f64>() / n, ss.iter().sum::<f64>() / n);
    let sxx: f64 = ks.iter().map(|k| (k - mk).powi(2)).sum();
    let sxy: f64 = ks.iter().zip(ss).map(|(k, s)| (k - mk) * (s - ms)).sum();
    let fitted = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let spacing = if (fitted / pitch_um - 1.0).abs() < MAX_SPACING_DEVIATION {
        fitted
    } else {
        pitch_um
    };
    (ms - spacing * mk, spacing)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_graduation_even_when_it_was_not_detected() {
        // Marks at −1010, +990 (the one at −10 missing): the target is the
        // graduation at −10, not the nearest detected mark.
        let g = graduations(&[-1010.0, 990.0], 1000.0).unwrap();
        assert!((g.target_um + 10.0).abs() < 1e-9, "{g:?}");
        assert!((g.spacing_um - 1000.0).abs() < 1e-9);
        assert_eq!(g.numbers, vec![Some(-1), Some(1)]);
        // One mark only, 700 µm away: the graduation at −300.
        let g = graduations(&[700.0], 1000.0).unwrap();
        assert!((g.target_um + 300.0).abs() < 1e-9, "{g:?}");
        assert_eq!(g.numbers, vec![Some(1)]);
        // A speck off the grid is no graduation.
        let g = graduations(&[-1010.0, 400.0, 990.0], 1000.0).unwrap();
        assert_eq!(g.numbers, vec![Some(-1), None, Some(1)]);
        // Spacing measured: 980 µm; the nearest of the three is at −480.
        let g = graduations(&[-480.0, 500.0, 1480.0], 1000.0).unwrap();
        assert!((g.spacing_um - 980.0).abs() < 1e-9, "{g:?}");
        assert!((g.target_um + 480.0).abs() < 1e-9, "{g:?}");
        assert_eq!(g.numbers, vec![Some(0), Some(1), Some(2)]);
        assert!(graduations(&[], 1000.0).is_none());
    }
}
