//! # Out-of-library fallback: which equation of motion needs an extra force, and of what kind
//!
//! When no library effect is accepted but the gap map is significant, the diagnosis estimates
//! the force each equation of motion is missing from the residuals (equation error), and
//! regresses it on a library of state features by sparse regression with leave-one-run-out
//! validation ([`super::sparse`]). The result never names a library effect: the status stays
//! `unexplained`; a validated sparse law is reported as a description of the missing force.
//!
//! Equation-error estimates (residual r = measured − simulated, model parameters of the
//! calibrated replay):
//!
//! * strut (27d): m_s·r_az − k_sus·r_z − c_sus·ṙ_z — the body's acceleration residual minus
//!   what the suspension deflection residual already explains (when z_susp is measured; else
//!   m_s·r_az);
//! * body longitudinal (27j): m_s·r_ax;
//! * wheel rotation (27q): I_mr·ṙ_ω, with ṙ_ω the derivative of the 20 Hz low-passed ω
//!   residual.
//!
//! Features (per run): the simulated suspension deflection δ (minus its run median) and its
//! rate δ̇, the wheel angle θ = ∫ω_measured dt and the brake command, through
//! [`super::sparse::LibrarySpec::standard`].

use serde::Serialize;

use super::reader::Case;
use super::sensors::output_index;
use super::sparse::{
    build_library, cross_validate, validated, CvOptions, Design, Feature, LibrarySpec, RunSignals,
    Thresholds,
};
use super::Analysed;
use crate::Result;

/// The fallback result of one equation.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EquationFit {
    /// Equation of motion.
    pub equation: String,
    /// Residual channel the force estimate comes from.
    pub channel: String,
    /// RMS of the estimated missing force (N, or N·m for the wheel).
    pub rms: f64,
    /// Pooled leave-one-run-out R² of the sparse law.
    pub r2_heldout: f64,
    /// Worst fold R².
    pub min_fold_r2: f64,
    /// Terms of the law refit on all runs.
    pub terms: Vec<String>,
    /// Their coefficients (SI).
    pub coefficients: Vec<f64>,
    /// Whether the law validates held out (R² ≥ 0.3 pooled, no fold below 0).
    pub validated: bool,
}

/// First-order low-pass, zero phase (forward–backward), at `fc` Hz.
fn smooth(t: &[f64], x: &[f64], fc: f64) -> Vec<f64> {
    let f = super::effects::lowpass(t, x, fc);
    let mut rev: Vec<f64> = f.iter().rev().copied().collect();
    let tr: Vec<f64> = t.iter().rev().map(|v| -v).collect();
    rev = super::effects::lowpass(&tr, &rev, fc);
    rev.reverse();
    rev
}

fn derivative(t: &[f64], x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if b > a {
                (x[b] - x[a]) / (t[b] - t[a])
            } else {
                0.0
            }
        })
        .collect()
}

fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Runs the fallback on the analysed runs of the final model (needs ≥ 2 runs).
pub(crate) fn fallback(case: &Case, analysed: &[Analysed]) -> Result<Vec<EquationFit>> {
    let v = &case.config.vehicle;
    let ch = |n: &str| output_index(n).expect("output");
    let mut out = Vec::new();
    let equations: [(&str, &str); 3] = [
        ("strut vertical force (27d)", "az_body"),
        ("body longitudinal force (27j)", "ax_body"),
        ("wheel torque (27q)", "omega_wheel"),
    ];
    for (eq, chan) in equations {
        let mut feats = Vec::new();
        let mut targets = Vec::new();
        for a in analysed {
            let s = &a.series;
            let Some(r) = &s.resid[ch(chan)] else {
                continue;
            };
            let Some(run) = case.runs.iter().find(|x| x.id == s.id) else {
                continue;
            };
            let t = &s.t;
            let y: Vec<f64> = match chan {
                "az_body" => {
                    let rz = s.resid[ch("z_susp")].as_ref();
                    match rz {
                        Some(rz) => {
                            let rzs = smooth(t, rz, 30.0);
                            let rzd = derivative(t, &rzs);
                            r.iter()
                                .zip(&rzs)
                                .zip(&rzd)
                                .map(|((a, z), zd)| v.m_s * a - v.k_sus * z - v.c_sus * zd)
                                .collect()
                        }
                        None => r.iter().map(|a| v.m_s * a).collect(),
                    }
                }
                "ax_body" => r.iter().map(|a| v.m_s * a).collect(),
                _ => {
                    let rs = smooth(t, r, 20.0);
                    derivative(t, &rs).iter().map(|d| v.i_mr * d).collect()
                }
            };
            let delta_sim = &s.sim[ch("z_susp")];
            let m = median(delta_sim);
            let delta: Vec<f64> = delta_sim.iter().map(|d| d - m).collect();
            let delta_dot = derivative(t, &delta);
            let w = run.col("omega_wheel").unwrap_or(&[]);
            let theta = super::orders::wheel_angle(t, w);
            let u = run.col("T_brake_cmd").unwrap_or(&[]).to_vec();
            if theta.len() != t.len() || u.len() != t.len() {
                continue;
            }
            let signals = RunSignals {
                dt: s.dt,
                signals: vec![
                    Feature::new("delta", delta),
                    Feature::new("delta_dot", delta_dot),
                    Feature::new("theta", theta),
                    Feature::new("T_brake_cmd", u),
                ],
            };
            let spec = LibrarySpec::standard(
                Some("delta"),
                Some("delta_dot"),
                Some("theta"),
                &["T_brake_cmd"],
            );
            feats.push(build_library(&signals, &spec)?);
            targets.push(y);
        }
        if feats.len() < 2 {
            continue;
        }
        let rms = {
            let (e, n) = targets.iter().fold((0.0, 0usize), |(e, n), y| {
                (e + super::signal::energy(y), n + y.len())
            });
            (e / n.max(1) as f64).sqrt()
        };
        let design = Design::from_features(&feats, &targets, None)?;
        let cv = cross_validate(&design, &CvOptions::default())?;
        out.push(EquationFit {
            equation: eq.into(),
            channel: chan.into(),
            rms,
            r2_heldout: cv.r2_pooled,
            min_fold_r2: cv.min_fold_r2,
            terms: cv.fit.support.clone(),
            coefficients: cv
                .fit
                .support_index
                .iter()
                .map(|i| cv.fit.coefficients[*i])
                .collect(),
            validated: validated(cv.r2_pooled, cv.min_fold_r2, &Thresholds::default()),
        });
    }
    out.sort_by(|a, b| b.r2_heldout.total_cmp(&a.r2_heldout));
    Ok(out)
}
