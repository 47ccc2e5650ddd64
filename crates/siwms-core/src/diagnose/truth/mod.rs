//! # The "reality" of synthetic cases: case generator and injectable truth effects
//!
//! Kept apart from the diagnosis: nothing here is used to diagnose. The generator runs the
//! simulator as a stand-in for a test vehicle, deliberately *not* the diagnosed model (no
//! inverse crime): a finer fixed step (RK4, `truth_dt`, default 5 µs, against the diagnosis'
//! 0.1 ms), twice the tyre elements (N_tr = 40 against 20), perturbed parameters, the closed-loop
//! ABS (its command is recorded as `T_brake_cmd`), the SRM (its torque recorded as `T_motor`)
//! and a sensor chain (bandwidth, noise).
//!
//! ## Truth effects (`[effects]`, any combination, [`effects`] has the forms and their tests)
//!
//! Each is written here independently of the diagnosis' effect library (`diagnose::effects`)
//! and deliberately in a *different functional form*, so that a benchmark does not fit the
//! generator's own equations back:
//!
//! | id | truth form (here) | library form (`diagnose::effects`, for comparison) |
//! |---|---|---|
//! | `accel_lowpass { fc_hz, zeta }` | 2nd-order low-pass on az_body, ax_body on the fine step | first-order low-pass |
//! | `brake_lag { tau_s, dead_time_s }` | dead time then 1/(τs + 1)² on the applied caliper torque | dead time then one first-order stage |
//! | `susp_friction { f_c_n, f_s_n, v_s_mps, sigma0, sigma1 }` | LuGre bristle model (Stribeck peak, presliding spring σ0, bristle damping σ1) added to F_sus | Dahl friction (pre-sliding spring, no Stribeck peak, no bristle damping) |
//! | `damper_asymmetry { ratio, v_knee_mps }` | c_r/c_c = ratio, mean c_sus, tanh blend over 0.02 m/s, digressive (slope ½) beyond the knee | bilinear (c_c, c_r), no knee |
//! | `bearing_clearance { clearance_m, k_h, form }` | Hertzian k_h max(\|δ\| − c, 0)^1.5 along the 2-D rotor−stator δ replacing k_bear δ (secant = k_bear at the static load); `form = "dead_zone"`: k_bear max(\|δ\| − c, 0) radially, `"dead_zone_axes"`: a dead zone on each of F_bv, F_bl (not drawn by the benchmark) | radial power-law contact (exponent fitted in 1–2) with a softplus corner, static load kept |
//! | `static_eccentricity { m_e_kgm, second_harmonic, phase_rad }` | rotating force m_e ω² on the rotor (x, z) plus a 2× out-of-round term | 1× rotating force |
//! | `road_enveloping { length_m }` | the plant rolls on the road smoothed by a Hann (cos²) window of total length L; the case's road file stays raw | zero-phase first-order smoothing |
//! | `wheel_speed_quantization { teeth, latency_s }` | tone-ring period measurement from interpolated tooth edges of θ_mr, held between edges, published `latency_s` late | mean of ω over the last tooth period before each sample |
//! | `uemf { scale }` | the full SRM UEMF (Eqs 8–10, torque and eccentricity nonlinear) × scale on motor_on runs; **without it the reality has no UEMF** | one phase at a time carries the measured torque (stroke sequence of the measured rotor angle, a phase per run), Eq. 8 gap law |
//! | `progressive_spring { k3_n_per_m3 }` | extra F_sus = k3 δ³ from the static deflection | none (out of library: "unexplained") |
//! | `brake_torque_ripple { amplitude, order }` | applied caliper torque × (1 + a sin(order θ_mr)) | none (out of library: "unexplained") |
//!
//! Plant-level effects enter through [`Plant::evaluate_extra`]; the stateful ones (LuGre bristle
//! deflection, brake-lag line, tone-ring edges) are advanced once per fine step in
//! `after_step` (zero-order hold over the step), from the start of the 0.5 s pre-roll so they
//! are settled at t = 0. The sensor stage (low-pass filters, tone ring) also runs through the
//! pre-roll.
//!
//! Step conditions on the fine step dt: the LuGre bristle state uses the exact exponential
//! update of ż = v − σ0|v| z / g(v) at the held v (stable for any dt; explicit Euler would need
//! σ0|v| dt / g(v) < 1, i.e. |v| < 40 m/s for the defaults at dt = 10 µs); the accelerometer
//! filter needs ω_c dt ≤ 0.05 (checked); the lag stages use 1 − e^{−dt/τ}. The Hertzian bearing
//! is stiffer than k_bear only by its tangent factor 1.5 δ_0 / (δ_0 − c) (≈ 1.7 for the
//! defaults), well inside RK4's stability at 5–10 µs. The scaled UEMF is a negative bearing
//! stiffness ∝ scale × motor torque: with Table 2 it stays stable up to scale ≈ 3 (at 5 the
//! rotor oscillates with az_axle RMS of hundreds of m/s²), see [`Uemf`].
//!
//! ## Effect strength
//!
//! The size of an effect's *isolated* signal relative to the noise, as the diagnosis can see
//! it: [`GeneratedCase::strength_by_channel`] is RMS(d) / `noise_rms` by channel, d the
//! noise-free with-effect output minus an effect-free twin's, over all samples of all runs.
//! The twin depends on the manoeuvre:
//!
//! - **`constant_speed`, `coast_down`** (no feedback loop): the whole run simulated a second
//!   time without effects (same seeds, no noise); z_susp with each series' mean removed.
//! - **`abs_braking`: windowed, input-matched twin.** A whole-run twin runs its own closed-loop
//!   ABS, so any effect on the wheel dynamics changes the whole ABS cycling history and the
//!   difference is dominated by *different ABS cycling*, not by the effect. The diagnosis instead replays the *recorded*
//!   command `T_brake_cmd` and motor torque open loop, re-initialised every 0.2 s. So the
//!   with-effect run logs, at every fine step, its ABS command (the value written as
//!   `T_brake_cmd`) and its motor torque T_IWM, and at every window start (t = 0 for the
//!   cruise before the onset, then every [`STRENGTH_WINDOW_S`] = 0.2 s from the onset to the end)
//!   its full plant state y (28 states). Per window, the effect-free plant (raw road, no truth
//!   effect, no UEMF, the SRM replaced by its logged torque; same fine step, RK4) continues
//!   from its own state (see below) with v and ω of that y and is driven by
//!   [`Phase::Prescribed`] { t_cal = command, t_rotor = T_IWM } (cruise: the drive torque),
//!   both linear between the logged fine steps. Effect states that are not
//!   plant states (LuGre bristles, lag line, tone ring, accelerometer low-pass) are absent in
//!   the twin. The declared sensor bandwidths run in both: the with-effect run carries an
//!   effect-free copy of the bandwidth filters (fed with its plant outputs before any
//!   sensor-stage effect) and the twin's filters start from that copy at the window start, so
//!   a sensor-stage effect (accel_lowpass, wheel_speed_quantization) measures exactly its
//!   direct filtered-minus-unfiltered signal (the plant is untouched). z_susp compares the
//!   changes from the window start. Cost: about one more pass of the run, measured by the
//!   criterion group `case_generation` (`cargo bench -p siwms-core --bench braking --
//!   case_generation`: plain vs with_strength).
//!
//! The windows cut the chaotic drift of the closed loop, but not the open-loop wheel dynamics:
//! beyond the friction peak the wheel slip is unstable without the ABS, so an effect that
//! changes the wheel torque balance (brake lag, ripple, strut friction through F_z) grows
//! within a window in the twin just as it does in the diagnosis' replay; on braking runs such
//! effects can measure *more* than with the whole-run twin. The twin is never restarted from
//! the with-effect plant state: it runs its own 0.5 s pre-roll from the run's initial condition
//! and then carries its state across the windows, taking only v, ω, the travelled distance and
//! the slip from the with-effect run (what the diagnosis' replay takes from the measurements).
//! A full-state restart started the effect-free plant from a state deflected by forces it lacks
//! (a Hertzian bearing, strut friction holding the strut) and measured its ringing: 8–14× the
//! effect's own az_axle signal on a bearing clearance (seed-2029 case c016: 16.3× → 1.2×).

pub mod effects;

use std::collections::BTreeMap;

use core::ops::ControlFlow;

use serde::Deserialize;

pub use effects::{
    envelop_road, hann_gain, AccelLowpass, BearingClearance, BearingContactLaw, BearingForm,
    BrakeLag, BrakeTorqueRipple, DamperAsymmetry, Effects, LagLine, LuGre, ProgressiveSpring,
    RoadEnveloping, SecondOrderLowpass, StaticEccentricity, SuspFriction, ToneRing, Uemf,
    WheelSpeedQuantization,
};

use super::reader::SensorSpec;
use super::sensors::{plant_outputs, Gaussian, OUTPUTS};
use super::signal::FirstOrder;
use crate::integrate::{self, Direction, Event, Method, OdeSystem, StepView};
use crate::params::{Config, MotorMode, RoadClass};
use crate::road::{RoadProfile, Surface};
use crate::simulate::build_road;
use crate::vehicle::{idx, ExtraForces, Phase, Plant, PlantSystem, Signals, N};
use crate::{Error, Result};

/// The plant-level effects of a run, resolved against its plant (no state).
#[derive(Debug, Clone, Copy)]
struct TruthForces {
    damper: Option<DamperAsymmetry>,
    c_sus: f64,
    bearing: Option<BearingContactLaw>,
    k_bear: f64,
    ecc: Option<StaticEccentricity>,
    spring: Option<ProgressiveSpring>,
    delta0: f64,
    ripple: Option<BrakeTorqueRipple>,
    lagged: bool,
}

impl TruthForces {
    fn new(eff: &Effects, plant: &Plant<'_>, y0: &[f64; N]) -> Result<Self> {
        let v = &plant.vehicle;
        let bearing = match &eff.bearing_clearance {
            Some(p) => Some(BearingContactLaw::resolve(
                p,
                v.k_bear,
                (v.m_s + v.m_ms) * v.g,
            )?),
            None => None,
        };
        Ok(Self {
            damper: eff.damper_asymmetry,
            c_sus: v.c_sus,
            bearing,
            k_bear: v.k_bear,
            ecc: eff.static_eccentricity,
            spring: eff.progressive_spring,
            delta0: y0[idx::Z_MS] - y0[idx::Z_S],
            ripple: eff.brake_torque_ripple,
            lagged: eff.brake_lag.is_some(),
        })
    }

    /// The extra forces at the state `y` with the held bristle state `lugre`.
    #[inline]
    fn extra(&self, y: &[f64; N], lugre: Option<&LuGre>) -> ExtraForces {
        use idx::*;
        let mut e = ExtraForces::ZERO;
        let v = y[Z_MS + VEL] - y[Z_S + VEL];
        if let Some(l) = lugre {
            e.f_sus += l.force(v);
        }
        if let Some(d) = &self.damper {
            e.f_sus += d.force(self.c_sus, v) - self.c_sus * v;
        }
        if let Some(s) = &self.spring {
            e.f_sus += s.force(y[Z_MS] - y[Z_S] - self.delta0);
        }
        if let Some(b) = &self.bearing {
            let (dx, dz) = (y[X_MR] - y[X_MS], y[Z_MR] - y[Z_MS]);
            let (fx, fz) = b.force(dx, dz);
            e.f_bv += fz - self.k_bear * dz;
            e.f_bl += fx - self.k_bear * dx;
        }
        if let Some(p) = &self.ecc {
            let (fx, fz) = p.force(y[TH_MR], y[TH_MR + VEL]);
            e.rotor_x += fx;
            e.rotor_z += fz;
        }
        e
    }
}

/// The discrete (zero-order-hold) states of the truth effects, carried across phases.
#[derive(Debug, Clone)]
struct Held {
    lugre: Option<LuGre>,
    line: Option<LagLine>,
    /// Output of the brake-lag line, N·m.
    applied: f64,
}

impl Held {
    fn new(eff: &Effects, dt: f64) -> Self {
        Self {
            lugre: eff.susp_friction.as_ref().map(LuGre::new),
            line: eff.brake_lag.as_ref().map(|p| LagLine::new(p, dt)),
            applied: 0.0,
        }
    }
}

/// The reality in one phase: the plant with the SRM choppers ([`PlantSystem`]), every
/// configured truth effect, and the sensor stage (recording happens in `after_step`).
struct TruthSystem<'p, 'r, 'f> {
    inner: PlantSystem<'p, 'r>,
    forces: &'f TruthForces,
    held: Held,
    rec: Recorder,
    dt: f64,
    /// Steps ending at or after this time are not recorded (the brake-onset sample belongs to
    /// the braking phase), s.
    rec_until: f64,
    /// Fine steps per strength window in the braking phase (0: no windows recorded).
    n_w: u64,
    /// Fine steps taken in the braking phase.
    steps: u64,
}

impl<'p, 'r, 'f> TruthSystem<'p, 'r, 'f> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        plant: &'p Plant<'r>,
        forces: &'f TruthForces,
        phase: Phase,
        y: &[f64; N],
        held: Held,
        rec: Recorder,
        dt: f64,
        rec_until: f64,
    ) -> Self {
        Self {
            inner: PlantSystem::new(plant, phase, y),
            forces,
            held,
            rec,
            dt,
            rec_until,
            n_w: 0,
            steps: 0,
        }
    }

    /// ẏ at (t, y) with the held states; returns the signals and the ABS command (N·m, 0
    /// outside braking). Allocation-free.
    #[inline]
    fn eval(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> (Signals, f64) {
        let p = self.inner.plant;
        let u = &self.inner.u;
        let ex = self.forces.extra(y, self.held.lugre.as_ref());
        match self.inner.phase {
            Phase::Braking if self.forces.lagged || self.forces.ripple.is_some() => {
                let s = p.evaluate_extra(Phase::Braking, t, y, u, &ex, dy);
                let keep = [dy[idx::PID_I], dy[idx::PID_DF], dy[idx::T_HYD]];
                let base = if self.forces.lagged {
                    self.held.applied
                } else {
                    s.t_cal
                };
                let f = self.forces.ripple.map_or(1.0, |r| r.factor(y[idx::TH_MR]));
                let ph = Phase::Prescribed {
                    t_cal: base * f,
                    t_rotor: 0.0,
                };
                let sg = p.evaluate_extra(ph, t, y, u, &ex, dy);
                dy[idx::PID_I] = keep[0];
                dy[idx::PID_DF] = keep[1];
                dy[idx::T_HYD] = keep[2];
                (sg, s.t_cal)
            }
            Phase::Braking => {
                let s = p.evaluate_extra(Phase::Braking, t, y, u, &ex, dy);
                (s, s.t_cal)
            }
            ph => (p.evaluate_extra(ph, t, y, u, &ex, dy), 0.0),
        }
    }

    /// Pushes the ABS command of the state at `t` into the brake-lag line.
    fn push_command(&mut self, t: f64, y: &[f64; N]) {
        if let (Some(line), Phase::Braking) = (&mut self.held.line, self.inner.phase) {
            let ex = self.forces.extra(y, self.held.lugre.as_ref());
            let mut d = [0.0; N];
            let s =
                self.inner
                    .plant
                    .evaluate_extra(Phase::Braking, t, y, &self.inner.u, &ex, &mut d);
            self.held.applied = line.step(s.t_cal);
        }
    }

    /// Feeds the sensor stage with the state at `t` (records a row on the output grid) and,
    /// with a twin log, logs the inputs (ABS command, motor torque) of the state.
    fn record(&mut self, t: f64, y: &[f64; N]) {
        let active = t <= self.rec_until - 0.5 * self.dt;
        if !active && self.rec.log.is_none() {
            return;
        }
        let mut dy = [0.0; N];
        let (s, cmd) = self.eval(t, y, &mut dy);
        if let Some(log) = &mut self.rec.log {
            if t >= -0.5 * self.dt {
                log.inputs.push([t, cmd, s.t_iwm]);
            }
        }
        if active {
            self.rec.on(t, y, &dy, &s, cmd);
        }
    }

    /// Opens a strength window at the state `y` at `t` (after [`Self::record`] of that state).
    fn snapshot(&mut self, t: f64, y: &[f64; N], braking: bool) {
        if let Some(log) = &mut self.rec.log {
            log.windows.push(WindowStart {
                t0: t,
                y: *y,
                braking,
                bw: log.shadow_bw,
                eff_out: log.last_eff,
                twin_out: log.last_shadow,
                i0: log.inputs.len().saturating_sub(1),
            });
        }
    }
}

impl OdeSystem<N> for TruthSystem<'_, '_, '_> {
    #[inline]
    fn rhs(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        self.eval(t, y, dy);
    }

    fn after_step(&mut self, t: f64, y: &mut [f64; N]) -> bool {
        let changed = self.inner.after_step(t, y);
        if let Some(l) = &mut self.held.lugre {
            l.step(y[idx::Z_MS + idx::VEL] - y[idx::Z_S + idx::VEL], self.dt);
        }
        self.push_command(t, y);
        self.record(t, y);
        if self.n_w > 0 && matches!(self.inner.phase, Phase::Braking) {
            self.steps += 1;
            if self.steps % self.n_w == 0 {
                self.snapshot(t, y, true);
            }
        }
        changed || self.held.lugre.is_some() || self.held.line.is_some()
    }
}

/// One run of the generator.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenRun {
    /// Run id (the CSV is `<id>.csv`).
    pub id: String,
    /// `abs_braking`, `constant_speed` or `coast_down`.
    #[serde(default = "default_manoeuvre")]
    pub manoeuvre: String,
    /// Initial speed, km/h.
    pub v0_kmh: f64,
    /// Table 1 surface.
    #[serde(default)]
    pub surface: Surface,
    /// Road class (`flat`, `A`..`H`).
    #[serde(default = "default_class")]
    pub road_class: String,
    /// Road seed.
    #[serde(default = "default_seed")]
    pub road_seed: u64,
    /// Powered motor during braking.
    #[serde(default)]
    pub motor_on: bool,
    /// Duration after the cruise for constant_speed / coast_down, s.
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Noise seed offset (repeats differ in noise).
    #[serde(default)]
    pub noise_seed: u64,
    /// How the case describes an ISO road: a road file (default), a `road_z` column measured
    /// in time under the contact point, or the class alone (statistics only).
    #[serde(default)]
    pub road_output: RoadOutput,
}

/// How a generated case describes the road of an ISO-class run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadOutput {
    /// `road = { file = "road_<run>.csv" }`: the profile over distance, from 0.6 s behind
    /// the contact point at t = 0.
    #[default]
    File,
    /// `road = { iso_class = "X" }` and a `road_z` column: the raw road under the contact
    /// point at every sample (noise from `[sensors] road_z = { noise_rms }`).
    RoadZ,
    /// `road = { iso_class = "X" }` alone: the diagnosis knows the class, not the profile.
    Class,
}

fn default_manoeuvre() -> String {
    "abs_braking".into()
}
fn default_class() -> String {
    "B".into()
}
fn default_seed() -> u64 {
    1
}
fn default_duration() -> f64 {
    1.0
}

/// Generator configuration (the TOML read by `siwms-cli make-case`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenConfig {
    /// Case name.
    #[serde(default)]
    pub name: String,
    /// Master seed of the noise.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Output sample rate, Hz.
    #[serde(default = "default_rate")]
    pub sample_rate_hz: f64,
    /// Cruise (brakes off) recorded before brake onset, s.
    #[serde(default = "default_cruise")]
    pub t_cruise: f64,
    /// Fixed RK4 step of the reality, s.
    #[serde(default = "default_truth_dt")]
    pub truth_dt: f64,
    /// Radial tyre elements of the reality.
    #[serde(default = "default_ntr")]
    pub truth_n_tr: f64,
    /// Parameter factors on the nominal values of the reality: keys `vehicle.*` / `tire.*`
    /// (or bare vehicle names such as `m_s`), and `mu_scale` on the friction c1.
    #[serde(default)]
    pub perturb: toml::Table,
    /// Sensors (`noise_rms`, `bandwidth_hz`) by channel; written to case.toml.
    #[serde(default)]
    pub sensors: toml::Table,
    /// Injected effects.
    #[serde(default)]
    pub effects: Effects,
    /// Runs.
    pub run: Vec<GenRun>,
}

fn default_rate() -> f64 {
    1000.0
}
fn default_cruise() -> f64 {
    0.3
}
fn default_truth_dt() -> f64 {
    5e-6
}
fn default_ntr() -> f64 {
    40.0
}

impl GenConfig {
    /// Parses the TOML of a generator configuration.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|s| super::reader::line_col(text, s.start))
                .unwrap_or((0, 0));
            Error::Parse {
                source_name: "make-case config".into(),
                line,
                column,
                message: e.message().to_string(),
            }
        })
    }

    /// The perturbed parameters of the reality as (key, value) with `mu_scale` last.
    pub fn truth_params(&self) -> Result<TruthParams> {
        let mut cfg = Config::default();
        let mut mu_scale = 1.0;
        let mut out = Vec::new();
        for (k, v) in &self.perturb {
            let f = v
                .as_float()
                .or(v.as_integer().map(|i| i as f64))
                .ok_or_else(|| Error::InvalidConfig {
                    key: format!("perturb.{k}"),
                    message: "must be a number (a factor on the nominal value)".into(),
                })?;
            if k == "mu_scale" {
                mu_scale = f;
                out.push((k.clone(), f));
                continue;
            }
            let key = if k.contains('.') {
                k.clone()
            } else {
                format!("vehicle.{k}")
            };
            let nominal = cfg.get(&key).ok_or_else(|| Error::UnknownKey {
                key: format!("perturb.{k}"),
                suggestion: String::new(),
            })?;
            cfg.set(&key, &(nominal * f).to_string())?;
            out.push((key, nominal * f));
        }
        cfg.tire.n_tr = self.truth_n_tr;
        Ok((cfg, mu_scale, out))
    }
}

/// The reality's configuration, its friction scale and the perturbed (key, value) list.
pub type TruthParams = (Config, f64, Vec<(String, f64)>);

/// The files of a generated case: (name, contents), case.toml first.
#[derive(Debug, Clone)]
pub struct GeneratedCase {
    /// Files.
    pub files: Vec<(String, String)>,
    /// The reality's perturbed parameters (key, value), for tests.
    pub truth: Vec<(String, f64)>,
    /// RMS of the noise-free isolated effect signal over all samples of all runs, divided by
    /// the channel's declared noise_rms (same unit as the channel), by channel; dimensionless.
    /// The signal is the with-effect output minus an effect-free twin's (same seeds, no noise):
    /// on constant_speed / coast_down runs the whole run without effects (z_susp with each
    /// series' mean removed); on abs_braking runs, per 0.2 s window, the effect-free plant from
    /// the with-effect state at the window start driven open loop by the with-effect run's
    /// recorded command and motor torque, as the diagnosis replays it (z_susp: changes from the
    /// window start), see the module docs for why. Channels with noise_rms = 0 or absent are
    /// skipped. Empty when strength was not computed.
    pub strength_by_channel: BTreeMap<String, f64>,
    /// Max over channels of strength_by_channel (dimensionless, 0 for no effect).
    pub strength: f64,
}

/// Columns of a recorded row: t, the seven [`OUTPUTS`], T_brake_cmd, T_motor, and the contact
/// point's travel x_t (m, for a `road_z` column).
type Row = [f64; 11];

/// The sensor stage: deterministic part only (bandwidth, accelerometer low-pass, tone ring);
/// the noise is added when the CSV is written.
struct Recorder {
    dt_out: f64,
    k: u64,
    fine_dt: f64,
    bw: [Option<FirstOrder>; 7],
    lp: [Option<SecondOrderLowpass>; 2],
    ring: Option<ToneRing>,
    z_offset: f64,
    rows: Vec<Row>,
    x_t0: Option<f64>,
    /// What the windowed strength twin needs (abs_braking runs with strength only).
    log: Option<TwinLog>,
}

/// The record of a with-effect abs_braking run for its windowed effect-free twin.
#[derive(Debug, Clone)]
struct TwinLog {
    /// The effect-free sensor stage (declared bandwidths only, no accelerometer low-pass, no
    /// tone ring) run on the with-effect plant, in step with the recorded one.
    shadow_bw: [Option<FirstOrder>; 7],
    /// Last recorded (noise-free) outputs of the with-effect sensor stage.
    last_eff: [f64; 7],
    /// Last outputs of the effect-free sensor stage on the with-effect plant.
    last_shadow: [f64; 7],
    /// (t s, ABS command `T_brake_cmd` N·m, motor torque T_IWM N·m) at every fine step from
    /// t = 0 (two entries at the brake onset: the cruise's, then the braking phase's).
    inputs: Vec<[f64; 3]>,
    /// The window starts, in time order.
    windows: Vec<WindowStart>,
}

/// The with-effect run at the start of a strength window.
#[derive(Debug, Clone)]
struct WindowStart {
    /// Start time, s.
    t0: f64,
    /// Plant state.
    y: [f64; N],
    /// Braking (driven by the command) or the cruise before the onset (drive torque).
    braking: bool,
    /// Effect-free bandwidth filters (states after the sample at `t0`).
    bw: [Option<FirstOrder>; 7],
    /// With-effect outputs at `t0`.
    eff_out: [f64; 7],
    /// Effect-free outputs at `t0` (from `bw`).
    twin_out: [f64; 7],
    /// Index in [`TwinLog::inputs`] of the entry at `t0`.
    i0: usize,
}

impl Recorder {
    fn make(gen: &GenConfig, eff: &Effects, fine_dt: f64, twin_log: bool) -> Self {
        let mut bw = [None; 7];
        for (i, name) in OUTPUTS.iter().enumerate() {
            let s = sensor_spec(&gen.sensors, name);
            bw[i] = s
                .bandwidth_hz
                .filter(|b| *b > 0.0)
                .map(|b| FirstOrder::new(b, fine_dt));
        }
        let lp = match &eff.accel_lowpass {
            Some(p) => [
                Some(SecondOrderLowpass::new(p)),
                Some(SecondOrderLowpass::new(p)),
            ],
            None => [None, None],
        };
        Self {
            dt_out: 1.0 / gen.sample_rate_hz,
            k: 0,
            fine_dt,
            bw,
            lp,
            ring: eff.wheel_speed_quantization.as_ref().map(ToneRing::new),
            z_offset: 0.012,
            rows: Vec::new(),
            x_t0: None,
            log: twin_log.then(|| TwinLog {
                shadow_bw: bw,
                last_eff: [0.0; 7],
                last_shadow: [0.0; 7],
                inputs: Vec::new(),
                windows: Vec::new(),
            }),
        }
    }

    /// One fine step of the sensors at the state `y` (with ẏ `dy`, signals `s`, ABS command
    /// `cmd`); a row is recorded when `t` is on the output grid (t ≥ 0).
    fn on(&mut self, t: f64, y: &[f64; N], dy: &[f64; N], s: &Signals, cmd: f64) {
        let omega = y[idx::TH_MR + idx::VEL];
        let omega_meas = match &mut self.ring {
            Some(r) => r.step(t, y[idx::TH_MR], omega),
            None => omega,
        };
        let mut raw = plant_outputs(y, dy, s);
        raw[1] = omega_meas;
        raw[5] += self.z_offset;
        let mut v = [0.0; 7];
        for i in 0..7 {
            let mut x = raw[i];
            if (2..4).contains(&i) {
                if let Some(f) = &mut self.lp[i - 2] {
                    x = f.step(x, self.fine_dt);
                }
            }
            if let Some(f) = &mut self.bw[i] {
                x = f.step(x);
            }
            v[i] = x;
        }
        if let Some(log) = &mut self.log {
            log.last_eff = v;
            for i in 0..7 {
                let x = if i == 1 { omega } else { raw[i] };
                log.last_shadow[i] = match &mut log.shadow_bw[i] {
                    Some(f) => f.step(x),
                    None => x,
                };
            }
        }
        let t_next = self.k as f64 * self.dt_out;
        if (t - t_next).abs() <= 0.5 * self.fine_dt {
            if self.x_t0.is_none() {
                self.x_t0 = Some(y[idx::X_T]);
            }
            let mut row = [0.0; 11];
            row[0] = t_next;
            row[1..8].copy_from_slice(&v);
            // T_brake_cmd then T_motor (positive when braking).
            row[8] = cmd;
            row[9] = -s.t_iwm;
            row[10] = y[idx::X_T];
            self.rows.push(row);
            self.k += 1;
        }
    }
}

/// The declared spec of a channel in a `[sensors]` table.
pub fn sensor_spec(t: &toml::Table, name: &str) -> SensorSpec {
    let mut s = SensorSpec::default();
    if let Some(tab) = t.get(name).and_then(|v| v.as_table()) {
        let num = |k: &str| {
            tab.get(k)
                .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
        };
        s.noise_rms = num("noise_rms");
        s.bandwidth_hz = num("bandwidth_hz");
        s.teeth = num("teeth").map(|x| x as u32);
    }
    s
}

/// Generates the case of `gen`, with the effect strength (every run is simulated twice when
/// an effect is configured).
pub fn generate(gen: &GenConfig) -> Result<GeneratedCase> {
    generate_with(gen, true)
}

/// Generates the case of `gen`; with `compute_strength` false the no-effect reference runs are
/// skipped and the strength fields are left empty / 0 (the files are the same).
pub fn generate_with(gen: &GenConfig, compute_strength: bool) -> Result<GeneratedCase> {
    let (base, mu_scale, truth) = gen.truth_params()?;
    if gen.run.is_empty() {
        return Err(Error::InvalidConfig {
            key: "run".into(),
            message: "the generator needs at least one [[run]]".into(),
        });
    }
    if !(gen.truth_dt.is_finite() && gen.truth_dt > 0.0 && gen.truth_dt <= 1e-3) {
        return Err(Error::InvalidConfig {
            key: "truth_dt".into(),
            message: format!("{} s must be in (0, 1e-3]", gen.truth_dt),
        });
    }
    if !(gen.sample_rate_hz.is_finite()
        && gen.sample_rate_hz > 0.0
        && gen.sample_rate_hz * gen.truth_dt <= 1.0)
    {
        return Err(Error::InvalidConfig {
            key: "sample_rate_hz".into(),
            message: format!(
                "{} Hz must be positive and at most 1/truth_dt",
                gen.sample_rate_hz
            ),
        });
    }
    gen.effects.validate(gen.truth_dt)?;
    let noise: [f64; 7] = core::array::from_fn(|i| {
        sensor_spec(&gen.sensors, OUTPUTS[i])
            .noise_rms
            .unwrap_or(0.0)
    });
    let with_strength = compute_strength && gen.effects.any();
    let mut acc = [(0.0f64, 0usize); 7];
    let mut files = Vec::new();
    let mut case = String::new();
    case.push_str("format = \"siwms-measurement/1\"\n");
    case.push_str(&format!("name = {:?}\n\n[sensors]\n", gen.name));
    case.push_str(&format!("sample_rate_hz = {}\n", gen.sample_rate_hz));
    for (k, v) in &gen.sensors {
        if let Some(t) = v.as_table() {
            let items: Vec<String> = t.iter().map(|(a, b)| format!("{a} = {b}")).collect();
            case.push_str(&format!("{k} = {{ {} }}\n", items.join(", ")));
        }
    }
    for (k, run) in gen.run.iter().enumerate() {
        let seed = gen
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(1 + k as u64 + 1000 * run.noise_seed);
        let out = simulate_run(gen, &gen.effects, &base, mu_scale, run, with_strength)?;
        if let Some(w) = &out.windowed {
            for i in 0..7 {
                if noise[i] > 0.0 {
                    acc[i].0 += w[i].0;
                    acc[i].1 += w[i].1;
                }
            }
        } else if with_strength {
            let null = simulate_run(gen, &Effects::default(), &base, mu_scale, run, false)?;
            accumulate_strength(&mut acc, &out.rows, &null.rows, &noise);
        }
        let road_z = out.road_z.as_deref().map(|z| {
            let sigma = sensor_spec(&gen.sensors, "road_z").noise_rms.unwrap_or(0.0);
            (z, sigma)
        });
        let csv = write_csv(&out.rows, &noise, seed, road_z);
        let file = format!("{}.csv", run.id);
        case.push_str(&format!(
            "\n[[run]]\nid = {:?}\nfile = {:?}\nmanoeuvre = {:?}\nv0_mps = {}\nsurface = {:?}\nmotor_on = {}\n",
            run.id,
            file,
            run.manoeuvre,
            run.v0_kmh / 3.6,
            run.surface.name(),
            run.motor_on
        ));
        match (out.road_csv, run.road_output) {
            (Some(r), RoadOutput::File) => {
                let rf = format!("road_{}.csv", run.id);
                case.push_str(&format!("road = {{ file = {rf:?} }}\n"));
                files.push((rf, r));
            }
            (Some(_), RoadOutput::RoadZ | RoadOutput::Class) => {
                case.push_str(&format!("road = {{ iso_class = {:?} }}\n", run.road_class))
            }
            (None, _) => case.push_str("road = { iso_class = \"flat\" }\n"),
        }
        files.push((file, csv));
    }
    files.insert(0, ("case.toml".into(), case));
    let mut strength_by_channel = BTreeMap::new();
    if compute_strength {
        for (i, name) in OUTPUTS.iter().enumerate() {
            if noise[i] > 0.0 {
                let (ss, n) = acc[i];
                let s = if n > 0 {
                    (ss / n as f64).sqrt() / noise[i]
                } else {
                    0.0
                };
                strength_by_channel.insert((*name).to_string(), s);
            }
        }
    }
    let strength = strength_by_channel.values().fold(0.0f64, |m, v| m.max(*v));
    Ok(GeneratedCase {
        files,
        truth,
        strength_by_channel,
        strength,
    })
}

/// Adds the squared with-minus-without differences of one run (common samples) to `acc`
/// (sum, count) by channel; z_susp (index 5) with each series' mean removed.
fn accumulate_strength(acc: &mut [(f64, usize); 7], eff: &[Row], null: &[Row], noise: &[f64; 7]) {
    let n = eff.len().min(null.len());
    if n == 0 {
        return;
    }
    for i in 0..7 {
        if noise[i] <= 0.0 {
            continue;
        }
        let c = 1 + i;
        let (me, mn) = if i == 5 {
            (
                eff[..n].iter().map(|r| r[c]).sum::<f64>() / n as f64,
                null[..n].iter().map(|r| r[c]).sum::<f64>() / n as f64,
            )
        } else {
            (0.0, 0.0)
        };
        for k in 0..n {
            let d = (eff[k][c] - me) - (null[k][c] - mn);
            acc[i].0 += d * d;
        }
        acc[i].1 += n;
    }
}

/// The run CSV of noise-free rows, with the declared white noise (seeded by `seed`) added;
/// with `road_z` = (elevations under the contact point at the rows, m; their noise rms, m)
/// a `road_z` column too (its noise drawn after the outputs', so the other columns do not
/// change with it).
fn write_csv(rows: &[Row], noise: &[f64; 7], seed: u64, road_z: Option<(&[f64], f64)>) -> String {
    let mut gauss = Gaussian::new(seed);
    let mut gauss_road = Gaussian::new(seed ^ 0x0005_EED0_F0AD);
    let mut csv = String::with_capacity(rows.len() * 135);
    csv.push_str(
        "t,v_vehicle,omega_wheel,az_body,ax_body,T_brake_cmd,T_motor,Fz_tire,z_susp,az_axle",
    );
    csv.push_str(if road_z.is_some() { ",road_z\n" } else { "\n" });
    for (k, r) in rows.iter().enumerate() {
        let mut v = [0.0; 7];
        for i in 0..7 {
            v[i] = r[1 + i] + noise[i] * gauss.sample();
        }
        csv.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.3},{:.8},{:.6}",
            r[0], v[0], v[1], v[2], v[3], r[8], r[9], v[4], v[5], v[6]
        ));
        match road_z {
            Some((z, sigma)) => {
                let q = z.get(k).copied().unwrap_or(0.0) + sigma * gauss_road.sample();
                csv.push_str(&format!(",{q:.8}\n"));
            }
            None => csv.push('\n'),
        }
    }
    csv
}

/// The noise-free rows of one run and its raw road file.
struct RunOut {
    rows: Vec<Row>,
    road_csv: Option<String>,
    /// The raw road under the contact point at every row, m (ISO roads with
    /// `road_output = "road_z"` only).
    road_z: Option<Vec<f64>>,
    /// abs_braking runs with a twin log: (Σ d², samples) by channel of the isolated signal
    /// against the windowed, input-matched effect-free twin ([`windowed_sums`]).
    windowed: Option<[(f64, usize); 7]>,
}

/// Length of the strength windows of abs_braking runs, s: the diagnosis' multiple-shooting
/// window (`replay.window_s`).
pub const STRENGTH_WINDOW_S: f64 = 0.2;

/// The effect-free plant of a strength window, driven open loop by the with-effect run's
/// logged inputs (the diagnosis' view: [`Phase::Prescribed`] with the ABS command and the
/// motor torque, no ABS, no SRM electromagnetics, no truth effect), with the declared sensor
/// bandwidths.
struct TwinSys<'p, 'r, 'a> {
    plant: &'p Plant<'r>,
    /// (t s, command N·m, T_IWM N·m) by fine step, linearly interpolated.
    inputs: &'a [[f64; 3]],
    hint: usize,
    /// Braking window (command-driven) or the cruise (drive torque `t_drive`).
    braking: bool,
    /// Cruise drive torque, N·m.
    t_drive: f64,
    bw: [Option<FirstOrder>; 7],
    z_offset: f64,
    dt_out: f64,
    fine_dt: f64,
    /// Rows at or after this time belong to the next window, s.
    t_stop: f64,
    /// (row index, outputs) on the output grid.
    out: Vec<(usize, [f64; 7])>,
}

impl TwinSys<'_, '_, '_> {
    /// (command, motor torque) at `t`, linear between the logged fine steps, held beyond.
    #[inline]
    fn inputs_at(&mut self, t: f64) -> (f64, f64) {
        let x = self.inputs;
        let n = x.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        let mut j = self.hint.min(n - 1);
        while j + 1 < n && x[j + 1][0] < t {
            j += 1;
        }
        while j > 0 && x[j][0] > t {
            j -= 1;
        }
        self.hint = j;
        if j + 1 >= n || x[j][0] >= t {
            return (x[j][1], x[j][2]);
        }
        let (a, b) = (x[j], x[j + 1]);
        let span = b[0] - a[0];
        if span <= 0.0 {
            return (b[1], b[2]);
        }
        let w = (t - a[0]) / span;
        (a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]))
    }

    #[inline]
    fn phase(&mut self, t: f64) -> Phase {
        let (cmd, t_iwm) = self.inputs_at(t);
        if self.braking {
            Phase::Prescribed {
                t_cal: cmd.max(0.0),
                t_rotor: t_iwm,
            }
        } else {
            Phase::PreRoll {
                t_drive: self.t_drive + t_iwm,
            }
        }
    }
}

impl OdeSystem<N> for TwinSys<'_, '_, '_> {
    #[inline]
    fn rhs(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        let ph = self.phase(t);
        self.plant.evaluate_extra(
            ph,
            t,
            y,
            &[0.0; crate::srm::N_PHASES],
            &ExtraForces::ZERO,
            dy,
        );
    }

    fn after_step(&mut self, t: f64, y: &mut [f64; N]) -> bool {
        let ph = self.phase(t);
        let mut dy = [0.0; N];
        let s = self.plant.evaluate_extra(
            ph,
            t,
            y,
            &[0.0; crate::srm::N_PHASES],
            &ExtraForces::ZERO,
            &mut dy,
        );
        let mut raw = plant_outputs(y, &dy, &s);
        raw[5] += self.z_offset;
        let mut v = [0.0; 7];
        for i in 0..7 {
            v[i] = match &mut self.bw[i] {
                Some(f) => f.step(raw[i]),
                None => raw[i],
            };
        }
        if t < self.t_stop - 0.5 * self.fine_dt {
            let k = (t / self.dt_out).round();
            if k >= 0.0 && (t - k * self.dt_out).abs() <= 0.5 * self.fine_dt {
                self.out.push((k as usize, v));
            }
        }
        false
    }
}

/// The isolated effect signal of an abs_braking run: for every window of the with-effect run
/// (the cruise before the onset, then every [`STRENGTH_WINDOW_S`] from the onset to the end),
/// the effect-free `twin` plant (same fine step, RK4) from the with-effect state at the window
/// start, driven by the logged command and motor torque, with the declared sensor bandwidths
/// started from the effect-free filter states of the with-effect run; returns (Σ d², samples)
/// by channel of d = with-effect − twin output (z_susp: changes from the window start).
fn windowed_sums(
    twin: &Plant<'_>,
    rec: &Recorder,
    t_drive: f64,
    pre_roll: (f64, &[f64; N]),
    t_end: f64,
) -> Result<[(f64, usize); 7]> {
    let mut acc = [(0.0f64, 0usize); 7];
    let Some(log) = &rec.log else {
        return Ok(acc);
    };
    let method = Method::Rk4 { dt: rec.fine_dt };
    let quiet = &mut |_s: &StepView<'_, N>| ControlFlow::Continue(());
    // The twin's own pre-roll, from the initial condition of the with-effect run: before the
    // onset there is no feedback loop, so the twin of the cruise is the whole-run twin. Started
    // from the with-effect state at t = 0 instead, the effect-free plant began with the effect's
    // forces missing from a deflected state (a Hertzian bearing, strut friction holding the
    // strut, a progressive spring) and rang: on a bearing clearance that ringing was 8–14× the
    // effect itself in az_axle, and the case was called strong.
    let (t_pre, y_ic) = pre_roll;
    let mut y_twin: [f64; N] = if t_pre > 0.0 {
        let mut sys = TwinSys {
            plant: twin,
            inputs: &log.inputs,
            hint: 0,
            braking: false,
            t_drive,
            bw: [None; 7],
            z_offset: rec.z_offset,
            dt_out: rec.dt_out,
            fine_dt: rec.fine_dt,
            t_stop: -t_pre,
            out: Vec::new(),
        };
        let no_event = None::<&mut Event<fn(f64, &[f64; N]) -> f64>>;
        integrate::integrate(&method, &mut sys, -t_pre, y_ic, 0.0, no_event, quiet)?.y
    } else {
        *y_ic
    };
    let mut bw_twin = None;
    for (m, w) in log.windows.iter().enumerate() {
        let (t1, t_stop) = match log.windows.get(m + 1) {
            Some(next) => (next.t0, next.t0),
            None => (t_end, f64::INFINITY),
        };
        if t1 <= w.t0 + 0.5 * rec.fine_dt {
            continue;
        }
        let mut sys = TwinSys {
            plant: twin,
            inputs: &log.inputs,
            hint: w.i0,
            braking: w.braking,
            t_drive,
            bw: w.bw,
            z_offset: rec.z_offset,
            dt_out: rec.dt_out,
            fine_dt: rec.fine_dt,
            t_stop,
            out: Vec::new(),
        };
        let k0 = (w.t0 / rec.dt_out).round();
        if k0 >= 0.0 && (w.t0 - k0 * rec.dt_out).abs() <= 0.5 * rec.fine_dt {
            sys.out.push((k0 as usize, w.twin_out));
        }
        // The twin carries its own state from window to window (from its pre-roll into the
        // first) and takes only what the diagnosis' replay takes from the measurements: v and
        // ω (all longitudinal velocities and both wheel speeds shifted alike), the travelled
        // distance and the kinematic slip. Restarting it from the with-effect state instead
        // would start an effect-free rotor off its own equilibrium (e.g. on a Hertzian
        // bearing) and measure the ringing.
        let mut y0 = y_twin;
        let dv = w.y[idx::X_S + idx::VEL] - y0[idx::X_S + idx::VEL];
        for i in idx::X_T..=idx::X_S {
            y0[i + idx::VEL] += dv;
        }
        let dw = w.y[idx::TH_MR + idx::VEL] - y0[idx::TH_MR + idx::VEL];
        y0[idx::TH_T + idx::VEL] += dw;
        y0[idx::TH_MR + idx::VEL] += dw;
        let dx = w.y[idx::X_S] - y0[idx::X_S];
        for i in idx::X_T..=idx::X_S {
            y0[i] += dx;
        }
        y0[idx::LAMBDA_D] = w.y[idx::LAMBDA_D];
        let no_event = None::<&mut Event<fn(f64, &[f64; N]) -> f64>>;
        if let Some(bw) = &bw_twin {
            sys.bw = *bw;
        }
        // The twin's own deflection at the window start (z_susp compares changes).
        let z0_twin = y0[idx::Z_MS] - y0[idx::Z_S] + rec.z_offset;
        let end = integrate::integrate(&method, &mut sys, w.t0, &y0, t1, no_event, quiet)?;
        y_twin = end.y;
        bw_twin = Some(sys.bw);
        for (k, v) in &sys.out {
            let Some(r) = rec.rows.get(*k) else {
                continue;
            };
            if (r[0] - *k as f64 * rec.dt_out).abs() > 0.5 * rec.fine_dt {
                continue;
            }
            for i in 0..7 {
                let d = if i == 5 {
                    (r[1 + i] - w.eff_out[i]) - (v[i] - z0_twin)
                } else {
                    r[1 + i] - v[i]
                };
                acc[i].0 += d * d;
                acc[i].1 += 1;
            }
        }
    }
    Ok(acc)
}

/// Simulates one run of the reality with the effects `eff`; with `twin` on an abs_braking run,
/// also its windowed effect-free twin ([`windowed_sums`]).
fn simulate_run(
    gen: &GenConfig,
    eff: &Effects,
    base: &Config,
    mu_scale: f64,
    run: &GenRun,
    twin: bool,
) -> Result<RunOut> {
    let mut cfg = base.clone();
    cfg.scenario.v0_kmh = run.v0_kmh;
    cfg.scenario.surface = run.surface;
    cfg.scenario.road_class =
        RoadClass::parse(&run.road_class).ok_or_else(|| Error::InvalidConfig {
            key: format!("run.{}.road_class", run.id),
            message: format!("`{}` is not flat or A..H", run.road_class),
        })?;
    cfg.scenario.road_seed = run.road_seed;
    cfg.scenario.motor = if run.motor_on {
        MotorMode::Powered
    } else {
        MotorMode::Unpowered
    };
    // The reality has a UEMF only with the `uemf` effect.
    cfg.motor.uemf = eff.uemf.is_some();
    let braking = match run.manoeuvre.as_str() {
        "abs_braking" => true,
        "constant_speed" | "coast_down" => false,
        other => {
            return Err(Error::InvalidConfig {
                key: format!("run.{}.manoeuvre", run.id),
                message: format!("`{other}` is not abs_braking, constant_speed or coast_down"),
            })
        }
    };
    let v0 = run.v0_kmh / 3.6;
    let t_pre = 0.5;
    let braking_len = v0 * v0 / (2.0 * 0.2 * 9.81);
    cfg.road.length = (v0 * (t_pre + gen.t_cruise + run.duration_s) + braking_len + 10.0).min(1e5);
    cfg.scenario.t_max = 30.0;
    let road: RoadProfile = build_road(&cfg)?;
    let enveloped = match &eff.road_enveloping {
        Some(p) => Some(envelop_road(&road, p.length_m)?),
        None => None,
    };
    let mut plant = Plant::new(&cfg, enveloped.as_ref().unwrap_or(&road))?;
    plant.friction.c1 *= mu_scale;
    if let (Some(u), Some(m)) = (&eff.uemf, &mut plant.motor) {
        m.uemf_scale = u.scale;
    }
    let dt = gen.truth_dt;
    let method = Method::Rk4 { dt };
    let ic = plant.initial_condition(v0);
    let forces = TruthForces::new(eff, &plant, &ic.y0)?;
    let no_event = None::<&mut Event<fn(f64, &[f64; N]) -> f64>>;
    let quiet = &mut |_s: &StepView<'_, N>| ControlFlow::Continue(());

    // Pre-roll (effects and sensors run; only its final state at t = 0 is recorded), then
    // the cruise: the drive torque holds the speed.
    let pre = Phase::PreRoll {
        t_drive: ic.t_drive,
    };
    let cruise_end = match run.manoeuvre.as_str() {
        "abs_braking" => gen.t_cruise,
        "constant_speed" => gen.t_cruise + run.duration_s,
        _ => 0.0,
    };
    let rec_until = if braking { cruise_end } else { f64::INFINITY };
    let logging = twin && braking;
    let mut sys = TruthSystem::new(
        &plant,
        &forces,
        pre,
        &ic.y0,
        Held::new(eff, dt),
        Recorder::make(gen, eff, dt, logging),
        dt,
        rec_until,
    );
    let out = integrate::integrate(&method, &mut sys, -t_pre, &ic.y0, 0.0, no_event, quiet)?;
    let mut y = out.y;
    let mut t_end = 0.0;
    if cruise_end > 0.0 {
        sys.snapshot(0.0, &y, false);
    }
    let (mut held, mut rec) = (sys.held, sys.rec);
    if cruise_end > 0.0 {
        let no_event = None::<&mut Event<fn(f64, &[f64; N]) -> f64>>;
        let mut sys = TruthSystem::new(&plant, &forces, pre, &y, held, rec, dt, rec_until);
        let out = integrate::integrate(&method, &mut sys, 0.0, &y, cruise_end, no_event, quiet)?;
        y = out.y;
        (held, rec) = (sys.held, sys.rec);
    }
    if braking {
        let mut dy = [0.0; N];
        let s0 = plant.evaluate(pre, cruise_end, &y, &mut dy);
        y[idx::PID_DF] = plant.lambda_star - s0.lambda_c;
        let v_cut = cfg.scenario.v_cut_mps();
        let mut event = Event {
            g: move |_t: f64, y: &[f64; N]| y[idx::X_S + idx::VEL] - v_cut,
            direction: Direction::Falling,
            terminal: true,
        };
        let mut sys = TruthSystem::new(
            &plant,
            &forces,
            Phase::Braking,
            &y,
            held,
            rec,
            dt,
            f64::INFINITY,
        );
        sys.push_command(cruise_end, &y);
        sys.record(cruise_end, &y);
        if logging {
            sys.n_w = ((STRENGTH_WINDOW_S / dt).round() as u64).max(1);
            sys.snapshot(cruise_end, &y, true);
        }
        let out = integrate::integrate(
            &method,
            &mut sys,
            cruise_end,
            &y,
            cruise_end + 20.0,
            Some(&mut event),
            quiet,
        )?;
        t_end = out.t;
        rec = sys.rec;
    } else if run.manoeuvre == "coast_down" {
        let ph = Phase::Prescribed {
            t_cal: 0.0,
            t_rotor: 0.0,
        };
        let no_event = None::<&mut Event<fn(f64, &[f64; N]) -> f64>>;
        let mut sys = TruthSystem::new(&plant, &forces, ph, &y, held, rec, dt, f64::INFINITY);
        integrate::integrate(
            &method,
            &mut sys,
            cruise_end,
            &y,
            cruise_end + run.duration_s,
            no_event,
            quiet,
        )?;
        rec = sys.rec;
    }
    // Road file (raw profile): x = 0 at the contact point at t = 0; covers the replay pre-roll
    // behind it.
    let road_csv = match cfg.scenario.road_class {
        RoadClass::Flat => None,
        RoadClass::Iso(_) => {
            let x0 = rec.x_t0.unwrap_or(0.0);
            let lo = x0 - v0 * 0.6 - 1.0;
            let mut s = String::from("x,z\n");
            for (x, z) in road.nodes() {
                if x >= lo {
                    s.push_str(&format!("{},{}\n", x - x0, z));
                }
            }
            Some(s)
        }
    };
    let windowed = if logging {
        // The effect-free plant as the diagnosis sees it: raw road, no SRM (its torque is an
        // input), no UEMF, no truth effect.
        let mut tcfg = cfg.clone();
        tcfg.scenario.motor = MotorMode::Unpowered;
        tcfg.motor.uemf = false;
        let mut tp = Plant::new(&tcfg, &road)?;
        tp.friction.c1 *= mu_scale;
        Some(windowed_sums(
            &tp,
            &rec,
            ic.t_drive,
            (t_pre, &ic.y0),
            t_end,
        )?)
    } else {
        None
    };
    let road_z = (road_csv.is_some() && run.road_output == RoadOutput::RoadZ)
        .then(|| rec.rows.iter().map(|r| road.height(r[10])).collect());
    Ok(RunOut {
        rows: rec.rows,
        road_csv,
        road_z,
        windowed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SENSORS: &str = r#"
[sensors]
v_vehicle = { noise_rms = 0.01 }
omega_wheel = { noise_rms = 0.03 }
az_body = { noise_rms = 0.02, bandwidth_hz = 200.0 }
ax_body = { noise_rms = 0.02, bandwidth_hz = 200.0 }
Fz_tire = { noise_rms = 10.0 }
z_susp = { noise_rms = 1e-4 }
az_axle = { noise_rms = 0.1, bandwidth_hz = 400.0 }
"#;

    /// A constant-speed run on a class-C road (0.3 s recorded).
    const CRUISE: &str = r#"
[[run]]
id = "c40_C"
manoeuvre = "constant_speed"
v0_kmh = 40.0
road_class = "C"
road_seed = 7
duration_s = 0.2
"#;

    /// A short ABS stop from 20 km/h with the motor on.
    const BRAKE: &str = r#"
[[run]]
id = "b20_B_motor"
v0_kmh = 20.0
road_class = "B"
road_seed = 3
motor_on = true
"#;

    fn config(effects: &str, runs: &str) -> GenConfig {
        let text = format!(
            "name = \"t\"\nseed = 5\ntruth_dt = 1e-5\ntruth_n_tr = 20.0\nsample_rate_hz = 500.0\n\
             t_cruise = 0.1\n{SENSORS}\n[effects]\n{effects}\n{runs}"
        );
        GenConfig::from_toml_str(&text).unwrap()
    }

    /// Generates with `effects` and checks that `channel` carries the effect.
    fn shows_in(effects: &str, runs: &str, channel: &str, min: f64) -> GeneratedCase {
        let out = generate(&config(effects, runs)).unwrap();
        eprintln!("{effects}: {:?}", out.strength_by_channel);
        let s = out.strength_by_channel[channel];
        assert!(out.strength > 0.0 && s > min, "{effects}: {channel} {s}");
        assert_eq!(
            out.strength,
            out.strength_by_channel
                .values()
                .fold(0.0, |m: f64, v| m.max(*v))
        );
        out
    }

    #[test]
    fn null_case_has_zero_strength_and_needs_no_second_pass() {
        let g = config("", CRUISE);
        let a = generate(&g).unwrap();
        assert_eq!(a.strength, 0.0);
        assert_eq!(a.strength_by_channel.len(), 7);
        assert!(a.strength_by_channel.values().all(|v| *v == 0.0));
        let b = generate_with(&g, false).unwrap();
        assert_eq!(a.files, b.files);
        assert!(b.strength_by_channel.is_empty());
        // 0.3 s at 500 Hz from t = 0.
        let csv = &a.files.iter().find(|(n, _)| n == "c40_C.csv").unwrap().1;
        assert_eq!(csv.lines().count(), 1 + 151);
        assert!(csv.lines().nth(1).unwrap().starts_with("0.000000,"));
    }

    #[test]
    fn strength_is_zero_without_difference() {
        // An effect that cannot act: brake ripple on a run without braking.
        let out = generate(&config("brake_torque_ripple = { amplitude = 0.1 }", CRUISE)).unwrap();
        assert_eq!(out.strength, 0.0, "{:?}", out.strength_by_channel);
    }

    #[test]
    fn gen_accel_lowpass() {
        shows_in("accel_lowpass = { fc_hz = 20.0 }", CRUISE, "az_body", 0.5);
    }

    #[test]
    fn gen_brake_lag() {
        shows_in(
            "brake_lag = { tau_s = 0.03, dead_time_s = 0.008 }",
            BRAKE,
            "ax_body",
            0.5,
        );
    }

    #[test]
    fn gen_susp_friction() {
        shows_in("susp_friction = { f_c_n = 80.0 }", CRUISE, "az_body", 0.5);
    }

    #[test]
    fn gen_damper_asymmetry() {
        shows_in("damper_asymmetry = { ratio = 2.0 }", CRUISE, "az_body", 0.5);
    }

    #[test]
    fn gen_bearing_clearance() {
        shows_in(
            "bearing_clearance = { clearance_m = 5e-5 }",
            CRUISE,
            "az_axle",
            0.1,
        );
    }

    #[test]
    fn a_per_axis_clearance_shows_fore_and_aft_where_a_radial_dead_zone_hardly_shows() {
        // Braking presses the rotor against one side of its fore-and-aft play: on each axis the
        // clearance is crossed at the brake onset; a radial dead zone, always loaded by the
        // wheel load, only softens the bearing tangentially (k_bear δ_0/(δ_0 + c)).
        const STOP: &str = "[[run]]\nid = \"b50\"\nmanoeuvre = \"abs_braking\"\n\
                            v0_kmh = 50.0\nroad_class = \"C\"\nroad_seed = 7\nduration_s = 0.5\n";
        let ax = |form: &str| {
            let e = format!("bearing_clearance = {{ clearance_m = 2e-4, form = \"{form}\" }}");
            shows_in(&e, STOP, "ax_body", 0.0).strength_by_channel["ax_body"]
        };
        let (axes, radial) = (ax("dead_zone_axes"), ax("dead_zone"));
        eprintln!("ax_body strength: per axis {axes}, radial dead zone {radial}");
        assert!(axes > 3.0 * radial, "{axes} {radial}");
    }

    #[test]
    fn braking_strength_has_no_restart_ringing() {
        // The Hertzian bearing is stiffer than k_bear about the same static position: an
        // effect-free twin started from the with-effect state at t = 0 rings in az_axle (it
        // measured 16× the noise on a case whose whole-run difference was about 1×). With its
        // own pre-roll, the braking run's strength stays of the order of a cruise run's at the
        // same speed and road (the braking load changes the bearing's operating point a little).
        let strength = |manoeuvre: &str| {
            let text = format!(
                "name = \"t\"\nseed = 5\ntruth_dt = 1e-5\nsample_rate_hz = 1000.0\n\
                 t_cruise = 0.3\n{SENSORS}\n[effects]\n\
                 bearing_clearance = {{ clearance_m = 5e-5 }}\n\
                 [[run]]\nid = \"r\"\nmanoeuvre = \"{manoeuvre}\"\nv0_kmh = 54.0\n\
                 road_class = \"C\"\nroad_seed = 7\nduration_s = 0.3\n"
            );
            let g = GenConfig::from_toml_str(&text).unwrap();
            generate(&g).unwrap().strength_by_channel["az_axle"]
        };
        let (b, c) = (strength("abs_braking"), strength("constant_speed"));
        eprintln!("az_axle strength: braking {b}, cruise {c}");
        assert!(b > 0.0 && b < 3.0 * c, "braking {b}, cruise {c}");
    }

    #[test]
    fn gen_static_eccentricity() {
        shows_in(
            "static_eccentricity = { m_e_kgm = 0.002 }",
            CRUISE,
            "az_axle",
            0.1,
        );
    }

    #[test]
    fn gen_road_output_road_z_is_the_road_file_under_the_contact_point() {
        let file = generate(&config("", BRAKE)).unwrap();
        let rz = generate(&config(
            "",
            &BRAKE.replace("[[run]]", "[[run]]\nroad_output = \"road_z\""),
        ))
        .unwrap();
        let cls = generate(&config(
            "",
            &BRAKE.replace("[[run]]", "[[run]]\nroad_output = \"class\""),
        ))
        .unwrap();
        let get = |c: &GeneratedCase, pre: &str| -> String {
            c.files
                .iter()
                .find(|(n, _)| n.starts_with(pre))
                .map(|(_, t)| t.clone())
                .unwrap_or_default()
        };
        // The declared road: a file, or only the class (no seed: the profile is not revealed).
        assert!(get(&file, "case.toml").contains("road = { file = "));
        for c in [&rz, &cls] {
            assert!(get(c, "case.toml").contains("road = { iso_class = \"B\" }"));
            assert!(get(c, "road_").is_empty(), "no road file");
        }
        // Every other column is the same, sample for sample; road_z only in the road_z case.
        let rows = |c: &GeneratedCase| -> Vec<Vec<f64>> {
            let csv = c
                .files
                .iter()
                .find(|(n, _)| n.ends_with(".csv") && !n.starts_with("road_"))
                .unwrap();
            csv.1
                .lines()
                .skip(1)
                .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
                .collect()
        };
        let (a, b, k) = (rows(&file), rows(&rz), rows(&cls));
        assert_eq!(a, k);
        assert_eq!(a.len(), b.len());
        assert!(a
            .iter()
            .zip(&b)
            .all(|(x, y)| y.len() == x.len() + 1 && x[..] == y[..x.len()]));
        // road_z is the road file's profile at the contact point: at t = 0 (x = 0) exactly,
        // and within the contact point's lag behind the body's travel after it.
        let road: Vec<(f64, f64)> = get(&file, "road_")
            .lines()
            .skip(1)
            .map(|l| {
                let (x, z) = l.split_once(',').unwrap();
                (x.parse().unwrap(), z.parse().unwrap())
            })
            .collect();
        let at = |x: f64| {
            let j = road.partition_point(|p| p.0 <= x).clamp(1, road.len() - 1);
            let ((x0, z0), (x1, z1)) = (road[j - 1], road[j]);
            z0 + (z1 - z0) * (x - x0) / (x1 - x0)
        };
        let z0 = b[0][10];
        assert!(
            (z0 - at(0.0)).abs() < 1e-7,
            "road_z {z0} against the file's {}",
            at(0.0)
        );
        // Cruising (t < 0.1 s), the contact point is where the body's travel says; braking,
        // it falls behind (the hub compliance): tracked sample by sample within ±2 mm of the
        // previous lag, the file's height there is road_z.
        let (mut x, mut lag, mut cruise, mut braking) = (0.0, 0.0f64, 0.0f64, 0.0f64);
        for i in 1..b.len() {
            x += 0.5 * (b[i][1] + b[i - 1][1]) * (b[i][0] - b[i - 1][0]);
            let e = |l: f64| (b[i][10] - at(x - l)).abs();
            if b[i][0] < 0.1 {
                cruise = cruise.max(e(0.0));
            } else {
                lag = (-20..=20)
                    .map(|k| lag + 1e-4 * k as f64)
                    .min_by(|p, q| e(*p).total_cmp(&e(*q)))
                    .unwrap();
                braking = braking.max(e(lag));
            }
        }
        eprintln!(
            "road_z vs road file: cruise {cruise:.2e} m, braking {braking:.2e} m at lag {lag:.3} m"
        );
        assert!(
            cruise < 2e-5,
            "road_z departs from the road file by {cruise} m cruising"
        );
        assert!(
            braking < 2e-5,
            "road_z departs from the road file by {braking} m braking"
        );
        assert!(
            lag > 0.01,
            "the contact point falls behind the body under braking: {lag} m"
        );
    }

    #[test]
    fn gen_road_enveloping_keeps_the_raw_road_file() {
        let out = shows_in(
            "road_enveloping = { length_m = 0.15 }",
            CRUISE,
            "Fz_tire",
            0.5,
        );
        let null = generate(&config("", CRUISE)).unwrap();
        // The case's road file is the raw profile (the contact point at t = 0, hence the
        // x origin, moves slightly with the dynamics, so compare the heights).
        let heights = |c: &GeneratedCase| -> Vec<String> {
            let text = &c
                .files
                .iter()
                .find(|(n, _)| n.starts_with("road_"))
                .unwrap()
                .1;
            text.lines()
                .skip(1)
                .map(|l| l.split(',').nth(1).unwrap().to_string())
                .collect()
        };
        let (a, b) = (heights(&out), heights(&null));
        let k = b.iter().position(|z| *z == a[0]).expect("raw heights");
        let n = a.len().min(b.len() - k);
        assert!(n > a.len() * 9 / 10);
        assert_eq!(a[..n], b[k..k + n]);
    }

    #[test]
    fn gen_wheel_speed_quantization() {
        shows_in(
            "wheel_speed_quantization = { teeth = 48, latency_s = 0.002 }",
            CRUISE,
            "omega_wheel",
            0.5,
        );
    }

    #[test]
    fn gen_uemf() {
        shows_in("uemf = { scale = 3.0 }", BRAKE, "az_axle", 0.01);
    }

    #[test]
    fn gen_progressive_spring() {
        shows_in(
            "progressive_spring = { k3_n_per_m3 = 5e9 }",
            CRUISE,
            "z_susp",
            0.1,
        );
    }

    #[test]
    fn gen_brake_torque_ripple() {
        shows_in(
            "brake_torque_ripple = { amplitude = 0.1, order = 2.0 }",
            BRAKE,
            "omega_wheel",
            0.5,
        );
    }

    #[test]
    fn gen_all_effects_at_once_in_every_manoeuvre() {
        let all = "brake_lag = { tau_s = 0.03, dead_time_s = 0.008 }\n\
                   accel_lowpass = { fc_hz = 20.0 }\nsusp_friction = { f_c_n = 80.0 }\n\
                   damper_asymmetry = { ratio = 2.0 }\nbearing_clearance = { clearance_m = 5e-5 }\n\
                   static_eccentricity = { m_e_kgm = 0.002 }\nroad_enveloping = { length_m = 0.15 }\n\
                   wheel_speed_quantization = { teeth = 48, latency_s = 0.002 }\n\
                   uemf = { scale = 3.0 }\nprogressive_spring = { k3_n_per_m3 = 5e8 }\n\
                   brake_torque_ripple = { amplitude = 0.1 }";
        let coast = "[[run]]\nid = \"k40\"\nmanoeuvre = \"coast_down\"\nv0_kmh = 40.0\n\
                     road_class = \"B\"\nduration_s = 0.2\n";
        let out = generate(&config(all, &format!("{BRAKE}{coast}"))).unwrap();
        eprintln!("all: {:?}", out.strength_by_channel);
        assert!(out.strength > 1.0);
        let cfg = config(all, &format!("{BRAKE}{coast}"));
        let text = crate::diagnose::reader::read_case(&out.files[0].1, &mut |name: &str| {
            out.files
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t.clone())
        });
        assert!(text.is_ok(), "{:?}", text.err());
        assert_eq!(cfg.effects.ids().len(), 11);
    }

    /// The whole-run twin's strength (the definition before the windowed one) by channel.
    fn whole_run_strength(g: &GenConfig) -> BTreeMap<String, f64> {
        let (base, mu, _) = g.truth_params().unwrap();
        let noise: [f64; 7] =
            core::array::from_fn(|i| sensor_spec(&g.sensors, OUTPUTS[i]).noise_rms.unwrap_or(0.0));
        let mut acc = [(0.0, 0); 7];
        for run in &g.run {
            let a = simulate_run(g, &g.effects, &base, mu, run, false).unwrap();
            let b = simulate_run(g, &Effects::default(), &base, mu, run, false).unwrap();
            accumulate_strength(&mut acc, &a.rows, &b.rows, &noise);
        }
        OUTPUTS
            .iter()
            .enumerate()
            .filter(|(i, _)| noise[*i] > 0.0)
            .map(|(i, n)| {
                (
                    (*n).to_string(),
                    (acc[i].0 / acc[i].1 as f64).sqrt() / noise[i],
                )
            })
            .collect()
    }

    #[test]
    fn windowed_strength_of_a_tiny_brake_lag_is_small() {
        let tiny = generate(&config(
            "brake_lag = { tau_s = 5e-4, dead_time_s = 1e-4 }",
            BRAKE,
        ))
        .unwrap();
        let big = generate(&config(
            "brake_lag = { tau_s = 0.02, dead_time_s = 0.0 }",
            BRAKE,
        ))
        .unwrap();
        let old = whole_run_strength(&config(
            "brake_lag = { tau_s = 5e-4, dead_time_s = 1e-4 }",
            BRAKE,
        ));
        eprintln!(
            "tiny {:?}\nbig {:?}\ntiny (whole-run twin) {old:?}",
            tiny.strength_by_channel, big.strength_by_channel
        );
        // Input-matched, the lag's signal is linear in its delay (≈ 2τ + dead time: 1.1 ms
        // against 40 ms, and a bare fine-step hold measures ≈ 0.01): no chaotic ABS drift. The
        // tiny lag still moves omega_wheel / ax_body by ≈ 2 noise RMS on this stop (measured
        // 2.05), so it stays above the brief's 1.5.
        assert!(tiny.strength < 3.0, "{}", tiny.strength);
        assert!(
            tiny.strength < 0.2 * big.strength,
            "{} vs {}",
            tiny.strength,
            big.strength
        );
    }

    #[test]
    fn windowed_strength_of_a_null_braking_case_is_zero() {
        let a = generate(&config("", BRAKE)).unwrap();
        assert_eq!(a.strength, 0.0);
        assert_eq!(a.strength_by_channel.len(), 7);
        assert!(a.strength_by_channel.values().all(|v| *v == 0.0));
        // An effect that does not act runs the windowed twin: its floor (linear interpolation of
        // the logged inputs between fine steps) is far below any visible effect.
        let b = generate(&config("brake_torque_ripple = { amplitude = 0.0 }", BRAKE)).unwrap();
        assert!(b.strength < 1e-2, "{:?}", b.strength_by_channel);
    }

    #[test]
    fn windowed_strength_of_sensor_effects_is_their_direct_signal() {
        for (eff, ch) in [
            ("accel_lowpass = { fc_hz = 20.0 }", "az_body"),
            ("accel_lowpass = { fc_hz = 20.0 }", "ax_body"),
            (
                "wheel_speed_quantization = { teeth = 48, latency_s = 0.002 }",
                "omega_wheel",
            ),
        ] {
            let g = config(eff, BRAKE);
            let windowed = generate(&g).unwrap().strength_by_channel[ch];
            // Sensor-stage effects leave the plant alone: the whole-run twin is the direct
            // filtered-minus-unfiltered (resp. tone-ring-minus-continuous) signal.
            let direct = whole_run_strength(&g)[ch];
            eprintln!("{eff} {ch}: windowed {windowed}, direct {direct}");
            assert!(direct > 1.0, "{direct}");
            assert!(
                (windowed / direct - 1.0).abs() < 0.05,
                "{eff} {ch}: {windowed} vs {direct}"
            );
        }
    }

    /// Old (whole-run twin) and new strength of single effects at the defaults of
    /// params/diagnose/all_effects.toml (`--ignored --nocapture`, about a minute).
    #[test]
    #[ignore]
    fn strength_table_all_effects_defaults() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../params/diagnose/all_effects.toml"
        ))
        .unwrap();
        let effects = [
            "brake_lag = { tau_s = 0.03, dead_time_s = 0.008 }",
            "brake_lag = { tau_s = 4.7e-4, dead_time_s = 1.2e-4 }",
            "accel_lowpass = { fc_hz = 20.0, zeta = 0.7 }",
            "susp_friction = { f_c_n = 80.0 }",
            "damper_asymmetry = { ratio = 2.0 }",
            "bearing_clearance = { clearance_m = 5e-5 }",
            "static_eccentricity = { m_e_kgm = 0.002 }",
            "road_enveloping = { length_m = 0.15 }",
            "wheel_speed_quantization = { teeth = 48, latency_s = 0.002 }",
            "uemf = { scale = 1.0 }",
            "progressive_spring = { k3_n_per_m3 = 5e8 }",
            "brake_torque_ripple = { amplitude = 0.1, order = 2.0 }",
        ];
        let only_brake = std::env::var("ONLY_BRAKE").is_ok();
        std::thread::scope(|sc| {
            let hs: Vec<_> = effects
                .iter()
                .map(|e| {
                    let t = text.replace("[effects]", &format!("[effects]\n{e}"));
                    sc.spawn(move || {
                        let mut g = GenConfig::from_toml_str(&t).unwrap();
                        if only_brake {
                            g.run.truncate(1);
                        }
                        let new = generate(&g).unwrap();
                        let old = whole_run_strength(&g);
                        let arg = |m: &BTreeMap<String, f64>| {
                            m.iter()
                                .fold(("", 0.0f64), |a, (k, v)| if *v > a.1 { (k, *v) } else { a })
                                .0
                                .to_string()
                        };
                        let om = old.values().fold(0.0f64, |m, v| m.max(*v));
                        format!(
                            "| `{e}` | {om:.3} ({}) | {:.3} ({}) |",
                            arg(&old),
                            new.strength,
                            arg(&new.strength_by_channel)
                        )
                    })
                })
                .collect();
            for h in hs {
                eprintln!("{}", h.join().unwrap());
            }
        });
    }

    #[test]
    fn bad_effect_parameters_are_config_errors() {
        let e = generate(&config("susp_friction = { f_c_n = -5.0 }", CRUISE)).unwrap_err();
        assert!(
            matches!(&e, Error::InvalidConfig { key, .. } if key == "effects.susp_friction.f_c_n"),
            "{e:?}"
        );
        let e = generate(&config(
            "bearing_clearance = { clearance_m = 0.005 }",
            CRUISE,
        ))
        .unwrap_err();
        assert!(
            matches!(&e, Error::InvalidConfig { key, .. } if key == "effects.bearing_clearance.clearance_m"),
            "{e:?}"
        );
        let text =
            format!("{SENSORS}\n[effects]\nsusp_friction = {{ f_c_n = 80.0, fc = 1.0 }}\n{CRUISE}");
        assert!(GenConfig::from_toml_str(&text).is_err());
    }

    #[test]
    fn uemf_scale_zero_equals_uemf_off() {
        let mut cfg = Config::default();
        cfg.scenario.motor = MotorMode::Powered;
        let road = RoadProfile::flat();
        let mut on = Plant::new(&cfg, &road).unwrap();
        cfg.motor.uemf = false;
        let off = Plant::new(&cfg, &road).unwrap();
        let ic = on.initial_condition(10.0);
        let mut y = ic.y0;
        for k in 0..4 {
            y[idx::I1 + k] = 40.0 + 10.0 * k as f64;
        }
        y[idx::Z_MR] += 2e-5;
        y[idx::X_MR] += 1e-5;
        let u = [0.0; 4];
        let (mut d_on, mut d_off, mut d_one) = ([0.0; N], [0.0; N], [0.0; N]);
        let s1 = on.evaluate_with(Phase::Braking, 0.0, &y, &u, &mut d_one);
        assert!(s1.f_uz != 0.0 && s1.f_ux != 0.0);
        on.motor.as_mut().unwrap().uemf_scale = 0.0;
        let s_on = on.evaluate_with(Phase::Braking, 0.0, &y, &u, &mut d_on);
        let s_off = off.evaluate_with(Phase::Braking, 0.0, &y, &u, &mut d_off);
        assert_eq!(d_on, d_off);
        assert_eq!(s_on.f_uz, 0.0);
        assert_eq!(s_off.f_uz, 0.0);
        // And the scale is linear.
        on.motor.as_mut().unwrap().uemf_scale = 3.0;
        let s3 = on.evaluate_with(Phase::Braking, 0.0, &y, &u, &mut d_on);
        assert!((s3.f_uz - 3.0 * s1.f_uz).abs() <= 1e-12 * s1.f_uz.abs());
    }
}
