//! # `siwms-cli benchmark`: blind benchmarks
//!
//! `benchmark diagnosis` measures the sim-to-real diagnosis on synthetic cases whose truth
//! it hides from the diagnosis until the end (docs/diagnosis.md, "Blind benchmark"):
//!
//! 1. **design** ([`design`]): N cases from one seed (null / single / pair / out-of-library);
//! 2. **generation**: each case's folder `cases/<id>/` (case.toml, run CSVs, road files: the
//!    measurement format, nothing that names the effect) and its answer key `key/<id>.json`;
//! 3. **sealing**: `key.sha256` holds the SHA-256 of every key file (sha256sum format) and is
//!    written before any diagnosis; its own digest is printed;
//! 4. **diagnosis**: case after case, each read back from disk by the loader of
//!    `siwms-cli diagnose` ([`crate::diagnose_cmd::load_case`]) and diagnosed on the rayon
//!    pool; reports in `reports/<id>/`. The diagnosis loop never holds a key;
//! 5. **verification**: the keys are hashed again and compared with `key.sha256`;
//! 6. **scoring** ([`score`]): `summary.json`, `summary.md` and a printed table.

mod design;
mod score;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use siwms_core::diagnose::reader::Case;
use siwms_core::diagnose::truth::{generate, GenConfig};
use siwms_core::diagnose::{diagnose, DiagnoseOptions};

use crate::output::write_atomic;
use design::{CaseDesign, EffectDraw, RunDraw};
use score::{Outcome, Truth};

/// Default number of cases of the full benchmark: ≈ 45 min on 2 cores at the per-case time
/// measured with the effect library (docs/diagnosis.md, "Blind benchmark").
pub const DEFAULT_CASES: usize = 24;

/// `siwms-cli benchmark <what>`.
#[derive(Args, Debug)]
pub struct BenchmarkArgs {
    #[command(subcommand)]
    what: BenchmarkWhat,
}

#[derive(Subcommand, Debug)]
enum BenchmarkWhat {
    /// Blind benchmark of `diagnose` on synthetic cases with a sealed answer key.
    Diagnosis(DiagnosisBenchArgs),
}

/// `siwms-cli benchmark diagnosis`.
#[derive(Args, Debug)]
pub struct DiagnosisBenchArgs {
    /// Number of cases (default 24; with --smoke at most 3, default 3).
    #[arg(long)]
    cases: Option<usize>,
    /// Seed of the design (SplitMix64).
    #[arg(long, default_value_t = 2026)]
    seed: u64,
    /// Output folder; must be absent or empty (a benchmark is sealed once).
    #[arg(long, value_name = "DIR", default_value = "bench_diagnosis")]
    out: PathBuf,
    /// Worker threads of the rayon pool (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The fixed 3-case smoke subset (null, strong brake_lag, out-of-library) with short
    /// runs: checks the pipeline end to end, not the accuracy.
    #[arg(long)]
    smoke: bool,
    /// How the cases give their ISO roads: `file` (a road file over distance), `road_z` (a
    /// `road_z` column measured in time, the declared road only its class), or `mixed`
    /// (every second case `road_z`). The case draws do not depend on it.
    #[arg(long, value_enum, default_value_t = Roads::File)]
    roads: Roads,
    /// Test hook: alter one key file after the diagnoses (the verification must fail).
    #[arg(long, hide = true)]
    test_tamper_key: bool,
}

/// `--roads` of `benchmark diagnosis`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Roads {
    /// Road files over distance.
    File,
    /// `road_z` columns measured in time.
    #[value(name = "road_z")]
    RoadZ,
    /// Every second case (odd ids) with `road_z`.
    Mixed,
}

/// Runs `siwms-cli benchmark ...`.
pub fn run(a: BenchmarkArgs) -> Result<()> {
    match a.what {
        BenchmarkWhat::Diagnosis(d) => diagnosis(d),
    }
}

/// The answer key of one case (`key/<id>.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Key {
    format: String,
    id: String,
    kind: design::CaseKind,
    effects: Vec<EffectDraw>,
    /// Max over channels of rms(noise-free effect signal) / noise rms.
    strength: f64,
    strength_by_channel: BTreeMap<String, f64>,
    /// Where the strength comes from.
    strength_source: String,
    bucket: String,
    /// The reality's perturbed parameters (key, value) as the generator reports them.
    truth_params: BTreeMap<String, f64>,
    perturb_factors: BTreeMap<String, f64>,
    noise_rms: BTreeMap<String, f64>,
    noise_scale: BTreeMap<String, f64>,
    runs: Vec<RunDraw>,
    /// The generator configuration (reproduces the case with `siwms-cli make-case`).
    generator_toml: String,
}

/// What the generation phase hands to the diagnosis phase: no truth.
struct Sealed {
    id: String,
    gen_wall_s: f64,
}

/// A case that could not be generated.
#[derive(Debug, Clone, Serialize)]
struct Skipped {
    id: String,
    /// `unsupported_effect` (the generator does not know an injected effect yet) or
    /// `generator_error` (anything else: a break).
    reason: String,
    message: String,
}

/// A generated case with its measured strength. The colleague's `GeneratedCase` will carry
/// `strength_by_channel` / `strength`; until then [`effect_strength`] computes them here.
struct Generated {
    files: Vec<(String, String)>,
    truth: Vec<(String, f64)>,
    strength_by_channel: BTreeMap<String, f64>,
    strength: f64,
    strength_source: &'static str,
}

/// Generates the case of `d`, with the strength of its effects.
fn generate_with_strength(d: &CaseDesign) -> std::result::Result<Generated, Skipped> {
    let skip = |reason: &str, message: String| Skipped {
        id: d.id.clone(),
        reason: reason.into(),
        message,
    };
    let cfg = GenConfig::from_toml_str(&d.gen_toml(true)).map_err(|e| {
        skip(
            "unsupported_effect",
            format!(
                "GenConfig::from_toml_str rejects the effect(s) [{}]: {e}",
                d.effect_ids().join(", ")
            ),
        )
    })?;
    // The generator measures the strength itself (an effect-free twin, same seeds, no noise).
    let g = generate(&cfg).map_err(|e| skip("generator_error", format!("generate: {e}")))?;
    Ok(Generated {
        files: g.files,
        truth: g.truth,
        strength_by_channel: g.strength_by_channel,
        strength: g.strength,
        strength_source: "generator: rms of the noise-free effect signal (with minus without \
                          the effects, same seeds) over the noise rms, max over channels",
    })
}

/// Checks that a generated case folder says nothing about its truth: only case.toml and
/// CSVs, case.toml's `name` is the neutral one, no effect id anywhere in case.toml or in a
/// file name.
fn check_no_leak(d: &CaseDesign, files: &[(String, String)]) -> Result<()> {
    for (name, body) in files {
        if name != "case.toml" && !name.ends_with(".csv") {
            bail!(
                "case {}: the generator produced `{name}`, which is not part of a case folder",
                d.id
            );
        }
        let lname = name.to_lowercase();
        for e in &design::EFFECTS {
            if lname.contains(e.id) || (name == "case.toml" && body.contains(e.id)) {
                bail!(
                    "case {}: `{name}` mentions the effect id `{}`: the case would leak its answer",
                    d.id,
                    e.id
                );
            }
        }
        if name == "case.toml" {
            let t: toml::Table = toml::from_str(body)
                .with_context(|| format!("case {}: generated case.toml does not parse", d.id))?;
            let want = format!("benchmark case {}", d.id);
            let got = t.get("name").and_then(|v| v.as_str()).unwrap_or("");
            if got != want {
                bail!(
                    "case {}: case.toml name is `{got}`, expected the neutral `{want}`",
                    d.id
                );
            }
        }
    }
    Ok(())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn sha256_file(path: &Path) -> Result<String> {
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read {} to hash", path.display()))?;
    Ok(hex(&Sha256::digest(&bytes)))
}

/// `key.sha256` in sha256sum format (`<hex>  key/<id>.json`), sorted by id.
fn seal(out: &Path, ids: &[String]) -> Result<(String, String)> {
    let mut text = String::new();
    for id in ids {
        let rel = format!("key/{id}.json");
        text.push_str(&format!("{}  {rel}\n", sha256_file(&out.join(&rel))?));
    }
    let digest = hex(&Sha256::digest(text.as_bytes()));
    write_atomic(&out.join("key.sha256"), text.as_bytes())?;
    Ok((text, digest))
}

/// Re-hashes every key against `key.sha256` (and refuses extra or missing key files).
fn verify(out: &Path, sealed_text: &str) -> Result<()> {
    let path = out.join("key.sha256");
    let on_disk = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    if on_disk != sealed_text {
        bail!(
            "{} changed after sealing: the benchmark is void",
            path.display()
        );
    }
    let mut listed = Vec::new();
    for (n, line) in on_disk.lines().enumerate() {
        let (want, rel) = line
            .split_once("  ")
            .ok_or_else(|| anyhow!("{} line {}: not `<sha256>  <file>`", path.display(), n + 1))?;
        let got = sha256_file(&out.join(rel))?;
        if got != want {
            bail!(
                "{} changed after sealing (sha256 {want} in key.sha256, now {got}): \
                 the benchmark is void, nothing scored",
                out.join(rel).display()
            );
        }
        listed.push(rel.to_string());
    }
    let dir = out.join("key");
    for e in std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let name = e?.file_name().to_string_lossy().to_string();
        if !listed.contains(&format!("key/{name}")) {
            bail!(
                "{} appeared after sealing: the benchmark is void",
                dir.join(&name).display()
            );
        }
    }
    Ok(())
}

/// Oracle hook: the held-out shrink of the TRUE effect(s) fitted by the diagnosis side.
/// Returns None until the diagnosis provides a function that fits a given effect; the summary
/// then reports the ratio as "n/a".
fn oracle_shrink(case: &Case, key: &Key, reported_first: Option<&str>) -> Option<f64> {
    use siwms_core::diagnose::effects::EffectId;
    let mut ids: Vec<EffectId> = key
        .effects
        .iter()
        .filter_map(|e| EffectId::parse(&e.id))
        .collect();
    // The oracle knows the answer: it fits the library forms of *all* the true effects (the
    // one the diagnosis reported first, first), with twice the iterations, and is scored
    // like the diagnosis (leave-one-run-out, all channels, steps combined).
    let first = reported_first
        .and_then(EffectId::parse)
        .filter(|id| ids.contains(id))?;
    ids.retain(|id| *id != first);
    ids.insert(0, first);
    let mut opts = siwms_core::diagnose::DiagnoseOptions::default();
    opts.effects.fit_iters *= 2;
    let entries = siwms_core::diagnose::oracle(case, &ids, &opts).ok()?;
    Some(combined_shrink(entries.iter().map(|e| {
        e.evidence
            .get("heldout_shrink_all_channels")
            .copied()
            .unwrap_or(0.0)
    })))
}

/// 1 − Π(1 − s_i): the shrink of a chain of steps, each relative to the model before it.
fn combined_shrink(steps: impl Iterator<Item = f64>) -> f64 {
    1.0 - steps.fold(1.0, |p, s| p * (1.0 - s))
}

fn prepare_out(out: &Path) -> Result<()> {
    if out.exists() {
        let non_empty = std::fs::read_dir(out)
            .with_context(|| format!("cannot list {}", out.display()))?
            .next()
            .is_some();
        if non_empty {
            bail!(
                "--out {} is not empty: a benchmark is sealed once, choose a new folder",
                out.display()
            );
        }
    }
    for sub in ["cases", "key", "reports"] {
        std::fs::create_dir_all(out.join(sub))
            .with_context(|| format!("cannot create {}", out.join(sub).display()))?;
    }
    Ok(())
}

/// Generates one case: writes the case folder and the key; returns what the diagnosis may
/// know (the id) or why the case is skipped.
fn generate_case(out: &Path, d: &CaseDesign) -> Result<std::result::Result<Sealed, Skipped>> {
    let t0 = Instant::now();
    let g = match generate_with_strength(d) {
        Ok(g) => g,
        Err(s) => return Ok(Err(s)),
    };
    check_no_leak(d, &g.files)?;
    let dir = out.join("cases").join(&d.id);
    for (name, body) in &g.files {
        write_atomic(&dir.join(name), body.as_bytes())?;
    }
    let key = Key {
        format: "siwms-benchmark-key/1".into(),
        id: d.id.clone(),
        kind: d.kind,
        effects: d.effects.clone(),
        strength: g.strength,
        strength_by_channel: g.strength_by_channel,
        strength_source: g.strength_source.into(),
        bucket: if d.effects.is_empty() {
            "null".into()
        } else {
            score::bucket(g.strength).into()
        },
        truth_params: g.truth.into_iter().collect(),
        perturb_factors: d.perturb.clone(),
        noise_rms: d.noise_rms.clone(),
        noise_scale: d.noise_scale.clone(),
        runs: d.runs.clone(),
        generator_toml: d.gen_toml(true),
    };
    write_atomic(
        &out.join("key").join(format!("{}.json", d.id)),
        &serde_json::to_vec_pretty(&key)?,
    )?;
    Ok(Ok(Sealed {
        id: d.id.clone(),
        gen_wall_s: t0.elapsed().as_secs_f64(),
    }))
}

/// Diagnosis result of one case (no truth in here).
struct Diagnosed {
    id: String,
    wall_s: f64,
    error: Option<String>,
}

fn diagnose_case(pool: &rayon::ThreadPool, out: &Path, id: &str) -> Diagnosed {
    let t0 = Instant::now();
    let res = (|| -> Result<String> {
        let case = crate::diagnose_cmd::load_case(&out.join("cases").join(id))?;
        // A panic in the diagnosis is this case's failure, not the benchmark's.
        let d = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| diagnose(&case, &DiagnoseOptions::default()))
        }))
        .map_err(|p| {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            anyhow!("the diagnosis panicked: {msg}")
        })??;
        crate::diagnose_cmd::write_report(&out.join("reports").join(id), &d, t0, false)?;
        let first = d
            .report
            .effects
            .first()
            .map_or(String::new(), |e| format!(" ({})", e.id));
        Ok(format!("{}{first}", d.report.status))
    })();
    let wall_s = t0.elapsed().as_secs_f64();
    match res {
        Ok(s) => {
            eprintln!("benchmark: {id}: status {s} in {wall_s:.1} s");
            Diagnosed {
                id: id.into(),
                wall_s,
                error: None,
            }
        }
        Err(e) => {
            eprintln!("benchmark: {id}: diagnosis FAILED in {wall_s:.1} s: {e:#}");
            Diagnosed {
                id: id.into(),
                wall_s,
                error: Some(format!("{e:#}")),
            }
        }
    }
}

fn read_json(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))
}

fn diagnosis(a: DiagnosisBenchArgs) -> Result<()> {
    let t_all = Instant::now();
    let n = match (a.smoke, a.cases) {
        (true, Some(n)) if !(1..=3).contains(&n) => {
            bail!("--cases {n} with --smoke: the smoke subset has 1 to 3 cases")
        }
        (true, c) => c.unwrap_or(3),
        (false, Some(0)) => bail!("--cases must be at least 1"),
        (false, c) => c.unwrap_or(DEFAULT_CASES),
    };
    let mut designs = if a.smoke {
        design::smoke_design(n)
    } else {
        design::design(n, a.seed)
    };
    for (k, d) in designs.iter_mut().enumerate() {
        let rz = match a.roads {
            Roads::File => false,
            Roads::RoadZ => true,
            Roads::Mixed => k % 2 == 1,
        };
        if rz {
            d.road_output = "road_z".into();
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("cannot build the rayon thread pool (--threads)")?;
    let out = a.out.clone();
    prepare_out(&out)?;
    let meta = json!({
        "format": "siwms-benchmark/1",
        "benchmark": "diagnosis",
        "cases": n,
        "seed": a.seed,
        "smoke": a.smoke,
        "roads": match a.roads {
            Roads::File => "file",
            Roads::RoadZ => "road_z",
            Roads::Mixed => "mixed",
        },
        "threads": pool.current_num_threads(),
        "version": env!("CARGO_PKG_VERSION"),
    });
    write_atomic(
        &out.join("benchmark.json"),
        &serde_json::to_vec_pretty(&meta)?,
    )?;
    eprintln!(
        "benchmark diagnosis: {n} cases (seed {}{}), {} threads → {}",
        a.seed,
        if a.smoke { ", smoke" } else { "" },
        pool.current_num_threads(),
        out.display()
    );

    // 1-2. Generation (parallel over cases; each case is deterministic on its own).
    let t_gen = Instant::now();
    let generated: Vec<Result<std::result::Result<Sealed, Skipped>>> =
        pool.install(|| designs.par_iter().map(|d| generate_case(&out, d)).collect());
    let mut sealed = Vec::new();
    let mut skipped = Vec::new();
    for g in generated {
        match g? {
            Ok(s) => sealed.push(s),
            Err(s) => {
                eprintln!(
                    "benchmark: case {} SKIPPED ({}): {}",
                    s.id, s.reason, s.message
                );
                skipped.push(s);
            }
        }
    }
    let gen_wall = t_gen.elapsed().as_secs_f64();
    eprintln!(
        "benchmark: generated {} cases ({} skipped) in {gen_wall:.1} s",
        sealed.len(),
        skipped.len()
    );
    if sealed.is_empty() {
        bail!("no case could be generated: nothing to diagnose");
    }

    // 3. Sealing, before any diagnosis.
    let ids: Vec<String> = sealed.iter().map(|s| s.id.clone()).collect();
    let (sealed_text, digest) = seal(&out, &ids)?;
    println!(
        "answer key sealed: {} keys, sha256(key.sha256) = {digest}",
        ids.len()
    );

    // 4. Diagnosis, case after case, each on the whole pool. Only ids cross this line.
    let t_diag = Instant::now();
    let diagnosed: Vec<Diagnosed> = ids
        .iter()
        .enumerate()
        .map(|(k, id)| {
            eprintln!("benchmark: [{}/{}] diagnosing {id}", k + 1, ids.len());
            diagnose_case(&pool, &out, id)
        })
        .collect();
    let diag_wall = t_diag.elapsed().as_secs_f64();

    if a.test_tamper_key {
        let p = out.join("key").join(format!("{}.json", ids[0]));
        let mut bytes = std::fs::read(&p)?;
        bytes.extend_from_slice(b"\n");
        std::fs::write(&p, bytes)?;
        eprintln!("benchmark: test hook: altered {}", p.display());
    }

    // 5. Verification.
    verify(&out, &sealed_text)?;
    println!("answer key verified: all {} keys unchanged", ids.len());

    // 6. Scoring.
    let mut cases = Vec::new();
    let mut rows = Vec::new();
    for (s, dg) in sealed.iter().zip(&diagnosed) {
        let key_path = out.join("key").join(format!("{}.json", s.id));
        let key: Key = serde_json::from_value(read_json(&key_path)?)
            .with_context(|| format!("{} is not a benchmark key", key_path.display()))?;
        let truth = Truth {
            id: key.id.clone(),
            kind: key.kind.name().into(),
            effects: key.effects.iter().map(|e| e.id.clone()).collect(),
            strength: key.strength,
        };
        let mut outcome = match &dg.error {
            Some(_) => Outcome {
                status: "error".into(),
                wall_s: dg.wall_s,
                ..Outcome::default()
            },
            None => {
                let rp = out.join("reports").join(&dg.id).join("report.json");
                score::outcome_from_report(&read_json(&rp)?, dg.wall_s)
            }
        };
        if dg.error.is_none() {
            let case = crate::diagnose_cmd::load_case(&out.join("cases").join(&s.id))?;
            let first = outcome.effects.first().cloned();
            outcome.oracle_shrink = oracle_shrink(&case, &key, first.as_deref());
        }
        rows.push(json!({
            "id": key.id,
            "kind": truth.kind,
            "effects": key.effects,
            "strength": key.strength,
            "bucket": key.bucket,
            "status": outcome.status,
            "reported": outcome.effects,
            "ranking": outcome.ranking,
            "top1": score::top1(&truth, &outcome),
            "top3": score::top3(&truth, &outcome),
            "heldout_shrink": outcome.case_shrink,
            "first_effect_shrink": outcome.first_shrink,
            "heldout_shrink_above_noise": outcome.case_shrink_above_noise,
            "oracle_shrink": outcome.oracle_shrink,
            "diagnosis_wall_s": dg.wall_s,
            "generation_wall_s": s.gen_wall_s,
            "error": dg.error,
        }));
        cases.push((truth, outcome));
    }
    let summary = score::score(&cases);
    let table = score::table(&summary);
    let confusion = score::confusion_table(&summary);
    let mut sj = serde_json::to_value(&summary)?;
    sj["format"] = json!("siwms-benchmark-summary/1");
    sj["benchmark"] = meta;
    sj["key_digest_sha256"] = json!(digest);
    sj["skipped"] = serde_json::to_value(&skipped)?;
    sj["cases"] = json!(rows);
    sj["wall_s"] = json!({
        "generation": gen_wall,
        "diagnosis": diag_wall,
        "total": t_all.elapsed().as_secs_f64(),
    });
    let mut md = format!(
        "# Blind benchmark of the diagnosis\n\n{} cases diagnosed ({} skipped), seed {}{}, {} \
         threads. Answer key sealed before the diagnoses: sha256(key.sha256) = `{digest}`, \
         verified after them.\n\n## Targets\n\n{table}\n## Confusion (truth × first reported \
         effect or status)\n\n{confusion}\n",
        cases.len(),
        skipped.len(),
        a.seed,
        if a.smoke { " (smoke)" } else { "" },
        pool.current_num_threads(),
    );
    if !skipped.is_empty() {
        md.push_str("## Skipped cases\n\n| case | reason | message |\n|---|---|---|\n");
        for s in &skipped {
            md.push_str(&format!("| {} | {} | {} |\n", s.id, s.reason, s.message));
        }
        md.push('\n');
    }
    md.push_str(
        "## Cases\n\n| case | kind | truth | strength | status | ranking (first 3) | top-1 | \
         shrink | diagnosis s |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for ((t, o), r) in cases.iter().zip(&rows) {
        md.push_str(&format!(
            "| {} | {} | {} | {:.2} | {} | {} | {} | {} | {:.1} |\n",
            t.id,
            t.kind,
            score::true_label(t),
            t.strength,
            o.status,
            o.ranking
                .iter()
                .take(3)
                .cloned()
                .collect::<Vec<_>>()
                .join(", "),
            if r["top1"].as_bool() == Some(true) {
                "yes"
            } else {
                "no"
            },
            o.case_shrink.map_or("-".into(), |s| format!("{s:.3}")),
            o.wall_s
        ));
    }
    md.push_str(&format!(
        "\nWall time: generation {gen_wall:.1} s, diagnosis {diag_wall:.1} s, total {:.1} s.\n",
        t_all.elapsed().as_secs_f64()
    ));
    write_atomic(&out.join("summary.json"), &serde_json::to_vec_pretty(&sj)?)?;
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    println!("\n{table}\n{confusion}");
    println!(
        "benchmark diagnosis: {} cases in {:.1} s (generation {gen_wall:.1} s, diagnosis \
         {diag_wall:.1} s) → {}",
        cases.len(),
        t_all.elapsed().as_secs_f64(),
        out.join("summary.md").display()
    );

    // Broken (not inaccurate): exit non-zero.
    let broken: Vec<&Skipped> = skipped
        .iter()
        .filter(|s| s.reason != "unsupported_effect")
        .collect();
    if summary.n_errors > 0 || !broken.is_empty() {
        bail!(
            "{} diagnosis error(s) and {} generator error(s): see {}",
            summary.n_errors,
            broken.len(),
            out.join("summary.md").display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smoke_case() -> CaseDesign {
        design::smoke_design(2).pop().expect("two cases")
    }

    #[test]
    fn a_case_toml_that_names_an_effect_is_refused() {
        let d = smoke_case();
        let ok = format!(
            "format = \"siwms-measurement/1\"\nname = \"benchmark case {}\"\n",
            d.id
        );
        check_no_leak(&d, &[("case.toml".into(), ok.clone())]).unwrap();
        let leak = ok.replace("benchmark case", "brake_lag case");
        let e = check_no_leak(&d, &[("case.toml".into(), leak)]).unwrap_err();
        assert!(e.to_string().contains("brake_lag"), "{e}");
        let e = check_no_leak(&d, &[("case.toml".into(), ok.replace(&d.id, "x"))]).unwrap_err();
        assert!(e.to_string().contains("neutral"), "{e}");
        let e = check_no_leak(&d, &[("truth.txt".into(), String::new())]).unwrap_err();
        assert!(e.to_string().contains("truth.txt"), "{e}");
    }

    #[test]
    fn a_road_z_case_declares_only_the_class_and_records_the_road_in_time() {
        let mut d = smoke_case();
        assert!(!d.gen_toml(true).contains("road_output"));
        d.road_output = "road_z".into();
        let g = d.gen_toml(true);
        assert_eq!(g.matches("road_output = \"road_z\"").count(), d.runs.len());
        let cfg = siwms_core::diagnose::truth::GenConfig::from_toml_str(&g).unwrap();
        let out = siwms_core::diagnose::truth::generate(&cfg).unwrap();
        let case = &out.files[0].1;
        assert!(!case.contains("file = \"road_"), "{case}");
        assert!(!out.files.iter().any(|(n, _)| n.starts_with("road_")));
        for (n, csv) in out.files.iter().filter(|(n, _)| n.ends_with(".csv")) {
            assert!(csv.lines().next().unwrap().ends_with(",road_z"), "{n}");
        }
        check_no_leak(&d, &out.files).unwrap();
    }

    #[test]
    fn sha256_hex_matches_the_standard_test_vectors() {
        assert_eq!(
            hex(&Sha256::digest(b"")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            hex(&Sha256::digest(b"abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn verification_catches_a_changed_a_missing_and_an_extra_key() {
        let out = std::env::temp_dir().join(format!("siwms-bench-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(out.join("key")).unwrap();
        let ids = vec!["c000".to_string(), "c001".to_string()];
        for id in &ids {
            std::fs::write(
                out.join(format!("key/{id}.json")),
                format!("{{\"id\":\"{id}\"}}"),
            )
            .unwrap();
        }
        let (text, digest) = seal(&out, &ids).unwrap();
        assert_eq!(digest.len(), 64);
        verify(&out, &text).unwrap();
        std::fs::write(out.join("key/extra.json"), "{}").unwrap();
        assert!(verify(&out, &text)
            .unwrap_err()
            .to_string()
            .contains("appeared"));
        std::fs::remove_file(out.join("key/extra.json")).unwrap();
        std::fs::write(out.join("key/c001.json"), "{\"id\":\"c002\"}").unwrap();
        let e = verify(&out, &text).unwrap_err().to_string();
        assert!(
            e.contains("c001.json") && e.contains("changed after sealing"),
            "{e}"
        );
        std::fs::remove_file(out.join("key/c001.json")).unwrap();
        assert!(verify(&out, &text).is_err());
        let _ = std::fs::remove_dir_all(&out);
    }
}
