//! `siwms-cli`: batch front end of the siwms simulator.
//!
//! Every command validates its input before it writes anything, and writes each output file
//! to a temporary name first, so an error never leaves a half-written file. Errors exit with
//! code 2 and a message that names the key, the value and the fix.

mod benchmark;
mod config_io;
mod diagnose_cmd;
mod figures;
mod make_case;
mod merge;
mod optimize;
mod output;
mod plot;
mod reproduce;
mod sensitivity;
mod sweep_io;
mod sweep_plot;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use siwms_core::params::{Config, ParamInfo};

/// siwms: the suspension-in-wheel-motor system (SIWMS) quarter-car simulator.
#[derive(Parser, Debug)]
#[command(name = "siwms-cli", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate one ABS braking run (default: the paper's baseline, 60 km/h, ISO-A, dry asphalt).
    Simulate(SimulateArgs),
    /// Generate an ISO 8608 road profile as an `x,z` CSV (readable back via scenario.road_file).
    Road(RoadArgs),
    /// Print the default parameter file (paper Table 2) with units, ranges and sources.
    Params,
    /// Reproduce the paper's Tables 3-4 and Figures 3 and 11, or sweep a UEMF parameter.
    Reproduce(reproduce::ReproduceArgs),
    /// The paper's TOPSIS optimisation of (k_sus, c_sus, k_bear, k_trt) on ISO-B cobblestone
    /// (no arguments: the embedded defaults; see docs/optimize.md).
    Optimize(optimize::OptimizeArgs),
    /// Sensitivity of the four indexes to (k_sus, c_sus, k_bear, k_trt): oat (Fig. 12),
    /// morris or sobol.
    Sensitivity(sensitivity::SensitivityArgs),
    /// Combine `--shard` output folders into one run (identical to a single-machine run).
    Merge(merge::MergeArgs),
    /// Diagnose the sim-to-real gap of a measurement case folder (docs/diagnosis.md).
    Diagnose(DiagnoseArgs),
    /// Generate a synthetic measurement case from a generator config (docs/diagnosis.md).
    MakeCase(MakeCaseArgs),
    /// Blind benchmarks: `benchmark diagnosis` scores `diagnose` on synthetic cases with a
    /// sealed answer key (docs/diagnosis.md, "Blind benchmark").
    Benchmark(benchmark::BenchmarkArgs),
}

#[derive(Args, Debug)]
struct DiagnoseArgs {
    /// Case folder (case.toml + run CSVs + road files).
    case: PathBuf,
    /// Output folder (report.json, report.md, figures).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Replay window length, s (default 0.2).
    #[arg(long)]
    window: Option<f64>,
    /// RK4 step of the replay, s (default 2e-4; never longer than one sample interval).
    #[arg(long, value_name = "S")]
    step: Option<f64>,
    /// Skip the nominal calibration.
    #[arg(long)]
    no_calibration: bool,
    /// Where the gap lies only (part 1): skip the effect tests, status `none` or
    /// `unexplained`; seconds instead of a minute.
    #[arg(long)]
    no_effects: bool,
}

#[derive(Args, Debug)]
struct MakeCaseArgs {
    /// Generator config (TOML).
    config: PathBuf,
    /// Output case folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// Options shared by every command that builds a configuration.
#[derive(Args, Debug, Clone, Default)]
pub struct ConfigArgs {
    /// TOML configuration file; absent keys take the defaults (see `siwms-cli params`).
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Override one parameter by its paper symbol, e.g. `--set vehicle.k_sus=2.6e4`
    /// or `--set scenario.road_class=B` (repeatable; applied after --config).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args, Debug)]
struct SimulateArgs {
    #[command(flatten)]
    cfg: ConfigArgs,
    /// Write metrics.json, trace.csv, config.toml and plots (PNG and SVG) into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print exactly one JSON object with the metrics to stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct RoadArgs {
    /// ISO 8608 class A..H.
    #[arg(long, default_value = "A")]
    class: String,
    /// Seed of the phase generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Profile length, m.
    #[arg(long, default_value_t = 100.0)]
    length: f64,
    /// Sampling interval, m.
    #[arg(long, default_value_t = 0.005)]
    ds: f64,
    /// Output CSV file.
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Road(a) => road(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Sensitivity(a) => sensitivity::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Diagnose(a) => {
            let replay = diagnose_cmd::ReplayFlags {
                window_s: a.window,
                step_s: a.step,
            };
            diagnose_cmd::diagnose_cmd(&a.case, &a.out, replay, a.no_calibration, a.no_effects)
        }
        Command::MakeCase(a) => make_case::make_case(&a.config, &a.out),
        Command::Benchmark(a) => benchmark::run(a),
        Command::Params => {
            print!("{}", params_file());
            Ok(())
        }
        Command::Reproduce(a) => reproduce::run(a),
    }
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let (cfg, road) = config_io::load(&a.cfg)?;
    let start = Instant::now();
    let out = siwms_core::simulate(&cfg, &road)?;
    let wall = start.elapsed().as_secs_f64();
    let summary = output::summary_json(&cfg, &out, wall);
    if let Some(dir) = &a.out {
        output::write_run(dir, &cfg, &out, &summary)
            .with_context(|| format!("writing results to {}", dir.display()))?;
        eprintln!(
            "wrote {}/{{metrics.json, trace.csv, config.toml, plots}}",
            dir.display()
        );
    }
    if a.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        output::print_metrics(&cfg, &out, wall);
    }
    Ok(())
}

fn road(a: RoadArgs) -> Result<()> {
    let mut cfg = Config::default();
    cfg.set("scenario.road_class", &a.class)?;
    cfg.scenario.road_seed = a.seed;
    cfg.road.length = a.length;
    cfg.road.ds = a.ds;
    cfg.validate()?;
    if matches!(cfg.scenario.road_class, siwms_core::params::RoadClass::Flat) {
        anyhow::bail!("--class must be an ISO 8608 class A..H (a flat road needs no file)");
    }
    let road = siwms_core::build_road(&cfg)?;
    output::write_atomic(&a.out, road.to_xz_csv().as_bytes())?;
    eprintln!(
        "wrote {} ({} points, class {}, seed {})",
        a.out.display(),
        road.len(),
        a.class,
        a.seed
    );
    Ok(())
}

/// The default configuration as TOML, each key annotated with unit, range and source.
fn params_file() -> String {
    let cfg = Config::default();
    let text = cfg.to_toml_string();
    let infos: Vec<(&str, &ParamInfo)> = Config::float_params();
    let mut out = String::from(
        "# siwms default parameters: the paper's Table 2 in SI (model_spec.md §3).\n# Every key can be set with --set GROUP.KEY=VALUE; paper symbols are accepted as aliases.\n",
    );
    let mut group = String::new();
    for line in text.lines() {
        if let Some(g) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            group = g.to_string();
            out.push('\n');
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let key = line.split('=').next().unwrap_or("").trim();
        match infos.iter().find(|(g, i)| *g == group && i.key == key) {
            Some((_, i)) => out.push_str(&format!(
                "{line:<40} # {} [{}] in [{}, {}]; paper `{}`; {}\n",
                i.doc.trim().trim_end_matches('.'),
                i.unit,
                i.min,
                i.max,
                i.symbol,
                i.source
            )),
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}
