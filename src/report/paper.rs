//! The paper experiment's table for people.

use std::fmt::Write as _;

use crate::synth::paper::{PAPER_CUT, PAPER_FIT_TOLERANCE, PaperExperiment, Run};

fn pct(identified: f64, assigned: f64) -> f64 {
    100.0 * (identified - assigned) / assigned
}

fn iterations(s: &mut String, run: &Run) {
    let _ = writeln!(
        s,
        "   iter   ‖Δx‖ (m)     ‖JΔρ−Δx‖ (m)  ‖Δρ‖         rank  s21/s1"
    );
    for it in &run.report.iterations {
        let s1 = it.singular_values.first().copied().unwrap_or(0.0);
        let s21 = it.singular_values.get(20).copied().unwrap_or(0.0);
        let _ = writeln!(
            s,
            "   {:>4}   {:<11.3e}  {:<12.3e}  {:<11.3e}  {:>4}  {:.2e}",
            it.iteration,
            it.rhs_norm,
            it.fit_residual,
            it.step_norm,
            it.rank,
            if s1 > 0.0 { s21 / s1 } else { 0.0 }
        );
    }
    let _ = writeln!(
        s,
        "   {} after {} iteration(s); final position RMS {:.3e} m",
        run.report.termination.describe(),
        run.report.iterations.len(),
        run.final_rms_m
    );
}

/// The experiment as a human-readable report.
pub fn experiment_text(e: &PaperExperiment) -> String {
    let mut s = String::new();
    let run = &e.paper_run;
    let _ = writeln!(
        s,
        "The paper's simulated calibration experiment (Section 8)"
    );
    let _ = writeln!(
        s,
        "KUKA KR-15/2 (Table 1), 100 poses (Table 2), EE point 0.2 m along z6, {} position rows",
        run.report.rows
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "1. As in the paper: truncated SVD, cut {PAPER_CUT:e}·s_max, stop at ‖JΔρ − Δx‖ ≤ {PAPER_FIT_TOLERANCE:e} m"
    );
    iterations(&mut s, run);
    let final_rank = run.report.last.rank;
    let _ = writeln!(s, "   effective rank {final_rank} of {}", e.names.len());
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "   parameter  assigned       identified      % diff    paper          |ours − paper|"
    );
    for (k, name) in e.names.iter().enumerate() {
        let (a, i, p) = (e.assigned[k], run.identified[k], e.paper_identified[k]);
        let _ = writeln!(
            s,
            "   {name:<9}  {a:>+12.6e}  {i:>+13.6e}  {:>8.2}  {p:>+12.4e}   {:.1e}",
            pct(i, a),
            (i - p).abs()
        );
    }
    let _ = writeln!(
        s,
        "   (rad and m; the paper prints its identified values rounded)"
    );
    let _ = writeln!(s);

    let n = &e.nominal;
    let _ = writeln!(
        s,
        "2. Which parameters are identified? (at the nominal parameters)"
    );
    let _ = writeln!(
        s,
        "   structural rank {} of {}: s20 = {:.3e}, s21 = {:.3e} (s21/s1 = {:.1e})",
        n.rank,
        n.parameters.len(),
        n.singular_values.get(19).copied().unwrap_or(0.0),
        n.singular_values.get(20).copied().unwrap_or(0.0),
        n.singular_values.get(20).copied().unwrap_or(0.0) / n.singular_values[0]
    );
    let _ = writeln!(
        s,
        "   the measurements cannot see these combinations (null space):"
    );
    for c in &n.null_space {
        let _ = writeln!(s, "     {}", c.text);
    }
    let weak: Vec<String> = n
        .per_parameter
        .iter()
        .filter(|p| !p.identifiable)
        .map(|p| format!("{} {:.2}", p.name, p.identifiability))
        .collect();
    let _ = writeln!(
        s,
        "   identified alone: {} of {}; the others, with identifiability (0 = invisible, 1 = determined):",
        n.parameters.len() - weak.len(),
        n.parameters.len()
    );
    let _ = writeln!(s, "     {}", weak.join(", "));
    let _ = writeln!(s);

    let sp = &e.spurious;
    let [s20, s21, s22] = sp.s20_21_22_after_step1;
    let _ = writeln!(s, "3. Where the paper's 21st direction comes from");
    let _ = writeln!(
        s,
        "   after step 1: s20 = {s20:.3e}, s21 = {s21:.3e} (s21/s1 = {:.3e} > cut), s22 = {s22:.3e} (s22/s1 = {:.3e} < cut)",
        s21 / sp.s_max,
        s22 / sp.s_max
    );
    let _ = writeln!(s, "   direction 21: {}", sp.direction_21);
    let _ = writeln!(
        s,
        "   s21 with only the a6 estimate: {:.3e} (s21/s1 = {:.2e}); only the alpha6 estimate: {:.3e} ({:.2e})",
        sp.s21_only_a6,
        sp.s21_only_a6 / sp.s_max,
        sp.s21_only_alpha6,
        sp.s21_only_alpha6 / sp.s_max
    );
    let _ = writeln!(
        s,
        "   s21 with the step-1 estimate but a6 and alpha6 at nominal: {:.3e} ({:.2e}): rank 20 again",
        sp.s21_without_a6_alpha6,
        sp.s21_without_a6_alpha6 / sp.s_max
    );
    let _ = writeln!(
        s,
        "   The estimates of a6 and alpha6 move the EE point off axis 6; that makes a wrist combination"
    );
    let _ = writeln!(
        s,
        "   weakly visible, just above the {PAPER_CUT:e} cut. Its coefficient is fitted to second-order effects,"
    );
    let _ = writeln!(
        s,
        "   which is why the paper's phi5, alpha5, a5 and d5 came out wrong (they differ from the assigned"
    );
    let _ = writeln!(s, "   values by a null-space combination).");
    let _ = writeln!(s);

    let f = &e.forced_rank21_run;
    let _ = writeln!(
        s,
        "4. Rank 21 forced from the first step (dividing by s21 ≈ 0)"
    );
    iterations(&mut s, f);
    let _ = writeln!(s);
    let c = &e.continued_run;
    let _ = writeln!(s, "5. The paper's cut iterated on past its criterion");
    iterations(&mut s, c);
    let _ = writeln!(
        s,
        "   (identified − assigned) on the nominal row space: {:.3e}",
        c.error_row_space_norm
    );
    let _ = writeln!(s);
    let g = &e.gap_run;
    let _ = writeln!(s, "6. Rank by spectral gap ({:?})", g.rank_rule);
    iterations(&mut s, g);
    let _ = writeln!(
        s,
        "   (identified − assigned) on the nominal row space: {:.3e}: the error lies in the null space",
        g.error_row_space_norm
    );
    s
}
