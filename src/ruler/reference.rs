//! The usual way, for comparison (cargo feature `opencv`): OpenCV's Canny
//! edge pixels, split into the ruler edge and the centre mark's two sides
//! with this crate's coarse detection, each fitted with `cv::fitLine`
//! (least squares, in µm); the mark's centre meets the edge midway between
//! its sides' intersections with the edge line.
//!
//! It shares the coarse stage with [`super::measure`], so the comparison is
//! of the sub-pixel stage alone.

use image::GrayImage;
use opencv::core::{Mat, MatTraitConstManual, Point2f, Vec4f, Vector};
use opencv::imgproc;

use super::line::cross_point;
use super::{FrameError, coarse};
use crate::optics::{Camera, RulerSpec};

fn cv(e: opencv::Error) -> FrameError {
    FrameError::NoEdge(format!("OpenCV: {e}"))
}

/// Fits a line to points (µm) with `cv::fitLine` (DIST_L2): point and unit
/// direction.
fn fit(points: &[[f64; 2]]) -> Result<([f64; 2], [f64; 2]), FrameError> {
    if points.len() < 5 {
        return Err(FrameError::NoEdge(format!(
            "only {} Canny points",
            points.len()
        )));
    }
    let v: Vector<Point2f> = points
        .iter()
        .map(|p| Point2f::new(p[0] as f32, p[1] as f32))
        .collect();
    let mut line = Vec4f::default();
    imgproc::fit_line(&v, &mut line, imgproc::DIST_L2, 0.0, 0.01, 0.01).map_err(cv)?;
    Ok((
        [line[2] as f64, line[3] as f64],
        [line[0] as f64, line[1] as f64],
    ))
}

/// The centre-mark ∩ edge intersection (px) by Canny + fitLine.
pub fn measure_reference(
    img: &GrayImage,
    camera: &Camera,
    ruler: &RulerSpec,
) -> Result<[f64; 2], FrameError> {
    // The coarse stage is this crate's, on its own frame type.
    let frame = super::Frame::from_gray8(img);
    let lv = coarse::levels(&frame);
    let contrast = lv.bright_dn - lv.dark_dn;
    let super::search::Found {
        edge: ce, marks, ..
    } = super::search::find(&frame, camera, ruler, &lv).map_err(|e| match e {
        super::search::Missing::Edge(why) => FrameError::NoEdge(why),
        super::search::Missing::Marks(_, why) => FrameError::NoMarks(why),
    })?;
    let [pw, ph] = camera.pixel_um();
    let [fw, fh] = camera.field_um();
    let n = ce.normal;
    let t = [n[1], -n[0]];
    let base = [ce.offset_um * n[0], ce.offset_um * n[1]];
    let centre = marks
        .iter()
        .map(|m| {
            let f = [base[0] + m.s_um * t[0], base[1] + m.s_um * t[1]];
            (
                m.s_um,
                (f[0] - fw / 2.0).powi(2) + (f[1] - fh / 2.0).powi(2),
            )
        })
        .fold(None, |a: Option<(f64, f64)>, b| match a {
            Some(x) if x.1 <= b.1 => Some(x),
            _ => Some(b),
        })
        .map(|x| x.0)
        .ok_or_else(|| {
            FrameError::NoMarks("no dark bars of the mark width along the edge".into())
        })?;

    let (w, h) = (img.width() as i32, img.height() as i32);
    let src = Mat::new_rows_cols_with_data::<u8>(h, w, img.as_raw()).map_err(cv)?;
    let mut edges = Mat::default();
    // Thresholds on the L2 Sobel magnitude (8× the slope of a 3×3 ramp):
    // a blurred step of contrast A peaks near 2.5·A.
    imgproc::canny(&src, &mut edges, 0.5 * contrast, 1.0 * contrast, 3, true).map_err(cv)?;
    let bytes = edges.data_bytes().map_err(cv)?;

    let half_w = 0.5 * ruler.mark_width_mm * 1000.0;
    let band = 3.0 * pw.max(ph);
    let depth_max = ruler.mark_length_mm * 1000.0 - 40.0;
    let (mut edge_pts, mut left, mut right) = (Vec::new(), Vec::new(), Vec::new());
    for (k, &b) in bytes.iter().enumerate() {
        if b == 0 {
            continue;
        }
        // OpenCV's pixel (x, y) is our (x + 0.5, y + 0.5).
        let (x, y) = ((k as i32 % w) as f64 + 0.5, (k as i32 / w) as f64 + 0.5);
        let p = [x * pw, y * ph];
        let depth = n[0] * p[0] + n[1] * p[1] - ce.offset_um;
        let s = t[0] * p[0] + t[1] * p[1];
        let near_mark = marks.iter().any(|m| (s - m.s_um).abs() < half_w + 25.0);
        if depth.abs() < band && !near_mark {
            edge_pts.push(p);
        } else if depth > 40.0 && depth < depth_max {
            if (s - (centre - half_w)).abs() < band {
                left.push(p);
            } else if (s - (centre + half_w)).abs() < band {
                right.push(p);
            }
        }
    }
    let (pe, de) = fit(&edge_pts)?;
    let (pl, dl) = fit(&left).map_err(|e| FrameError::NoMarks(e.to_string()))?;
    let (pr, dr) = fit(&right).map_err(|e| FrameError::NoMarks(e.to_string()))?;
    let a = cross_point(pe, de, pl, dl)
        .ok_or_else(|| FrameError::NoMarks("mark side parallel to the edge".into()))?;
    let b = cross_point(pe, de, pr, dr)
        .ok_or_else(|| FrameError::NoMarks("mark side parallel to the edge".into()))?;
    Ok(camera.to_px(0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])))
}
