//! The campaign report for people: one self-contained HTML page (inline
//! SVG, no script, no network) with the summary, the singular-value
//! spectrum with its cut, the relative errors per line before and after
//! calibration, the parameters with their σ and identifiability, what the
//! campaign cannot see, and the frames (failed and excluded first, the
//! rest folded, thumbnails loaded lazily). The plots are drawn by
//! [`super::plots`] and also saved beside the page as `plots/*.svg` and
//! `plots/*.png`, the same drawings, for papers and slides.
//!
//! A formatter only: everything it shows comes from the run's
//! [`RunResult`] (the per-step residuals before and after calibration
//! included), so the report computes no kinematics. The run writes it as
//! its last stage ([`crate::pipeline::run`]).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::plots::{Curve, FigureSpec, Panel, figure};
use crate::campaign::Campaign;
use crate::fuse::{Exclusion, StepRecord};
use crate::identify::relative::typical_errors_text;
use crate::identify::{Identifiability, RankRule};
use crate::io::{WriteError, create_dir_all, write_atomic};
use crate::pipeline::cell::DriftEstimate;
use crate::pipeline::gates::Verdict;
use crate::pipeline::trust::Trust;
use crate::pipeline::{IdentifiedParameter, LineErrors, RunResult, RunSummary};
use crate::ruler::batch::Outcome;

/// Why the report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A plot could not be drawn.
    #[error("report: plot: {0}")]
    Plot(String),
    /// The page could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Text with `<`, `>`, `&` and quotes escaped.
pub(crate) fn esc(s: &str) -> String {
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
pub(crate) fn figure_html(
    dir: &Path,
    stem: &str,
    spec: &FigureSpec,
) -> Result<String, ReportError> {
    let f = figure(stem, spec).map_err(ReportError::Plot)?;
    let plots = dir.join("plots");
    create_dir_all(&plots)?;
    write_atomic(&plots.join(format!("{stem}.svg")), f.svg.as_bytes())?;
    write_atomic(&plots.join(format!("{stem}.png")), &f.png)?;
    Ok(format!(
        "<figure>{}<figcaption><a href=\"plots/{s}.png\">PNG</a> · <a href=\"plots/{s}.svg\">SVG</a></figcaption></figure>",
        f.svg,
        s = esc(stem)
    ))
}

/// Where [`write_report`] puts the page: `<out>/report/index.html`.
pub fn index_path(out: &Path) -> PathBuf {
    out.join("report").join("index.html")
}

/// Writes `<out>/report/index.html` for a finished run, with its plots in
/// `<out>/report/plots/`; returns the page's path. `campaign` gives the
/// title (robot and manifest).
pub fn write_report(
    campaign: &Campaign,
    result: &RunResult,
    out: &Path,
) -> Result<PathBuf, ReportError> {
    let dir = out.join("report");
    let id = &result.identified.identifiability;
    let mut h = page_head(campaign);
    h.push_str(&verdict_section(&result.summary));
    h.push_str(&summary_section(&result.summary));
    h.push_str(&configurations_section(&result.summary));
    h.push_str(&spectrum_section(&dir, id)?);
    h.push_str(&lines_section(&dir, &result.line_errors)?);
    h.push_str(&trust_section(&result.summary.trust));
    h.push_str(&parameters_section(&result.identified.parameters));
    h.push_str(&cell_section(&result.identified));
    h.push_str(&blind_spots_section(id, &result.summary.trust));
    h.push_str(&frames_section(result, campaign.camera.size_px));
    h.push_str("</body></html>\n");
    create_dir_all(&dir)?;
    let path = index_path(out);
    write_atomic(&path, h.as_bytes())?;
    Ok(path)
}

/// A page's start: doctype, `title` and the style, up to `<body>`.
pub(crate) fn page_start(title: &str) -> String {
    format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
         <style>body{{font-family:sans-serif;max-width:70em;margin:1em auto;color:#222}}table{{border-collapse:collapse;margin:.5em 0}}\
         td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px}}th{{background:#eee}}.bad{{color:#a00}}.ok{{color:#060}}\
         img.thumb{{width:120px}}.verdict{{border:3px solid;padding:.3em 1em;margin:1em 0}}.verdict.pass{{border-color:#060;background:#efe}}.verdict.fail{{border-color:#a00;background:#fee}}figure{{margin:.5em 0}}figure svg{{max-width:100%;height:auto}}</style></head><body>",
        esc(title)
    )
}

/// The page up to its first section: style and title.
fn page_head(campaign: &Campaign) -> String {
    let mut h = page_start("straightedge calibration report");
    let _ = write!(
        h,
        "<h1>Calibration of {}</h1><p>Campaign <code>{}</code>.</p>",
        esc(&campaign.robot.name),
        esc(&campaign.path.display().to_string())
    );
    h
}

/// The gates' verdict, first on the page: red with every failed gate and
/// what it needed, or green with the figures that passed.
fn verdict_section(s: &RunSummary) -> String {
    let v = &s.verdict;
    let (class, title) = if v.passed {
        (
            "pass",
            format!(
                "PASSED — all {} quality gates; {} written",
                v.gates.len(),
                s.calibrated_file
                    .as_deref()
                    .unwrap_or("no calibrated robot")
            ),
        )
    } else {
        let written = match &s.calibrated_file {
            Some(f) => format!("{f} written only because --force was given: do not use it"),
            None => "no calibrated robot written".into(),
        };
        (
            "fail",
            format!(
                "FAILED — {} of {} quality gates; {written}",
                v.failed().count(),
                v.gates.len()
            ),
        )
    };
    verdict_box(v, class, &title)
}

/// A verdict's box: `class` `pass` or `fail`, the title, and every gate,
/// the failed ones first, with what it found and what it needed.
pub(crate) fn verdict_box(v: &Verdict, class: &str, title: &str) -> String {
    let mut h = format!(
        "<div class=\"verdict {class}\" id=\"verdict\"><h2>{}</h2><table><tr><th>gate</th><th>found</th><th>required</th></tr>",
        esc(title)
    );
    for g in v.failed().chain(v.gates.iter().filter(|g| g.passed)) {
        let _ = write!(
            h,
            "<tr><td class=\"{}\">{} {}</td><td>{}</td><td>{}</td></tr>",
            if g.passed { "ok" } else { "bad" },
            if g.passed { "✓" } else { "✗" },
            esc(&g.name),
            esc(&g.found),
            esc(&g.required)
        );
    }
    h.push_str("</table></div>");
    h
}

/// Which values to trust: determined alone, in combination, not at all.
fn trust_section(t: &Trust) -> String {
    let mut h = format!(
        "<h2>Which parameters to trust</h2><p>A parameter is determined alone when at least {} of its direction lies among the directions the campaign determines (its identifiability); the calibrated robot file holds the minimum-norm solution, and only the determined values and combinations below carry information.</p>\
         <h3>Determined alone ({})</h3><table><tr><th>parameter</th><th>identified error</th><th>σ (1σ)</th></tr>",
        t.threshold,
        t.alone.len()
    );
    for d in &t.alone {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{:+.5} {u}</td><td>{:.5} {u}</td></tr>",
            esc(&d.name),
            d.value,
            d.sigma,
            u = esc(&d.unit)
        );
    }
    let _ = write!(
        h,
        "</table><h3>Determined only in combination ({})</h3><table><tr><th>combination</th><th>value</th><th>σ (1σ)</th></tr>",
        t.combinations.len()
    );
    for d in &t.combinations {
        let _ = write!(
            h,
            "<tr><td><code>{}</code></td><td>{:+.4} {u}</td><td>{:.4} {u}</td></tr>",
            esc(&d.name),
            d.value,
            d.sigma,
            u = esc(&d.unit)
        );
    }
    h.push_str("</table>");
    h
}

/// The summary table.
fn summary_section(s: &RunSummary) -> String {
    let free = match (s.free_trends, &s.trends_free) {
        (true, None) => "offsets, ruler yaw and flat slope".to_string(),
        (true, Some(only)) => format!("offsets, and of the yaws and slopes only {}", esc(only)),
        (false, _) => "offsets (ruler yaw and flat slope fixed, --fixed-trends)".to_string(),
    };
    let frames_after = match s.rms_after_frames_um {
        Some(f) => format!(
            " (the steps keep each line's drift; per frame, each line's offsets and drift removed: {} µm)",
            s.xyz_text(f)
        ),
        None => String::new(),
    };
    let magnification = if s.magnification_measured {
        format!(
            "{} — measured from the mark spacing of {} frames",
            crate::pipeline::magnification_sigma_text(s.magnification, s.magnification_sigma),
            s.magnification_frames
        )
    } else {
        format!("{:.5} — NOT measured, nominal used", s.magnification)
    };
    let graduations = match &s.graduations {
        Some(g) => format!(
            "<tr><th>graduations</th><td>{} uncertified, identified with the robot ({} read by more than one series; {:.2} µm RMS about their best line — the rule's offset and length are not determined)</td></tr>",
            g.marks, g.shared, g.rms_um
        ),
        None => String::new(),
    };
    let (b, a) = (s.rms_before_um, s.rms_after_um);
    format!(
        "<h2>Summary</h2><table>\
         <tr><th>frames measured / failed</th><td>{} / {}</td></tr>\
         <tr><th>steps used</th><td>{} ({} exclusions)</td></tr>\
         <tr><th>rank</th><td>{} of {} directions determined (per line free: {free})</td></tr>\
         <tr><th>iterations</th><td>{} — {}</td></tr>\
         <tr><th>relative error RMS x / y / z, before</th><td>{} µm</td></tr>\
         <tr><th>relative error RMS x / y / z, after</th><td>{} µm{frames_after}</td></tr>\
         <tr><th>magnification</th><td>{magnification}</td></tr>{graduations}</table>",
        s.frames_measured,
        s.frames_failed.len(),
        s.steps_used,
        s.steps_excluded.len(),
        s.rank,
        s.unknowns,
        s.iterations,
        esc(s.termination.describe()),
        s.xyz_text(b),
        s.xyz_text(a),
    )
}

/// Per line, the logged configuration and its least margins, and what a
/// controller would refuse.
fn configurations_section(s: &RunSummary) -> String {
    let mut h = String::from(
        "<h2>Configurations</h2><p>Per line, the logged axis values' configuration (KUKA Status and Turn) and the least margins to the singularities and the axis limits.</p><table><tr><th>line</th><th>configuration and least margins</th><th>warnings</th></tr>",
    );
    for c in &s.log_checks {
        let Some(p) = &c.configuration else {
            continue;
        };
        let warnings: Vec<String> = p
            .problems
            .iter()
            .map(|(step, why)| format!("step {step}: {}", esc(why)))
            .collect();
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
            esc(&c.line),
            esc(&p.summary()),
            if warnings.is_empty() { "ok" } else { "bad" },
            if warnings.is_empty() {
                "none".to_string()
            } else {
                warnings.join("<br>")
            }
        );
    }
    h.push_str("</table>");
    h
}

/// `s` in descending order (the kept directions come first in the
/// identification, weak ones kept on their signal among them).
fn sorted(s: &[f64]) -> Vec<f64> {
    let mut s = s.to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// The singular values with the cut.
fn spectrum_section(dir: &Path, id: &Identifiability) -> Result<String, ReportError> {
    let (cut, weak) = match &id.rank_rule {
        RankRule::Noise { sigma, max_std } => (
            Some((
                sigma / max_std,
                format!("cut: fixed to {max_std} typical error"),
            )),
            String::new(),
        ),
        RankRule::Evidence {
            sigma,
            max_std,
            weak_std,
            min_z,
            max_value,
        } => (
            Some((
                sigma / max_std,
                format!("cut: fixed to {max_std} typical error"),
            )),
            format!(
                " Below it, down to {weak_std} typical error, a direction is kept too where the estimate along it stands {min_z}σ out of its noise and is at most {max_value} typical errors ({} of {} kept so).",
                id.rank
                    .saturating_sub(id.rank_rule.rank(&sorted(&id.singular_values))),
                id.rank
            ),
        ),
        _ => (None, String::new()),
    };
    let mut h = format!(
        "<h2>Singular values</h2><p>Columns scaled by typical errors ({}), rows by their σ; directions above the cut are determined.{}</p>",
        typical_errors_text(),
        esc(&weak)
    );
    h.push_str(&figure_html(
        dir,
        "spectrum",
        &FigureSpec::Spectrum {
            singular_values: sorted(&id.singular_values),
            cut,
        },
    )?);
    Ok(h)
}

/// Per line, the relative errors per step before and after calibration.
fn lines_section(dir: &Path, lines: &[LineErrors]) -> Result<String, ReportError> {
    let mut h = String::from(
        "<h2>Relative errors per line</h2><p>Measured move minus the nominal model's (before) and minus the calibrated model's (after), per step.</p>",
    );
    for line in lines {
        let _ = write!(h, "<h3>line {}</h3>", esc(&line.line));
        // Per component c, the steps' errors before or after calibration.
        let points = |c: usize, after: bool| -> Vec<(f64, f64)> {
            (line.steps.iter())
                .filter_map(|s| {
                    let e = if after { s.after_um[c] } else { s.before_um[c] };
                    e.map(|e| (s.step as f64, e))
                })
                .collect()
        };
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
                        points: points(c, false),
                    },
                    Curve {
                        label: "after (calibrated)".into(),
                        rgb: (0, 102, 0),
                        points: points(c, true),
                    },
                ],
            })
            .collect();
        h.push_str(&figure_html(
            dir,
            &format!("line_{}", file_stem(&line.line)),
            &FigureSpec::Panels {
                title: format!("line {}: relative errors per step", line.line),
                x_label: "step".into(),
                panels,
            },
        )?);
    }
    Ok(h)
}

/// The parameters: nominal value and identified error with σ where
/// determined alone, in mm or mrad (the nominal in mm or degrees).
fn parameters_section(parameters: &[IdentifiedParameter]) -> String {
    let mut h = String::from(
        "<h2>Parameters</h2><table><tr><th>parameter</th><th>nominal</th><th>identified error</th><th>σ (1σ)</th><th>identifiability (determined alone ≥ 0.999)</th></tr>",
    );
    for p in parameters {
        // Files from before the unit was written: the names say it.
        let length = p.unit == "m"
            || p.unit.is_empty()
                && (p.name.starts_with('a') && !p.name.starts_with("alpha")
                    || p.name.starts_with('d'));
        let (unit, per, nominal) = if length {
            ("mm", 1e3, format!("{:.3} mm", p.nominal * 1e3))
        } else if p.unit == "1" {
            ("ppm", 1e6, format!("{:.6}", p.nominal))
        } else {
            ("mrad", 1e3, format!("{:.4}°", p.nominal.to_degrees()))
        };
        let (value, sigma) = if p.identifiable {
            (
                format!("{:+.5} {unit}", p.error * per),
                format!("{:.5} {unit}", p.sigma * per),
            )
        } else {
            (
                "<span class=\"bad\">not identifiable alone</span>".to_string(),
                "—".to_string(),
            )
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{nominal}</td><td>{value}</td><td>{sigma}</td><td>{:.3}</td></tr>",
            esc(&p.name),
            p.identifiability
        );
    }
    h.push_str("</table>");
    h
}

/// Each line's ruler yaw and flat slope, where they were free: alone and
/// relative to its plate's lines along its axis, in µrad.
fn cell_section(identified: &crate::pipeline::Identified) -> String {
    let (cell, cost) = (&identified.cell, &identified.cell_cost);
    let left_out = crate::pipeline::cell::left_out_text(&identified.cell_left_out)
        .map(|w| format!("<p class=\"bad\">{}</p>", esc(&w)))
        .unwrap_or_default();
    if cell.is_empty() {
        return left_out;
    }
    let mut h = String::from(
        "<h2>The cell</h2><p>Each line's ruler yaw (right hand about the plate's normal) and flat slope (rise along the line's axis), µrad ± 1σ; relative: less the mean of its plate's lines along its axis. A σ marked undetermined is mostly what the campaign does not determine, taken at the parameters' typical errors.</p>\
         <table><tr><th>line</th><th>quantity</th><th>value</th><th>relative</th></tr>",
    );
    let cell_of = |e: &DriftEstimate| match e.texts() {
        (value, Some(undetermined)) => {
            format!("{value} <span class=\"bad\">{undetermined}</span>")
        }
        (value, None) => value,
    };
    for d in cell {
        let relative = d.relative.as_ref().map_or("—".to_string(), cell_of);
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{relative}</td></tr>",
            esc(&d.line),
            d.quantity.describe(),
            cell_of(&d.estimate)
        );
    }
    h.push_str("</table>");
    h.push_str(&left_out);
    // What freeing them cost: the summary's sentence, its list as items.
    let text = crate::design::describe::cell_cost_text(cost);
    let mut lines = text.lines();
    let _ = write!(h, "<p>{}</p>", esc(lines.next().unwrap_or_default()));
    let items: Vec<String> = lines
        .map(|l| format!("<li>{}</li>", esc(l.trim())))
        .collect();
    if !items.is_empty() {
        let _ = write!(h, "<ul>{}</ul>", items.concat());
    }
    h
}

/// What the campaign cannot see, and O1–O5.
fn blind_spots_section(id: &Identifiability, t: &Trust) -> String {
    let mut h = String::from("<h2>Not identifiable from this campaign</h2><ul>");
    for u in &t.undetermined {
        let _ = write!(
            h,
            "<li><code>{}</code> — {}</li>",
            esc(&u.combination),
            esc(&u.why)
        );
    }
    let o = &id.observability;
    let _ = write!(
        h,
        "</ul><h2>Observability (unit-norm columns, {} directions)</h2><table><tr><th>O1</th><th>O2</th><th>O3</th><th>O4</th><th>O5</th></tr>\
         <tr><td>{:.3e}</td><td>{:.3e}</td><td>{:.3e}</td><td>{:.3e}</td><td>{:.3e}</td></tr></table>",
        o.directions, o.o1, o.o2, o.o3, o.o4, o.o5
    );
    h
}

/// Why the steps using each frame were not (all) used, by `<line>/<file>`:
/// an exclusion that names a frame (failed, off the plate, the ruler
/// across the line) goes to that frame, any other to both frames of its
/// step.
fn frame_exclusions(steps: &[StepRecord]) -> HashMap<String, Vec<String>> {
    let mut by_frame: HashMap<String, Vec<String>> = HashMap::new();
    for s in steps {
        for e in &s.excluded {
            let named = match e {
                Exclusion::FrameFailed { frame, .. }
                | Exclusion::FrameView { frame, .. }
                | Exclusion::RulerAcrossLine { frame, .. } => Some(frame),
                _ => None,
            };
            for f in s.frames.iter().filter(|f| named.is_none_or(|n| n == *f)) {
                by_frame
                    .entry(format!("{}/{f}", s.line))
                    .or_default()
                    .push(format!("step {}: {e}", s.step));
            }
        }
    }
    by_frame
}

/// Every frame: the failed ones first, then those in an excluded step,
/// each with why; the rest, measured and used, folded. Overlay thumbnails
/// (120 px wide, the camera's aspect) load lazily.
fn frames_section(result: &RunResult, camera_px: [u32; 2]) -> String {
    let excluded = frame_exclusions(&result.steps);
    let height = (120.0 * f64::from(camera_px[1]) / f64::from(camera_px[0].max(1))).round();
    // The page is in <out>/report, the overlays in <out>/overlays.
    let row = |k: usize, status: &str, detail: &str| {
        let thumb = match result.overlays.get(k).and_then(Option::as_ref) {
            Some(rel) => format!(
                "<a href=\"{r}\"><img class=\"thumb\" src=\"{r}\" alt=\"overlay\" loading=\"lazy\" width=\"120\" height=\"{height}\"></a> ",
                r = esc(&format!("../{rel}"))
            ),
            None => String::new(),
        };
        format!(
            "<tr><td>{}</td><td>{status}</td><td>{}</td></tr>",
            esc(&result.frames[k].frame),
            format!("{thumb}{detail}").trim_end()
        )
    };
    let (mut failed, mut flagged, mut good) = (Vec::new(), Vec::new(), Vec::new());
    for (k, f) in result.frames.iter().enumerate() {
        match (&f.outcome, excluded.get(&f.frame)) {
            (Outcome::Failed { error }, _) => failed.push(row(
                k,
                "<span class=\"bad\">failed</span>",
                &esc(&error.to_string()),
            )),
            (Outcome::Ok { .. }, Some(why)) => flagged.push(row(
                k,
                "<span class=\"bad\">excluded</span>",
                &why.iter().map(|w| esc(w)).collect::<Vec<_>>().join("<br>"),
            )),
            (Outcome::Ok { .. }, None) => {
                good.push(row(k, "<span class=\"ok\">ok</span>", ""));
            }
        }
    }
    let head = "<table><tr><th>frame</th><th>status</th><th>overlay / why</th></tr>";
    let mut h = format!(
        "<h2>Frames</h2><p>{} frames: {} failed and {} in a step that was excluded, listed first; {} measured and used.</p>",
        result.frames.len(),
        failed.len(),
        flagged.len(),
        good.len()
    );
    if !failed.is_empty() || !flagged.is_empty() {
        let _ = write!(h, "{head}{}{}</table>", failed.concat(), flagged.concat());
    }
    if !good.is_empty() {
        let _ = write!(
            h,
            "<details><summary>{} frames measured and used</summary>{head}{}</table></details>",
            good.len(),
            good.concat()
        );
    }
    h
}
