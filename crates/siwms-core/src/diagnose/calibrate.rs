//! # Bounded, regularised nominal calibration (argmin trust region, Gauss–Newton Hessian)
//!
//! The unknowns are log-factors θ_j = ln(p_j / p_j,nominal), mapped through
//! θ = b·tanh(φ/b) so that every factor stays within [e^−b, e^b] (bounds), with a Gaussian
//! prior θ ~ N(0, σ_prior²) appended to the residuals (regularisation). argmin's trust-region
//! method with the Steihaug subproblem minimises ½‖r(φ)‖², with the gradient Jᵀr and the
//! Gauss–Newton Hessian JᵀJ from a forward-difference Jacobian. The covariance at the optimum
//! is s²·(JᵀJ)⁻¹ with s² = SSE/(n − p), inflated by the effective-sample-size factor
//! (1 + 2Σρ_k) of the residual autocorrelation (the residuals are not white).

#[cfg(feature = "calibrate")]
use std::sync::Mutex;

#[cfg(feature = "calibrate")]
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, Hessian, State};
#[cfg(feature = "calibrate")]
use argmin::solver::trustregion::{Steihaug, TrustRegion};
#[cfg(feature = "calibrate")]
use nalgebra::DMatrix;

use crate::{Error, Result};

/// Residual function of the calibration: whitened data residuals at θ.
#[cfg(not(feature = "calibrate"))]
type ResidualFn<'a> = dyn Fn(&[f64]) -> Result<Vec<f64>> + Sync + 'a;

/// Without the `calibrate` feature (argmin) there is no calibration.
#[cfg(not(feature = "calibrate"))]
pub fn calibrate(_f: &ResidualFn<'_>, _n_params: usize, _opts: &CalOptions) -> Result<CalResult> {
    Err(Error::InvalidInput {
        name: "calibration".into(),
        message: "siwms-core was built without the `calibrate` feature (argmin)".into(),
    })
}

/// Without the `calibrate` feature (argmin) there is no calibration.
#[cfg(not(feature = "calibrate"))]
pub fn calibrate_spec(
    _f: &ResidualFn<'_>,
    _specs: &[CalSpec],
    _opts: &CalOptions,
) -> Result<CalResult> {
    calibrate(_f, 0, _opts)
}

/// Calibration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalOptions {
    /// Bound b on |ln factor|.
    pub bound: f64,
    /// Prior standard deviation of ln factor.
    pub prior_sigma: f64,
    /// Forward-difference step in φ.
    pub fd_step: f64,
    /// Trust-region iterations.
    pub max_iters: u64,
    /// Cost evaluations of the derivative-free polish after the trust region ([`polish`]);
    /// 0 skips it.
    pub polish_evals: usize,
}

impl Default for CalOptions {
    fn default() -> Self {
        Self {
            bound: 0.5,
            prior_sigma: 0.25,
            fd_step: 2e-3,
            max_iters: 30,
            polish_evals: 0,
        }
    }
}

/// Half-width in θ of an unknown held at its value ([`CalSpec::held`]): 10⁻⁶, a relative
/// change of 10⁻⁶ for a log-scaled parameter (large enough that its forward-difference step,
/// 1/250 of it, stays above the replay's round-off).
pub const HELD_HALF_WIDTH: f64 = 1e-6;

/// One unknown of a general calibration: θ = centre + bound·tanh(φ/bound), prior
/// θ ~ N(centre, prior_sigma²), search started at `start`; or, when `periodic`, an angle θ =
/// centre + φ with no bound (the model is periodic in it; a tanh bound would freeze an angle
/// started near ±bound: at 0.98·bound its dθ/dφ is 0.04).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalSpec {
    /// Centre of the bounds and of the prior.
    pub center: f64,
    /// Half-width of the bounds.
    pub bound: f64,
    /// Prior standard deviation.
    pub prior_sigma: f64,
    /// Starting value (inside the bounds).
    pub start: f64,
    /// An angle: unbounded, `bound` is its half-period (the polish's step scale).
    pub periodic: bool,
}

impl CalSpec {
    /// A log-factor of the default calibration: centre 0, `opts.bound`, `opts.prior_sigma`.
    pub fn log_factor(opts: &CalOptions) -> Self {
        Self {
            center: 0.0,
            bound: opts.bound,
            prior_sigma: opts.prior_sigma,
            start: 0.0,
            periodic: false,
        }
    }

    /// The same unknown held at its start: centred there with a half-width of
    /// [`HELD_HALF_WIDTH`], so that θ cannot leave it (the fit keeps the column; its prior
    /// residual stays zero).
    pub fn held(self) -> Self {
        Self {
            center: self.start,
            bound: HELD_HALF_WIDTH,
            periodic: false,
            ..self
        }
    }

    /// θ of the search coordinate φ.
    #[inline]
    pub fn theta_of(&self, phi: f64) -> f64 {
        if self.periodic {
            self.center + phi
        } else {
            self.center + self.bound * (phi / self.bound).tanh()
        }
    }

    /// The search coordinate φ of θ (inside 0.98 of the bounds).
    pub fn phi_of(&self, theta: f64) -> f64 {
        if self.periodic {
            theta - self.center
        } else {
            let u = ((theta - self.center) / self.bound).clamp(-0.98, 0.98);
            self.bound * u.atanh()
        }
    }

    /// dθ/dφ at φ.
    pub fn dtheta_dphi(&self, phi: f64) -> f64 {
        if self.periodic {
            1.0
        } else {
            1.0 - (phi / self.bound).tanh().powi(2)
        }
    }

    /// Forward-difference step in φ: `base`, but at most 1/250 of the half-width of a bounded
    /// unknown. A log-factor (half-width ≥ 0.5) keeps `base`; a linear one in seconds does not
    /// take a step of `base` seconds: 2 ms on a brake dead time of 0–40 ms, 0.7 ms on a
    /// tone-ring latency of 0–10 ms whose truth was 0.2 ms (seed-2039 c006: the latency stayed
    /// at its start).
    pub fn fd_step(&self, base: f64) -> f64 {
        if self.periodic {
            base
        } else {
            base.min(self.bound / 250.0)
        }
    }

    /// Step scale of the derivative-free polish: the prior σ, or the half-period of an angle.
    pub fn step_scale(&self) -> f64 {
        if self.periodic {
            self.bound
        } else {
            self.prior_sigma
        }
    }
}

/// Result of the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CalResult {
    /// Estimated unknowns θ (log-factors for the default calibration).
    pub theta: Vec<f64>,
    /// Data residuals at the optimum.
    pub residual: Vec<f64>,
    /// Jacobian of the data residuals with respect to θ at the optimum (rows: data).
    #[cfg(feature = "calibrate")]
    pub jacobian: DMatrix<f64>,
    /// Estimated factors p/p_nominal.
    pub factors: Vec<f64>,
    /// 1σ of ln factor (≈ relative 1σ of the factor).
    pub sigma_log: Vec<f64>,
    /// Correlation matrix of the ln factors.
    pub correlation: Vec<Vec<f64>>,
    /// Cost ½‖r‖² before and after.
    pub cost_before: f64,
    /// Cost after.
    pub cost_after: f64,
    /// Cost where the trust region stopped, before the [`polish`] (equal to `cost_after`
    /// without one, or when it found nothing better).
    pub cost_gradient: f64,
    /// Residual evaluations used.
    pub n_evals: usize,
    /// Effective-sample-size inflation applied to the covariance.
    pub inflation: f64,
}

#[cfg(feature = "calibrate")]
/// (φ, r(φ), J(φ)) of the last Jacobian.
type JacCache = (Vec<f64>, Vec<f64>, DMatrix<f64>);

#[cfg(feature = "calibrate")]
type ResidualFn<'a> = dyn Fn(&[f64]) -> Result<Vec<f64>> + Sync + 'a;

#[cfg(feature = "calibrate")]
struct Problem<'a> {
    f: &'a ResidualFn<'a>,
    opts: CalOptions,
    specs: Vec<CalSpec>,
    n_data: Mutex<usize>,
    evals: Mutex<usize>,
    cache: Mutex<Option<JacCache>>,
}

#[cfg(feature = "calibrate")]
impl Problem<'_> {
    fn theta(&self, phi: &[f64]) -> Vec<f64> {
        phi.iter()
            .zip(&self.specs)
            .map(|(p, s)| s.theta_of(*p))
            .collect()
    }

    /// Data residuals and prior residuals at φ.
    fn residuals(&self, phi: &[f64]) -> Result<Vec<f64>> {
        let th = self.theta(phi);
        let mut r = (self.f)(&th)?;
        *self.n_data.lock().expect("lock") = r.len();
        *self.evals.lock().expect("lock") += 1;
        r.extend(
            th.iter()
                .zip(&self.specs)
                .map(|(t, s)| (t - s.center) / s.prior_sigma),
        );
        Ok(r)
    }

    fn jac(&self, phi: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>)> {
        if let Some((p, r, j)) = self.cache.lock().expect("lock").as_ref() {
            if p == phi {
                return Ok((r.clone(), j.clone()));
            }
        }
        let r0 = self.residuals(phi)?;
        let m = r0.len();
        let mut j = DMatrix::zeros(m, phi.len());
        for k in 0..phi.len() {
            let h = self.specs[k].fd_step(self.opts.fd_step);
            let mut p = phi.to_vec();
            p[k] += h;
            let r1 = self.residuals(&p)?;
            for i in 0..m {
                j[(i, k)] = (r1[i] - r0[i]) / h;
            }
        }
        *self.cache.lock().expect("lock") = Some((phi.to_vec(), r0.clone(), j.clone()));
        Ok((r0, j))
    }
}

#[cfg(feature = "calibrate")]
fn to_argmin(e: Error) -> ArgminError {
    ArgminError::msg(e.to_string())
}

#[cfg(feature = "calibrate")]
struct Wrap<'b, 'a>(&'b Problem<'a>);

#[cfg(feature = "calibrate")]
impl CostFunction for Wrap<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> core::result::Result<f64, ArgminError> {
        // A trial point where the model fails (a replay that diverges) is a rejected step,
        // not the end of the fit: the trust region shrinks and tries a shorter one.
        Ok(match self.0.residuals(p) {
            Ok(r) => 0.5 * r.iter().map(|v| v * v).sum::<f64>(),
            Err(_) => f64::MAX,
        })
    }
}

#[cfg(feature = "calibrate")]
impl Gradient for Wrap<'_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> core::result::Result<Vec<f64>, ArgminError> {
        let (r, j) = self.0.jac(p).map_err(to_argmin)?;
        let g = j.transpose() * nalgebra::DVector::from_vec(r);
        Ok(g.iter().copied().collect())
    }
}

#[cfg(feature = "calibrate")]
impl Hessian for Wrap<'_, '_> {
    type Param = Vec<f64>;
    type Hessian = Vec<Vec<f64>>;
    fn hessian(&self, p: &Vec<f64>) -> core::result::Result<Vec<Vec<f64>>, ArgminError> {
        let (_, j) = self.0.jac(p).map_err(to_argmin)?;
        let h = j.transpose() * &j;
        Ok((0..h.nrows())
            .map(|i| (0..h.ncols()).map(|k| h[(i, k)]).collect())
            .collect())
    }
}

#[cfg(feature = "calibrate")]
/// Calibrates `n_params` log-factors: `f(θ)` returns the whitened data residuals.
pub fn calibrate(f: &ResidualFn<'_>, n_params: usize, opts: &CalOptions) -> Result<CalResult> {
    calibrate_spec(f, &vec![CalSpec::log_factor(opts); n_params], opts)
}

#[cfg(feature = "calibrate")]
/// Calibrates general bounded unknowns (`specs`): `f(θ)` returns the whitened data residuals.
pub fn calibrate_spec(
    f: &ResidualFn<'_>,
    specs: &[CalSpec],
    opts: &CalOptions,
) -> Result<CalResult> {
    let n_params = specs.len();
    let prob = Problem {
        f,
        opts: *opts,
        specs: specs.to_vec(),
        n_data: Mutex::new(0),
        evals: Mutex::new(0),
        cache: Mutex::new(None),
    };
    let p0: Vec<f64> = specs.iter().map(|s| s.phi_of(s.start)).collect();
    // At the start a failing model is an error (nothing to improve on).
    let cost_before = prob.residuals(&p0).map_err(|e| Error::InvalidInput {
        name: "calibration".into(),
        message: format!("the model fails at the starting point: {e}"),
    })?;
    let cost_before = 0.5 * cost_before.iter().map(|v| v * v).sum::<f64>();
    let solver = TrustRegion::new(Steihaug::new().with_max_iters(20))
        .with_radius(0.1)
        .and_then(|s| s.with_max_radius(1.0))
        .map_err(|e| Error::InvalidInput {
            name: "calibration".into(),
            message: e.to_string(),
        })?;
    let res = Executor::new(Wrap(&prob), solver)
        .configure(|s| s.param(p0.clone()).max_iters(opts.max_iters))
        .run()
        .map_err(|e| Error::InvalidInput {
            name: "calibration".into(),
            message: format!("the optimiser failed: {e}"),
        })?;
    // The trust region's best point and its cost (the start's when it found none better).
    let (phi, cost_gradient) = match res.state().get_best_param() {
        Some(p) => (p.clone(), res.state().get_best_cost()),
        None => (p0.clone(), cost_before),
    };
    let (phi, cost_after) = if opts.polish_evals > 0 && cost_gradient.is_finite() {
        let scale: Vec<f64> = specs.iter().map(CalSpec::step_scale).collect();
        let cost = |p: &[f64]| Wrap(&prob).cost(&p.to_vec()).ok().filter(|c| c.is_finite());
        let (p, c, _) = polish(&cost, phi, cost_gradient, &scale, opts.polish_evals);
        (p, c)
    } else {
        (phi, cost_gradient)
    };
    let theta = prob.theta(&phi);
    // Covariance at the optimum, in θ (Jacobian wrt θ = J_φ / (dθ/dφ)).
    let (r, j_phi) = prob.jac(&phi)?;
    let mut j = j_phi.clone();
    for k in 0..n_params {
        let d = specs[k].dtheta_dphi(phi[k]);
        for i in 0..j.nrows() {
            j[(i, k)] /= d.max(1e-6);
        }
    }
    let n_data = *prob.n_data.lock().expect("lock");
    let sse: f64 = r[..n_data].iter().map(|v| v * v).sum();
    let dof = (n_data as f64 - n_params as f64).max(1.0);
    let s2 = sse / dof;
    let inflation = ess_inflation(&r[..n_data]);
    let jtj = j.transpose() * &j;
    let jacobian = j.rows(0, n_data).into_owned();
    let cov = jtj
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_diagonal_element(n_params, n_params, 1e6))
        * (s2 * inflation);
    let sigma: Vec<f64> = (0..n_params).map(|k| cov[(k, k)].max(0.0).sqrt()).collect();
    let correlation = (0..n_params)
        .map(|i| {
            (0..n_params)
                .map(|k| cov[(i, k)] / (sigma[i] * sigma[k]).max(1e-300))
                .collect()
        })
        .collect();
    let n_evals = *prob.evals.lock().expect("lock");
    Ok(CalResult {
        factors: theta.iter().map(|t| t.exp()).collect(),
        theta: theta.clone(),
        residual: r[..n_data].to_vec(),
        jacobian,
        sigma_log: sigma,
        correlation,
        cost_before,
        cost_after,
        cost_gradient,
        n_evals,
        inflation,
    })
}

/// Step sizes of the [`polish`], in units of each unknown's prior σ: 16 % of it down to 1 %.
pub const POLISH_STEPS: [f64; 5] = [0.16, 0.08, 0.04, 0.02, 0.01];

/// Derivative-free polish of a minimum found by the trust region: the pattern search of
/// Hooke and Jeeves from `x0` (cost `c0`). An exploratory sweep polls every coordinate by
/// ± step·`scale[k]` (the last successful sign first) and keeps each better point; after a
/// sweep that moved, the pattern move jumps on by the same displacement and explores there,
/// and keeps jumping while that pays (so that a valley no axis follows is walked at a growing
/// pace). When a sweep finds nothing the step is halved, through [`POLISH_STEPS`]. At most
/// `max_evals` evaluations of `cost` (`None`: the model failed there, a rejected point).
/// Returns the best point, its cost (never above `c0`) and the evaluations used.
///
/// Why: the braking replay's cost is rugged on a scale finer than the forward-difference
/// step. Near the peak of the tyre's slip curve a 0.3 % change of the friction or of the
/// sprung mass decides whether a replay window's wheel runs away, and the cost jumps by a
/// factor of two or three. A gradient taken there points anywhere, and the trust region stops
/// on a shelf of that roughness. On seed-2038 c002 it stopped at 7× the cost of the truth's
/// parameters, on a broad slope that steps of a few per cent follow (docs/diagnosis.md §4).
pub fn polish(
    cost: &dyn Fn(&[f64]) -> Option<f64>,
    x0: Vec<f64>,
    c0: f64,
    scale: &[f64],
    max_evals: usize,
) -> (Vec<f64>, f64, usize) {
    let mut evals = 0usize;
    // Direction of the last success on each axis: polled first.
    let mut sign = vec![1.0; x0.len()];
    let eval = |x: &[f64], evals: &mut usize| -> Option<f64> {
        if *evals >= max_evals {
            return None;
        }
        *evals += 1;
        cost(x).filter(|c| c.is_finite())
    };
    // One exploratory sweep around (z, cz); returns the point it ends at and its cost.
    let mut explore = |mut z: Vec<f64>, mut cz: f64, step: f64, evals: &mut usize| {
        for k in 0..z.len() {
            for s in [sign[k], -sign[k]] {
                let mut y = z.clone();
                y[k] += s * step * scale[k];
                if let Some(cy) = eval(&y, evals).filter(|cy| *cy < cz) {
                    (z, cz, sign[k]) = (y, cy, s);
                    break;
                }
            }
        }
        (z, cz)
    };
    let (mut base, mut cb) = (x0, c0);
    for step in POLISH_STEPS {
        loop {
            let (mut x, mut cx) = explore(base.clone(), cb, step, &mut evals);
            if cx >= cb {
                break;
            }
            // Pattern moves: base → x, on by x − base, explore there.
            loop {
                let p: Vec<f64> = x.iter().zip(&base).map(|(a, b)| 2.0 * a - b).collect();
                (base, cb) = (x.clone(), cx);
                let cp = eval(&p, &mut evals).unwrap_or(f64::INFINITY);
                let (y, cy) = explore(p, cp, step, &mut evals);
                if cy < cb {
                    (x, cx) = (y, cy);
                } else {
                    break;
                }
            }
            if evals >= max_evals {
                return (base, cb, evals);
            }
        }
    }
    (base, cb, evals)
}

/// 1 + 2 Σ_{k≥1} ρ_k over the lags until ρ first drops below 0.05 (at most 200): the variance
/// inflation of a mean of correlated samples.
pub fn ess_inflation(r: &[f64]) -> f64 {
    let rho = super::signal::autocorr(r, 200);
    let mut s = 1.0;
    for v in rho.iter().skip(1) {
        if *v < 0.05 {
            break;
        }
        s += 2.0 * v;
    }
    s
}

#[cfg(feature = "calibrate")]
#[cfg(test)]
mod tests {
    use super::*;

    /// Whitened residuals (σ = 0.01) of y = e^θ·x.
    fn line_residuals(xs: &[f64], ys: &[f64], theta: f64) -> Vec<f64> {
        xs.iter()
            .zip(ys)
            .map(|(x, y)| (y - theta.exp() * x) / 0.01)
            .collect()
    }

    #[test]
    fn recovers_a_linear_model_within_its_uncertainty() {
        // y = a·x with a = e^0.2, noise 0.01; one log-factor.
        let xs: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
        let mut g = crate::diagnose::sensors::Gaussian::new(5);
        let ys: Vec<f64> = xs
            .iter()
            .map(|x| 0.2f64.exp() * x + 0.01 * g.sample())
            .collect();
        let f = |th: &[f64]| -> Result<Vec<f64>> { Ok(line_residuals(&xs, &ys, th[0])) };
        let r = calibrate(&f, 1, &CalOptions::default()).unwrap();
        let err = r.factors[0].ln() - 0.2;
        assert!(err.abs() < 3.0 * r.sigma_log[0], "{err} {}", r.sigma_log[0]);
        assert!(r.sigma_log[0] < 0.01);
    }

    #[test]
    fn an_angle_crosses_its_half_period_where_a_bounded_one_freezes() {
        // y = sin(ωt + θ*), θ* = 3.0 rad, fitted from θ = −3.0 (0.28 rad away across ±π).
        let ts: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let truth = 3.0;
        let f = |th: &[f64]| -> Result<Vec<f64>> {
            Ok(ts
                .iter()
                .map(|t| ((6.0 * t + truth).sin() - (6.0 * t + th[0]).sin()) / 0.01)
                .collect())
        };
        let spec = |periodic: bool| CalSpec {
            center: 0.0,
            bound: core::f64::consts::PI,
            prior_sigma: if periodic {
                100.0
            } else {
                core::f64::consts::PI
            },
            start: -3.0,
            periodic,
        };
        let opts = CalOptions::default();
        let r = calibrate_spec(&f, &[spec(true)], &opts).unwrap();
        let err = (r.theta[0] - truth).rem_euclid(core::f64::consts::TAU);
        let err = err.min(core::f64::consts::TAU - err);
        assert!(err < 1e-4, "angle off by {err} rad (θ = {})", r.theta[0]);
        // The same angle with a tanh bound at ±π cannot pass −π: it ends far from the truth.
        let b = calibrate_spec(&f, &[spec(false)], &opts).unwrap();
        assert!(
            b.theta[0] > -core::f64::consts::PI && b.theta[0] < -2.9,
            "{}",
            b.theta[0]
        );
        // The mapping of a periodic spec is the identity, with unit slope.
        let s = spec(true);
        assert_eq!(
            (s.theta_of(7.0), s.phi_of(7.0), s.dtheta_dphi(7.0)),
            (7.0, 7.0, 1.0)
        );
        assert_eq!(s.step_scale(), core::f64::consts::PI);
    }

    #[test]
    fn a_held_unknown_stays_at_its_start_while_the_others_fit_around_it() {
        // y = a·x + b·x², truth a = 1.5, b = −0.8. Free, both are found; with b held at 0.3
        // (its start), b stays there to within the held half-width and a takes the
        // least-squares value of the constrained problem, a = Σx(y − 0.3x²)/Σx².
        let xs: Vec<f64> = (1..=100).map(|i| i as f64 / 100.0).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 1.5 * x - 0.8 * x * x).collect();
        let f = |th: &[f64]| -> Result<Vec<f64>> {
            Ok(xs
                .iter()
                .zip(&ys)
                .map(|(x, y)| (th[0] * x + th[1] * x * x - y) / 1e-3)
                .collect())
        };
        let spec = |start: f64| CalSpec {
            center: 0.0,
            bound: 5.0,
            prior_sigma: 100.0,
            start,
            periodic: false,
        };
        let opts = CalOptions::default();
        let free = calibrate_spec(&f, &[spec(0.0), spec(0.3)], &opts).unwrap();
        assert!((free.theta[0] - 1.5).abs() < 1e-3, "{:?}", free.theta);
        assert!((free.theta[1] + 0.8).abs() < 1e-3, "{:?}", free.theta);
        let held = calibrate_spec(&f, &[spec(0.0), spec(0.3).held()], &opts).unwrap();
        assert!(
            (held.theta[1] - 0.3).abs() <= HELD_HALF_WIDTH,
            "{:?}",
            held.theta
        );
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| x * (y - 0.3 * x * x)).sum();
        let sxx: f64 = xs.iter().map(|x| x * x).sum();
        assert!((held.theta[0] - sxy / sxx).abs() < 1e-3, "{:?}", held.theta);
    }

    #[test]
    fn a_model_that_fails_beyond_the_optimum_is_a_rejected_step_not_a_failed_fit() {
        // y = a·x, a = e^0.2; the model "diverges" (errors) for θ > 0.25, close beyond the
        // optimum, where a first trust-region step from θ = 0 can land.
        let xs: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 0.2f64.exp() * x).collect();
        let f = |th: &[f64]| -> Result<Vec<f64>> {
            if th[0] > 0.25 {
                return Err(Error::InvalidInput {
                    name: "test".into(),
                    message: "diverged".into(),
                });
            }
            Ok(line_residuals(&xs, &ys, th[0]))
        };
        let r = calibrate(&f, 1, &CalOptions::default()).unwrap();
        assert!(
            (r.factors[0].ln() - 0.2).abs() < 0.01,
            "{}",
            r.factors[0].ln()
        );
        // Failing at the start is an error that says so.
        let g = |_: &[f64]| -> Result<Vec<f64>> {
            Err(Error::InvalidInput {
                name: "test".into(),
                message: "diverged".into(),
            })
        };
        let e = calibrate(&g, 1, &CalOptions::default()).unwrap_err();
        assert!(e.to_string().contains("starting point"), "{e}");
    }

    #[test]
    fn the_polish_crosses_a_rugged_shelf_that_stops_the_trust_region() {
        // y = a·x, a = e^0.2, seen through a staircase: the model only responds to θ in steps
        // of 0.02, so a forward difference of 2e-3 sees a flat cost almost everywhere (as the
        // braking replay's cost is flat-then-jumping on the friction's fine scale). The trust
        // region stops where it starts; the pattern search walks down the stairs.
        let xs: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 0.2f64.exp() * x).collect();
        let f = |th: &[f64]| -> Result<Vec<f64>> {
            Ok(line_residuals(&xs, &ys, (th[0] / 0.02).floor() * 0.02))
        };
        let plain = calibrate(&f, 1, &CalOptions::default()).unwrap();
        assert!(plain.factors[0].ln().abs() < 0.05, "{:?}", plain.factors);
        assert_eq!(plain.cost_gradient, plain.cost_after);
        let opts = CalOptions {
            polish_evals: 64,
            ..CalOptions::default()
        };
        let r = calibrate(&f, 1, &opts).unwrap();
        assert!((r.factors[0].ln() - 0.2).abs() < 0.03, "{:?}", r.factors);
        assert!(
            r.cost_after < 1e-3 * r.cost_gradient,
            "{} {}",
            r.cost_after,
            r.cost_gradient
        );
    }

    #[test]
    fn the_polish_follows_a_diagonal_valley_keeps_its_budget_and_rejects_failed_points() {
        // A narrow valley along x0 = x1 (no axis follows it), minimum at (0.3, 0.3), and a
        // model that fails for x1 > 0.2: the search stops at the wall, never on it.
        let calls = std::cell::Cell::new(0usize);
        let cost = |x: &[f64]| -> Option<f64> {
            calls.set(calls.get() + 1);
            (x[1] <= 0.2).then(|| 100.0 * (x[0] - x[1]).powi(2) + (x[0] + x[1] - 0.6).powi(2))
        };
        let c0 = cost(&[0.0, 0.0]).unwrap();
        calls.set(0);
        let (x, c, evals) = polish(&cost, vec![0.0, 0.0], c0, &[1.0, 1.0], 200);
        assert_eq!(evals, calls.get());
        assert!(evals <= 200);
        // The constrained minimum, on the wall x1 = 0.2, costs 0.0396 (0.11 c0).
        assert!(c < 0.15 * c0, "{c} {c0}");
        assert!(
            x[1] <= 0.2 && x[1] > 0.15 && (x[0] - x[1]).abs() < 0.03,
            "{x:?}"
        );
        // A budget of three evaluations is kept, and the result is never worse than the start.
        calls.set(0);
        let (_, c3, e3) = polish(&cost, vec![0.0, 0.0], c0, &[1.0, 1.0], 3);
        assert_eq!((e3, calls.get()), (3, 3));
        assert!(c3 <= c0);
    }
}
