//! # Sparse regression of a missing force (out-of-library fallback of the diagnosis)
//!
//! Given, per run, an estimate of the extra force an equation of motion needs (the *target*,
//! e.g. m_s·(a_z,meas − a_z,sim) in N) and a library of candidate features built from state
//! signals, find whether a **sparse** combination of features explains the target, and check
//! it on **held-out runs**.
//!
//! * [`build_library`] turns named state signals of one run (deflection δ, its rate δ̇, the
//!   wheel angle θ, inputs u) into candidate columns: δ, δ², δ³, dead zones, δ̇, δ̇|δ̇|,
//!   tanh(δ̇/ε), sin/cos(kθ), delayed inputs u(t − d), products δ·u.
//! * [`Design`] stacks the columns and the target of every run (one [`RunBlock`] per run).
//! * [`stlsq`] is sequentially thresholded least squares (Brunton, Proctor & Kutz, PNAS 2016):
//!   solve a ridge-regularised least-squares problem on the active columns, drop the columns
//!   whose standardised coefficient is below λ, repeat until the support no longer changes.
//! * [`cross_validate`] is grouped (leave-one-run-out, LORO) cross-validation with the choice of
//!   λ **nested** inside each fold, so that the reported held-out R² never saw the held-out run
//!   (neither for the coefficients nor for λ); the final model is refit on all runs.
//! * [`validated`] is the verdict on the held-out numbers.
//!
//! ## Conventions
//!
//! * No intercept and no centring: the target is a residual force whose null value is zero,
//!   so R² is taken **about zero**, R² = 1 − SSE/SST with SST = Σ w·y². A constant column
//!   ("1") can be added to the library when an offset is a plausible missing force.
//! * Standardisation: column j is scaled by its weighted RMS s_j = √(Σ w x_j² / Σ w) and the
//!   target by its RMS s_y (both from the training runs only). The standardised coefficient
//!   ξ_j = β_j·s_j/s_y is the RMS contribution of feature j as a fraction of the target RMS;
//!   λ thresholds |ξ_j|, so it is dimensionless (λ = 0.05: features contributing less than 5 %
//!   of the target RMS are dropped).
//! * Ridge: (X̃ᵀWX̃/Σw + α I) ξ = X̃ᵀWỹ/Σw with α = `ridge` (dimensionless, on the unit-diagonal
//!   Gram matrix). It makes rank-deficient libraries (duplicated or collinear columns) solvable.
//! * Everything works on per-run Gram matrices (XᵀWX, XᵀWy, yᵀWy), so held-out errors are exact
//!   and cheap: SSE = yᵀWy − 2βᵀXᵀWy + βᵀXᵀWXβ on the held-out run.
//!
//! Limits: samples within a run are treated as independent in the fit (they are not; that is
//! why validation is by whole runs, not by samples). The library only sees what its signals
//! carry: a force depending on an unlisted state is at best approximated.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::{Error, Result};

/// One named column: a signal or a candidate feature sampled on a run's time grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Feature {
    /// Human-readable name, e.g. `tanh(delta_dot/0.01)`, `sin(2 theta)`, `u(t-0.010)`.
    pub name: String,
    /// Samples (SI units of whatever the column is).
    pub values: Vec<f64>,
}

impl Feature {
    /// A named column.
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            values,
        }
    }
}

/// Named state signals of one run, uniformly sampled with period `dt` (s).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSignals {
    /// Sample period (s).
    pub dt: f64,
    /// The signals, all of the same length.
    pub signals: Vec<Feature>,
}

impl RunSignals {
    fn get(&self, name: &str) -> Result<&[f64]> {
        self.signals
            .iter()
            .find(|s| s.name == name)
            .map(|s| s.values.as_slice())
            .ok_or_else(|| Error::InvalidInput {
                name: name.to_string(),
                message: format!(
                    "signal not found; the run has: {}",
                    self.signals
                        .iter()
                        .map(|s| s.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }
}

/// Which signals play which role in the library, and the feature parameters.
///
/// Roles left `None` (or empty) contribute no features. Names are only used to find the
/// signals and to name the columns; nothing here knows about the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LibrarySpec {
    /// Displacement-like signal (e.g. suspension deflection δ, m): δ, δ², δ³, dead zones.
    pub displacement: Option<String>,
    /// Rate-like signal (e.g. δ̇, m/s): δ̇, δ̇|δ̇|, tanh(δ̇/ε).
    pub velocity: Option<String>,
    /// Angle signal (e.g. wheel angle θ, rad): sin(kθ), cos(kθ).
    pub angle: Option<String>,
    /// Input signals (e.g. a torque command): u, u(t − d), and δ·u when `products`.
    pub inputs: Vec<String>,
    /// Dead-zone half-widths c (units of the displacement): dz(δ, c) = sign(δ)·max(|δ| − c, 0).
    pub dead_zones: Vec<f64>,
    /// Smoothing widths ε of the Coulomb term tanh(δ̇/ε) (units of the velocity, > 0).
    pub coulomb_eps: Vec<f64>,
    /// Harmonic numbers k of sin(kθ), cos(kθ).
    pub harmonics: Vec<u32>,
    /// Input delays d (s, ≥ 0), rounded to whole samples; u(t − d) holds u(0) for t < d.
    pub delays: Vec<f64>,
    /// Add the products displacement × input.
    pub products: bool,
    /// Add the products input × sin(kθ), input × cos(kθ) for every harmonic k (needs an
    /// angle): a force that the input carries modulated by the angle, e.g. a brake torque with
    /// a ripple per wheel revolution (disc thickness variation, runout).
    pub input_harmonics: bool,
    /// Add a constant column "1" (an offset force).
    pub constant: bool,
}

impl LibrarySpec {
    /// The standard library for the given signal names: dead zones 1, 3 mm, ε = 3, 10, 30 mm/s,
    /// harmonics 1, 2, 3, delays 10 and 30 ms, products (displacement × input and input ×
    /// harmonics) on, no constant.
    pub fn standard(
        displacement: Option<&str>,
        velocity: Option<&str>,
        angle: Option<&str>,
        inputs: &[&str],
    ) -> Self {
        Self {
            displacement: displacement.map(str::to_string),
            velocity: velocity.map(str::to_string),
            angle: angle.map(str::to_string),
            inputs: inputs.iter().map(|s| s.to_string()).collect(),
            dead_zones: vec![0.001, 0.003],
            coulomb_eps: vec![0.003, 0.01, 0.03],
            harmonics: vec![1, 2, 3],
            delays: vec![0.01, 0.03],
            products: true,
            input_harmonics: true,
            constant: false,
        }
    }
}

fn invalid(name: impl Into<String>, message: impl Into<String>) -> Error {
    Error::InvalidInput {
        name: name.into(),
        message: message.into(),
    }
}

fn check_finite(name: &str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(invalid(
            format!("{name}[{i}]"),
            format!("non-finite value {}; clean or mask the series first", x[i]),
        )),
        None => Ok(()),
    }
}

/// The argument of the k-th harmonic of angle `name` in a column name: "theta", "2 theta".
fn harmonic_label(name: &str, k: u32) -> String {
    if k == 1 {
        name.to_string()
    } else {
        format!("{k} {name}")
    }
}

/// Builds the candidate features of one run from its signals (pure; see [`LibrarySpec`]).
///
/// Columns, in order: "1" (when `constant`), δ, δ², δ³, dz(δ, c)…, δ̇, δ̇|δ̇|, tanh(δ̇/ε)…,
/// sin(kθ), cos(kθ)…, then per input u, u(t − d)…, δ·u, u·sin(kθ), u·cos(kθ)…. Errors on a missing signal,
/// mismatched lengths, non-finite samples, a bad `dt`, ε ≤ 0, c < 0 or d < 0.
pub fn build_library(run: &RunSignals, spec: &LibrarySpec) -> Result<Vec<Feature>> {
    if !(run.dt.is_finite() && run.dt > 0.0) {
        return Err(invalid(
            "dt",
            format!("sample period {} must be > 0", run.dt),
        ));
    }
    let n = run.signals.first().map_or(0, |s| s.values.len());
    if n == 0 {
        return Err(invalid("signals", "no samples"));
    }
    for s in &run.signals {
        if s.values.len() != n {
            return Err(invalid(
                s.name.clone(),
                format!("length {} differs from {n}", s.values.len()),
            ));
        }
        check_finite(&s.name, &s.values)?;
    }
    let mut out = Vec::new();
    let map = |x: &[f64], f: &dyn Fn(f64) -> f64| -> Vec<f64> { x.iter().map(|v| f(*v)).collect() };
    if spec.constant {
        out.push(Feature::new("1", vec![1.0; n]));
    }
    let disp = match &spec.displacement {
        Some(name) => Some((name.as_str(), run.get(name)?)),
        None => None,
    };
    if let Some((d, x)) = disp {
        out.push(Feature::new(d, x.to_vec()));
        out.push(Feature::new(format!("{d}^2"), map(x, &|v| v * v)));
        out.push(Feature::new(format!("{d}^3"), map(x, &|v| v * v * v)));
        for &c in &spec.dead_zones {
            if !(c.is_finite() && c >= 0.0) {
                return Err(invalid("dead_zones", format!("half-width {c} must be ≥ 0")));
            }
            out.push(Feature::new(
                format!("dz({d},{c})"),
                map(x, &|v| v.signum() * (v.abs() - c).max(0.0)),
            ));
        }
    }
    if let Some(name) = &spec.velocity {
        let v = run.get(name)?;
        out.push(Feature::new(name.clone(), v.to_vec()));
        out.push(Feature::new(
            format!("{name}*|{name}|"),
            map(v, &|a| a * a.abs()),
        ));
        for &eps in &spec.coulomb_eps {
            if !(eps.is_finite() && eps > 0.0) {
                return Err(invalid("coulomb_eps", format!("width {eps} must be > 0")));
            }
            out.push(Feature::new(
                format!("tanh({name}/{eps})"),
                map(v, &|a| (a / eps).tanh()),
            ));
        }
    }
    if let Some(name) = &spec.angle {
        let th = run.get(name)?;
        for &k in &spec.harmonics {
            let kf = k as f64;
            let lab = harmonic_label(name, k);
            out.push(Feature::new(
                format!("sin({lab})"),
                map(th, &|a| (kf * a).sin()),
            ));
            out.push(Feature::new(
                format!("cos({lab})"),
                map(th, &|a| (kf * a).cos()),
            ));
        }
    }
    for name in &spec.inputs {
        let u = run.get(name)?;
        out.push(Feature::new(name.clone(), u.to_vec()));
        for &d in &spec.delays {
            if !(d.is_finite() && d >= 0.0) {
                return Err(invalid("delays", format!("delay {d} s must be ≥ 0")));
            }
            let k = (d / run.dt).round() as usize;
            let shifted: Vec<f64> = (0..n).map(|i| u[i.saturating_sub(k)]).collect();
            out.push(Feature::new(format!("{name}(t-{d:.3})"), shifted));
        }
        if spec.products {
            if let Some((dn, x)) = disp {
                out.push(Feature::new(
                    format!("{dn}*{name}"),
                    x.iter().zip(u).map(|(a, b)| a * b).collect(),
                ));
            }
        }
        if spec.input_harmonics {
            if let Some(an) = &spec.angle {
                let th = run.get(an)?;
                for &k in &spec.harmonics {
                    let kf = k as f64;
                    let lab = harmonic_label(an, k);
                    out.push(Feature::new(
                        format!("{name}*sin({lab})"),
                        th.iter().zip(u).map(|(a, b)| b * (kf * a).sin()).collect(),
                    ));
                    out.push(Feature::new(
                        format!("{name}*cos({lab})"),
                        th.iter().zip(u).map(|(a, b)| b * (kf * a).cos()).collect(),
                    ));
                }
            }
        }
    }
    Ok(out)
}

/// The regression data of one run: design matrix, target and optional sample weights.
#[derive(Debug, Clone, PartialEq)]
pub struct RunBlock {
    /// Design matrix, one row per sample, one column per feature (n × p).
    pub x: DMatrix<f64>,
    /// Target (e.g. the missing force, N), length n.
    pub y: Vec<f64>,
    /// Sample weights (≥ 0, e.g. 0 to mask a transient), length n; None: all 1.
    pub w: Option<Vec<f64>>,
}

/// Feature names and the per-run blocks of a sparse-regression problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Column names (p).
    pub names: Vec<String>,
    /// One block per run (the cross-validation groups).
    pub runs: Vec<RunBlock>,
}

impl Design {
    /// Stacks per-run features (same names in the same order in every run), targets and
    /// optional weights; checks shapes and finiteness.
    pub fn from_features(
        features: &[Vec<Feature>],
        targets: &[Vec<f64>],
        weights: Option<&[Vec<f64>]>,
    ) -> Result<Self> {
        if features.is_empty() || features.len() != targets.len() {
            return Err(invalid(
                "features",
                format!(
                    "{} runs of features for {} targets (need ≥ 1, equal)",
                    features.len(),
                    targets.len()
                ),
            ));
        }
        if let Some(w) = weights {
            if w.len() != targets.len() {
                return Err(invalid(
                    "weights",
                    format!("{} runs of weights for {} targets", w.len(), targets.len()),
                ));
            }
        }
        let names: Vec<String> = features[0].iter().map(|f| f.name.clone()).collect();
        let mut runs = Vec::with_capacity(features.len());
        for (r, (feats, y)) in features.iter().zip(targets).enumerate() {
            let these: Vec<&str> = feats.iter().map(|f| f.name.as_str()).collect();
            if these != names.iter().map(String::as_str).collect::<Vec<_>>() {
                return Err(invalid(
                    format!("features[{r}]"),
                    "feature names or order differ from run 0",
                ));
            }
            for f in feats {
                if f.values.len() != y.len() {
                    return Err(invalid(
                        format!("features[{r}].{}", f.name),
                        format!(
                            "length {} differs from the target's {}",
                            f.values.len(),
                            y.len()
                        ),
                    ));
                }
            }
            let x = DMatrix::from_fn(y.len(), feats.len(), |i, j| feats[j].values[i]);
            runs.push(RunBlock {
                x,
                y: y.clone(),
                w: weights.map(|w| w[r].clone()),
            });
        }
        let d = Self { names, runs };
        d.validate()?;
        Ok(d)
    }

    /// Checks shapes, finiteness and weights (the solvers call it).
    pub fn validate(&self) -> Result<()> {
        let p = self.names.len();
        if self.runs.is_empty() {
            return Err(invalid("design.runs", "no runs"));
        }
        for (r, b) in self.runs.iter().enumerate() {
            let n = b.y.len();
            if b.x.nrows() != n || b.x.ncols() != p {
                return Err(invalid(
                    format!("design.runs[{r}].x"),
                    format!(
                        "shape {}×{} but the target has {n} samples and there are {p} names",
                        b.x.nrows(),
                        b.x.ncols()
                    ),
                ));
            }
            check_finite(&format!("design.runs[{r}].y"), &b.y)?;
            for j in 0..p {
                if let Some(i) = b.x.column(j).iter().position(|v| !v.is_finite()) {
                    return Err(invalid(
                        format!("design.runs[{r}].x[{i}, {}]", self.names[j]),
                        format!("non-finite value {}", b.x[(i, j)]),
                    ));
                }
            }
            if let Some(w) = &b.w {
                if w.len() != n {
                    return Err(invalid(
                        format!("design.runs[{r}].w"),
                        format!("length {} differs from {n}", w.len()),
                    ));
                }
                if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                    return Err(invalid(
                        format!("design.runs[{r}].w[{i}]"),
                        format!("weight {} must be finite and ≥ 0", w[i]),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Sufficient statistics of a (set of) run(s): XᵀWX, XᵀWy, yᵀWy, Σw.
#[derive(Debug, Clone)]
struct Gram {
    g: DMatrix<f64>,
    b: DVector<f64>,
    yy: f64,
    sw: f64,
}

impl Gram {
    fn zero(p: usize) -> Self {
        Self {
            g: DMatrix::zeros(p, p),
            b: DVector::zeros(p),
            yy: 0.0,
            sw: 0.0,
        }
    }

    /// Statistics of rows `rows` of a block.
    fn of(block: &RunBlock, rows: core::ops::Range<usize>) -> Self {
        let p = block.x.ncols();
        let mut s = Self::zero(p);
        let mut row = vec![0.0; p];
        for i in rows {
            let w = block.w.as_ref().map_or(1.0, |w| w[i]);
            if w == 0.0 {
                continue;
            }
            for j in 0..p {
                row[j] = block.x[(i, j)];
            }
            let y = block.y[i];
            for j in 0..p {
                let wj = w * row[j];
                s.b[j] += wj * y;
                for k in j..p {
                    s.g[(j, k)] += wj * row[k];
                }
            }
            s.yy += w * y * y;
            s.sw += w;
        }
        for j in 0..p {
            for k in 0..j {
                s.g[(j, k)] = s.g[(k, j)];
            }
        }
        s
    }

    fn add(&mut self, o: &Self) {
        self.g += &o.g;
        self.b += &o.b;
        self.yy += o.yy;
        self.sw += o.sw;
    }

    fn sum<'a>(items: impl Iterator<Item = &'a Gram>, p: usize) -> Self {
        let mut s = Self::zero(p);
        for g in items {
            s.add(g);
        }
        s
    }

    /// Weighted SSE of coefficients β (physical units) on these data (clamped ≥ 0).
    fn sse(&self, beta: &DVector<f64>) -> f64 {
        (self.yy - 2.0 * beta.dot(&self.b) + beta.dot(&(&self.g * beta))).max(0.0)
    }
}

/// Options of one STLSQ fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StlsqOptions {
    /// Threshold on the standardised coefficients |ξ_j| (dimensionless, fraction of target RMS).
    pub lambda: f64,
    /// Ridge α on the unit-diagonal Gram matrix (dimensionless, ≥ 0; small, e.g. 1e-6).
    pub ridge: f64,
    /// Maximum number of threshold/refit iterations.
    pub max_iter: usize,
}

impl Default for StlsqOptions {
    fn default() -> Self {
        Self {
            lambda: 0.05,
            ridge: 1e-6,
            max_iter: 25,
        }
    }
}

/// A sparse model: support and coefficients.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SparseFit {
    /// Names of the selected features (the support), in library order.
    pub support: Vec<String>,
    /// Indices of the selected features in the library.
    pub support_index: Vec<usize>,
    /// Coefficients in physical units (target units per feature unit), one per library column
    /// (0 off the support).
    pub coefficients: Vec<f64>,
    /// Standardised coefficients ξ_j = β_j·s_j/s_y (fraction of the target RMS), one per column.
    pub standardized: Vec<f64>,
    /// Threshold used (∞ for the empty model).
    pub lambda: f64,
    /// Iterations until the support was fixed.
    pub iterations: usize,
    /// In-sample R² about zero on the fitted runs (1 − SSE/SST).
    pub r2_train: f64,
}

/// Result of STLSQ on a Gram matrix (internal).
struct GramFit {
    beta: DVector<f64>,
    xi: DVector<f64>,
    support: Vec<usize>,
    iterations: usize,
}

/// Ridge solve of the standardised sub-problem on `idx`; returns ξ on idx.
fn ridge_solve(gs: &DMatrix<f64>, bs: &DVector<f64>, idx: &[usize], ridge: f64) -> DVector<f64> {
    let m = idx.len();
    let a = DMatrix::from_fn(m, m, |i, j| {
        gs[(idx[i], idx[j])] + if i == j { ridge } else { 0.0 }
    });
    let rhs = DVector::from_fn(m, |i, _| bs[idx[i]]);
    if let Some(ch) = a.clone().cholesky() {
        let x = ch.solve(&rhs);
        if x.iter().all(|v| v.is_finite()) {
            return x;
        }
    }
    // Numerically singular even with the ridge: minimum-norm least squares.
    a.svd(true, true)
        .solve(&rhs, 1e-12)
        .unwrap_or_else(|_| DVector::zeros(m))
}

fn stlsq_gram(gram: &Gram, lambda: f64, ridge: f64, max_iter: usize) -> GramFit {
    let p = gram.b.len();
    let empty = |it| GramFit {
        beta: DVector::zeros(p),
        xi: DVector::zeros(p),
        support: vec![],
        iterations: it,
    };
    if gram.sw <= 0.0 || gram.yy <= 0.0 || !lambda.is_finite() {
        return empty(0);
    }
    let sy = (gram.yy / gram.sw).sqrt();
    let s: Vec<f64> = (0..p)
        .map(|j| (gram.g[(j, j)] / gram.sw).max(0.0).sqrt())
        .collect();
    // Columns that are zero on these data cannot be estimated: never in the support.
    // (Scale-free test: a column of tiny but real values, e.g. δ³ in m³, stays usable.)
    let usable: Vec<usize> = (0..p).filter(|&j| s[j] > 0.0 && s[j].is_finite()).collect();
    let gs = DMatrix::from_fn(p, p, |i, j| {
        if s[i] > 0.0 && s[j] > 0.0 {
            gram.g[(i, j)] / (gram.sw * s[i] * s[j])
        } else {
            0.0
        }
    });
    let bs = DVector::from_fn(p, |i, _| {
        if s[i] > 0.0 {
            gram.b[i] / (gram.sw * s[i] * sy)
        } else {
            0.0
        }
    });
    let mut support = usable;
    let mut xi = DVector::zeros(p);
    let mut it = 0;
    // `fresh`: xi holds the solve on the current support.
    let mut fresh = false;
    while it < max_iter.max(1) && !support.is_empty() {
        it += 1;
        xi = DVector::zeros(p);
        let sol = ridge_solve(&gs, &bs, &support, ridge.max(0.0));
        for (k, &j) in support.iter().enumerate() {
            xi[j] = sol[k];
        }
        let next: Vec<usize> = support
            .iter()
            .cloned()
            .filter(|&j| xi[j].abs() >= lambda)
            .collect();
        fresh = next == support;
        if fresh {
            break;
        }
        support = next;
    }
    // Stopped on max_iter with a changed support: refit once so that the coefficients belong
    // to the reported support.
    if !fresh && !support.is_empty() {
        let sol = ridge_solve(&gs, &bs, &support, ridge.max(0.0));
        xi = DVector::zeros(p);
        for (k, &j) in support.iter().enumerate() {
            xi[j] = sol[k];
        }
    }
    if support.is_empty() {
        return empty(it);
    }
    let beta = DVector::from_fn(p, |j, _| if s[j] > 0.0 { xi[j] * sy / s[j] } else { 0.0 });
    GramFit {
        beta,
        xi,
        support,
        iterations: it,
    }
}

fn r2(sse: f64, sst: f64) -> f64 {
    if sst > 0.0 {
        1.0 - sse / sst
    } else {
        0.0
    }
}

fn to_fit(names: &[String], gram: &Gram, f: GramFit, lambda: f64) -> SparseFit {
    SparseFit {
        support: f.support.iter().map(|&j| names[j].clone()).collect(),
        support_index: f.support.clone(),
        coefficients: f.beta.iter().cloned().collect(),
        standardized: f.xi.iter().cloned().collect(),
        lambda: if f.support.is_empty() {
            f64::INFINITY
        } else {
            lambda
        },
        iterations: f.iterations,
        r2_train: r2(gram.sse(&f.beta), gram.yy),
    }
}

fn check_options(lambda: f64, ridge: f64) -> Result<()> {
    if lambda.is_nan() || lambda < 0.0 {
        return Err(invalid("lambda", format!("threshold {lambda} must be ≥ 0")));
    }
    if !(ridge.is_finite() && ridge >= 0.0) {
        return Err(invalid(
            "ridge",
            format!("ridge {ridge} must be finite and ≥ 0"),
        ));
    }
    Ok(())
}

/// STLSQ on all runs of `design` with a fixed threshold (see the module doc).
pub fn stlsq(design: &Design, opts: &StlsqOptions) -> Result<SparseFit> {
    design.validate()?;
    check_options(opts.lambda, opts.ridge)?;
    let p = design.names.len();
    let grams: Vec<Gram> = design
        .runs
        .iter()
        .map(|b| Gram::of(b, 0..b.y.len()))
        .collect();
    let all = Gram::sum(grams.iter(), p);
    let f = stlsq_gram(&all, opts.lambda, opts.ridge, opts.max_iter);
    Ok(to_fit(&design.names, &all, f, opts.lambda))
}

/// Options of the cross-validated sparse regression.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CvOptions {
    /// Candidate thresholds λ (dimensionless); the empty model (λ = ∞) is always a candidate.
    pub lambdas: Vec<f64>,
    /// Ridge α (see [`StlsqOptions::ridge`]).
    pub ridge: f64,
    /// Maximum STLSQ iterations.
    pub max_iter: usize,
    /// Sparsity slack on the selection score: the largest λ whose inner cross-validated R² is
    /// within `tolerance` of the best is chosen (a one-standard-error-like rule; it makes the
    /// empty model win on pure noise).
    pub tolerance: f64,
}

impl Default for CvOptions {
    /// 16 thresholds geometric from 0.005 to 0.5, ridge 1e-6, 25 iterations, slack 0.01.
    fn default() -> Self {
        let (lo, hi, m) = (0.005f64, 0.5f64, 16);
        Self {
            lambdas: (0..m)
                .map(|i| lo * (hi / lo).powf(i as f64 / (m - 1) as f64))
                .collect(),
            ridge: 1e-6,
            max_iter: 25,
            tolerance: 0.01,
        }
    }
}

/// One leave-one-run-out fold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fold {
    /// Index of the held-out run.
    pub run: usize,
    /// Threshold chosen on the training runs only (∞: empty model).
    pub lambda: f64,
    /// Support fitted on the training runs.
    pub support: Vec<String>,
    /// Held-out weighted SSE (target units²).
    pub sse: f64,
    /// Held-out weighted SST about zero, Σ w y² (target units²).
    pub sst: f64,
    /// Held-out R² = 1 − SSE/SST (0 when SST = 0; may be negative).
    pub r2: f64,
}

/// Result of [`cross_validate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CvResult {
    /// Per-run held-out results.
    pub folds: Vec<Fold>,
    /// Pooled held-out R² = 1 − Σ SSE / Σ SST over the folds.
    pub r2_pooled: f64,
    /// Smallest fold R².
    pub min_fold_r2: f64,
    /// The model refit on all runs, with λ chosen by LORO on all runs.
    pub fit: SparseFit,
    /// Selection path on all runs: (λ, pooled LORO R²) per candidate (∞ last).
    pub path: Vec<(f64, f64)>,
}

/// Pooled LORO R² of each candidate λ over the groups `groups` (≥ 2 Gram matrices).
fn loro_path(groups: &[Gram], lambdas: &[f64], opts: &CvOptions, p: usize) -> Vec<(f64, f64)> {
    let total = Gram::sum(groups.iter(), p);
    let trains: Vec<Gram> = groups
        .iter()
        .map(|g| {
            let mut t = total.clone();
            t.g -= &g.g;
            t.b -= &g.b;
            t.yy -= g.yy;
            t.sw -= g.sw;
            t
        })
        .collect();
    let sst: f64 = groups.iter().map(|g| g.yy).sum();
    let mut path: Vec<(f64, f64)> = lambdas
        .iter()
        .map(|&lam| {
            let sse: f64 = groups
                .iter()
                .zip(&trains)
                .map(|(held, train)| {
                    let f = stlsq_gram(train, lam, opts.ridge, opts.max_iter);
                    held.sse(&f.beta)
                })
                .sum();
            (lam, r2(sse, sst))
        })
        .collect();
    path.push((f64::INFINITY, 0.0));
    path
}

/// The sparsest λ within `tolerance` of the best score of a path.
fn choose(path: &[(f64, f64)], tolerance: f64) -> f64 {
    let best = path.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    path.iter()
        .filter(|p| p.1 >= best - tolerance)
        .map(|p| p.0)
        .fold(0.0, f64::max)
}

/// Leave-one-run-out cross-validated STLSQ with a nested choice of λ (see the module doc).
///
/// For each held-out run, λ is chosen by LORO over the remaining runs (or, when only one run
/// remains, over its two halves), the model is fitted on the remaining runs and scored on the
/// held-out one. The final model uses λ chosen by LORO over all runs and is refit on all runs.
/// Needs ≥ 2 runs.
pub fn cross_validate(design: &Design, opts: &CvOptions) -> Result<CvResult> {
    design.validate()?;
    check_options(0.0, opts.ridge)?;
    for &l in &opts.lambdas {
        check_options(l, opts.ridge)?;
    }
    if !(opts.tolerance.is_finite() && opts.tolerance >= 0.0) {
        return Err(invalid(
            "tolerance",
            format!("{} must be finite and ≥ 0", opts.tolerance),
        ));
    }
    let nr = design.runs.len();
    if nr < 2 {
        return Err(invalid(
            "design.runs",
            format!("leave-one-run-out needs ≥ 2 runs, got {nr}"),
        ));
    }
    let p = design.names.len();
    let grams: Vec<Gram> = design
        .runs
        .iter()
        .map(|b| Gram::of(b, 0..b.y.len()))
        .collect();
    let halves: Vec<[Gram; 2]> = design
        .runs
        .iter()
        .map(|b| {
            let h = b.y.len() / 2;
            [Gram::of(b, 0..h), Gram::of(b, h..b.y.len())]
        })
        .collect();
    let mut folds = Vec::with_capacity(nr);
    for held in 0..nr {
        let inner: Vec<Gram> = if nr > 2 {
            (0..nr)
                .filter(|&r| r != held)
                .map(|r| grams[r].clone())
                .collect()
        } else {
            halves[1 - held].to_vec()
        };
        let lam = choose(&loro_path(&inner, &opts.lambdas, opts, p), opts.tolerance);
        let train = Gram::sum(inner.iter(), p);
        let f = stlsq_gram(&train, lam, opts.ridge, opts.max_iter);
        let sse = grams[held].sse(&f.beta);
        let sst = grams[held].yy;
        folds.push(Fold {
            run: held,
            lambda: if f.support.is_empty() {
                f64::INFINITY
            } else {
                lam
            },
            support: f.support.iter().map(|&j| design.names[j].clone()).collect(),
            sse,
            sst,
            r2: r2(sse, sst),
        });
    }
    let path = loro_path(&grams, &opts.lambdas, opts, p);
    let lam = choose(&path, opts.tolerance);
    let all = Gram::sum(grams.iter(), p);
    let fit = to_fit(
        &design.names,
        &all,
        stlsq_gram(&all, lam, opts.ridge, opts.max_iter),
        lam,
    );
    let (sse, sst) = folds
        .iter()
        .fold((0.0, 0.0), |a, f| (a.0 + f.sse, a.1 + f.sst));
    Ok(CvResult {
        r2_pooled: r2(sse, sst),
        min_fold_r2: folds.iter().map(|f| f.r2).fold(f64::INFINITY, f64::min),
        folds,
        fit,
        path,
    })
}

/// Acceptance thresholds of a cross-validated sparse law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Minimum pooled held-out R².
    pub min_pooled_r2: f64,
    /// Minimum held-out R² of every fold (a law must not hurt any run).
    pub min_fold_r2: f64,
    /// …unless the fold's excess error SSE − SST is at most this fraction of the target's
    /// energy over all folds, ΣSST (used by [`validated_cv`]): a run that barely carries the
    /// force (a cruise on a smooth road beside the stops a cubic spring works in) has an R² of
    /// two noise-level numbers, and a law that costs it a hundredth of the whole does not
    /// hurt it in any sense that matters.
    pub max_fold_excess: f64,
}

impl Default for Thresholds {
    /// Pooled R² ≥ 0.3 and every fold ≥ 0 (or its excess error ≤ 1 % of ΣSST).
    fn default() -> Self {
        Self {
            min_pooled_r2: 0.3,
            min_fold_r2: 0.0,
            max_fold_excess: 0.01,
        }
    }
}

/// Verdict on held-out numbers: true when the pooled R² and the worst fold's R² both reach
/// their thresholds (NaN: false). An empty support has R² = 0 and so never validates with a
/// positive pooled threshold.
pub fn validated(r2_pooled: f64, min_fold_r2: f64, thresholds: &Thresholds) -> bool {
    r2_pooled >= thresholds.min_pooled_r2 && min_fold_r2 >= thresholds.min_fold_r2
}

/// Verdict on a cross-validation: the pooled R² reaches its threshold, and every fold reaches
/// the fold threshold or costs at most [`Thresholds::max_fold_excess`] of the target's energy
/// over all folds (NaN: false).
pub fn validated_cv(cv: &CvResult, thresholds: &Thresholds) -> bool {
    let total: f64 = cv.folds.iter().map(|f| f.sst).sum();
    let fold_ok = |f: &Fold| {
        f.r2 >= thresholds.min_fold_r2
            || (total > 0.0 && (f.sse - f.sst) / total <= thresholds.max_fold_excess)
    };
    cv.r2_pooled >= thresholds.min_pooled_r2 && cv.folds.iter().all(fold_ok)
}

#[cfg(test)]
mod tests {
    use super::super::sensors::Gaussian;
    use super::*;
    use core::f64::consts::TAU;

    const DT: f64 = 2e-3;
    const N: usize = 2000;

    /// Synthetic state signals of one run (deflection, its rate, wheel angle, an input).
    fn signals(seed: u64) -> RunSignals {
        let mut g = Gaussian::new(seed);
        let comps: Vec<(f64, f64, f64)> = (0..4)
            .map(|i| {
                let f = 0.8 + 0.7 * i as f64 + 0.2 * g.sample();
                let a = 0.006 / (1.0 + i as f64 * 0.5);
                (f, a, TAU * (g.sample() * 10.0).fract())
            })
            .collect();
        let ucomp: Vec<(f64, f64)> = (0..3)
            .map(|i| (0.5 + 1.3 * i as f64, TAU * (g.sample() * 10.0).fract()))
            .collect();
        let t: Vec<f64> = (0..N).map(|i| i as f64 * DT).collect();
        let delta: Vec<f64> = t
            .iter()
            .map(|t| {
                comps
                    .iter()
                    .map(|(f, a, p)| a * (TAU * f * t + p).sin())
                    .sum()
            })
            .collect();
        let delta_dot: Vec<f64> = t
            .iter()
            .map(|t| {
                comps
                    .iter()
                    .map(|(f, a, p)| a * TAU * f * (TAU * f * t + p).cos())
                    .sum()
            })
            .collect();
        let w0 = 40.0 + 5.0 * g.sample();
        let theta: Vec<f64> = t.iter().map(|t| w0 * t - 3.0 * t * t).collect();
        let u: Vec<f64> = t
            .iter()
            .map(|t| {
                ucomp
                    .iter()
                    .map(|(f, p)| 100.0 * (TAU * f * t + p).sin())
                    .sum()
            })
            .collect();
        RunSignals {
            dt: DT,
            signals: vec![
                Feature::new("delta", delta),
                Feature::new("delta_dot", delta_dot),
                Feature::new("theta", theta),
                Feature::new("u", u),
            ],
        }
    }

    fn library(runs: &[RunSignals]) -> Vec<Vec<Feature>> {
        let spec = LibrarySpec::standard(Some("delta"), Some("delta_dot"), Some("theta"), &["u"]);
        runs.iter()
            .map(|r| build_library(r, &spec).unwrap())
            .collect()
    }

    fn col<'a>(f: &'a [Feature], name: &str) -> &'a [f64] {
        &f.iter().find(|f| f.name == name).unwrap().values
    }

    #[test]
    fn library_has_twenty_six_readable_columns() {
        let lib = library(&[signals(1)]);
        let names: Vec<&str> = lib[0].iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names.len(), 26, "{names:?}");
        for n in [
            "delta^3",
            "dz(delta,0.003)",
            "delta_dot*|delta_dot|",
            "tanh(delta_dot/0.01)",
            "sin(theta)",
            "cos(2 theta)",
            "u(t-0.010)",
            "delta*u",
            "u*sin(2 theta)",
            "u*cos(theta)",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        // The input modulated by the angle.
        let sig = signals(1);
        let (u, th) = (col(&lib[0], "u"), sig.get("theta").unwrap());
        let us = col(&lib[0], "u*sin(3 theta)");
        assert_eq!(us[50], u[50] * (3.0 * th[50]).sin());
        // The delayed input is the input shifted by 5 samples (10 ms at 2 ms).
        let u = col(&lib[0], "u");
        let ud = col(&lib[0], "u(t-0.010)");
        assert_eq!(ud[100], u[95]);
        assert_eq!(ud[2], u[0]);
    }

    fn planted(seeds: &[u64], noise: f64) -> Design {
        let runs: Vec<RunSignals> = seeds.iter().map(|s| signals(*s)).collect();
        let lib = library(&runs);
        let mut g = Gaussian::new(99);
        let targets: Vec<Vec<f64>> = lib
            .iter()
            .map(|f| {
                col(f, "tanh(delta_dot/0.01)")
                    .iter()
                    .zip(col(f, "delta^3"))
                    .map(|(a, b)| 80.0 * a + 3e8 * b + noise * g.sample())
                    .collect()
            })
            .collect();
        Design::from_features(&lib, &targets, None).unwrap()
    }

    #[test]
    fn recovers_a_planted_sparse_law() {
        let d = planted(&[1, 2, 3, 4, 5], 10.0);
        let cv = cross_validate(&d, &CvOptions::default()).unwrap();
        assert_eq!(
            cv.fit.support,
            vec!["delta^3".to_string(), "tanh(delta_dot/0.01)".to_string()],
            "{:?}",
            cv.path
        );
        let j = cv.fit.support_index[1];
        assert!((cv.fit.coefficients[j] / 80.0 - 1.0).abs() < 0.05);
        let j = cv.fit.support_index[0];
        assert!((cv.fit.coefficients[j] / 3e8 - 1.0).abs() < 0.05);
        assert!(cv.r2_pooled > 0.9 && cv.min_fold_r2 > 0.9, "{cv:?}");
        for f in &cv.folds {
            assert_eq!(f.support, cv.fit.support);
        }
        assert!(validated(
            cv.r2_pooled,
            cv.min_fold_r2,
            &Thresholds::default()
        ));
    }

    #[test]
    fn pure_noise_gives_an_empty_support() {
        let runs: Vec<RunSignals> = (10..15).map(signals).collect();
        let lib = library(&runs);
        for seed in [1, 2, 3, 4] {
            let mut g = Gaussian::new(seed);
            let targets: Vec<Vec<f64>> = lib
                .iter()
                .map(|f| f[0].values.iter().map(|_| 50.0 * g.sample()).collect())
                .collect();
            let d = Design::from_features(&lib, &targets, None).unwrap();
            let cv = cross_validate(&d, &CvOptions::default()).unwrap();
            assert!(cv.fit.support.is_empty(), "seed {seed}: {:?}", cv.fit);
            assert!(cv.r2_pooled.abs() < 0.02, "seed {seed}: {}", cv.r2_pooled);
            assert!(!validated(
                cv.r2_pooled,
                cv.min_fold_r2,
                &Thresholds::default()
            ));
        }
    }

    #[test]
    fn a_feature_memorising_one_run_does_not_validate() {
        let runs: Vec<RunSignals> = (20..25).map(signals).collect();
        let mut lib = library(&runs);
        let mut g = Gaussian::new(7);
        let targets: Vec<Vec<f64>> = lib
            .iter()
            .map(|f| f[0].values.iter().map(|_| 50.0 * g.sample()).collect())
            .collect();
        // "memo" equals the target in run 0 and is unrelated noise elsewhere.
        for (r, f) in lib.iter_mut().enumerate() {
            let v = if r == 0 {
                targets[0].clone()
            } else {
                f[0].values.iter().map(|_| 50.0 * g.sample()).collect()
            };
            f.push(Feature::new("memo", v));
        }
        let d = Design::from_features(&lib, &targets, None).unwrap();
        // In sample, the memorising feature explains a good part of the target …
        let fit = stlsq(&d, &StlsqOptions::default()).unwrap();
        assert!(fit.support.contains(&"memo".to_string()) && fit.r2_train > 0.03);
        // … held out, it does not.
        let cv = cross_validate(&d, &CvOptions::default()).unwrap();
        assert!(cv.folds[0].r2 < 0.05, "{:?}", cv.folds[0]);
        assert!(
            !validated(cv.r2_pooled, cv.min_fold_r2, &Thresholds::default()),
            "{cv:?}"
        );
        assert!(!validated_cv(&cv, &Thresholds::default()), "{cv:?}");
    }

    #[test]
    fn a_fold_that_barely_carries_the_force_may_miss_it_by_a_hundredth_of_the_whole() {
        let fold = |sse: f64, sst: f64| Fold {
            run: 0,
            lambda: 0.1,
            support: vec![],
            sse,
            sst,
            r2: r2(sse, sst),
        };
        let cv = |folds: Vec<Fold>| {
            let (sse, sst) = folds
                .iter()
                .fold((0.0, 0.0), |a, f| (a.0 + f.sse, a.1 + f.sst));
            CvResult {
                r2_pooled: r2(sse, sst),
                min_fold_r2: folds.iter().map(|f| f.r2).fold(f64::INFINITY, f64::min),
                folds,
                fit: SparseFit {
                    support: vec![],
                    support_index: vec![],
                    coefficients: vec![],
                    standardized: vec![],
                    lambda: 0.1,
                    iterations: 0,
                    r2_train: 0.0,
                },
                path: vec![],
            }
        };
        let th = Thresholds::default();
        // Two stops carry the force (R² 0.8); a cruise holds 1.6 % of the target's energy
        // and the law leaves it 20 % worse than zero: 0.3 % of the whole (seed-2060 c010's
        // cubic spring, strut fold of r2_c47_B).
        let ok = cv(vec![fold(20.0, 100.0), fold(20.0, 100.0), fold(3.84, 3.2)]);
        assert!(ok.min_fold_r2 < 0.0 && validated_cv(&ok, &th));
        assert!(!validated(ok.r2_pooled, ok.min_fold_r2, &th));
        // The same cost on a run that carries a third of the energy is a law that hurts it.
        let bad = cv(vec![
            fold(20.0, 100.0),
            fold(20.0, 100.0),
            fold(120.0, 100.0),
        ]);
        assert!(bad.r2_pooled >= th.min_pooled_r2 && !validated_cv(&bad, &th));
        // A small run far worse than zero: its excess (6 − 3.2 of 203) is 1.4 %.
        let worse = cv(vec![fold(20.0, 100.0), fold(20.0, 100.0), fold(6.0, 3.2)]);
        assert!(!validated_cv(&worse, &th));
    }

    #[test]
    fn zero_weights_mask_a_corrupted_segment() {
        let mut d = planted(&[41, 42, 43], 5.0);
        for b in d.runs.iter_mut() {
            let n = b.y.len();
            let mut w = vec![1.0; n];
            for i in 100..300 {
                b.y[i] += 1e4;
                w[i] = 0.0;
            }
            b.w = Some(w);
        }
        let cv = cross_validate(&d, &CvOptions::default()).unwrap();
        assert_eq!(
            cv.fit.support,
            vec!["delta^3".to_string(), "tanh(delta_dot/0.01)".to_string()]
        );
        assert!(cv.r2_pooled > 0.95, "{}", cv.r2_pooled);
        d.runs[0].w.as_mut().unwrap()[5] = -1.0;
        assert!(matches!(
            cross_validate(&d, &CvOptions::default()),
            Err(Error::InvalidInput { .. })
        ));
    }

    #[test]
    fn rank_deficiency_and_bad_input() {
        // Duplicated column: the ridge keeps the solve finite and the fit exact.
        let mut lib = library(&[signals(31), signals(32)]);
        for f in lib.iter_mut() {
            let dup = f[0].values.clone();
            f.push(Feature::new("delta copy", dup));
        }
        let targets: Vec<Vec<f64>> = lib
            .iter()
            .map(|f| f[0].values.iter().map(|v| 1e4 * v).collect())
            .collect();
        let d = Design::from_features(&lib, &targets, None).unwrap();
        let fit = stlsq(&d, &StlsqOptions::default()).unwrap();
        assert!(fit.coefficients.iter().all(|c| c.is_finite()));
        assert!(fit.r2_train > 0.999, "{fit:?}");
        let cv = cross_validate(&d, &CvOptions::default()).unwrap();
        assert!(cv.r2_pooled > 0.99);
        // NaN in a signal or the target: typed error.
        let mut s = signals(1);
        s.signals[0].values[7] = f64::NAN;
        let spec = LibrarySpec::standard(Some("delta"), None, None, &[]);
        match build_library(&s, &spec) {
            Err(Error::InvalidInput { name, .. }) => assert_eq!(name, "delta[7]"),
            other => panic!("{other:?}"),
        }
        let mut t = targets.clone();
        t[1][3] = f64::NAN;
        assert!(matches!(
            Design::from_features(&lib, &t, None),
            Err(Error::InvalidInput { .. })
        ));
        // A zero target: empty support, R² = 0.
        let zeros: Vec<Vec<f64>> = targets.iter().map(|t| vec![0.0; t.len()]).collect();
        let d = Design::from_features(&lib, &zeros, None).unwrap();
        let cv = cross_validate(&d, &CvOptions::default()).unwrap();
        assert!(cv.fit.support.is_empty() && cv.r2_pooled == 0.0);
        // One run cannot be cross-validated; a missing signal is reported.
        let one = Design::from_features(&lib[..1], &targets[..1], None).unwrap();
        assert!(cross_validate(&one, &CvOptions::default()).is_err());
        let spec = LibrarySpec::standard(Some("nope"), None, None, &[]);
        assert!(build_library(&signals(1), &spec).is_err());
    }
}
