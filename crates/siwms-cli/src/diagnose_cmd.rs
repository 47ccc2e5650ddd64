//! `siwms-cli diagnose CASE --out DIR`: reads a case folder, runs the diagnosis, writes
//! `report.json`, `report.md` and the figures.

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use siwms_core::diagnose::reader::{read_case, Case};
use siwms_core::diagnose::sensors::OUTPUTS;
use siwms_core::diagnose::signal::welch_psd;
use siwms_core::diagnose::{diagnose, DiagnoseOptions, Diagnosis, PHASES};

/// The replay settings `diagnose` takes from its flags (None: the default).
#[derive(Debug, Clone, Copy, Default)]
pub struct ReplayFlags {
    /// `--window`: window length of the multiple shooting, s.
    pub window_s: Option<f64>,
    /// `--step`: RK4 step of the replay, s.
    pub step_s: Option<f64>,
}

/// Runs the diagnosis of `case_dir` into `out`; `replay` overrides the replay window and
/// step, `no_calibration` skips the nominal calibration and `no_effects` the effect tests
/// (part 2). Bad flags are refused before the case is read, naming the flag.
pub fn diagnose_cmd(
    case_dir: &Path,
    out: &Path,
    replay: ReplayFlags,
    no_calibration: bool,
    no_effects: bool,
) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut opts = DiagnoseOptions::default();
    if let Some(w) = replay.window_s {
        opts.replay.window_s = w;
    }
    if let Some(s) = replay.step_s {
        opts.replay.dt = s;
    }
    if let Err(e) = opts.replay.validate() {
        let flag = match &e {
            siwms_core::Error::OutOfRange { key, .. } if key == "replay.dt" => "--step: ",
            siwms_core::Error::OutOfRange { key, .. } if key == "replay.window_s" => "--window: ",
            _ => "",
        };
        return Err(anyhow!("{flag}{e}"));
    }
    let case = load_case(case_dir)?;
    if no_calibration {
        opts.calibrate.clear();
    }
    opts.test_effects = !no_effects;
    let d = diagnose(&case, &opts)?;
    write_report(out, &d, t0, true)?;
    eprintln!(
        "diagnose: status {} ({} runs, {} refused) in {:.1} s → {}",
        d.report.status,
        d.report.runs.len(),
        d.report.refused.len(),
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// Reads a case folder from disk (case.toml, the run CSVs and road files it names) and
/// prints the reader's issues; fails when case.toml or every run cannot be trusted. The one
/// loader of `diagnose` and `benchmark diagnosis`.
pub fn load_case(case_dir: &Path) -> Result<Case> {
    let case_toml = std::fs::read_to_string(case_dir.join("case.toml"))
        .with_context(|| format!("cannot read {}", case_dir.join("case.toml").display()))?;
    let mut load = |name: &str| std::fs::read_to_string(case_dir.join(name)).ok();
    let case = match read_case(&case_toml, &mut load) {
        Ok(c) => c,
        Err(issues) => {
            for i in &issues {
                eprintln!("{i}");
            }
            return Err(anyhow!(
                "{} cannot be trusted: nothing diagnosed",
                case_dir.join("case.toml").display()
            ));
        }
    };
    for i in &case.issues {
        eprintln!("{i}");
    }
    if case.runs.is_empty() {
        return Err(anyhow!(
            "no run of {} can be trusted: nothing diagnosed",
            case_dir.display()
        ));
    }
    Ok(case)
}

/// Writes `report.json` (with `wall_secs` measured from `t0`), `report.md` and, with
/// `with_figures`, the SVG figures into `out`; everything is prepared in memory first and
/// each file is written atomically.
pub fn write_report(
    out: &Path,
    d: &Diagnosis,
    t0: std::time::Instant,
    with_figures: bool,
) -> Result<()> {
    let mut files = Vec::new();
    let mut md = d.markdown.clone();
    if with_figures {
        md.push_str("\n## Figures\n\n");
        for (name, body) in figures(d)? {
            md.push_str(&format!("- ![{name}]({name})\n"));
            files.push((name, body));
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let mut json = serde_json::to_value(&d.report)?;
    json["wall_secs"] = serde_json::json!(wall);
    md.push_str(&format!("\nDiagnosis time: {wall:.1} s.\n"));
    files.push((
        "report.json".into(),
        serde_json::to_string_pretty(&json)?.into_bytes(),
    ));
    files.push(("report.md".into(), md.into_bytes()));
    crate::output::write_all_atomic(out, &files)
        .with_context(|| format!("writing the report to {}", out.display()))
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

const PHASE_COLORS: [RGBColor; 5] = [
    RGBColor(230, 230, 230),
    RGBColor(255, 210, 160),
    RGBColor(200, 220, 255),
    RGBColor(200, 255, 200),
    RGBColor(255, 200, 220),
];

/// The figures: residuals vs time (phases shaded) per run, PSD overlays per channel with
/// the band edges, and the index table.
fn figures(d: &Diagnosis) -> Result<Vec<(String, Vec<u8>)>> {
    let mut out = Vec::new();
    for s in &d.series {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (1200, 1000)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let chans: Vec<usize> = (0..OUTPUTS.len())
                .filter(|k| s.resid[*k].is_some())
                .collect();
            let areas = root.split_evenly((chans.len().max(1), 1));
            let t0 = s.t.first().copied().unwrap_or(0.0);
            let t1 = s.t.last().copied().unwrap_or(1.0).max(t0 + 1e-6);
            for (area, &k) in areas.iter().zip(&chans) {
                let r = s.resid[k].as_ref().expect("filtered");
                let m = r.iter().fold(1e-12f64, |a, v| a.max(v.abs())) * 1.1;
                let mut ch = ChartBuilder::on(area)
                    .caption(
                        format!("{} residual ({})", OUTPUTS[k], s.id),
                        ("sans-serif", 14),
                    )
                    .margin(4)
                    .x_label_area_size(20)
                    .y_label_area_size(60)
                    .build_cartesian_2d(t0..t1, -m..m)
                    .map_err(err)?;
                ch.configure_mesh().disable_mesh().draw().map_err(err)?;
                // Phases shaded.
                let mut i = 0;
                while i < s.t.len() {
                    let p = s.phase[i];
                    let mut j = i;
                    while j + 1 < s.t.len() && s.phase[j + 1] == p {
                        j += 1;
                    }
                    ch.draw_series(std::iter::once(Rectangle::new(
                        [(s.t[i], -m), (s.t[j], m)],
                        PHASE_COLORS[p].mix(0.5).filled(),
                    )))
                    .map_err(err)?;
                    i = j + 1;
                }
                ch.draw_series(LineSeries::new(
                    s.t.iter().zip(r).map(|(a, b)| (*a, *b)),
                    &BLUE,
                ))
                .map_err(err)?;
            }
            root.present().map_err(err)?;
        }
        out.push((format!("residual_{}.svg", s.id), svg.into_bytes()));
    }
    // PSD overlays (first run that has the channel), with the band edges.
    for (k, name) in OUTPUTS.iter().enumerate() {
        let Some(s) = d.series.iter().find(|s| s.resid[k].is_some()) else {
            continue;
        };
        let m = s.meas[k].as_ref().expect("resid implies meas");
        let (f, pm) = welch_psd(m, s.dt, 256);
        let (_, ps) = welch_psd(&s.sim[k], s.dt, 256);
        let (_, pr) = welch_psd(s.resid[k].as_ref().expect("some"), s.dt, 256);
        if f.len() < 3 {
            continue;
        }
        let lo = pm
            .iter()
            .chain(&ps)
            .chain(&pr)
            .skip(1)
            .fold(f64::INFINITY, |a, v| a.min(v.max(1e-30)))
            .log10();
        let hi = pm
            .iter()
            .chain(&ps)
            .fold(f64::NEG_INFINITY, |a, v| a.max(*v))
            .max(1e-30)
            .log10();
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (900, 500)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let fmax = f[f.len() - 1];
            let mut ch = ChartBuilder::on(&root)
                .caption(format!("PSD {name} ({}): measured (black), simulated (blue), residual (red); band edges", s.id), ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d((f[1]..fmax).log_scale(), (lo - 0.5)..(hi + 0.5))
                .map_err(err)?;
            ch.configure_mesh()
                .x_desc("Hz")
                .y_desc("log10 PSD")
                .draw()
                .map_err(err)?;
            for b in &d.report.bands {
                let x = b.hz[0].max(f[1]);
                ch.draw_series(LineSeries::new(
                    vec![(x, lo - 0.5), (x, hi + 0.5)],
                    &RGBColor(180, 180, 180),
                ))
                .map_err(err)?;
            }
            for (p, c) in [(&pm, BLACK), (&ps, BLUE), (&pr, RED)] {
                ch.draw_series(LineSeries::new(
                    f.iter()
                        .zip(p.iter())
                        .skip(1)
                        .map(|(a, b)| (*a, b.max(1e-30).log10())),
                    &c,
                ))
                .map_err(err)?;
            }
            root.present().map_err(err)?;
        }
        out.push((format!("psd_{name}.svg"), svg.into_bytes()));
    }
    // Index table (bars: simulated vs measured, ratio to measured).
    let idx = &d.report.gap_before.indexes;
    if !idx.is_empty() {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (700, 400)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let names: Vec<&String> = idx.keys().collect();
            let mut ch = ChartBuilder::on(&root)
                .caption(
                    "Indexes: simulated / measured (1 = agreement)",
                    ("sans-serif", 14),
                )
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..names.len() as f64, 0.0..2.0)
                .map_err(err)?;
            ch.configure_mesh()
                .x_labels(names.len())
                .x_label_formatter(&|x| {
                    names
                        .get(x.floor() as usize)
                        .map_or(String::new(), |s| s.to_uppercase())
                })
                .draw()
                .map_err(err)?;
            for (i, n) in names.iter().enumerate() {
                let p = idx[*n];
                let r = if p.measured != 0.0 {
                    (p.sim / p.measured).clamp(0.0, 2.0)
                } else {
                    0.0
                };
                ch.draw_series(std::iter::once(Rectangle::new(
                    [(i as f64 + 0.25, 0.0), (i as f64 + 0.75, r)],
                    BLUE.mix(0.6).filled(),
                )))
                .map_err(err)?;
            }
            root.present().map_err(err)?;
        }
        out.push(("indexes.svg".into(), svg.into_bytes()));
    }
    // Order map: log10 of E/E_noise per channel (rows) and wheel order (columns), with the
    // significance ratio as a red line.
    let om = &d.report.order_map;
    if !om.is_empty() {
        let chans: Vec<String> = {
            let mut v: Vec<String> = om.iter().map(|o| o.channel.clone()).collect();
            v.dedup();
            v
        };
        let orders: Vec<f64> = {
            let mut v: Vec<f64> = om.iter().map(|o| o.order).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (800, 420)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let n = (chans.len() * orders.len()) as f64;
            let y_max = om
                .iter()
                .map(|o| o.ratio_to_noise.max(1e-3).log10())
                .fold(2.0f64, f64::max)
                + 0.5;
            let mut ch = ChartBuilder::on(&root)
                .caption(
                    "Wheel orders: log10(E / E_noise) per channel (1x, 2x, 24x); red: significance",
                    ("sans-serif", 14),
                )
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..n, -1.0..y_max)
                .map_err(err)?;
            let labels: Vec<String> = chans
                .iter()
                .flat_map(|c| orders.iter().map(move |o| format!("{c} {o}x")))
                .collect();
            ch.configure_mesh()
                .x_labels(labels.len())
                .x_label_formatter(&|x| labels.get(x.floor() as usize).cloned().unwrap_or_default())
                .x_label_style(("sans-serif", 8))
                .draw()
                .map_err(err)?;
            for (i, o) in om.iter().enumerate() {
                let v = o.ratio_to_noise.max(1e-3).log10();
                let col = if o.significant { RED } else { BLUE };
                ch.draw_series(std::iter::once(Rectangle::new(
                    [
                        (i as f64 + 0.2, 0.0f64.min(v)),
                        (i as f64 + 0.8, v.max(0.0)),
                    ],
                    col.mix(0.6).filled(),
                )))
                .map_err(err)?;
            }
            let sig = d
                .report
                .replay
                .get("sig_ratio")
                .copied()
                .unwrap_or(16.0)
                .log10();
            ch.draw_series(LineSeries::new([(0.0, sig), (n, sig)], RED))
                .map_err(err)?;
            root.present().map_err(err)?;
        }
        out.push(("orders.svg".into(), svg.into_bytes()));
    }
    let _ = PHASES;
    Ok(out)
}
