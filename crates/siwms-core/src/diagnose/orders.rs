//! # Wheel-order analysis of residuals
//!
//! The gap map needs wheel-order bands: 1× (once per revolution: imbalance, eccentricity),
//! 2× (out-of-round, disc thickness variation), N_r·N_ph× (SRM commutation: 6 rotor poles ×
//! 4 phases = 24 strokes per revolution). Orders are a parameter (`orders: &[f64]`).
//!
//! ## Method: order tracking by demodulation (no angle-domain resampling)
//!
//! For order k the residual is demodulated by the wheel angle and low-passed:
//!
//! ```text
//!   θ(t)   = ∫ ω dt                                   (trapezoid, rad)
//!   c_k(t) = 2 · LP_B(t){ r(t) · e^{−i k θ(t)} }      (complex order amplitude)
//!   a_k(t) = |c_k(t)|                                 (envelope, units of r)
//!   r_k(t) = Re{ c_k(t) · e^{i k θ(t)} }              (order-k component)
//!   E_k    = Σ_valid r_k(t)²                          (energy, units of r², sum over samples)
//! ```
//!
//! A pure order-k component A·cos(kθ + φ) becomes the slowly varying A/2·e^{iφ} after the
//! demodulation, whatever ω(t) does; the low-pass removes everything that is not locked to
//! kθ. LP_B is a second-order Butterworth low-pass whose cut-off **follows the speed**,
//! B(t) = rel_bw · k·|ω(t)|/(2π), run forward then backward (zero phase; fourth-order
//! magnitude). The pass band is therefore a constant ±rel_bw·k **in orders**, as angle-domain
//! resampling would give, but without resampling and interpolation: on a decelerating wheel
//! the resampled series has a non-uniform time step and the low-speed end (few samples per
//! revolution, long revolutions) dominates the resampling error, while the demodulation works
//! on the original samples and only needs θ(t).
//!
//! ## Validity (limits)
//!
//! Samples count (energy, envelope, share) only where
//! * |ω| ≥ `omega_min` (default [`DEFAULT_OMEGA_MIN`] = 5 rad/s): below it B → 0, the
//!   filter memory (≈ 1/(2πB) s) exceeds the time over which the speed is roughly constant and
//!   order and frequency stop being distinguishable; the cut-off is held at its value at
//!   `omega_min` there;
//! * (1 + rel_bw)·k·|ω|/(2π) ≤ 0.45/dt: the order band stays below Nyquist (24× at 100 rad/s
//!   is 382 Hz: needs dt ≤ 1 ms).
//!
//! Neighbouring orders k ± 1 are resolved when rel_bw·k < 1 (24× with rel_bw = 0.1 is a band
//! of ±2.4 orders: it also collects 22×–26×). The filter settles in a few 1/(2πB): near the
//! record ends and after a jump of the residual the envelope is smeared over ≈ 1/(rel_bw·k)
//! revolutions.
//!
//! ## Significance
//!
//! [`noise_order_energy`] runs white unit-variance noise (seeded [`Gaussian`]) through the same
//! processing on the same t, ω: a white residual of variance σ² has E_k ≈ σ²·(that energy).

use core::f64::consts::{PI, TAU};

use serde::Serialize;

use super::sensors::Gaussian;
use crate::{Error, Result};

/// Default minimum wheel speed of the order analysis (rad/s).
pub const DEFAULT_OMEGA_MIN: f64 = 5.0;

/// Number of noise realisations averaged by [`noise_order_energy`].
pub const NOISE_REALISATIONS: usize = 16;

/// Wheel angle θ(t) = ∫ ω dt by the trapezoid rule, θ(t₀) = 0 (rad). Uses the common length
/// of `t` (s) and `omega` (rad/s); empty in, empty out.
pub fn wheel_angle(t: &[f64], omega: &[f64]) -> Vec<f64> {
    let n = t.len().min(omega.len());
    let mut th = Vec::with_capacity(n);
    let mut acc = 0.0;
    for i in 0..n {
        if i > 0 {
            acc += 0.5 * (omega[i] + omega[i - 1]) * (t[i] - t[i - 1]);
        }
        th.push(acc);
    }
    th
}

/// Options of the order analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderOptions {
    /// Half pass band as a fraction of the order (dimensionless, (0, 1]): band k·(1 ± rel_bw).
    pub rel_bw: f64,
    /// Minimum |ω| of the analysed samples (rad/s, > 0).
    pub omega_min: f64,
}

impl OrderOptions {
    /// `rel_bw` with the default minimum speed.
    pub fn new(rel_bw: f64) -> Self {
        Self {
            rel_bw,
            omega_min: DEFAULT_OMEGA_MIN,
        }
    }
}

/// Order-k content of a residual.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrderEnergy {
    /// Order k (cycles per wheel revolution).
    pub order: f64,
    /// E_k = Σ r_k² over the valid samples (units of r², summed over samples, like
    /// [`super::signal::energy`]).
    pub energy: f64,
    /// E_k / Σ r² over the same samples (0 when the residual is zero there). r_k is a filtered
    /// component, not an orthogonal projection, so the share can exceed 1 by the filter's
    /// pass-band ripple and edge effects (≈ 0.1 % for a pure order-locked tone).
    pub share: f64,
    /// Envelope a_k(t) = |c_k(t)| (units of r) per sample; 0 on invalid samples.
    pub envelope: Vec<f64>,
    /// Per sample: counted in the energy (see the module doc).
    pub valid: Vec<bool>,
    /// Number of valid samples.
    pub n_valid: usize,
}

/// Expected order energy of white unit-variance noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseOrderEnergy {
    /// Order k.
    pub order: f64,
    /// Mean E_k over the realisations, per unit noise variance (dimensionless sum over samples).
    pub energy: f64,
    /// Standard deviation of E_k across the realisations (same unit).
    pub sd: f64,
}

fn invalid(name: impl Into<String>, message: impl Into<String>) -> Error {
    Error::InvalidInput {
        name: name.into(),
        message: message.into(),
    }
}

fn check_series(name: &str, x: &[f64], n: usize) -> Result<()> {
    if x.len() != n {
        return Err(invalid(
            name,
            format!("length {} differs from the time base's {n}", x.len()),
        ));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(invalid(
            format!("{name}[{i}]"),
            format!("non-finite value {}", x[i]),
        ));
    }
    Ok(())
}

fn check_base(t: &[f64], omega: &[f64], opts: &OrderOptions) -> Result<()> {
    let n = t.len();
    if n < 3 {
        return Err(invalid("t", format!("{n} samples, need ≥ 3")));
    }
    check_series("t", t, n)?;
    check_series("omega", omega, n)?;
    if let Some(i) = (1..n).find(|&i| t[i] <= t[i - 1]) {
        return Err(invalid(
            format!("t[{i}]"),
            format!("time not strictly increasing ({} after {})", t[i], t[i - 1]),
        ));
    }
    if !(opts.rel_bw.is_finite() && opts.rel_bw > 0.0 && opts.rel_bw <= 1.0) {
        return Err(invalid(
            "rel_bw",
            format!("{} must be in (0, 1]", opts.rel_bw),
        ));
    }
    if !(opts.omega_min.is_finite() && opts.omega_min > 0.0) {
        return Err(invalid(
            "omega_min",
            format!("{} rad/s must be > 0", opts.omega_min),
        ));
    }
    Ok(())
}

fn check_order(order: f64) -> Result<()> {
    if !(order.is_finite() && order > 0.0) {
        return Err(invalid("order", format!("{order} must be > 0")));
    }
    Ok(())
}

/// Coefficients of the state-variable Butterworth low-pass at `fc` Hz, period `h` s.
///
/// Continuous state-variable form (Q = 1/√2, ω_c = 2π f_c):
/// v₁' = ω_c (x − v₂ − √2 v₁), v₂' = ω_c v₁, output v₂; integrated with the trapezoidal rule
/// and a pre-warped g = tan(π f_c h), i.e. the bilinear Butterworth for fixed coefficients.
/// Unlike a direct-form biquad its states are the physical v₁ (band) and v₂ (low) signals,
/// whose steady state (0, x) does not depend on f_c, so a cut-off that follows the wheel speed
/// sample by sample introduces no gain error.
#[inline]
fn lowpass_coeffs(fc: f64, h: f64) -> [f64; 3] {
    let g = (PI * fc.min(0.45 / h) * h).tan();
    let a1 = 1.0 / (1.0 + g * (g + core::f64::consts::SQRT_2));
    [a1, g * a1, g * g * a1]
}

/// One pass of the time-varying low-pass over `x` (in place), coefficients per sample, state
/// started at the steady state of the input `x0` (no start-up transient).
fn tv_pass(x: &mut [f64], coeffs: &[[f64; 3]], x0: f64) {
    // Trapezoidal integrator states (2× the state minus the previous half step).
    let (mut ic1, mut ic2) = (0.0, x0);
    for (v, c) in x.iter_mut().zip(coeffs) {
        let v3 = *v - ic2;
        let v1 = c[0] * ic1 + c[1] * v3;
        let v2 = ic2 + c[1] * ic1 + c[2] * v3;
        ic1 = 2.0 * v1 - ic1;
        ic2 = 2.0 * v2 - ic2;
        *v = v2;
    }
}

/// Order-k analysis after validation (θ given).
fn analyse(
    t: &[f64],
    omega: &[f64],
    theta: &[f64],
    r: &[f64],
    order: f64,
    opts: &OrderOptions,
) -> OrderEnergy {
    let n = t.len();
    let h = |i: usize| {
        if i + 1 < n {
            t[i + 1] - t[i]
        } else {
            t[i] - t[i - 1]
        }
    };
    let mut valid = Vec::with_capacity(n);
    let mut fwd = Vec::with_capacity(n);
    for i in 0..n {
        let w = omega[i].abs();
        let hi = h(i);
        valid.push(w >= opts.omega_min && (1.0 + opts.rel_bw) * order * w / TAU <= 0.45 / hi);
        let fc = opts.rel_bw * order * w.max(opts.omega_min) / TAU;
        fwd.push(lowpass_coeffs(fc, hi));
    }
    let (mut re, mut im): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| {
            let (s, c) = (order * theta[i]).sin_cos();
            (r[i] * c, -r[i] * s)
        })
        .unzip();
    // Start the forward pass at the mean of the demodulated series over the first
    // ⌈1/rel_bw⌉ order-k cycles (a whole number of periods of the 2kθ image), not at its
    // first sample, which carries the image at full amplitude.
    let span = TAU * (1.0 / opts.rel_bw).ceil() / order;
    let m = theta
        .iter()
        .position(|a| (a - theta[0]).abs() >= span)
        .unwrap_or(n)
        .max(1);
    let (r0, i0) = (
        re[..m].iter().sum::<f64>() / m as f64,
        im[..m].iter().sum::<f64>() / m as f64,
    );
    tv_pass(&mut re, &fwd, r0);
    tv_pass(&mut im, &fwd, i0);
    // Backward pass: the same per-sample cut-offs, in reverse order.
    let bwd: Vec<[f64; 3]> = fwd.iter().rev().cloned().collect();
    re.reverse();
    im.reverse();
    let (r1, i1) = (re[0], im[0]);
    tv_pass(&mut re, &bwd, r1);
    tv_pass(&mut im, &bwd, i1);
    re.reverse();
    im.reverse();
    let (mut e, mut er, mut nv) = (0.0, 0.0, 0);
    let mut envelope = vec![0.0; n];
    for i in 0..n {
        if !valid[i] {
            continue;
        }
        let (cr, ci) = (2.0 * re[i], 2.0 * im[i]);
        let (s, c) = (order * theta[i]).sin_cos();
        let rk = cr * c - ci * s;
        envelope[i] = cr.hypot(ci);
        e += rk * rk;
        er += r[i] * r[i];
        nv += 1;
    }
    OrderEnergy {
        order,
        energy: e,
        share: if er > 0.0 { e / er } else { 0.0 },
        envelope,
        valid,
        n_valid: nv,
    }
}

/// Order-k energy of residual `r` (any unit) sampled at times `t` (s, strictly increasing) on a
/// wheel turning at `omega` (rad/s), with pass band ±`rel_bw`·k orders and the default minimum
/// speed (see the module doc).
pub fn order_energy(
    t: &[f64],
    omega: &[f64],
    r: &[f64],
    order: f64,
    rel_bw: f64,
) -> Result<OrderEnergy> {
    Ok(order_map_with(t, omega, r, &[order], &OrderOptions::new(rel_bw))?.remove(0))
}

/// [`order_energy`] for several orders (one entry per order, same order).
pub fn order_map(
    t: &[f64],
    omega: &[f64],
    r: &[f64],
    orders: &[f64],
    rel_bw: f64,
) -> Result<Vec<OrderEnergy>> {
    order_map_with(t, omega, r, orders, &OrderOptions::new(rel_bw))
}

/// [`order_map`] with explicit options (minimum speed).
pub fn order_map_with(
    t: &[f64],
    omega: &[f64],
    r: &[f64],
    orders: &[f64],
    opts: &OrderOptions,
) -> Result<Vec<OrderEnergy>> {
    check_base(t, omega, opts)?;
    check_series("r", r, t.len())?;
    for &k in orders {
        check_order(k)?;
    }
    let theta = wheel_angle(t, omega);
    Ok(orders
        .iter()
        .map(|&k| analyse(t, omega, &theta, r, k, opts))
        .collect())
}

/// Order energy of white unit-variance noise through the same processing (t, ω, orders,
/// rel_bw, default minimum speed), averaged over [`NOISE_REALISATIONS`] realisations drawn
/// from `seed`. A white residual of variance σ² has E_k ≈ σ²·energy ± σ²·sd.
pub fn noise_order_energy(
    t: &[f64],
    omega: &[f64],
    orders: &[f64],
    rel_bw: f64,
    seed: u64,
) -> Result<Vec<NoiseOrderEnergy>> {
    noise_order_energy_with(t, omega, orders, &OrderOptions::new(rel_bw), seed)
}

/// [`noise_order_energy`] with explicit options.
pub fn noise_order_energy_with(
    t: &[f64],
    omega: &[f64],
    orders: &[f64],
    opts: &OrderOptions,
    seed: u64,
) -> Result<Vec<NoiseOrderEnergy>> {
    check_base(t, omega, opts)?;
    for &k in orders {
        check_order(k)?;
    }
    let theta = wheel_angle(t, omega);
    let mut g = Gaussian::new(seed);
    let m = NOISE_REALISATIONS;
    let mut samples = vec![Vec::with_capacity(m); orders.len()];
    for _ in 0..m {
        let x: Vec<f64> = t.iter().map(|_| g.sample()).collect();
        for (j, &k) in orders.iter().enumerate() {
            samples[j].push(analyse(t, omega, &theta, &x, k, opts).energy);
        }
    }
    Ok(orders
        .iter()
        .zip(samples)
        .map(|(&order, e)| {
            let mean = e.iter().sum::<f64>() / m as f64;
            let var = e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
            NoiseOrderEnergy {
                order,
                energy: mean,
                sd: var.sqrt(),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::super::signal::energy;
    use super::*;

    const DT: f64 = 1e-3;
    const T: f64 = 8.0;
    const ORDERS: [f64; 4] = [1.0, 2.0, 3.0, 24.0];

    /// A wheel decelerating linearly from 50 to 10 rad/s over T.
    fn braking() -> (Vec<f64>, Vec<f64>) {
        let n = (T / DT) as usize + 1;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * DT).collect();
        let w = t.iter().map(|t| 50.0 - 40.0 * t / T).collect();
        (t, w)
    }

    #[test]
    fn wheel_angle_integrates_exactly_for_linear_speed() {
        let (t, w) = braking();
        let th = wheel_angle(&t, &w);
        let tn = *t.last().unwrap();
        assert!((th.last().unwrap() - (50.0 * tn - 2.5 * tn * tn)).abs() < 1e-9);
        assert!(wheel_angle(&t[..0], &w).is_empty());
    }

    #[test]
    fn a_once_per_revolution_tone_is_found_at_order_one_only() {
        let (t, w) = braking();
        let th = wheel_angle(&t, &w);
        let r: Vec<f64> = th.iter().map(|a| 0.8 * (a + 0.4).cos()).collect();
        let map = order_map(&t, &w, &r, &ORDERS, 0.2).unwrap();
        let total = energy(&r);
        let env = &map[0].envelope;
        assert!(
            (map[0].energy / total - 1.0).abs() < 0.03,
            "{} {:?}",
            map[0].share,
            (0..t.len())
                .step_by(250)
                .map(|i| env[i])
                .collect::<Vec<_>>()
        );
        assert!(map[0].share > 0.97);
        for m in &map[1..] {
            assert!(m.share < 0.05, "order {}: {}", m.order, m.share);
        }
        // The envelope is the amplitude away from the ends.
        let mid = &map[0].envelope[1000..7000];
        let worst = mid.iter().fold(0.0f64, |m, a| m.max((a - 0.8).abs()));
        assert!(worst < 0.01, "{worst}");
    }

    #[test]
    fn white_noise_matches_noise_order_energy() {
        let (t, w) = braking();
        let sigma = 0.7;
        let reference = noise_order_energy(&t, &w, &ORDERS, 0.2, 5).unwrap();
        let mut g = Gaussian::new(1234);
        let reps = 8;
        let mut acc = [0.0; 4];
        for _ in 0..reps {
            let r: Vec<f64> = t.iter().map(|_| sigma * g.sample()).collect();
            for (a, m) in acc
                .iter_mut()
                .zip(order_map(&t, &w, &r, &ORDERS, 0.2).unwrap())
            {
                *a += m.energy / reps as f64;
            }
        }
        for (a, n) in acc.iter().zip(&reference) {
            let ratio = a / (sigma * sigma * n.energy);
            assert!((ratio - 1.0).abs() < 0.2, "order {}: {ratio}", n.order);
            assert!(n.sd > 0.0 && n.sd < n.energy);
        }
        // Deterministic.
        assert_eq!(
            reference,
            noise_order_energy(&t, &w, &ORDERS, 0.2, 5).unwrap()
        );
    }

    #[test]
    fn a_fixed_frequency_tone_is_not_concentrated_at_one_order() {
        let (t, w) = braking();
        let r: Vec<f64> = t.iter().map(|t| (TAU * 5.0 * t).sin()).collect();
        let map = order_map(&t, &w, &r, &ORDERS, 0.1).unwrap();
        let shares: Vec<f64> = map.iter().map(|m| m.share).collect();
        assert!(shares.iter().all(|s| *s < 0.3), "{shares:?}");
        assert!(shares.iter().sum::<f64>() < 0.5, "{shares:?}");
    }

    #[test]
    fn limits_and_bad_input() {
        let (t, w) = braking();
        let r = vec![0.0; t.len()];
        // Zero residual: zero energy and share, no NaN.
        let m = order_energy(&t, &w, &r, 1.0, 0.2).unwrap();
        assert_eq!((m.energy, m.share), (0.0, 0.0));
        // Below omega_min nothing is counted.
        let slow = vec![2.0; t.len()];
        let m = order_energy(&t, &slow, &r, 1.0, 0.2).unwrap();
        assert_eq!(m.n_valid, 0);
        // Above Nyquist: 24× at 50 rad/s with dt = 5 ms (Nyquist 100 Hz) is not counted.
        let t5: Vec<f64> = (0..400).map(|i| i as f64 * 5e-3).collect();
        let m = order_energy(&t5, &vec![50.0; 400], &vec![1.0; 400], 24.0, 0.2).unwrap();
        assert_eq!(m.n_valid, 0);
        let mut bad = r.clone();
        bad[3] = f64::NAN;
        assert!(matches!(
            order_energy(&t, &w, &bad, 1.0, 0.2),
            Err(Error::InvalidInput { ref name, .. }) if name == "r[3]"
        ));
        assert!(order_energy(&t, &w, &r[..10], 1.0, 0.2).is_err());
        assert!(order_energy(&t, &w, &r, 0.0, 0.2).is_err());
        assert!(order_energy(&t, &w, &r, 1.0, 0.0).is_err());
        let mut tb = t.clone();
        tb[5] = tb[4];
        assert!(order_energy(&tb, &w, &r, 1.0, 0.2).is_err());
        assert!(noise_order_energy(&t[..2], &w[..2], &[1.0], 0.2, 1).is_err());
    }
}
