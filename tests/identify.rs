//! The truncated-SVD solver and the identifiability report against
//! independent computations (nalgebra's SVD of the full matrix, the normal
//! equations formed in the test, known geometry).

use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use straightedge::identify::{
    ColumnScaling, Identifiability, IterateOptions, Observability, PointProblem, RankRule,
    TriangularFactor, identifiability, iterate, solve,
};
use straightedge::robot::{Component, ParamSet, preset};
use straightedge::synth::paper;

fn factor_of(j: &DMatrix<f64>, b: &DVector<f64>) -> TriangularFactor {
    let (m, n) = j.shape();
    let mut f = TriangularFactor::new(n);
    // Fold in blocks of 37 rows to exercise block boundaries.
    let mut start = 0;
    while start < m {
        let k = 37.min(m - start);
        let mut blk = Vec::with_capacity(k * (n + 1));
        for c in 0..n {
            blk.extend((start..start + k).map(|i| j[(i, c)]));
        }
        blk.extend((start..start + k).map(|i| b[i]));
        f.fold_columns(&mut blk, k).unwrap();
        start += k;
    }
    f
}

/// The report with the default rank rule and no scaling.
fn default_report(
    j: &DMatrix<f64>,
    b: &DVector<f64>,
    names: &[String],
    sigma: Option<f64>,
) -> Identifiability {
    identifiability(
        &factor_of(j, b),
        names,
        &RankRule::default(),
        &ColumnScaling::None,
        sigma,
    )
    .unwrap()
}

fn random_system(seed: u64, m: usize, n: usize) -> (DMatrix<f64>, DVector<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let j = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
    let b = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
    (j, b)
}

#[test]
fn truncated_solution_equals_the_pseudo_inverse_of_the_full_matrix() {
    let (mut j, b) = random_system(1, 400, 9);
    // Two exact dependencies: col 7 = col 2 − col 5, col 8 = 3·col 0.
    for i in 0..400 {
        j[(i, 7)] = j[(i, 2)] - j[(i, 5)];
        j[(i, 8)] = 3.0 * j[(i, 0)];
    }
    let sol = solve(
        &factor_of(&j, &b),
        &RankRule::Relative(1e-10),
        &ColumnScaling::None,
    )
    .unwrap();
    assert_eq!(sol.rank, 7);
    // Independent: nalgebra's SVD of the 400×9 matrix, small values dropped.
    let svd = j.clone().svd(true, true);
    let x = svd.solve(&b, 1e-8).unwrap();
    let diff = (DVector::from_vec(sol.delta.clone()) - &x).norm();
    assert!(diff < 1e-10 * x.norm(), "difference {diff:e}");
    let res = (&j * DVector::from_vec(sol.delta.clone()) - &b).norm();
    assert!(
        (sol.fit_residual - res).abs() < 1e-10,
        "{} vs {res}",
        sol.fit_residual
    );
    assert!((sol.rhs_norm - b.norm()).abs() < 1e-10);
    let mut s_ref: Vec<f64> = svd.singular_values.iter().copied().collect();
    s_ref.sort_by(|a, b| b.total_cmp(a));
    for (a, r) in sol.singular_values.iter().zip(&s_ref) {
        assert!((a - r).abs() < 1e-12 * s_ref[0]);
    }
}

#[test]
fn column_scaling_changes_nothing_for_a_full_rank_system() {
    let (mut j, b) = random_system(2, 300, 6);
    for i in 0..300 {
        j[(i, 3)] *= 1e-4; // badly scaled column
    }
    let f = factor_of(&j, &b);
    let plain = solve(&f, &RankRule::Relative(1e-12), &ColumnScaling::None).unwrap();
    let unit = solve(&f, &RankRule::Relative(1e-12), &ColumnScaling::UnitNorm).unwrap();
    let given = solve(
        &f,
        &RankRule::Relative(1e-12),
        &ColumnScaling::Given(vec![2.0, 1.0, 0.5, 1e4, 1.0, 3.0]),
    )
    .unwrap();
    // Independent: the normal equations, fine at this condition number.
    let x = (j.transpose() * &j)
        .lu()
        .solve(&(j.transpose() * &b))
        .unwrap();
    for s in [&plain, &unit, &given] {
        let d = (DVector::from_vec(s.delta.clone()) - &x).norm();
        assert!(d < 1e-8 * x.norm(), "{d:e}");
    }
    // But scaling does change the spectrum and hence what a relative cut
    // keeps: with a 1e-3 cut the raw system loses the small column.
    let raw = solve(&f, &RankRule::Relative(1e-3), &ColumnScaling::None).unwrap();
    let scaled = solve(&f, &RankRule::Relative(1e-3), &ColumnScaling::UnitNorm).unwrap();
    assert_eq!(raw.rank, 5);
    assert_eq!(scaled.rank, 6);
}

#[test]
fn standard_deviations_are_sigma_v_s_inverse() {
    let (j, b) = random_system(3, 200, 5);
    let names: Vec<String> = (1..=5).map(|i| format!("p{i}")).collect();
    let rep = default_report(&j, &b, &names, Some(0.3));
    assert_eq!(rep.rank, 5);
    assert!(rep.null_space.is_empty());
    // Independent: σ²·(JᵀJ)⁻¹.
    let cov = (j.transpose() * &j).try_inverse().unwrap() * 0.09;
    for (k, p) in rep.per_parameter.iter().enumerate() {
        let want = cov[(k, k)].sqrt();
        assert!(
            (p.std - want).abs() < 1e-10 * want,
            "{}: {} vs {want}",
            p.name,
            p.std
        );
        assert!((p.identifiability - 1.0).abs() < 1e-12);
    }
    // With σ estimated from the residual: ‖r‖/√(m − n).
    let rep = default_report(&j, &b, &names, None);
    let x = j.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    let sigma = (&j * x - &b).norm() / (195f64).sqrt();
    assert!(rep.sigma_estimated && (rep.sigma_row - sigma).abs() < 1e-12);
}

#[test]
fn dependent_columns_are_named() {
    let (mut j, b) = random_system(4, 100, 4);
    for i in 0..100 {
        j[(i, 2)] = j[(i, 1)]; // p2 and p3 act identically
    }
    let names: Vec<String> = ["p1", "p2", "p3", "p4"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let rep = default_report(&j, &b, &names, Some(1.0));
    assert_eq!(rep.rank, 3);
    assert_eq!(rep.null_space.len(), 1);
    assert_eq!(rep.null_space[0].text, "0.71·p2 − 0.71·p3");
    let names_ok: Vec<&str> = rep.identified_names();
    assert_eq!(names_ok, vec!["p1", "p4"]);
    for p in &rep.per_parameter[1..3] {
        assert!(
            (p.identifiability - 0.5).abs() < 1e-12,
            "{}",
            p.identifiability
        );
    }
}

#[test]
fn observability_indices_by_hand() {
    let s = [4.0, 2.0, 1.0];
    let o = Observability::from_singular_values(&s, 3, 16);
    assert!((o.o1 - 2.0 / 4.0).abs() < 1e-15); // (4·2·1)^(1/3) = 2, /√16
    assert!((o.o2 - 0.25).abs() < 1e-15);
    assert!((o.o3 - 1.0).abs() < 1e-15);
    assert!((o.o4 - 0.25).abs() < 1e-15);
    assert!((o.o5 - 1.0 / 1.75).abs() < 1e-15);
}

#[test]
fn a_degenerate_setup_is_reported_as_degenerate() {
    // One configuration measured 50 times: three independent rows only.
    let nominal = preset::kr15_2_table1();
    let set = ParamSet::geometric(&nominal);
    let (_, _, actual) = paper::setup().unwrap();
    let q = vec![0.1, -1.2, 0.3, 0.2, 0.4, 0.5];
    let meas = paper::measure(&actual, &vec![q; 50], None).unwrap();
    let prob = PointProblem::tool_point(&nominal, &set, &meas, 1e-5);
    let f = prob.factor(&[0.0; 24]).unwrap();
    let rep = identifiability(
        &f,
        &set.names(),
        &RankRule::default(),
        &ColumnScaling::None,
        Some(1.0),
    )
    .unwrap();
    assert_eq!(rep.rank, 3);
    assert_eq!(rep.null_space.len(), 21);
    assert!(rep.identified_names().is_empty());
    assert!(rep.observability_all.o3 < 1e-6 * rep.observability.o3);
    // And the iteration still runs and says what it did.
    let report = iterate(&[0.0; 24], |d| prob.factor(d), &IterateOptions::default()).unwrap();
    assert!(report.iterations.iter().all(|it| it.rank == 3));
}

#[test]
fn npa_dh_for_joint_2_removes_the_d2_d3_dependency() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/kr15-2-npa.toml");
    let nominal = straightedge::robot::file::load_robot(&path).unwrap();
    let set = ParamSet::geometric(&nominal);
    assert!(set.names().contains(&"beta2".to_string()) && !set.names().contains(&"d2".to_string()));
    let meas = paper::measure(&nominal, &paper::poses(), None).unwrap();
    let prob = PointProblem::tool_point(&nominal, &set, &meas, 1.0);
    let rep = identifiability(
        &prob.factor(&vec![0.0; set.len()]).unwrap(),
        &set.names(),
        &RankRule::default(),
        &ColumnScaling::None,
        Some(1.0),
    )
    .unwrap();
    // d3 is now determined alone, and beta2 with it: rank 21 of 24.
    assert_eq!(rep.rank, 21);
    assert_eq!(rep.null_space.len(), 3);
    let ok = rep.identified_names();
    assert_eq!(ok.len(), 19);
    assert!(ok.contains(&"d3") && ok.contains(&"beta2"), "{ok:?}");
    assert!(rep.null_space.iter().all(|c| !c.text.contains("d3")));
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let nominal = preset::kr15_2_table1();
    let set = ParamSet::geometric(&nominal);
    let mut meas = paper::measure(&nominal, &paper::poses()[..3], None).unwrap();
    meas[1].measured_m[0] = f64::NAN;
    let mut prob = PointProblem::tool_point(&nominal, &set, &meas, 1.0);
    let err = prob.factor(&[0.0; 24]).unwrap_err().to_string();
    assert!(err.contains("measurement 1"), "{err}");
    prob.sigma_m = 0.0;
    assert!(prob.factor(&[0.0; 24]).is_err());
    prob.sigma_m = 1.0;
    prob.rows = vec![Component::Rx];
    assert!(prob.factor(&[0.0; 24]).is_err());
    let f = TriangularFactor::new(3);
    assert!(solve(&f, &RankRule::default(), &ColumnScaling::Given(vec![1.0])).is_err());
    // Rank rules with meaningless parameters are errors; no rule divides
    // by a zero singular value.
    let (j, b) = random_system(6, 2, 4);
    let f = factor_of(&j, &b);
    for bad in [
        RankRule::Relative(f64::NAN),
        RankRule::Absolute(-1.0),
        RankRule::Noise {
            sigma: 1.0,
            max_std: 0.0,
        },
    ] {
        assert!(solve(&f, &bad, &ColumnScaling::None).is_err(), "{bad:?}");
    }
    // Two rows, four unknowns: Fixed(4) cannot use the exact zeros.
    let sol = solve(&f, &RankRule::Fixed(4), &ColumnScaling::None).unwrap();
    assert!(sol.rank < 4, "rank {}", sol.rank);
    assert!(sol.delta.iter().all(|x| x.is_finite()));
    let names: Vec<String> = (1..=4).map(|i| format!("p{i}")).collect();
    assert!(
        identifiability(
            &f,
            &names,
            &RankRule::default(),
            &ColumnScaling::None,
            Some(-1.0)
        )
        .is_err()
    );
}

#[test]
fn unit_norm_scaling_does_not_lift_a_column_of_round_off() {
    // At the KR-15/2's nominal parameters ∂p/∂φ6 is zero up to rounding.
    let nominal = preset::kr15_2_table1();
    let set = ParamSet::geometric(&nominal);
    let meas = paper::measure(&nominal, &paper::poses(), None).unwrap();
    let prob = PointProblem::tool_point(&nominal, &set, &meas, 1.0);
    let f = prob.factor(&[0.0; 24]).unwrap();
    let raw = solve(&f, &RankRule::Relative(1e-6), &ColumnScaling::None).unwrap();
    let unit = solve(&f, &RankRule::Relative(1e-6), &ColumnScaling::UnitNorm).unwrap();
    assert_eq!(raw.rank, 20);
    assert_eq!(unit.rank, 20);
    let rep = identifiability(
        &f,
        &set.names(),
        &RankRule::default(),
        &ColumnScaling::None,
        Some(1.0),
    )
    .unwrap();
    assert_eq!(rep.observability.directions, 20);
}

#[test]
fn per_measurement_sigmas_weight_the_rows() {
    // Against weighted least squares on the stacked Jacobian, built and
    // solved here with nalgebra.
    let nominal = preset::kr15_2_table1();
    let set = ParamSet::parse(&nominal, "phi1,phi2,phi3,a2,a3,d1,d4").unwrap();
    let (_, _, actual) = paper::setup().unwrap();
    let poses = paper::poses();
    let mut meas = paper::measure(&actual, &poses, None).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for m in &mut meas {
        m.sigma_m = Some([
            rng.random_range(1e-6..1e-4),
            rng.random_range(1e-6..1e-4),
            rng.random_range(1e-6..1e-4),
        ]);
        for x in &mut m.measured_m {
            *x += rng.random_range(-1e-5..1e-5);
        }
    }
    let prob = PointProblem::tool_point(&nominal, &set, &meas, 1.0);
    let sol = solve(
        &prob.factor(&[0.0; 7]).unwrap(),
        &RankRule::Relative(1e-12),
        &ColumnScaling::None,
    )
    .unwrap();
    let mut j = DMatrix::zeros(3 * poses.len(), 7);
    let mut b = DVector::zeros(3 * poses.len());
    for (i, m) in meas.iter().enumerate() {
        let ji = straightedge::robot::position_jacobian(&nominal, &m.q_rad, &set).unwrap();
        let p = nominal.tool_point(&m.q_rad).unwrap();
        let s = m.sigma_m.unwrap();
        for r in 0..3 {
            for c in 0..7 {
                j[(3 * i + r, c)] = ji[(r, c)] / s[r];
            }
            b[3 * i + r] = (m.measured_m[r] - p[r]) / s[r];
        }
    }
    let x = j.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    let d = (DVector::from_vec(sol.delta.clone()) - &x).norm();
    assert!(d < 1e-9 * x.norm(), "{d:e}");
    assert!((sol.fit_residual - (&j * &x - &b).norm()).abs() < 1e-9 * sol.rhs_norm);
    let (nominal2, set2) = (prob.nominal, prob.set);
    let mut meas = meas.clone();
    meas[3].sigma_m = Some([1e-6, -1.0, 1e-6]);
    let prob = PointProblem::tool_point(nominal2, set2, &meas, 1.0);
    let err = prob.factor(&[0.0; 7]).unwrap_err().to_string();
    assert!(err.contains("measurement 3"), "{err}");
}

#[test]
fn the_evidence_rule_fits_a_weak_direction_that_carries_a_signal() {
    // Three unknowns, rows of unit σ: column 0 strong (σ of its coefficient
    // 0.05), columns 1 and 2 weak (σ 0.4 and 0.5: distinct, so the SVD's
    // basis is not left to round-off), all three orthogonal. The data
    // carry 10σ along column 1 and nothing along column 2, plus seeded
    // unit noise.
    let m = 100;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let j = DMatrix::from_fn(m, 3, |i, c| match c {
        0 => 2.0,
        1 => 0.25 * if i % 2 == 0 { 1.0 } else { -1.0 },
        _ => 0.2 * if (i / 2) % 2 == 0 { 1.0 } else { -1.0 },
    });
    let truth = DVector::from_vec(vec![1.0, 4.0, 0.0]);
    let noise = DVector::from_fn(m, |_, _| {
        // A unit normal from two uniforms (Box–Muller).
        let (u, v): (f64, f64) = (rng.random(), rng.random());
        (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    });
    let b = &j * &truth + noise;
    let f = factor_of(&j, &b);
    let (noise_rule, evidence) = (
        RankRule::Noise {
            sigma: 1.0,
            max_std: 0.1,
        },
        RankRule::Evidence {
            sigma: 1.0,
            max_std: 0.1,
            weak_std: 1.0,
            min_z: 3.0,
            max_value: 10.0,
        },
    );
    // The noise rule leaves the signal in the residuals.
    let cut = solve(&f, &noise_rule, &ColumnScaling::None).unwrap();
    assert_eq!(cut.rank, 1);
    // The evidence rule keeps column 1 (its estimate ~10σ), not column 2
    // (no signal), and its step is the least-squares fit on those two
    // columns, solved here with nalgebra's SVD.
    let kept = solve(&f, &evidence, &ColumnScaling::None).unwrap();
    assert_eq!(kept.rank, 2);
    let two = j.columns(0, 2).into_owned();
    let direct = two.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    for (k, want) in direct.iter().enumerate() {
        assert!(
            (kept.delta[k] - want).abs() < 1e-12,
            "{:?} vs {direct}",
            kept.delta
        );
    }
    assert!(kept.delta[2].abs() < 1e-12);
    assert!((kept.delta[1] - 4.0).abs() < 3.0 * 0.4, "{:?}", kept.delta);
    // Linearised again at that estimate, the step has nothing left along
    // column 1, but the estimate does: it stays kept (no flip-flop
    // between iterations).
    let at = kept.delta.clone();
    let rest = &b - &j * DVector::from_vec(at.clone());
    let f_at = factor_of(&j, &rest);
    let again =
        straightedge::identify::solve_at(&f_at, &evidence, &ColumnScaling::None, &at).unwrap();
    assert_eq!(again.rank, 2);
    assert!(
        again.delta.iter().all(|d| d.abs() < 1e-12),
        "{:?}",
        again.delta
    );
    assert_eq!(
        solve(&f_at, &evidence, &ColumnScaling::None).unwrap().rank,
        1
    );
    // The same with the columns scaled as `run` scales them (parameter =
    // scale × unknown): the estimate's signal is judged in the scaled
    // unknowns, at / scale, with the rule's σ bounds in those units.
    let scaled_rule = RankRule::Evidence {
        sigma: 1.0,
        max_std: 0.1 / 1e-4,
        weak_std: 1.0 / 1e-4,
        min_z: 3.0,
        max_value: 10.0 / 1e-4,
    };
    let given = ColumnScaling::Given(vec![1e-3, 1e-4, 1e-4]);
    let solve_scaled = |at: &[f64]| {
        straightedge::identify::solve_at(&f_at, &scaled_rule, &given, at)
            .unwrap()
            .rank
    };
    assert_eq!(solve_scaled(&at), 2, "at / scale along column 1: 10σ");
    assert_eq!(
        solve_scaled(&[at[0], 0.0, 0.0]),
        1,
        "nothing along column 1 in the estimate or the step"
    );
    // A direction weaker than weak_std is never kept: 8 along it is 4σ and
    // within max_value, so only weak_std refuses it.
    let faint = DMatrix::from_fn(m, 2, |i, c| {
        if c == 0 {
            2.0
        } else {
            0.05 * if i % 2 == 0 { 1.0 } else { -1.0 }
        }
    });
    let bf = &faint * DVector::from_vec(vec![1.0, 8.0]);
    let sf = solve(&factor_of(&faint, &bf), &evidence, &ColumnScaling::None).unwrap();
    assert_eq!(sf.rank, 1, "σ 2 > weak_std 1");
    // A signal beyond max_value is a model error, not a weak direction's.
    let bw = &j * DVector::from_vec(vec![1.0, 40.0, 0.0]);
    let wild = solve(&factor_of(&j, &bw), &evidence, &ColumnScaling::None).unwrap();
    assert_eq!(wild.rank, 1, "40 > max_value 10");
}
