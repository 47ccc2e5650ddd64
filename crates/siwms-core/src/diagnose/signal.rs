//! # Signal processing of the diagnosis: filters, band energies, spectra, correlations
//!
//! Everything works on uniformly sampled series (period `dt`).

use core::f64::consts::PI;

/// A second-order section (direct form II transposed), a0 = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    s: [f64; 2],
}

impl Biquad {
    /// Butterworth (Q = 1/√2) low-pass at `fc` Hz, bilinear with pre-warping.
    pub fn lowpass(fc: f64, dt: f64) -> Self {
        Self::design(fc, dt, 1.0 / 2f64.sqrt(), false)
    }

    /// Butterworth high-pass at `fc` Hz.
    pub fn highpass(fc: f64, dt: f64) -> Self {
        Self::design(fc, dt, 1.0 / 2f64.sqrt(), true)
    }

    fn design(fc: f64, dt: f64, q: f64, high: bool) -> Self {
        let fc = fc.min(0.49 / dt);
        let k = (PI * fc * dt).tan();
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b = if high {
            [norm, -2.0 * norm, norm]
        } else {
            let b0 = k * k * norm;
            [b0, 2.0 * b0, b0]
        };
        let a = [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm];
        Self { b, a, s: [0.0; 2] }
    }

    /// One sample.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s[0];
        self.s[0] = self.b[1] * x - self.a[0] * y + self.s[1];
        self.s[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// A first-order low-pass τy' = x − y (τ = 1/(2π f_c)), discretised exactly for an input
/// that is linear between samples (first-order hold): y_{k+1} = a·y_k + b0·x_{k+1} + b1·x_k
/// with a = e^{−h/τ}, b0 = 1 − (τ/h)(1 − a), b1 = (τ/h)(1 − a) − a. A zero-order-hold
/// discretisation of the sampled signal would lag the continuous sensor by h/2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrder {
    a: f64,
    b0: f64,
    b1: f64,
    y: f64,
    x_prev: f64,
    started: bool,
}

impl FirstOrder {
    /// Bandwidth `fc` Hz at sample period `dt`.
    pub fn new(fc: f64, dt: f64) -> Self {
        let [a, b0, b1] = first_order_coeffs(dt, 1.0 / (2.0 * PI * fc));
        Self {
            a,
            b0,
            b1,
            y: 0.0,
            x_prev: 0.0,
            started: false,
        }
    }

    /// One sample (starts at the first input, no start-up transient).
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        if !self.started {
            self.started = true;
            self.y = x;
            self.x_prev = x;
            return x;
        }
        self.y = self.a * self.y + self.b0 * x + self.b1 * self.x_prev;
        self.x_prev = x;
        self.y
    }
}

/// One exact step of the first-order lag τẏ = u − y over `h` s, the input linear from `u0`
/// to `u1` over the step (first-order hold, the input the replay applies between samples):
/// y₁ = e·y₀ + u₁ − e·u₀ − τ·s·(1 − e), e = e^{−h/τ}, s = (u₁ − u₀)/h. A ramp is followed
/// exactly τ late and a constant exactly, at any h/τ (τ → 0: y₁ = u₁). [`FirstOrder`] is the
/// same step, its coefficients computed once for a uniform h; this one takes any h (the
/// effect library's lag and low-pass, `diagnose::effects`).
///
/// Before, the library's lag and low-pass held the interval's end value over it,
/// y₁ = e·y₀ + (1 − e)·u₁: a ramp then lags by e·h/(1 − e) instead of τ, about τ − h/2 for
/// τ ≫ h and almost nothing for τ ≲ h/2 (0.16 ms instead of 0.5 ms at 1 kHz), so the fitted τ
/// and f_c were biased, and more so the faster the lag or the higher the corner.
pub fn first_order_step(y0: f64, u0: f64, u1: f64, h: f64, tau: f64) -> f64 {
    if h.is_nan() || h <= 0.0 {
        return y0;
    }
    let [a, b0, b1] = first_order_coeffs(h, tau);
    a * y0 + b0 * u1 + b1 * u0
}

/// Coefficients [a, b0, b1] of the exact first-order-hold step y₁ = a·y₀ + b0·u₁ + b1·u₀ of
/// τẏ = u − y over h > 0: a = e^{−h/τ}, b0 = 1 − r, b1 = r − a, r = (τ/h)(1 − a); τ → 0 is
/// y₁ = u₁.
fn first_order_coeffs(h: f64, tau: f64) -> [f64; 3] {
    if tau <= 1e-9 * h {
        return [0.0, 1.0, 0.0];
    }
    let a = (-h / tau).exp();
    let r = tau / h * -(-h / tau).exp_m1();
    [a, 1.0 - r, r - a]
}

/// Band-pass [lo, hi] Hz as a cascade of two Butterworth high-passes and two low-passes
/// (fourth order each side); `lo = 0` omits the high-pass, `hi ≥ Nyquist` the low-pass.
/// Run forward and backward (zero phase).
pub fn bandpass(x: &[f64], dt: f64, lo: f64, hi: f64) -> Vec<f64> {
    let nyq = 0.5 / dt;
    let pass = |x: &mut Vec<f64>| {
        let mut sections = Vec::new();
        if lo > 0.0 {
            sections.push(Biquad::highpass(lo, dt));
        }
        if hi < 0.98 * nyq {
            sections.push(Biquad::lowpass(hi, dt));
        }
        for s in sections.iter_mut() {
            for v in x.iter_mut() {
                *v = s.step(*v);
            }
        }
    };
    let mut y = x.to_vec();
    pass(&mut y);
    y.reverse();
    pass(&mut y);
    y.reverse();
    y
}

/// Noise gain of [`bandpass`]: output variance per unit input variance of white noise
/// (Σ h² of the impulse response, measured numerically).
pub fn bandpass_noise_gain(dt: f64, lo: f64, hi: f64) -> f64 {
    let n = 8192;
    let mut imp = vec![0.0; n];
    imp[n / 2] = 1.0;
    bandpass(&imp, dt, lo, hi).iter().map(|v| v * v).sum()
}

/// Running integral ∫x dt from the first sample by the trapezoid rule (0 there); as long as
/// the shorter of `t` and `x`.
pub fn cumulative_trapezoid(t: &[f64], x: &[f64]) -> Vec<f64> {
    let n = t.len().min(x.len());
    let mut out = vec![0.0; n];
    for i in 1..n {
        out[i] = out[i - 1] + 0.5 * (x[i] + x[i - 1]) * (t[i] - t[i - 1]);
    }
    out
}

/// Natural cubic spline through (`t`, `y`): its second derivatives at the knots (0 at both
/// ends), by the tridiagonal (Thomas) solve of the continuity of the first derivative. `t`
/// strictly increasing, `y` as long; None otherwise or with fewer than 2 knots or a
/// non-finite value. Evaluate with [`spline_at`].
pub fn natural_spline(t: &[f64], y: &[f64]) -> Option<Vec<f64>> {
    let n = t.len();
    if n < 2 || y.len() != n || t.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    if t.windows(2).any(|w| w[1] <= w[0]) {
        return None;
    }
    let mut m = vec![0.0; n];
    if n == 2 {
        return Some(m);
    }
    // Rows i = 1..n-1: h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = r[i].
    let h = |i: usize| t[i + 1] - t[i];
    let slope = |i: usize| (y[i + 1] - y[i]) / h(i);
    let mut c_prime = vec![0.0; n];
    let mut d_prime = vec![0.0; n];
    for i in 1..n - 1 {
        let (a, b, c) = (h(i - 1), 2.0 * (h(i - 1) + h(i)), h(i));
        let r = 6.0 * (slope(i) - slope(i - 1));
        let den = b - a * c_prime[i - 1];
        c_prime[i] = c / den;
        d_prime[i] = (r - a * d_prime[i - 1]) / den;
    }
    for i in (1..n - 1).rev() {
        m[i] = d_prime[i] - c_prime[i] * m[i + 1];
    }
    Some(m)
}

/// The natural cubic spline of [`natural_spline`] (second derivatives `m`) on knot interval
/// `i` ([t[i], t[i+1]]) at t[i] + `u`·(t[i+1] − t[i]), u ∈ [0, 1].
pub fn spline_at(t: &[f64], y: &[f64], m: &[f64], i: usize, u: f64) -> f64 {
    let h = t[i + 1] - t[i];
    let (a, b) = (1.0 - u, u);
    a * y[i] + b * y[i + 1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * h * h / 6.0
}

/// Mean of a slice (0 for empty).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// Sum of squares.
pub fn energy(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// Normalised autocorrelation at lags 0..=max_lag.
pub fn autocorr(x: &[f64], max_lag: usize) -> Vec<f64> {
    let m = mean(x);
    let d: Vec<f64> = x.iter().map(|v| v - m).collect();
    let e0 = energy(&d).max(1e-300);
    (0..=max_lag.min(d.len().saturating_sub(1)))
        .map(|k| {
            d[..d.len() - k]
                .iter()
                .zip(&d[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / e0
        })
        .collect()
}

/// Ljung–Box statistic Q over lags 1..=h, and its approximate p-value (χ²_h, Wilson–Hilferty).
pub fn ljung_box(x: &[f64], h: usize) -> (f64, f64) {
    let n = x.len() as f64;
    let r = autocorr(x, h);
    let q: f64 = (1..r.len())
        .map(|k| r[k] * r[k] / (n - k as f64))
        .sum::<f64>()
        * n
        * (n + 2.0);
    (q, chi2_sf(q, h as f64))
}

/// Survival function of χ²_k at q (Wilson–Hilferty normal approximation).
pub fn chi2_sf(q: f64, k: f64) -> f64 {
    if k <= 0.0 {
        return 1.0;
    }
    let z = ((q / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    0.5 * erfc(z / 2f64.sqrt())
}

/// Complementary error function (Numerical Recipes erfcc, |error| < 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Largest |normalised cross-correlation| of x and y over lags −max..=max, and its lag
/// (samples; positive when y lags x).
pub fn max_xcorr(x: &[f64], y: &[f64], max_lag: usize) -> (f64, isize) {
    let n = x.len().min(y.len());
    let (mx, my) = (mean(&x[..n]), mean(&y[..n]));
    let dx: Vec<f64> = x[..n].iter().map(|v| v - mx).collect();
    let dy: Vec<f64> = y[..n].iter().map(|v| v - my).collect();
    let norm = (energy(&dx) * energy(&dy)).sqrt().max(1e-300);
    let mut best = (0.0f64, 0isize);
    let ml = max_lag.min(n.saturating_sub(2)) as isize;
    for lag in -ml..=ml {
        let mut s = 0.0;
        for i in 0..n {
            let j = i as isize + lag;
            if j >= 0 && (j as usize) < n {
                s += dx[i] * dy[j as usize];
            }
        }
        let r = s / norm;
        if r.abs() > best.0.abs() {
            best = (r, lag);
        }
    }
    best
}

/// Welch PSD (Hann, 50 % overlap, one-sided, units²/Hz) with segments of `nseg` samples
/// (a power of two not needed: plain DFT on the few frequencies of interest is avoided by
/// computing the full DFT with a radix-2 FFT after zero-padding to a power of two).
pub fn welch_psd(x: &[f64], dt: f64, nseg: usize) -> (Vec<f64>, Vec<f64>) {
    let nseg = nseg
        .min(x.len())
        .next_power_of_two()
        .min(x.len().next_power_of_two());
    let nseg = if nseg > x.len() { nseg / 2 } else { nseg }.max(8);
    if x.len() < nseg {
        return (vec![], vec![]);
    }
    let w: Vec<f64> = (0..nseg)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / nseg as f64).cos())
        .collect();
    let wss: f64 = w.iter().map(|v| v * v).sum();
    let step = nseg / 2;
    let mut psd = vec![0.0; nseg / 2 + 1];
    let mut count = 0;
    let mut start = 0;
    while start + nseg <= x.len() {
        let seg = &x[start..start + nseg];
        let m = mean(seg);
        let mut re: Vec<f64> = seg.iter().zip(&w).map(|(v, w)| (v - m) * w).collect();
        let mut im = vec![0.0; nseg];
        fft(&mut re, &mut im);
        for k in 0..=nseg / 2 {
            let p = re[k] * re[k] + im[k] * im[k];
            psd[k] += p * if k == 0 || k == nseg / 2 { 1.0 } else { 2.0 };
        }
        count += 1;
        start += step;
    }
    let scale = dt / (wss * count as f64);
    let f: Vec<f64> = (0..=nseg / 2)
        .map(|k| k as f64 / (nseg as f64 * dt))
        .collect();
    (f, psd.into_iter().map(|p| p * scale).collect())
}

/// In-place radix-2 FFT (length a power of two).
pub fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    assert!(n.is_power_of_two() && im.len() == n);
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = -2.0 * PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (ang * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * c - im[b] * s;
                let ti = re[b] * s + im[b] * c;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len <<= 1;
    }
}

/// Linear interpolation of (t, x) at `tq` (clamped at the ends); `hint` speeds up monotone queries.
#[inline]
pub fn interp(t: &[f64], x: &[f64], tq: f64, hint: &mut usize) -> f64 {
    let n = t.len();
    if n == 0 {
        return 0.0;
    }
    if tq <= t[0] {
        return x[0];
    }
    if tq >= t[n - 1] {
        return x[n - 1];
    }
    let i = bracket(t, tq, hint);
    let u = (tq - t[i]) / (t[i + 1] - t[i]);
    x[i] + u * (x[i + 1] - x[i])
}

/// The interval `i` with t[i] ≤ `tq` < t[i + 1] (clamped to the first and last), searched from
/// `hint` and left there (sequential queries cost O(1) each); `t` increasing, at least two
/// samples.
pub fn bracket(t: &[f64], tq: f64, hint: &mut usize) -> usize {
    let n = t.len();
    let mut i = (*hint).min(n - 2);
    while i > 0 && t[i] > tq {
        i -= 1;
    }
    while i + 2 < n && t[i + 1] <= tq {
        i += 1;
    }
    *hint = i;
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_natural_spline_is_exact_on_lines_and_recovers_a_sine_far_better_than_chords() {
        // A line (uneven knots) is its own natural spline: second derivatives 0.
        let t = [0.0, 0.3, 1.0, 1.2, 2.5];
        let y: Vec<f64> = t.iter().map(|&t| 2.0 - 0.7 * t).collect();
        let m = natural_spline(&t, &y).unwrap();
        assert!(m.iter().all(|v| v.abs() < 1e-12), "{m:?}");
        assert!((spline_at(&t, &y, &m, 2, 0.25) - (2.0 - 0.7 * 1.05)).abs() < 1e-12);
        // Through the knots, and for a sine at 0.155 of the sampling rate (the top of a
        // 1 kHz run's tyre-belt band) between them: a chord loses (1 - sinc²) ≈ 8 % of the
        // amplitude at mid-interval; the natural spline's error is below 0.5 % of it away
        // from the free ends (a cardinal cubic spline's response is flat to O((f/fs)^4)).
        let fs = 1000.0;
        let f = 155.0;
        let t: Vec<f64> = (0..400).map(|k| k as f64 / fs).collect();
        let sine = |t: f64| (2.0 * std::f64::consts::PI * f * t + 0.3).sin();
        let y: Vec<f64> = t.iter().map(|&t| sine(t)).collect();
        let m = natural_spline(&t, &y).unwrap();
        let (mut e_spline, mut e_chord) = (0.0_f64, 0.0_f64);
        for i in 50..350 {
            assert!((spline_at(&t, &y, &m, i, 0.0) - y[i]).abs() < 1e-12);
            for u in [0.25, 0.5, 0.75] {
                let exact = sine(t[i] + u / fs);
                e_spline = e_spline.max((spline_at(&t, &y, &m, i, u) - exact).abs());
                e_chord = e_chord.max((y[i] + u * (y[i + 1] - y[i]) - exact).abs());
            }
        }
        assert!(e_spline < 0.005, "spline max error {e_spline}");
        assert!(e_chord > 0.05, "chord max error {e_chord}");
        // Refused: unsorted knots, a non-finite value, lengths that differ.
        assert!(natural_spline(&[0.0, 1.0, 1.0], &[0.0, 1.0, 2.0]).is_none());
        assert!(natural_spline(&[0.0, 1.0], &[0.0, f64::NAN]).is_none());
        assert!(natural_spline(&[0.0, 1.0], &[0.0]).is_none());
    }

    #[test]
    fn the_cumulative_trapezoid_is_exact_on_a_line_and_uneven_steps() {
        // ∫(2 + 3t) dt = 2t + 1.5t², exact for the trapezoid rule on a linear integrand.
        let t = [0.0, 0.1, 0.25, 0.3, 0.7];
        let x: Vec<f64> = t.iter().map(|t| 2.0 + 3.0 * t).collect();
        let s = cumulative_trapezoid(&t, &x);
        assert_eq!(s.len(), t.len());
        for (ti, si) in t.iter().zip(&s) {
            assert!(
                (si - (2.0 * ti + 1.5 * ti * ti)).abs() < 1e-14,
                "{si} at {ti}"
            );
        }
        assert_eq!(cumulative_trapezoid(&t, &x[..2]).len(), 2);
        assert!(cumulative_trapezoid(&[], &[]).is_empty());
    }

    #[test]
    fn bandpass_keeps_in_band_and_rejects_out_of_band() {
        let dt = 1e-3;
        let s = |f: f64| -> Vec<f64> {
            (0..4000)
                .map(|i| (2.0 * PI * f * i as f64 * dt).sin())
                .collect()
        };
        let inb = bandpass(&s(15.0), dt, 8.0, 30.0);
        let out = bandpass(&s(100.0), dt, 8.0, 30.0);
        let r_in = energy(&inb[500..3500]) / energy(&s(15.0)[500..3500]);
        let r_out = energy(&out[500..3500]) / energy(&s(100.0)[500..3500]);
        assert!(r_in > 0.7 && r_out < 1e-3, "{r_in} {r_out}");
    }

    #[test]
    fn welch_of_white_noise_is_flat_at_sigma2_times_2dt() {
        let mut rng = crate::road::SplitMix64::new(3);
        let x: Vec<f64> = (0..16384).map(|_| rng.next_f64() - 0.5).collect();
        let (_, p) = welch_psd(&x, 1e-3, 512);
        let level = mean(&p[10..250]);
        let expected = (1.0 / 12.0) * 2.0 * 1e-3;
        assert!((level / expected - 1.0).abs() < 0.1, "{level} {expected}");
    }

    #[test]
    fn xcorr_finds_the_lag() {
        let x: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 101) as f64).collect();
        let y: Vec<f64> = (0..1000)
            .map(|i| if i >= 5 { x[i - 5] } else { 0.0 })
            .collect();
        let (r, lag) = max_xcorr(&x, &y, 20);
        assert_eq!(lag, 5);
        assert!(r > 0.9);
    }
}
