//! # Replay driven by the measurements, over short re-initialised windows (multiple shooting)
//!
//! The model is driven by the measured inputs: `T_brake_cmd` as the caliper torque (the ABS is
//! not re-simulated: [`Phase::Prescribed`]), `T_motor` as a prescribed motor braking torque
//! (T_IWM = −T_motor; the SRM's electromagnetics are not simulated), the measured road profile,
//! the initial speed. A pure open-loop replay of ABS braking diverges (the wheel-slip dynamics
//! are unstable beyond the friction peak), so the run is cut into windows of `window_s`; at the
//! start of each window the measured v_vehicle and omega_wheel (and the travelled distance
//! ∫v dt) are imposed, shifting all longitudinal velocities (resp. both wheel speeds) by the
//! same amount so that no damper sees a jump, while every other state (vertical dynamics, slip
//! filter λ_d, sidewall and hub deflections) is carried over from the end of the previous
//! window. At t = 0 the state is the model's static equilibrium at the measured speed after a
//! pre-roll over the measured road. Nothing else from the measurements enters the model, so
//! a discrepancy still shows up within each window (see `docs/diagnosis.md`).

use core::ops::ControlFlow;

use super::effects::{self, EffectId, EffectValue, PlantAddons};
use super::reader::{Manoeuvre, RunData, RunRoad};
use super::signal::{cumulative_trapezoid, interp};
use crate::integrate::{self, Method, OdeSystem, StepView};
use crate::params::{Config, MotorMode, ParamInfo, RoadClass};
use crate::road::RoadProfile;
use crate::simulate::build_road;
use crate::vehicle::{idx, ExtraForces, Phase, Plant, N};

/// State size of the replay: the plant's N states and the strut-friction bristle.
const NA: usize = N + 1;
/// Index of the strut-friction bristle's normalised deflection s (-) in the replay state
/// ([`effects::DahlFriction`]; constant 0 without strut friction).
const Z_BRISTLE: usize = N;

/// The plant's part of a replay state.
#[inline]
fn plant_part(y: &[f64; NA]) -> &[f64; N] {
    y.first_chunk::<N>().expect("N < NA")
}

/// The replay state of plant state `y` with relaxed friction bristles.
fn augmented(y: &[f64; N]) -> [f64; NA] {
    let mut out = [0.0; NA];
    out[..N].copy_from_slice(y);
    out
}
use crate::Result;

/// A parameter the calibration may adjust, as a factor on its nominal value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CalParam {
    /// Sprung mass m_s.
    MS,
    /// Suspension stiffness k_sus.
    KSus,
    /// Suspension damping c_sus.
    CSus,
    /// Scale of the Burckhardt c1 (peak friction).
    MuScale,
    /// Sidewall stiffness k_trd.
    KTrd,
    /// Rotor (wheel + motor rotor) mass m_mr.
    MMr,
    /// Stator + axle mass m_ms.
    MMs,
    /// Rotor polar inertia I_mr.
    IMr,
    /// Bearing stiffness k_bear.
    KBear,
    /// Tangential tyre-ring stiffness k_trt.
    KTrt,
}

impl CalParam {
    /// Key used in reports (`vehicle.m_s`, …, `friction.c1_scale`).
    pub fn key(self) -> &'static str {
        match self {
            Self::MS => "vehicle.m_s",
            Self::KSus => "vehicle.k_sus",
            Self::CSus => "vehicle.c_sus",
            Self::MuScale => "friction.c1_scale",
            Self::KTrd => "tire.k_trd",
            Self::MMr => "vehicle.m_mr",
            Self::MMs => "vehicle.m_ms",
            Self::IMr => "vehicle.I_mr",
            Self::KBear => "vehicle.k_bear",
            Self::KTrt => "tire.k_trt",
        }
    }

    /// Nominal value in `cfg` (1 for the friction scale).
    pub fn nominal(self, cfg: &Config) -> f64 {
        match self {
            Self::MS => cfg.vehicle.m_s,
            Self::KSus => cfg.vehicle.k_sus,
            Self::CSus => cfg.vehicle.c_sus,
            Self::MuScale => 1.0,
            Self::KTrd => cfg.tire.k_trd,
            Self::MMr => cfg.vehicle.m_mr,
            Self::MMs => cfg.vehicle.m_ms,
            Self::IMr => cfg.vehicle.i_mr,
            Self::KBear => cfg.vehicle.k_bear,
            Self::KTrt => cfg.tire.k_trt,
        }
    }
}

/// Replay settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    /// Window length of the multiple shooting, s.
    pub window_s: f64,
    /// RK4 step of the diagnosed model, s (at most [`max_step_samples`](Self::max_step_samples)
    /// sample intervals: [`step`](Self::step)).
    pub dt: f64,
    /// Longest step as a multiple of the run's median sample interval (-): the step never
    /// spans more than this many samples of the measured inputs.
    pub max_step_samples: f64,
    /// Pre-roll over the measured road before t = 0, s (shortened to the road available).
    pub t_pre: f64,
    /// Brake command above which the brake is considered applied, N·m.
    pub brake_on_nm: f64,
    /// For the replay floor: perturb every reset by the fit of a fresh white-noise
    /// realisation of rms (σ_v, σ_ω) with this seed (None: exact resets).
    pub reset_jitter: Option<(f64, f64, u64)>,
    /// Restart the contact slip λ_d at the kinematic slip of the reset state at every window.
    pub reset_slip: bool,
    /// Shift of the window grid, as a fraction of `window_s` in [0, 1): after each restart
    /// (t = 0, the brake onset, the end of a gap) the first reset comes after
    /// (1 − shift)·`window_s`, the later ones every `window_s`. The gap map compares the
    /// default grid with the grid shifted by ½ ([`GAP_GRID_SHIFT`]).
    pub grid_shift: f64,
}

impl ReplayOptions {
    /// Default and valid range of `window_s`, `dt`, `max_step_samples` and `t_pre`, in that
    /// order (the defaults of [`Default`]).
    pub const LIMITS: [ParamInfo; 4] = [
        replay_param(
            "window_s",
            "s",
            0.2,
            1e-3,
            10.0,
            "window of the multiple shooting",
        ),
        // 2e-4 s: 5 steps per sample at 1 kHz, ωΔt ≤ 0.35 for the fastest mode (the rotor on
        // its bearing, 281 Hz); 1e-4 s gave the same diagnoses at 1.5× the time
        // (docs/diagnosis.md §2 "Step").
        replay_param("dt", "s", 2e-4, 1e-6, 1e-3, "RK4 step of the replay"),
        replay_param(
            "max_step_samples",
            "1",
            1.0,
            1e-3,
            10.0,
            "longest step in samples",
        ),
        replay_param("t_pre", "s", 0.5, 0.0, 10.0, "pre-roll before t = 0"),
    ];

    /// The RK4 step for a run sampled at the times `t` (s): [`dt`](Self::dt), shortened to
    /// [`max_step_samples`](Self::max_step_samples) median sample intervals.
    pub fn step(&self, t: &[f64]) -> f64 {
        let dt_m = super::median_dt(t);
        if dt_m.is_finite() && dt_m > 0.0 {
            self.dt.min(self.max_step_samples * dt_m)
        } else {
            self.dt
        }
    }

    /// Checks the settings against [`LIMITS`](Self::LIMITS); the error names the
    /// `replay.*` field, its range and its default.
    pub fn validate(&self) -> Result<()> {
        let values = [self.window_s, self.dt, self.max_step_samples, self.t_pre];
        for (info, v) in Self::LIMITS.iter().zip(values) {
            info.check("replay", v)?;
        }
        Ok(())
    }

    /// The same options with half the step (the refined model of the replay floor).
    pub fn refined(&self) -> Self {
        Self {
            dt: 0.5 * self.dt,
            max_step_samples: 0.5 * self.max_step_samples,
            ..*self
        }
    }
}

/// A [`ReplayOptions::LIMITS`] entry.
const fn replay_param(
    key: &'static str,
    unit: &'static str,
    default: f64,
    min: f64,
    max: f64,
    doc: &'static str,
) -> ParamInfo {
    ParamInfo {
        key,
        symbol: key,
        unit,
        default,
        min,
        max,
        source: "docs/diagnosis.md §2",
        doc,
    }
}

impl Default for ReplayOptions {
    fn default() -> Self {
        let [window, dt, max_step, t_pre] = Self::LIMITS;
        Self {
            window_s: window.default,
            dt: dt.default,
            max_step_samples: max_step.default,
            t_pre: t_pre.default,
            brake_on_nm: 5.0,
            reset_jitter: None,
            reset_slip: true,
            grid_shift: 0.0,
        }
    }
}

/// Simulated signals at the measurement times (before the sensor stage).
#[derive(Debug, Clone, Default)]
pub struct SimOutputs {
    /// Times (the measured ones).
    pub t: Vec<f64>,
    /// Channels of [`super::sensors::OUTPUTS`].
    pub ch: [Vec<f64>; 7],
    /// Contact slip λ_d.
    pub lambda_d: Vec<f64>,
    /// Measured-slip signal λ_c of the model.
    pub lambda_c: Vec<f64>,
    /// Window start times.
    pub window_starts: Vec<f64>,
    /// Static wheel load, N.
    pub w_static: f64,
}

/// Inputs of one run as the replay sees them.
struct Inputs<'a> {
    t: &'a [f64],
    t_cmd: &'a [f64],
    t_motor: Option<&'a [f64]>,
    /// Rotor angle ∫ω dt of the measured wheel speed (rad, 0 at t[0]), for the effects that
    /// need the angle coherent over the run (the UEMF's stroke sequence, the imbalance's
    /// phase): the replay's own angle drifts by the open-loop ω error of every window.
    theta: Option<&'a [f64]>,
    t_onset: f64,
    t_drive: f64,
    drive_always: bool,
}

impl Inputs<'_> {
    /// Motor braking torque T_motor at t, N·m.
    #[inline]
    fn motor(&self, t: f64, hint: &mut usize) -> f64 {
        self.t_motor.map_or(0.0, |x| interp(self.t, x, t, hint))
    }

    /// Measured rotor angle at t (rad), or `fallback` (the state's) without one.
    #[inline]
    fn angle(&self, t: f64, hint: &mut usize, fallback: f64) -> f64 {
        self.theta.map_or(fallback, |x| interp(self.t, x, t, hint))
    }

    #[inline]
    fn phase(&self, t: f64, hint: &mut usize) -> Phase {
        let mut h2 = *hint;
        // Before the onset sample the brake is off (no ramp across the onset step).
        let c = if t < self.t_onset {
            0.0
        } else {
            interp(self.t, self.t_cmd, t, hint)
        };
        let m = self.t_motor.map_or(0.0, |x| interp(self.t, x, t, &mut h2));
        let drive = if self.drive_always || t < self.t_onset {
            self.t_drive
        } else {
            0.0
        };
        Phase::Prescribed {
            t_cal: c.max(0.0),
            t_rotor: drive - m,
        }
    }
}

struct ReplaySys<'p, 'r, 'a> {
    plant: &'p Plant<'r>,
    inputs: &'a Inputs<'a>,
    addons: PlantAddons,
    hint: usize,
    hint_m: usize,
}

impl ReplaySys<'_, '_, '_> {
    #[inline]
    fn extra(&mut self, t: f64, y: &[f64; N], z_b: f64) -> ExtraForces {
        if self.addons.needs_angle() {
            // Both on the sample grid: one hint serves the two lookups at the same t.
            let tm = self.inputs.motor(t, &mut self.hint_m);
            let th = self.inputs.angle(t, &mut self.hint_m, y[idx::TH_MR]);
            self.addons.forces_at(y, z_b, tm, th)
        } else {
            self.addons.forces(y, z_b, 0.0)
        }
    }
}

impl OdeSystem<NA> for ReplaySys<'_, '_, '_> {
    #[inline]
    fn rhs(&mut self, t: f64, ya: &[f64; NA], dya: &mut [f64; NA]) {
        let (y, z_b) = (plant_part(ya), ya[Z_BRISTLE]);
        let ph = self.inputs.phase(t, &mut self.hint);
        let ex = self.extra(t, y, z_b);
        let dy = dya.first_chunk_mut::<N>().expect("N < NA");
        self.plant
            .evaluate_extra(ph, t, y, &[0.0; crate::srm::N_PHASES], &ex, dy);
        dya[Z_BRISTLE] = self.addons.bristle_rate(y, z_b);
    }
}

/// The pre-roll with the plant-stage effects (no motor current, brakes off).
struct PreRollSys<'p, 'r> {
    plant: &'p Plant<'r>,
    phase: Phase,
    addons: PlantAddons,
}

impl OdeSystem<NA> for PreRollSys<'_, '_> {
    #[inline]
    fn rhs(&mut self, t: f64, ya: &[f64; NA], dya: &mut [f64; NA]) {
        let (y, z_b) = (plant_part(ya), ya[Z_BRISTLE]);
        let ex = self.addons.forces(y, z_b, 0.0);
        let dy = dya.first_chunk_mut::<N>().expect("N < NA");
        self.plant
            .evaluate_extra(self.phase, t, y, &[0.0; crate::srm::N_PHASES], &ex, dy);
        dya[Z_BRISTLE] = self.addons.bristle_rate(y, z_b);
    }
}

/// The model configuration of a run with calibration factors applied.
pub fn run_config(base: &Config, run: &RunData, factors: &[(CalParam, f64)], dt: f64) -> Config {
    let mut cfg = base.clone();
    cfg.scenario.motor = MotorMode::Unpowered;
    cfg.scenario.v0_kmh = (run.v0_mps * 3.6).max(2.0);
    cfg.scenario.v_cut_kmh = cfg.scenario.v_cut_kmh.min(0.5 * cfg.scenario.v0_kmh);
    cfg.solver.dt = dt;
    for (p, f) in factors {
        match p {
            CalParam::MS => cfg.vehicle.m_s *= f,
            CalParam::KSus => cfg.vehicle.k_sus *= f,
            CalParam::CSus => cfg.vehicle.c_sus *= f,
            CalParam::KTrd => cfg.tire.k_trd *= f,
            CalParam::MMr => cfg.vehicle.m_mr *= f,
            CalParam::MMs => cfg.vehicle.m_ms *= f,
            CalParam::IMr => cfg.vehicle.i_mr *= f,
            CalParam::KBear => cfg.vehicle.k_bear *= f,
            CalParam::KTrt => cfg.tire.k_trt *= f,
            CalParam::MuScale => {}
        }
    }
    cfg
}

/// The road of a run for the model.
pub fn run_road(cfg: &Config, run: &RunData) -> Result<RoadProfile> {
    match &run.road {
        RunRoad::Flat => Ok(RoadProfile::flat()),
        RunRoad::Measured { x, z, .. } => RoadProfile::from_points(x, z, cfg.road.ds),
        // A class without a seed gives the road's statistics, not its profile: a realisation
        // of the class would be a wrong road, and the replay runs on the class's mean (flat).
        RunRoad::Iso { seed: None, .. } => Ok(RoadProfile::flat()),
        RunRoad::Iso {
            class,
            seed: Some(seed),
        } => {
            let mut c = cfg.clone();
            c.scenario.road_class = RoadClass::Iso(*class);
            c.scenario.road_seed = *seed;
            let v = run
                .col("v_vehicle")
                .map_or(20.0, |v| v.iter().fold(0.0f64, |m, x| m.max(*x)));
            let dur = run.t().last().copied().unwrap_or(1.0);
            c.road.length = (v * (dur + 1.0) + 10.0).min(1e5);
            build_road(&c)
        }
    }
}

/// Brake onset: first time the command exceeds `on` (∞ if never).
pub fn onset_time(t: &[f64], t_cmd: &[f64], on: f64) -> f64 {
    t.iter()
        .zip(t_cmd)
        .find(|(_, c)| **c > on)
        .map_or(f64::INFINITY, |(t, _)| *t)
}

/// Half-width (samples) of the local linear fit that gives the reset values.
pub const RESET_HALF: usize = 3;

/// Departure of a replayed wheel's kinematic slip from a reference wheel's, r_t·|Δω|/v (−),
/// at which a sample counts as a runaway of the open-loop wheel: past the friction peak the
/// wheel-slip dynamics are unstable, and a replay window's reset (measured v and ω at its
/// start, the ABS's measured command prescribed) does not hold a model wheel that a few
/// newtons less of grip send into lock within the window. 0.1 is 5–30× the slip noise of the
/// sensors (ω noise of 0.02 rad/s at 2–14 m/s) and twice the ABS's slip band about its target.
/// Seed-2050 c000 (a strut friction at 16× the noise): the friction improved every 100-ms
/// block of its ABS fold by 2–10× in ω but the last, at 1.4–1.5 s and 2 m/s, where the wheel
/// ran away (ω energy 193 → 61 168, whitened); that block alone set a held-out loss of 48 %
/// on all channels, and damper asymmetry was named instead.
pub(crate) const RUNAWAY_SLIP: f64 = 0.1;

/// Largest share of a run's samples a runaway mask may take out: beyond it, the replay's
/// wheel runs away too often for a few unstable windows to be the explanation, and the run is
/// scored whole.
pub(crate) const RUNAWAY_MAX_SHARE: f64 = 0.2;

/// Guard band about a runaway episode (s): the sensors' filters (ax_body's 200 Hz, a few
/// ms) carry the tyre force's departure to samples where the slip has not yet departed, or has
/// been reset by the next replay window.
pub(crate) const RUNAWAY_GUARD_S: f64 = 0.01;

/// Runaway episodes of a slip departure `dep` (−, one value per sample at times `t`, s): an
/// episode starts where `dep` exceeds [`RUNAWAY_SLIP`] and spans the neighbouring samples
/// above half of it, plus [`RUNAWAY_GUARD_S`] either side. None when no sample runs away or
/// when the episodes would take more than [`RUNAWAY_MAX_SHARE`] of the run.
pub(crate) fn runaway_episodes(t: &[f64], dep: &[f64]) -> Option<Vec<bool>> {
    let n = dep.len().min(t.len());
    let mut mask = vec![false; n];
    let mut any = false;
    for i in 0..n {
        if dep[i] <= RUNAWAY_SLIP || mask[i] {
            continue;
        }
        any = true;
        let lo = (0..i)
            .rev()
            .find(|&j| dep[j] <= 0.5 * RUNAWAY_SLIP)
            .map_or(0, |j| j + 1);
        let hi = (i..n).find(|&j| dep[j] <= 0.5 * RUNAWAY_SLIP).unwrap_or(n);
        // The sensors' filters spread the tyre force's departure over a few samples.
        let lo = t[..lo].partition_point(|x| *x < t[lo] - RUNAWAY_GUARD_S);
        let hi = hi + t[hi..n].partition_point(|x| *x <= t[hi - 1] + RUNAWAY_GUARD_S);
        mask[lo..hi].iter_mut().for_each(|m| *m = true);
    }
    let share = mask.iter().filter(|m| **m).count() as f64 / n.max(1) as f64;
    (any && share <= RUNAWAY_MAX_SHARE).then_some(mask)
}

/// Slip departure (−) of a wheel at `omega_a` (rad/s) from one at `omega_b` on a vehicle at
/// speed `v` (m/s), tyre radius `r_t` (m): r_t·|ω_a − ω_b|/max(|v|,
/// [`crate::tire::SLIP_SPEED_FLOOR`]).
pub(crate) fn slip_departure(v: f64, omega_a: f64, omega_b: f64, r_t: f64) -> f64 {
    r_t * (omega_a - omega_b).abs() / v.abs().max(crate::tire::SLIP_SPEED_FLOOR)
}

/// The runaway episodes ([`runaway_episodes`]) of a replayed wheel `omega_a` (rad/s) against a
/// reference wheel `omega_b` on a vehicle at speed `v` (m/s), tyre radius `r_t` (m), by their
/// [`slip_departure`].
pub(crate) fn wheel_runaway(
    t: &[f64],
    v: &[f64],
    omega_a: &[f64],
    omega_b: &[f64],
    r_t: f64,
) -> Option<Vec<bool>> {
    let dep: Vec<f64> = v
        .iter()
        .zip(omega_a.iter().zip(omega_b))
        .map(|(v, (a, b))| slip_departure(*v, *a, *b, r_t))
        .collect();
    runaway_episodes(t, &dep)
}

/// Value at `t0` of the least-squares line through (t, x).
pub fn local_fit(t: &[f64], x: &[f64], t0: f64) -> f64 {
    let n = t.len() as f64;
    if t.len() < 2 {
        return x.first().copied().unwrap_or(0.0);
    }
    let tm = t.iter().sum::<f64>() / n;
    let xm = x.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in t.iter().zip(x) {
        sxy += (a - tm) * (b - xm);
        sxx += (a - tm) * (a - tm);
    }
    if sxx <= 0.0 {
        xm
    } else {
        xm + sxy / sxx * (t0 - tm)
    }
}

/// The window grid shift of the gap map's second replay ([`ReplayOptions::grid_shift`]): a
/// gap is a property of the plant, not of where the replay resets.
pub const GAP_GRID_SHIFT: f64 = 0.5;

/// Window start indices of a run: a regular grid restarted at the brake onset (index
/// `onset`, if any) and at the end of every gap; after each restart the first start comes
/// after (1 − `shift`)·`window_s`.
pub fn window_starts(
    t: &[f64],
    gaps: &[(f64, f64)],
    window_s: f64,
    shift: f64,
    onset: Option<usize>,
) -> Vec<usize> {
    let first = window_s * (1.0 - shift.clamp(0.0, 0.99));
    let mut starts = vec![0usize];
    let mut next_t = t[0] + first;
    for i in 1..t.len() {
        let gap = gaps.iter().any(|(_, b)| *b == t[i]);
        let restart = gap || onset == Some(i);
        if t[i] >= next_t - 1e-12 || restart {
            starts.push(i);
            next_t = t[i] + if restart { first } else { window_s };
        }
    }
    starts
}

/// Sample range of the backward fit that gives the reset value at window `w`: the
/// `2·RESET_HALF + 1` samples up to and including the window start, not reaching back across
/// the brake onset or a gap (the previous segment start).
fn reset_range(starts: &[usize], w: usize, seg_start: &[usize]) -> (usize, usize) {
    let i0 = starts[w];
    let lo = i0.saturating_sub(2 * RESET_HALF).max(seg_start[w]);
    (lo, i0 + 1)
}

/// The segment start (onset / gap end / 0) that each window belongs to.
fn segment_starts(
    t: &[f64],
    gaps: &[(f64, f64)],
    starts: &[usize],
    onset: Option<usize>,
) -> Vec<usize> {
    let mut seg = 0usize;
    starts
        .iter()
        .map(|&i| {
            if onset == Some(i) || gaps.iter().any(|(_, b)| *b == t[i]) {
                seg = i;
            }
            seg
        })
        .collect()
}

/// Windows and reset ranges of a run.
pub fn windows(
    t: &[f64],
    gaps: &[(f64, f64)],
    window_s: f64,
    shift: f64,
    onset: Option<usize>,
) -> (Vec<usize>, Vec<(usize, usize)>) {
    let starts = window_starts(t, gaps, window_s, shift, onset);
    let seg = segment_starts(t, gaps, &starts, onset);
    let ranges = (0..starts.len())
        .map(|w| reset_range(&starts, w, &seg))
        .collect();
    (starts, ranges)
}

/// What the multiple shooting does to pure measurement noise `x` on a reset channel: the
/// residual is the noise minus its reset estimate held over each window.
pub fn reset_residual(
    t: &[f64],
    x: &[f64],
    starts: &[usize],
    ranges: &[(usize, usize)],
) -> Vec<f64> {
    let n = t.len();
    let mut out = vec![0.0; n];
    for (w, &i0) in starts.iter().enumerate() {
        let i1 = starts.get(w + 1).copied().unwrap_or(n);
        let (lo, hi) = ranges[w];
        let r = local_fit(&t[lo..hi], &x[lo..hi], t[i0]);
        for i in i0..i1 {
            out[i] = x[i] - r;
        }
    }
    out
}

/// Replays `run` with the model of `base` and the calibration `factors`.
pub fn replay(
    base: &Config,
    run: &RunData,
    factors: &[(CalParam, f64)],
    opts: &ReplayOptions,
) -> Result<SimOutputs> {
    replay_with(base, run, 0, factors, &[], opts)
}

/// [`replay`] with the model extended by `effects` (input, road and plant stages; the sensor
/// stage is applied by the caller). `run_index` selects the per-run effect parameters.
pub fn replay_with(
    base: &Config,
    run: &RunData,
    run_index: usize,
    factors: &[(CalParam, f64)],
    effects: &[EffectValue],
    opts: &ReplayOptions,
) -> Result<SimOutputs> {
    let dt = opts.step(run.t());
    let cfg = run_config(base, run, factors, dt);
    let mut road = run_road(&cfg, run)?;
    if let Some(e) = effects.iter().find(|e| e.id == EffectId::RoadEnveloping) {
        if matches!(run.road, RunRoad::Measured { .. }) {
            let (x, z): (Vec<f64>, Vec<f64>) = road.nodes().unzip();
            if x.len() > 2 {
                let ds = x[1] - x[0];
                let zf = effects::envelope_road(&z, ds, e.get("length_m", run_index));
                road = RoadProfile::from_points(&x, &zf, ds)?;
            }
        }
    }
    let mut plant = Plant::new(&cfg, &road)?;
    // A road measured in time is laid over the body's travel (the replay aligns the body with
    // ∫v_vehicle dt): looked up at the body, the contact meets the elevation measured at each
    // instant, whatever the model's hub compliance and whatever effect changes it.
    plant.road_follows_body = run.road_in_time;
    plant.friction = run.friction;
    if let Some((_, f)) = factors.iter().find(|(p, _)| *p == CalParam::MuScale) {
        plant.friction.c1 *= f;
    }
    let t = run.t();
    let v_m = run.col("v_vehicle").expect("required");
    let w_m = run.col("omega_wheel").expect("required");
    let t_cmd_meas = run.col("T_brake_cmd").expect("required");
    let lagged: Option<Vec<f64>> = effects
        .iter()
        .find(|e| e.id == EffectId::BrakeLag)
        .map(|e| {
            effects::lag_input(
                t,
                t_cmd_meas,
                e.get("tau_s", run_index),
                e.get("dead_time_s", run_index).max(0.0),
            )
        });
    let t_cmd: &[f64] = lagged.as_deref().unwrap_or(t_cmd_meas);
    let addons = PlantAddons::of(
        effects,
        run_index,
        cfg.vehicle.c_sus,
        cfg.vehicle.k_bear,
        plant.bearing_sag,
        cfg.motor.params.l_g,
    )
    .resolved_at(dt);
    let n = t.len();
    // Travelled distance ∫v dt (trapezoid) from t[0].
    let s_m = cumulative_trapezoid(t, v_m);
    let ic = plant.initial_condition(v_m[0]);
    // The measured rotor angle (trapezoid), only where an effect needs it.
    let theta_m: Option<Vec<f64>> = addons.needs_angle().then(|| cumulative_trapezoid(t, w_m));
    let inputs = Inputs {
        t,
        t_cmd,
        t_motor: run.col("T_motor"),
        theta: theta_m.as_deref(),
        t_onset: onset_time(t, t_cmd_meas, opts.brake_on_nm),
        // Coast-down: neither drive nor brake.
        t_drive: if run.manoeuvre == Manoeuvre::CoastDown {
            0.0
        } else {
            ic.t_drive
        },
        drive_always: run.manoeuvre == Manoeuvre::ConstantSpeed,
    };
    let method = Method::Rk4 { dt };
    // Pre-roll over the road behind x = 0.
    let mut y = augmented(&ic.y0);
    let t_pre = opts
        .t_pre
        .min(((0.0 - road.s_min()) / v_m[0].max(0.1) - 0.05).max(0.0));
    if t_pre > 0.0 && (addons.any() || !matches!(run.road, RunRoad::Flat)) {
        let d = v_m[0] * t_pre;
        let dq = road.height(-d) - road.height(0.0);
        for i in idx::X_T..=idx::X_S {
            y[i] -= d;
        }
        for i in idx::Z_T..=idx::Z_S {
            y[i] += dq;
        }
        if addons.needs_angle() {
            // The measured angle is 0 at t[0]: start the rotor at −ω t_pre so that the pre-roll
            // turns the imbalance in the phase the run continues with (the tyre ring with it:
            // their difference is the torsion). On a 60 km/h stop the first 0.1 s was 3.4×
            // worse with the imbalance at its true phase than without it.
            let th0 = y[idx::TH_MR] + y[idx::TH_MR + idx::VEL] * t_pre;
            y[idx::TH_MR] -= th0;
            y[idx::TH_T] -= th0;
        }
        let pre = Phase::PreRoll {
            t_drive: ic.t_drive,
        };
        let mut sys = PreRollSys {
            plant: &plant,
            phase: pre,
            addons,
        };
        let out = integrate::integrate::<NA, _, fn(f64, &[f64; NA]) -> f64, _>(
            &method,
            &mut sys,
            t[0] - t_pre,
            &y,
            t[0],
            None,
            &mut |_s: &StepView<'_, NA>| ControlFlow::Continue(()),
        )?;
        y = out.y;
    }
    // The body's state at t = 0 that the road's history would have set, when the diagnosis
    // estimated one (a road starting at the contact point gives no pre-roll).
    let moved: [&[usize]; 4] = [
        &[idx::Z_S],
        &[idx::Z_T, idx::Z_MR, idx::Z_MS],
        &[idx::Z_T],
        &[idx::Z_T, idx::Z_MR],
    ];
    for (m, states) in moved.iter().enumerate() {
        for &i in *states {
            y[i] += run.body_ic[2 * m];
            y[i + idx::VEL] += run.body_ic[2 * m + 1];
        }
    }
    // Window boundaries: a regular grid plus the ends of the gaps.
    let onset_idx = t.iter().position(|x| *x >= inputs.t_onset);
    let (starts, ranges) = windows(t, &run.gaps, opts.window_s, opts.grid_shift, onset_idx);
    let mut out = SimOutputs {
        t: t.to_vec(),
        ch: Default::default(),
        w_static: plant.w_static,
        ..Default::default()
    };
    for c in out.ch.iter_mut() {
        c.reserve(n);
    }
    let mut hint = 0usize;
    let x_s0 = y[idx::X_S];
    let jitter: Option<(Vec<f64>, Vec<f64>)> = opts.reset_jitter.map(|(sv, sw, seed)| {
        let mut g = super::sensors::Gaussian::new(seed);
        let a: Vec<f64> = (0..n).map(|_| sv * g.sample()).collect();
        let b: Vec<f64> = (0..n).map(|_| sw * g.sample()).collect();
        (a, b)
    });
    for (w, &i0) in starts.iter().enumerate() {
        let i1 = starts.get(w + 1).copied().unwrap_or(n); // samples i0..i1 belong here
        let t0 = t[i0];
        out.window_starts.push(t0);
        // Re-initialise from the measurements (local linear fit: the reset must not inject
        // the noise of a single sample).
        let (lo, hi) = ranges[w];
        let (jv, jw) = jitter.as_ref().map_or((0.0, 0.0), |(a, b)| {
            (
                local_fit(&t[lo..hi], &a[lo..hi], t0),
                local_fit(&t[lo..hi], &b[lo..hi], t0),
            )
        });
        let dv = local_fit(&t[lo..hi], &v_m[lo..hi], t0) + jv - y[idx::X_S + idx::VEL];
        for i in idx::X_T..=idx::X_S {
            y[i + idx::VEL] += dv;
        }
        let dw = local_fit(&t[lo..hi], &w_m[lo..hi], t0) + jw - y[idx::TH_MR + idx::VEL];
        y[idx::TH_T + idx::VEL] += dw;
        y[idx::TH_MR + idx::VEL] += dw;
        // The contact slip λ_d follows the kinematic slip within a relaxation time σ_c/v of a
        // few ms: restart it there, so that a wheel that locked in the previous window does
        // not carry its lock into the next one.
        if opts.reset_slip {
            let mut dy = [0.0; N];
            let s = plant.evaluate(
                inputs.phase(t0, &mut hint.clone()),
                t0,
                plant_part(&y),
                &mut dy,
            );
            let v_t = y[idx::X_T + idx::VEL];
            let rw = s.r_e * y[idx::TH_T + idx::VEL];
            let floor = crate::tire::SLIP_SPEED_FLOOR;
            y[idx::LAMBDA_D] = match plant.options.slip_filter {
                crate::params::SlipFilter::ForwardSpeedNormalised => {
                    (v_t - rw) / v_t.abs().max(floor)
                }
                crate::params::SlipFilter::PaperLiteral => (rw - v_t) / rw.abs().max(floor),
            };
        }
        // ∫v_vehicle dt is the body's travel: align the body position (the wheel may sit
        // centimetres behind it under braking, on the hub compliance).
        let dx = x_s0 + s_m[i0] - y[idx::X_S];
        for i in idx::X_T..=idx::X_S {
            y[i] += dx;
        }
        let record = |ya: &[f64; NA], tq: f64, hint: &mut usize, out: &mut SimOutputs| {
            let (y, z_b) = (plant_part(ya), ya[Z_BRISTLE]);
            let mut dy = [0.0; N];
            let ph = inputs.phase(tq, hint);
            let ex = if addons.needs_angle() {
                let mut h = *hint;
                let tm = inputs.motor(tq, &mut h);
                let th = inputs.angle(tq, &mut h, y[idx::TH_MR]);
                addons.forces_at(y, z_b, tm, th)
            } else {
                addons.forces(y, z_b, 0.0)
            };
            let s = plant.evaluate_extra(ph, tq, y, &[0.0; crate::srm::N_PHASES], &ex, &mut dy);
            let vals = super::sensors::plant_outputs(y, &dy, &s);
            for (c, v) in out.ch.iter_mut().zip(vals) {
                c.push(v);
            }
            out.lambda_d.push(y[idx::LAMBDA_D]);
            out.lambda_c.push(s.lambda_c);
        };
        record(&y, t0, &mut hint, &mut out);
        let t_end = if i1 < n { t[i1] } else { t[n - 1] };
        if i1 - i0 > 1 || i1 < n {
            let mut sys = ReplaySys {
                plant: &plant,
                inputs: &inputs,
                addons,
                hint: i0,
                hint_m: i0,
            };
            let mut k = i0 + 1;
            let mut yy = [0.0; NA];
            let mut rec_hint = i0;
            let res = integrate::integrate::<NA, _, fn(f64, &[f64; NA]) -> f64, _>(
                &method,
                &mut sys,
                t0,
                &y,
                t_end,
                None,
                &mut |s: &StepView<'_, NA>| {
                    while k < i1 && t[k] <= s.t1() + 1e-12 {
                        s.interpolate(t[k].min(s.t1()), &mut yy);
                        record(&yy, t[k], &mut rec_hint, &mut out);
                        k += 1;
                    }
                    ControlFlow::Continue(())
                },
            )?;
            while k < i1 {
                // Numerical end effects only: hold the last state.
                record(&res.y, t[k], &mut rec_hint, &mut out);
                k += 1;
            }
            y = res.y;
            if plant.check_state(t_end, plant_part(&y)).is_err() {
                y = augmented(&ic.y0);
            }
        }
    }
    Ok(out)
}
