//! # Part 2: which effect causes the gap, and how far the gap shrinks once it is added
//!
//! Forward selection over the effect library ([`super::effects`]), one effect per step:
//!
//! 1. **Screening.** Each applicable effect is added to the current model at a few strengths
//!    (its [`EffectId::screen_grid`]); the drop of the whitened residual energy over all runs is
//!    its score, and the cosine between the energy pattern it removes over the gap-map cells
//!    and the observed pattern is its signature match. The best few go on.
//! 2. **Joint fit.** Effect and nominal parameters are calibrated together on all runs
//!    (bounded, with weakly informative priors, argmin trust region).
//! 3. **Tests.** Leave-one-run-out held-out error (one Gauss–Newton step of the fit without the
//!    run, then an actual replay of the held-out run), ΔBIC with the effective sample size of
//!    the autocorrelated residuals, and a parametric bootstrap of the linearised
//!    likelihood-ratio statistic under an AR(4) noise model fitted to the residuals of the
//!    augmented fit;
//!    p-values Holm-corrected over the effects screened. An effect is accepted only when all
//!    three agree.
//! 4. **Confounding.** Effect parameters correlated with nominal ones, and confusable effects
//!    that explain nearly as much, are flagged with the experiment that separates them.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::calibrate::{calibrate_spec, CalOptions, CalResult, CalSpec};
use super::effects::{EffectId, EffectValue, ParamSpec};
use super::reader::{Case, RunRoad};
use super::replay::CalParam;
use super::sensors::{Gaussian, OUTPUTS};
use super::{
    analyse_run_with, Analysed, BasinKind, BasinMove, DiagnoseOptions, EffectEntry, NoiseFloor,
};
use crate::Result;

/// Settings of the effect tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HypOptions {
    /// Effects taken from the screening to the joint fit at each step.
    pub shortlist: usize,
    /// Most effects accepted (forward steps).
    pub max_effects: usize,
    /// Family-wise significance level (Holm).
    pub alpha: f64,
    /// Smallest ΔBIC for acceptance.
    pub min_delta_bic: f64,
    /// Smallest held-out shrink for acceptance, on the effect's own (signature) channels or
    /// on all channels, with a majority of the leave-one-run-out folds improved on the same
    /// channels.
    pub min_heldout_shrink: f64,
    /// Largest held-out loss tolerated on the other set of channels (own or all): with a
    /// second effect still missing, the first one alone can leave the other channels
    /// unchanged within the noise of the folds (−0.1 % on a strut-friction + enveloping pair)
    /// or improve them more than its own.
    pub heldout_tol: f64,
    /// Smallest held-out shrink of the consistent path: below `min_heldout_shrink`, an
    /// effect is still accepted when every fold it changes improves, on at least
    /// `min_consistent_folds` folds, and the model with it leaves no significant cell in the
    /// gap map ([`heldout_consistent`]).
    pub min_consistent_shrink: f64,
    /// Fewest active folds of the consistent path.
    pub min_consistent_folds: usize,
    /// Bootstrap draws.
    pub bootstrap: usize,
    /// Trust-region iterations of each joint fit.
    pub fit_iters: u64,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Smallest screening score (fraction of the residual energy) for the shortlist.
    pub min_screen: f64,
    /// An effect that removes at least this fraction of the residual energy of its own
    /// signature channels is shortlisted too (beyond `shortlist`, at most `extra_shortlist`):
    /// an effect confined to one channel (a bearing clearance in `az_axle`) removes little of
    /// the energy of all seven.
    pub min_screen_own: f64,
    /// Most effects shortlisted by `min_screen_own` beyond `shortlist`.
    pub extra_shortlist: usize,
}

impl Default for HypOptions {
    fn default() -> Self {
        Self {
            shortlist: 3,
            max_effects: 2,
            alpha: 0.05,
            min_delta_bic: 10.0,
            min_heldout_shrink: 0.15,
            heldout_tol: 0.02,
            min_consistent_shrink: 0.05,
            min_consistent_folds: 3,
            bootstrap: 399,
            fit_iters: 12,
            seed: 0xD1A6,
            min_screen: 1e-3,
            min_screen_own: 0.05,
            extra_shortlist: 2,
        }
    }
}

/// Residual vector layout of one run: (channel index, length) segments in order.
type Layout = Vec<(usize, usize)>;

/// The whitened residual of one run and its layout.
type RunResid = (Vec<f64>, Layout);

/// A tested hypothesis: its report entry, fitted model, per-run residuals and energy.
type Tested = (EffectEntry, Model, Vec<RunResid>, f64);

/// The held-out part of the acceptance, in the Huber loss of the folds: a shrink of at least
/// `min_heldout_shrink` on the effect's own channels or on all channels, with a majority of
/// the folds improved on those channels, and no loss beyond `heldout_tol` on either set.
/// (Asking for both at once lost pairs: a damper asymmetry that removed 41 % of its own
/// channels' held-out residual improved all channels on only 2 of 5 folds while the strut
/// friction was still missing; the friction added second removed 25 % of all channels' and
/// 9 % of its own. In squared error, one fold whose replayed wheel ran into lock outweighed
/// five folds improved by a 4 ms brake lag.)
///
/// The majority is over the folds the effect changes at all (`folds_active`), and of at least
/// three (two folds must both improve): a UEMF leaves every motor-off run as it was, and its
/// one motor-on run is split into two folds of time blocks (`PhaseGrid::cv`).
fn heldout_ok(e: &EffectEntry, h: &HypOptions, n_runs: usize) -> bool {
    let own = e.evidence["heldout_shrink_robust"];
    let all = e.evidence["heldout_shrink_all_channels_robust"];
    let n = e
        .evidence
        .get("folds_active")
        .map_or(n_runs, |a| *a as usize)
        .max(3);
    let majority = |k: &str| 2 * e.evidence[k] as usize >= n;
    let claim_own = own >= h.min_heldout_shrink && majority("folds_improved_own_robust");
    let claim_all = all >= h.min_heldout_shrink && majority("folds_improved_robust");
    (claim_own || claim_all) && own > -h.heldout_tol && all > -h.heldout_tol
}

/// The consistent path of the held-out acceptance, for effects near the noise: a shrink of at
/// least `min_consistent_shrink` (own or all channels) with **every** fold the effect changes
/// improved on those channels, on at least `min_consistent_folds` such folds, and no loss
/// beyond `heldout_tol` on either set. A strut friction at 1.3× the noise (seeds 2036 c015 and
/// 2039 c002) removed 7–9 % of all channels' held-out residual with every one of its 4–5 folds
/// improved, ΔBIC 164–221 and p_Holm 0.02, and was refused by the 15 % of [`heldout_ok`]
/// alone. A small shrink is the whole story only where nothing significant is left, so the
/// caller asks, too, that the model with the effect leaves no significant cell in the gap map:
/// an out-of-library force 100× the noise that a library effect absorbs by 6 % leaves most of
/// its gap (seed-2037 c010, a brake-torque ripple: a brake lag by 6 %).
///
/// Whichever set carries the claim, the effect must improve its own signature channels
/// (robust held-out shrink > 0): a small effect is the whole story only where it shows. A
/// brake command logged 15 % above the applied torque (an out-of-library gain error on the
/// design of seed-2061 c001) was fitted as a 5 ms brake lag that removed 13 % of all
/// channels' held-out residual on every fold while ω, the lag's own channel, got 1.8 % worse
/// (31 % in squared error); among the 99 accepted effects of the blind seeds 2050–2061 the
/// smallest own-channel shrink is 0.046.
fn heldout_consistent(e: &EffectEntry, h: &HypOptions) -> bool {
    let own = e.evidence["heldout_shrink_robust"];
    let all = e.evidence["heldout_shrink_all_channels_robust"];
    let active = e.evidence.get("folds_active").map_or(0, |a| *a as usize);
    if active < h.min_consistent_folds.max(1) {
        return false;
    }
    let every = |k: &str| e.evidence[k] as usize >= active;
    let claim_own = own >= h.min_consistent_shrink && every("folds_improved_own_robust");
    let claim_all = all >= h.min_consistent_shrink && every("folds_improved_robust");
    (claim_own || claim_all) && own > 0.0 && all > -h.heldout_tol
}

/// Whether an effect makes the channels it visibly changes (`affected_channels`, those it
/// changes by at least their noise) worse held out by more than `heldout_tol`.
fn worsens_its_channels(e: &EffectEntry, h: &HypOptions) -> bool {
    !e.affected_channels.is_empty() && e.heldout_shrink < -h.heldout_tol
}

/// ΔBIC of a fit (residual `r1`, laid out as `r0`) over the current model (`r0`), with a
/// variance of its own for every run × channel segment: Σ_g (n_g/infl)·ln(e0_g/e1_g) −
/// k·ln(n_eff), e_g the segment's residual energy, infl the residuals' effective-sample-size
/// inflation. The likelihood is the one the bootstrap's noise model assumes (an AR model per
/// segment). A single pooled variance let the nominal model's braking residual drown an effect
/// confined to one run and channel: a UEMF at 1.5× the noise on the one motor-on run of
/// seed-2040 c005 removed 0.8 % of the pooled energy, 17 % of its own channels' held-out
/// residual, and scored ΔBIC −29. Falls back to the pooled form where the layouts differ.
fn delta_bic_grouped(r0: &[RunResid], r1: &[f64], infl: f64, k: f64, n_eff: f64) -> f64 {
    let n0: usize = r0.iter().map(|(v, _)| v.len()).sum();
    let penalty = k * n_eff.ln();
    if n0 != r1.len() {
        let e0 = sse(r0);
        let e1 = super::signal::energy(r1);
        return n_eff * (e0 / e1.max(1e-300)).ln() - penalty;
    }
    let mut at = 0usize;
    let mut ll = 0.0;
    for (v, layout) in r0 {
        let mut i = 0usize;
        for (_, n) in layout {
            let e0 = super::signal::energy(&v[i..i + n]);
            let e1 = super::signal::energy(&r1[at + i..at + i + n]);
            if e0 > 0.0 && e1 > 0.0 {
                ll += *n as f64 / infl * (e0 / e1).ln();
            }
            i += n;
        }
        at += v.len();
    }
    ll - penalty
}

/// Shape parameters of an effect as (name, value).
type ShapeValues = Vec<(&'static str, f64)>;

/// The joint fit of the step's new effect (the last of `hyp`) again from `theta`, with its
/// shape parameters (the global ones after the main) held at their screened values, when the
/// fit at `theta` put one of them at an extreme of its range and its main parameter is not
/// there. Returns the fit's residual energy, result and specs, and the free fit's shape values
/// as (name, value).
fn refit_simplest(
    hyp: &Hyp,
    nominal: &[CalParam],
    cal_opts: &CalOptions,
    theta: &[f64],
    s: &Screen,
    f: &(dyn Fn(&[f64]) -> Result<Vec<f64>> + Sync),
    cal: &CalOptions,
) -> Option<(f64, CalResult, Vec<CalSpec>, ShapeValues)> {
    let gs = EffectValue::global_specs(s.id);
    let mut st = hyp.unpack(nominal, theta);
    let e = st.effects.iter_mut().find(|e| e.id == s.id)?;
    let shape_extreme =
        (1..gs.len()).any(|q| e.values.get(q).is_some_and(|v| gs[q].at_extreme(*v)));
    if !shape_extreme || none_or(e.values.first(), |v| gs[0].at_extreme(*v)) {
        return None;
    }
    let mut free = Vec::new();
    for q in 1..gs.len() {
        if let (Some(x), Some(v)) = (e.values.get_mut(q), s.start.values.get(q)) {
            free.push((gs[q].name, *x));
            *x = *v;
        }
    }
    let cols = hyp.columns_of(hyp.ids.len() - 1);
    let mut sp = hyp.specs(nominal, &st, cal_opts);
    for &c in cols.iter().take(gs.len()).skip(1) {
        sp[c] = sp[c].held();
    }
    let r = calibrate_spec(f, &sp, cal).ok()?;
    Some((super::signal::energy(&r.residual), r, sp, free))
}

/// The global parameters of the entry's effect fitted at an extreme of their physical range
/// ([`ParamSpec::at_extreme`]), as `name = value (bound)`. Such an effect is not accepted: on
/// seeds 2035–2040 no true effect that was accepted had a parameter within 10 % of an extreme
/// (the strut frictions fitted 10 µm–0.5 mm of pre-sliding), while an out-of-library
/// progressive spring 480× the noise was named a strut friction of 346 N with 4.3 mm
/// (seed-2040 c010, 97.5 % of the log range) and, on seed 2038 c009, 599 N with 4.6 mm.
fn at_extreme(e: &EffectEntry) -> Vec<String> {
    let Some(id) = EffectId::parse(&e.id) else {
        return vec![];
    };
    EffectValue::global_specs(id)
        .iter()
        .filter_map(|p| {
            let v = *e.params.get(p.name)?;
            p.at_extreme(v).then(|| {
                let bound = if (v - p.lo).abs() < (v - p.hi).abs() {
                    p.lo
                } else {
                    p.hi
                };
                format!("{} = {v:.4} {}, bound {bound} {}", p.name, p.unit, p.unit)
            })
        })
        .collect()
}

/// The columns among `cols` that the data can see: a Jacobian column norm above 10⁻⁹ of the
/// largest. A run's UEMF phase on a motor-off run changes no residual and is no free parameter
/// of the fit, so it is not charged in the ΔBIC.
fn identified_columns(j: &DMatrix<f64>, cols: &[usize]) -> usize {
    let norms: Vec<f64> = cols
        .iter()
        .filter(|c| **c < j.ncols())
        .map(|c| j.column(*c).norm())
        .collect();
    let top = norms.iter().copied().fold(0.0, f64::max);
    norms.iter().filter(|n| **n > 1e-9 * top).count()
}

/// Shortest brake lag (dead time + τ of the library's form) that is named, in sample periods
/// of `T_brake_cmd`.
///
/// The command's reconstruction between samples is uncertain by half a sample either way
/// (logged held over the interval after each sample, or before it, or sampled from a
/// continuous command and interpolated), and the library's first-order stage fits a pure
/// delay with a d + τ up to about twice that delay. Measured on nulls: a case of seed 2030
/// (its command continuous) fitted 0.35 + 0.35 ms at 1 kHz and removed 17 % of the held-out
/// residual of ω, ax and v; the four nulls of seed 2068 and the tests' null case with their
/// command logged held (`scripts/rewrite_case.py … heldcmd`) fitted 0.53, 0.79, 1.05 and 0.88
/// of a sample, removing up to 44 % held out, and at one sample c011 (1.05) was given a brake
/// lag. 1.5 keeps a margin above all of them. The price: a true lag that short is not named
/// (seed-2068 c002, 0.37 ms of group delay, 6.3× on ω); a caliper's hydraulic lag is 10–50 ms.
const MIN_LAG_SAMPLES: f64 = 1.5;

/// Whether the fitted effect is larger than what the sampling of the data can tell from
/// nothing: a brake lag of at least [`MIN_LAG_SAMPLES`].
fn resolvable(e: &EffectEntry) -> bool {
    none_or(e.evidence.get("delay_over_sample"), |r| {
        *r >= MIN_LAG_SAMPLES
    })
}

/// Whether `o` is None or satisfies `f` (Option::is_none_or needs Rust 1.82; MSRV 1.80).
fn none_or<T>(o: Option<&T>, f: impl FnOnce(&T) -> bool) -> bool {
    match o {
        None => true,
        Some(v) => f(v),
    }
}

/// The whitened residuals of the fits.
pub(crate) struct Fitter<'a> {
    case: &'a Case,
    opts: &'a DiagnoseOptions,
    /// Whitening σ per output channel (0: not used).
    sigma: [f64; 7],
    /// Each channel's noise floor in whitened units (floor / σ; 0 where none is known).
    noise_w: [f64; 7],
}

/// The current model: calibration factors and effects.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Model {
    /// Nominal factors.
    pub factors: Vec<(CalParam, f64)>,
    /// Effects.
    pub effects: Vec<EffectValue>,
}

#[cfg(feature = "parallel")]
fn par_runs<T: Send>(n: usize, f: impl Fn(usize) -> Result<T> + Sync + Send) -> Result<Vec<T>> {
    use rayon::prelude::*;
    (0..n).into_par_iter().map(f).collect()
}

#[cfg(not(feature = "parallel"))]
fn par_runs<T: Send>(n: usize, f: impl Fn(usize) -> Result<T> + Sync + Send) -> Result<Vec<T>> {
    (0..n).map(f).collect()
}

impl<'a> Fitter<'a> {
    /// Whitening from the nominal analysis: each channel by the RMS of its residual (at least
    /// its noise floor), so that every channel weighs the same in the fits.
    pub fn new(
        case: &'a Case,
        opts: &'a DiagnoseOptions,
        analysed: &[Analysed],
        floors: &BTreeMap<String, NoiseFloor>,
    ) -> Self {
        let mut sigma = [0.0; 7];
        let mut noise_w = [0.0; 7];
        for (c, ch) in OUTPUTS.iter().enumerate() {
            let (mut e, mut n) = (0.0, 0usize);
            for a in analysed {
                if let Some(r) = &a.series.resid[c] {
                    e += super::signal::energy(r);
                    n += r.len();
                }
            }
            if n > 0 {
                let floor = floors.get(*ch).map_or(0.0, |f| f.rms);
                sigma[c] = (e / n as f64).sqrt().max(floor).max(1e-12);
                noise_w[c] = floor / sigma[c];
            }
        }
        Self {
            case,
            opts,
            sigma,
            noise_w,
        }
    }

    /// Whitened residual of run `k` and its layout.
    fn run_resid(&self, k: usize, m: &Model) -> Result<(Vec<f64>, Layout)> {
        let run = &self.case.runs[k];
        let a = analyse_run_with(self.case, run, k, &m.factors, &m.effects, self.opts, None)?;
        let mut out = Vec::new();
        let mut layout = Vec::new();
        for c in 0..7 {
            if self.sigma[c] <= 0.0 {
                continue;
            }
            if let Some(r) = &a.series.resid[c] {
                let s = self.sigma[c];
                out.extend(r.iter().map(|v| v / s));
                layout.push((c, r.len()));
            }
        }
        Ok((out, layout))
    }

    /// The held-out samples of run `k` where the replayed wheel of `before` or `after` runs
    /// away from the measured one ([`runaway_mask`]).
    fn runaway(&self, k: usize, before: &RunResid, after: &RunResid) -> Option<Vec<bool>> {
        runaway_mask(
            &self.case.runs[k],
            self.case.config.tire.r_t,
            self.sigma[1],
            before,
            after,
        )
    }

    /// Whitened residuals of every run.
    fn resid(&self, m: &Model) -> Result<Vec<(Vec<f64>, Layout)>> {
        par_runs(self.case.runs.len(), |k| self.run_resid(k, m))
    }
}

fn sse(r: &[(Vec<f64>, Layout)]) -> f64 {
    r.iter().map(|(v, _)| super::signal::energy(v)).sum()
}

/// Σ f(v) over the samples of the channels `chs` of a residual set.
fn channel_sum(r: &[(Vec<f64>, Layout)], chs: &[usize], f: impl Fn(f64) -> f64) -> f64 {
    let mut e = 0.0;
    for (v, lay) in r {
        let mut i = 0;
        for (c, n) in lay {
            if chs.contains(c) {
                e += v[i..i + n].iter().map(|x| f(*x)).sum::<f64>();
            }
            i += n;
        }
    }
    e
}

/// Energy of a residual set restricted to channels `chs`.
fn sse_channels(r: &[(Vec<f64>, Layout)], chs: &[usize]) -> f64 {
    channel_sum(r, chs, |x| x * x)
}

/// Huber loss Σ ρ(v) (knee [`HUBER_C`](super::HUBER_C), in units of the channel's nominal
/// residual RMS) of a residual set restricted to channels `chs`: squared inside the knee,
/// linear beyond it, so that one replayed window whose wheel runs into lock weighs as a few
/// samples, not as the whole case.
fn huber_channels(r: &[(Vec<f64>, Layout)], chs: &[usize]) -> f64 {
    channel_sum(r, chs, |x| super::huber_rho(x, super::HUBER_C))
}

/// Σ (a − b)² and Σ (a − b)·b over the channels `chs` of two residual sets of the same layout.
fn diff_dot(a: &[RunResid], b: &[RunResid], chs: &[usize]) -> (f64, f64) {
    let (mut dd, mut dr) = (0.0, 0.0);
    for ((va, lay), (vb, _)) in a.iter().zip(b) {
        let mut i = 0;
        for (c, n) in lay {
            if chs.contains(c) {
                for (x, y) in va[i..i + n].iter().zip(&vb[i..i + n]) {
                    dd += (x - y) * (x - y);
                    dr += (x - y) * y;
                }
            }
            i += n;
        }
    }
    (dd, dr)
}

/// Every output channel ([`super::sensors::OUTPUTS`] indexes).
const ALL_CHANNELS: [usize; 7] = [0, 1, 2, 3, 4, 5, 6];

/// The best factor α ∈ [`lo`, 3] along d (`dd` = ‖d‖², `dr` = d·r₀) and the energy drop
/// −(2α·dr + α²·dd) it predicts, as a fraction of `e0`. None when d = 0.
fn linear_drop(dd: f64, dr: f64, lo: f64, e0: f64) -> Option<(f64, f64)> {
    if dd <= 0.0 {
        return None;
    }
    let alpha = (-dr / dd).clamp(lo, 3.0);
    Some((
        alpha,
        -(2.0 * alpha * dr + alpha * alpha * dd) / e0.max(1e-300),
    ))
}

/// The screening's linear prediction along d = r(g) − r₀ (`dd` = ‖d‖², `dr` = d·r₀): the
/// best factor α (|α| ≤ 3, α ≥ 0 unless the effect is signed), the energy drop it predicts as
/// a fraction of `e0`, and the main parameter at strength α·g. None when d = 0.
fn scaled_step(id: EffectId, g: f64, dd: f64, dr: f64, e0: f64) -> Option<(f64, f64)> {
    let lo = if id.signed() { -3.0 } else { 0.0 };
    let (alpha, pred) = linear_drop(dd, dr, lo, e0)?;
    let spec = id.params()[0];
    let main = id
        .from_strength(alpha * id.strength_of(g))
        .clamp(spec.lo, spec.hi);
    Some((pred, main))
}

/// The directions in which the calibrated nominal parameters move the whitened residual, as an
/// orthonormal basis: the screening's linear prediction is taken in their complement, because
/// the joint fit moves the nominal parameters with the effect. An effect that the nominal
/// calibration partly absorbed shows only the part it did not: a 6.4 N strut friction
/// (seed-2063 c003, 2.9× the noise) had been absorbed two-thirds by k_sus and c_sus (each
/// ~2 % off the reality), the friction's grid replays at the calibrated parameters all made the
/// residual worse (−55 % at 10 N), and it was never fitted; in the complement of the nominal
/// directions it predicts 16 % at 6–9 N, the first of the shortlist.
struct NominalDirections {
    /// Orthonormal columns (one per resolvable nominal direction), over the flattened residual.
    q: DMatrix<f64>,
    /// The runs' residual layouts the columns are laid out in.
    layouts: Vec<Layout>,
}

/// Relative step of a nominal factor for its residual direction.
const NOMINAL_DIRECTION_STEP: f64 = 0.01;

impl NominalDirections {
    /// From replays of `model` with each nominal factor moved by [`NOMINAL_DIRECTION_STEP`];
    /// None without nominal parameters, or when a replay fails or changes the layout.
    fn new(fitter: &Fitter<'_>, model: &Model, r0: &[RunResid]) -> Option<Self> {
        let n: usize = r0.iter().map(|(v, _)| v.len()).sum();
        let k = model.factors.len();
        if k == 0 || n <= k {
            return None;
        }
        let mut j = DMatrix::<f64>::zeros(n, k);
        for c in 0..k {
            let mut m = model.clone();
            m.factors[c].1 *= 1.0 + NOMINAL_DIRECTION_STEP;
            let r = fitter.resid(&m).ok()?;
            if r.iter().zip(r0).any(|(a, b)| a.1 != b.1) {
                return None;
            }
            let mut i = 0;
            for ((va, _), (vb, _)) in r.iter().zip(r0) {
                for (x, y) in va.iter().zip(vb) {
                    j[(i, c)] = x - y;
                    i += 1;
                }
            }
        }
        Self::from_columns(j, r0.iter().map(|(_, l)| l.clone()).collect())
    }

    /// From the residual directions `j` (a column per nominal parameter); None when they are
    /// all null. Dependent or null columns add nothing (the basis spans what they span).
    fn from_columns(j: DMatrix<f64>, layouts: Vec<Layout>) -> Option<Self> {
        let n = j.nrows();
        // The left singular vectors of the non-null singular values span the directions.
        let svd = j.svd(true, false);
        let u = svd.u?;
        let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
        let keep: Vec<usize> = (0..svd.singular_values.len())
            .filter(|c| smax > 0.0 && svd.singular_values[*c] > 1e-9 * smax)
            .collect();
        if keep.is_empty() {
            return None;
        }
        Some(Self {
            q: DMatrix::from_fn(n, keep.len(), |i, c| u[(i, keep[c])]),
            layouts,
        })
    }

    /// Whether a residual set is laid out as the basis.
    fn same_layout(&self, x: &[RunResid]) -> bool {
        x.len() == self.layouts.len()
            && x.iter()
                .zip(&self.layouts)
                .all(|((v, l), m)| l == m && v.len() == m.iter().map(|s| s.1).sum::<usize>())
    }

    /// ‖x⊥‖² = ‖x‖² − ‖Qᵀx‖² of a residual set laid out as the basis.
    fn perp_energy(&self, x: &[RunResid]) -> f64 {
        let mut qx = DVector::<f64>::zeros(self.q.ncols());
        let mut e = 0.0;
        let mut i = 0;
        for (v, _) in x {
            let rows = self.q.rows(i, v.len());
            qx += rows.tr_mul(&DVector::from_column_slice(v));
            e += super::signal::energy(v);
            i += v.len();
        }
        (e - qx.norm_squared()).max(0.0)
    }

    /// The energy drop ‖b⊥‖² − ‖a⊥‖² from `b` (the current residual) to `a` (a replay with
    /// the effect) once the nominal parameters take their linearised best values in both: the
    /// actual replay's score as the joint fit would start it. None when a layout differs.
    fn adjusted_drop(&self, a: &[RunResid], b: &[RunResid]) -> Option<f64> {
        if !self.same_layout(a) || !self.same_layout(b) {
            return None;
        }
        Some(self.perp_energy(b) - self.perp_energy(a))
    }

    /// Σ d⊥² and Σ d⊥·r₀⊥ of d = a − b, r₀ = b (`a`, `b` of one layout), ⊥ the complement of
    /// the nominal directions; None when the layouts differ from the basis', or when d lies in
    /// the nominal directions (to 1e-12 of its energy: nothing a nominal parameter cannot do).
    fn diff_dot(&self, a: &[RunResid], b: &[RunResid]) -> Option<(f64, f64)> {
        let n = self.q.nrows();
        if !self.same_layout(a) || !self.same_layout(b) {
            return None;
        }
        let mut d = DVector::<f64>::zeros(n);
        let mut r = DVector::<f64>::zeros(n);
        let mut i = 0;
        for ((va, _), (vb, _)) in a.iter().zip(b) {
            for (x, y) in va.iter().zip(vb) {
                d[i] = x - y;
                r[i] = *y;
                i += 1;
            }
        }
        let d_perp = &d - &self.q * (self.q.transpose() * &d);
        let dd = d_perp.norm_squared();
        if dd <= 1e-12 * d.norm_squared() {
            return None;
        }
        let r_perp = &r - &self.q * (self.q.transpose() * &r);
        Some((dd, d_perp.dot(&r_perp)))
    }
}

/// Phases and strength of an effect with a per-run phase from its replays at the phases 0, π/2,
/// π and −π/2 (`quad`, each all runs) at strength `g`. A force that is linear in the effect and
/// rotates with the phase φ makes each run's residual r_k(φ) = c_k + A_k cos φ + B_k sin φ, so
/// the four replays give A_k = (r(0) − r(π))/2, B_k = (r(π/2) − r(−π/2))/2 and c_k their mean.
/// Each run's phase minimises ‖c_k + u A_k + w B_k‖² over (u, w) (φ_k = atan2(w, u)); the
/// common strength factor a then minimises Σ_k ‖c_k + a (cos φ_k A_k + sin φ_k B_k)‖²
/// (0 < a ≤ 3, like [`scaled_step`]). Returns (strength, phases), or None when no run responds
/// or the replays' layouts differ. Without it the fit starts from the best of the four phases,
/// up to 45° off (residual share sin² 45° = ½), and the trust region's steps on the braking
/// replay's rough cost do not move it (seed-2039 c014: a 3.8× eccentricity stayed at its grid
/// phases, held-out shrink 0.42).
fn phase_quadrature(quad: &[Vec<RunResid>], id: EffectId, g: f64) -> Option<(f64, Vec<f64>)> {
    let n_runs = quad[0].len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut phases = vec![0.0; n_runs];
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..n_runs {
        let r: Vec<&[f64]> = quad.iter().map(|q| q[k].0.as_slice()).collect();
        if quad.iter().any(|q| q[k].1 != quad[0][k].1) {
            return None;
        }
        let n = r[0].len();
        let a: Vec<f64> = (0..n).map(|i| 0.5 * (r[0][i] - r[2][i])).collect();
        let b: Vec<f64> = (0..n).map(|i| 0.5 * (r[1][i] - r[3][i])).collect();
        let c: Vec<f64> = (0..n)
            .map(|i| 0.25 * (r[0][i] + r[1][i] + r[2][i] + r[3][i]))
            .collect();
        let (aa, ab, bb) = (dot(&a, &a), dot(&a, &b), dot(&b, &b));
        let (ac, bc) = (dot(&a, &c), dot(&b, &c));
        let det = aa * bb - ab * ab;
        if det.is_nan() || det <= 1e-12 * (aa * bb).max(1e-300) {
            continue; // the run does not respond to the effect (e.g. motor off)
        }
        let u = -(bb * ac - ab * bc) / det;
        let w = -(aa * bc - ab * ac) / det;
        let ph = w.atan2(u);
        phases[k] = ph;
        // Along d = cos φ A + sin φ B: c·d and d·d from the dot products already taken.
        let (cs, sn) = (ph.cos(), ph.sin());
        num -= cs * ac + sn * bc;
        den += cs * cs * aa + 2.0 * cs * sn * ab + sn * sn * bb;
    }
    if den.is_nan() || den <= 0.0 {
        return None;
    }
    let alpha = (num / den).clamp(0.0, 3.0);
    if alpha.is_nan() || alpha <= 0.0 {
        return None;
    }
    let spec = id.params()[0];
    let main = id
        .from_strength(alpha * id.strength_of(g))
        .clamp(spec.lo, spec.hi);
    Some((main, phases))
}

/// Signature channels of an effect as [`super::sensors::OUTPUTS`] indexes.
fn own_channels(id: EffectId) -> Vec<usize> {
    id.signature()
        .channels
        .iter()
        .filter_map(|c| super::sensors::output_index(c))
        .collect()
}

/// Whether an effect can show in this case at all.
fn applicable(case: &Case, id: EffectId) -> bool {
    let sig = id.signature();
    // Its channels must be compared in time somewhere (not on roads known by class only).
    if !case
        .runs
        .iter()
        .any(|r| super::compared_in_time(r) && sig.channels.iter().any(|ch| r.col(ch).is_some()))
    {
        return false;
    }
    if sig.needs_motor {
        let any = case.runs.iter().any(|r| {
            r.col("T_motor")
                .is_some_and(|x| x.iter().any(|v| v.abs() > 1.0))
                && super::compared_in_time(r)
        });
        if !any {
            return false;
        }
    }
    if sig.needs_road
        && !case
            .runs
            .iter()
            .any(|r| matches!(r.road, RunRoad::Measured { .. }))
    {
        return false;
    }
    if id == EffectId::BrakeLag
        && !case.runs.iter().any(|r| {
            super::compared_in_time(r)
                && r.col("T_brake_cmd")
                    .is_some_and(|x| x.iter().any(|v| *v > 5.0))
        })
    {
        return false;
    }
    // Sensor effects need their channel.
    match id {
        EffectId::AccelLowpass => case
            .runs
            .iter()
            .any(|r| r.col("az_body").is_some() || r.col("ax_body").is_some()),
        _ => true,
    }
}

/// `best` takes the screening start `start` of `id` at `score` when it scores higher than
/// what `best` holds.
fn keep_best(best: &mut Option<Screen>, id: EffectId, start: &EffectValue, score: f64) {
    if none_or(best.as_ref(), |b| score > b.score) {
        *best = Some(Screen {
            id,
            start: start.clone(),
            score,
            score_own: 0.0,
            alt: vec![],
        });
    }
}

/// One effect with its screening parameters (main value, others at defaults).
fn screen_value(id: EffectId, main: f64, n_runs: usize, phase: &[f64]) -> EffectValue {
    let mut values = vec![main];
    values.extend_from_slice(id.default_others());
    let g = EffectValue::global_specs(id).len();
    values.truncate(g);
    if id == EffectId::BrakeLag {
        // The dead time scales with the lag: a fixed 5 ms dead time makes every grid point of
        // a 2 ms reality lock the replayed wheel (the cost rises 10× within a few ms of lag).
        let spec = id.params()[1];
        values[1] = (0.5 * main).clamp(spec.lo, spec.hi);
    }
    let per_run = if EffectValue::run_specs(id).is_empty() {
        vec![]
    } else {
        (0..n_runs)
            .map(|k| vec![phase.get(k).copied().unwrap_or(0.0)])
            .collect()
    };
    EffectValue {
        id,
        values,
        per_run,
    }
}

/// Screening result of one effect.
#[derive(Debug, Clone)]
struct Screen {
    id: EffectId,
    start: EffectValue,
    /// Residual-energy drop as a fraction of the current energy.
    score: f64,
    /// The same on the effect's own signature channels.
    score_own: f64,
    /// Further starts for the joint fit, tried when the fit from `start` ends worse than the
    /// null (a start placed by the linear prediction can sit across a ridge of the cost: the
    /// ABS cycles differently): the best grid strength that was actually replayed, and a weak
    /// strength near the null.
    alt: Vec<EffectValue>,
}

/// Smallest relative move of a calibrated nominal parameter off its prior (the case's value)
/// for which the joint fits are also started from the prior.
const PRIOR_RESTART_MOVE: f64 = 0.03;

/// Whether the current model has a calibrated nominal parameter (of `calibrate`) more than
/// [`PRIOR_RESTART_MOVE`] off its prior value.
fn moved_off_prior(model: &Model, calibrate: &[CalParam]) -> bool {
    model
        .factors
        .iter()
        .any(|(p, f)| calibrate.contains(p) && (f - 1.0).abs() > PRIOR_RESTART_MOVE)
}

/// Prior σ of a periodic parameter (rad): negligible against any data term (a 1-rad move costs
/// 5·10⁻⁵ in ½‖r‖²), it only keeps the normal equations regular where an angle has no
/// sensitivity.
const PERIODIC_PRIOR_SIGMA: f64 = 100.0;

/// The parameter layout of a hypothesis (current effects + one new).
struct Hyp {
    ids: Vec<EffectId>,
    n_nominal: usize,
    n_runs: usize,
    /// Global parameters held at their start, as (effect index in `ids`, parameter index): the
    /// shape parameters of an effect accepted in its simplest form stay held in the fits of
    /// the steps after it.
    held: Vec<(usize, usize)>,
}

impl Hyp {
    fn n_params(&self) -> usize {
        self.n_nominal
            + self
                .ids
                .iter()
                .map(|id| {
                    EffectValue::global_specs(*id).len()
                        + self.n_runs * EffectValue::run_specs(*id).len()
                })
                .sum::<usize>()
    }

    /// Columns of the parameters of effect `j`.
    fn columns_of(&self, j: usize) -> Vec<usize> {
        let mut k = self.n_nominal;
        let mut out = Vec::new();
        for (i, id) in self.ids.iter().enumerate() {
            let n = EffectValue::global_specs(*id).len()
                + self.n_runs * EffectValue::run_specs(*id).len();
            if i == j {
                out.extend(k..k + n);
            }
            k += n;
        }
        out
    }

    /// Columns of per-run parameters of run `run`.
    fn run_columns(&self, run: usize) -> Vec<usize> {
        let mut k = self.n_nominal;
        let mut out = Vec::new();
        for id in &self.ids {
            let g = EffectValue::global_specs(*id).len();
            let r = EffectValue::run_specs(*id).len();
            k += g;
            for q in 0..r {
                out.push(k + run * r + q);
            }
            k += self.n_runs * r;
        }
        out
    }

    fn specs(&self, nominal: &[CalParam], start: &Model, cal: &CalOptions) -> Vec<CalSpec> {
        let mut s = Vec::new();
        for p in nominal {
            let f = start
                .factors
                .iter()
                .find(|(q, _)| q == p)
                .map_or(1.0, |x| x.1);
            s.push(CalSpec {
                start: f.ln(),
                ..CalSpec::log_factor(cal)
            });
        }
        let spec = |p: &ParamSpec, v: f64| {
            let (c, hw) = p.theta_box();
            // An angle: every value equally likely; its σ only keeps the normal equations
            // regular where the data do not see it (a vanishing effect).
            let (prior_sigma, start) = if p.periodic {
                (PERIODIC_PRIOR_SIGMA, p.wrap(v))
            } else {
                (hw, p.to_theta(v.clamp(p.lo, p.hi)))
            };
            CalSpec {
                center: c,
                bound: hw,
                prior_sigma,
                start,
                periodic: p.periodic,
            }
        };
        for (j, id) in self.ids.iter().enumerate() {
            let ev = start.effects.iter().find(|e| e.id == *id);
            for (q, p) in EffectValue::global_specs(*id).iter().enumerate() {
                let v = ev.and_then(|e| e.values.get(q).copied()).unwrap_or(p.lo);
                let sp = spec(p, v);
                s.push(if self.held.contains(&(j, q)) {
                    sp.held()
                } else {
                    sp
                });
            }
            let rs = EffectValue::run_specs(*id);
            for k in 0..self.n_runs {
                for (q, p) in rs.iter().enumerate() {
                    let v = ev
                        .and_then(|e| e.per_run.get(k).and_then(|x| x.get(q)).copied())
                        .unwrap_or(0.0);
                    s.push(spec(p, v));
                }
            }
        }
        s
    }

    fn unpack(&self, nominal: &[CalParam], theta: &[f64]) -> Model {
        let factors = nominal
            .iter()
            .zip(theta)
            .map(|(p, t)| (*p, t.exp()))
            .collect();
        let mut k = self.n_nominal;
        let mut effects = Vec::new();
        for id in &self.ids {
            let gs = EffectValue::global_specs(*id);
            let values: Vec<f64> = gs
                .iter()
                .enumerate()
                .map(|(q, p)| p.wrap(p.from_theta(theta[k + q])))
                .collect();
            k += gs.len();
            let rs = EffectValue::run_specs(*id);
            let per_run = if rs.is_empty() {
                vec![]
            } else {
                (0..self.n_runs)
                    .map(|run| {
                        rs.iter()
                            .enumerate()
                            .map(|(q, p)| p.wrap(p.from_theta(theta[k + run * rs.len() + q])))
                            .collect()
                    })
                    .collect()
            };
            k += self.n_runs * rs.len();
            effects.push(EffectValue {
                id: *id,
                values,
                per_run,
            });
        }
        Model { factors, effects }
    }
}

/// The outcome of the effect tests.
#[derive(Debug, Clone, Default)]
pub(crate) struct Outcome {
    /// Accepted effects (report entries), most important first.
    pub accepted: Vec<EffectEntry>,
    /// Every tested effect.
    pub candidates: Vec<EffectEntry>,
    /// The final model (calibration + accepted effects).
    pub model: Option<Model>,
    /// Screening scores by effect id (fraction of residual energy), first step.
    pub screening: BTreeMap<String, f64>,
    /// The same on each effect's own signature channels.
    pub screening_own: BTreeMap<String, f64>,
    /// Moves of the null or current model to a better point of its own (oldest first).
    pub basin_moves: Vec<BasinMove>,
}

/// AR(p) coefficients and innovation σ by Levinson–Durbin on the autocorrelation.
fn ar_fit(x: &[f64], p: usize) -> (Vec<f64>, f64) {
    let n = x.len();
    if n < 4 * p + 4 {
        let s = (super::signal::energy(x) / n.max(1) as f64).sqrt();
        return (vec![], s);
    }
    let rho = super::signal::autocorr(x, p);
    let var = super::signal::energy(x) / n as f64;
    let mut a = vec![0.0; p];
    let mut e = 1.0;
    for k in 0..p {
        let mut acc = rho[k + 1];
        for j in 0..k {
            acc -= a[j] * rho[k - j];
        }
        let kappa = if e > 1e-12 { acc / e } else { 0.0 };
        let prev = a.clone();
        a[k] = kappa;
        for j in 0..k {
            a[j] = prev[j] - kappa * prev[k - 1 - j];
        }
        e *= 1.0 - kappa * kappa;
    }
    (a, (var * e.max(1e-12)).sqrt())
}

fn ar_sim(a: &[f64], s: f64, n: usize, g: &mut Gaussian) -> Vec<f64> {
    let burn = 200;
    let mut x = vec![0.0; n + burn];
    for i in 0..n + burn {
        let mut v = s * g.sample();
        for (j, c) in a.iter().enumerate() {
            if i > j {
                v += c * x[i - 1 - j];
            }
        }
        x[i] = v;
    }
    x.split_off(burn)
}

/// Linearised LR statistic ‖P r‖² of the columns `q` (orthogonalised against the others `n`
/// already in the model).
struct Projector {
    /// Orthonormal basis of the new columns after projecting out the old ones.
    basis: DMatrix<f64>,
}

impl Projector {
    fn new(j: &DMatrix<f64>, new_cols: &[usize], old_cols: &[usize]) -> Option<Self> {
        let m = j.nrows();
        let e = DMatrix::from_fn(m, new_cols.len(), |i, k| j[(i, new_cols[k])]);
        let e_perp = if old_cols.is_empty() {
            e
        } else {
            let nm = DMatrix::from_fn(m, old_cols.len(), |i, k| j[(i, old_cols[k])]);
            let ntn = nm.transpose() * &nm;
            let ntn_inv = (ntn.clone()
                + DMatrix::identity(ntn.nrows(), ntn.ncols()) * 1e-9 * ntn.trace().max(1e-30))
            .try_inverse()?;
            let coef = ntn_inv * (nm.transpose() * &e);
            e.clone() - nm * coef
        };
        let qr = e_perp.qr();
        let r = qr.r();
        // Drop numerically null directions.
        let keep: Vec<usize> = (0..r.nrows().min(r.ncols()))
            .filter(|k| r[(*k, *k)].abs() > 1e-9 * r[(0, 0)].abs().max(1e-300))
            .collect();
        if keep.is_empty() {
            return None;
        }
        let q = qr.q();
        let basis = DMatrix::from_fn(m, keep.len(), |i, k| q[(i, keep[k])]);
        Some(Self { basis })
    }

    fn stat(&self, r: &[f64]) -> f64 {
        let v = DVector::from_column_slice(r);
        (self.basis.transpose() * v).norm_squared()
    }
}

/// Runs the forward selection on a case whose nominal calibration gave `factors`. With
/// `forced`, the steps take exactly those effects in that order and accept them whatever the
/// tests say (the oracle of the benchmark).
pub(crate) fn test_effects(
    case: &Case,
    opts: &DiagnoseOptions,
    factors: &[(CalParam, f64)],
    analysed: &[Analysed],
    floors: &BTreeMap<String, NoiseFloor>,
    forced: Option<&[EffectId]>,
) -> Result<Outcome> {
    let h = &opts.effects;
    let fitter = Fitter::new(case, opts, analysed, floors);
    let n_runs = case.runs.len();
    let bands = super::bands(&case.config, analysed.first().map_or(1e-3, |a| a.series.dt));
    // The sample interval of the data (median over the runs' median intervals), s.
    let dt_sample = {
        let mut d: Vec<f64> = case.runs.iter().map(|r| super::median_dt(r.t())).collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).copied().unwrap_or(1e-3)
    };
    // Where the null refit starts: the calibration, or a better nominal point a joint fit found.
    let mut null_start = Model {
        factors: factors.to_vec(),
        effects: vec![],
    };
    let mut moves: Vec<BasinMove> = Vec::new();
    'selection: loop {
        let mut model = null_start.clone();
        // The accepted effects' held shape parameters ([`Hyp::held`]).
        let mut held: Vec<(usize, usize)> = Vec::new();
        let mut out = Outcome::default();
        let mut r0 = fitter.resid(&model)?;
        // The null refit: the nominal parameters alone, with the objective and the budget of the
        // joint fits (plain least squares on all runs; the calibration before used a Huber loss
        // on its training runs). Without it the joint fit's own improvement of the nominal
        // parameters was credited to whichever effect it carried: on a seed-2027 progressive-spring
        // case, a static eccentricity, a damper ratio of 1.04 and a brake lag at its lower bound
        // each "removed" 25 % of the held-out residual.
        if !opts.calibrate.is_empty() {
            let hyp0 = Hyp {
                ids: vec![],
                n_nominal: opts.calibrate.len(),
                n_runs,
                held: vec![],
            };
            let specs0 = hyp0.specs(&opts.calibrate, &model, &opts.cal);
            let f0 = |theta: &[f64]| -> Result<Vec<f64>> {
                let m = hyp0.unpack(&opts.calibrate, theta);
                Ok(fitter.resid(&m)?.into_iter().flat_map(|(v, _)| v).collect())
            };
            let cal = CalOptions {
                max_iters: h.fit_iters,
                ..opts.cal
            };
            if let Ok(res) = calibrate_spec(&f0, &specs0, &cal) {
                let m = hyp0.unpack(&opts.calibrate, &res.theta);
                if let Ok(r) = fitter.resid(&m) {
                    if sse(&r) < sse(&r0) {
                        model = m;
                        r0 = r;
                    }
                }
            }
        }
        let e_null = sse(&r0);
        let ids: Vec<EffectId> = EffectId::ALL
            .iter()
            .copied()
            .filter(|id| applicable(case, *id))
            .collect();
        let m_tests = ids.len().max(1);
        let n_total: usize = r0.iter().map(|(v, _)| v.len()).sum();
        let all_res: Vec<f64> = r0.iter().flat_map(|(v, _)| v.iter().copied()).collect();
        let infl = super::calibrate::ess_inflation(&all_res).max(1.0);
        let n_eff = (n_total as f64 / infl).max(10.0);
        let steps = forced.map_or(h.max_effects, |f| f.len());
        let mut step = 0usize;
        'step: while step < steps {
            let e0 = sse(&r0);
            // 1. Screening.
            let nominal_dirs = NominalDirections::new(&fitter, &model, &r0);
            // A replay's energy drop with the nominal parameters at their linearised best, and
            // its change d = r − r₀ as (‖d‖², d·r₀), plain and in the complement of the
            // nominal directions (the joint fit moves them with the effect).
            let adjusted_drop = |r: &[RunResid]| {
                let q = nominal_dirs.as_ref()?;
                Some(q.adjusted_drop(r, &r0)? / e0.max(1e-300))
            };
            let directions = |r: &[RunResid]| {
                let perp = nominal_dirs.as_ref().and_then(|q| q.diff_dot(r, &r0));
                [Some(diff_dot(r, &r0, &ALL_CHANNELS)), perp]
                    .into_iter()
                    .flatten()
            };
            let mut screens: Vec<Screen> = Vec::new();
            for id in ids.iter().copied() {
                if model.effects.iter().any(|e| e.id == id) {
                    continue;
                }
                if forced.is_some_and(|f| f[step] != id) {
                    continue;
                }
                let mut best: Option<Screen> = None;
                let mut best_grid: Option<(f64, EffectValue)> = None;
                let own = own_channels(id);
                let e0_own = sse_channels(&r0, &own);
                let mut best_own: Option<(f64, EffectValue)> = None;
                let mut last_phase: Vec<f64> = vec![];
                for &g in id.screen_grid() {
                    // A strength at which the replay fails (diverges) scores nothing.
                    let (ev, r_g) = if EffectValue::run_specs(id).is_empty() {
                        let ev = screen_value(id, g, n_runs, &[]);
                        let mut m = model.clone();
                        m.effects.push(ev.clone());
                        match fitter.resid(&m) {
                            Ok(r) => (ev, r),
                            Err(_) => continue,
                        }
                    } else {
                        // Per-run phase: the best of four for each run, then the phases and
                        // the strength of the quadrature fit through those four replays.
                        let phases = [0.0, 0.5, 1.0, -0.5].map(|f| f * core::f64::consts::PI);
                        let mut best_k: Vec<Option<(f64, f64, RunResid)>> = vec![None; n_runs];
                        let mut quad: Vec<Option<Vec<RunResid>>> = Vec::with_capacity(4);
                        for ph in phases {
                            let ev = screen_value(id, g, n_runs, &vec![ph; n_runs]);
                            let mut m = model.clone();
                            m.effects.push(ev);
                            let Ok(r) = fitter.resid(&m) else {
                                quad.push(None);
                                continue;
                            };
                            for (k, rk) in r.iter().enumerate() {
                                let e = super::signal::energy(&rk.0);
                                if none_or(best_k[k].as_ref(), |b| e < b.0) {
                                    best_k[k] = Some((e, ph, rk.clone()));
                                }
                            }
                            quad.push(Some(r));
                        }
                        if best_k.iter().any(|b| b.is_none()) {
                            continue;
                        }
                        let best_k: Vec<(f64, f64, RunResid)> =
                            best_k.into_iter().flatten().collect();
                        let ph: Vec<f64> = best_k.iter().map(|x| x.1).collect();
                        let mut pick = (
                            screen_value(id, g, n_runs, &ph),
                            best_k.into_iter().map(|x| x.2).collect::<Vec<RunResid>>(),
                        );
                        let quad: Option<Vec<Vec<RunResid>>> = quad.into_iter().collect();
                        if let Some((main, ph_q)) =
                            quad.as_deref().and_then(|q| phase_quadrature(q, id, g))
                        {
                            let ev = screen_value(id, main, n_runs, &ph_q);
                            let mut m = model.clone();
                            m.effects.push(ev.clone());
                            if let Ok(r) = fitter.resid(&m) {
                                if sse(&r) < sse(&pick.1) {
                                    pick = (ev, r);
                                }
                            }
                        }
                        pick
                    };
                    // The strength actually screened (the quadrature may have moved it).
                    let g = ev.values[0];
                    let e1 = sse(&r_g);
                    let score = (e0 - e1) / e0.max(1e-300);
                    if !ev.per_run.is_empty() {
                        last_phase = ev.per_run.iter().map(|v| v[0]).collect();
                    }
                    if none_or(best_grid.as_ref(), |b| score > b.0) {
                        best_grid = Some((score, ev.clone()));
                    }
                    keep_best(&mut best, id, &ev, score);
                    // The same with the nominal parameters at their linearised best.
                    if let Some(adj) = adjusted_drop(&r_g) {
                        keep_best(&mut best, id, &ev, adj);
                    }
                    // The same on the effect's own channels (actual replay, then the linear
                    // prediction along d = r(g) − r0).
                    {
                        let (dd, dr) = diff_dot(&r_g, &r0, &own);
                        let actual = -(2.0 * dr + dd) / e0_own.max(1e-300);
                        if none_or(best_own.as_ref(), |b| actual > b.0) {
                            best_own = Some((actual, ev.clone()));
                        }
                        if let Some((pred, main)) = scaled_step(id, g, dd, dr, e0_own) {
                            if none_or(best_own.as_ref(), |b| pred > b.0) {
                                let mut st = ev.clone();
                                st.values[0] = main;
                                best_own = Some((pred, st));
                            }
                        }
                    }
                    // Finite-difference sensitivity: the change d = r(g) − r0 this strength makes,
                    // scaled by the best factor α (≤ 3× the grid strength, α ≥ 0 unless the
                    // effect is signed): a grid that brackets the truth badly still finds it.
                    // Both as it is and in the complement of the nominal directions (the joint
                    // fit moves them with the effect).
                    for (dd, dr) in directions(&r_g) {
                        if let Some((pred, main)) = scaled_step(id, g, dd, dr, e0) {
                            if pred > 0.0 {
                                let mut start = ev.clone();
                                start.values[0] = main;
                                keep_best(&mut best, id, &start, pred);
                            }
                        }
                    }
                }
                for values in id.screen_shape_points() {
                    let ev = EffectValue {
                        id,
                        values: values.to_vec(),
                        per_run: vec![],
                    };
                    let mut m = model.clone();
                    m.effects.push(ev.clone());
                    let Ok(r_g) = fitter.resid(&m) else { continue };
                    let (dd, dr) = diff_dot(&r_g, &r0, &own);
                    let actual_own = -(2.0 * dr + dd) / e0_own.max(1e-300);
                    if none_or(best_own.as_ref(), |b| actual_own > b.0) {
                        best_own = Some((actual_own, ev.clone()));
                    }
                    keep_best(&mut best, id, &ev, (e0 - sse(&r_g)) / e0.max(1e-300));
                    if let Some(adj) = adjusted_drop(&r_g) {
                        keep_best(&mut best, id, &ev, adj);
                    }
                    // The linear prediction along the way from the null to the shape point
                    // (α ≥ 0), for the ranking only: the start stays the shape point, which a
                    // scaled step would not keep in its shape. A shape point past the truth
                    // (the damper's 1.25 beyond a 1.2) replays worse than its direction
                    // predicts.
                    for (dd, dr) in directions(&r_g) {
                        if let Some((_, pred)) = linear_drop(dd, dr, 0.0, e0) {
                            if pred > 0.0 {
                                keep_best(&mut best, id, &ev, pred);
                            }
                        }
                    }
                }
                if let Some(mut b) = best {
                    if let Some((sc, ev)) = best_own {
                        b.score_own = sc;
                        if ev != b.start {
                            b.alt.push(ev);
                        }
                    }
                    if let Some((_, ev)) = best_grid {
                        if ev != b.start && !b.alt.contains(&ev) {
                            b.alt.push(ev);
                        }
                    }
                    // Near the null: a quarter of the weakest grid strength.
                    let g0 = id.screen_grid()[0];
                    let spec = id.params()[0];
                    let weak = id
                        .from_strength(0.25 * id.strength_of(g0))
                        .clamp(spec.lo, spec.hi);
                    b.alt.push(screen_value(id, weak, n_runs, &last_phase));
                    if step == 0 {
                        out.screening.insert(id.id().into(), b.score);
                        out.screening_own.insert(id.id().into(), b.score_own);
                    }
                    screens.push(b);
                }
            }
            screens.sort_by(|a, b| b.score.total_cmp(&a.score));
            // The shortlist: the best few, down to a tenth of the best score.
            let top = screens.first().map_or(0.0, |s| s.score);
            let mut shortlist: Vec<Screen> = Vec::new();
            let mut rest: Vec<Screen> = Vec::new();
            for s in screens {
                let pass = forced.is_some() || (s.score > h.min_screen && s.score >= 0.1 * top);
                if pass && shortlist.len() < h.shortlist {
                    shortlist.push(s);
                } else {
                    rest.push(s);
                }
            }
            // Effects confined to their own channels.
            let mut own: Vec<Screen> = rest
                .into_iter()
                .filter(|s| forced.is_none() && s.score_own >= h.min_screen_own && s.score > 0.0)
                .collect();
            own.sort_by(|a, b| b.score_own.total_cmp(&a.score_own));
            shortlist.extend(own.into_iter().take(h.extra_shortlist));
            if shortlist.is_empty() {
                break;
            }
            // 2–3. Joint fit and tests of each shortlisted effect.
            let mut tested: Vec<Tested> = Vec::new();
            // The runs a grid-tested effect was scored on (its challengers are scored there too).
            let mut scored_runs: BTreeMap<EffectId, Vec<usize>> = BTreeMap::new();
            for s in &shortlist {
                let mut ids_h: Vec<EffectId> = model.effects.iter().map(|e| e.id).collect();
                ids_h.push(s.id);
                let hyp = Hyp {
                    ids: ids_h,
                    n_nominal: opts.calibrate.len(),
                    n_runs,
                    held: held.clone(),
                };
                let grid = if grid_tested(s.id) {
                    PhaseGrid::build(&fitter, case, &model, &r0, s.id)
                } else {
                    None
                };
                let mut start = model.clone();
                start.effects.push(
                    grid.as_ref()
                        .map_or_else(|| s.start.clone(), |g| g.best_value(n_runs)),
                );
                let specs = hyp.specs(&opts.calibrate, &start, &opts.cal);
                let layouts: Vec<Layout> = r0.iter().map(|(_, l)| l.clone()).collect();
                let f = |theta: &[f64]| -> Result<Vec<f64>> {
                    let m = hyp.unpack(&opts.calibrate, theta);
                    let r = fitter.resid(&m)?;
                    Ok(r.into_iter().flat_map(|(v, _)| v).collect())
                };
                let cal = CalOptions {
                    max_iters: h.fit_iters,
                    polish_evals: 0,
                    ..opts.cal
                };
                let mut fit = calibrate_spec(&f, &specs, &cal)
                    .ok()
                    .map(|r| (super::signal::energy(&r.residual), r, specs));
                // The joint fit from another start model, kept when it ends lower.
                let keep_better = |fit: &mut Option<(f64, CalResult, Vec<CalSpec>)>, st: &Model| {
                    let sp = hyp.specs(&opts.calibrate, st, &opts.cal);
                    if let Ok(r) = calibrate_spec(&f, &sp, &cal) {
                        let e = super::signal::energy(&r.residual);
                        if none_or(fit.as_ref(), |x| e < x.0) {
                            *fit = Some((e, r, sp));
                        }
                    }
                };
                // A fit that ends worse than the null did not find the effect's basin: try the
                // other starts and keep the best.
                if none_or(fit.as_ref(), |x| x.0 > e0) {
                    for ev in &s.alt {
                        let mut st = model.clone();
                        st.effects.push(ev.clone());
                        keep_better(&mut fit, &st);
                        if fit.as_ref().is_some_and(|x| x.0 <= e0) {
                            break;
                        }
                    }
                }
                // Effects with a shape parameter (the strut friction's pre-sliding length, the
                // damper's slope beyond its knee) are also fitted from other values of it, at the
                // fitted main value: Gauss–Newton does not cross the flat valley between a
                // compliant and a sharp friction, and the screening only varies the main
                // parameter.
                if grid.is_none() {
                    for &(q, v) in s.id.shape_starts() {
                        let Some(best) = fit.as_ref() else {
                            break;
                        };
                        let mut ev = s.start.clone();
                        let m = hyp.unpack(&opts.calibrate, &best.1.theta);
                        if let Some(e) = m.effects.iter().find(|e| e.id == s.id) {
                            ev.values[0] = e.values[0];
                        }
                        if let Some(x) = ev.values.get_mut(q) {
                            *x = v;
                        }
                        let mut st = model.clone();
                        st.effects.push(ev);
                        keep_better(&mut fit, &st);
                    }
                }
                // The earlier effects with a shape (a damper's knee and slope beyond it) from
                // their simplest form again, with the new effect at its screened start: an
                // earlier effect fitted alone may have bent its shape to stand in for the new one
                // (seed-2051 c005, a 65 N strut friction with a 2.0 damper asymmetry: the damper
                // accepted first at a digressive slope 0.29 beyond a 0.22 m/s knee, a Coulomb
                // step in all but name, and the friction added to it fitted 23 N).
                if grid.is_none() {
                    for j in 0..model.effects.len() {
                        let id = model.effects[j].id;
                        if id.shape_starts().is_empty() || hyp.held.iter().any(|(e, _)| *e == j) {
                            continue;
                        }
                        let mut st = model.clone();
                        for (q, v) in id.default_others().iter().enumerate() {
                            if let Some(x) = st.effects[j].values.get_mut(q + 1) {
                                *x = *v;
                            }
                        }
                        if st == model {
                            continue;
                        }
                        st.effects.push(s.start.clone());
                        keep_better(&mut fit, &st);
                    }
                }
                // The same starts from the prior nominal values, for the first effect: the
                // calibration of the null model may have moved a nominal parameter to stand in
                // for the effect (a strut friction read as extra damping, c_sus +11 %), and from
                // there the joint fit stays in the valley the stand-in dug (seed-2042 c015). Later
                // effects start from nominal values fitted jointly with the effects before them.
                if grid.is_none()
                    && model.effects.is_empty()
                    && moved_off_prior(&model, &opts.calibrate)
                {
                    let mut starts = vec![s.start.clone()];
                    for &(q, v) in s.id.shape_starts() {
                        let mut ev = s.start.clone();
                        if let Some(x) = ev.values.get_mut(q) {
                            *x = v;
                        }
                        starts.push(ev);
                    }
                    for ev in starts {
                        let mut st = model.clone();
                        for (p, f) in st.factors.iter_mut() {
                            if opts.calibrate.contains(p) {
                                *f = 1.0;
                            }
                        }
                        st.effects.push(ev);
                        keep_better(&mut fit, &st);
                    }
                }
                let Some((mut e1, mut res, mut specs)) = fit else {
                    continue;
                };
                // A fit that stopped short is continued while the real cost confirms its
                // remaining step (before the shape check below, which then judges where it ends).
                if grid.is_none() {
                    if let Some((e, r)) = continue_fit(&f, &res, &specs, hyp.n_nominal, &cal) {
                        (e1, res) = (e, r);
                    }
                }
                // A shape parameter fitted at an extreme of its range (a damper flattened to
                // nothing beyond its knee): the effect is fitted again in its simplest form, its
                // shape parameters held at their screened values, and tested in that form. An
                // extreme stands for a form stretched to absorb a gap it does not describe; an
                // effect that explains the gap without the stretch is not that (seed-2044 c007:
                // a friction + damper pair's damper at slope 0.05 beyond a 0.38 m/s knee, the
                // truth's 0.5 beyond 0.25 m/s, refused). The main parameter at an extreme is
                // still refused (below). `held_shape`: the free fit's shape values, when the
                // held form replaced it.
                let mut held_shape: ShapeValues = Vec::new();
                if grid.is_none() {
                    if let Some((e, r, sp, free)) =
                        refit_simplest(&hyp, &opts.calibrate, &opts.cal, &res.theta, s, &f, &cal)
                    {
                        if e < e0 {
                            (e1, res, specs, held_shape) = (e, r, sp, free);
                        }
                    }
                }
                let fitted = hyp.unpack(&opts.calibrate, &res.theta);
                // The joint fit may have left the basin of the current model's own optimum: the
                // current model at the fit's other parameters (the new effect taken out) explaining
                // more than the current model is a better fit of that model, not evidence for the
                // effect (seed-2037 c016: an accelerometer low-pass "removed" 80 % because its fit
                // carried m_s, k_sus and c_sus from a stuck calibration to the truth's values).
                if moves.len() < MAX_BASIN_MOVES {
                    if let Some((kind, m, r)) = basin_check(&fitter, &fitted, s.id, e_null, e0) {
                        moves.push(BasinMove {
                            step,
                            found_by: s.id.id().into(),
                            kind,
                            sse_before: if kind == BasinKind::Null { e_null } else { e0 },
                            sse_after: sse(&r),
                        });
                        if kind == BasinKind::Null {
                            null_start = m;
                            continue 'selection;
                        }
                        model = m;
                        r0 = r;
                        continue 'step;
                    }
                }
                let new_cols = hyp.columns_of(hyp.ids.len() - 1);
                let j = &res.jacobian;
                let k_new = identified_columns(j, &new_cols) as f64;
                let delta_bic = delta_bic_grouped(&r0, &res.residual, infl, k_new, n_eff);
                let mut row0 = vec![0usize; n_runs + 1];
                for (k, l) in layouts.iter().enumerate() {
                    row0[k + 1] = row0[k] + l.iter().map(|x| x.1).sum::<usize>();
                }
                let np = hyp.n_params();
                let affected = own_channels(s.id);
                // The run that alone carries the effect's global parameters, if one does.
                let run_cols: Vec<usize> = (0..n_runs).flat_map(|k| hyp.run_columns(k)).collect();
                let global_new: Vec<usize> = new_cols
                    .iter()
                    .copied()
                    .filter(|c| !run_cols.contains(c))
                    .collect();
                let split = match &grid {
                    Some(g) => (g.active.len() == 1).then(|| g.active[0]),
                    None => single_active_run(j, &layouts, &global_new),
                };
                // Held-out: one Gauss–Newton step without run k, then replay run k (or the
                // grid's cross-validation).
                let lo = match &grid {
                    Some(g) => g.cv(fastest_run(case), &r0, &affected, &|k, b, a| {
                        fitter.runaway(k, b, a)
                    }),
                    None => loro(
                        &fitter,
                        case,
                        &hyp,
                        &opts.calibrate,
                        &res,
                        &specs,
                        &global_new,
                        &[],
                        &layouts,
                        &r0,
                        &affected,
                        split,
                        None,
                    ),
                };
                if let Some(g) = &grid {
                    scored_runs.insert(s.id, g.active.clone());
                }
                let (heldout_shrink, affected_now) = lo.shrink_affected(&fitter.noise_w);
                let heldout_all = lo.shrink_all();
                // Parametric bootstrap of the linearised LR statistic under AR(4) noise.
                let old_cols: Vec<usize> = (0..np).filter(|q| !new_cols.contains(q)).collect();
                let p_value = match Projector::new(j, &new_cols, &old_cols) {
                    None => 1.0,
                    Some(pr) => {
                        let r_now: Vec<f64> =
                            r0.iter().flat_map(|(v, _)| v.iter().copied()).collect();
                        let t_obs = pr.stat(&r_now);
                        // The noise model comes from the residuals of the augmented fit: fitted to
                        // the current residuals, an AR model would take the effect's own signal
                        // for noise and the test would lose its power exactly on strong effects.
                        let mut models = Vec::new();
                        for k in 0..n_runs {
                            let v = &res.residual[row0[k]..row0[k + 1]];
                            let mut i = 0;
                            for (_, n) in &layouts[k] {
                                models.push((ar_fit(&v[i..i + n], 4), *n));
                                i += n;
                            }
                        }
                        let mut g = Gaussian::new(h.seed ^ (step as u64) << 8 ^ s.id as u64);
                        let mut exceed = 0usize;
                        for _ in 0..h.bootstrap {
                            let mut rs = Vec::with_capacity(r_now.len());
                            for ((a, sd), n) in &models {
                                rs.extend(ar_sim(a, *sd, *n, &mut g));
                            }
                            if pr.stat(&rs) >= t_obs {
                                exceed += 1;
                            }
                        }
                        (1 + exceed) as f64 / (h.bootstrap + 1) as f64
                    }
                };
                // Confounding: correlation of the new parameters with the nominal ones.
                let mut confounded = Vec::new();
                for (a, row) in res.correlation.iter().enumerate() {
                    if !new_cols.contains(&a) {
                        continue;
                    }
                    for (b, rho) in row.iter().enumerate() {
                        if b < opts.calibrate.len() && rho.abs() > 0.8 {
                            confounded.push(format!(
                                "{} ~ {} (ρ = {:.2})",
                                param_name(&hyp, a),
                                opts.calibrate[b].key(),
                                rho
                            ));
                        }
                    }
                }
                let ev = fitted
                    .effects
                    .iter()
                    .find(|e| e.id == s.id)
                    .cloned()
                    .expect("fitted effect");
                let mut params = BTreeMap::new();
                for (q, p) in EffectValue::global_specs(s.id).iter().enumerate() {
                    params.insert(p.name.to_string(), ev.values[q]);
                }
                for (k, v) in ev.per_run.iter().enumerate() {
                    for (q, p) in EffectValue::run_specs(s.id).iter().enumerate() {
                        params.insert(format!("{}.{}", p.name, case.runs[k].id), v[q]);
                    }
                }
                let mut evidence = BTreeMap::new();
                evidence.insert("delta_bic".into(), delta_bic);
                evidence.insert("p_value".into(), p_value);
                evidence.insert("screen_score".into(), s.score);
                evidence.insert("train_shrink".into(), 1.0 - e1 / e0.max(1e-300));
                evidence.insert("heldout_shrink_all_channels".into(), heldout_all);
                evidence.insert("heldout_shrink_signature".into(), lo.shrink_own());
                for c in 0..7 {
                    if lo.chan_n[c] > 0 && lo.chan[c][0] > 0.0 {
                        let [before, after, change] = lo.chan[c];
                        evidence.insert(
                            format!("heldout_shrink.{}", OUTPUTS[c]),
                            1.0 - after / before,
                        );
                        evidence.insert(
                            format!("heldout_change_share.{}", OUTPUTS[c]),
                            change / before,
                        );
                    }
                }
                // The same channels as `heldout_shrink`: the visible ones, else the signature's.
                let noise_chs = if affected_now.is_empty() {
                    &affected
                } else {
                    &affected_now
                };
                if let Some(an) = lo.above_noise(noise_chs, &fitter.noise_w) {
                    evidence.insert("heldout_noise_ratio_before".into(), an.ratio_before);
                    evidence.insert("heldout_noise_ratio_after".into(), an.ratio_after);
                    if let Some(x) = an.shrink() {
                        evidence.insert("heldout_shrink_above_noise".into(), x);
                    }
                }
                evidence.insert("extrapolation_shrink".into(), lo.extrap);
                evidence.insert("folds_improved".into(), lo.folds_improved as f64);
                evidence.insert("folds_improved_own".into(), lo.folds_improved_own as f64);
                evidence.insert("heldout_shrink_robust".into(), lo.robust_own());
                evidence.insert("heldout_shrink_all_channels_robust".into(), lo.robust_all());
                evidence.insert(
                    "folds_improved_own_robust".into(),
                    lo.folds_robust[0] as f64,
                );
                evidence.insert("folds_improved_robust".into(), lo.folds_robust[1] as f64);
                evidence.insert("folds".into(), lo.folds as f64);
                evidence.insert("folds_active".into(), lo.folds_active as f64);
                evidence.insert("fold_shortfall_share".into(), lo.shortfall);
                evidence.insert("heldout_runaway_samples".into(), lo.runaway_samples as f64);
                if let Some(k) = split {
                    evidence.insert("heldout_blocks_of_run".into(), k as f64);
                }
                evidence.insert("n_eff".into(), n_eff);
                for (name, v) in &held_shape {
                    evidence.insert(format!("free_fit.{name}"), *v);
                }
                if s.id == EffectId::BrakeLag {
                    let delay = ev.get("dead_time_s", 0) + ev.get("tau_s", 0);
                    evidence.insert("delay_over_sample".into(), delay / dt_sample);
                }
                let entry = EffectEntry {
                    id: s.id.id().into(),
                    params,
                    heldout_shrink,
                    affected_channels: affected_now
                        .iter()
                        .map(|&c| OUTPUTS[c].to_string())
                        .collect(),
                    evidence,
                    accepted: Some(false),
                    step: Some(step),
                    confounded_with: confounded,
                    discriminate: None,
                };
                let r_fit: Vec<(Vec<f64>, Layout)> = {
                    let mut v = Vec::new();
                    for k in 0..n_runs {
                        v.push((
                            res.residual[row0[k]..row0[k + 1]].to_vec(),
                            layouts[k].clone(),
                        ));
                    }
                    v
                };
                tested.push((entry, fitted, r_fit, e1));
            }
            // Holm over the effects screened at this step.
            let mut order: Vec<usize> = (0..tested.len()).collect();
            order.sort_by(|a, b| {
                tested[*a].0.evidence["p_value"].total_cmp(&tested[*b].0.evidence["p_value"])
            });
            let m = m_tests.saturating_sub(model.effects.len()).max(1);
            // Holm step-down adjusted p-values: max over the ranks so far of (m − rank)·p.
            let mut holm_ok = vec![false; tested.len()];
            let mut running = 0.0f64;
            for (rank, &i) in order.iter().enumerate() {
                let p = tested[i].0.evidence["p_value"];
                running = running.max((p * m.saturating_sub(rank).max(1) as f64).min(1.0));
                tested[i].0.evidence.insert("p_holm".into(), running);
                holm_ok[i] = running <= h.alpha;
            }
            let mut pass: Vec<usize> = Vec::new();
            for i in 0..tested.len() {
                let e = &tested[i].0;
                if !(holm_ok[i] && e.evidence["delta_bic"] >= h.min_delta_bic && resolvable(e)) {
                    continue;
                }
                let extreme = at_extreme(e);
                if !extreme.is_empty() {
                    let e = &mut tested[i].0;
                    e.evidence.insert("at_extreme".into(), extreme.len() as f64);
                    e.confounded_with.push(format!(
                        "not named: fitted at the extreme of its physical range ({}), a form \
                         stretched to absorb a gap it does not describe",
                        extreme.join(", ")
                    ));
                    continue;
                }
                // The channels the effect visibly changes (by at least their noise) must not
                // get worse held out: seed-2067 c002, a null, was given a damper of ratio
                // 1.004 that removed 27 % of its signature channels' robust held-out error and
                // added 28 % to ω and ax_body, where it acted. Among the 171 effects accepted
                // on the blind seeds 2051–2067 no other has a shrink there below 0.047.
                if worsens_its_channels(e, h) {
                    let e = &mut tested[i].0;
                    e.confounded_with.push(format!(
                        "not named: it makes the channels it changes worse held out ({}: \
                         shrink {:.3})",
                        e.affected_channels.join(", "),
                        e.heldout_shrink
                    ));
                    continue;
                }
                if heldout_ok(e, h, n_runs) {
                    pass.push(i);
                } else if heldout_consistent(e, h) {
                    // The consistent path: the model with the effect must leave no
                    // significant cell in the gap map (a replay that fails leaves it unproven).
                    // A replay that still runs away from the measured wheel counts as a cell.
                    let left = super::gap_with(case, opts, &tested[i].1, floors, &bands)
                        .ok()
                        .map(|(runs, g)| {
                            let runaway = super::runaway_share(runs.iter().map(|a| &a.summary))
                                > super::RUNAWAY_GAP_SHARE;
                            g.gap_map.iter().filter(|c| c.significant).count() + runaway as usize
                        });
                    let e = &mut tested[i].0;
                    e.evidence.insert("consistent_path".into(), 1.0);
                    if let Some(n) = left {
                        e.evidence.insert("gap_cells_left".into(), n as f64);
                    }
                    if left == Some(0) {
                        pass.push(i);
                    }
                }
            }
            pass.sort_by(|a, b| {
                tested[*b].0.evidence["heldout_shrink_all_channels_robust"]
                    .total_cmp(&tested[*a].0.evidence["heldout_shrink_all_channels_robust"])
            });
            // 4. Nominal challengers: an effect is not named where recalibrating one more nominal
            // parameter (a mass, an inertia, a stiffness the calibration keeps at its nominal
            // value) explains its held-out gap as well. The passing effects in order; the first
            // that no challenger matches is the one accepted.
            let mut survivor = None;
            if forced.is_none() {
                for &i in &pass {
                    let e = &tested[i].0;
                    let id = EffectId::parse(&e.id).expect("id");
                    let claim = (
                        e.evidence["heldout_shrink_robust"],
                        e.evidence["heldout_shrink_all_channels_robust"],
                    );
                    let split = e.evidence.get("heldout_blocks_of_run").map(|k| *k as usize);
                    let scored = scored_runs.get(&id).map(|v| v.as_slice());
                    let ch = challenge(
                        &fitter, case, opts, h, &model, &r0, id, claim, split, scored, &held,
                    );
                    let e = &mut tested[i].0;
                    let matched = ch.as_ref().is_some_and(|c| c.matches(claim, h.heldout_tol));
                    if let Some(c) = &ch {
                        e.evidence
                            .insert("challenger_shrink_robust".into(), c.lo.robust_own());
                        e.evidence.insert(
                            "challenger_shrink_all_channels_robust".into(),
                            c.lo.robust_all(),
                        );
                        let verdict = if matched {
                            "explains as much: not named"
                        } else {
                            "explains less"
                        };
                        e.confounded_with.push(format!(
                            "nominal {} ×{:.3} {verdict} (held-out {:.2} own / {:.2} all, \
                         against {:.2} / {:.2})",
                            c.param.key(),
                            c.factor,
                            c.lo.robust_own(),
                            c.lo.robust_all(),
                            claim.0,
                            claim.1
                        ));
                    }
                    if !matched {
                        survivor = Some(i);
                        break;
                    }
                }
            }
            let best = if forced.is_some() {
                (!tested.is_empty()).then_some(0)
            } else {
                survivor
            };
            // Confusable alternatives: another tested effect within 30 % of the best's held-out
            // improvement.
            if let Some(b) = best {
                let hb = tested[b].0.evidence["heldout_shrink_all_channels_robust"];
                let id_b = EffectId::parse(&tested[b].0.id).expect("id");
                let mut alts = Vec::new();
                for (i, t) in tested.iter().enumerate() {
                    if i != b && t.0.evidence["heldout_shrink_all_channels_robust"] > 0.7 * hb {
                        alts.push(t.0.id.clone());
                    }
                }
                let entry = &mut tested[b].0;
                if !alts.is_empty() {
                    entry.confounded_with.extend(
                        alts.iter()
                            .map(|a| format!("effect {a} explains nearly as much")),
                    );
                }
                if !alts.is_empty() || !entry.confounded_with.is_empty() {
                    entry.discriminate = Some(id_b.signature().discriminate.to_string());
                }
                entry.accepted = Some(true);
            }
            let mut accepted_now = None;
            for (i, (entry, fitted, r_fit, _)) in tested.into_iter().enumerate() {
                if Some(i) == best {
                    accepted_now = Some((fitted, r_fit));
                    out.accepted.push(entry.clone());
                }
                out.candidates.push(entry);
            }
            match accepted_now {
                Some((fitted, r_fit)) => {
                    // An effect accepted in its simplest form keeps it in the later steps.
                    if let Some(e) = out.accepted.last() {
                        let j = fitted.effects.len() - 1;
                        let gs = EffectValue::global_specs(fitted.effects[j].id);
                        for (q, p) in gs.iter().enumerate() {
                            if e.evidence.contains_key(&format!("free_fit.{}", p.name)) {
                                held.push((j, q));
                            }
                        }
                    }
                    model = fitted;
                    r0 = r_fit;
                    out.model = Some(model.clone());
                }
                None => break,
            }
            step += 1;
        }
        out.basin_moves = moves;
        return Ok(out);
    }
}

/// At most this many moves of the current model to a better point of its own found by a joint
/// fit (each restarts the selection or the step; bounded for the run time).
const MAX_BASIN_MOVES: usize = 2;

/// A move must lower the residual energy by at least this fraction (smaller gains are within
/// the acceptance's own tolerance and not worth a restart).
const BASIN_MOVE_MIN: f64 = 0.02;

/// The null (the fit's nominal parameters, no effects) and, after the first step, the current
/// model (the fit without its new effect `id`) at the joint fit `fitted`: the first whose
/// residual energy is below its model's (`e_null`, `e0`) by [`BASIN_MOVE_MIN`], with its
/// residuals.
fn basin_check(
    fitter: &Fitter<'_>,
    fitted: &Model,
    id: EffectId,
    e_null: f64,
    e0: f64,
) -> Option<(BasinKind, Model, Vec<RunResid>)> {
    let null = Model {
        factors: fitted.factors.clone(),
        effects: vec![],
    };
    let current = Model {
        factors: fitted.factors.clone(),
        effects: fitted
            .effects
            .iter()
            .filter(|e| e.id != id)
            .cloned()
            .collect(),
    };
    let mut tries = vec![(BasinKind::Null, null, e_null)];
    if !current.effects.is_empty() {
        tries.push((BasinKind::Current, current, e0));
    }
    for (kind, m, e_ref) in tries {
        if let Ok(r) = fitter.resid(&m) {
            if sse(&r) < (1.0 - BASIN_MOVE_MIN) * e_ref {
                return Some((kind, m, r));
            }
        }
    }
    None
}

/// Nominal parameters that the calibration keeps at their nominal values and that may stand
/// in for an effect: the rotor and stator masses, the rotor inertia, the bearing stiffness,
/// the tyre's sidewall and tangential stiffnesses.
pub(crate) const CHALLENGERS: [CalParam; 6] = [
    CalParam::MMr,
    CalParam::MMs,
    CalParam::IMr,
    CalParam::KBear,
    CalParam::KTrd,
    CalParam::KTrt,
];

/// The best nominal challenger of an effect: the parameter, its fitted factor and its
/// leave-one-run-out sums on the effect's channels.
struct Challenger {
    param: CalParam,
    factor: f64,
    lo: Loro,
}

impl Challenger {
    /// Whether it explains as much as the effect's held-out claim (own, all channels; Huber),
    /// on both sets within `tol`.
    fn matches(&self, claim: (f64, f64), tol: f64) -> bool {
        self.margin(claim) >= -tol
    }

    fn margin(&self, claim: (f64, f64)) -> f64 {
        (self.lo.robust_own() - claim.0).min(self.lo.robust_all() - claim.1)
    }
}

/// Fits each of [`CHALLENGERS`] not already calibrated, one at a time, on top of the current
/// `model` (without the effect `id`), and tests it leave-one-run-out on `id`'s signature
/// channels exactly as the effect was tested. Returns the one closest to (or beyond) the
/// effect's held-out `claim`.
#[allow(clippy::too_many_arguments)]
fn challenge(
    fitter: &Fitter<'_>,
    case: &Case,
    opts: &DiagnoseOptions,
    h: &HypOptions,
    model: &Model,
    r0: &[RunResid],
    id: EffectId,
    claim: (f64, f64),
    split: Option<usize>,
    scored: Option<&[usize]>,
    held: &[(usize, usize)],
) -> Option<Challenger> {
    let n_runs = case.runs.len();
    let affected = own_channels(id);
    let layouts: Vec<Layout> = r0.iter().map(|(_, l)| l.clone()).collect();
    // Half the budget of an effect's fit: the fit starts at the current model's optimum and
    // adds a single unknown.
    let cal = CalOptions {
        max_iters: (h.fit_iters / 2).max(3),
        polish_evals: 0,
        ..opts.cal
    };
    let mut best: Option<Challenger> = None;
    for p in CHALLENGERS {
        if opts.calibrate.contains(&p) {
            continue;
        }
        let mut nominal = opts.calibrate.clone();
        nominal.push(p);
        let hyp = Hyp {
            ids: model.effects.iter().map(|e| e.id).collect(),
            n_nominal: nominal.len(),
            n_runs,
            held: held.to_vec(),
        };
        let specs = hyp.specs(&nominal, model, &opts.cal);
        let f = |theta: &[f64]| -> Result<Vec<f64>> {
            let m = hyp.unpack(&nominal, theta);
            Ok(fitter.resid(&m)?.into_iter().flat_map(|(v, _)| v).collect())
        };
        let Ok(res) = calibrate_spec(&f, &specs, &cal) else {
            continue;
        };
        let col = nominal.len() - 1;
        let lo = loro(
            fitter,
            case,
            &hyp,
            &nominal,
            &res,
            &specs,
            &[col],
            &[col],
            &layouts,
            r0,
            &affected,
            split,
            scored,
        );
        let c = Challenger {
            param: p,
            factor: res.theta[col].exp(),
            lo,
        };
        if none_or(best.as_ref(), |b| c.margin(claim) > b.margin(claim)) {
            best = Some(c);
        }
    }
    best
}

/// The leave-one-run-out held-out sums of a fit (one Newton step without each run, then a
/// replay of that run), squared and Huber, on the `affected` channels and on all.
#[derive(Debug, Clone, Copy, Default)]
struct Loro {
    /// Squared error of the folds on the affected channels: [before, after].
    own: [f64; 2],
    /// The same on all channels.
    all: [f64; 2],
    /// Huber loss: [own before, own after, all before, all after].
    robust: [f64; 4],
    /// Active folds improved in the Huber loss: [own, all].
    folds_robust: [usize; 2],
    /// Active folds improved in squared error on all channels.
    folds_improved: usize,
    /// Active folds improved in squared error on the affected channels.
    folds_improved_own: usize,
    /// All-channel shrink of the fastest run (the extrapolation run).
    extrap: f64,
    /// Folds in which the held-out residual changed at all (an effect inert in a run, a
    /// UEMF on a motor-off run, leaves that fold as it was). Only these count as improved
    /// or not: the acceptance asks for a majority of them, or all of them, improved.
    folds_active: usize,
    /// Folds in all.
    folds: usize,
    /// Share of the joint fit's own remaining Newton step the folds took (1: the whole step,
    /// the real cost confirmed it; 0: none, the joint fit is the optimum the folds start
    /// from). See [`shortfall`].
    shortfall: f64,
    /// Per output channel, over the folds: Σ before², Σ after², Σ (after − before)².
    chan: [[f64; 3]; 7],
    /// Per output channel: samples summed in `chan`.
    chan_n: [usize; 7],
    /// Per output channel: held-out samples actually scored (those of `chan_n` outside the
    /// zeroed rows of a fold of blocks), the count the noise floor's energy scales with.
    chan_scored: [usize; 7],
    /// Held-out samples left out of the scores as runaways of the replayed wheel, in before or
    /// after ([`runaway_mask`]).
    runaway_samples: usize,
}

/// The held-out squared error against the noise floor on a set of channels: no model can
/// remove the measurement noise, so the error a model can still explain is the part above it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AboveNoise {
    /// Held-out squared error before the effect / the noise floor's energy on the same samples.
    ratio_before: f64,
    /// The same after the effect (1 = the held-out error is at the noise floor).
    ratio_after: f64,
}

/// Smallest [`AboveNoise::ratio_before`] for which the shrink above the noise is reported: below
/// it the error above the floor is under half the noise's energy, comparable with the error of
/// the floor itself (a declared rms off by 20 % moves the floor's energy by 40 %), and a ratio
/// of two small differences says nothing.
const MIN_RATIO_FOR_SHRINK_ABOVE_NOISE: f64 = 1.5;

impl AboveNoise {
    /// Share of the held-out error above the noise floor that the effect removes,
    /// (before − after)/(before − noise); None when the error before is below
    /// [`MIN_RATIO_FOR_SHRINK_ABOVE_NOISE`] times the floor's energy. Above 1 when the error after falls
    /// below the declared floor (a floor set too high, or a sensor filtering its noise).
    fn shrink(&self) -> Option<f64> {
        (self.ratio_before >= MIN_RATIO_FOR_SHRINK_ABOVE_NOISE)
            .then(|| (self.ratio_before - self.ratio_after) / (self.ratio_before - 1.0))
    }
}

impl Loro {
    /// Adds one held-out fold, its residual `before` and `after` the effect (rows outside the
    /// fold zeroed), on the `affected` channels and on all. Returns the fold's all-channel
    /// squared errors (before, after).
    ///
    /// An inactive fold (`active` false: the effect's parameters have next to no sensitivity
    /// in it) adds its residuals to the sums but is not counted as improved or not: its
    /// change is numerical. Counted, it could stand in for an active fold the effect makes
    /// worse in "every active fold improved" ([`heldout_consistent`]): four brake lags accepted
    /// on the blind seeds 2068–2069 reported more folds improved than active (seed-2069 c009:
    /// `folds_improved_robust` 4 of `folds_active` 2).
    fn add_fold(
        &mut self,
        before: &RunResid,
        after: &RunResid,
        affected: &[usize],
        active: bool,
    ) -> (f64, f64) {
        let (b1, a1) = (std::slice::from_ref(before), std::slice::from_ref(after));
        let (b_own, a_own) = (sse_channels(b1, affected), sse_channels(a1, affected));
        let (b_all, a_all) = (
            super::signal::energy(&before.0),
            super::signal::energy(&after.0),
        );
        self.own[0] += b_own;
        self.own[1] += a_own;
        self.all[0] += b_all;
        self.all[1] += a_all;
        let rb = [
            huber_channels(b1, affected),
            huber_channels(a1, affected),
            huber_channels(b1, &ALL_CHANNELS),
            huber_channels(a1, &ALL_CHANNELS),
        ];
        for q in 0..4 {
            self.robust[q] += rb[q];
        }
        if active {
            self.folds_active += 1;
            self.folds_robust[0] += usize::from(rb[1] < rb[0]);
            self.folds_robust[1] += usize::from(rb[3] < rb[2]);
            self.folds_improved += usize::from(a_all < b_all);
            self.folds_improved_own += usize::from(a_own < b_own);
        }
        self.folds += 1;
        let mut i = 0;
        for (c, n) in &before.1 {
            let (vb, va) = (&before.0[i..i + n], &after.0[i..i + n]);
            let s = &mut self.chan[*c];
            let mut scored = 0usize;
            for (b, a) in vb.iter().zip(va) {
                s[0] += b * b;
                s[1] += a * a;
                s[2] += (a - b) * (a - b);
                // A fold of blocks zeroes the other fold's rows in both; a replayed residual
                // is never exactly 0.
                scored += usize::from(*b != 0.0 || *a != 0.0);
            }
            self.chan_n[*c] += n;
            self.chan_scored[*c] += scored;
            i += n;
        }
        (b_all, a_all)
    }

    /// [`Loro::add_fold`] with the samples of `mask` (a [`runaway_mask`]) left out of both.
    fn add_fold_masked(
        &mut self,
        before: &RunResid,
        after: &RunResid,
        affected: &[usize],
        mask: Option<Vec<bool>>,
        active: bool,
    ) -> (f64, f64) {
        match mask {
            Some(m) => {
                self.runaway_samples += m.iter().filter(|x| **x).count();
                let (b, a) = (without_samples(before, &m), without_samples(after, &m));
                self.add_fold(&b, &a, affected, active)
            }
            None => self.add_fold(before, after, affected, active),
        }
    }

    /// The channels the fit visibly changes on the held-out folds: those where the change of
    /// the prediction, rms over the folds' samples, reaches the channel's noise floor
    /// (`noise_w`, whitened). These are the channels the effect affects in this case, found
    /// from the data rather than from its a-priori signature: a strut friction that the
    /// open-loop wheel carries into ω shows there, a UEMF perhaps on az_axle only.
    fn visible_channels(&self, noise_w: &[f64; 7]) -> Vec<usize> {
        (0..7)
            .filter(|&c| {
                self.chan_n[c] > 0
                    && noise_w[c] > 0.0
                    && (self.chan[c][2] / self.chan_n[c] as f64).sqrt() >= noise_w[c]
            })
            .collect()
    }

    /// Squared-error shrink on the channels `chs`.
    fn shrink_on(&self, chs: &[usize]) -> f64 {
        let (b, a) = chs.iter().fold((0.0, 0.0), |(b, a), &c| {
            (b + self.chan[c][0], a + self.chan[c][1])
        });
        1.0 - a / b.max(1e-300)
    }

    /// The reported held-out shrink and the channels it is measured on: the
    /// [visible](Loro::visible_channels) channels, or the signature's when the fit changes
    /// none of them by the noise (an effect too weak to show, whose shrink is then near 0).
    fn shrink_affected(&self, noise_w: &[f64; 7]) -> (f64, Vec<usize>) {
        let vis = self.visible_channels(noise_w);
        if vis.is_empty() {
            (self.shrink_own(), Vec::new())
        } else {
            (self.shrink_on(&vis), vis)
        }
    }

    /// The held-out error against the noise floor (`noise_w`, whitened) on the channels
    /// `chs`; None when no channel there has a known floor.
    fn above_noise(&self, chs: &[usize], noise_w: &[f64; 7]) -> Option<AboveNoise> {
        let (mut b, mut a, mut n) = (0.0, 0.0, 0.0);
        for &c in chs {
            b += self.chan[c][0];
            a += self.chan[c][1];
            n += self.chan_scored[c] as f64 * noise_w[c] * noise_w[c];
        }
        (n > 0.0 && n.is_finite()).then(|| AboveNoise {
            ratio_before: b / n,
            ratio_after: a / n,
        })
    }

    fn shrink_own(&self) -> f64 {
        1.0 - self.own[1] / self.own[0].max(1e-300)
    }
    fn shrink_all(&self) -> f64 {
        1.0 - self.all[1] / self.all[0].max(1e-300)
    }
    fn robust_own(&self) -> f64 {
        1.0 - self.robust[1] / self.robust[0].max(1e-300)
    }
    fn robust_all(&self) -> f64 {
        1.0 - self.robust[3] / self.robust[2].max(1e-300)
    }
}

/// The runaway mask of a held-out fold of run k, given its residuals (before, after).
type RunawayFn<'a> = dyn Fn(usize, &RunResid, &RunResid) -> Option<Vec<bool>> + 'a;

/// The held-out samples of run `run` (whitened ω residual `sigma_w` per unit, rows in the
/// run's sample order) where the replayed wheel of `before` or `after` runs away from the
/// measured one: the episodes of [`super::replay::runaway_episodes`] (slip departure above
/// [`super::replay::RUNAWAY_SLIP`], widened by half of it and a guard band; the tyre force,
/// and with it ax_body, leaves with the wheel). None when no sample runs away, when a residual
/// has no ω channel, or when the episodes would take more than
/// [`super::replay::RUNAWAY_MAX_SHARE`] of the run.
fn runaway_mask(
    run: &super::reader::RunData,
    r_t: f64,
    sigma_w: f64,
    before: &RunResid,
    after: &RunResid,
) -> Option<Vec<bool>> {
    let v = run.col("v_vehicle")?;
    fn omega(r: &RunResid) -> Option<&[f64]> {
        let mut i = 0;
        for (c, n) in &r.1 {
            if *c == 1 {
                return Some(&r.0[i..i + n]);
            }
            i += n;
        }
        None
    }
    let (wb, wa) = (omega(before)?, omega(after)?);
    if wb.len() != v.len() || wa.len() != v.len() || sigma_w.is_nan() || sigma_w <= 0.0 {
        return None;
    }
    let dep: Vec<f64> = (0..v.len())
        .map(|i| {
            let dw = wb[i].abs().max(wa[i].abs()) * sigma_w;
            r_t * dw / v[i].abs().max(crate::tire::SLIP_SPEED_FLOOR)
        })
        .collect();
    super::replay::runaway_episodes(run.t(), &dep)
}

/// `r` with the samples of `mask` zeroed on every channel (the convention of a fold of
/// blocks: a zero row is not scored).
fn without_samples(r: &RunResid, mask: &[bool]) -> RunResid {
    let mut out = r.clone();
    let mut i = 0;
    for (_, n) in &r.1 {
        if *n == mask.len() {
            for (x, m) in out.0[i..i + n].iter_mut().zip(mask) {
                if *m {
                    *x = 0.0;
                }
            }
        }
        i += n;
    }
    out
}

/// The run with the highest initial speed (the extrapolation run of the held-out tests).
fn fastest_run(case: &Case) -> Option<usize> {
    case.runs
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.v0_mps.total_cmp(&b.1.v0_mps))
        .map(|x| x.0)
}

/// Length of the time blocks into which a run is split when it is the only run an effect
/// acts on (s): half a replay window, so that each block's neighbours carry the other fold.
pub const SPLIT_BLOCK_S: f64 = 0.1;

/// The run that alone carries the sensitivity of the columns `cols` of the Jacobian `j`
/// (rows laid out by `layouts`): more than 99.9 % of Σ J² over those columns. None when
/// two or more runs share it, or when `cols` is empty.
fn single_active_run(j: &DMatrix<f64>, layouts: &[Layout], cols: &[usize]) -> Option<usize> {
    if cols.is_empty() || layouts.len() < 2 {
        return None;
    }
    let mut e = vec![0.0; layouts.len()];
    let mut row = 0usize;
    for (k, l) in layouts.iter().enumerate() {
        let n: usize = l.iter().map(|x| x.1).sum();
        for i in row..row + n {
            for &c in cols {
                e[k] += j[(i, c)] * j[(i, c)];
            }
        }
        row += n;
    }
    let total: f64 = e.iter().sum();
    if total <= 0.0 {
        return None;
    }
    e.iter().position(|x| *x > 0.999 * total)
}

/// Block parity of each row of run `k` (its channels' samples in order): which of the two
/// interleaved folds of [`SPLIT_BLOCK_S`] blocks the sample belongs to.
fn block_parity(t: &[f64], layout: &Layout) -> Vec<u8> {
    let t0 = t.first().copied().unwrap_or(0.0);
    let mut out = Vec::new();
    for (_, n) in layout {
        out.extend(
            t.iter()
                .take(*n)
                .map(|x| (((x - t0) / SPLIT_BLOCK_S).floor() as i64).rem_euclid(2) as u8),
        );
    }
    out
}

/// `r` with the rows outside fold `keep` set to zero (the sums then run over the fold only).
fn masked(r: &RunResid, parity: &[u8], keep: u8) -> RunResid {
    let v =
        r.0.iter()
            .zip(parity)
            .map(|(x, p)| if *p == keep { *x } else { 0.0 })
            .collect();
    (v, r.1.clone())
}

/// Leave-one-run-out test of the fit `res` (unknowns `specs`) of hypothesis `hyp` over the
/// nominal parameters `nominal` against the current residuals `r0`. The nominal parameters
/// stay at their fit in every fold, except the columns `free_nominal` (a nominal parameter
/// under test as a challenger, re-estimated like an effect's). The run `split`, when given,
/// is left out in two folds of interleaved [`SPLIT_BLOCK_S`] blocks instead of whole: the
/// run that alone carries an effect (the only motor-on run of a UEMF) says nothing about it
/// when left out whole. With `scored`, only those runs are folds (a challenger scored where
/// the effect it challenges was).
#[allow(clippy::too_many_arguments)]
fn loro(
    fitter: &Fitter<'_>,
    case: &Case,
    hyp: &Hyp,
    nominal: &[CalParam],
    res: &super::calibrate::CalResult,
    specs: &[CalSpec],
    probe_cols: &[usize],
    free_nominal: &[usize],
    layouts: &[Layout],
    r0: &[RunResid],
    affected: &[usize],
    split: Option<usize>,
    scored: Option<&[usize]>,
) -> Loro {
    let n_runs = hyp.n_runs;
    let j = &res.jacobian;
    let mut row0 = vec![0usize; n_runs + 1];
    for (k, l) in layouts.iter().enumerate() {
        row0[k + 1] = row0[k] + l.iter().map(|x| x.1).sum::<usize>();
    }
    let np = hyp.n_params();
    let prior_h: Vec<f64> = specs
        .iter()
        .map(|s| 1.0 / (s.prior_sigma * s.prior_sigma))
        .collect();
    let mut lo = Loro {
        extrap: f64::NAN,
        ..Loro::default()
    };
    let extrap_run = fastest_run(case);
    let jtj = j.transpose() * j;
    let mut g_full = penalised_gradient(res, specs);
    let frozen: Vec<usize> = (0..hyp.n_nominal)
        .filter(|q| !free_nominal.contains(q))
        .chain(active_bounds(specs, &res.theta))
        .collect();
    let data_sse = |th: &[f64]| fitter.resid(&hyp.unpack(nominal, th)).ok().map(|r| sse(&r));
    lo.shortfall = shortfall(
        &data_sse,
        &res.theta,
        &res.residual,
        specs,
        &jtj,
        &g_full,
        &frozen,
    )
    .map_or(0.0, |sf| sf.share);
    g_full *= lo.shortfall;
    let mut folds: Vec<(usize, Option<u8>)> = Vec::new();
    for k in 0..n_runs {
        if scored.is_some_and(|sc| !sc.contains(&k)) {
            continue;
        }
        if Some(k) == split {
            folds.push((k, Some(0)));
            folds.push((k, Some(1)));
        } else {
            folds.push((k, None));
        }
    }
    let mut extrap_sums = [0.0f64; 2];
    for &(k, part) in &folds {
        let mut hm = DMatrix::<f64>::zeros(np, np);
        let mut g = DVector::<f64>::zeros(np);
        let parity = part.map(|_| block_parity(case.runs[k].t(), &layouts[k]));
        let n_k = row0[k + 1] - row0[k];
        // The held-out rows: the whole run, or one fold of its blocks.
        let (rk, jk) = match (&parity, part) {
            (Some(par), Some(keep)) => {
                let rows: Vec<usize> = (0..n_k).filter(|i| par[*i] == keep).collect();
                let rk: Vec<f64> = rows.iter().map(|i| res.residual[row0[k] + i]).collect();
                let jk = DMatrix::from_fn(rows.len(), np, |i, c| j[(row0[k] + rows[i], c)]);
                (rk, jk)
            }
            _ => (
                res.residual[row0[k]..row0[k + 1]].to_vec(),
                j.rows(row0[k], n_k).into_owned(),
            ),
        };
        let rk = &rk[..];
        // H_{−k} = JᵀJ − J_kᵀJ_k + prior and g_{−k} = α·(Jᵀr + prior gradient) − J_kᵀ r_k:
        // a Newton step to the optimum of the fit without run k (exact for a linear model).
        // α is the share of the joint fit's own remaining step that the real cost confirmed
        // ([`shortfall`]); with α = 0 the joint fit is taken as the optimum and the step
        // removes run k's influence only.
        let jktjk = jk.transpose() * &jk;
        hm += &jtj - jktjk;
        for q in 0..np {
            hm[(q, q)] += prior_h[q];
        }
        g += &g_full;
        g -= jk.transpose() * DVector::from_column_slice(rk);
        // The held-out run's own nuisance parameters stay at their fit, and so do the
        // nominal parameters: they are common to both models (the null's baseline is
        // the nominal calibration on all runs too), and re-estimating them without a
        // run that alone pins one of them (e.g. the only run on a surface for the
        // friction scale) extrapolates that run badly for reasons unrelated to the
        // effect.
        // So do the parameters the joint fit left on a bound of their box (the active set, in
        // `frozen`): there the cost's gradient is not zero, and the unconstrained Newton step
        // of a parameter the data barely curve (a dead time at 0 s, its prior centred at
        // 20 ms) would jump it to its prior's centre.
        let mut fixed = hyp.run_columns(k);
        fixed.extend(frozen.iter().copied());
        hold(&mut hm, &mut g, &fixed);
        let Some(inv) = hm.try_inverse() else {
            continue;
        };
        let th = stepped(specs, &res.theta, &(-(inv * g)));
        let m_k = hyp.unpack(nominal, &th);
        let Ok(after) = fitter.run_resid(k, &m_k) else {
            continue;
        };
        let (before, after) = match (&parity, part) {
            (Some(par), Some(keep)) => (masked(&r0[k], par, keep), masked(&after, par, keep)),
            _ => (r0[k].clone(), after),
        };
        // Active: the probed columns have sensitivity in the held-out rows.
        let sens: f64 = probe_cols
            .iter()
            .map(|c| jk.column(*c).norm_squared())
            .sum();
        let sens_all: f64 = probe_cols.iter().map(|c| j.column(*c).norm_squared()).sum();
        let active = probe_cols.is_empty() || sens > 1e-3 * sens_all / folds.len() as f64;
        let mask = fitter.runaway(k, &before, &after);
        let (b_all, a_all) = lo.add_fold_masked(&before, &after, affected, mask, active);
        if Some(k) == extrap_run {
            extrap_sums[0] += b_all;
            extrap_sums[1] += a_all;
            lo.extrap = 1.0 - extrap_sums[1] / extrap_sums[0].max(1e-300);
        }
    }
    lo
}

/// Half-gradient of a fit's penalised cost ½(Σr² + Σ((θ − c)/σ)²) at its end: Jᵀr + (θ − c)/σ².
fn penalised_gradient(res: &CalResult, specs: &[CalSpec]) -> DVector<f64> {
    let mut g = res.jacobian.transpose() * DVector::from_column_slice(&res.residual);
    for (q, sp) in specs.iter().enumerate() {
        g[q] += (res.theta[q] - sp.center) / (sp.prior_sigma * sp.prior_sigma);
    }
    g
}

/// Holds the unknowns `fixed` in a Newton system H·Δ = −g: their rows and columns of `hm`
/// become the identity's and their gradient zero, so that their Δ is 0 and the others' is the
/// step with them held.
fn hold(hm: &mut DMatrix<f64>, g: &mut DVector<f64>, fixed: &[usize]) {
    for &q in fixed {
        hm.row_mut(q).fill(0.0);
        hm.column_mut(q).fill(0.0);
        hm[(q, q)] = 1.0;
        g[q] = 0.0;
    }
}

/// Shares of the joint fit's remaining Newton step tried by [`shortfall`], longest
/// first.
const SHORTFALL_SHARES: [f64; 3] = [1.0, 0.5, 0.25];

/// Predicted decrease of the joint cost, as a fraction of the cost, below which the joint fit
/// counts as at its optimum (no replay is spent on [`shortfall`]).
const SHORTFALL_NEGLIGIBLE: f64 = 1e-9;

/// Smallest ratio of the actual to the predicted decrease of the joint cost for which the
/// quadratic model of the cost counts as adequate along the joint fit's remaining step (the
/// trust-region test of Nocedal & Wright, *Numerical Optimization*, Alg. 4.1, η = 1/4).
const SHORTFALL_RHO_MIN: f64 = 0.25;

/// The confirmed share of a fit's remaining Newton step ([`shortfall`]) and the point
/// it leads to.
#[derive(Debug, Clone, PartialEq)]
struct Shortfall {
    /// α, one of [`SHORTFALL_SHARES`].
    share: f64,
    /// θ + α·Δ, inside the box.
    theta: Vec<f64>,
}

/// How much of its own remaining Newton step a fit's real cost confirms. At the fit `theta`
/// (data residuals `residual`), Δ = −H⁻¹g with H = `jtj` + prior and g = `g_full` (the
/// penalised cost's half-gradient, [`penalised_gradient`]), the parameters in `frozen` held.
/// Returns the largest share α of [`SHORTFALL_SHARES`] for which the penalised cost
/// `data_sse(θ)` + Σ((θ − c)/σ)² at θ + α·Δ (`data_sse`: Σr² replayed on all runs, None when
/// the model fails there) falls by at least [`SHORTFALL_RHO_MIN`] of the quadratic model's
/// prediction α(2 − α)·ΔᵀHΔ, with the point it leads to; None when no share does, or when the
/// fit is at its optimum (Δ = 0).
///
/// Why: the fold step of [`loro`] starts from the joint fit, and its gradient there is the
/// joint fit's own gradient less run k's share. When the fit stopped on a shelf of a rugged
/// cost (the ABS replay's; the polish of `calibrate` exists for it), that gradient is not
/// zero, the Gauss–Newton model of the cost says the optimum lies further on, and every fold
/// takes that step in addition to its own. Seed-2047 c011 (a 71× damper asymmetry): every
/// fold moved the knee from the fit's 0.30 m/s to 0.46–0.57 m/s, one fold made v, ω and ax
/// 3.5–6.2× worse, and the held-out shrink was 0.016 although the vertical channels gained
/// 5×. Only the real cost can say whether the model holds there; one replay of the runs per
/// share tried decides it (the joint fit itself replays them (n + 1) times per iteration).
fn shortfall(
    data_sse: &dyn Fn(&[f64]) -> Option<f64>,
    theta: &[f64],
    residual: &[f64],
    specs: &[CalSpec],
    jtj: &DMatrix<f64>,
    g_full: &DVector<f64>,
    frozen: &[usize],
) -> Option<Shortfall> {
    let mut hm = jtj.clone();
    for (q, sp) in specs.iter().enumerate() {
        hm[(q, q)] += 1.0 / (sp.prior_sigma * sp.prior_sigma);
    }
    let mut g = g_full.clone();
    hold(&mut hm, &mut g, frozen);
    let inv = hm.clone().try_inverse()?;
    let d = -(inv * &g);
    let curvature = d.dot(&(&hm * &d));
    let prior = |th: &[f64]| -> f64 {
        th.iter()
            .zip(specs)
            .map(|(t, s)| ((t - s.center) / s.prior_sigma).powi(2))
            .sum()
    };
    let c0 = super::signal::energy(residual) + prior(theta);
    // A converged fit: the whole step would gain less than the rounding of the cost's sum.
    if !(curvature.is_finite() && curvature > SHORTFALL_NEGLIGIBLE * c0) {
        return None;
    }
    for alpha in SHORTFALL_SHARES {
        let th = stepped(specs, theta, &(&d * alpha));
        let Some(e) = data_sse(&th) else {
            continue;
        };
        let actual = c0 - (e + prior(&th));
        let predicted = alpha * (2.0 - alpha) * curvature;
        if actual >= SHORTFALL_RHO_MIN * predicted {
            return Some(Shortfall {
                share: alpha,
                theta: th,
            });
        }
    }
    None
}

/// Iterations of a fit's continuation ([`continue_fit`]), as a fraction of the fit's own.
const CONTINUATION_ITERS_DIVISOR: u64 = 2;

/// Continues a joint fit `res` (unknowns `specs`, whitened residuals `f`) that stopped short of
/// its optimum: where the real cost confirms a share of the fit's remaining Gauss–Newton step
/// ([`shortfall`]; the parameters on a bound of their box held), or else of the step of all but
/// the first `n_nominal` unknowns (the nominal parameters), the fit is run again from the
/// point that share leads to, with half its iterations. Returns the new fit and its data SSE
/// when it ends lower; None when the fit is converged (no share confirmed) or the new fit fails.
///
/// Why: the trust region ends at its iteration budget or on a shelf of the ABS replay's
/// rugged cost, and then the effect is scored short of its fit: on seed-2047 c011 (a 71×
/// damper asymmetry) half of the fit's remaining step lowered the joint cost by a further
/// 10 %, and the residual left to the next step of the selection carried the unfitted part of
/// the damper (which a wheel-locked eccentricity then took up).
fn continue_fit(
    f: &(dyn Fn(&[f64]) -> Result<Vec<f64>> + Sync),
    res: &CalResult,
    specs: &[CalSpec],
    n_nominal: usize,
    cal: &CalOptions,
) -> Option<(f64, CalResult)> {
    let j = &res.jacobian;
    let jtj = j.transpose() * j;
    let g = penalised_gradient(res, specs);
    let data_sse = |th: &[f64]| f(th).ok().map(|r| super::signal::energy(&r));
    // The whole fit's remaining step first; then that of the effects' own parameters, the
    // nominal ones held (the fold step's subspace): a nominal parameter correlated with an
    // effect's (a damping with the damper's slope) spoils the quadratic model of the whole.
    let bound = active_bounds(specs, &res.theta);
    let mut effect_only = bound.clone();
    effect_only.extend(0..n_nominal);
    let sf = [bound, effect_only].into_iter().find_map(|frozen| {
        shortfall(
            &data_sse,
            &res.theta,
            &res.residual,
            specs,
            &jtj,
            &g,
            &frozen,
        )
    })?;
    let restart: Vec<CalSpec> = specs
        .iter()
        .zip(&sf.theta)
        .map(|(sp, t)| CalSpec { start: *t, ..*sp })
        .collect();
    let cal = CalOptions {
        max_iters: (cal.max_iters / CONTINUATION_ITERS_DIVISOR).max(1),
        ..*cal
    };
    let r = calibrate_spec(f, &restart, &cal).ok()?;
    let e = super::signal::energy(&r.residual);
    (e < super::signal::energy(&res.residual)).then_some((e, r))
}

/// `theta` + `dtheta`, each bounded parameter kept strictly inside
/// [`ACTIVE_BOUND_FRACTION`] of its box's half-width.
fn stepped(specs: &[CalSpec], theta: &[f64], dtheta: &DVector<f64>) -> Vec<f64> {
    specs
        .iter()
        .zip(theta)
        .enumerate()
        .map(|(q, (sp, t))| {
            let x = t + dtheta[q];
            if sp.periodic {
                x
            } else {
                let h = ACTIVE_BOUND_FRACTION * sp.bound;
                x.clamp(sp.center - h, sp.center + h)
            }
        })
        .collect()
}

/// Fraction of its half-width beyond which a parameter counts as on its bound (the fold's
/// Newton step keeps the parameters strictly inside 0.999 of it).
const ACTIVE_BOUND_FRACTION: f64 = 0.999;

/// The parameters of `theta` on a bound of their box (within [`ACTIVE_BOUND_FRACTION`] of its
/// half-width from the centre); an angle has no bound. The leave-one-run-out step holds them:
/// at a constrained optimum the gradient is not zero, and a Newton step of an unconstrained
/// quadratic is not the fit without the run. (Seed-2046 c011: the brake lag's dead time, fitted
/// at 0 s beside a tone ring, was stepped to its prior's centre, 20 ms, in every fold: held-out
/// ax_body 800× worse, and the tone ring, half of the case's truth, refused.)
fn active_bounds(specs: &[CalSpec], theta: &[f64]) -> Vec<usize> {
    specs
        .iter()
        .zip(theta)
        .enumerate()
        .filter(|(_, (sp, th))| {
            !sp.periodic
                && sp.bound > 0.0
                && (*th - sp.center).abs() >= ACTIVE_BOUND_FRACTION * sp.bound
        })
        .map(|(q, _)| q)
        .collect()
}

fn param_name(h: &Hyp, col: usize) -> String {
    let mut k = h.n_nominal;
    for id in &h.ids {
        for p in EffectValue::global_specs(*id) {
            if k == col {
                return format!("{}.{}", id.id(), p.name);
            }
            k += 1;
        }
        for _ in 0..h.n_runs {
            for p in EffectValue::run_specs(*id) {
                if k == col {
                    return format!("{}.{}", id.id(), p.name);
                }
                k += 1;
            }
        }
    }
    format!("param {col}")
}

/// Whether an effect is fitted and tested on a grid ([`PhaseGrid`]) instead of by Gauss–Newton
/// and one Newton step per fold: the UEMF of a rotor near its bearing's stability limit rings
/// the rotor–bearing mode, and its residual is a rugged function of the strength and the
/// stroke phase (one grid step of the phase turns a 38 % reduction of az_axle into a threefold
/// increase of ω: seed-2032 c044), so its local derivatives say nothing about the next grid
/// point.
fn grid_tested(id: EffectId) -> bool {
    id == EffectId::Uemf
}

/// Strength levels of the UEMF grid: the mean negative stiffness as a fraction of k_bear.
const GRID_STIFFNESS_RATIO: [f64; 12] = [
    0.003, 0.0057, 0.011, 0.02, 0.038, 0.07, 0.11, 0.17, 0.26, 0.4, 0.6, 0.9,
];

/// Phases of the grid (per run, rad of the four-stroke cycle).
const GRID_PHASES: usize = 16;

/// Phase subdivision of the refined grid: [`GRID_PHASES`] × this many phases (every third of
/// them a coarse one) at the strengths around the coarse best.
const GRID_PHASE_REFINE: usize = 3;

/// New strengths of the refined grid between the coarse best and each of its neighbours
/// (geometric).
const GRID_STRENGTH_REFINE: usize = 2;

/// The phase `j` of a grid of `n` phases: cell centres of the cycle, (−π, π).
fn grid_phase(j: usize, n: usize) -> f64 {
    -core::f64::consts::PI + (j as f64 + 0.5) * core::f64::consts::TAU / n as f64
}

/// A rugged effect on a grid: strength × per-run phase, replayed on the runs it acts on
/// (strength 0 is the current model). The coarse grid (the first `n_coarse` strengths at every
/// [`GRID_PHASE_REFINE`]-th phase) is refined around the strengths a selection picks from it:
/// new strengths between such a coarse best and its coarse neighbours, every phase at them.
/// A selection (on all rows, or on a fold's training rows) picks its coarse best first and
/// then the best of the coarse grid and the refinement around that best, so a fold never
/// chooses among points placed by another fold's choice.
struct PhaseGrid {
    id: EffectId,
    strengths: Vec<f64>,
    phases: Vec<f64>,
    /// Runs the effect acts on.
    active: Vec<usize>,
    /// `resid[a][s][p]`: run `active[a]` at strength `s` and phase `p` (None: not replayed,
    /// or the replay failed).
    resid: Vec<Vec<Vec<Option<RunResid>>>>,
    /// Block parity of each row of each active run.
    parity: Vec<Vec<u8>>,
    /// Strengths of the coarse grid (the first ones of `strengths`, zero included).
    n_coarse: usize,
    /// Phase stride of the coarse grid: its phases are those with index ≡ stride/2
    /// (mod stride).
    stride: usize,
    /// Refinements: (coarse strength index, its refined strength indexes, itself included).
    fine: Vec<(usize, Vec<usize>)>,
}

impl PhaseGrid {
    /// The grid of `id` on top of `model` (residuals `r0`), or None when no run carries motor
    /// torque.
    fn build(
        fitter: &Fitter<'_>,
        case: &Case,
        model: &Model,
        r0: &[RunResid],
        id: EffectId,
    ) -> Option<Self> {
        let active: Vec<usize> = (0..case.runs.len())
            .filter(|k| {
                case.runs[*k]
                    .col("T_motor")
                    .is_some_and(|t| t.iter().any(|x| x.abs() > 1.0))
            })
            .collect();
        if active.is_empty() {
            return None;
        }
        // RMS motor torque where it is on, N·m.
        let (mut e, mut n) = (0.0, 0usize);
        for k in &active {
            for x in case.runs[*k].col("T_motor").unwrap_or(&[]) {
                if x.abs() > 1.0 {
                    e += x * x;
                    n += 1;
                }
            }
        }
        let t_rms = (e / n.max(1) as f64).sqrt().max(1.0);
        let k_bear = case.config.vehicle.k_bear
            * model
                .factors
                .iter()
                .find(|(p, _)| *p == CalParam::KBear)
                .map_or(1.0, |f| f.1);
        let spec = id.params()[0];
        let mut strengths = vec![0.0];
        strengths.extend(
            GRID_STIFFNESS_RATIO
                .iter()
                .map(|r| (r * k_bear / t_rms).clamp(spec.lo, spec.hi)),
        );
        let np = GRID_PHASES * GRID_PHASE_REFINE;
        let ns = strengths.len();
        let resid: Vec<Vec<Vec<Option<RunResid>>>> = active
            .iter()
            .map(|k| {
                let mut v = vec![vec![Some(r0[*k].clone()); np]];
                v.extend((1..ns).map(|_| vec![None; np]));
                v
            })
            .collect();
        let parity = active
            .iter()
            .map(|k| block_parity(case.runs[*k].t(), &r0[*k].1))
            .collect();
        let mut g = Self {
            id,
            strengths,
            phases: (0..np).map(|j| grid_phase(j, np)).collect(),
            active,
            resid,
            parity,
            n_coarse: ns,
            stride: GRID_PHASE_REFINE,
            fine: Vec::new(),
        };
        let jobs: Vec<(usize, usize, usize)> = (0..g.active.len())
            .flat_map(|a| (1..ns).flat_map(move |s| (0..np).map(move |p| (a, s, p))))
            .filter(|(_, _, p)| g.coarse_phase(*p))
            .collect();
        g.replay(fitter, model, case.runs.len(), jobs)?;
        // Refinement: the strength valley next to the rotor–bearing resonance is narrower than
        // the coarse steps (×1.5–1.9) and the phase optimum sharper than 22.5° (seed-2065
        // c008: between two coarse phases the az_axle residual went from 49 % removed to 24 %
        // added). Around every coarse best a selection can pick: on all rows, and on each
        // fold's training rows.
        let mut centres = vec![g.coarse_best(&(0..g.active.len()).collect::<Vec<_>>(), None)];
        for a in 0..g.active.len() {
            for keep in [0u8, 1] {
                let (runs, rows) = g.training(a, keep);
                centres.push(g.coarse_best(&runs, rows));
            }
        }
        centres.sort_unstable();
        centres.dedup();
        for c in centres.into_iter().filter(|c| *c > 0) {
            g.refine(fitter, model, case.runs.len(), c)?;
        }
        Some(g)
    }

    /// Whether phase index `p` belongs to the coarse grid.
    fn coarse_phase(&self, p: usize) -> bool {
        p % self.stride == self.stride / 2
    }

    /// Adds the refinement around coarse strength `c`: [`GRID_STRENGTH_REFINE`] geometric
    /// steps towards each coarse neighbour (mirrored at the ends of the grid), every phase at
    /// them and at `c`.
    fn refine(
        &mut self,
        fitter: &Fitter<'_>,
        model: &Model,
        n_runs: usize,
        c: usize,
    ) -> Option<()> {
        let nc = self.n_coarse;
        let v = self.strengths[c];
        let up = self.strengths.get(c + 1).filter(|_| c + 1 < nc).copied();
        let down = (c > 1).then(|| self.strengths[c - 1]);
        let (below, above) = match (down, up) {
            (Some(d), Some(u)) => (d, u),
            (None, Some(u)) => (v * v / u, u),
            (Some(d), None) => (d, v * v / d),
            (None, None) => return Some(()),
        };
        let spec = self.id.params()[0];
        let np = self.phases.len();
        let mut set = vec![c];
        for end in [below, above] {
            for q in 1..=GRID_STRENGTH_REFINE {
                let f = q as f64 / (GRID_STRENGTH_REFINE + 1) as f64;
                let x = (v * (end / v).powf(f)).clamp(spec.lo, spec.hi);
                let s = match self
                    .strengths
                    .iter()
                    .position(|y| (x / y - 1.0).abs() < 1e-9)
                {
                    Some(s) => s,
                    None => {
                        self.strengths.push(x);
                        for row in self.resid.iter_mut() {
                            row.push(vec![None; np]);
                        }
                        self.strengths.len() - 1
                    }
                };
                if !set.contains(&s) {
                    set.push(s);
                }
            }
        }
        let jobs: Vec<(usize, usize, usize)> = (0..self.active.len())
            .flat_map(|a| {
                set.iter()
                    .flat_map(move |s| (0..np).map(move |p| (a, *s, p)))
            })
            .filter(|(a, s, p)| {
                self.resid[*a][*s][*p].is_none() && (*s >= nc || !self.coarse_phase(*p))
            })
            .collect();
        self.fine.push((c, set));
        self.replay(fitter, model, n_runs, jobs)
    }

    /// Replays the grid points `jobs` (active run, strength, phase) and stores them (None
    /// where the replay failed, which [`PhaseGrid::sse`] scores as infinite).
    fn replay(
        &mut self,
        fitter: &Fitter<'_>,
        model: &Model,
        n_runs: usize,
        jobs: Vec<(usize, usize, usize)>,
    ) -> Option<()> {
        let out = par_runs(jobs.len(), |i| {
            let (a, s, p) = jobs[i];
            let mut m = model.clone();
            m.effects.push(EffectValue {
                id: self.id,
                values: vec![self.strengths[s]],
                per_run: vec![vec![self.phases[p]]; n_runs],
            });
            Ok(fitter.run_resid(self.active[a], &m).ok())
        })
        .ok()?;
        for ((a, s, p), r) in jobs.into_iter().zip(out) {
            self.resid[a][s][p] = r;
        }
        Some(())
    }

    /// Squared error of grid point (a, s, p) on the rows of block parity `keep` (all: None).
    fn sse(&self, a: usize, s: usize, p: usize, keep: Option<u8>) -> f64 {
        match &self.resid[a][s][p] {
            None => f64::INFINITY,
            Some((v, _)) => v
                .iter()
                .zip(&self.parity[a])
                .filter(|(_, q)| none_or(keep.as_ref(), |k| **q == *k))
                .map(|(x, _)| x * x)
                .sum(),
        }
    }

    /// The points a selection may use: the coarse grid, and with `centre` the refinement
    /// around that coarse strength (its strengths at every phase).
    fn usable(&self, s: usize, p: usize, centre: Option<usize>) -> bool {
        (s < self.n_coarse && self.coarse_phase(p))
            || centre.is_some_and(|c| {
                self.fine
                    .iter()
                    .any(|(fc, set)| *fc == c && set.contains(&s))
            })
    }

    /// The best usable phase of active run `a` at strength `s` on the rows `keep`, and its
    /// error.
    fn best_phase(
        &self,
        a: usize,
        s: usize,
        keep: Option<u8>,
        centre: Option<usize>,
    ) -> (usize, f64) {
        (0..self.phases.len())
            .filter(|p| self.usable(s, *p, centre))
            .map(|p| (p, self.sse(a, s, p, keep)))
            .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b })
    }

    /// The best usable strength on the active runs `runs` (rows `keep` of each), phases free
    /// per run.
    fn best_strength(&self, runs: &[usize], keep: Option<u8>, centre: Option<usize>) -> usize {
        (0..self.strengths.len())
            .filter(|s| *s < self.n_coarse || centre.is_some())
            .map(|s| {
                (
                    s,
                    runs.iter()
                        .map(|a| self.best_phase(*a, s, keep, centre).1)
                        .sum::<f64>(),
                )
            })
            .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b })
            .0
    }

    /// The best coarse strength on `runs` (rows `keep`).
    fn coarse_best(&self, runs: &[usize], keep: Option<u8>) -> usize {
        self.best_strength(runs, keep, None)
    }

    /// A selection on `runs` (rows `keep`): the coarse best, then the best of the coarse grid
    /// and its refinement. Returns (strength, centre).
    fn select(&self, runs: &[usize], keep: Option<u8>) -> (usize, Option<usize>) {
        let c = self.coarse_best(runs, keep);
        let centre = self.fine.iter().any(|(fc, _)| *fc == c).then_some(c);
        (self.best_strength(runs, keep, centre), centre)
    }

    /// The training data of the fold that holds out the blocks of parity `keep` of active run
    /// `a`: the other active runs on all rows (two or more active runs), or run `a`'s other
    /// blocks (one).
    fn training(&self, a: usize, keep: u8) -> (Vec<usize>, Option<u8>) {
        if self.active.len() >= 2 {
            ((0..self.active.len()).filter(|b| *b != a).collect(), None)
        } else {
            (vec![a], Some(1 - keep))
        }
    }

    /// The effect at the best grid point on all rows.
    fn best_value(&self, n_runs: usize) -> EffectValue {
        let all: Vec<usize> = (0..self.active.len()).collect();
        let (s, centre) = self.select(&all, None);
        let mut per_run = vec![vec![0.0]; n_runs];
        for (a, k) in self.active.iter().enumerate() {
            per_run[*k] = vec![self.phases[self.best_phase(a, s, None, centre).0]];
        }
        EffectValue {
            id: self.id,
            values: vec![self.strengths[s]],
            per_run,
        }
    }

    /// Cross-validation on the grid, in the sums of [`loro`]: each active run is held out in
    /// two folds of interleaved [`SPLIT_BLOCK_S`] blocks. The strength is chosen without the
    /// held-out run (with two or more active runs) or on its other blocks (with one), the
    /// held-out run's phase on its other blocks; the held-out blocks are then scored. Only the
    /// runs the effect acts on are scored: the others it leaves as they are, and counting them
    /// would make the shrink depend on how many motor-off runs a campaign has.
    /// `extrap_run` is the fastest run of the case.
    /// `runaway(k, before, after)` gives the samples of run k a fold leaves out
    /// ([`Fitter::runaway`]).
    fn cv(
        &self,
        extrap_run: Option<usize>,
        r0: &[RunResid],
        affected: &[usize],
        runaway: &RunawayFn<'_>,
    ) -> Loro {
        let mut lo = Loro {
            extrap: 0.0,
            ..Loro::default()
        };
        let mut extrap_sums = [0.0f64; 2];
        for (a, k) in self.active.iter().enumerate() {
            for keep in [0u8, 1] {
                let other = Some(1 - keep);
                let (runs, rows) = self.training(a, keep);
                let (s, centre) = self.select(&runs, rows);
                let (p, _) = self.best_phase(a, s, other, centre);
                let Some(after) = &self.resid[a][s][p] else {
                    continue;
                };
                let before = masked(&r0[*k], &self.parity[a], keep);
                let after = masked(after, &self.parity[a], keep);
                let mask = runaway(*k, &before, &after);
                let (b_all, a_all) = lo.add_fold_masked(&before, &after, affected, mask, true);
                if Some(*k) == extrap_run {
                    extrap_sums[0] += b_all;
                    extrap_sums[1] += a_all;
                    lo.extrap = 1.0 - extrap_sums[1] / extrap_sums[0].max(1e-300);
                }
            }
        }
        lo
    }
}

#[cfg(test)]
mod grid_tests {
    use super::*;

    /// One active run of eight az_axle rows in blocks of two: parity 0, 0, 1, 1, 0, 0, 1, 1.
    fn grid(after: [[f64; 8]; 2]) -> (PhaseGrid, Vec<RunResid>) {
        let layout: Layout = vec![(6, 8)];
        let r0: RunResid = (vec![1.0; 8], layout.clone());
        let resid = vec![vec![
            vec![Some(r0.clone()), Some(r0.clone())],
            after
                .iter()
                .map(|v| Some((v.to_vec(), layout.clone())))
                .collect(),
        ]];
        let g = PhaseGrid {
            id: EffectId::Uemf,
            strengths: vec![0.0, 1e4],
            phases: vec![0.0, 1.0],
            active: vec![0],
            resid,
            parity: vec![vec![0, 0, 1, 1, 0, 0, 1, 1]],
            n_coarse: 2,
            stride: 1,
            fine: Vec::new(),
        };
        (g, vec![r0])
    }

    #[test]
    fn grid_cross_validation_credits_an_effect_that_explains_every_block() {
        let (g, r0) = grid([[0.1; 8], [2.0; 8]]);
        let lo = g.cv(Some(0), &r0, &[6], &|_, _, _| None);
        assert_eq!((lo.folds, lo.folds_active, lo.folds_robust[0]), (2, 2, 2));
        assert!(
            (lo.shrink_own() - 0.99).abs() < 1e-12,
            "{}",
            lo.shrink_own()
        );
        assert!(lo.robust_own() > 0.9);
        // The best grid point on all rows.
        let v = g.best_value(1);
        assert_eq!((v.values[0], v.per_run[0][0]), (1e4, 0.0));
    }

    #[test]
    fn the_error_above_the_noise_floor_counts_only_the_scored_samples() {
        // Channel 0 with a floor of 0.5 (whitened): a whole-run fold of 4 samples and a fold
        // of blocks that zeroes 2 of its 4 rows. Before: 1.5 on every scored sample (9× the
        // floor's energy); after: 0.5, at the floor.
        let layout: Layout = vec![(0, 4)];
        let mut lo = Loro::default();
        lo.add_fold(
            &(vec![1.5; 4], layout.clone()),
            &(vec![0.5; 4], layout.clone()),
            &[0],
            true,
        );
        lo.add_fold(
            &(vec![1.5, 0.0, 1.5, 0.0], layout.clone()),
            &(vec![0.5, 0.0, 0.5, 0.0], layout),
            &[0],
            true,
        );
        assert_eq!((lo.chan_n[0], lo.chan_scored[0]), (8, 6));
        let mut w = [0.0; 7];
        w[0] = 0.5;
        let an = lo.above_noise(&[0], &w).unwrap();
        assert!((an.ratio_before - 9.0).abs() < 1e-12, "{an:?}");
        assert!((an.ratio_after - 1.0).abs() < 1e-12, "{an:?}");
        // All of the error above the floor is gone, though the raw shrink is 1 − 1/9.
        assert!((an.shrink().unwrap() - 1.0).abs() < 1e-12);
        assert!((lo.shrink_on(&[0]) - 8.0 / 9.0).abs() < 1e-12);
        // Half of it left: (9 − 5)/(9 − 1).
        let half = AboveNoise {
            ratio_before: 9.0,
            ratio_after: 5.0,
        };
        assert!((half.shrink().unwrap() - 0.5).abs() < 1e-12);
        // An error below 1.5× the floor is noise-dominated: no shrink above it is reported.
        let near = AboveNoise {
            ratio_before: 1.4,
            ratio_after: 1.2,
        };
        assert_eq!(near.shrink(), None);
        // No channel with a known floor: nothing to compare with.
        assert_eq!(lo.above_noise(&[1], &w), None);
    }

    #[test]
    fn a_selection_uses_only_the_refinement_around_its_own_coarse_best() {
        // Coarse strengths 0, 1, 2 at phases 1 and 3 (stride 2); strength 3 refines around 2
        // and fits every row exactly at phase 0. Strength 1 fits the parity-1 blocks, 2 the
        // parity-0 blocks (better), so a fold trained on parity 1 picks 1, whose neighbourhood
        // was not refined, and never the exact point placed around 2.
        let parity = vec![0u8, 0, 1, 1, 0, 0, 1, 1];
        let layout: Layout = vec![(6, 8)];
        let by_parity = |p0: f64, p1: f64| -> Option<RunResid> {
            Some((
                parity
                    .iter()
                    .map(|q| if *q == 0 { p0 } else { p1 })
                    .collect(),
                layout.clone(),
            ))
        };
        let mut rows: Vec<Vec<Option<RunResid>>> = vec![vec![by_parity(1.0, 1.0); 4]];
        rows.push(vec![None, by_parity(1.0, 0.2), None, by_parity(1.0, 0.2)]);
        rows.push(vec![None, by_parity(0.1, 1.0), None, by_parity(0.1, 1.0)]);
        rows.push(vec![
            by_parity(0.0, 0.0),
            by_parity(1.0, 1.0),
            by_parity(1.0, 1.0),
            by_parity(1.0, 1.0),
        ]);
        let g = PhaseGrid {
            id: EffectId::Uemf,
            strengths: vec![0.0, 1e4, 2e4, 1.5e4],
            phases: vec![0.0, 1.0, 2.0, 3.0],
            active: vec![0],
            resid: vec![rows],
            parity: vec![parity.clone()],
            n_coarse: 3,
            stride: 2,
            fine: vec![(2, vec![2, 3])],
        };
        assert!(g.usable(1, 3, None) && !g.usable(1, 0, None) && !g.usable(3, 0, None));
        assert!(g.usable(3, 0, Some(2)) && !g.usable(3, 0, Some(1)));
        assert_eq!(g.select(&[0], Some(1)), (1, None));
        assert_eq!(g.select(&[0], Some(0)), (3, Some(2)));
        let v = g.best_value(1);
        assert_eq!((v.values[0], v.per_run[0][0]), (1.5e4, 0.0));
        // The fold trained on parity 1 scores strength 1 on the parity-0 blocks (nothing
        // removed); the other scores the exact point on the parity-1 blocks.
        let r0 = vec![(vec![1.0; 8], layout.clone())];
        let lo = g.cv(None, &r0, &[6], &|_, _, _| None);
        assert_eq!((lo.folds_active, lo.folds_robust[0]), (2, 1));
        assert!((lo.shrink_own() - 0.5).abs() < 1e-12, "{}", lo.shrink_own());
    }

    #[test]
    fn grid_cross_validation_does_not_credit_a_fit_of_the_training_blocks_alone() {
        // Phase p removes the residual of the blocks of parity p only: in sample each phase
        // halves the error, out of sample nothing changes.
        let mut a = [1.0; 8];
        let mut b = [1.0; 8];
        for (i, p) in [0u8, 0, 1, 1, 0, 0, 1, 1].iter().enumerate() {
            if *p == 0 {
                a[i] = 0.0;
            } else {
                b[i] = 0.0;
            }
        }
        let (g, r0) = grid([a, b]);
        let lo = g.cv(Some(0), &r0, &[6], &|_, _, _| None);
        assert_eq!(lo.folds_robust, [0, 0]);
        assert!(lo.shrink_own().abs() < 1e-12, "{}", lo.shrink_own());
    }

    #[test]
    fn the_single_active_run_is_the_one_carrying_the_columns() {
        let layouts: Vec<Layout> = vec![vec![(6, 2)], vec![(6, 3)]];
        // Column 0 acts in run 1 only, column 1 in both.
        let j = DMatrix::from_row_slice(5, 2, &[0., 1., 0., 1., 2., 1., 1., 1., 0., 1.]);
        assert_eq!(single_active_run(&j, &layouts, &[0]), Some(1));
        assert_eq!(single_active_run(&j, &layouts, &[1]), None);
        assert_eq!(single_active_run(&j, &layouts, &[]), None);
        // Interleaved blocks of 0.1 s.
        let t: Vec<f64> = (0..5).map(|i| 0.06 * i as f64).collect();
        assert_eq!(block_parity(&t, &vec![(6, 5)]), vec![0, 0, 1, 1, 0]);
    }
}

#[cfg(test)]
mod runaway_tests {
    use super::*;

    /// A 1-s stop from 10 m/s at 1 kHz with ω and az_body, its whitened residuals of σ_ω =
    /// 0.05 rad/s: noise-sized (±1) everywhere.
    fn stop() -> (crate::diagnose::reader::RunData, RunResid) {
        let toml = r#"
format = "siwms-measurement/1"
name = "runaway"
[[run]]
id = "b36"
file = "b36.csv"
manoeuvre = "abs_braking"
v0_mps = 10.0
surface = "dry_asphalt"
road = { iso_class = "B" }
"#;
        let csv: String =
            std::iter::once("t,v_vehicle,omega_wheel,az_body,ax_body,T_brake_cmd".into())
                .chain((0..1000).map(|i| {
                    let t = i as f64 * 1e-3;
                    let v = 10.0 - 8.0 * t;
                    format!("{t},{v},{},0,0,900", 0.9 * v / 0.3)
                }))
                .collect::<Vec<String>>()
                .join("\n");
        let case = crate::diagnose::reader::read_case(toml, &mut |_: &str| Some(csv.clone()))
            .expect("case");
        let noise: Vec<f64> = (0..2000)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        (case.runs[0].clone(), (noise, vec![(1, 1000), (2, 1000)]))
    }

    #[test]
    fn a_wheel_that_runs_into_lock_is_left_out_of_both_scores_with_its_guard_band() {
        let (run, before) = stop();
        let r_t = 0.3;
        let sigma_w = 0.05;
        // After: from 0.80 s to 0.85 s the model wheel slips 0.3 beyond the measured one (at
        // v = 3.6 m/s, Δω = 0.3·3.6/0.3 = 3.6 rad/s = 72 σ), with a shoulder of 0.06 from 0.78 s.
        let mut after = before.clone();
        for i in 780..850 {
            let v = 10.0 - 8.0 * i as f64 * 1e-3;
            let dep = if i < 800 { 0.06 } else { 0.3 };
            after.0[i] = dep * v / r_t / sigma_w;
            after.0[1000 + i] = 40.0; // az_body leaves with the wheel
        }
        let mask = runaway_mask(&run, r_t, sigma_w, &before, &after).expect("a runaway");
        let masked: Vec<usize> = (0..1000).filter(|i| mask[*i]).collect();
        // The shoulder above half the threshold and 10 ms either side.
        assert_eq!(
            (masked[0], *masked.last().unwrap(), masked.len()),
            (770, 859, 90)
        );
        // Symmetric: the same samples whether the runaway is in the model before or after.
        assert_eq!(
            runaway_mask(&run, r_t, sigma_w, &after, &before),
            Some(mask.clone())
        );
        // Both scores leave them out, on every channel.
        let (b, a) = (
            without_samples(&before, &mask),
            without_samples(&after, &mask),
        );
        assert!(b.0[775] == 0.0 && a.0[1000 + 800] == 0.0 && a.0[1000 + 860] != 0.0);
        let mut lo = Loro::default();
        lo.add_fold_masked(&before, &after, &[1, 2], Some(mask), true);
        assert_eq!((lo.runaway_samples, lo.chan_scored[1]), (90, 910));
        assert!((lo.shrink_all()).abs() < 1e-12, "{}", lo.shrink_all());
        // A noise-sized difference is no runaway.
        assert_eq!(runaway_mask(&run, r_t, sigma_w, &before, &before), None);
    }

    #[test]
    fn a_replay_that_runs_away_over_a_fifth_of_the_run_is_scored_whole() {
        let (run, before) = stop();
        let mut after = before.clone();
        for i in 500..750 {
            after.0[i] = 200.0;
        }
        assert_eq!(runaway_mask(&run, 0.3, 0.05, &before, &after), None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ar_fit_recovers_an_ar1_process() {
        let mut g = Gaussian::new(4);
        let x = ar_sim(&[0.8], 1.0, 20000, &mut g);
        let (a, s) = ar_fit(&x, 4);
        assert!((a[0] - 0.8).abs() < 0.03, "{a:?}");
        assert!(a[1..].iter().all(|c| c.abs() < 0.05), "{a:?}");
        assert!((s - 1.0).abs() < 0.03, "{s}");
    }

    #[test]
    fn the_screening_step_in_the_complement_of_the_nominal_directions() {
        // Two runs, 3 + 2 samples; one nominal direction n = (1, 1, 0, 0, 0).
        let lay0 = vec![(0, 3)];
        let lay1 = vec![(1, 2)];
        let j = DMatrix::from_column_slice(5, 1, &[1.0, 1.0, 0.0, 0.0, 0.0]);
        let q = NominalDirections::from_columns(j, vec![lay0.clone(), lay1.clone()]).unwrap();
        // r0 at the nominal optimum (orthogonal to n); the effect's change d = 3n + e, where
        // e = (1, −1, 0, 2, 0)/… is what no nominal parameter can do.
        let r0 = vec![
            (vec![1.0, -1.0, 0.5], lay0.clone()),
            (vec![1.0, 0.0], lay1.clone()),
        ];
        let e = [1.0, -1.0, 0.0, 2.0, 0.0];
        let d: Vec<f64> = (0..5)
            .map(|i| 3.0 * [1.0, 1.0, 0.0, 0.0, 0.0][i] + e[i])
            .collect();
        let flat0: Vec<f64> = r0.iter().flat_map(|x| x.0.clone()).collect();
        let a_flat: Vec<f64> = flat0.iter().zip(&d).map(|(r, d)| r + d).collect();
        let a = vec![
            (a_flat[..3].to_vec(), lay0.clone()),
            (a_flat[3..].to_vec(), lay1.clone()),
        ];
        let (dd, dr) = q.diff_dot(&a, &r0).unwrap();
        let ee: f64 = e.iter().map(|x| x * x).sum();
        let er: f64 = e.iter().zip(&flat0).map(|(x, y)| x * y).sum();
        assert!((dd - ee).abs() < 1e-12 * ee, "{dd} {ee}");
        assert!((dr - er).abs() < 1e-12, "{dr} {er}");
        // Plain, the nominal part 3n dominates d and hides the alignment of e with r0.
        let (dd_plain, dr_plain) = diff_dot(&a, &r0, &ALL_CHANNELS);
        assert!(dd_plain > 2.0 * dd && (dr_plain - dr).abs() < 1e-12);
        // A change the nominal parameter makes alone has no complement.
        let b_flat: Vec<f64> = flat0
            .iter()
            .zip([1.0, 1.0, 0.0, 0.0, 0.0])
            .map(|(r, n)| r + 0.5 * n)
            .collect();
        let b = vec![
            (b_flat[..3].to_vec(), lay0.clone()),
            (b_flat[3..].to_vec(), lay1),
        ];
        assert!(q.diff_dot(&b, &r0).is_none());
        // ... and drops nothing once the nominal parameter is re-fitted.
        assert!(q.adjusted_drop(&b, &r0).unwrap().abs() < 1e-12);
        // The actual replay `a` with the nominal parameter at its linearised best: the drop is
        // ‖r0⊥‖² − ‖(r0 + d)⊥‖² = −2 e·r0 − ‖e‖² (r0 ⟂ n), whatever the nominal part 3n.
        let adj = q.adjusted_drop(&a, &r0).unwrap();
        assert!((adj - (-2.0 * er - ee)).abs() < 1e-12, "{adj}");
        // Another layout is refused.
        let c = vec![(a_flat.clone(), lay0)];
        assert!(q.diff_dot(&c, &r0).is_none());
        assert!(q.adjusted_drop(&c, &r0).is_none());
        // Null directions give no basis.
        assert!(NominalDirections::from_columns(DMatrix::zeros(5, 2), vec![]).is_none());
    }

    #[test]
    fn huber_loss_is_squared_inside_the_knee_and_linear_beyond() {
        let c = super::super::HUBER_C;
        // Channel 0: [1, −2] (inside: 1 + 4); channel 1: [10] (beyond: 2·3·10 − 9 = 51).
        let r = vec![(vec![1.0, -2.0, 10.0], vec![(0, 2), (1, 1)])];
        assert_eq!(huber_channels(&r, &[0]), 5.0);
        assert_eq!(huber_channels(&r, &[1]), 2.0 * c * 10.0 - c * c);
        assert_eq!(huber_channels(&r, &[0, 1]), 5.0 + 51.0);
        // Inside the knee it is the squared error.
        assert_eq!(huber_channels(&r, &[0]), sse_channels(&r, &[0]));
    }

    /// A test entry of effect `id` with the given parameters and evidence. Its squared-error
    /// shrink (−1) is reported, never used for a decision.
    fn test_entry(id: &str, params: &[(&str, f64)], evidence: &[(&str, f64)]) -> EffectEntry {
        let map = |kv: &[(&str, f64)]| kv.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        EffectEntry {
            id: id.into(),
            params: map(params),
            heldout_shrink: -1.0,
            affected_channels: vec![],
            evidence: map(evidence),
            accepted: None,
            step: Some(0),
            confounded_with: vec![],
            discriminate: None,
        }
    }

    #[test]
    fn only_active_folds_count_as_improved() {
        // Four folds of one channel: two active folds improved (2 → 1), an active fold made
        // worse (1 → 2), and an inactive fold improved by a numerical trace (1 → 0.999).
        let layout: Layout = vec![(0, 1)];
        let fold = |b: f64, a: f64| ((vec![b], layout.clone()), (vec![a], layout.clone()));
        let mut lo = Loro::default();
        let folds = [
            (2.0, 1.0, true),
            (2.0, 1.0, true),
            (1.0, 2.0, true),
            (1.0, 0.999, false),
        ];
        for (b, a, active) in folds {
            let (rb, ra) = fold(b, a);
            lo.add_fold(&rb, &ra, &[0], active);
        }
        assert_eq!((lo.folds, lo.folds_active), (4, 3));
        assert_eq!(lo.folds_robust, [2, 2]);
        assert_eq!((lo.folds_improved, lo.folds_improved_own), (2, 2));
        // The inactive fold's residuals still enter the sums: 4 + 4 + 1 + 1 before,
        // 1 + 1 + 4 + 0.998 after.
        let shrink = 1.0 - 6.998001 / 10.0;
        assert!(
            (lo.shrink_all() - shrink).abs() < 1e-9,
            "{}",
            lo.shrink_all()
        );
        // So "every active fold improved" does not hold. Counted over all folds, three of four
        // improved, and 3 ≥ 3 active folds would have passed.
        let h = HypOptions::default();
        let mut e = test_entry(
            "susp_friction",
            &[],
            &[
                ("heldout_shrink_robust", 0.3),
                ("heldout_shrink_all_channels_robust", 0.3),
                ("folds_improved_own_robust", lo.folds_robust[0] as f64),
                ("folds_improved_robust", lo.folds_robust[1] as f64),
                ("folds_active", lo.folds_active as f64),
            ],
        );
        assert!(!heldout_consistent(&e, &h));
        e.evidence.insert("folds_improved_own_robust".into(), 3.0);
        assert!(heldout_consistent(&e, &h));
    }

    #[test]
    fn an_effect_that_worsens_the_channels_it_changes_is_refused() {
        let h = HypOptions::default();
        let mut e = test_entry("damper_asymmetry", &[], &[]);
        // No channel changed by the noise: the reported shrink is the signature's, not used.
        assert!(!worsens_its_channels(&e, &h));
        e.affected_channels = vec!["omega_wheel".into(), "ax_body".into()];
        e.heldout_shrink = -0.28;
        assert!(worsens_its_channels(&e, &h));
        e.heldout_shrink = -0.01;
        assert!(!worsens_its_channels(&e, &h));
    }

    #[test]
    fn heldout_acceptance_takes_own_or_all_channels_with_their_fold_majority() {
        let h = HypOptions::default();
        let entry = |own: f64, all: f64, f_own: f64, f_all: f64| {
            test_entry(
                "damper_asymmetry",
                &[],
                &[
                    ("heldout_shrink_robust", own),
                    ("heldout_shrink_all_channels_robust", all),
                    ("folds_improved_own_robust", f_own),
                    ("folds_improved_robust", f_all),
                ],
            )
        };
        // Own channels: 41 % and 3 of 5 folds, all channels a little better on 2 of 5.
        assert!(heldout_ok(&entry(0.41, 0.10, 3.0, 2.0), &h, 5));
        // The same without a majority of own folds.
        assert!(!heldout_ok(&entry(0.41, 0.10, 2.0, 2.0), &h, 5));
        // All channels 25 %, own 9 %: the claim is on all channels, with their folds.
        assert!(heldout_ok(&entry(0.09, 0.25, 1.0, 5.0), &h, 6));
        assert!(!heldout_ok(&entry(0.09, 0.25, 5.0, 2.0), &h, 6));
        // Own channels improved while the others lose more than the tolerance.
        assert!(!heldout_ok(&entry(0.70, -0.03, 6.0, 5.0), &h, 6));
        assert!(heldout_ok(&entry(0.70, -0.01, 6.0, 5.0), &h, 6));
        // Neither reaches the threshold.
        assert!(!heldout_ok(&entry(0.14, 0.14, 6.0, 6.0), &h, 6));
    }

    #[test]
    fn the_consistent_path_asks_every_active_fold_on_at_least_three() {
        let h = HypOptions::default();
        let entry = |own: f64, all: f64, f_own: f64, f_all: f64, active: f64| {
            test_entry(
                "susp_friction",
                &[],
                &[
                    ("heldout_shrink_robust", own),
                    ("heldout_shrink_all_channels_robust", all),
                    ("folds_improved_own_robust", f_own),
                    ("folds_improved_robust", f_all),
                    ("folds_active", active),
                ],
            )
        };
        // Seed-2036 c015: 7 % own, 9 % all, 5 of 5 folds improved on both.
        let c015 = entry(0.074, 0.086, 5.0, 5.0, 5.0);
        assert!(!heldout_ok(&c015, &h, 5));
        assert!(heldout_consistent(&c015, &h));
        // One fold worse on both sets: refused.
        assert!(!heldout_consistent(&entry(0.074, 0.086, 4.0, 4.0, 5.0), &h));
        // Every fold, but the all-channel claim is the one that holds (own folds 3 of 4).
        assert!(heldout_consistent(&entry(0.013, 0.073, 3.0, 4.0, 4.0), &h));
        // Every fold of only two active ones (a UEMF on one motor-on run): not consistent.
        assert!(!heldout_consistent(&entry(0.17, 0.04, 2.0, 2.0, 2.0), &h));
        // Below the consistent shrink.
        assert!(!heldout_consistent(&entry(0.04, 0.04, 6.0, 6.0, 6.0), &h));
        // A loss beyond the tolerance on the other set.
        assert!(!heldout_consistent(&entry(0.08, -0.03, 6.0, 6.0, 6.0), &h));
        // Every fold better on all channels, but the effect's own channels worse, if within
        // the tolerance (the brake lag fitted to a brake-gain error): not its signature.
        assert!(!heldout_consistent(
            &entry(-0.018, 0.126, 3.0, 6.0, 6.0),
            &h
        ));
        assert!(heldout_consistent(&entry(0.004, 0.126, 3.0, 6.0, 6.0), &h));
    }

    #[test]
    fn the_grouped_bic_credits_an_effect_confined_to_one_segment_and_pools_a_uniform_one() {
        // Two runs, each with two channel segments of 100 samples: unit energies per sample
        // except run 1's second segment (the nominal mismatch: 100 per sample).
        let seg = |e: f64| vec![e.sqrt(); 100];
        let r0: Vec<RunResid> = vec![
            ([seg(1.0), seg(1.0)].concat(), vec![(0, 100), (1, 100)]),
            ([seg(1.0), seg(100.0)].concat(), vec![(0, 100), (1, 100)]),
        ];
        let (infl, n_eff) = (2.0, 200.0);
        // A uniform 10 % drop of every segment: the grouped form is the pooled one.
        let uniform: Vec<f64> = r0
            .iter()
            .flat_map(|(v, _)| v.iter().map(|x| x * 0.9f64.sqrt()))
            .collect();
        let pooled = n_eff * (1.0f64 / 0.9).ln() - 1.0 * n_eff.ln();
        let grouped = delta_bic_grouped(&r0, &uniform, infl, 1.0, n_eff);
        assert!((grouped - pooled).abs() < 1e-9, "{grouped} vs {pooled}");
        // An effect halving run 0's first segment only: 0.5 % of the pooled energy (ΔBIC
        // pooled ≈ 1 − 5.3 < 0), but the likelihood of its own segment, 50·ln 2 − 5.3.
        let mut one: Vec<f64> = r0.iter().flat_map(|(v, _)| v.iter().copied()).collect();
        for x in one.iter_mut().take(100) {
            *x *= 0.5f64.sqrt();
        }
        let e0 = sse(&r0);
        let pooled = n_eff * (e0 / (e0 - 50.0)).ln() - n_eff.ln();
        assert!(pooled < 0.0);
        let grouped = delta_bic_grouped(&r0, &one, infl, 1.0, n_eff);
        let expect = 50.0 * 2.0f64.ln() - n_eff.ln();
        assert!((grouped - expect).abs() < 1e-9, "{grouped} vs {expect}");
        // A residual of another length falls back to the pooled form.
        let short = vec![1.0; 10];
        let e0 = sse(&r0);
        let fallback = n_eff * (e0 / 10.0).ln() - n_eff.ln();
        assert!((delta_bic_grouped(&r0, &short, infl, 1.0, n_eff) - fallback).abs() < 1e-9);
    }

    #[test]
    fn an_effect_fitted_at_the_extreme_of_its_range_is_named_with_the_parameter() {
        let entry = |id: &str, params: &[(&str, f64)]| test_entry(id, params, &[]);
        // Seed-2040 c010's strut friction (a progressive spring, out of the library).
        let hit = at_extreme(&entry(
            "susp_friction",
            &[("f_c_n", 345.975), ("presliding_m", 4.292e-3)],
        ));
        assert_eq!(hit.len(), 1);
        assert!(
            hit[0].starts_with("presliding_m = 0.0043 m, bound 0.005"),
            "{hit:?}"
        );
        // A true strut friction of seed 2040 (c012).
        let ok = entry(
            "susp_friction",
            &[("f_c_n", 37.2), ("presliding_m", 1.2e-4)],
        );
        assert!(at_extreme(&ok).is_empty());
        // Per-run phases are not looked at; an unknown id gives nothing.
        let ecc = entry(
            "static_eccentricity",
            &[("m_e_kgm", 0.002), ("phase_rad.r0", 3.0)],
        );
        assert!(at_extreme(&ecc).is_empty());
        assert!(at_extreme(&entry("no_such_effect", &[("x", 1.0)])).is_empty());
    }

    #[test]
    fn a_column_the_data_cannot_see_is_not_a_free_parameter() {
        // Columns: a global strength, a phase on a run it acts on, a phase on a motor-off run.
        let j = DMatrix::from_row_slice(3, 3, &[1.0, 0.5, 0.0, 2.0, -0.5, 0.0, 0.0, 0.1, 0.0]);
        assert_eq!(identified_columns(&j, &[0, 1, 2]), 2);
        assert_eq!(identified_columns(&j, &[2]), 0);
        // Out-of-range columns are ignored, not a panic.
        assert_eq!(identified_columns(&j, &[0, 7]), 1);
    }

    #[test]
    fn an_effect_accepted_in_its_simplest_form_keeps_its_shape_held_in_later_fits() {
        use super::super::calibrate::HELD_HALF_WIDTH;
        // A damper accepted knee-less (its knee and slope held), then a friction tested on top.
        let damper = EffectValue {
            id: EffectId::DamperAsymmetry,
            values: vec![2.0, 0.3, 1.0],
            per_run: vec![],
        };
        let friction = EffectValue {
            id: EffectId::SuspFriction,
            values: EffectValue::global_specs(EffectId::SuspFriction)
                .iter()
                .map(|p| p.lo)
                .collect(),
            per_run: vec![],
        };
        let start = Model {
            factors: vec![(CalParam::CSus, 1.0)],
            effects: vec![damper, friction],
        };
        let gd = EffectValue::global_specs(EffectId::DamperAsymmetry);
        assert!(gd.len() >= 3, "ratio, knee and slope");
        let mut hyp = Hyp {
            ids: vec![EffectId::DamperAsymmetry, EffectId::SuspFriction],
            n_nominal: 1,
            n_runs: 2,
            held: (1..gd.len()).map(|q| (0, q)).collect(),
        };
        let cal = CalOptions::default();
        let specs = hyp.specs(&[CalParam::CSus], &start, &cal);
        assert_eq!(specs.len(), hyp.n_params());
        let damper_cols = hyp.columns_of(0);
        // The damper's ratio and every column of the friction stay free; its shape is held.
        assert!(specs[damper_cols[0]].bound > 10.0 * HELD_HALF_WIDTH);
        for &c in &damper_cols[1..gd.len()] {
            assert_eq!(specs[c].bound, HELD_HALF_WIDTH);
            assert_eq!(specs[c].center, specs[c].start);
        }
        for c in hyp.columns_of(1) {
            assert!(
                specs[c].bound > 10.0 * HELD_HALF_WIDTH,
                "friction column {c}"
            );
        }
        // Without the hold the same layout frees them all.
        hyp.held.clear();
        let free = hyp.specs(&[CalParam::CSus], &start, &cal);
        assert!(damper_cols
            .iter()
            .all(|&c| free[c].bound > 10.0 * HELD_HALF_WIDTH));
    }

    #[test]
    fn the_joint_fit_restarts_from_the_prior_only_when_a_calibrated_parameter_moved() {
        let model = |factors: Vec<(CalParam, f64)>| Model {
            factors,
            effects: vec![],
        };
        let cal = [CalParam::MS, CalParam::CSus];
        // Within 3 % of the prior: nothing to restart from.
        assert!(!moved_off_prior(
            &model(vec![(CalParam::MS, 1.02), (CalParam::CSus, 0.975)]),
            &cal
        ));
        // c_sus 11 % up (a friction read as damping): restart.
        assert!(moved_off_prior(
            &model(vec![(CalParam::MS, 1.0), (CalParam::CSus, 1.106)]),
            &cal
        ));
        assert!(moved_off_prior(&model(vec![(CalParam::CSus, 0.9)]), &cal));
        // A factor the fit does not calibrate is not the fit's to reset.
        assert!(!moved_off_prior(
            &model(vec![(CalParam::KSus, 1.2), (CalParam::CSus, 1.0)]),
            &cal
        ));
    }

    #[test]
    fn a_challenger_matches_only_when_it_reaches_the_claim_on_both_channel_sets() {
        // Huber sums [own before, own after, all before, all after].
        let ch = |own: f64, all: f64| Challenger {
            param: CalParam::MMr,
            factor: 1.0,
            lo: Loro {
                robust: [1.0, 1.0 - own, 1.0, 1.0 - all],
                ..Default::default()
            },
        };
        let claim = (0.30, 0.10);
        assert!(ch(0.30, 0.10).matches(claim, 0.02));
        assert!(ch(0.29, 0.40).matches(claim, 0.02));
        // Better on all channels, clearly worse on the effect's own: the effect stays.
        assert!(!ch(0.20, 0.40).matches(claim, 0.02));
        assert!(!ch(0.50, 0.05).matches(claim, 0.02));
        assert!((ch(0.5, 0.2).margin(claim) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_fold_step_holds_the_parameters_the_joint_fit_left_on_a_bound() {
        let sp = |center: f64, bound: f64, periodic: bool| CalSpec {
            center,
            bound,
            prior_sigma: bound,
            start: center,
            periodic,
        };
        // A dead time in [0, 40 ms] (centre 20 ms) fitted at 0; the same a hair inside; an
        // angle at its half-period; a log-factor at its upper bound; one in the interior.
        let specs = [
            sp(0.02, 0.02, false),
            sp(0.02, 0.02, false),
            sp(0.0, std::f64::consts::PI, true),
            sp(0.0, 0.5, false),
            sp(0.0, 0.5, false),
        ];
        let theta = [4.9e-17, 0.002, std::f64::consts::PI, 0.5, -0.3];
        assert_eq!(active_bounds(&specs, &theta), vec![0, 3]);
        // A box of zero half-width has no bound to be on.
        assert!(active_bounds(&[sp(0.1, 0.0, false)], &[0.1]).is_empty());
    }

    #[test]
    fn the_fold_step_takes_only_the_share_of_the_joint_shortfall_the_real_cost_confirms() {
        // Linear least squares r(θ) = Aθ − b (60 rows, 3 unknowns, a weak prior), its fit
        // stopped short at θ0; the third unknown is frozen (held by the fold step).
        let n = 60;
        let a = DMatrix::from_fn(n, 3, |i, c| {
            ((i * (c + 2)) as f64 * 0.37).sin() + 0.2 * c as f64
        });
        let truth = DVector::from_vec(vec![0.3, -0.2, 0.1]);
        let b = &a * &truth + DVector::from_fn(n, |i, _| 0.01 * ((i * 7 % 11) as f64 - 5.0));
        let specs = vec![
            CalSpec {
                center: 0.0,
                bound: 2.0,
                prior_sigma: 10.0,
                start: 0.0,
                periodic: false,
            };
            3
        ];
        let theta0 = vec![0.1, 0.05, 0.0];
        let resid = |th: &[f64]| &a * DVector::from_column_slice(th) - &b;
        let r0 = resid(&theta0);
        let jtj = a.transpose() * &a;
        let mut g = a.transpose() * &r0;
        for q in 0..3 {
            g[q] += theta0[q] / 100.0;
        }
        let frozen = [2usize];
        // The free block's Newton step and its predicted decrease of Σr² + prior.
        let mut h2 = jtj.fixed_view::<2, 2>(0, 0).into_owned();
        h2[(0, 0)] += 0.01;
        h2[(1, 1)] += 0.01;
        let d2 = -(h2.try_inverse().unwrap() * g.fixed_rows::<2>(0));
        let q = d2.dot(&(h2 * d2));
        let lin = |th: &[f64]| Some(resid(th).norm_squared());
        let called = std::cell::RefCell::new(Vec::<Vec<f64>>::new());
        let record = |th: &[f64]| {
            called.borrow_mut().push(th.to_vec());
            lin(th)
        };
        // The quadratic model is exact: the whole step, and the frozen unknown stays put.
        let sf = shortfall(&record, &theta0, r0.as_slice(), &specs, &jtj, &g, &frozen).unwrap();
        assert_eq!(sf.share, 1.0);
        let th1 = called.borrow()[0].clone();
        assert_eq!(sf.theta, th1);
        assert_eq!(th1[2], theta0[2]);
        assert!(
            (th1[0] - theta0[0] - d2[0]).abs() < 1e-9 && (th1[1] - theta0[1] - d2[1]).abs() < 1e-9
        );
        // The real cost rises along the step by K·|θ − θ0|² on top of the model, so a share α
        // keeps ρ = 1 − (K|Δ|²/q)·α/(2 − α) of its predicted decrease α(2 − α)q. K|Δ|² = 1.5 q:
        // the whole step ρ = −0.5, half of it ρ = 0.5.
        let d_norm2 = d2.norm_squared();
        let t0 = theta0.as_slice();
        let bumped = |kq: f64| {
            let k = kq * q / d_norm2;
            move |th: &[f64]| {
                let dx: f64 = th.iter().zip(t0).map(|(x, y)| (x - y).powi(2)).sum();
                lin(th).map(|e| e + k * dx)
            }
        };
        let at = |f: &dyn Fn(&[f64]) -> Option<f64>| {
            shortfall(f, &theta0, r0.as_slice(), &specs, &jtj, &g, &frozen).map_or(0.0, |s| s.share)
        };
        assert_eq!(at(&bumped(1.5)), 0.5);
        // K|Δ|² = 4 q: half the step ρ = −0.33, a quarter ρ = 0.43.
        assert_eq!(at(&bumped(4.0)), 0.25);
        // K|Δ|² = 10 q: no share keeps a quarter of its prediction (a quarter ρ = −0.43); the
        // fold step then removes the held-out run's influence only.
        assert_eq!(at(&bumped(10.0)), 0.0);
        // A model that fails wherever it is moved confirms nothing.
        assert_eq!(at(&|_: &[f64]| None), 0.0);
        // At the fit's optimum there is no shortfall to take, and nothing is replayed.
        let mut opt = theta0.clone();
        opt[0] += d2[0];
        opt[1] += d2[1];
        let r_opt = resid(&opt);
        let mut g_opt = a.transpose() * &r_opt;
        for q in 0..3 {
            g_opt[q] += opt[q] / 100.0;
        }
        called.borrow_mut().clear();
        let sf = shortfall(
            &record,
            &opt,
            r_opt.as_slice(),
            &specs,
            &jtj,
            &g_opt,
            &frozen,
        );
        assert_eq!(sf, None);
        assert!(called.borrow().is_empty());
    }

    #[test]
    fn a_fit_stopped_short_is_continued_and_a_converged_one_is_left() {
        // y = e^θ0·x + e^θ1·x² (noise 0.01), two log-factors, truth (0.3, −0.3).
        let xs: Vec<f64> = (0..200).map(|i| i as f64 / 100.0).collect();
        let mut noise = Gaussian::new(11);
        let ys: Vec<f64> = xs
            .iter()
            .map(|x| 0.3f64.exp() * x + (-0.3f64).exp() * x * x + 0.01 * noise.sample())
            .collect();
        let f = |th: &[f64]| -> Result<Vec<f64>> {
            Ok(xs
                .iter()
                .zip(&ys)
                .map(|(x, y)| (y - th[0].exp() * x - th[1].exp() * x * x) / 0.01)
                .collect())
        };
        let opts = CalOptions::default();
        let specs = vec![CalSpec::log_factor(&opts); 2];
        let sse = |r: &CalResult| super::super::signal::energy(&r.residual);
        // One trust-region iteration from the nominal start (radius 0.1) stops far short.
        let short = CalOptions {
            max_iters: 2,
            ..opts
        };
        let r1 = calibrate_spec(&f, &specs, &short).unwrap();
        let (e2, r2) = continue_fit(&f, &r1, &specs, 0, &short).expect("a fit stopped short");
        assert!(e2 < sse(&r1) && (e2 - sse(&r2)).abs() < 1e-9 * e2);
        let dist = |r: &CalResult| (r.theta[0] - 0.3).hypot(r.theta[1] + 0.3);
        assert!(dist(&r2) < dist(&r1), "{:?} -> {:?}", r1.theta, r2.theta);
        // A converged fit gains (almost) nothing by being continued.
        let full = calibrate_spec(&f, &specs, &opts).unwrap();
        assert!(dist(&full) < 0.02, "{:?}", full.theta);
        if let Some((e, _)) = continue_fit(&f, &full, &specs, 0, &opts) {
            assert!(sse(&full) - e < 1e-6 * sse(&full), "{} -> {e}", sse(&full));
        }
    }

    #[test]
    fn a_brake_lag_within_the_commands_reconstruction_is_not_resolvable() {
        let entry = |r: Option<f64>| match r {
            Some(r) => test_entry("brake_lag", &[], &[("delay_over_sample", r)]),
            None => test_entry("brake_lag", &[], &[]),
        };
        assert!(!resolvable(&entry(Some(0.7))));
        // Seed-2068 null c011 with its command logged held fitted 1.05 samples.
        assert!(!resolvable(&entry(Some(1.05))));
        assert!(resolvable(&entry(Some(1.6))));
        // Effects without a delay are not concerned.
        assert!(resolvable(&entry(None)));
    }

    #[test]
    fn the_phase_quadrature_recovers_each_runs_phase_and_the_common_strength() {
        // Three runs, each r_k(φ, a) = c_k + (a/g)(cos φ A_k + sin φ B_k) with the truth at
        // a = 2.5 g and phases 2.9, −1.0 and 0.4 rad: c_k = −(a/g)(cos φ_k A_k + sin φ_k B_k)
        // plus a residual orthogonal to A_k and B_k. A fourth run does not respond (motor off).
        let g = 1e-3;
        let truth_a = 2.5;
        let truth_ph: [f64; 3] = [2.9, -1.0, 0.4];
        let n = 400;
        let layout: Layout = vec![(0, n)];
        let mut base: Vec<[Vec<f64>; 3]> = Vec::new();
        for (k, ph) in truth_ph.iter().enumerate() {
            let a: Vec<f64> = (0..n).map(|i| (0.05 * i as f64 + k as f64).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| (0.031 * i as f64).cos() * 0.7).collect();
            let c: Vec<f64> = (0..n)
                .map(|i| -truth_a * (ph.cos() * a[i] + ph.sin() * b[i]) + 0.01 * (i % 3) as f64)
                .collect();
            base.push([a, b, c]);
        }
        let quad: Vec<Vec<RunResid>> = [0.0, 0.5, 1.0, -0.5]
            .iter()
            .map(|f| {
                let phi: f64 = f * core::f64::consts::PI;
                let mut runs: Vec<RunResid> = base
                    .iter()
                    .map(|[a, b, c]| {
                        let v = (0..n)
                            .map(|i| c[i] + phi.cos() * a[i] + phi.sin() * b[i])
                            .collect();
                        (v, layout.clone())
                    })
                    .collect();
                runs.push((vec![0.3; n], layout.clone()));
                runs
            })
            .collect();
        let (main, ph) = phase_quadrature(&quad, EffectId::StaticEccentricity, g).unwrap();
        // The orthogonal offset leaves the projections almost unchanged.
        assert!((main / g - truth_a).abs() < 0.02, "{}", main / g);
        for (p, t) in ph.iter().zip(truth_ph) {
            assert!((p - t).abs() < 0.01, "{p} vs {t}");
        }
        assert_eq!(ph[3], 0.0);
        // Replays with different layouts are not combined.
        let mut bad = quad.clone();
        bad[2][0].1 = vec![(0, n - 1)];
        assert!(phase_quadrature(&bad, EffectId::StaticEccentricity, g).is_none());
    }

    #[test]
    fn projector_statistic_is_chi2_under_white_noise() {
        // Two new columns orthogonalised against one old: E‖P r‖² = 2 for unit white noise.
        let n = 4000;
        let j = DMatrix::from_fn(n, 3, |i, k| match k {
            0 => 1.0,
            1 => (i as f64 * 0.01).sin(),
            _ => (i as f64 * 0.037).cos() + 0.3,
        });
        let p = Projector::new(&j, &[1, 2], &[0]).unwrap();
        let mut g = Gaussian::new(8);
        let m: f64 = (0..400)
            .map(|_| {
                let r: Vec<f64> = (0..n).map(|_| g.sample()).collect();
                p.stat(&r)
            })
            .sum::<f64>()
            / 400.0;
        assert!((m - 2.0).abs() < 0.3, "{m}");
    }
}

#[cfg(test)]
mod basin_tests {
    use super::*;
    use crate::diagnose::tests::{case_from, small_case_toml};

    fn value(id: EffectId, values: Vec<f64>) -> EffectValue {
        EffectValue {
            id,
            values,
            per_run: vec![],
        }
    }

    #[test]
    fn a_better_point_of_the_null_or_current_model_is_found_and_a_worse_one_is_not() {
        // The generated vehicle has m_s ×1.04, k_sus ×0.94, c_sus ×1.08, μ ×0.97; the
        // nominal factors stand for a calibration stuck away from them.
        let (case, _) = case_from(&small_case_toml(""));
        let opts = DiagnoseOptions::default();
        let analysed: Vec<Analysed> = case
            .runs
            .iter()
            .enumerate()
            .map(|(k, r)| analyse_run_with(&case, r, k, &[], &[], &opts, None).unwrap())
            .collect();
        let fitter = Fitter::new(&case, &opts, &analysed, &BTreeMap::new());
        let stuck: Vec<(CalParam, f64)> = vec![
            (CalParam::MS, 1.0),
            (CalParam::KSus, 1.0),
            (CalParam::CSus, 1.0),
            (CalParam::MuScale, 1.0),
        ];
        let truth: Vec<(CalParam, f64)> = vec![
            (CalParam::MS, 1.04),
            (CalParam::KSus, 0.94),
            (CalParam::CSus, 1.08),
            (CalParam::MuScale, 0.97),
        ];
        let energy = |factors: &[(CalParam, f64)], effects: Vec<EffectValue>| {
            sse(&fitter
                .resid(&Model {
                    factors: factors.to_vec(),
                    effects,
                })
                .unwrap())
        };
        let e_stuck = energy(&stuck, vec![]);
        let e_truth = energy(&truth, vec![]);
        assert!(e_truth < 0.5 * e_stuck, "{e_truth} {e_stuck}");
        // A negligible accelerometer low-pass whose fit carried the nominal parameters to the
        // truth: the null moves there.
        let lp = value(EffectId::AccelLowpass, vec![400.0]);
        let fitted = Model {
            factors: truth.clone(),
            effects: vec![lp.clone()],
        };
        let (kind, m, r) =
            basin_check(&fitter, &fitted, EffectId::AccelLowpass, e_stuck, e_stuck).unwrap();
        assert_eq!(kind, BasinKind::Null);
        assert!(m.effects.is_empty());
        assert_eq!(m.factors, truth);
        assert!((sse(&r) - e_truth).abs() < 1e-9 * e_truth);
        // The same fit without the better nominal point moves nothing.
        let fitted0 = Model {
            factors: stuck.clone(),
            effects: vec![lp.clone()],
        };
        assert!(basin_check(&fitter, &fitted0, EffectId::AccelLowpass, e_stuck, e_stuck).is_none());
        // After a first effect: the current model (the first effect at its fitted value) moves
        // when it, not the null, is the one improved.
        let wsq = value(EffectId::WheelSpeedQuantization, vec![48.0, 0.0]);
        let e0 = energy(&stuck, vec![wsq.clone()]);
        let fitted1 = Model {
            factors: truth.clone(),
            effects: vec![wsq.clone(), lp],
        };
        let (kind, m, _) = basin_check(&fitter, &fitted1, EffectId::AccelLowpass, 0.0, e0).unwrap();
        assert_eq!(kind, BasinKind::Current);
        assert_eq!(m.effects, vec![wsq]);
    }
}
