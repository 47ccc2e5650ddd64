//! End-to-end tests of the diagnosis on small generated cases.

use super::reader::{read_case, Case};
use super::truth::{generate, GenConfig};
use super::*;

/// A small generator config: `effects` is TOML inserted under `[effects]`.
pub(crate) fn small_case_toml(effects: &str) -> String {
    format!(
        r#"
name = "test"
seed = 11
truth_dt = 1e-5
[perturb]
m_s = 1.04
k_sus = 0.94
c_sus = 1.08
mu_scale = 0.97
[sensors]
v_vehicle = {{ noise_rms = 0.01 }}
omega_wheel = {{ noise_rms = 0.03 }}
az_body = {{ noise_rms = 0.02, bandwidth_hz = 200.0 }}
ax_body = {{ noise_rms = 0.02, bandwidth_hz = 200.0 }}
Fz_tire = {{ noise_rms = 10.0 }}
z_susp = {{ noise_rms = 1e-4 }}
az_axle = {{ noise_rms = 0.1, bandwidth_hz = 400.0 }}
[effects]
{effects}
[[run]]
id = "b30_B"
v0_kmh = 30.0
road_class = "B"
road_seed = 3
[[run]]
id = "b40_B_wet"
v0_kmh = 40.0
surface = "wet_asphalt"
road_class = "B"
road_seed = 5
[[run]]
id = "c30_C"
manoeuvre = "constant_speed"
v0_kmh = 30.0
road_class = "C"
road_seed = 7
duration_s = 0.6
"#
    )
}

pub(crate) fn case_from(gen: &str) -> (Case, Vec<(String, f64)>) {
    generated_case(gen, |t| t.to_string())
}

/// [`case_from`] with every road file passed through `edit` (its CSV text) first.
pub(crate) fn case_from_roads(gen: &str, edit: impl Fn(&str) -> String) -> Case {
    generated_case(gen, edit).0
}

/// The case `gen` generates, its road files passed through `edit`, and the reality's truth.
fn generated_case(gen: &str, edit: impl Fn(&str) -> String) -> (Case, Vec<(String, f64)>) {
    generated_case_files(gen, |name, text| {
        if name.starts_with("road_") {
            edit(text)
        } else {
            text.to_string()
        }
    })
}

/// The case `gen` generates, every data file passed through `edit(name, text)` first, and the
/// reality's truth.
fn generated_case_files(
    gen: &str,
    edit: impl Fn(&str, &str) -> String,
) -> (Case, Vec<(String, f64)>) {
    let g = GenConfig::from_toml_str(gen).unwrap();
    let out = generate(&g).unwrap();
    let mut load = |name: &str| {
        out.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(n, t)| edit(n, t))
    };
    let case = read_case(&out.files[0].1, &mut load).unwrap();
    (case, out.truth)
}

/// A run CSV's text with `add` added to every value of column `col`.
fn add_to_column(text: &str, col: &str, add: f64) -> String {
    map_column(text, col, |x| x + add)
}

/// The case of generator config `file` with every run CSV rewritten by `f` (case.toml and the
/// road files as generated).
fn with_run_csvs(file: &str, f: impl Fn(&str) -> String) -> (Case, Vec<(String, f64)>) {
    generated_case_files(file, |name, text| {
        if name.starts_with("road_") || !name.ends_with(".csv") {
            text.to_string()
        } else {
            f(text)
        }
    })
}

/// The CSV text with `f` applied to every numeric field of column `col`.
fn map_column(text: &str, col: &str, mut f: impl FnMut(f64) -> f64) -> String {
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let Some(j) = header.split(',').position(|c| c == col) else {
        return text.to_string();
    };
    let mut out = format!("{header}\n");
    for l in lines {
        let f: Vec<String> = l
            .split(',')
            .enumerate()
            .map(|(i, v)| match (i == j, v.parse::<f64>()) {
                (true, Ok(x)) => format!("{}", f(x)),
                _ => v.to_string(),
            })
            .collect();
        out.push_str(&f.join(","));
        out.push('\n');
    }
    out
}

/// The CSV text with column `col` logged as a command held over each sample interval: every
/// sample the mean of its own and the next value, (u_k + u_k+1)/2 (the last one kept), so that
/// the signal is, to first order, that column held from one sample to the next
/// (`scripts/rewrite_case.py … heldcmd`).
fn hold_column(text: &str, col: &str) -> String {
    let mut u = Vec::new();
    map_column(text, col, |x| {
        u.push(x);
        x
    });
    let mut k = 0;
    map_column(text, col, |_| {
        let held = 0.5 * (u[k] + u[(k + 1).min(u.len() - 1)]);
        k += 1;
        held
    })
}

#[test]
fn a_held_column_is_the_mean_over_the_next_interval() {
    let text = "t,T_brake_cmd,x\n0,0,1\n0.001,2,1\n0.002,6,1\n";
    assert_eq!(
        hold_column(text, "T_brake_cmd"),
        "t,T_brake_cmd,x\n0,1,1\n0.001,4,1\n0.002,6,1\n"
    );
    assert_eq!(hold_column(text, "T_motor"), text);
}

/// The points of a road file's CSV text that `keep(x)`, and every `step`-th of them.
fn thin_road(text: &str, keep: impl Fn(f64) -> bool, step: usize) -> String {
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines
        .filter(|l| keep(l.split(',').next().unwrap().parse().unwrap()))
        .step_by(step)
    {
        out.push_str(l);
        out.push('\n');
    }
    out
}

fn print_report(r: &Report) {
    eprintln!("status {}", r.status);
    for c in r.gap_map.iter().take(8) {
        eprintln!(
            "{:12} {:12} {:15} share {:.3} ratio {:.1} sig {}",
            c.channel, c.band, c.phase, c.share, c.ratio_to_noise, c.significant
        );
    }
    for p in &r.calibration.params {
        eprintln!(
            "{} {} ± {} (nominal {})",
            p.key, p.estimate, p.sigma, p.nominal
        );
    }
    for (k, g) in &r.gap_before.per_channel {
        eprintln!("{k} nrmse {:.4}", g.nrmse);
    }
}

/// The replay's step (`ReplayOptions::dt`, 2e-4 s) is converged for the diagnosis: against
/// half the step, every output channel moves by a small fraction of its sensor noise (RMS over
/// each run of this small case; the replay floor compares with that refined model anyway), and
/// the step is never longer than one sample interval.
#[test]
fn the_replay_step_is_converged_below_the_sensor_noise() {
    let (c, _) = case_from(&small_case_toml(""));
    let o = replay::ReplayOptions::default();
    let (mut worst, mut worst_fine): (f64, f64) = (0.0, 0.0);
    for run in &c.runs {
        assert_eq!(o.step(run.t()), o.dt);
        let a = replay::replay(&c.config, run, &[], &o).unwrap();
        let b = replay::replay(&c.config, run, &[], &o.refined()).unwrap();
        let f = replay::replay(&c.config, run, &[], &o.refined().refined()).unwrap();
        for (k, ch) in sensors::OUTPUTS.iter().enumerate() {
            let noise = c.sensor(ch).noise_rms.expect("every channel has its noise");
            let rms = |x: &[f64], y: &[f64]| {
                let d2: f64 = x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum();
                (d2 / x.len() as f64).sqrt() / noise
            };
            let (r, r_fine) = (rms(&a.ch[k], &b.ch[k]), rms(&b.ch[k], &f.ch[k]));
            eprintln!(
                "{} {ch}: RMS(dt − dt/2) {r:.2e}, RMS(dt/2 − dt/4) {r_fine:.2e} × noise",
                run.id
            );
            worst = worst.max(r);
            worst_fine = worst_fine.max(r_fine);
        }
    }
    // Measured: 0.12 × noise at most (az_axle of the wet stop), 1.5 % of the noise energy
    // against the significance threshold of 16 × it. Halving the step again halves the
    // largest difference (0.063): first order, not RK4's fourth, because the road is linear
    // between its nodes and the elements see its slope step at every node they cross (a
    // right-hand side discontinuous every few mm of travel).
    assert!(worst < 0.25, "step not converged: {worst:.3} × noise");
    assert!(
        worst_fine < 0.7 * worst,
        "not converging: {worst_fine:.3e} against {worst:.3e}"
    );
    // At 10 kHz the step is one sample interval; the refined options halve it.
    let t: Vec<f64> = (0..100).map(|i| i as f64 * 1e-4).collect();
    assert!((o.step(&t) - 1e-4).abs() < 1e-15);
    assert!((o.refined().step(&t) - 0.5e-4).abs() < 1e-15);
}

/// The same null case with its roads as `road_z` columns (the declared road only its ISO
/// class) replays as well as with its road files: the column met at the time it was
/// measured, the initial state estimated (no road behind x = 0).
#[test]
fn a_road_measured_in_time_replays_as_well_as_its_road_file() {
    let file = small_case_toml("");
    let rz = file.replace("[[run]]", "[[run]]\nroad_output = \"road_z\"");
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let (cf, truth) = case_from(&file);
    let (cz, _) = case_from(&rz);
    assert!(cz.runs.iter().all(|r| r.road_in_time), "{:?}", cz.issues);
    let df = diagnose(&cf, &opts).unwrap();
    let dz = diagnose(&cz, &opts).unwrap();
    assert_eq!(dz.report.status, "none", "{:?}", dz.report.localisation);
    // Measured: az_axle 1.26× the file's NRMSE over these short runs (1.46× before the
    // column was resampled by its spline and the contact patch stretched over the body's
    // travel, `road_stretch`), every other channel 0.95–1.05×.
    let mut worse = Vec::new();
    for (ch, g) in &df.report.gap_before.per_channel {
        let z = dz.report.gap_before.per_channel[ch].nrmse;
        eprintln!("{ch}: NRMSE road file {:.4}, road_z {z:.4}", g.nrmse);
        let tol = if ch == "az_axle" { 1.35 } else { 1.15 };
        if z > tol * g.nrmse + 0.002 {
            worse.push(format!("{ch}: {z} against {}", g.nrmse));
        }
    }
    assert!(worse.is_empty(), "{worse:?}");
    for p in &dz.report.calibration.params {
        let key = p
            .key
            .strip_prefix("friction.c1_scale")
            .map_or(p.key.as_str(), |_| "mu_scale");
        let t = truth
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| *v)
            .unwrap();
        assert!(
            (p.estimate / t - 1.0).abs() < 0.02,
            "{}: {} against {t}",
            p.key,
            p.estimate
        );
    }
}

/// A vertical accelerometer's bias is a sensor offset, not a gap ([`OFFSET_FREE`]): the body
/// and the axle keep their ride height over a run, so no dynamics moves the mean of az_body
/// or az_axle. With biases of 0.1 m/s² (az_body, 5× its noise) and 0.3 m/s² (az_axle) on
/// every run of a null case the diagnosis is still `none`, and the two channels' NRMSE are
/// those of the unbiased case to within 2 %. (Compared absolutely, a 0.05 m/s² az_body bias
/// made two null cases of seed 2055 `unexplained` in az_body's lowest band, every phase.)
#[test]
fn vertical_accelerometer_biases_are_sensor_offsets_not_gaps() {
    let file = small_case_toml("");
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let (clean, _) = case_from(&file);
    let (biased, _) = with_run_csvs(&file, |text| {
        add_to_column(&add_to_column(text, "az_body", 0.1), "az_axle", 0.3)
    });
    let az = |c: &Case| c.runs[0].col("az_body").unwrap()[0];
    assert!((az(&biased) - az(&clean) - 0.1).abs() < 1e-9);
    let dc = diagnose(&clean, &opts).unwrap();
    let db = diagnose(&biased, &opts).unwrap();
    print_report(&db.report);
    assert_eq!(dc.report.status, "none", "{:?}", dc.report.localisation);
    assert_eq!(db.report.status, "none", "{:?}", db.report.localisation);
    for ch in ["az_body", "az_axle"] {
        let (c, b) = (
            dc.report.gap_before.per_channel[ch].nrmse,
            db.report.gap_before.per_channel[ch].nrmse,
        );
        assert!(
            (b / c - 1.0).abs() < 0.02,
            "{ch}: NRMSE {b} biased, {c} clean"
        );
    }
    // The biases are reported, each run's to within 10 % of its size.
    for (run, clean) in db.report.runs.iter().zip(&dc.report.runs) {
        for (ch, bias) in [("az_body", 0.1), ("az_axle", 0.3)] {
            let (b, c) = (run.offset[ch], clean.offset[ch]);
            eprintln!("{} {ch}: offset {b:.5} biased, {c:.5} clean", run.id);
            assert!((b - bias).abs() < 0.1 * bias, "{}: {ch} offset {b}", run.id);
            assert!(c.abs() < 0.1 * bias, "{}: {ch} offset {c} clean", run.id);
        }
    }
}

/// A brake command logged 15 % above the torque the caliper applies (a gain error, outside the
/// library) locks the replayed wheel within each replay window and the refined replay of the
/// floor with it, so that no gap-map cell reaches its ratio; the replay's runaway from the
/// measured wheel is then the gap (`Gap::runaway_share`, [`RUNAWAY_GAP_SHARE`]). The same
/// case as measured stays `none`, its replay losing the measured wheel in a few per cent of
/// the braking time at most.
#[test]
fn a_replay_that_cannot_follow_the_measured_wheel_is_a_gap() {
    let file = small_case_toml("");
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let (clean, _) = case_from(&file);
    let (gain, _) = with_run_csvs(&file, |text| map_column(text, "T_brake_cmd", |x| 1.15 * x));
    let dc = diagnose(&clean, &opts).unwrap();
    let dg = diagnose(&gain, &opts).unwrap();
    print_report(&dg.report);
    let share = |d: &Diagnosis| d.report.gap_before.runaway_share;
    eprintln!(
        "runaway share: {:.3} clean, {:.3} gain",
        share(&dc),
        share(&dg)
    );
    assert_eq!(dc.report.status, "none", "{:?}", dc.report.localisation);
    assert!(share(&dc) < 0.05, "{}", share(&dc));
    assert!(share(&dg) > 2.0 * RUNAWAY_GAP_SHARE, "{}", share(&dg));
    assert_eq!(dg.report.status, "unexplained");
    let cell = dg
        .report
        .localisation
        .iter()
        .find(|c| c.band == RUNAWAY_BAND)
        .expect("the runaway cell");
    assert_eq!(cell.channel, "omega_wheel");
    assert!(cell.significant && (cell.share - share(&dg)).abs() < 1e-12);
    // Every braking run carries it; the constant-speed run has no braking time.
    for r in dg.report.runs.iter().filter(|r| r.braking_s > 0.0) {
        assert!(
            cell.by_run[&r.id] > RUNAWAY_GAP_SHARE,
            "{}: {:?}",
            r.id,
            cell.by_run
        );
    }
}

/// The braking time and its runaway part count the samples of the brake onset and the ABS
/// phases whose slip departure exceeds 0.1, and the gap is added only above
/// [`RUNAWAY_GAP_SHARE`], in the phase with the most runaway time.
#[test]
fn the_runaway_time_counts_braking_samples_whose_slip_departs_beyond_a_tenth() {
    let t: Vec<f64> = (0..10).map(|i| i as f64 * 0.01).collect();
    // cruise, onset, 4 × high speed, 4 × low speed
    let phase = [0, 1, 2, 2, 2, 2, 3, 3, 3, 3];
    let v = [10.0; 10];
    let w_m = [30.0; 10];
    // Departures r_t·|Δω|/v with r_t = 0.3: 0.3 (cruise, not braking), 0, 0.09, 0.15, …
    let w_r = [20.0, 30.0, 27.0, 25.0, 25.0, 30.0, 20.0, 20.0, 20.0, 30.0];
    let (b, r) = replay_runaway_s(&t, &phase, &v, &w_m, &w_r, 0.3);
    assert!((b - 0.09).abs() < 1e-12, "{b}");
    assert!((r["abs_high_speed"] - 0.02).abs() < 1e-12, "{r:?}");
    assert!((r["abs_low_speed"] - 0.03).abs() < 1e-12, "{r:?}");
    assert!(!r.contains_key("cruise") && !r.contains_key("brake_onset"));
    let summary = |runaway_s: BTreeMap<String, f64>| RunSummary {
        id: "r".into(),
        manoeuvre: Manoeuvre::AbsBraking,
        n: 10,
        dt: 0.01,
        phase_s: BTreeMap::new(),
        skew_s: BTreeMap::new(),
        indexes: BTreeMap::new(),
        compared_in_time: true,
        gaps: vec![],
        braking_s: b,
        runaway_s,
        offset: BTreeMap::new(),
    };
    let s = [summary(r)];
    assert!((runaway_share(s.iter()) - 5.0 / 9.0).abs() < 1e-12);
    let mut loc = vec![];
    add_runaway_gap(&mut loc, runaway_share(s.iter()), s.iter(), 500.0);
    assert_eq!(loc.len(), 1);
    assert_eq!(
        (loc[0].band.as_str(), loc[0].phase.as_str()),
        (RUNAWAY_BAND, "abs_low_speed")
    );
    // A fifth of the braking time is not a gap.
    let small = [summary(BTreeMap::from([(
        "abs_low_speed".to_string(),
        0.2 * b,
    )]))];
    let mut none = vec![];
    add_runaway_gap(&mut none, runaway_share(small.iter()), small.iter(), 500.0);
    assert!(none.is_empty());
}

/// A road known only by its ISO class is replayed flat, and the road drives every channel of
/// the run: such a run is read, warned about at its `road` key, and not compared in time. A
/// case of such runs alone is `none` with nothing compared (before: `unexplained` in ω and
/// ax_body, 100× their noise, on a null case), and in a mixed case the other runs are
/// diagnosed exactly as without it.
#[test]
fn a_road_known_only_by_its_class_is_not_compared_in_time() {
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let all = small_case_toml("").replace("[[run]]", "[[run]]\nroad_output = \"class\"");
    let (ca, _) = case_from(&all);
    assert_eq!(ca.runs.len(), 3, "{:?}", ca.issues);
    let warned: Vec<&reader::Issue> = ca
        .issues
        .iter()
        .filter(|i| i.code == "W_ROAD_CLASS_ONLY")
        .collect();
    assert_eq!(warned.len(), 3, "{:?}", ca.issues);
    assert!(warned
        .iter()
        .all(|i| i.file == "case.toml" && i.line > 0 && i.message.contains("road_z")));
    let da = diagnose(&ca, &opts).unwrap();
    assert_eq!(da.report.status, "none", "{:?}", da.report.localisation);
    assert!(da.report.runs.iter().all(|r| !r.compared_in_time));
    assert!(da.report.calibration.params.is_empty());
    assert!(da.report.gap_before.per_channel.is_empty());
    assert!(da.markdown.contains("No run was compared in time"));
    // Mixed: the first run by class only, the others with their road files.
    let mixed = small_case_toml("").replacen("[[run]]", "[[run]]\nroad_output = \"class\"", 1);
    let (cm, _) = case_from(&mixed);
    let mut without = cm.clone();
    without.runs.remove(0);
    let dm = diagnose(&cm, &opts).unwrap();
    let dw = diagnose(&without, &opts).unwrap();
    assert!(!dm.report.runs[0].compared_in_time && dm.report.runs[1].compared_in_time);
    assert_eq!(
        dm.report.calibration.training_runs,
        dw.report.calibration.training_runs
    );
    assert_eq!(dm.report.status, dw.report.status);
    for (ch, g) in &dw.report.gap_before.per_channel {
        let m = &dm.report.gap_before.per_channel[ch];
        assert_eq!((m.n, m.nrmse), (g.n, g.nrmse), "{ch}");
    }
}

/// Road files that begin at the contact point (no history for the pre-roll): the initial
/// state is fitted, and the first `UNSETTLED_SKIP_S` of the vertical channels, where the
/// tyre belt and the bearing still ring, are not compared. The null case stays `none`, with
/// every channel's NRMSE close to that with the road history.
#[test]
fn road_files_without_history_settle_and_skip_the_first_instants() {
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let gen = small_case_toml("");
    let full = case_from_roads(&gen, |t| t.to_string());
    let cut = case_from_roads(&gen, |t| thin_road(t, |x| x >= 0.0, 1));
    assert!(cut.runs.iter().all(lacks_road_history));
    assert!(!full.runs.iter().any(lacks_road_history));
    let df = diagnose(&full, &opts).unwrap();
    let dc = diagnose(&cut, &opts).unwrap();
    assert_eq!(dc.report.status, "none", "{:?}", dc.report.localisation);
    let mut worse = Vec::new();
    for (ch, g) in &df.report.gap_before.per_channel {
        let c = dc.report.gap_before.per_channel[ch].nrmse;
        eprintln!("{ch}: NRMSE with history {:.4}, without {c:.4}", g.nrmse);
        if c > 1.25 * g.nrmse + 0.002 {
            worse.push(format!("{ch}: {c} against {}", g.nrmse));
        }
    }
    assert!(worse.is_empty(), "{worse:?}");
}

/// A road file ten times coarser than the generator's (5 cm at 8–11 m/s and 1 kHz): the
/// vertical channels are compared below the band it resolves (`N_ROAD_COARSE`), and the
/// null case stays `none`.
#[test]
fn a_coarse_road_file_is_compared_in_the_band_it_resolves() {
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let gen = small_case_toml("");
    let coarse = case_from_roads(&gen, |t| thin_road(t, |_| true, 10));
    for run in &coarse.runs {
        let dx = run.road_spacing_m().unwrap();
        assert!((dx - 0.05).abs() < 0.006, "{dx}");
        let f = run.road_band_hz().unwrap();
        let expect = reader::ROAD_BAND_FRACTION * run.v_max() / (2.0 * dx);
        assert!((f - expect).abs() < 1e-9 && f < 0.5 * 450.0, "{f}");
    }
    let notices = coarse
        .issues
        .iter()
        .filter(|i| i.code == "N_ROAD_COARSE")
        .count();
    assert_eq!(notices, coarse.runs.len());
    let d = diagnose(&coarse, &opts).unwrap();
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    // The generator's own files (5 mm) resolve the whole band.
    let (fine, _) = case_from(&gen);
    assert!(fine.runs.iter().all(|r| r.road_band_hz().is_none()));
    assert!(fine.issues.iter().all(|i| i.code != "N_ROAD_COARSE"));
}

/// Why a bearing clearance at a few times the noise is not named (docs/diagnosis.md §12, "Why
/// bearing clearances were missed"): the truth's Hertzian contact, its secant stiffness k_bear
/// at the static load, is about the static point a bearing 1.5 δ₀/(δ₀ − c) times stiffer, and
/// a stiffer bearing (the nominal challenger k_bear, §8 step 4) explains its high-band residual
/// about as well as the clearance itself. The library's own contact at the truth's values
/// removes most of the az_axle residual above the wheel hop; the best k_bear factor removes
/// most of that again.
#[test]
fn a_hertzian_clearance_replays_as_a_stiffer_bearing() {
    let gen = "name = \"t\"\nseed = 5\ntruth_dt = 1e-5\nsample_rate_hz = 1000.0\n\
         [sensors]\naz_axle = { noise_rms = 0.01 }\n\
         [effects]\nbearing_clearance = { clearance_m = 3e-5 }\n\
         [[run]]\nid = \"c50\"\nmanoeuvre = \"constant_speed\"\nv0_kmh = 50.0\n\
         road_class = \"C\"\nroad_seed = 7\nduration_s = 0.6\n";
    let (case, _) = case_from(gen);
    let opts = DiagnoseOptions {
        calibrate: vec![],
        ..Default::default()
    };
    let run = &case.runs[0];
    let az = sensors::output_index("az_axle").unwrap();
    let dt = median_dt(run.t());
    let f_lo = bands(&case.config, dt)
        .iter()
        .find(|b| b.name == "tyre_belt")
        .map(|b| b.hz[0])
        .unwrap();
    // Energy of the az_axle residual above the wheel hop (tyre belt and bearing bands).
    let high = |factors: &[(replay::CalParam, f64)], effects: &[effects::EffectValue]| {
        let a = analyse_run_with(&case, run, 0, factors, effects, &opts, None).unwrap();
        let r = a.series.resid[az].as_ref().unwrap();
        signal::energy(&signal::bandpass(r, dt, f_lo, 0.5 / dt))
    };
    let nominal = high(&[], &[]);
    let contact = effects::EffectValue {
        id: effects::EffectId::BearingClearance,
        values: vec![3e-5, 0.02, 1.5],
        per_run: vec![vec![]],
    };
    let library = high(&[], &[contact]);
    let stiffer = [1.3, 1.5, 1.7, 1.9, 2.2]
        .iter()
        .map(|f| high(&[(replay::CalParam::KBear, *f)], &[]))
        .fold(f64::INFINITY, f64::min);
    eprintln!("az_axle high-band residual: nominal {nominal:.4e}, library contact {library:.4e}, best k_bear {stiffer:.4e}");
    // The library form reproduces the truth's effect ...
    assert!(library < 0.4 * nominal, "{library} {nominal}");
    // ... and a stiffer bearing removes at least 70 % of what it removes.
    assert!(nominal - stiffer > 0.7 * (nominal - library), "{stiffer}");
}

/// Diagnostic experiment: the reality without perturbation (`TDT`, `WIN` env overrides).
#[test]
#[ignore]
fn exp_consistency() {
    let mut g = small_case_toml("");
    g = g.replace(
        "m_s = 1.04\nk_sus = 0.94\nc_sus = 1.08\nmu_scale = 0.97\n",
        "",
    );
    g = g.replace(
        "truth_dt = 1e-5",
        &std::env::var("TDT").unwrap_or("truth_dt = 1e-5\ntruth_n_tr = 20".into()),
    );
    let (case, _) = case_from(&g);
    let mut o = DiagnoseOptions {
        calibrate: vec![],
        ..Default::default()
    };
    o.replay.window_s = std::env::var("WIN").map_or(0.2, |w| w.parse().unwrap());
    let d = diagnose(&case, &o).unwrap();
    print_report(&d.report);
    for a in &d.report.runs {
        eprintln!("{} {:?} {:?}", a.id, a.phase_s, a.skew_s);
    }
    for s in &d.series {
        for k in 0..7 {
            if let (Some(r), Some(m)) = (&s.resid[k], &s.meas[k]) {
                let ph0: Vec<usize> = (0..r.len()).filter(|i| s.phase[*i] == 0).collect();
                let e = |ix: &[usize], x: &[f64]| {
                    let mu = ix.iter().map(|i| x[*i]).sum::<f64>() / ix.len().max(1) as f64;
                    ix.iter().map(|i| (x[*i] - mu).powi(2)).sum::<f64>()
                };
                let all: Vec<usize> = (0..r.len()).collect();
                eprintln!(
                    "{} {} nrmse all {:.3} cruise {:.3}",
                    s.id,
                    OUTPUTS[k],
                    (energy(r) / e(&all, m)).sqrt(),
                    (ph0.iter().map(|i| r[*i] * r[*i]).sum::<f64>() / e(&ph0, m)).sqrt()
                );
            }
        }
    }
    let s = &d.series[0];
    for i in (296..330).step_by(2) {
        let m = |k: usize| s.meas[k].as_ref().unwrap()[i];
        eprintln!(
            "{:.3} v {:.4} {:.4} w {:.3} {:.3} ax {:.3} {:.3} az {:.3} {:.3}",
            s.t[i],
            m(0),
            s.sim[0][i],
            m(1),
            s.sim[1][i],
            m(3),
            s.sim[3][i],
            m(2),
            s.sim[2][i]
        );
    }
}

/// The bad-data catalogue (docs/diagnosis.md §Bad data): each case gives its documented code.
mod bad_data {
    use super::super::reader::{read_case, Case, Issue, RunRoad, Severity};

    const CASE: &str = r#"format = "siwms-measurement/1"
name = "bad"
[[run]]
id = "r1"
file = "r1.csv"
manoeuvre = "abs_braking"
v0_mps = 16.7
surface = "dry_asphalt"
road = { file = "road_a.csv" }
"#;

    fn good_csv() -> String {
        let mut s = String::from("t,v_vehicle,omega_wheel,az_body,ax_body,T_brake_cmd\n");
        for i in 0..100 {
            s.push_str(&format!(
                "{},{},{},0.1,-0.2,{}\n",
                i as f64 * 1e-3,
                16.7,
                52.9,
                0.0
            ));
        }
        s
    }

    const ROAD: &str = "x,z\n-10,0\n0,0.001\n50,0\n";

    /// `CASE` with the run's road `road` (a TOML inline table) instead of `road_a.csv`.
    fn with_road(road: &str) -> String {
        CASE.replace(
            "road = { file = \"road_a.csv\" }",
            &format!("road = {road}"),
        )
    }

    /// A road every 5 mm from −10 m to 50 m: fine enough for the sampling (no notice).
    fn fine_road() -> String {
        let mut s = String::from("x,z\n");
        for k in 0..=12_000 {
            let x = -10.0 + 5e-3 * k as f64;
            s.push_str(&format!("{x},{}\n", 1e-3 * (0.7 * x).sin()));
        }
        s
    }

    fn read(case: &str, csv: Option<String>, road: Option<&str>) -> Result<Case, Vec<Issue>> {
        let mut load = |n: &str| match n {
            "r1.csv" => csv.clone(),
            "road_a.csv" => road.map(str::to_string),
            _ => None,
        };
        read_case(case, &mut load)
    }

    /// The error codes of run r1 (or of the case, if case.toml is refused).
    fn codes(case: &str, csv: Option<String>, road: Option<&str>) -> (Vec<&'static str>, bool) {
        match read(case, csv, road) {
            Ok(c) => (
                c.issues.iter().map(|i| i.code).collect(),
                c.runs.is_empty() && c.refused.len() == 1,
            ),
            Err(v) => (v.iter().map(|i| i.code).collect(), true),
        }
    }

    fn expect(code: &str, case: &str, csv: Option<String>, road: Option<&str>) -> Issue {
        let issues = match read(case, csv.clone(), road) {
            Ok(c) => c.issues,
            Err(v) => v,
        };
        let (c, refused) = codes(case, csv, road);
        assert!(c.contains(&code), "expected {code}, got {c:?}");
        let i = issues.into_iter().find(|i| i.code == code).expect("found");
        if i.severity == Severity::Error {
            assert!(refused, "{code} must refuse the run");
        }
        i
    }

    fn edit_line(csv: &str, line: usize, f: impl Fn(&str) -> String) -> String {
        csv.lines()
            .enumerate()
            .map(|(k, l)| if k + 1 == line { f(l) } else { l.to_string() })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    }

    #[test]
    fn the_good_case_reads_without_issues() {
        let road = fine_road();
        let c = read(CASE, Some(good_csv()), Some(&road)).unwrap();
        assert_eq!(c.runs.len(), 1);
        assert!(c.issues.is_empty(), "{:?}", c.issues);
        // The three-point road is read too, and its spacing (10 m, 50 m) noticed.
        let c = read(CASE, Some(good_csv()), Some(ROAD)).unwrap();
        let codes: Vec<&str> = c.issues.iter().map(|i| i.code).collect();
        assert_eq!(codes, ["N_ROAD_COARSE"]);
        assert_eq!((c.issues[0].line, c.issues[0].column), (9, 8));
        assert!(
            c.issues[0].message.contains("below 0.0835 Hz"),
            "{}",
            c.issues[0].message
        );
    }

    /// A UTF-8 byte-order mark (spreadsheet exports) before case.toml, a run file or a road
    /// file is not part of the first name, and CRLF line ends are line ends.
    #[test]
    fn a_byte_order_mark_and_crlf_line_ends_are_read() {
        let bom = |t: &str| format!("\u{feff}{t}");
        let crlf = |t: &str| t.replace('\n', "\r\n");
        let road = fine_road();
        let plain = read(CASE, Some(good_csv()), Some(&road)).unwrap();
        for (case, csv, road) in [
            (bom(CASE), bom(&good_csv()), bom(&road)),
            (crlf(CASE), crlf(&good_csv()), crlf(&road)),
        ] {
            let c = read(&case, Some(csv), Some(&road)).unwrap();
            assert!(c.issues.is_empty(), "{:?}", c.issues);
            assert_eq!(c.runs.len(), 1);
            assert_eq!(c.runs[0].columns, plain.runs[0].columns);
            assert_eq!(c.runs[0].road, plain.runs[0].road);
        }
    }

    #[test]
    fn missing_required_column() {
        let csv = good_csv().replace(
            "t,v_vehicle,omega_wheel,az_body,ax_body,T_brake_cmd",
            "t,v_vehicle,omega_wheel,az_body,ax_body,T_brake",
        );
        let i = expect("E_MISSING_COLUMN", CASE, Some(csv), Some(ROAD));
        assert_eq!((i.file.as_str(), i.line), ("r1.csv", 1));
        assert!(i.message.contains("T_brake_cmd"));
    }

    #[test]
    fn nan_value() {
        let csv = edit_line(&good_csv(), 10, |l| l.replacen("0.1", "NaN", 1));
        let i = expect("E_NOT_FINITE", CASE, Some(csv), Some(ROAD));
        assert_eq!((i.line, i.column), (10, l_col(&good_csv(), 10, 3)));
    }

    fn l_col(csv: &str, line: usize, field: usize) -> usize {
        let l = csv.lines().nth(line - 1).unwrap();
        l.split(',')
            .take(field)
            .map(|f| f.chars().count() + 1)
            .sum::<usize>()
            + 1
    }

    #[test]
    fn non_numeric_field() {
        let csv = edit_line(&good_csv(), 20, |l| l.replacen("-0.2", "abc", 1));
        let i = expect("E_NOT_NUMERIC", CASE, Some(csv), Some(ROAD));
        assert_eq!((i.line, i.column), (20, l_col(&good_csv(), 20, 4)));
    }

    #[test]
    fn time_going_backwards() {
        let csv = edit_line(&good_csv(), 30, |l| l.replacen("0.028", "0.01", 1));
        let i = expect("E_TIME_BACKWARDS", CASE, Some(csv), Some(ROAD));
        assert_eq!(i.line, 30);
    }

    #[test]
    fn duplicated_timestamp() {
        let csv = edit_line(&good_csv(), 30, |l| l.replacen("0.028", "0.027", 1));
        let i = expect("E_TIME_DUPLICATE", CASE, Some(csv), Some(ROAD));
        assert_eq!(i.line, 30);
    }

    #[test]
    fn gap_is_reported_not_interpolated() {
        let csv: String = good_csv()
            .lines()
            .enumerate()
            .filter(|(k, _)| !(40..50).contains(k))
            .map(|(_, l)| format!("{l}\n"))
            .collect();
        let c = read(CASE, Some(csv), Some(ROAD)).unwrap();
        assert_eq!(c.runs.len(), 1, "a gap does not refuse the run");
        let i = c
            .issues
            .iter()
            .find(|i| i.code == "W_GAP")
            .expect("gap reported");
        assert_eq!(i.line, 41);
        assert_eq!(c.runs[0].gaps.len(), 1);
        assert_eq!(c.runs[0].t().len(), 90, "no sample invented");
    }

    #[test]
    fn empty_file() {
        let i = expect("E_EMPTY_FILE", CASE, Some(String::new()), Some(ROAD));
        assert_eq!(i.file, "r1.csv");
    }

    #[test]
    fn header_only() {
        expect(
            "E_NO_DATA",
            CASE,
            Some("t,v_vehicle,omega_wheel,az_body,ax_body,T_brake_cmd\n".into()),
            Some(ROAD),
        );
    }

    #[test]
    fn acceleration_beyond_200() {
        let csv = edit_line(&good_csv(), 50, |l| l.replacen("0.1", "981.0", 1));
        let i = expect("E_UNIT_ACCEL", CASE, Some(csv), Some(ROAD));
        assert_eq!((i.line, i.column), (50, 4));
    }

    #[test]
    fn speed_in_kmh() {
        let csv = good_csv().replace(",16.7,", ",60.1,");
        let i = expect("E_UNIT_SPEED_KMH", CASE, Some(csv), Some(ROAD));
        assert_eq!((i.line, i.column), (2, 2));
    }

    #[test]
    fn wheel_speed_in_rpm() {
        let csv = good_csv().replace(",52.9,", ",505.0,");
        expect("E_UNIT_OMEGA_RPM", CASE, Some(csv), Some(ROAD));
    }

    #[test]
    fn unknown_surface() {
        let case = CASE.replace("dry_asphalt", "gravel");
        let i = expect("E_UNKNOWN_SURFACE", &case, Some(good_csv()), Some(ROAD));
        assert_eq!((i.file.as_str(), i.line), ("case.toml", 8));
    }

    #[test]
    fn missing_run_file() {
        let i = expect("E_RUN_FILE_MISSING", CASE, None, Some(ROAD));
        assert_eq!((i.file.as_str(), i.line), ("case.toml", 5));
    }

    #[test]
    fn bad_format_string_refuses_the_case() {
        let case = CASE.replace("siwms-measurement/1", "siwms-measurement/2");
        let e = read(&case, Some(good_csv()), Some(ROAD)).unwrap_err();
        assert_eq!(e[0].code, "E_FORMAT");
        assert_eq!((e[0].line, e[0].column), (1, 10));
    }

    #[test]
    fn unknown_manoeuvre() {
        let case = CASE.replace("abs_braking", "slalom");
        let i = expect("E_UNKNOWN_MANOEUVRE", &case, Some(good_csv()), Some(ROAD));
        assert_eq!(i.line, 6);
    }

    #[test]
    fn road_file_not_increasing() {
        let i = expect(
            "E_ROAD_NOT_INCREASING",
            CASE,
            Some(good_csv()),
            Some("x,z\n0,0\n1,0\n0.5,0\n"),
        );
        assert_eq!((i.file.as_str(), i.line), ("road_a.csv", 4));
    }

    #[test]
    fn missing_road_file() {
        expect("E_ROAD_FILE_MISSING", CASE, Some(good_csv()), None);
    }

    #[test]
    fn extra_column_is_ignored_with_a_notice() {
        let csv = with_column("temp_C", |_| "21".into());
        let c = read(CASE, Some(csv), Some(ROAD)).unwrap();
        assert_eq!(c.runs.len(), 1);
        let i = c
            .issues
            .iter()
            .find(|i| i.code == "N_EXTRA_COLUMN")
            .unwrap();
        assert_eq!((i.line, i.column), (1, 53));
    }

    /// `good_csv` with one more column `name` whose value on data line k is `f(k)`.
    fn with_column(name: &str, f: impl Fn(usize) -> String) -> String {
        good_csv()
            .lines()
            .enumerate()
            .map(|(k, l)| {
                if k == 0 {
                    format!("{l},{name}\n")
                } else {
                    format!("{l},{}\n", f(k - 1))
                }
            })
            .collect()
    }

    #[test]
    fn an_optional_column_without_values_is_absent_with_a_warning() {
        let c = read(
            CASE,
            Some(with_column("az_axle", |_| String::new())),
            Some(ROAD),
        )
        .unwrap();
        assert_eq!(c.runs.len(), 1, "the run is kept: {:?}", c.issues);
        assert!(c.runs[0].col("az_axle").is_none());
        let i = c
            .issues
            .iter()
            .find(|i| i.code == "W_COLUMN_EMPTY")
            .unwrap();
        assert_eq!(i.severity, Severity::Warning);
        assert!(i.message.contains("az_axle"), "{}", i.message);
        // A required column without values still refuses the run.
        let csv = good_csv()
            .lines()
            .enumerate()
            .map(|(k, l)| {
                if k == 0 {
                    format!("{l}\n")
                } else {
                    let f: Vec<&str> = l.split(',').collect();
                    format!("{},{},{},,{},{}\n", f[0], f[1], f[2], f[4], f[5])
                }
            })
            .collect::<String>();
        expect("E_COLUMN_EMPTY", CASE, Some(csv), Some(ROAD));
    }

    /// 100 samples at 16.7 m/s travel 1.65 m. A profile that ends at 1.2 m covers the body
    /// up to 0.95 m (`ROAD_END_MARGIN_M` = 0.25 m): 57 samples, the rest cut with a warning at
    /// the `road` key (line 9); one that ends at 0.9 m leaves 39 samples, fewer than 50, and the run
    /// is refused.
    #[test]
    fn a_road_file_shorter_than_the_run_cuts_the_run_or_refuses_it() {
        let c = read(CASE, Some(good_csv()), Some("x,z\n-10,0\n0,0.001\n1.2,0\n")).unwrap();
        assert_eq!(c.runs.len(), 1, "{:?}", c.issues);
        assert_eq!(c.runs[0].t().len(), 57);
        assert!(c.runs[0].columns.iter().flatten().all(|x| x.len() == 57));
        let i = c.issues.iter().find(|i| i.code == "W_ROAD_SHORT").unwrap();
        assert_eq!(
            (i.file.as_str(), i.line, i.severity),
            ("case.toml", 9, Severity::Warning)
        );
        assert!(
            i.message.contains("1.20 m") && i.message.contains("t = 0.057 s"),
            "{}",
            i.message
        );
        let i = expect(
            "E_ROAD_TOO_SHORT_FOR_RUN",
            CASE,
            Some(good_csv()),
            Some("x,z\n-10,0\n0,0.001\n0.9,0\n"),
        );
        assert_eq!(i.line, 9);
        // A profile that covers the run leaves it whole and says nothing.
        let c = read(CASE, Some(good_csv()), Some(ROAD)).unwrap();
        assert_eq!(c.runs[0].t().len(), 100);
        assert!(c.issues.iter().all(|i| i.code != "W_ROAD_SHORT"));
    }

    #[test]
    fn a_road_known_only_by_its_class_is_read_with_a_warning_at_its_road_key() {
        let case = with_road("{ iso_class = \"C\" }");
        let c = read(&case, Some(good_csv()), None).unwrap();
        assert_eq!(c.runs.len(), 1);
        let i = c
            .issues
            .iter()
            .find(|i| i.code == "W_ROAD_CLASS_ONLY")
            .unwrap();
        assert_eq!((i.line, i.severity), (9, Severity::Warning));
        assert!(
            i.message.contains("class C") && i.message.contains("road_z"),
            "{}",
            i.message
        );
        // With a seed the profile is known: no warning.
        let seeded = case.replace("iso_class = \"C\"", "iso_class = \"C\", seed = 4");
        let c = read(&seeded, Some(good_csv()), None).unwrap();
        assert!(c.issues.iter().all(|i| i.code != "W_ROAD_CLASS_ONLY"));
    }

    #[test]
    fn a_road_measured_in_time_becomes_the_profile_over_the_travel() {
        let case = with_road("{ iso_class = \"B\" }");
        // 16.7 m/s at 1 kHz: 16.7 mm of travel per sample; the elevation a ramp in x.
        let csv = with_column("road_z", |k| format!("{}", 1e-3 * (k as f64 * 16.7e-3)));
        let c = read(&case, Some(csv), None).unwrap();
        let run = &c.runs[0];
        assert!(run.road_in_time);
        let RunRoad::Measured { x, z, file, .. } = &run.road else {
            panic!("expected a measured road, got {:?}", run.road);
        };
        assert_eq!(file, "r1.csv:road_z");
        // Resampled every 16.7/5 = 3.34 mm (≤ ROAD_Z_RESAMPLE_SPACING_M) between the 100
        // samples; the spline of a ramp is the ramp, and every fifth point is a sample's.
        assert_eq!(x.len(), 99 * 5 + 1);
        for (xi, zi) in x.iter().zip(z) {
            assert!((zi - 1e-3 * xi).abs() < 1e-12, "z {zi} at x {xi}");
        }
        for k in 0..100 {
            assert!(
                (x[5 * k] - k as f64 * 16.7e-3).abs() < 1e-9,
                "sample {k} at {}",
                x[5 * k]
            );
        }
        assert!(x
            .windows(2)
            .all(|w| (w[1] - w[0] - 16.7e-3 / 5.0).abs() < 1e-9));
        let i = c
            .issues
            .iter()
            .find(|i| i.code == "N_ROAD_FROM_ROAD_Z")
            .unwrap();
        assert!(i.message.contains("ISO class B"), "{}", i.message);
        // A road file takes precedence over the column.
        let csv = with_column("road_z", |_| "0.5".into());
        let c = read(CASE, Some(csv), Some(ROAD)).unwrap();
        assert!(!c.runs[0].road_in_time);
        assert!(matches!(&c.runs[0].road, RunRoad::Measured { file, .. } if file == "road_a.csv"));
    }

    #[test]
    fn a_road_over_travel_is_strictly_increasing_and_skips_standstill() {
        use super::super::reader::{road_over_travel, ROAD_Z_MIN_SPACING_M};
        // Forward, a stop with noise going backwards, then forward again.
        let x = [0.0, 0.01, 0.02, 0.0201, 0.0199, 0.0202, 0.03, 0.04];
        let z = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let (xs, zs) = road_over_travel(&x, &z).unwrap();
        assert_eq!(xs, vec![0.0, 0.01, 0.02, 0.03, 0.04]);
        assert_eq!(zs, vec![0.0, 1.0, 2.0, 6.0, 7.0]);
        assert!(xs.windows(2).all(|w| w[1] - w[0] >= ROAD_Z_MIN_SPACING_M));
        assert!(road_over_travel(&[0.0, 0.001], &[0.0, 0.0]).is_none());
    }

    #[test]
    fn wrong_field_count() {
        let csv = edit_line(&good_csv(), 15, |l| format!("{l},1"));
        let i = expect("E_FIELD_COUNT", CASE, Some(csv), Some(ROAD));
        assert_eq!(i.line, 15);
    }

    #[test]
    fn duplicate_run_id_and_case_syntax() {
        let case = format!("{CASE}\n[[run]]\nid = \"r1\"\nfile = \"r1.csv\"\nmanoeuvre = \"abs_braking\"\nv0_mps = 16.7\n");
        let c = read(&case, Some(good_csv()), Some(ROAD)).unwrap();
        assert_eq!((c.runs.len(), c.refused.len()), (1, 1));
        assert!(c
            .issues
            .iter()
            .any(|i| i.code == "E_DUPLICATE_RUN_ID" && i.line == 12));
        let e = read("format = \"siwms-measurement/1\"\n[[run]\n", None, None).unwrap_err();
        assert_eq!(e[0].code, "E_CASE_SYNTAX");
        assert_eq!(e[0].line, 2);
    }

    #[test]
    fn too_short() {
        let csv: String = good_csv()
            .lines()
            .take(20)
            .map(|l| format!("{l}\n"))
            .collect();
        expect("E_TOO_SHORT", CASE, Some(csv), Some(ROAD));
    }
}

fn top_significant(r: &Report) -> &Localisation {
    r.localisation.first().expect("something significant")
}

#[cfg(feature = "calibrate")]
fn cell(channel: &str) -> Localisation {
    Localisation {
        channel: channel.into(),
        band_hz: [4.0, 20.0],
        band: "wheel_hop".into(),
        phase: "abs_low_speed".into(),
        share: 0.2,
        ratio_to_noise: 50.0,
        ratio_weighted: 50.0,
        rel_to_signal: 0.5,
        by_run: BTreeMap::new(),
        significant: true,
    }
}

#[cfg(feature = "calibrate")]
fn accepted(id: &str) -> EffectEntry {
    EffectEntry {
        id: id.into(),
        params: BTreeMap::new(),
        heldout_shrink: 0.5,
        affected_channels: vec![],
        evidence: BTreeMap::new(),
        accepted: Some(true),
        step: Some(0),
        confounded_with: vec![],
        discriminate: None,
    }
}

#[cfg(feature = "calibrate")]
fn part2(effects: &[&str], remaining: &[&str]) -> Part2 {
    let e: Vec<EffectEntry> = effects.iter().map(|id| accepted(id)).collect();
    Part2 {
        status: "effect".into(),
        effects: e
            .iter()
            .map(|x| EffectEntry {
                accepted: None,
                ..x.clone()
            })
            .collect(),
        candidates: e,
        screening: BTreeMap::new(),
        screening_own: BTreeMap::new(),
        gap_after: Gap {
            per_channel: BTreeMap::new(),
            indexes: BTreeMap::new(),
            runaway_share: 0.0,
            cells: vec![],
        },
        remaining: remaining.iter().map(|c| cell(c)).collect(),
        basin_moves: vec![],
    }
}

#[cfg(feature = "calibrate")]
#[test]
fn a_sensor_effect_that_leaves_a_gap_in_another_sensor_is_withdrawn() {
    // The tone ring changes only omega_wheel: a gap left in ax_body lies in the plant.
    let mut p = part2(&["wheel_speed_quantization"], &["omega_wheel", "ax_body"]);
    // …unless the two residuals are unrelated.
    assert!(!sensor_reach_check(&mut p.clone(), |_, _| 0.1, |_| true));
    assert!(sensor_reach_check(&mut p, |_, _| 0.9, |_| true));
    assert!(p.effects.is_empty());
    assert_eq!(p.status, "unexplained");
    assert_eq!(p.candidates[0].accepted, Some(false));
    assert!(p.candidates[0]
        .evidence
        .contains_key("plant_gap_share_outside_reach"));
}

#[cfg(feature = "calibrate")]
#[test]
fn a_gap_in_another_sensor_that_the_joint_fit_made_keeps_the_sensor_effect() {
    // Seed-2065 c014: ax_body was clean in the nominal gap map; the tone ring's joint fit left
    // it at 8x the noise, coherent with omega_wheel. That is the fit's trade, not a plant force.
    let mut p = part2(&["wheel_speed_quantization"], &["omega_wheel", "ax_body"]);
    let in_null = |c: &Localisation| c.channel != "ax_body";
    assert!(!sensor_reach_check(&mut p, |_, _| 0.9, in_null));
    assert_eq!(p.effects.len(), 1);
    assert_eq!(p.candidates[0].accepted, Some(true));
    assert!(
        p.candidates[0]
            .confounded_with
            .iter()
            .any(|m| m.contains("ax_body") && m.contains("nominal model did not have")),
        "{:?}",
        p.candidates[0].confounded_with
    );
    // The order and runaway criteria do not ask the nominal map.
    let mut p = part2(&["wheel_speed_quantization"], &[]);
    p.remaining = vec![Localisation {
        band: "order_2x".into(),
        band_hz: [1.6, 16.0],
        ..cell("omega_wheel")
    }];
    assert!(sensor_reach_check(&mut p, |_, _| 0.0, |_| false));
}

#[cfg(feature = "calibrate")]
#[test]
fn a_sensor_effect_whose_gap_stays_in_its_own_sensor_is_kept() {
    let mut p = part2(&["wheel_speed_quantization"], &["omega_wheel"]);
    assert!(!sensor_reach_check(&mut p, |_, _| 0.9, |_| true));
    assert_eq!(p.effects.len(), 1);
    // accel_lowpass reaches az_body and ax_body.
    let mut p = part2(&["accel_lowpass"], &["ax_body", "az_body"]);
    assert!(!sensor_reach_check(&mut p, |_, _| 0.9, |_| true));
}

#[cfg(feature = "calibrate")]
#[test]
fn a_sensor_effect_that_leaves_a_wheel_order_in_its_own_sensor_is_withdrawn() {
    // Seed-2059 c005: a 6.5 % brake-torque ripple at order 2, named as a tone ring that took
    // 17 % of omega_wheel's error above the noise and left the order. A tone ring or an
    // accelerometer filter cannot make content locked to the wheel angle: whatever the
    // coherence with the other sensors, the order is the plant's.
    let order = |ch: &str| Localisation {
        band: "order_2x".into(),
        band_hz: [1.6, 16.0],
        ..cell(ch)
    };
    for (effect, ch) in [
        ("wheel_speed_quantization", "omega_wheel"),
        ("accel_lowpass", "ax_body"),
    ] {
        let mut p = part2(&[effect], &[]);
        p.remaining = vec![cell(ch), order(ch)];
        assert!(sensor_reach_check(&mut p, |_, _| 0.0, |_| true), "{effect}");
        assert_eq!(p.status, "unexplained");
        assert!(p.effects.is_empty());
        let c = &p.candidates[0];
        assert_eq!(c.accepted, Some(false));
        assert!(c.evidence.contains_key("plant_order_gap_share_of_residual"));
        assert!(!c.evidence.contains_key("plant_gap_share_outside_reach"));
        assert!(
            c.confounded_with
                .iter()
                .any(|m| m.contains(&format!("{ch} at wheel order_2x"))),
            "{:?}",
            c.confounded_with
        );
    }
    // A plant effect may have left the order (an eccentricity missed beside a brake lag):
    // nothing is withdrawn.
    let mut p = part2(&["brake_lag", "wheel_speed_quantization"], &[]);
    p.remaining = vec![order("omega_wheel")];
    assert!(!sensor_reach_check(&mut p, |_, _| 0.0, |_| true));
    assert_eq!(p.effects.len(), 2);
}

#[cfg(feature = "calibrate")]
#[test]
fn a_plant_effect_among_the_accepted_keeps_the_sensor_effect() {
    // brake_lag acts on the plant: the ax_body gap may be its imperfect form.
    let mut p = part2(
        &["brake_lag", "wheel_speed_quantization"],
        &["ax_body", "omega_wheel"],
    );
    assert!(!sensor_reach_check(&mut p, |_, _| 0.9, |_| true));
    assert_eq!(p.effects.len(), 2);
}

#[cfg(feature = "calibrate")]
#[test]
fn pooled_cross_correlation_finds_a_delayed_copy_and_not_independent_noise() {
    let mut g = sensors::Gaussian::new(3);
    let mut rec = |n: usize| -> Vec<f64> { (0..n).map(|_| g.sample()).collect() };
    // y is x delayed by 12 samples, in two records: |ρ| ≈ 1 at lag 12.
    let pairs: Vec<(Vec<f64>, Vec<f64>)> = (0..2)
        .map(|_| {
            let x = rec(3000);
            let mut y = vec![0.0; 12];
            y.extend_from_slice(&x[..3000 - 12]);
            (x, y)
        })
        .collect();
    let r = pooled_max_xcorr(&pairs, 50);
    assert!(r > 0.99, "{r}");
    // Independent white noise, 6000 samples: the maximum of 101 lags of |N(0, 1/6000)| stays
    // below 5/√6000 ≈ 0.065.
    let pairs: Vec<(Vec<f64>, Vec<f64>)> = (0..2).map(|_| (rec(3000), rec(3000))).collect();
    let r = pooled_max_xcorr(&pairs, 50);
    assert!(r < 0.065, "{r}");
    assert!(r < REACH_COHERENCE);
}

/// The benchmark's null case seed-2030 c010 (its generator TOML) with a rotor 8 % heavier and a
/// stator 8 % lighter than nominal.
const HEAVIER_ROTOR_NULL: &str = r#"
name = "heavier rotor"
seed = 1850875027
sample_rate_hz = 1000.0
truth_dt = 1e-5
t_cruise = 0.3

[perturb]
"vehicle.m_mr" = 1.08
"vehicle.m_ms" = 0.92
c_sus = 0.9342978299455554
k_sus = 1.0183125438827618
m_s = 0.9333744612211662
mu_scale = 0.9599119294370184

[sensors]
v_vehicle = { noise_rms = 0.00832553401305826 }
omega_wheel = { noise_rms = 0.03511695780472211 }
az_body = { noise_rms = 0.019119260775571096, bandwidth_hz = 200.0 }
ax_body = { noise_rms = 0.024230190481505286, bandwidth_hz = 200.0 }
Fz_tire = { noise_rms = 17.948674930722653 }
z_susp = { noise_rms = 9.830127399759187e-5 }
az_axle = { noise_rms = 0.13843226399671546, bandwidth_hz = 400.0 }

[effects]

[[run]]
id = "r0_b49_C_dry"
manoeuvre = "abs_braking"
v0_kmh = 49.3
surface = "dry_asphalt"
road_class = "C"
road_seed = 1314285507
motor_on = false
duration_s = 1.0
noise_seed = 0

[[run]]
id = "r1_b49_C_dry"
manoeuvre = "abs_braking"
v0_kmh = 49.3
surface = "dry_asphalt"
road_class = "C"
road_seed = 1314285507
motor_on = false
duration_s = 1.0
noise_seed = 1

[[run]]
id = "r2_c51_B"
manoeuvre = "constant_speed"
v0_kmh = 51.3
surface = "wet_asphalt"
road_class = "B"
road_seed = 461508661
motor_on = false
duration_s = 1.0
noise_seed = 0

[[run]]
id = "r3_b52_B_cement"
manoeuvre = "abs_braking"
v0_kmh = 52.3
surface = "dry_cement"
road_class = "B"
road_seed = 179277424
motor_on = false
duration_s = 1.0
noise_seed = 0
"#;

/// Seed-2030 benchmark case c033 (a development case): the full SRM UEMF at 1.07 × the paper's
/// force on the one motor-on run of five, 1.6× the az_axle noise.
const UEMF_CASE: &str = r#"name = "uemf 1.07"
seed = 1457157719
sample_rate_hz = 1000.0
truth_dt = 1e-5
t_cruise = 0.3

[perturb]
c_sus = 1.030470175673066
k_sus = 0.9943932278820323
m_s = 0.9598006516777366
mu_scale = 0.9752365574093459

[sensors]
v_vehicle = { noise_rms = 0.005247528774112215 }
omega_wheel = { noise_rms = 0.04501058145770229 }
az_body = { noise_rms = 0.028729128219666663, bandwidth_hz = 200.0 }
ax_body = { noise_rms = 0.022648953990895646, bandwidth_hz = 200.0 }
Fz_tire = { noise_rms = 6.916755166541597 }
z_susp = { noise_rms = 0.00012385610206043675 }
az_axle = { noise_rms = 0.0631263474712757, bandwidth_hz = 400.0 }

[effects]
uemf = { scale = 1.065181639550003 }

[[run]]
id = "r0_b48_B_cement"
manoeuvre = "abs_braking"
v0_kmh = 48.3
surface = "dry_cement"
road_class = "B"
road_seed = 1048408893
motor_on = false
duration_s = 1.0
noise_seed = 0

[[run]]
id = "r1_b48_B_cement"
manoeuvre = "abs_braking"
v0_kmh = 48.3
surface = "dry_cement"
road_class = "B"
road_seed = 1048408893
motor_on = false
duration_s = 1.0
noise_seed = 1

[[run]]
id = "r2_c43_B"
manoeuvre = "constant_speed"
v0_kmh = 42.5
surface = "wet_asphalt"
road_class = "B"
road_seed = 525894643
motor_on = false
duration_s = 1.0
noise_seed = 0

[[run]]
id = "r3_d43_C"
manoeuvre = "coast_down"
v0_kmh = 43.0
surface = "wet_asphalt"
road_class = "C"
road_seed = 1393854956
motor_on = false
duration_s = 1.0
noise_seed = 0

[[run]]
id = "r4_b48_B_dry_m"
manoeuvre = "abs_braking"
v0_kmh = 47.5
surface = "dry_asphalt"
road_class = "B"
road_seed = 1101785886
motor_on = true
duration_s = 1.0
noise_seed = 0
"#;

/// One 1.6 s ABS stop from 60 km/h with a pure once-per-revolution imbalance (no second
/// harmonic), no parameter perturbation and little noise.
const IMBALANCE_STOP: &str = r#"name = "imbalance stop"
seed = 5
truth_dt = 1e-5

[sensors]
v_vehicle = { noise_rms = 0.002 }
omega_wheel = { noise_rms = 0.005 }
az_body = { noise_rms = 0.005, bandwidth_hz = 200.0 }
ax_body = { noise_rms = 0.005, bandwidth_hz = 200.0 }
Fz_tire = { noise_rms = 1.0 }
z_susp = { noise_rms = 1e-5 }
az_axle = { noise_rms = 0.01, bandwidth_hz = 400.0 }

[effects]
static_eccentricity = { m_e_kgm = 0.03, second_harmonic = 0.0 }

[[run]]
id = "b60_B"
manoeuvre = "abs_braking"
v0_kmh = 60.0
road_class = "B"
road_seed = 21
duration_s = 1.6
"#;

#[test]
fn the_imbalance_keeps_its_phase_over_a_whole_stop() {
    // The imbalance force turns with the rotor angle. The replay restarts ω from the
    // measurements every window, and its own angle drifts by each window's open-loop ω error;
    // the imbalance takes the measured angle ∫ω dt instead, and the pre-roll turns it in the
    // phase the run continues with. At the truth's m_e and the best of 16 phases (±11°, up to
    // 4 % of the signal left) the library form must explain the imbalance's signal in az_axle
    // and Fz in the first third of the stop and in the last. Before, the pre-roll's imbalance
    // at the state's own angle left 52 % of the first third (measured: 0.03 and 0.095 now).
    let (case, _) = case_from(IMBALANCE_STOP);
    let opts = DiagnoseOptions::default();
    let run = &case.runs[0];
    let n = run.t().len();
    let thirds = |effects: &[effects::EffectValue]| -> [f64; 2] {
        let a = analyse_run_with(&case, run, 0, &[], effects, &opts, None).unwrap();
        let mut e = [0.0; 2];
        for (ch, sigma) in [("az_axle", 0.01), ("Fz_tire", 1.0)] {
            let r = a.series.resid[sensors::output_index(ch).unwrap()]
                .as_ref()
                .unwrap();
            let m = r.len().min(n);
            let w = |x: &[f64]| x.iter().map(|v| (v / sigma).powi(2)).sum::<f64>();
            e[0] += w(&r[..m / 3]);
            e[1] += w(&r[2 * m / 3..m]);
        }
        e
    };
    let e0 = thirds(&[]);
    let best = (0..16)
        .map(|k| {
            thirds(&[effects::EffectValue {
                id: effects::EffectId::StaticEccentricity,
                values: vec![0.03],
                per_run: vec![vec![k as f64 * core::f64::consts::TAU / 16.0]],
            }])
        })
        .min_by(|a, b| (a[0] + a[1]).total_cmp(&(b[0] + b[1])))
        .unwrap();
    eprintln!("without {e0:?}, with the best phase {best:?}");
    for (part, tol) in [(0, 0.1), (1, 0.15)] {
        assert!(
            best[part] < tol * e0[part],
            "third {part}: {} of {}",
            best[part],
            e0[part]
        );
    }
}

mod long;

/// The two poolings of a gap-map cell: both stay near 1 under the null whatever the runs'
/// floors and never reach the significance ratio on noise alone; a gap of similar energy in
/// every run that large-floor runs dilute below 16× in Σ E_r / Σ E_f (seed-2049 c008: 3.8×
/// pooled) is found by the inverse-floor pooling; and a gap at one test condition alone — one
/// run (a regenerated null of the seed-2049 c005 design: 204× in its one motor-on run, 0.1× in
/// the others) or two repeats of it (one of the seed-2047 c007 design: 48× and 63× in the two
/// repeats, 0.2× in the third run) — is left to the floor-weighted pooling.
#[test]
fn a_gap_diluted_by_runs_with_a_large_floor_is_found_by_the_inverse_floor_pooling() {
    let floors = [1.0e3, 1.0e3, 10.0, 10.0];
    let sig = DiagnoseOptions::default().sig_ratio;
    // Null: each run's residual energy is its floor times χ²_n / n (n = 200 samples).
    let n = 200;
    let mut g = sensors::Gaussian::new(2049);
    let (mut sum_p, mut sum_w, mut max_both) = (0.0, 0.0, 0.0f64);
    let draws = 2000;
    for _ in 0..draws {
        let runs: Vec<(f64, f64, usize)> = floors
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let chi2: f64 = (0..n).map(|_| g.sample().powi(2)).sum();
                (f * chi2 / n as f64, *f, i)
            })
            .collect();
        let (p, w) = pooled_ratios(&runs);
        sum_p += p;
        sum_w += w;
        max_both = max_both.max(p).max(w);
    }
    // χ²_200/200 has sd 0.1: the pooled mean is 1 ± 0.002 over 2000 draws; leaving out the
    // largest of four (expected 1 + 0.1 × 1.03, the mean of the largest of four normals) leaves
    // the weighted mean at (4 − 1.103) / 3 = 0.966.
    let (mp, mw) = (sum_p / draws as f64, sum_w / draws as f64);
    assert!((mp - 1.0).abs() < 0.01, "pooled mean under the null {mp}");
    assert!(
        (mw - 0.966).abs() < 0.01,
        "weighted mean under the null {mw}"
    );
    assert!(max_both < 2.0, "largest null ratio {max_both}");
    // A gap of 50× the small floor in every run: E_r = E_f + 500; the two large-floor runs
    // repeat one condition (seed-2049 c008's dry pair).
    let cond = [0, 0, 1, 2];
    let runs: Vec<(f64, f64, usize)> = floors
        .iter()
        .zip(cond)
        .map(|(f, c)| (f + 500.0, *f, c))
        .collect();
    let (p, w) = pooled_ratios(&runs);
    assert!((p - 4020.0 / 2020.0).abs() < 1e-12, "pooled {p}");
    assert!((w - (1.5 + 51.0) / 2.0).abs() < 1e-12, "weighted {w}");
    assert!(p < sig && w > sig);
    // One run alone: not the weighted pooling's to find.
    let runs = [
        (100.0, 1.0e3, 0),
        (100.0, 1.0e3, 1),
        (0.0, 10.0, 2),
        (2040.0, 10.0, 3),
    ];
    let (p, w) = pooled_ratios(&runs);
    assert!(p < sig && w < sig, "{p} {w}");
    // Two repeats of one condition: one piece of evidence (as separate conditions they would
    // decide: the mean without the largest of 48, 63 and 0.2 is 24).
    let runs = [(480.0, 10.0, 0), (630.0, 10.0, 0), (2.0, 10.0, 1)];
    let (p, w) = pooled_ratios(&runs);
    assert!(p > sig && w < sig, "{p} {w}");
    let runs = [(480.0, 1.0e3, 0), (630.0, 10.0, 0), (2.0, 10.0, 1)];
    assert!(pooled_ratios(&runs).1 < sig);
    let runs = [(480.0, 10.0, 0), (630.0, 10.0, 1), (2.0, 10.0, 2)];
    assert!(pooled_ratios(&runs).1 > sig);
    // A gap of twice the floor in the large-floor runs only stays below the threshold both ways.
    let runs = [
        (2.0e3, 1.0e3, 0),
        (2.0e3, 1.0e3, 1),
        (10.0, 10.0, 2),
        (10.0, 10.0, 3),
    ];
    let (p, w) = pooled_ratios(&runs);
    assert!(p < sig && w < sig, "{p} {w}");
    assert_eq!(pooled_ratios(&[(2040.0, 10.0, 0)]), (204.0, 0.0));
    assert_eq!(pooled_ratios(&[]), (0.0, 0.0));
}

/// Repeats of a test condition: same manoeuvre, surface, motor state and kind of road (flat, ISO
/// class, measured), speeds within 2 %; anything else is another condition.
#[test]
fn runs_that_repeat_a_test_condition_are_grouped() {
    let toml = r#"
format = "siwms-measurement/1"
name = "conditions"
[[run]]
id = "b50"
file = "b50.csv"
manoeuvre = "abs_braking"
v0_mps = 13.9
surface = "dry_asphalt"
road = { iso_class = "B" }
"#;
    let csv: String = std::iter::once("t,v_vehicle,omega_wheel,az_body,ax_body,T_brake_cmd".into())
        .chain((0..200).map(|i| format!("{},13.9,46.3,0,0,0", i as f64 * 1e-3)))
        .collect::<Vec<String>>()
        .join("\n");
    let case = read_case(toml, &mut |_: &str| Some(csv.clone())).expect("case");
    let base = case.runs[0].clone();
    let mut rep = base.clone();
    rep.id = "repeat".into();
    rep.v0_mps *= 1.015;
    let mut faster = base.clone();
    faster.v0_mps *= 1.05;
    let mut motor = base.clone();
    motor.motor_on = !base.motor_on;
    let mut wet = base.clone();
    wet.friction.c1 *= 0.7;
    let mut road = base.clone();
    road.road = reader::RunRoad::Flat;
    assert!(same_condition(&base, &rep));
    for other in [&faster, &motor, &wet, &road] {
        assert!(!same_condition(&base, other));
    }
    let runs = [&base, &faster, &rep, &motor, &wet, &road];
    assert_eq!(conditions(&runs), vec![0, 1, 0, 2, 3, 4]);
    // Profiles measured in time are one kind of road, unless both runs declared ISO classes
    // beside their road_z columns and the classes differ (seed-2061 c011).
    use crate::road::IsoClass;
    let measured = |class: Option<IsoClass>| {
        let mut r = base.clone();
        r.road = reader::RunRoad::Measured {
            file: "b50.csv:road_z".into(),
            declared_class: class,
            x: vec![0.0, 1.0, 2.0],
            z: vec![0.0; 3],
        };
        r
    };
    let (on_b, on_b2, on_c, unknown) = (
        measured(Some(IsoClass::B)),
        measured(Some(IsoClass::B)),
        measured(Some(IsoClass::C)),
        measured(None),
    );
    assert!(same_condition(&on_b, &on_b2));
    assert!(!same_condition(&on_b, &on_c));
    assert!(same_condition(&on_b, &unknown) && same_condition(&unknown, &on_c));
}

/// One run of a generated campaign (1 s): id, manoeuvre, v0 (km/h), surface, ISO road class,
/// road seed, noise seed.
type RunRow<'a> = (&'a str, &'a str, f64, &'a str, &'a str, u64, u64);

/// A generator config at 1 kHz: the perturbation factors (c_sus, k_sus, m_s, mu_scale), the
/// sensors' noise RMS in [`OUTPUTS`] order (accelerometers at 200 Hz, the axle's at 400 Hz),
/// `effects` (TOML under `[effects]`), the runs, and `road_output` on every run when given.
fn campaign_toml(
    seed: u64,
    perturb: [f64; 4],
    noise: [f64; 7],
    effects: &str,
    rows: &[RunRow],
    road_output: Option<&str>,
) -> String {
    let [c_sus, k_sus, m_s, mu] = perturb;
    let [v, w, az, ax, fz, z, aza] = noise;
    let mut s = format!(
        r#"
name = "campaign"
seed = {seed}
sample_rate_hz = 1000.0
truth_dt = 1e-5
t_cruise = 0.3
[perturb]
c_sus = {c_sus}
k_sus = {k_sus}
m_s = {m_s}
mu_scale = {mu}
[sensors]
v_vehicle = {{ noise_rms = {v} }}
omega_wheel = {{ noise_rms = {w} }}
az_body = {{ noise_rms = {az}, bandwidth_hz = 200.0 }}
ax_body = {{ noise_rms = {ax}, bandwidth_hz = 200.0 }}
Fz_tire = {{ noise_rms = {fz} }}
z_susp = {{ noise_rms = {z} }}
az_axle = {{ noise_rms = {aza}, bandwidth_hz = 400.0 }}
[effects]
{effects}
"#
    );
    for (id, man, v0, surf, class, road_seed, noise_seed) in rows {
        s.push_str(&format!(
            "[[run]]\nid = \"{id}\"\nmanoeuvre = \"{man}\"\nv0_kmh = {v0}\nsurface = \"{surf}\"\n\
             road_class = \"{class}\"\nroad_seed = {road_seed}\nduration_s = 1.0\n\
             noise_seed = {noise_seed}\n"
        ));
        if let Some(o) = road_output {
            s.push_str(&format!("road_output = \"{o}\"\n"));
        }
    }
    s
}

/// The design of seed-2053 c002: two repeats of a 56 km/h ABS stop on dry cement, a cruise and
/// a coast-down, all with their own roads; noise and perturbed parameters as there.
fn ripple_design_toml(effects: &str) -> String {
    campaign_toml(
        1530520117,
        [0.937, 0.932, 0.927, 0.958],
        [0.0085, 0.0226, 0.0242, 0.0181, 16.3, 1.35e-4, 0.1],
        effects,
        &[
            (
                "r0_b56_B_cement",
                "abs_braking",
                56.0,
                "dry_cement",
                "B",
                340982829,
                0,
            ),
            (
                "r1_b56_B_cement",
                "abs_braking",
                56.0,
                "dry_cement",
                "B",
                340982829,
                1,
            ),
            (
                "r2_c53_C",
                "constant_speed",
                52.6,
                "dry_cement",
                "C",
                317198886,
                0,
            ),
            (
                "r3_d45_C",
                "coast_down",
                44.7,
                "wet_asphalt",
                "C",
                630454479,
                0,
            ),
        ],
        None,
    )
}

/// A brake-torque ripple (out of the library: 2.8 % at twice per revolution, 65× the noise on
/// ω) on the two repeats of one stop shows in no cell of the gap map above its floor — the
/// open-loop wheel's replay floor is large in every band of those stops — but it is locked to
/// the wheel angle: the order map finds it at order 2 (most of ω's residual), and the case is
/// `unexplained` with that cell, where it was `none` (seed-2053 c002). The same design without
/// the ripple is `none` with every order cell at the noise (the 14 nulls of seeds 2050–2053 and
/// their regenerations: at most 1.8×).
#[test]
fn a_ripple_locked_to_the_wheel_angle_is_a_gap_of_the_order_map() {
    let opts = DiagnoseOptions {
        test_effects: false,
        ..DiagnoseOptions::default()
    };
    let (null, _) = case_from(&ripple_design_toml(""));
    let d = diagnose(&null, &opts).unwrap();
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    let worst = d
        .report
        .order_map
        .iter()
        .fold(0.0f64, |m, o| m.max(o.ratio_to_noise));
    assert!(worst < 4.0, "null order map at {worst}");
    let (case, _) = case_from(&ripple_design_toml(
        "brake_torque_ripple = { amplitude = 0.0283, order = 2.0 }",
    ));
    let d = diagnose(&case, &opts).unwrap();
    for o in &d.report.order_map {
        eprintln!(
            "{} {}x {} ratio {:.1} share {:.3} rel {:.3} {}",
            o.channel,
            o.order,
            o.phase,
            o.ratio_to_noise,
            o.share_of_residual,
            o.rel_to_signal,
            o.significant
        );
    }
    assert_eq!(d.report.status, "unexplained");
    let cell = d
        .report
        .localisation
        .iter()
        .find(|c| c.band == "order_2x" && c.channel == "omega_wheel")
        .expect("the ripple's order cell");
    assert!(cell.ratio_to_noise > 2.0 * opts.sig_ratio, "{cell:?}");
    assert!(cell.share > 0.3, "{cell:?}");
    assert!(cell.phase.starts_with("abs_"), "{cell:?}");
    // Both repeats carry it well above their floors: replicated, it stands without either.
    assert!(cell.by_run.len() >= 2 && cell.by_run["r0_b56_B_cement"] > opts.sig_ratio);
    assert!(cell.by_run["r1_b56_B_cement"] > opts.sig_ratio);
    let o = d
        .report
        .order_map
        .iter()
        .find(|o| o.channel == "omega_wheel" && o.order == 2.0)
        .unwrap();
    assert!(o.ratio_without_top_run > opts.sig_ratio, "{o:?}");
}

/// The design of seed-2059 c005 (six runs: two repeats of a wet 56 km/h stop, a cement
/// cruise, three single wet stops, the last with the motor on).
fn diluted_ripple_design_toml(effects: &str) -> String {
    campaign_toml(
        450409775,
        [1.0077, 1.0667, 0.9760, 0.9802],
        [0.00869, 0.0407, 0.0227, 0.0104, 14.2, 8.31e-5, 0.0641],
        effects,
        &[
            (
                "r0_b56_C_wet",
                "abs_braking",
                55.7,
                "wet_asphalt",
                "C",
                1798781652,
                0,
            ),
            (
                "r1_b56_C_wet",
                "abs_braking",
                55.7,
                "wet_asphalt",
                "C",
                1798781652,
                1,
            ),
            (
                "r2_c56_C",
                "constant_speed",
                56.1,
                "dry_cement",
                "C",
                1975761382,
                0,
            ),
            (
                "r3_b52_B_wet",
                "abs_braking",
                52.3,
                "wet_asphalt",
                "B",
                797502775,
                0,
            ),
            (
                "r4_b41_C_wet",
                "abs_braking",
                40.9,
                "wet_asphalt",
                "C",
                1310588961,
                0,
            ),
            (
                "r5_b48_C_wet_m",
                "abs_braking",
                47.6,
                "wet_asphalt",
                "C",
                1692102082,
                0,
            ),
        ],
        Some("road_z"),
    )
    .replace(
        "id = \"r5_b48_C_wet_m\"\n",
        "id = \"r5_b48_C_wet_m\"\nmotor_on = true\n",
    )
}

/// A brake-torque ripple (6.5 % at order 2, 79× the noise) that the stops show at 35–53× their
/// order floors, pooled by energy to 4.7×: the cruise and the motor-on stop had floors that
/// carried the order about as large as their residuals (ratio 1.2 and 1.1) and dominated the
/// sum. The order map's weighted pooling (the gap map's: each run by its own floor, repeats
/// first averaged, the top condition left out) holds it at about 20×, and the case is
/// `unexplained` with that cell, where it was `none` in part 1 and the full diagnosis named a
/// tone ring (seed-2059 c005). The same design without the ripple is `none`. Since the floor's
/// factors are one replay each (`b074213`) the motor-on stop's floor no longer carries the
/// order (32× against 1.1×) and the energy pooling finds it too (31×): the weighted pooling's
/// case rests on the unit tests of `pooled_ratios` and on the gap map's diluted-floor test.
#[test]
fn an_order_gap_diluted_by_the_floors_of_other_runs_counts_by_the_weighted_pooling() {
    let opts = DiagnoseOptions {
        test_effects: false,
        ..DiagnoseOptions::default()
    };
    let (null, _) = case_from(&diluted_ripple_design_toml(""));
    let d = diagnose(&null, &opts).unwrap();
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    for o in &d.report.order_map {
        assert!(o.ratio_weighted < 0.5 * opts.sig_ratio, "null order {o:?}");
    }
    let (case, _) = case_from(&diluted_ripple_design_toml(
        "brake_torque_ripple = { amplitude = 0.0653, order = 2.0 }",
    ));
    let d = diagnose(&case, &opts).unwrap();
    let o = d
        .report
        .order_map
        .iter()
        .find(|o| o.channel == "omega_wheel" && o.order == 2.0)
        .unwrap();
    eprintln!("{o:?}");
    assert!(o.ratio_weighted > opts.sig_ratio && o.significant, "{o:?}");
    assert_eq!(d.report.status, "unexplained");
    assert!(d
        .report
        .localisation
        .iter()
        .any(|c| c.channel == "omega_wheel" && c.band == "order_2x"));
    // The fallback says which equation misses which force: the wheel's, a brake-torque
    // ripple at order 2, the law T_x = −a·T_cal·sin(2θ_mr) with a = 0.0653 (the command stands
    // for T_cal: the truth has no caliper lag here). Its target (I_t + I_mr)·ṙ_ω is T_x less
    // the share the contact force takes up (more slip, more braking force, within a few ms),
    // so the amplitude comes out below a: 0.70 a here; half of a to a little above it is
    // what the target's definition allows.
    for f in &d.report.fallback {
        eprintln!(
            "{} r2 {:.3} min {:.3} rms {:.1} {:?} {:?}",
            f.equation, f.r2_heldout, f.min_fold_r2, f.rms, f.terms, f.coefficients
        );
    }
    let wheel = d
        .report
        .fallback
        .iter()
        .find(|f| f.channel == "omega_wheel")
        .expect("the wheel equation's fit");
    assert!(wheel.validated, "{wheel:?}");
    let ripple = format!("T_brake_cmd*sin(2 theta{})", fallback::RUN_PHASE);
    let k = wheel
        .terms
        .iter()
        .position(|t| *t == ripple)
        .expect("the ripple's term");
    let a = wheel.coefficients[k];
    assert!(a > 0.5 * 0.0653 && a < 1.1 * 0.0653, "amplitude {a}");
    // On the null of the design, with its analysed runs, nothing validates.
    let (null, _) = case_from(&diluted_ripple_design_toml(""));
    let d0 = diagnose(&null, &opts).unwrap();
    let analysed: Vec<Analysed> = d0
        .series
        .iter()
        .cloned()
        .zip(d0.report.runs.iter().cloned())
        .map(|(series, summary)| Analysed { series, summary })
        .collect();
    for f in fallback::fallback(&null, &analysed).unwrap() {
        eprintln!(
            "null: {} r2 {:.3} min {:.3} {:?}",
            f.equation, f.r2_heldout, f.min_fold_r2, f.terms
        );
        assert!(!f.validated, "{f:?}");
    }
}

/// A null whose replay parts from the measured wheel in one run alone (regenerated from the
/// design of seed-2054 c009, six runs with their roads measured in time: at low speed in
/// r4, 220–480× the floor in ω's bearing band and orders): that run's broadband energy fills
/// every order band, but it is one run — without it the order sits at the noise — so no order
/// cell is significant and the case is `none`. Since the floor's factors are one replay each
/// (`b074213`), one of them runs away where r4's replay does, and the floor mask (the union of
/// the floor replays' runaways) takes those samples out: r4's ω order 2 went from 61× to 0.8×
/// its floor, 347 samples masked where none were.
#[test]
fn a_gap_of_one_run_alone_is_not_an_order_gap() {
    let toml = campaign_toml(
        1224906667,
        [0.948, 0.963, 1.069, 1.0135],
        [0.00567, 0.0164, 0.0233, 0.0211, 8.2, 7.33e-5, 0.0703],
        "",
        &[
            (
                "r0_b45_C_cement",
                "abs_braking",
                44.6,
                "dry_cement",
                "C",
                1916823579,
                0,
            ),
            (
                "r1_b45_C_cement",
                "abs_braking",
                44.6,
                "dry_cement",
                "C",
                1916823579,
                1,
            ),
            (
                "r2_c48_B",
                "constant_speed",
                47.9,
                "wet_asphalt",
                "B",
                1238838320,
                0,
            ),
            (
                "r3_b46_B_dry",
                "abs_braking",
                45.5,
                "dry_asphalt",
                "B",
                664387280,
                0,
            ),
            (
                "r4_b43_C_dry",
                "abs_braking",
                42.8,
                "dry_asphalt",
                "C",
                1476356836,
                0,
            ),
            (
                "r5_b50_C_cement",
                "abs_braking",
                50.4,
                "dry_cement",
                "C",
                2142958091,
                0,
            ),
        ],
        Some("road_z"),
    );
    let opts = DiagnoseOptions {
        test_effects: false,
        ..DiagnoseOptions::default()
    };
    let (case, _) = case_from(&toml);
    let d = diagnose(&case, &opts).unwrap();
    for o in &d.report.order_map {
        eprintln!(
            "{} {}x ratio {:.1} without top {:.1} share {:.3} {:?}",
            o.channel,
            o.order,
            o.ratio_to_noise,
            o.ratio_without_top_run,
            o.share_of_residual,
            o.by_run
        );
    }
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    assert!(d.report.order_map.iter().all(|o| !o.significant));
    // Without its top run no order cell is above 4× its floor.
    for o in &d.report.order_map {
        assert!(o.ratio_without_top_run < 4.0, "{o:?}");
    }
    // r4's departure is masked.
    let r4 = d.series.iter().find(|s| s.id == "r4_b43_C_dry").unwrap();
    let masked = r4.floor_mask.iter().filter(|x| **x).count();
    assert!(masked > 100, "{masked} samples masked");
}

/// The floor's runaway mask ([`replay::wheel_runaway`]): a refined wheel that departs from the
/// nominal one by 0.2 in slip over 50 ms is cut out with its shoulders above half the
/// threshold and a 10-ms guard either side; a departure of 0.04 (the ABS's slip band) is not a
/// runaway, and one over a third of the run is too common to be cut out.
#[test]
fn the_floor_mask_takes_out_a_wheel_that_runs_away_from_the_nominal_replay() {
    let n = 1000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let (r_t, v) = (0.3, vec![10.0; n]);
    let base: Vec<f64> = v.iter().map(|v| v / r_t).collect();
    let depart = |slip: &dyn Fn(usize) -> f64| -> Vec<f64> {
        base.iter()
            .enumerate()
            .map(|(i, w)| w - slip(i) * 10.0 / r_t)
            .collect()
    };
    // 0.2 over 500..550, 0.07 on its shoulders 490..500 and 550..560.
    let a = depart(&|i| match i {
        500..=549 => 0.2,
        490..=499 | 550..=559 => 0.07,
        _ => 0.0,
    });
    let m = replay::wheel_runaway(&t, &v, &a, &base, r_t).expect("a runaway");
    let first = m.iter().position(|x| *x).unwrap();
    let last = m.iter().rposition(|x| *x).unwrap();
    assert_eq!(
        (first, last),
        (480, 569),
        "shoulders and a 10-sample guard either side"
    );
    assert_eq!(m.iter().filter(|x| **x).count(), 90);
    // Symmetric in the two wheels.
    assert_eq!(replay::wheel_runaway(&t, &v, &base, &a, r_t), Some(m));
    let small = depart(&|i| if (300..700).contains(&i) { 0.04 } else { 0.0 });
    assert_eq!(replay::wheel_runaway(&t, &v, &small, &base, r_t), None);
    let wide = depart(&|i| if (100..450).contains(&i) { 0.2 } else { 0.0 });
    assert_eq!(replay::wheel_runaway(&t, &v, &wide, &base, r_t), None);
}

/// The design of seed-2058 c002, a null case of the blind benchmark: two repeats of a 43 km/h
/// stop on a wet class-C road, a class-C cruise and a wet class-B stop; noise and perturbed
/// parameters as there.
fn reset_runaway_design_toml() -> String {
    campaign_toml(
        1718595003,
        [
            1.0548453677266858,
            1.001218038957178,
            1.0048544759324745,
            1.0213426250693123,
        ],
        [
            0.0069483497161815155,
            0.03663226095696823,
            0.016228043732144204,
            0.020987458653206458,
            9.524052596377437,
            7.928396569820662e-5,
            0.13577276680386938,
        ],
        "",
        &[
            (
                "r0_b43_C_wet",
                "abs_braking",
                43.2,
                "wet_asphalt",
                "C",
                471211716,
                0,
            ),
            (
                "r1_b43_C_wet",
                "abs_braking",
                43.2,
                "wet_asphalt",
                "C",
                471211716,
                1,
            ),
            (
                "r2_c52_C",
                "constant_speed",
                51.6,
                "dry_asphalt",
                "C",
                1537071142,
                0,
            ),
            (
                "r3_b49_B_wet",
                "abs_braking",
                48.9,
                "wet_asphalt",
                "B",
                21387182,
                0,
            ),
        ],
        None,
    )
}

/// A reset that the replayed wheel runs away from is an artefact of the window grid, not a gap
/// of the plant ([`RunSeries::resid_alt`]). On the seed-2058 c002 null the 0.7 s window start
/// of the two wet class-C stops lies near the friction peak: after it the replayed wheel runs
/// away from the measured one for about 60 ms and rings the tyre belt, and with one grid the
/// case was `unexplained` (ax_body's tyre belt in the high-speed ABS phase, 17× the floor).
/// The grid shifted by half a window resets elsewhere; each cell takes the smaller energy of
/// the two grids, and the case is `none`.
#[test]
fn a_reset_the_replayed_wheel_runs_away_from_is_not_a_gap() {
    let (case, _) = case_from(&reset_runaway_design_toml());
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let d = diagnose(&case, &opts).unwrap();
    print_report(&d.report);
    assert_eq!(d.report.status, "none", "{:?}", d.report.localisation);
    // The artefact is there in the default grid's residual and not in the shifted one's.
    let k = sensors::output_index("ax_body").unwrap();
    let s = &d.series[0];
    let burst = |x: &[f64]| -> f64 {
        x.iter()
            .zip(&s.t)
            .filter(|(_, t)| (0.70..0.72).contains(*t))
            .map(|(v, _)| v * v)
            .sum()
    };
    let (e, e_alt) = (
        burst(s.resid[k].as_ref().unwrap()),
        burst(s.resid_alt[k].as_ref().unwrap()),
    );
    eprintln!("ax_body energy after the 0.7 s reset: {e:.3} default grid, {e_alt:.3} shifted");
    assert!(e > 10.0 * e_alt, "{e} against {e_alt}");
}

/// The design of seed-2068 c017: two repeats of a 41 km/h stop on dry cement (class C), a
/// class-C cruise and a class-B coast-down, roads as `road_z` columns; noise, perturbed
/// parameters and the damper asymmetry (2.5) as there.
fn repeats_design_toml() -> String {
    campaign_toml(
        1887658833,
        [1.021765, 0.946462, 0.972476, 1.014227],
        [
            0.006918, 0.052737, 0.020808, 0.015752, 11.8946, 6.3435e-5, 0.12089,
        ],
        "damper_asymmetry = { ratio = 2.502294549470681 }",
        &[
            (
                "r0_b41_C_cement",
                "abs_braking",
                40.8,
                "dry_cement",
                "C",
                195253451,
                0,
            ),
            (
                "r1_b41_C_cement",
                "abs_braking",
                40.8,
                "dry_cement",
                "C",
                195253451,
                1,
            ),
            (
                "r2_c57_C",
                "constant_speed",
                56.6,
                "dry_asphalt",
                "C",
                789934285,
                0,
            ),
            (
                "r3_d50_B",
                "coast_down",
                49.8,
                "dry_asphalt",
                "B",
                1447174978,
                0,
            ),
        ],
        Some("road_z"),
    )
}

/// Two repeats of one stop, their data apart by the sensor noise alone, see one gap map: every
/// cell where either is 10× above its floor agrees within a factor 3 (the 1-ms phase below the
/// ABS cut-off aside). The replay floor used to take the calibrated factors off by one joint
/// draw of signs per run and was compared without the residual's offset and start: on seed-2068
/// c017, z_susp's body band in the cruise was 0.0 and 185× its floor, its quasi-static band
/// 0.1 and 4·10⁵×, and 52 cells split so; the floor's parameter components are now one replay
/// per factor, their energies added, and each is compared as the residual is.
#[test]
fn two_repeats_of_one_stop_see_the_same_gap_map() {
    let (case, _) = case_from(&repeats_design_toml());
    let opts = DiagnoseOptions {
        test_effects: false,
        ..Default::default()
    };
    let d = diagnose(&case, &opts).unwrap();
    let split: Vec<String> = d
        .report
        .gap_map
        .iter()
        .filter(|c| c.phase != "below_cutoff")
        .filter_map(|c| {
            let a = *c.by_run.get("r0_b41_C_cement")?;
            let b = *c.by_run.get("r1_b41_C_cement")?;
            (a.max(b) > 10.0 && a.min(b) < a.max(b) / 3.0)
                .then(|| format!("{} {} {}: {a:.1} {b:.1}", c.channel, c.band, c.phase))
        })
        .collect();
    assert!(split.is_empty(), "{split:#?}");
    // The cells this was seen in are above the noise in both (a gap the damper leaves).
    let c = d
        .report
        .gap_map
        .iter()
        .find(|c| c.channel == "az_body" && c.band == "body" && c.phase == "abs_low_speed")
        .expect("cell");
    let (a, b) = (c.by_run["r0_b41_C_cement"], c.by_run["r1_b41_C_cement"]);
    assert!(a > 10.0 && b > 10.0, "{a} {b}");
}

/// The window grid: restarted at the brake onset; shifted by ½, the first reset after each
/// restart comes half a window early.
#[test]
fn the_window_grid_restarts_at_the_onset_and_shifts_by_half_a_window() {
    let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 1e-3).collect();
    let at = |starts: Vec<usize>| -> Vec<f64> {
        starts.iter().map(|i| (t[*i] * 1e3).round() / 1e3).collect()
    };
    let onset = Some(300);
    assert_eq!(
        at(replay::window_starts(&t, &[], 0.2, 0.0, onset)),
        vec![0.0, 0.2, 0.3, 0.5, 0.7, 0.9]
    );
    assert_eq!(
        at(replay::window_starts(&t, &[], 0.2, 0.5, onset)),
        vec![0.0, 0.1, 0.3, 0.4, 0.6, 0.8, 1.0]
    );
}
