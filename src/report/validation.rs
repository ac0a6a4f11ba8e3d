//! `report/validation.html`: a validation's verdict, its ISO 9283 figures
//! per line for the nominal and the calibrated model, and a plot of every
//! step's errors against both.

use std::fmt::Write as _;
use std::path::Path;

use super::html::{ReportError, esc, figure_html, page_start, verdict_box};
use super::plots::{Curve, FigureSpec, Panel};
use crate::campaign::Campaign;
use crate::io::{create_dir_all, write_atomic};
use crate::pipeline::validate::{DistanceFigures, Validation};

/// Writes `<out>/report/validation.html` with its plot in
/// `<out>/report/plots/`.
pub fn write_validation_report(
    campaign: &Campaign,
    v: &Validation,
    out: &Path,
) -> Result<(), ReportError> {
    let dir = out.join("report");
    create_dir_all(&dir)?;
    let mut h = page_start("straightedge validation report");
    let _ = write!(
        h,
        "<h1>Validation of a calibration of {}</h1><p>Campaign <code>{}</code>: {} steps of {} lines, each predicted by the nominal and the calibrated model.</p>",
        esc(&campaign.robot.name),
        esc(&v.manifest),
        v.steps,
        v.lines.len()
    );
    let (class, title) = if v.verdict.passed {
        (
            "pass",
            format!("CONFIRMED — all {} gates", v.verdict.gates.len()),
        )
    } else {
        (
            "fail",
            format!(
                "NOT CONFIRMED — {} of {} gates failed",
                v.verdict.failed().count(),
                v.verdict.gates.len()
            ),
        )
    };
    h.push_str(&verdict_box(&v.verdict, class, &title));
    h.push_str(&figures_table(v));
    h.push_str(&figure_html(&dir, "validation", &errors_figure(v))?);
    h.push_str("</body></html>\n");
    write_atomic(&dir.join("validation.html"), h.as_bytes())?;
    Ok(())
}

fn cells(f: &DistanceFigures) -> String {
    format!(
        "<td>{:+.3} / {:+.3} / {:+.3}</td><td>{:.3}</td><td>{:+.3}</td><td>{:.3} / {:.3} / {:.3}</td><td>{:.3}</td>",
        f.ad_um[0],
        f.ad_um[1],
        f.ad_um[2],
        f.ad_norm_um(),
        f.ad_um[3],
        f.rd_um[0],
        f.rd_um[1],
        f.rd_um[2],
        f.rd_norm_um()
    )
}

/// Per line and model: AD x / y / z, its norm, AD of |D|, RD x / y / z and
/// its norm (µm).
fn figures_table(v: &Validation) -> String {
    let mut h = String::from(
        "<h2>ISO 9283 distance accuracy and repeatability (µm)</h2><p>Per line, its steps taken as the repeated cycles of one commanded distance: AD = mean of attained − commanded, RD = 3·s.</p>\
         <table><tr><th>line</th><th>steps</th><th>model</th><th>AD x / y / z</th><th>‖AD‖</th><th>AD |D|</th><th>RD x / y / z</th><th>‖RD‖</th></tr>",
    );
    for l in &v.lines {
        for (name, f) in [("nominal", &l.nominal), ("calibrated", &l.calibrated)] {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{name}</td>{}</tr>",
                esc(&l.line),
                l.steps,
                cells(f)
            );
        }
    }
    let (a, r) = (v.distance_accuracy_um, v.distance_repeatability_um);
    let _ = write!(
        h,
        "</table><p>Over all steps: AD {:.3} → {:.3} µm, RD {:.3} → {:.3} µm (nominal → calibrated); the steps' noise x / y / z {:.3} / {:.3} / {:.3} µm.</p>",
        a.nominal,
        a.calibrated,
        r.nominal,
        r.calibrated,
        v.noise_um[0],
        v.noise_um[1],
        v.noise_um[2]
    );
    if let Some(f) = &v.frames {
        let t = |a: [f64; 3]| format!("{:.3} / {:.3} / {:.3}", a[0], a[1], a[2]);
        let _ = write!(
            h,
            "<p>Each line's ruler yaw and flat slope are free: the steps keep the line's own yaw and slope, which no robot model carries. The frames, each line's offsets, yaw and slope removed, RMS x / y / z: nominal {} µm, calibrated {} µm, against the frames' noise {} µm (the errors-after gate judges these).</p>",
            t(f.nominal_um),
            t(f.calibrated_um),
            t(f.noise_um)
        );
    }
    h
}

/// Every validated step's errors, x, y, z and |D|, against both models.
fn errors_figure(v: &Validation) -> FigureSpec {
    let panel = |k: usize, title: &str| Panel {
        title: title.into(),
        y_label: "µm".into(),
        curves: vec![
            Curve {
                label: "nominal".into(),
                rgb: (200, 60, 40),
                points: v
                    .per_step
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (i as f64, s.nominal_um[k]))
                    .collect(),
            },
            Curve {
                label: "calibrated".into(),
                rgb: (30, 90, 200),
                points: v
                    .per_step
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (i as f64, s.calibrated_um[k]))
                    .collect(),
            },
        ],
    };
    FigureSpec::Panels {
        title: "measured − predicted per step, lines in order".into(),
        x_label: "step (all lines)".into(),
        panels: vec![
            panel(0, "x"),
            panel(1, "y"),
            panel(2, "z"),
            panel(3, "distance |D|"),
        ],
    }
}
