//! Tests of `siwms-cli benchmark diagnosis`: the design is a deterministic function of the
//! seed (and of nothing else: not the thread count), the answer key is sealed before the
//! diagnoses and checked after them, and the scoring functions on hand-made reports.

#[allow(dead_code)]
#[path = "../src/benchmark/design.rs"]
mod design;
#[allow(dead_code)]
#[path = "../src/benchmark/score.rs"]
mod score;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use design::{design, kind_counts, smoke_design, CaseKind, CONFUSABLE_PAIRS};
use score::{outcome_from_report, score, top1, top3, Outcome, Truth};
use serde_json::json;
use siwms_core::diagnose::truth::GenConfig;

// ---------------------------------------------------------------- design

#[test]
fn design_is_deterministic_for_a_seed_and_changes_with_it() {
    let a = design(40, 7);
    let b = design(40, 7);
    assert_eq!(a, b);
    let gen_a: Vec<String> = a.iter().map(|d| d.gen_toml(true)).collect();
    let gen_b: Vec<String> = b.iter().map(|d| d.gen_toml(true)).collect();
    assert_eq!(gen_a, gen_b);
    assert_ne!(a, design(40, 8));
}

#[test]
fn design_does_not_depend_on_the_thread_count() {
    let in_pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| design(30, 5))
    };
    assert_eq!(in_pool(1), in_pool(2));
    assert_eq!(in_pool(1), design(30, 5));
}

#[test]
fn design_has_the_requested_mix_and_a_varied_campaign() {
    for n in [1, 3, 7, 20, 61] {
        let c = kind_counts(n);
        assert_eq!(c.iter().sum::<usize>(), n, "{n}: {c:?}");
    }
    assert_eq!(kind_counts(20), [3, 11, 3, 3]);
    let d = design(60, 3);
    let count = |k: CaseKind| d.iter().filter(|c| c.kind == k).count();
    assert_eq!(
        [
            count(CaseKind::Null),
            count(CaseKind::Single),
            count(CaseKind::Pair),
            count(CaseKind::OutOfLibrary)
        ],
        kind_counts(60)
    );
    // Every confusable pair appears.
    for (a, b) in CONFUSABLE_PAIRS {
        assert!(
            d.iter()
                .any(|c| c.effect_ids() == vec![a.to_string(), b.to_string()]),
            "{a}+{b}"
        );
    }
    // Every library effect appears as a single effect.
    for id in design::library_ids() {
        assert!(
            d.iter()
                .any(|c| c.kind == CaseKind::Single && c.effect_ids() == vec![id.to_string()]),
            "{id}"
        );
    }
    let mut ids: Vec<&str> = d.iter().map(|c| c.id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 60);
    for c in &d {
        assert!((4..=6).contains(&c.runs.len()), "{}", c.id);
        assert!(c.runs.iter().any(|r| r.manoeuvre == "constant_speed"));
        assert!(c.runs.iter().any(|r| r.noise_seed == 1), "a repeat");
        for r in c.runs.iter().filter(|r| r.manoeuvre == "abs_braking") {
            assert!((40.0..=60.0).contains(&r.v0_kmh));
            assert!(["B", "C"].contains(&r.road_class.as_str()));
        }
        if c.effect_ids().iter().any(|e| e == "uemf") {
            assert!(
                c.runs.iter().any(|r| r.motor_on),
                "{}: uemf without motor",
                c.id
            );
        }
        for (k, f) in &c.perturb {
            let b = if k == "mu_scale" { 0.05 } else { 0.08 };
            assert!((f - 1.0).abs() <= b, "{k} = {f}");
        }
        for f in c.noise_scale.values() {
            assert!((0.5..=2.0).contains(f));
        }
        assert_eq!(c.truth_dt, 1e-5);
        // The effect-free twin is a valid generator config (what every case needs).
        GenConfig::from_toml_str(&c.gen_toml(false))
            .unwrap_or_else(|e| panic!("{}: {e}\n{}", c.id, c.gen_toml(false)));
        // Nothing in the name or the run ids names the truth.
        let neutral: Vec<String> = c.runs.iter().map(|r| r.id.clone()).collect();
        for e in design::EFFECTS {
            assert!(neutral.iter().all(|r| !r.contains(e.id)));
        }
        assert!(c
            .gen_toml(true)
            .contains(&format!("name = \"benchmark case {}\"", c.id)));
    }
}

#[test]
fn small_designs_draw_their_single_effects_from_the_whole_library() {
    // 12 cases hold 6 singles (kind_counts) of 9 library effects: over seeds, every library
    // effect is a single somewhere, and no design repeats one before all have appeared.
    let lib = design::library_ids();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for seed in 2061..2081 {
        let singles: Vec<String> = design(12, seed)
            .iter()
            .filter(|c| c.kind == CaseKind::Single)
            .map(|c| c.effect_ids()[0].clone())
            .collect();
        assert_eq!(singles.len(), kind_counts(12)[1]);
        let mut distinct = singles.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), singles.len(), "seed {seed}: {singles:?}");
        for s in singles {
            *seen.entry(s).or_default() += 1;
        }
    }
    for id in &lib {
        // 20 designs × 6 of 9: 13.3 expected each; binomial(20, 2/3) ≥ 6 with p > 0.999.
        assert!(seen.get(*id).copied().unwrap_or(0) >= 6, "{id}: {seen:?}");
    }
}

#[test]
fn the_strongest_bearing_clearance_is_below_the_static_bearing_deflection_of_any_reality() {
    // The truth's Hertzian contact carries the static load W_b = (m_s + m_ms)·g at k_bear's
    // deflection W_b/k_bear and refuses a clearance beyond it (seed 2062 skipped c001 at
    // 1.75e-4 m against 1.51e-4 m); the design perturbs m_s down to 0.92 and keeps k_bear.
    let v = siwms_core::params::Config::default().vehicle;
    let d0_min = (0.92 * v.m_s + v.m_ms) * v.g / v.k_bear;
    let spec = design::effect_spec("bearing_clearance").unwrap();
    let c = design::draw_effect(spec, 1.0).params["clearance_m"];
    assert!(
        c < 0.97 * d0_min,
        "clearance {c} m, static deflection {d0_min} m"
    );
    for seed in 2040..2080 {
        for case in design(20, seed) {
            if let Some(e) = case.effects.iter().find(|e| e.id == "bearing_clearance") {
                let toml = case.gen_toml(true);
                let cfg = GenConfig::from_toml_str(&toml).unwrap();
                let (truth, _, _) = cfg.truth_params().unwrap();
                let t = truth.vehicle;
                let d0 = (t.m_s + t.m_ms) * t.g / t.k_bear;
                assert!(
                    e.params["clearance_m"] < d0,
                    "seed {seed}: {e:?} against {d0}"
                );
            }
        }
    }
}

#[test]
fn effect_parameters_are_log_uniform_between_weak_and_strong() {
    let spec = design::effect_spec("brake_lag").unwrap();
    let weak = design::draw_effect(spec, 0.0);
    let strong = design::draw_effect(spec, 1.0);
    let mid = design::draw_effect(spec, 0.5);
    let r = spec.params.iter().find(|p| p.key == "tau_s").unwrap();
    assert!(r.weak < r.strong);
    assert!((weak.params["tau_s"] - r.weak).abs() < 1e-15);
    assert!((strong.params["tau_s"] - r.strong).abs() < 1e-12);
    // Log-uniform: the middle draw is the geometric mean.
    assert!((mid.params["tau_s"] - (r.weak * r.strong).sqrt()).abs() < 1e-12);
    let q = design::draw_effect(
        design::effect_spec("wheel_speed_quantization").unwrap(),
        0.3,
    );
    assert_eq!(q.params["teeth"].fract(), 0.0);
}

#[test]
fn smoke_design_is_null_strong_single_and_out_of_library() {
    let s = smoke_design(3);
    assert_eq!(
        s.iter().map(|c| c.kind).collect::<Vec<_>>(),
        vec![CaseKind::Null, CaseKind::Single, CaseKind::OutOfLibrary]
    );
    assert_eq!(smoke_design(1).len(), 1);
    for c in &s {
        GenConfig::from_toml_str(&c.gen_toml(false)).unwrap();
    }
}

// ---------------------------------------------------------------- scoring

fn truth(id: &str, kind: &str, effects: &[&str], strength: f64) -> Truth {
    Truth {
        id: id.into(),
        kind: kind.into(),
        effects: effects.iter().map(|s| s.to_string()).collect(),
        strength,
    }
}

fn report(status: &str, effects: &[(&str, f64)], candidates: &[(&str, f64)]) -> serde_json::Value {
    let e: Vec<_> = effects
        .iter()
        .map(|(id, s)| json!({"id": id, "params": {}, "heldout_shrink": s, "evidence": {"delta_bic": 50.0}}))
        .collect();
    let c: Vec<_> = candidates
        .iter()
        .map(|(id, bic)| json!({"id": id, "params": {}, "heldout_shrink": 0.1, "evidence": {"delta_bic": bic}, "accepted": false}))
        .collect();
    json!({"format": "siwms-diagnosis/1", "status": status, "effects": e, "candidates": c})
}

#[test]
fn ranking_is_effects_then_candidates_by_evidence() {
    let r = report(
        "effect",
        &[("brake_lag", 0.8)],
        &[
            ("uemf", 1.0),
            ("brake_lag", 99.0),
            ("accel_lowpass", 30.0),
            ("susp_friction", 5.0),
        ],
    );
    let o = outcome_from_report(&r, 1.0);
    assert_eq!(o.effects, vec!["brake_lag"]);
    assert_eq!(
        o.ranking,
        vec!["brake_lag", "accel_lowpass", "susp_friction", "uemf"]
    );
    assert_eq!(o.first_shrink, Some(0.8));
    assert_eq!(o.case_shrink, Some(0.8));
}

#[test]
fn a_case_shrinks_by_all_its_reported_effects_chained() {
    // Two steps of 0.5 and 0.6, each relative to the model before it: 1 − 0.5·0.4 = 0.8.
    let r = report(
        "effect",
        &[("damper_asymmetry", 0.5), ("susp_friction", 0.6)],
        &[],
    );
    let o = outcome_from_report(&r, 1.0);
    assert_eq!(o.first_shrink, Some(0.5));
    assert!((o.case_shrink.unwrap() - 0.8).abs() < 1e-12);
    let none = outcome_from_report(&report("none", &[], &[]), 1.0);
    assert_eq!(none.case_shrink, None);
    assert_eq!(none.case_shrink_above_noise, None);
}

#[test]
fn the_shrink_above_the_noise_chains_like_the_shrink_and_needs_every_step() {
    // Steps removing 0.8 and 0.5 of the error above the floor: 1 − 0.2·0.5 = 0.9.
    let mut r = report(
        "effect",
        &[("damper_asymmetry", 0.5), ("susp_friction", 0.3)],
        &[],
    );
    for (e, x) in r["effects"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .zip([0.8, 0.5])
    {
        e["evidence"]["heldout_shrink_above_noise"] = json!(x);
    }
    let o = outcome_from_report(&r, 1.0);
    assert!((o.case_shrink_above_noise.unwrap() - 0.9).abs() < 1e-12);
    // A step near the noise floor reports none: the case has no value.
    r["effects"][1]["evidence"]
        .as_object_mut()
        .unwrap()
        .remove("heldout_shrink_above_noise");
    assert_eq!(outcome_from_report(&r, 1.0).case_shrink_above_noise, None);
}

#[test]
fn top1_and_top3() {
    let t = truth("c0", "single", &["susp_friction"], 5.0);
    let hit = outcome_from_report(&report("effect", &[("susp_friction", 0.9)], &[]), 1.0);
    assert!(top1(&t, &hit) && top3(&t, &hit));
    // Second accepted effect: top-3, not top-1.
    let second = outcome_from_report(
        &report(
            "effect",
            &[("damper_asymmetry", 0.5), ("susp_friction", 0.4)],
            &[],
        ),
        1.0,
    );
    assert!(!top1(&t, &second) && top3(&t, &second));
    // Only a rejected candidate ranked third: top-3.
    let cand = outcome_from_report(
        &report(
            "unexplained",
            &[],
            &[("a", 9.0), ("b", 8.0), ("susp_friction", 7.0), ("c", 1.0)],
        ),
        1.0,
    );
    assert!(!top1(&t, &cand) && top3(&t, &cand));
    // Fourth: neither.
    let fourth = outcome_from_report(
        &report(
            "unexplained",
            &[],
            &[("a", 9.0), ("b", 8.0), ("c", 7.0), ("susp_friction", 1.0)],
        ),
        1.0,
    );
    assert!(!top1(&t, &fourth) && !top3(&t, &fourth));
    // Pairs: either effect first counts for top-1.
    let p = truth(
        "c1",
        "pair",
        &["brake_lag", "wheel_speed_quantization"],
        4.0,
    );
    let o = outcome_from_report(
        &report("effect", &[("wheel_speed_quantization", 0.7)], &[]),
        1.0,
    );
    assert!(top1(&p, &o) && !score::all_found(&p, &o));
}

#[test]
fn summary_buckets_confusion_fp_and_out_of_library() {
    let o = |status: &str, eff: &[(&str, f64)], wall: f64| {
        outcome_from_report(&report(status, eff, &[]), wall)
    };
    let cases: Vec<(Truth, Outcome)> = vec![
        // strong: 2 of 3 right
        (
            truth("a", "single", &["brake_lag"], 10.0),
            o("effect", &[("brake_lag", 0.9)], 10.0),
        ),
        (
            truth("b", "single", &["uemf"], 4.0),
            o("effect", &[("uemf", 0.7)], 20.0),
        ),
        (
            truth("c", "single", &["accel_lowpass"], 3.0),
            o("effect", &[("road_enveloping", 0.5)], 30.0),
        ),
        // medium: 0 of 1
        (
            truth("d", "single", &["susp_friction"], 2.0),
            o("none", &[], 40.0),
        ),
        // weak: 0 of 1
        (
            truth("e", "single", &["bearing_clearance"], 0.5),
            o("unexplained", &[], 50.0),
        ),
        // pair (strong): top-1, both found
        (
            truth("f", "pair", &["susp_friction", "damper_asymmetry"], 6.0),
            o(
                "effect",
                &[("damper_asymmetry", 0.8), ("susp_friction", 0.6)],
                60.0,
            ),
        ),
        // nulls: 1 false positive of 2
        (truth("g", "null", &[], 0.0), o("none", &[], 70.0)),
        (truth("h", "null", &[], 0.0), o("unexplained", &[], 80.0)),
        // OOL: 1 unexplained, 1 given a library effect
        (
            truth("i", "out_of_library", &["progressive_spring"], 5.0),
            o("unexplained", &[], 90.0),
        ),
        (
            truth("j", "out_of_library", &["brake_torque_ripple"], 5.0),
            o("effect", &[("brake_lag", 0.3)], 100.0),
        ),
        // a failed diagnosis
        (
            truth("k", "single", &["uemf"], 5.0),
            Outcome {
                status: "error".into(),
                wall_s: 1.0,
                ..Outcome::default()
            },
        ),
    ];
    let s = score(&cases);
    assert_eq!(s.n_cases, 11);
    let strong = s.top1_by_bucket["strong_ge3"];
    assert_eq!(
        (strong.k, strong.n),
        (3, 5),
        "a, b, f right; c wrong; k error"
    );
    assert_eq!(
        (
            s.top1_by_bucket["medium_1to3"].k,
            s.top1_by_bucket["medium_1to3"].n
        ),
        (0, 1)
    );
    assert_eq!(
        (
            s.top1_by_bucket["weak_lt1"].k,
            s.top1_by_bucket["weak_lt1"].n
        ),
        (0, 1)
    );
    assert_eq!((s.pair_top1.k, s.pair_top1.n), (1, 1));
    assert_eq!((s.pair_both_found.k, s.pair_both_found.n), (1, 1));
    assert_eq!((s.null_false_positive.k, s.null_false_positive.n), (1, 2));
    assert_eq!((s.ool_unexplained.k, s.ool_unexplained.n), (1, 2));
    assert_eq!(
        (s.ool_given_library_effect.k, s.ool_given_library_effect.n),
        (1, 2)
    );
    assert_eq!(s.n_errors, 1);
    // Confusion: truth × first label.
    assert_eq!(s.confusion["accel_lowpass"]["road_enveloping"], 1);
    assert_eq!(s.confusion["susp_friction"]["none"], 1);
    assert_eq!(s.confusion["null"]["unexplained"], 1);
    assert_eq!(
        s.confusion["susp_friction+damper_asymmetry"]["damper_asymmetry"],
        1
    );
    assert_eq!(s.confusion["uemf"]["error"], 1);
    // Shrink over correct top-1, a case's steps chained (a 0.9, b 0.7, f 1 − 0.2·0.4 = 0.92):
    // median 0.9 (the first step of f alone, 0.8, would have made it 0.8); no oracle yet.
    assert_eq!(s.median_shrink, Some(0.9));
    assert_eq!(s.median_shrink_over_oracle, None);
    // Wall: the 10 diagnosed cases 10..100 s.
    assert_eq!(s.wall_median_s, Some(55.0));
    assert_eq!(s.wall_max_s, Some(100.0));
    let verdict = |m: &str| {
        s.checks
            .iter()
            .find(|c| c.metric == m)
            .unwrap()
            .verdict
            .clone()
    };
    assert_eq!(verdict("top1_strong_ge3"), "FAIL");
    assert_eq!(verdict("null_false_positive_rate"), "FAIL");
    assert_eq!(verdict("median_heldout_shrink"), "PASS");
    assert_eq!(verdict("median_shrink_over_oracle"), "n/a");
    assert_eq!(verdict("max_wall_s_per_case"), "PASS");
    let t = score::table(&s);
    assert!(
        t.contains("| top-1, strength >= 3x | 3/5 (60.0 %) | >= 90 % | FAIL |"),
        "{t}"
    );
}

#[test]
fn buckets_follow_the_measured_strength() {
    assert_eq!(score::bucket(0.99), "weak_lt1");
    assert_eq!(score::bucket(1.0), "medium_1to3");
    assert_eq!(score::bucket(2.99), "medium_1to3");
    assert_eq!(score::bucket(3.0), "strong_ge3");
    assert_eq!(score::median(&[3.0, 1.0, 2.0]), Some(2.0));
    assert_eq!(score::median(&[]), None);
}

// ---------------------------------------------------------------- the command

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_siwms-cli"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("siwms-bench-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        out.insert(
            p.file_name().unwrap().to_string_lossy().to_string(),
            std::fs::read(&p).unwrap(),
        );
    }
    out
}

/// One smoke case with 1 thread (scored), the same with 2 threads and a key altered after
/// the diagnoses (refused): the cases and the seal are identical, the tampering is caught.
///
/// Two diagnoses of the null smoke case by the debug binary, about 7 minutes: a long test
/// (`bash scripts/test-long.sh`); the test command seals and verifies a key in its release
/// `benchmark diagnosis --smoke`.
#[test]
#[ignore = "long: two whole diagnoses, bash scripts/test-long.sh"]
fn key_is_sealed_before_diagnosis_and_tampering_fails_the_run() {
    let a = tmp("a");
    let st = bin()
        .args([
            "benchmark",
            "diagnosis",
            "--smoke",
            "--cases",
            "1",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&a)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(stdout.contains("answer key sealed"), "{stdout}");
    assert!(stdout.contains("answer key verified"), "{stdout}");
    for f in ["summary.json", "summary.md", "key.sha256", "benchmark.json"] {
        assert!(a.join(f).is_file(), "{f}");
    }
    assert!(a.join("reports/s000/report.json").is_file());
    // The case folder is a plain case: no key, no truth file.
    let case = files(&a.join("cases/s000"));
    assert!(
        case.keys().all(|n| n == "case.toml" || n.ends_with(".csv")),
        "{:?}",
        case.keys()
    );

    let b = tmp("b");
    let st = bin()
        .args([
            "benchmark",
            "diagnosis",
            "--smoke",
            "--cases",
            "1",
            "--threads",
            "2",
            "--test-tamper-key",
            "--out",
        ])
        .arg(&b)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(!st.status.success(), "tampering not caught: {err}");
    assert!(
        err.contains("key/s000.json") && err.contains("changed after sealing"),
        "{err}"
    );
    assert!(
        !b.join("summary.json").exists(),
        "scored despite the tampering"
    );
    // Same seal and same case bytes with 1 and 2 threads (the seal was written before the
    // diagnosis, the tampering came after it).
    assert_eq!(
        std::fs::read(a.join("key.sha256")).unwrap(),
        std::fs::read(b.join("key.sha256")).unwrap()
    );
    assert_eq!(case, files(&b.join("cases/s000")));
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn a_non_empty_output_folder_is_refused() {
    let d = tmp("nonempty");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("old.txt"), "x").unwrap();
    let st = bin()
        .args(["benchmark", "diagnosis", "--smoke", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("is not empty"));
    let _ = std::fs::remove_dir_all(&d);
}
