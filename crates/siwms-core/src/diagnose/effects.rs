//! # The effect library: small parametric extensions of the diagnosed model
//!
//! Every effect id of `data_format.md` is a model extension with physical bounds, a weakly
//! informative prior, a documented signature (channels, bands, phases and wheel orders where it
//! should show, and what it is confused with) and the experiment that tells it from its
//! confusers. The forms here are deliberately the *simplest* defensible ones (first-order lag,
//! Dahl friction without Stribeck peak, a linear contact with clearance, ...): the synthetic reality of
//! [`super::truth`] uses other forms (second-order lag, LuGre, Hertzian contact, ...), so that a
//! test never fits the very equations that generated its data.
//!
//! An effect acts at one of four stages of the replay ([`Stage`]): on the measured input before
//! the plant (`brake_lag`), on the road (`road_enveloping`), as extra forces in the plant
//! ([`PlantAddons`] → [`ExtraForces`]: `susp_friction`, `damper_asymmetry`,
//! `bearing_clearance`, `static_eccentricity`, `uemf`) or in the sensor stage
//! (`accel_lowpass`, `wheel_speed_quantization`). The plant forms are evaluated in the
//! right-hand side: no allocation, no dynamic dispatch.

use serde::Serialize;

use crate::math;
use crate::vehicle::{idx, ExtraForces, N};

/// The effects the diagnosis knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EffectId {
    /// Hydraulic caliper lag and dead time between `T_brake_cmd` and the applied torque.
    BrakeLag,
    /// Coulomb (dry) friction in the suspension strut.
    SuspFriction,
    /// Different damping in compression and rebound.
    DamperAsymmetry,
    /// Radial clearance (dead zone) in the motor bearing.
    BearingClearance,
    /// Rotor mass imbalance / static eccentricity: once-per-revolution forcing.
    StaticEccentricity,
    /// Geometric filtering of short road wavelengths by the tyre footprint.
    RoadEnveloping,
    /// Tone-ring quantisation and period-measurement latency of the wheel-speed sensor.
    WheelSpeedQuantization,
    /// Limited accelerometer bandwidth.
    AccelLowpass,
    /// The motor's unbalanced electromagnetic force (a torque-dependent negative stiffness).
    Uemf,
}

/// Where in the replay an effect acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// On a measured input before it drives the plant.
    Input,
    /// On the measured road profile.
    Road,
    /// Extra forces in the equations of motion.
    Plant,
    /// On the simulated signals, in the sensor stage.
    Sensor,
}

/// How a parameter is searched: on a log scale (strictly positive) or a linear one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// θ = ln p.
    Log,
    /// θ = p.
    Linear,
}

/// Which ends of a parameter's physical range are extremes of the effect: a value no real
/// vehicle is expected to reach, as opposed to the effect's absent or ideal limit (no lag, a
/// sharp Coulomb friction, an ideal sensor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Extreme {
    /// Neither end (an angle, a shape parameter whose ends are both plausible).
    Neither,
    /// The upper bound (a 0.3 s brake lag, a 600 N strut friction).
    Upper,
    /// The lower bound (an 8-tooth tone ring, a 1 Hz accelerometer).
    Lower,
    /// Both bounds (a damper 5× stiffer or softer in rebound).
    Both,
}

/// Share of a parameter's range (in its search scale) next to an extreme bound within which
/// a fitted value counts as at that bound ([`ParamSpec::at_extreme`]).
pub const EXTREME_MARGIN: f64 = 0.05;

/// One parameter of an effect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Report key (`tau_s`, ...).
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Physical lower bound.
    pub lo: f64,
    /// Physical upper bound.
    pub hi: f64,
    /// Search scale.
    pub scale: Scale,
    /// One parameter per run (a nuisance, e.g. an unknown angular phase) instead of one per case.
    pub per_run: bool,
    /// An angle, periodic over [lo, hi): the fit leaves it unbounded with a negligible prior
    /// (every angle is equally likely) and reports it wrapped into the interval.
    pub periodic: bool,
    /// The ends of the range that are extremes of the effect.
    pub extreme: Extreme,
}

impl ParamSpec {
    /// Whether `v` lies within [`EXTREME_MARGIN`] of the range (in the search scale) of an
    /// extreme bound. A fit that runs there has stretched the effect's form to absorb a gap
    /// it does not describe (an out-of-library progressive spring fitted as a 350–600 N strut
    /// friction with 4–5 mm of pre-sliding, the ends of both ranges).
    pub fn at_extreme(&self, v: f64) -> bool {
        if self.periodic || !v.is_finite() || self.hi <= self.lo {
            return false;
        }
        let u = match self.scale {
            Scale::Log if self.lo > 0.0 && v > 0.0 => {
                (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
            }
            Scale::Log => return false,
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
        };
        let hi = matches!(self.extreme, Extreme::Upper | Extreme::Both);
        let lo = matches!(self.extreme, Extreme::Lower | Extreme::Both);
        (hi && u >= 1.0 - EXTREME_MARGIN) || (lo && u <= EXTREME_MARGIN)
    }

    /// The same spec with the given extremes.
    const fn extremes(mut self, e: Extreme) -> Self {
        self.extreme = e;
        self
    }

    /// θ of a physical value.
    pub fn to_theta(&self, p: f64) -> f64 {
        match self.scale {
            Scale::Log => p.max(self.lo * 1e-3).ln(),
            Scale::Linear => p,
        }
    }

    /// Physical value of θ.
    pub fn from_theta(&self, t: f64) -> f64 {
        match self.scale {
            Scale::Log => t.exp(),
            Scale::Linear => t,
        }
    }

    /// `v` wrapped into [lo, hi) when the parameter is periodic, else unchanged.
    pub fn wrap(&self, v: f64) -> f64 {
        if self.periodic && v.is_finite() && !(self.lo..self.hi).contains(&v) {
            let period = self.hi - self.lo;
            self.lo + (v - self.lo).rem_euclid(period)
        } else {
            v
        }
    }

    /// Centre and half-width of the bounds in θ (the prior is N(centre, half-width²)).
    pub fn theta_box(&self) -> (f64, f64) {
        let (a, b) = (self.to_theta(self.lo), self.to_theta(self.hi));
        (0.5 * (a + b), 0.5 * (b - a))
    }
}

/// Where an effect should show up and what it is confused with (`docs/diagnosis.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Signature {
    /// Channels, most affected first.
    pub channels: &'static [&'static str],
    /// Bands (names of [`super::bands`]).
    pub bands: &'static [&'static str],
    /// Phases (names of [`super::PHASES`]).
    pub phases: &'static [&'static str],
    /// Wheel orders (per revolution), if order-locked.
    pub orders: &'static [f64],
    /// Needs runs with the motor carrying current.
    pub needs_motor: bool,
    /// Needs a measured road profile.
    pub needs_road: bool,
    /// Effects with a similar signature.
    pub confused_with: &'static [EffectId],
    /// The experiment that separates it from those.
    pub discriminate: &'static str,
}

const fn pspec(
    name: &'static str,
    unit: &'static str,
    lo: f64,
    hi: f64,
    scale: Scale,
) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        lo,
        hi,
        scale,
        per_run: false,
        periodic: false,
        extreme: Extreme::Upper,
    }
}

const P_BRAKE_LAG: [ParamSpec; 2] = [
    pspec("tau_s", "s", 1e-4, 0.3, Scale::Log),
    pspec("dead_time_s", "s", 0.0, 0.04, Scale::Linear),
];
/// Strut friction: sliding force F_c and pre-sliding displacement d = F_c/σ0 of the Dahl form
/// (d from 10 µm, the sharp Coulomb limit, to 5 mm, a compliant rubber-mounted strut).
const P_SUSP_FRICTION: [ParamSpec; 2] = [
    pspec("f_c_n", "N", 2.0, 600.0, Scale::Log),
    pspec("presliding_m", "m", PRESLIDING_MIN_M, 5e-3, Scale::Log),
];
const P_DAMPER_ASYMMETRY: [ParamSpec; 3] = [
    pspec("ratio", "-", 0.2, 5.0, Scale::Log).extremes(Extreme::Both),
    // Beyond a knee v_k the force carries a Coulomb-like part (1 − s)·c·v_k: a low knee would
    // stand in for a strut friction (a pair's friction fitted behind a 0.14 m/s knee came out
    // at 6 N against the truth's 76 N, seed-2040 c007). From 0.15 m/s the knee acts where the
    // strut slides fast, not where a friction sticks, and a fit that runs to that bound is
    // taken for such an absorption.
    pspec("v_knee_mps", "m/s", 0.15, 2.0, Scale::Log).extremes(Extreme::Lower),
    // 1 is no knee (the effect's absent limit). A blow-off valve flattens the force beyond
    // its knee to a tenth or two of the low-speed slope; a fit below that (the extreme zone
    // of the lower end reaches 0.12) or beyond 1.4 is a damper no valve makes.
    pspec("slope_beyond_knee", "-", 0.05, 1.5, Scale::Linear).extremes(Extreme::Both),
];
const P_BEARING_CLEARANCE: [ParamSpec; 3] = [
    pspec("clearance_m", "m", 2e-6, 1e-3, Scale::Log),
    pspec("softness", "-", 0.02, 3.0, Scale::Log).extremes(Extreme::Neither),
    // Load–deflection exponent: 1 linear, 10/9 roller (line contact), 3/2 ball (point contact);
    // 2 bounds what a rolling contact can do (both ends are forms, not absorption).
    pspec("exponent", "-", 1.0, 2.0, Scale::Linear).extremes(Extreme::Neither),
];
/// A phase per run (rad): the wheel's angle at t = 0 is unknown.
const PHASE_PER_RUN: ParamSpec = ParamSpec {
    name: "phase_rad",
    unit: "rad",
    lo: -core::f64::consts::PI,
    hi: core::f64::consts::PI,
    scale: Scale::Linear,
    per_run: true,
    periodic: true,
    extreme: Extreme::Neither,
};
const P_STATIC_ECCENTRICITY: [ParamSpec; 2] = [
    pspec("m_e_kgm", "kg·m", 1e-5, 0.1, Scale::Log),
    PHASE_PER_RUN,
];
const P_ROAD_ENVELOPING: [ParamSpec; 1] = [pspec("length_m", "m", 0.01, 0.6, Scale::Log)];
const P_WHEEL_SPEED_QUANTIZATION: [ParamSpec; 2] = [
    pspec("teeth", "-", 8.0, 240.0, Scale::Log).extremes(Extreme::Lower),
    pspec("latency_s", "s", 0.0, 0.01, Scale::Linear),
];
const P_ACCEL_LOWPASS: [ParamSpec; 1] =
    [pspec("fc_hz", "Hz", 1.0, 400.0, Scale::Log).extremes(Extreme::Lower)];
const P_UEMF: [ParamSpec; 2] = [
    pspec("k_u", "N/m per N·m", 10.0, 3e6, Scale::Log),
    PHASE_PER_RUN,
];

use EffectId::*;

impl EffectId {
    /// Every effect, in report order.
    pub const ALL: [EffectId; 9] = [
        BrakeLag,
        SuspFriction,
        DamperAsymmetry,
        BearingClearance,
        StaticEccentricity,
        RoadEnveloping,
        WheelSpeedQuantization,
        AccelLowpass,
        Uemf,
    ];

    /// The id of `data_format.md`.
    pub fn id(self) -> &'static str {
        match self {
            BrakeLag => "brake_lag",
            SuspFriction => "susp_friction",
            DamperAsymmetry => "damper_asymmetry",
            BearingClearance => "bearing_clearance",
            StaticEccentricity => "static_eccentricity",
            RoadEnveloping => "road_enveloping",
            WheelSpeedQuantization => "wheel_speed_quantization",
            AccelLowpass => "accel_lowpass",
            Uemf => "uemf",
        }
    }

    /// The effect of an id.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|e| e.id() == s)
    }

    /// Stage of the replay where it acts.
    pub fn stage(self) -> Stage {
        match self {
            BrakeLag => Stage::Input,
            RoadEnveloping => Stage::Road,
            AccelLowpass | WheelSpeedQuantization => Stage::Sensor,
            _ => Stage::Plant,
        }
    }

    /// Parameters, with bounds.
    pub fn params(self) -> &'static [ParamSpec] {
        match self {
            BrakeLag => &P_BRAKE_LAG,
            SuspFriction => &P_SUSP_FRICTION,
            DamperAsymmetry => &P_DAMPER_ASYMMETRY,
            BearingClearance => &P_BEARING_CLEARANCE,
            StaticEccentricity => &P_STATIC_ECCENTRICITY,
            RoadEnveloping => &P_ROAD_ENVELOPING,
            WheelSpeedQuantization => &P_WHEEL_SPEED_QUANTIZATION,
            AccelLowpass => &P_ACCEL_LOWPASS,
            Uemf => &P_UEMF,
        }
    }

    /// Screening grid of the main parameter (physical values, weak to strong); the other
    /// parameters take [`EffectId::default_others`].
    pub fn screen_grid(self) -> &'static [f64] {
        match self {
            BrakeLag => &[0.0007, 0.002, 0.005, 0.012, 0.035, 0.1],
            SuspFriction => &[3.0, 10.0, 40.0, 150.0],
            DamperAsymmetry => &[0.5, 2.0],
            BearingClearance => &[1e-5, 4e-5, 8e-5, 1.3e-4],
            StaticEccentricity => &[3e-4, 3e-3, 2e-2],
            RoadEnveloping => &[0.04, 0.12, 0.3],
            WheelSpeedQuantization => &[100.0, 40.0, 16.0],
            AccelLowpass => &[120.0, 40.0, 12.0, 4.0],
            Uemf => &[3e3, 3e4, 3e5],
        }
    }

    /// The screening's strength coordinate of the main parameter: 0 at "no effect", linear in
    /// the effect's size for small sizes (1/teeth, 1/f_c, ln ratio, or the value itself).
    pub fn strength_of(self, p: f64) -> f64 {
        match self {
            WheelSpeedQuantization | AccelLowpass => 1.0 / p.max(1e-9),
            DamperAsymmetry => p.max(1e-9).ln(),
            _ => p,
        }
    }

    /// Inverse of [`EffectId::strength_of`].
    pub fn from_strength(self, s: f64) -> f64 {
        match self {
            WheelSpeedQuantization | AccelLowpass => 1.0 / s.max(1e-12),
            DamperAsymmetry => s.exp(),
            _ => s,
        }
    }

    /// Whether the strength may take both signs (compression- or rebound-heavy damper).
    pub fn signed(self) -> bool {
        matches!(self, DamperAsymmetry)
    }

    /// Values of the parameters after the first during screening.
    pub fn default_others(self) -> &'static [f64] {
        match self {
            BrakeLag => &[0.005],
            SuspFriction => &[5e-4],
            StaticEccentricity => &[0.0],
            // Softness 1; the exponent of the ball bearing a hub motor runs on.
            BearingClearance => &[1.0, 1.5],
            WheelSpeedQuantization => &[0.001],
            // Screened without a knee (slope 1: v_knee then does not matter).
            DamperAsymmetry => &[DAMPER_KNEE_START_MPS, 1.0],
            _ => &[],
        }
    }

    /// Further screening points of other shapes, as full parameter vectors (global
    /// parameters of effects without per-run ones), scored by their actual replay only: their
    /// effect does not vanish with the main strength, so the linear prediction along the
    /// strength of [`EffectId::screen_grid`] does not apply to them. The damper: a digressive
    /// valve (slope ½ beyond the 0.3 m/s knee) at ratios 0.8 and 1.25. A truth of ratio 1.2 with
    /// a digressive knee at 0.25 m/s (seed-2056 c007, 45× the noise in the wheel hop) screened at
    /// 0.006 knee-less, below three other effects, and was never fitted.
    pub fn screen_shape_points(self) -> &'static [&'static [f64]] {
        match self {
            DamperAsymmetry => &[
                &[0.8, DAMPER_KNEE_START_MPS, 0.5],
                &[1.25, DAMPER_KNEE_START_MPS, 0.5],
            ],
            _ => &[],
        }
    }

    /// Further starts of a shape parameter in the joint fit, as (index in
    /// [`EffectId::params`], value): a parameter whose cost valley Gauss–Newton does not cross
    /// from the screened start. The strut friction's pre-sliding length from a sharp (30 µm)
    /// and a compliant (3 mm) end besides the screened 0.5 mm; the damper from a digressive
    /// valve (slope ½ beyond the knee) besides the screened knee-less one, where the knee
    /// velocity has no gradient.
    pub fn shape_starts(self) -> &'static [(usize, f64)] {
        match self {
            SuspFriction => &[(1, 3e-5), (1, 3e-3)],
            DamperAsymmetry => &[(2, 0.5)],
            _ => &[],
        }
    }

    /// Signature.
    pub fn signature(self) -> Signature {
        match self {
            BrakeLag => Signature {
                channels: &["omega_wheel", "ax_body", "v_vehicle"],
                bands: &["abs_cycling", "wheel_hop", "relaxation"],
                phases: &["brake_onset", "abs_high_speed", "abs_low_speed"],
                orders: &[],
                needs_motor: false,
                needs_road: false,
                confused_with: &[WheelSpeedQuantization],
                discriminate: "a coast-down or constant-speed run (no brake command): the lag \
                               vanishes while tone-ring quantisation stays; or a second speed \
                               (quantisation latency scales with 1/ω, a hydraulic lag does not)",
            },
            SuspFriction => Signature {
                channels: &["az_body", "z_susp", "Fz_tire"],
                bands: &["body", "wheel_hop"],
                phases: &["cruise", "abs_high_speed", "abs_low_speed"],
                orders: &[],
                needs_motor: false,
                needs_road: false,
                confused_with: &[DamperAsymmetry],
                discriminate: "a smoother road (ISO A) or a lower speed: dry friction dominates \
                               at small strut velocities and locks the strut, viscous asymmetry \
                               scales with the velocity",
            },
            DamperAsymmetry => Signature {
                channels: &["az_body", "z_susp", "Fz_tire"],
                bands: &["body", "wheel_hop"],
                phases: &["cruise", "abs_high_speed", "abs_low_speed"],
                orders: &[],
                needs_motor: false,
                needs_road: false,
                confused_with: &[SuspFriction],
                discriminate: "a rougher road or a higher speed (large strut velocities: the \
                               compression/rebound force difference grows with |v|)",
            },
            BearingClearance => Signature {
                channels: &["az_axle", "Fz_tire", "ax_body"],
                bands: &["tyre_belt", "bearing", "wheel_hop"],
                phases: &["brake_onset", "abs_high_speed", "cruise"],
                orders: &[],
                needs_motor: false,
                needs_road: false,
                confused_with: &[Uemf],
                discriminate: "motor on/off runs at the same speed: the UEMF needs current, the \
                               clearance does not; against a stiffer bearing (nominal k_bear), \
                               runs at two bearing loads (a payload, or braking at two \
                               decelerations): the contact stiffens with the load, k_bear does \
                               not",
            },
            StaticEccentricity => Signature {
                channels: &["az_axle", "Fz_tire", "az_body"],
                bands: &["wheel_hop", "body", "relaxation"],
                phases: &["cruise", "abs_high_speed"],
                orders: &[1.0],
                needs_motor: false,
                needs_road: false,
                confused_with: &[RoadEnveloping],
                discriminate: "a flat road or a coast-down at two speeds: the imbalance force \
                               grows with ω² and stays locked to the wheel angle",
            },
            RoadEnveloping => Signature {
                channels: &["Fz_tire", "az_axle", "az_body"],
                bands: &["wheel_hop", "relaxation", "tyre_belt"],
                phases: &["cruise", "abs_high_speed", "abs_low_speed"],
                orders: &[],
                needs_motor: false,
                needs_road: true,
                confused_with: &[AccelLowpass, StaticEccentricity],
                discriminate: "a wheel force transducer (Fz_tire) or a second speed: enveloping \
                               filters in space (its corner frequency scales with speed), the \
                               accelerometer filters in time",
            },
            WheelSpeedQuantization => Signature {
                channels: &["omega_wheel"],
                bands: &["relaxation", "tyre_belt", "wheel_hop"],
                phases: &["abs_low_speed", "abs_high_speed", "below_cutoff"],
                orders: &[],
                needs_motor: false,
                needs_road: false,
                confused_with: &[BrakeLag],
                discriminate: "a constant-speed run: quantisation shows without any brake \
                               command",
            },
            AccelLowpass => Signature {
                channels: &["az_body", "ax_body"],
                bands: &["wheel_hop", "relaxation", "tyre_belt"],
                phases: &["cruise", "abs_high_speed", "abs_low_speed"],
                orders: &[],
                needs_motor: false,
                needs_road: false,
                confused_with: &[RoadEnveloping],
                discriminate: "compare with a wheel force transducer or z_susp: the filter acts \
                               on the accelerometers only",
            },
            Uemf => Signature {
                channels: &["az_axle", "ax_body"],
                bands: &["bearing", "tyre_belt", "wheel_hop"],
                phases: &["abs_high_speed", "abs_low_speed"],
                orders: &[6.0, 24.0],
                needs_motor: true,
                needs_road: false,
                confused_with: &[BearingClearance],
                discriminate: "repeat the braking with the motor off: the UEMF vanishes with \
                               the current",
            },
        }
    }

    /// Physical basis, for the report and docs.
    pub fn basis(self) -> &'static str {
        match self {
            BrakeLag => "first-order lag τ and dead time d between T_brake_cmd and the applied caliper torque",
            SuspFriction => "Dahl friction in parallel with the strut: normalised bristle ṡ = (v − |v| s)/d, force F_c·s (a spring of stiffness F_c/d while it sticks, F_c·sign(v) when it slides)",
            DamperAsymmetry => "bilinear damper, c_rebound/c_compression = ratio with mean c_sus, whose force grows with slope_beyond_knee of its low-speed slope beyond a smooth knee at v_knee (a digressive valve below 1)",
            BearingClearance => "radial contact with clearance c and load–deflection exponent n: force k_bear·δ_0·(pen(|δ|)/pen(δ_0))^n on the smoothed penetration pen = max(|δ| − c, 0), keeping the static load at the nominal deflection δ_0",
            StaticEccentricity => "rotating force m_e·ω² at the wheel angle + a per-run phase",
            RoadEnveloping => "zero-phase exponential smoothing of the measured road over a length ℓ",
            WheelSpeedQuantization => "mean of ω over one tooth period T = 2π/(N ω), reported with a latency and held between edges (expected over the ring phase: a triangle of base 2T)",
            AccelLowpass => "first-order low-pass at f_c on az_body and ax_body",
            Uemf => "stroke-resolved UEMF: one phase at a time pulls the rotor along its axis with 2 k_u |T_motor| cos²β (Eq. 8 gap law), phase per run",
        }
    }
}

/// An effect with physical parameter values. `values` holds the case-wide parameters in the
/// order of [`EffectId::params`] (per-run ones excluded); `per_run[k]` the per-run ones of run k.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EffectValue {
    /// The effect.
    pub id: EffectId,
    /// Case-wide parameters.
    pub values: Vec<f64>,
    /// Per-run nuisance parameters, by run index.
    pub per_run: Vec<Vec<f64>>,
}

impl EffectValue {
    /// Case-wide parameter specs.
    pub fn global_specs(id: EffectId) -> Vec<ParamSpec> {
        id.params().iter().copied().filter(|p| !p.per_run).collect()
    }

    /// Per-run parameter specs.
    pub fn run_specs(id: EffectId) -> Vec<ParamSpec> {
        id.params().iter().copied().filter(|p| p.per_run).collect()
    }

    /// A parameter by name for run `run` (per-run ones from that run), `default` when the
    /// value is absent (a value built with fewer parameters than the spec lists).
    pub fn get_or(&self, name: &str, run: usize, default: f64) -> f64 {
        let g = Self::global_specs(self.id);
        if let Some(k) = g.iter().position(|p| p.name == name) {
            return self.values.get(k).copied().unwrap_or(default);
        }
        let r = Self::run_specs(self.id);
        r.iter()
            .position(|p| p.name == name)
            .and_then(|k| self.per_run.get(run).and_then(|v| v.get(k)).copied())
            .unwrap_or(default)
    }

    /// A parameter by name for run `run` (per-run ones from that run, 0 when absent).
    pub fn get(&self, name: &str, run: usize) -> f64 {
        self.get_or(name, run, 0.0)
    }
}

/// The plant-stage forms of a set of effects for one run, in plain numbers.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlantAddons {
    /// Dahl strut friction.
    pub friction: Option<DahlFriction>,
    /// Damper replacing c_sus·v.
    pub asym: Option<DamperForm>,
    /// Bearing contact with clearance.
    pub clearance: Option<BearingContact>,
    /// Imbalance m·e (kg·m) and phase (rad).
    pub imbalance: Option<(f64, f64)>,
    /// The stroke-resolved UEMF (its stiffness per N·m of motor torque, the static bearing sag,
    /// the cap on the negative stiffness, the stroke phase and the air gap).
    pub uemf: Option<UemfForm>,
    /// Nominal c_sus (for the asymmetry), N·s/m.
    pub c_sus: f64,
}

/// Width of the velocity smoothing of the damper asymmetry, m/s.
pub const V_SMOOTH: f64 = 0.005;

/// Knee velocity the damper's fit starts from, m/s (with the slope beyond it at 1, i.e.
/// without a knee): within the strut velocities of a rough road at speed.
pub const DAMPER_KNEE_START_MPS: f64 = 0.3;

/// The library's damper: compression and rebound coefficients (blended over [`V_SMOOTH`])
/// acting on a velocity function with a smooth knee,
/// F = c(v) · sign(v) [s |v| + (1 − s) v_k h(|v|/v_k)],  h(x) = x / (1 + x⁴)^¼,
/// so the force has the slope c up to about v_k and s·c beyond it (s < 1 digressive, the
/// blow-off valve of a real damper; s = 1 the plain bilinear damper, where v_k drops out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamperForm {
    /// Compression coefficient (v > 0, z_susp growing), N·s/m.
    pub c_comp: f64,
    /// Rebound coefficient, N·s/m.
    pub c_reb: f64,
    /// Knee velocity v_k, m/s.
    pub v_knee: f64,
    /// Slope beyond the knee over the slope below it, s (-).
    pub slope: f64,
}

impl DamperForm {
    /// The damper of ratio c_reb/c_comp = `ratio` with mean coefficient `c_sus` (N·s/m), knee
    /// `v_knee` (m/s) and slope `slope` beyond it.
    pub fn new(c_sus: f64, ratio: f64, v_knee: f64, slope: f64) -> Self {
        let r = ratio.max(1e-3);
        let c_comp = 2.0 * c_sus / (1.0 + r);
        Self {
            c_comp,
            c_reb: r * c_comp,
            v_knee: v_knee.max(1e-6),
            slope,
        }
    }

    /// Damper force, N, at the strut velocity `v` (m/s, compression positive).
    #[inline]
    pub fn force(&self, v: f64) -> f64 {
        let w = 0.5 * (1.0 + math::tanh(v / V_SMOOTH));
        let c = self.c_comp * w + self.c_reb * (1.0 - w);
        let x = v / self.v_knee;
        let x2 = x * x;
        // h(x) = x / (1 + x⁴)^¼, odd, slope 1 at 0, → sign(x) for |x| ≫ 1.
        let h = x / (1.0 + x2 * x2).sqrt().sqrt();
        c * (self.slope * v + (1.0 - self.slope) * self.v_knee * h)
    }
}

/// Smallest pre-sliding displacement of the library's strut friction, m: at 10 µm the form is
/// the sharp Coulomb limit for any strut motion the replay resolves.
pub const PRESLIDING_MIN_M: f64 = 1e-5;

/// The library's strut friction (Dahl's model): a bristle between the strut's two ends, of
/// deflection z = s·d with the normalised deflection s (an extra state of the replay),
/// ṡ = (v − |v| s) / d,   F = F_c s,
/// v = ż_ms − ż_s (compression positive). Sliding steadily, s → sign(v) and F → F_c·sign(v)
/// (Coulomb); at a reversal the strut first rides a spring of stiffness σ0 = F_c/d over about d
/// before it slides again (pre-sliding). No Stribeck peak and no bristle damping: the truth's
/// LuGre form has both, so the library cannot match it exactly.
///
/// The relaxation rate |v|/d is capped at 1/`t_min` ([`DahlFriction::resolved_at`]): a
/// bristle that would settle within a fraction of the integration step settles in `t_min`
/// instead. That changes nothing the step could resolve (the steady force is still F_c·sign(v),
/// and at a reversal, where v passes through 0, the rate is |v|/d below the cap) and keeps RK4
/// stable (|λ|·dt < 2.78) for any d and strut speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DahlFriction {
    /// Sliding force F_c, N.
    pub f_c: f64,
    /// Pre-sliding displacement d, m (≥ [`PRESLIDING_MIN_M`]).
    pub d: f64,
    /// Shortest relaxation time of the bristle, s (0: uncapped).
    pub t_min: f64,
}

impl DahlFriction {
    /// The form with its relaxation time capped for an RK4 step `dt` (s): t_min = dt/2.
    pub fn resolved_at(self, dt: f64) -> Self {
        Self {
            t_min: 0.5 * dt,
            ..self
        }
    }

    /// Rate ṡ (1/s) of the normalised bristle deflection `s` at strut velocity `v` (m/s).
    #[inline]
    pub fn rate(&self, v: f64, s: f64) -> f64 {
        (v - v.abs() * s) / self.d.max(v.abs() * self.t_min)
    }

    /// Friction force (N) at the normalised deflection `s`, added to F_sus.
    #[inline]
    pub fn force(&self, s: f64) -> f64 {
        self.f_c * s
    }
}

/// Largest clearance of the library form, as a fraction of the static bearing deflection: the
/// contact stiffness k_bear·δ_0/(δ_0 − c) that keeps the static load is then 20 k_bear.
pub const CLEARANCE_MAX_OF_SAG: f64 = 0.95;

/// The library's bearing contact with clearance, resolved once per run (the replay's
/// right-hand side only evaluates [`BearingContact::extra`]).
///
/// Radial contact with clearance c and load–deflection exponent n: a force
/// F_0·(pen(|δ|)/p_0)^n along the rotor-minus-stator displacement δ, where pen is the
/// penetration max(|δ| − c, 0) with its corner smoothed (softplus) over ± w = softness ·
/// min(c, δ_0 − c). The scale is chosen so that the static bearing load W_b = k_bear·δ_0 is
/// carried at the nominal static deflection δ_0 (k_bear is the secant stiffness measured at that
/// load): F_0 = k_bear·δ_0, p_0 = pen(δ_0). n = 1 is a linear contact, n = 3/2 the Hertzian point
/// contact of a ball bearing, n = 10/9 the line contact of a roller bearing (Harris &
/// Kotzalas, *Rolling Bearing Analysis*, ch. 7); the radial tangent stiffness at the static load
/// is then n·k_bear·δ_0/(δ_0 − c), the tangential one k_bear. A small softness is a sharp-edged
/// contact; about 1 the contact stiffens progressively through the operating point. Without a
/// static deflection (δ_0 = 0) it is the plain dead zone, F_0 = k_bear·c, p_0 = c, w =
/// softness·c.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingContact {
    /// Clearance, capped at [`CLEARANCE_MAX_OF_SAG`]·δ_0, m.
    pub c: f64,
    /// Half-width of the corner smoothing, m.
    pub w: f64,
    /// Force scale F_0, N.
    pub f_0: f64,
    /// Penetration scale p_0, m.
    pub p_0: f64,
    /// Load–deflection exponent n, -.
    pub n: f64,
    /// Nominal bearing stiffness k_bear, N/m.
    pub k: f64,
}

impl BearingContact {
    /// Resolves clearance `c` (m), `softness` (-) and exponent `n` (-) for the bearing
    /// stiffness `k` (N/m) and the static bearing deflection `sag` = W_b/k_bear (m; 0 for
    /// none).
    pub fn new(c: f64, softness: f64, n: f64, k: f64, sag: f64) -> Self {
        let sag = sag.abs();
        let (c, gap) = if sag > 0.0 {
            let c = c.min(CLEARANCE_MAX_OF_SAG * sag);
            (c, c.min(sag - c))
        } else {
            (c, c)
        };
        let mut out = Self {
            c,
            w: (softness * gap).max(1e-12),
            f_0: k * c,
            p_0: c.max(1e-12),
            n,
            k,
        };
        if sag > 0.0 {
            out.f_0 = k * sag;
            out.p_0 = out.pen(sag);
        }
        out
    }

    /// Smoothed penetration at radial displacement `r` (m), ≥ 0.
    #[inline]
    fn pen(&self, r: f64) -> f64 {
        let e = r - self.c;
        0.5 * (e + (e * e + self.w * self.w).sqrt())
    }

    /// Bearing force of the contact minus the nominal k_bear·δ, (F_z, F_x) in N, at the
    /// rotor-minus-stator displacement (dz, dx), m.
    #[inline]
    pub fn extra(&self, dz: f64, dx: f64) -> (f64, f64) {
        let r = (dz * dz + dx * dx).sqrt();
        if r <= 1e-15 {
            return (0.0, 0.0);
        }
        let f = self.f_0 * (self.pen(r) / self.p_0).powf(self.n);
        let scale = f / r - self.k;
        (scale * dz, scale * dx)
    }
}

impl PlantAddons {
    /// Whether an effect needs the rotor angle coherent over the whole run (the UEMF's stroke
    /// sequence, the imbalance's once-per-revolution phase): the replay then supplies the
    /// measured angle ∫ω dt, since its own angle drifts by the open-loop ω error of every window.
    pub fn needs_angle(&self) -> bool {
        self.imbalance.is_some() || self.uemf.is_some()
    }

    /// Whether any plant-stage effect is present.
    pub fn any(&self) -> bool {
        self.friction.is_some()
            || self.asym.is_some()
            || self.clearance.is_some()
            || self.imbalance.is_some()
            || self.uemf.is_some()
    }

    /// The addons of `effects` for run `run`, with the plant's nominal values.
    pub fn of(
        effects: &[EffectValue],
        run: usize,
        c_sus: f64,
        k_bear: f64,
        sag: f64,
        l_g: f64,
    ) -> Self {
        let mut a = Self {
            c_sus,
            ..Default::default()
        };
        for e in effects {
            match e.id {
                SuspFriction => {
                    a.friction = Some(DahlFriction {
                        f_c: e.get("f_c_n", run),
                        d: e.get("presliding_m", run).max(PRESLIDING_MIN_M),
                        t_min: 0.0,
                    })
                }
                DamperAsymmetry => {
                    a.asym = Some(DamperForm::new(
                        c_sus,
                        e.get("ratio", run),
                        e.get_or("v_knee_mps", run, DAMPER_KNEE_START_MPS),
                        e.get_or("slope_beyond_knee", run, 1.0),
                    ))
                }
                BearingClearance => {
                    a.clearance = Some(BearingContact::new(
                        e.get("clearance_m", run),
                        e.get("softness", run),
                        e.get_or("exponent", run, 1.0),
                        k_bear,
                        sag,
                    ))
                }
                StaticEccentricity => {
                    a.imbalance = Some((e.get("m_e_kgm", run), e.get("phase_rad", run)))
                }
                Uemf => {
                    a.uemf = Some(UemfForm {
                        k_u: e.get("k_u", run),
                        sag,
                        cap: 0.9 * k_bear,
                        phase: e.get("phase_rad", run),
                        l_g,
                    })
                }
                _ => {}
            }
        }
        a
    }

    /// The addons with the strut friction's relaxation capped for an RK4 step `dt` (s)
    /// ([`DahlFriction::resolved_at`]).
    pub fn resolved_at(mut self, dt: f64) -> Self {
        self.friction = self.friction.map(|f| f.resolved_at(dt));
        self
    }

    /// The extra forces at plant state `y` and normalised strut-friction bristle deflection
    /// `z_b` (-) with the motor braking torque `t_motor` (N·m), the rotor angle taken from the
    /// state.
    #[inline]
    pub fn forces(&self, y: &[f64; N], z_b: f64, t_motor: f64) -> ExtraForces {
        self.forces_at(y, z_b, t_motor, y[idx::TH_MR])
    }

    /// Rate (1/s) of the normalised strut-friction bristle deflection `z_b` at plant state `y`;
    /// 0 without strut friction.
    #[inline]
    pub fn bristle_rate(&self, y: &[f64; N], z_b: f64) -> f64 {
        self.friction.map_or(0.0, |fr| {
            fr.rate(y[idx::Z_MS + idx::VEL] - y[idx::Z_S + idx::VEL], z_b)
        })
    }

    /// The extra forces at plant state `y` and normalised bristle deflection `z_b` with the motor
    /// braking torque `t_motor` (N·m) and the rotor angle `theta` (rad) for the UEMF's stroke
    /// sequence and the imbalance's phase.
    #[inline]
    pub fn forces_at(&self, y: &[f64; N], z_b: f64, t_motor: f64, theta: f64) -> ExtraForces {
        let mut f = ExtraForces::ZERO;
        if !self.any() {
            return f;
        }
        let v_rel = y[idx::Z_MS + idx::VEL] - y[idx::Z_S + idx::VEL];
        if let Some(fr) = self.friction {
            f.f_sus += fr.force(z_b);
        }
        if let Some(d) = &self.asym {
            // Replaces the nominal c_sus·v (compression: v_rel > 0, z_susp grows).
            f.f_sus += d.force(v_rel) - self.c_sus * v_rel;
        }
        let dz = y[idx::Z_MR] - y[idx::Z_MS];
        let dx = y[idx::X_MR] - y[idx::X_MS];
        if let Some(b) = &self.clearance {
            let (fz, fx) = b.extra(dz, dx);
            f.f_bv += fz;
            f.f_bl += fx;
        }
        if let Some((me, phase)) = self.imbalance {
            let w = y[idx::TH_MR + idx::VEL];
            let (s, c) = math::sin_cos(theta + phase);
            let a = me * w * w;
            f.rotor_x += a * c;
            f.rotor_z += a * s;
        }
        if let Some(u) = &self.uemf {
            // Pulls the rotor away from the stator's centre: + on the rotor, − on the stator,
            // i.e. a negative contribution to the bearing forces.
            let (fz, fx) = u.force(theta, dz, dx, t_motor);
            f.f_bv -= fz;
            f.f_bl -= fx;
        }
        f
    }
}

/// The library's UEMF, resolved once per run: one phase conducts at a time (the 8/6
/// four-phase machine's stroke sequence, [`stroke_weight`]), carrying the whole measured motor
/// torque, and pulls the rotor along its own axis β with the gap law of Eq. 8,
/// F = 2 k_u |T| s² e/(1 − s² e²/l_g²) along each of z (s² = cos²β) and x (s² = sin²β), e the
/// dynamic eccentricity on that axis. Its mean small-eccentricity stiffness over a cycle is
/// k_u |T| on both axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UemfForm {
    /// Stiffness per N·m of motor torque, N/m/(N·m).
    pub k_u: f64,
    /// Static bearing sag (the gap is centred under the static load), m.
    pub sag: f64,
    /// Largest negative secant stiffness on either axis (0.9 k_bear: beyond it the rotor
    /// would touch the stator, which the replay cannot represent), N/m.
    pub cap: f64,
    /// Offset of the stroke sequence at the rotor angle 0 (rad of the 60° four-stroke cycle).
    pub phase: f64,
    /// Nominal air gap, m.
    pub l_g: f64,
}

impl UemfForm {
    /// (F_z, F_x) on the rotor (N, along the eccentricity) at rotor angle `theta` (rad),
    /// rotor-minus-stator displacement (`dz`, `dx`) (m) and motor torque `t_motor` (N·m).
    #[inline]
    pub fn force(&self, theta: f64, dz: f64, dx: f64, t_motor: f64) -> (f64, f64) {
        let k = 2.0 * self.k_u * t_motor.abs();
        let w = stroke_weight(theta, self.phase);
        let ez = dz - self.sag;
        let axis = |s2: f64, e: f64| -> f64 {
            let q = (s2 * e * e / (self.l_g * self.l_g)).min(0.9);
            (k * s2 / (1.0 - q)).min(self.cap) * e
        };
        (axis(w, ez), axis(1.0 - w, dx))
    }
}

/// Strokes per revolution of the 8/6 four-phase machine (N_r·q).
pub const STROKES_PER_REV: f64 = 24.0;

/// Vertical share cos²β of the conducting phase, by stroke of the four-stroke cycle (the phase
/// axes β = 0°, 135°, 90°, 45° come in that order, 15° apart, as the rotor turns).
const STROKE_COS2: [f64; 4] = [1.0, 0.5, 0.0, 0.5];

/// Vertical weight cos²β of the phase that conducts at rotor angle `theta` (rad) with the
/// per-run offset `phase` (rad of the 60° four-stroke cycle): [`STROKE_COS2`] at the stroke
/// centres, handed over linearly between them (a triangle wave of the cycle); the longitudinal
/// weight is 1 minus it.
#[inline]
pub fn stroke_weight(theta: f64, phase: f64) -> f64 {
    // Position in strokes from the first stroke's centre, modulo the four-stroke cycle.
    let u = (theta * STROKES_PER_REV + phase * 4.0) / core::f64::consts::TAU - 0.5;
    let u = u - 4.0 * (u / 4.0).floor();
    let m = u.floor();
    let i = (m as usize) % 4;
    let a = STROKE_COS2[i];
    a + (STROKE_COS2[(i + 1) % 4] - a) * (u - m)
}

/// Brake-lag input stage: the applied torque is the command delayed by `dead` and passed
/// through a first-order lag `tau` ([`super::signal::first_order_step`]: exact for the linear interpolation
/// of the delayed command between samples).
pub fn lag_input(t: &[f64], u: &[f64], tau: f64, dead: f64) -> Vec<f64> {
    let n = t.len();
    let mut out = Vec::with_capacity(n);
    let mut hint = 0usize;
    let (mut y, mut ud_prev) = (0.0, 0.0);
    for i in 0..n {
        let td = t[i] - dead;
        let ud = if td <= t[0] {
            0.0 // nothing before the record: the brake is off
        } else {
            super::signal::interp(t, u, td, &mut hint)
        };
        if i == 0 {
            y = ud;
        } else {
            y = super::signal::first_order_step(y, ud_prev, ud, t[i] - t[i - 1], tau.max(0.0));
        }
        ud_prev = ud;
        out.push(y);
    }
    out
}

/// Accelerometer low-pass of the library: first order at `fc` (Hz), exact for the linear
/// interpolation of the samples ([`super::signal::first_order_step`]).
pub fn lowpass(t: &[f64], x: &[f64], fc: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len());
    let tau = 1.0 / (core::f64::consts::TAU * fc);
    let mut y = x.first().copied().unwrap_or(0.0);
    for i in 0..x.len() {
        if i > 0 {
            y = super::signal::first_order_step(y, x[i - 1], x[i], t[i] - t[i - 1], tau);
        }
        out.push(y);
    }
    out
}

/// Tone-ring wheel speed of the library: the expected reading of a tooth-period measurement
/// held between edges. Each edge publishes the mean of ω over the tooth period
/// T = 2π/(teeth·|ω|) it closes, `latency` s later, and the reading is held until the next
/// edge, so at a sample the value is 0 to T old (uniformly, the ring's phase being unknown):
/// the expectation is the boxcar mean over one period averaged over that age, a triangular
/// window of base 2T centred T + `latency` before the sample,
/// (Θ(t_e) − 2Θ(t_e − T) + Θ(t_e − 2T))/T² with t_e = t − `latency` and Θ the integral of the
/// angle θ = ∫ω dt (trapezoids). The staircase about that expectation is left to the noise.
/// (Before, the boxcar alone, without the hold: its delay was T/2 short, and the fits made it
/// up with a period twice too long, fitting 54 teeth for 111 and 10.5 for 25 on seed 2070.)
pub fn tone_ring(t: &[f64], w: &[f64], teeth: f64, latency: f64) -> Vec<f64> {
    let n = t.len();
    // Cumulative angle and its integral.
    let mut th = vec![0.0; n];
    let mut big = vec![0.0; n];
    for i in 1..n {
        let dt = t[i] - t[i - 1];
        th[i] = th[i - 1] + 0.5 * (w[i] + w[i - 1]) * dt;
        big[i] = big[i - 1] + 0.5 * (th[i] + th[i - 1]) * dt;
    }
    let pitch = core::f64::consts::TAU / teeth.max(1.0);
    let period_at = |w: f64| (pitch / w.abs().max(1e-3)).min(0.1);
    let (mut h1, mut h2, mut h3, mut h4, mut h5) = (0usize, 0usize, 0usize, 0usize, 0usize);
    (0..n)
        .map(|i| {
            let te = (t[i] - latency).max(t[0]);
            // The period at the window's centre (one period before t_e).
            let t_c = (te - period_at(super::signal::interp(t, w, te, &mut h2))).max(t[0]);
            let period = period_at(super::signal::interp(t, w, t_c, &mut h5));
            if te - 2.0 * period <= t[0] {
                return super::signal::interp(t, w, te, &mut h2.clone());
            }
            let b0 = integral_at(t, &th, &big, te, &mut h1);
            let b1 = integral_at(t, &th, &big, te - period, &mut h3);
            let b2 = integral_at(t, &th, &big, te - 2.0 * period, &mut h4);
            (b0 - 2.0 * b1 + b2) / (period * period)
        })
        .collect()
}

/// Θ(`x`), the integral of the linear interpolant of θ sampled at `t` (`big` its values at the
/// samples): exact between samples, where linear interpolation of Θ would not be, and the
/// second difference of [`tone_ring`] divides its error by T².
fn integral_at(t: &[f64], th: &[f64], big: &[f64], x: f64, hint: &mut usize) -> f64 {
    let n = t.len();
    if x <= t[0] {
        return big[0];
    }
    if x >= t[n - 1] {
        return big[n - 1] + th[n - 1] * (x - t[n - 1]);
    }
    let k = super::signal::bracket(t, x, hint);
    let (h, s) = (t[k + 1] - t[k], x - t[k]);
    big[k] + th[k] * s + 0.5 * (th[k + 1] - th[k]) / h.max(1e-300) * s * s
}

/// Second-moment match of the library's smoothing to a base length: a cos² window of total
/// length L has variance L²(1/12 − 1/2π²); the forward–backward exponential of scale ℓ has
/// 2ℓ². ℓ = `ENVELOPE_SCALE`·L gives both the same width, so `length_m` means the length of
/// the footprint that does the filtering, whatever the window's shape. (Before, ℓ = L: a 0.145 m
/// footprint was then fitted as 0.01 m, at the lower bound, and the fit failed.)
pub const ENVELOPE_SCALE: f64 = 0.127_8;

/// Road enveloping of the library: zero-phase (forward–backward) first-order smoothing of the
/// road heights, scale ℓ = [`ENVELOPE_SCALE`]·`length` (`length` the footprint's base length,
/// m), on the uniform grid `ds`.
pub fn envelope_road(z: &[f64], ds: f64, length: f64) -> Vec<f64> {
    let ell = ENVELOPE_SCALE * length;
    let a = 1.0 - (-ds / ell.max(1e-6)).exp();
    let mut f = z.to_vec();
    let mut y = f.first().copied().unwrap_or(0.0);
    for v in f.iter_mut() {
        y += a * (*v - y);
        *v = y;
    }
    let mut y = f.last().copied().unwrap_or(0.0);
    for v in f.iter_mut().rev() {
        y += a * (*v - y);
        *v = y;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> [f64; N] {
        [0.0; N]
    }

    #[test]
    fn an_extreme_is_the_far_end_of_a_range_never_its_absent_limit() {
        let [f_c, d] = P_SUSP_FRICTION;
        // Seed-2040 c010: 4.3 mm of pre-sliding is 97.5 % of the log range 10 µm–5 mm.
        assert!(d.at_extreme(4.29e-3));
        // The true frictions of seeds 2036–2040 fitted 10 µm–0.5 mm.
        assert!(!d.at_extreme(5e-4));
        // The sharp Coulomb limit is the ideal end, not an extreme.
        assert!(!d.at_extreme(PRESLIDING_MIN_M));
        assert!(f_c.at_extreme(599.0) && !f_c.at_extreme(346.0) && !f_c.at_extreme(2.0));
        // A linear range: the last 5 % of a 40 ms dead time; no lag is the absent end.
        let dead = P_BRAKE_LAG[1];
        assert!(dead.at_extreme(0.039) && !dead.at_extreme(0.037) && !dead.at_extreme(0.0));
        // Extremes at the lower end (a coarse tone ring, a slow accelerometer) and both ends.
        let teeth = P_WHEEL_SPEED_QUANTIZATION[0];
        assert!(teeth.at_extreme(8.03) && !teeth.at_extreme(240.0));
        assert!(!P_ACCEL_LOWPASS[0].at_extreme(400.0) && P_ACCEL_LOWPASS[0].at_extreme(1.2));
        let ratio = P_DAMPER_ASYMMETRY[0];
        assert!(ratio.at_extreme(0.21) && ratio.at_extreme(4.8) && !ratio.at_extreme(1.5));
        // Angles and shape parameters whose ends are both plausible never are.
        assert!(!PHASE_PER_RUN.at_extreme(3.1) && !P_BEARING_CLEARANCE[1].at_extreme(3.0));
        // Not a number is not an extreme (and not a panic).
        assert!(!d.at_extreme(f64::NAN) && !d.at_extreme(-1.0));
    }

    #[test]
    fn a_phase_wraps_into_its_period_and_other_parameters_do_not() {
        let pi = core::f64::consts::PI;
        assert!((PHASE_PER_RUN.wrap(3.0 * pi + 0.1) - (-pi + 0.1)).abs() < 1e-12);
        assert!((PHASE_PER_RUN.wrap(-pi - 0.2) - (pi - 0.2)).abs() < 1e-12);
        assert_eq!(PHASE_PER_RUN.wrap(0.3), 0.3);
        assert_eq!(P_BRAKE_LAG[1].wrap(0.5), 0.5);
    }

    #[test]
    fn every_data_format_id_is_known_and_round_trips() {
        for id in [
            "brake_lag",
            "susp_friction",
            "damper_asymmetry",
            "bearing_clearance",
            "static_eccentricity",
            "road_enveloping",
            "wheel_speed_quantization",
            "accel_lowpass",
            "uemf",
        ] {
            let e = EffectId::parse(id).expect(id);
            assert_eq!(e.id(), id);
            assert!(!e.params().is_empty());
            for p in e.params() {
                assert!(p.lo < p.hi, "{id}.{}", p.name);
            }
            assert!(!e.signature().channels.is_empty());
            for c in e.signature().confused_with {
                assert!(
                    c.signature().confused_with.contains(&e),
                    "{id} ↔ {}",
                    c.id()
                );
            }
        }
    }

    #[test]
    fn dahl_friction_slides_at_its_force_and_opposes_motion() {
        let a = PlantAddons {
            friction: Some(DahlFriction {
                f_c: 80.0,
                d: 5e-4,
                t_min: 0.0,
            }),
            ..Default::default()
        };
        let mut y = state();
        // No deflection, no force: the strut is at rest on its bristle.
        assert_eq!(a.forces(&y, 0.0, 0.0).f_sus, 0.0);
        for v in [0.2, -0.2] {
            y[idx::Z_MS + idx::VEL] = v; // compression > 0
                                         // Sliding steadily: ṡ = 0 at s = sign(v), where the force is F_c·sign(v).
            let s = v.signum();
            assert!(a.bristle_rate(&y, s).abs() < 1e-15);
            assert!((a.forces(&y, s, 0.0).f_sus - 80.0 * v.signum()).abs() < 1e-9);
            // From rest the bristle deflects at the strut's own speed (it sticks at first):
            // ż = d·ṡ = v, a spring F_c/d.
            assert!((5e-4 * a.bristle_rate(&y, 0.0) - v).abs() < 1e-15);
        }
    }

    /// Sinusoidal strut motion x = A sin ωt through the Dahl form (RK4 on the bristle alone):
    /// the dissipated energy per cycle ∮F dx.
    fn dahl_cycle_energy(fr: DahlFriction, amp: f64) -> (f64, f64) {
        let w = core::f64::consts::TAU * 2.0;
        let n = 20_000;
        let dt = 3.0 * core::f64::consts::TAU / w / n as f64; // three cycles, keep the last
        let v_at = |t: f64| amp * w * (w * t).cos();
        let (mut s, mut e, mut f_max) = (0.0f64, 0.0, 0.0f64);
        for k in 0..n {
            let t = k as f64 * dt;
            let r = |t: f64, s: f64| fr.rate(v_at(t), s);
            let k1 = r(t, s);
            let k2 = r(t + 0.5 * dt, s + 0.5 * dt * k1);
            let k3 = r(t + 0.5 * dt, s + 0.5 * dt * k2);
            let k4 = r(t + dt, s + dt * k3);
            let s1 = s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            if k >= 2 * n / 3 {
                // ∮F dx, trapezoid in time.
                e += 0.5 * (fr.force(s) * v_at(t) + fr.force(s1) * v_at(t + dt)) * dt;
                f_max = f_max.max(fr.force(s1).abs());
            }
            s = s1;
        }
        (e, f_max)
    }

    #[test]
    fn dahl_friction_dissipates_like_coulomb_over_large_strokes_and_is_elastic_over_small_ones() {
        let fr = DahlFriction {
            f_c: 80.0,
            d: 2e-4,
            t_min: 0.0,
        };
        // A stroke of 100 d: the Coulomb loop 4 F_c A, less the pre-sliding corners (the force
        // builds up over about d at each reversal: within 2·d/A).
        let amp = 0.02;
        let (e, f_max) = dahl_cycle_energy(fr, amp);
        let coulomb = 4.0 * fr.f_c * amp;
        assert!(
            e < coulomb && e > coulomb * (1.0 - 2.0 * fr.d / amp),
            "{e} vs {coulomb}"
        );
        assert!(
            f_max <= fr.f_c * (1.0 + 1e-9) && f_max > 0.99 * fr.f_c,
            "{f_max}"
        );
        // A stroke of d/20: a spring of stiffness F_c/d with a thin hysteresis loop.
        let amp = fr.d / 20.0;
        let (e, f_max) = dahl_cycle_energy(fr, amp);
        let k = fr.f_c / fr.d;
        assert!(
            (f_max / (k * amp) - 1.0).abs() < 0.05,
            "{f_max} vs {}",
            k * amp
        );
        // Loop energy against the elastic energy stored at the peak, ½ k A²: a few per cent
        // (Dahl: ΔE ≈ (4/3)(A/d) · k A² for A ≪ d).
        let ratio = e / (0.5 * k * amp * amp);
        assert!(ratio > 0.0 && ratio < 0.2, "{ratio}");
    }

    #[test]
    fn dahl_relaxation_is_capped_at_half_a_step_without_changing_the_sliding_force() {
        let dt = 1e-4;
        let fr = DahlFriction {
            f_c: 50.0,
            d: PRESLIDING_MIN_M,
            t_min: 0.0,
        }
        .resolved_at(dt);
        for v in [-2.0, -0.3, 0.3, 2.0] {
            // Linear in s: the eigenvalue is the slope −|v|/max(d, |v| t_min).
            let lambda = fr.rate(v, 1.0) - fr.rate(v, 0.0);
            assert!(lambda < 0.0 && -lambda * dt <= 2.0 + 1e-12, "{v}: {lambda}");
            assert_eq!(fr.rate(v, v.signum()), 0.0);
            assert_eq!(fr.force(v.signum()), 50.0 * v.signum());
        }
        // At a reversal (v → 0) the cap does not act: the pre-sliding spring is F_c/d.
        let v = 1e-3;
        assert!((fr.rate(v, 0.0) * fr.d - v).abs() < 1e-15);
        // Over a large stroke the capped form still dissipates the Coulomb loop.
        let amp = 0.01;
        let (e, _) = dahl_cycle_energy(fr, amp);
        let coulomb = 4.0 * fr.f_c * amp;
        assert!((e / coulomb - 1.0).abs() < 0.01, "{e} vs {coulomb}");
    }

    #[test]
    fn asymmetric_damper_has_its_ratio_and_mean() {
        let c = 1800.0;
        let e = EffectValue {
            id: DamperAsymmetry,
            values: vec![3.0],
            per_run: vec![],
        };
        let a = PlantAddons::of(&[e], 0, c, 2e7, 1e-4, 0.8e-3);
        let mut y = state();
        let v = 0.3;
        y[idx::Z_MS + idx::VEL] = v;
        let comp = c * v + a.forces(&y, 0.0, 0.0).f_sus;
        y[idx::Z_MS + idx::VEL] = -v;
        let reb = c * -v + a.forces(&y, 0.0, 0.0).f_sus;
        assert!((reb.abs() / comp - 3.0).abs() < 1e-6, "{comp} {reb}");
        assert!((0.5 * (comp + reb.abs()) / v - c).abs() < 1e-6);
    }

    #[test]
    fn the_damper_knee_bends_the_force_to_its_slope_and_vanishes_at_slope_one() {
        let c = 1800.0;
        // Slope 1: the bilinear damper, whatever the knee (away from the ±5 mm/s blend).
        let plain = DamperForm::new(c, 2.0, 0.25, 1.0);
        let other_knee = DamperForm::new(c, 2.0, 1.5, 1.0);
        for v in [-0.8, -0.1, 0.05, 0.3, 1.2] {
            assert_eq!(plain.force(v), other_knee.force(v));
            let cv = if v > 0.0 { plain.c_comp } else { plain.c_reb };
            assert!((plain.force(v) - cv * v).abs() < 1e-6 * c, "{v}");
        }
        // A symmetric digressive damper: odd, slope c well below the knee, s·c well above it,
        // and the force at large |v| offset by (1 − s)·c·v_k, the low-speed line it left.
        let (vk, s) = (0.25, 0.5);
        let d = DamperForm::new(c, 1.0, vk, s);
        let slope = |v: f64| (d.force(v + 1e-6) - d.force(v - 1e-6)) / 2e-6;
        assert!(
            (slope(0.02 * vk) / c - 1.0).abs() < 1e-3,
            "{}",
            slope(0.02 * vk)
        );
        assert!((slope(20.0 * vk) / (s * c) - 1.0).abs() < 1e-3);
        let v = 20.0 * vk;
        assert!((d.force(v) / (c * (s * v + (1.0 - s) * vk)) - 1.0).abs() < 1e-4);
        for v in [0.01, 0.1, 0.25, 0.6, 2.0] {
            assert!((d.force(-v) + d.force(v)).abs() < 1e-9 * c);
        }
        // Monotone: a valve never lets the force fall as the strut speeds up.
        let mut last = f64::NEG_INFINITY;
        for i in -400..=400 {
            let f = d.force(f64::from(i) * 0.005);
            assert!(f > last);
            last = f;
        }
        // Through the parameters: a value with the knee's parameters reaches the plant.
        let e = EffectValue {
            id: DamperAsymmetry,
            values: vec![1.0, vk, s],
            per_run: vec![],
        };
        let a = PlantAddons::of(&[e], 0, c, 2e7, 1e-4, 0.8e-3);
        let mut y = state();
        y[idx::Z_MS + idx::VEL] = 1.0;
        let f = c + a.forces(&y, 0.0, 0.0).f_sus;
        assert!((f - d.force(1.0)).abs() < 1e-9 * c, "{f}");
    }

    #[test]
    fn dead_zone_cancels_the_bearing_spring_inside_the_clearance() {
        // Without a static deflection: the plain dead zone.
        let k = 2e7;
        let a = PlantAddons {
            clearance: Some(BearingContact::new(1e-4, 0.1, 1.0, k, 0.0)),
            ..Default::default()
        };
        let mut y = state();
        y[idx::Z_MR] = 2e-5; // well inside
        let f = a.forces(&y, 0.0, 0.0);
        // Total bearing force k·dz + extra ≈ 0 (up to the smoothing).
        assert!((k * 2e-5 + f.f_bv).abs() < 0.02 * k * 2e-5, "{}", f.f_bv);
        y[idx::Z_MR] = 5e-4; // well outside: k·(|δ| − c)
        let f = a.forces(&y, 0.0, 0.0);
        assert!((k * 5e-4 + f.f_bv - k * 4e-4).abs() < 1e-3 * k * 4e-4);
    }

    #[test]
    fn clearance_keeps_the_static_load_and_stiffens_about_it() {
        // δ_0 = 1.6e-4 m (Table 2: (m_s + m_ms) g / k_bear), c = δ_0 / 2.
        let (k, d0, c) = (2.08e7, 1.6e-4, 0.8e-4);
        let a = PlantAddons {
            clearance: Some(BearingContact::new(c, 0.1, 1.0, k, d0)),
            ..Default::default()
        };
        let total = |dz: f64, dx: f64| {
            let mut y = state();
            y[idx::Z_MR] = dz;
            y[idx::X_MR] = dx;
            let f = a.forces(&y, 0.0, 0.0);
            (k * dz + f.f_bv, k * dx + f.f_bl)
        };
        // The static load is carried at the nominal deflection: no extra force there.
        let (fz, fx) = total(d0, 0.0);
        assert!(
            (fz - k * d0).abs() < 1e-9 * k * d0 && fx.abs() < 1e-9,
            "{fz} {fx}"
        );
        // Radial tangent stiffness k·δ_0/(δ_0 − c) = 2k (the smoothing of ±0.1c changes the
        // slope at 1.25c of penetration by less than 0.2 %); tangential (secant) stiffness k.
        let h = 1e-7;
        let kz = (total(d0 + h, 0.0).0 - total(d0 - h, 0.0).0) / (2.0 * h);
        assert!((kz / (2.0 * k) - 1.0).abs() < 5e-3, "{}", kz / k);
        let kx = (total(d0, h).1 - total(d0, -h).1) / (2.0 * h);
        assert!((kx / k - 1.0).abs() < 1e-3, "{}", kx / k);
        // Inside the clearance the bearing carries nothing.
        let (fz, _) = total(0.5 * c, 0.0);
        assert!(fz.abs() < 0.01 * k * c, "{fz}");
        // A clearance beyond the static deflection is capped at 0.95 δ_0 (20× stiffer).
        let b = PlantAddons {
            clearance: Some(BearingContact::new(1e-3, 0.1, 1.0, k, d0)),
            ..Default::default()
        };
        let mut y = state();
        y[idx::Z_MR] = d0 + h;
        let up = k * (d0 + h) + b.forces(&y, 0.0, 0.0).f_bv;
        y[idx::Z_MR] = d0 - h;
        let dn = k * (d0 - h) + b.forces(&y, 0.0, 0.0).f_bv;
        let kz = (up - dn) / (2.0 * h);
        assert!(kz > 15.0 * k && kz < 21.0 * k, "{}", kz / k);
    }

    #[test]
    fn the_contact_exponent_sets_the_tangent_stiffness_and_keeps_the_static_load() {
        // A Hertzian ball contact (n = 3/2) with c = δ_0/4: tangent n·k·δ_0/(δ_0 − c) = 2k,
        // secant k at the static load, and k_h·pen^1.5 away from it (the truth's form).
        let (k, d0, c) = (2.08e7, 1.6e-4, 0.4e-4);
        let b = BearingContact::new(c, 0.02, 1.5, k, d0);
        let total = |dz: f64| k * dz + b.extra(dz, 0.0).0;
        assert!((total(d0) / (k * d0) - 1.0).abs() < 1e-9);
        let h = 1e-8;
        let kz = (total(d0 + h) - total(d0 - h)) / (2.0 * h);
        assert!((kz / (2.0 * k) - 1.0).abs() < 1e-3, "{}", kz / k);
        let k_h = k * d0 / (d0 - c).powf(1.5);
        let dz = 2.5e-4;
        assert!((total(dz) / (k_h * (dz - c).powf(1.5)) - 1.0).abs() < 1e-3);
        // Tangential stiffness stays the secant k whatever the exponent.
        let kx = (b.extra(d0, h).1 + k * h - b.extra(d0, -h).1 + k * h) / (2.0 * h);
        assert!((kx / k - 1.0).abs() < 1e-3, "{}", kx / k);
        // n = 1 is the linear contact of the same clearance.
        let lin = BearingContact::new(c, 0.02, 1.0, k, d0);
        let kz1 = (k * (2.0 * h) + lin.extra(d0 + h, 0.0).0 - lin.extra(d0 - h, 0.0).0) / (2.0 * h);
        assert!(
            (kz1 / (k * d0 / (d0 - c)) - 1.0).abs() < 1e-3,
            "{}",
            kz1 / k
        );
    }

    #[test]
    fn imbalance_force_is_m_e_omega_squared_at_the_wheel_angle() {
        let a = PlantAddons {
            imbalance: Some((0.002, 0.0)),
            ..Default::default()
        };
        let mut y = state();
        y[idx::TH_MR + idx::VEL] = 50.0;
        y[idx::TH_MR] = core::f64::consts::FRAC_PI_2;
        let f = a.forces(&y, 0.0, 0.0);
        assert!((f.rotor_z - 0.002 * 2500.0).abs() < 1e-9);
        assert!(f.rotor_x.abs() < 1e-9);
    }

    #[test]
    fn uemf_form_is_a_negative_stiffness_that_needs_current() {
        let u = UemfForm {
            k_u: 1e4,
            sag: 0.0,
            cap: 1e12,
            phase: 0.0,
            l_g: 0.8e-3,
        };
        let a = PlantAddons {
            uemf: Some(u),
            ..Default::default()
        };
        let mut y = state();
        y[idx::Z_MR] = 1e-5;
        assert_eq!(a.forces(&y, 0.0, 0.0).f_bv, 0.0);
        // Mid-stroke of phase 1 (β = 0): the whole pull is vertical, 2 k_u |T| e/(1 − e²/l_g²).
        let th = 0.5 * core::f64::consts::TAU / STROKES_PER_REV;
        assert_eq!(stroke_weight(th, 0.0), 1.0);
        let e = 2e-4;
        let (fz, fx) = u.force(th, e, e, -50.0);
        let exact = 2.0 * 1e4 * 50.0 * e / (1.0 - (e / 0.8e-3f64).powi(2));
        assert!((fz - exact).abs() < 1e-9 * exact, "{fz} {exact}");
        assert_eq!(fx, 0.0);
        // Odd in the eccentricity.
        let (fz2, _) = u.force(th, -e, 0.0, 50.0);
        assert_eq!(fz2, -fz);
        // Over a revolution the small-eccentricity stiffness averages k_u |T| on both axes,
        // and the two axes share one pull (cos²β + sin²β = 1).
        let n = 24_000;
        let (mut kz, mut kx) = (0.0, 0.0);
        for i in 0..n {
            let th = core::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
            let (fz, fx) = u.force(th, 1e-9, 1e-9, 50.0);
            kz += fz / 1e-9 / n as f64;
            kx += fx / 1e-9 / n as f64;
            assert!(((fz + fx) / 1e-9 - 2.0 * 1e4 * 50.0).abs() < 1e-3);
        }
        assert!((kz / (1e4 * 50.0) - 1.0).abs() < 1e-6, "{kz}");
        assert!((kx / (1e4 * 50.0) - 1.0).abs() < 1e-6, "{kx}");
        // The pattern repeats every 60° of rotor angle (four strokes of 15°) and the phase
        // shifts it: a quarter cycle later the conducting axis is 90° on (x instead of z).
        let q = core::f64::consts::FRAC_PI_2;
        assert!((stroke_weight(th + core::f64::consts::TAU / 6.0, 0.0) - 1.0).abs() < 1e-12);
        assert!(stroke_weight(th, q * 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_lag_and_the_lowpass_follow_a_ramp_exactly_their_time_constant_late() {
        // A ramp sampled at 1 kHz: in steady state the output is the input τ (+ dead) earlier,
        // for lags shorter than, equal to and longer than the sample period. The old step
        // (the interval's end value held) gave e·h/(1 − e): 0.16 ms for τ = 0.5 ms.
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 1e-3).collect();
        let u: Vec<f64> = t.iter().map(|x| 1e3 * x).collect();
        for tau in [2e-4, 5e-4, 1e-3, 5e-3] {
            for dead in [0.0, 2.5e-3] {
                let y = lag_input(&t, &u, tau, dead);
                let lag = (u[399] - y[399]) / 1e3;
                assert!(
                    (lag - tau - dead).abs() < 1e-9,
                    "τ {tau} dead {dead}: {lag}"
                );
            }
            let fc = 1.0 / (core::f64::consts::TAU * tau);
            let y = lowpass(&t, &u, fc);
            assert!(((u[399] - y[399]) / 1e3 - tau).abs() < 1e-9);
        }
        // No lag is no lag; a constant stays.
        let y = lag_input(&t, &u, 0.0, 0.0);
        assert!((y[399] - u[399]).abs() < 1e-9);
        let c = lowpass(&t, &[3.0; 400], 50.0);
        assert!(c.iter().all(|v| (v - 3.0).abs() < 1e-12));
    }

    #[test]
    fn the_lowpass_at_a_coarse_sampling_has_the_continuous_filters_gain_and_phase() {
        // f_c = 200 Hz sampled at 1 kHz, a 50 Hz sine: the continuous first-order filter has
        // gain 1/√(1 + 0.25²) = 0.970 and phase −atan(0.25) = −14.0°. (The old step: −6.9°.)
        let h = 1e-3;
        let t: Vec<f64> = (0..4000).map(|i| i as f64 * h).collect();
        let w = core::f64::consts::TAU * 50.0;
        let x: Vec<f64> = t.iter().map(|t| (w * t).sin()).collect();
        let y = lowpass(&t, &x, 200.0);
        let (mut a, mut b) = (0.0, 0.0);
        for (ti, yi) in t.iter().zip(&y).skip(1000) {
            a += yi * (w * ti).sin();
            b += yi * (w * ti).cos();
        }
        let n = 3000.0 / 2.0;
        let (gain, phase) = ((a / n).hypot(b / n), (b / n).atan2(a / n).to_degrees());
        assert!((gain - 0.970).abs() < 0.01, "{gain}");
        assert!((phase + 14.04).abs() < 0.5, "{phase}");
    }

    #[test]
    fn first_order_lag_step_response_and_dead_time() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
        let u: Vec<f64> = t
            .iter()
            .map(|x| if *x >= 0.1 { 1.0 } else { 0.0 })
            .collect();
        let y = lag_input(&t, &u, 0.02, 0.01);
        assert!(y[105] < 1e-12);
        // At dead + τ after the step: 1 − 1/e.
        let k = 100 + 10 + 20;
        assert!((y[k] - (1.0 - (-1.0f64).exp())).abs() < 0.03, "{}", y[k]);
    }

    #[test]
    fn lowpass_has_minus_3db_at_fc() {
        let t: Vec<f64> = (0..20000).map(|i| i as f64 * 1e-4).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| (core::f64::consts::TAU * 20.0 * t).sin())
            .collect();
        let y = lowpass(&t, &x, 20.0);
        let amp = y[10000..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amp - 0.5f64.sqrt()).abs() < 0.02, "{amp}");
    }

    #[test]
    fn tone_ring_returns_a_constant_speed_and_delays_a_ramp() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        let w = vec![40.0; 2000];
        let y = tone_ring(&t, &w, 48.0, 0.0);
        assert!((y[1000] - 40.0).abs() < 1e-9);
        // Ramp ω = 20 + 10 t: the period's mean, held for a uniform age in [0, T), reads on
        // average ω(t − L − T) (the triangle's centre).
        let w: Vec<f64> = t.iter().map(|x| 20.0 + 10.0 * x).collect();
        let y = tone_ring(&t, &w, 48.0, 0.002);
        let period = core::f64::consts::TAU / 48.0 / w[998];
        let expect = 20.0 + 10.0 * (1.0 - 0.002 - period);
        assert!((y[1000] - expect).abs() < 2e-3, "{} {expect}", y[1000]);
    }

    /// The library's reading is the truth's tone ring averaged over the ring's phase: 64 phases
    /// of the truth sensor (its edges shifted by k/64 of a pitch) on a decelerating wheel
    /// average to the library's reading within 5 % of the change of speed over one period
    /// (at 10 rad/s the period changes by a quarter within the window, the library takes it
    /// constant), and the boxcar without the hold is off by about half that change.
    #[test]
    fn tone_ring_is_the_truth_sensor_averaged_over_the_ring_phase() {
        use crate::diagnose::truth::effects::{ToneRing, WheelSpeedQuantization};
        let dt = 1e-4;
        let t: Vec<f64> = (0..6000).map(|i| i as f64 * dt).collect();
        // ω = 40 − 60 t (rad/s): a braking wheel.
        let w: Vec<f64> = t.iter().map(|x| 40.0 - 60.0 * x).collect();
        let p = WheelSpeedQuantization {
            teeth: 30,
            latency_s: 0.003,
        };
        let pitch = core::f64::consts::TAU / 30.0;
        let k = 64;
        let mut mean = vec![0.0; t.len()];
        for j in 0..k {
            let mut ring = ToneRing::new(&p);
            let mut th = j as f64 / k as f64 * pitch;
            for (i, ti) in t.iter().enumerate() {
                if i > 0 {
                    th += 0.5 * (w[i] + w[i - 1]) * dt;
                }
                mean[i] += ring.step(*ti, th, w[i]) / k as f64;
            }
        }
        let y = tone_ring(&t, &w, 30.0, 0.003);
        for i in [3000, 4000, 5000] {
            let change = 60.0 * pitch / w[i].abs();
            assert!(
                (mean[i] - y[i]).abs() < 0.05 * change,
                "{i}: {} {}",
                mean[i],
                y[i]
            );
            // The boxcar ending at t − L reads ω(t − L − T/2) on this ramp.
            let boxcar = 40.0 - 60.0 * (t[i] - 0.003 - 0.5 * pitch / w[i].abs());
            assert!(
                (mean[i] - boxcar).abs() > 0.4 * change,
                "{i}: {} {} {boxcar} {change}",
                mean[i],
                y[i]
            );
        }
    }

    #[test]
    fn road_envelope_has_the_second_moment_of_a_cos2_footprint_of_the_same_length() {
        // Impulse response of the smoothing of a footprint L = 0.2 m: variance L²(1/12 − 1/2π²),
        // the variance of a cos² window of total length L (to 2 %: the grid's discretisation).
        let ds = 0.001;
        let n = 4001;
        let mut z = vec![0.0; n];
        z[n / 2] = 1.0;
        let len = 0.2;
        let f = envelope_road(&z, ds, len);
        let m0: f64 = f.iter().sum();
        let var: f64 = f
            .iter()
            .enumerate()
            .map(|(i, v)| v * ((i as f64 - (n / 2) as f64) * ds).powi(2))
            .sum::<f64>()
            / m0;
        let pi2 = core::f64::consts::PI.powi(2);
        let expect = len * len * (1.0 / 12.0 - 1.0 / (2.0 * pi2));
        assert!((m0 - 1.0).abs() < 1e-3, "{m0}");
        assert!((var / expect - 1.0).abs() < 0.02, "{var} {expect}");
    }

    #[test]
    fn road_envelope_keeps_dc_and_attenuates_short_waves() {
        let ds = 0.005;
        let z: Vec<f64> = (0..4000)
            .map(|i| 0.01 + 0.001 * (core::f64::consts::TAU * i as f64 * ds / 0.05).sin())
            .collect();
        // A footprint of base length L = 0.1 m / ENVELOPE_SCALE: scale ℓ = 0.1 m.
        let f = envelope_road(&z, ds, 0.1 / ENVELOPE_SCALE);
        let mid = &f[1500..2500];
        let mean = mid.iter().sum::<f64>() / mid.len() as f64;
        assert!((mean - 0.01).abs() < 1e-5);
        let amp = mid.iter().fold(0.0f64, |m, v| m.max((v - 0.01).abs()));
        // Zero-phase first order twice: gain 1/(1 + (kℓ)²) with k = 2π/λ.
        let k = core::f64::consts::TAU / 0.05 * 0.1;
        assert!((amp / 0.001 - 1.0 / (1.0 + k * k)).abs() < 0.01, "{amp}");
    }
}
