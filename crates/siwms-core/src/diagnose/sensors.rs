//! # Measurement stage y = H(x), kept apart from the plant
//!
//! Each measured channel is the plant signal through the declared sensor: a first-order
//! low-pass at the declared bandwidth, the tone-ring quantisation of the wheel speed, and white
//! noise. The diagnosis applies the deterministic part (the low-pass) to the simulated signals
//! before comparing them with the measurements; the case generator applies all of it.

use super::reader::SensorSpec;
use super::signal::FirstOrder;

/// Output channels of the plant that sensors measure, in the order of [`plant_outputs`].
pub const OUTPUTS: [&str; 7] = [
    "v_vehicle",
    "omega_wheel",
    "az_body",
    "ax_body",
    "Fz_tire",
    "z_susp",
    "az_axle",
];

/// The plant signals the sensors measure, in the order of [`OUTPUTS`], at the state `y` with
/// ẏ `dy` and the signals `s` of the same evaluation: body speed, rotor speed, body vertical
/// and longitudinal accelerations, tyre load, suspension deflection z_ms − z_s (no sensor
/// offset) and stator vertical acceleration (SI units).
#[inline]
pub fn plant_outputs(
    y: &[f64; crate::vehicle::N],
    dy: &[f64; crate::vehicle::N],
    s: &crate::vehicle::Signals,
) -> [f64; 7] {
    use crate::vehicle::idx;
    [
        y[idx::X_S + idx::VEL],
        y[idx::TH_MR + idx::VEL],
        dy[idx::Z_S + idx::VEL],
        dy[idx::X_S + idx::VEL],
        s.f_cz,
        y[idx::Z_MS] - y[idx::Z_S],
        dy[idx::Z_MS + idx::VEL],
    ]
}

/// Index of an output channel.
pub fn output_index(name: &str) -> Option<usize> {
    OUTPUTS.iter().position(|c| *c == name)
}

/// The deterministic part of one sensor: a first-order low-pass (None: ideal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFilter {
    lp: Option<FirstOrder>,
}

impl SensorFilter {
    /// The filter of `spec` at sample period `dt`.
    pub fn new(spec: &SensorSpec, dt: f64) -> Self {
        Self {
            lp: spec
                .bandwidth_hz
                .filter(|b| *b > 0.0 && b.is_finite())
                .map(|b| FirstOrder::new(b, dt)),
        }
    }

    /// One sample.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        match &mut self.lp {
            Some(f) => f.step(x),
            None => x,
        }
    }
}

/// Applies the declared filter of a channel to a whole series sampled at `dt`.
pub fn apply_filter(spec: &SensorSpec, dt: f64, x: &[f64]) -> Vec<f64> {
    let mut f = SensorFilter::new(spec, dt);
    x.iter().map(|v| f.step(*v)).collect()
}

/// Tone-ring wheel speed: the mean speed over the last whole tooth period, i.e. the tooth
/// pitch 2π/teeth divided by the time between the last two tooth edges (`edges` holds the
/// edge times seen so far). Returns None before two edges.
pub fn tooth_speed(edges: &[f64], teeth: u32) -> Option<f64> {
    let n = edges.len();
    (n >= 2).then(|| core::f64::consts::TAU / teeth as f64 / (edges[n - 1] - edges[n - 2]))
}

/// Standard normal deviates from a SplitMix64 stream (Box–Muller).
#[derive(Debug, Clone)]
pub struct Gaussian {
    rng: crate::road::SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    /// A stream with `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: crate::road::SplitMix64::new(seed),
            spare: None,
        }
    }

    /// Next N(0, 1) deviate.
    pub fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.rng.next_f64().max(1e-300);
        let u2 = self.rng.next_f64();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (core::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_sensor_has_minus_3db_at_its_bandwidth() {
        let dt = 1e-4;
        let spec = SensorSpec {
            bandwidth_hz: Some(50.0),
            ..Default::default()
        };
        let x: Vec<f64> = (0..40000)
            .map(|i| (core::f64::consts::TAU * 50.0 * i as f64 * dt).sin())
            .collect();
        let y = apply_filter(&spec, dt, &x);
        let amp = y[20000..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amp - 0.5f64.sqrt()).abs() < 0.02, "{amp}");
    }

    #[test]
    fn gaussian_has_unit_variance() {
        let mut g = Gaussian::new(9);
        let x: Vec<f64> = (0..20000).map(|_| g.sample()).collect();
        let v = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
        assert!((v - 1.0).abs() < 0.05, "{v}");
    }

    #[test]
    fn tooth_speed_is_pitch_over_period() {
        let w = tooth_speed(&[0.0, 0.01], 48).unwrap();
        assert!((w - core::f64::consts::TAU / 48.0 / 0.01).abs() < 1e-12);
    }
}
