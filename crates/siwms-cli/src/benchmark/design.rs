//! # Blind-benchmark case design
//!
//! Draws the cases of `siwms-cli benchmark diagnosis` from one seed (SplitMix64): the case
//! mix (null / single library effect / pair / out-of-library), each effect's parameters
//! (log-uniform between a barely visible and a strong value, driven by one strength draw
//! u ∈ [0, 1) per effect so that every parameter moves the same way), the campaign (4–6 runs)
//! and the reality's perturbations and noise levels. Pure: no I/O, no threads, so the design
//! is a function of `(n, seed)` alone.
//!
//! ```text
//! p(u) = lo · (hi / lo)^u          (log-uniform, u = stratified strength draw)
//! counts: null ≈ 15 %, single ≈ 55 %, pair ≈ 15 %, out-of-library ≈ 15 % (largest remainder)
//! ```
//!
//! This file depends only on `siwms_core` and `serde`, so the integration tests include it
//! directly (`#[path]`).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};
use siwms_core::road::SplitMix64;

/// What kind of truth a case carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseKind {
    /// No injected effect (perturbations and noise only).
    Null,
    /// One library effect.
    Single,
    /// Two library effects.
    Pair,
    /// One effect outside the diagnosis library.
    OutOfLibrary,
}

impl CaseKind {
    /// Snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            CaseKind::Null => "null",
            CaseKind::Single => "single",
            CaseKind::Pair => "pair",
            CaseKind::OutOfLibrary => "out_of_library",
        }
    }
}

/// One parameter of an effect: TOML key, value at u = 0 (barely visible) and at u = 1
/// (strong), whether it is an integer.
#[derive(Debug, Clone, Copy)]
pub struct ParamRange {
    /// Key in the effect's TOML table.
    pub key: &'static str,
    /// Value at u = 0 (barely visible).
    pub weak: f64,
    /// Value at u = 1 (strong).
    pub strong: f64,
    /// Rounded to an integer (e.g. tone-ring teeth).
    pub integer: bool,
}

const fn p(key: &'static str, weak: f64, strong: f64) -> ParamRange {
    ParamRange {
        key,
        weak,
        strong,
        integer: false,
    }
}

/// An effect of the benchmark with its parameter ranges.
#[derive(Debug, Clone, Copy)]
pub struct EffectSpec {
    /// Effect id (the `[effects]` key and the report id).
    pub id: &'static str,
    /// Whether the diagnosis library knows it.
    pub in_library: bool,
    /// Parameter ranges.
    pub params: &'static [ParamRange],
}

/// The library effects (data_format.md's table) and the two out-of-library effects, with
/// the parameter ranges of the benchmark (weak → strong, log-uniform). brake_lag and
/// accel_lowpass were probed (measured strength ≈ 0.5× and ≈ 1.4× the noise at the weak end,
/// ≥ 40× at the strong end). The others were set from the strengths the generator measured on
/// the 48 cases of seeds 2026 and 2027: almost every single effect came out ≥ 3×, so the weak
/// ends were lowered (brake lag, friction, damper ratio, clearance, enveloping length, tone
/// ring), and the eccentricity and the UEMF scale, never above 1.5× there, were raised (the UEMF only
/// to 3: above it the rotor leaves its bearing equilibrium, `truth::effects::Uemf`).
pub const EFFECTS: [EffectSpec; 11] = [
    EffectSpec {
        id: "brake_lag",
        in_library: true,
        params: &[p("tau_s", 1e-4, 0.03), p("dead_time_s", 2e-5, 0.01)],
    },
    EffectSpec {
        id: "susp_friction",
        in_library: true,
        params: &[p("f_c_n", 2.0, 150.0)],
    },
    EffectSpec {
        id: "damper_asymmetry",
        in_library: true,
        params: &[p("ratio", 1.03, 3.0)],
    },
    EffectSpec {
        id: "bearing_clearance",
        in_library: true,
        // The strong end stays below the static bearing deflection W_b/k_bear of the lightest
        // reality (m_s × 0.92: 1.49e-4 m), where the truth's Hertzian law derives k_h; until
        // seed 2062 it was 2e-4 and the draws above 1.49e-4 m were skipped as generator errors.
        params: &[p("clearance_m", 2e-6, 1.4e-4)],
    },
    EffectSpec {
        id: "static_eccentricity",
        in_library: true,
        params: &[p("m_e_kgm", 1e-3, 5e-2)],
    },
    EffectSpec {
        id: "road_enveloping",
        in_library: true,
        params: &[p("length_m", 0.01, 0.25)],
    },
    EffectSpec {
        id: "wheel_speed_quantization",
        in_library: true,
        params: &[
            ParamRange {
                key: "teeth",
                weak: 200.0,
                strong: 24.0,
                integer: true,
            },
            p("latency_s", 0.0001, 0.005),
        ],
    },
    EffectSpec {
        id: "accel_lowpass",
        in_library: true,
        params: &[p("fc_hz", 600.0, 15.0), p("zeta", 0.7, 0.7)],
    },
    EffectSpec {
        id: "uemf",
        in_library: true,
        params: &[p("scale", 0.5, 3.0)],
    },
    EffectSpec {
        id: "progressive_spring",
        in_library: false,
        params: &[p("k3_n_per_m3", 5e7, 5e9)],
    },
    EffectSpec {
        id: "brake_torque_ripple",
        in_library: false,
        params: &[p("amplitude", 0.02, 0.25), p("order", 2.0, 2.0)],
    },
];

/// The pairs that the diagnosis is most likely to confuse; every design with at least three
/// pair cases contains each of them.
pub const CONFUSABLE_PAIRS: [(&str, &str); 3] = [
    ("susp_friction", "damper_asymmetry"),
    ("brake_lag", "wheel_speed_quantization"),
    ("accel_lowpass", "road_enveloping"),
];

/// Noise rms of each channel in `params/diagnose/six_runs.toml` (scaled ×0.5–2 per case),
/// and its declared bandwidth (Hz, kept as is).
pub const NOISE: [(&str, f64, Option<f64>); 7] = [
    ("v_vehicle", 0.01, None),
    ("omega_wheel", 0.03, None),
    ("az_body", 0.02, Some(200.0)),
    ("ax_body", 0.02, Some(200.0)),
    ("Fz_tire", 10.0, None),
    ("z_susp", 1e-4, None),
    ("az_axle", 0.1, Some(400.0)),
];

/// The spec of an effect id.
pub fn effect_spec(id: &str) -> Option<&'static EffectSpec> {
    EFFECTS.iter().find(|e| e.id == id)
}

/// Ids of the library effects.
pub fn library_ids() -> Vec<&'static str> {
    EFFECTS
        .iter()
        .filter(|e| e.in_library)
        .map(|e| e.id)
        .collect()
}

/// An injected effect with its drawn parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectDraw {
    /// Effect id.
    pub id: String,
    /// Parameters (TOML keys of the effect table).
    pub params: BTreeMap<String, f64>,
    /// Strength draw u ∈ [0, 1) that produced them (the bucket comes from the measured
    /// strength, not from this).
    pub u: f64,
    /// Whether the diagnosis library knows the effect.
    pub in_library: bool,
}

/// One run of a case's campaign (the generator's `[[run]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDraw {
    /// Run id (neutral: manoeuvre, speed, class, surface, index).
    pub id: String,
    /// `abs_braking`, `constant_speed` or `coast_down`.
    pub manoeuvre: String,
    /// Initial speed, km/h.
    pub v0_kmh: f64,
    /// Table 1 surface name.
    pub surface: String,
    /// ISO class.
    pub road_class: String,
    /// Road seed.
    pub road_seed: u64,
    /// Powered motor.
    pub motor_on: bool,
    /// Duration of constant_speed / coast_down after the cruise, s.
    pub duration_s: f64,
    /// Noise seed offset (1 for the repeat).
    pub noise_seed: u64,
}

/// One benchmark case: its truth and its campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseDesign {
    /// Case id (`c000`, `c001`, …): says nothing about the truth.
    pub id: String,
    /// Kind.
    pub kind: CaseKind,
    /// Injected effects.
    pub effects: Vec<EffectDraw>,
    /// Runs.
    pub runs: Vec<RunDraw>,
    /// Parameter factors of the reality (`m_s`, `k_sus`, `c_sus`, `mu_scale`).
    pub perturb: BTreeMap<String, f64>,
    /// Noise rms by channel (already scaled).
    pub noise_rms: BTreeMap<String, f64>,
    /// Noise scale factor by channel (×0.5–2).
    pub noise_scale: BTreeMap<String, f64>,
    /// Master noise seed of the generator.
    pub noise_seed: u64,
    /// Fixed step of the reality, s.
    pub truth_dt: f64,
    /// Cruise recorded before the brake onset, s.
    pub t_cruise: f64,
    /// How the case gives its ISO roads (`road_output` of the generator: `file`, `road_z` or
    /// `class`); not drawn from the seed, set by `--roads`.
    #[serde(default = "default_road_output")]
    pub road_output: String,
}

fn default_road_output() -> String {
    "file".into()
}

struct Rng(SplitMix64);

impl Rng {
    fn u(&mut self) -> f64 {
        self.0.next_f64()
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.u()
    }
    fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo * (hi / lo).powf(self.u())
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.u() * n as f64) as usize).min(n.saturating_sub(1))
    }
    fn chance(&mut self, p: f64) -> bool {
        self.u() < p
    }
    fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
    fn seed(&mut self) -> u64 {
        // TOML integers are signed: keep seeds below 2^31 so they read back everywhere.
        1 + (self.0.next_u64() >> 33)
    }
}

/// Case counts (null, single, pair, out-of-library) for `n` cases: 15/55/15/15 % by largest
/// remainder, ties broken in that order.
pub fn kind_counts(n: usize) -> [usize; 4] {
    let w = [0.15, 0.55, 0.15, 0.15];
    let mut c = [0usize; 4];
    let mut rem = [(0.0f64, 0usize); 4];
    for k in 0..4 {
        let x = w[k] * n as f64;
        c[k] = x.floor() as usize;
        rem[k] = (x - x.floor(), k);
    }
    rem.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut left = n - c.iter().sum::<usize>();
    for (_, k) in rem {
        if left == 0 {
            break;
        }
        c[k] += 1;
        left -= 1;
    }
    c
}

/// Draws an effect's parameters at strength `u`.
pub fn draw_effect(spec: &EffectSpec, u: f64) -> EffectDraw {
    let mut params = BTreeMap::new();
    for r in spec.params {
        let mut v = r.weak * (r.strong / r.weak).powf(u);
        if r.integer {
            v = v.round();
        }
        params.insert(r.key.to_string(), v);
    }
    EffectDraw {
        id: spec.id.to_string(),
        params,
        u,
        in_library: spec.in_library,
    }
}

/// Stratified strength draws: `n` values, one in each of n equal slices of [0, 1), shuffled.
fn stratified(rng: &mut Rng, n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n).map(|k| (k as f64 + rng.u()) / n as f64).collect();
    rng.shuffle(&mut v);
    v
}

const SURFACES: [&str; 3] = ["dry_asphalt", "dry_cement", "wet_asphalt"];

fn surface_tag(s: &str) -> &'static str {
    match s {
        "dry_asphalt" => "dry",
        "dry_cement" => "cement",
        "wet_asphalt" => "wet",
        _ => "x",
    }
}

fn abs_run(rng: &mut Rng, index: usize) -> RunDraw {
    let v0 = (rng.range(40.0, 60.0) * 10.0).round() / 10.0;
    let surface = SURFACES[rng.below(3)].to_string();
    let class = if rng.chance(0.5) { "B" } else { "C" };
    RunDraw {
        id: format!(
            "r{index}_b{:.0}_{class}_{}",
            v0.round(),
            surface_tag(&surface)
        ),
        manoeuvre: "abs_braking".into(),
        v0_kmh: v0,
        surface,
        road_class: class.into(),
        road_seed: rng.seed(),
        motor_on: false,
        duration_s: 1.0,
        noise_seed: 0,
    }
}

/// Draws a 4–6-run campaign: an ABS stop, its repeat (same road, new noise), a
/// constant-speed run, sometimes a coast-down, more ABS stops; powered-motor runs
/// sometimes, and always at least one when `uemf` is injected.
fn campaign(rng: &mut Rng, needs_motor: bool) -> Vec<RunDraw> {
    let n_runs = 4 + rng.below(3);
    let mut runs = Vec::new();
    let first = abs_run(rng, 0);
    let mut repeat = first.clone();
    repeat.id = format!("r1{}", &first.id[2..]);
    repeat.noise_seed = 1;
    runs.push(first);
    runs.push(repeat);
    let class = if rng.chance(0.5) { "B" } else { "C" };
    let v0 = (rng.range(40.0, 60.0) * 10.0).round() / 10.0;
    runs.push(RunDraw {
        id: format!("r2_c{:.0}_{class}", v0.round()),
        manoeuvre: "constant_speed".into(),
        v0_kmh: v0,
        surface: SURFACES[rng.below(3)].to_string(),
        road_class: class.into(),
        road_seed: rng.seed(),
        motor_on: false,
        duration_s: 1.0,
        noise_seed: 0,
    });
    if rng.chance(0.4) {
        let class = if rng.chance(0.5) { "B" } else { "C" };
        let v0 = (rng.range(40.0, 60.0) * 10.0).round() / 10.0;
        runs.push(RunDraw {
            id: format!("r3_d{:.0}_{class}", v0.round()),
            manoeuvre: "coast_down".into(),
            v0_kmh: v0,
            surface: SURFACES[rng.below(3)].to_string(),
            road_class: class.into(),
            road_seed: rng.seed(),
            motor_on: false,
            duration_s: 1.0,
            noise_seed: 0,
        });
    }
    while runs.len() < n_runs {
        let k = runs.len();
        let mut r = abs_run(rng, k);
        r.motor_on = rng.chance(0.35);
        if r.motor_on {
            r.id.push_str("_m");
        }
        runs.push(r);
    }
    if needs_motor && !runs.iter().any(|r| r.motor_on) {
        // The last ABS stop that is not the repeat pair.
        let k = (2..runs.len())
            .rev()
            .find(|&k| runs[k].manoeuvre == "abs_braking")
            .unwrap_or(0);
        runs[k].motor_on = true;
        runs[k].id.push_str("_m");
    }
    runs
}

fn perturb_and_noise(
    rng: &mut Rng,
) -> (
    BTreeMap<String, f64>,
    BTreeMap<String, f64>,
    BTreeMap<String, f64>,
) {
    let mut perturb = BTreeMap::new();
    for k in ["m_s", "k_sus", "c_sus"] {
        perturb.insert(k.to_string(), rng.range(0.92, 1.08));
    }
    perturb.insert("mu_scale".into(), rng.range(0.95, 1.05));
    let mut rms = BTreeMap::new();
    let mut scale = BTreeMap::new();
    for (ch, base, _) in NOISE {
        let f = rng.log_range(0.5, 2.0);
        scale.insert(ch.to_string(), f);
        rms.insert(ch.to_string(), base * f);
    }
    (perturb, rms, scale)
}

/// The design of `n` cases from `seed` (deterministic).
pub fn design(n: usize, seed: u64) -> Vec<CaseDesign> {
    let mut rng = Rng(SplitMix64::new(seed ^ 0xB5AD_4ECE_DA1C_E2A9));
    let [n_null, n_single, n_pair, n_ool] = kind_counts(n);
    let lib = library_ids();
    let ool: Vec<&str> = EFFECTS
        .iter()
        .filter(|e| !e.in_library)
        .map(|e| e.id)
        .collect();
    // Truth of each case, before shuffling the order.
    let mut truths: Vec<(CaseKind, Vec<EffectDraw>)> = Vec::new();
    for _ in 0..n_null {
        truths.push((CaseKind::Null, Vec::new()));
    }
    let us = stratified(&mut rng, n_single);
    // Which library effects the singles are: a shuffled cycle over all of them, so a design
    // with fewer singles than library effects draws its subset at random. (Until seed 2060
    // the cycle was taken in the table's order and then shuffled: with 6 singles, the 12-case
    // designs of seeds 2050–2060 never had a tone ring, an accelerometer low-pass or a UEMF
    // as a single effect.)
    let mut cycle: Vec<usize> = (0..lib.len()).collect();
    rng.shuffle(&mut cycle);
    let mut order: Vec<usize> = (0..n_single).map(|k| cycle[k % lib.len()]).collect();
    rng.shuffle(&mut order);
    for (k, u) in us.into_iter().enumerate() {
        let spec = effect_spec(lib[order[k]]).expect("library id");
        truths.push((CaseKind::Single, vec![draw_effect(spec, u)]));
    }
    for k in 0..n_pair {
        let (a, b) = if let Some(pair) = CONFUSABLE_PAIRS.get(k) {
            *pair
        } else {
            let a = rng.below(lib.len());
            let mut b = rng.below(lib.len() - 1);
            if b >= a {
                b += 1;
            }
            (lib[a], lib[b])
        };
        let ua = rng.range(0.3, 1.0);
        let ub = rng.range(0.3, 1.0);
        truths.push((
            CaseKind::Pair,
            vec![
                draw_effect(effect_spec(a).expect("id"), ua),
                draw_effect(effect_spec(b).expect("id"), ub),
            ],
        ));
    }
    let us = stratified(&mut rng, n_ool);
    for (k, u) in us.into_iter().enumerate() {
        let spec = effect_spec(ool[k % ool.len()]).expect("ool id");
        truths.push((CaseKind::OutOfLibrary, vec![draw_effect(spec, u)]));
    }
    rng.shuffle(&mut truths);
    truths
        .into_iter()
        .enumerate()
        .map(|(k, (kind, effects))| {
            let needs_motor = effects.iter().any(|e| e.id == "uemf");
            let runs = campaign(&mut rng, needs_motor);
            let (perturb, noise_rms, noise_scale) = perturb_and_noise(&mut rng);
            CaseDesign {
                id: format!("c{k:03}"),
                kind,
                effects,
                runs,
                perturb,
                noise_rms,
                noise_scale,
                noise_seed: rng.seed(),
                truth_dt: 1e-5,
                t_cruise: 0.3,
                road_output: default_road_output(),
            }
        })
        .collect()
}

/// The fixed smoke subset: a null case, a strong `brake_lag` and an out-of-library
/// `progressive_spring`, each with three short runs (ABS stop at 35 km/h, its repeat, 0.6 s
/// at constant speed). `n` (≤ 3) keeps the first cases only.
pub fn smoke_design(n: usize) -> Vec<CaseDesign> {
    let truths = [
        (CaseKind::Null, None),
        (
            CaseKind::Single,
            Some(draw_effect(effect_spec("brake_lag").expect("id"), 0.8)),
        ),
        (
            CaseKind::OutOfLibrary,
            Some(draw_effect(
                effect_spec("progressive_spring").expect("id"),
                1.0,
            )),
        ),
    ];
    truths
        .into_iter()
        .take(n.clamp(1, 3))
        .enumerate()
        .map(|(k, (kind, effect))| {
            let mut noise_rms = BTreeMap::new();
            let mut noise_scale = BTreeMap::new();
            for (ch, base, _) in NOISE {
                noise_rms.insert(ch.to_string(), base);
                noise_scale.insert(ch.to_string(), 1.0);
            }
            let abs = RunDraw {
                id: "r0_b35_B_dry".into(),
                manoeuvre: "abs_braking".into(),
                v0_kmh: 35.0,
                surface: "dry_asphalt".into(),
                road_class: "B".into(),
                road_seed: 3 + k as u64,
                motor_on: false,
                duration_s: 1.0,
                noise_seed: 0,
            };
            let mut rep = abs.clone();
            rep.id = "r1_b35_B_dry".into();
            rep.noise_seed = 1;
            let cst = RunDraw {
                id: "r2_c35_C".into(),
                manoeuvre: "constant_speed".into(),
                v0_kmh: 35.0,
                surface: "dry_asphalt".into(),
                road_class: "C".into(),
                road_seed: 7 + k as u64,
                motor_on: false,
                duration_s: 0.6,
                noise_seed: 0,
            };
            CaseDesign {
                id: format!("s{k:03}"),
                kind,
                effects: effect.into_iter().collect(),
                runs: vec![abs, rep, cst],
                perturb: [
                    ("m_s", 1.04),
                    ("k_sus", 0.95),
                    ("c_sus", 1.06),
                    ("mu_scale", 0.98),
                ]
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
                noise_rms,
                noise_scale,
                noise_seed: 11 + k as u64,
                truth_dt: 1e-5,
                t_cruise: 0.3,
                road_output: default_road_output(),
            }
        })
        .collect()
}

impl CaseDesign {
    /// The generator configuration (`GenConfig` TOML) of the case; `with_effects = false`
    /// gives its effect-free twin (same seeds, same noise), used to measure the strength.
    pub fn gen_toml(&self, with_effects: bool) -> String {
        let mut s = String::new();
        // The name goes into case.toml: it must say nothing about the truth.
        let _ = writeln!(s, "name = \"benchmark case {}\"", self.id);
        let _ = writeln!(s, "seed = {}", self.noise_seed);
        let _ = writeln!(s, "sample_rate_hz = 1000.0");
        let _ = writeln!(s, "truth_dt = {:e}", self.truth_dt);
        let _ = writeln!(s, "t_cruise = {}", self.t_cruise);
        s.push_str("\n[perturb]\n");
        for (k, v) in &self.perturb {
            let _ = writeln!(s, "{k} = {v:?}");
        }
        s.push_str("\n[sensors]\n");
        for (ch, _, bw) in NOISE {
            let rms = self.noise_rms.get(ch).copied().unwrap_or(0.0);
            match bw {
                Some(b) => {
                    let _ = writeln!(s, "{ch} = {{ noise_rms = {rms:?}, bandwidth_hz = {b:?} }}");
                }
                None => {
                    let _ = writeln!(s, "{ch} = {{ noise_rms = {rms:?} }}");
                }
            }
        }
        s.push_str("\n[effects]\n");
        if with_effects {
            for e in &self.effects {
                let items: Vec<String> = e
                    .params
                    .iter()
                    .map(|(k, v)| {
                        let integer = effect_spec(&e.id)
                            .and_then(|sp| sp.params.iter().find(|r| r.key == k))
                            .is_some_and(|r| r.integer);
                        if integer {
                            format!("{k} = {}", *v as i64)
                        } else {
                            format!("{k} = {v:?}")
                        }
                    })
                    .collect();
                let _ = writeln!(s, "{} = {{ {} }}", e.id, items.join(", "));
            }
        }
        for r in &self.runs {
            s.push_str("\n[[run]]\n");
            let _ = writeln!(s, "id = {:?}", r.id);
            let _ = writeln!(s, "manoeuvre = {:?}", r.manoeuvre);
            let _ = writeln!(s, "v0_kmh = {:?}", r.v0_kmh);
            let _ = writeln!(s, "surface = {:?}", r.surface);
            let _ = writeln!(s, "road_class = {:?}", r.road_class);
            let _ = writeln!(s, "road_seed = {}", r.road_seed);
            let _ = writeln!(s, "motor_on = {}", r.motor_on);
            let _ = writeln!(s, "duration_s = {:?}", r.duration_s);
            let _ = writeln!(s, "noise_seed = {}", r.noise_seed);
            if self.road_output != "file" {
                let _ = writeln!(s, "road_output = {:?}", self.road_output);
            }
        }
        s
    }

    /// Ids of the injected effects.
    pub fn effect_ids(&self) -> Vec<String> {
        self.effects.iter().map(|e| e.id.clone()).collect()
    }
}
