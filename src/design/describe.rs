//! `observe`'s report and its refusals, for people.

use super::judge::{MAX_TILT_DEG, ObserveReport, POSES_PER_EDGE, RANDOM_EDGES, RANDOM_PAIRS, Rows};
use super::plan::Plan;
use crate::design::catalogue::LineError;
use crate::identify::relative::{STRUCTURAL_CUT, noise_rule_text};

/// Every line that cannot be executed, one per line of text.
pub fn refusal_text(plan: &Plan, refused: &[(String, LineError)]) -> String {
    refused
        .iter()
        .map(|(line, e)| {
            format!(
                "design {}: line `{line}` cannot be executed by the {}: {e}",
                plan.design.name, plan.robot.name
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The report for people.
pub fn report_text(r: &ObserveReport) -> String {
    let mut t = format!(
        "design {}: {} steps, {} rows ({}{})\n\
         rank at the measurement noise: {} of {} (graduations ±{:.1} µm 1σ; a direction counts when {}); exact arithmetic (cut {STRUCTURAL_CUT:e}): {}\n\
         what this head can reach, {RANDOM_EDGES} random edges with {POSES_PER_EDGE} random poses along each (any place, height, yaw, wrist; moves measured along one edge): {} at the noise ({} exact) on level edges, {} ({} exact) with edges also on fixtures inclined up to ±{MAX_TILT_DEG}°\n\
         what relative moves of the two head points would reach if any two poses could be compared ({RANDOM_PAIRS} random pose pairs of any orientation): {}\n",
        r.design,
        r.steps,
        r.rows,
        // A held robot's run takes the camera's rows alone.
        if r.robot_held {
            "x, y of the camera point; no heights, the robot held"
        } else {
            r.measured.describe()
        },
        match (r.free_trends, &r.trends_free) {
            (true, None) => "; each line's ruler yaw and flat slope free".to_string(),
            (true, Some(only)) => format!("; of the yaws and slopes only {only} free"),
            (false, _) => "; ruler yaw and flat slope fixed (--fixed-trends)".to_string(),
        },
        r.rank,
        r.unknowns,
        r.graduation_sigma_um,
        noise_rule_text(),
        r.structural_rank,
        r.level_rank[0],
        r.level_rank[1],
        r.reachable_rank[0],
        r.reachable_rank[1],
        if r.robot_held {
            "not judged: the robot's parameters, which they are about, are held".to_string()
        } else {
            format!(
                "{} at the noise ({} exact)",
                r.max_rank, r.structural_max_rank
            )
        },
    );
    t.push_str(&format!(
        "no edge shows ({}): {}\n",
        r.reachable_null_space.len(),
        r.reachable_null_space.join("; ")
    ));
    let hidden = |n: &str| r.reachable_null_space.iter().any(|c| c == n);
    if r.measured == Rows::All && r.camera_on_axis && hidden("d6") && hidden("phi6") {
        t.push_str(
            "  why d6 and φ6: along one edge every pose looks square at the plate, so all share the tool axis (up to a turn about it); \
             d6 shifts the head along that axis, which moves nothing the camera sees (its optical axis) and adds one constant to every laser reading, like the plate's own height; \
             φ6 turns the head about it, which moves neither the camera point on the axis nor the heights. \
             Random pairs of any orientation compare different tool axes, which this head never does; even then d6 could not be told from the head's own distance along the axis (the camera's focus, the lasers' zero), which the tool takes as known\n",
        );
    }
    t.push_str(&format!(
        "determined alone: {}\n",
        if r.identified.is_empty() {
            "none".to_string()
        } else {
            r.identified.join(", ")
        }
    ));
    t.push_str(&format!(
        "not identifiable at the noise ({} combinations):\n",
        r.null_space.len()
    ));
    for c in &r.null_space {
        t.push_str(&format!("  {c}\n"));
    }
    if r.free_trends {
        t.push_str(&cell_cost_text(&r.cell_cost));
    }
    if !r.lines.is_empty() {
        t.push_str("lines (configuration; least margins to the singularities and limits):\n");
        for l in &r.lines {
            t.push_str(&format!("  {}: {}\n", l.name, l.check.summary()));
            for (step, why) in &l.check.problems {
                t.push_str(&format!("    warning: step {step}: {why}\n"));
            }
        }
    }
    t
}

/// What freeing each line's ruler yaw and flat slope costs, in words:
/// `cost` the directions lost (`observe`'s and `run`'s).
pub fn cell_cost_text(cost: &[String]) -> String {
    if cost.is_empty() {
        return "freeing each line's ruler yaw and flat slope costs no direction the lines determine with them fixed\n".into();
    }
    let mut t = format!(
        "freeing each line's ruler yaw and flat slope costs {} direction{} the lines determine with them fixed (confounded with the yaws and slopes; --fixed-trends would take the plate as aligned and level):\n",
        cost.len(),
        if cost.len() == 1 { "" } else { "s" }
    );
    for c in cost {
        t.push_str(&format!("  {c}\n"));
    }
    t
}
