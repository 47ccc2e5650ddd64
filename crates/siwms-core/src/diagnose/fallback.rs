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
//! * wheel rotation, (27p) + (27q) summed: (I_t + I_mr)·ṙ_ω, with ṙ_ω the derivative of the
//!   [`WHEEL_FC_HZ`] low-passed ω residual: the missing torque less the share the contact
//!   force takes up, r_e·ΔF_cX, which no sensor measures. (R_t·M·r_ax, M the quarter car's
//!   mass, was tried for it and not kept: above the 4 Hz fore-aft mode of the body on its
//!   longitudinal suspension the body's acceleration is no measure of the contact force — on
//!   a 6.5 % brake-torque ripple at 16 Hz it lowered the per-run R² of the true law from
//!   0.39–0.59 to 0.19–0.50.) The features of this equation go through the same zero-phase
//!   low-pass, so a law y = Xβ stays y_f = X_f β (a 16 Hz ripple lost 40 % of its amplitude to
//!   the target's filter alone).
//!
//! Samples within [`RESET_GUARD_S`] of a window start of the replay (the reset steps the
//! residual back to zero, and the smoothed derivative spreads that step) and the samples of
//! the floor mask (a replayed wheel that runs away is undetermined, §6 of docs/diagnosis.md)
//! get zero weight.
//!
//! Features (per run): the suspension deflection δ (minus its run median) — measured where
//! z_susp is, the replay's otherwise: the missing force is a law of the true state, and the
//! replay's deflection is off by the very residual the force causes (seed-2060 c010, a cubic
//! spring of 2.5e9 N/m³: on the replay's δ the strut law held R² 0.08 out of sample) — and
//! its rate δ̇ (from the 30 Hz smoothed δ when measured), the wheel angle θ = ∫ω_measured dt and the brake command, through
//! [`super::sparse::LibrarySpec::standard`]; each sin/cos pair of the wheel angle becomes one
//! column at the run's own phase ([`align_angle_pairs`]).

use serde::Serialize;

use super::reader::Case;
use super::sensors::output_index;
use super::sparse::{
    build_library, cross_validate, validated_cv, CvOptions, Design, Feature, LibrarySpec,
    RunSignals, Thresholds,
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
    /// Held-out R² of each run's fold (run id → R²), and that run's share of the target's
    /// energy (the folds' SST over their sum): which run a law fails, and whether that run
    /// carries the force at all.
    pub folds: Vec<FoldFit>,
    /// Whether the law validates held out (R² ≥ 0.3 pooled, no fold below 0 unless its excess
    /// error is at most 1 % of the target's energy: [`super::sparse::validated_cv`]).
    pub validated: bool,
}

/// One leave-one-run-out fold of an [`EquationFit`].
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FoldFit {
    /// The held-out run.
    pub run: String,
    /// Its held-out R² (about zero).
    pub r2: f64,
    /// Its share of the target energy over all runs (its SST over the sum).
    pub energy_share: f64,
}

/// Low-pass of the wheel equation's target (the ω residual before its derivative) and of its
/// features, Hz.
pub const WHEEL_FC_HZ: f64 = 20.0;

/// Suffix of a feature locked to the wheel angle at the run's own phase.
pub const RUN_PHASE: &str = " + phi_run";

/// Replaces each pair of columns `X*sin(k theta)`, `X*cos(k theta)` (X empty or an input) by
/// the single column X·sin(kθ + φ_r), φ_r the phase of the run's own weighted least-squares
/// projection of `y` on the pair, named `X*sin(k theta + phi_run)`.
///
/// Why: θ = ∫ω dt starts at 0 at each run's first sample, not at a mark on the disc or the
/// rotor, so a force locked to the wheel angle has a phase of its own in each run (the four
/// stops of seed-2059 c005's ripple: 2.80, −0.06, 2.78 and 1.97 rad). A law shared by the runs
/// can only hold the amplitude; with the pair, the held-out run got the training runs' phase
/// and the ripple's law validated nowhere (held-out R² 0.03, a fold at −31). The phase is one
/// parameter a run fits on itself, as the calibration fits a run's initial state: on a run
/// of N_eff independent samples it lends a noise-only target R² ≈ 2/N_eff (20 Hz smoothing
/// over a 1 s run: N_eff ≈ 40), which the validation threshold of 0.3 does not reach.
fn align_angle_pairs(lib: Vec<Feature>, y: &[f64], w: &[f64]) -> Vec<Feature> {
    let weight = |i: usize| w.get(i).copied().unwrap_or(1.0);
    let mut out: Vec<Feature> = Vec::with_capacity(lib.len());
    let mut cos_of: Vec<Option<usize>> = vec![None; lib.len()];
    for (i, f) in lib.iter().enumerate() {
        if let Some(k) = f.name.find("sin(") {
            let twin = format!("{}cos({}", &f.name[..k], &f.name[k + 4..]);
            cos_of[i] = lib.iter().position(|g| g.name == twin);
        }
    }
    let paired: Vec<usize> = cos_of.iter().flatten().copied().collect();
    for (i, f) in lib.iter().enumerate() {
        if paired.contains(&i) {
            continue;
        }
        let Some(j) = cos_of[i] else {
            out.push(f.clone());
            continue;
        };
        let (sn, cs) = (&f.values, &lib[j].values);
        let (mut ss, mut sc, mut cc, mut sy, mut cy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, ((a, b), yk)) in sn.iter().zip(cs).zip(y).enumerate() {
            let wk = weight(k);
            ss += wk * a * a;
            sc += wk * a * b;
            cc += wk * b * b;
            sy += wk * a * yk;
            cy += wk * b * yk;
        }
        let det = ss * cc - sc * sc;
        let (bs, bc) = if det > 1e-12 * (ss * cc).max(1e-300) {
            ((cc * sy - sc * cy) / det, (ss * cy - sc * sy) / det)
        } else {
            (1.0, 0.0)
        };
        let norm = bs.hypot(bc);
        let (ca, sa) = if norm > 0.0 {
            (bs / norm, bc / norm)
        } else {
            (1.0, 0.0)
        };
        // X sin(kθ + φ) = X (sin kθ cos φ + cos kθ sin φ), cos φ = b_s/|b|, sin φ = b_c/|b|.
        let name = match f.name.rfind(')') {
            Some(k) => format!("{}{RUN_PHASE})", &f.name[..k]),
            None => format!("{}{RUN_PHASE}", f.name),
        };
        out.push(Feature::new(
            name,
            sn.iter().zip(cs).map(|(a, b)| a * ca + b * sa).collect(),
        ));
    }
    out
}

/// Half-width of the zero-weight interval about each window start of the replay, s: the
/// [`WHEEL_FC_HZ`] zero-phase smoothing spreads a reset's step over about ±1/(2π·20 Hz) ≈ 8 ms per pass;
/// three times that covers both passes' tails.
pub const RESET_GUARD_S: f64 = 0.025;

/// Regression weight of each sample: 0 within [`RESET_GUARD_S`] of a window start after the
/// first sample, or under the floor mask; 1 elsewhere.
fn sample_weights(t: &[f64], window_starts: &[f64], floor_mask: &[bool]) -> Vec<f64> {
    let t0 = t.first().copied().unwrap_or(0.0);
    let starts: Vec<f64> = window_starts
        .iter()
        .copied()
        .filter(|s| *s > t0 + RESET_GUARD_S)
        .collect();
    let mut k = 0usize;
    t.iter()
        .enumerate()
        .map(|(i, ti)| {
            while k + 1 < starts.len() && starts[k + 1] <= *ti {
                k += 1;
            }
            let near = |j: usize| {
                starts
                    .get(j)
                    .is_some_and(|s| (ti - s).abs() <= RESET_GUARD_S)
            };
            let masked = floor_mask.get(i) == Some(&true);
            if masked || near(k) || near(k + 1) {
                0.0
            } else {
                1.0
            }
        })
        .collect()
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
        let mut weights = Vec::new();
        let mut ids: Vec<String> = Vec::new();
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
                    let inertia = v.i_mr + case.config.tire.i_t;
                    let rs = smooth(t, r, WHEEL_FC_HZ);
                    derivative(t, &rs).iter().map(|d| inertia * d).collect()
                }
            };
            // The missing force is a law of the true state: the measured deflection where
            // there is one (its noise, ~0.1 mm, is small beside the deflection), else the
            // replay's. Its rate from the same 30 Hz smoothing as the target's ṙ_z.
            let (delta_src, measured) = match s.meas[ch("z_susp")].as_ref() {
                Some(z) => (z, true),
                None => (&s.sim[ch("z_susp")], false),
            };
            let m = median(delta_src);
            let delta: Vec<f64> = delta_src.iter().map(|d| d - m).collect();
            let delta_dot = if measured {
                derivative(t, &smooth(t, &delta, 30.0))
            } else {
                derivative(t, &delta)
            };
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
            let mut lib = build_library(&signals, &spec)?;
            if chan == "omega_wheel" {
                for f in lib.iter_mut() {
                    f.values = smooth(t, &f.values, WHEEL_FC_HZ);
                }
            }
            let wt = sample_weights(t, &s.window_starts, &s.floor_mask);
            feats.push(align_angle_pairs(lib, &y, &wt));
            targets.push(y);
            weights.push(wt);
            ids.push(s.id.clone());
        }
        if feats.len() < 2 {
            continue;
        }
        let rms = {
            let (e, n) = targets
                .iter()
                .zip(&weights)
                .fold((0.0, 0.0), |(e, n), (y, w)| {
                    let ew: f64 = y.iter().zip(w).map(|(y, w)| w * y * y).sum();
                    (e + ew, n + w.iter().sum::<f64>())
                });
            (e / f64::max(n, 1.0)).sqrt()
        };
        let design = Design::from_features(&feats, &targets, Some(&weights))?;
        let run_ids = ids.clone();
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
            folds: {
                let total: f64 = cv.folds.iter().map(|f| f.sst).sum();
                cv.folds
                    .iter()
                    .map(|f| FoldFit {
                        run: run_ids.get(f.run).cloned().unwrap_or_default(),
                        r2: f.r2,
                        energy_share: f.sst / total.max(1e-300),
                    })
                    .collect()
            },
            validated: validated_cv(&cv, &Thresholds::default()),
        });
    }
    out.sort_by(|a, b| b.r2_heldout.total_cmp(&a.r2_heldout));
    Ok(out)
}
