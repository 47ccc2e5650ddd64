//! # Sim-to-real gap diagnosis, part 1: reader, replay, conditioning, calibration, gap map
//!
//! [`diagnose`] takes a parsed [`reader::Case`] and returns a [`Diagnosis`]: the contract
//! `report.json` content ([`Report`], format `siwms-diagnosis/1`), a Markdown report and the
//! per-run series the CLI plots. The method is documented in `docs/diagnosis.md`.
//!
//! The synthetic "reality" used by the tests lives apart, in [`truth`].

#![allow(clippy::needless_range_loop)] // parallel per-channel / per-sample arrays

pub mod calibrate;
pub mod effects;
pub mod fallback;
#[cfg(feature = "calibrate")]
pub mod hypothesis;
#[cfg(not(feature = "calibrate"))]
/// Without the `calibrate` feature the effect library is not tested.
pub mod hypothesis {
    /// Settings of the effect tests (unused without `calibrate`).
    #[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
    pub struct HypOptions {}
}
pub mod orders;
pub mod reader;
pub mod replay;
pub mod sensors;
pub mod signal;
pub mod sparse;
pub mod truth;

use std::collections::BTreeMap;

use serde::Serialize;

use crate::metrics as indexes;
use crate::params::Config;
use crate::Result;
use calibrate::{CalOptions, CalResult};
use reader::{Case, Issue, Manoeuvre, RefusedRun, RunData, RunRoad};
use replay::{CalParam, ReplayOptions};
use sensors::OUTPUTS;
use signal::{bandpass, energy, mean};

/// Manoeuvre phases, detected from v_vehicle and T_brake_cmd.
pub const PHASES: [&str; 5] = [
    "cruise",
    "brake_onset",
    "abs_high_speed",
    "abs_low_speed",
    "below_cutoff",
];

/// Duration of the brake-onset phase after the command first exceeds the threshold, s.
pub const ONSET_S: f64 = 0.15;
/// Speed separating the high- and low-speed ABS phases, m/s (30 km/h).
pub const V_SPLIT: f64 = 30.0 / 3.6;
/// ABS cut-off speed, m/s (5 km/h, the simulator's default).
pub const V_CUT: f64 = 5.0 / 3.6;

/// A frequency band of the gap map.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Band {
    /// Name.
    pub name: String,
    /// Edges, Hz.
    pub hz: [f64; 2],
    /// The model mode it is built around, Hz (0 for none).
    pub mode_hz: f64,
}

/// The model's own modal frequencies (Hz): body, wheel hop, tyre belt, bearing.
pub fn model_modes(cfg: &Config) -> [f64; 4] {
    let v = &cfg.vehicle;
    let p = &cfg.tire;
    let tau = core::f64::consts::TAU;
    let body = (v.k_sus * p.q_fz1 / (v.k_sus + p.q_fz1) / v.m_s).sqrt() / tau;
    let m_u = v.m_ms + v.m_mr + v.m_t;
    let hop = ((v.k_sus + p.q_fz1) / m_u).sqrt() / tau;
    let belt = (p.k_trd / p.m_t_or(v.m_t)).sqrt() / tau;
    let bearing = (v.k_bear * (1.0 / v.m_ms + 1.0 / v.m_mr)).sqrt() / tau;
    [body, hop, belt, bearing]
}

trait RingMass {
    fn m_t_or(&self, m_t: f64) -> f64;
}
impl RingMass for crate::params::TireParams {
    fn m_t_or(&self, m_t: f64) -> f64 {
        m_t
    }
}

/// The band partition, derived from the model's modes (docs/diagnosis.md §Bands).
pub fn bands(cfg: &Config, dt: f64) -> Vec<Band> {
    let [body, hop, belt, bear] = model_modes(cfg);
    let nyq = 0.5 / dt;
    let e = [
        0.0,
        0.5 * body,
        2.5 * body,
        0.6 * hop,
        2.0 * hop,
        0.6 * belt,
        (belt * bear).sqrt(),
        0.95 * nyq,
    ];
    let names = [
        ("quasi_static", 0.0),
        ("body", body),
        ("abs_cycling", 0.0),
        ("wheel_hop", hop),
        ("relaxation", 0.0),
        ("tyre_belt", belt),
        ("bearing", bear),
    ];
    let mut out = Vec::new();
    for (k, (n, m)) in names.iter().enumerate() {
        let (lo, hi) = (e[k], e[k + 1].min(0.95 * nyq));
        if hi > lo * 1.05 {
            out.push(Band {
                name: (*n).into(),
                hz: [lo, hi],
                mode_hz: *m,
            });
        }
    }
    out
}

/// Phase index of each sample: cruise before the first command above `on`, brake_onset for
/// [`ONSET_S`] after it, then abs_high_speed / abs_low_speed split at [`V_SPLIT`], and
/// below_cutoff once v ≤ [`V_CUT`] or after the last command above `on`.
pub fn detect_phases(t: &[f64], v: &[f64], t_cmd: &[f64], on: f64) -> Vec<usize> {
    let t_on = replay::onset_time(t, t_cmd, on);
    let t_last = t
        .iter()
        .zip(t_cmd)
        .filter(|(_, c)| **c > on)
        .map(|(t, _)| *t)
        .fold(f64::NEG_INFINITY, f64::max);
    t.iter()
        .zip(v)
        .map(|(t, v)| {
            if *t < t_on {
                0
            } else if *v <= V_CUT || *t > t_last {
                4
            } else if *t < t_on + ONSET_S {
                1
            } else if *v > V_SPLIT {
                2
            } else {
                3
            }
        })
        .collect()
}

/// Diagnosis settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnoseOptions {
    /// Replay.
    pub replay: ReplayOptions,
    /// Parameters to calibrate (empty: no calibration).
    pub calibrate: Vec<CalParam>,
    /// Calibration settings.
    pub cal: CalOptions,
    /// Energy ratio to the noise floor above which a cell is significant.
    pub sig_ratio: f64,
    /// Smallest share of the excess energy a significant cell must carry.
    pub min_share: f64,
    /// Smallest above-floor residual energy of a significant cell, as a fraction of its
    /// channel's signal energy (practical significance: 1e-5 is an NRMSE contribution of 0.3 %).
    pub min_excess: f64,
    /// Model-form tolerance: a significant cell's above-floor residual must also exceed
    /// `model_tol²` times the measured signal energy of the same cell (channel × band × phase),
    /// i.e. an RMS mismatch of more than `model_tol` of what was measured there. A nominal
    /// model never matches an independent plant to better than a few per cent in the bands
    /// where the plant responds strongly (a 2 % damping error is 16× the noise in the body
    /// band of a stiff sensor), and that is not an unmodelled effect.
    pub model_tol: f64,
    /// Relative tolerance of the calibrated nominal parameters inside the replay floor: one
    /// replay per calibrated factor, off by `param_tol`, adds its difference from the nominal
    /// replay to the floor ([`RunSeries::floor`]). Near the friction peak the open-loop wheel
    /// turns a 0.3 % friction error into a lock within one window; such a residual is the
    /// model's sensitivity, not an unmodelled effect.
    pub param_tol: f64,
    /// Test the effect library (part 2).
    pub test_effects: bool,
    /// Settings of the effect tests.
    pub effects: hypothesis::HypOptions,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            replay: ReplayOptions::default(),
            calibrate: vec![
                CalParam::MS,
                CalParam::KSus,
                CalParam::CSus,
                CalParam::MuScale,
            ],
            cal: CalOptions {
                polish_evals: NOMINAL_POLISH_EVALS,
                ..CalOptions::default()
            },
            sig_ratio: 16.0,
            min_share: 0.02,
            min_excess: 1e-5,
            model_tol: 0.05,
            param_tol: 0.01,
            test_effects: true,
            effects: hypothesis::HypOptions::default(),
        }
    }
}

/// Where the noise floor of a channel came from.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct NoiseFloor {
    /// RMS of the white measurement noise, channel units.
    pub rms: f64,
    /// `declared` (case.toml), `cruise` (quiet segments) or `whole_run`.
    pub source: String,
}

/// One cell of the gap map.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Localisation {
    /// Channel.
    pub channel: String,
    /// Band edges, Hz.
    pub band_hz: [f64; 2],
    /// Band name.
    pub band: String,
    /// Phase.
    pub phase: String,
    /// Share of the above-floor residual energy (each channel's normalised by its signal energy).
    pub share: f64,
    /// Residual energy over the expected noise + replay-floor energy of the cell, pooled over
    /// the runs (Σ E_r / Σ E_f).
    pub ratio_to_noise: f64,
    /// The same ratio pooled with each run weighted by the inverse of its own floor (the mean
    /// of [`Localisation::by_run`], repeats of one test condition averaged first) over all
    /// conditions but the one that carries most, 0 with fewer than two conditions: a run whose
    /// replay floor is large (near the friction peak the open-loop wheel amplifies every error)
    /// no longer dilutes a gap the other runs show well above theirs, and no single operating
    /// point decides. A cell is significant when either pooling exceeds
    /// [`DiagnoseOptions::sig_ratio`].
    pub ratio_weighted: f64,
    /// Above-floor residual RMS over the measured signal RMS of the same cell (0 when the
    /// residual is at the floor); compared with [`DiagnoseOptions::model_tol`].
    pub rel_to_signal: f64,
    /// The cell's residual energy over its expected noise + floor energy in each run (run id →
    /// ratio): which runs carry the gap (e.g. only the wet ones, only those with the motor on).
    pub by_run: BTreeMap<String, f64>,
    /// Whether the cell is significant.
    pub significant: bool,
}

/// Per-channel gap.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ChannelGap {
    /// ‖r‖ / ‖y − ȳ‖ over all runs.
    pub nrmse: f64,
    /// 100 (1 − NRMSE).
    pub fit_percent: f64,
    /// Samples compared.
    pub n: usize,
}

/// A measured/simulated index pair.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct IndexPair {
    /// From the replay.
    pub sim: f64,
    /// From the measurements.
    pub measured: f64,
}

/// Wheel orders of the order map: once per revolution (imbalance, eccentricity), twice
/// (out-of-round, disc thickness variation) and the SRM commutation (N_r = 6 rotor poles × 4
/// phases = 24 strokes per revolution).
pub const ORDERS: [f64; 3] = [1.0, 2.0, 24.0];

/// Relative bandwidth of the order tracking (±10 % of the order).
pub const ORDER_REL_BW: f64 = 0.1;

/// Smallest share of a channel's residual energy that an order must carry for its cell to be
/// significant: a gap locked to the wheel angle takes a large part of the residual (the
/// brake-torque ripples of seeds 2049–2053: 0.26–0.47 at order 2), while broadband gaps
/// (a damper, a friction) reach the 1× and 2× cells only through the band the order sweeps
/// (shares ≤ 0.1 there; white noise: a few per cent).
pub const ORDER_MIN_SHARE: f64 = 0.1;

/// One wheel-order cell: residual energy locked to the wheel angle.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct OrderCell {
    /// Channel.
    pub channel: String,
    /// Order (per revolution).
    pub order: f64,
    /// Frequency range the order swept over the runs, Hz.
    pub band_hz: [f64; 2],
    /// Phase of the manoeuvre that holds most of the order's residual energy.
    pub phase: String,
    /// Residual energy of the order over the expected noise + replay-floor energy, pooled over
    /// the runs (Σ E_r / Σ E_f).
    pub ratio_to_noise: f64,
    /// The same ratio with each run weighted by the inverse of its own floor, repeats of one
    /// test condition averaged first, over all conditions but the one that carries most (0 with
    /// fewer than two conditions): the gap map's second pooling
    /// ([`Localisation::ratio_weighted`]). A run whose replay floor carries the order (near the
    /// friction peak, or a brake command the closed ABS loop shaped around a ripple) no longer
    /// dilutes an order the other conditions show well above theirs.
    pub ratio_weighted: f64,
    /// Order energy as a fraction of the residual energy over the same samples.
    pub share_of_residual: f64,
    /// Above-floor order energy over the measured signal's order energy, square-rooted (an
    /// RMS ratio, as [`Localisation::rel_to_signal`]).
    pub rel_to_signal: f64,
    /// The order's residual energy over its expected noise + floor energy in each run.
    pub by_run: BTreeMap<String, f64>,
    /// The pooled ratio over all runs but the one with the largest ratio (0 with one run): an
    /// order gap must be replicated, as a wheel-angle-locked force is in every run it acts in,
    /// while one run's replay that parts from the measured wheel carries broadband energy into
    /// every order band of that run alone.
    pub ratio_without_top_run: f64,
    /// ratio_to_noise and ratio_without_top_run above the significance ratio of the gap map (or
    /// ratio_weighted above it, which rests on two conditions at least), share_of_residual at
    /// least [`ORDER_MIN_SHARE`] and rel_to_signal at least
    /// [`DiagnoseOptions::model_tol`]: a gap of its own, reported in the localisation (band
    /// `order_<k>x`) when the gap map has none there.
    pub significant: bool,
}

impl OrderCell {
    /// The cell as a localisation (band `order_<k>x` over the swept frequencies; share: the
    /// order's share of the channel's residual).
    pub fn as_localisation(&self) -> Localisation {
        Localisation {
            channel: self.channel.clone(),
            band_hz: self.band_hz,
            band: format!("order_{}x", self.order),
            phase: self.phase.clone(),
            share: self.share_of_residual,
            ratio_to_noise: self.ratio_to_noise,
            ratio_weighted: self.ratio_weighted,
            rel_to_signal: self.rel_to_signal,
            by_run: self.by_run.clone(),
            significant: self.significant,
        }
    }
}

/// A gap locked to the wheel angle counts where the gap map does not already hold it: each
/// significant order cell not covered by a significant cell of the same channel and phase
/// whose band overlaps the order's swept frequencies is appended to `localisation` (band
/// `order_<k>x`). Why: a ripple confined to the stops of one test condition, whose floors
/// spread it below the gap map's ratio in every band (seed-2053 c002, a 65x brake-torque
/// ripple).
fn add_order_gaps(localisation: &mut Vec<Localisation>, order_map: &[OrderCell]) {
    for o in order_map.iter().filter(|o| o.significant) {
        let held = localisation.iter().any(|c| {
            c.channel == o.channel
                && c.band_hz[0] < o.band_hz[1]
                && o.band_hz[0] < c.band_hz[1]
                && c.phase == o.phase
        });
        if !held {
            localisation.push(o.as_localisation());
        }
    }
}

/// The order map: each channel's residual tracked at [`ORDERS`] of the measured wheel angle
/// (`diagnose::orders`), pooled over runs, against unit white noise through the same tracking
/// times σ² plus the replay floor's order energy. The samples of a run's floor mask
/// ([`RunSeries::floor_mask`]) are zeroed in its residual, floor and measured signal before
/// the tracking (the noise's expected energy keeps them: conservative by at most the mask's
/// share).
fn order_cells(
    case: &Case,
    analysed: &[Analysed],
    opts: &DiagnoseOptions,
    floors: &BTreeMap<String, NoiseFloor>,
) -> Vec<OrderCell> {
    const NO: usize = ORDERS.len();
    let np = PHASES.len();
    let mut out = Vec::new();
    let run_data: Vec<&reader::RunData> = analysed
        .iter()
        .map(|a| {
            case.runs
                .iter()
                .find(|x| x.id == a.series.id)
                .expect("analysed run in the case")
        })
        .collect();
    let cond = conditions(&run_data);
    for (c, ch) in OUTPUTS.iter().enumerate() {
        let Some(fl) = floors.get(*ch) else { continue };
        let s2 = fl.rms * fl.rms;
        let mut e = [0.0; NO];
        let mut en = [0.0; NO];
        let mut er = [0.0; NO];
        let mut em = [0.0; NO];
        let mut e_ph = vec![[0.0; NO]; np];
        // Per run (id, E_r, E_f, condition) of each order: its ratio, the pooling without the
        // top run and the weighted pooling.
        let mut per_run: [Vec<(&str, f64, f64, usize)>; NO] = Default::default();
        let mut fmin = f64::INFINITY;
        let mut fmax: f64 = 0.0;
        for (ia, a) in analysed.iter().enumerate() {
            let (Some(r), Some(meas)) = (&a.series.resid[c], &a.series.meas[c]) else {
                continue;
            };
            let Some(w) = run_data[ia].col("omega_wheel") else {
                continue;
            };
            let t = &a.series.t;
            let unmasked = |x: &[f64]| -> Vec<f64> {
                let mask = &a.series.floor_mask;
                x.iter()
                    .enumerate()
                    .map(|(i, v)| if mask.get(i) == Some(&true) { 0.0 } else { *v })
                    .collect()
            };
            let mu = mean(meas);
            let m_c: Vec<f64> = meas.iter().map(|v| v - mu).collect();
            let (Ok(m), Ok(nz), Ok(mm)) = (
                orders::order_map(t, w, &unmasked(r), &ORDERS, ORDER_REL_BW),
                orders::noise_order_energy(t, w, &ORDERS, ORDER_REL_BW, 0x0D0 + c as u64),
                orders::order_map(t, w, &unmasked(&m_c), &ORDERS, ORDER_REL_BW),
            ) else {
                continue;
            };
            // The floor's energy by order, its components' summed.
            let mut fl_e = [0.0; NO];
            for f in a.series.floor.get(c).into_iter().flatten() {
                if let Ok(o) = orders::order_map(t, w, &unmasked(f), &ORDERS, ORDER_REL_BW) {
                    for (e, x) in fl_e.iter_mut().zip(&o) {
                        *e += x.energy;
                    }
                }
            }
            for k in 0..NO {
                let en_r = s2 * nz[k].energy + fl_e[k];
                e[k] += m[k].energy;
                en[k] += en_r;
                em[k] += mm[k].energy;
                er[k] += if m[k].share > 0.0 {
                    m[k].energy / m[k].share
                } else {
                    0.0
                };
                if en_r > 0.0 {
                    per_run[k].push((&a.series.id, m[k].energy, en_r, cond[ia]));
                }
                // Where the order's energy lies: a_k²/2 is its mean power per sample.
                for (i, (env, ok)) in m[k].envelope.iter().zip(&m[k].valid).enumerate() {
                    if *ok {
                        if let Some(p) = a.series.phase.get(i) {
                            e_ph[*p][k] += 0.5 * env * env;
                        }
                    }
                }
            }
            let wmax = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let wmin = w
                .iter()
                .map(|v| v.abs())
                .filter(|v| *v >= orders::DEFAULT_OMEGA_MIN)
                .fold(f64::INFINITY, f64::min);
            fmin = fmin.min(wmin / core::f64::consts::TAU);
            fmax = fmax.max(wmax / core::f64::consts::TAU);
        }
        for (k, ord) in ORDERS.iter().enumerate() {
            if en[k] <= 0.0 {
                continue;
            }
            let ratio = e[k] / en[k];
            let share = if er[k] > 0.0 { e[k] / er[k] } else { 0.0 };
            let rel = ((e[k] - en[k]).max(0.0) / em[k].max(1e-300)).sqrt();
            let p_max = (0..np)
                .max_by(|x, y| e_ph[*x][k].total_cmp(&e_ph[*y][k]))
                .unwrap_or(0);
            let top = per_run[k]
                .iter()
                .max_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)));
            let without_top = match top {
                Some((_, et, ft, _)) if per_run[k].len() >= 2 && en[k] - ft > 0.0 => {
                    (e[k] - et) / (en[k] - ft)
                }
                _ => 0.0,
            };
            let pooled: Vec<(f64, f64, usize)> = per_run[k]
                .iter()
                .map(|(_, er, ef, c)| (*er, *ef, *c))
                .collect();
            let (_, weighted) = pooled_ratios(&pooled);
            out.push(OrderCell {
                channel: (*ch).to_string(),
                order: *ord,
                band_hz: [ord * fmin.min(fmax), ord * fmax],
                phase: PHASES[p_max].to_string(),
                ratio_to_noise: ratio,
                ratio_weighted: weighted,
                share_of_residual: share,
                rel_to_signal: rel,
                by_run: per_run[k]
                    .iter()
                    .map(|(id, er, ef, _)| ((*id).to_string(), er / ef))
                    .collect(),
                ratio_without_top_run: without_top,
                significant: ((ratio > opts.sig_ratio && without_top > opts.sig_ratio)
                    || weighted > opts.sig_ratio)
                    && share >= ORDER_MIN_SHARE
                    && rel >= opts.model_tol,
            });
        }
    }
    out
}

/// gap_before / gap_after.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct Gap {
    /// By channel.
    pub per_channel: BTreeMap<String, ChannelGap>,
    /// Paper indexes (rva, rtdl, lafr, snr), means over the ABS runs.
    pub indexes: BTreeMap<String, IndexPair>,
    /// Share of the braking time (brake onset and ABS phases, all runs compared in time) in
    /// which the replayed wheel runs away from the measured one (`runs[].runaway_s` pooled;
    /// 0 without braking).
    pub runaway_share: f64,
    /// gap_after only: the shrink of every significant cell of gap_before.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub cells: Vec<CellShrink>,
}

/// How far one gap-map cell shrinks with the accepted effects (1 − E_after/E_before).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CellShrink {
    /// Channel.
    pub channel: String,
    /// Band name.
    pub band: String,
    /// Band edges, Hz.
    pub band_hz: [f64; 2],
    /// Phase.
    pub phase: String,
    /// Share before.
    pub share_before: f64,
    /// Shrink of the residual energy of the cell.
    pub shrink: f64,
}

/// An effect entry (part 2 fills these).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EffectEntry {
    /// Effect id.
    pub id: String,
    /// Parameters.
    pub params: BTreeMap<String, f64>,
    /// Held-out shrink, 1 − SSE_after/SSE_before on the held-out runs, on the
    /// `affected_channels` (the signature's channels when that list is empty).
    pub heldout_shrink: f64,
    /// The channels the held-out shrink is measured on: those where the fitted effect changes
    /// the held-out prediction by at least the channel's noise rms. Empty: the effect's
    /// signature channels (it changed none by that much).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub affected_channels: Vec<String>,
    /// Evidence.
    pub evidence: BTreeMap<String, f64>,
    /// Accepted (candidates only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accepted: Option<bool>,
    /// Forward-selection step at which it was tested (0: alone, 1: with the first accepted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<usize>,
    /// Confounding: effect parameters correlated with nominal ones, and confusable effects.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub confounded_with: Vec<String>,
    /// The experiment that would discriminate, when confounded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discriminate: Option<String>,
}

/// Calibrated parameter.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CalibratedParam {
    /// Key.
    pub key: String,
    /// Nominal value.
    pub nominal: f64,
    /// Estimate.
    pub estimate: f64,
    /// 1σ of the estimate (same unit): noise and model-form parts in quadrature.
    pub sigma: f64,
    /// Noise part of σ (Gauss–Newton covariance, inflated for correlated residuals).
    pub sigma_noise: f64,
    /// Model-form part of σ: the shift of the estimate under a numerically refined model.
    pub sigma_model: f64,
}

/// Calibration summary.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct CalibrationReport {
    /// Parameters.
    pub params: Vec<CalibratedParam>,
    /// Correlation of the log-factors.
    pub correlation: Vec<Vec<f64>>,
    /// Cost before / after.
    pub cost_before: f64,
    /// Cost after.
    pub cost_after: f64,
    /// Cost where the trust region stopped, before the derivative-free polish
    /// (docs/diagnosis.md §4).
    pub cost_gradient: f64,
    /// Replays of the training set.
    pub n_evals: usize,
    /// Covariance inflation for correlated residuals.
    pub inflation: f64,
    /// Training runs.
    pub training_runs: Vec<String>,
}

/// Residual whiteness and input correlation of a channel.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Whiteness {
    /// Ljung–Box Q over 20 lags (pooled over runs: mean).
    pub ljung_box_q: f64,
    /// Its p-value (small: not white).
    pub p_value: f64,
    /// Largest |ρ| of the residual with T_brake_cmd over ±50 samples.
    pub xcorr_brake_cmd: f64,
    /// Largest |ρ| with T_motor (0 when absent).
    pub xcorr_motor: f64,
}

/// Per-run summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunSummary {
    /// Id.
    pub id: String,
    /// Manoeuvre.
    pub manoeuvre: Manoeuvre,
    /// Samples.
    pub n: usize,
    /// Median sample period, s.
    pub dt: f64,
    /// Phase durations, s.
    pub phase_s: BTreeMap<String, f64>,
    /// Time skew of each channel against the model (s; positive: measurement late).
    pub skew_s: BTreeMap<String, f64>,
    /// Indexes (sim, measured).
    pub indexes: BTreeMap<String, IndexPair>,
    /// Whether the run is compared with the replay in time (false for a road known only by
    /// its class).
    pub compared_in_time: bool,
    /// Gaps (t before, t after).
    pub gaps: Vec<(f64, f64)>,
    /// Braking time (s: brake onset and both ABS phases) compared in time.
    pub braking_s: f64,
    /// Braking time (s) in which the replayed wheel, as its sensor reports it, departs from
    /// the measured one by more than a slip of 0.1 (r_t·|ω_m − ω_r|/|v_m|): the replay has
    /// run towards lock or spin-up there ([`replay_runaway_s`]), by phase.
    pub runaway_s: BTreeMap<String, f64>,
    /// Sensor offsets taken out of the comparison ([`OFFSET_FREE`]): the measured mean minus
    /// the replayed mean of each such channel present (m for z_susp, m/s² for the
    /// accelerometers). Against a vertical accelerometer's noise, an offset well beyond
    /// σ/√n is its bias.
    pub offset: BTreeMap<String, f64>,
}

/// Which model a basin move replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BasinKind {
    /// The null (nominal parameters alone): the selection restarts from the new null
    /// (docs/diagnosis.md §8).
    Null,
    /// The current model (nominal parameters and the effects accepted so far): the step is
    /// repeated from it.
    Current,
}

/// A better point of the null or current model found by an effect's joint fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BasinMove {
    /// Selection step (0: first effect).
    pub step: usize,
    /// The effect whose joint fit found the point.
    pub found_by: String,
    /// The model moved.
    pub kind: BasinKind,
    /// Whitened residual energy of that model before the move.
    pub sse_before: f64,
    /// Whitened residual energy at the new point.
    pub sse_after: f64,
}

/// The contract report (`report.json`), with extra keys after the contract ones.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Report {
    /// `siwms-diagnosis/1`.
    pub format: String,
    /// `none` | `effect` | `unexplained`.
    pub status: String,
    /// Accepted effects (empty in part 1).
    pub effects: Vec<EffectEntry>,
    /// Tested effects (empty in part 1).
    pub candidates: Vec<EffectEntry>,
    /// Significant cells, largest share first.
    pub localisation: Vec<Localisation>,
    /// Gap of the nominal (calibrated) model.
    pub gap_before: Gap,
    /// Gap with the accepted effects (= gap_before when none).
    pub gap_after: Gap,
    /// Significant cells left with the accepted effects.
    pub remaining: Vec<Localisation>,
    /// Screening score of every applicable effect (fraction of the residual energy removed).
    pub screening: BTreeMap<String, f64>,
    /// The same on each effect's own signature channels (fraction of their residual energy).
    pub screening_own: BTreeMap<String, f64>,
    /// Wheel-order bands (1×, 2×, 24× commutation) of the residual, by channel.
    pub order_map: Vec<OrderCell>,
    /// Status `unexplained` only: the missing force of each equation of motion, by sparse
    /// regression on state features (never a library effect).
    pub fallback: Vec<fallback::EquationFit>,
    /// Case name.
    pub case: String,
    /// Bands used.
    pub bands: Vec<Band>,
    /// Noise floors.
    pub noise_floor: BTreeMap<String, NoiseFloor>,
    /// Calibration.
    pub calibration: CalibrationReport,
    /// Whiteness.
    pub whiteness: BTreeMap<String, Whiteness>,
    /// Every cell of the gap map (all, not only the significant ones).
    pub gap_map: Vec<Localisation>,
    /// Runs diagnosed.
    pub runs: Vec<RunSummary>,
    /// Runs refused.
    pub refused: Vec<RefusedRun>,
    /// Reader issues.
    pub issues: Vec<Issue>,
    /// Replay design.
    pub replay: BTreeMap<String, f64>,
    /// Moves of the null or current model to a better point of its own found by an effect's
    /// joint fit (omitted when none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub basin_moves: Vec<BasinMove>,
}

/// Series of one run for the figures.
#[derive(Debug, Clone)]
pub struct RunSeries {
    /// Id.
    pub id: String,
    /// Time.
    pub t: Vec<f64>,
    /// Phase index per sample.
    pub phase: Vec<usize>,
    /// Measured, by [`OUTPUTS`] index.
    pub meas: Vec<Option<Vec<f64>>>,
    /// Simulated through the sensor stage, by [`OUTPUTS`] index.
    pub sim: Vec<Vec<f64>>,
    /// Residual (None: not compared in time).
    pub resid: Vec<Option<Vec<f64>>>,
    /// Median sample period.
    pub dt: f64,
    /// Window starts.
    pub window_starts: Vec<f64>,
    /// Replay floor by channel, in independent components whose energies add: the refined
    /// replay (reset jitter, half step, twice the tyre elements, the command half a sample
    /// late), then one replay per calibrated factor off by `param_tol`, each minus the nominal
    /// replay through the sensor stage and compared as the residual is (empty when not
    /// computed).
    pub floor: Vec<Vec<Vec<f64>>>,
    /// Samples where the refined replay's wheel runs away from the nominal replay's
    /// ([`replay::wheel_runaway`]; empty when it does not, or when the floor is not computed):
    /// the order map leaves them out of residual, floor and measured signal.
    pub floor_mask: Vec<bool>,
    /// The residual of the replay whose window grid is shifted by half a window
    /// ([`replay::GAP_GRID_SHIFT`]), by channel as `resid` (empty when the floor is not
    /// computed). The gap map takes, run by run and cell by cell, the smaller residual energy
    /// of the two grids: a reset that the replayed wheel runs away from near the friction
    /// peak is an artefact of the grid, not a gap of the plant.
    pub resid_alt: Vec<Option<Vec<f64>>>,
}

/// Everything the diagnosis produces.
#[derive(Debug, Clone)]
pub struct Diagnosis {
    /// report.json.
    pub report: Report,
    /// Per-run series.
    pub series: Vec<RunSeries>,
    /// report.md.
    pub markdown: String,
}

pub(crate) fn median_dt(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(1e-3)
}

const VERTICAL: [&str; 4] = ["az_body", "Fz_tire", "z_susp", "az_axle"];

/// Channels whose zero is a sensor offset, compared as changes about their run mean: the
/// suspension deflection (data format: "compare changes, not absolute values") and the two
/// vertical accelerometers, whose bias no dynamics can explain. Over a run the body and the
/// axle keep their ride height, so their mean vertical acceleration is the change of their
/// vertical speed over the run's length — one number per run, which the measured and the
/// replayed series share to within the noise; a bias of 0.05 m/s² on az_body, compared
/// absolutely, made two null cases of seed 2055 `unexplained` (its 0–0.7 Hz band, every
/// phase). ax_body is compared absolutely: its mean is the deceleration, which v_vehicle
/// checks.
pub(crate) const OFFSET_FREE: [&str; 3] = ["z_susp", "az_body", "az_axle"];

/// Whether `run` is compared with the replay in time. A road known only by
/// its ISO class (no profile, no `road_z`, no seed) is replayed flat, and the road drives
/// every channel: the vertical ones directly, ω and ax_body through the tyre load and, when
/// braking, the ABS. On a seed-2034 null case replayed this way ω and ax_body were 18 % NRMSE
/// off in braking (100× their noise in the wheel-hop band; a brake lag was named with a
/// held-out shrink of 0.65), and ω 80× its noise in the wheel-hop band at constant speed.
/// Such runs are therefore not compared in time on any channel (`W_ROAD_CLASS_ONLY`).
pub(crate) fn compared_in_time(run: &RunData) -> bool {
    !matches!(run.road, RunRoad::Iso { seed: None, .. })
}

/// Noise floor of a channel of the case: declared, else from quiet (cruise) segments.
fn noise_floor(case: &Case, ch: &str) -> Option<NoiseFloor> {
    if let Some(r) = case.sensor(ch).noise_rms {
        return Some(NoiseFloor {
            rms: r,
            source: "declared".into(),
        });
    }
    let mut cruise = Vec::new();
    let mut whole = Vec::new();
    for run in &case.runs {
        let Some(x) = run.col(ch) else { continue };
        let ph = detect_phases(
            run.t(),
            run.col("v_vehicle").unwrap_or(x),
            run.col("T_brake_cmd").unwrap_or(x),
            5.0,
        );
        for i in 1..x.len() {
            let d = x[i] - x[i - 1];
            whole.push(d);
            if ph[i] == 0 && ph[i - 1] == 0 {
                cruise.push(d);
            }
        }
    }
    let est = |d: &[f64]| (signal::energy(d) / d.len() as f64 / 2.0).sqrt();
    if cruise.len() >= 50 {
        Some(NoiseFloor {
            rms: est(&cruise),
            source: "cruise".into(),
        })
    } else if whole.len() >= 50 {
        Some(NoiseFloor {
            rms: est(&whole),
            source: "whole_run".into(),
        })
    } else {
        None
    }
}

/// One replayed run: series for the figures and its summary.
pub(crate) struct Analysed {
    /// Series.
    pub series: RunSeries,
    /// Summary.
    pub summary: RunSummary,
}

/// The case as the diagnosis replays it (None: `case` itself) and its nominal stage: the
/// initial states of runs without a road history estimated at the nominal model
/// ([`settle_initial_states`]), the calibration run on them, then the initial states
/// estimated again at the calibrated factors (a mismatched nominal model biases the first
/// estimate; the calibration itself moves by far less than its σ when re-run, so it is not
/// repeated).
fn prepare(case: &Case, opts: &DiagnoseOptions) -> Result<(Option<Case>, NominalStage)> {
    let Some(c1) = settle_initial_states(case, &[], opts)? else {
        return Ok((None, nominal_stage(case, opts)?));
    };
    let stage = nominal_stage(&c1, opts)?;
    let c2 = settle_initial_states(&c1, &stage.2, opts)?.unwrap_or(c1);
    Ok((Some(c2), stage))
}

/// Shortest road history behind x = 0 that lets the pre-roll settle the body, s of travel at
/// the initial speed (about two time constants 1/(ζ ω_b) of the body mode with Table 2).
pub const SETTLED_HISTORY_S: f64 = 0.4;

/// Initial span (s) of a run without road history ([`lacks_road_history`]) whose vertical
/// residuals are not compared (set to zero). The eight initial-state numbers of
/// [`settle_initial_states`] settle the body and the wheel, not the tyre belt's and the
/// bearing's tens of ms of ringing: on the seed-2034 null case c000 with its road files cut
/// at x = 0 the first 30 ms held half of az_axle's residual energy (NRMSE 0.0245, with the
/// road history 0.0109; from 30 ms on 0.0126, from 60 ms 0.0112) and made the case
/// `unexplained` in the tyre-belt band of the cruise.
pub const UNSETTLED_SKIP_S: f64 = 0.06;

/// Shortest span of the initial-state fit of [`settle_initial_states`], s.
pub const SETTLE_FIT_MIN_S: f64 = 0.5;
/// How far into the braking the initial-state fit reaches, s.
pub const SETTLE_FIT_AFTER_ONSET_S: f64 = 0.2;

/// Whether the road of `run` starts too close behind the contact point for the pre-roll to
/// settle the suspension ([`SETTLED_HISTORY_S`]): a road measured in time (`road_z`), or a
/// road file that begins at x ≈ 0.
pub(crate) fn lacks_road_history(run: &RunData) -> bool {
    match &run.road {
        RunRoad::Measured { x, .. } => {
            -x.first().copied().unwrap_or(0.0) < SETTLED_HISTORY_S * run.v0_mps.max(0.1)
        }
        _ => false,
    }
}

/// Unit perturbations of the initial vertical state for [`settle_initial_states`], in the
/// order of [`RunData::body_ic`] (positions m, velocities m/s).
const BODY_IC_UNIT: [f64; 8] = [1e-3, 1e-2, 1e-4, 1e-2, 1e-5, 1e-3, 1e-6, 1e-3];

/// A copy of `case` with the initial vertical state estimated for every run whose road
/// starts too close behind the contact point for the pre-roll to settle the suspension
/// ([`SETTLED_HISTORY_S`]): a road measured in time (`road_z`), or a road file that begins at
/// x ≈ 0. None when no run needs it.
///
/// Started from static equilibrium, the replay's body rings at its own mode for about a
/// second, its wheel at the wheel hop for 50–100 ms, ring and rotor at the tyre-belt and
/// bearing modes for a few tens of ms, where the vehicle had been moving over the road before
/// t = 0: transients the size of the road response itself, which no effect or parameter
/// explains. The modes are nearly linear about the static state, so their free responses are
/// sums of the responses to unit offsets of the position and velocity of four coordinates
/// ([`RunData::body_ic`]). Each pass replays the run at the current estimate and at the
/// eight unit offsets (the model of `case` with the calibration `factors`, no effect), and
/// fits the eight coefficients by least squares on the vertical
/// channels (az_body, z_susp and az_axle with their means removed ([`OFFSET_FREE`]), Fz_tire,
/// each over its noise
/// floor) from t = 0 to [`SETTLE_FIT_AFTER_ONSET_S`] after the brake onset (at least
/// [`SETTLE_FIT_MIN_S`]). Two passes.
pub fn settle_initial_states(
    case: &Case,
    factors: &[(CalParam, f64)],
    opts: &DiagnoseOptions,
) -> Result<Option<Case>> {
    let needs = lacks_road_history;
    if !case.runs.iter().any(needs) {
        return Ok(None);
    }
    let chans: Vec<(usize, &str, f64)> = VERTICAL
        .iter()
        .filter_map(|c| {
            let k = sensors::output_index(c)?;
            let f = noise_floor(case, c)?;
            (f.rms > 0.0).then_some((k, *c, f.rms))
        })
        .collect();
    let ics = map_runs(&case.runs, |run| {
        if needs(run) {
            settle_run(case, run, factors, &chans, opts)
        } else {
            Ok(run.body_ic)
        }
    })?;
    let mut out = case.clone();
    for (run, ic) in out.runs.iter_mut().zip(ics) {
        run.body_ic = ic;
    }
    Ok(Some(out))
}

/// One run of [`settle_initial_states`]: its estimated [`RunData::body_ic`].
fn settle_run(
    case: &Case,
    run: &RunData,
    factors: &[(CalParam, f64)],
    chans: &[(usize, &str, f64)],
    opts: &DiagnoseOptions,
) -> Result<[f64; 8]> {
    const K: usize = BODY_IC_UNIT.len();
    let mut run = run.clone();
    // The fit's span: up to SETTLE_FIT_AFTER_ONSET_S into the braking (its load transfer
    // and slip cycling make the free responses no longer add up), at least
    // SETTLE_FIT_MIN_S.
    let t = run.t();
    let t_onset = replay::onset_time(
        t,
        run.col("T_brake_cmd").unwrap_or(&[]),
        opts.replay.brake_on_nm,
    );
    let t_fit = (t[0] + SETTLE_FIT_MIN_S).max(t_onset + SETTLE_FIT_AFTER_ONSET_S);
    let n_fit = t.partition_point(|x| *x <= t_fit);
    for _ in 0..2 {
        let base = replay::replay(&case.config, &run, factors, &opts.replay)?;
        let mut basis = Vec::with_capacity(K);
        for (k, unit) in BODY_IC_UNIT.iter().enumerate() {
            let mut r = run.clone();
            r.body_ic[k] += unit;
            basis.push(replay::replay(&case.config, &r, factors, &opts.replay)?);
        }
        // Normal equations of min Σ_ch Σ_i ((m − s0 − Σ_j a_j (s_j − s0))/σ)².
        let mut a = nalgebra::SMatrix::<f64, K, K>::zeros();
        let mut g = nalgebra::SVector::<f64, K>::zeros();
        for &(k, name, sigma) in chans {
            let Some(m) = run.col(name) else { continue };
            let c = |v: &[f64]| {
                if OFFSET_FREE.contains(&name) {
                    mean(v)
                } else {
                    0.0
                }
            };
            let (cm, c0) = (c(m), c(&base.ch[k]));
            let cb: [f64; K] = core::array::from_fn(|j| c(&basis[j].ch[k]));
            for i in 0..m.len().min(base.ch[k].len()).min(n_fit) {
                let s0 = base.ch[k][i] - c0;
                let r = (m[i] - cm - s0) / sigma;
                let b: [f64; K] =
                    core::array::from_fn(|j| (basis[j].ch[k][i] - cb[j] - s0) / sigma);
                for p in 0..K {
                    g[p] += b[p] * r;
                    for q in 0..K {
                        a[(p, q)] += b[p] * b[q];
                    }
                }
            }
        }
        let Some(step) = a.cholesky().map(|ch| ch.solve(&g)) else {
            break;
        };
        if !step.iter().all(|x| x.is_finite()) {
            break;
        }
        for k in 0..K {
            run.body_ic[k] += step[k] * BODY_IC_UNIT[k];
        }
    }
    Ok(run.body_ic)
}

/// `run` with its T_brake_cmd and T_motor delayed by `delay` s (linear interpolation).
fn shift_command(run: &RunData, delay: f64) -> RunData {
    let mut r = run.clone();
    let t = run.t().to_vec();
    for name in ["T_brake_cmd", "T_motor"] {
        let Some(k) = reader::channel_index(name) else {
            continue;
        };
        if let Some(Some(x)) = r.columns.get_mut(k) {
            let orig = x.clone();
            let mut hint = 0usize;
            for (i, v) in x.iter_mut().enumerate() {
                *v = signal::interp(&t, &orig, t[i] - delay, &mut hint);
            }
        }
    }
    r
}

/// The sensor-stage effects of `effects` applied to the simulated channel `ch` (after the
/// declared sensor filter).
pub(crate) fn sensor_effects(
    effects: &[effects::EffectValue],
    run_index: usize,
    ch: &str,
    t: &[f64],
    mut s: Vec<f64>,
) -> Vec<f64> {
    use effects::EffectId;
    for e in effects {
        match e.id {
            EffectId::AccelLowpass if ch == "az_body" || ch == "ax_body" => {
                s = effects::lowpass(t, &s, e.get("fc_hz", run_index));
            }
            EffectId::WheelSpeedQuantization if ch == "omega_wheel" => {
                s = effects::tone_ring(
                    t,
                    &s,
                    e.get("teeth", run_index),
                    e.get("latency_s", run_index).max(0.0),
                );
            }
            _ => {}
        }
    }
    s
}

/// Replays one run and forms the residuals.
fn analyse_run(
    case: &Case,
    run: &RunData,
    factors: &[(CalParam, f64)],
    opts: &DiagnoseOptions,
    floors: Option<&BTreeMap<String, NoiseFloor>>,
) -> Result<Analysed> {
    analyse_run_with(case, run, 0, factors, &[], opts, floors)
}

/// [`analyse_run`] with the model extended by `effects`; `run_index` is the run's position in
/// the case (per-run effect parameters).
pub(crate) fn analyse_run_with(
    case: &Case,
    run: &RunData,
    run_index: usize,
    factors: &[(CalParam, f64)],
    effects: &[effects::EffectValue],
    opts: &DiagnoseOptions,
    floors: Option<&BTreeMap<String, NoiseFloor>>,
) -> Result<Analysed> {
    let sim = replay::replay_with(&case.config, run, run_index, factors, effects, &opts.replay)?;
    // The gap map's second replay, its window grid shifted by half a window
    // ([`RunSeries::resid_alt`]); only where the floor is computed.
    let shifted_grid = ReplayOptions {
        grid_shift: replay::GAP_GRID_SHIFT,
        ..opts.replay
    };
    let sim_alt = floors
        .map(|_| {
            replay::replay_with(
                &case.config,
                run,
                run_index,
                factors,
                effects,
                &shifted_grid,
            )
        })
        .transpose()?;
    // The replays of the floor (the refined one, then one per calibrated factor off by its
    // tolerance) and where any of their wheels runs away from the nominal one.
    let (floor_sims, floor_mask): (Vec<replay::SimOutputs>, Vec<bool>) = match floors {
        None => (vec![], vec![]),
        Some(fl) => {
            let sv = fl.get("v_vehicle").map_or(0.0, |f| f.rms);
            let sw = fl.get("omega_wheel").map_or(0.0, |f| f.rms);
            let mut o2 = opts.replay.refined();
            o2.reset_jitter = Some((sv, sw, 0xF100_u64 ^ run.id.len() as u64));
            // The refined model: half the step and twice the tyre elements (numerical
            // model-form error is not a gap the diagnosis can name).
            let mut fine = case.config.clone();
            fine.tire.n_tr = (fine.tire.n_tr * 2.0).min(400.0);
            // The command's timing is known to half a sample only: the refined replay takes
            // it half a sample late (input-reconstruction floor; near the friction peak the
            // open-loop wheel amplifies even that).
            let shifted = shift_command(run, 0.5 * median_dt(run.t()));
            let mut sims = vec![replay::replay_with(
                &fine, &shifted, run_index, factors, effects, &o2,
            )?];
            // The calibrated parameters within their tolerance, one at a time: their
            // contributions' energies add up to the floor's expectation over independent
            // errors. One joint draw of signs was that expectation's noisy estimate: it
            // cancels or doubles (m_s and k_sus tilted alike or apart leave the body
            // frequency as it is or move it twice), and two repeats of one stop, drawn apart,
            // had z_susp floors 350× apart in the body band of their cruise (seed-2068 c017).
            for q in 0..factors.len() {
                let mut tilted = factors.to_vec();
                tilted[q].1 *= 1.0 + opts.param_tol;
                sims.push(replay::replay_with(
                    &case.config,
                    run,
                    run_index,
                    &tilted,
                    effects,
                    &opts.replay,
                )?);
            }
            // Where a floor replay's wheel runs away from the nominal one, the replay itself
            // is undetermined: its floor there is one draw of a lock that a half-sample shift
            // triggers or not (seed-2053 c002: two repeats of one stop, order-2 residual
            // energy 728 and 725, floors 94 and 8.5).
            let v_m = run.col("v_vehicle").expect("req");
            let mut mask: Vec<bool> = Vec::new();
            for m in sims.iter().filter_map(|alt| {
                replay::wheel_runaway(run.t(), v_m, &alt.ch[1], &sim.ch[1], case.config.tire.r_t)
            }) {
                if mask.is_empty() {
                    mask = m;
                } else {
                    for (a, b) in mask.iter_mut().zip(&m) {
                        *a |= b;
                    }
                }
            }
            (sims, mask)
        }
    };
    let t = run.t().to_vec();
    let dt = median_dt(&t);
    let compared = compared_in_time(run);
    let road_band = run.road_band_hz();
    let unsettled = lacks_road_history(run);
    let mut meas = Vec::new();
    let mut simf = Vec::new();
    let mut resid = Vec::new();
    let mut resid_alt = Vec::new();
    let mut floor = Vec::new();
    let mut offset = BTreeMap::new();
    // Measured minus simulated (after the sensor stage) as compared: the offset-free channels
    // about their means (the offset, measured mean − replayed mean, is returned), the vertical
    // ones in the band the road resolves and not over an unknown history.
    let compare = |ch: &str, m: &[f64], s: &mut [f64]| -> (Vec<f64>, Option<f64>) {
        let mut off = None;
        if OFFSET_FREE.contains(&ch) {
            // The zero is a sensor offset: compare changes.
            let (mm, ms) = (mean(m), mean(s));
            off = Some(mm - ms);
            for v in s.iter_mut() {
                *v += mm - ms;
            }
        }
        let mut r: Vec<f64> = m.iter().zip(s.iter()).map(|(a, b)| a - b).collect();
        if let (true, Some(f)) = (VERTICAL.contains(&ch), road_band) {
            // Compared only in the band the road file resolves (`N_ROAD_COARSE`).
            r = bandpass(&r, dt, 0.0, f);
        }
        if VERTICAL.contains(&ch) && unsettled {
            // Not compared: the tyre-belt and bearing transients of the unknown history.
            let t_end = t[0] + UNSETTLED_SKIP_S;
            for (ri, ti) in r.iter_mut().zip(&t) {
                if *ti < t_end {
                    *ri = 0.0;
                }
            }
        }
        (r, off)
    };
    let sensed = |ch: &str, x: &[f64]| {
        sensor_effects(
            effects,
            run_index,
            ch,
            &t,
            sensors::apply_filter(&case.sensor(ch), dt, x),
        )
    };
    for (k, ch) in OUTPUTS.iter().enumerate() {
        let m = run.col(ch).map(|x| x.to_vec());
        let mut s = sensed(ch, &sim.ch[k]);
        let (r, r_alt) = match (&m, compared) {
            (Some(m), true) => {
                let (r, off) = compare(ch, m, &mut s);
                if let Some(o) = off {
                    offset.insert((*ch).to_string(), o);
                }
                let r_alt = sim_alt.as_ref().map(|sa| {
                    let mut sb = sensed(ch, &sa.ch[k]);
                    compare(ch, m, &mut sb).0
                });
                (Some(r), r_alt)
            }
            _ => (None, None),
        };
        if !floor_sims.is_empty() {
            // The floor as the residual is compared (offset, road band, unsettled start): a
            // calibrated factor off by its tolerance moves the static deflection by a
            // millimetre, and that offset (or the refined tyre's start transient) band-passed
            // over a short run outweighed the residual of a cruise phase by 10⁴ in one of two
            // repeats of one stop and not in the other (seed-2068 c017).
            floor.push(
                floor_sims
                    .iter()
                    .map(|alt| {
                        let mut b = s.clone();
                        compare(ch, &sensed(ch, &alt.ch[k]), &mut b).0
                    })
                    .collect(),
            );
        }
        meas.push(m);
        simf.push(s);
        resid.push(r);
        if sim_alt.is_some() {
            resid_alt.push(r_alt);
        }
    }
    let phase = detect_phases(
        &t,
        run.col("v_vehicle").expect("req"),
        run.col("T_brake_cmd").expect("req"),
        opts.replay.brake_on_nm,
    );
    let mut phase_s = BTreeMap::new();
    for (p, name) in PHASES.iter().enumerate() {
        let n = phase.iter().filter(|q| **q == p).count();
        if n > 0 {
            phase_s.insert((*name).to_string(), n as f64 * dt);
        }
    }
    let w_col = sensors::output_index("omega_wheel").expect("output");
    let (braking_s, runaway_s) = match (&meas[w_col], compared) {
        (Some(m), true) => replay_runaway_s(
            &t,
            &phase,
            run.col("v_vehicle").expect("req"),
            m,
            &simf[w_col],
            case.config.tire.r_t,
        ),
        _ => (0.0, BTreeMap::new()),
    };
    // Time skew of each channel against the model: lag of the largest correlation of the
    // (0.5 Hz high-passed) measured and simulated signals.
    let mut skew_s = BTreeMap::new();
    for (k, ch) in OUTPUTS.iter().enumerate() {
        if let (Some(m), Some(_)) = (&meas[k], &resid[k]) {
            let a = bandpass(&simf[k], dt, 0.5, f64::INFINITY);
            let b = bandpass(m, dt, 0.5, f64::INFINITY);
            let (_, lag) = signal::max_xcorr(&a, &b, 20);
            skew_s.insert((*ch).to_string(), lag as f64 * dt);
        }
    }
    // Indexes over the braking phases.
    let mut idx = BTreeMap::new();
    if run.manoeuvre == Manoeuvre::AbsBraking && compared {
        let sel: Vec<usize> = (0..t.len()).filter(|i| braking_phase(phase[*i])).collect();
        if sel.len() > 10 {
            let pick = |x: &[f64]| -> Vec<f64> { sel.iter().map(|i| x[*i]).collect() };
            let col = |name: &str| sensors::output_index(name).expect("output");
            let az_m = meas[col("az_body")].as_deref().map(pick);
            let ax_m = meas[col("ax_body")].as_deref().map(pick);
            if let Some(az) = &az_m {
                if let (Ok(s), Ok(m)) =
                    (indexes::rva(&pick(&simf[col("az_body")])), indexes::rva(az))
                {
                    idx.insert(
                        "rva".into(),
                        IndexPair {
                            sim: s,
                            measured: m,
                        },
                    );
                }
            }
            if let Some(fz) = meas[col("Fz_tire")].as_deref().map(pick) {
                if let (Ok(s), Ok(m)) = (
                    indexes::rtdl(&pick(&simf[col("Fz_tire")]), sim.w_static),
                    indexes::rtdl(&fz, sim.w_static),
                ) {
                    idx.insert(
                        "rtdl".into(),
                        IndexPair {
                            sim: s,
                            measured: m,
                        },
                    );
                }
            }
            if let Some(ax) = &ax_m {
                if let (Ok(s), Ok(m)) = (
                    indexes::lafr(&pick(&simf[col("ax_body")])),
                    indexes::lafr(ax),
                ) {
                    idx.insert(
                        "lafr".into(),
                        IndexPair {
                            sim: s,
                            measured: m,
                        },
                    );
                }
            }
            // SNR: λ_c from the measured v and ω (R_t), λ_d from the replay (not measurable).
            let r_t = case.config.tire.r_t;
            let v = run.col("v_vehicle").expect("req");
            let w = run.col("omega_wheel").expect("req");
            let lc_m: Vec<f64> = sel
                .iter()
                .map(|i| crate::control::measured_slip(v[*i], w[*i], r_t))
                .collect();
            let es_m: Vec<f64> = sel
                .iter()
                .zip(&lc_m)
                .map(|(i, l)| sim.lambda_d[*i] - l)
                .collect();
            let lc_s = pick(&sim.lambda_c);
            let es_s: Vec<f64> = sel
                .iter()
                .zip(&lc_s)
                .map(|(i, l)| sim.lambda_d[*i] - l)
                .collect();
            if let (Ok(s), Ok(m)) = (indexes::snr(&es_s, &lc_s), indexes::snr(&es_m, &lc_m)) {
                idx.insert(
                    "snr".into(),
                    IndexPair {
                        sim: s,
                        measured: m,
                    },
                );
            }
        }
    }
    Ok(Analysed {
        summary: RunSummary {
            id: run.id.clone(),
            manoeuvre: run.manoeuvre,
            n: t.len(),
            dt,
            phase_s,
            skew_s,
            indexes: idx,
            compared_in_time: compared,
            gaps: run.gaps.clone(),
            braking_s,
            runaway_s,
            offset,
        },
        series: RunSeries {
            id: run.id.clone(),
            t,
            phase,
            meas,
            sim: simf,
            resid,
            dt,
            window_starts: sim.window_starts,
            floor,
            floor_mask,
            resid_alt,
        },
    })
}

/// Whether phase index `p` of [`PHASES`] is braking: the brake onset or either ABS phase.
fn braking_phase(p: usize) -> bool {
    (1..=3).contains(&p)
}

/// Braking time and the part of it in which a replayed wheel runs away from the measured one
/// (s; s by phase): over the [`braking_phase`] samples at times `t`, those whose
/// [`replay::slip_departure`] exceeds [`replay::RUNAWAY_SLIP`] (0.1), each counted with the
/// median sample period. A model that lacks a large part of the wheel's torque balance cannot follow the
/// measured wheel for a replay window; a right one runs away only in rare episodes near the
/// friction peak.
fn replay_runaway_s(
    t: &[f64],
    phase: &[usize],
    v_m: &[f64],
    omega_m: &[f64],
    omega_r: &[f64],
    r_t: f64,
) -> (f64, BTreeMap<String, f64>) {
    let dt = median_dt(t);
    let mut n_b = 0usize;
    let mut n_r = [0usize; PHASES.len()];
    for i in 0..t
        .len()
        .min(phase.len())
        .min(omega_m.len())
        .min(omega_r.len())
    {
        if !braking_phase(phase[i]) {
            continue;
        }
        n_b += 1;
        if replay::slip_departure(v_m[i], omega_m[i], omega_r[i], r_t) > replay::RUNAWAY_SLIP {
            n_r[phase[i]] += 1;
        }
    }
    let by_phase = PHASES
        .iter()
        .zip(n_r)
        .filter(|(_, n)| *n > 0)
        .map(|(p, n)| ((*p).to_string(), n as f64 * dt))
        .collect();
    (n_b as f64 * dt, by_phase)
}

/// Pooled [`RunSummary::runaway_s`] over [`RunSummary::braking_s`] (0 without braking).
fn runaway_share<'a>(runs: impl Iterator<Item = &'a RunSummary>) -> f64 {
    let (b, r) = runs.fold((0.0, 0.0), |(b, r), s| {
        (b + s.braking_s, r + s.runaway_s.values().sum::<f64>())
    });
    if b > 0.0 {
        r / b
    } else {
        0.0
    }
}

/// Largest share of the braking time in which the replayed wheel may run away from the
/// measured one (`Gap::runaway_share`) before that is itself a gap: a model that reproduces
/// the wheel's torque balance loses the measured wheel only in rare episodes near the friction
/// peak (at most 4.5 % of the braking time on 49 nulls of the blind seeds 2050–2061, part 1),
/// while a brake command logged 15 % above the applied torque locks the replayed wheel in
/// 56 % of it — and inflates the replay floor so much, the refined replay locking too, that no
/// gap-map cell reaches its ratio.
pub const RUNAWAY_GAP_SHARE: f64 = 0.25;

/// Band name of the runaway gap ([`add_runaway_gap`]).
pub const RUNAWAY_BAND: &str = "wheel_runaway";

/// A replay that cannot follow the measured wheel is a gap of its own: when the runs'
/// pooled runaway `share` ([`runaway_share`]) exceeds [`RUNAWAY_GAP_SHARE`], a significant
/// `omega_wheel` cell of
/// band [`RUNAWAY_BAND`] (all frequencies), in the phase with the most runaway time, is
/// appended to `localisation`: its `share` is the runaway share of the braking time, its
/// `by_run` each braking run's own share, and its ratios 0 (it is not a comparison with the
/// floor).
fn add_runaway_gap<'a>(
    localisation: &mut Vec<Localisation>,
    share: f64,
    runs: impl Iterator<Item = &'a RunSummary>,
    nyquist_hz: f64,
) {
    if share <= RUNAWAY_GAP_SHARE {
        return;
    }
    let mut by_phase: BTreeMap<&str, f64> = BTreeMap::new();
    let mut by_run = BTreeMap::new();
    for r in runs {
        for (p, s) in &r.runaway_s {
            *by_phase.entry(p.as_str()).or_default() += s;
        }
        if r.braking_s > 0.0 {
            by_run.insert(
                r.id.clone(),
                r.runaway_s.values().sum::<f64>() / r.braking_s,
            );
        }
    }
    let phase = by_phase
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or("abs_low_speed", |(p, _)| p);
    localisation.push(Localisation {
        channel: "omega_wheel".into(),
        band_hz: [0.0, nyquist_hz],
        band: RUNAWAY_BAND.into(),
        phase: phase.to_string(),
        share,
        ratio_to_noise: 0.0,
        ratio_weighted: 0.0,
        rel_to_signal: 0.0,
        by_run,
        significant: true,
    });
}

#[cfg(feature = "parallel")]
fn map_runs<T: Send>(
    runs: &[RunData],
    f: impl Fn(&RunData) -> Result<T> + Sync + Send,
) -> Result<Vec<T>> {
    use rayon::prelude::*;
    runs.par_iter().map(f).collect()
}

#[cfg(not(feature = "parallel"))]
fn map_runs<T: Send>(
    runs: &[RunData],
    f: impl Fn(&RunData) -> Result<T> + Sync + Send,
) -> Result<Vec<T>> {
    runs.iter().map(f).collect()
}

/// Evaluation budget of the derivative-free polish ([`calibrate::polish`]) of the nominal
/// calibration and of part 2's null refit (the effects' joint fits start from the polished
/// point and have none): about a quarter of a minute of the replay of a five-run case on
/// two cores.
pub const NOMINAL_POLISH_EVALS: usize = 64;

/// Channels used by the calibration.
// v_vehicle and omega_wheel are re-initialised at every window: their residuals are dominated
// by the amplification of reset errors by the open-loop wheel dynamics, not by the parameters.
const CAL_CHANNELS: [&str; 4] = ["az_body", "ax_body", "Fz_tire", "z_susp"];

/// The calibration, its training runs, and the model-form part of the uncertainty of each
/// log-factor (see [`model_form_shift`]).
type Calibration = (CalResult, Vec<String>, Vec<f64>);

fn run_calibration(
    case: &Case,
    opts: &DiagnoseOptions,
    floors: &BTreeMap<String, NoiseFloor>,
) -> Result<Option<Calibration>> {
    if opts.calibrate.is_empty() || !case.runs.iter().any(compared_in_time) {
        return Ok(None);
    }
    let f = cal_residuals(case, opts, floors);
    let res = calibrate::calibrate(&f, opts.calibrate.len(), &opts.cal)?;
    let shift =
        model_form_shift(case, opts, floors, &res).unwrap_or_else(|_| vec![0.0; res.theta.len()]);
    Ok(Some((
        res,
        case.runs
            .iter()
            .filter(|r| compared_in_time(r))
            .map(|r| r.id.clone())
            .collect(),
        shift,
    )))
}

/// The model-form part of the calibration uncertainty: how far the estimate would move if the
/// diagnosed model were numerically refined (half the step, twice the tyre elements) and its
/// window resets took another realisation of the measurement noise, by one
/// Gauss–Newton step from the optimum, Δθ = −(JᵀJ + P)⁻¹ Jᵀ (r_fine − r). Added in quadrature
/// to the noise σ: a structural bias the noise σ cannot see (docs/diagnosis.md §4).
#[cfg(feature = "calibrate")]
fn model_form_shift(
    case: &Case,
    opts: &DiagnoseOptions,
    floors: &BTreeMap<String, NoiseFloor>,
    res: &CalResult,
) -> Result<Vec<f64>> {
    let mut fine = case.clone();
    fine.config.tire.n_tr = (fine.config.tire.n_tr * 2.0).min(400.0);
    let mut o2 = opts.clone();
    o2.replay = opts.replay.refined();
    // The resets take v and ω from noisy measurements: that noise enters the model, not the
    // residual, and the Gauss–Newton σ cannot see it. A second realisation of it (as in the
    // replay floor) is part of the shift.
    let sv = floors.get("v_vehicle").map_or(0.0, |f| f.rms);
    let sw = floors.get("omega_wheel").map_or(0.0, |f| f.rms);
    o2.replay.reset_jitter = Some((sv, sw, 0xCA1_u64));
    let r_fine = cal_residuals(&fine, &o2, floors)(&res.theta)?;
    let j = &res.jacobian;
    if r_fine.len() != res.residual.len() || j.nrows() != r_fine.len() {
        return Ok(vec![0.0; res.theta.len()]);
    }
    let d = nalgebra::DVector::from_iterator(
        r_fine.len(),
        r_fine.iter().zip(&res.residual).map(|(a, b)| a - b),
    );
    let mut h = j.transpose() * j;
    for k in 0..h.nrows() {
        h[(k, k)] += 1.0 / (opts.cal.prior_sigma * opts.cal.prior_sigma);
    }
    let g = j.transpose() * d;
    Ok(match h.try_inverse() {
        Some(inv) => (-(inv * g)).iter().map(|v| v.abs()).collect(),
        None => vec![0.0; res.theta.len()],
    })
}

#[cfg(not(feature = "calibrate"))]
fn model_form_shift(
    _case: &Case,
    _opts: &DiagnoseOptions,
    _floors: &BTreeMap<String, NoiseFloor>,
    res: &CalResult,
) -> Result<Vec<f64>> {
    Ok(vec![0.0; res.theta.len()])
}

/// Knee of the Huber loss of the calibration, in noise σ.
pub const HUBER_C: f64 = 3.0;

/// Huber loss in least-squares form: ψ(r)² = r² for |r| ≤ c, 2c|r| − c² beyond, so that a
/// window where the replayed wheel locks (a residual of tens of σ over 0.2 s) pulls like its
/// absolute value, not its square, and cannot hide the parameters' own signal.
pub fn huber(r: f64, c: f64) -> f64 {
    if r.abs() <= c {
        r
    } else {
        r.signum() * huber_rho(r, c).sqrt()
    }
}

/// The Huber loss itself, ρ(r) = ψ(r)²: r² for |r| ≤ c, 2c|r| − c² beyond.
pub fn huber_rho(r: f64, c: f64) -> f64 {
    let a = r.abs();
    if a <= c {
        r * r
    } else {
        2.0 * c * a - c * c
    }
}

/// The whitened residual function of the nominal calibration.
fn cal_residuals<'a>(
    case: &'a Case,
    opts: &'a DiagnoseOptions,
    floors: &'a BTreeMap<String, NoiseFloor>,
) -> impl Fn(&[f64]) -> Result<Vec<f64>> + Sync + 'a {
    let params = opts.calibrate.clone();
    let training: Vec<RunData> = case.runs.clone();
    let sigma = move |ch: &str, x: &[f64]| {
        let floor = floors.get(ch).map_or(0.0, |f| f.rms);
        let sd =
            (energy(&x.iter().map(|v| v - mean(x)).collect::<Vec<_>>()) / x.len() as f64).sqrt();
        floor.max(1e-3 * sd).max(1e-12)
    };
    let f = move |theta: &[f64]| -> Result<Vec<f64>> {
        let factors: Vec<(CalParam, f64)> = params
            .iter()
            .zip(theta)
            .map(|(p, t)| (*p, t.exp()))
            .collect();
        let parts = map_runs(&training, |run| {
            let a = analyse_run(case, run, &factors, opts, None)?;
            let mut r = Vec::new();
            for ch in CAL_CHANNELS {
                let k = sensors::output_index(ch).expect("output");
                if let (Some(res), Some(m)) = (&a.series.resid[k], &a.series.meas[k]) {
                    let s = sigma(ch, m);
                    r.extend(res.iter().step_by(2).map(|v| huber(v / s, HUBER_C)));
                }
            }
            Ok(r)
        })?;
        Ok(parts.concat())
    };
    f
}

/// The gap map and the per-channel fit of a set of analysed runs.
pub(crate) struct GapOut {
    /// Every cell, largest share first.
    pub gap_map: Vec<Localisation>,
    /// By channel.
    pub per_channel: BTreeMap<String, ChannelGap>,
    /// Whiteness by channel.
    pub whiteness: BTreeMap<String, Whiteness>,
    /// Mean indexes over the ABS runs.
    pub indexes: BTreeMap<String, IndexPair>,
}

/// Whether two runs repeat the same test condition: the same manoeuvre, surface (friction
/// law) and motor state, initial speeds within 2 %, and the same kind of road (flat, the same
/// ISO class, or measured — a profile measured in time is unique to its run even when the run
/// repeats another on the same track, so measured profiles are not told apart, unless both
/// runs declared an ISO class beside their `road_z` column and the classes differ: a class-B
/// and a class-C track are not one track; seed-2061 c011's ripple stops at 60 km/h on B and
/// 59 km/h on C were one condition). Repeats share
/// their model-form mismatch (the same plant at the same operating point), so for the
/// inverse-floor pooling of [`pooled_ratios`] they are one piece of evidence, not several; when
/// in doubt two runs count as one condition, so that repeats are never taken for independent
/// evidence.
pub(crate) fn same_condition(a: &reader::RunData, b: &reader::RunData) -> bool {
    let road = match (&a.road, &b.road) {
        (reader::RunRoad::Flat, reader::RunRoad::Flat) => true,
        (
            reader::RunRoad::Measured {
                declared_class: ca, ..
            },
            reader::RunRoad::Measured {
                declared_class: cb, ..
            },
        ) => ca.is_none() || cb.is_none() || ca == cb,
        (reader::RunRoad::Iso { class: ca, .. }, reader::RunRoad::Iso { class: cb, .. }) => {
            ca == cb
        }
        _ => false,
    };
    road && a.manoeuvre == b.manoeuvre
        && a.friction == b.friction
        && a.motor_on == b.motor_on
        && (a.v0_mps - b.v0_mps).abs() <= 0.02 * a.v0_mps.abs().max(b.v0_mps.abs())
}

/// Test-condition index of each run (first-come grouping by [`same_condition`]).
pub(crate) fn conditions(runs: &[&reader::RunData]) -> Vec<usize> {
    let mut reps: Vec<usize> = Vec::new();
    let mut out = Vec::with_capacity(runs.len());
    for (i, r) in runs.iter().enumerate() {
        match reps.iter().position(|&k| same_condition(runs[k], r)) {
            Some(g) => out.push(g),
            None => {
                out.push(reps.len());
                reps.push(i);
            }
        }
    }
    out
}

/// The two poolings of a gap-map cell over the runs, from each run's residual energy,
/// expected (noise + replay floor) energy and test condition `(E_r, E_f, condition)` (runs with
/// E_f = 0 hold no sample of the cell and are left out by the caller): `(Σ E_r / Σ E_f, w)`.
///
/// The first weights each run by its floor, so a run with a large floor (near the friction peak
/// the open-loop wheel amplifies every error) dominates the denominator and dilutes a gap the
/// others show. `w` weights each run by the inverse of its own floor — the mean of E_r/E_f, the
/// detection statistic of a gap of similar energy in every run — with the runs of one test
/// condition first averaged into one, over all conditions but the one with the largest ratio:
/// it never rests on a single condition (one operating point's model-form mismatch or transient
/// is the first pooling's business, where its floor counts at its size); `w` = 0 with fewer
/// than two conditions. Both have mean 1 under the null (`w` a little less). `(0, 0)` without
/// runs.
pub(crate) fn pooled_ratios(runs: &[(f64, f64, usize)]) -> (f64, f64) {
    if runs.is_empty() {
        return (0.0, 0.0);
    }
    let (r, f) = runs
        .iter()
        .fold((0.0, 0.0), |(r, f), (er, ef, _)| (r + er, f + ef));
    let mut by_cond: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
    for (er, ef, c) in runs {
        let e = by_cond.entry(*c).or_insert((0.0, 0));
        e.0 += er / ef;
        e.1 += 1;
    }
    let w = if by_cond.len() < 2 {
        0.0
    } else {
        let means = by_cond.values().map(|(s, n)| s / *n as f64);
        let top = means.clone().fold(f64::NEG_INFINITY, f64::max);
        (means.sum::<f64>() - top) / (by_cond.len() - 1) as f64
    };
    (r / f.max(1e-300), w)
}

/// Gap map: residual energy per channel × band × phase against the noise floor.
pub(crate) fn gap_of(
    case: &Case,
    analysed: &[Analysed],
    opts: &DiagnoseOptions,
    floors: &BTreeMap<String, NoiseFloor>,
    bands: &[Band],
) -> GapOut {
    let nb = bands.len();
    let np = PHASES.len();
    let nc = OUTPUTS.len();
    let mut e_res = vec![0.0; nc * nb * np];
    let mut e_noise = vec![0.0; nc * nb * np];
    let mut e_floor = vec![0.0; nc * nb * np];
    let mut e_meas = vec![0.0; nc * nb * np];
    let mut n_s = vec![0usize; nc * nb * np];
    // Per run: residual and expected (noise + replay floor, noise scaled below) energy.
    let nr = analysed.len();
    let mut e_res_run = vec![0.0; nr * nc * nb * np];
    let mut e_noise_run = vec![0.0; nr * nc * nb * np];
    let mut e_floor_run = vec![0.0; nr * nc * nb * np];
    let mut per_channel = BTreeMap::new();
    let mut signal_energy = [0.0f64; 7];
    let mut whiteness = BTreeMap::new();
    for (c, ch) in OUTPUTS.iter().enumerate() {
        let (mut rr, mut mm, mut n) = (0.0, 0.0, 0usize);
        let mut lb = Vec::new();
        let (mut xb, mut xm) = (0.0f64, 0.0f64);
        for (ir, a) in analysed.iter().enumerate() {
            let (Some(r), Some(m)) = (&a.series.resid[c], &a.series.meas[c]) else {
                continue;
            };
            rr += energy(r);
            let mu = mean(m);
            mm += m.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>();
            n += r.len();
            // The noise floor through the same processing: unit white noise, minus its reset
            // estimate on the reset channels (v_vehicle, omega_wheel).
            let mut g = sensors::Gaussian::new(0x5EED + c as u64);
            let unit: Vec<f64> = (0..r.len()).map(|_| g.sample()).collect();
            let unit = if c <= 1 {
                let run = case.runs.iter().find(|x| x.id == a.series.id).expect("run");
                let t_on = replay::onset_time(
                    &a.series.t,
                    run.col("T_brake_cmd").expect("req"),
                    opts.replay.brake_on_nm,
                );
                let onset = a.series.t.iter().position(|x| *x >= t_on);
                let (starts, ranges) = replay::windows(
                    &a.series.t,
                    &a.summary.gaps,
                    opts.replay.window_s,
                    0.0,
                    onset,
                );
                replay::reset_residual(&a.series.t, &unit, &starts, &ranges)
            } else {
                unit
            };
            let m_c: Vec<f64> = m.iter().map(|v| v - mu).collect();
            // The residual of the half-shifted window grid, when computed: each cell of the
            // run takes the smaller energy of the two grids ([`RunSeries::resid_alt`]).
            let r_alt = a.series.resid_alt.get(c).and_then(|x| x.as_ref());
            let mut e_alt = vec![0.0; nb * np];
            for (b, band) in bands.iter().enumerate() {
                if let Some(ra) = r_alt {
                    let rab = bandpass(ra, a.series.dt, band.hz[0], band.hz[1]);
                    for (i, v) in rab.iter().enumerate() {
                        e_alt[b * np + a.series.phase[i]] += v * v;
                    }
                }
                let rb = bandpass(r, a.series.dt, band.hz[0], band.hz[1]);
                let mb = bandpass(&m_c, a.series.dt, band.hz[0], band.hz[1]);
                let nb_ = bandpass(&unit, a.series.dt, band.hz[0], band.hz[1]);
                // The floor's power per sample in the band, its components' summed.
                let fb = a.series.floor.get(c).map(|comps| {
                    let mut p = vec![0.0; r.len()];
                    for f in comps {
                        for (q, v) in
                            p.iter_mut()
                                .zip(bandpass(f, a.series.dt, band.hz[0], band.hz[1]))
                        {
                            *q += v * v;
                        }
                    }
                    p
                });
                for (i, v) in rb.iter().enumerate() {
                    let p = a.series.phase[i];
                    let k = (c * nb + b) * np + p;
                    e_meas[k] += mb[i] * mb[i];
                    e_noise[k] += nb_[i] * nb_[i];
                    let kr = ir * nc * nb * np + k;
                    e_res_run[kr] += v * v;
                    e_noise_run[kr] += nb_[i] * nb_[i];
                    if let Some(f) = &fb {
                        e_floor[k] += f[i];
                        e_floor_run[kr] += f[i];
                    }
                    n_s[k] += 1;
                }
            }
            for bp in 0..nb * np {
                let k = c * nb * np + bp;
                let kr = ir * nc * nb * np + k;
                if r_alt.is_some() {
                    e_res_run[kr] = e_res_run[kr].min(e_alt[bp]);
                }
                e_res[k] += e_res_run[kr];
            }
            let (q, pv) = signal::ljung_box(r, 20);
            lb.push((q, pv));
            let run = case.runs.iter().find(|x| x.id == a.series.id).expect("run");
            xb = xb.max(
                signal::max_xcorr(run.col("T_brake_cmd").expect("req"), r, 50)
                    .0
                    .abs(),
            );
            if let Some(tm) = run.col("T_motor") {
                xm = xm.max(signal::max_xcorr(tm, r, 50).0.abs());
            }
        }
        signal_energy[c] = mm;
        if n > 0 {
            let nrmse = (rr / mm.max(1e-300)).sqrt();
            per_channel.insert(
                (*ch).to_string(),
                ChannelGap {
                    nrmse,
                    fit_percent: 100.0 * (1.0 - nrmse),
                    n,
                },
            );
            let k = lb.len() as f64;
            whiteness.insert(
                (*ch).to_string(),
                Whiteness {
                    ljung_box_q: lb.iter().map(|x| x.0).sum::<f64>() / k,
                    p_value: lb.iter().map(|x| x.1).fold(1.0, f64::min),
                    xcorr_brake_cmd: xb,
                    xcorr_motor: xm,
                },
            );
        }
    }
    let run_data: Vec<&reader::RunData> = analysed
        .iter()
        .map(|a| {
            case.runs
                .iter()
                .find(|x| x.id == a.series.id)
                .expect("analysed run in the case")
        })
        .collect();
    let cond = conditions(&run_data);
    let mut cells = Vec::new();
    let mut total_excess = 0.0;
    for (c, ch) in OUTPUTS.iter().enumerate() {
        let Some(fl) = floors.get(*ch) else { continue };
        let s2 = (fl.rms * fl.rms).max(1e-300);
        for (b, band) in bands.iter().enumerate() {
            for (p, ph) in PHASES.iter().enumerate() {
                let k = (c * nb + b) * np + p;
                if n_s[k] == 0 {
                    continue;
                }
                let e_n = s2 * e_noise[k] + e_floor[k];
                // Share: above-floor residual energy as a fraction of the channel's signal
                // energy (dimensionless, comparable across channels).
                let excess = ((e_res[k] - e_n) / signal_energy[c].max(1e-300)).max(0.0);
                total_excess += excess;
                let rel = ((e_res[k] - e_n).max(0.0) / e_meas[k].max(1e-300)).sqrt();
                let mut by_run = BTreeMap::new();
                let mut runs = Vec::with_capacity(nr);
                for (ir, a) in analysed.iter().enumerate() {
                    let kr = ir * nc * nb * np + k;
                    let e_nr = s2 * e_noise_run[kr] + e_floor_run[kr];
                    if e_nr > 0.0 {
                        by_run.insert(a.series.id.clone(), e_res_run[kr] / e_nr);
                        runs.push((e_res_run[kr], e_nr, cond[ir]));
                    }
                }
                let (pooled, weighted) = pooled_ratios(&runs);
                cells.push((c, b, p, pooled, weighted, excess, rel, by_run, ch, band, ph));
            }
        }
    }
    let mut gap_map: Vec<Localisation> = cells
        .into_iter()
        .map(
            |(_, _, _, ratio, weighted, excess, rel, by_run, ch, band, ph)| {
                let share = if total_excess > 0.0 {
                    excess / total_excess
                } else {
                    0.0
                };
                Localisation {
                    channel: (**ch).to_string(),
                    band_hz: band.hz,
                    band: band.name.clone(),
                    phase: (**ph).to_string(),
                    share,
                    ratio_to_noise: ratio,
                    ratio_weighted: weighted,
                    rel_to_signal: rel,
                    by_run,
                    significant: ratio.max(weighted) > opts.sig_ratio
                        && share >= opts.min_share
                        && excess >= opts.min_excess
                        && rel >= opts.model_tol,
                }
            },
        )
        .collect();
    gap_map.sort_by(|a, b| b.share.total_cmp(&a.share));
    // Indexes: mean over the ABS runs.
    let mut indexes_mean: BTreeMap<String, IndexPair> = BTreeMap::new();
    for key in ["rva", "rtdl", "lafr", "snr"] {
        let v: Vec<IndexPair> = analysed
            .iter()
            .filter_map(|a| a.summary.indexes.get(key).copied())
            .collect();
        if !v.is_empty() {
            let k = v.len() as f64;
            indexes_mean.insert(
                key.into(),
                IndexPair {
                    sim: v.iter().map(|p| p.sim).sum::<f64>() / k,
                    measured: v.iter().map(|p| p.measured).sum::<f64>() / k,
                },
            );
        }
    }
    GapOut {
        gap_map,
        per_channel,
        whiteness,
        indexes: indexes_mean,
    }
}

/// Noise floors, the nominal calibration and its factors: the first stage of [`diagnose`]
/// and of [`oracle`].
type NominalStage = (
    BTreeMap<String, NoiseFloor>,
    Option<Calibration>,
    Vec<(CalParam, f64)>,
);

fn nominal_stage(case: &Case, opts: &DiagnoseOptions) -> Result<NominalStage> {
    let mut floors = BTreeMap::new();
    for ch in OUTPUTS {
        if let Some(f) = noise_floor(case, ch) {
            floors.insert(ch.to_string(), f);
        }
    }
    let cal = run_calibration(case, opts, &floors)?;
    let factors: Vec<(CalParam, f64)> = match &cal {
        Some((r, _, _)) => opts
            .calibrate
            .iter()
            .copied()
            .zip(r.factors.iter().copied())
            .collect(),
        None => vec![],
    };
    Ok((floors, cal, factors))
}

/// What part 2 adds to the report.
#[derive(Clone)]
struct Part2 {
    status: String,
    effects: Vec<EffectEntry>,
    candidates: Vec<EffectEntry>,
    screening: BTreeMap<String, f64>,
    screening_own: BTreeMap<String, f64>,
    gap_after: Gap,
    remaining: Vec<Localisation>,
    basin_moves: Vec<BasinMove>,
}

/// Every run replayed with `model` (calibration factors and effects) and the gap map of those
/// replays.
#[cfg(feature = "calibrate")]
pub(crate) fn gap_with(
    case: &Case,
    opts: &DiagnoseOptions,
    model: &hypothesis::Model,
    floors: &BTreeMap<String, NoiseFloor>,
    bands: &[Band],
) -> Result<(Vec<Analysed>, GapOut)> {
    let runs = map_runs(&case.runs, |run| {
        let k = case
            .runs
            .iter()
            .position(|r| core::ptr::eq(r, run))
            .unwrap_or(0);
        analyse_run_with(
            case,
            run,
            k,
            &model.factors,
            &model.effects,
            opts,
            Some(floors),
        )
    })?;
    let g = gap_of(case, &runs, opts, floors, bands);
    Ok((runs, g))
}

/// Part 2 on the analysed nominal runs: the effect tests, then the gap of the model with the
/// accepted effects (`gap_after`, the shrink of every significant cell of `gap_map`).
#[cfg(feature = "calibrate")]
#[allow(clippy::too_many_arguments)]
fn which_effect(
    mut p: Part2,
    case: &Case,
    opts: &DiagnoseOptions,
    factors: &[(CalParam, f64)],
    analysed: &[Analysed],
    floors: &BTreeMap<String, NoiseFloor>,
    bands: &[Band],
    gap_map: &[Localisation],
) -> Result<Part2> {
    let outcome = hypothesis::test_effects(case, opts, factors, analysed, floors, None)?;
    p.screening = outcome.screening;
    p.screening_own = outcome.screening_own;
    p.basin_moves = outcome.basin_moves;
    p.candidates = outcome.candidates;
    p.effects = outcome.accepted;
    let before = (p.gap_after.clone(), p.remaining.clone());
    let mut after_runs: Vec<Analysed> = vec![];
    if let Some(m) = &outcome.model {
        let (after, g) = gap_with(case, opts, m, floors, bands)?;
        p.remaining = g
            .gap_map
            .iter()
            .filter(|c| c.significant)
            .cloned()
            .collect();
        add_order_gaps(&mut p.remaining, &order_cells(case, &after, opts, floors));
        let nyquist = 0.5 / after.first().map_or(1e-3, |a| a.series.dt);
        let runaway = runaway_share(after.iter().map(|a| &a.summary));
        add_runaway_gap(
            &mut p.remaining,
            runaway,
            after.iter().map(|a| &a.summary),
            nyquist,
        );
        let cells = gap_map
            .iter()
            .filter(|c| c.significant)
            .map(|c| {
                let a = g.gap_map.iter().find(|x| same_cell(x, c));
                CellShrink {
                    channel: c.channel.clone(),
                    band: c.band.clone(),
                    band_hz: c.band_hz,
                    phase: c.phase.clone(),
                    share_before: c.share,
                    shrink: a.map_or(0.0, |a| {
                        1.0 - a.ratio_to_noise / c.ratio_to_noise.max(1e-300)
                    }),
                }
            })
            .collect();
        p.gap_after = Gap {
            per_channel: g.per_channel,
            indexes: g.indexes,
            runaway_share: runaway,
            cells,
        };
        after_runs = after;
    }
    let coherence = |c: &Localisation, reach: &[&str]| -> f64 {
        reach
            .iter()
            .map(|r| cell_coherence(&after_runs, &c.channel, r, c.band_hz, &c.phase))
            .fold(0.0, f64::max)
    };
    // Whether a cell was already significant in the nominal model's gap map.
    let in_null = |c: &Localisation| gap_map.iter().any(|x| x.significant && same_cell(x, c));
    if sensor_reach_check(&mut p, coherence, in_null) {
        // Nothing accepted after all: the gap is the nominal one.
        (p.gap_after, p.remaining) = before;
    }
    if !p.effects.is_empty() {
        p.status = "effect".into();
    }
    Ok(p)
}

/// Largest |normalised cross-correlation| (lags ±50 samples, pooled over runs) of the
/// residuals of channels `a` and `b`, band-passed to `band_hz` and restricted to `phase`.
#[cfg(feature = "calibrate")]
fn cell_coherence(runs: &[Analysed], a: &str, b: &str, band_hz: [f64; 2], phase: &str) -> f64 {
    let (Some(ia), Some(ib)) = (sensors::output_index(a), sensors::output_index(b)) else {
        return 0.0;
    };
    let Some(ph) = PHASES.iter().position(|p| *p == phase) else {
        return 0.0;
    };
    let pairs: Vec<(Vec<f64>, Vec<f64>)> = runs
        .iter()
        .filter_map(|r| {
            let (Some(x), Some(y)) = (&r.series.resid[ia], &r.series.resid[ib]) else {
                return None;
            };
            let mask = |v: &[f64]| -> Vec<f64> {
                bandpass(v, r.series.dt, band_hz[0], band_hz[1])
                    .into_iter()
                    .zip(&r.series.phase)
                    .map(|(v, p)| if *p == ph { v } else { 0.0 })
                    .collect()
            };
            Some((mask(x), mask(y)))
        })
        .collect();
    pooled_max_xcorr(&pairs, 50)
}

/// max over lags |Σ_runs Σ_i x_i y_(i+lag)| / √(Σ x² Σ y²), lags −max_lag..=max_lag: the
/// cross-correlation of several records pooled before the maximum (each record alone is too
/// short for a band-limited phase).
#[cfg(feature = "calibrate")]
fn pooled_max_xcorr(pairs: &[(Vec<f64>, Vec<f64>)], max_lag: isize) -> f64 {
    let nl = (2 * max_lag + 1) as usize;
    let mut sxy = vec![0.0; nl];
    let (mut sxx, mut syy) = (0.0, 0.0);
    for (x, y) in pairs {
        let n = x.len().min(y.len()) as isize;
        sxx += signal::energy(&x[..n as usize]);
        syy += signal::energy(&y[..n as usize]);
        for (k, lag) in (-max_lag..=max_lag).enumerate() {
            let mut acc = 0.0;
            for i in 0.max(-lag)..n.min(n - lag) {
                acc += x[i as usize] * y[(i + lag) as usize];
            }
            sxy[k] += acc;
        }
    }
    let norm = (sxx * syy).sqrt();
    if norm <= 0.0 {
        return 0.0;
    }
    sxy.iter().fold(0.0f64, |m, v| m.max(v.abs() / norm))
}

/// Coherence above which a gap left in another channel is taken as the same phenomenon as the
/// sensor channel's (pooled over runs, the chance level of a band-limited phase is ≈ 0.2–0.3).
#[cfg(feature = "calibrate")]
const REACH_COHERENCE: f64 = 0.5;

/// A sensor-stage effect changes only what its own sensor reports, as a function of the
/// quantity that sensor measures. When every accepted effect is one, a significant gap left
/// with them
///
/// * in a channel none of them acts on, coherent with the residual of a channel they act on,
///   or
/// * locked to the wheel angle (an `order_<k>x` cell, in any channel: a tone ring or an
///   accelerometer's filter turns a signal without order content into one without it, so
///   such content is a force of the plant),
///
/// lies in the plant: the sensor effects are withdrawn and the status is `unexplained`, rather
/// than a library effect named with false confidence. (Seeds 2026 and 2027: a brake-torque
/// ripple, out of the library, was named wheel_speed_quantization both times, with the
/// ripple's ax_body gap left untouched; seed-2059 c005: the same, with the ripple left at
/// order 2 of ω itself.) Returns whether it withdrew them.
///
/// A coherent gap in another channel counts only where the nominal model had it too
/// (`in_null`: the cell was significant in the gap map before any effect). One that the joint
/// fit made, trading the other sensor's fit for its own with the nominal parameters, is no
/// plant force the sensor effect leaves: it is reported in `confounded_with` and the effect
/// stays. (Seed-2065 c014: a 24-tooth tone ring, 31× the ω noise and nothing in ax_body;
/// ax_body, clean in the nominal gap map, was left by the joint fit at 8× the noise in the
/// wheel-hop band of the fast ABS phase, coherent with ω, and the tone ring was withdrawn.)
#[cfg(feature = "calibrate")]
fn sensor_reach_check(
    p: &mut Part2,
    coherence: impl Fn(&Localisation, &[&str]) -> f64,
    in_null: impl Fn(&Localisation) -> bool,
) -> bool {
    let ids: Vec<effects::EffectId> = p
        .effects
        .iter()
        .filter_map(|e| effects::EffectId::parse(&e.id))
        .collect();
    if ids.is_empty() || ids.iter().any(|id| id.stage() != effects::Stage::Sensor) {
        return false;
    }
    let reach: Vec<&str> = ids
        .iter()
        .flat_map(|id| id.signature().channels.iter().copied())
        .collect();
    // Outside the reach, and coherent with a reached channel's residual in the same band and
    // phase (the same plant phenomenon seen by two sensors; an unrelated model-form gap
    // elsewhere, e.g. a second, missed effect, does not withdraw the sensor effect).
    let coherent = |c: &Localisation| {
        !reach.contains(&c.channel.as_str()) && coherence(c, &reach) >= REACH_COHERENCE
    };
    let mut made: Vec<String> = Vec::new();
    let outside: Vec<&Localisation> = p
        .remaining
        .iter()
        .filter(|c| {
            if c.band.starts_with("order_") || c.band == RUNAWAY_BAND {
                return true;
            }
            if !coherent(c) {
                return false;
            }
            if !in_null(c) {
                made.push(format!("{} ({}, {})", c.channel, c.band, c.phase));
            }
            in_null(c)
        })
        .collect();
    if outside.is_empty() {
        if !made.is_empty() {
            for c in p.candidates.iter_mut() {
                if c.accepted == Some(true) && ids.iter().any(|id| id.id() == c.id) {
                    c.confounded_with.push(format!(
                        "the joint fit left a gap in {} that the nominal model did not have: \
                         its nominal parameters traded that sensor's fit for this one's",
                        made.join(", ")
                    ));
                }
            }
        }
        return false;
    }
    let mut chans: Vec<String> = outside
        .iter()
        .map(|c| {
            if c.band.starts_with("order_") {
                format!("{} at wheel {}", c.channel, c.band)
            } else if c.band == RUNAWAY_BAND {
                format!(
                    "{} (the replayed wheel runs away from the measured one)",
                    c.channel
                )
            } else {
                c.channel.clone()
            }
        })
        .collect();
    chans.sort_unstable();
    chans.dedup();
    let (orders, cells): (Vec<&&Localisation>, Vec<&&Localisation>) =
        outside.iter().partition(|c| c.band.starts_with("order_"));
    let share: f64 = cells.iter().map(|c| c.share).sum();
    let order_share: f64 = orders.iter().map(|c| c.share).fold(0.0, f64::max);
    for c in p.candidates.iter_mut() {
        if c.accepted == Some(true) && ids.iter().any(|id| id.id() == c.id) {
            c.accepted = Some(false);
            if !cells.is_empty() {
                c.evidence
                    .insert("plant_gap_share_outside_reach".into(), share);
            }
            if !orders.is_empty() {
                c.evidence
                    .insert("plant_order_gap_share_of_residual".into(), order_share);
            }
            c.confounded_with.push(format!(
                "withdrawn: a sensor-stage effect cannot explain the significant gap left in {}",
                chans.join(", ")
            ));
        }
    }
    p.effects.clear();
    p.status = "unexplained".into();
    true
}

/// Whether two gap-map cells are the same cell (channel, band, phase).
#[cfg(feature = "calibrate")]
fn same_cell(a: &Localisation, b: &Localisation) -> bool {
    a.channel == b.channel && a.band == b.band && a.phase == b.phase
}

/// Runs the whole diagnosis of a case: where the gap lies, which effect causes it, how far it
/// shrinks.
pub fn diagnose(case: &Case, opts: &DiagnoseOptions) -> Result<Diagnosis> {
    opts.replay.validate()?;
    // 1. Noise floors and the nominal calibration (on the case with the initial states of
    // its runs without a road history estimated).
    let (prepared, (floors, cal, factors)) = prepare(case, opts)?;
    let case = prepared.as_ref().unwrap_or(case);
    let mut calibration = CalibrationReport::default();
    if let Some((r, training, shift)) = &cal {
        for (k, p) in opts.calibrate.iter().enumerate() {
            let nominal = p.nominal(&case.config);
            let est = nominal * r.factors[k];
            let s_model = shift.get(k).copied().unwrap_or(0.0);
            calibration.params.push(CalibratedParam {
                key: p.key().into(),
                nominal,
                estimate: est,
                sigma: est * r.sigma_log[k].hypot(s_model),
                sigma_noise: est * r.sigma_log[k],
                sigma_model: est * s_model,
            });
        }
        calibration.correlation = r.correlation.clone();
        calibration.cost_before = r.cost_before;
        calibration.cost_after = r.cost_after;
        calibration.cost_gradient = r.cost_gradient;
        calibration.n_evals = r.n_evals;
        calibration.inflation = r.inflation;
        calibration.training_runs = training.clone();
    }
    // 2. Replay with the calibrated model.
    let analysed = map_runs(&case.runs, |run| {
        analyse_run(case, run, &factors, opts, Some(&floors))
    })?;
    let dt = analysed.first().map_or(1e-3, |a| a.series.dt);
    let bands = bands(&case.config, dt);
    // 3. Gap map: residual energy per channel × band × phase against the noise floor.
    let GapOut {
        gap_map,
        per_channel,
        whiteness,
        indexes: indexes_mean,
    } = gap_of(case, &analysed, opts, &floors, &bands);
    let order_map = order_cells(case, &analysed, opts, &floors);
    let mut localisation: Vec<Localisation> =
        gap_map.iter().filter(|c| c.significant).cloned().collect();
    add_order_gaps(&mut localisation, &order_map);
    let runaway = runaway_share(analysed.iter().map(|a| &a.summary));
    add_runaway_gap(
        &mut localisation,
        runaway,
        analysed.iter().map(|a| &a.summary),
        0.5 / dt,
    );
    let status = if localisation.is_empty() {
        "none"
    } else {
        "unexplained"
    };
    let gap_before = Gap {
        per_channel,
        indexes: indexes_mean,
        runaway_share: runaway,
        cells: vec![],
    };
    // 4. Part 2: which effect, and how far the gap shrinks with it.
    let part2 = Part2 {
        status: status.to_string(),
        effects: vec![],
        candidates: vec![],
        screening: BTreeMap::new(),
        screening_own: BTreeMap::new(),
        gap_after: gap_before.clone(),
        remaining: localisation.clone(),
        basin_moves: vec![],
    };
    #[cfg(feature = "calibrate")]
    let part2 = if opts.test_effects && !case.runs.is_empty() {
        which_effect(
            part2, case, opts, &factors, &analysed, &floors, &bands, &gap_map,
        )?
    } else {
        part2
    };
    let Part2 {
        status,
        effects: effects_out,
        candidates,
        screening,
        screening_own,
        gap_after,
        remaining,
        basin_moves,
    } = part2;
    // 5. Outside the library: which equation needs an extra force, and of what kind.
    let fallback_fits = if status == "unexplained" && case.runs.len() >= 2 {
        fallback::fallback(case, &analysed).unwrap_or_default()
    } else {
        vec![]
    };
    let mut replay_info = BTreeMap::new();
    replay_info.insert("window_s".into(), opts.replay.window_s);
    replay_info.insert("dt".into(), opts.replay.dt);
    replay_info.insert("max_step_samples".into(), opts.replay.max_step_samples);
    replay_info.insert("t_pre".into(), opts.replay.t_pre);
    replay_info.insert("sig_ratio".into(), opts.sig_ratio);
    replay_info.insert("min_share".into(), opts.min_share);
    replay_info.insert("min_excess".into(), opts.min_excess);
    replay_info.insert("model_tol".into(), opts.model_tol);
    replay_info.insert("param_tol".into(), opts.param_tol);
    let report = Report {
        format: "siwms-diagnosis/1".into(),
        status,
        effects: effects_out,
        candidates,
        localisation,
        gap_after,
        gap_before,
        remaining,
        screening,
        screening_own,
        fallback: fallback_fits,
        order_map,
        case: case.name.clone(),
        bands,
        noise_floor: floors,
        calibration,
        whiteness,
        gap_map,
        runs: analysed.iter().map(|a| a.summary.clone()).collect(),
        refused: case.refused.clone(),
        issues: case.issues.clone(),
        replay: replay_info,
        basin_moves,
    };
    let markdown = markdown(&report);
    Ok(Diagnosis {
        report,
        series: analysed.into_iter().map(|a| a.series).collect(),
        markdown,
    })
}

/// The oracle of the blind benchmark: the library forms of the *true* effects `ids`, fitted and
/// scored exactly like a diagnosis would (nominal calibration, joint fit, leave-one-run-out),
/// but accepted whatever the tests say. Returns one entry per effect, in the order given (each
/// relative to the model with the effects before it).
#[cfg(feature = "calibrate")]
pub fn oracle(
    case: &Case,
    ids: &[effects::EffectId],
    opts: &DiagnoseOptions,
) -> Result<Vec<EffectEntry>> {
    let (prepared, (floors, _, factors)) = prepare(case, opts)?;
    let case = prepared.as_ref().unwrap_or(case);
    let analysed = map_runs(&case.runs, |run| {
        analyse_run(case, run, &factors, opts, None)
    })?;
    let out = hypothesis::test_effects(case, opts, &factors, &analysed, &floors, Some(ids))?;
    Ok(out.accepted)
}

/// The held-out error against the noise floor of an effect entry, for report.md: "; held-out
/// error 9.0× → 1.1× the noise floor's energy (99 % of the error above it removed)".
fn noise_note(c: &EffectEntry) -> String {
    let ev = |k: &str| c.evidence.get(k).copied();
    match (
        ev("heldout_noise_ratio_before"),
        ev("heldout_noise_ratio_after"),
    ) {
        (Some(b), Some(a)) => format!(
            "; held-out error {b:.1}× → {a:.1}× the noise floor's energy{}",
            ev("heldout_shrink_above_noise").map_or(String::new(), |x| format!(
                " ({:.0} % of the error above it removed)",
                100.0 * x
            ))
        ),
        _ => String::new(),
    }
}

/// The readable report.
pub fn markdown(r: &Report) -> String {
    use core::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "# Diagnosis of `{}`\n", r.case);
    let _ = writeln!(s, "**Status: {}** (format {})\n", r.status, r.format);
    let compared = r.runs.iter().filter(|x| x.compared_in_time).count();
    let _ = writeln!(
        s,
        "Runs diagnosed: {} (compared in time: {compared}); refused: {}; reader issues: {}.\n",
        r.runs.len(),
        r.refused.len(),
        r.issues.len()
    );
    if compared == 0 && !r.runs.is_empty() {
        let _ = writeln!(
            s,
            "**No run was compared in time**: every road is known only by its ISO class \
             (`W_ROAD_CLASS_ONLY`). The status says nothing about the model; give the \
             measured road profiles (road files or `road_z` columns).\n"
        );
    }
    if !r.refused.is_empty() {
        let _ = writeln!(s, "## Refused runs\n");
        for x in &r.refused {
            let _ = writeln!(s, "- `{}`:", x.id);
            for m in &x.reasons {
                let _ = writeln!(s, "  - {m}");
            }
        }
        s.push('\n');
    }
    if !r.issues.is_empty() {
        let _ = writeln!(s, "## Reader issues\n");
        for i in &r.issues {
            let _ = writeln!(s, "- {i}");
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Calibration (nominal parameters)\n");
    if r.calibration.params.is_empty() {
        let _ = writeln!(s, "Not run.\n");
    } else {
        let _ = writeln!(
            s,
            "| parameter | nominal | estimate | 1σ | change |\n|---|---|---|---|---|"
        );
        for p in &r.calibration.params {
            let _ = writeln!(
                s,
                "| {} | {:.5} | {:.5} | {:.2e} | {:+.2} % |",
                p.key,
                p.nominal,
                p.estimate,
                p.sigma,
                100.0 * (p.estimate / p.nominal - 1.0)
            );
        }
        let _ = writeln!(
            s,
            "\nCost ½χ² {:.4e} → {:.4e} (the trust region's {:.4e}, polished) in {} replays of the training set ({}); covariance inflated ×{:.1} for correlated residuals.\n",
            r.calibration.cost_before,
            r.calibration.cost_after,
            r.calibration.cost_gradient,
            r.calibration.n_evals,
            r.calibration.training_runs.join(", "),
            r.calibration.inflation
        );
    }
    if r.runs.iter().any(|x| !x.offset.is_empty()) {
        let _ = writeln!(
            s,
            "## Sensor offsets (measured mean − replayed mean, taken out of the comparison)\n\n| run | z_susp, mm | az_body, m/s² | az_axle, m/s² |\n|---|---|---|---|"
        );
        for x in r.runs.iter().filter(|x| !x.offset.is_empty()) {
            let cell = |ch: &str, scale: f64| {
                x.offset
                    .get(ch)
                    .map_or("–".to_string(), |v| format!("{:+.4}", v * scale))
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                x.id,
                cell("z_susp", 1e3),
                cell("az_body", 1.0),
                cell("az_axle", 1.0)
            );
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "## Effects (which unmodelled effect, how far the gap shrinks)\n"
    );
    if r.candidates.is_empty() {
        let _ = writeln!(
            s,
            "No effect of the library was worth a joint fit (screening below threshold).\n"
        );
    } else {
        let _ = writeln!(
            s,
            "| step | effect | accepted | parameters | held-out shrink (affected ch.) | held-out shrink (all) | ΔBIC | p (Holm) | folds improved (signature / all) |\n|---|---|---|---|---|---|---|---|---|"
        );
        for c in &r.candidates {
            let params: Vec<String> = c
                .params
                .iter()
                .map(|(k, v)| format!("{k} = {v:.4e}"))
                .collect();
            let ev = |k: &str| c.evidence.get(k).copied().unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.3} | {:.3} | {:.1} | {:.4} | {:.0} / {:.0} of {:.0} |",
                c.step.unwrap_or(0),
                c.id,
                if c.accepted == Some(true) {
                    "**yes**"
                } else {
                    "no"
                },
                params.join(", "),
                c.heldout_shrink,
                ev("heldout_shrink_all_channels"),
                ev("delta_bic"),
                ev("p_holm"),
                ev("folds_improved_own"),
                ev("folds_improved"),
                ev("folds"),
            );
        }
        s.push('\n');
        for c in r.effects.iter().filter(|c| !c.affected_channels.is_empty()) {
            let _ = writeln!(
                s,
                "- `{}`: held-out shrink on {} (the channels it changes by at least their noise){}",
                c.id,
                c.affected_channels.join(", "),
                noise_note(c)
            );
        }
        for c in &r.candidates {
            let free: Vec<String> = c
                .evidence
                .iter()
                .filter_map(|(k, v)| Some(format!("{} = {v:.4}", k.strip_prefix("free_fit.")?)))
                .collect();
            if !free.is_empty() {
                let _ = writeln!(
                    s,
                    "- `{}`: fitted in its simplest form, the parameters after the first held at \
                     their screened values: the free fit ran to an extreme of their range ({})",
                    c.id,
                    free.join(", ")
                );
            }
        }
        for c in r
            .candidates
            .iter()
            .filter(|c| !c.confounded_with.is_empty())
        {
            let _ = writeln!(
                s,
                "- `{}`: confounded — {}{}",
                c.id,
                c.confounded_with.join("; "),
                c.discriminate
                    .as_ref()
                    .map_or(String::new(), |d| format!(". To discriminate: {d}"))
            );
        }
        s.push('\n');
    }
    if !r.screening.is_empty() {
        let mut sc: Vec<(&String, &f64)> = r.screening.iter().collect();
        sc.sort_by(|a, b| b.1.total_cmp(a.1));
        let items: Vec<String> = sc.iter().map(|(k, v)| format!("{k} {v:+.4}")).collect();
        let _ = writeln!(
            s,
            "Screening (fraction of the whitened residual energy removed at the best grid strength): {}.\n",
            items.join(", ")
        );
    }
    for mv in &r.basin_moves {
        let what = match mv.kind {
            BasinKind::Null => {
                "the null (nominal parameters alone); the selection restarted from it"
            }
            BasinKind::Current => "the current model; the step was repeated from it",
        };
        let _ = writeln!(
            s,
            "The joint fit of {} at step {} found a better point of {what}: whitened residual energy {:.1} → {:.1} ({:.1} % lower).\n",
            mv.found_by,
            mv.step + 1,
            mv.sse_before,
            mv.sse_after,
            100.0 * (1.0 - mv.sse_after / mv.sse_before.max(1e-300))
        );
    }
    if !r.gap_after.cells.is_empty() {
        let _ = writeln!(
            s,
            "Shrink of the significant cells with the accepted effects:\n\n| channel | band | phase | share before | shrink |\n|---|---|---|---|---|"
        );
        for c in &r.gap_after.cells {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} | {:.3} |",
                c.channel, c.band, c.phase, c.share_before, c.shrink
            );
        }
        s.push('\n');
    }
    if !r.fallback.is_empty() {
        let _ = writeln!(
            s,
            "## Outside the library: the missing force per equation (sparse regression, leave-one-run-out)\n\n| equation | from | RMS | held-out R² | worst fold R² (run, its share of the force's energy) | validated | terms |\n|---|---|---|---|---|---|---|"
        );
        for f in &r.fallback {
            let terms: Vec<String> = f
                .terms
                .iter()
                .zip(&f.coefficients)
                .map(|(t, c)| format!("{c:.3e}·{t}"))
                .collect();
            let worst = f
                .folds
                .iter()
                .min_by(|a, b| a.r2.total_cmp(&b.r2))
                .map_or(String::new(), |w| {
                    format!(" ({}, {:.3})", w.run, w.energy_share)
                });
            let _ = writeln!(
                s,
                "| {} | {} | {:.3e} | {:.3} | {:.3}{} | {} | {} |",
                f.equation,
                f.channel,
                f.rms,
                f.r2_heldout,
                f.min_fold_r2,
                worst,
                f.validated,
                if terms.is_empty() {
                    "–".into()
                } else {
                    terms.join(" + ")
                }
            );
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Gap map (significant cells, largest share first)\n");
    if r.localisation.is_empty() {
        let _ = writeln!(s, "Nothing significant against the noise floor.\n");
    } else {
        let _ = writeln!(
            s,
            "| channel | band | Hz | phase | share | E/E_floor pooled | weighted | of signal | runs above the threshold |\n|---|---|---|---|---|---|---|---|---|"
        );
        let sig = r.replay.get("sig_ratio").copied().unwrap_or(16.0);
        for c in r.localisation.iter().take(20) {
            let runs: Vec<String> = c
                .by_run
                .iter()
                .filter(|(_, v)| **v > sig)
                .map(|(k, v)| format!("{k} ({v:.0})"))
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {:.1}–{:.1} | {} | {:.3} | {:.1} | {:.1} | {:.1} % | {} |",
                c.channel,
                c.band,
                c.band_hz[0],
                c.band_hz[1],
                c.phase,
                c.share,
                c.ratio_to_noise,
                c.ratio_weighted,
                100.0 * c.rel_to_signal,
                if runs.is_empty() {
                    "none alone".to_string()
                } else {
                    runs.join(", ")
                }
            );
        }
        s.push('\n');
        if let Some(c) = r.localisation.iter().find(|c| c.band == RUNAWAY_BAND) {
            let runs: Vec<String> = c
                .by_run
                .iter()
                .map(|(k, v)| format!("{k} {:.0} %", 100.0 * v))
                .collect();
            let _ = writeln!(
                s,
                "**The replayed wheel runs away from the measured one** (slip departure above 0.1) \
                 in {:.0} % of the braking time ({}; at most {:.0} % is a replay's episode near \
                 the friction peak): the model lacks a large part of the wheel's torque balance, \
                 and its replay floor, losing the wheel too, hides it from the cells above \
                 (`{RUNAWAY_BAND}`, share = that fraction of the braking time).\n",
                100.0 * c.share,
                runs.join(", "),
                100.0 * RUNAWAY_GAP_SHARE
            );
        }
    }
    if !r.order_map.is_empty() {
        let _ = writeln!(
            s,
            "## Wheel orders (residual locked to the wheel angle)\n\nA significant order (E/E_noise above {} pooled and without its top run, at least {} of its channel's residual, above-floor RMS at least {} of the measured order's) is a gap of its own: reported in the localisation (band `order_<k>x`) when no significant cell of the gap map holds it.\n\n| channel | order | Hz swept | phase | E/E_noise | without the top run | share of residual | rel. to signal | significant |\n|---|---|---|---|---|---|---|---|---|",
            r.replay.get("sig_ratio").copied().unwrap_or(f64::NAN),
            ORDER_MIN_SHARE,
            r.replay.get("model_tol").copied().unwrap_or(f64::NAN),
        );
        for o in &r.order_map {
            let _ = writeln!(
                s,
                "| {} | {}× | {:.1}–{:.1} | {} | {:.1} | {:.1} | {:.3} | {:.3} | {} |",
                o.channel,
                o.order,
                o.band_hz[0],
                o.band_hz[1],
                o.phase,
                o.ratio_to_noise,
                o.ratio_without_top_run,
                o.share_of_residual,
                o.rel_to_signal,
                o.significant
            );
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Fit per channel\n\n| channel | NRMSE | fit % | fit % with effects | samples | Ljung–Box p | max ρ(r, T_brake_cmd) |\n|---|---|---|---|---|---|---|");
    for (ch, g) in &r.gap_before.per_channel {
        let w = r.whiteness.get(ch);
        let after = r
            .gap_after
            .per_channel
            .get(ch)
            .map_or(f64::NAN, |a| a.fit_percent);
        let _ = writeln!(
            s,
            "| {ch} | {:.4} | {:.1} | {:.1} | {} | {:.2e} | {:.3} |",
            g.nrmse,
            g.fit_percent,
            after,
            g.n,
            w.map_or(f64::NAN, |w| w.p_value),
            w.map_or(f64::NAN, |w| w.xcorr_brake_cmd)
        );
    }
    let _ = writeln!(
        s,
        "\n## Indexes (paper Table 3 layout: measured vs simulated)\n"
    );
    let _ = writeln!(s, "| run | RVA sim | RVA meas | RTDL sim | RTDL meas | LAFR sim | LAFR meas | SNR sim | SNR meas* |\n|---|---|---|---|---|---|---|---|---|");
    let cell = |m: &BTreeMap<String, IndexPair>, k: &str| {
        m.get(k).map_or(("–".to_string(), "–".to_string()), |p| {
            (format!("{:.4}", p.sim), format!("{:.4}", p.measured))
        })
    };
    let mut rows: Vec<(String, &BTreeMap<String, IndexPair>)> =
        r.runs.iter().map(|x| (x.id.clone(), &x.indexes)).collect();
    rows.push(("**mean**".into(), &r.gap_before.indexes));
    for (id, m) in rows {
        let (a, b) = cell(m, "rva");
        let (c, d) = cell(m, "rtdl");
        let (e, f) = cell(m, "lafr");
        let (g, h) = cell(m, "snr");
        let _ = writeln!(
            s,
            "| {id} | {a} | {b} | {c} | {d} | {e} | {f} | {g} | {h} |"
        );
    }
    let _ = writeln!(s, "\n*SNR measured uses λ_c from the measured v and ω with λ_d from the replay (λ_d is not measurable).\n");
    let _ = writeln!(
        s,
        "## Noise floors\n\n| channel | rms | source |\n|---|---|---|"
    );
    for (ch, f) in &r.noise_floor {
        let _ = writeln!(s, "| {ch} | {:.3e} | {} |", f.rms, f.source);
    }
    let _ = writeln!(
        s,
        "\n## Bands (from the model's modes)\n\n| band | Hz | mode Hz |\n|---|---|---|"
    );
    for b in &r.bands {
        let _ = writeln!(
            s,
            "| {} | {:.2}–{:.2} | {:.2} |",
            b.name, b.hz[0], b.hz[1], b.mode_hz
        );
    }
    let _ = writeln!(s, "\n## Runs\n\n| run | manoeuvre | samples | phases (s) | skew vs model (ms) |\n|---|---|---|---|---|");
    for x in &r.runs {
        let ph: Vec<String> = x
            .phase_s
            .iter()
            .map(|(k, v)| format!("{k} {v:.2}"))
            .collect();
        let sk: Vec<String> = x
            .skew_s
            .iter()
            .map(|(k, v)| format!("{k} {:.0}", v * 1e3))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {:?} | {} | {} | {} |",
            x.id,
            x.manoeuvre,
            x.n,
            ph.join(", "),
            sk.join(", ")
        );
    }
    s
}

#[cfg(test)]
mod tests;
