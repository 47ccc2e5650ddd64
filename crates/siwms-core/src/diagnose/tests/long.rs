//! The long end-to-end diagnoses: each generates a small case and diagnoses it whole
//! (calibration, screening, hypothesis tests, bootstrap), one to fourteen minutes each in the
//! test profile on two cores. They are `#[ignore]`d so that the README's test command stays
//! under its 30-minute budget, and run by `bash scripts/test-long.sh` (which `.ci/run` calls
//! after the test command): `cargo test --workspace -- --ignored diagnose::tests::long::`.
//! Their assertions are unchanged; the test command keeps the whole pipeline end to end
//! through its `diagnose` and `benchmark diagnosis --smoke` runs of the release binary.

use super::*;

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn null_case_recovers_parameters_and_flags_nothing() {
    let t0 = std::time::Instant::now();
    let (case, truth) = case_from(&small_case_toml(""));
    eprintln!("generate {:?}", t0.elapsed());
    assert_eq!(case.runs.len(), 3, "{:?}", case.issues);
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    eprintln!("diagnose {:?}", t0.elapsed());
    print_report(&d.report);
    eprintln!("truth {truth:?}");
    eprintln!(
        "cost {} -> {} evals {} infl {}",
        d.report.calibration.cost_before,
        d.report.calibration.cost_after,
        d.report.calibration.n_evals,
        d.report.calibration.inflation
    );
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    assert!(d.report.localisation.is_empty());
    // Calibration: each parameter within 2 % of the reality (the reported 1σ is the noise
    // part only and is smaller than the structural bias N_tr = 40 vs 20: see docs).
    for p in &d.report.calibration.params {
        let key = if p.key == "friction.c1_scale" {
            "mu_scale"
        } else {
            p.key.as_str()
        };
        let t = truth
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| *v)
            .unwrap();
        let rel = (p.estimate / t - 1.0).abs();
        eprintln!(
            "{}: error {:+.3} %, {:.1} σ",
            p.key,
            100.0 * (p.estimate / t - 1.0),
            (p.estimate - t).abs() / p.sigma
        );
        assert!(rel < 0.02, "{} estimate {} truth {t}", p.key, p.estimate);
    }
    // The report keeps to the contract.
    assert_eq!(d.report.format, "siwms-diagnosis/1");
    // Part 2: nothing accepted (candidates may have been tested and rejected).
    assert!(d.report.effects.is_empty(), "{:?}", d.report.effects);
    assert!(d
        .report
        .candidates
        .iter()
        .all(|c| c.accepted == Some(false)));
    assert_eq!(d.report.gap_before, d.report.gap_after);
}

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn a_null_case_whose_brake_command_is_logged_held_names_no_lag() {
    // A campaign may log T_brake_cmd as the command held over each sample interval; the
    // linear replay of it then leads the applied torque by half a sample. That is the
    // logging's convention, not a caliper lag: a fitted lag shorter than
    // hypothesis::MIN_LAG_SAMPLES is not named (seed-2068 nulls rewritten so fitted 0.53-1.05
    // of a sample, this case 0.88). With that bar at a quarter sample this case is given a
    // brake lag.
    let (case, _) = with_run_csvs(&small_case_toml(""), |text| {
        hold_column(text, "T_brake_cmd")
    });
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    assert!(d.report.effects.is_empty(), "{:?}", d.report.effects);
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    for c in d.report.candidates.iter().filter(|c| c.id == "brake_lag") {
        eprintln!(
            "brake_lag {:?} {:?}",
            c.params,
            c.evidence.get("delay_over_sample")
        );
        assert_eq!(c.accepted, Some(false), "{c:?}");
    }
}

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn injected_accel_lowpass_is_localised_in_the_accelerations_at_high_bands() {
    let (case, _) = case_from(&small_case_toml(
        "accel_lowpass = { fc_hz = 25.0, zeta = 0.7 }",
    ));
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    assert_eq!(d.report.status, "effect");
    assert_eq!(
        d.report.effects[0].id, "accel_lowpass",
        "{:?}",
        d.report.candidates
    );
    assert!(
        d.report.effects[0].heldout_shrink > 0.3,
        "{:?}",
        d.report.effects
    );
    assert!(
        d.report.gap_after.per_channel["az_body"].nrmse
            < 0.8 * d.report.gap_before.per_channel["az_body"].nrmse
    );
    let top = top_significant(&d.report);
    assert!(
        ["az_body", "ax_body"].contains(&top.channel.as_str()),
        "{top:?}"
    );
    assert!(top.band_hz[0] >= 3.0, "{top:?}");
    // Not absorbed: the vertical channels are never reset (null: az_body NRMSE ≈ 0.03).
    assert!(d.report.gap_before.per_channel["az_body"].nrmse > 0.2);
}

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn injected_brake_lag_is_localised_in_the_wheel_and_longitudinal_channels_while_braking() {
    let (case, _) = case_from(&small_case_toml(
        "brake_lag = { tau_s = 0.02, dead_time_s = 0.008 }",
    ));
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    assert_eq!(d.report.status, "effect");
    let e = &d.report.effects[0];
    assert_eq!(e.id, "brake_lag", "{:?}", d.report.candidates);
    assert!(e.heldout_shrink > 0.7, "{e:?}");
    // The library's first-order lag + dead time against the truth's (τs + 1)² + dead time:
    // the total delay τ + d of the fit is close to the truth's 2τ + d = 48 ms.
    let total = e.params["tau_s"] + e.params["dead_time_s"];
    assert!((total - 0.048).abs() < 0.015, "{total}");
    let top = top_significant(&d.report);
    assert!(
        ["omega_wheel", "ax_body", "v_vehicle"].contains(&top.channel.as_str()),
        "{top:?}"
    );
    assert!(
        ["brake_onset", "abs_high_speed", "abs_low_speed"].contains(&top.phase.as_str()),
        "{top:?}"
    );
    // Per run: the lag shows in both braking runs and the constant-speed run has no braking
    // phase, so it carries nothing of this cell.
    assert!(!top.by_run.contains_key("c30_C"), "{:?}", top.by_run);
    for id in ["b30_B", "b40_B_wet"] {
        assert!(top.by_run[id] > 16.0, "{id}: {:?}", top.by_run);
    }
}

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn out_of_library_progressive_spring_is_unexplained_not_a_library_effect() {
    // A cubic hardening of the suspension spring (not in the library): the gap is significant,
    // no library effect may be accepted, and the report says where the gap lies.
    let (case, _) = case_from(&small_case_toml(
        "progressive_spring = { k3_n_per_m3 = 2e8 }",
    ));
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    assert_eq!(d.report.status, "unexplained", "{:?}", d.report.effects);
    assert!(d.report.effects.is_empty());
    assert!(!d.report.localisation.is_empty());
    assert!(d
        .report
        .candidates
        .iter()
        .all(|c| c.accepted == Some(false)));
    // The fallback looked at every equation it has data for.
    assert!(!d.report.fallback.is_empty());
}

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn a_heavier_rotor_is_a_nominal_parameter_not_an_effect() {
    // m_mr and m_ms are parameters the calibration keeps at their nominal values. Without the
    // nominal challengers a first-order accelerometer low-pass at ≈ 220 Hz passed every test
    // on this case (held-out 0.23 on its own channels az_body, ax_body). The m_mr challenger
    // explains the gap better (0.46), so no effect may be named, and the report says why.
    let (case, _) = case_from(HEAVIER_ROTOR_NULL);
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    for c in &d.report.candidates {
        eprintln!("{} {:?} {:?}", c.id, c.evidence, c.confounded_with);
    }
    assert!(d.report.effects.is_empty(), "{:?}", d.report.effects);
    assert_ne!(d.report.status, "effect");
    let withdrawn: Vec<&EffectEntry> = d
        .report
        .candidates
        .iter()
        .filter(|c| {
            c.confounded_with
                .iter()
                .any(|t| t.contains("vehicle.m_mr") && t.contains("explains as much: not named"))
        })
        .collect();
    assert!(!withdrawn.is_empty(), "{:?}", d.report.candidates);
    for c in withdrawn {
        assert!(
            c.evidence["challenger_shrink_robust"] > c.evidence["heldout_shrink_robust"] - 0.02,
            "{:?}",
            c.evidence
        );
    }
}

#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn a_uemf_on_the_one_motor_on_run_is_named_with_its_stiffness() {
    // Before the stroke-resolved form and the grid's block cross-validation this case was
    // `unexplained`: the torque-proportional stiffness removed 1 % of the residual, and the
    // only motor-on run, left out whole, said nothing about k_u.
    let (case, _) = case_from(UEMF_CASE);
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    assert_eq!(d.report.status, "effect");
    let e = &d.report.effects[0];
    assert_eq!(e.id, "uemf", "{:?}", d.report.effects);
    // The truth's mean small-eccentricity stiffness is scale·δ/l_g² per N·m of torque
    // (Eq. 8 averaged over the stroke sequence): 1.065 × 31 250.
    let k_true = 1.065 * 0.02 / (0.8e-3f64 * 0.8e-3);
    let k = e.params["k_u"];
    assert!((k / k_true - 1.0).abs() < 0.3, "k_u {k} against {k_true}");
    assert!(e.heldout_shrink >= 0.15, "{:?}", e.evidence);
    assert_eq!(e.evidence["folds_active"], 2.0);
    // The same case without the UEMF names nothing.
    let null = UEMF_CASE.replace("uemf = { scale = 1.065181639550003 }", "");
    let (case0, _) = case_from(&null);
    let d0 = diagnose(&case0, &DiagnoseOptions::default()).unwrap();
    assert!(d0.report.effects.is_empty(), "{:?}", d0.report.effects);
}

/// A mildly asymmetric damper whose valve is digressive (the truth's ratio 1.2, force slope
/// halved beyond 0.25 m/s), on rough roads where the strut passes the knee: the knee-less
/// screening alone scored it 0.006 on seed-2056 c007 (45× the noise in the wheel hop), below
/// three other effects, and the case was `unexplained`; screened in the digressive shape too
/// ([`crate::diagnose::effects::EffectId::screen_shape_points`]) it is named with its ratio
/// and a digressive slope. c007's design and seeds (two repeats of a 54 km/h class-C stop, a
/// class-B cruise, roads measured in time), without its motor-on wet stop: without the shape
/// points this case screens the damper at 0.011 and names another effect; with them, 0.50.
#[test]
#[ignore = "long end-to-end diagnosis: bash scripts/test-long.sh"]
fn a_mildly_asymmetric_digressive_damper_is_named_in_its_own_shape() {
    let toml = campaign_toml(
        137860781,
        [1.0358, 0.9548, 0.9264, 0.9913],
        [0.00661, 0.0370, 0.0286, 0.0168, 10.36, 6.53e-5, 0.0584],
        "damper_asymmetry = { ratio = 1.1969567080481787 }",
        &[
            (
                "r0_b54_C_dry",
                "abs_braking",
                54.0,
                "dry_asphalt",
                "C",
                1647490342,
                0,
            ),
            (
                "r1_b54_C_dry",
                "abs_braking",
                54.0,
                "dry_asphalt",
                "C",
                1647490342,
                1,
            ),
            (
                "r2_c48_B",
                "constant_speed",
                48.4,
                "dry_asphalt",
                "B",
                765578097,
                0,
            ),
        ],
        Some("road_z"),
    );
    let (case, _) = case_from(&toml);
    let d = diagnose(&case, &DiagnoseOptions::default()).unwrap();
    print_report(&d.report);
    eprintln!("screening {:?}", d.report.screening);
    assert_eq!(d.report.status, "effect", "{:?}", d.report.localisation);
    let e = &d.report.effects[0];
    assert_eq!(e.id, "damper_asymmetry", "{:?}", d.report.effects);
    let (ratio, slope) = (e.params["ratio"], e.params["slope_beyond_knee"]);
    assert!((1.05..1.4).contains(&ratio), "ratio {ratio}");
    assert!(slope < 0.8, "slope beyond the knee {slope}");
    assert!(e.heldout_shrink >= 0.5, "{:?}", e.evidence);
}
