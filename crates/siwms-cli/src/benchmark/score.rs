//! # Blind-benchmark scoring
//!
//! Pure functions from (answer key, report) pairs to the benchmark's metrics: top-1 / top-3
//! accuracy by strength bucket, the confusion matrix, the false-positive rate on null cases,
//! the out-of-library outcome, held-out shrink (and its ratio to an oracle) and runtime, each
//! set against the issue's target. No I/O: the command reads the files, this scores them.
//!
//! ```text
//! bucket(s) = weak (s < 1) | medium (1 ≤ s < 3) | strong (s ≥ 3),  s = max_ch rms(effect)/rms(noise)
//! ranking   = report.effects (in order) ++ report.candidates not in effects, by evidence
//!             (delta_bic descending, then p_value ascending)
//! top-1     = ranking[0] ∈ truth      top-3 = ranking[..3] ∩ truth ≠ ∅   (only status "effect"
//!             puts entries in report.effects; candidates still count for top-3)
//! ```
//!
//! Depends only on `serde` / `serde_json`, so the integration tests include it (`#[path]`).

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::Value;

/// Strength buckets, weakest first.
pub const BUCKETS: [&str; 3] = ["weak_lt1", "medium_1to3", "strong_ge3"];

/// The bucket of a measured strength (effect rms / noise rms, max over channels).
pub fn bucket(strength: f64) -> &'static str {
    if strength >= 3.0 {
        BUCKETS[2]
    } else if strength >= 1.0 {
        BUCKETS[1]
    } else {
        BUCKETS[0]
    }
}

/// What the key says about a case (the part scoring needs).
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    /// Case id.
    pub id: String,
    /// `null`, `single`, `pair` or `out_of_library`.
    pub kind: String,
    /// Injected effect ids.
    pub effects: Vec<String>,
    /// Measured strength (0 for null cases).
    pub strength: f64,
}

/// What the diagnosis said about a case (the part scoring needs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Outcome {
    /// `effect`, `none`, `unexplained`, or `error` when the diagnosis failed.
    pub status: String,
    /// Accepted effects, in report order.
    pub effects: Vec<String>,
    /// Held-out shrink of the first accepted effect.
    pub first_shrink: Option<f64>,
    /// Held-out shrink of the case, all accepted effects chained: 1 − Π(1 − s_i) over the
    /// steps' `heldout_shrink` (each step's shrink on its affected channels, relative to the
    /// model before it). Equal to `first_shrink` for one effect; for a pair found whole it is
    /// how far the gap shrinks once both are added, which the first step alone is not.
    pub case_shrink: Option<f64>,
    /// Held-out shrink of all accepted effects together, all channels: 1 − Π(1 − s_i) over
    /// the steps' `heldout_shrink_all_channels` (the quantity the oracle is scored on).
    pub combined_shrink: Option<f64>,
    /// Share of the held-out error above the noise floor that the accepted effects remove,
    /// chained like `case_shrink` over the steps' `evidence.heldout_shrink_above_noise`; None
    /// when a step does not report it (its held-out error was below 1.5× the floor's energy).
    pub case_shrink_above_noise: Option<f64>,
    /// Accepted effects followed by the other candidates ordered by evidence.
    pub ranking: Vec<String>,
    /// Diagnosis wall time, s.
    pub wall_s: f64,
    /// Oracle shrink (the true effect fitted), if available.
    pub oracle_shrink: Option<f64>,
}

fn num(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

/// A number of an effect entry's `evidence`.
fn evidence_num(e: &Value, k: &str) -> Option<f64> {
    e.get("evidence").and_then(|v| num(v, k))
}

/// Reads the scoring-relevant part of a `report.json` (contract keys only).
pub fn outcome_from_report(report: &Value, wall_s: f64) -> Outcome {
    let status = report
        .get("status")
        .and_then(Value::as_str)
        .unwrap_or("missing")
        .to_string();
    let entries = |k: &str| -> Vec<Value> {
        report
            .get(k)
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default()
    };
    let id_of = |e: &Value| e.get("id").and_then(Value::as_str).map(str::to_string);
    let eff = entries("effects");
    let effects: Vec<String> = eff.iter().filter_map(id_of).collect();
    let first_shrink = eff.first().and_then(|e| num(e, "heldout_shrink"));
    let case_shrink = first_shrink.map(|_| {
        1.0 - eff
            .iter()
            .filter_map(|e| num(e, "heldout_shrink"))
            .fold(1.0, |p, s| p * (1.0 - s))
    });
    let case_shrink_above_noise = if eff.is_empty() {
        None
    } else {
        eff.iter()
            .map(|e| evidence_num(e, "heldout_shrink_above_noise"))
            .try_fold(1.0, |p, s| s.map(|s| p * (1.0 - s)))
            .map(|p| 1.0 - p)
    };
    let combined_shrink = (!eff.is_empty()).then(|| {
        1.0 - eff
            .iter()
            .map(|e| evidence_num(e, "heldout_shrink_all_channels").unwrap_or(0.0))
            .fold(1.0, |p, s| p * (1.0 - s))
    });
    let mut cands: Vec<Value> = entries("candidates")
        .into_iter()
        .filter(|c| id_of(c).is_some_and(|id| !effects.contains(&id)))
        .collect();
    // Evidence: larger delta_bic first, then smaller p_value; missing evidence last.
    let key = |c: &Value| {
        (
            evidence_num(c, "delta_bic").unwrap_or(f64::NEG_INFINITY),
            evidence_num(c, "p_value").unwrap_or(f64::INFINITY),
        )
    };
    cands.sort_by(|a, b| {
        let (ba, pa) = key(a);
        let (bb, pb) = key(b);
        bb.total_cmp(&ba).then(pa.total_cmp(&pb))
    });
    let mut ranking = effects.clone();
    for c in &cands {
        if let Some(id) = id_of(c) {
            if !ranking.contains(&id) {
                ranking.push(id);
            }
        }
    }
    Outcome {
        status,
        effects,
        first_shrink,
        case_shrink,
        combined_shrink,
        case_shrink_above_noise,
        ranking,
        wall_s,
        oracle_shrink: None,
    }
}

/// First reported effect, or the status when there is none (`none`, `unexplained`, `error`).
pub fn first_label(o: &Outcome) -> String {
    match o.effects.first() {
        Some(e) if o.status == "effect" => e.clone(),
        _ => o.status.clone(),
    }
}

/// Top-1: the first accepted effect is a true effect.
pub fn top1(t: &Truth, o: &Outcome) -> bool {
    o.status == "effect" && o.effects.first().is_some_and(|e| t.effects.contains(e))
}

/// Top-3: a true effect among the first three of the ranking.
pub fn top3(t: &Truth, o: &Outcome) -> bool {
    o.ranking.iter().take(3).any(|e| t.effects.contains(e))
}

/// Every true effect is among the accepted effects (for pairs).
pub fn all_found(t: &Truth, o: &Outcome) -> bool {
    o.status == "effect" && t.effects.iter().all(|e| o.effects.contains(e))
}

/// A rate with its counts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// k / n (None when n = 0).
    pub rate: Option<f64>,
}

impl Rate {
    /// k of n.
    pub fn of(k: usize, n: usize) -> Self {
        Self {
            k,
            n,
            rate: (n > 0).then(|| k as f64 / n as f64),
        }
    }
    /// "k/n (xx.x %)" or "n/a".
    pub fn show(&self) -> String {
        match self.rate {
            Some(r) => format!("{}/{} ({:.1} %)", self.k, self.n, 100.0 * r),
            None => "n/a (0 cases)".into(),
        }
    }
}

/// A metric set against its target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// Metric name.
    pub metric: String,
    /// Measured value (None: not measurable here).
    pub value: Option<f64>,
    /// Target as text (e.g. `>= 0.90`).
    pub target: String,
    /// `PASS`, `FAIL` or `n/a`.
    pub verdict: String,
    /// Sample size behind the value.
    pub n: usize,
}

fn check(metric: &str, value: Option<f64>, n: usize, ge: bool, bound: f64) -> Check {
    let verdict = match value {
        None => "n/a",
        Some(v) if (ge && v >= bound) || (!ge && v <= bound) => "PASS",
        Some(_) => "FAIL",
    };
    Check {
        metric: metric.into(),
        value,
        target: format!("{} {bound}", if ge { ">=" } else { "<=" }),
        verdict: verdict.into(),
        n,
    }
}

/// Median (None for an empty slice).
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    Some(if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    })
}

/// The scored benchmark.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Cases scored (diagnosed, error included).
    pub n_cases: usize,
    /// Cases by kind.
    pub n_by_kind: BTreeMap<String, usize>,
    /// Library cases (single + pair) by strength bucket: top-1.
    pub top1_by_bucket: BTreeMap<String, Rate>,
    /// Library cases by strength bucket: top-3.
    pub top3_by_bucket: BTreeMap<String, Rate>,
    /// Single-effect cases by bucket: top-1.
    pub top1_single_by_bucket: BTreeMap<String, Rate>,
    /// Pair cases: top-1 (first effect is one of the two).
    pub pair_top1: Rate,
    /// Pair cases: both effects accepted.
    pub pair_both_found: Rate,
    /// Confusion: true label → (reported first label → count). Pairs are labelled `a+b`,
    /// null cases `null`.
    pub confusion: BTreeMap<String, BTreeMap<String, usize>>,
    /// Null cases with status ≠ none.
    pub null_false_positive: Rate,
    /// Out-of-library cases reported `unexplained`.
    pub ool_unexplained: Rate,
    /// Out-of-library cases given a library effect (status `effect`).
    pub ool_given_library_effect: Rate,
    /// Median held-out shrink of effects[0] over correctly identified cases.
    pub median_shrink: Option<f64>,
    /// Correctly identified cases that report a shrink.
    pub n_shrink: usize,
    /// Median of `case_shrink_above_noise` over the correctly identified cases that report it
    /// (no target: it says how much of the shortfall of `median_shrink` is measurement noise).
    pub median_shrink_above_noise: Option<f64>,
    /// Correctly identified cases that report a shrink above the noise floor.
    pub n_shrink_above_noise: usize,
    /// Median of shrink / oracle shrink (None while the oracle is not available).
    pub median_shrink_over_oracle: Option<f64>,
    /// Cases with an oracle shrink.
    pub n_oracle: usize,
    /// Diagnosis wall time per case, s: median.
    pub wall_median_s: Option<f64>,
    /// Diagnosis wall time per case, s: max.
    pub wall_max_s: Option<f64>,
    /// Cases whose diagnosis failed.
    pub n_errors: usize,
    /// The targets of the issue.
    pub checks: Vec<Check>,
}

/// True label of a case for the confusion matrix.
pub fn true_label(t: &Truth) -> String {
    if t.effects.is_empty() {
        "null".into()
    } else {
        t.effects.join("+")
    }
}

/// Scores paired (truth, outcome) lists.
pub fn score(cases: &[(Truth, Outcome)]) -> Summary {
    let mut n_by_kind = BTreeMap::new();
    let mut t1 = BTreeMap::new();
    let mut t3 = BTreeMap::new();
    let mut t1s = BTreeMap::new();
    for b in BUCKETS {
        t1.insert(b.to_string(), (0usize, 0usize));
        t3.insert(b.to_string(), (0usize, 0usize));
        t1s.insert(b.to_string(), (0usize, 0usize));
    }
    let (mut p1, mut pboth, mut np) = (0, 0, 0);
    let (mut fp, mut nn) = (0, 0);
    let (mut ool_u, mut ool_e, mut no) = (0, 0, 0);
    let mut confusion: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    let mut shrinks = Vec::new();
    let mut shrinks_above_noise = Vec::new();
    let mut ratios = Vec::new();
    let mut walls = Vec::new();
    let mut n_errors = 0;
    for (t, o) in cases {
        *n_by_kind.entry(t.kind.clone()).or_insert(0) += 1;
        *confusion
            .entry(true_label(t))
            .or_default()
            .entry(first_label(o))
            .or_insert(0) += 1;
        if o.status == "error" {
            n_errors += 1;
        } else {
            walls.push(o.wall_s);
        }
        match t.kind.as_str() {
            "null" => {
                if o.status != "error" {
                    nn += 1;
                    fp += usize::from(o.status != "none");
                }
            }
            "out_of_library" => {
                if o.status != "error" {
                    no += 1;
                    ool_u += usize::from(o.status == "unexplained");
                    ool_e += usize::from(o.status == "effect");
                }
            }
            kind => {
                let b = bucket(t.strength).to_string();
                let hit1 = top1(t, o);
                let e1 = t1.get_mut(&b).expect("bucket");
                e1.0 += usize::from(hit1);
                e1.1 += 1;
                let e3 = t3.get_mut(&b).expect("bucket");
                e3.0 += usize::from(top3(t, o));
                e3.1 += 1;
                if kind == "single" {
                    let e = t1s.get_mut(&b).expect("bucket");
                    e.0 += usize::from(hit1);
                    e.1 += 1;
                } else {
                    np += 1;
                    p1 += usize::from(hit1);
                    pboth += usize::from(all_found(t, o));
                }
                if hit1 {
                    if let Some(s) = o.case_shrink {
                        shrinks.push(s);
                    }
                    if let Some(s) = o.case_shrink_above_noise {
                        shrinks_above_noise.push(s);
                    }
                    if let (Some(c), Some(os)) =
                        (o.combined_shrink, o.oracle_shrink.filter(|x| *x > 0.0))
                    {
                        ratios.push(c / os);
                    }
                }
            }
        }
    }
    let rates = |m: BTreeMap<String, (usize, usize)>| {
        m.into_iter()
            .map(|(k, (a, b))| (k, Rate::of(a, b)))
            .collect::<BTreeMap<_, _>>()
    };
    let top1_by_bucket = rates(t1);
    let top3_by_bucket = rates(t3);
    let null_false_positive = Rate::of(fp, nn);
    let ool_unexplained = Rate::of(ool_u, no);
    let median_shrink = median(&shrinks);
    let median_shrink_over_oracle = median(&ratios);
    let wall_median_s = median(&walls);
    let wall_max_s = walls.iter().copied().reduce(f64::max);
    let strong = top1_by_bucket[BUCKETS[2]];
    let medium = top1_by_bucket[BUCKETS[1]];
    let checks = vec![
        check("top1_strong_ge3", strong.rate, strong.n, true, 0.90),
        check("top1_medium_1to3", medium.rate, medium.n, true, 0.75),
        check(
            "null_false_positive_rate",
            null_false_positive.rate,
            null_false_positive.n,
            false,
            0.05,
        ),
        check(
            "ool_unexplained_rate",
            ool_unexplained.rate,
            ool_unexplained.n,
            true,
            0.80,
        ),
        check(
            "median_heldout_shrink",
            median_shrink,
            shrinks.len(),
            true,
            0.75,
        ),
        check(
            "median_shrink_over_oracle",
            median_shrink_over_oracle,
            ratios.len(),
            true,
            0.90,
        ),
        check("max_wall_s_per_case", wall_max_s, walls.len(), false, 600.0),
    ];
    Summary {
        n_cases: cases.len(),
        n_by_kind,
        top1_by_bucket,
        top3_by_bucket,
        top1_single_by_bucket: rates(t1s),
        pair_top1: Rate::of(p1, np),
        pair_both_found: Rate::of(pboth, np),
        confusion,
        null_false_positive,
        ool_unexplained,
        ool_given_library_effect: Rate::of(ool_e, no),
        median_shrink,
        n_shrink: shrinks.len(),
        median_shrink_above_noise: median(&shrinks_above_noise),
        n_shrink_above_noise: shrinks_above_noise.len(),
        median_shrink_over_oracle,
        n_oracle: ratios.len(),
        wall_median_s,
        wall_max_s,
        n_errors,
        checks,
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.digits$}"))
}

/// The metrics table (Markdown; also printed).
pub fn table(s: &Summary) -> String {
    let mut out = String::new();
    out.push_str("| metric | value | target | verdict |\n|---|---|---|---|\n");
    for b in BUCKETS {
        let (tgt, name) = match b {
            "strong_ge3" => (">= 90 %", "top-1, strength >= 3x"),
            "medium_1to3" => (">= 75 %", "top-1, strength 1-3x"),
            _ => ("(none)", "top-1, strength < 1x"),
        };
        let r = s.top1_by_bucket[b];
        let verdict = s
            .checks
            .iter()
            .find(|c| c.metric == format!("top1_{b}"))
            .map_or("-".to_string(), |c| c.verdict.clone());
        out.push_str(&format!("| {name} | {} | {tgt} | {verdict} |\n", r.show()));
    }
    for b in BUCKETS {
        out.push_str(&format!(
            "| top-3, {b} | {} | (none) | - |\n",
            s.top3_by_bucket[b].show()
        ));
    }
    out.push_str(&format!(
        "| pairs: top-1 | {} | (none) | - |\n| pairs: both found | {} | (none) | - |\n",
        s.pair_top1.show(),
        s.pair_both_found.show()
    ));
    let v = |m: &str| {
        s.checks
            .iter()
            .find(|c| c.metric == m)
            .map_or("-".to_string(), |c| c.verdict.clone())
    };
    out.push_str(&format!(
        "| false positives on null cases | {} | <= 5 % | {} |\n",
        s.null_false_positive.show(),
        v("null_false_positive_rate")
    ));
    out.push_str(&format!(
        "| out-of-library reported unexplained | {} | >= 80 % | {} |\n",
        s.ool_unexplained.show(),
        v("ool_unexplained_rate")
    ));
    out.push_str(&format!(
        "| out-of-library given a library effect | {} | (none) | - |\n",
        s.ool_given_library_effect.show()
    ));
    out.push_str(&format!(
        "| median held-out shrink (correct top-1, reported effects chained, n = {}) | {} | >= 0.75 | {} |\n",
        s.n_shrink,
        opt(s.median_shrink, 3),
        v("median_heldout_shrink")
    ));
    out.push_str(&format!(
        "| median held-out shrink of the error above the noise floor (correct top-1, chained, n = {}) | {} | (none) | - |\n",
        s.n_shrink_above_noise,
        opt(s.median_shrink_above_noise, 3),
    ));
    out.push_str(&format!(
        "| median shrink / oracle shrink (n = {}) | {} | >= 0.90 | {} |\n",
        s.n_oracle,
        opt(s.median_shrink_over_oracle, 3),
        v("median_shrink_over_oracle")
    ));
    out.push_str(&format!(
        "| diagnosis wall time per case: median / max | {} s / {} s | max <= 600 s | {} |\n",
        opt(s.wall_median_s, 1),
        opt(s.wall_max_s, 1),
        v("max_wall_s_per_case")
    ));
    out.push_str(&format!(
        "| diagnosis errors | {} | 0 | {} |\n",
        s.n_errors,
        if s.n_errors == 0 { "PASS" } else { "FAIL" }
    ));
    out
}

/// The confusion matrix as a Markdown table (rows: truth, columns: first reported label).
pub fn confusion_table(s: &Summary) -> String {
    let mut cols: Vec<String> = s
        .confusion
        .values()
        .flat_map(|r| r.keys().cloned())
        .collect();
    cols.sort();
    cols.dedup();
    let mut out = format!("| truth \\ reported | {} |\n", cols.join(" | "));
    out.push_str(&format!("|---|{}\n", "---|".repeat(cols.len())));
    for (row, m) in &s.confusion {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| m.get(c).map_or(".".into(), |n| n.to_string()))
            .collect();
        out.push_str(&format!("| {row} | {} |\n", cells.join(" | ")));
    }
    out
}
