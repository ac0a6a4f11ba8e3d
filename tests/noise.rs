//! Reported standard deviations against the empirical spread of seeded
//! Monte-Carlo runs of the paper's experiment with Gaussian position noise.

use straightedge::identify::{
    ColumnScaling, IterateOptions, PointProblem, identifiability, iterate,
};
use straightedge::synth::paper;

const SIGMA_M: f64 = 10e-6;
const RUNS: usize = 240;
/// The tolerance on std agreement.
const TOL: f64 = 0.20;

#[test]
fn reported_sigmas_match_the_monte_carlo_spread() {
    let (nominal, set, actual) = paper::setup().unwrap();
    let poses = paper::poses();
    let rule = paper::GAP_RULE;
    let n = set.len();

    // The report, computed once from the design (noise-free rows weighted by
    // 1/σ, so one row has unit standard deviation).
    let clean = paper::measure(&actual, &poses, None).unwrap();
    let design = PointProblem::tool_point(&nominal, &set, &clean, SIGMA_M);
    let report = identifiability(
        &design.factor(&vec![0.0; n]).unwrap(),
        &set.names(),
        &rule,
        &ColumnScaling::None,
        Some(1.0),
    )
    .unwrap();
    assert_eq!(report.rank, 20);

    let options = IterateOptions {
        rank_rule: rule,
        ..IterateOptions::default()
    };
    let estimates: Vec<Vec<f64>> = (0..RUNS as u64)
        .map(|seed| {
            let meas = paper::measure(&actual, &poses, Some((SIGMA_M, 1000 + seed))).unwrap();
            let p = PointProblem::tool_point(&nominal, &set, &meas, SIGMA_M);
            let rep = iterate(&vec![0.0; n], |d| p.factor(d), &options).unwrap();
            assert!(
                rep.termination.converged(),
                "seed {seed}: {:?}",
                rep.termination
            );
            rep.estimate
        })
        .collect();
    let spread = |values: Vec<f64>| {
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt()
    };

    // Every identifiable combination.
    let index = |name: &str| set.names().iter().position(|x| x == name).unwrap();
    let mut worst: f64 = 0.0;
    for c in &report.identifiable {
        let values: Vec<f64> = estimates
            .iter()
            .map(|e| {
                c.terms
                    .iter()
                    .map(|(name, coef)| coef * e[index(name)])
                    .sum()
            })
            .collect();
        let empirical = spread(values);
        let reported = c.std.unwrap();
        let ratio = empirical / reported;
        assert!(
            (ratio - 1.0).abs() <= TOL,
            "{}: empirical {empirical:e}, reported {reported:e}",
            c.text
        );
        worst = worst.max((ratio - 1.0).abs());
    }
    assert_eq!(report.identifiable.len(), 20);
    // And every parameter determined alone (17 of them, §8.1).
    assert_eq!(report.identified_names().len(), 17);
    for p in report.per_parameter.iter().filter(|p| p.identifiable) {
        let empirical = spread(estimates.iter().map(|e| e[index(&p.name)]).collect());
        let ratio = empirical / p.std;
        assert!(
            (ratio - 1.0).abs() <= TOL,
            "{}: empirical {empirical:e}, reported {:e}",
            p.name,
            p.std
        );
        worst = worst.max((ratio - 1.0).abs());
    }
    eprintln!("worst |empirical/reported − 1| = {worst:.3}");
}
