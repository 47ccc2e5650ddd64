//! # The nonlinear three-directional coupled (NTDC) quarter car
//!
//! Ten mechanical degrees of freedom (vertical z, longitudinal x for the ring, rotor, stator
//! and body; rotation θ of the ring and rotor), the slip filter, the ABS states and the four
//! SRM phase currents: [`N`] = 28 first-order states in absolute coordinates with explicit
//! gravity (`model_spec.md` §0.2, §1.7, §2).
//!
//! ```text
//! (27a) m_t  z̈_t  = F_cZ − F_tz − m_t g
//! (27b) m_mr z̈_mr = F_tz − F_bv + F_uz − m_mr g
//! (27c) m_ms z̈_ms = F_bv − F_uz − F_sus − m_ms g
//! (27d) m_s  z̈_s  = F_sus − m_s g
//! (27e) F_bv  = k_bear (z_mr − z_ms) + c_bear (ż_mr − ż_ms)
//! (27f) F_sus = k_sus (z_ms − z_s) + c_sus (ż_ms − ż_s)
//! (27g) m_t  ẍ_t  = F_cX − F_roll − F_tl
//! (27h) m_mr ẍ_mr = F_tl − F_bl + F_ux
//! (27i) m_ms ẍ_ms = F_bl − F_ux − F_usl
//! (27j) m_s  ẍ_s  = F_usl − F_air
//! (27k) F_tl  = k_trd (x_t − x_mr) + c_trd (ẋ_t − ẋ_mr) − F_tx
//! (27l) F_bl  = k_bear (x_mr − x_ms) + c_bear (ẋ_mr − ẋ_ms)
//! (27m) F_usl = k_ux (x_ms − x_s) + c_ux (ẋ_ms − ẋ_s)
//! (27n) F_roll = f_r F_Z tanh(ẋ_t / 0.1 m/s)
//! (27o) F_air  = k_air ẋ_s |ẋ_s|
//! (27p) I_t  θ̈_t  = −T_t − r_e F_cX
//! (27q) I_mr θ̈_mr = T_t + T_b + T_IWM (+ T_drive in pre-roll)
//! (27r) T_t = k_trt (θ_t − θ_mr) + c_trt (θ̇_t − θ̇_mr)
//! ```
//!
//! [`Plant::evaluate`] is the single implementation of these equations: the ODE right-hand
//! side and every logged signal come from it. It allocates nothing, does no I/O and uses no
//! dynamic dispatch.

pub mod equilibrium;

use crate::control;
use crate::params::MotorMode;
use crate::params::{
    Actuator, Config, ControlParams, ElementStiffness, ModelOptions, RollingResistance,
    SlipReferenceSpeed, TireParams, TyreRotor, VehicleParams,
};
use crate::road::{Burckhardt, MfShape, RoadProfile};
use crate::srm::{self, Chopper, SrmModel, UemfCoupling, N_PHASES};
use crate::tire::{self, ElementGeometry};
use crate::{Error, Result};

/// Number of first-order states.
pub const N: usize = 28;

/// Indices of the state vector.
pub mod idx {
    /// Ring vertical position, m.
    pub const Z_T: usize = 0;
    /// Rotor vertical position, m.
    pub const Z_MR: usize = 1;
    /// Stator vertical position, m.
    pub const Z_MS: usize = 2;
    /// Body vertical position, m.
    pub const Z_S: usize = 3;
    /// Ring longitudinal position, m.
    pub const X_T: usize = 4;
    /// Rotor longitudinal position, m.
    pub const X_MR: usize = 5;
    /// Stator longitudinal position, m.
    pub const X_MS: usize = 6;
    /// Body longitudinal position, m.
    pub const X_S: usize = 7;
    /// Ring rotation angle, rad.
    pub const TH_T: usize = 8;
    /// Rotor rotation angle, rad.
    pub const TH_MR: usize = 9;
    /// Offset from a position index to its velocity index.
    pub const VEL: usize = 10;
    /// Contact-patch slip λ_d (Eq 17).
    pub const LAMBDA_D: usize = 20;
    /// PID integrator ∫e dt.
    pub const PID_I: usize = 21;
    /// Hydraulic-lag caliper torque, N·m (actuator = first_order).
    pub const T_HYD: usize = 22;
    /// PID derivative-filter state.
    pub const PID_DF: usize = 23;
    /// First SRM phase current, A (phases at 24..28).
    pub const I1: usize = 24;
}

/// Names of the state components, for error messages.
pub const STATE_NAMES: [&str; N] = [
    "z_t",
    "z_mr",
    "z_ms",
    "z_s",
    "x_t",
    "x_mr",
    "x_ms",
    "x_s",
    "theta_t",
    "theta_mr",
    "vz_t",
    "vz_mr",
    "vz_ms",
    "vz_s",
    "vx_t",
    "vx_mr",
    "vx_ms",
    "vx_s",
    "omega_t",
    "omega_mr",
    "lambda_d",
    "pid_integral",
    "t_hyd",
    "pid_filter",
    "i_1",
    "i_2",
    "i_3",
    "i_4",
];

/// Stage of the manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Brakes off, a drive torque (N·m) on the rotor holds the speed (spec §1.13).
    PreRoll {
        /// Drive torque on the rotor, N·m.
        t_drive: f64,
    },
    /// ABS braking.
    Braking,
    /// Input-driven replay (diagnosis): the caliper torque command and an external rotor
    /// torque are prescribed instead of coming from the ABS, which is not simulated. The
    /// caller updates the values between right-hand-side calls (e.g. from a measured series).
    Prescribed {
        /// Caliper torque magnitude applied at the wheel, N·m (≥ 0; the sign follows ω).
        t_cal: f64,
        /// External torque on the rotor, N·m: +drive, −motor braking (T_IWM = −T_motor).
        t_rotor: f64,
    },
}

/// Every force and signal of one evaluation (SI units); the trace is built from these.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Signals {
    /// Road height under the contact point q(x_t) (q(x_s) with `Plant::road_follows_body`), m.
    pub q_cp: f64,
    /// Residual deflection ρ_r (Eq 16), m.
    pub rho_r: f64,
    /// Residual contact force F_cZ = F_Z (Eq 14), N.
    pub f_cz: f64,
    /// Longitudinal contact force on the ring F_cX (Eq 21), N.
    pub f_cx: f64,
    /// Rolling resistance F_roll, N.
    pub f_roll: f64,
    /// Effective rolling radius r_e (Eq 19), m.
    pub r_e: f64,
    /// Relaxation length σ_c (Eq 20), m.
    pub sigma_c: f64,
    /// Vertical sidewall force on the rotor F_tz (Eq 26), N.
    pub f_tz: f64,
    /// Longitudinal element force F_tx (Eq 26), N.
    pub f_tx: f64,
    /// Bearing vertical force F_bv, N.
    pub f_bv: f64,
    /// Suspension vertical force F_sus, N.
    pub f_sus: f64,
    /// Sidewall longitudinal force F_tl, N.
    pub f_tl: f64,
    /// Bearing longitudinal force F_bl, N.
    pub f_bl: f64,
    /// Hub longitudinal force F_usl, N.
    pub f_usl: f64,
    /// Air drag F_air, N.
    pub f_air: f64,
    /// Sidewall torque T_t, N·m.
    pub t_t: f64,
    /// Caliper torque on the rotor T_b (negative in braking), N·m.
    pub t_b: f64,
    /// Applied caliper torque magnitude T_cal, N·m.
    pub t_cal: f64,
    /// Motor torque on the rotor T_IWM (negative while generating), N·m.
    pub t_iwm: f64,
    /// Vertical UEMF on the rotor F_uz, N.
    pub f_uz: f64,
    /// Longitudinal UEMF on the rotor F_ux, N.
    pub f_ux: f64,
    /// Dynamic vertical eccentricity ε_z, m.
    pub eps_z: f64,
    /// Longitudinal eccentricity ε_x, m.
    pub eps_x: f64,
    /// Measured slip λ_c (Eq 22).
    pub lambda_c: f64,
    /// Slip error e_slip = λ_d − λ_c (Eq 23).
    pub e_slip: f64,
}

/// Forces and torques added to the nominal equations (27a–q), N and N·m. Each enters where
/// its name says: `f_sus` adds to F_sus (27f, + on the body, − on the stator), `f_bv` and
/// `f_bl` to the bearing forces (27e, 27l, − on the rotor, + on the stator), `rotor_z`,
/// `rotor_x` and `rotor_torque` act on the rotor alone (e.g. a rotating mass imbalance).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExtraForces {
    /// Added suspension force, N (compression positive, like F_sus).
    pub f_sus: f64,
    /// Added vertical bearing force, N (like F_bv).
    pub f_bv: f64,
    /// Added longitudinal bearing force, N (like F_bl).
    pub f_bl: f64,
    /// External vertical force on the rotor, N (upward positive).
    pub rotor_z: f64,
    /// External longitudinal force on the rotor, N (forward positive).
    pub rotor_x: f64,
    /// External torque on the rotor, N·m (positive with ω).
    pub rotor_torque: f64,
}

impl ExtraForces {
    /// No extra force: the nominal model.
    pub const ZERO: Self = Self {
        f_sus: 0.0,
        f_bv: 0.0,
        f_bl: 0.0,
        rotor_z: 0.0,
        rotor_x: 0.0,
        rotor_torque: 0.0,
    };
}

/// The powered in-wheel motor as the plant uses it.
#[derive(Debug, Clone, Copy)]
pub struct Motor {
    /// Electromagnetic model (Eqs 1-7).
    pub model: SrmModel,
    /// UEMF form; `Off` when `motor.uemf = false`.
    pub coupling: UemfCoupling,
    /// Effective overlap angle δ, rad.
    pub delta: f64,
    /// Nominal air gap l_g, m.
    pub l_g: f64,
    /// Keep the static bearing sag in ε_z.
    pub include_static_sag: bool,
    /// Factor on the UEMF F_uz, F_ux (dimensionless, default 1.0: the paper's force; the case
    /// generator's truth effect `uemf` scales it up to make it visible).
    pub uemf_scale: f64,
}

/// The assembled model: parameters resolved to numbers, the road, and the friction law.
#[derive(Debug, Clone)]
pub struct Plant<'r> {
    /// Vehicle parameters.
    pub vehicle: VehicleParams,
    /// Tyre parameters.
    pub tire: TireParams,
    /// Controller parameters.
    pub control: ControlParams,
    /// Model switches.
    pub options: ModelOptions,
    /// Road profile.
    pub road: &'r RoadProfile,
    /// Burckhardt law of the surface (Eq 13).
    pub friction: Burckhardt,
    /// Magic-Formula shape (friction options A and B).
    pub mf: MfShape,
    /// Target slip λ* of the ABS.
    pub lambda_star: f64,
    /// Number of radial elements N_tr.
    pub n_tr: usize,
    /// Static wheel load W = m_tot g, N.
    pub w_static: f64,
    /// Static sag of the bearing (m_s + m_ms) g / k_bear, m (subtracted from ε_z).
    pub bearing_sag: f64,
    /// The SRM when `scenario.motor = "powered"`.
    pub motor: Option<Motor>,
    /// Look the road up at the body's position x_s instead of the ring's x_t (the ring's
    /// elements at the same offsets from it): for a road measured in time under the contact
    /// point and laid over the body's travel, so that the contact meets at every instant the
    /// elevation measured then, whatever the model's own hub compliance (the diagnosis' replay
    /// of `road_z`; false everywhere else).
    pub road_follows_body: bool,
}

/// How far ahead on a road laid over the body's travel an element at a given offset from
/// the contact looks (dimensionless, vx_s/vx_t with both at least 0.5 m/s, clamped to
/// [0.5, 2]): such a profile holds at s_body(t) the elevation the ring met at t, so the road
/// the ring will meet an offset ξ ahead lies where the body will be once the ring has rolled
/// ξ, vx_s/vx_t·ξ ahead of the body (first order in the change of the hub's fore-aft
/// deflection over the ξ/vx_t it takes). Under braking onset the ring moves back on the hub
/// compliance at 1–3 m/s, 10–20 % of the speed; without the stretch the contact patch met a
/// road shifted by millimetres there, and a null case showed it in the tyre-belt band of
/// az_axle (docs/diagnosis.md §2). The road passes such elements at vx_s in profile
/// coordinates (dP/ds·vx_s = dq/dx·vx_t).
#[inline]
fn road_stretch(vx_s: f64, vx_t: f64) -> f64 {
    (vx_s.max(0.5) / vx_t.max(0.5)).clamp(0.5, 2.0)
}

impl<'r> Plant<'r> {
    /// Builds the plant of a validated configuration on `road`.
    pub fn new(cfg: &Config, road: &'r RoadProfile) -> Result<Self> {
        cfg.validate()?;
        let v = cfg.vehicle;
        let friction = cfg.scenario.surface.burckhardt();
        let lambda_star = cfg.scenario.surface.lambda_star_table();
        let m_tot = v.m_s + v.m_ms + v.m_mr + v.m_t;
        let motor = match cfg.scenario.motor {
            MotorMode::Unpowered => None,
            MotorMode::Powered => Some(Motor {
                model: SrmModel::new(&cfg.motor.params)?,
                coupling: if cfg.motor.uemf {
                    cfg.motor.coupling
                } else {
                    UemfCoupling::Off
                },
                delta: cfg.motor.params.delta,
                l_g: cfg.motor.params.l_g,
                include_static_sag: cfg.motor.include_static_sag,
                uemf_scale: 1.0,
            }),
        };
        Ok(Self {
            vehicle: v,
            tire: cfg.tire,
            control: cfg.control,
            options: cfg.model,
            road,
            friction,
            mf: MfShape {
                b: cfg.tire.mf_b,
                c: cfg.tire.mf_c,
                e: cfg.tire.mf_e,
            },
            lambda_star,
            n_tr: cfg.tire.n_tr as usize,
            w_static: m_tot * v.g,
            bearing_sag: (v.m_s + v.m_ms) * v.g / v.k_bear,
            motor,
            road_follows_body: false,
        })
    }

    /// Total mass m_t + m_mr + m_ms + m_s, kg.
    pub fn total_mass(&self) -> f64 {
        let v = &self.vehicle;
        v.m_s + v.m_ms + v.m_mr + v.m_t
    }

    /// Evaluates the equations of motion at (t, y) in `phase` with the phase voltages `u`
    /// (V, held by the chopper), writing ẏ to `dy` and returning every intermediate signal.
    #[inline]
    pub fn evaluate_with(
        &self,
        phase: Phase,
        t: f64,
        y: &[f64; N],
        u: &[f64; N_PHASES],
        dy: &mut [f64; N],
    ) -> Signals {
        self.evaluate_extra(phase, t, y, u, &ExtraForces::ZERO, dy)
    }

    /// [`Plant::evaluate_with`] with additional forces `extra` that the nominal equations do
    /// not have (model extensions of the diagnosis, truth effects of the case generator). The
    /// caller computes them from the same state `y`; with [`ExtraForces::ZERO`] this is the
    /// nominal model bit for bit.
    #[inline]
    pub fn evaluate_extra(
        &self,
        phase: Phase,
        _t: f64,
        y: &[f64; N],
        u: &[f64; N_PHASES],
        extra: &ExtraForces,
        dy: &mut [f64; N],
    ) -> Signals {
        use idx::*;
        let v = &self.vehicle;
        let p = &self.tire;
        let o = &self.options;
        let (z_t, z_mr, z_ms, z_s) = (y[Z_T], y[Z_MR], y[Z_MS], y[Z_S]);
        let (x_t, x_mr, x_ms, x_s) = (y[X_T], y[X_MR], y[X_MS], y[X_S]);
        let (th_t, th_mr) = (y[TH_T], y[TH_MR]);
        let (vz_t, vz_mr, vz_ms, vz_s) = (y[Z_T + VEL], y[Z_MR + VEL], y[Z_MS + VEL], y[Z_S + VEL]);
        let (vx_t, vx_mr, vx_ms, vx_s) = (y[X_T + VEL], y[X_MR + VEL], y[X_MS + VEL], y[X_S + VEL]);
        let (w_t, w_mr) = (y[TH_T + VEL], y[TH_MR + VEL]);
        let lambda_d = y[LAMBDA_D];

        // Vertical contact (Eqs 14-16).
        let (x_road, v_road, stretch) = if self.road_follows_body {
            (x_s, vx_s, road_stretch(vx_s, vx_t))
        } else {
            (x_t, vx_t, 1.0)
        };
        let (q_cp, dq_cp) = self.road.height_slope(x_road);
        let coeffs = tire::residual_coefficients(p, w_t);
        let rho_r = q_cp - z_t + p.q_v1 * w_t * w_t;
        let f_cz = tire::contact_force(&coeffs, rho_r);
        let fz = f_cz;

        // Rolling radius, relaxation length, slip filter (Eqs 17-20).
        let rho_total = rho_r.max(0.0) + (z_t - z_mr);
        let r_e = tire::rolling_radius(o.rolling_radius, p, fz, w_t, rho_total);
        let sigma_c = tire::relaxation_length(o.contact_length, p, fz);
        dy[LAMBDA_D] = tire::slip_rate(o.slip_filter, sigma_c, vx_t, r_e, w_t, lambda_d);

        // Longitudinal contact force (Eq 21) and rolling resistance (27n).
        let mu = o.friction.mu_eff(&self.friction, &self.mf, lambda_d);
        let f_cx = -fz * mu;
        let f_roll = match o.rolling_resistance {
            RollingResistance::Coulomb => v.f_r * fz * crate::math::tanh(vx_t / 0.1),
            RollingResistance::PaperViscous => v.f_r * vx_t,
        };

        // Radial tyre-rotor elements (Eqs 24-26).
        let (f_tz, f_tx) = self.element_forces(
            sigma_c,
            q_cp,
            dq_cp,
            x_road,
            v_road,
            stretch,
            z_t - z_mr,
            vz_t - vz_mr,
            z_mr,
            vz_mr,
        );

        // Suspension, bearing, hub, drag, sidewall torque.
        let f_bv = v.k_bear * (z_mr - z_ms) + v.c_bear * (vz_mr - vz_ms) + extra.f_bv;
        let f_sus = v.k_sus * (z_ms - z_s) + v.c_sus * (vz_ms - vz_s) + extra.f_sus;
        let f_tl = p.k_trd * (x_t - x_mr) + p.c_trd * (vx_t - vx_mr) - f_tx;
        let f_bl = v.k_bear * (x_mr - x_ms) + v.c_bear * (vx_mr - vx_ms) + extra.f_bl;
        let f_usl = v.k_ux * (x_ms - x_s) + v.c_ux * (vx_ms - vx_s);
        let f_air = v.k_air * vx_s * vx_s.abs();
        let t_t = p.k_trt * (th_t - th_mr) + p.c_trt * (w_t - w_mr);

        // SRM currents and torque (Eqs 1-7), eccentricity and UEMF (Eqs 8-10).
        let eps_x = x_mr - x_ms;
        let (mut f_uz, mut f_ux, mut t_iwm) = (0.0, 0.0, 0.0);
        let eps_z = match &self.motor {
            Some(m) => {
                let eps_z = srm::vertical_eccentricity_m(
                    z_mr - z_ms,
                    self.bearing_sag,
                    m.include_static_sag,
                );
                let i = [y[I1], y[I1 + 1], y[I1 + 2], y[I1 + 3]];
                let me = m.model.motor(th_mr, w_mr, &i, u);
                dy[I1..I1 + N_PHASES].copy_from_slice(&me.di_dt);
                t_iwm = me.torque_total;
                let f = match srm::uemf(m.coupling, &me.torque, eps_z, eps_x, m.delta, m.l_g) {
                    Ok(f) => f,
                    // Inside a trial stage only: continue with the eccentricity scaled back to
                    // the guard so the stage stays finite; the accepted-step check
                    // (`check_state`) reports the contact as an error.
                    Err(_) => {
                        let s = 0.899 * m.l_g / eps_z.abs().max(eps_x.abs());
                        srm::uemf(m.coupling, &me.torque, eps_z * s, eps_x * s, m.delta, m.l_g)
                            .unwrap_or_default()
                    }
                };
                f_uz = f.z_n * m.uemf_scale;
                f_ux = f.x_n * m.uemf_scale;
                eps_z
            }
            None => {
                dy[I1..I1 + N_PHASES].fill(0.0);
                (z_mr - z_ms) - self.bearing_sag
            }
        };

        // Measured slip (Eq 22) and the ABS.
        let v_ref = match o.slip_reference {
            SlipReferenceSpeed::Axle => vx_ms,
            SlipReferenceSpeed::Body => vx_s,
        };
        let lambda_c = control::measured_slip(v_ref, w_mr, p.r_t);
        let error = self.lambda_star - lambda_c;
        let (t_b, t_cal, t_drive) = match phase {
            Phase::PreRoll { t_drive } => {
                dy[PID_I] = 0.0;
                dy[PID_DF] = (error - y[PID_DF]) / self.control.tau_d;
                dy[T_HYD] = -y[T_HYD] / self.control.tau_hyd;
                (0.0, 0.0, t_drive)
            }
            Phase::Braking => {
                let out = control::pid(&self.control, error, y[PID_I], y[PID_DF]);
                dy[PID_I] = out.d_integral;
                dy[PID_DF] = out.d_filter;
                let t_cal = match o.actuator {
                    Actuator::Ideal => {
                        dy[T_HYD] = 0.0;
                        out.t_cmd
                    }
                    Actuator::FirstOrder => {
                        dy[T_HYD] = (out.t_cmd - y[T_HYD]) / self.control.tau_hyd;
                        y[T_HYD]
                    }
                };
                (control::brake_torque(t_cal, w_mr), t_cal, 0.0)
            }
            Phase::Prescribed { t_cal, t_rotor } => {
                dy[PID_I] = 0.0;
                dy[PID_DF] = 0.0;
                dy[T_HYD] = 0.0;
                let t_cal = t_cal.max(0.0);
                (control::brake_torque(t_cal, w_mr), t_cal, t_rotor)
            }
        };

        // Equations of motion (27a-q).
        dy[..VEL].copy_from_slice(&y[VEL..2 * VEL]);
        let g = v.g;
        dy[Z_T + VEL] = (f_cz - f_tz) / v.m_t - g;
        dy[Z_MR + VEL] = (f_tz - f_bv + f_uz + extra.rotor_z) / v.m_mr - g;
        dy[Z_MS + VEL] = (f_bv - f_uz - f_sus) / v.m_ms - g;
        dy[Z_S + VEL] = f_sus / v.m_s - g;
        dy[X_T + VEL] = (f_cx - f_roll - f_tl) / v.m_t;
        dy[X_MR + VEL] = (f_tl - f_bl + f_ux + extra.rotor_x) / v.m_mr;
        dy[X_MS + VEL] = (f_bl - f_ux - f_usl) / v.m_ms;
        dy[X_S + VEL] = (f_usl - f_air) / v.m_s;
        dy[TH_T + VEL] = (-t_t - r_e * f_cx) / p.i_t;
        dy[TH_MR + VEL] = (t_t + t_b + t_iwm + t_drive + extra.rotor_torque) / v.i_mr;

        Signals {
            q_cp,
            rho_r,
            f_cz,
            f_cx,
            f_roll,
            r_e,
            sigma_c,
            f_tz,
            f_tx,
            f_bv,
            f_sus,
            f_tl,
            f_bl,
            f_usl,
            f_air,
            t_t,
            t_b,
            t_cal,
            t_iwm,
            f_uz,
            f_ux,
            eps_z,
            eps_x,
            lambda_c,
            e_slip: lambda_d - lambda_c,
        }
    }

    /// Sum of the radial-element forces (Eqs 24-26): `(F_tz, F_tx)` on the rotor, N.
    ///
    /// `dz`, `dvz` are the ring-minus-rotor vertical displacement and velocity. The elements
    /// look the road up at `x_road` + `stretch`·(their offset) and see it pass at `v_road`
    /// (the ring's x_t, 1 and vx_t, except for a road that follows the body: [`road_stretch`]).
    /// The element angles advance by a rotation recurrence (two `sin_cos` per call, not one per
    /// element).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn element_forces(
        &self,
        sigma_c: f64,
        q_cp: f64,
        dq_cp: f64,
        x_road: f64,
        v_road: f64,
        stretch: f64,
        dz: f64,
        dvz: f64,
        z_mr: f64,
        vz_mr: f64,
    ) -> (f64, f64) {
        let p = &self.tire;
        let n = self.n_tr;
        let geo = ElementGeometry::new(self.options.element_angles, sigma_c, p.r_t, n);
        let (mut s, mut c) = crate::math::sin_cos(geo.alpha_first);
        let (sd, cd) = crate::math::sin_cos(geo.pitch);
        let mut sum_cos2 = 0.0;
        // Spring and damper parts are accumulated separately so that the normalised element
        // stiffness k_e = k_trd / Σcos²α can be applied once at the end.
        let (mut kz, mut cz, mut kx, mut cx) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let dis = x_road + stretch * geo.lever * s / c;
            let (q_i, dq_i) = self.road.height_slope(dis);
            let (gamma, gamma_dot) = match self.options.tyre_rotor {
                TyreRotor::RingRelativePlusLocalRoad => (
                    ((dz) + (q_i - q_cp)) * c,
                    ((dvz) + (dq_i - dq_cp) * v_road) * c,
                ),
                TyreRotor::RadialSpringToRoad => (
                    p.r_t - (p.r_t + z_mr - q_i) / c,
                    -(vz_mr - dq_i * v_road) / c,
                ),
            };
            let spring = if gamma > 0.0 { gamma } else { 0.0 };
            kz += spring * c;
            kx += spring * s;
            cz += gamma_dot * c;
            cx += gamma_dot * s;
            sum_cos2 += c * c;
            let s_next = s * cd + c * sd;
            c = c * cd - s * sd;
            s = s_next;
        }
        let scale = match self.options.element_stiffness {
            ElementStiffness::Normalised => 1.0 / sum_cos2,
            ElementStiffness::PerElement => 1.0,
        };
        let (k_e, c_e) = (p.k_trd * scale, p.c_trd * scale);
        (k_e * kz + c_e * cz, k_e * kx + c_e * cx)
    }

    /// Evaluation with zero phase voltages (the unpowered motor, and linearisations).
    #[inline]
    pub fn evaluate(&self, phase: Phase, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Signals {
        self.evaluate_with(phase, t, y, &[0.0; N_PHASES], dy)
    }

    /// Checks an accepted state: finite, within physical bounds, no rotor-stator contact,
    /// phase currents below the safety limit.
    pub fn check_state(&self, t: f64, y: &[f64; N]) -> Result<()> {
        for (i, v) in y.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::Diverged {
                    t,
                    what: format!("state `{}` is {v}", STATE_NAMES[i]),
                });
            }
        }
        let stroke = (y[idx::Z_MS] - y[idx::Z_S]).abs();
        if stroke > 1.0 {
            return Err(Error::Diverged {
                t,
                what: format!("suspension deflection {stroke:.3} m exceeds 1 m"),
            });
        }
        let w = y[idx::TH_T + idx::VEL]
            .abs()
            .max(y[idx::TH_MR + idx::VEL].abs());
        if w > 1e4 {
            return Err(Error::Diverged {
                t,
                what: format!("wheel speed {w:.3e} rad/s"),
            });
        }
        if let Some(m) = &self.motor {
            let i = [y[idx::I1], y[idx::I1 + 1], y[idx::I1 + 2], y[idx::I1 + 3]];
            m.model.check_currents(t, &i)?;
            let eps_z = srm::vertical_eccentricity_m(
                y[idx::Z_MR] - y[idx::Z_MS],
                self.bearing_sag,
                m.include_static_sag,
            );
            let eps_x = y[idx::X_MR] - y[idx::X_MS];
            if let Err(c) = srm::uemf(m.coupling, &[0.0; N_PHASES], eps_z, eps_x, m.delta, m.l_g) {
                return Err(c.into_error(t));
            }
        }
        Ok(())
    }
}

/// The plant in one phase, as an ODE system for the integrators, with the discrete chopper
/// states (zero-order hold: the phase voltages are updated after each accepted step and held
/// over the next, spec §1.11, §1.14).
#[derive(Debug, Clone)]
pub struct PlantSystem<'p, 'r> {
    /// The plant.
    pub plant: &'p Plant<'r>,
    /// The phase of the manoeuvre.
    pub phase: Phase,
    /// Hysteresis choppers of the four phases.
    pub choppers: [Chopper; N_PHASES],
    /// Phase voltages held over the current step, V.
    pub u: [f64; N_PHASES],
}

impl<'p, 'r> PlantSystem<'p, 'r> {
    /// The system of `plant` in `phase`, with the choppers initialised from the state `y`
    /// (powered motor in braking only; all voltages 0 otherwise).
    pub fn new(plant: &'p Plant<'r>, phase: Phase, y: &[f64; N]) -> Self {
        let chopper = plant.motor.map(|m| Chopper::new(m.model.params()));
        let mut sys = Self {
            plant,
            phase,
            choppers: [chopper.unwrap_or_else(|| Chopper::new(&Default::default())); N_PHASES],
            u: [0.0; N_PHASES],
        };
        let mut y = *y;
        crate::integrate::OdeSystem::after_step(&mut sys, 0.0, &mut y);
        sys
    }

    /// Whether the choppers act (powered motor, braking).
    fn chopping(&self) -> bool {
        self.plant.motor.is_some() && matches!(self.phase, Phase::Braking)
    }
}

impl<'p, 'r> crate::integrate::OdeSystem<N> for PlantSystem<'p, 'r> {
    #[inline]
    fn rhs(&mut self, t: f64, y: &[f64; N], dydt: &mut [f64; N]) {
        self.plant.evaluate_with(self.phase, t, y, &self.u, dydt);
    }

    fn after_step(&mut self, _t: f64, y: &mut [f64; N]) -> bool {
        if self.plant.motor.is_none() {
            return false;
        }
        for k in 0..N_PHASES {
            if y[idx::I1 + k] < 0.0 {
                y[idx::I1 + k] = 0.0;
            }
        }
        let before = self.u;
        if self.chopping() {
            let th = srm::phase_positions(y[idx::TH_MR]);
            for k in 0..N_PHASES {
                self.u[k] = self.choppers[k].update(th[k], y[idx::I1 + k]);
            }
        } else {
            for k in 0..N_PHASES {
                self.u[k] = self.choppers[k].unpowered();
            }
        }
        before != self.u
    }
}

#[cfg(test)]
mod road_stretch_tests {
    use super::road_stretch;

    #[test]
    fn the_contact_patch_on_a_road_over_the_body_stretches_by_the_speed_ratio() {
        // Ring and body together (cruise, steady braking): the patch as on the ring's road.
        assert_eq!(road_stretch(16.0, 16.0), 1.0);
        // Braking onset: the ring moves back on the hub at 2 m/s, so it meets the road
        // 16/14 slower than the body passes over the profile.
        assert!((road_stretch(16.0, 14.0) - 16.0 / 14.0).abs() < 1e-15);
        // Standstill and creeping: no ratio of two noises.
        assert_eq!(road_stretch(0.0, 0.0), 1.0);
        assert_eq!(road_stretch(0.3, -0.2), 1.0);
        // A locked-up or runaway ratio is clamped.
        assert_eq!(road_stretch(30.0, 1.0), 2.0);
        assert_eq!(road_stretch(1.0, 30.0), 0.5);
    }
}
