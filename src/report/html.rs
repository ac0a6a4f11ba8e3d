//! The campaign report for people: one self-contained HTML page (inline
//! SVG, no script, no network) with the summary, the singular-value
//! spectrum with its cut, the relative errors per line before and after
//! calibration, the parameters with their σ and identifiability, what the
//! campaign cannot see, and the frames. The plots are drawn by
//! [`super::plots`] and also saved beside the page as `plots/*.svg` and
//! `plots/*.png`, the same drawings, for papers and slides.

use std::fmt::Write as _;
use std::path::Path;

use super::plots::{Curve, FigureSpec, Panel, figure};
use crate::campaign::Campaign;
use crate::identify::{IdentifyError, RankRule};
use crate::io::{WriteError, create_dir, write_atomic};
use crate::pipeline::{RunResult, head_points, residuals_um};
use crate::robot::ParamSet;
use crate::ruler::batch::Outcome;

/// Why the report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The calibrated predictions could not be computed.
    #[error("report: {0}")]
    Identify(#[from] IdentifyError),
    /// A plot could not be drawn.
    #[error("report: plot: {0}")]
    Plot(String),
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

/// A file-name-safe version of a line name.
fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Draws `spec`, writes it as `plots/<stem>.svg` and `.png` under `dir`,
/// and returns the HTML that inlines the SVG and links both files.
fn figure_html(dir: &Path, stem: &str, spec: &FigureSpec) -> Result<String, ReportError> {
    let f = figure(stem, spec).map_err(ReportError::Plot)?;
    let plots = dir.join("plots");
    create_dir(&plots)?;
    write_atomic(&plots.join(format!("{stem}.svg")), f.svg.as_bytes())?;
    write_atomic(&plots.join(format!("{stem}.png")), &f.png)?;
    Ok(format!(
        "<figure>{}<figcaption><a href=\"plots/{s}.png\">PNG</a> · <a href=\"plots/{s}.svg\">SVG</a></figcaption></figure>",
        f.svg,
        s = esc(stem)
    ))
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
         img.thumb{width:120px}figure{margin:.5em 0}figure svg{max-width:100%;height:auto}</style></head><body>",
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
         <tr><th>rank</th><td>{} of {} directions determined (per line free: {})</td></tr>\
         <tr><th>iterations</th><td>{} — {}</td></tr>\
         <tr><th>relative error RMS x / y / z, before</th><td>{:.3} / {:.3} / {:.3} µm</td></tr>\
         <tr><th>relative error RMS x / y / z, after</th><td>{:.3} / {:.3} / {:.3} µm{}</td></tr>\
         <tr><th>magnification</th><td>{}</td></tr></table>",
        s.frames_measured,
        s.frames_failed.len(),
        s.steps_used,
        s.steps_excluded.len(),
        s.rank,
        s.unknowns,
        if s.free_trends {
            "offsets, drift across the ruler and in z"
        } else {
            "offsets"
        },
        s.iterations,
        esc(&s.termination),
        s.rms_before_um[0],
        s.rms_before_um[1],
        s.rms_before_um[2],
        s.rms_after_um[0],
        s.rms_after_um[1],
        s.rms_after_um[2],
        match s.rms_after_frames_um {
            Some(f) => format!(
                " (the steps keep each line's drift; per frame, each line's offsets and drift removed: {:.3} / {:.3} / {:.3} µm)",
                f[0], f[1], f[2]
            ),
            None => String::new(),
        },
        if s.magnification_measured {
            format!(
                "{:.5} {} — measured from the mark spacing of {} frames",
                s.magnification,
                crate::pipeline::magnification_sigma_text(s.magnification_sigma),
                s.magnification_frames
            )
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
    let dir = out.join("report");
    h.push_str("<h2>Singular values</h2><p>Columns scaled by typical errors (1 mrad, 0.1 mm), rows by their σ; directions above the cut are determined.</p>");
    h.push_str(&figure_html(
        &dir,
        "spectrum",
        &FigureSpec::Spectrum {
            singular_values: id.singular_values.clone(),
            cut: cut.map(|(v, l)| (v, l.to_string())),
        },
    )?);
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
        let panels = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(c, axis)| Panel {
                title: format!("{axis}: measured − model"),
                y_label: format!("{axis} error (µm)"),
                curves: vec![
                    Curve {
                        label: "before (nominal)".into(),
                        rgb: (204, 102, 0),
                        points: recs
                            .iter()
                            .filter_map(|r| r.error_um[c].map(|e| (r.step as f64, e)))
                            .collect(),
                    },
                    Curve {
                        label: "after (calibrated)".into(),
                        rgb: (0, 102, 0),
                        points: recs
                            .iter()
                            .zip(&after)
                            .filter_map(|(r, a)| a[c].map(|e| (r.step as f64, e)))
                            .collect(),
                    },
                ],
            })
            .collect();
        h.push_str(&figure_html(
            &dir,
            &format!("line_{}", file_stem(&line.spec.name)),
            &FigureSpec::Panels {
                title: format!("line {}: relative errors per step", line.spec.name),
                x_label: "step".into(),
                panels,
            },
        )?);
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
    create_dir(&dir)?;
    let path = dir.join("index.html");
    write_atomic(&path, h.as_bytes())?;
    Ok(path)
}
