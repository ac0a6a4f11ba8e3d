//! The campaign report for people: one self-contained HTML page (inline
//! SVG, no script, no network) with the summary, the singular-value
//! spectrum with its cut, the relative errors per line before and after
//! calibration, the parameters with their σ and identifiability, what the
//! campaign cannot see, and the frames.

use std::fmt::Write as _;
use std::path::Path;

use crate::campaign::Campaign;
use crate::identify::{IdentifyError, RankRule};
use crate::io::{WriteError, write_atomic};
use crate::pipeline::{RunResult, head_points, residuals_um};
use crate::robot::ParamSet;
use crate::ruler::batch::Outcome;

/// Why the report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The calibrated predictions could not be computed.
    #[error("report: {0}")]
    Identify(#[from] IdentifyError),
    /// The page could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Text with `<`, `>`, `&` and quotes escaped.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One plotted series: name, colour, points.
struct Curve<'a> {
    name: &'a str,
    colour: &'a str,
    points: Vec<(f64, f64)>,
}

/// A small SVG plot of `curves`; `log_y` plots log10 of y; `hline` draws a
/// dashed horizontal line (value, label).
fn plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve<'_>],
    log_y: bool,
    hline: Option<(f64, &str)>,
) -> String {
    let (w, h, ml, mr, mt, mb) = (560.0, 220.0, 64.0, 12.0, 24.0, 40.0);
    let ty = |y: f64| if log_y { y.max(1e-300).log10() } else { y };
    let all: Vec<(f64, f64)> = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|&(x, y)| (x, ty(y))))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .chain(
            hline
                .map(|(v, _)| (f64::NAN, ty(v)))
                .into_iter()
                .filter(|p| p.1.is_finite()),
        )
        .collect();
    let xs = all.iter().map(|p| p.0).filter(|x| x.is_finite());
    let (x0, x1) = xs.fold((f64::MAX, f64::MIN), |a, x| (a.0.min(x), a.1.max(x)));
    let (mut y0, mut y1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
        return format!("<p>{}: nothing to plot</p>", esc(title));
    }
    if (y1 - y0).abs() < 1e-12 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let dx = if (x1 - x0).abs() < 1e-12 {
        1.0
    } else {
        x1 - x0
    };
    let px = |x: f64| ml + (x - x0) / dx * (w - ml - mr);
    let py = |y: f64| mt + (y1 - y) / (y1 - y0) * (h - mt - mb);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" role=\"img\"><title>{t}</title>\
         <rect x=\"{ml}\" y=\"{mt}\" width=\"{pw}\" height=\"{ph}\" fill=\"#fff\" stroke=\"#999\"/>\
         <text x=\"{ml}\" y=\"16\" font-size=\"13\" font-family=\"sans-serif\">{t}</text>",
        t = esc(title),
        pw = w - ml - mr,
        ph = h - mt - mb
    );
    // Axis ticks: five on each.
    for i in 0..=4 {
        let f = i as f64 / 4.0;
        let (xv, yv) = (x0 + f * dx, y0 + f * (y1 - y0));
        let ylab = if log_y {
            format!("1e{yv:.1}")
        } else {
            format!("{yv:.3}")
        };
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\" font-family=\"sans-serif\">{xv:.0}</text>\
             <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"end\" font-family=\"sans-serif\">{ylab}</text>",
            px(xv),
            h - mb + 14.0,
            ml - 4.0,
            py(yv) + 3.0
        );
    }
    let _ = write!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"middle\" font-family=\"sans-serif\">{}</text>\
         <text x=\"12\" y=\"{:.1}\" font-size=\"11\" font-family=\"sans-serif\" transform=\"rotate(-90 12 {:.1})\" text-anchor=\"middle\">{}</text>",
        (ml + w - mr) / 2.0,
        h - 6.0,
        esc(x_label),
        (mt + h - mb) / 2.0,
        (mt + h - mb) / 2.0,
        esc(y_label)
    );
    if let Some((v, label)) = hline {
        let y = py(ty(v));
        let _ = write!(
            s,
            "<line x1=\"{ml}\" x2=\"{:.1}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#c00\" stroke-dasharray=\"4 3\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"end\" fill=\"#c00\" font-family=\"sans-serif\">{}</text>",
            w - mr,
            w - mr - 4.0,
            y - 4.0,
            esc(label)
        );
    }
    for (i, c) in curves.iter().enumerate() {
        let pts: Vec<String> = c
            .points
            .iter()
            .filter(|p| p.0.is_finite() && ty(p.1).is_finite())
            .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(ty(y))))
            .collect();
        let _ = write!(
            s,
            "<polyline fill=\"none\" stroke=\"{col}\" stroke-width=\"1.5\" points=\"{}\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"{col}\" font-family=\"sans-serif\">{}</text>",
            pts.join(" "),
            ml + 8.0 + 110.0 * i as f64,
            mt + 12.0,
            esc(c.name),
            col = c.colour
        );
    }
    s.push_str("</svg>");
    s
}

/// Writes `<out>/report/index.html` for a finished run; returns its path.
pub fn write_report(
    campaign: &Campaign,
    result: &RunResult,
    out: &Path,
) -> Result<std::path::PathBuf, ReportError> {
    let s = &result.summary;
    let id = &result.identified.identifiability;
    let mut h = String::from(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>straightedge calibration report</title>\
         <style>body{font-family:sans-serif;max-width:70em;margin:1em auto;color:#222}table{border-collapse:collapse;margin:.5em 0}\
         td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}th{background:#eee}.bad{color:#a00}.ok{color:#060}\
         img.thumb{width:120px}</style></head><body>",
    );
    let _ = write!(
        h,
        "<h1>Calibration of {}</h1><p>Campaign <code>{}</code>.</p>",
        esc(&campaign.robot.name),
        esc(&campaign.path.display().to_string())
    );
    // Summary.
    let _ = write!(
        h,
        "<h2>Summary</h2><table>\
         <tr><th>frames measured / failed</th><td>{} / {}</td></tr>\
         <tr><th>steps used</th><td>{} ({} exclusions)</td></tr>\
         <tr><th>rank</th><td>{} of {} directions determined</td></tr>\
         <tr><th>iterations</th><td>{} — {}</td></tr>\
         <tr><th>relative error RMS x / y / z, before</th><td>{:.3} / {:.3} / {:.3} µm</td></tr>\
         <tr><th>relative error RMS x / y / z, after</th><td>{:.3} / {:.3} / {:.3} µm</td></tr>\
         <tr><th>magnification</th><td>{}</td></tr></table>",
        s.frames_measured,
        s.frames_failed.len(),
        s.steps_used,
        s.steps_excluded.len(),
        s.rank,
        s.unknowns,
        s.iterations,
        esc(&s.termination),
        s.rms_before_um[0],
        s.rms_before_um[1],
        s.rms_before_um[2],
        s.rms_after_um[0],
        s.rms_after_um[1],
        s.rms_after_um[2],
        if s.magnification_measured {
            format!("{:.5} (measured from the mark spacing)", s.magnification)
        } else {
            format!("{:.5} — NOT measured, nominal used", s.magnification)
        }
    );
    // Singular values with the cut.
    let cut = match &id.rank_rule {
        RankRule::Noise { sigma, max_std } => {
            Some((sigma / max_std, "cut: fixed to 0.1 typical error"))
        }
        _ => None,
    };
    let sv = Curve {
        name: "singular values",
        colour: "#036",
        points: id
            .singular_values
            .iter()
            .enumerate()
            .filter(|(_, v)| **v > 0.0)
            .map(|(i, v)| ((i + 1) as f64, *v))
            .collect(),
    };
    h.push_str("<h2>Singular values</h2><p>Columns scaled by typical errors (1 mrad, 0.1 mm), rows by their σ; directions above the cut are determined.</p>");
    h.push_str(&plot(
        "singular values (log scale)",
        "direction",
        "s",
        &[sv],
        true,
        cut,
    ));
    // Per line, before and after.
    let set = ParamSet::geometric(&campaign.robot);
    let points = head_points(campaign);
    h.push_str("<h2>Relative errors per line</h2><p>Measured move minus the nominal model's (before) and minus the calibrated model's (after), per step.</p>");
    for line in &campaign.lines {
        let recs: Vec<_> = result
            .steps
            .iter()
            .filter(|r| r.line == line.spec.name && r.used())
            .collect();
        let owned: Vec<_> = recs.iter().map(|r| (*r).clone()).collect();
        let steps = crate::fuse::relative_steps(&owned);
        let after = residuals_um(&result.calibrated, &set, &points, &steps)?;
        let _ = write!(h, "<h3>line {}</h3>", esc(&line.spec.name));
        for (c, axis) in ["x", "y", "z"].iter().enumerate() {
            let before = Curve {
                name: "before",
                colour: "#c60",
                points: recs
                    .iter()
                    .filter_map(|r| r.error_um[c].map(|e| (r.step as f64, e)))
                    .collect(),
            };
            let aft = Curve {
                name: "after",
                colour: "#060",
                points: recs
                    .iter()
                    .zip(&after)
                    .filter_map(|(r, a)| a[c].map(|e| (r.step as f64, e)))
                    .collect(),
            };
            h.push_str(&plot(
                &format!("{} {axis}", line.spec.name),
                "step",
                &format!("{axis} error (µm)"),
                &[before, aft],
                false,
                None,
            ));
        }
    }
    // Parameters.
    h.push_str("<h2>Parameters</h2><table><tr><th>parameter</th><th>nominal</th><th>identified error</th><th>σ</th><th>identifiability</th></tr>");
    for p in &result.identified.parameters {
        let unit =
            if p.name.starts_with('a') && !p.name.starts_with("alpha") || p.name.starts_with('d') {
                ("mm", 1e3)
            } else {
                ("mrad", 1e3)
            };
        let value = if p.identifiable {
            format!(
                "{:+.5} ± {:.5} {}",
                p.error * unit.1,
                p.sigma * unit.1,
                unit.0
            )
        } else {
            "<span class=\"bad\">not identifiable alone</span>".to_string()
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{:.6}</td><td>{value}</td><td>{}</td><td>{:.3}</td></tr>",
            esc(&p.name),
            p.nominal,
            if p.identifiable {
                format!("{:.5} {}", p.sigma * unit.1, unit.0)
            } else {
                "—".into()
            },
            p.identifiability
        );
    }
    h.push_str("</table>");
    // What it cannot see.
    h.push_str("<h2>Not identifiable from this campaign</h2><ul>");
    for c in &id.null_space {
        let _ = write!(h, "<li><code>{}</code></li>", esc(&c.text));
    }
    let o = &id.observability;
    let _ = write!(
        h,
        "</ul><h2>Observability (unit-norm columns, {} directions)</h2><table><tr><th>O1</th><th>O2</th><th>O3</th><th>O4</th><th>O5</th></tr>\
         <tr><td>{:.3e}</td><td>{:.3e}</td><td>{:.3e}</td><td>{:.3e}</td><td>{:.3e}</td></tr></table>",
        o.directions, o.o1, o.o2, o.o3, o.o4, o.o5
    );
    // Frames.
    h.push_str(
        "<h2>Frames</h2><table><tr><th>frame</th><th>status</th><th>overlay / error</th></tr>",
    );
    for f in &result.frames {
        // `line/frame_0001.png` → `line/frame_0001.overlay.png`.
        let rel_overlay = match f.frame.rsplit_once('.') {
            Some((stem, _)) => format!("{stem}.overlay.png"),
            None => format!("{}.overlay.png", f.frame),
        };
        let overlay = out.join("overlays").join(&rel_overlay);
        let (status, detail) = match &f.outcome {
            Outcome::Ok { .. } => ("<span class=\"ok\">ok</span>", String::new()),
            Outcome::Failed { error } => {
                ("<span class=\"bad\">failed</span>", esc(&error.to_string()))
            }
        };
        let thumb = if overlay.is_file() {
            let rel = format!("../overlays/{rel_overlay}");
            format!(
                "<a href=\"{r}\"><img class=\"thumb\" src=\"{r}\" alt=\"overlay\"></a> ",
                r = esc(&rel)
            )
        } else {
            String::new()
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{status}</td><td>{thumb}{detail}</td></tr>",
            esc(&f.frame)
        );
    }
    h.push_str("</table></body></html>\n");
    let dir = out.join("report");
    std::fs::create_dir_all(&dir).map_err(|source| WriteError {
        path: dir.clone(),
        source,
    })?;
    let path = dir.join("index.html");
    write_atomic(&path, h.as_bytes())?;
    Ok(path)
}
