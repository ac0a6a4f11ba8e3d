//! The report's plots, drawn once with plotters and written twice: as SVG
//! (inlined in the HTML page and saved for papers) and as PNG (for
//! slides). The PNG's text uses the bundled DejaVu Sans (fonts/), so the
//! default build needs no system fonts.

use plotters::coord::Shift;
use plotters::prelude::*;

/// The bundled font (DejaVu Sans; licence in fonts/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Registers the bundled font once for the bitmap backend.
fn font_ready() -> Result<(), String> {
    static READY: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    READY
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the bundled font cannot be read".to_string())
        })
        .clone()
}

/// One curve: label, colour (RGB) and points (x, y).
#[derive(Clone, Debug)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub rgb: (u8, u8, u8),
    /// Points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a figure on linear axes.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// y-axis label (with its unit).
    pub y_label: String,
    /// The curves.
    pub curves: Vec<Curve>,
}

/// What a figure shows.
#[derive(Clone, Debug)]
pub enum FigureSpec {
    /// Singular values on a log scale, with the cut (a horizontal line).
    Spectrum {
        /// Singular values, descending (zeros are not drawn).
        singular_values: Vec<f64>,
        /// The cut and its label.
        cut: Option<(f64, String)>,
    },
    /// Panels stacked vertically on a shared x axis.
    Panels {
        /// Figure title.
        title: String,
        /// x-axis label.
        x_label: String,
        /// The panels, top to bottom.
        panels: Vec<Panel>,
    },
}

/// A drawn figure: its file stem and both renderings.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File name without extension, e.g. `spectrum`.
    pub stem: String,
    /// SVG text.
    pub svg: String,
    /// PNG bytes.
    pub png: Vec<u8>,
}

/// Size of a figure (px).
fn size(spec: &FigureSpec) -> (u32, u32) {
    match spec {
        FigureSpec::Spectrum { .. } => (640, 280),
        FigureSpec::Panels { panels, .. } => (640, 40 + 200 * panels.len().max(1) as u32),
    }
}

/// Draws `spec` as SVG and PNG.
pub fn figure(stem: &str, spec: &FigureSpec) -> Result<Figure, String> {
    font_ready()?;
    let (w, h) = size(spec);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw(&root, spec)?;
        root.present().map_err(|e| e.to_string())?;
    }
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root, spec)?;
        root.present().map_err(|e| e.to_string())?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb).ok_or("plot buffer of the wrong size")?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(Figure {
        stem: stem.to_string(),
        svg,
        png,
    })
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, spec: &FigureSpec) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    match spec {
        FigureSpec::Spectrum {
            singular_values,
            cut,
        } => spectrum(root, singular_values, cut.as_ref()),
        FigureSpec::Panels {
            title,
            x_label,
            panels,
        } => {
            let body = root
                .titled(title, ("sans-serif", 18))
                .map_err(|e| e.to_string())?;
            let areas = body.split_evenly((panels.len().max(1), 1));
            for (area, p) in areas.iter().zip(panels) {
                panel(area, p, x_label)?;
            }
            Ok(())
        }
    }
}

/// Finite range of `v` padded so that a constant still has height.
fn range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::MAX, f64::MIN), |a, x| (a.0.min(x), a.1.max(x)));
    if lo > hi {
        return None;
    }
    let pad = if hi - lo > 1e-12 {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1.0) * 0.5
    };
    Some((lo - pad, hi + pad))
}

fn colour(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn spectrum<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    sv: &[f64],
    cut: Option<&(f64, String)>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pts: Vec<(f64, f64)> = sv
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite() && **v > 0.0)
        .map(|(i, v)| ((i + 1) as f64, *v))
        .collect();
    let values = pts.iter().map(|p| p.1).chain(cut.map(|c| c.0));
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(v), a.1.max(v)));
    if pts.is_empty() || lo > hi {
        return Ok(());
    }
    let n = sv.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "singular values (typical-error columns, rows in σ)",
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.5..n + 0.5, (lo / 2.0..hi * 2.0).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("direction")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_desc("singular value")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(|e| e.to_string())?;
    let blue = RGBColor(0, 51, 102);
    chart
        .draw_series(LineSeries::new(pts.clone(), blue.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label("singular values")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], blue));
    chart
        .draw_series(pts.iter().map(|p| Circle::new(*p, 3, blue.filled())))
        .map_err(|e| e.to_string())?;
    if let Some((c, label)) = cut {
        let red = RGBColor(204, 0, 0);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.5, *c), (n + 0.5, *c)],
                6,
                4,
                red.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], red));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    x_label: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let xs = p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0));
    let ys = p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.1));
    let (Some((x0, x1)), Some((y0, y1))) = (range(xs), range(ys)) else {
        return area
            .draw(&Text::new(
                format!("{}: nothing measured", p.title),
                (60, 40),
                ("sans-serif", 14),
            ))
            .map_err(|e| e.to_string());
    };
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(&p.y_label)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(|e| e.to_string())?;
    for c in &p.curves {
        let col = colour(c.rgb);
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .copied()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(pts, col.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(c.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text elements' contents of an SVG, trimmed.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    fn spec() -> FigureSpec {
        FigureSpec::Panels {
            title: "line y1".into(),
            x_label: "step".into(),
            panels: vec![Panel {
                title: "x".into(),
                y_label: "x error (µm)".into(),
                curves: vec![Curve {
                    label: "before".into(),
                    rgb: (204, 102, 0),
                    points: (0..10).map(|k| (k as f64, (k as f64).sin())).collect(),
                }],
            }],
        }
    }

    #[test]
    fn both_renderings_carry_the_content() {
        let f = figure("y1", &spec()).unwrap();
        assert!(f.svg.starts_with("<svg"));
        let t = texts(&f.svg);
        for want in ["line y1", "x error (µm)", "before", "step"] {
            assert!(t.iter().any(|s| s == want), "{want} in {t:?}");
        }
        let img = image::load_from_memory(&f.png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (640, 240));
        // Text and the curve's colour are drawn: dark pixels (the font) and
        // orange ones (the curve) on the white page.
        let dark = img.pixels().filter(|p| p.0.iter().all(|&c| c < 80)).count();
        let orange = img
            .pixels()
            .filter(|p| p.0[0] > 180 && (80..130).contains(&p.0[1]) && p.0[2] < 40)
            .count();
        assert!(dark > 500, "{dark} dark pixels");
        assert!(orange > 100, "{orange} orange pixels");
    }

    #[test]
    fn the_spectrum_is_on_a_log_scale_with_its_cut() {
        let f = figure(
            "spectrum",
            &FigureSpec::Spectrum {
                singular_values: vec![1e4, 3e2, 10.0, 1e-3, 0.0],
                cut: Some((10.0, "cut".into())),
            },
        )
        .unwrap();
        // Decade labels of the log axis, and the cut's legend entry.
        let labels = texts(&f.svg);
        for decade in ["1e4", "1e2", "1e0", "1e-2"] {
            assert!(labels.iter().any(|t| t == decade), "{decade} in {labels:?}");
        }
        let texts = texts(&f.svg);
        assert!(texts.iter().any(|t| t == "cut"), "{texts:?}");
    }
}
