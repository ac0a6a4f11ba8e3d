//! The cell a run reports against the one synthesised.

/// Each line's reported ruler yaw and flat slope against the ones laid
/// (truth.json), within 3σ, and so their difference from the mean of
/// its plate's lines along its axis (laid means computed here from the
/// manifest's lines), which must be the better determined.
pub fn check_cell(
    cell: &[straightedge::pipeline::cell::LineDrift],
    (truth, lines): (
        &straightedge::synth::campaign::CampaignTruth,
        &[straightedge::campaign::LineData],
    ),
) {
    use straightedge::pipeline::cell::CellQuantity;
    for quantity in [CellQuantity::RulerYaw, CellQuantity::FlatSlope] {
        let laid = |line: &str| {
            let t = truth.lines.iter().find(|t| t.line == line).unwrap();
            match quantity {
                CellQuantity::RulerYaw => t.ruler_yaw_urad,
                CellQuantity::FlatSlope => t.flat_slope_urad,
            }
        };
        let spec = |line: &str| &lines.iter().find(|l| l.spec.name == line).unwrap().spec;
        let kind: Vec<_> = cell.iter().filter(|d| d.quantity == quantity).collect();
        assert_eq!(kind.len(), truth.lines.len(), "{quantity:?}: one per line");
        for d in &kind {
            let own = spec(&d.line);
            let same: Vec<f64> = (kind.iter())
                .filter(|k| {
                    let s = spec(&k.line);
                    s.axis == own.axis && (s.tilt_deg - own.tilt_deg).abs() < 1e-9
                })
                .map(|k| laid(&k.line))
                .collect();
            let mean = same.iter().sum::<f64>() / same.len() as f64;
            let (e, laid) = (&d.estimate, laid(&d.line));
            eprintln!(
                "{} {quantity:?} (laid {laid:.1}): {e:?}, relative {:?} (laid {:.2})",
                d.line,
                d.relative,
                laid - mean
            );
            assert!(
                (e.value_urad - laid).abs() <= 3.0 * e.sigma_urad,
                "{}",
                d.line
            );
            assert_eq!(d.relative.is_some(), same.len() > 1, "{}", d.line);
            if let Some(r) = &d.relative {
                let off = r.value_urad - (laid - mean);
                assert!(off.abs() <= 3.0 * r.sigma_urad, "{}: {off}", d.line);
                assert!(r.sigma_urad < e.sigma_urad, "{}", d.line);
            }
        }
    }
}
