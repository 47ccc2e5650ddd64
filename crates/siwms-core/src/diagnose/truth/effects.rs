//! # Truth forms of the injectable effects
//!
//! Each effect of the `[effects]` table of a generator configuration: its parameters (SI units,
//! `deny_unknown_fields`, checked by [`Effects::validate`]) and its *truth* form, written
//! independently of the diagnosis' effect library and with a different functional form (see the
//! module docs of [`super`]). The stateful forms ([`LuGre`], [`ToneRing`], [`LagLine`],
//! [`SecondOrderLowpass`]) are advanced once per fine step of the generator (zero-order hold
//! over the step); the others are pure functions of the state.

use std::collections::VecDeque;

use serde::Deserialize;

use crate::road::RoadProfile;
use crate::{Error, Result};

fn invalid(key: &str, message: String) -> Error {
    Error::InvalidConfig {
        key: format!("effects.{key}"),
        message,
    }
}

/// Checks that `v` is finite and inside the stated range (`lo` < v, or ≤ with `incl_lo`).
fn check(key: &str, v: f64, lo: f64, incl_lo: bool, hi: f64, what: &str) -> Result<()> {
    let ok_lo = if incl_lo { v >= lo } else { v > lo };
    if v.is_finite() && ok_lo && v <= hi {
        Ok(())
    } else {
        let b = if incl_lo { "≥" } else { ">" };
        Err(invalid(
            key,
            format!("{what} = {v} must be finite, {b} {lo} and ≤ {hi}"),
        ))
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters.

/// Second-order accelerometer low-pass (truth effect `accel_lowpass`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelLowpass {
    /// Natural frequency, Hz.
    pub fc_hz: f64,
    /// Damping ratio (dimensionless, default 0.7).
    #[serde(default = "default_zeta")]
    pub zeta: f64,
}

fn default_zeta() -> f64 {
    0.7
}

/// Hydraulic brake lag (truth effect `brake_lag`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakeLag {
    /// Time constant of each of the two first-order stages, s.
    pub tau_s: f64,
    /// Pure delay, s (default 0).
    #[serde(default)]
    pub dead_time_s: f64,
}

/// LuGre friction in the suspension strut (truth effect `susp_friction`).
///
/// Bristle deflection z (m): ż = v − σ0 |v| z / g(v), g(v) = F_c + (F_s − F_c) e^{−(v/v_s)²};
/// force F = σ0 z + σ1 ż, added to F_sus with v = ż_ms − ż_s (compression positive). In steady
/// sliding F = g(v) sign(v); below the break-away the strut sticks on a spring of stiffness σ0.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuspFriction {
    /// Coulomb (sliding) force F_c, N.
    pub f_c_n: f64,
    /// Static (break-away) force F_s, N (default 1.3 F_c).
    #[serde(default)]
    pub f_s_n: Option<f64>,
    /// Stribeck velocity v_s, m/s (default 0.01).
    #[serde(default = "default_v_s")]
    pub v_s_mps: f64,
    /// Bristle stiffness σ0, N/m (default 2e5).
    #[serde(default = "default_sigma0")]
    pub sigma0: f64,
    /// Bristle damping σ1, N·s/m (default 300).
    #[serde(default = "default_sigma1")]
    pub sigma1: f64,
}

fn default_v_s() -> f64 {
    0.01
}
fn default_sigma0() -> f64 {
    2e5
}
fn default_sigma1() -> f64 {
    300.0
}

impl SuspFriction {
    /// Static force F_s, N.
    pub fn f_s(&self) -> f64 {
        self.f_s_n.unwrap_or(1.3 * self.f_c_n)
    }

    /// Stribeck curve g(v), N (v in m/s).
    #[inline]
    pub fn g(&self, v: f64) -> f64 {
        let r = v / self.v_s_mps;
        self.f_c_n + (self.f_s() - self.f_c_n) * (-r * r).exp()
    }
}

/// Asymmetric, digressive strut damper (truth effect `damper_asymmetry`).
///
/// Damping coefficient c_r in rebound (v < 0), c_c in compression (v > 0), c_r / c_c = `ratio`,
/// (c_r + c_c)/2 = c_sus, blended by (1 + tanh(v / 0.02 m/s))/2 through v = 0; the force grows
/// linearly up to |v| = `v_knee_mps` and with half the slope beyond (digressive valve).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamperAsymmetry {
    /// Rebound / compression damping ratio (dimensionless, > 0).
    pub ratio: f64,
    /// Knee speed of the digressive characteristic, m/s (default 0.25).
    #[serde(default = "default_v_knee")]
    pub v_knee_mps: f64,
}

fn default_v_knee() -> f64 {
    0.25
}

/// Width of the tanh blend of the damper through v = 0, m/s.
pub const DAMPER_BLEND_MPS: f64 = 0.02;
/// Slope of the damper force beyond the knee, relative to the linear slope.
pub const DAMPER_DIGRESSIVE_SLOPE: f64 = 0.5;

impl DamperAsymmetry {
    /// Total damper force, N, at relative velocity `v` (m/s, compression positive) for the
    /// nominal coefficient `c_sus` (N·s/m).
    #[inline]
    pub fn force(&self, c_sus: f64, v: f64) -> f64 {
        let c_c = 2.0 * c_sus / (1.0 + self.ratio);
        let c_r = self.ratio * c_c;
        let w = 0.5 * (1.0 + (v / DAMPER_BLEND_MPS).tanh());
        let c = w * c_c + (1.0 - w) * c_r;
        let a = v.abs();
        let e = if a <= self.v_knee_mps {
            a
        } else {
            self.v_knee_mps + DAMPER_DIGRESSIVE_SLOPE * (a - self.v_knee_mps)
        };
        c * e.copysign(v)
    }
}

/// Radial clearance of the motor bearing with Hertzian contact (truth effect
/// `bearing_clearance`).
///
/// Replaces the linear spring k_bear δ of F_bv, F_bl by a radial force k_h max(|δ| − c, 0)^1.5
/// along the rotor-minus-stator displacement δ = (x_mr − x_ms, z_mr − z_ms) (the damper c_bear
/// stays). By default k_h makes the secant stiffness at the static bearing load W_b =
/// (m_s + m_ms) g equal k_bear: at δ_0 = W_b / k_bear, k_h (δ_0 − c)^1.5 = W_b, so the static
/// position is the nominal one (which needs c < δ_0).
///
/// `form = "dead_zone"` is the plain radial dead zone k_bear max(|δ| − c, 0) instead: the
/// stiffness past the contact is k_bear, so the rotor sits c lower than nominal (any c) and
/// the tangential stiffness about the static point is k_bear δ_0/(δ_0 + c).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingClearance {
    /// Radial clearance c, m.
    pub clearance_m: f64,
    /// Hertzian contact coefficient k_h, N/m^1.5 (default: secant stiffness k_bear at the
    /// static load, see above). Only for the Hertzian form.
    #[serde(default)]
    pub k_h: Option<f64>,
    /// The contact law (default Hertzian).
    #[serde(default)]
    pub form: BearingForm,
}

/// The contact law of the truth's bearing clearance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BearingForm {
    /// Hertzian point contact k_h max(|δ| − c, 0)^1.5 (a ball bearing).
    #[default]
    Hertz,
    /// Linear contact k_bear max(|δ| − c, 0): a dead zone in front of the nominal spring.
    DeadZone,
    /// A dead zone on each of the nominal springs F_bv, F_bl (their own axes): k_bear times
    /// sign(δ_i) max(|δ_i| − c, 0), so that the rotor is free over ±c longitudinally while the
    /// braking force does not press it against one side.
    DeadZoneAxes,
}

/// Rotor mass imbalance and out-of-round (truth effect `static_eccentricity`).
///
/// Force on the rotor (x, z) = m_e ω² [(cos ψ, sin ψ) + h (cos 2ψ, sin 2ψ)], ψ = θ_mr + φ.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticEccentricity {
    /// Imbalance m·e, kg·m.
    pub m_e_kgm: f64,
    /// Relative amplitude h of the second harmonic (dimensionless, default 0.15).
    #[serde(default = "default_h2")]
    pub second_harmonic: f64,
    /// Phase φ of the imbalance relative to θ_mr = 0, rad (default 0.7).
    #[serde(default = "default_phase")]
    pub phase_rad: f64,
}

fn default_h2() -> f64 {
    0.15
}
fn default_phase() -> f64 {
    0.7
}

/// Tyre enveloping of the road (truth effect `road_enveloping`): the plant rolls on the road
/// smoothed by a Hann (cos²) window of total length `length_m` along x. The case's road file
/// keeps the raw profile.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadEnveloping {
    /// Total length L of the window, m.
    pub length_m: f64,
}

/// Tone-ring period measurement of the wheel speed (truth effect `wheel_speed_quantization`):
/// ω = (2π/teeth) / (time between the last two tooth edges), held between edges and reported
/// `latency_s` late; replaces the continuous omega_wheel channel.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelSpeedQuantization {
    /// Teeth of the ring.
    pub teeth: u32,
    /// Reporting latency, s (default 0).
    #[serde(default)]
    pub latency_s: f64,
}

/// The motor's unbalanced electromagnetic force on motor_on runs (truth effect `uemf`): the full
/// SRM UEMF (Eqs 8-10) multiplied by `scale`. Without this effect the reality has no UEMF.
///
/// Stability limit: the UEMF acts as a negative bearing stiffness of about
/// scale · (2δ/l_g²) Σ|T_k| (`srm::ump_stiffness`); once it approaches k_bear the rotor leaves
/// its bearing equilibrium and oscillates at large amplitude. With Table 2 parameters and the
/// ABS motor torques this happens between scale 3 (fine) and 5 (az_axle RMS of hundreds of
/// m/s²), so a visible but physical case uses scale ≲ 3.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uemf {
    /// Factor on F_uz, F_ux (dimensionless, > 0; default 1.0 = the paper's force).
    #[serde(default = "default_one")]
    pub scale: f64,
}

fn default_one() -> f64 {
    1.0
}

/// Cubic hardening of the suspension spring (out-of-library truth effect
/// `progressive_spring`): extra F_sus = k3 δ³, δ = z_ms − z_s minus its static value.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgressiveSpring {
    /// Cubic coefficient k3, N/m³.
    pub k3_n_per_m3: f64,
}

impl ProgressiveSpring {
    /// Extra spring force, N, at the deflection `delta` (m) from static.
    #[inline]
    pub fn force(&self, delta: f64) -> f64 {
        self.k3_n_per_m3 * delta * delta * delta
    }
}

/// Disc thickness variation (out-of-library truth effect `brake_torque_ripple`): the applied
/// caliper torque is multiplied by 1 + a sin(order · θ_mr).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakeTorqueRipple {
    /// Relative amplitude a (dimensionless, 0 ≤ a < 1).
    pub amplitude: f64,
    /// Order (cycles per wheel revolution, default 2).
    #[serde(default = "default_order")]
    pub order: f64,
}

fn default_order() -> f64 {
    2.0
}

impl BrakeTorqueRipple {
    /// The torque factor 1 + a sin(order θ) at rotor angle `theta` (rad).
    #[inline]
    pub fn factor(&self, theta: f64) -> f64 {
        1.0 + self.amplitude * (self.order * theta).sin()
    }
}

/// Injected truth effects: every entry of `[effects]` (each optional).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Accelerometer low-pass.
    pub accel_lowpass: Option<AccelLowpass>,
    /// Brake lag.
    pub brake_lag: Option<BrakeLag>,
    /// LuGre strut friction.
    pub susp_friction: Option<SuspFriction>,
    /// Asymmetric digressive damper.
    pub damper_asymmetry: Option<DamperAsymmetry>,
    /// Bearing clearance with Hertzian contact.
    pub bearing_clearance: Option<BearingClearance>,
    /// Rotor imbalance (1× and 2× forcing).
    pub static_eccentricity: Option<StaticEccentricity>,
    /// Hann-window road enveloping.
    pub road_enveloping: Option<RoadEnveloping>,
    /// Tone-ring wheel speed.
    pub wheel_speed_quantization: Option<WheelSpeedQuantization>,
    /// Scaled SRM UEMF on motor_on runs.
    pub uemf: Option<Uemf>,
    /// Cubic spring hardening (out of library).
    pub progressive_spring: Option<ProgressiveSpring>,
    /// Brake torque ripple (out of library).
    pub brake_torque_ripple: Option<BrakeTorqueRipple>,
}

impl Effects {
    /// Whether any effect is configured.
    pub fn any(&self) -> bool {
        *self != Self::default()
    }

    /// The ids of the configured effects, in declaration order.
    pub fn ids(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        let mut add = |on: bool, id| {
            if on {
                v.push(id)
            }
        };
        add(self.accel_lowpass.is_some(), "accel_lowpass");
        add(self.brake_lag.is_some(), "brake_lag");
        add(self.susp_friction.is_some(), "susp_friction");
        add(self.damper_asymmetry.is_some(), "damper_asymmetry");
        add(self.bearing_clearance.is_some(), "bearing_clearance");
        add(self.static_eccentricity.is_some(), "static_eccentricity");
        add(self.road_enveloping.is_some(), "road_enveloping");
        add(
            self.wheel_speed_quantization.is_some(),
            "wheel_speed_quantization",
        );
        add(self.uemf.is_some(), "uemf");
        add(self.progressive_spring.is_some(), "progressive_spring");
        add(self.brake_torque_ripple.is_some(), "brake_torque_ripple");
        v
    }

    /// Physical checks of every parameter, for the generator's fine step `dt` (s). The errors
    /// name the key (`effects.<id>.<field>`). Checks that need the plant (the bearing clearance
    /// against the static sag) are in [`BearingContactLaw::resolve`].
    pub fn validate(&self, dt: f64) -> Result<()> {
        const INF: f64 = f64::INFINITY;
        if let Some(p) = &self.accel_lowpass {
            check("accel_lowpass.fc_hz", p.fc_hz, 0.0, false, INF, "fc_hz")?;
            check("accel_lowpass.zeta", p.zeta, 0.0, false, 10.0, "zeta")?;
            let wdt = core::f64::consts::TAU * p.fc_hz * dt;
            if wdt > 0.05 {
                return Err(invalid(
                    "accel_lowpass.fc_hz",
                    format!(
                        "{} Hz is too high for the fine step {dt} s (ω·dt = {wdt:.3} > 0.05)",
                        p.fc_hz
                    ),
                ));
            }
        }
        if let Some(p) = &self.brake_lag {
            check("brake_lag.tau_s", p.tau_s, 0.0, true, 10.0, "tau_s")?;
            check(
                "brake_lag.dead_time_s",
                p.dead_time_s,
                0.0,
                true,
                1.0,
                "dead_time_s",
            )?;
        }
        if let Some(p) = &self.susp_friction {
            check("susp_friction.f_c_n", p.f_c_n, 0.0, false, 1e5, "f_c_n")?;
            let f_s = p.f_s();
            if !(f_s.is_finite() && f_s >= p.f_c_n && f_s <= 1e5) {
                return Err(invalid(
                    "susp_friction.f_s_n",
                    format!(
                        "static force {f_s} N must be finite, ≥ f_c_n = {} N and ≤ 1e5",
                        p.f_c_n
                    ),
                ));
            }
            check(
                "susp_friction.v_s_mps",
                p.v_s_mps,
                0.0,
                false,
                10.0,
                "v_s_mps",
            )?;
            check(
                "susp_friction.sigma0",
                p.sigma0,
                0.0,
                false,
                1e10,
                "sigma0 (N/m)",
            )?;
            check(
                "susp_friction.sigma1",
                p.sigma1,
                0.0,
                true,
                1e6,
                "sigma1 (N s/m)",
            )?;
        }
        if let Some(p) = &self.damper_asymmetry {
            check(
                "damper_asymmetry.ratio",
                p.ratio,
                0.0,
                false,
                100.0,
                "ratio",
            )?;
            check(
                "damper_asymmetry.v_knee_mps",
                p.v_knee_mps,
                0.0,
                false,
                100.0,
                "v_knee_mps",
            )?;
        }
        if let Some(p) = &self.bearing_clearance {
            check(
                "bearing_clearance.clearance_m",
                p.clearance_m,
                0.0,
                true,
                0.01,
                "clearance_m",
            )?;
            if let Some(k) = p.k_h {
                check(
                    "bearing_clearance.k_h",
                    k,
                    0.0,
                    false,
                    1e20,
                    "k_h (N/m^1.5)",
                )?;
            }
        }
        if let Some(p) = &self.static_eccentricity {
            check(
                "static_eccentricity.m_e_kgm",
                p.m_e_kgm,
                0.0,
                false,
                1.0,
                "m_e_kgm",
            )?;
            check(
                "static_eccentricity.second_harmonic",
                p.second_harmonic,
                0.0,
                true,
                10.0,
                "second_harmonic",
            )?;
            check(
                "static_eccentricity.phase_rad",
                p.phase_rad,
                -INF,
                false,
                INF,
                "phase_rad",
            )?;
        }
        if let Some(p) = &self.road_enveloping {
            check(
                "road_enveloping.length_m",
                p.length_m,
                0.0,
                false,
                5.0,
                "length_m",
            )?;
        }
        if let Some(p) = &self.wheel_speed_quantization {
            if p.teeth < 2 || p.teeth > 10_000 {
                return Err(invalid(
                    "wheel_speed_quantization.teeth",
                    format!("{} teeth: a tone ring has 2 to 10000", p.teeth),
                ));
            }
            check(
                "wheel_speed_quantization.latency_s",
                p.latency_s,
                0.0,
                true,
                1.0,
                "latency_s",
            )?;
        }
        if let Some(p) = &self.uemf {
            check("uemf.scale", p.scale, 0.0, false, 1000.0, "scale")?;
        }
        if let Some(p) = &self.progressive_spring {
            check(
                "progressive_spring.k3_n_per_m3",
                p.k3_n_per_m3,
                0.0,
                false,
                1e15,
                "k3_n_per_m3",
            )?;
        }
        if let Some(p) = &self.brake_torque_ripple {
            check(
                "brake_torque_ripple.amplitude",
                p.amplitude,
                0.0,
                true,
                0.99,
                "amplitude",
            )?;
            check(
                "brake_torque_ripple.order",
                p.order,
                0.0,
                false,
                1000.0,
                "order",
            )?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Forms.

/// The truth's bearing contact (any [`BearingForm`]) with its resolved coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingContactLaw {
    /// Radial clearance, m.
    pub c: f64,
    /// Contact coefficient, N/m^1.5 (Hertzian) or N/m (dead zone).
    pub k_h: f64,
    /// The contact law.
    pub form: BearingForm,
}

impl BearingContactLaw {
    /// Resolves `p` for the bearing stiffness `k_bear` (N/m) and static bearing load `w_b` (N):
    /// for the Hertzian form k_h = W_b / (δ_0 − c)^1.5 with δ_0 = W_b / k_bear unless given;
    /// for the dead zones the stiffness past the contact is k_bear (a k_h is refused).
    pub fn resolve(p: &BearingClearance, k_bear: f64, w_b: f64) -> Result<Self> {
        if p.form != BearingForm::Hertz {
            if p.k_h.is_some() {
                return Err(invalid(
                    "bearing_clearance.k_h",
                    "k_h is the Hertzian coefficient; the dead zone's stiffness is k_bear \
                     (remove k_h or set form = \"hertz\")"
                        .into(),
                ));
            }
            return Ok(Self {
                c: p.clearance_m,
                k_h: k_bear,
                form: p.form,
            });
        }
        let d0 = w_b / k_bear;
        let k_h = match p.k_h {
            Some(k) => k,
            None => {
                if p.clearance_m >= d0 {
                    return Err(invalid(
                        "bearing_clearance.clearance_m",
                        format!(
                            "clearance {} m must be below the static bearing deflection \
                             W_b/k_bear = {d0:.3e} m to derive k_h (or give k_h)",
                            p.clearance_m
                        ),
                    ));
                }
                w_b / (d0 - p.clearance_m).powf(1.5)
            }
        };
        Ok(Self {
            c: p.clearance_m,
            k_h,
            form: BearingForm::Hertz,
        })
    }

    /// Contact force (F_x, F_z), N, at the rotor-minus-stator displacement (dx, dz), m, with
    /// the sign of the spring k_bear δ it replaces.
    #[inline]
    pub fn force(&self, dx: f64, dz: f64) -> (f64, f64) {
        if self.form == BearingForm::DeadZoneAxes {
            let dead = |d: f64| d.signum() * (d.abs() - self.c).max(0.0);
            return (self.k_h * dead(dx), self.k_h * dead(dz));
        }
        let r = dx.hypot(dz);
        let pen = r - self.c;
        if pen <= 0.0 {
            return (0.0, 0.0);
        }
        let f = if self.form == BearingForm::DeadZone {
            self.k_h * pen
        } else {
            self.k_h * pen * pen.sqrt()
        };
        (f * dx / r, f * dz / r)
    }
}

impl StaticEccentricity {
    /// Force (F_x, F_z) on the rotor, N, at rotor angle `theta` (rad) and speed `omega`
    /// (rad/s).
    #[inline]
    pub fn force(&self, theta: f64, omega: f64) -> (f64, f64) {
        let a = self.m_e_kgm * omega * omega;
        let psi = theta + self.phase_rad;
        let (s1, c1) = psi.sin_cos();
        // Double angle from the first harmonic.
        let (s2, c2) = (2.0 * s1 * c1, c1 * c1 - s1 * s1);
        let h = self.second_harmonic;
        (a * (c1 + h * c2), a * (s1 + h * s2))
    }
}

/// The LuGre bristle state of [`SuspFriction`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuGre {
    /// Parameters.
    pub p: SuspFriction,
    /// Bristle deflection z, m (held over a fine step).
    pub z: f64,
}

impl LuGre {
    /// Relaxed bristles (z = 0).
    pub fn new(p: &SuspFriction) -> Self {
        Self { p: *p, z: 0.0 }
    }

    /// Bristle rate ż (m/s) at relative velocity `v` (m/s) with the held z.
    #[inline]
    pub fn z_dot(&self, v: f64) -> f64 {
        v - self.p.sigma0 * v.abs() * self.z / self.p.g(v)
    }

    /// Friction force F = σ0 z + σ1 ż, N.
    #[inline]
    pub fn force(&self, v: f64) -> f64 {
        self.p.sigma0 * self.z + self.p.sigma1 * self.z_dot(v)
    }

    /// Advances z by `dt` (s) at the velocity `v` (m/s) held over the step, with the exact
    /// solution of ż = v − a z, a = σ0 |v| / g(v): z → z_ss + (z − z_ss) e^{−a dt},
    /// z_ss = v / a. Unconditionally stable (the explicit Euler update would need
    /// σ0 |v| dt / g(v) < 1, e.g. |v| < 40 m/s for the defaults at dt = 1e-5 s).
    pub fn step(&mut self, v: f64, dt: f64) {
        let a = self.p.sigma0 * v.abs() / self.p.g(v);
        if a * dt < 1e-12 {
            self.z += v * dt;
        } else {
            let z_ss = v / a;
            self.z = z_ss + (self.z - z_ss) * (-a * dt).exp();
        }
    }
}

/// A second-order low-pass x'' = ω²(u − x) − 2ζω x', advanced by semi-implicit Euler on the
/// generator's fine step (ω·dt ≤ 0.05, checked by [`Effects::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderLowpass {
    w: f64,
    zeta: f64,
    x: f64,
    v: f64,
    started: bool,
}

impl SecondOrderLowpass {
    /// Filter of `p`.
    pub fn new(p: &AccelLowpass) -> Self {
        Self {
            w: core::f64::consts::TAU * p.fc_hz,
            zeta: p.zeta,
            x: 0.0,
            v: 0.0,
            started: false,
        }
    }

    /// Advances by `dt` with input `u`; returns the output.
    pub fn step(&mut self, u: f64, dt: f64) -> f64 {
        if !self.started {
            self.started = true;
            self.x = u;
        }
        let a = self.w * self.w * (u - self.x) - 2.0 * self.zeta * self.w * self.v;
        self.v += a * dt;
        self.x += self.v * dt;
        self.x
    }
}

/// The brake-lag line: a dead time (ring buffer of commands) then two first-order stages
/// (exact discretisation 1 − e^{−dt/τ}), updated once per fine step (zero-order hold).
#[derive(Debug, Clone)]
pub struct LagLine {
    buf: Vec<f64>,
    head: usize,
    alpha: f64,
    s1: f64,
    s2: f64,
}

impl LagLine {
    /// The line of `p` for a fixed step `dt`.
    pub fn new(p: &BrakeLag, dt: f64) -> Self {
        let n = (p.dead_time_s / dt).round().max(0.0) as usize;
        Self {
            buf: vec![0.0; n.max(1)],
            head: 0,
            alpha: if p.tau_s > 0.0 {
                1.0 - (-dt / p.tau_s).exp()
            } else {
                1.0
            },
            s1: 0.0,
            s2: 0.0,
        }
    }

    /// Pushes the command of this step, returns the applied torque for the next step.
    pub fn step(&mut self, cmd: f64) -> f64 {
        let delayed = if self.buf.len() == 1 {
            cmd
        } else {
            let out = self.buf[self.head];
            self.buf[self.head] = cmd;
            self.head = (self.head + 1) % self.buf.len();
            out
        };
        self.s1 += self.alpha * (delayed - self.s1);
        self.s2 += self.alpha * (self.s1 - self.s2);
        self.s2
    }
}

/// The tone-ring speed sensor of [`WheelSpeedQuantization`]: tooth edges at θ = k·2π/teeth,
/// found on the fine step by linear interpolation of θ between steps; the speed of the last
/// whole tooth period is published `latency_s` after its closing edge and held until the next.
#[derive(Debug, Clone)]
pub struct ToneRing {
    pitch: f64,
    latency: f64,
    prev: Option<(f64, f64)>,
    last_edge: Option<f64>,
    pending: VecDeque<(f64, f64)>,
    out: Option<f64>,
}

impl ToneRing {
    /// The sensor of `p`.
    pub fn new(p: &WheelSpeedQuantization) -> Self {
        Self {
            pitch: core::f64::consts::TAU / p.teeth as f64,
            latency: p.latency_s,
            prev: None,
            last_edge: None,
            pending: VecDeque::new(),
            out: None,
        }
    }

    /// Feeds the rotor angle `theta` (rad) at time `t` (s); returns the reported speed (rad/s),
    /// or `fallback` before the first period has been published.
    pub fn step(&mut self, t: f64, theta: f64, fallback: f64) -> f64 {
        if let Some((t0, th0)) = self.prev {
            let k0 = (th0 / self.pitch).floor();
            let k1 = (theta / self.pitch).floor();
            if k1 != k0 && theta != th0 {
                // Edges crossed in (th0, theta], either direction.
                let n = (k1 - k0).abs() as i64;
                let dir = (k1 - k0).signum();
                for j in 0..n {
                    let k_edge = if dir > 0.0 {
                        k0 + 1.0 + j as f64
                    } else {
                        k0 - j as f64
                    };
                    let th_e = k_edge * self.pitch;
                    let t_e = t0 + (th_e - th0) / (theta - th0) * (t - t0);
                    if let Some(t_prev) = self.last_edge {
                        if t_e > t_prev {
                            self.pending
                                .push_back((t_e + self.latency, self.pitch / (t_e - t_prev)));
                        }
                    }
                    self.last_edge = Some(t_e);
                }
            }
        }
        self.prev = Some((t, theta));
        while let Some(&(t_pub, w)) = self.pending.front() {
            if t_pub <= t {
                self.out = Some(w);
                self.pending.pop_front();
            } else {
                break;
            }
        }
        self.out.unwrap_or(fallback)
    }
}

/// Gain of the normalised Hann window of total length `l` (m) at the spatial frequency `nu`
/// (cycles/m): sinc(νL) / (1 − (νL)²), sinc(u) = sin(πu)/(πu); 1 at ν = 0, 1/2 at νL = 1.
pub fn hann_gain(nu: f64, l: f64) -> f64 {
    let u = nu * l;
    if u.abs() < 1e-12 {
        return 1.0;
    }
    if (u.abs() - 1.0).abs() < 1e-9 {
        return 0.5;
    }
    let pu = core::f64::consts::PI * u;
    pu.sin() / pu / (1.0 - u * u)
}

/// The road `road` smoothed by the Hann window w(s) = cos²(π s / L), |s| < L/2, of total length
/// `length_m` (weights normalised to a unit sum, also where the window is cut by the ends of
/// the profile, so a constant road is unchanged), on the same nodes. The flat road is returned
/// as is.
pub fn envelop_road(road: &RoadProfile, length_m: f64) -> Result<RoadProfile> {
    if !road.s_max().is_finite() {
        return Ok(RoadProfile::flat());
    }
    let ds = road.ds();
    let z: Vec<f64> = road.nodes().map(|(_, z)| z).collect();
    let half = ((0.5 * length_m / ds).ceil() as usize).max(1);
    let w: Vec<f64> = (0..=half)
        .map(|j| {
            let s = j as f64 * ds;
            if s < 0.5 * length_m {
                (core::f64::consts::PI * s / length_m).cos().powi(2)
            } else {
                0.0
            }
        })
        .collect();
    let n = z.len();
    let mut out = vec![0.0; n];
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = w[0] * z[i];
        let mut sw = w[0];
        for (j, wj) in w.iter().enumerate().skip(1) {
            if *wj == 0.0 {
                break;
            }
            if i >= j {
                acc += wj * z[i - j];
                sw += wj;
            }
            if i + j < n {
                acc += wj * z[i + j];
                sw += wj;
            }
        }
        *o = acc / sw;
    }
    let s_min = road.nodes().next().map_or(0.0, |(x, _)| x);
    RoadProfile::from_uniform(s_min, ds, &out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{PI, TAU};

    fn lugre() -> SuspFriction {
        SuspFriction {
            f_c_n: 80.0,
            f_s_n: None,
            v_s_mps: 0.01,
            sigma0: 2e5,
            sigma1: 300.0,
        }
    }

    #[test]
    fn lugre_steady_sliding_gives_the_stribeck_curve() {
        let p = lugre();
        for v in [0.5, -0.5, 0.01, -0.003] {
            let mut f = LuGre::new(&p);
            // 5 s at 0.1 ms: many bristle time constants g/(σ0|v|) even at 3 mm/s (the
            // exact update is stable at any step).
            for _ in 0..50_000 {
                f.step(v, 1e-4);
            }
            let expect = p.g(v) * v.signum();
            assert!((f.force(v) - expect).abs() < 1e-6 * p.f_c_n, "{v}");
        }
        // Coulomb at high speed, Stribeck peak 1.3 F_c at rest, F_c + 0.3 F_c / e at v_s.
        assert!((p.g(1.0) - 80.0).abs() < 1e-9);
        assert!((p.g(0.0) - 104.0).abs() < 1e-9);
        assert!((p.g(0.01) - (80.0 + 24.0 / core::f64::consts::E)).abs() < 1e-9);
    }

    #[test]
    fn lugre_presliding_is_a_spring_of_stiffness_sigma0() {
        let p = SuspFriction {
            sigma1: 0.0,
            ..lugre()
        };
        let mut f = LuGre::new(&p);
        // 10 µm at 1 mm/s: far below break-away (F_s/σ0 = 0.52 mm).
        let (v, dt) = (1e-3, 1e-5);
        for _ in 0..1000 {
            f.step(v, dt);
        }
        let k = f.force(0.0) / 1e-5;
        assert!((k / p.sigma0 - 1.0).abs() < 0.02, "{k}");
    }

    #[test]
    fn damper_ratio_and_mean_and_knee() {
        let d = DamperAsymmetry {
            ratio: 2.0,
            v_knee_mps: 0.25,
        };
        let c = 1500.0;
        let fc = d.force(c, 0.1);
        let fr = -d.force(c, -0.1);
        assert!((fr / fc - 2.0).abs() < 1e-3, "{}", fr / fc);
        assert!(((fr + fc) / 2.0 / 0.1 / c - 1.0).abs() < 1e-3);
        // Digressive: slope beyond the knee is half the linear one.
        let s1 = (d.force(c, 0.2) - d.force(c, 0.1)) / 0.1;
        let s2 = (d.force(c, 0.5) - d.force(c, 0.4)) / 0.1;
        assert!((s2 / s1 - 0.5).abs() < 1e-3);
        // Continuous and odd-signed through 0.
        assert_eq!(d.force(c, 0.0), 0.0);
        assert!(d.force(c, 1e-6) > 0.0 && d.force(c, -1e-6) < 0.0);
    }

    #[test]
    fn bearing_dead_zone_and_secant_stiffness() {
        let (k_bear, w_b) = (2.08e7, 3650.0);
        let b = BearingContactLaw::resolve(
            &BearingClearance {
                clearance_m: 5e-5,
                k_h: None,
                form: BearingForm::Hertz,
            },
            k_bear,
            w_b,
        )
        .unwrap();
        assert_eq!(b.force(3e-5, -3e-5), (0.0, 0.0));
        let d0 = w_b / k_bear;
        let (fx, fz) = b.force(0.0, d0);
        assert_eq!(fx, 0.0);
        assert!((fz / d0 / k_bear - 1.0).abs() < 1e-12);
        // Radial: along δ, same magnitude in any direction.
        let (gx, gz) = b.force(d0 * 0.6, -d0 * 0.8);
        assert!((gx.hypot(gz) - fz).abs() < 1e-9 * fz);
        assert!(gx > 0.0 && gz < 0.0);
        // Too much clearance for the derived k_h.
        let e = BearingContactLaw::resolve(
            &BearingClearance {
                clearance_m: 1e-3,
                k_h: None,
                form: BearingForm::Hertz,
            },
            k_bear,
            w_b,
        )
        .unwrap_err();
        assert!(format!("{e:?}").contains("effects.bearing_clearance.clearance_m"));
    }

    #[test]
    fn bearing_dead_zone_form_is_linear_past_the_contact_and_shifts_the_static_point() {
        let (k_bear, w_b) = (2.08e7, 3650.0);
        let d0 = w_b / k_bear;
        // A clearance larger than the sag is fine for the dead zone (not for the Hertzian k_h).
        for c in [5e-5, 3e-4] {
            let b = BearingContactLaw::resolve(
                &BearingClearance {
                    clearance_m: c,
                    k_h: None,
                    form: BearingForm::DeadZone,
                },
                k_bear,
                w_b,
            )
            .unwrap();
            assert_eq!(b.force(0.0, 0.99 * c), (0.0, 0.0));
            // The static load is carried at δ_0 + c, with the slope k_bear there.
            let (_, fz) = b.force(0.0, d0 + c);
            assert!((fz / w_b - 1.0).abs() < 1e-12, "{fz}");
            let h = 1e-7;
            let kz = (b.force(0.0, d0 + c + h).1 - b.force(0.0, d0 + c - h).1) / (2.0 * h);
            assert!((kz / k_bear - 1.0).abs() < 1e-9, "{kz}");
            // Tangential stiffness about the static point: F/|δ| = k_bear δ_0/(δ_0 + c).
            let kx = b.force(h, d0 + c).0 / h;
            assert!((kx / (k_bear * d0 / (d0 + c)) - 1.0).abs() < 1e-6, "{kx}");
        }
        // The dead zone has no k_h of its own.
        let e = BearingContactLaw::resolve(
            &BearingClearance {
                clearance_m: 5e-5,
                k_h: Some(1e9),
                form: BearingForm::DeadZone,
            },
            k_bear,
            w_b,
        )
        .unwrap_err();
        assert!(format!("{e:?}").contains("effects.bearing_clearance.k_h"));
        let p: BearingClearance =
            toml::from_str("clearance_m = 5e-5\nform = \"dead_zone\"").unwrap();
        assert_eq!(p.form, BearingForm::DeadZone);
        // On each axis: free inside ±c on that axis, k_bear beyond it, odd.
        let a = BearingContactLaw::resolve(
            &BearingClearance {
                clearance_m: 5e-5,
                k_h: None,
                form: BearingForm::DeadZoneAxes,
            },
            k_bear,
            w_b,
        )
        .unwrap();
        assert_eq!(a.force(4e-5, -4e-5), (0.0, 0.0));
        let (fx, fz) = a.force(-4e-5, d0 + 5e-5);
        assert_eq!(fx, 0.0);
        assert!((fz / w_b - 1.0).abs() < 1e-12);
        let (gx, gz) = a.force(8e-5, -8e-5);
        assert!((gx - k_bear * 3e-5).abs() < 1e-6 && (gz + k_bear * 3e-5).abs() < 1e-6);
    }

    #[test]
    fn eccentricity_magnitude_and_harmonics() {
        let p = StaticEccentricity {
            m_e_kgm: 0.002,
            second_harmonic: 0.15,
            phase_rad: 0.7,
        };
        let w = 50.0;
        let a = p.m_e_kgm * w * w;
        // Peak magnitude m_e ω² (1 + h) at ψ = 0.
        let (fx, fz) = p.force(-0.7, w);
        assert!((fx.hypot(fz) - a * 1.15).abs() < 1e-12 * a);
        // Fourier content of F_x over one revolution: 1× = a, 2× = h a, 3× = 0.
        let n = 720;
        let coef = |k: f64| {
            let (mut c, mut s) = (0.0, 0.0);
            for i in 0..n {
                let th = TAU * i as f64 / n as f64;
                let f = p.force(th, w).0;
                c += f * (k * (th + 0.7)).cos();
                s += f * (k * (th + 0.7)).sin();
            }
            2.0 * c.hypot(s) / n as f64
        };
        assert!((coef(1.0) / a - 1.0).abs() < 1e-9);
        assert!((coef(2.0) / a - 0.15).abs() < 1e-9);
        assert!(coef(3.0) / a < 1e-9);
    }

    #[test]
    fn enveloping_attenuates_by_the_hann_gain_and_keeps_dc() {
        let (ds, l) = (0.005, 0.15);
        for lambda in [0.1, 0.3, 1.0] {
            let z: Vec<f64> = (0..4001)
                .map(|k| 0.01 + 0.002 * (TAU * k as f64 * ds / lambda).sin())
                .collect();
            let road = RoadProfile::from_uniform(0.0, ds, &z).unwrap();
            let sm = envelop_road(&road, l).unwrap();
            let zs: Vec<f64> = sm.nodes().map(|(_, z)| z).collect();
            // Away from the ends: amplitude × gain, mean 0.01.
            let mid = &zs[1000..3000];
            let mean = mid.iter().sum::<f64>() / mid.len() as f64;
            let amp = mid.iter().fold(0.0f64, |m, v| m.max((v - 0.01).abs()));
            let g = hann_gain(1.0 / lambda, l);
            assert!((mean - 0.01).abs() < 2e-5, "{lambda}: mean {mean}");
            assert!(
                (amp - 0.002 * g.abs()).abs() < 2e-6,
                "{lambda}: {amp} vs {}",
                0.002 * g
            );
        }
        assert!((hann_gain(1.0 / 0.15, 0.15) - 0.5).abs() < 1e-12);
        let _ = PI;
    }

    #[test]
    fn tone_ring_constant_speed_is_exact_and_ramp_is_mid_period_delayed() {
        let p = WheelSpeedQuantization {
            teeth: 48,
            latency_s: 0.002,
        };
        let dt = 1e-5;
        let mut r = ToneRing::new(&p);
        let w = 30.0;
        let mut last = 0.0;
        for i in 0..20_000 {
            let t = i as f64 * dt;
            last = r.step(t, 0.3 + w * t, -1.0);
        }
        assert!((last - w).abs() < 1e-9 * w, "{last}");
        // Ramp ω = w0 + α t: the period mean is ω at its middle.
        let (w0, al) = (20.0, 50.0);
        let mut r = ToneRing::new(&p);
        let pitch = TAU / 48.0;
        let mut check = 0;
        for i in 0..40_000 {
            let t = i as f64 * dt;
            let th = w0 * t + 0.5 * al * t * t;
            let out = r.step(t, th, -1.0);
            if i > 5000 && i % 997 == 0 {
                // The last edge published: the last edge time t_e ≤ t − latency.
                let te_of = |k: f64| (-w0 + (w0 * w0 + 2.0 * al * k * pitch).sqrt()) / al;
                let th_pub = w0 * (t - p.latency_s) + 0.5 * al * (t - p.latency_s).powi(2);
                let k = (th_pub / pitch).floor();
                let (t1, t0) = (te_of(k), te_of(k - 1.0));
                let expect = w0 + al * 0.5 * (t0 + t1);
                assert!(
                    (out - expect).abs() < 1e-4 * expect,
                    "{t}: {out} vs {expect}"
                );
                check += 1;
            }
        }
        assert!(check > 10);
    }

    #[test]
    fn progressive_spring_is_cubic_and_ripple_keeps_the_mean() {
        let s = ProgressiveSpring { k3_n_per_m3: 5e8 };
        assert!((s.force(0.02) - 5e8 * 8e-6).abs() < 1e-9);
        assert_eq!(s.force(-0.01), -s.force(0.01));
        let r = BrakeTorqueRipple {
            amplitude: 0.1,
            order: 2.0,
        };
        let n = 1000;
        let mean = (0..n)
            .map(|i| r.factor(TAU * i as f64 / n as f64))
            .sum::<f64>()
            / n as f64;
        assert!((mean - 1.0).abs() < 1e-12);
        let max = (0..n)
            .map(|i| r.factor(TAU * i as f64 / n as f64))
            .fold(0.0f64, f64::max);
        assert!((max - 1.1).abs() < 1e-6);
    }

    #[test]
    fn lag_line_delays_and_smooths_a_step() {
        let dt = 1e-4;
        let mut l = LagLine::new(
            &BrakeLag {
                tau_s: 0.01,
                dead_time_s: 0.005,
            },
            dt,
        );
        let out: Vec<f64> = (0..2000).map(|_| l.step(1.0)).collect();
        // Nothing before the dead time.
        assert!(out[45] < 1e-12);
        // (τs+1)² step response at t = dead + τ: 1 − 2/e = 0.264.
        let k = ((0.005 + 0.01) / dt) as usize;
        assert!((out[k] - 0.264).abs() < 0.02, "{}", out[k]);
        assert!(out[1999] > 0.99);
    }

    #[test]
    fn second_order_lowpass_attenuates_above_its_corner() {
        let p = AccelLowpass {
            fc_hz: 20.0,
            zeta: 0.7,
        };
        let dt = 1e-5;
        let amp = |f: f64| {
            let mut lp = SecondOrderLowpass::new(&p);
            let mut m: f64 = 0.0;
            let n = (1.0 / dt) as usize;
            for i in 0..n {
                let y = lp.step((TAU * f * i as f64 * dt).sin(), dt);
                if i > n / 2 {
                    m = m.max(y.abs());
                }
            }
            m
        };
        assert!((amp(2.0) - 1.0).abs() < 0.02);
        assert!(amp(100.0) < 0.06);
    }

    #[test]
    fn validation_names_the_key() {
        let toml = |s: &str| toml::from_str::<Effects>(s);
        let e: Effects = toml("susp_friction = { f_c_n = -1.0 }").unwrap();
        let err = format!("{:?}", e.validate(1e-5).unwrap_err());
        assert!(err.contains("effects.susp_friction.f_c_n"), "{err}");
        let e: Effects = toml("susp_friction = { f_c_n = 80.0, f_s_n = 50.0 }").unwrap();
        assert!(format!("{:?}", e.validate(1e-5).unwrap_err()).contains("f_s_n"));
        let e: Effects = toml("brake_torque_ripple = { amplitude = 1.5 }").unwrap();
        assert!(format!("{:?}", e.validate(1e-5).unwrap_err()).contains("amplitude"));
        let e: Effects = toml("wheel_speed_quantization = { teeth = 1 }").unwrap();
        assert!(format!("{:?}", e.validate(1e-5).unwrap_err()).contains("teeth"));
        let e: Effects = toml("uemf = { scale = 0.0 }").unwrap();
        assert!(format!("{:?}", e.validate(1e-5).unwrap_err()).contains("uemf.scale"));
        assert!(toml("damper_asymmetry = { ratio = 2.0, knee = 1.0 }").is_err());
        assert!(toml("magic = { x = 1.0 }").is_err());
        let all: Effects = toml(
            "brake_lag = { tau_s = 0.03 }\naccel_lowpass = { fc_hz = 20.0 }\n\
             susp_friction = { f_c_n = 80.0 }\ndamper_asymmetry = { ratio = 2.0 }\n\
             bearing_clearance = { clearance_m = 5e-5 }\n\
             static_eccentricity = { m_e_kgm = 0.002 }\nroad_enveloping = { length_m = 0.15 }\n\
             wheel_speed_quantization = { teeth = 48 }\nuemf = {}\n\
             progressive_spring = { k3_n_per_m3 = 5e8 }\nbrake_torque_ripple = { amplitude = 0.1 }",
        )
        .unwrap();
        all.validate(1e-5).unwrap();
        assert_eq!(all.ids().len(), 11);
    }
}
